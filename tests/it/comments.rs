//! The numbers the shipped scenarios' comments state are the numbers their keys set: each claim
//! below is a comment's words and the key (with its value) they describe. A comment reworded or
//! a key changed without the other fails here, naming both.

use crate::common;

/// (file, words of a comment, dotted key path with array indices, the value the words state in
/// the key's unit).
const CLAIMS: &[(&str, &str, &str, f64)] = &[
    (
        "scenarios/arm6_tracker.toml",
        "the station 3 m away",
        "tracker.distance_mm",
        3000.0,
    ),
    (
        "scenarios/arm6_tracker.toml",
        "(shoulder_pan, wrist_2) sweep ±15°",
        "plan.joints.shoulder_pan.range_deg",
        15.0,
    ),
    (
        "scenarios/arm6_tracker.toml",
        "(shoulder_pan, wrist_2) sweep ±15°",
        "plan.joints.wrist_2.range_deg",
        15.0,
    ),
    (
        "scenarios/arm6_tracker.toml",
        "a 100 mm cube",
        "accuracy.edge_mm",
        100.0,
    ),
    (
        "scenarios/arm6_tracker.toml",
        "wrist_2 at 15°",
        "accuracy.centre_joints_deg.wrist_2",
        15.0,
    ),
    (
        "scenarios/arm6_design.toml",
        "10 mm along the flange's y axis",
        "targets.0.xyz_mm.1",
        10.0,
    ),
    (
        "scenarios/arm6_design.toml",
        "10 µm of noise per coordinate",
        "camera.point_noise_mm",
        0.01,
    ),
    (
        "scenarios/arm6_design.toml",
        "20 configurations",
        "plan.poses",
        20.0,
    ),
    (
        "scenarios/iiwa7_design.toml",
        "one point 10 mm off its flange",
        "targets.0.xyz_mm.1",
        10.0,
    ),
    (
        "scenarios/iiwa7_design.toml",
        "measured at 10 µm per",
        "camera.point_noise_mm",
        0.01,
    ),
    (
        "scenarios/iiwa7_design.toml",
        "30 configurations",
        "plan.poses",
        30.0,
    ),
    (
        "scenarios/noisy.toml",
        "0.1 px image noise",
        "camera.noise_px",
        0.1,
    ),
    (
        "scenarios/noisy.toml",
        "20 samples per joint",
        "plan.samples_per_joint",
        20.0,
    ),
    (
        "scenarios/noisy.toml",
        "19 held-out test configurations",
        "plan.test_configurations",
        19.0,
    ),
    ("scenarios/fig15.toml", "0.1 px", "camera.noise_px", 0.1),
    (
        "scenarios/fig15.toml",
        "M = 4 ... 20",
        "sweep.values.0",
        4.0,
    ),
    (
        "scenarios/fig15.toml",
        "M = 4 ... 20",
        "sweep.values.8",
        20.0,
    ),
    (
        "scenarios/fig15.toml",
        "on 19 test configurations",
        "plan.test_configurations",
        19.0,
    ),
    ("scenarios/fig16.toml", "0.1 px", "camera.noise_px", 0.1),
    ("scenarios/fig16.toml", "mean of 50 trials", "trials", 50.0),
    (
        "scenarios/fig17.toml",
        "M = 20",
        "plan.samples_per_joint",
        20.0,
    ),
    (
        "scenarios/fig17.toml",
        "0.0 ... 1.0 px",
        "sweep.values.0",
        0.0,
    ),
    (
        "scenarios/fig17.toml",
        "0.0 ... 1.0 px",
        "sweep.values.10",
        1.0,
    ),
    ("scenarios/fig17.toml", "mean of 50 trials", "trials", 50.0),
    (
        "scenarios/range.toml",
        "0.1 px, M = 20, 30 trials",
        "camera.noise_px",
        0.1,
    ),
    (
        "scenarios/range.toml",
        "0.1 px, M = 20, 30 trials",
        "plan.samples_per_joint",
        20.0,
    ),
    (
        "scenarios/range.toml",
        "0.1 px, M = 20, 30 trials",
        "trials",
        30.0,
    ),
    (
        "scenarios/head_accuracy.toml",
        "stereo camera at 0.1 px, 20 samples per joint",
        "camera.noise_px",
        0.1,
    ),
    (
        "scenarios/head_accuracy.toml",
        "stereo camera at 0.1 px, 20 samples per joint",
        "plan.samples_per_joint",
        20.0,
    ),
    (
        "scenarios/head_accuracy.toml",
        "a 50 mm cube",
        "accuracy.edge_mm",
        50.0,
    ),
    (
        "scenarios/scara_camera.toml",
        "70 mm off the roll axis",
        "targets.0.xyz_mm.0",
        70.0,
    ),
    (
        "scenarios/scara_camera.toml",
        "holds at 2 m",
        "camera.distance_mm",
        2000.0,
    ),
    (
        "examples/external.toml",
        "0.1 px, 10 trials",
        "camera.noise_px",
        0.1,
    ),
    (
        "examples/external.toml",
        "0.1 px, 10 trials",
        "trials",
        10.0,
    ),
    (
        "examples/figaroh/contest_ideal.toml",
        "10 trials",
        "trials",
        10.0,
    ),
    (
        "examples/figaroh/contest_ideal.toml",
        "the station 3 m away",
        "tracker.distance_mm",
        3000.0,
    ),
    (
        "examples/figaroh/contest_ideal.toml",
        "sweep ±15°",
        "plan.joints.shoulder_pan.range_deg",
        15.0,
    ),
    (
        "examples/figaroh/contest_ideal.toml",
        "sweep ±15°",
        "plan.joints.wrist_2.range_deg",
        15.0,
    ),
    (
        "examples/figaroh/contest_derived.toml",
        "10 trials",
        "trials",
        10.0,
    ),
    (
        "examples/figaroh/contest_derived.toml",
        "the station 3 m away",
        "tracker.distance_mm",
        3000.0,
    ),
    (
        "examples/figaroh/contest_derived.toml",
        "sweep ±15°",
        "plan.joints.shoulder_pan.range_deg",
        15.0,
    ),
    (
        "examples/figaroh/contest_derived.toml",
        "sweep ±15°",
        "plan.joints.wrist_2.range_deg",
        15.0,
    ),
];

/// The comment lines of a TOML text, joined (a claim may run over a line break).
fn comments(text: &str) -> String {
    (text.lines())
        .filter_map(|l| l.trim_start().strip_prefix('#'))
        .map(str::trim)
        .collect::<Vec<_>>()
        .join(" ")
}

/// The value at a dotted path (`targets.0.xyz_mm.1`), as a number.
fn at(value: &toml::Value, path: &str) -> Option<f64> {
    let v = path
        .split('.')
        .try_fold(value, |v, part| match part.parse::<usize>() {
            Ok(i) => v.get(i),
            Err(_) => v.get(part),
        })?;
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

#[test]
fn the_numbers_the_shipped_scenarios_comments_state_are_their_keys_values() {
    let mut wrong = Vec::new();
    for &(file, words, key, stated) in CLAIMS {
        let text = std::fs::read_to_string(common::crate_path(file)).unwrap();
        if !comments(&text).contains(words) {
            wrong.push(format!("{file}: no comment says '{words}'"));
            continue;
        }
        let value: toml::Value = toml::from_str(&text).unwrap();
        match at(&value, key) {
            Some(v) if (v - stated).abs() <= 1e-12 * stated.abs().max(1.0) => {}
            got => wrong.push(format!("{file}: '{words}', but {key} = {got:?}")),
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

//! The `rig` binary end to end: `synth` then `identify`, its outputs, and its errors (a message
//! naming the file at fault, a non-zero exit, and no half-written output).

use crate::common::{self, head_urdf};

use std::path::Path;

fn synth(dir: &Path, extra: &[&str]) {
    let urdf = head_urdf();
    let mut args = vec!["synth", "--urdf", &urdf, "--out", "head.csv"];
    args.extend_from_slice(extra);
    let (ok, stdout, stderr) = common::run_rig(dir, &args);
    assert!(ok, "synth failed: {stderr}");
    assert!(stdout.contains("wrote head.csv"), "{stdout}");
}

/// Runs `rig identify --urdf <the head> --data <data>` and `extra` in `dir`; returns (success,
/// stdout, stderr).
fn identify(dir: &Path, data: &str, extra: &[&str]) -> (bool, String, String) {
    let urdf = head_urdf();
    let mut args = vec!["identify", "--urdf", &urdf, "--data", data];
    args.extend_from_slice(extra);
    common::run_rig(dir, &args)
}

#[test]
fn synth_then_identify_writes_a_calibrated_urdf_and_model() {
    let dir = tempfile::tempdir().unwrap();
    synth(dir.path(), &["--noise-mm", "0.1", "--seed", "3"]);
    assert!(dir.path().join("head_true.urdf").exists());
    let (ok, stdout, stderr) = identify(
        dir.path(),
        "head.csv",
        &["--out", "out", "--truth", "head_true.urdf"],
    );
    assert!(ok, "identify failed: {stderr}");
    for expected in [
        "point method",
        "verge_right",
        "consecutive axes against the nominal",
        "held-out position error against the measured test points (19 configurations)",
        "against the true robot head_true.urdf",
        "wrote out/calibrated.urdf, out/calibrated_measurement_frame.urdf, out/nominal.urdf, out/model.json, out/residuals.csv, out/corrections.csv, out/compensation.json\n",
        "fit residuals: RMS",
    ] {
        assert!(
            stdout.contains(expected),
            "missing '{expected}' in:\n{stdout}"
        );
    }
    let calibrated = rig::model::urdf::load(&dir.path().join("out/calibrated.urdf")).unwrap();
    assert_eq!(
        calibrated.movable_names(),
        common::robot("iis_head").movable_names()
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/model.json")).unwrap())
            .unwrap();
    assert_eq!(json["model"]["joints"].as_array().unwrap().len(), 6);
    let truth_mean = json["truth"]["position"]["mean_m"].as_f64().unwrap();
    assert!(
        truth_mean > 0.0 && truth_mean < 0.5e-3,
        "mean error {truth_mean} m"
    );
    // The model file reads back into the library's type.
    let model: rig::model::cpc::CpcModel = serde_json::from_value(json["model"].clone()).unwrap();
    assert_eq!(model.ends.len(), 2);
}

#[test]
fn identify_errors_name_the_file_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    synth(dir.path(), &[]);
    let text = std::fs::read_to_string(dir.path().join("head.csv")).unwrap();
    let bad = text.replacen("plate_left", "plate_lft", 1);
    std::fs::write(dir.path().join("bad.csv"), bad).unwrap();
    let (ok, stdout, stderr) = identify(dir.path(), "bad.csv", &["--out", "out"]);
    assert!(!ok);
    assert!(stdout.is_empty());
    assert_eq!(
        stderr.trim(),
        "error: bad.csv line 2: end 'plate_lft' is not a link of 'iis_head': a target the URDF lacks (a reflector, a plate) is given to rig identify as --target plate_lft=LINK[,X,Y,Z] (the link carrying it, its offset in mm), or added to the URDF as a link"
    );
    assert!(!dir.path().join("out").exists(), "no output on failure");

    // An identification failure names the data file and the group.
    let only_two: String = text
        .lines()
        .filter(|l| !l.starts_with("tilt,") || l.starts_with("tilt,0,") || l.starts_with("tilt,1,"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(dir.path().join("short.csv"), only_two).unwrap();
    let (ok, _, stderr) = identify(dir.path(), "short.csv", &["--out", "out"]);
    assert!(!ok);
    assert!(
        stderr.starts_with(
            "error: short.csv: cannot identify 'iis_head': group 'tilt': 2 usable samples"
        ),
        "{stderr}"
    );
    assert!(!dir.path().join("out").exists());

    let (ok, _, stderr) = common::run_rig(
        dir.path(),
        &["identify", "--urdf", "missing.urdf", "--data", "head.csv"],
    );
    assert!(!ok);
    assert!(
        stderr.starts_with("error: missing.urdf: cannot read"),
        "{stderr}"
    );
}

#[test]
fn synth_through_the_camera_then_identify() {
    let dir = tempfile::tempdir().unwrap();
    synth(dir.path(), &["--camera", "gaussian", "--noise-px", "0.1"]);
    let text = std::fs::read_to_string(dir.path().join("head.csv")).unwrap();
    assert!(text.lines().next().unwrap().ends_with(
        ",x,y,z,qw,qx,qy,qz,cov_xx_m2,cov_xy_m2,cov_xz_m2,cov_yy_m2,cov_yz_m2,cov_zz_m2"
    ));
    let (ok, stdout, stderr) = identify(dir.path(), "head.csv", &["--truth", "head_true.urdf"]);
    assert!(ok, "{stderr}");
    // The true URDF stands in the rig's measurement frame, so the comparison is meaningful.
    let line = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("position, all"))
        .unwrap();
    let mean_mm: f64 = line.split_whitespace().nth(3).unwrap().parse().unwrap();
    assert!(mean_mm > 0.0 && mean_mm < 0.5, "{line}");
}

#[test]
fn synth_rejects_bad_options() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = head_urdf();
    for (flag, value, message) in [
        (
            "--noise-mm",
            "-1",
            "noise must be 0 or a number from 1e-6 to 100 mm (got -1 mm)",
        ),
        (
            "--samples-per-joint",
            "2",
            "--samples-per-joint <SAMPLES_PER_JOINT>': 2 is not from 3 to 1000",
        ),
        (
            "--range-fraction",
            "1.5",
            "range fraction must be in (0, 1]",
        ),
        (
            "--axis-deg",
            "-0.5",
            "axis_deg must be a number from 0 to 45 (got -0.5)",
        ),
    ] {
        let (ok, _, stderr) = common::run_rig(
            dir.path(),
            &["synth", "--urdf", &urdf, "--out", "x.csv", flag, value],
        );
        assert!(!ok, "{flag} {value} accepted");
        assert!(stderr.contains(message), "{flag}: {stderr}");
    }
    assert!(!dir.path().join("x.csv").exists());
    let (ok, _, stderr) = common::run_rig(
        dir.path(),
        &["synth", "--urdf", &urdf, "--out", "x.csv", "--seed", "abc"],
    );
    assert!(!ok);
    assert!(stderr.contains("--seed"), "{stderr}");
}

#[test]
fn sim_shows_how_far_physics_moves_the_plates() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = head_urdf();
    let (ok, stdout, stderr) = common::run_rig(
        dir.path(),
        &[
            "sim",
            "--urdf",
            &urdf,
            "--q",
            "verge_left=-10deg",
            "--q",
            "verge_left=0,tilt=0.1",
        ],
    );
    assert!(ok, "{stderr}");
    assert!(stdout.contains("configuration 2: "), "{stdout}");
    // Parse the plate_left deviation of the second configuration: realistic play and compliance
    // move it by tens to hundreds of micrometres.
    let block = stdout.split("configuration 2: ").nth(1).unwrap();
    let row = block
        .lines()
        .find(|l| l.trim_start().starts_with("plate_left"))
        .unwrap();
    let um: f64 = row.split_whitespace().nth(4).unwrap().parse().unwrap();
    assert!(um > 10.0 && um < 500.0, "{row}");
    // The ideal preset leaves them where kinematics puts them.
    let (ok, stdout, _) = common::run_rig(
        dir.path(),
        &[
            "sim",
            "--urdf",
            &urdf,
            "--preset",
            "ideal",
            "--q",
            "pan=30deg,table_x=20mm",
        ],
    );
    assert!(ok);
    let row = stdout
        .lines()
        .find(|l| l.trim_start().starts_with("plate_left"))
        .unwrap();
    let um: f64 = row.split_whitespace().nth(4).unwrap().parse().unwrap();
    assert!(um < 1.0, "{row}");

    for (args, message) in [
        (
            vec!["--q", "pann=1"],
            "'pann' is not a movable joint of 'iis_head'",
        ),
        (
            vec!["--q", "pan=10mm"],
            "joint 'pan' is revolute but '10mm' is a length",
        ),
        (vec!["--q", "pan=abc"], "joint 'pan': 'abc' is not a number"),
        (
            vec!["--q", "pan=1", "--backlash-deg", "-1"],
            "--backlash-deg must be a number from 0 to 5.72958 (got -1)",
        ),
        (
            vec!["--q", "pan=1", "--compliance", "bracket=100"],
            "'bracket' is not a link",
        ),
        (
            vec!["--q", "pan=1", "--preset", "soft"],
            "invalid value 'soft' for '--preset <PRESET>'",
        ),
    ] {
        let mut all = vec!["sim", "--urdf", urdf.as_str()];
        all.extend(args);
        let (ok, _, stderr) = common::run_rig(dir.path(), &all);
        assert!(!ok, "{all:?} accepted");
        assert!(stderr.contains(message), "{all:?}: {stderr}");
    }
}

#[test]
fn scenario_by_bare_name_prints_the_summary_and_writes_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ideal");
    let out_s = out.display().to_string();
    // Run from the crate root, as `cargo run` does: a bare name is found in scenarios/.
    let (ok, stdout, stderr) = common::run_rig(
        &common::crate_path(""),
        &["scenario", "ideal.toml", "--out", &out_s, "--threads", "2"],
    );
    assert!(ok, "{stderr}");
    assert!(stdout.contains("scenario 'ideal'"), "{stdout}");
    assert!(
        stdout.contains("per-joint axis errors against the truth"),
        "{stdout}"
    );
    assert!(out.join("summary.json").exists() && out.join("data/trial000.csv").exists());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let max = json["points"][0]["methods"][0]["truth_position_mm"]["max"]
        .as_f64()
        .unwrap();
    assert!(max < 1e-6, "ideal max error {max} mm");

    std::fs::write(
        dir.path().join("bad.toml"),
        "robot = \"x.urdf\"\ntrails = 2\n",
    )
    .unwrap();
    let (ok, _, stderr) = common::run_rig(dir.path(), &["scenario", "bad.toml"]);
    assert!(!ok);
    assert!(
        stderr.contains("bad.toml") && stderr.contains("unknown field `trails`"),
        "{stderr}"
    );
    assert!(
        !dir.path().join("results").exists(),
        "nothing written on error"
    );
    let (ok, _, stderr) = common::run_rig(dir.path(), &["scenario", "nothere.toml"]);
    assert!(!ok);
    assert!(stderr.contains("nothere.toml: cannot read"), "{stderr}");
}

#[test]
fn identify_with_the_pose_methods() {
    let dir = tempfile::tempdir().unwrap();
    synth(dir.path(), &["--camera", "gaussian", "--noise-px", "0.1"]);
    for method in ["pose-joint", "pose-all"] {
        let (ok, stdout, stderr) = identify(
            dir.path(),
            "head.csv",
            &["--method", method, "--out", method],
        );
        assert!(ok, "{method}: {stderr}");
        assert!(stdout.contains(&format!("{method} method")), "{stdout}");
        let json = std::fs::read_to_string(dir.path().join(method).join("model.json")).unwrap();
        assert!(json.contains(&format!("\"method\": \"{method}\"")));
    }
    // Without orientation columns the pose methods say what they need.
    synth(dir.path(), &["--noise-mm", "0.1"]);
    let (ok, _, stderr) = identify(dir.path(), "head.csv", &["--method", "pose-all"]);
    assert!(!ok);
    assert!(
        stderr.contains(
            "head.csv: method 'pose-all' needs the plate orientation columns qw, qx, qy, qz"
        ),
        "{stderr}"
    );
    let (ok, _, stderr) = identify(dir.path(), "head.csv", &["--method", "magic"]);
    assert!(
        !ok && stderr.contains("invalid value 'magic' for '--method <METHOD>'"),
        "{stderr}"
    );
    assert!(
        stderr.contains("[possible values: point, pose-joint, pose-all, refined, compensated]"),
        "{stderr}"
    );
}

#[test]
fn design_writes_a_plan_a_robot_can_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("design");
    let out_s = out.display().to_string();
    let (ok, stdout, stderr) = common::run_rig(
        &common::crate_path(""),
        &[
            "design",
            "fig16.toml",
            "--target-mm",
            "0.08",
            "--out",
            &out_s,
        ],
    );
    assert!(ok, "{stderr}");
    assert!(stdout.contains("recommended plan for 0.080 mm"), "{stdout}");
    let plan = std::fs::read_to_string(out.join("plan.csv")).unwrap();
    assert!(
        plan.starts_with("group,sample,table_x,table_y,pan,tilt,verge_left,verge_right,kind\n")
    );
    // A direct plan: every row a sample.
    assert!(plan.lines().skip(1).all(|l| l.ends_with(",sample")));
    let snippet = std::fs::read_to_string(out.join("plan.toml")).unwrap();
    assert!(
        snippet.contains("[plan]\nsamples_per_joint = ")
            && snippet.contains("[plan.joints.verge_left]\nrange_deg = [")
    );
    assert!(out.join("bound_vs_range.svg").exists() && out.join("design.json").exists());
    let (ok, _, stderr) = common::run_rig(
        &common::crate_path(""),
        &["design", "fig16.toml", "--target-mm", "-1", "--out", &out_s],
    );
    assert!(
        !ok && stderr.contains("--target-mm must be a positive number"),
        "{stderr}"
    );
}

#[test]
fn enumerated_flags_are_parsed_by_clap_and_refused_with_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = head_urdf();
    // Each bad value is refused before any work, naming the flag and the values it takes.
    for (args, flag, values) in [
        (
            vec![
                "identify", "--urdf", &urdf, "--data", "x.csv", "--method", "POINT",
            ],
            "'POINT' for '--method <METHOD>'",
            "[possible values: point, pose-joint, pose-all, refined, compensated]",
        ),
        (
            vec![
                "synth", "--urdf", &urdf, "--out", "x.csv", "--camera", "bogus",
            ],
            "'bogus' for '--camera <CAMERA>'",
            "[possible values: none, gaussian, render, tracker]",
        ),
        (
            vec![
                "sim",
                "--urdf",
                &urdf,
                "--q",
                "pan=1",
                "--preset",
                "kinematic",
            ],
            "'kinematic' for '--preset <PRESET>'",
            "[possible values: ideal, realistic, derived]",
        ),
    ] {
        let (code, stderr) = common::rig_exit(dir.path(), &args);
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.starts_with(&format!("error: invalid value {flag}")),
            "{args:?}: {stderr}"
        );
        assert!(stderr.contains(values), "{args:?}: {stderr}");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    // The spellings they accept are the kebab-case names of old.
    synth(dir.path(), &["--camera", "none", "--noise-mm", "0.05"]);
    let (ok, stdout, stderr) = common::run_rig(
        dir.path(),
        &[
            "identify", "--urdf", &urdf, "--data", "head.csv", "--method", "refined",
        ],
    );
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("refined method (maximum likelihood from Method-I)"),
        "{stdout}"
    );
}

#[test]
fn continuous_joints_are_printed_as_continuous() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = common::crate_path("urdf/arm6.urdf").display().to_string();
    let (ok, _, stderr) = common::run_rig(
        dir.path(),
        &["synth", "--urdf", &urdf, "--out", "arm6.csv", "--seed", "2"],
    );
    assert!(ok, "{stderr}");
    let (ok, stdout, stderr) = common::run_rig(
        dir.path(),
        &["identify", "--urdf", &urdf, "--data", "arm6.csv"],
    );
    assert!(ok, "{stderr}");
    // arm6's wrist_3 is continuous, the other five revolute; the kind column stays aligned.
    let kind_of = |joint: &str| -> (String, usize) {
        let row = stdout
            .lines()
            .find(|l| l.starts_with(&format!("{joint} ")))
            .unwrap_or_else(|| panic!("no row for {joint} in:\n{stdout}"));
        let kind = row.split_whitespace().nth(1).unwrap().to_string();
        let sign_end = row.find(['+', '-']).unwrap();
        (kind, sign_end)
    };
    let (kind, sign_at) = kind_of("wrist_3");
    assert_eq!(kind, "continuous");
    for joint in [
        "shoulder_pan",
        "shoulder_lift",
        "elbow",
        "wrist_1",
        "wrist_2",
    ] {
        assert_eq!(kind_of(joint), ("revolute".to_string(), sign_at), "{joint}");
    }
    let header = stdout.lines().find(|l| l.starts_with("joint ")).unwrap();
    assert_eq!(header.find("sign").unwrap() + 3, sign_at + 1, "{header}");
    // `rig sim` names the kind of a joint given a value in the wrong unit.
    let (ok, _, stderr) =
        common::run_rig(dir.path(), &["sim", "--urdf", &urdf, "--q", "wrist_3=10mm"]);
    assert!(!ok);
    assert!(
        stderr.contains("--q: joint 'wrist_3' is continuous but '10mm' is a length"),
        "{stderr}"
    );
}

#[test]
fn synth_through_the_camera_counts_the_lost_views_of_a_single_end() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("slider.urdf"), common::SLIDER_URDF).unwrap();
    let (ok, stdout, stderr) = common::run_rig(
        dir.path(),
        &[
            "synth",
            "--urdf",
            "slider.urdf",
            "--out",
            "slider.csv",
            "--camera",
            "gaussian",
            "--samples-per-joint",
            "5",
            "--test-samples",
            "0",
            "--range-fraction",
            "1",
        ],
    );
    assert!(ok, "{stderr}");
    // Five configurations commanded, the plate seen at one (see `common::SLIDER_URDF`).
    assert!(
        stdout.contains(
            "ends plate, stereo camera, image noise 0.1 px, seed 1; 1 of 5 plate views measured)"
        ),
        "{stdout}"
    );
}

#[test]
fn synth_home_holds_the_other_joints_where_it_says() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = crate::common::head_urdf();
    let (ok, _, stderr) = crate::common::run_rig(
        dir.path(),
        &[
            "synth",
            "--urdf",
            &urdf,
            "--out",
            "h.csv",
            "--home",
            "tilt=20deg,pan=-10deg",
        ],
    );
    assert!(ok, "{stderr}");
    let robot = crate::common::robot("iis_head");
    let data =
        rig::measure::measurement::MeasurementSet::read_csv(&dir.path().join("h.csv"), &robot)
            .unwrap();
    let (pan, tilt) = (2, 3);
    for s in &data.samples {
        match s.group {
            // Joints swept after the tilt hold the home's pan and tilt.
            rig::measure::measurement::Group::Joint(m) if m > tilt => {
                assert!((s.q[pan] + 10f64.to_radians()).abs() < 1e-12, "{:?}", s.q);
                assert!((s.q[tilt] - 20f64.to_radians()).abs() < 1e-12, "{:?}", s.q);
            }
            _ => {}
        }
    }
    // Outside the limits, or not a joint: refused, naming it.
    for (home, words) in [
        (
            "tilt=60deg",
            "--home: joint 'tilt': 60deg is outside its limits",
        ),
        ("tlt=6deg", "--home: 'tlt' is not a movable joint"),
    ] {
        let (ok, _, stderr) = crate::common::run_rig(
            dir.path(),
            &["synth", "--urdf", &urdf, "--out", "x.csv", "--home", home],
        );
        assert!(!ok && stderr.contains(words), "{home}: {stderr}");
        assert!(!dir.path().join("x.csv").exists());
    }
}

/// `rig identify --target`: a reflector the URDF lacks, named as the file's `end`, identified
/// from the plain URDF. The offset is a starting guess: with none, or a wrong one, the errors
/// against the test points and the truth are those from the nominal URDF `rig synth` wrote with
/// the target as a link (every printed line of them identical); a target left out is named with
/// the fix, and an unnamed one refused.
#[test]
fn identify_takes_the_targets_the_urdf_lacks() {
    let dir = tempfile::tempdir().unwrap();
    let arm = synth_arm(dir.path());
    let run = |urdf: &str, extra: &[&str]| {
        let mut args = vec![
            "identify",
            "--urdf",
            urdf,
            "--data",
            "arm.csv",
            "--method",
            "refined",
            "--truth",
            "arm_true.urdf",
        ];
        args.extend_from_slice(extra);
        let (ok, stdout, stderr) = common::run_rig(dir.path(), &args);
        assert!(ok, "{stderr}");
        stdout.replace(urdf, "URDF")
    };
    let with_link = run("arm_nominal.urdf", &[]);
    let positions = |text: &str| -> Vec<String> {
        (text.lines())
            .filter(|l| l.contains("mean") && l.contains("RMS"))
            .map(String::from)
            .collect()
    };
    for guess in ["smr=tool0", "smr=tool0,0,10,0", "smr=tool0,20,-5,7"] {
        let text = run(&arm, &["--target", guess]);
        assert_eq!(positions(&text), positions(&with_link), "{guess}");
        assert!(!positions(&text).is_empty());
    }
    let (ok, _, stderr) = common::run_rig(
        dir.path(),
        &["identify", "--urdf", &arm, "--data", "arm.csv"],
    );
    assert!(!ok);
    assert!(
        stderr.contains("end 'smr' is not a link of 'arm6': a target the URDF lacks")
            && stderr.contains("--target smr=LINK[,X,Y,Z]"),
        "{stderr}"
    );
    let (ok, _, stderr) = common::run_rig(
        dir.path(),
        &[
            "identify",
            "--urdf",
            &arm,
            "--data",
            "arm.csv",
            "--target",
            "tool0,0,10,0",
        ],
    );
    assert!(!ok);
    assert!(
        stderr.contains("--target tool0,0,10,0: name it as the measurement file's end column does"),
        "{stderr}"
    );
}

/// `rig identify --noise-mm` / `--tracker`: real data without covariance columns weighted by the
/// instrument's noise model, so that χ² means something. Points drawn at 5 µm per coordinate
/// and identified with `--noise-mm 0.005` give χ²/dof within 4 standard deviations of 1 (333
/// degrees of freedom: ±0.31); a file with its own covariances and a malformed --tracker are
/// refused.
#[test]
fn identify_weighs_real_data_by_the_instruments_noise() {
    let dir = tempfile::tempdir().unwrap();
    synth_arm(dir.path());
    let text = std::fs::read_to_string(dir.path().join("arm.csv")).unwrap();
    std::fs::write(dir.path().join("plain.csv"), without_columns(&text, "cov_")).unwrap();
    let identify = |data: &str, extra: &[&str]| {
        let mut args = vec![
            "identify",
            "--urdf",
            "arm_nominal.urdf",
            "--data",
            data,
            "--method",
            "refined",
        ];
        args.extend_from_slice(extra);
        common::run_rig(dir.path(), &args)
    };
    let (ok, stdout, stderr) = identify("plain.csv", &["--noise-mm", "0.005", "--out", "out"]);
    assert!(ok, "{stderr}");
    // The residuals: every measured point once; the calibration points' RMS that of 5 µm per
    // coordinate less what 27 parameters absorb of 360 (8.3 µm, within 10 %), the model.json
    // and printed figure the same; the held-out rows' RMS the test error printed.
    let residuals = std::fs::read_to_string(dir.path().join("out/residuals.csv")).unwrap();
    let rows: Vec<Vec<String>> = (residuals.lines().skip(1))
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), text.lines().count() - 1);
    let rms = |held: &str| {
        let d: Vec<f64> = (rows.iter().filter(|r| r[8] == held))
            .map(|r| r[7].parse::<f64>().unwrap())
            .collect();
        (d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt()
    };
    let fit = rms("false");
    let expected = 5e-3 * 3f64.sqrt() * (333.0f64 / 360.0).sqrt();
    assert!(
        (fit / expected - 1.0).abs() < 0.1,
        "{fit} mm against {expected}"
    );
    assert!(
        stdout.contains(&format!(
            "fit residuals: RMS {fit:.4} mm over 120 calibration points"
        )),
        "{stdout}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/model.json")).unwrap())
            .unwrap();
    assert!((json["residuals"]["fit_rms_mm"].as_f64().unwrap() - fit).abs() < 1e-12);
    let test_rms = format!("RMS    {:.4} mm", rms("true"));
    assert!(stdout.contains(&test_rms), "{test_rms} in {stdout}");
    let per_dof = chi2_per_dof(&stdout);
    assert!((per_dof - 1.0).abs() < 0.31, "{stdout}");
    assert!(
        stdout.contains("weighted by the point covariances"),
        "{stdout}"
    );
    let (ok, _, stderr) = identify("arm.csv", &["--noise-mm", "0.005"]);
    assert!(!ok);
    assert!(
        stderr.contains("arm.csv line 2: the file states its own covariances"),
        "{stderr}"
    );
    let (ok, _, stderr) = identify("plain.csv", &["--tracker", "5,1"]);
    assert!(!ok);
    assert!(
        stderr.contains("--tracker 5,1: give UM,PPM,URAD"),
        "{stderr}"
    );
}

/// The χ² per degree of freedom `rig identify` printed in `stdout`.
fn chi2_per_dof(stdout: &str) -> f64 {
    (stdout
        .split(" per dof")
        .next()
        .unwrap()
        .rsplit('(')
        .next()
        .unwrap())
    .trim()
    .parse()
    .unwrap()
}

/// A measurement file's `text` without the columns whose headers start with `prefix`.
fn without_columns(text: &str, prefix: &str) -> String {
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !header[i].starts_with(prefix))
        .collect();
    (text.lines())
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&i| f[i]).collect::<Vec<_>>().join(",") + "\n"
        })
        .collect()
}

/// `rig identify --camera-noise-px`: plates measured by the stereo camera at 0.1 px, their
/// covariance columns removed, weighed by the camera's own model of a plate's pose: χ²/dof
/// within 4 standard deviations of 1 (670 degrees of freedom: ±0.22); a file without the
/// plates' orientations is refused, naming them.
#[test]
fn identify_weighs_plates_by_the_cameras_noise() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = head_urdf();
    let synth = [
        "synth",
        "--urdf",
        &urdf,
        "--out",
        "head.csv",
        "--camera",
        "gaussian",
        "--noise-px",
        "0.1",
        "--meshes",
        "ignore",
    ];
    let (ok, _, stderr) = common::run_rig(dir.path(), &synth);
    assert!(ok, "{stderr}");
    let text = std::fs::read_to_string(dir.path().join("head.csv")).unwrap();
    std::fs::write(dir.path().join("plain.csv"), without_columns(&text, "cov_")).unwrap();
    let flags = ["--method", "refined", "--camera-noise-px", "0.1"];
    let (ok, stdout, stderr) = identify(dir.path(), "plain.csv", &flags);
    assert!(ok, "{stderr}");
    let per_dof = chi2_per_dof(&stdout);
    assert!((per_dof - 1.0).abs() < 0.22, "{stdout}");
    let plain = without_columns(&without_columns(&text, "cov_"), "q");
    std::fs::write(dir.path().join("points.csv"), plain).unwrap();
    let (ok, _, stderr) = identify(dir.path(), "points.csv", &["--camera-noise-px", "-1"]);
    assert!(
        !ok && stderr
            .contains("--camera-noise-px -1: give a standard deviation from 1e-6 to 100 px"),
        "{stderr}"
    );
    let (ok, _, stderr) = identify(dir.path(), "points.csv", &flags);
    assert!(
        !ok && stderr.contains(
            "points.csv line 2: --camera-noise-px needs the plate's orientation (qw, qx, qy, qz)"
        ),
        "{stderr}"
    );
}

/// `rig synth` of the shipped arm into `dir/arm.csv`: a reflector `smr` on `tool0` 10 mm off
/// its axis, points at 5 µm per coordinate (with the nominal and true URDFs beside it); returns
/// the arm's URDF path.
fn synth_arm(dir: &Path) -> String {
    let arm = common::crate_path("urdf/arm6.urdf").display().to_string();
    let (ok, _, stderr) = common::run_rig(
        dir,
        &[
            "synth",
            "--urdf",
            &arm,
            "--target",
            "smr=tool0,0,10,0",
            "--camera",
            "none",
            "--noise-mm",
            "0.005",
            "--out",
            "arm.csv",
        ],
    );
    assert!(ok, "{stderr}");
    arm
}

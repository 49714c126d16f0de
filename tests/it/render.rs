//! `rig render`: the pictures of what the camera sees in a trial, with every disk's fate marked,
//! against the run's own tally of lost views.

use crate::common;

/// The head with the pan swung to ±80° (beyond what the cameras see at the extremes), a short
/// plan and one trial.
fn wide_pan() -> String {
    format!(
        r#"robot = "{}"
name = "wide"
trials = 1
[camera]
noise_px = 0.1
[plan]
samples_per_joint = 4
test_configurations = 3
[plan.joints.pan]
range_deg = 80
"#,
        common::crate_path("urdf/iis_head.urdf").display()
    )
}

/// The RGB colour of pixel `(u, v)` of the PNG at `path`.
fn pixel(path: &std::path::Path, u: f64, v: f64) -> [u8; 3] {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let i = 3 * (v.round() as usize * info.width as usize + u.round() as usize);
    [buf[i], buf[i + 1], buf[i + 2]]
}

#[test]
fn render_draws_every_command_and_marks_each_disk_as_the_run_measured_it() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("wide.toml"), wide_pan()).unwrap();
    let (ok, stdout, stderr) =
        common::run_rig(dir.path(), &["render", "wide.toml", "--out", "pictures"]);
    assert!(ok, "{stderr}");
    let out = dir.path().join("pictures");
    let commands = 6 * 4 + 3;
    for k in 0..commands {
        for cam in ["left", "right"] {
            assert!(
                out.join(format!("cmd{k:03}_{cam}.png")).exists(),
                "{k} {cam}"
            );
        }
    }
    let csv = std::fs::read_to_string(out.join("disks.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), commands * 2 * 9);
    // The run itself loses the same plate views, for the same cause.
    let (_, summary) = common::run_and_summarise(&common::scenario(&wide_pan(), "wide.toml"), 1);
    let lost: usize = summary.points[0].lost_views.iter().map(|l| l.views).sum();
    assert!(lost > 0, "the wide pan loses views");
    assert!(
        summary.points[0]
            .lost_views
            .iter()
            .all(|l| l.group == "pan" || l.group == "test")
    );
    assert!(
        stdout.contains(&format!(
            "{} of {} plate views measured",
            summary.points[0].views_measured, summary.points[0].views_commanded
        )),
        "{stdout}"
    );
    // A measured disk's detected position carries the green +; a disk lost as too oblique
    // carries the orange x at its image centre (the measured image positions are not drawn
    // for it, but the left image of a disk lost in the right camera still has a position).
    let measured = rows.iter().find(|r| r[5] == "measured").unwrap();
    let (cmd, u, v): (usize, f64, f64) = (
        measured[0].parse().unwrap(),
        measured[6].parse().unwrap(),
        measured[7].parse().unwrap(),
    );
    let green = pixel(&out.join(format!("cmd{cmd:03}_left.png")), u, v);
    assert_eq!(green, [40, 220, 40], "measured disk at ({u}, {v})");
    let oblique = rows
        .iter()
        .filter(|r| r[5].starts_with("too oblique"))
        .count();
    assert!(oblique > 0);
}

#[test]
fn render_refuses_a_scenario_without_a_camera_and_a_trial_it_does_not_have() {
    let dir = tempfile::tempdir().unwrap();
    let tracker = common::crate_path("scenarios/arm6_tracker.toml");
    let (ok, _, stderr) = common::run_rig(
        dir.path(),
        &["render", &tracker.display().to_string(), "--out", "p"],
    );
    assert!(!ok);
    assert!(stderr.contains("laser tracker"), "{stderr}");
    std::fs::write(dir.path().join("wide.toml"), wide_pan()).unwrap();
    let (ok, _, stderr) = common::run_rig(
        dir.path(),
        &["render", "wide.toml", "--trial", "3", "--out", "p"],
    );
    assert!(!ok);
    assert!(stderr.contains("trial 3 does not exist"), "{stderr}");
    assert!(!dir.path().join("p").exists(), "nothing written");
    // Too large an image to draw.
    let huge = wide_pan().replace("[camera]\n", "[camera]\nimage_px = [5000, 5000]\n");
    std::fs::write(dir.path().join("huge.toml"), huge).unwrap();
    let (ok, _, stderr) = common::run_rig(dir.path(), &["render", "huge.toml", "--out", "p"]);
    assert!(!ok);
    assert!(
        stderr.contains("camera.image_px") && stderr.contains("4096"),
        "{stderr}"
    );
    // A scenario's report is not replaced by pictures.
    let narrow = wide_pan().replace("range_deg = 80", "range_deg = 45");
    std::fs::write(dir.path().join("wide.toml"), narrow).unwrap();
    let (ok, _, stderr) = common::run_rig(dir.path(), &["scenario", "wide.toml", "--out", "r"]);
    assert!(ok, "{stderr}");
    let (ok, _, stderr) = common::run_rig(dir.path(), &["render", "wide.toml", "--out", "r"]);
    assert!(!ok);
    assert!(stderr.contains("report of rig scenario"), "{stderr}");
    assert!(dir.path().join("r/summary.json").exists());
}

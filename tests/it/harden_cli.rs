//! The command line refuses bad input without losing, replacing or half-writing a file: each
//! case asserts the exit code, that the message names the culprit, and what is left on disk.

use std::path::{Path, PathBuf};
use std::process::Stdio;

use crate::common::{self, head_urdf};

/// A quick scenario: the head, pure kinematics, point noise, two trials.
fn quick_scenario(extra_top: &str, extra_tables: &str) -> String {
    format!(
        "{extra_top}robot = \"{}\"\ntrials = 2\n[nongeometric]\npreset = \"kinematic\"\n[camera]\nmodel = \"points\"\n{extra_tables}",
        head_urdf()
    )
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    n.sort();
    n
}

/// The arguments `<command> --urdf <urdf>` followed by `rest`.
fn on_urdf<'a>(command: &'a str, urdf: &'a str, rest: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![command, "--urdf", urdf];
    args.extend_from_slice(rest);
    args
}

fn fails_naming(dir: &Path, args: &[&str], culprits: &[&str]) -> String {
    let (ok, stdout, stderr) = common::run_rig(dir, args);
    assert!(!ok, "{args:?} accepted: {stdout}");
    assert!(
        stderr.starts_with("error: ") && !stderr.contains("panicked"),
        "{args:?}: {stderr}"
    );
    for c in culprits {
        assert!(stderr.contains(c), "{args:?}: '{c}' not named in: {stderr}");
    }
    stderr
}

#[test]
fn scenario_names_stay_inside_results() {
    let root = tempfile::tempdir().unwrap();
    let cwd = root.path().join("a").join("b");
    std::fs::create_dir_all(&cwd).unwrap();
    let outside = root.path().join("victim");
    std::fs::create_dir(&outside).unwrap();
    std::fs::write(outside.join("thesis.tex"), "years of work").unwrap();
    let absolute = format!("name = \"{}\"\n", outside.display());
    for top in [
        "name = \"../../victim\"\n",
        "name = \"\"\n",
        absolute.as_str(),
        "name = \".\"\n",
    ] {
        std::fs::write(cwd.join("s.toml"), quick_scenario(top, "")).unwrap();
        fails_naming(&cwd, &["scenario", "s.toml"], &["s.toml", "name"]);
        assert_eq!(names(&cwd), ["s.toml"], "nothing written for {top}");
        assert_eq!(names(&outside), ["thesis.tex"]);
    }
    // A file whose stem is not a plain word needs a name.
    std::fs::write(cwd.join("my run.toml"), quick_scenario("", "")).unwrap();
    fails_naming(&cwd, &["scenario", "my run.toml"], &["my run.toml", "name"]);
    assert_eq!(names(&cwd), ["my run.toml", "s.toml"]);
}

#[test]
fn the_report_directory_replaces_only_a_report() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("s.toml"), quick_scenario("", "")).unwrap();
    std::fs::write(d.join("notes.txt"), "mine").unwrap();
    std::fs::create_dir(d.join("mine")).unwrap();
    std::fs::write(d.join("mine").join("a.csv"), "1,2").unwrap();
    for out in ["notes.txt", "mine", ".", "/", ".."] {
        fails_naming(
            d,
            &["scenario", "s.toml", "--out", out],
            &[out, "not", "--out"],
        );
        assert_eq!(names(d), ["mine", "notes.txt", "s.toml"], "--out {out}");
    }
    assert_eq!(
        std::fs::read_to_string(d.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_eq!(names(&d.join("mine")), ["a.csv"]);
    // An empty directory takes a report, and a report is replaced by the next one.
    std::fs::create_dir(d.join("r")).unwrap();
    for _ in 0..2 {
        let (ok, _, stderr) = common::run_rig(d, &["scenario", "s.toml", "--out", "r"]);
        assert!(ok, "{stderr}");
    }
    assert!(d.join("r").join(rig::report::output::MANIFEST).is_file());
    assert_eq!(
        names(d),
        ["mine", "notes.txt", "r", "s.toml"],
        "no leftovers"
    );
    // design and design's default folder follow the same rule.
    fails_naming(
        d,
        &["design", "s.toml", "--out", "mine"],
        &["mine", "not a report"],
    );
    assert_eq!(names(&d.join("mine")), ["a.csv"]);
}

#[test]
fn huge_counts_are_refused_with_their_limit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (top, tables, key) in [
        ("trials = 18446744073709551615\n", "", "trials"),
        ("trials = 1000000000000\n", "", "trials"),
        (
            "",
            "[plan]\nsamples_per_joint = 1000000000\n",
            "plan.samples_per_joint",
        ),
        (
            "",
            "[plan]\ntest_configurations = 1000000000\n",
            "plan.test_configurations",
        ),
    ] {
        let text = quick_scenario("", tables).replace("trials = 2\n", top);
        let text = if top.is_empty() {
            quick_scenario("", tables)
        } else {
            text
        };
        std::fs::write(d.join("s.toml"), text).unwrap();
        fails_naming(d, &["scenario", "s.toml"], &["s.toml", key]);
        fails_naming(d, &["design", "s.toml"], &["s.toml", key]);
    }
    std::fs::write(d.join("s.toml"), quick_scenario("", "")).unwrap();
    let urdf = head_urdf();
    for (args, culprit) in [
        (
            on_urdf(
                "synth",
                &urdf,
                &["--out", "x.csv", "--samples-per-joint", "1000000000"],
            ),
            "--samples-per-joint",
        ),
        (
            on_urdf("synth", &urdf, &["--out", "x.csv", "--test-samples", "1e9"]),
            "--test-samples",
        ),
        (
            vec!["scenario", "s.toml", "--threads", "100000"],
            "--threads",
        ),
        (
            vec![
                "design",
                "s.toml",
                "--target-mm",
                "0.1",
                "--confirm",
                "18446744073709551615",
            ],
            "--confirm",
        ),
    ] {
        fails_naming(d, &args, &[culprit]);
    }
    assert_eq!(names(d), ["s.toml"]);
}

/// Runs the binary with stdout connected to `stdout`; returns (exit code, stderr).
fn run_with_stdout(dir: &Path, args: &[&str], stdout: Stdio) -> (Option<i32>, String) {
    let out = common::rig_command(dir, args)
        .stdout(stdout)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_closed_stdout_ends_quietly_and_a_full_one_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = head_urdf();
    let (ok, _, stderr) =
        common::run_rig(dir.path(), &["synth", "--urdf", &urdf, "--out", "h.csv"]);
    assert!(ok, "{stderr}");
    let args = ["identify", "--urdf", &urdf, "--data", "h.csv"];
    // A pipe whose reader has gone.
    let mut child = common::rig_command(dir.path(), &args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A full device.
    if Path::new("/dev/full").exists() {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let (code, stderr) = run_with_stdout(dir.path(), &args, Stdio::from(full));
        assert_eq!(code, Some(1), "{stderr}");
        assert!(
            stderr.contains("cannot write to standard output") && !stderr.contains("panicked"),
            "{stderr}"
        );
    }
}

#[test]
fn moves_are_bounded_and_commands_stay_within_the_limits() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let urdf = head_urdf();
    // Every joint's velocity limit 1e-9 (rad/s or m/s).
    let text = std::fs::read_to_string(&urdf).unwrap();
    let mut parts = text.split("velocity=\"");
    let mut slow = parts.next().unwrap().to_string();
    for part in parts {
        let (_, rest) = part.split_once('"').unwrap();
        slow.push_str(&format!("velocity=\"1e-9\"{rest}"));
    }
    assert_eq!(slow.matches("1e-9").count(), 6);
    std::fs::write(d.join("slow.urdf"), slow).unwrap();
    let start = std::time::Instant::now();
    let e = fails_naming(
        d,
        &["sim", "--urdf", "slow.urdf", "--q", "pan=10deg"],
        &["joint 'pan'", "velocity limit"],
    );
    assert!(e.contains("at most 600 s"), "{e}");
    assert!(start.elapsed().as_secs() < 60, "a bounded move ends");
    fails_naming(
        d,
        &on_urdf("sim", &urdf, &["--q", "table_x=1e9mm"]),
        &["joint 'table_x'", "outside its limits [-150mm, 150mm]"],
    );
    fails_naming(
        d,
        &on_urdf("sim", &urdf, &["--q", "pan=10deg,tilt=1deg,pan=2deg"]),
        &["joint 'pan' is given twice"],
    );
    fails_naming(
        d,
        &on_urdf("sim", &urdf, &["--q", "pan=0", "--backlash-deg", "180"]),
        &["--backlash-deg", "from 0 to 5.72958", "got 180"],
    );
    // The library refuses a command outside the limits too.
    let head = common::robot("iis_head");
    let mut phys = rig::physics::PhysicalRobot::new(
        &head,
        &rig::truth::nongeometric::NonGeometric::ideal(),
        rig::physics::SimSettings::default(),
    )
    .unwrap();
    let mut q = head.home();
    q[2] = 4.0;
    let e = phys.move_to(&q).unwrap_err().to_string();
    assert!(
        e.contains("joint 'pan'") && e.contains("outside its limits"),
        "{e}"
    );
}

#[test]
fn numbers_that_are_not_finite_or_not_representable_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let urdf = head_urdf();
    for (flag, value) in [
        ("--noise-mm", "1e300"),
        ("--noise-mm", "1e-400"),
        ("--noise-mm", "nan"),
        ("--origin-mm", "inf"),
        ("--range-fraction", "-0"),
        ("--noise-px", "1e400"),
    ] {
        fails_naming(
            d,
            &[
                "synth", "--urdf", &urdf, "--out", "x.csv", "--camera", "gaussian", flag, value,
            ],
            &[],
        );
    }
    fails_naming(
        d,
        &on_urdf("sim", &urdf, &["--q", "pan=nan"]),
        &["joint 'pan'", "not finite"],
    );
    fails_naming(
        d,
        &on_urdf("sim", &urdf, &["--q", "pan=1e-400deg"]),
        &["joint 'pan'", "too small"],
    );
    for (text, key) in [
        (
            quick_scenario("", "noise_px = 1e-400\n"),
            "camera.noise_px: line 7: 1e-400 is too small",
        ),
        (
            quick_scenario("", "[truth]\norigin_mm = 1e308\n"),
            "truth.origin_mm",
        ),
        (
            quick_scenario("", "[truth]\naxis_deg = nan\n"),
            "truth.axis_deg",
        ),
        (
            quick_scenario("", "").replace(
                "preset = \"kinematic\"",
                "preset = \"ideal\"\ngravity_m_per_s2 = -inf",
            ),
            "nongeometric.gravity_m_per_s2",
        ),
    ] {
        std::fs::write(d.join("s.toml"), text).unwrap();
        fails_naming(d, &["scenario", "s.toml"], &["s.toml", key]);
    }
    assert_eq!(names(d), ["s.toml"]);
}

#[test]
fn every_command_writes_all_its_files_or_none() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let urdf = head_urdf();
    // synth: the true URDF's place is taken by a folder: no CSV either.
    std::fs::create_dir(d.join("h_true.urdf")).unwrap();
    fails_naming(
        d,
        &["synth", "--urdf", &urdf, "--out", "h.csv"],
        &["h_true.urdf", "directory"],
    );
    assert_eq!(names(d), ["h_true.urdf"]);
    std::fs::remove_dir(d.join("h_true.urdf")).unwrap();
    let (ok, _, stderr) = common::run_rig(d, &["synth", "--urdf", &urdf, "--out", "h.csv"]);
    assert!(ok, "{stderr}");
    // The usual permissions: those of a file the test writes itself.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::write(d.join("probe"), "x").unwrap();
        let mode = |p: PathBuf| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        let usual = mode(d.join("probe"));
        assert_eq!(mode(d.join("h.csv")), usual);
        assert_eq!(mode(d.join("h_true.urdf")), usual);
        std::fs::remove_file(d.join("probe")).unwrap();
    }
    // identify: model.json cannot be written, so calibrated.urdf is not written either.
    std::fs::create_dir_all(d.join("out").join("model.json")).unwrap();
    fails_naming(
        d,
        &[
            "identify", "--urdf", &urdf, "--data", "h.csv", "--out", "out",
        ],
        &["model.json", "directory"],
    );
    assert_eq!(names(&d.join("out")), ["model.json"]);
    // --out naming a file is refused.
    fails_naming(
        d,
        &[
            "identify", "--urdf", &urdf, "--data", "h.csv", "--out", "h.csv",
        ],
        &["--out h.csv", "not a directory"],
    );
    assert_eq!(names(d), ["h.csv", "h_true.urdf", "out"]);
}

#[test]
fn design_writes_its_folder_whole_and_checks_its_flags() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("s.toml"),
        quick_scenario("", "[plan]\nsamples_per_joint = 6\n"),
    )
    .unwrap();
    let (ok, _, stderr) = common::run_rig(
        d,
        &["design", "s.toml", "--target-mm", "0.5", "--out", "des"],
    );
    assert!(ok, "{stderr}");
    assert!(d.join("des").join("plan.csv").is_file());
    // A rerun without a target leaves no stale plan behind.
    let (ok, _, stderr) = common::run_rig(d, &["design", "s.toml", "--out", "des"]);
    assert!(ok, "{stderr}");
    assert!(
        !d.join("des").join("plan.csv").exists() && d.join("des").join("design.json").is_file()
    );
    fails_naming(d, &["design", "s.toml", "--confirm", "5"], &["--target-mm"]);
    fails_naming(
        d,
        &["design", "s.toml", "--target-mm", "-1"],
        &["--target-mm must be a positive number"],
    );
    // A camera key is checked even when the model does not use it, and vice versa.
    let text = quick_scenario("", "point_noise_mm = -1\n")
        .replace("model = \"points\"\n", "model = \"gaussian\"\n");
    std::fs::write(d.join("s.toml"), text).unwrap();
    fails_naming(
        d,
        &["design", "s.toml"],
        &["s.toml", "camera.point_noise_mm"],
    );
    fails_naming(
        d,
        &["scenario", "s.toml"],
        &["s.toml", "camera.point_noise_mm"],
    );
}

#[test]
fn a_run_in_which_no_trial_succeeds_fails_with_the_true_cause() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = quick_scenario("", "image_px = [16, 16]\n")
        .replace("model = \"points\"\n", "model = \"gaussian\"\n");
    std::fs::write(d.join("s.toml"), text).unwrap();
    let e = fails_naming(
        d,
        &["scenario", "s.toml"],
        &[
            "method 'point' succeeded in no trial",
            "outside the image",
            "no report written",
        ],
    );
    assert!(
        e.contains("plate_left: 0 of ") && e.contains("plate_right: 0 of "),
        "{e}"
    );
    assert_eq!(names(d), ["s.toml"], "no results/ written");
}

#[test]
fn a_robot_without_movable_joints_is_refused_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("rock.urdf"),
        r#"<robot name="rock"><link name="a"/><link name="b"/>
        <joint name="glue" type="fixed"><parent link="a"/><child link="b"/></joint></robot>"#,
    )
    .unwrap();
    let scenario = quick_scenario("", "").replace(&head_urdf(), "rock.urdf");
    std::fs::write(d.join("s.toml"), scenario).unwrap();
    std::fs::write(
        d.join("data.csv"),
        "group,sample,end,x,y,z\ntest,0,b,0,0,0\n",
    )
    .unwrap();
    for args in [
        vec!["synth", "--urdf", "rock.urdf", "--out", "x.csv"],
        vec!["scenario", "s.toml"],
        vec!["design", "s.toml"],
        vec!["sim", "--urdf", "rock.urdf", "--q", ""],
        vec!["identify", "--urdf", "rock.urdf", "--data", "data.csv"],
    ] {
        fails_naming(d, &args, &["rock", "no movable joint"]);
    }
    assert_eq!(names(d), ["data.csv", "rock.urdf", "s.toml"]);
}

#[test]
fn synth_says_once_that_meshes_are_not_used_and_refuses_a_plate_never_seen() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let head = std::fs::read_to_string(head_urdf()).unwrap();
    let at = head.find("<link name=\"base_link\">").unwrap();
    let close = at + head[at..].find("</link>").unwrap();
    let mesh =
        "<visual><geometry><mesh filename=\"package://nowhere/base.stl\"/></geometry></visual>";
    let wall = "<collision><origin xyz=\"0.4 0 0\"/><geometry><box size=\"0.01 20 20\"/></geometry></collision>";
    std::fs::write(
        d.join("mesh.urdf"),
        format!("{}{mesh}{}", &head[..close], &head[close..]),
    )
    .unwrap();
    std::fs::write(
        d.join("walled.urdf"),
        format!("{}{wall}{}", &head[..close], &head[close..]),
    )
    .unwrap();
    let (ok, _, stderr) = common::run_rig(d, &["synth", "--urdf", "mesh.urdf", "--out", "m.csv"]);
    assert!(ok, "{stderr}");
    assert_eq!(
        stderr
            .matches("note: mesh.urdf: 1 mesh shape is kept")
            .count(),
        1,
        "{stderr}"
    );
    assert!(
        stderr.contains("not used for physics or occlusion"),
        "{stderr}"
    );
    // A wall in front of the plates: every view is hidden, so there is no data to write.
    fails_naming(
        d,
        &[
            "synth",
            "--urdf",
            "walled.urdf",
            "--out",
            "w.csv",
            "--camera",
            "gaussian",
        ],
        &["plate_left: 0 of 139 views measured", "hidden by base_link"],
    );
    assert_eq!(
        names(d),
        ["m.csv", "m_true.urdf", "mesh.urdf", "walled.urdf"]
    );
}

/// Found by the fuzz suite at scale 100: each wrote a file the rig could not read back.
#[test]
fn fuzz_findings_stay_fixed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A joint name TOML cannot take bare: plan.toml quotes it and reads back.
    let head = std::fs::read_to_string(head_urdf())
        .unwrap()
        .replace("\"verge_left\"", "\"état\"");
    std::fs::write(d.join("robot.urdf"), head).unwrap();
    let scenario = quick_scenario("", "").replace(&head_urdf(), "robot.urdf");
    std::fs::write(d.join("s.toml"), scenario).unwrap();
    let (ok, _, stderr) = common::run_rig(
        d,
        &["design", "s.toml", "--target-mm", "0.5", "--out", "des"],
    );
    assert!(ok, "{stderr}");
    let plan: toml::Table = std::fs::read_to_string(d.join("des").join("plan.toml"))
        .unwrap()
        .parse()
        .expect("plan.toml is TOML");
    let joints = plan["plan"]["joints"].as_table().unwrap();
    assert!(joints["état"].get("range_deg").is_some(), "{joints:?}");
    // Image noise so small that its covariances underflow the file format, and a camera pair a
    // hair apart, are refused where they are given.
    let urdf = head_urdf();
    fails_naming(
        d,
        &[
            "synth",
            "--urdf",
            &urdf,
            "--out",
            "x.csv",
            "--camera",
            "gaussian",
            "--noise-px",
            "1e-9",
        ],
        &["image noise must be 0 or a number from 1e-6 to 100 px"],
    );
    for (tables, key) in [
        ("noise_px = 1e-9\n", "camera.noise_px"),
        ("baseline_mm = 1e-300\n", "camera.baseline_mm"),
    ] {
        let text =
            quick_scenario("", tables).replace("model = \"points\"\n", "model = \"gaussian\"\n");
        std::fs::write(d.join("s.toml"), text).unwrap();
        fails_naming(d, &["scenario", "s.toml"], &["s.toml", key]);
    }
    assert!(!d.join("x.csv").exists() && !d.join("results").exists());
}

/// Found by the fuzz suite at scale 100: servos too soft to hold the robot up rang for
/// thousands of steps per configuration (16 s for one trial) before anything was reported.
#[test]
fn servos_too_soft_to_hold_the_robot_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = quick_scenario("", "").replace(
        "preset = \"kinematic\"",
        "preset = \"ideal\"\nstiffness_nm_per_rad = 0.5",
    );
    std::fs::write(d.join("s.toml"), text).unwrap();
    let start = std::time::Instant::now();
    fails_naming(
        d,
        &["scenario", "s.toml"],
        &[
            "s.toml",
            "[nongeometric]",
            "joint 'tilt'",
            "would deflect it by 0.51",
            "stiffen the servo",
        ],
    );
    assert!(start.elapsed().as_secs() < 10, "refused before simulating");
    assert_eq!(names(d), ["s.toml"]);
}

//! Issue 23, the inputs: every file a command reads is checked like user input (a FIFO, a device,
//! a file too large or with a line too long is refused at once, naming the file and the line),
//! every message is one line with the values it echoes escaped and shown with every digit that
//! matters, every documented range is checked before the run, and an external command's program
//! is found on `PATH`.

use std::path::Path;
use std::time::Duration;

use crate::common::{self, head_urdf, rig_bounded};

/// Time a refusal may take: far more than any of these needs, far less than a hang.
const PROMPT: Duration = Duration::from_secs(20);
/// Memory a refusal may take (MiB of address space).
const MEMORY_MIB: u64 = 2048;

/// A quick scenario of the head: pure kinematics, point noise, two trials; `extra` appended.
fn quick(extra: &str) -> String {
    format!(
        "robot = \"{}\"\ntrials = 2\n[nongeometric]\npreset = \"kinematic\"\n[camera]\nmodel = \"points\"\n{extra}",
        head_urdf()
    )
}

/// Makes a FIFO at `path`.
fn mkfifo(path: &Path) {
    let ok = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("mkfifo runs")
        .success();
    assert!(ok, "mkfifo {}", path.display());
}

/// Runs the binary bounded in time and memory and asserts a prompt refusal: exit 1, one line on
/// stderr, naming every one of `culprits`. Returns that line.
#[track_caller]
fn refused(dir: &Path, args: &[&str], culprits: &[&str]) -> String {
    let run = rig_bounded(dir, args, PROMPT, MEMORY_MIB);
    assert!(!run.timed_out, "{args:?} blocked: {}", run.stderr);
    assert_eq!(run.code, Some(1), "{args:?}: {}", run.stderr);
    one_line(&run.stderr, culprits)
}

/// Asserts that `stderr` is one line starting `error: `, without a raw control character,
/// naming every one of `culprits`; returns it without its line break.
#[track_caller]
fn one_line(stderr: &str, culprits: &[&str]) -> String {
    assert!(
        stderr.starts_with("error: ") && stderr.ends_with('\n'),
        "{stderr:?}"
    );
    let line = &stderr[..stderr.len() - 1];
    assert!(
        !line.chars().any(char::is_control),
        "one line, no control character: {stderr:?}"
    );
    for c in culprits {
        assert!(line.contains(c), "'{c}' not named in: {line}");
    }
    line.to_string()
}

/// A measurement file of the head written by `rig synth` into `dir` as `name`.
fn synth_csv(dir: &Path, name: &str) {
    let (ok, _, stderr) = common::run_rig(dir, &["synth", "--urdf", &head_urdf(), "--out", name]);
    assert!(ok, "{stderr}");
}

// ---- Files that are not regular, or too large ----------------------------------------------

#[test]
fn a_fifo_is_refused_at_once_whatever_reads_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    mkfifo(&d.join("fifo"));
    synth_csv(d, "h.csv");
    let urdf = head_urdf();
    std::fs::write(d.join("q.toml"), quick("")).unwrap();
    std::fs::write(
        d.join("r.toml"),
        quick("").replace(&urdf, &d.join("fifo").display().to_string()),
    )
    .unwrap();
    let shard = ["scenario", "q.toml", "--shard", "0/1", "--out", "sh"];
    let (ok, _, stderr) = common::run_rig(d, &shard);
    assert!(ok, "{stderr}");
    let fifo = "fifo: cannot read: it is a FIFO (named pipe), not a regular file";
    for args in [
        vec!["identify", "--urdf", &urdf, "--data", "fifo"],
        vec!["identify", "--urdf", "fifo", "--data", "h.csv"],
        vec![
            "identify", "--urdf", &urdf, "--data", "h.csv", "--truth", "fifo",
        ],
        vec!["scenario", "fifo"],
        vec!["design", "fifo"],
        vec!["render", "fifo"],
        vec!["sim", "--urdf", "fifo", "--q", "pan=0"],
        vec!["synth", "--urdf", "fifo", "--out", "x.csv"],
    ] {
        refused(d, &args, &[fifo]);
    }
    // `rig merge --scenario` (which refused it before it was read through crate::input).
    refused(
        d,
        &["merge", "sh", "--scenario", "fifo"],
        &["fifo: ", "not a regular file"],
    );
    // The scenario's robot, named with its key.
    refused(d, &["scenario", "r.toml"], &["r.toml: robot: ", fifo]);
    // An existing --junit file that is not a regular file is refused before it is read.
    refused(
        d,
        &["scenario", "q.toml", "--junit", "fifo", "--out", "o"],
        &["fifo: is a FIFO (named pipe), not a file the rig can write: choose another --junit"],
    );
    // A FIFO as a file destination: renaming the output over it would replace it.
    refused(
        d,
        &["synth", "--urdf", &urdf, "--out", "fifo"],
        &["fifo: is a FIFO (named pipe), not a file the rig can write: choose another destination"],
    );
    assert!(!d.join("o").exists() && !d.join("x.csv").exists());
    assert!(is_fifo(&d.join("fifo")), "the FIFO was replaced");
}

fn is_fifo(path: &Path) -> bool {
    use std::os::unix::fs::FileTypeExt as _;
    std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_fifo())
}

#[test]
fn devices_and_directories_are_refused_without_reading_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_csv(d, "h.csv");
    let urdf = head_urdf();
    let zero = "/dev/zero: cannot read: it is a character device, not a regular file";
    for args in [
        vec!["identify", "--urdf", &urdf, "--data", "/dev/zero"],
        vec!["identify", "--urdf", "/dev/zero", "--data", "h.csv"],
        vec!["scenario", "/dev/zero"],
    ] {
        refused(d, &args, &[zero]);
    }
    refused(
        d,
        &["identify", "--urdf", &urdf, "--data", "."],
        &[".: cannot read: it is a directory, not a regular file"],
    );
}

#[test]
fn a_huge_file_without_line_breaks_is_refused_after_one_lines_bound() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 3 GB of zeros that take no disk (a sparse file).
    let big = std::fs::File::create(d.join("big")).unwrap();
    big.set_len(3 << 30).unwrap();
    drop(big);
    synth_csv(d, "h.csv");
    let urdf = head_urdf();
    refused(
        d,
        &["identify", "--urdf", &urdf, "--data", "big"],
        &[
            "big line 1: longer than 65536 bytes (64 KiB), the longest line a measurement file may have",
        ],
    );
    refused(
        d,
        &["identify", "--urdf", "big", "--data", "h.csv"],
        &[
            "big: cannot read: 3221225472 bytes (3 GiB), more than the 16777216 bytes (16 MiB) a URDF may have",
        ],
    );
    refused(
        d,
        &["scenario", "big"],
        &[
            "big: cannot read: 3221225472 bytes (3 GiB), more than the 1048576 bytes (1 MiB) a scenario file may have",
        ],
    );
}

#[test]
fn a_line_longer_than_its_bound_is_refused_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let robot = common::robot("iis_head");
    // A measurement file: its fourth line is 70 000 bytes long.
    synth_csv(d, "h.csv");
    let mut lines: Vec<String> = (std::fs::read_to_string(d.join("h.csv")).unwrap().lines())
        .map(String::from)
        .collect();
    lines[3] = format!("# {}", "x".repeat(70_000));
    std::fs::write(d.join("long.csv"), lines.join("\n")).unwrap();
    let Err(e) = rig::measure::measurement::MeasurementSet::read_csv(&d.join("long.csv"), &robot)
    else {
        panic!("a line of 70 000 bytes is refused");
    };
    let e = e.to_string();
    assert!(
        e.ends_with("long.csv line 4: longer than 65536 bytes (64 KiB), the longest line a measurement file may have"),
        "{e}"
    );
    // A line of exactly the bound reads (as the comment it is).
    lines[3] = format!("#{}", "x".repeat(65_535));
    std::fs::write(d.join("edge.csv"), lines.join("\n")).unwrap();
    rig::measure::measurement::MeasurementSet::read_csv(&d.join("edge.csv"), &robot).unwrap();
    // A scenario file.
    let text = quick("").replacen('\n', &format!("\n# {}\n", "y".repeat(70_000)), 1);
    std::fs::write(d.join("s.toml"), text).unwrap();
    let e = rig::experiment::scenario::load(&d.join("s.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.ends_with("s.toml line 2: longer than 65536 bytes (64 KiB), the longest line a scenario file may have"),
        "{e}"
    );
    // A URDF: a comment of 2 MiB on line 2.
    let head = std::fs::read_to_string(common::crate_path("urdf/iis_head.urdf")).unwrap();
    let at = head.find('\n').unwrap() + 1;
    let long = format!(
        "{}<!-- {} -->\n{}",
        &head[..at],
        "z".repeat(2 << 20),
        &head[at..]
    );
    std::fs::write(d.join("long.urdf"), long).unwrap();
    let e = rig::model::urdf::load(&d.join("long.urdf"))
        .unwrap_err()
        .to_string();
    assert!(
        e.ends_with(
            "long.urdf line 2: longer than 1048576 bytes (1 MiB), the longest line a URDF may have"
        ),
        "{e}"
    );
}

// ---- Messages: one line, values escaped and shown as given ---------------------------------

#[test]
fn a_toml_error_is_one_line_with_its_place_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("s.toml"),
        quick("").replace("trials = 2", "trials = \"many\""),
    )
    .unwrap();
    let line = refused(d, &["scenario", "s.toml"], &[]);
    assert_eq!(
        line,
        "error: s.toml:2:10: trials: invalid type: string \"many\", expected usize"
    );
    std::fs::write(d.join("t.toml"), quick("noize_px = 1\n")).unwrap();
    let line = refused(d, &["scenario", "t.toml"], &[]);
    assert!(
        line.starts_with(
            "error: t.toml:7:1: camera.noize_px: unknown field `noize_px`, expected one of `model`"
        ),
        "{line}"
    );
}

#[test]
fn echoed_values_with_line_breaks_and_escapes_stay_on_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let urdf = head_urdf();
    // TOML: an unknown key and a string value, each with a line break and an ESC.
    std::fs::write(d.join("k.toml"), quick("\"no\\nise\\u001b[31m\" = 1\n")).unwrap();
    refused(
        d,
        &["scenario", "k.toml"],
        &["unknown field `no\\nise\\u{1b}[31m`"],
    );
    let model = quick("").replace("\"points\"", "\"poi\\nnts\\u001b[2J\"");
    std::fs::write(d.join("v.toml"), model).unwrap();
    refused(
        d,
        &["scenario", "v.toml"],
        &["v.toml: camera.model: unknown model 'poi\\nnts\\u{1b}[2J'"],
    );
    // CSV: a quoted cell holding a line break and an ESC.
    synth_csv(d, "h.csv");
    let text = std::fs::read_to_string(d.join("h.csv")).unwrap();
    let bad = text.replacen("\npan,", "\n\"p\na\u{1b}n\",", 1);
    std::fs::write(d.join("bad.csv"), bad).unwrap();
    refused(
        d,
        &["identify", "--urdf", &urdf, "--data", "bad.csv"],
        &["group 'p\\na\\u{1b}n' is neither 'test', 'pose' nor a movable joint"],
    );
    // URDF: an attribute value.
    let head = std::fs::read_to_string(common::crate_path("urdf/iis_head.urdf")).unwrap();
    let bad = common::edited(
        &head,
        &[(
            "<joint name=\"tilt\" type=\"revolute\">",
            "<joint name=\"tilt\" type=\"revo\n\tlute\u{1b}\">",
        )],
    );
    std::fs::write(d.join("bad.urdf"), bad).unwrap();
    refused(
        d,
        &["sim", "--urdf", "bad.urdf", "--q", "pan=0"],
        &["type 'revo\\n\\tlute\\u{1b}' is not a URDF joint type"],
    );
    // A flag's value, and a path.
    refused(
        d,
        &["sim", "--urdf", &urdf, "--q", "pa\nn\u{1b}=1"],
        &["'pa\\nn\\u{1b}' is not a movable joint"],
    );
    refused(
        d,
        &["identify", "--urdf", &urdf, "--data", "no\nsuch\u{1b}.csv"],
        &["no\\nsuch\\u{1b}.csv: cannot read: "],
    );
}

#[test]
fn a_value_out_of_range_is_shown_as_given() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let placement = |rpy: &str, xyz: &str| {
        quick(&format!(
            "[placement]\nbase_xyz_mm = [{xyz}, 0, 0]\nbase_rpy_deg = [{rpy}, 0, 0]\n"
        ))
    };
    for (text, got) in [
        (
            placement("360.0001", "0"),
            "placement.base_rpy_deg: must be a number from -360 to 360 (got 360.0001)",
        ),
        (placement("-360.00000000001", "0"), "(got -360.00000000001)"),
        (
            placement("0", "1e300"),
            "placement.base_xyz_mm: must be a number from -1e7 to 1e7 (got 1e300)",
        ),
        (placement("0", "10000000.5"), "(got 1.00000005e7)"),
    ] {
        std::fs::write(d.join("p.toml"), text).unwrap();
        refused(d, &["scenario", "p.toml"], &[got]);
    }
    // The measurement file and the URDF.
    synth_csv(d, "h.csv");
    let mut lines: Vec<String> = (std::fs::read_to_string(d.join("h.csv")).unwrap().lines())
        .map(String::from)
        .collect();
    let x = common::column(&lines, "x");
    lines[2] = common::with_field(&lines[2], x, "10000.0001");
    std::fs::write(d.join("x.csv"), lines.join("\n")).unwrap();
    let urdf = head_urdf();
    refused(
        d,
        &["identify", "--urdf", &urdf, "--data", "x.csv"],
        &["x.csv line 3: column 'x' = 10000.0001 m is outside ±10000 m"],
    );
    let head = std::fs::read_to_string(common::crate_path("urdf/iis_head.urdf")).unwrap();
    let (from, to) = ("xyz=\"0 0 0.15\"", "xyz=\"0 0 10000.000001\"");
    std::fs::write(d.join("far.urdf"), common::edited(&head, &[(from, to)])).unwrap();
    refused(
        d,
        &["sim", "--urdf", "far.urdf", "--q", "pan=0"],
        &["<origin> xyz (z) is 10000.000001 m; it must be finite and at most 10000 m"],
    );
    // A flag.
    refused(
        d,
        &[
            "sim",
            "--urdf",
            &urdf,
            "--backlash-deg",
            "5.729578",
            "--q",
            "pan=0",
        ],
        &["--backlash-deg must be a number from 0 to 5.72958 (got 5.729578)"],
    );
}

// ---- Every documented range, before the run ------------------------------------------------

/// The error of scenario text `text` read as `dir/s.toml`.
fn scenario_error(dir: &Path, text: &str) -> String {
    rig::experiment::scenario::parse(text, &dir.join("s.toml"))
        .expect_err(text)
        .to_string()
}

#[test]
fn a_timeout_below_a_millisecond_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let method = |t: &str| {
        quick("").replace(
            "trials = 2\n",
            &format!("trials = 2\nmethods = [{{ name = \"x\", command = [\"true\"], timeout_s = {t} }}]\n"),
        )
    };
    for (t, got) in [
        ("1e-300", "1e-300"),
        ("0.0009", "0.0009"),
        ("0", "0"),
        ("86400.5", "86400.5"),
    ] {
        let e = scenario_error(dir.path(), &method(t));
        assert!(
            e.ends_with(&format!(
                "s.toml: methods[0].timeout_s: must be a number of seconds from 0.001 to 86400 (got {got})"
            )),
            "{t}: {e}"
        );
    }
    for t in ["0.001", "86400"] {
        rig::experiment::scenario::parse(&method(t), &dir.path().join("s.toml")).unwrap();
    }
}

#[test]
fn a_figure_the_methods_do_not_compute_is_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let expect = "[[expect]]\nmetric = \"bound_compensated_rms_mm\"\nmax = 1\n";
    let e = scenario_error(d, &quick(expect));
    assert!(
        e.ends_with("s.toml: expect[0].metric: 'bound_compensated_rms_mm' is a figure of the compensated method's bound, which a scenario without the compensated method does not compute (its methods: point): add \"compensated\" to methods or check another figure"),
        "{e}"
    );
    // At one sweep point too.
    let swept = quick(&format!(
        "[sweep]\nkey = \"trials\"\nvalues = [2, 3]\n{expect}at = 3\n"
    ));
    let e = scenario_error(d, &swept);
    assert!(
        e.contains("expect[0].metric: 'bound_compensated_rms_mm'"),
        "{e}"
    );
    // The binary refuses it before any work: no report.
    std::fs::write(d.join("s.toml"), quick(expect)).unwrap();
    refused(
        d,
        &["scenario", "s.toml", "--out", "r"],
        &["expect[0].metric"],
    );
    assert!(!d.join("r").exists());
    // With the compensated method it is a figure of the run.
    let with = quick(expect).replace(
        "trials = 2\n",
        "trials = 2\nmethods = [\"point\", \"compensated\"]\n",
    );
    rig::experiment::scenario::parse(&with, &d.join("s.toml")).unwrap();
}

#[test]
fn a_poses_plan_needs_three_poses_per_movable_joint() {
    let dir = tempfile::tempdir().unwrap();
    let plan = |n: usize| {
        quick(&format!("[plan]\nkind = \"poses\"\nposes = {n}\n"))
            .replace("trials = 2\n", "trials = 2\nmethods = [\"refined\"]\n")
    };
    // The head has 6 movable joints: 18 to 6000 poses.
    for n in [3, 17, 6001] {
        let e = scenario_error(dir.path(), &plan(n));
        assert!(
            e.ends_with(&format!(
                "s.toml: plan.poses: must be from 18 to 6000, 3 to 1000 per movable joint of the 6 (got {n})"
            )),
            "{e}"
        );
    }
    for n in [18, 6000] {
        rig::experiment::scenario::parse(&plan(n), &dir.path().join("s.toml")).unwrap();
    }
}

// ---- An external command's program ---------------------------------------------------------

#[test]
fn the_program_is_found_on_path_unless_written_with_a_slash() {
    use std::os::unix::fs::PermissionsExt as _;
    let dir = tempfile::tempdir().unwrap();
    let d = std::fs::canonicalize(dir.path()).unwrap();
    // A script named `sh` beside the scenario, which would leave a mark if it ran.
    let beside = d.join("sh");
    std::fs::write(
        &beside,
        format!("#!/bin/sh\ntouch '{}'\n", d.join("beside_ran").display()),
    )
    .unwrap();
    std::fs::set_permissions(&beside, std::fs::Permissions::from_mode(0o755)).unwrap();
    let method = |program: &str| {
        let script = format!("touch '{}'; exit 1", d.join("path_ran").display());
        quick("").replace(
            "trials = 2\n",
            &format!(
                "trials = 1\nmethods = [\"point\", {{ name = \"x\", command = [\"{program}\", \"-c\", \"{script}\"] }}]\n"
            ),
        )
    };
    std::fs::write(d.join("s.toml"), method("sh")).unwrap();
    let set = rig::experiment::scenario::load(&d.join("s.toml")).unwrap();
    assert!(
        set.identifier_files().is_empty(),
        "{:?}",
        set.identifier_files()
    );
    // The run: the `sh` on PATH runs (and fails the trial), the one beside does not.
    let (code, stderr) = common::rig_exit(&d, &["scenario", "s.toml", "--out", "r"]);
    // 4: the report is written, with x as failed beside point's results.
    assert_eq!(code, Some(4), "{stderr}");
    assert!(
        stderr.contains(
            "method 'x' succeeded in no trial (1 of 1: command 'x': failed (exit status: 1)"
        ),
        "{stderr}"
    );
    assert!(d.join("path_ran").exists(), "the sh on PATH ran: {stderr}");
    assert!(
        !d.join("beside_ran").exists(),
        "the sh beside the scenario did not"
    );
    // Written with a slash, the program is the file beside the scenario, made absolute.
    std::fs::write(d.join("t.toml"), method("./sh")).unwrap();
    let set = rig::experiment::scenario::load(&d.join("t.toml")).unwrap();
    assert_eq!(set.identifier_files(), [d.join("./sh")]);
}

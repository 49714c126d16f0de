//! Nothing the user has is lost: no command writes over one of its inputs (every command,
//! every input flag), destinations that cannot take their outputs are refused before the run,
//! only the rig's own reports and JUnit files are replaced, and external commands leave no
//! process and no temporary folder behind, whether they time out or rig is stopped.

use std::path::Path;

use crate::common::{crate_path, rig_command, rig_exit, rig_exit_in_tmpdir, run_rig, snapshot};

/// A quick scenario of the head (pure kinematics, point noise) named `name`, its robot
/// `robot`, with the methods `methods` (TOML).
pub fn quick_scenario(name: &str, robot: &str, seed: u64, methods: &str) -> String {
    format!(
        "name = \"{name}\"\nrobot = \"{robot}\"\nseed = {seed}\ntrials = 3\nmethods = {methods}\n[nongeometric]\npreset = \"kinematic\"\n[camera]\nmodel = \"points\"\npoint_noise_mm = 0.05\n[plan]\nsamples_per_joint = 6\ntest_configurations = 5\n"
    )
}

/// A sandbox with every kind of input the commands read: the head's URDF, a measurement file
/// and its true robot, a calibration of it, a scenario with an external identifier's script, a
/// copy of the scenario in a folder of its own, and two shards of the scenario.
fn sandbox() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::copy(crate_path("urdf/iis_head.urdf"), d.join("head.urdf")).unwrap();
    std::fs::copy(crate_path("urdf/iis_head.urdf"), d.join("x_nominal.urdf")).unwrap();
    let ok = |args: &[&str]| {
        let (ok, _, stderr) = run_rig(d, args);
        assert!(ok, "{args:?}: {stderr}");
    };
    ok(&[
        "synth",
        "--urdf",
        "head.urdf",
        "--out",
        "head.csv",
        "--samples-per-joint",
        "5",
    ]);
    ok(&[
        "identify",
        "--urdf",
        "head.urdf",
        "--data",
        "head.csv",
        "--out",
        "cal",
    ]);
    // An identifier that returns the nominal robot.
    std::fs::write(d.join("calib.sh"), "cp \"$1\" \"$2/calibrated.urdf\"\n").unwrap();
    let methods =
        "[\"point\", { name = \"mine\", command = [\"sh\", \"calib.sh\", \"{urdf}\", \"{out}\"] }]";
    std::fs::write(
        d.join("a.toml"),
        quick_scenario("a", "head.urdf", 1, methods),
    )
    .unwrap();
    std::fs::create_dir(d.join("sub")).unwrap();
    let text = quick_scenario("b", "../head.urdf", 1, "[\"point\"]");
    std::fs::write(d.join("sub/b.toml"), text).unwrap();
    ok(&["scenario", "a.toml", "--shard", "0/2", "--out", "s0"]);
    ok(&["scenario", "a.toml", "--shard", "1/2", "--out", "s1"]);
    #[cfg(unix)]
    std::os::unix::fs::symlink("cal/calibrated.urdf", d.join("link.urdf")).unwrap();
    dir
}

/// Every command, with an output that names one of its inputs: (arguments, the input, what
/// the message says of it).
const CASES: &[(&[&str], &str)] = &[
    // identify: --urdf, --data, --truth; the natural way to iterate a calibration.
    (
        &[
            "identify",
            "--urdf",
            "cal/calibrated.urdf",
            "--data",
            "head.csv",
            "--out",
            "cal",
        ],
        "cal/calibrated.urdf",
    ),
    (
        &[
            "identify",
            "--urdf",
            "head.urdf",
            "--data",
            "cal/model.json",
            "--out",
            "cal",
        ],
        "cal/model.json",
    ),
    (
        &[
            "identify",
            "--urdf",
            "head.urdf",
            "--data",
            "head.csv",
            "--truth",
            "cal/calibrated.urdf",
            "--out",
            "cal",
        ],
        "cal/calibrated.urdf",
    ),
    #[cfg(unix)]
    (
        &[
            "identify",
            "--urdf",
            "link.urdf",
            "--data",
            "head.csv",
            "--out",
            "cal",
        ],
        "link.urdf",
    ),
    // synth: --urdf as the CSV, as the true robot beside it, as the nominal with targets.
    (
        &["synth", "--urdf", "head.urdf", "--out", "head.urdf"],
        "head.urdf",
    ),
    (
        &["synth", "--urdf", "head_true.urdf", "--out", "head.csv"],
        "head_true.urdf",
    ),
    (
        &[
            "synth",
            "--urdf",
            "x_nominal.urdf",
            "--out",
            "x.csv",
            "--target",
            "plate_left,0,0,10",
        ],
        "x_nominal.urdf",
    ),
    // scenario: the scenario file, its robot, an identifier's script; a report holding them.
    (
        &["scenario", "a.toml", "--out", "o", "--junit", "a.toml"],
        "a.toml",
    ),
    (
        &["scenario", "a.toml", "--out", "o", "--junit", "head.urdf"],
        "head.urdf",
    ),
    (
        &["scenario", "a.toml", "--out", "o", "--junit", "calib.sh"],
        "calib.sh",
    ),
    (&["scenario", "sub/b.toml", "--out", "sub"], "sub/b.toml"),
    (
        &["scenario", "sub/b.toml", "--shard", "0/1", "--out", "sub"],
        "sub/b.toml",
    ),
    // merge: a shard, its manifest, the scenario named.
    (&["merge", "s0", "s1", "--out", "s0"], "s0"),
    (
        &[
            "merge",
            "s0",
            "s1",
            "--out",
            "m",
            "--junit",
            "s1/shard.json",
        ],
        "s1",
    ),
    (
        &[
            "merge",
            "s0",
            "s1",
            "--scenario",
            "a.toml",
            "--out",
            "m",
            "--junit",
            "a.toml",
        ],
        "a.toml",
    ),
    // design and render: a report holding the scenario.
    (&["design", "sub/b.toml", "--out", "sub"], "sub/b.toml"),
    (&["render", "sub/b.toml", "--out", "sub"], "sub/b.toml"),
];

#[test]
fn no_command_writes_over_one_of_its_inputs() {
    let dir = sandbox();
    let d = dir.path();
    let before = snapshot(d);
    for (args, input) in CASES {
        let (code, stderr) = rig_exit(d, args);
        assert_eq!(code, Some(1), "{args:?}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{args:?}: one line: {stderr}");
        assert!(
            stderr.contains(input) && stderr.contains("choose another destination"),
            "{args:?}: names {input}: {stderr}"
        );
        // Refused before any work: nothing changed, nothing added.
        assert!(snapshot(d) == before, "{args:?} changed the sandbox");
    }
}

#[test]
fn destinations_that_cannot_take_the_outputs_are_refused_before_the_run() {
    let dir = sandbox();
    let d = dir.path();
    let long = format!("{}.xml", "j".repeat(300));
    std::fs::write(
        d.join("pytest.xml"),
        "<?xml version=\"1.0\"?>\n<testsuite name=\"pytest\"/>\n",
    )
    .unwrap();
    let before = snapshot(d);
    for (args, says) in [
        (
            vec!["scenario", "a.toml", "--out", "o", "--junit", long.as_str()],
            "more than the 255",
        ),
        (
            vec!["scenario", "a.toml", "--out", "o", "--junit", "pytest.xml"],
            "not a JUnit report of the rig",
        ),
        (
            vec!["scenario", "a.toml", "--out", "o", "--junit", "o/j.xml"],
            "another output of the same command",
        ),
        (
            vec!["scenario", "a.toml", "--out", "head.csv/o"],
            "head.csv is not a directory",
        ),
        (
            vec!["merge", "s0", "s1", "--out", "m", "--junit", "pytest.xml"],
            "not a JUnit report of the rig",
        ),
        (
            vec!["synth", "--urdf", "head.urdf", "--out", "head.csv/x.csv"],
            "head.csv is not a directory",
        ),
    ] {
        let (code, stderr) = rig_exit(d, &args);
        assert_eq!(code, Some(1), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: '{says}' not in {stderr}");
        assert!(snapshot(d) == before, "{args:?} changed the sandbox");
    }
    // A JUnit file in a folder that does not exist yet: the folder is made, with the report;
    // the next run replaces it.
    let args = [
        "scenario",
        "a.toml",
        "--out",
        "o",
        "--junit",
        "ci/new/j.xml",
    ];
    for _run in 0..2 {
        let (code, stderr) = rig_exit(d, &args);
        assert_eq!(code, Some(0), "{stderr}");
        let junit = std::fs::read_to_string(d.join("ci/new/j.xml")).unwrap();
        let mark = rig::report::output::JUNIT_MARK;
        assert!(junit.lines().nth(1) == Some(mark), "{junit}");
    }
}

#[test]
fn a_manifest_that_names_no_kind_does_not_make_a_folder_a_report() {
    let dir = sandbox();
    let d = dir.path();
    std::fs::create_dir(d.join("mine")).unwrap();
    std::fs::write(d.join("mine/rig-report.json"), "{\"rig_report\": null}").unwrap();
    std::fs::write(d.join("mine/thesis.tex"), "years of work").unwrap();
    let (code, stderr) = rig_exit(d, &["scenario", "a.toml", "--out", "mine"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("not a report of the rig"), "{stderr}");
    assert_eq!(
        std::fs::read_to_string(d.join("mine/thesis.tex")).unwrap(),
        "years of work"
    );
    let (code, stderr) = rig_exit(d, &["merge", "mine"]);
    assert_eq!(code, Some(1), "{stderr}");
}

/// A failed run leaves none of the folders it made for its report.
#[test]
fn a_failed_run_leaves_no_folder_it_made() {
    let dir = sandbox();
    let d = dir.path();
    // The only method fails every trial: no report is written.
    let methods = "[{ name = \"broken\", command = [\"false\"] }]";
    std::fs::write(
        d.join("f.toml"),
        quick_scenario("f", "head.urdf", 1, methods),
    )
    .unwrap();
    let (code, stderr) = rig_exit(
        d,
        &[
            "scenario",
            "f.toml",
            "--out",
            "new/deep/out",
            "--junit",
            "ci/j.xml",
        ],
    );
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        !d.join("new").exists() && !d.join("ci").exists(),
        "{stderr}"
    );
}

/// Runs `args` as a user other than root (where the tests run as root, through `setpriv`), so
/// that a folder without write permission is one: `None` where that cannot be arranged.
#[cfg(unix)]
fn run_unprivileged(dir: &Path, args: &[&str]) -> Option<(Option<i32>, String)> {
    let root = rustix::process::geteuid().is_root();
    let mut command = if root {
        let mut c = std::process::Command::new("setpriv");
        c.args([
            "--reuid=65534",
            "--regid=65534",
            "--clear-groups",
            env!("CARGO_BIN_EXE_rig"),
        ]);
        c.args(args).current_dir(dir);
        c
    } else {
        rig_command(dir, args)
    };
    let out = command.output().ok()?;
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    if root && stderr.contains("setpriv:") {
        return None;
    }
    Some((out.status.code(), stderr))
}

/// A folder another user may enter and write in (for [`run_unprivileged`]).
#[cfg(unix)]
fn open_to_all(path: &Path) {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o777)).unwrap();
}

#[cfg(unix)]
#[test]
fn read_only_folders_and_previous_reports_are_refused_before_the_run() {
    use std::os::unix::fs::PermissionsExt;
    let dir = sandbox();
    let d = dir.path();
    for entry in walkdir(d) {
        let mode = if entry.is_dir() { 0o777 } else { 0o666 };
        std::fs::set_permissions(&entry, std::fs::Permissions::from_mode(mode)).unwrap();
    }
    open_to_all(d);
    let Some((code, stderr)) = run_unprivileged(d, &["scenario", "a.toml", "--out", "r"]) else {
        eprintln!("skipped: cannot run as another user here");
        return;
    };
    assert_eq!(code, Some(0), "{stderr}");
    // A previous report made read-only is not replaced (it could not be removed).
    let ro = std::fs::Permissions::from_mode(0o555);
    std::fs::set_permissions(d.join("r/data"), ro.clone()).unwrap();
    let before = snapshot(d);
    let (code, stderr) = run_unprivileged(d, &["scenario", "a.toml", "--out", "r"]).unwrap();
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("r/data is not writable"), "{stderr}");
    // A folder the user cannot write in, for a report or a JUnit file.
    std::fs::create_dir(d.join("locked")).unwrap();
    std::fs::set_permissions(d.join("locked"), ro).unwrap();
    for args in [
        [
            "scenario", "a.toml", "--out", "locked/r", "--junit", "j.xml",
        ],
        [
            "scenario",
            "a.toml",
            "--out",
            "ok",
            "--junit",
            "locked/j.xml",
        ],
    ] {
        let (code, stderr) = run_unprivileged(d, &args).unwrap();
        assert_eq!(code, Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("locked is not writable") && !stderr.contains(".rig-"),
            "{stderr}"
        );
    }
    std::fs::remove_dir(d.join("locked")).unwrap();
    assert!(snapshot(d) == before, "nothing written");
}

/// Every path under `dir`, folders included.
#[cfg(unix)]
fn walkdir(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut all = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() && !path.is_symlink() {
            all.extend(walkdir(&path));
        }
        all.push(path);
    }
    all
}

/// Whether the process `pid` has ended (gone, or a zombie waiting to be reaped).
#[cfg(target_os = "linux")]
pub fn ended(pid: &str) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => true,
        // The state follows the command name in parentheses.
        Ok(stat) => stat
            .rsplit(')')
            .next()
            .is_some_and(|s| s.trim_start().starts_with('Z')),
    }
}

/// A scenario whose method `slow` starts a grandchild (`sleep 30`, its pid appended to
/// `pids`) and waits for it, with a timeout of `timeout_s`.
#[cfg(target_os = "linux")]
fn with_grandchild(d: &Path, timeout_s: f64) -> std::path::PathBuf {
    let pids = d.join("pids");
    let script = format!("sleep 30 & echo $! >> '{}'; wait", pids.display());
    let methods = format!(
        "[\"point\", {{ name = \"slow\", command = [\"sh\", \"-c\", \"{script}\"], timeout_s = {timeout_s} }}]"
    );
    std::fs::write(
        d.join("g.toml"),
        quick_scenario("g", "head.urdf", 1, &methods),
    )
    .unwrap();
    std::fs::create_dir(d.join("tmp")).unwrap();
    pids
}

/// The rig's temporary folders left in `tmp`.
fn rig_temporaries(tmp: &Path) -> Vec<String> {
    std::fs::read_dir(tmp)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("rig-"))
        .collect()
}

#[cfg(target_os = "linux")]
#[test]
fn a_timed_out_command_leaves_no_process_and_no_folder() {
    let dir = sandbox();
    let d = dir.path();
    let pids = with_grandchild(d, 0.3);
    let args = ["scenario", "g.toml", "--out", "r"];
    let (code, stderr) = rig_exit_in_tmpdir(d, &args, &d.join("tmp"));
    // The method fails every trial: the run reports it as failed beside the point method.
    assert_eq!(code, Some(4), "{stderr}");
    assert!(
        stderr.contains("timed out after 0.3 s and was killed"),
        "{stderr}"
    );
    let pids = std::fs::read_to_string(pids).unwrap();
    assert_eq!(pids.lines().count(), 3, "one grandchild per trial");
    for pid in pids.lines() {
        assert!(ended(pid), "the grandchild {pid} still runs");
    }
    assert_eq!(rig_temporaries(&d.join("tmp")), Vec::<String>::new());
}

#[cfg(target_os = "linux")]
#[test]
fn a_stopped_run_leaves_no_process_and_no_folder() {
    use rustix::process::{Pid, Signal, kill_process};
    let dir = sandbox();
    let d = dir.path();
    let pids = with_grandchild(d, 60.0);
    let before = snapshot(d);
    let child = rig_command(d, &["scenario", "g.toml", "--out", "r", "--junit", "j.xml"])
        .env("TMPDIR", d.join("tmp"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Stopped once the first grandchild runs.
    let start = std::time::Instant::now();
    while std::fs::read_to_string(&pids).map_or(true, |p| p.is_empty()) {
        assert!(start.elapsed().as_secs() < 30, "no grandchild started");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let pid = Pid::from_raw(child.id() as i32).unwrap();
    kill_process(pid, Signal::TERM).unwrap();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("stopped by a signal"), "{stderr}");
    let started = std::fs::read_to_string(&pids).unwrap();
    for pid in started.lines() {
        assert!(ended(pid), "the grandchild {pid} still runs");
    }
    assert_eq!(rig_temporaries(&d.join("tmp")), Vec::<String>::new());
    std::fs::remove_file(&pids).unwrap();
    assert!(
        snapshot(d) == before,
        "no report, no JUnit file, nothing staged"
    );
}

//! Misbehaving external identifiers: commands that fail, die, hang, leave processes behind,
//! write escape sequences and floods to their standard error, or put garbage, non-finite
//! numbers, links, FIFOs, folders or a sparse 3 GB file where the rig reads their calibrated
//! robot. Each runs as a method of one scenario beside the point method; each must be a failed
//! trial with its reason (`trials.csv`), the run must end in bounded time with the point
//! method's report, and nothing may be left: no process of theirs, no temporary folder.

use crate::common::{crate_path, rig_command};
use crate::nothing_lost::quick_scenario;

/// (method name, shell script run as `sh -c SCRIPT` in the trial's folder with `$0` the
/// nominal URDF and `$1` the `{out}` folder, timeout in seconds, what its trials' reason says).
const MISBEHAVIOURS: &[(&str, &str, f64, &str)] = &[
    ("exits", "exit 3", 10.0, "failed (exit status: 3)"),
    ("dies", "kill -9 $$", 10.0, "failed (signal: 9"),
    (
        "hangs",
        "sleep 30",
        0.3,
        "timed out after 0.3 s and was killed",
    ),
    (
        "leaves-a-child",
        "sleep 30 & echo $! >> \"$PIDS\"; exit 0",
        10.0,
        "wrote no {out}/calibrated.urdf",
    ),
    (
        "hangs-with-a-child",
        "sleep 30 & echo $! >> \"$PIDS\"; wait",
        0.3,
        "timed out",
    ),
    (
        "escapes",
        "printf '\\033[2J\\033]0;owned\\007\\r\\n' >&2; head -c 3000000 /dev/zero | tr '\\0' x >&2; printf '\\nlast\\033[0m\\n' >&2; exit 1",
        10.0,
        "last\\u{1b}[0m",
    ),
    (
        "garbage",
        "echo 'not xml <' > \"$1/calibrated.urdf\"",
        10.0,
        "is not the nominal robot calibrated",
    ),
    (
        "non-finite",
        "sed 's/xyz=\"[^\"]*\"/xyz=\"nan 0 0\"/' \"$0\" > \"$1/calibrated.urdf\"",
        10.0,
        "is not the nominal robot calibrated",
    ),
    (
        "renamed",
        "sed 's/\"pan\"/\"yaw\"/g' \"$0\" > \"$1/calibrated.urdf\"",
        10.0,
        "is not the nominal robot calibrated",
    ),
    (
        "links-elsewhere",
        "ln -s /etc/passwd \"$1/calibrated.urdf\"",
        10.0,
        "is not the nominal robot calibrated",
    ),
    (
        "removes-its-folder",
        "rm -rf \"$PWD\"",
        10.0,
        "wrote no {out}/calibrated.urdf",
    ),
    (
        "writes-a-fifo",
        "mkfifo \"$1/calibrated.urdf\"",
        10.0,
        "cannot read: it is a FIFO (named pipe), not a regular file",
    ),
    (
        "writes-a-sparse-3-gb-file",
        "truncate -s 3G \"$1/calibrated.urdf\"",
        10.0,
        "cannot read: 3221225472 bytes (3 GiB), more than the 16777216 bytes (16 MiB) a URDF may have",
    ),
    (
        "writes-a-folder",
        "mkdir \"$1/calibrated.urdf\"",
        10.0,
        "cannot read: it is a directory, not a regular file",
    ),
];

#[cfg(target_os = "linux")]
#[test]
fn misbehaving_external_commands_fail_their_trials_and_leave_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::copy(crate_path("urdf/iis_head.urdf"), d.join("head.urdf")).unwrap();
    std::fs::create_dir(d.join("tmp")).unwrap();
    let methods: Vec<String> = std::iter::once("\"point\"".to_string())
        .chain(MISBEHAVIOURS.iter().map(|(name, script, timeout, _)| {
            let script = script.replace('\\', "\\\\").replace('"', "\\\"");
            format!(
                "{{ name = \"{name}\", command = [\"sh\", \"-c\", \"{script}\", \"{{urdf}}\", \"{{out}}\"], timeout_s = {timeout} }}"
            )
        }))
        .collect();
    let text = quick_scenario("x", "head.urdf", 1, &format!("[{}]", methods.join(", ")))
        .replace("trials = 3", "trials = 2");
    std::fs::write(d.join("x.toml"), text).unwrap();
    let pids = d.join("pids");
    let start = std::time::Instant::now();
    let out = rig_command(d, &["scenario", "x.toml", "--out", "r"])
        .env("TMPDIR", d.join("tmp"))
        .env("PIDS", &pids)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    // Every method but the point method fails every trial: the report is written with them as
    // failed (exit 4), and their reasons are on stderr, one line.
    assert_eq!(out.status.code(), Some(4), "{stderr}");
    assert!(start.elapsed().as_secs() < 60, "bounded in time");
    assert!(
        !stderr.contains('\u{1b}'),
        "no raw escape sequence reaches the terminal"
    );
    let error = (stderr.lines())
        .find(|l| l.contains("succeeded in no trial"))
        .unwrap();
    for (name, _, _, says) in MISBEHAVIOURS {
        let reason = error
            .split("method '")
            .find(|part| part.starts_with(&format!("{name}'")))
            .unwrap_or_else(|| panic!("{name}: not in {error}"));
        assert!(reason.contains(says), "{name}: '{says}' not in {reason}");
    }
    // What a flood of standard error leaves of it is short.
    assert!(error.len() < 20_000, "{} bytes", error.len());
    for pid in std::fs::read_to_string(&pids).unwrap().lines() {
        assert!(
            crate::nothing_lost::ended(pid),
            "process {pid} left running"
        );
    }
    let left: Vec<_> = std::fs::read_dir(d.join("tmp")).unwrap().collect();
    assert!(left.is_empty(), "temporary folders left: {left:?}");
    let summary = std::fs::read_to_string(d.join("r/summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&summary).unwrap();
    let methods = summary["points"][0]["methods"].as_array().unwrap();
    assert_eq!(methods.len(), MISBEHAVIOURS.len() + 1);
    assert_eq!(methods[0]["trials_ok"], 2, "the point method");
    for (m, (name, ..)) in methods[1..].iter().zip(MISBEHAVIOURS) {
        assert_eq!(
            (&m["method"], &m["trials_ok"]),
            (&serde_json::json!(name), &serde_json::json!(0))
        );
    }
}

//! Helpers shared by the integration tests: the crate's files and robots, the `rig` binary,
//! scenarios run and summarised, synthetic problems identified and scored, the exact-recovery
//! asserts, shipped files edited (`edited`, which fails when its pattern is absent), and the
//! editing of a measurement file line by line.

use std::path::{Path, PathBuf};

use rig::experiment::runner::{RunOptions, RunResult};
use rig::experiment::scenario::ScenarioSet;
use rig::experiment::synth::{SynthProblem, SynthSpec, synthesize};
use rig::identify::{Identification, point_method};
use rig::measure::measurement::{DataError, MeasurementSet};
use rig::measure::observe::{MeasurementSystem, ObservationModel};
use rig::model::robot::Robot;
use rig::report::Summary;
use rig::score::TruthScore;

// ---- Files and robots -----------------------------------------------------------------------

/// Path of a file in the crate.
pub fn crate_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// One of the shipped robots, by file stem (`iis_head`, `scara`, `arm6`).
pub fn robot(name: &str) -> Robot {
    rig::model::urdf::load(&crate_path(&format!("urdf/{name}.urdf"))).expect("shipped URDF loads")
}

/// The shipped head's URDF path, as a command-line argument.
pub fn head_urdf() -> String {
    crate_path("urdf/iis_head.urdf").display().to_string()
}

/// `text` with each edit `(from, to)` made in turn: the first `from` replaced by `to`. Panics
/// naming `from` when it is not there, so that a test editing a shipped file that has changed
/// fails instead of silently testing the unedited file.
#[track_caller]
pub fn edited(text: &str, edits: &[(&str, &str)]) -> String {
    let mut text = text.to_string();
    for (from, to) in edits {
        assert!(
            text.contains(from),
            "the text to edit has no '{from}' (to be replaced by '{to}')"
        );
        text = text.replacen(from, to, 1);
    }
    text
}

/// As `edited`, with each `from` replaced wherever it occurs (a name renamed throughout).
#[track_caller]
pub fn edited_everywhere(text: &str, edits: &[(&str, &str)]) -> String {
    let mut text = text.to_string();
    for (from, to) in edits {
        assert!(
            text.contains(from),
            "the text to edit has no '{from}' (to be replaced by '{to}')"
        );
        text = text.replace(from, to);
    }
    text
}

/// The shipped head with the first `from` in its URDF text replaced by `to`, parsed as if it
/// were the file `file`.
pub fn head_edited(from: &str, to: &str, file: &str) -> Robot {
    let text = std::fs::read_to_string(crate_path("urdf/iis_head.urdf")).expect("shipped URDF");
    let edited = edited(&text, &[(from, to)]);
    rig::model::urdf::parse(&edited, file).expect("the edited URDF parses")
}

// ---- The binary -----------------------------------------------------------------------------

/// The `rig` binary with `args`, to be run in `dir`.
pub fn rig_command(dir: &Path, args: &[&str]) -> std::process::Command {
    let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_rig"));
    command.args(args).current_dir(dir);
    command
}

/// Runs the `rig` binary with `args` in `dir`; returns (success, stdout, stderr).
pub fn run_rig(dir: &Path, args: &[&str]) -> (bool, String, String) {
    let out = rig_command(dir, args).output().expect("rig runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs the `rig` binary with `args` in `dir`; returns (exit code, stderr).
pub fn rig_exit(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    exit_and_stderr(rig_command(dir, args))
}

/// As [`rig_exit`], with `TMPDIR` set to `tmp` (where the rig makes its commands' folders).
pub fn rig_exit_in_tmpdir(dir: &Path, args: &[&str], tmp: &Path) -> (Option<i32>, String) {
    let mut command = rig_command(dir, args);
    command.env("TMPDIR", tmp);
    exit_and_stderr(command)
}

fn exit_and_stderr(mut command: std::process::Command) -> (Option<i32>, String) {
    let out = command.output().expect("rig runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// What is under `dir`, to compare before and after a command: every file with its bytes,
/// every folder, every symbolic link with its target (not followed), by relative path.
pub fn snapshot(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, entries: &mut std::collections::BTreeMap<String, Vec<u8>>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            let rel = path.strip_prefix(root).unwrap().display().to_string();
            let meta = std::fs::symlink_metadata(&path).unwrap();
            if meta.is_symlink() {
                let target = std::fs::read_link(&path).unwrap();
                entries.insert(rel, format!("-> {}", target.display()).into_bytes());
            } else if meta.is_dir() {
                entries.insert(format!("{rel}/"), Vec::new());
                walk(root, &path, entries);
            } else {
                entries.insert(rel, std::fs::read(&path).unwrap());
            }
        }
    }
    let mut entries = std::collections::BTreeMap::new();
    walk(dir, dir, &mut entries);
    entries
}

/// How a bounded run of the binary ([`rig_bounded`]) ended.
#[derive(Debug)]
pub struct BoundedRun {
    /// The exit code; `None`: killed by a signal (a crash, or the timeout).
    pub code: Option<i32>,
    pub stderr: String,
    /// Killed because it outlived its time.
    pub timed_out: bool,
}

/// Runs the `rig` binary with `args` in `dir`, stdin empty and stdout discarded, its address
/// space limited to `memory_mib` MiB (`ulimit -v`) and killed after `timeout`: a case that
/// hangs or exhausts memory fails its test instead of stalling or exhausting the machine.
pub fn rig_bounded(
    dir: &Path,
    args: &[&str],
    timeout: std::time::Duration,
    memory_mib: u64,
) -> BoundedRun {
    use std::io::Read as _;
    use std::process::Stdio;
    let mut child = std::process::Command::new("/bin/sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v {} 2>/dev/null; exec \"$0\" \"$@\"",
            memory_mib * 1024
        ))
        .arg(env!("CARGO_BIN_EXE_rig"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("rig starts");
    let mut pipe = child.stderr.take().expect("piped");
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = pipe.read_to_string(&mut text);
        text
    });
    let start = std::time::Instant::now();
    let (status, timed_out) = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break (Some(status), false);
        }
        if start.elapsed() > timeout {
            let _ = child.kill();
            break (child.wait().ok(), true);
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    };
    BoundedRun {
        code: status.and_then(|s| s.code()),
        stderr: reader.join().unwrap_or_default(),
        timed_out,
    }
}

// ---- Scenarios: parse, run, summarise -------------------------------------------------------

/// Parses scenario text as if it were the crate's file `file` (e.g. `scenarios/test.toml`, so
/// that `../urdf/...` finds the robots and the set is named after the file).
pub fn scenario(text: &str, file: &str) -> ScenarioSet {
    rig::experiment::scenario::parse(text, &crate_path(file)).expect("scenario parses")
}

/// Runs every trial of `set` on `threads` worker threads, without a progress bar.
pub fn run(set: &ScenarioSet, threads: usize) -> RunResult {
    rig::experiment::runner::run(
        set,
        RunOptions {
            threads: Some(threads),
            ..Default::default()
        },
    )
    .expect("scenario runs")
}

/// Runs `set` as [`run`] does and summarises the trials.
pub fn run_and_summarise(set: &ScenarioSet, threads: usize) -> (RunResult, Summary) {
    let result = run(set, threads);
    let summary = rig::report::summarize(set, &result);
    (result, summary)
}

// ---- Synthetic problems: synthesise, identify, score ----------------------------------------

/// The default synthesis, measured through the paper's stereo camera with Gaussian image noise
/// of `sigma_px` pixels per coordinate.
pub fn camera_spec(sigma_px: f64) -> SynthSpec {
    SynthSpec {
        instrument: Some(rig::measure::instrument::Instrument::from(
            MeasurementSystem::paper(ObservationModel::Gaussian { sigma_px }),
        )),
        ..SynthSpec::default()
    }
}

/// A synthetic problem identified by the point method and scored against its truth.
pub struct PointFit {
    pub problem: SynthProblem,
    pub id: Identification,
    pub score: TruthScore,
}

/// Synthesises a problem from `nominal` and `spec`, identifies it with the point method and
/// scores the identified model at the held-out configurations.
pub fn point_fit(nominal: &Robot, spec: &SynthSpec) -> PointFit {
    let problem = synthesize(nominal, spec).expect("problem synthesises");
    let id = point_method(nominal, &problem.data).expect("point method identifies");
    let score = problem.score(&id.model);
    PointFit { problem, id, score }
}

// ---- Exact recovery -------------------------------------------------------------------------

/// Largest error, in metres or radians, that still counts as exact recovery.
pub const EXACT: f64 = 1e-9;

/// Asserts that `score` has the truth's held-out positions and every joint's axis direction to
/// [`EXACT`]; `what` names the case in the messages.
pub fn assert_exact_positions_and_directions(score: &TruthScore, what: &str) {
    assert!(
        score.position.max_m < EXACT,
        "{what}: held-out position error {} m",
        score.position.max_m
    );
    for j in &score.joints {
        assert!(
            j.direction_rad < EXACT,
            "{what}: joint {} direction error {} rad",
            j.joint,
            j.direction_rad
        );
    }
}

/// As [`assert_exact_positions_and_directions`], and every revolute joint's axis location too.
pub fn assert_exact(score: &TruthScore, what: &str) {
    assert_exact_positions_and_directions(score, what);
    for j in &score.joints {
        if let Some(loc) = j.location_m {
            assert!(
                loc < EXACT,
                "{what}: joint {} location error {loc} m",
                j.joint
            );
        }
    }
}

// ---- A measurement file, line by line -------------------------------------------------------

/// A head data set synthesised with `spec`, as CSV lines (the header first), with the robot it
/// is for.
pub fn head_csv_lines(spec: &SynthSpec) -> (Robot, Vec<String>) {
    let nominal = robot("iis_head");
    let problem = synthesize(&nominal, spec).expect("problem synthesises");
    let mut bytes = Vec::new();
    problem
        .data
        .write_csv(&mut bytes, &nominal)
        .expect("writes to memory");
    let text = String::from_utf8(bytes).expect("the CSV is UTF-8");
    (nominal, text.lines().map(String::from).collect())
}

/// Index of the column named `name` in the header `lines[0]`.
pub fn column(lines: &[String], name: &str) -> usize {
    lines[0]
        .split(',')
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column '{name}'"))
}

/// `line` with field `col` set to `value`.
pub fn with_field(line: &str, col: usize, value: &str) -> String {
    let mut fields: Vec<&str> = line.split(',').collect();
    fields[col] = value;
    fields.join(",")
}

/// Sets `col` to `value` on every row (not the header) accepted by `select`, given its fields.
pub fn edit_rows(lines: &mut [String], col: usize, value: &str, select: impl Fn(&[&str]) -> bool) {
    for line in lines.iter_mut().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        if select(&fields) {
            *line = with_field(line, col, value);
        }
    }
}

/// Reads `lines` as the measurement file `data.csv` for `robot`.
pub fn read_lines(robot: &Robot, lines: &[String]) -> Result<MeasurementSet, DataError> {
    MeasurementSet::from_reader(lines.join("\n").as_bytes(), "data.csv", robot)
}

/// A robot with one end on one prismatic joint: a plate facing the rig, slid sideways across
/// the view over ±1 m. At the rig's 1.5 m the paper's cameras see it only near the middle of the
/// slide (each camera's half field is about 0.38 m wide there).
pub const SLIDER_URDF: &str = r#"<robot name="slider">
  <link name="base"/>
  <link name="carriage"/>
  <link name="plate"/>
  <joint name="slide" type="prismatic">
    <parent link="base"/>
    <child link="carriage"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="100" velocity="1"/>
  </joint>
  <joint name="mount" type="fixed">
    <parent link="carriage"/>
    <child link="plate"/>
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
</robot>
"#;

/// `path` with `.` and `..` folded lexically (no file-system access, so a missing file stays
/// missing).
pub fn normalise_path(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            std::path::Component::ParentDir => {
                out.pop();
            }
            std::path::Component::CurDir => {}
            other => out.push(other.as_os_str()),
        }
    }
    out
}

//! External identifiers: a user's command, run once per trial, as an [`Identifier`]. The rig
//! writes the trial's measurement file (the documented CSV, `data.csv`) and the nominal URDF
//! (`nominal.urdf`) into a fresh directory, runs the command there with `{data}`, `{urdf}` and
//! `{out}` in its arguments replaced by their absolute paths (`{out}` an empty directory), and
//! reads the identified robot from `{out}/calibrated.urdf`: its root is the measurement frame,
//! its links and joints named as in the nominal, as `rig identify --out` writes it. The
//! directory is removed afterwards.
//!
//! A command that cannot be started, exits with a failure, outlives its timeout (it is killed),
//! or writes no readable, finite URDF naming the nominal's joints is a failed identification
//! with the reason and the last lines of its standard error; never a failed run. The reason
//! names the files by their placeholders, so that it is the same whatever the directory.

use std::io::{Read as _, Seek as _, SeekFrom};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use nalgebra::Isometry3;

use crate::check;
use crate::identify::Identification;
use crate::identify::identifier::{Identified, Identifier, IdentifierError};
use crate::identify::measured_ends;
use crate::measure::measurement::MeasurementSet;
use crate::model::cpc::CpcModel;
use crate::model::robot::{LinkIndex, Robot};

/// The placeholders of a command's arguments.
pub const PLACEHOLDERS: [&str; 3] = ["{data}", "{urdf}", "{out}"];
/// Timeout of a command when the scenario gives none, seconds.
pub const DEFAULT_TIMEOUT_S: f64 = 60.0;
/// Longest timeout a scenario may give, seconds (a day).
pub const MAX_TIMEOUT_S: f64 = 86_400.0;
/// Shortest timeout a scenario may give, seconds (1 ms: a shorter one could not start a process).
pub const MIN_TIMEOUT_S: f64 = 1e-3;
/// Lines of the command's standard error quoted in a failure.
pub const STDERR_LINES: usize = 5;
/// Characters of standard error quoted at most.
const STDERR_CHARS: usize = 600;
/// Bytes read from the end of the standard error for its last lines.
const STDERR_READ_BYTES: u64 = 64 * 1024;

/// A command that identifies the robot from the files the rig writes.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalCommand {
    /// The method's name in the scenario and the reports.
    pub name: String,
    /// The program and its arguments, with placeholders.
    pub command: Vec<String>,
    pub timeout: Duration,
    /// The scenario's couplings: `{data}` holds the controller's joint values.
    pub couplings: crate::model::coupling::Couplings,
    /// Whether the command's standard output and error are kept for the report
    /// (`keep_output = true`: [`take_kept_output`]).
    pub keep_output: bool,
}

/// Bytes of each of a command's two streams kept for the report at most: the last ones.
pub const MAX_KEPT_OUTPUT_BYTES: u64 = 1 << 20;

/// A command's standard output and error, as kept for the report (the last
/// [`MAX_KEPT_OUTPUT_BYTES`] of each, lossy UTF-8).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CommandOutput {
    pub stdout: String,
    pub stderr: String,
}

thread_local! {
    /// The output of the last command this thread ran with `keep_output`.
    static KEPT: std::cell::RefCell<Option<CommandOutput>> = const { std::cell::RefCell::new(None) };
}

/// The output of the command that this thread's last identification ran with `keep_output`
/// (taken: a second call gives `None`). The runner takes it after each method.
pub fn take_kept_output() -> Option<CommandOutput> {
    KEPT.with(|k| k.borrow_mut().take())
}

/// The last `most` bytes of the file at `path` (only the end of what may be a large file is
/// read), and how many bytes before them were skipped.
fn read_tail(path: &Path, most: u64) -> std::io::Result<(u64, Vec<u8>)> {
    let mut f = std::fs::File::open(path)?;
    let skip = f.metadata()?.len().saturating_sub(most);
    f.seek(SeekFrom::Start(skip))?;
    let mut bytes = Vec::new();
    f.read_to_end(&mut bytes)?;
    Ok((skip, bytes))
}

/// Keeps the output the command left in `dir` for [`take_kept_output`].
fn keep_output(dir: &Path) {
    let read = |name: &str| {
        match read_tail(&dir.join(name), MAX_KEPT_OUTPUT_BYTES) {
            Ok((0, bytes)) => String::from_utf8_lossy(&bytes).into_owned(),
            Ok((skip, bytes)) => {
                // Cut where a character starts, not inside one.
                let start = bytes
                    .iter()
                    .take(3)
                    .take_while(|&&b| b & 0xC0 == 0x80)
                    .count();
                format!(
                    "[the first {} of {} bytes cut; the last {} kept]\n{}",
                    skip + start as u64,
                    skip + bytes.len() as u64,
                    bytes.len() - start,
                    String::from_utf8_lossy(&bytes[start..])
                )
            }
            Err(e) => format!("[not kept: {e}]\n"),
        }
    };
    let output = CommandOutput {
        stdout: read("stdout.txt"),
        stderr: read("stderr.txt"),
    };
    KEPT.with(|k| *k.borrow_mut() = Some(output));
}

impl Identifier for ExternalCommand {
    fn name(&self) -> &str {
        &self.name
    }

    /// The command's arguments that name files (the scenario made those beside it absolute):
    /// its script, say. A program found on `PATH`, and what the script itself reads, are not.
    fn input_files(&self) -> Vec<std::path::PathBuf> {
        (self.command.iter())
            .map(std::path::PathBuf::from)
            .filter(|p| p.is_absolute() && p.is_file())
            .collect()
    }

    fn command_line(&self) -> Option<Vec<String>> {
        Some(self.command.clone())
    }

    fn keeps_output(&self) -> bool {
        self.keep_output
    }

    fn identify(
        &self,
        nominal: &Robot,
        data: &MeasurementSet,
    ) -> Result<Identified, IdentifierError> {
        if self.keep_output {
            // Replaced by the command's output once it has run: a trial that fails before is
            // kept with nothing.
            KEPT.with(|k| *k.borrow_mut() = Some(CommandOutput::default()));
        }
        let dir = self.make_folder()?;
        let (data_path, urdf_path, out) = (
            dir.path().join("data.csv"),
            dir.path().join("nominal.urdf"),
            dir.path().join("out"),
        );
        // The reason names the files by their placeholders, not by the directory of the
        // moment, so that the same trial fails with the same words (reports are reproducible).
        let places = placeholders(dir.path());
        let fail = |what: String| {
            let mut what = what;
            for (path, placeholder) in &places {
                what = what.replace(path.as_str(), placeholder);
            }
            IdentifierError::Failed(format!("command '{}': {what}", self.name))
        };
        self.write_inputs(nominal, data, &data_path, &urdf_path, &out)
            .map_err(&fail)?;
        let args: Vec<String> = self
            .command
            .iter()
            .map(|a| {
                a.replace("{data}", &data_path.to_string_lossy())
                    .replace("{urdf}", &urdf_path.to_string_lossy())
                    .replace("{out}", &out.to_string_lossy())
            })
            .collect();
        let ran = run(&args, dir.path(), self.timeout);
        if self.keep_output {
            keep_output(dir.path());
        }
        ran.map_err(&fail)?;
        let model = read_calibrated(&out, dir.path(), nominal, data).map_err(&fail)?;
        Ok(Identified {
            identification: Identification {
                model,
                fits: Vec::new(),
                compensation: None,
                held: Vec::new(),
            },
            refine: None,
        })
    }
}

impl ExternalCommand {
    /// The trial's folder of the command, or why it cannot be made.
    fn make_folder(&self) -> Result<crate::stop::TempFolder, IdentifierError> {
        // A stop kills the command and removes this folder (crate::stop).
        crate::stop::temp_folder("rig-external-").map_err(|e| {
            // The error names the folder's random name: only its cause is given, so that every
            // trial fails with the same words.
            // tempfile's error reads "{cause} at path {folder}".
            let text = e.to_string();
            let cause = text
                .split(" at path ")
                .next()
                .unwrap_or_default()
                .to_string();
            IdentifierError::Failed(format!(
                "command '{}': cannot make its directory in {} (TMPDIR): {cause}",
                self.name,
                std::env::temp_dir().display()
            ))
        })
    }

    /// Writes the command's inputs: the data file at `data_path`, the nominal URDF at
    /// `urdf_path`, and the empty folder `out`.
    fn write_inputs(
        &self,
        nominal: &Robot,
        data: &MeasurementSet,
        data_path: &Path,
        urdf_path: &Path,
        out: &Path,
    ) -> Result<(), String> {
        let mut csv = Vec::new();
        let format = crate::measure::measurement::FileFormat {
            couplings: self.couplings.clone(),
            ..Default::default()
        };
        data.write_csv_as(&mut csv, nominal, &format)
            .map_err(|e| format!("cannot write its data: {e}"))?;
        let urdf = crate::model::urdf::to_string(nominal)
            .map_err(|e| format!("cannot write the nominal URDF: {e}"))?;
        std::fs::write(data_path, csv)
            .and_then(|()| std::fs::write(urdf_path, urdf))
            .and_then(|()| std::fs::create_dir(out))
            .map_err(|e| format!("cannot write its files: {e}"))
    }
}

/// Each path of the command's folder `dir` a reason may name, as given and as the command sees
/// it (TMPDIR may be a symbolic link), with the placeholder that replaces it.
fn placeholders(dir: &Path) -> Vec<(String, &'static str)> {
    let mut places = Vec::new();
    let real = std::fs::canonicalize(dir).ok();
    for base in std::iter::once(dir).chain(real.as_deref()) {
        for (name, placeholder) in [
            ("data.csv", "{data}"),
            ("nominal.urdf", "{urdf}"),
            ("out", "{out}"),
        ] {
            places.push((base.join(name).to_string_lossy().into_owned(), placeholder));
        }
        places.push((base.to_string_lossy().into_owned(), "{dir}"));
    }
    places
}

/// The model of the calibrated robot the command wrote in `out` (run in `dir`), held to the
/// nominal robot and to the frame contract ([`check_frame`]).
fn read_calibrated(
    out: &Path,
    dir: &Path,
    nominal: &Robot,
    data: &MeasurementSet,
) -> Result<CpcModel, String> {
    let calibrated = out.join("calibrated.urdf");
    // Whatever is there (a link, a FIFO, a folder, a huge file) is read by the URDF reader,
    // which says what it is; only nothing at all is "wrote no".
    if std::fs::symlink_metadata(&calibrated).is_err() {
        return Err(format!(
            "wrote no {{out}}/calibrated.urdf{}",
            stderr_tail(dir)
        ));
    }
    let model = read_model(&calibrated, nominal, data).map_err(|why| {
        format!(
            "{{out}}/calibrated.urdf is not the nominal robot calibrated: {why}{}",
            stderr_tail(dir)
        )
    })?;
    check_frame(&model, nominal, data)
        .map_err(|why| format!("{{out}}/calibrated.urdf {why}{}", stderr_tail(dir)))?;
    Ok(model)
}

/// Runs `args` in `dir` with its output to files there, in a process group of its own: killed
/// with everything it started after `timeout`, and whatever it left running killed when it
/// ends (a stop of the rig kills the group too: [`crate::stop::spawn`]).
fn run(args: &[String], dir: &Path, timeout: Duration) -> Result<(), String> {
    let (program, rest) = args.split_first().ok_or("is empty")?;
    let file = |name: &str| {
        std::fs::File::create(dir.join(name)).map_err(|e| format!("cannot open its {name}: {e}"))
    };
    let mut command = Command::new(program);
    command
        .args(rest)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(file("stdout.txt")?)
        .stderr(file("stderr.txt")?);
    let mut spawned = crate::stop::spawn(&mut command)
        .map_err(|e| format!("cannot start {}: {e}", quoted(program)))?;
    let exited = spawned
        .wait_exit_until(Instant::now() + timeout)
        .map_err(|e| format!("cannot be waited for: {e}"))?;
    let status = (spawned.finish()).map_err(|e| format!("cannot be waited for: {e}"))?;
    if !exited {
        return Err(format!(
            "timed out after {} s and was killed{}",
            check::show(timeout.as_secs_f64()),
            stderr_tail(dir)
        ));
    }
    if !status.success() {
        return Err(format!("failed ({status}){}", stderr_tail(dir)));
    }
    Ok(())
}

/// `text` in quotes with its control characters escaped ([`crate::check::escape`]), as a message
/// shows what a user or a program wrote.
fn quoted(text: &str) -> String {
    format!("'{}'", check::escape(text))
}

/// The last [`STDERR_LINES`] lines of the command's standard error in `dir`, as `: …` (empty
/// when it wrote none).
fn stderr_tail(dir: &Path) -> String {
    let Ok((_, bytes)) = read_tail(&dir.join("stderr.txt"), STDERR_READ_BYTES) else {
        return String::new();
    };
    let text = String::from_utf8_lossy(&bytes);
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    if lines.is_empty() {
        return String::new();
    }
    let tail =
        check::escape(&lines[lines.len().saturating_sub(STDERR_LINES)..].join(" | ")).into_owned();
    let tail: String = if tail.chars().count() > STDERR_CHARS {
        let skip = tail.chars().count() - STDERR_CHARS;
        format!("…{}", tail.chars().skip(skip).collect::<String>())
    } else {
        tail
    };
    format!("; its standard error ends: {tail}")
}

/// How many times farther a calibrated robot's predictions may miss its calibration points than
/// they do once moved by the best rigid motion, before its root is taken for another frame than
/// the measurement frame.
pub const FRAME_MISS_RATIO: f64 = 10.0;
/// The least RMS miss, m, refused as a frame error (1 mm: below it, a genuine identification's
/// error in where the robot stands is scored as it is, as any other error).
pub const FRAME_MISS_MIN_M: f64 = 1e-3;

/// Refuses a model whose predictions miss the calibration points of `data` by far more than the
/// same predictions moved rigidly do ([`FRAME_MISS_RATIO`], [`FRAME_MISS_MIN_M`]): its shape
/// fits and its frame does not, which is a URDF left in another frame (the robot's base, say)
/// than the measurement frame the contract asks for. A model that fits badly in any frame is
/// scored as it is.
fn check_frame(model: &CpcModel, nominal: &Robot, data: &MeasurementSet) -> Result<(), String> {
    let (mut predicted, mut measured) = (Vec::new(), Vec::new());
    for s in data.samples.iter().filter(|s| s.q.len() == model.dof()) {
        let points = model.end_points(&s.q);
        for p in &s.points {
            if let Some(&at) =
                (model.end_index(&nominal.link(p.end).name)).and_then(|e| points.get(e))
            {
                predicted.push(at);
                measured.push(p.point_in_world);
            }
        }
    }
    let rms = |a: &[nalgebra::Point3<f64>]| {
        let sum: f64 = a
            .iter()
            .zip(&measured)
            .map(|(x, y)| (x - y).norm_squared())
            .sum();
        (sum / a.len().max(1) as f64).sqrt()
    };
    let miss = rms(&predicted);
    let Some(moved) = crate::measure::plate::rigid_fit(&predicted, &measured) else {
        return Ok(());
    };
    let aligned: Vec<_> = predicted.iter().map(|p| moved * p).collect();
    let miss_aligned = rms(&aligned);
    if miss <= FRAME_MISS_MIN_M || miss <= FRAME_MISS_RATIO * miss_aligned {
        return Ok(());
    }
    Err(format!(
        "misses its calibration points by {} mm RMS, and by {} mm once moved rigidly (by {} mm \
         and {}°): is its root the measurement frame, with where the robot stands identified? \
         Accepted: a root link at the instrument's origin, or the rig's root '{}' on a fixed \
         joint '{}' to the robot's base (as rig identify --out writes \
         calibrated_measurement_frame.urdf)",
        check::show(miss * 1e3),
        check::show(miss_aligned * 1e3),
        check::show(moved.translation.vector.norm() * 1e3),
        check::show(moved.rotation.angle().to_degrees()),
        crate::model::robot::MEASUREMENT_FRAME_LINK,
        crate::model::robot::MEASUREMENT_FRAME_JOINT,
    ))
}

/// The CPC model of the calibrated robot at `path`, with the nominal's joints in its order and
/// the ends `data` measures.
fn read_model(path: &Path, nominal: &Robot, data: &MeasurementSet) -> Result<CpcModel, String> {
    let calibrated = crate::model::urdf::load(path).map_err(|e| e.to_string())?;
    if calibrated.dof() != nominal.dof() {
        return Err(format!(
            "has {} movable joints, the nominal {}",
            calibrated.dof(),
            nominal.dof()
        ));
    }
    for m in 0..nominal.dof() {
        let (want, got) = (nominal.movable(m), calibrated.movable(m));
        if want.name != got.name || want.kind.is_rotary() != got.kind.is_rotary() {
            return Err(format!(
                "movable joint {m} is '{}' ({}), the nominal's '{}' ({})",
                got.name, got.kind, want.name, want.kind
            ));
        }
    }
    let ends = measured_ends(nominal, data)
        .into_iter()
        .map(|e| {
            let name = &nominal.link(e).name;
            calibrated
                .link_index(name)
                .ok_or_else(|| format!("has no link '{name}', a measured end of the nominal"))
        })
        .collect::<Result<Vec<LinkIndex>, String>>()?;
    CpcModel::from_robot(&calibrated, &Isometry3::identity(), &ends).map_err(|e| e.to_string())
}

//! Shard reports and their merge: what `rig scenario FILE --shard K/N` writes, and how
//! `rig merge` puts the shards back together into the run one process would have made.
//!
//! A shard report is a report directory ([`super::output::ReportDir`], kind `shard`) holding
//!
//! * `shard.json`, its [`Manifest`]: the rig's version, the scenario file and its robot URDF with
//!   their SHA-256, K and N, and the (sweep point, trial) pairs the shard ran;
//! * `outcomes.json`: every trial's outcome as the runner gave it (measurements, views, bounds,
//!   each method's model and scores, or its failure's text), numbers written so that they read
//!   back bit for bit (checked before the shard is written);
//! * `trials.csv`, `nongeometric.csv` and `data/`: the shard's rows and measurement files, as in a
//!   scenario's report, for a look before the merge.
//!
//! The merge checks that the shards come from one rig version, one scenario file (unchanged
//! since) and one N, and that every shard is there exactly once with the trials it should have;
//! it re-derives each trial's true robot from the scenario (it is a function of the seed), and
//! hands the run to [`super::summarize`] and [`super::write`] as `rig scenario` does, so the
//! merged report is byte-identical to a single run's. A failed method's reason comes back as
//! its text ([`MethodError::Failed`](crate::experiment::runner::MethodError::Failed)), which is all a report shows of it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::output::{self, ReportDir};
use super::{ReportError, format_err};
use crate::experiment::runner::{RunResult, TrialOutcome};
use crate::experiment::scenario::{self, ScenarioError, ScenarioSet};
use crate::experiment::shard::{MAX_SHARDS, Shard, ShardError, order};

mod stored;

pub use stored::MAX_FIGURE;
use stored::{PointPlan, StoredTrial};

/// The manifest file of a shard report.
pub const SHARD_FILE: &str = "shard.json";
/// The trial outcomes of a shard report.
pub const OUTCOMES_FILE: &str = "outcomes.json";
/// The report kind of a shard ([`output::MANIFEST`]).
pub const KIND: &str = "shard";
/// The version of the shard files' layout.
const FORMAT: u32 = 1;
/// The largest `shard.json` read (its trial list: about 12 bytes per trial).
const MAX_MANIFEST_BYTES: u64 = 16 << 20;
/// The largest `outcomes.json` read: 16 GiB (a trial of the head takes about 130 kB).
const MAX_OUTCOMES_BYTES: u64 = 16 << 30;
/// The most trials (sweep points × trials) a run may have: what a scenario file may ask for.
pub const MAX_JOBS: usize = crate::check::MAX_TRIALS * crate::check::MAX_SWEEP_VALUES;

/// A file a run read, and the SHA-256 of its bytes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileDigest {
    /// Its absolute path when the shard ran.
    pub path: String,
    pub sha256: String,
}

impl FileDigest {
    /// The digest of the file at `path` (named by its absolute path when it has one).
    pub fn of(path: &Path) -> std::io::Result<FileDigest> {
        let bytes = crate::input::read(path, crate::input::Kind::Hashed)?;
        let path = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        Ok(FileDigest {
            path: path.display().to_string(),
            sha256: sha256_hex(&bytes),
        })
    }
}

/// The SHA-256 of `bytes`, in lower-case hexadecimal.
fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// What a shard is a part of, and which part: `shard.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub format: u32,
    pub rig_version: String,
    /// The fingerprint of the source the rig was built from (`src/build.rs`).
    pub rig_source: String,
    /// The scenario's name.
    pub scenario: String,
    pub scenario_file: FileDigest,
    /// The robot URDF the scenario names.
    pub robot_file: FileDigest,
    /// The files the scenario's external identifiers name (their scripts).
    pub identifier_files: Vec<FileDigest>,
    /// The mesh files the robot's meshes were read from (absent when none were).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mesh_files: Vec<FileDigest>,
    /// The files the scenario's list plans read (absent when none do).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub plan_files: Vec<FileDigest>,
    /// K, from 0.
    pub shard: usize,
    /// N.
    pub shards: usize,
    /// The trials of all N shards together (sweep points × trials).
    pub jobs: usize,
    /// The (sweep point, trial) pairs this shard ran, in the order of `outcomes.json`.
    pub trials: Vec<(usize, usize)>,
    /// The SHA-256 of `outcomes.json` (empty until the shard is written).
    pub outcomes_sha256: String,
}

/// Why a shard could not be written or the shards merged.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// A file the manifest names could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A shard directory that is not one, or whose files cannot be used.
    #[error("{}: {message}", dir.display())]
    Shard { dir: PathBuf, message: String },
    /// The shards do not make one whole run (missing, duplicated, of different runs).
    #[error("{0}")]
    Set(String),
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error("{0}")]
    Partition(#[from] ShardError),
}

/// The manifest of shard `shard` of `set` (reading the scenario and robot files to hash them).
pub fn manifest(set: &ScenarioSet, shard: Shard) -> Result<Manifest, MergeError> {
    let all = order(set);
    let digest = |path: &Path| {
        FileDigest::of(path).map_err(|source| MergeError::Io {
            path: path.to_path_buf(),
            source,
        })
    };
    Ok(Manifest {
        format: FORMAT,
        rig_version: env!("CARGO_PKG_VERSION").to_string(),
        rig_source: env!("RIG_SOURCE_ID").to_string(),
        scenario: set.name.clone(),
        scenario_file: digest(&set.source)?,
        robot_file: digest(&set.points[0].robot_path)?,
        identifier_files: (set.identifier_files().iter())
            .map(|f| digest(f))
            .collect::<Result<_, _>>()?,
        mesh_files: (set.points[0].mesh_files.iter())
            .map(|f| digest(f))
            .collect::<Result<_, _>>()?,
        plan_files: (set.plan_files().iter())
            .map(|f| digest(f))
            .collect::<Result<_, _>>()?,
        shard: shard.index,
        shards: shard.count,
        jobs: all.len(),
        trials: shard.cut(&all)?,
        outcomes_sha256: String::new(),
    })
}

/// Writes the report of one shard's `run` into `out_dir` (absent, empty or a previous shard
/// report); it appears whole or not at all.
pub fn write(
    set: &ScenarioSet,
    run: &RunResult,
    manifest: &Manifest,
    out_dir: &Path,
) -> Result<(), ReportError> {
    let stored: Vec<StoredTrial> = run.trials.iter().map(StoredTrial::of).collect();
    let ran: Vec<(usize, usize)> = stored.iter().map(|t| (t.point, t.trial)).collect();
    if ran != manifest.trials {
        return Err(format_err(OUTCOMES_FILE)(
            &"the run's trials are not the shard's (a defect of the rig)",
        ));
    }
    let outcomes = serde_json::to_vec(&stored).map_err(|e| format_err(OUTCOMES_FILE)(&e))?;
    // The merge must read back what the run gave, bit for bit (a number that is not finite
    // would not).
    let back: Result<Vec<StoredTrial>, _> = serde_json::from_slice(&outcomes);
    if back.as_ref().ok() != Some(&stored) {
        return Err(format_err(OUTCOMES_FILE)(
            &"a trial's outcome does not read back as it was written (a number that is not finite?)",
        ));
    }
    let manifest = Manifest {
        outcomes_sha256: sha256_hex(&outcomes),
        ..manifest.clone()
    };
    let report = ReportDir::create(out_dir, KIND)?;
    let json = serde_json::to_string_pretty(&manifest).map_err(|e| format_err(SHARD_FILE)(&e))?;
    report.write(SHARD_FILE, (json + "\n").as_bytes())?;
    report.write(OUTCOMES_FILE, &outcomes)?;
    super::files::write_rows(&report, set, run)?;
    report.commit()?;
    Ok(())
}

/// The run the shards in `dirs` make together, with the scenario they ran (read from the path
/// in their manifests, or from `scenario` when given: the file must be unchanged).
pub fn merge(
    dirs: &[PathBuf],
    scenario: Option<&Path>,
) -> Result<(ScenarioSet, RunResult), MergeError> {
    let manifests = dirs
        .iter()
        .map(|dir| read_manifest(dir).map(|m| (dir.as_path(), m)))
        .collect::<Result<Vec<_>, _>>()?;
    let Some((first_dir, first)) = manifests.first() else {
        return Err(MergeError::Set("no shard directories given".into()));
    };
    for (dir, m) in &manifests[1..] {
        same_run(first_dir, first, dir, m)?;
    }
    let mut by_index: BTreeMap<usize, &Path> = BTreeMap::new();
    for (dir, m) in &manifests {
        if let Some(other) = by_index.insert(m.shard, dir) {
            return Err(MergeError::Set(format!(
                "{} and {} are both shard {}/{}: give each shard once",
                other.display(),
                dir.display(),
                m.shard,
                m.shards
            )));
        }
    }
    let missing: Vec<usize> = (0..first.shards)
        .filter(|k| !by_index.contains_key(k))
        .collect();
    if !missing.is_empty() {
        let given: Vec<usize> = by_index.keys().copied().collect();
        return Err(MergeError::Set(format!(
            "shard{} {} of {} {} missing (the directories given hold shard{} {}): run {} (rig scenario {} --shard K/{}) and merge them all",
            if missing.len() == 1 { "" } else { "s" },
            runs(&missing),
            first.shards,
            if missing.len() == 1 { "is" } else { "are" },
            if given.len() == 1 { "" } else { "s" },
            runs(&given),
            if missing.len() == 1 { "it" } else { "them" },
            first.scenario_file.path,
            first.shards,
        )));
    }
    let set = read_scenario(first, scenario)?;
    let all = order(&set);
    // Before anything is sized by it.
    for (dir, m) in &manifests {
        if m.jobs != all.len() {
            return Err(shard_error(
                dir,
                format!(
                    "{SHARD_FILE}: jobs is {}, and the scenario has {} trials (sweep points × trials)",
                    m.jobs,
                    all.len()
                ),
            ));
        }
    }
    let plans: Vec<PointPlan> = set.points.par_iter().map(PointPlan::of).collect();
    // The shards are read in parallel; the first error in the order given is reported.
    let read: Vec<Result<Vec<TrialOutcome>, MergeError>> = manifests
        .par_iter()
        .map(|(dir, m)| shard_outcomes(&set, &plans, &all, dir, m))
        .collect();
    let mut trials = Vec::with_capacity(all.len());
    for outcomes in read {
        trials.extend(outcomes?);
    }
    trials.sort_by_key(|t| (t.point, t.trial));
    Ok((set, RunResult { trials }))
}

/// The trials of the shard in `dir` (manifest `m`) as outcomes of `set`, whose sweep points'
/// plans are `plans` and whose jobs in [`order`] are `all`; each stored trial checked
/// ([`stored`]).
fn shard_outcomes(
    set: &ScenarioSet,
    plans: &[PointPlan],
    all: &[(usize, usize)],
    dir: &Path,
    m: &Manifest,
) -> Result<Vec<TrialOutcome>, MergeError> {
    let shard = Shard {
        index: m.shard,
        count: m.shards,
    };
    let jobs = (shard.cut(all)).map_err(|e| shard_error(dir, format!("{SHARD_FILE}: {e}")))?;
    if jobs != m.trials {
        return Err(shard_error(
            dir,
            format!("{SHARD_FILE}: its trials are not those of shard {shard} of the scenario"),
        ));
    }
    let outcomes: Vec<Result<TrialOutcome, String>> = (read_outcomes(dir, m)?.into_par_iter())
        .map(|stored| stored.outcome(set, plans))
        .collect();
    (outcomes.into_iter())
        .map(|o| o.map_err(|e| shard_error(dir, format!("{OUTCOMES_FILE}: {e}"))))
        .collect()
}

/// Ascending shard numbers as runs: `0-3, 5, 7-9`.
fn runs(numbers: &[usize]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < numbers.len() {
        let mut j = i;
        while j + 1 < numbers.len() && numbers[j + 1] == numbers[j] + 1 {
            j += 1;
        }
        parts.push(match j - i {
            0 => numbers[i].to_string(),
            1 => format!("{}, {}", numbers[i], numbers[j]),
            _ => format!("{}-{}", numbers[i], numbers[j]),
        });
        i = j + 1;
    }
    parts.join(", ")
}

fn shard_error(dir: &Path, message: String) -> MergeError {
    MergeError::Shard {
        dir: dir.to_path_buf(),
        message,
    }
}

/// The manifest of the shard report in `dir`, refusing a directory that is not one and a shard
/// of another rig version.
fn read_manifest(dir: &Path) -> Result<Manifest, MergeError> {
    let err = |message: String| shard_error(dir, message);
    match output::report_kind(dir) {
        Some(kind) if kind == KIND => {}
        Some(kind) => {
            return Err(err(format!(
                "holds a report of rig {kind}, not a shard (rig scenario FILE --shard K/N writes one)"
            )));
        }
        None if dir.exists() && !dir.is_dir() => {
            return Err(err("is not a directory (a shard report is one)".into()));
        }
        None if !dir.is_dir() => return Err(err("no such directory".into())),
        None => {
            return Err(err(format!(
                "is not a shard report of the rig (it has no {} naming it one)",
                output::MANIFEST
            )));
        }
    }
    let bytes = read_file(dir, SHARD_FILE, MAX_MANIFEST_BYTES)?;
    let m: Manifest =
        serde_json::from_slice(&bytes).map_err(|e| err(format!("{SHARD_FILE}: {e}")))?;
    if m.format != FORMAT {
        return Err(err(format!(
            "{SHARD_FILE}: format {}, this rig reads format {FORMAT}",
            m.format
        )));
    }
    let version = env!("CARGO_PKG_VERSION");
    if m.rig_version != version {
        return Err(err(format!(
            "written by rig {}, and this is rig {version}: run every shard and the merge with one version of the rig",
            m.rig_version
        )));
    }
    let source = env!("RIG_SOURCE_ID");
    if m.rig_source != source {
        return Err(err(format!(
            "written by a rig built from other source (fingerprint {}, this rig's {source}): run every shard and the merge with one build of the rig",
            m.rig_source
        )));
    }
    if m.jobs > MAX_JOBS {
        return Err(err(format!(
            "{SHARD_FILE}: jobs is {}, more than the {MAX_JOBS} trials a run may have ({} trials × {} sweep values)",
            m.jobs,
            crate::check::MAX_TRIALS,
            crate::check::MAX_SWEEP_VALUES
        )));
    }
    if m.shards == 0 || m.shards > MAX_SHARDS || m.shards > m.jobs || m.shard >= m.shards {
        return Err(err(format!(
            "{SHARD_FILE}: shard {} of {} of {} trials is not a shard (1 to {MAX_SHARDS} shards of at least a trial each)",
            m.shard, m.shards, m.jobs
        )));
    }
    if m.trials.len() > m.jobs {
        return Err(err(format!(
            "{SHARD_FILE}: {} trials of a run of {}",
            m.trials.len(),
            m.jobs
        )));
    }
    Ok(m)
}

/// The bytes of the regular file `name` in the shard directory `dir`, refused beyond `limit`
/// bytes (and anything that is not a regular file: a device or a pipe could be endless).
fn read_file(dir: &Path, name: &str, limit: u64) -> Result<Vec<u8>, MergeError> {
    use std::io::Read as _;
    let err = |message: String| shard_error(dir, format!("{name}: {message}"));
    let path = dir.join(name);
    let meta = std::fs::metadata(&path).map_err(|e| err(e.to_string()))?;
    if !meta.is_file() {
        return Err(err("is not a regular file".into()));
    }
    if meta.len() > limit {
        return Err(err(format!(
            "{} bytes, more than the {limit} it may have",
            meta.len()
        )));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(&path)
        .and_then(|f| f.take(limit + 1).read_to_end(&mut bytes))
        .map_err(|e| err(e.to_string()))?;
    if bytes.len() as u64 > limit {
        return Err(err(format!("more than the {limit} bytes it may have")));
    }
    Ok(bytes)
}

/// Refuses a shard (`dir`, `m`) of another run than the first (`first_dir`, `first`).
fn same_run(
    first_dir: &Path,
    first: &Manifest,
    dir: &Path,
    m: &Manifest,
) -> Result<(), MergeError> {
    let describe = |m: &Manifest| {
        format!(
            "scenario '{}' ({}, sha256 {}; robot {}, sha256 {})",
            m.scenario,
            m.scenario_file.path,
            short(&m.scenario_file.sha256),
            m.robot_file.path,
            short(&m.robot_file.sha256)
        )
    };
    let shas = |m: &Manifest| -> Vec<String> {
        (std::iter::once(&m.scenario_file).chain(&m.identifier_files))
            .chain(std::iter::once(&m.robot_file))
            .map(|f| f.sha256.clone())
            .collect()
    };
    if m.scenario != first.scenario || shas(m) != shas(first) {
        return Err(shard_error(
            dir,
            format!(
                "a shard of another run than {}: {} against {}",
                first_dir.display(),
                describe(m),
                describe(first)
            ),
        ));
    }
    if m.shards != first.shards || m.jobs != first.jobs {
        return Err(shard_error(
            dir,
            format!(
                "shard {}/{} of {} trials, and {} is shard {}/{} of {}: merge the shards of one run, cut into one N",
                m.shard,
                m.shards,
                m.jobs,
                first_dir.display(),
                first.shard,
                first.shards,
                first.jobs
            ),
        ));
    }
    Ok(())
}

/// The first 12 hexadecimal digits of a digest.
fn short(sha256: &str) -> &str {
    sha256.get(..12).unwrap_or(sha256)
}

/// The scenario the shards ran: the file at `path` (else the manifest's), which must hash as
/// it did, as must its robot.
fn read_scenario(m: &Manifest, path: Option<&Path>) -> Result<ScenarioSet, MergeError> {
    let named = path.is_some();
    let path = path.map_or_else(|| PathBuf::from(&m.scenario_file.path), Path::to_path_buf);
    let hint = if named {
        ""
    } else {
        " (if the scenario file has moved, name it with --scenario)"
    };
    let cannot = |e: String| {
        MergeError::Set(format!(
            "{}: cannot read the scenario the shards ran: {e}{hint}",
            path.display()
        ))
    };
    match std::fs::metadata(&path) {
        Ok(meta) if !meta.is_file() => return Err(cannot("not a regular file".into())),
        Err(e) => return Err(cannot(e.to_string())),
        Ok(_) => {}
    }
    let bytes = crate::input::read(&path, crate::input::Kind::Scenario)
        .map_err(|e| cannot(std::io::Error::from(e).to_string()))?;
    let sha = sha256_hex(&bytes);
    if sha != m.scenario_file.sha256 {
        return Err(MergeError::Set(format!(
            "{}: not the scenario file the shards ran: its sha256 is {}, theirs {} ({}); has it changed since?",
            path.display(),
            short(&sha),
            short(&m.scenario_file.sha256),
            m.scenario_file.path
        )));
    }
    let set = scenario::load(&path)?;
    // The robot and the identifiers' files, as the shards saw them.
    let now: Vec<PathBuf> = std::iter::once(set.points[0].robot_path.clone())
        .chain(set.identifier_files())
        .collect();
    let then: Vec<&FileDigest> = std::iter::once(&m.robot_file)
        .chain(&m.identifier_files)
        .collect();
    if now.len() != then.len() {
        return Err(MergeError::Set(format!(
            "{}: its external identifiers name {} files, and when the shards ran {}",
            path.display(),
            now.len() - 1,
            then.len() - 1
        )));
    }
    let meshes = &set.points[0].mesh_files;
    let plans = set.plan_files();
    let read_from = [
        ("its robot's meshes are read", meshes, &m.mesh_files),
        ("its list plans are read", &plans, &m.plan_files),
    ];
    for (what, now, then) in read_from {
        if now.len() != then.len() {
            return Err(MergeError::Set(format!(
                "{}: {what} from {} files, and when the shards ran from {}",
                path.display(),
                now.len(),
                then.len()
            )));
        }
    }
    let others = meshes
        .iter()
        .zip(&m.mesh_files)
        .chain(plans.iter().zip(&m.plan_files));
    for (file, was) in now.iter().zip(then).chain(others) {
        same_file(file, was)?;
    }
    Ok(set)
}

/// The file at `file` hashes as it did when the shards ran (`was`).
fn same_file(file: &Path, was: &FileDigest) -> Result<(), MergeError> {
    let digest = FileDigest::of(file).map_err(|source| MergeError::Io {
        path: file.to_path_buf(),
        source,
    })?;
    if digest.sha256 != was.sha256 {
        return Err(MergeError::Set(format!(
            "{}: not the file the shards ran: its sha256 is {}, theirs {} ({}); has it changed since?",
            file.display(),
            short(&digest.sha256),
            short(&was.sha256),
            was.path
        )));
    }
    Ok(())
}

/// The stored trials of the shard in `dir`, which must be those its manifest `m` names.
fn read_outcomes(dir: &Path, m: &Manifest) -> Result<Vec<StoredTrial>, MergeError> {
    let err = |message: String| shard_error(dir, format!("{OUTCOMES_FILE}: {message}"));
    let bytes = read_file(dir, OUTCOMES_FILE, MAX_OUTCOMES_BYTES)?;
    let sha = sha256_hex(&bytes);
    if sha != m.outcomes_sha256 {
        return Err(err(format!(
            "its sha256 is {}, and its {SHARD_FILE} says {}: the shard was altered or damaged since it ran; run it again",
            short(&sha),
            short(&m.outcomes_sha256)
        )));
    }
    let stored: Vec<StoredTrial> =
        serde_json::from_slice(&bytes).map_err(|e| err(e.to_string()))?;
    let held: Vec<(usize, usize)> = stored.iter().map(|t| (t.point, t.trial)).collect();
    if held != m.trials {
        return Err(err(format!(
            "holds other trials ({} of them) than the {} its {SHARD_FILE} names",
            held.len(),
            m.trials.len()
        )));
    }
    Ok(stored)
}

#[cfg(test)]
mod tests {
    #[test]
    fn shard_numbers_are_said_as_runs() {
        assert_eq!(super::runs(&[]), "");
        assert_eq!(super::runs(&[4]), "4");
        assert_eq!(super::runs(&[0, 1, 3, 5, 6, 7, 9]), "0, 1, 3, 5-7, 9");
        let all: Vec<usize> = (0..100_000).filter(|&k| k != 17).collect();
        assert_eq!(super::runs(&all), "0-16, 18-99999");
    }
}

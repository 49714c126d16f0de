//! Scenario files: a TOML description of a whole rig run, deserialised raw (every key known,
//! units in the key names) and validated once into a typed [`Scenario`]. A `[sweep]` table
//! varies one numeric key over a list of values; each value gives its own validated scenario.
//!
//! Every key, its unit and its default are documented in `scenarios/README.md`. Errors name the
//! file and the key (`noisy.toml: camera.noise_px: ...`).
//!
//! The file as written is `raw`'s; one validator per section turns it into the scenario:
//! `meshes` (the robot with its meshes read, `meshes` and `[packages]`), `methods`, `instrument` (`[camera]` or `[tracker]`), `targets` (`[[targets]]`,
//! `[placement]`), `nongeometric`, `plan`, `sweep` and `expectations` (`[[expect]]`), each
//! naming a bad key through `keys`; `error` holds [`ScenarioError`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;

use crate::check;
use crate::experiment::plan::Plan;
use crate::experiment::toml_text;
use crate::experiment::visible::Sight;
use crate::input::Kind;
use crate::measure::instrument::Instrument;
use crate::model::coupling::Couplings;
use crate::model::robot::{LinkIndex, Robot};
use crate::truth::nongeometric::NonGeometric;
use crate::truth::perturb::PerturbationSpec;

mod accuracy;
pub(crate) mod error;
mod expectations;
mod instrument;
mod keys;
mod list;
mod meshes;
mod methods;
mod nongeometric;
mod payloads;
mod plan;
mod raw;
mod sweep;
mod targets;
mod visible;

pub use accuracy::{AccuracyTest, TestPose};
pub use error::ScenarioError;
pub use instrument::Measurement;
use keys::Keys;
use raw::{RawScenario, RawTruth};

pub use crate::experiment::expect::Expectation;
/// The identification methods (they live in `identify`; re-exported for scenario files).
pub use crate::identify::Method;
pub use crate::identify::identifier::MethodSpec;

/// A validated scenario (one point of a sweep).
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub description: Option<String>,
    pub robot_path: PathBuf,
    pub robot: Robot,
    /// The mesh files the robot's meshes were read from (none with `meshes = "ignore"`).
    pub mesh_files: Vec<PathBuf>,
    pub seed: u64,
    pub trials: usize,
    pub methods: Vec<MethodSpec>,
    pub truth: PerturbationSpec,
    /// Draw a new true robot for every trial (else one for all).
    pub truth_per_trial: bool,
    /// Non-geometric error simulated by physics; `None`: pure kinematics, no physics.
    pub physics: Option<NonGeometric>,
    pub measurement: Measurement,
    /// The links measured (the targets, or the default ends), indices into `robot`'s links.
    pub ends: Vec<LinkIndex>,
    /// Whether `ends` are the `[[targets]]` entries, in order (`ends[i]` is `targets[i]`'s),
    /// rather than the default ends.
    pub ends_are_targets: bool,
    /// Where the robot's root stands in the measurement frame.
    pub world_from_root: Isometry3<f64>,
    pub plan: Plan,
    /// The controller's joint values (`[couplings]`): the trials' data files, and an external
    /// identifier's `{data}`, hold them; plans and the built-in methods use the URDF's.
    pub couplings: Couplings,
    /// `[accuracy]`: ISO 9283's test of every model on the true robot.
    pub accuracy: Option<AccuracyTest>,
}

impl Scenario {
    /// Gravity in the measurement frame as the scenario's physics has it (along −z of the
    /// robot's root, which the scenario places), as its trials' data state it; none where it is
    /// weaker than a measurement file states ([`crate::measure::measurement::check_gravity`]).
    pub fn stated_gravity(&self) -> Option<nalgebra::Vector3<f64>> {
        let g =
            (self.physics.as_ref()).map_or(crate::model::loads::STANDARD_GRAVITY, |p| p.gravity);
        let in_world = self.world_from_root.rotation * crate::model::loads::down_root_z(g);
        crate::measure::measurement::check_gravity(&in_world)
            .ok()
            .map(|()| in_world)
    }
}

/// A scenario file: one scenario, or one per value of its sweep.
#[derive(Debug, Clone)]
pub struct ScenarioSet {
    pub name: String,
    pub source: PathBuf,
    /// The swept key and its values, if the file has a `[sweep]`.
    pub sweep: Option<(String, Vec<f64>)>,
    pub points: Vec<Scenario>,
    /// The file's `[[expect]]` tables, in file order.
    pub expectations: Vec<Expectation>,
}

impl ScenarioSet {
    /// The files the scenario's external identifiers name (their scripts), each once, in the
    /// order of the methods.
    pub fn identifier_files(&self) -> Vec<PathBuf> {
        let mut files: Vec<PathBuf> = Vec::new();
        for f in (self.points.iter().flat_map(|s| &s.methods)).flat_map(|m| m.input_files()) {
            if !files.contains(&f) {
                files.push(f);
            }
        }
        files
    }

    /// Every file a run of the scenario reads: the scenario file, its robot URDF, the robot's
    /// mesh files, the files its external identifiers name and its list plans' files. A command's outputs must not
    /// replace them.
    pub fn input_files(&self) -> Vec<PathBuf> {
        let mut files = vec![self.source.clone(), self.points[0].robot_path.clone()];
        files.extend(self.points[0].mesh_files.iter().cloned());
        files.extend(self.identifier_files());
        files.extend(self.plan_files());
        files
    }

    /// The files the scenario's list plans read, each once, in the order of the sweep points.
    pub fn plan_files(&self) -> Vec<PathBuf> {
        let mut files: Vec<PathBuf> = Vec::new();
        for f in self.points.iter().filter_map(|s| s.plan.list.as_ref()) {
            if !files.contains(&f.file) {
                files.push(f.file.clone());
            }
        }
        files
    }
}

/// Finds a scenario file: the path as given, or a bare name in `scenarios/`.
pub fn resolve(name: &Path) -> PathBuf {
    if name.exists() || name.components().count() > 1 {
        return name.to_path_buf();
    }
    let in_dir = Path::new("scenarios").join(name);
    if in_dir.exists() {
        return in_dir;
    }
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name);
    if shipped.exists() {
        return shipped;
    }
    name.to_path_buf()
}

/// Reads and validates a scenario file.
pub fn load(path: &Path) -> Result<ScenarioSet, ScenarioError> {
    let text = crate::input::read_to_string(path, Kind::Scenario)?;
    parse(&text, path)
}

/// Parses and validates scenario text; `path` names the file in errors and anchors relative
/// paths (the robot URDF is found relative to the scenario file's directory).
pub fn parse(text: &str, path: &Path) -> Result<ScenarioSet, ScenarioError> {
    let file = path.display().to_string();
    // First the file as written, for messages with line numbers.
    let mut raw: RawScenario =
        toml::from_str(text).map_err(|e| toml_text::error(&file, text, &e))?;
    toml_text::check_floats(text, &file)?;
    let base_dir = path.parent().unwrap_or(Path::new("."));
    let robot_path = base_dir.join(&raw.robot);
    let (robot, mesh_files) =
        meshes::load_robot(&Keys { file: &file }, &raw, base_dir, &robot_path)?;
    let name = scenario_name(raw.name.as_deref(), path, &file)?;
    let raw_expect = raw.expect.clone();
    let point = |raw| {
        validate(
            raw,
            &file,
            &name,
            base_dir,
            robot_path.clone(),
            robot.clone(),
        )
        .map(|s| Scenario {
            mesh_files: mesh_files.clone(),
            ..s
        })
    };
    let (sweep, points) = match raw.sweep.take() {
        None => (None, vec![point(raw)?]),
        Some(s) => {
            let tracker = raw.tracker.is_some();
            let points = sweep::points(text, &file, (&s.key, &s.values), tracker, point)?;
            (Some((s.key, s.values)), points)
        }
    };
    // The methods are not numeric, so no sweep changes them: the first point's are every point's.
    let methods = points.first().map_or(&[][..], |p| &p.methods[..]);
    // Without a sweep the metrics may name the targets' links (the point's robot carries them).
    let (robot, values) = match &sweep {
        None => (&points[0].robot, None),
        Some((_, values)) => (&robot, Some(&values[..])),
    };
    let accuracy = points.iter().all(|p| p.accuracy.is_some());
    let expectations =
        expectations::validate_expectations(&raw_expect, &file, robot, methods, values, accuracy)?;
    Ok(ScenarioSet {
        name,
        source: path.to_path_buf(),
        sweep,
        points,
        expectations,
    })
}

/// The scenario's name: `name` as given, or the file's stem. It becomes a folder under
/// `results/`, so it must be a plain word.
fn scenario_name(name: Option<&str>, path: &Path, file: &str) -> Result<String, ScenarioError> {
    let name_error = |message: String| ScenarioError::Key {
        file: file.to_string(),
        key: "name".into(),
        message,
    };
    if let Some(n) = name {
        crate::check::plain_name(n).map_err(|why| {
            name_error(format!("{why} (it names the report folder results/<name>)"))
        })?;
        return Ok(n.to_string());
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "scenario".into());
    crate::check::plain_name(&stem).map_err(|why| {
        name_error(format!(
            "the file name's stem {why}, so it cannot name the report folder: give the scenario a name"
        ))
    })?;
    Ok(stem)
}

/// Validates one scenario (one point of a sweep), section by section.
fn validate(
    raw: RawScenario,
    file: &str,
    name: &str,
    base_dir: &Path,
    robot_path: PathBuf,
    robot: Robot,
) -> Result<Scenario, ScenarioError> {
    let keys = Keys { file };
    validate_trials(&keys, raw.trials, &robot)?;
    // A bare file name's parent is the empty path, which `absolute` refuses: it is `.`.
    let here = if base_dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        base_dir
    };
    let dir = std::path::absolute(here).unwrap_or_else(|_| base_dir.to_path_buf());
    let couplings = validate_couplings(&keys, &raw.couplings, &robot)?;
    let methods = methods::validate_methods(&keys, &raw.methods, &dir, &couplings)?;
    let truth = validate_truth(&keys, &raw.truth)?;
    let (measurement, distance_m) = instrument::validate_measurement(&keys, &raw)?;
    let ends_are_targets = raw.targets.is_some();
    let (robot, ends) =
        targets::validate_targets(&keys, raw.targets.as_deref(), &robot, &measurement)?;
    let physics = nongeometric::validate_nongeometric(&keys, &raw.nongeometric, &robot)?;
    let world_from_root =
        targets::validate_placement(&keys, raw.placement.as_ref(), &robot, &ends, distance_m)?;
    check_methods_measured(&keys, &methods, &measurement)?;
    let sight = match &measurement {
        Measurement::Instrument(i) => Some(Sight::new(&robot, &ends, i, world_from_root)),
        Measurement::Points { .. } => None,
    };
    let plan = plan::validate_plan(
        &keys,
        &raw.plan,
        &robot,
        &ends,
        physics.as_ref(),
        sight.as_ref(),
        (raw.seed, &couplings, &dir),
    )?;
    check_methods_planned(&keys, &methods, &plan, &robot)?;
    let accuracy = accuracy::validate_accuracy(
        &keys,
        raw.accuracy.as_ref(),
        &robot,
        &ends,
        &world_from_root,
        &plan,
        sight.as_ref(),
    )?;
    Ok(Scenario {
        name: name.to_string(),
        description: raw.description,
        robot_path,
        robot,
        mesh_files: vec![],
        seed: raw.seed,
        trials: raw.trials,
        methods,
        truth,
        truth_per_trial: raw.truth.per_trial,
        physics,
        measurement,
        ends,
        ends_are_targets,
        world_from_root,
        plan,
        couplings,
        accuracy,
    })
}

/// `[couplings]`: each `NAME = "EXPR"` parsed for `robot`, the whole map invertible.
fn validate_couplings(
    keys: &Keys,
    raw: &BTreeMap<String, String>,
    robot: &Robot,
) -> Result<Couplings, ScenarioError> {
    let texts: Vec<String> = raw.iter().map(|(k, v)| format!("{k}={v}")).collect();
    for (name, text) in raw.keys().zip(&texts) {
        Couplings::parse(std::slice::from_ref(text), robot)
            .map_err(|e| keys.error(&format!("couplings.{name}"), e.message))?;
    }
    Couplings::parse(&texts, robot).map_err(|e| keys.error("couplings", e.message))
}

/// `trials`, and a robot with something to calibrate.
fn validate_trials(keys: &Keys, trials: usize, robot: &Robot) -> Result<(), ScenarioError> {
    if !(1..=check::MAX_TRIALS).contains(&trials) {
        return Err(keys.error(
            "trials",
            format!("must be from 1 to {} (got {})", check::MAX_TRIALS, trials),
        ));
    }
    if robot.dof() == 0 {
        return Err(keys.error(
            "robot",
            format!(
                "robot '{}' has no movable joint: there is nothing to calibrate",
                robot.name()
            ),
        ));
    }
    Ok(())
}

/// `[truth]`: the geometric perturbation.
fn validate_truth(keys: &Keys, raw: &RawTruth) -> Result<PerturbationSpec, ScenarioError> {
    let truth = PerturbationSpec {
        origin_mm: raw.origin_mm,
        origin_deg: raw.origin_deg,
        axis_deg: raw.axis_deg,
        encoder_deg: raw.encoder_deg,
    };
    truth
        .validate()
        .map_err(|(field, message)| keys.error(&format!("truth.{field}"), message))?;
    Ok(truth)
}

/// The methods that need plate orientations only with a measurement that measures them (the
/// camera's plates).
fn check_methods_measured(
    keys: &Keys,
    methods: &[MethodSpec],
    measurement: &Measurement,
) -> Result<(), ScenarioError> {
    let Some(m) = methods.iter().find(|m| m.needs_orientation()) else {
        return Ok(());
    };
    let without = match measurement {
        Measurement::Points { .. } => "camera.model = \"points\"",
        Measurement::Instrument(Instrument::Tracker(_)) => "the tracker",
        Measurement::Instrument(Instrument::Camera(_)) => return Ok(()),
    };
    Err(keys.error(
        "methods",
        format!(
            "method '{}' needs plate orientations, which {without} does not measure",
            m.name()
        ),
    ))
}

/// A poses plan only with the methods that identify from any configurations (the refining ones).
fn check_methods_planned(
    keys: &Keys,
    methods: &[MethodSpec],
    plan: &Plan,
    robot: &Robot,
) -> Result<(), ScenarioError> {
    let not_refining = methods
        .iter()
        .find(|m| m.builtin().is_some_and(|b| !b.refines()));
    let Some(m) = not_refining else {
        return Ok(());
    };
    let needs = "the refining methods, refined and compensated, identify from any configurations";
    if plan.poses.is_some() {
        return Err(keys.error(
            "methods",
            format!(
                "method '{}' needs every joint's own calibration group, which plan.kind = \"poses\" does not measure ({needs})",
                m.name()
            ),
        ));
    }
    let Some(list) = &plan.list else {
        return Ok(());
    };
    let calibrated = (0..plan.home.len()).filter(|&k| !plan.is_held(k));
    for k in calibrated {
        let group = crate::measure::measurement::Group::Joint(k);
        if !list.configurations.iter().any(|c| c.group == group) {
            return Err(keys.error(
                "methods",
                format!(
                    "method '{}' needs every joint's own calibration group, and the list plan's file lists none for joint '{}' (a group column naming the joint: {needs})",
                    m.name(),
                    robot.movable(k).name
                ),
            ));
        }
    }
    Ok(())
}

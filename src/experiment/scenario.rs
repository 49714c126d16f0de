//! Scenario files: a TOML description of a whole rig run, deserialised raw (every key known,
//! units in the key names) and validated once into a typed [`Scenario`]. A `[sweep]` table
//! varies one numeric key over a list of values; each value gives its own validated scenario.
//!
//! Every key, its unit and its default are documented in `scenarios/README.md`. Errors name the
//! file and the key (`noisy.toml: camera.noise_px: ...`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::check::{self, escape, given, show};
use crate::experiment::plan::{self, Approach, Plan};
use crate::experiment::toml_text;
use crate::input::{InputError, Kind, Location};
use crate::measure::camera::{Intrinsics, StereoRig};
use crate::measure::instrument::{Instrument, TargetKind};
use crate::measure::observe::{MeasurementSystem, ObservationModel, Visibility};
use crate::measure::paper;
use crate::measure::plate::PlateModel;
use crate::measure::render::RenderSettings;
use crate::measure::tracker::Tracker;
use crate::model::robot::{JointRange, Robot};
use crate::model::target::Target;
use crate::truth::nongeometric::{JointPhysics, LinkCompliance, NonGeometric, Quantity, UserUnit};
use crate::truth::perturb::PerturbationSpec;
use nalgebra::Isometry3;

/// A scenario file that cannot be used. Each message is one line: text from the file is shown
/// escaped ([`check::escape`]).
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read ([`crate::input`]).
    #[error(transparent)]
    Input(#[from] InputError),
    /// Not TOML, or not a scenario's keys and types: at the file's line and column, and the
    /// key there when the error points into one ([`crate::experiment::toml_text`]).
    #[error("{at}: {}{}", key.as_ref().map_or(String::new(), |k| format!("{}: ", escape(k))), escape(message))]
    Parse {
        at: Location,
        key: Option<String>,
        message: String,
    },
    #[error("{}: {}: {}", escape(file), escape(key), escape(message))]
    Key {
        file: String,
        key: String,
        message: String,
    },
}

/// The identification methods (they live in `identify`; re-exported for scenario files).
pub use crate::identify::Method;
pub use crate::identify::identifier::MethodSpec;

// ---------------------------------------------------------------------------------------------
// The raw file.

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    description: Option<String>,
    robot: String,
    #[serde(default = "one")]
    seed: u64,
    #[serde(default = "twenty")]
    trials: usize,
    #[serde(default = "point_only")]
    methods: Vec<toml::Value>,
    #[serde(default)]
    truth: RawTruth,
    #[serde(default)]
    nongeometric: RawNonGeometric,
    camera: Option<RawCamera>,
    tracker: Option<RawTracker>,
    targets: Option<Vec<RawTarget>>,
    placement: Option<RawPlacement>,
    #[serde(default)]
    plan: RawPlan,
    sweep: Option<RawSweep>,
    #[serde(default)]
    expect: Vec<RawExpect>,
}

/// One `[[expect]]` table: every key optional here, so that a missing one is named by
/// [`validate_expectations`] with its index.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawExpect {
    metric: Option<String>,
    method: Option<String>,
    min: Option<f64>,
    max: Option<f64>,
    at: Option<f64>,
}

/// An array of exactly `N` values: serde's fixed-size arrays would take the first `N` of a
/// longer TOML array and drop the rest without a word.
fn exact<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    let v = Vec::<T>::deserialize(d)?;
    let n = v.len();
    <[T; N]>::try_from(v).map_err(|_| {
        serde::de::Error::invalid_length(n, &format!("an array of length {N}").as_str())
    })
}

/// [`exact`] for an optional key.
fn exact_opt<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    exact(d).map(Some)
}

fn one() -> u64 {
    1
}
fn twenty() -> usize {
    20
}
fn point_only() -> Vec<toml::Value> {
    vec![toml::Value::String("point".into())]
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawTruth {
    origin_mm: f64,
    origin_deg: f64,
    axis_deg: f64,
    encoder_deg: f64,
    per_trial: bool,
}

impl Default for RawTruth {
    fn default() -> Self {
        let p = PerturbationSpec::default();
        RawTruth {
            origin_mm: p.origin_mm,
            origin_deg: p.origin_deg,
            axis_deg: p.axis_deg,
            encoder_deg: p.encoder_deg,
            per_trial: false,
        }
    }
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJointPhysics {
    backlash_deg: Option<f64>,
    backlash_mm: Option<f64>,
    stiffness_nm_per_rad: Option<f64>,
    stiffness_n_per_m: Option<f64>,
    friction_nm: Option<f64>,
    friction_n: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged, expecting = "a number K or an array [KX, KY, KZ]")]
enum OneOrThree {
    One(f64),
    Three(#[serde(deserialize_with = "exact")] [f64; 3]),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLinkCompliance {
    link: String,
    stiffness_nm_per_rad: OneOrThree,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawNonGeometric {
    preset: String,
    backlash_deg: Option<f64>,
    backlash_mm: Option<f64>,
    stiffness_nm_per_rad: Option<f64>,
    stiffness_n_per_m: Option<f64>,
    friction_nm: Option<f64>,
    friction_n: Option<f64>,
    joints: BTreeMap<String, RawJointPhysics>,
    links: Option<Vec<RawLinkCompliance>>,
    gravity_m_per_s2: Option<f64>,
}

impl Default for RawNonGeometric {
    fn default() -> Self {
        RawNonGeometric {
            preset: "realistic".into(),
            backlash_deg: None,
            backlash_mm: None,
            stiffness_nm_per_rad: None,
            stiffness_n_per_m: None,
            friction_nm: None,
            friction_n: None,
            joints: BTreeMap::new(),
            links: None,
            gravity_m_per_s2: None,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawPlate {
    rows: usize,
    cols: usize,
    pitch_mm: f64,
    disk_diameter_mm: f64,
}

impl Default for RawPlate {
    fn default() -> Self {
        RawPlate {
            rows: paper::PLATE_ROWS,
            cols: paper::PLATE_COLS,
            pitch_mm: paper::PLATE_PITCH_M * 1e3,
            disk_diameter_mm: paper::DISK_DIAMETER_M * 1e3,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawCamera {
    model: String,
    noise_px: f64,
    point_noise_mm: f64,
    baseline_mm: f64,
    focal_mm: f64,
    pixel_um: f64,
    #[serde(deserialize_with = "exact")]
    image_px: [u32; 2],
    distance_mm: f64,
    max_angle_deg: f64,
    min_disks: usize,
    eccentricity_correction: bool,
    plate: RawPlate,
}

impl Default for RawCamera {
    fn default() -> Self {
        RawCamera {
            model: "gaussian".into(),
            noise_px: paper::IMAGE_NOISE_PX,
            point_noise_mm: paper::POINT_NOISE_M * 1e3,
            baseline_mm: paper::BASELINE_M * 1e3,
            focal_mm: paper::FOCAL_LENGTH_M * 1e3,
            pixel_um: paper::PIXEL_PITCH_M * 1e6,
            image_px: paper::IMAGE_SIZE_PX,
            distance_mm: paper::FIXATION_DISTANCE_M * 1e3,
            max_angle_deg: paper::MAX_VIEW_ANGLE_RAD.to_degrees(),
            min_disks: paper::MIN_DISKS,
            eccentricity_correction: paper::ECCENTRICITY_CORRECTION,
            plate: RawPlate::default(),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawTracker {
    range_noise_um: f64,
    range_noise_ppm: f64,
    angle_noise_urad: f64,
    #[serde(deserialize_with = "exact")]
    range_mm: [f64; 2],
    distance_mm: f64,
    acceptance_deg: f64,
    reflector_diameter_mm: f64,
}

impl Default for RawTracker {
    fn default() -> Self {
        let t = Tracker::default();
        RawTracker {
            range_noise_um: t.range_noise_m * 1e6,
            range_noise_ppm: t.range_noise_per_m * 1e6,
            angle_noise_urad: t.angle_noise_rad * 1e6,
            range_mm: [t.min_range_m * 1e3, t.max_range_m * 1e3],
            distance_mm: crate::measure::tracker::DEFAULT_DISTANCE_M * 1e3,
            acceptance_deg: t.acceptance_rad.to_degrees(),
            reflector_diameter_mm: 2.0 * t.reflector_radius_m * 1e3,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTarget {
    link: Option<String>,
    name: Option<String>,
    kind: Option<String>,
    #[serde(default, deserialize_with = "exact_opt")]
    xyz_mm: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_opt")]
    rpy_deg: Option<[f64; 3]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlacement {
    #[serde(default, deserialize_with = "exact_opt")]
    base_xyz_mm: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_opt")]
    base_rpy_deg: Option<[f64; 3]>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged, expecting = "a number R (for ±R) or an array [LO, HI]")]
enum RawRange {
    Symmetric(f64),
    Interval(#[serde(deserialize_with = "exact")] [f64; 2]),
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJointPlan {
    range_deg: Option<RawRange>,
    range_mm: Option<RawRange>,
    home_deg: Option<f64>,
    home_mm: Option<f64>,
    approach: Option<String>,
    pre_travel_deg: Option<f64>,
    pre_travel_mm: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawPlan {
    kind: String,
    poses: Option<usize>,
    samples_per_joint: usize,
    test_configurations: usize,
    range_fraction: f64,
    test_range_fraction: Option<f64>,
    move_earlier_joints: bool,
    approach: String,
    pre_travel_deg: Option<f64>,
    pre_travel_mm: Option<f64>,
    joints: BTreeMap<String, RawJointPlan>,
}

impl Default for RawPlan {
    fn default() -> Self {
        RawPlan {
            kind: "joints".into(),
            poses: None,
            samples_per_joint: plan::DEFAULT_SAMPLES_PER_JOINT,
            test_configurations: plan::DEFAULT_TEST_CONFIGURATIONS,
            range_fraction: plan::DEFAULT_RANGE_FRACTION,
            test_range_fraction: None,
            move_earlier_joints: false,
            approach: "direct".into(),
            pre_travel_deg: None,
            pre_travel_mm: None,
            joints: BTreeMap::new(),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    key: String,
    values: Vec<f64>,
}

// ---------------------------------------------------------------------------------------------
// The validated scenario.

/// How the calibration points are measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Measurement {
    /// The true (physical) points plus Gaussian noise per coordinate, metres.
    Points { noise_m: f64 },
    /// A simulated instrument: the stereo camera or the laser tracker.
    Instrument(Instrument),
}

/// A validated scenario (one point of a sweep).
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub description: Option<String>,
    pub robot_path: PathBuf,
    pub robot: Robot,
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
    pub ends: Vec<usize>,
    /// Where the robot's root stands in the measurement frame.
    pub world_from_root: Isometry3<f64>,
    pub plan: Plan,
}

pub use crate::experiment::expect::Expectation;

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

    /// Every file a run of the scenario reads: the scenario file, its robot URDF and the files
    /// its external identifiers name. A command's outputs must not replace them.
    pub fn input_files(&self) -> Vec<PathBuf> {
        let mut files = vec![self.source.clone(), self.points[0].robot_path.clone()];
        files.extend(self.identifier_files());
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
    let raw: RawScenario = toml::from_str(text).map_err(|e| toml_text::error(&file, text, &e))?;
    toml_text::check_floats(text, &file)?;
    let base_dir = path.parent().unwrap_or(Path::new("."));
    let robot_path = base_dir.join(&raw.robot);
    let robot = crate::model::urdf::load(&robot_path).map_err(|e| ScenarioError::Key {
        file: file.clone(),
        key: "robot".into(),
        message: e.to_string(),
    })?;
    let name = scenario_name(raw.name.as_deref(), path, &file)?;
    let raw_expect = raw.expect.clone();
    let Some(sweep) = &raw.sweep else {
        let point = validate(raw, &file, &name, base_dir, robot_path, robot)?;
        let expectations =
            validate_expectations(&raw_expect, &file, &point.robot, &point.methods, None)?;
        return Ok(ScenarioSet {
            name,
            source: path.to_path_buf(),
            sweep: None,
            points: vec![point],
            expectations,
        });
    };
    let (key, values) = (sweep.key.clone(), sweep.values.clone());
    check_sweep_values(&values, &file)?;
    // A sweep of the instrument the scenario does not use would make one it did not ask for.
    let absent = match key.split('.').next() {
        Some("tracker") if raw.tracker.is_none() => Some("[tracker]"),
        Some("camera") if raw.tracker.is_some() => Some("[camera] (it measures with the tracker)"),
        _ => None,
    };
    if let Some(section) = absent {
        return Err(ScenarioError::Key {
            file: file.clone(),
            key: "sweep.key".into(),
            message: format!("'{key}' is a key of {section}, which this scenario does not have"),
        });
    }
    let mut doc: toml::Table = text
        .parse()
        .map_err(|e| toml_text::error(&file, text, &e))?;
    doc.remove("sweep");
    let mut points = Vec::with_capacity(values.len());
    for &value in &values {
        let raw = sweep_variant(&doc, &key, value, &file)?;
        points.push(validate(
            raw,
            &file,
            &name,
            base_dir,
            robot_path.clone(),
            robot.clone(),
        )?);
    }
    // The methods are not numeric, so no sweep changes them: the first point's are every point's.
    let methods = points.first().map_or(&[][..], |p| &p.methods[..]);
    let expectations = validate_expectations(&raw_expect, &file, &robot, methods, Some(&values))?;
    Ok(ScenarioSet {
        name,
        source: path.to_path_buf(),
        sweep: Some((key, values)),
        points,
        expectations,
    })
}

/// `[[expect]]`: each table's metric known (for a method's figures or a point's), its method
/// one of the scenario's `methods`, at least one finite bound with `min <= max`, and its `at`
/// one of the sweep's `values` (refused without a sweep).
fn validate_expectations(
    raw: &[RawExpect],
    file: &str,
    robot: &Robot,
    methods: &[MethodSpec],
    sweep_values: Option<&[f64]>,
) -> Result<Vec<Expectation>, ScenarioError> {
    let keys = Keys { file };
    let mut out = Vec::with_capacity(raw.len());
    for (i, e) in raw.iter().enumerate() {
        let key = |k: &str| format!("expect[{i}].{k}");
        let method = match &e.method {
            None => None,
            Some(name) => Some(
                methods
                    .iter()
                    .find(|m| m.name() == name)
                    .cloned()
                    .ok_or_else(|| {
                        keys.error(
                            &key("method"),
                            format!(
                                "'{name}' is not one of the scenario's methods ({})",
                                methods
                                    .iter()
                                    .map(|m| m.name())
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        )
                    })?,
            ),
        };
        let Some(metric) = &e.metric else {
            return Err(keys.error(
                &key("metric"),
                "is missing: name the figure to check".into(),
            ));
        };
        crate::experiment::expect::check_metric(metric, method.as_ref())
            .and_then(|()| crate::experiment::expect::check_computed(metric, methods))
            .map_err(|e| keys.error(&key("metric"), e.to_string()))?;
        if let Some((name, _, _)) = crate::experiment::expect::nongeometric_metric(metric) {
            check_nongeometric_name(robot, name).map_err(|why| keys.error(&key("metric"), why))?;
        }
        for (k, v) in [("min", e.min), ("max", e.max), ("at", e.at)] {
            if let Some(v) = v.filter(|v| !v.is_finite()) {
                return Err(keys.error(&key(k), format!("must be finite (got {v})")));
            }
        }
        match (e.min, e.max) {
            (None, None) => {
                return Err(keys.error(&key("max"), "give min, max or both".into()));
            }
            (Some(lo), Some(hi)) if lo > hi => {
                return Err(keys.error(
                    &key("min"),
                    format!("{} is above max {}", show(lo), show(hi)),
                ));
            }
            _ => {}
        }
        check_at(&keys, &key("at"), e.at, sweep_values)?;
        out.push(Expectation {
            metric: metric.clone(),
            method,
            min: e.min,
            max: e.max,
            at: e.at,
        });
    }
    Ok(out)
}

/// The `NAME` of a non-geometric metric: a movable joint of `robot`, or `LINK about x|y|z` for
/// one of its links.
fn check_nongeometric_name(robot: &Robot, name: &str) -> Result<(), String> {
    if robot.movable_index_by_name(name).is_some() {
        return Ok(());
    }
    if let Some((link, axis)) = name.rsplit_once(" about ")
        && robot.link_index(link).is_some()
        && ["x", "y", "z"].contains(&axis)
    {
        return Ok(());
    }
    Err(format!(
        "'{name}' is neither a movable joint of robot '{}' nor 'LINK about x|y|z' for one of its links",
        robot.name()
    ))
}

/// An expectation's `at`: one of the sweep's values; refused without a sweep.
fn check_at(
    keys: &Keys,
    key: &str,
    at: Option<f64>,
    sweep_values: Option<&[f64]>,
) -> Result<(), ScenarioError> {
    match (at, sweep_values) {
        (None, _) => Ok(()),
        (Some(_), None) => Err(keys.error(
            key,
            "the scenario has no [sweep], so there is no sweep value to be at".into(),
        )),
        (Some(a), Some(values)) if values.contains(&a) => Ok(()),
        (Some(a), Some(values)) => Err(keys.error(
            key,
            format!(
                "{} is not one of the sweep's values ({})",
                show(a),
                values
                    .iter()
                    .map(|v| show(*v))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )),
    }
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

/// `sweep.values`: from 1 to [`check::MAX_SWEEP_VALUES`] finite values.
fn check_sweep_values(values: &[f64], file: &str) -> Result<(), ScenarioError> {
    let error = |message: String| ScenarioError::Key {
        file: file.to_string(),
        key: "sweep.values".into(),
        message,
    };
    if values.is_empty() || values.len() > check::MAX_SWEEP_VALUES {
        return Err(error(format!(
            "give from 1 to {} values (got {})",
            check::MAX_SWEEP_VALUES,
            values.len()
        )));
    }
    if let Some(v) = values.iter().find(|v| !v.is_finite()) {
        return Err(error(format!("every value must be finite (got {v})")));
    }
    Ok(())
}

/// The scenario `doc` (without its sweep) with the swept `key` set to `value`.
fn sweep_variant(
    doc: &toml::Table,
    key: &str,
    value: f64,
    file: &str,
) -> Result<RawScenario, ScenarioError> {
    let mut variant = doc.clone();
    set_key(&mut variant, key, value).map_err(|message| ScenarioError::Key {
        file: file.to_string(),
        key: "sweep.key".into(),
        message,
    })?;
    toml::Value::Table(variant)
        .try_into()
        .map_err(|e: toml::de::Error| ScenarioError::Key {
            file: file.to_string(),
            key: format!("sweep ({key} = {})", given(value)),
            message: check::shorten_numbers(e.message().trim_end()),
        })
}

/// Sets the dotted `key` of a TOML table to a number (an integer when it is whole and the key
/// held an integer or nothing), creating tables on the way.
fn set_key(table: &mut toml::Table, key: &str, value: f64) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let Some((&last, path)) = parts
        .split_last()
        .filter(|_| parts.iter().all(|p| !p.is_empty()))
    else {
        return Err(format!("'{key}' is not a dotted key"));
    };
    let mut cur = table;
    for part in path {
        let entry = cur
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry
            .as_table_mut()
            .ok_or_else(|| format!("'{part}' in '{key}' is not a table"))?;
    }
    let integer = match cur.get(last) {
        Some(toml::Value::Float(_)) => false,
        Some(toml::Value::Integer(_)) | None => value.fract() == 0.0 && value.abs() < 9e15,
        Some(other) => {
            return Err(format!(
                "'{key}' holds {}, not a number, so it cannot be swept",
                other.type_str()
            ));
        }
    };
    let v = if integer {
        toml::Value::Integer(value as i64)
    } else {
        toml::Value::Float(value)
    };
    cur.insert(last.to_string(), v);
    Ok(())
}

/// Makes the errors of one scenario file's keys.
struct Keys<'a> {
    file: &'a str,
}

impl Keys<'_> {
    fn error(&self, key: &str, message: String) -> ScenarioError {
        ScenarioError::Key {
            file: self.file.to_string(),
            key: key.to_string(),
            message,
        }
    }

    fn non_negative(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.error(
                key,
                format!("must be a finite, non-negative number (got {})", given(v)),
            ))
        }
    }

    fn positive(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.error(key, format!("must be a positive number (got {})", given(v))))
        }
    }

    fn bounded(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<f64, ScenarioError> {
        if check::within(v, lo, hi) {
            Ok(v)
        } else {
            Err(self.error(
                key,
                format!(
                    "must be a number from {} to {} (got {})",
                    show(lo),
                    show(hi),
                    given(v)
                ),
            ))
        }
    }

    /// A noise is 0 (none) or large enough that its covariance is representable.
    fn noise(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<f64, ScenarioError> {
        if v == 0.0 {
            return Ok(0.0);
        }
        if check::within(v, lo, hi) {
            return Ok(v);
        }
        Err(self.error(
            key,
            format!(
                "must be 0 or a number from {} to {} (got {})",
                show(lo),
                show(hi),
                given(v)
            ),
        ))
    }

    /// A pose given as a URDF origin in user units (`xyz` mm, `rpy` degrees, each with its key),
    /// every value within ±10 km or ±360°.
    fn pose(
        &self,
        (xyz_key, xyz): (&str, [f64; 3]),
        (rpy_key, rpy): (&str, [f64; 3]),
    ) -> Result<Isometry3<f64>, ScenarioError> {
        let max_mm = check::MAX_LENGTH_M * 1e3;
        for v in xyz {
            self.bounded(xyz_key, v, -max_mm, max_mm)?;
        }
        for v in rpy {
            self.bounded(rpy_key, v, -360.0, 360.0)?;
        }
        Ok(crate::model::geometry::pose_from_xyz_rpy(
            xyz.map(|v| v * 1e-3),
            rpy.map(f64::to_radians),
        ))
    }

    /// Refuses a name under `prefix` (`plan.joints`) that is not a movable joint of `robot`.
    fn movable_names<'n>(
        &self,
        prefix: &str,
        names: impl IntoIterator<Item = &'n String>,
        robot: &Robot,
    ) -> Result<(), ScenarioError> {
        for name in names {
            if robot.movable_index_by_name(name).is_none() {
                return Err(self.error(
                    &format!("{prefix}.{name}"),
                    format!(
                        "'{name}' is not a movable joint of '{}' ({})",
                        robot.name(),
                        robot.movable_names().join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }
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
    let methods = validate_methods(&keys, &raw.methods, &dir)?;
    let truth = validate_truth(&keys, &raw.truth)?;
    let (measurement, distance_m) = validate_measurement(&keys, &raw)?;
    let (robot, ends) = validate_targets(&keys, raw.targets.as_deref(), &robot, &measurement)?;
    let physics = validate_nongeometric(&keys, &raw.nongeometric, &robot)?;
    let world_from_root =
        validate_placement(&keys, raw.placement.as_ref(), &robot, &ends, distance_m)?;
    if let Some(m) = methods.iter().find(|m| m.needs_orientation()) {
        let without = match &measurement {
            Measurement::Points { .. } => Some("camera.model = \"points\""),
            Measurement::Instrument(Instrument::Tracker(_)) => Some("the tracker"),
            Measurement::Instrument(Instrument::Camera(_)) => None,
        };
        if let Some(without) = without {
            return Err(keys.error(
                "methods",
                format!(
                    "method '{}' needs plate orientations, which {without} does not measure",
                    m.name()
                ),
            ));
        }
    }
    let plan = validate_plan(&keys, &raw.plan, &robot, physics.as_ref())?;
    if plan.poses.is_some()
        && let Some(m) = methods
            .iter()
            .find(|m| m.builtin().is_some_and(|b| !b.refines()))
    {
        return Err(keys.error(
            "methods",
            format!(
                "method '{}' needs every joint's own calibration group, which plan.kind = \"poses\" does not measure (the refining methods, refined and compensated, identify from any configurations)",
                m.name()
            ),
        ));
    }
    Ok(Scenario {
        name: name.to_string(),
        description: raw.description,
        robot_path,
        robot,
        seed: raw.seed,
        trials: raw.trials,
        methods,
        truth,
        truth_per_trial: raw.truth.per_trial,
        physics,
        measurement,
        ends,
        world_from_root,
        plan,
    })
}

/// `[camera]` or `[tracker]` (not both): the measurement, and the working distance at which
/// automatic placement puts the targets (`None` for bare points).
fn validate_measurement(
    keys: &Keys,
    raw: &RawScenario,
) -> Result<(Measurement, Option<f64>), ScenarioError> {
    match (&raw.camera, &raw.tracker) {
        (Some(_), Some(_)) => Err(keys.error(
            "tracker",
            "a scenario has one measurement system: give [camera] or [tracker], not both".into(),
        )),
        (None, Some(t)) => {
            let (tracker, distance_m) = validate_tracker(keys, t)?;
            Ok((
                Measurement::Instrument(Instrument::Tracker(tracker)),
                Some(distance_m),
            ))
        }
        (camera, None) => {
            let default = RawCamera::default();
            let c = camera.as_ref().unwrap_or(&default);
            let m = validate_camera(keys, c)?;
            let distance = match m {
                Measurement::Points { .. } => None,
                Measurement::Instrument(_) => Some(c.distance_mm * 1e-3),
            };
            Ok((m, distance))
        }
    }
}

/// `[tracker]`: the station's noise, range and reflectors, and its working distance (m).
fn validate_tracker(keys: &Keys, t: &RawTracker) -> Result<(Tracker, f64), ScenarioError> {
    let max_mm = check::MAX_LENGTH_M * 1e3;
    // 0 (none), or from a nanometre (a nanoradian, a thousandth of a ppm): the covariances
    // then stay within what the refinement accepts.
    let range_noise_um = keys.noise("tracker.range_noise_um", t.range_noise_um, 1e-3, 1e5)?;
    let ppm = keys.noise("tracker.range_noise_ppm", t.range_noise_ppm, 1e-3, 1e4)?;
    let angle_urad = keys.noise("tracker.angle_noise_urad", t.angle_noise_urad, 1e-3, 1e5)?;
    let zero = match (range_noise_um + ppm == 0.0, angle_urad == 0.0) {
        (true, false) => Some("tracker.range_noise_um"),
        (false, true) => Some("tracker.angle_noise_urad"),
        _ => None,
    };
    if let Some(key) = zero {
        return Err(keys.error(
            key,
            "is 0 while the other noise is not: give both the range and the angle noise, or neither (with one of them 0 the points' covariances are singular)".into(),
        ));
    }
    let [lo, hi] = t.range_mm;
    for v in [lo, hi] {
        keys.bounded("tracker.range_mm", v, 0.0, max_mm)?;
    }
    if lo >= hi {
        return Err(keys.error(
            "tracker.range_mm",
            format!(
                "must be [SHORTEST, LONGEST] with SHORTEST < LONGEST (got [{}, {}])",
                given(lo),
                given(hi)
            ),
        ));
    }
    let distance_mm = keys.positive("tracker.distance_mm", t.distance_mm)?;
    if !(distance_mm >= lo && distance_mm <= hi) {
        return Err(keys.error(
            "tracker.distance_mm",
            format!(
                "{} is outside the tracker's range [{}, {}] mm",
                show(distance_mm),
                show(lo),
                show(hi)
            ),
        ));
    }
    let angle = t.acceptance_deg;
    if !(angle > 0.0 && angle < 90.0) {
        return Err(keys.error(
            "tracker.acceptance_deg",
            format!("must be in (0, 90) (got {})", given(angle)),
        ));
    }
    let diameter = keys.positive("tracker.reflector_diameter_mm", t.reflector_diameter_mm)?;
    keys.bounded("tracker.reflector_diameter_mm", diameter, 0.1, 1000.0)?;
    let tracker = Tracker {
        range_noise_m: range_noise_um * 1e-6,
        range_noise_per_m: ppm * 1e-6,
        angle_noise_rad: angle_urad * 1e-6,
        min_range_m: lo * 1e-3,
        max_range_m: hi * 1e-3,
        acceptance_rad: angle.to_radians(),
        reflector_radius_m: diameter * 0.5e-3,
    };
    tracker.validate().map_err(|m| keys.error("tracker", m))?;
    Ok((tracker, distance_mm * 1e-3))
}

/// `[[targets]]`: the robot with its targets' links, and the ends; without the table, the
/// robot as it is and its default ends (the leaf links some joint moves). Each target's `kind`
/// must be what the measurement measures (plates for the camera, reflectors for the tracker).
fn validate_targets(
    keys: &Keys,
    raw: Option<&[RawTarget]>,
    robot: &Robot,
    measurement: &Measurement,
) -> Result<(Robot, Vec<usize>), ScenarioError> {
    let wanted = match measurement {
        Measurement::Points { .. } => None,
        Measurement::Instrument(i) => Some(i.target_kind()),
    };
    let Some(raw) = raw else {
        let ends = crate::model::target::default_ends(robot);
        if ends.is_empty() {
            return Err(keys.error(
                "targets",
                format!(
                    "no link of '{}' moves with a joint and ends the tree: give [[targets]]",
                    robot.name()
                ),
            ));
        }
        return Ok((robot.clone(), ends));
    };
    let mut targets = Vec::with_capacity(raw.len());
    for (i, t) in raw.iter().enumerate() {
        let key = |k: &str| format!("targets[{i}].{k}");
        let Some(link) = &t.link else {
            return Err(keys.error(
                &key("link"),
                "is required: the link that carries the target".into(),
            ));
        };
        if let Some(kind) = &t.kind {
            let known = [TargetKind::Plate, TargetKind::Reflector];
            let Some(k) = known.iter().find(|k| k.name() == kind) else {
                return Err(keys.error(
                    &key("kind"),
                    format!("unknown kind '{kind}' (plate or reflector)"),
                ));
            };
            if let Some(w) = wanted.filter(|w| w != k) {
                return Err(keys.error(
                    &key("kind"),
                    format!(
                        "a {} cannot be measured by this scenario's {}, which measures {}s",
                        k.name(),
                        if w == TargetKind::Plate {
                            "camera"
                        } else {
                            "tracker"
                        },
                        w.name()
                    ),
                ));
            }
        }
        let link_from_target = match (t.xyz_mm, t.rpy_deg) {
            (None, None) => None,
            (xyz, rpy) => Some(keys.pose(
                (&key("xyz_mm"), xyz.unwrap_or([0.0; 3])),
                (&key("rpy_deg"), rpy.unwrap_or([0.0; 3])),
            )?),
        };
        if let Some(n) = &t.name {
            crate::check::plain_name(n).map_err(|m| keys.error(&key("name"), m.to_string()))?;
        }
        targets.push(Target {
            name: t.name.clone(),
            link: link.clone(),
            link_from_target,
        });
    }
    crate::model::target::attach(robot, &targets).map_err(|e| {
        use crate::model::target::TargetError;
        let at = match &e {
            TargetError::UnknownLink { index, .. } | TargetError::Unmoved { index, .. } => {
                format!("targets[{index}].link")
            }
            TargetError::Duplicate { index, .. } | TargetError::Robot { index, .. } => {
                format!("targets[{index}].name")
            }
            _ => "targets".to_string(),
        };
        keys.error(&at, e.to_string())
    })
}

/// `[placement]`: the robot's base pose in the measurement frame; without it, placed so that its
/// targets at home face the instrument `distance_m` ahead (the robot's own frame for points).
fn validate_placement(
    keys: &Keys,
    raw: Option<&RawPlacement>,
    robot: &Robot,
    ends: &[usize],
    distance_m: Option<f64>,
) -> Result<Isometry3<f64>, ScenarioError> {
    if let Some(p) = raw {
        let Some(xyz) = p.base_xyz_mm else {
            return Err(keys.error(
                "placement.base_xyz_mm",
                "is required with [placement]: where the robot's root stands in the measurement frame (leave [placement] out to place the robot automatically)".into(),
            ));
        };
        return keys.pose(
            ("placement.base_xyz_mm", xyz),
            ("placement.base_rpy_deg", p.base_rpy_deg.unwrap_or([0.0; 3])),
        );
    }
    match distance_m {
        None => Ok(Isometry3::identity()),
        Some(d) => crate::measure::placement::facing(robot, ends, d)
            .map_err(|e| keys.error("placement", e.to_string())),
    }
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

/// `methods`: each a built-in method's name, or a table: `name` (a built-in's, or the name of
/// an external method with its `command` and optional `timeout_s`, see
/// [`crate::experiment::external`]); each name once, at least one. `dir`: the scenario file's
/// directory, against which an argument naming a file there is made absolute.
fn validate_methods(
    keys: &Keys,
    raw: &[toml::Value],
    dir: &Path,
) -> Result<Vec<MethodSpec>, ScenarioError> {
    let known = || Method::ALL.map(|m| m.name()).join(", ");
    let mut methods: Vec<MethodSpec> = Vec::new();
    for (i, value) in raw.iter().enumerate() {
        let key = |k: &str| format!("methods[{i}]{k}");
        let method = match value {
            toml::Value::String(name) => MethodSpec::Builtin(Method::from_name(name).ok_or_else(
                || {
                    keys.error(
                        "methods",
                        format!(
                            "unknown method '{name}' (known: {}; an external method is a table with a name and a command)",
                            known()
                        ),
                    )
                },
            )?),
            toml::Value::Table(t) => external_method(keys, &key, t, dir)?,
            other => {
                return Err(keys.error(
                    &key(""),
                    format!(
                        "must be a method's name or a table with a name and a command (got a {})",
                        other.type_str()
                    ),
                ));
            }
        };
        if methods.contains(&method) {
            return Err(keys.error(
                &key(""),
                format!("method '{}' is named twice", method.name()),
            ));
        }
        methods.push(method);
    }
    if methods.is_empty() {
        return Err(keys.error("methods", "name at least one method".into()));
    }
    Ok(methods)
}

/// One `methods` table: a built-in method by `name`, or an external one with its `command`.
fn external_method(
    keys: &Keys,
    key: &dyn Fn(&str) -> String,
    t: &toml::Table,
    dir: &Path,
) -> Result<MethodSpec, ScenarioError> {
    use crate::experiment::external::ExternalCommand;
    if let Some(k) = t
        .keys()
        .find(|k| !["name", "command", "timeout_s"].contains(&k.as_str()))
    {
        return Err(keys.error(
            &key(&format!(".{k}")),
            "unknown key (known: name, command, timeout_s)".into(),
        ));
    }
    let Some(name) = t.get("name").and_then(toml::Value::as_str) else {
        return Err(keys.error(&key(".name"), "is missing: give the method's name".into()));
    };
    let builtin = Method::from_name(name);
    let Some(command) = t.get("command") else {
        return match builtin {
            Some(m) if !t.contains_key("timeout_s") => Ok(MethodSpec::Builtin(m)),
            Some(_) => Err(keys.error(
                &key(".timeout_s"),
                format!("'{name}' is a built-in method: it has no timeout"),
            )),
            None => Err(keys.error(
                &key(".command"),
                format!("is missing: '{name}' is not a built-in method, so it needs a command"),
            )),
        };
    };
    if builtin.is_some() {
        return Err(keys.error(
            &key(".name"),
            format!("'{name}' is a built-in method's name: give the external method another"),
        ));
    }
    let valid = !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if !valid {
        return Err(keys.error(
            &key(".name"),
            format!("'{name}' must be 1 to 64 letters, digits, '-' or '_' (it names report files)"),
        ));
    }
    let args: Vec<String> = match command.as_array() {
        Some(a) if !a.is_empty() => a
            .iter()
            .map(|v| v.as_str().filter(|s| !s.is_empty()).map(String::from))
            .collect::<Option<Vec<String>>>()
            .ok_or_else(|| {
                keys.error(
                    &key(".command"),
                    "every argument must be a non-empty string".into(),
                )
            })?,
        _ => {
            return Err(keys.error(
                &key(".command"),
                "must be a non-empty array of strings: the program and its arguments".into(),
            ));
        }
    };
    let args = external_args(args, dir);
    let timeout_s = external_timeout(keys, &key(".timeout_s"), t.get("timeout_s"))?;
    Ok(MethodSpec::Custom(std::sync::Arc::new(ExternalCommand {
        name: name.to_string(),
        command: args,
        timeout: std::time::Duration::from_secs_f64(timeout_s),
    })))
}

/// An external command's arguments as it runs them, in a fresh directory: an argument naming a
/// file beside the scenario file (in `dir`: a script, say) made absolute, and so the program
/// when it is written with a `/`; a program without one is found on `PATH` (a file named `sh`
/// beside the scenario is not `sh`).
fn external_args(args: Vec<String>, dir: &Path) -> Vec<String> {
    (args.into_iter().enumerate())
        .map(|(i, a)| {
            let beside = dir.join(&a);
            let relative = !a.contains('{') && Path::new(&a).is_relative();
            let file = if i == 0 {
                a.contains('/')
            } else {
                beside.is_file()
            };
            if relative && file {
                beside.to_string_lossy().into_owned()
            } else {
                a
            }
        })
        .collect()
}

/// An external method's `timeout_s` (`key`), seconds: from
/// [`MIN_TIMEOUT_S`](crate::experiment::external::MIN_TIMEOUT_S) to
/// [`MAX_TIMEOUT_S`](crate::experiment::external::MAX_TIMEOUT_S), by default
/// [`DEFAULT_TIMEOUT_S`](crate::experiment::external::DEFAULT_TIMEOUT_S).
fn external_timeout(
    keys: &Keys,
    key: &str,
    value: Option<&toml::Value>,
) -> Result<f64, ScenarioError> {
    use crate::experiment::external::{DEFAULT_TIMEOUT_S, MAX_TIMEOUT_S, MIN_TIMEOUT_S};
    let Some(v) = value else {
        return Ok(DEFAULT_TIMEOUT_S);
    };
    let s = v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    let got = s.map_or_else(|| format!("a {}", v.type_str()), given);
    s.filter(|s| check::within(*s, MIN_TIMEOUT_S, MAX_TIMEOUT_S))
        .ok_or_else(|| {
            keys.error(
                key,
                format!(
                    "must be a number of seconds from {} to {} (got {got})",
                    show(MIN_TIMEOUT_S),
                    show(MAX_TIMEOUT_S)
                ),
            )
        })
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

/// `[nongeometric]`: the preset, then the keys for every joint, each joint's own keys, the
/// compliant links and gravity; `None` for the kinematic preset (no physics).
fn validate_nongeometric(
    keys: &Keys,
    ng: &RawNonGeometric,
    robot: &Robot,
) -> Result<Option<NonGeometric>, ScenarioError> {
    let mut p = match ng.preset.as_str() {
        "kinematic" => {
            let overrides_given = ng.all().any()
                || !ng.joints.is_empty()
                || ng.links.is_some()
                || ng.gravity_m_per_s2.is_some();
            if overrides_given {
                return Err(keys.error(
                    "nongeometric",
                    "the kinematic preset simulates no physics, so it takes no other keys".into(),
                ));
            }
            return Ok(None);
        }
        "ideal" => NonGeometric::ideal(),
        "realistic" => NonGeometric::realistic(robot),
        "derived" => NonGeometric::derived(robot),
        other => {
            return Err(keys.error(
                "nongeometric.preset",
                format!("unknown preset '{other}' (kinematic, ideal, realistic or derived)"),
            ));
        }
    };
    for m in 0..robot.dof() {
        let jp = joint_physics(keys, ng, robot, m, &p)?;
        p.set_joint(&robot.movable(m).name, jp);
    }
    keys.movable_names("nongeometric.joints", ng.joints.keys(), robot)?;
    if let Some(links) = &ng.links {
        p.links = link_compliances(keys, links, robot)?;
    }
    if let Some(g) = ng.gravity_m_per_s2 {
        p.gravity = Quantity::Gravity
            .from_user(true, g, UserUnit::Si)
            .map_err(|e| keys.error("nongeometric.gravity_m_per_s2", e.in_si_words()))?;
    }
    p.validate(robot)
        .map_err(|e| keys.error("nongeometric", e.to_string()))?;
    Ok(Some(p))
}

/// The physics of movable joint `m`: `p`'s, then the `[nongeometric]` keys for every joint of
/// its kind, then its own `[nongeometric.joints.NAME]` keys.
fn joint_physics(
    keys: &Keys,
    ng: &RawNonGeometric,
    robot: &Robot,
    m: usize,
    p: &NonGeometric,
) -> Result<JointPhysics, ScenarioError> {
    let joint = robot.movable(m);
    let rotary = joint.kind.is_rotary();
    let mut jp = p.joint(robot, m);
    apply_joint(keys, &mut jp, &ng.all(), rotary, "nongeometric")?;
    let Some(own) = ng.joints.get(&joint.name) else {
        return Ok(jp);
    };
    if let Some(key) = own.wrong_kind(rotary) {
        let (kind, suffixes) = if rotary {
            ("revolute", "_deg/_nm_per_rad/_nm")
        } else {
            ("prismatic", "_mm/_n_per_m/_n")
        };
        return Err(keys.error(
            &format!("nongeometric.joints.{}.{key}", joint.name),
            format!("'{}' is {kind}: use the {suffixes} keys", joint.name),
        ));
    }
    let prefix = format!("nongeometric.joints.{}", joint.name);
    apply_joint(keys, &mut jp, own, rotary, &prefix)?;
    Ok(jp)
}

/// `nongeometric.links`: the compliant links, replacing the preset's.
fn link_compliances(
    keys: &Keys,
    links: &[RawLinkCompliance],
    robot: &Robot,
) -> Result<Vec<LinkCompliance>, ScenarioError> {
    let mut out = Vec::with_capacity(links.len());
    for (i, l) in links.iter().enumerate() {
        let key = format!("nongeometric.links[{i}]");
        if robot.link_index(&l.link).is_none() {
            return Err(keys.error(
                &format!("{key}.link"),
                format!("'{}' is not a link of '{}'", l.link, robot.name()),
            ));
        }
        let stiffness = match l.stiffness_nm_per_rad {
            OneOrThree::One(k) => [k; 3],
            OneOrThree::Three(k) => k,
        };
        for k in stiffness {
            Quantity::LinkStiffness
                .from_user(true, k, UserUnit::Si)
                .map_err(|e| keys.error(&format!("{key}.stiffness_nm_per_rad"), e.in_si_words()))?;
        }
        out.push(LinkCompliance {
            link: l.link.clone(),
            stiffness,
        });
    }
    Ok(out)
}

/// `[camera]`: every key is checked, whichever model uses it, so that a bad value never waits
/// silently for the day the model changes; then the model.
fn validate_camera(keys: &Keys, c: &RawCamera) -> Result<Measurement, ScenarioError> {
    let point_noise_m = keys.noise(
        "camera.point_noise_mm",
        c.point_noise_mm,
        check::MIN_POINT_NOISE_M * 1e3,
        check::MAX_POINT_NOISE_M * 1e3,
    )? * 1e-3;
    keys.noise(
        "camera.noise_px",
        c.noise_px,
        check::MIN_IMAGE_NOISE_PX,
        check::MAX_IMAGE_NOISE_PX,
    )?;
    check_camera_sizes(keys, c)?;
    match c.model.as_str() {
        "points" => Ok(Measurement::Points {
            noise_m: point_noise_m,
        }),
        "gaussian" | "render" => camera_measurement(keys, c),
        other => Err(keys.error(
            "camera.model",
            format!("unknown model '{other}' (gaussian, render or points)"),
        )),
    }
}

/// The camera's lengths, image size and plate grid, each within what the rig can represent.
fn check_camera_sizes(keys: &Keys, c: &RawCamera) -> Result<(), ScenarioError> {
    let max_mm = check::MAX_LENGTH_M * 1e3;
    // (key, value, smallest sane value): a camera pair a hair apart cannot triangulate.
    for (key, v, min) in [
        ("camera.focal_mm", c.focal_mm, 0.1),
        ("camera.pixel_um", c.pixel_um, 0.01),
        ("camera.baseline_mm", c.baseline_mm, 1.0),
        ("camera.distance_mm", c.distance_mm, 1.0),
        ("camera.plate.pitch_mm", c.plate.pitch_mm, 0.01),
        (
            "camera.plate.disk_diameter_mm",
            c.plate.disk_diameter_mm,
            0.01,
        ),
    ] {
        keys.positive(key, v)?;
        keys.bounded(key, v, min, max_mm)?;
    }
    for (i, px) in c.image_px.iter().enumerate() {
        if !(2..=100_000).contains(px) {
            return Err(keys.error(
                "camera.image_px",
                format!("image size {i} must be from 2 to 100000 pixels (got {px})"),
            ));
        }
    }
    for (key, n) in [
        ("camera.plate.rows", c.plate.rows),
        ("camera.plate.cols", c.plate.cols),
    ] {
        if !(1..=check::MAX_PLATE_GRID).contains(&n) {
            return Err(keys.error(
                key,
                format!("must be from 1 to {} (got {n})", check::MAX_PLATE_GRID),
            ));
        }
    }
    Ok(())
}

/// The stereo camera of `[camera]` (model `gaussian` or `render`).
fn camera_measurement(keys: &Keys, c: &RawCamera) -> Result<Measurement, ScenarioError> {
    let intrinsics = Intrinsics {
        focal_mm: keys.positive("camera.focal_mm", c.focal_mm)?,
        pixel_um: keys.positive("camera.pixel_um", c.pixel_um)?,
        principal_px: paper::centred_principal_point_px(c.image_px),
        size_px: c.image_px,
    };
    intrinsics
        .validate()
        .map_err(|m| keys.error("camera.image_px", m.to_string()))?;
    let distance_m = keys.positive("camera.distance_mm", c.distance_mm)? * 1e-3;
    let rig = StereoRig::converging(
        keys.positive("camera.baseline_mm", c.baseline_mm)? * 1e-3,
        distance_m,
        intrinsics,
    );
    let model = if c.model == "gaussian" {
        ObservationModel::Gaussian {
            sigma_px: keys.non_negative("camera.noise_px", c.noise_px)?,
        }
    } else {
        ObservationModel::Render(RenderSettings::default())
    };
    let (plate, visibility) = plate_and_visibility(keys, c)?;
    Ok(Measurement::Instrument(Instrument::Camera(Box::new(
        MeasurementSystem {
            rig,
            plate,
            model,
            visibility,
            eccentricity_correction: c.eccentricity_correction,
            covariance_sigma_px: None,
        },
    ))))
}

/// The plate of `[camera.plate]` and what counts as a seen disk and plate.
fn plate_and_visibility(
    keys: &Keys,
    c: &RawCamera,
) -> Result<(PlateModel, Visibility), ScenarioError> {
    let angle = c.max_angle_deg;
    if !(angle > 0.0 && angle < 90.0) {
        return Err(keys.error(
            "camera.max_angle_deg",
            format!("must be in (0, 90) (got {})", given(angle)),
        ));
    }
    if c.min_disks < 3 {
        return Err(keys.error(
            "camera.min_disks",
            format!("must be at least 3 (got {})", c.min_disks),
        ));
    }
    let plate = PlateModel::grid(
        c.plate.rows,
        c.plate.cols,
        keys.positive("camera.plate.pitch_mm", c.plate.pitch_mm)? * 1e-3,
        keys.positive("camera.plate.disk_diameter_mm", c.plate.disk_diameter_mm)? * 1e-3,
    );
    plate
        .validate()
        .map_err(|m| keys.error("camera.plate", m.to_string()))?;
    if c.min_disks > plate.disks.len() {
        return Err(keys.error(
            "camera.min_disks",
            format!("is more than the plate's {} disks", plate.disks.len()),
        ));
    }
    let visibility = Visibility {
        max_angle_rad: angle.to_radians(),
        margin_px: paper::IMAGE_MARGIN_PX,
        min_disks: c.min_disks,
    };
    Ok((plate, visibility))
}

/// `[plan]`: the counts, the ranges and homes of every joint, the test ranges, the approach.
fn validate_plan(
    keys: &Keys,
    p: &RawPlan,
    robot: &Robot,
    physics: Option<&NonGeometric>,
) -> Result<Plan, ScenarioError> {
    plan::check_samples_per_joint(p.samples_per_joint)
        .map_err(|e| keys.error("plan.samples_per_joint", e.to_string()))?;
    if !(1..=check::MAX_TEST_CONFIGURATIONS).contains(&p.test_configurations) {
        return Err(keys.error(
            "plan.test_configurations",
            format!(
                "must be from 1 to {} (got {})",
                check::MAX_TEST_CONFIGURATIONS,
                p.test_configurations
            ),
        ));
    }
    if !(p.range_fraction > 0.0 && p.range_fraction <= 1.0) {
        return Err(keys.error(
            "plan.range_fraction",
            format!("must be in (0, 1] (got {})", given(p.range_fraction)),
        ));
    }
    keys.movable_names("plan.joints", p.joints.keys(), robot)?;
    let mut ranges = Vec::with_capacity(robot.dof());
    let mut home = robot.home();
    for (m, home_m) in home.iter_mut().enumerate() {
        let joint = robot.movable(m);
        let mut range = plan::swept_range(robot, m, p.range_fraction);
        if let Some(jp) = p.joints.get(&joint.name) {
            let key = format!("plan.joints.{}", joint.name);
            let rotary = joint.kind.is_rotary();
            if let Some(given) = joint_range(keys, &key, jp, rotary, joint.range())? {
                range = given;
            }
            if let Some(given) = joint_home(keys, &key, jp, rotary, joint.range())? {
                *home_m = given;
            }
        }
        ranges.push(range);
    }
    let test_ranges = match p.test_range_fraction {
        None => ranges.clone(),
        Some(f) if f > 0.0 && f <= 1.0 => (0..robot.dof())
            .map(|m| plan::swept_range(robot, m, f))
            .collect(),
        Some(f) => {
            return Err(keys.error(
                "plan.test_range_fraction",
                format!("must be in (0, 1] (got {})", given(f)),
            ));
        }
    };
    let mut plan = Plan {
        samples_per_joint: p.samples_per_joint,
        test_configurations: p.test_configurations,
        ranges,
        test_ranges,
        home,
        move_earlier_joints: p.move_earlier_joints,
        approach: Vec::new(),
        poses: plan_poses(keys, p, robot)?,
    };
    plan.approach = (0..robot.dof())
        .map(|m| joint_approach(keys, p, robot, m, physics, &plan))
        .collect::<Result<_, _>>()?;
    Ok(plan)
}

/// `plan.kind` and `plan.poses`: `None` for the joint-by-joint groups (`"joints"`), else the
/// number of random configurations (`"poses"`; by default as many as the joint-by-joint plan
/// would measure, `samples_per_joint` per movable joint).
fn plan_poses(keys: &Keys, p: &RawPlan, robot: &Robot) -> Result<Option<usize>, ScenarioError> {
    match p.kind.as_str() {
        "joints" => match p.poses {
            None => Ok(None),
            Some(_) => Err(keys.error(
                "plan.poses",
                "is for plan.kind = \"poses\" (this plan is joint by joint)".into(),
            )),
        },
        "poses" => {
            if p.move_earlier_joints {
                return Err(keys.error(
                    "plan.move_earlier_joints",
                    "is for joint-by-joint plans: in a poses plan every joint moves".into(),
                ));
            }
            let n = p.poses.unwrap_or(p.samples_per_joint * robot.dof());
            let per_joint = plan::MIN_SAMPLES_PER_JOINT..=check::MAX_SAMPLES_PER_JOINT;
            let dof = robot.dof().max(1);
            let (min, max) = (per_joint.start() * dof, per_joint.end() * dof);
            if !(min..=max).contains(&n) {
                return Err(keys.error(
                    "plan.poses",
                    format!(
                        "must be from {min} to {max}, {} to {} per movable joint of the {dof} (got {n})",
                        per_joint.start(),
                        per_joint.end()
                    ),
                ));
            }
            Ok(Some(n))
        }
        other => Err(keys.error(
            "plan.kind",
            format!("must be \"joints\" or \"poses\" (got \"{other}\")"),
        )),
    }
}

/// The default pre-travel of a joint of this kind (`rotary` or not): 3 × the largest backlash
/// of the joints of that kind in `physics`, at least 0.1° or 0.1 mm (rad or m).
fn default_pre_travel(robot: &Robot, rotary: bool, physics: Option<&NonGeometric>) -> f64 {
    let largest = physics.map_or(0.0, |p| {
        (0..robot.dof())
            .filter(|&m| robot.movable(m).kind.is_rotary() == rotary)
            .map(|m| p.joint(robot, m).backlash)
            .fold(0.0, f64::max)
    });
    let least = if rotary { 0.1f64.to_radians() } else { 1e-4 };
    (3.0 * largest).max(least)
}

/// The approach of movable joint `m`: `plan.approach`, or its own `[plan.joints.NAME]
/// approach`; for a unidirectional joint, the pre-travel (its own key, `[plan]`'s, or
/// [`default_pre_travel`]), refused when a commanded value − pre-travel leaves the joint's
/// lower limit.
fn joint_approach(
    keys: &Keys,
    p: &RawPlan,
    robot: &Robot,
    m: usize,
    physics: Option<&NonGeometric>,
    plan: &Plan,
) -> Result<Approach, ScenarioError> {
    let joint = robot.movable(m);
    let rotary = joint.kind.is_rotary();
    let own = p.joints.get(&joint.name);
    let prefix = format!("plan.joints.{}", joint.name);
    let (name, name_key) = match own.and_then(|jp| jp.approach.as_deref()) {
        Some(a) => (a, format!("{prefix}.approach")),
        None => (p.approach.as_str(), "plan.approach".to_string()),
    };
    match name {
        "direct" => {}
        "unidirectional" | "bidirectional" => {}
        other => {
            return Err(keys.error(
                &name_key,
                format!("unknown approach '{other}' (direct, unidirectional or bidirectional)"),
            ));
        }
    }
    // `[plan]`'s pre-travel of this joint's kind (the other kind's is for the other joints).
    let all = if rotary {
        p.pre_travel_deg
            .map(|v| (v, "plan.pre_travel_deg".to_string()))
    } else {
        p.pre_travel_mm
            .map(|v| (v, "plan.pre_travel_mm".to_string()))
    };
    let mine = match own {
        Some(jp) => key_of_kind(
            keys,
            &prefix,
            "pre_travel",
            rotary,
            jp.pre_travel_deg,
            jp.pre_travel_mm,
        )?
        .map(|(v, k)| (v, format!("{prefix}.{k}"))),
        None => None,
    };
    let scale = if rotary { 1f64.to_radians() } else { 1e-3 };
    let given = mine.or(all);
    if let Some((v, key)) = &given {
        keys.positive(key, *v)?;
    }
    if name == "direct" {
        return Ok(Approach::Direct);
    }
    let pre_travel = given.as_ref().map_or_else(
        || default_pre_travel(robot, rotary, physics),
        |(v, _)| v * scale,
    );
    let lowest = plan.ranges[m]
        .lower
        .min(plan.test_ranges[m].lower)
        .min(plan.home[m]);
    let highest = plan.ranges[m]
        .upper
        .max(plan.test_ranges[m].upper)
        .max(plan.home[m]);
    let limits = joint.range();
    let unit = if rotary { "°" } else { " mm" };
    // The error when the waypoints below (`below`) or above the targets leave the limits.
    let leaves = |below: bool| {
        let (side, which, value, sign, reached, limit, end) = if below {
            let v = lowest;
            (
                "below",
                "lowest",
                v,
                "−",
                v - pre_travel,
                "lower",
                limits.lower,
            )
        } else {
            let v = highest;
            (
                "above",
                "highest",
                v,
                "+",
                v + pre_travel,
                "upper",
                limits.upper,
            )
        };
        keys.error(
            &name_key,
            format!(
                "joint '{}' is approached from {side}, but its {which} commanded value {}{unit} \
                 {sign} pre-travel {}{unit} = {}{unit} leaves its {limit} limit {}{unit}",
                joint.name,
                show(value / scale),
                show(pre_travel / scale),
                show(reached / scale),
                show(end / scale)
            ),
        )
    };
    if lowest - pre_travel < limits.lower - 1e-12 {
        return Err(leaves(true));
    }
    if name == "unidirectional" {
        return Ok(Approach::Unidirectional { pre_travel });
    }
    if highest + pre_travel > limits.upper + 1e-12 {
        return Err(leaves(false));
    }
    Ok(Approach::Bidirectional { pre_travel })
}

/// The range a joint's plan gives (`range_deg` or `range_mm` by its kind), within its
/// `limits`; `key` is the joint's table.
fn joint_range(
    keys: &Keys,
    key: &str,
    jp: &RawJointPlan,
    rotary: bool,
    limits: JointRange,
) -> Result<Option<JointRange>, ScenarioError> {
    let value = key_of_kind(
        keys,
        key,
        "range",
        rotary,
        jp.range_deg.as_ref(),
        jp.range_mm.as_ref(),
    )?;
    let Some((r, unit_key)) = value else {
        return Ok(None);
    };
    let scale = if rotary {
        std::f64::consts::PI / 180.0
    } else {
        1e-3
    };
    // The interval as given (user units), and in SI.
    let [a, b] = match r {
        RawRange::Symmetric(v) => [-v, *v],
        RawRange::Interval(ab) => *ab,
    };
    let (lo, hi) = (a * scale, b * scale);
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(keys.error(
            &format!("{key}.{unit_key}"),
            format!(
                "must be an interval with lower < upper (got [{}, {}])",
                given(a),
                given(b)
            ),
        ));
    }
    if lo < limits.lower - 1e-12 || hi > limits.upper + 1e-12 {
        return Err(keys.error(
            &format!("{key}.{unit_key}"),
            format!(
                "[{}, {}] leaves the joint's limits [{}, {}]",
                given(a),
                given(b),
                show(limits.lower / scale),
                show(limits.upper / scale)
            ),
        ));
    }
    Ok(Some(JointRange::new(lo, hi)))
}

/// The home a joint's plan gives (`home_deg` or `home_mm` by its kind), within its `limits`.
fn joint_home(
    keys: &Keys,
    key: &str,
    jp: &RawJointPlan,
    rotary: bool,
    limits: JointRange,
) -> Result<Option<f64>, ScenarioError> {
    let value = key_of_kind(keys, key, "home", rotary, jp.home_deg, jp.home_mm)?;
    let Some((shown, unit_key)) = value else {
        return Ok(None);
    };
    let v = if rotary {
        shown.to_radians()
    } else {
        shown * 1e-3
    };
    if !limits.contains(v) {
        return Err(keys.error(
            &format!("{key}.{unit_key}"),
            format!("{} leaves the joint's limits", given(shown)),
        ));
    }
    Ok(Some(v))
}

/// The value of a joint's `{what}_deg` key (`deg`) or `{what}_mm` key (`mm`), whichever its
/// kind takes (revolute: degrees, prismatic: millimetres), with that key's name; a key of the
/// other kind is refused. `key` is the joint's table.
fn key_of_kind<T>(
    keys: &Keys,
    key: &str,
    what: &str,
    rotary: bool,
    deg: Option<T>,
    mm: Option<T>,
) -> Result<Option<(T, String)>, ScenarioError> {
    match (rotary, deg, mm) {
        (true, Some(v), None) => Ok(Some((v, format!("{what}_deg")))),
        (false, None, Some(v)) => Ok(Some((v, format!("{what}_mm")))),
        (true, _, Some(_)) => Err(keys.error(
            key,
            format!("unexpected {what}_mm (a revolute joint takes {what}_deg)"),
        )),
        (false, Some(_), _) => Err(keys.error(
            key,
            format!("unexpected {what}_deg (a prismatic joint takes {what}_mm)"),
        )),
        _ => Ok(None),
    }
}

impl RawNonGeometric {
    /// The keys that apply to every joint (of the matching kind).
    fn all(&self) -> RawJointPhysics {
        RawJointPhysics {
            backlash_deg: self.backlash_deg,
            backlash_mm: self.backlash_mm,
            stiffness_nm_per_rad: self.stiffness_nm_per_rad,
            stiffness_n_per_m: self.stiffness_n_per_m,
            friction_nm: self.friction_nm,
            friction_n: self.friction_n,
        }
    }
}

impl RawJointPhysics {
    /// The value given for `quantity` by the key of a revolute (`rotary`) or prismatic joint
    /// ([`Quantity::joint_key`]).
    fn value(&self, quantity: Quantity, rotary: bool) -> Option<f64> {
        match (quantity, rotary) {
            (Quantity::Backlash, true) => self.backlash_deg,
            (Quantity::Backlash, false) => self.backlash_mm,
            (Quantity::Stiffness, true) => self.stiffness_nm_per_rad,
            (Quantity::Stiffness, false) => self.stiffness_n_per_m,
            (Quantity::Friction, true) => self.friction_nm,
            (Quantity::Friction, false) => self.friction_n,
            (Quantity::LinkStiffness | Quantity::Gravity, _) => None,
        }
    }

    /// A key of the other kind of joint, if one is given.
    fn wrong_kind(&self, rotary: bool) -> Option<&'static str> {
        Quantity::JOINT
            .into_iter()
            .find(|&q| self.value(q, !rotary).is_some())
            .map(|q| q.joint_key(!rotary))
    }

    fn any(&self) -> bool {
        Quantity::JOINT
            .into_iter()
            .any(|q| self.value(q, true).is_some() || self.value(q, false).is_some())
    }
}

/// Applies the keys of `raw` that fit a joint of this kind (rotary keys to revolute joints,
/// linear ones to prismatic joints), each converted and checked by [`Quantity::from_user`].
fn apply_joint(
    keys: &Keys,
    p: &mut JointPhysics,
    raw: &RawJointPhysics,
    rotary: bool,
    prefix: &str,
) -> Result<(), ScenarioError> {
    for quantity in Quantity::JOINT {
        let Some(v) = raw.value(quantity, rotary) else {
            continue;
        };
        let si = quantity
            .from_user(rotary, v, quantity.user_unit(rotary))
            .map_err(|e| {
                keys.error(
                    &format!("{prefix}.{}", quantity.joint_key(rotary)),
                    e.to_string(),
                )
            })?;
        p.set(quantity, si);
    }
    Ok(())
}

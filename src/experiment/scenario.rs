//! Scenario files: a TOML description of a whole rig run, deserialised raw (every key known,
//! units in the key names) and validated once into a typed [`Scenario`]. A `[sweep]` table
//! varies one numeric key over a list of values; each value gives its own validated scenario.
//!
//! Every key, its unit and its default are documented in `scenarios/README.md`. Errors name the
//! file and the key (`noisy.toml: camera.noise_px: ...`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::check::{self, show};
use crate::measure::camera::{Intrinsics, StereoRig};
use crate::measure::observe::{MeasurementSystem, ObservationModel, RenderSettings, Visibility};
use crate::measure::plate::PlateModel;
use crate::model::robot::Robot;
use crate::truth::nongeometric::{JointPhysics, LinkCompliance, NonGeometric, Quantity};
use crate::truth::perturb::PerturbationSpec;

/// A scenario file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: {key}: {message}")]
    Key {
        file: String,
        key: String,
        message: String,
    },
}

/// The identification methods (they live in `identify`; re-exported for scenario files).
pub use crate::identify::Method;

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
    methods: Vec<String>,
    #[serde(default)]
    truth: RawTruth,
    #[serde(default)]
    nongeometric: RawNonGeometric,
    #[serde(default)]
    camera: RawCamera,
    #[serde(default)]
    plan: RawPlan,
    sweep: Option<RawSweep>,
}

fn one() -> u64 {
    1
}
fn twenty() -> usize {
    20
}
fn point_only() -> Vec<String> {
    vec!["point".into()]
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
#[serde(untagged)]
enum OneOrThree {
    One(f64),
    Three([f64; 3]),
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
            rows: 3,
            cols: 3,
            pitch_mm: 20.0,
            disk_diameter_mm: 8.0,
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
    image_px: [u32; 2],
    distance_mm: f64,
    max_angle_deg: f64,
    min_disks: usize,
    eccentricity_correction: bool,
    plate: RawPlate,
}

impl Default for RawCamera {
    fn default() -> Self {
        let i = Intrinsics::paper();
        RawCamera {
            model: "gaussian".into(),
            noise_px: 0.1,
            point_noise_mm: 0.1,
            baseline_mm: 524.0,
            focal_mm: i.focal_mm,
            pixel_um: i.pixel_um,
            image_px: i.size_px,
            distance_mm: 1500.0,
            max_angle_deg: Visibility::default().max_angle_rad.to_degrees(),
            min_disks: Visibility::default().min_disks,
            eccentricity_correction: true,
            plate: RawPlate::default(),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum RawRange {
    Symmetric(f64),
    Interval([f64; 2]),
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJointPlan {
    range_deg: Option<RawRange>,
    range_mm: Option<RawRange>,
    home_deg: Option<f64>,
    home_mm: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawPlan {
    samples_per_joint: usize,
    test_configurations: usize,
    range_fraction: f64,
    test_range_fraction: Option<f64>,
    move_earlier_joints: bool,
    joints: BTreeMap<String, RawJointPlan>,
}

impl Default for RawPlan {
    fn default() -> Self {
        RawPlan {
            samples_per_joint: 20,
            test_configurations: 19,
            range_fraction: 0.8,
            test_range_fraction: None,
            move_earlier_joints: false,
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
    /// The true (physical) points plus Gaussian noise per coordinate, metres; the measurement
    /// frame is the robot's root frame.
    Points { noise_m: f64 },
    /// The virtual stereo camera; the robot faces the rig `distance_m` ahead.
    Camera {
        system: Box<MeasurementSystem>,
        distance_m: f64,
    },
}

impl Measurement {
    /// Where the robot's root stands in this measurement's frame: the robot's own root frame for
    /// `Points`, facing the rig for `Camera`.
    pub fn world_from_root(&self, robot: &Robot, ends: &[usize]) -> nalgebra::Isometry3<f64> {
        match self {
            Measurement::Points { .. } => nalgebra::Isometry3::identity(),
            Measurement::Camera { distance_m, .. } => {
                crate::measure::observe::facing_the_rig(robot, ends, *distance_m)
            }
        }
    }
}

/// The calibration plan: what the robot is commanded to.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    pub samples_per_joint: usize,
    pub test_configurations: usize,
    /// Swept range of every movable joint (m or rad), in configuration order.
    pub ranges: Vec<(f64, f64)>,
    /// Range the test configurations are drawn from, per joint (the calibration ranges unless
    /// `test_range_fraction` is given).
    pub test_ranges: Vec<(f64, f64)>,
    /// Value of every joint when it is not the one swept.
    pub home: Vec<f64>,
    pub move_earlier_joints: bool,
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
    pub methods: Vec<Method>,
    pub truth: PerturbationSpec,
    /// Draw a new true robot for every trial (else one for all).
    pub truth_per_trial: bool,
    /// Non-geometric error simulated by physics; `None`: pure kinematics, no physics.
    pub physics: Option<NonGeometric>,
    pub measurement: Measurement,
    pub plan: Plan,
}

/// A scenario file: one scenario, or one per value of its sweep.
#[derive(Debug, Clone)]
pub struct ScenarioSet {
    pub name: String,
    pub source: PathBuf,
    /// The swept key and its values, if the file has a `[sweep]`.
    pub sweep: Option<(String, Vec<f64>)>,
    pub points: Vec<Scenario>,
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
    let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, path)
}

/// Parses and validates scenario text; `path` names the file in errors and anchors relative
/// paths (the robot URDF is found relative to the scenario file's directory).
pub fn parse(text: &str, path: &Path) -> Result<ScenarioSet, ScenarioError> {
    let file = path.display().to_string();
    let parse_err = |e: toml::de::Error| ScenarioError::Parse {
        file: file.clone(),
        message: check::shorten_numbers(e.to_string().trim_end()),
    };
    // First the file as written, for messages with line numbers.
    let raw: RawScenario = toml::from_str(text).map_err(parse_err)?;
    check_floats(text, &file)?;
    let base_dir = path.parent().unwrap_or(Path::new("."));
    let robot_path = base_dir.join(&raw.robot);
    let robot = crate::model::urdf::load(&robot_path).map_err(|e| ScenarioError::Key {
        file: file.clone(),
        key: "robot".into(),
        message: e.to_string(),
    })?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "scenario".into());
    // The name becomes a folder under `results/`: it must be a plain word.
    let name = match &raw.name {
        Some(n) => {
            crate::report::output::plain_name(n).map_err(|why| ScenarioError::Key {
                file: file.clone(),
                key: "name".into(),
                message: format!("{why} (it names the report folder results/<name>)"),
            })?;
            n.clone()
        }
        None => {
            crate::report::output::plain_name(&stem).map_err(|why| ScenarioError::Key {
                file: file.clone(),
                key: "name".into(),
                message: format!(
                    "the file name's stem {why}, so it cannot name the report folder: give the scenario a name"
                ),
            })?;
            stem
        }
    };
    let Some(sweep) = &raw.sweep else {
        let point = validate(raw, &file, &name, robot_path, robot)?;
        return Ok(ScenarioSet {
            name,
            source: path.to_path_buf(),
            sweep: None,
            points: vec![point],
        });
    };
    if sweep.values.is_empty() || sweep.values.len() > check::MAX_SWEEP_VALUES {
        return Err(ScenarioError::Key {
            file,
            key: "sweep.values".into(),
            message: format!(
                "give from 1 to {} values (got {})",
                check::MAX_SWEEP_VALUES,
                sweep.values.len()
            ),
        });
    }
    if let Some(v) = sweep.values.iter().find(|v| !v.is_finite()) {
        return Err(ScenarioError::Key {
            file,
            key: "sweep.values".into(),
            message: format!("every value must be finite (got {v})"),
        });
    }
    let key = sweep.key.clone();
    let values = sweep.values.clone();
    let mut doc: toml::Table = text.parse().map_err(parse_err)?;
    doc.remove("sweep");
    let mut points = Vec::with_capacity(values.len());
    for &value in &values {
        let mut variant = doc.clone();
        set_key(&mut variant, &key, value).map_err(|message| ScenarioError::Key {
            file: file.clone(),
            key: "sweep.key".into(),
            message,
        })?;
        let raw: RawScenario =
            toml::Value::Table(variant)
                .try_into()
                .map_err(|e: toml::de::Error| ScenarioError::Key {
                    file: file.clone(),
                    key: format!("sweep ({key} = {})", show(value)),
                    message: check::shorten_numbers(e.to_string().trim_end()),
                })?;
        points.push(validate(
            raw,
            &file,
            &name,
            robot_path.clone(),
            robot.clone(),
        )?);
    }
    Ok(ScenarioSet {
        name,
        source: path.to_path_buf(),
        sweep: Some((key, values)),
        points,
    })
}

/// Refuses a float that TOML reads as 0 although it is not (`1e-400`), or as a subnormal
/// number, naming its key and line: such a number is silently a different one.
fn check_floats(text: &str, file: &str) -> Result<(), ScenarioError> {
    use toml::de::{DeTable, DeValue};
    fn walk(
        value: &DeValue<'_>,
        key: &str,
        span: std::ops::Range<usize>,
        found: &mut Option<(String, String, std::ops::Range<usize>)>,
    ) {
        if found.is_some() {
            return;
        }
        match value {
            DeValue::Float(f) => {
                if let Err(check::NumberError::Underflow(t)) = check::parse_f64(f.as_str()) {
                    *found = Some((key.to_string(), t, span));
                }
            }
            DeValue::Array(items) => {
                for (i, item) in items.iter().enumerate() {
                    walk(item.get_ref(), &format!("{key}[{i}]"), item.span(), found);
                }
            }
            DeValue::Table(t) => {
                for (k, v) in t.iter() {
                    let name = if key.is_empty() {
                        k.get_ref().to_string()
                    } else {
                        format!("{key}.{}", k.get_ref())
                    };
                    walk(v.get_ref(), &name, v.span(), found);
                }
            }
            _ => {}
        }
    }
    let Ok(doc) = DeTable::parse(text) else {
        return Ok(()); // the typed parse has reported any syntax error already
    };
    let mut found = None;
    for (k, v) in doc.get_ref().iter() {
        walk(v.get_ref(), k.get_ref(), v.span(), &mut found);
    }
    match found {
        None => Ok(()),
        Some((key, literal, span)) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            Err(ScenarioError::Key {
                file: file.to_string(),
                key,
                message: format!(
                    "line {line}: {literal} is too small to represent (it would read as 0)"
                ),
            })
        }
    }
}

/// Sets the dotted `key` of a TOML table to a number (an integer when it is whole and the key
/// held an integer or nothing), creating tables on the way.
fn set_key(table: &mut toml::Table, key: &str, value: f64) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("'{key}' is not a dotted key"));
    }
    let mut cur = table;
    for part in &parts[..parts.len() - 1] {
        let entry = cur
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry
            .as_table_mut()
            .ok_or_else(|| format!("'{part}' in '{key}' is not a table"))?;
    }
    let last = parts[parts.len() - 1];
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

fn validate(
    raw: RawScenario,
    file: &str,
    name: &str,
    robot_path: PathBuf,
    robot: Robot,
) -> Result<Scenario, ScenarioError> {
    let err = |key: &str, message: String| ScenarioError::Key {
        file: file.to_string(),
        key: key.to_string(),
        message,
    };
    let non_negative = |key: &str, v: f64| {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(err(
                key,
                format!("must be a finite, non-negative number (got {v})"),
            ))
        }
    };
    let positive = |key: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(err(key, format!("must be a positive number (got {v})")))
        }
    };
    if !(1..=check::MAX_TRIALS).contains(&raw.trials) {
        return Err(err(
            "trials",
            format!(
                "must be from 1 to {} (got {})",
                check::MAX_TRIALS,
                raw.trials
            ),
        ));
    }
    if robot.dof() == 0 {
        return Err(err(
            "robot",
            format!(
                "robot '{}' has no movable joint: there is nothing to calibrate",
                robot.name()
            ),
        ));
    }
    let mut methods = Vec::new();
    for m in &raw.methods {
        let method = Method::from_name(m).ok_or_else(|| {
            err(
                "methods",
                format!(
                    "unknown method '{m}' (known: {})",
                    Method::ALL.map(|m| m.name()).join(", ")
                ),
            )
        })?;
        if !methods.contains(&method) {
            methods.push(method);
        }
    }
    if methods.is_empty() {
        return Err(err("methods", "name at least one method".into()));
    }
    let truth = PerturbationSpec {
        origin_mm: raw.truth.origin_mm,
        origin_deg: raw.truth.origin_deg,
        axis_deg: raw.truth.axis_deg,
        encoder_deg: raw.truth.encoder_deg,
    };
    truth
        .validate()
        .map_err(|(field, message)| err(&format!("truth.{field}"), message))?;

    // Non-geometric error.
    let ng = &raw.nongeometric;
    let mut physics = match ng.preset.as_str() {
        "kinematic" => None,
        "ideal" => Some(NonGeometric::ideal()),
        "realistic" => {
            let mut p = NonGeometric::realistic_head();
            p.joints
                .retain(|(n, _)| robot.movable_index_by_name(n).is_some());
            p.links.retain(|c| robot.link_index(&c.link).is_some());
            Some(p)
        }
        other => {
            return Err(err(
                "nongeometric.preset",
                format!("unknown preset '{other}' (kinematic, ideal or realistic)"),
            ));
        }
    };
    let overrides_given = ng.all().any()
        || !ng.joints.is_empty()
        || ng.links.is_some()
        || ng.gravity_m_per_s2.is_some();
    if physics.is_none() && overrides_given {
        return Err(err(
            "nongeometric",
            "the kinematic preset simulates no physics, so it takes no other keys".into(),
        ));
    }
    if let Some(p) = physics.as_mut() {
        for m in 0..robot.dof() {
            let joint = robot.movable(m);
            let mut jp = p.joint(&robot, m);
            apply_joint(
                &mut jp,
                &ng.all(),
                joint.kind.is_rotary(),
                "nongeometric",
                &err,
            )?;
            if let Some(own) = ng.joints.get(&joint.name) {
                if let Some(key) = own.wrong_kind(joint.kind.is_rotary()) {
                    return Err(err(
                        &format!("nongeometric.joints.{}.{key}", joint.name),
                        format!(
                            "'{}' is {}: use the {} keys",
                            joint.name,
                            if joint.kind.is_rotary() {
                                "revolute"
                            } else {
                                "prismatic"
                            },
                            if joint.kind.is_rotary() {
                                "_deg/_nm_per_rad/_nm"
                            } else {
                                "_mm/_n_per_m/_n"
                            }
                        ),
                    ));
                }
                apply_joint(
                    &mut jp,
                    own,
                    joint.kind.is_rotary(),
                    &format!("nongeometric.joints.{}", joint.name),
                    &err,
                )?;
            }
            p.set_joint(&joint.name, jp);
        }
        for name in ng.joints.keys() {
            if robot.movable_index_by_name(name).is_none() {
                return Err(err(
                    &format!("nongeometric.joints.{name}"),
                    format!(
                        "'{name}' is not a movable joint of '{}' ({})",
                        robot.name(),
                        robot.movable_names().join(", ")
                    ),
                ));
            }
        }
        if let Some(links) = &ng.links {
            p.links.clear();
            for (i, l) in links.iter().enumerate() {
                let key = format!("nongeometric.links[{i}]");
                if robot.link_index(&l.link).is_none() {
                    return Err(err(
                        &format!("{key}.link"),
                        format!("'{}' is not a link of '{}'", l.link, robot.name()),
                    ));
                }
                let stiffness = match l.stiffness_nm_per_rad {
                    OneOrThree::One(k) => [k; 3],
                    OneOrThree::Three(k) => k,
                };
                for k in stiffness {
                    Quantity::LinkStiffness.check(true, k).map_err(|rule| {
                        err(
                            &format!("{key}.stiffness_nm_per_rad"),
                            format!("must be {rule} (got {})", show(k)),
                        )
                    })?;
                }
                p.links.push(LinkCompliance {
                    link: l.link.clone(),
                    stiffness,
                });
            }
        }
        if let Some(g) = ng.gravity_m_per_s2 {
            p.gravity = Quantity::Gravity.check(true, g).map_err(|rule| {
                err(
                    "nongeometric.gravity_m_per_s2",
                    format!("must be {rule} (got {})", show(g)),
                )
            })?;
        }
        p.validate(&robot)
            .map_err(|e| err("nongeometric", e.to_string()))?;
    }

    // Measurement. Every key is checked, whichever model uses it, so that a bad value never
    // waits silently for the day the model changes.
    let c = &raw.camera;
    let bounded = |key: &str, v: f64, lo: f64, hi: f64| {
        if check::within(v, lo, hi) {
            Ok(v)
        } else {
            Err(err(
                key,
                format!(
                    "must be a number from {} to {} (got {})",
                    show(lo),
                    show(hi),
                    show(v)
                ),
            ))
        }
    };
    // A noise is 0 (none) or large enough that its covariance is representable.
    let noise = |key: &str, v: f64, lo: f64, hi: f64| {
        if v == 0.0 {
            Ok(0.0)
        } else {
            bounded(key, v, lo, hi).map_err(|_| {
                err(
                    key,
                    format!(
                        "must be 0 or a number from {} to {} (got {})",
                        show(lo),
                        show(hi),
                        show(v)
                    ),
                )
            })
        }
    };
    let point_noise_m = noise(
        "camera.point_noise_mm",
        c.point_noise_mm,
        check::MIN_POINT_NOISE_M * 1e3,
        check::MAX_POINT_NOISE_M * 1e3,
    )? * 1e-3;
    noise(
        "camera.noise_px",
        c.noise_px,
        check::MIN_IMAGE_NOISE_PX,
        check::MAX_IMAGE_NOISE_PX,
    )?;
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
        positive(key, v)?;
        bounded(key, v, min, max_mm)?;
    }
    for (i, px) in c.image_px.iter().enumerate() {
        if !(2..=100_000).contains(px) {
            return Err(err(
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
            return Err(err(
                key,
                format!("must be from 1 to {} (got {n})", check::MAX_PLATE_GRID),
            ));
        }
    }
    let measurement = match c.model.as_str() {
        "points" => Measurement::Points {
            noise_m: point_noise_m,
        },
        "gaussian" | "render" => {
            let intrinsics = Intrinsics {
                focal_mm: positive("camera.focal_mm", c.focal_mm)?,
                pixel_um: positive("camera.pixel_um", c.pixel_um)?,
                principal_px: [
                    (c.image_px[0] as f64 - 1.0) / 2.0,
                    (c.image_px[1] as f64 - 1.0) / 2.0,
                ],
                size_px: c.image_px,
            };
            intrinsics
                .validate()
                .map_err(|m| err("camera.image_px", m.to_string()))?;
            let distance_m = positive("camera.distance_mm", c.distance_mm)? * 1e-3;
            let rig = StereoRig::converging(
                positive("camera.baseline_mm", c.baseline_mm)? * 1e-3,
                distance_m,
                intrinsics,
            );
            let model = if c.model == "gaussian" {
                ObservationModel::Gaussian {
                    sigma_px: non_negative("camera.noise_px", c.noise_px)?,
                }
            } else {
                ObservationModel::Render(RenderSettings::default())
            };
            let angle = c.max_angle_deg;
            if !(angle > 0.0 && angle < 90.0) {
                return Err(err(
                    "camera.max_angle_deg",
                    format!("must be in (0, 90) (got {angle})"),
                ));
            }
            if c.min_disks < 3 {
                return Err(err(
                    "camera.min_disks",
                    format!("must be at least 3 (got {})", c.min_disks),
                ));
            }
            let plate = PlateModel::grid(
                c.plate.rows,
                c.plate.cols,
                positive("camera.plate.pitch_mm", c.plate.pitch_mm)? * 1e-3,
                positive("camera.plate.disk_diameter_mm", c.plate.disk_diameter_mm)? * 1e-3,
            );
            plate
                .validate()
                .map_err(|m| err("camera.plate", m.to_string()))?;
            if c.min_disks > plate.disks.len() {
                return Err(err(
                    "camera.min_disks",
                    format!("is more than the plate's {} disks", plate.disks.len()),
                ));
            }
            Measurement::Camera {
                system: Box::new(MeasurementSystem {
                    rig,
                    plate,
                    model,
                    visibility: Visibility {
                        max_angle_rad: angle.to_radians(),
                        margin_px: Visibility::default().margin_px,
                        min_disks: c.min_disks,
                    },
                    eccentricity_correction: c.eccentricity_correction,
                    covariance_sigma_px: None,
                }),
                distance_m,
            }
        }
        other => {
            return Err(err(
                "camera.model",
                format!("unknown model '{other}' (gaussian, render or points)"),
            ));
        }
    };

    if let (Measurement::Points { .. }, Some(m)) =
        (&measurement, methods.iter().find(|m| m.needs_orientation()))
    {
        return Err(err(
            "methods",
            format!(
                "method '{}' needs plate orientations, which camera.model = \"points\" does not measure",
                m.name()
            ),
        ));
    }

    // Plan.
    let p = &raw.plan;
    if !(3..=check::MAX_SAMPLES_PER_JOINT).contains(&p.samples_per_joint) {
        return Err(err(
            "plan.samples_per_joint",
            format!(
                "must be from 3 to {} (got {})",
                check::MAX_SAMPLES_PER_JOINT,
                p.samples_per_joint
            ),
        ));
    }
    if !(1..=check::MAX_TEST_CONFIGURATIONS).contains(&p.test_configurations) {
        return Err(err(
            "plan.test_configurations",
            format!(
                "must be from 1 to {} (got {})",
                check::MAX_TEST_CONFIGURATIONS,
                p.test_configurations
            ),
        ));
    }
    if !(p.range_fraction > 0.0 && p.range_fraction <= 1.0) {
        return Err(err(
            "plan.range_fraction",
            format!("must be in (0, 1] (got {})", p.range_fraction),
        ));
    }
    for name in p.joints.keys() {
        if robot.movable_index_by_name(name).is_none() {
            return Err(err(
                &format!("plan.joints.{name}"),
                format!(
                    "'{name}' is not a movable joint of '{}' ({})",
                    robot.name(),
                    robot.movable_names().join(", ")
                ),
            ));
        }
    }
    let mut ranges = Vec::with_capacity(robot.dof());
    let mut home = robot.home();
    for (m, home_m) in home.iter_mut().enumerate() {
        let joint = robot.movable(m);
        let rotary = joint.kind.is_rotary();
        let (lo_lim, hi_lim) = joint.range();
        let mut range = crate::experiment::synth::swept_range(&robot, m, p.range_fraction);
        let key = format!("plan.joints.{}", joint.name);
        if let Some(jp) = p.joints.get(&joint.name) {
            let (given, unit_key, scale, wrong) = match (rotary, &jp.range_deg, &jp.range_mm) {
                (true, Some(r), None) => (Some(r), "range_deg", std::f64::consts::PI / 180.0, None),
                (false, None, Some(r)) => (Some(r), "range_mm", 1e-3, None),
                (true, _, Some(_)) => (
                    None,
                    "",
                    1.0,
                    Some("range_mm (a revolute joint takes range_deg)"),
                ),
                (false, Some(_), _) => (
                    None,
                    "",
                    1.0,
                    Some("range_deg (a prismatic joint takes range_mm)"),
                ),
                _ => (None, "", 1.0, None),
            };
            if let Some(w) = wrong {
                return Err(err(&key, format!("unexpected {w}")));
            }
            if let Some(r) = given {
                let (lo, hi) = match r {
                    RawRange::Symmetric(v) => (-v * scale, v * scale),
                    RawRange::Interval([a, b]) => (a * scale, b * scale),
                };
                let shown = |v: f64| show(v / scale);
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(err(
                        &format!("{key}.{unit_key}"),
                        format!(
                            "must be an interval with lower < upper (got [{}, {}])",
                            shown(lo),
                            shown(hi)
                        ),
                    ));
                }
                if lo < lo_lim - 1e-12 || hi > hi_lim + 1e-12 {
                    return Err(err(
                        &format!("{key}.{unit_key}"),
                        format!(
                            "[{}, {}] leaves the joint's limits [{}, {}]",
                            shown(lo),
                            shown(hi),
                            shown(lo_lim),
                            shown(hi_lim)
                        ),
                    ));
                }
                range = (lo, hi);
            }
            let home_given = match (rotary, jp.home_deg, jp.home_mm) {
                (true, Some(v), None) => Some((v.to_radians(), "home_deg", v)),
                (false, None, Some(v)) => Some((v * 1e-3, "home_mm", v)),
                (true, _, Some(_)) => {
                    return Err(err(
                        &key,
                        "unexpected home_mm (a revolute joint takes home_deg)".into(),
                    ));
                }
                (false, Some(_), _) => {
                    return Err(err(
                        &key,
                        "unexpected home_deg (a prismatic joint takes home_mm)".into(),
                    ));
                }
                _ => None,
            };
            if let Some((v, unit_key, shown)) = home_given {
                if !(v >= lo_lim && v <= hi_lim) {
                    return Err(err(
                        &format!("{key}.{unit_key}"),
                        format!("{} leaves the joint's limits", show(shown)),
                    ));
                }
                *home_m = v;
            }
        }
        ranges.push(range);
    }
    let test_ranges = match p.test_range_fraction {
        None => ranges.clone(),
        Some(f) if f > 0.0 && f <= 1.0 => (0..robot.dof())
            .map(|m| crate::experiment::synth::swept_range(&robot, m, f))
            .collect(),
        Some(f) => {
            return Err(err(
                "plan.test_range_fraction",
                format!("must be in (0, 1] (got {f})"),
            ));
        }
    };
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
        plan: Plan {
            samples_per_joint: p.samples_per_joint,
            test_configurations: p.test_configurations,
            ranges,
            test_ranges,
            home,
            move_earlier_joints: p.move_earlier_joints,
        },
    })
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
    /// A key of the other kind of joint, if one is given.
    fn wrong_kind(&self, rotary: bool) -> Option<&'static str> {
        if rotary {
            [
                (self.backlash_mm.is_some(), "backlash_mm"),
                (self.stiffness_n_per_m.is_some(), "stiffness_n_per_m"),
                (self.friction_n.is_some(), "friction_n"),
            ]
        } else {
            [
                (self.backlash_deg.is_some(), "backlash_deg"),
                (self.stiffness_nm_per_rad.is_some(), "stiffness_nm_per_rad"),
                (self.friction_nm.is_some(), "friction_nm"),
            ]
        }
        .into_iter()
        .find_map(|(given, key)| given.then_some(key))
    }

    fn any(&self) -> bool {
        self.backlash_deg.is_some()
            || self.backlash_mm.is_some()
            || self.stiffness_nm_per_rad.is_some()
            || self.stiffness_n_per_m.is_some()
            || self.friction_nm.is_some()
            || self.friction_n.is_some()
    }
}

/// Applies the keys of `raw` that fit a joint of this kind (rotary keys to revolute joints,
/// linear ones to prismatic joints), each checked against its [`Quantity`] range.
fn apply_joint(
    p: &mut JointPhysics,
    raw: &RawJointPhysics,
    rotary: bool,
    prefix: &str,
    err: &dyn Fn(&str, String) -> ScenarioError,
) -> Result<(), ScenarioError> {
    // (key, value as written, scale to SI, quantity, target)
    let keys: [(&str, Option<f64>, f64, Quantity); 3] = if rotary {
        [
            (
                "backlash_deg",
                raw.backlash_deg,
                std::f64::consts::PI / 180.0,
                Quantity::Backlash,
            ),
            (
                "stiffness_nm_per_rad",
                raw.stiffness_nm_per_rad,
                1.0,
                Quantity::Stiffness,
            ),
            ("friction_nm", raw.friction_nm, 1.0, Quantity::Friction),
        ]
    } else {
        [
            ("backlash_mm", raw.backlash_mm, 1e-3, Quantity::Backlash),
            (
                "stiffness_n_per_m",
                raw.stiffness_n_per_m,
                1.0,
                Quantity::Stiffness,
            ),
            ("friction_n", raw.friction_n, 1.0, Quantity::Friction),
        ]
    };
    for (key, value, scale, quantity) in keys {
        let Some(v) = value else { continue };
        let si = quantity.check(rotary, v * scale).map_err(|_| {
            let (lo, hi) = quantity.bounds(rotary);
            err(
                &format!("{prefix}.{key}"),
                format!(
                    "must be a finite number from {} to {} (got {})",
                    show(lo / scale),
                    show(hi / scale),
                    show(v)
                ),
            )
        })?;
        match quantity {
            Quantity::Backlash => p.backlash = si,
            Quantity::Stiffness => p.stiffness = si,
            _ => p.friction = si,
        }
    }
    Ok(())
}

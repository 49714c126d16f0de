//! The scenario file as written: every key known (`deny_unknown_fields`), units in the key names,
//! defaults from the paper's set-up; the keys with a fixed set of values as enums ([`Choice`]).
//! The validators read these into the typed scenario.

use std::collections::BTreeMap;

use serde::Deserialize;
use serde::de::{DeserializeOwned, Deserializer, IntoDeserializer as _};

use crate::experiment::plan;
use crate::measure::paper;
use crate::measure::tracker::Tracker;
use crate::truth::perturb::PerturbationSpec;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScenario {
    pub(super) name: Option<String>,
    pub(super) description: Option<String>,
    pub(super) robot: String,
    #[serde(default = "load_meshes")]
    pub(super) meshes: Choice<MeshesName>,
    #[serde(default)]
    pub(super) packages: BTreeMap<String, String>,
    #[serde(default = "default_seed")]
    pub(super) seed: u64,
    #[serde(default = "default_trials")]
    pub(super) trials: usize,
    #[serde(default = "point_only")]
    pub(super) methods: Vec<RawMethod>,
    #[serde(default)]
    pub(super) truth: RawTruth,
    #[serde(default)]
    pub(super) nongeometric: RawNonGeometric,
    pub(super) camera: Option<RawCamera>,
    pub(super) tracker: Option<RawTracker>,
    pub(super) targets: Option<Vec<RawTarget>>,
    pub(super) placement: Option<RawPlacement>,
    #[serde(default)]
    pub(super) plan: RawPlan,
    pub(super) sweep: Option<RawSweep>,
    #[serde(default)]
    pub(super) expect: Vec<RawExpect>,
    /// `NAME = "EXPR"`: the controller's joint values ([`crate::model::coupling`]).
    #[serde(default)]
    pub(super) couplings: BTreeMap<String, String>,
    pub(super) accuracy: Option<RawAccuracy>,
}

/// `[accuracy]`: ISO 9283's test cube (`edge_mm`, `centre_mm`) or the user's own points, in
/// the robot's base frame.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawAccuracy {
    pub(super) target: Option<String>,
    pub(super) edge_mm: Option<f64>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub(super) centre_mm: Option<[f64; 3]>,
    pub(super) points_mm: Option<Vec<Xyz>>,
    /// The configuration the test starts from (the plan's home but for these revolute joints).
    #[serde(default)]
    pub(super) centre_joints_deg: BTreeMap<String, f64>,
    /// The same for prismatic joints.
    #[serde(default)]
    pub(super) centre_joints_mm: BTreeMap<String, f64>,
    /// Whether the end's frame keeps its orientation at the centre configuration through the
    /// test (default: where its chain has six joints or more).
    pub(super) hold_orientation: Option<bool>,
    #[serde(default = "iso_cycles")]
    pub(super) cycles: usize,
}

/// Three coordinates, exactly.
#[derive(Debug, Clone, Copy, Deserialize)]
pub(super) struct Xyz(#[serde(deserialize_with = "exact")] pub(super) [f64; 3]);

/// The cycles of ISO 9283's pose test.
pub(super) fn iso_cycles() -> usize {
    30
}

/// One `[[expect]]` table: every key optional here, so that a missing one is named by
/// [`validate_expectations`] with its index.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawExpect {
    pub(super) metric: Option<String>,
    pub(super) method: Option<String>,
    pub(super) min: Option<f64>,
    pub(super) max: Option<f64>,
    pub(super) at: Option<f64>,
}

/// An array of exactly `N` values: serde's fixed-size arrays would take the first `N` of a
/// longer TOML array and drop the rest without a word.
pub(super) fn exact<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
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
pub(super) fn exact_opt<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    exact(d).map(Some)
}

/// `meshes` when the file names none: read them.
pub(super) fn load_meshes() -> Choice<MeshesName> {
    Choice::Known(MeshesName::Load)
}

/// The seed of a scenario that names none.
pub(super) fn default_seed() -> u64 {
    1
}

/// The trials of a scenario that names no number.
pub(super) fn default_trials() -> usize {
    20
}

/// The methods of a scenario that names none: the point method.
pub(super) fn point_only() -> Vec<RawMethod> {
    vec![RawMethod::Name("point".into())]
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawTruth {
    pub(super) origin_mm: f64,
    pub(super) origin_deg: f64,
    pub(super) axis_deg: f64,
    pub(super) encoder_deg: f64,
    pub(super) per_trial: bool,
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
pub(super) struct RawJointPhysics {
    pub(super) backlash_deg: Option<f64>,
    pub(super) backlash_mm: Option<f64>,
    pub(super) stiffness_nm_per_rad: Option<f64>,
    pub(super) stiffness_n_per_m: Option<f64>,
    pub(super) friction_nm: Option<f64>,
    pub(super) friction_n: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged, expecting = "a number K or an array [KX, KY, KZ]")]
pub(super) enum OneOrThree {
    One(f64),
    Three(#[serde(deserialize_with = "exact")] [f64; 3]),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLinkCompliance {
    pub(super) link: String,
    pub(super) stiffness_nm_per_rad: OneOrThree,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawNonGeometric {
    pub(super) preset: Choice<Preset>,
    pub(super) backlash_deg: Option<f64>,
    pub(super) backlash_mm: Option<f64>,
    pub(super) stiffness_nm_per_rad: Option<f64>,
    pub(super) stiffness_n_per_m: Option<f64>,
    pub(super) friction_nm: Option<f64>,
    pub(super) friction_n: Option<f64>,
    pub(super) joints: BTreeMap<String, RawJointPhysics>,
    pub(super) links: Option<Vec<RawLinkCompliance>>,
    pub(super) gravity_m_per_s2: Option<f64>,
}

impl Default for RawNonGeometric {
    fn default() -> Self {
        RawNonGeometric {
            preset: Choice::Known(Preset::Realistic),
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
pub(super) struct RawPlate {
    pub(super) rows: usize,
    pub(super) cols: usize,
    pub(super) pitch_mm: f64,
    pub(super) disk_diameter_mm: f64,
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
pub(super) struct RawCamera {
    pub(super) model: Choice<CameraModel>,
    pub(super) noise_px: f64,
    pub(super) point_noise_mm: f64,
    pub(super) baseline_mm: f64,
    pub(super) focal_mm: f64,
    pub(super) pixel_um: f64,
    #[serde(deserialize_with = "exact")]
    pub(super) image_px: [u32; 2],
    pub(super) distance_mm: f64,
    pub(super) max_angle_deg: f64,
    pub(super) min_disks: usize,
    pub(super) eccentricity_correction: bool,
    pub(super) plate: RawPlate,
}

impl Default for RawCamera {
    fn default() -> Self {
        RawCamera {
            model: Choice::Known(CameraModel::Gaussian),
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
pub(super) struct RawTracker {
    pub(super) range_noise_um: f64,
    pub(super) range_noise_ppm: f64,
    pub(super) angle_noise_urad: f64,
    #[serde(deserialize_with = "exact")]
    pub(super) range_mm: [f64; 2],
    pub(super) distance_mm: f64,
    pub(super) acceptance_deg: f64,
    pub(super) reflector_diameter_mm: f64,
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
pub(super) struct RawTarget {
    pub(super) link: Option<String>,
    pub(super) name: Option<String>,
    pub(super) kind: Option<Choice<TargetKindName>>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub(super) xyz_mm: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub(super) rpy_deg: Option<[f64; 3]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPlacement {
    #[serde(default, deserialize_with = "exact_opt")]
    pub(super) base_xyz_mm: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact_opt")]
    pub(super) base_rpy_deg: Option<[f64; 3]>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged, expecting = "a number R (for ±R) or an array [LO, HI]")]
pub(super) enum RawRange {
    Symmetric(f64),
    Interval(#[serde(deserialize_with = "exact")] [f64; 2]),
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawJointPlan {
    pub(super) range: Option<Choice<RangeName>>,
    pub(super) range_deg: Option<RawRange>,
    pub(super) range_mm: Option<RawRange>,
    pub(super) home_deg: Option<f64>,
    pub(super) home_mm: Option<f64>,
    pub(super) hold_deg: Option<f64>,
    pub(super) hold_mm: Option<f64>,
    pub(super) approach: Option<Choice<ApproachName>>,
    pub(super) pre_travel_deg: Option<f64>,
    pub(super) pre_travel_mm: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(super) struct RawPlan {
    pub(super) kind: Choice<PlanKind>,
    pub(super) poses: Option<usize>,
    pub(super) file: Option<String>,
    pub(super) samples_per_joint: usize,
    pub(super) test_configurations: Option<usize>,
    pub(super) range: Option<Choice<RangeName>>,
    pub(super) range_fraction: f64,
    pub(super) test_range_fraction: Option<f64>,
    pub(super) move_earlier_joints: bool,
    pub(super) approach: Choice<ApproachName>,
    pub(super) pre_travel_deg: Option<f64>,
    pub(super) pre_travel_mm: Option<f64>,
    pub(super) joints: BTreeMap<String, RawJointPlan>,
    pub(super) payloads_kg: Option<Vec<f64>>,
    pub(super) payload_link: Option<String>,
    pub(super) payload_offset_mm: Option<[f64; 3]>,
    pub(super) payload_box_mm: Option<[f64; 3]>,
}

impl Default for RawPlan {
    fn default() -> Self {
        RawPlan {
            kind: Choice::Known(PlanKind::Joints),
            poses: None,
            file: None,
            samples_per_joint: plan::DEFAULT_SAMPLES_PER_JOINT,
            test_configurations: None,
            range: None,
            range_fraction: plan::DEFAULT_RANGE_FRACTION,
            test_range_fraction: None,
            move_earlier_joints: false,
            approach: Choice::Known(ApproachName::Direct),
            pre_travel_deg: None,
            pre_travel_mm: None,
            joints: BTreeMap::new(),
            payloads_kg: None,
            payload_link: None,
            payload_offset_mm: None,
            payload_box_mm: None,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSweep {
    pub(super) key: String,
    pub(super) values: Vec<f64>,
}

/// The value of a key with a fixed set of values: one of them, or the text given, which the
/// key's validator refuses in its own words (naming the file, the key and the values). A value
/// that is not a string is refused as any string key's is.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Choice<T> {
    Known(T),
    Unknown(String),
}

impl<'de, T: DeserializeOwned> Deserialize<'de> for Choice<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        let value: Result<T, serde::de::value::Error> =
            T::deserialize(text.as_str().into_deserializer());
        Ok(value.map_or(Choice::Unknown(text), Choice::Known))
    }
}

impl<T: Copy> Choice<T> {
    /// The value, or the error `refuse` makes of the text given.
    pub(super) fn known<E>(&self, refuse: impl FnOnce(&str) -> E) -> Result<T, E> {
        match self {
            Choice::Known(v) => Ok(*v),
            Choice::Unknown(text) => Err(refuse(text)),
        }
    }
}

/// `meshes`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum MeshesName {
    /// Read the robot's meshes: they hide targets.
    Load,
    /// Skip them (as the rig did before it read meshes).
    Ignore,
}

/// `nongeometric.preset`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum Preset {
    /// No physics: pure kinematics.
    Kinematic,
    Ideal,
    Realistic,
    Derived,
}

/// `camera.model`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum CameraModel {
    /// Image points with Gaussian noise.
    Gaussian,
    /// Rendered images, measured.
    Render,
    /// No camera: the points themselves with noise.
    Points,
}

/// `targets[i].kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum TargetKindName {
    Plate,
    Reflector,
}

/// `plan.kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum PlanKind {
    /// Each joint's own group.
    Joints,
    /// Random configurations, every joint at once.
    Poses,
    /// The configurations a file lists.
    List,
}

/// `plan.range` and `plan.joints.NAME.range`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum RangeName {
    /// The widest range about home over which every target stays measurable.
    Visible,
}

/// `plan.approach` and `plan.joints.NAME.approach`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum ApproachName {
    Direct,
    Unidirectional,
    Bidirectional,
}

/// One entry of `methods`: a method's name, or a table (a built-in method by name, or an
/// external one with its command); anything else is refused naming its type. The table's
/// values are checked by the validator, which names the key at fault.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub(super) enum RawMethod {
    Name(String),
    Table(RawMethodTable),
    Other(toml::Value),
}

/// A `methods` table as written.
#[derive(Debug, Clone, Deserialize)]
pub(super) struct RawMethodTable {
    pub(super) name: Option<toml::Value>,
    pub(super) command: Option<toml::Value>,
    pub(super) timeout_s: Option<toml::Value>,
    pub(super) keep_output: Option<toml::Value>,
    /// Any other key (refused).
    #[serde(flatten)]
    pub(super) unknown: BTreeMap<String, toml::Value>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    struct One {
        approach: Choice<ApproachName>,
    }

    #[test]
    fn a_choice_is_a_known_value_or_the_text_given() {
        let read = |text: &str| toml::from_str::<One>(text).map(|o| o.approach);
        assert_eq!(
            read("approach = \"bidirectional\"").unwrap(),
            Choice::Known(ApproachName::Bidirectional)
        );
        assert_eq!(
            read("approach = \"Direct\"").unwrap(),
            Choice::Unknown("Direct".into())
        );
        // Not a string: refused as a string key is.
        let e = read("approach = 3").unwrap_err();
        assert!(e.message().contains("expected a string"), "{e}");
    }

    #[test]
    fn method_entries_are_names_tables_or_anything_else() {
        #[derive(Debug, Deserialize)]
        struct Methods {
            methods: Vec<RawMethod>,
        }
        let m: Methods =
            toml::from_str("methods = [\"point\", { name = \"x\", extra = 1 }, 3]").unwrap();
        assert!(matches!(&m.methods[0], RawMethod::Name(n) if n == "point"));
        assert!(
            matches!(&m.methods[1], RawMethod::Table(t) if t.unknown.contains_key("extra") && t.command.is_none())
        );
        assert!(matches!(
            &m.methods[2],
            RawMethod::Other(toml::Value::Integer(3))
        ));
    }
}

//! Stage 4, identification: the identification methods, run through one dispatch
//! ([`Method`], [`run`]), and what they produce ([`Identification`]) or why they refuse
//! ([`IdentifyError`]).
//!
//! * [`point`]: Method-I, the closed-form point method, and the base-first procedure the
//!   closed-form methods share (docs/MATH.md §2–3).
//! * [`fit`]: its closed-form line and circle fits with their predicted standard errors.
//! * [`pose`]: the paper's pose-based baselines, Method-III and Method-II (docs/MATH.md §4).
//! * [`checks`]: the checks every identifier makes of its data and of its fits (determinacy,
//!   units, outliers), with their bounds.
//! * [`likelihood`]: the weighted least-squares problem of a CPC model over the calibration
//!   rows: local parameters, Jacobian, normal equations, rank.
//! * [`refine`]: the maximum-likelihood refinement from Method-I (docs/MATH.md §7).
//! * [`determined`]: what a set of rows determines, the subspace the refining methods step in;
//!   [`undetermined`]: each direction left out in words, with its cause.
//! * [`bound`]: the Cramér–Rao bound of a calibration plan (docs/MATH.md §8).
//! * [`identifier`]: the interface every identifier implements, built-in or the user's.
//! * [`held`]: the joints the data hold (moving no measured end, at one value), which every
//!   method leaves out and the identified model keeps at their nominal.
//! * `diagnose`: what a refused group's data tell of the cause (a coupled joint, joint values that
//!   do not match the points), for the refusals' advice.

pub mod base_first;
pub mod bound;
pub mod checks;
pub mod compensated;
pub mod determined;
mod diagnose;
pub mod fit;
pub mod held;
pub mod identifier;
pub mod likelihood;
pub mod lm;
pub mod point;
pub mod pose;
pub mod refine;
pub mod undetermined;

use serde::{Deserialize, Serialize};

use crate::check::show;
use crate::identify::refine::RefineReport;
use crate::measure::measurement::{MeasurementSet, PointMeasurement, Sample};
use crate::model::cpc::{AxisKind, CpcModel};
use crate::model::robot::{LinkIndex, Robot};

pub use checks::{check_data, check_model, measured_ends};
pub use point::point_method;

/// One of the identification methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Method-I, the closed-form point method.
    Point,
    /// Method-III, pose-based, translations joint by joint.
    PoseJoint,
    /// Method-II, pose-based, all translations at once.
    PoseAll,
    /// Maximum-likelihood refinement started from Method-I.
    Refined,
    /// Maximum likelihood over the CPC parameters with servo and link compliance and backlash,
    /// started from Method-I (see [`compensated`]).
    Compensated,
}

impl Method {
    pub const ALL: [Method; 5] = [
        Method::Point,
        Method::PoseJoint,
        Method::PoseAll,
        Method::Refined,
        Method::Compensated,
    ];

    /// The method's name in scenario files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Point => "point",
            Method::PoseJoint => "pose-joint",
            Method::PoseAll => "pose-all",
            Method::Refined => "refined",
            Method::Compensated => "compensated",
        }
    }

    /// What the method is, in the paper's terms: `Method-I`, `Method-III`, `Method-II`,
    /// `maximum likelihood from Method-I`.
    pub fn description(self) -> &'static str {
        match self {
            Method::Point => "Method-I",
            Method::PoseJoint => "Method-III",
            Method::PoseAll => "Method-II",
            Method::Refined => "maximum likelihood from Method-I",
            Method::Compensated => "maximum likelihood with compliance and backlash, from Method-I",
        }
    }

    /// Whether the method ends in a maximum-likelihood refinement (and so reports its χ²).
    pub fn refines(self) -> bool {
        matches!(self, Method::Refined | Method::Compensated)
    }

    /// Whether the method needs plate orientations.
    pub fn needs_orientation(self) -> bool {
        matches!(self, Method::PoseJoint | Method::PoseAll)
    }

    /// The method called `name`.
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Identifies `robot` from `data` with this method: [`run`] without the refinement's report.
    pub fn identify(
        self,
        robot: &Robot,
        data: &MeasurementSet,
    ) -> Result<Identification, IdentifyError> {
        run(self, robot, data).map(|(id, _)| id)
    }
}

/// Runs `method` on `data` for `robot` (only its structure is used): the identified model, with
/// the refinement's report when the method refines. The joints the data hold
/// ([`held::Hold`]) are left out of the identification and keep their nominal parameters.
pub fn run(
    method: Method,
    robot: &Robot,
    data: &MeasurementSet,
) -> Result<(Identification, Option<RefineReport>), IdentifyError> {
    let Some(hold) = held::Hold::of(robot, data)? else {
        return run_method(method, robot, data);
    };
    let (mut id, report) = run_method(method, &hold.robot, &hold.data(data))?;
    id.model = hold.expand(&id.model, robot)?;
    id.held = hold.held;
    Ok((id, report))
}

/// Runs `method` on `data` for `robot`, every movable joint calibrated.
fn run_method(
    method: Method,
    robot: &Robot,
    data: &MeasurementSet,
) -> Result<(Identification, Option<RefineReport>), IdentifyError> {
    match method {
        Method::Point => point::point_method(robot, data).map(|id| (id, None)),
        Method::PoseJoint => pose::pose_joint_method(robot, data).map(|id| (id, None)),
        Method::PoseAll => pose::pose_all_method(robot, data).map(|id| (id, None)),
        Method::Refined => refine::refined_method(robot, data).map(|(id, r)| (id, Some(r))),
        Method::Compensated => {
            compensated::compensated_method(robot, data).map(|(id, r)| (id, Some(r)))
        }
    }
}

/// Why the robot could not be identified from the data.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    #[error("robot '{robot}' has no movable joint: nothing to calibrate")]
    NothingToCalibrate { robot: String },
    #[error(
        "no samples in group '{joint}': every movable joint needs its own calibration group{hint}"
    )]
    MissingGroup { joint: String, hint: &'static str },
    #[error(
        "joint '{joint}': no measured end moves with it (ends in the data: {ends}), so it cannot be calibrated"
    )]
    NoEnd { joint: String, ends: String },
    /// A joint moving no measured end that changes value in the data ([`held`]).
    #[error(transparent)]
    NotHeld(Box<held::NotHeld>),
    #[error(
        "group '{joint}': {usable} usable samples, at least 3 are needed (a sample is usable when it measures every end that moves with the joint: {ends})"
    )]
    TooFewSamples {
        joint: String,
        usable: usize,
        ends: String,
    },
    #[error("group '{joint}': the joint never moves (it stays at {} in every sample)", show(*.value))]
    NeverMoves { joint: String, value: f64 },
    #[error(
        "group '{joint}': the joint takes only {distinct} distinct values; a circle fit needs at least 3"
    )]
    TooFewAngles { joint: String, distinct: usize },
    #[error(
        "group '{group}': joint '{joint}' comes after '{group}' but moves (sample {sample_a}: {}, sample {sample_b}: {}); {}",
        show(*.value_a),
        show(*.value_b),
        diagnose::later_joint_advice(group, joint, *.moves_with, *.coupled)
    )]
    LaterJointMoves {
        group: String,
        joint: String,
        sample_a: u64,
        value_a: f64,
        sample_b: u64,
        value_b: f64,
        /// The change of `joint` per change of `group`'s joint when it follows it exactly (a
        /// controller's coupled joint).
        moves_with: Option<f64>,
        /// Whether the file gave `joint` through a coupling.
        coupled: bool,
    },
    #[error(
        "group '{joint}': {} lies {} mm from {joint}'s axis (the fitted radius, within three times the fit residual of {} mm RMS; the points spread {} mm RMS about their mean), where no sweep helps: give {to_move} an offset of at least {} mm across it, or use the refined method, which identifies what the data determine and names the rest (or, if the point is not on the axis, the joint values do not match the points)",
        subject(.ends),
        distance_text(*.radius_mm, *.spread_mm),
        show(*.residual_mm),
        show(*.spread_mm),
        show(*.least_offset_mm)
    )]
    PointOnAxis {
        joint: String,
        ends: String,
        radius_mm: f64,
        residual_mm: f64,
        spread_mm: f64,
        /// What to move: `end 'smr'` (the end links), or in a scenario `targets[0]`
        /// ([`IdentifyError::naming_targets`]).
        to_move: String,
        /// The least offset across the axis that determines the circle: [`least_offset_m`], mm.
        least_offset_mm: f64,
    },
    #[error("group '{joint}': the {what} fit is degenerate")]
    Degenerate { joint: String, what: &'static str },
    #[error(
        "group '{joint}': the {what} {} {unit} per {unit} of the joint's value, where the joint {one}: the joint values do not match the measurements (a wrong unit or column?)",
        show(*.scale)
    )]
    ScaleMismatch {
        joint: String,
        /// `points move` or `plates turn`.
        what: &'static str,
        /// The fitted motion per unit joint value (1 expected).
        scale: f64,
        /// `m`, `rad`.
        unit: &'static str,
        /// `moves them 1 m per m`, `turns them 1 rad per rad`.
        one: &'static str,
    },
    #[error("group '{joint}': {reason}")]
    Undetermined {
        joint: String,
        /// `direction` or `location`.
        quantity: &'static str,
        reason: String,
    },
    #[error(
        "group '{joint}': sample {sample}{} is an outlier: its point lies {} mm from the {shape} fitted to the other {others} samples, {} times their residual of {} mm per coordinate; check or remove it",
        lines_text(.lines),
        show(*.off_mm),
        show((*.off_mm / *.sigma_mm).round()),
        show(*.sigma_mm)
    )]
    Outlier {
        joint: String,
        sample: u64,
        /// File lines of the sample's rows that were used (empty when made in memory).
        lines: Vec<u64>,
        shape: &'static str,
        others: usize,
        off_mm: f64,
        sigma_mm: f64,
    },
    #[error(
        "group '{joint}': end '{end}' is carried by joint '{joint}' (its last joint) but is never measured in that group"
    )]
    EndNotInGroup { joint: String, end: String },
    #[error(
        "group '{joint}': the pose methods need plate orientations (columns qw, qx, qy, qz), and sample {sample} has none for end '{end}'"
    )]
    NoOrientation {
        joint: String,
        end: String,
        sample: u64,
    },
    #[error("the data measure no end of the robot outside the test group")]
    NoData,
    #[error(
        "test sample {sample}{}: end '{end}' is measured in a held-out row but in no calibration row, so the identified model cannot predict it (calibrated ends: {ends})",
        lines_text(&[*.line])
    )]
    TestEndNotCalibrated {
        sample: u64,
        line: u64,
        end: String,
        ends: String,
    },
    #[error(
        "the measured points spread {} m about their centre, the nominal robot's targets {} m at the same configurations: {} times as much; {hint}{}",
        show(*.measured_m),
        show(*.nominal_m),
        show(*.measured_m / *.nominal_m),
        match .ends_at_fault.is_empty() {
            true => String::new(),
            false => format!(" (only end {}: its columns)", .ends_at_fault.join(", end ")),
        }
    )]
    UnitMismatch {
        measured_m: f64,
        nominal_m: f64,
        hint: &'static str,
        /// The ends whose own points spread out of scale, when the others' do not (a unit
        /// mistake in some ends' columns only); empty when all do.
        ends_at_fault: Vec<String>,
    },
    #[error("group '{group}', sample {sample}{}: end '{end}': {reason}", lines_text(&[*.line]))]
    UnusableRow {
        group: String,
        sample: u64,
        line: u64,
        end: String,
        reason: String,
    },
    #[error(
        "the data cannot determine {parameters}: the refinement's weighted Jacobian has relative singular value {} (below {}) along that direction; {}",
        show(*.relative_singular_value),
        show(*.threshold),
        rank_remedy(.cause)
    )]
    RankDeficient {
        /// The parameters (joint and end names) of the undetermined direction.
        parameters: String,
        relative_singular_value: f64,
        threshold: f64,
        /// Why, where the rig can tell (a target on a joint's axis:
        /// [`undetermined`]); no sweep helps then.
        cause: Option<String>,
    },
    #[error("the identified model is not usable: {what}")]
    BadModel { what: String },
    #[error(
        "the calibration points cannot place the nominal robot in the measurement frame ({reason}): with pose rows and not every joint's group, the refinement starts from the nominal robot placed by the rigid motion that best maps its end points onto the measured ones"
    )]
    NoStart { reason: String },
    #[error(
        "the refinement did not converge in {iterations} iterations (χ² {initial} -> {chi2}): the data do not hold the model near its optimum (too far a start, or rows the model cannot explain)"
    )]
    NotConverged {
        iterations: usize,
        initial: String,
        chi2: String,
    },
}

impl IdentifyError {
    /// Whether the error says no sweep of a joint can give its circle (the point method's fit
    /// of its axis): the target lies on the joint's axis, or no measured end moves with it. The
    /// refinement can still identify what the rows determine. (A sweep too small, too few
    /// values or samples are not such errors: a wider or denser sweep gives the circle.)
    pub fn sweep_cannot_help(&self) -> bool {
        matches!(
            self,
            IdentifyError::PointOnAxis { .. } | IdentifyError::NoEnd { .. }
        )
    }

    /// Whether the point method refused a group's shape rather than the data: a later joint
    /// moving that the file gave through a coupling (the controller's sweep moves it), too few
    /// usable samples or values, a joint that never moves (a later joint moving uncoupled may be
    /// a coupling the user did not state, which no start mends). The refining methods then start from the nominal placed by a
    /// rigid fit and use every row.
    pub fn group_shape_only(&self) -> bool {
        match self {
            IdentifyError::LaterJointMoves { coupled, .. } => *coupled,
            IdentifyError::TooFewSamples { .. }
            | IdentifyError::TooFewAngles { .. }
            | IdentifyError::NeverMoves { .. } => true,
            other => other.sweep_cannot_help(),
        }
    }
}

/// The least offset of a target across a joint's axis the advice of
/// [`IdentifyError::PointOnAxis`] asks for, metres: [`LEAST_OFFSET_M`], or
/// [`LEAST_OFFSET_RESIDUALS`] times the circle fit's residual (the noise) when that is larger.
pub fn least_offset_m(residual_m: f64) -> f64 {
    let from_noise = LEAST_OFFSET_RESIDUALS * residual_m;
    if from_noise.is_finite() {
        LEAST_OFFSET_M.max(from_noise)
    } else {
        LEAST_OFFSET_M
    }
}

/// The least offset across a joint's axis the point method's advice asks for, metres, whatever
/// the noise (docs/guide/methods.md): on the shipped arm at 0.1 mm it determines the circles to
/// a small fraction of the checks' bounds, and it clears the truth's perturbation of the joint
/// origins (1 mm) twentyfold.
pub const LEAST_OFFSET_M: f64 = 20e-3;
/// The least offset across a joint's axis in fit residuals (the noise): at 20 times the noise,
/// ten points over a sixth of a turn give the circle's axis direction to a few degrees, well
/// within the check's 15° (docs/MATH.md §2c, §2d).
pub const LEAST_OFFSET_RESIDUALS: f64 = 20.0;

/// What a [`IdentifyError::PointOnAxis`] says lies on the axis: the end (`smr`), or the mean
/// point of the ends averaged into the pseudo point (`the mean point of a, b`).
fn subject(ends: &str) -> String {
    if ends.contains(", ") {
        format!("the mean point of {ends}")
    } else {
        ends.to_string()
    }
}

/// What a [`IdentifyError::RankDeficient`] advises: wider sweeps or more samples, unless its
/// cause is one no sweep helps (a target on an axis).
fn rank_remedy(cause: &Option<String>) -> String {
    match cause {
        None => "calibrate the joints named over wider sweeps or with more samples".to_string(),
        Some(cause) => format!(
            "{cause}, where no sweep helps: give that end an offset of at least {} mm across the axis",
            show(LEAST_OFFSET_M * 1e3)
        ),
    }
}

/// The distance a [`IdentifyError::PointOnAxis`] reports, mm: the fitted radius to 0.1 mm, or
/// `at most` the points' spread when the radius is not a number.
fn distance_text(radius_mm: f64, spread_mm: f64) -> String {
    if radius_mm.is_finite() {
        format!("{radius_mm:.1}")
    } else {
        format!("at most {spread_mm:.1}")
    }
}

impl IdentifyError {
    /// The error with the ends it names to move said as the scenario's `[[targets]]` entries:
    /// `target_of(end)` gives `targets[i]` for an end that is a target (`None`: keep the end).
    pub fn naming_targets(self, target_of: impl Fn(&str) -> Option<String>) -> IdentifyError {
        match self {
            IdentifyError::PointOnAxis {
                joint,
                ends,
                radius_mm,
                residual_mm,
                spread_mm,
                to_move,
                least_offset_mm,
            } => {
                let named: Option<Vec<String>> = ends.split(", ").map(&target_of).collect();
                IdentifyError::PointOnAxis {
                    to_move: named.map_or(to_move, |n| n.join(" and ")),
                    joint,
                    ends,
                    radius_mm,
                    residual_mm,
                    spread_mm,
                    least_offset_mm,
                }
            }
            other => other,
        }
    }

    /// A row that cannot be used, named by its group, sample, line and end.
    pub fn unusable_row(
        robot: &Robot,
        sample: &Sample,
        point: &PointMeasurement,
        reason: String,
    ) -> IdentifyError {
        IdentifyError::UnusableRow {
            group: sample.group.name(robot),
            sample: sample.id,
            line: point.line,
            end: link_name(robot, point.end),
            reason,
        }
    }
}

/// ` (line 12)`, ` (lines 12, 13)` or nothing for lines made in memory (0).
fn lines_text(lines: &[u64]) -> String {
    let known: Vec<String> = lines
        .iter()
        .filter(|&&l| l > 0)
        .map(|l| l.to_string())
        .collect();
    match known.len() {
        0 => String::new(),
        1 => format!(" (line {})", known[0]),
        _ => format!(" (lines {})", known.join(", ")),
    }
}

/// What the fit of one joint used and how well it fitted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointFit {
    pub joint: String,
    pub kind: AxisKind,
    /// Ends averaged into the pseudo point.
    pub ends: Vec<String>,
    /// Samples used.
    pub samples: usize,
    /// Samples of the group left out because they missed one of `ends`.
    pub skipped: usize,
    /// Range of the joint over the samples used (m or rad).
    pub range: f64,
    /// RMS distance of the points from the fitted line or circle, metres.
    pub residual_rms_m: f64,
    /// Radius of the fitted circle, metres (revolute joints).
    pub radius_m: Option<f64>,
    pub sign: f64,
    /// Predicted standard error of the axis direction, rad (see [`checks`]).
    pub direction_sd_rad: f64,
    /// Predicted standard error of the axis location near the points, m (revolute joints).
    pub location_sd_m: Option<f64>,
}

/// An identified model and how it was obtained.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Identification {
    pub model: CpcModel,
    pub fits: Vec<JointFit>,
    /// The identified non-geometric model (compensated method only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compensation: Option<compensated::Compensation>,
    /// The joints the data hold ([`held`]): not identified, kept at their nominal in `model`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub held: Vec<held::HeldJoint>,
}

/// The names of `links`, joined with commas.
pub(crate) fn names(robot: &Robot, links: &[LinkIndex]) -> String {
    links
        .iter()
        .map(|&l| robot.link(l).name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// A link's name, or `#index` for an index the robot does not have (data made in memory).
pub(crate) fn link_name(robot: &Robot, link: LinkIndex) -> String {
    robot
        .try_link(link)
        .map_or_else(|| format!("#{link}"), |l| l.name.clone())
}

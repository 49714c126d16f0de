//! Purely kinematic synthetic problems: a perturbed true robot, per-joint calibration sweeps,
//! held-out test configurations and optional Gaussian point noise, with the truth kept for
//! scoring. A fixture for tests and benchmarks, and the data behind `rig synth`.
//!
//! The plan ([`Plan::swept`], commanded and measured by [`crate::experiment::plan`]): for each
//! movable joint in configuration order, `samples_per_joint` values evenly spaced over the
//! central `range_fraction` of the joint's range, every other joint at home (zero clamped into
//! its limits), or, with `move_earlier_joints`, the joints before it at random values within
//! their swept ranges. Test configurations are uniform within the swept ranges.
//! Points are the true robot's URDF forward kinematics at the end links (the measurement frame is
//! the true robot's root frame), plus N(0, σ²) per coordinate; or, with a camera, the plate
//! centres and orientations the virtual stereo camera measures (the measurement frame is then the
//! rig's, with the robot facing it).

use nalgebra::Isometry3;

use crate::check::{self, show};
use crate::experiment::plan::{self, Observer, Plan, SamplesPerJointError};
use crate::measure::instrument::Instrument;
use crate::measure::measurement::{Group, MeasurementSet};
use crate::measure::paper;
use crate::measure::placement::{PlacementError, facing};
use crate::measure::view::EndViews;
use crate::model::cpc::{CpcError, CpcModel};
use crate::model::robot::{LinkIndex, Robot};
use crate::model::target::{Target, TargetError};
use crate::score::{TruthScore, against_truth};
use crate::truth::perturb::{PerturbationSpec, perturb};
use crate::truth::random;

/// What to synthesise.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthSpec {
    pub seed: u64,
    /// Standard deviation of the point noise per coordinate, metres.
    pub noise_m: f64,
    pub samples_per_joint: usize,
    pub test_samples: usize,
    pub perturbation: PerturbationSpec,
    /// Fraction of each joint's range that its sweep covers, centred in the range, in (0, 1].
    pub range_fraction: f64,
    /// Move the joints before the calibrated one at random within each group.
    pub move_earlier_joints: bool,
    /// The value of every joint while another is swept (`None`: the robot's home, zero clamped
    /// into the limits); one per movable joint, within its limits.
    pub home: Option<Vec<f64>>,
    /// Measure with an instrument (the virtual stereo camera or the tracker) instead of adding
    /// point noise: the robot's targets face it ([`facing`], at the camera's fixation distance
    /// or the tracker's working distance); `noise_m` is then not used.
    pub instrument: Option<Instrument>,
    /// What is measured; empty: the default ends (the leaf links some joint moves).
    pub targets: Vec<Target>,
}

impl Default for SynthSpec {
    fn default() -> Self {
        SynthSpec {
            seed: 1,
            noise_m: 0.0,
            samples_per_joint: plan::DEFAULT_SAMPLES_PER_JOINT,
            test_samples: plan::DEFAULT_TEST_CONFIGURATIONS,
            perturbation: PerturbationSpec::default(),
            range_fraction: plan::DEFAULT_RANGE_FRACTION,
            move_earlier_joints: false,
            home: None,
            instrument: None,
            targets: Vec::new(),
        }
    }
}

/// A [`SynthSpec`] field the rig does not accept; the message names the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SynthSpecError {
    #[error(
        "noise must be 0 or a number from {} to {} mm (got {} mm)",
        show(check::MIN_POINT_NOISE_M * 1e3),
        show(check::MAX_POINT_NOISE_M * 1e3),
        check::given(.0 / 1e-3)
    )]
    PointNoise(f64),
    #[error("samples per joint {0}")]
    SamplesPerJoint(#[from] SamplesPerJointError),
    #[error(
        "test samples must be at most {max} (got {0})",
        max = check::MAX_TEST_CONFIGURATIONS
    )]
    TestSamples(usize),
    #[error("range fraction must be in (0, 1] (got {})", check::given(*.0))]
    RangeFraction(f64),
    /// The camera's plate or intrinsics, or the tracker, with their own message.
    #[error("{0}")]
    Camera(String),
    #[error(
        "image noise must be 0 or a number from {} to {} px (got {} px)",
        show(check::MIN_IMAGE_NOISE_PX),
        show(check::MAX_IMAGE_NOISE_PX),
        check::given(*.0)
    )]
    ImageNoise(f64),
    #[error("{field} {message}")]
    Perturbation {
        field: &'static str,
        message: String,
    },
}

impl SynthSpec {
    /// Checks the spec; the message names the field at fault.
    pub fn validate(&self) -> Result<(), SynthSpecError> {
        let noise_ok = |v: f64, lo: f64, hi: f64| v == 0.0 || check::within(v, lo, hi);
        if !noise_ok(
            self.noise_m,
            check::MIN_POINT_NOISE_M,
            check::MAX_POINT_NOISE_M,
        ) {
            return Err(SynthSpecError::PointNoise(self.noise_m));
        }
        plan::check_samples_per_joint(self.samples_per_joint)?;
        if self.test_samples > check::MAX_TEST_CONFIGURATIONS {
            return Err(SynthSpecError::TestSamples(self.test_samples));
        }
        if !(self.range_fraction > 0.0 && self.range_fraction <= 1.0) {
            return Err(SynthSpecError::RangeFraction(self.range_fraction));
        }
        if let Some(Instrument::Tracker(t)) = &self.instrument {
            t.validate().map_err(camera_error)?;
        }
        if let Some(Instrument::Camera(c)) = &self.instrument {
            c.plate.validate().map_err(camera_error)?;
            c.rig.left.intrinsics.validate().map_err(camera_error)?;
            c.rig.right.intrinsics.validate().map_err(camera_error)?;
            if !noise_ok(
                c.sigma_px(),
                check::MIN_IMAGE_NOISE_PX,
                check::MAX_IMAGE_NOISE_PX,
            ) {
                return Err(SynthSpecError::ImageNoise(c.sigma_px()));
            }
        }
        self.perturbation
            .validate()
            .map_err(|(field, message)| SynthSpecError::Perturbation { field, message })
    }
}

/// A camera part's own complaint, as a [`SynthSpecError`].
fn camera_error(e: impl std::fmt::Display) -> SynthSpecError {
    SynthSpecError::Camera(e.to_string())
}

/// Why a synthetic problem could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error("invalid synthesis: {0}")]
    Spec(#[from] SynthSpecError),
    #[error("robot '{0}' has no movable joint: there is nothing to calibrate")]
    NoMovableJoint(String),
    #[error("a target is never measured: {0}")]
    Unseen(String),
    #[error(transparent)]
    Cpc(#[from] CpcError),
    #[error("home: {0}")]
    Home(String),
    #[error(transparent)]
    Target(#[from] TargetError),
    #[error(transparent)]
    Placement(#[from] PlacementError),
}

/// A home configuration for `robot`: one value per movable joint, finite and within limits.
fn check_home(robot: &Robot, home: &[f64]) -> Result<(), SynthError> {
    if home.len() != robot.dof() {
        return Err(SynthError::Home(format!(
            "{} values for the {} movable joints of '{}'",
            home.len(),
            robot.dof(),
            robot.name()
        )));
    }
    for (m, v) in home.iter().enumerate() {
        let joint = robot.movable(m);
        if !joint.range().contains(*v) {
            return Err(SynthError::Home(format!(
                "joint '{}': {} is outside its limits [{}, {}] (URDF units)",
                joint.name,
                crate::check::show(*v),
                crate::check::show(joint.range().lower),
                crate::check::show(joint.range().upper)
            )));
        }
    }
    Ok(())
}

/// `robot` with its targets' links and the ends; without targets, the robot and its default
/// ends.
fn with_targets(robot: &Robot, targets: &[Target]) -> Result<(Robot, Vec<LinkIndex>), SynthError> {
    if targets.is_empty() {
        return Ok((robot.clone(), crate::model::target::default_ends(robot)));
    }
    Ok(crate::model::target::attach(robot, targets)?)
}

/// A synthetic calibration problem with its ground truth.
#[derive(Debug, Clone)]
pub struct SynthProblem {
    pub truth: Robot,
    /// The true robot's exact CPC model, for scoring.
    pub truth_model: CpcModel,
    pub data: MeasurementSet,
    /// Link indices of the ends measured (the targets, or the default ends).
    pub ends: Vec<LinkIndex>,
    /// The nominal robot with its targets' links (the robot given, without targets).
    pub nominal: Robot,
    /// Where the true robot's root stands in the measurement frame.
    pub world_from_root: Isometry3<f64>,
    /// Per end: its views commanded (one per commanded configuration, whether or not the
    /// configuration left a sample), measured and lost by cause, most frequent first.
    pub views: Vec<EndViews>,
}

impl SynthProblem {
    /// The configurations of the test rows.
    pub fn test_configurations(&self) -> Vec<Vec<f64>> {
        self.data.group(Group::Test).map(|s| s.q.clone()).collect()
    }

    /// Scores an identified model against the truth at the test configurations.
    pub fn score(&self, identified: &CpcModel) -> TruthScore {
        against_truth(identified, &self.truth_model, &self.test_configurations())
    }

    /// Plate (end) views measured, over all ends and commanded configurations.
    pub fn views_measured(&self) -> usize {
        self.views.iter().map(|v| v.measured).sum()
    }

    /// Plate (end) views commanded: one per end and commanded configuration, including the
    /// configurations at which no end was measured (they leave no row in `data`).
    pub fn views_commanded(&self) -> usize {
        self.views.iter().map(|v| v.commanded).sum()
    }
}

/// Builds a problem from the nominal robot; refuses an invalid `spec` (see
/// [`SynthSpec::validate`]) and a robot without a movable joint.
pub fn synthesize(nominal: &Robot, spec: &SynthSpec) -> Result<SynthProblem, SynthError> {
    spec.validate()?;
    if nominal.dof() == 0 {
        return Err(SynthError::NoMovableJoint(nominal.name().to_string()));
    }
    let (nominal, ends) = with_targets(nominal, &spec.targets)?;
    let truth = perturb(&nominal, &spec.perturbation, spec.seed);
    let world_from_root = match &spec.instrument {
        Some(Instrument::Camera(_)) => facing(&truth, &ends, paper::FIXATION_DISTANCE_M)?,
        Some(Instrument::Tracker(_)) => {
            facing(&truth, &ends, crate::measure::tracker::DEFAULT_DISTANCE_M)?
        }
        None => Isometry3::identity(),
    };
    let truth_model = CpcModel::from_robot(&truth, &world_from_root, &ends)?;
    let mut plan = Plan::swept(
        &truth,
        spec.samples_per_joint,
        spec.test_samples,
        spec.range_fraction,
        spec.move_earlier_joints,
    );
    if let Some(home) = &spec.home {
        check_home(&nominal, home)?;
        plan.home = home.clone();
    }
    let cmds = plan::commands(&truth, &plan, spec.seed);
    let mut noise = random::rng(spec.seed, random::stream::POINT_NOISE);
    let observer = match &spec.instrument {
        Some(instrument) => Observer::Instrument {
            instrument,
            rng: &mut noise,
        },
        None => Observer::Points {
            noise_m: spec.noise_m,
            rng: Some(&mut noise),
        },
    };
    // Without a camera the measurement frame is the root frame: the poses are used as they are.
    let world_from_links = cmds.iter().map(|c| {
        let root_from_link = truth.root_from_links(&c.q);
        match spec.instrument {
            Some(_) => root_from_link.iter().map(|p| world_from_root * p).collect(),
            None => root_from_link,
        }
    });
    // A configuration where the camera saw no plate leaves no row; a plate never seen is an
    // error, not a file without it.
    let mut measured = plan::measure(&truth, &ends, &cmds, world_from_links, observer);
    let unseen = EndViews::unseen(&mut measured.views);
    if !unseen.is_empty() {
        return Err(SynthError::Unseen(unseen.join("; ")));
    }
    Ok(SynthProblem {
        nominal,
        truth,
        truth_model,
        data: measured.data,
        ends,
        world_from_root,
        views: measured.views,
    })
}

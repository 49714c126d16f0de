//! Purely kinematic synthetic problems: a perturbed true robot, per-joint calibration sweeps,
//! held-out test configurations and optional Gaussian point noise, with the truth kept for
//! scoring. A fixture for tests and benchmarks, and the data behind `rig synth`.
//!
//! The plan: for each movable joint in configuration order, `samples_per_joint` values evenly
//! spaced over the central `range_fraction` of the joint's range, every other joint at home
//! (zero clamped into its limits), or, with `move_earlier_joints`, the joints before it at random
//! values within their swept ranges. Test configurations are uniform within the swept ranges.
//! Points are the true robot's URDF forward kinematics at the end links (the measurement frame is
//! the true robot's root frame), plus N(0, σ²) per coordinate; or, with a camera, the plate
//! centres and orientations the virtual stereo camera measures (the measurement frame is then the
//! rig's, with the robot facing it).

use nalgebra::Isometry3;

use crate::measure::measurement::{Group, MeasurementSet, Sample, point_measurements};
use crate::measure::observe::{EndViews, MeasurementSystem, facing_the_rig};
use crate::model::cpc::{CpcError, CpcModel};
use crate::model::robot::Robot;
use crate::score::{TruthScore, against_truth};
use crate::truth::perturb::{PerturbationSpec, perturb};
use crate::truth::random::{self, uniform};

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
    /// Measure through a virtual stereo camera instead of adding point noise: the robot stands
    /// in front of the rig ([`facing_the_rig`], at the rig's fixation distance) and every
    /// end link carries a plate; `noise_m` is then not used.
    pub camera: Option<MeasurementSystem>,
}

impl Default for SynthSpec {
    fn default() -> Self {
        SynthSpec {
            seed: 1,
            noise_m: 0.0,
            samples_per_joint: 20,
            test_samples: 19,
            perturbation: PerturbationSpec::default(),
            range_fraction: 0.8,
            move_earlier_joints: false,
            camera: None,
        }
    }
}

impl SynthSpec {
    /// Checks the spec; the message names the field at fault.
    pub fn validate(&self) -> Result<(), String> {
        use crate::check::{self, show};
        let noise_ok = |v: f64, lo: f64, hi: f64| v == 0.0 || check::within(v, lo, hi);
        if !noise_ok(
            self.noise_m,
            check::MIN_POINT_NOISE_M,
            check::MAX_POINT_NOISE_M,
        ) {
            return Err(format!(
                "noise must be 0 or a number from {} to {} mm (got {} mm)",
                show(check::MIN_POINT_NOISE_M * 1e3),
                show(check::MAX_POINT_NOISE_M * 1e3),
                show(self.noise_m * 1e3)
            ));
        }
        if !(3..=check::MAX_SAMPLES_PER_JOINT).contains(&self.samples_per_joint) {
            return Err(format!(
                "samples per joint must be from 3 to {} (got {})",
                check::MAX_SAMPLES_PER_JOINT,
                self.samples_per_joint
            ));
        }
        if self.test_samples > check::MAX_TEST_CONFIGURATIONS {
            return Err(format!(
                "test samples must be at most {} (got {})",
                check::MAX_TEST_CONFIGURATIONS,
                self.test_samples
            ));
        }
        if !(self.range_fraction > 0.0 && self.range_fraction <= 1.0) {
            return Err(format!(
                "range fraction must be in (0, 1] (got {})",
                show(self.range_fraction)
            ));
        }
        if let Some(c) = &self.camera {
            c.plate.validate().map_err(|e| e.to_string())?;
            c.rig
                .left
                .intrinsics
                .validate()
                .map_err(|e| e.to_string())?;
            c.rig
                .right
                .intrinsics
                .validate()
                .map_err(|e| e.to_string())?;
            if !noise_ok(
                c.sigma_px(),
                check::MIN_IMAGE_NOISE_PX,
                check::MAX_IMAGE_NOISE_PX,
            ) {
                return Err(format!(
                    "image noise must be 0 or a number from {} to {} px (got {} px)",
                    show(check::MIN_IMAGE_NOISE_PX),
                    show(check::MAX_IMAGE_NOISE_PX),
                    show(c.sigma_px())
                ));
            }
        }
        self.perturbation
            .validate()
            .map_err(|(field, message)| format!("{field} {message}"))
    }
}

/// Why a synthetic problem could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error("invalid synthesis: {0}")]
    Spec(String),
    #[error("robot '{0}' has no movable joint: there is nothing to calibrate")]
    NoMovableJoint(String),
    #[error("a plate is never measured: {0}")]
    Unseen(String),
    #[error(transparent)]
    Cpc(#[from] CpcError),
}

/// A synthetic calibration problem with its ground truth.
#[derive(Debug, Clone)]
pub struct SynthProblem {
    pub truth: Robot,
    /// The true robot's exact CPC model, for scoring.
    pub truth_model: CpcModel,
    pub data: MeasurementSet,
    /// Link indices of the ends measured (the leaf links).
    pub ends: Vec<usize>,
    /// Where the true robot's root stands in the measurement frame.
    pub world_from_root: Isometry3<f64>,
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
}

/// The range a joint is swept over.
pub fn swept_range(robot: &Robot, m: usize, fraction: f64) -> (f64, f64) {
    let (lo, hi) = robot.movable(m).range();
    let centre = 0.5 * (lo + hi);
    let half = 0.5 * (hi - lo) * fraction;
    (centre - half, centre + half)
}

/// Builds a problem from the nominal robot; refuses an invalid `spec` (see
/// [`SynthSpec::validate`]) and a robot without a movable joint.
pub fn synthesize(nominal: &Robot, spec: &SynthSpec) -> Result<SynthProblem, SynthError> {
    spec.validate().map_err(SynthError::Spec)?;
    if nominal.dof() == 0 {
        return Err(SynthError::NoMovableJoint(nominal.name().to_string()));
    }
    let truth = perturb(nominal, &spec.perturbation, spec.seed);
    let ends = truth.leaf_links();
    let world_from_root = match &spec.camera {
        Some(_) => facing_the_rig(&truth, &ends, 1.5),
        None => Isometry3::identity(),
    };
    let truth_model = CpcModel::from_robot(&truth, &world_from_root, &ends)?;
    let mut motion = random::rng(spec.seed, random::stream::CONFIGURATIONS);
    let mut noise = random::rng(spec.seed, random::stream::POINT_NOISE);
    let home = truth.home();
    let ranges: Vec<(f64, f64)> = (0..truth.dof())
        .map(|m| swept_range(&truth, m, spec.range_fraction))
        .collect();
    let commanded = truth.dof() * spec.samples_per_joint + spec.test_samples;
    let mut views = EndViews::for_ends(&truth, &ends, commanded);
    let mut measure = |group: Group, id: u64, q: Vec<f64>| {
        let poses = truth.root_from_links(&q);
        let points: Vec<_> = match &spec.camera {
            Some(system) => {
                let world: Vec<Isometry3<f64>> =
                    poses.iter().map(|p| world_from_root * p).collect();
                let observed = system.observe(&truth, &world, &ends, &mut noise);
                EndViews::count_losses(&mut views, &observed);
                observed.iter().filter_map(|o| o.to_point()).collect()
            }
            None => point_measurements(&ends, &poses, spec.noise_m, Some(&mut noise)),
        };
        EndViews::count_measured(&mut views, &ends, &points);
        Sample {
            group,
            id,
            q,
            points,
        }
    };
    let mut samples = Vec::new();
    let m_count = spec.samples_per_joint;
    for k in 0..truth.dof() {
        let (lo, hi) = ranges[k];
        for i in 0..m_count {
            let mut q = home.clone();
            if spec.move_earlier_joints {
                for (a, value) in q.iter_mut().enumerate() {
                    if truth.is_movable_ancestor(a, k) {
                        *value = uniform(&mut motion, ranges[a].0, ranges[a].1);
                    }
                }
            }
            q[k] = lo + (hi - lo) * i as f64 / (m_count - 1) as f64;
            samples.push(measure(Group::Joint(k), i as u64, q));
        }
    }
    for i in 0..spec.test_samples {
        let q = ranges
            .iter()
            .map(|&(lo, hi)| uniform(&mut motion, lo, hi))
            .collect();
        samples.push(measure(Group::Test, i as u64, q));
    }
    // A configuration where the camera saw no plate leaves no row; a plate never seen is an
    // error, not a file without it.
    samples.retain(|s| !s.points.is_empty());
    let unseen = EndViews::unseen(&mut views);
    if !unseen.is_empty() {
        return Err(SynthError::Unseen(unseen.join("; ")));
    }
    Ok(SynthProblem {
        truth,
        truth_model,
        data: MeasurementSet { samples },
        ends,
        world_from_root,
    })
}

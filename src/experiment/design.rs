//! Designing a calibration plan from the Cramér–Rao bound: how the best achievable held-out
//! position error depends on each joint's motion range and on the samples per joint, within the
//! ranges over which the camera keeps seeing the plates, and which plan reaches a target.
//!
//! A prediction takes the scenario's first true robot (pure kinematics: the bound is about the
//! measurement noise), commands the plan, lets the measurement system observe without noise but
//! with its covariances ([`crate::measure::observe::MeasurementSystem::observe_expected`]), and evaluates
//! [`crate::identify::bound::bound_rms`] at the plan's test configurations. A plan in which some plate view
//! is lost is marked: that range is outside what the camera can follow.
//!
//! The mathematics: docs/MATH.md §8.

use serde::Serialize;

use crate::experiment::plan::{
    Command, Measured, Observer, Plan, approach_of, commands, measure, record_approach,
    swept_range, test_configurations,
};
use crate::experiment::scenario::{Measurement, Method, Scenario};
use crate::identify::compensated::{self, TermBound};
use crate::measure::measurement::{Group, MeasurementSet};
use crate::model::cpc::CpcModel;
use crate::model::robot::Motion;
use crate::score::with_true_nongeometric;
use crate::truth::nongeometric::NonGeometric;
use crate::truth::perturb::perturb;

/// The bound of one plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Prediction {
    /// Predicted RMS held-out position error, metres (`None`: not identifiable).
    pub bound_rms_m: Option<f64>,
    /// The compensated method's bound (docs/MATH.md §10), metres, when the scenario runs it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compensated_rms_m: Option<f64>,
    /// Whether every plate view of the calibration groups is measured.
    pub all_visible: bool,
}

/// What the compensated method's bound predicts of one non-geometric quantity of the truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QuantityBound {
    /// The joint, or `link about axis`.
    pub name: String,
    /// `stiffness` (N·m/rad, N/m) or `backlash` (rad, m).
    pub quantity: String,
    /// Rotary for a revolute joint or a link, linear for a prismatic joint; `rotary` (true or
    /// false) in reports.
    #[serde(rename = "rotary", with = "crate::model::robot::rotary_flag")]
    pub motion: Motion,
    /// The true value (`None`: a link the truth keeps rigid).
    pub truth: Option<f64>,
    /// The smallest standard error of the quantity (first order for a stiffness: the
    /// compliance's, times the stiffness squared), when the plan identifies it.
    pub standard_error: Option<f64>,
    /// The standard error over the true value.
    pub relative_standard_error: Option<f64>,
    /// Why the compensated method would leave it out.
    pub reason: Option<String>,
}

/// The noise-free measurement of a plan by the scenario's first true robot, with what the
/// bounds need.
struct Expected {
    truth: crate::model::robot::Robot,
    truth_model: CpcModel,
    data: MeasurementSet,
    tests: Vec<Vec<f64>>,
    all_visible: bool,
}

/// Measures `plan` as a prediction does (see the module docs); `None` when the truth has no
/// CPC model.
fn expected(s: &Scenario, plan: &Plan) -> Option<Expected> {
    let plan = &drawn_anew(s, plan)?;
    let tests = test_configurations(&commands(&s.robot, &s.plan, s.seed));
    let nominal = &s.robot;
    let ends = &s.ends;
    let truth = perturb(nominal, &s.truth, s.seed);
    let world_from_root = s.world_from_root;
    let truth_model = CpcModel::from_robot(&truth, &world_from_root, ends).ok()?;
    let cmds = commands(nominal, plan, s.seed);
    let mut measured = measure_expected(s, &truth, &cmds);
    record_approach(&mut measured.data, &cmds, &approach_of(nominal, &cmds));
    // Every calibration command measured every end (a sample holds at most one point per end).
    let calibration_views = cmds.iter().filter(|c| c.group != Group::Test).count() * ends.len();
    let calibration_measured: usize = measured
        .data
        .samples
        .iter()
        .filter(|s| s.group != Group::Test)
        .map(|s| s.points.len())
        .sum();
    Some(Expected {
        truth,
        truth_model,
        data: measured.data,
        tests,
        all_visible: calibration_measured == calibration_views,
    })
}

/// The commands `cmds` measured on `robot`, placed as `s` places it, as every bound of a design
/// takes them: by `s`'s measurement system without noise but with the covariances its noise
/// gives (a point model's `max(σ, 1e-12)`), the data stating `s`'s gravity.
pub(crate) fn measure_expected(
    s: &Scenario,
    robot: &crate::model::robot::Robot,
    cmds: &[Command],
) -> Measured {
    let observer = match &s.measurement {
        Measurement::Points { noise_m } => Observer::Points {
            noise_m: noise_m.max(1e-12),
            rng: None,
        },
        Measurement::Instrument(instrument) => Observer::Expected { instrument },
    };
    let world_from_links = cmds.iter().map(|c| {
        (robot.root_from_links(&c.q).into_iter())
            .map(|p| s.world_from_root * p)
            .collect::<Vec<_>>()
    });
    let mut measured = measure(robot, &s.ends, cmds, world_from_links, observer);
    measured.data.gravity_in_world = s.stated_gravity();
    measured
}

/// `plan` (a variant of the scenario's) with its configurations drawn measurable anew for its
/// own ranges and counts where the instrument plans by sight (a poses plan, or visible joints),
/// as the scenario's loading draws its own ([`crate::experiment::visible::draw`]); `None` when
/// too few are measurable.
fn drawn_anew(s: &Scenario, plan: &Plan) -> Option<Plan> {
    // The scenario's own plan was drawn so when it was read.
    if plan == &s.plan {
        return Some(plan.clone());
    }
    let mut plan = plan.clone();
    plan.drawn = None;
    let Measurement::Instrument(instrument) = &s.measurement else {
        return Some(plan);
    };
    if plan.poses.is_none() && plan.visible.is_empty() {
        return Some(plan);
    }
    let sight =
        crate::experiment::visible::Sight::new(&s.robot, &s.ends, instrument, s.world_from_root);
    let poses = plan.poses.unwrap_or(0);
    plan.drawn = Some(crate::experiment::visible::draw(&sight, &plan, poses, s.seed).ok()?);
    Some(plan)
}

/// Predicts the bound of `plan` for scenario `s`, on the scenario's own test configurations
/// (the working volume), whatever ranges `plan` calibrates over; with the compensated method's
/// bound when the scenario runs that method.
pub fn predict(s: &Scenario, plan: &Plan) -> Prediction {
    assess(s, plan).0
}

/// What the compensated method's bound predicts, for `plan`, of every non-geometric quantity
/// of the scenario's physics (rigid joints without play when it has none); empty when the
/// scenario does not run the compensated method or the bound cannot be formed.
pub fn predict_nongeometric(s: &Scenario, plan: &Plan) -> Vec<QuantityBound> {
    assess(s, plan).1
}

/// [`predict`] and [`predict_nongeometric`] from one measurement of the plan and one extended
/// bound.
pub fn assess(s: &Scenario, plan: &Plan) -> (Prediction, Vec<QuantityBound>) {
    let Some(e) = expected(s, plan) else {
        let none = Prediction {
            bound_rms_m: None,
            compensated_rms_m: None,
            all_visible: false,
        };
        return (none, Vec::new());
    };
    let extended = s
        .methods
        .iter()
        .any(|m| *m == Method::Compensated)
        .then(|| compensated::bound(&e.truth_model, &s.robot, &e.data, &e.tests).ok())
        .flatten();
    let prediction = Prediction {
        bound_rms_m: crate::identify::bound::bound_rms(&e.truth_model, &s.robot, &e.data, &e.tests)
            .ok(),
        compensated_rms_m: extended.as_ref().and_then(|b| b.rms_m.clone().ok()),
        all_visible: e.all_visible,
    };
    let Some(bound) = extended else {
        return (prediction, Vec::new());
    };
    let params = s.physics.clone().unwrap_or_else(NonGeometric::ideal);
    let quantities = with_true_nongeometric(
        &bound.terms,
        &e.truth,
        &params,
        |name, quantity, motion, truth, term| {
            let truth = truth.is_finite().then_some(truth);
            let (standard_error, reason) = match term {
                TermBound::StandardError(se) => {
                    // A compliance c = 1/k: σ_k = σ_c·k² to first order.
                    let se = match (quantity, truth) {
                        ("stiffness", Some(k)) => Some(se * k * k),
                        ("stiffness", None) => None,
                        _ => Some(*se),
                    };
                    (se.filter(|v| v.is_finite()), None)
                }
                TermBound::NotIdentifiable { reason } => (None, Some(reason.to_string())),
            };
            QuantityBound {
                name,
                quantity: quantity.to_string(),
                motion,
                truth,
                standard_error,
                relative_standard_error: standard_error
                    .zip(truth)
                    .filter(|(_, t)| *t != 0.0)
                    .map(|(se, t)| se / t.abs()),
                reason,
            }
        },
    );
    (prediction, quantities)
}

/// One row of a range table: a joint's range as a fraction of its limits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RangeRow {
    pub fraction: f64,
    /// The swept range, in the joint's display unit (deg or mm).
    pub lo: f64,
    pub hi: f64,
    pub prediction: Prediction,
}

/// How the bound depends on one joint's range (others as planned).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointTable {
    pub joint: String,
    /// "deg" or "mm".
    pub unit: &'static str,
    pub rows: Vec<RangeRow>,
}

/// A design study of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Design {
    pub scenario: String,
    /// The scenario's own plan.
    pub planned: Prediction,
    /// What the planned plan tells of the non-geometric quantities (when the scenario runs the
    /// compensated method).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub planned_nongeometric: Vec<QuantityBound>,
    pub joints: Vec<JointTable>,
    /// Bound against samples per joint (ranges as planned; for a poses plan, as many
    /// configurations as that many samples per joint would make).
    pub samples: Vec<(usize, Prediction)>,
    /// The other kind of plan with the same number of calibration configurations and the same
    /// ranges: random poses for a joint-by-joint plan (`"poses"`), or the joint-by-joint plan
    /// for a poses plan (`"joints"`); with its bound.
    pub other_kind: (String, Prediction),
    /// The recommended plan, when a target was given.
    pub recommendation: Option<Recommendation>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recommendation {
    pub target_m: f64,
    /// Whether the target is reached; otherwise the plan is the best found.
    pub reached: bool,
    pub samples_per_joint: usize,
    /// Per calibrated joint: (name, unit, lo, hi) in display units.
    pub ranges: Vec<(String, &'static str, f64, f64)>,
    /// Per held joint: (name, unit, value) in display units.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub held: Vec<(String, &'static str, f64)>,
    pub prediction: Prediction,
    /// What the plan tells of the non-geometric quantities (as [`Design::planned_nongeometric`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub nongeometric: Vec<QuantityBound>,
    #[serde(skip)]
    pub plan: Plan,
}

fn display(s: &Scenario, m: usize, v: f64) -> (f64, &'static str) {
    match s.robot.movable_motion(m) {
        Motion::Rotary => (v.to_degrees(), "deg"),
        Motion::Linear => (v * 1e3, "mm"),
    }
}

fn ok(p: &Prediction) -> Option<f64> {
    p.all_visible.then_some(p.bound_rms_m).flatten()
}

/// Studies scenario `s`: every joint's range over `fractions`, the samples per joint over
/// `sample_counts`, and (with a target) the smallest plan that reaches it.
pub fn study(
    s: &Scenario,
    fractions: &[f64],
    sample_counts: &[usize],
    target_m: Option<f64>,
) -> Design {
    let (planned, planned_nongeometric) = assess(s, &s.plan);
    // A held joint's range is never swept: it has no table.
    let joints = (0..s.robot.dof())
        .filter(|&m| !s.plan.is_held(m))
        .map(|m| {
            let rows = fractions
                .iter()
                .map(|&f| {
                    let mut plan = s.plan.clone();
                    plan.ranges[m] = swept_range(&s.robot, m, f);
                    let (lo, _) = display(s, m, plan.ranges[m].lower);
                    let (hi, _) = display(s, m, plan.ranges[m].upper);
                    RangeRow {
                        fraction: f,
                        lo,
                        hi,
                        prediction: predict(s, &plan),
                    }
                })
                .collect();
            JointTable {
                joint: s.robot.movable(m).name.clone(),
                unit: display(s, m, 0.0).1,
                rows,
            }
        })
        .collect::<Vec<_>>();
    let samples = sample_counts
        .iter()
        .map(|&n| {
            let mut plan = s.plan.clone();
            plan.samples_per_joint = n;
            if plan.poses.is_some() {
                plan.poses = Some(n * plan.calibrated_count(s.robot.dof()));
            }
            (n, predict(s, &plan))
        })
        .collect();
    let other_kind = {
        let mut plan = s.plan.clone();
        let dof = plan.calibrated_count(s.robot.dof()).max(1);
        let kind = match plan.poses {
            None => {
                plan.poses = Some(plan.samples_per_joint * dof);
                plan.move_earlier_joints = false;
                "poses"
            }
            Some(n) => {
                plan.poses = None;
                plan.samples_per_joint =
                    (n / dof).max(crate::experiment::plan::MIN_SAMPLES_PER_JOINT);
                "joints"
            }
        };
        (kind.to_string(), predict(s, &plan))
    };
    let recommendation =
        target_m.map(|target| recommend(s, &joints, fractions, sample_counts, target));
    Design {
        scenario: s.name.clone(),
        planned,
        planned_nongeometric,
        other_kind,
        joints,
        samples,
        recommendation,
    }
}

/// Widest visible ranges first; then the fewest samples per joint that reach the target; then,
/// joint by joint from the base, the smallest range that still reaches it.
fn recommend(
    s: &Scenario,
    joints: &[JointTable],
    fractions: &[f64],
    counts: &[usize],
    target: f64,
) -> Recommendation {
    let mut plan = s.plan.clone();
    for table in joints {
        let Some(m) = s.robot.movable_index_by_name(&table.joint) else {
            continue;
        };
        if let Some(best) = table
            .rows
            .iter()
            .filter(|r| ok(&r.prediction).is_some())
            .map(|r| r.fraction)
            .fold(None, |a: Option<f64>, f| Some(a.map_or(f, |a| a.max(f))))
        {
            plan.ranges[m] = swept_range(&s.robot, m, best);
        }
    }
    let mut reached = false;
    let mut best: (f64, usize) = (f64::INFINITY, plan.samples_per_joint);
    for &n in counts {
        plan.samples_per_joint = n;
        if let Some(b) = ok(&predict(s, &plan)) {
            if b < best.0 {
                best = (b, n);
            }
            if b <= target {
                reached = true;
                best = (b, n);
                break;
            }
        }
    }
    plan.samples_per_joint = best.1;
    if reached {
        for m in (0..s.robot.dof()).filter(|&m| !s.plan.is_held(m)) {
            let mut sorted: Vec<f64> = fractions.to_vec();
            sorted.sort_by(f64::total_cmp);
            for f in sorted {
                let mut trial = plan.clone();
                trial.ranges[m] = swept_range(&s.robot, m, f);
                if ok(&predict(s, &trial)).is_some_and(|b| b <= target) {
                    plan = trial;
                    break;
                }
            }
        }
    }
    let (prediction, nongeometric) = assess(s, &plan);
    let ranges = (0..s.robot.dof())
        .filter(|&m| !s.plan.is_held(m))
        .map(|m| {
            let (lo, unit) = display(s, m, plan.ranges[m].lower);
            let (hi, _) = display(s, m, plan.ranges[m].upper);
            (s.robot.movable(m).name.clone(), unit, lo, hi)
        })
        .collect();
    Recommendation {
        target_m: target,
        reached,
        samples_per_joint: plan.samples_per_joint,
        ranges,
        held: (plan.held.iter())
            .map(|&m| {
                let (v, unit) = display(s, m, plan.home[m]);
                (s.robot.movable(m).name.clone(), unit, v)
            })
            .collect(),
        prediction,
        nongeometric,
        plan,
    }
}

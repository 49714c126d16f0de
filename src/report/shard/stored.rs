//! A shard's stored trials (`outcomes.json`), and the checks that hold each one, read back, to
//! what a user's input is held to and to what a run of its scenario gives.
//!
//! `outcomes.json` carries its hash in `shard.json`, but a hash only tells damage from intent: a
//! shard edited together with its hash, or written by a defective build, must not put numbers
//! into a merged report that no run could give. Every stored trial is checked, and a refusal
//! names the trial and the sample, end, count or method at fault:
//!
//! * its measurements as a measurement file's rows are ([`MeasurementSet::check_values`]: joint
//!   values within the joints' limits widened as the reader widens them, points within
//!   ±[`crate::check::MAX_LENGTH_M`], unit orientations, sane covariances, approach signs −1, 0
//!   or 1), each sample one the plan commands (its group, number and joint values, in the plan's
//!   order), each point one of the scenario's ends, once, and within the tracker's range (widened
//!   by its noise) when the tracker measures;
//! * its counts as the plan makes them: per end, the views commanded are the plan's commands,
//!   those measured its points in the data, and measured + lost = commanded; the trial's totals
//!   are their sums; the views lost by group are within each group's commands and add up, cause
//!   by cause, to the ends' (so no count, nor any sum of them over the trials, can overflow);
//! * what can be recomputed from the stored measurements and models and the re-derived truth is
//!   recomputed, and must be equal bit for bit (the run computed it the same way): the
//!   Cramér–Rao bounds, each method's score against the truth and (but for the compensated
//!   method, whose prediction needs its compensation, which is not stored) against the measured
//!   test points, the refinement report's verdict, and the compensated method's true stiffness
//!   and backlash with their relative errors; each identified model passes the identifiers' own
//!   check ([`check_model`]) and has the truth's joints and ends;
//! * every other figure (the compensated method's held-out score, the refinement's χ², the
//!   identified stiffness and backlash) is non-negative where it is an error or a cost, and
//!   within ±[`MAX_FIGURE`], so that sums and squares over the trials stay finite; a method
//!   succeeded only where every end was seen.

use std::collections::{BTreeMap, HashMap};

use nalgebra::{Matrix3, Point3};
use serde::{Deserialize, Serialize};

use crate::check::{show, within};
use crate::clock::Timing;
use crate::experiment::external::{CommandOutput, MAX_KEPT_OUTPUT_BYTES};
use crate::experiment::plan::{self, Command, LostViews};
use crate::experiment::runner::{
    self, MethodError, MethodOutcome, MethodScore, TrialOutcome, true_robot,
};
use crate::experiment::scenario::{Measurement, Method, MethodSpec, Scenario, ScenarioSet};
use crate::identify::check_model;
use crate::identify::lm::{MAX_ITERATIONS, Termination};
use crate::identify::refine::RefineReport;
use crate::measure::instrument::Instrument;
use crate::measure::measurement::{Group, MeasurementSet, point_covariance};
use crate::measure::view::{EndViews, ViewLoss};
use crate::model::cpc::CpcModel;
use crate::model::robot::{ApproachSide, Motion, Robot};
use crate::score::accuracy::AccuracyScore;
use crate::score::{
    self, ErrorStats, PointScore, QuantityScore, against_test_points, against_truth,
};
use crate::truth::nongeometric::NonGeometric;

mod accuracy;
use accuracy::check_accuracy;

/// The largest magnitude of a stored figure that is not recomputed (χ², the compensated
/// method's held-out errors, identified stiffness and backlash): far beyond what a run gives
/// (its lengths are within ±1e6 m, its χ² below 1e40), and small enough that the summary's sums
/// and squares of it over any number of trials stay finite.
pub const MAX_FIGURE: f64 = 1e100;

/// One trial's outcome as `outcomes.json` holds it: a [`TrialOutcome`] without the true robot
/// and the root's pose (the scenario gives both), with each method by name and a failure by its
/// text.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct StoredTrial {
    pub(super) point: usize,
    pub(super) trial: usize,
    data: MeasurementSet,
    views_measured: usize,
    views_commanded: usize,
    views: Vec<EndViews>,
    lost_by_group: Vec<LostViews>,
    bound_rms_m: Option<f64>,
    bound_compensated_rms_m: Option<f64>,
    methods: Vec<(String, Result<MethodScore, String>)>,
    /// What each method's identification cost, in the order of `methods`.
    timings: Vec<Option<Timing>>,
    /// The output of each method's command, where it keeps it (`keep_output`), in the order of
    /// `methods`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    outputs: Vec<Option<CommandOutput>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    accuracy_nominal: Option<Result<AccuracyScore, String>>,
}

/// What the checks of a sweep point's stored trials take from its scenario, derived once for
/// all of them: the plan's commands, where each `(group, sample)` is among them, the approach
/// sides the physics records at each (with physics), the commands of each group (by name), the
/// test configurations, and the non-geometric parameters the compensated method's quantities
/// are scored against.
pub(super) struct PointPlan {
    cmds: Vec<Command>,
    approach: Option<Vec<Vec<ApproachSide>>>,
    at: HashMap<(Group, u64), usize>,
    per_group: HashMap<String, usize>,
    test_configs: Vec<Vec<f64>>,
    params: NonGeometric,
}

impl PointPlan {
    pub(super) fn of(s: &Scenario) -> PointPlan {
        let cmds = runner::commands(s);
        let at = (cmds.iter().enumerate())
            .map(|(i, c)| ((c.group, c.id), i))
            .collect();
        let mut per_group: HashMap<String, usize> = HashMap::new();
        for c in &cmds {
            *per_group.entry(c.group.name(&s.robot)).or_default() += 1;
        }
        PointPlan {
            test_configs: plan::test_configurations(&cmds),
            approach: (s.physics.is_some()).then(|| plan::approach_of(&s.robot, &cmds)),
            cmds,
            at,
            per_group,
            // As the runner scores the compensated method without physics.
            params: s.physics.clone().unwrap_or_else(NonGeometric::ideal),
        }
    }
}

/// A text read from a shard, for a message: escaped (it stays one line) and at most 60
/// characters.
fn shown(text: &str) -> String {
    let mut s: String = text.escape_debug().take(60).collect();
    if text.escape_debug().nth(60).is_some() {
        s.push('…');
    }
    s
}

/// "trial 3", or "trial 3 at camera.noise_px = 0.2" in a sweep.
fn trial_label(set: &ScenarioSet, point: usize, trial: usize) -> String {
    match &set.sweep {
        Some((key, values)) => format!("trial {trial} at {key} = {}", show(values[point])),
        None => format!("trial {trial}"),
    }
}

impl StoredTrial {
    pub(super) fn of(t: &TrialOutcome) -> StoredTrial {
        StoredTrial {
            point: t.point,
            trial: t.trial,
            data: t.data.clone(),
            views_measured: t.views_measured,
            views_commanded: t.views_commanded,
            views: t.views.clone(),
            lost_by_group: t.lost_by_group.clone(),
            bound_rms_m: t.bound_rms_m,
            bound_compensated_rms_m: t.bound_compensated_rms_m,
            methods: (t.methods.iter())
                .map(|m| {
                    let result = m.result.clone().map_err(|e| e.to_string());
                    (m.method.name().to_string(), result)
                })
                .collect(),
            timings: t.methods.iter().map(|m| m.timing).collect(),
            outputs: match t.methods.iter().any(|m| m.output.is_some()) {
                true => t.methods.iter().map(|m| m.output.clone()).collect(),
                false => Vec::new(),
            },
            accuracy_nominal: t.accuracy_nominal.clone(),
        }
    }

    /// The trial's outcome in `set` (whose sweep points' plans are `plans`), or why the stored
    /// trial is not one a run of it gives (see the module docs).
    pub(super) fn outcome(
        self,
        set: &ScenarioSet,
        plans: &[PointPlan],
    ) -> Result<TrialOutcome, String> {
        let (Some(s), Some(plan)) = (set.points.get(self.point), plans.get(self.point)) else {
            return Err(format!("sweep point {} is not in the scenario", self.point));
        };
        let label = trial_label(set, self.point, self.trial);
        let in_trial = |e: String| format!("{label}: {e}");
        let methods = self.methods(s).map_err(in_trial)?;
        check_data(&self.data, s, plan).map_err(in_trial)?;
        self.check_views(s, plan).map_err(in_trial)?;
        let truth = true_robot(s, self.trial);
        let truth_model = CpcModel::from_robot(&truth, &s.world_from_root, &s.ends)
            .map_err(|e| in_trial(e.to_string()))?;
        self.check_bounds(s, plan, &truth_model).map_err(in_trial)?;
        check_accuracy(s, self.accuracy_nominal.as_ref())
            .map_err(|e| in_trial(format!("the nominal model's {e}")))?;
        let scoring = Scoring {
            s,
            plan,
            data: &self.data,
            truth: &truth,
            truth_model: &truth_model,
        };
        let unseen = self.views.iter().any(|v| v.measured == 0);
        check_timings(&methods, unseen).map_err(in_trial)?;
        for m in &methods {
            let name = m.method.name();
            let Ok(score) = &m.result else { continue };
            if unseen {
                return Err(in_trial(format!(
                    "method '{name}' succeeded, though an end was never measured"
                )));
            }
            (scoring.check(&m.method, score))
                .map_err(|e| in_trial(format!("method '{name}': {e}")))?;
        }
        Ok(TrialOutcome {
            point: self.point,
            trial: self.trial,
            truth,
            world_from_root: s.world_from_root,
            data: self.data,
            views_measured: self.views_measured,
            views_commanded: self.views_commanded,
            views: self.views,
            lost_by_group: self.lost_by_group,
            bound_rms_m: self.bound_rms_m,
            bound_compensated_rms_m: self.bound_compensated_rms_m,
            methods,
            accuracy_nominal: self.accuracy_nominal,
        })
    }

    /// The methods' outcomes, which must be those of the scenario's methods, by name and in
    /// order.
    fn methods(&self, s: &Scenario) -> Result<Vec<MethodOutcome>, String> {
        if self.methods.len() != s.methods.len() || self.timings.len() != s.methods.len() {
            return Err(format!(
                "{} methods and {} timings, and the scenario has {} methods",
                self.methods.len(),
                self.timings.len(),
                s.methods.len()
            ));
        }
        if !self.outputs.is_empty() && self.outputs.len() != s.methods.len() {
            return Err(format!(
                "{} methods' outputs, and the scenario has {} methods",
                self.outputs.len(),
                s.methods.len()
            ));
        }
        (s.methods
            .iter()
            .zip(&self.methods)
            .zip(&self.timings)
            .enumerate())
        .map(|(k, ((spec, (name, result)), timing))| {
            if spec.name() != name {
                return Err(format!(
                    "method '{}' where the scenario has '{}'",
                    shown(name),
                    spec.name()
                ));
            }
            let output = self.outputs.get(k).cloned().flatten();
            check_output(spec, output.as_ref(), timing.is_some())?;
            Ok(MethodOutcome {
                method: spec.clone(),
                result: result.clone().map_err(MethodError::Failed),
                timing: *timing,
                output,
            })
        })
        .collect()
    }

    /// Refuses view counts that are not those the plan of `s` (`plan`) and the data make.
    fn check_views(&self, s: &Scenario, plan: &PointPlan) -> Result<(), String> {
        let commanded = plan.cmds.len();
        if self.views.len() != s.ends.len() {
            return Err(format!(
                "views of {} ends, and the scenario measures {}",
                self.views.len(),
                s.ends.len()
            ));
        }
        let mut lost_by_cause: BTreeMap<&ViewLoss, usize> = BTreeMap::new();
        let mut measured = 0;
        for (v, &e) in self.views.iter().zip(&s.ends) {
            let end = &s.robot.link(e).name;
            if v.end != *end {
                return Err(format!(
                    "views of end '{}' where the scenario measures '{end}'",
                    shown(&v.end)
                ));
            }
            let mut lost = 0usize;
            for (i, (cause, n)) in v.lost.iter().enumerate() {
                if *n == 0 || *n > commanded || v.lost[..i].iter().any(|(c, _)| c == cause) {
                    return Err(format!(
                        "views of '{end}': {n} lost for '{}', of {commanded} commanded (or that cause twice)",
                        shown(&cause.to_string())
                    ));
                }
                lost = lost.saturating_add(*n);
                let by_cause = lost_by_cause.entry(cause).or_default();
                *by_cause = by_cause.saturating_add(*n);
            }
            let points = (self.data.samples.iter().flat_map(|x| &x.points))
                .filter(|p| p.end == e)
                .count();
            if v.commanded != commanded
                || v.measured != points
                || v.measured.checked_add(lost) != Some(commanded)
            {
                return Err(format!(
                    "views of '{end}': {} measured and {lost} lost of {} commanded, where the plan commands {commanded} and the data hold {points} points of it",
                    v.measured, v.commanded
                ));
            }
            measured += v.measured;
        }
        let ends = s.ends.len();
        if self.views_commanded != commanded * ends || self.views_measured != measured {
            return Err(format!(
                "views_measured {} of views_commanded {}, where its views of each end add up to {measured} of {} ({commanded} configurations × {ends} ends)",
                self.views_measured,
                self.views_commanded,
                commanded * ends
            ));
        }
        self.check_lost_by_group(plan, ends, &lost_by_cause)
    }

    /// Refuses views lost by group that are not within each group's commands (× `ends`), or do
    /// not add up, cause by cause, to those lost of each end (`by_end`).
    fn check_lost_by_group(
        &self,
        plan: &PointPlan,
        ends: usize,
        by_end: &BTreeMap<&ViewLoss, usize>,
    ) -> Result<(), String> {
        let mut by_group: BTreeMap<&ViewLoss, usize> = BTreeMap::new();
        for (i, l) in self.lost_by_group.iter().enumerate() {
            let commands = plan.per_group.get(&l.group).copied().unwrap_or(0);
            let twice =
                (self.lost_by_group[..i].iter()).any(|k| k.group == l.group && k.cause == l.cause);
            if commands == 0 || l.views == 0 || l.views > commands * ends || twice {
                return Err(format!(
                    "lost_by_group: {} views of group '{}' lost for '{}', where the plan commands {} views of the group (or that group and cause twice)",
                    l.views,
                    shown(&l.group),
                    shown(&l.cause.to_string()),
                    commands * ends
                ));
            }
            let sum = by_group.entry(&l.cause).or_default();
            *sum = sum.saturating_add(l.views);
        }
        if by_group != *by_end {
            let cause = (by_group.keys().chain(by_end.keys()))
                .find(|c| by_group.get(*c) != by_end.get(*c))
                .copied();
            let count =
                |m: &BTreeMap<&ViewLoss, usize>| cause.and_then(|c| m.get(c)).copied().unwrap_or(0);
            return Err(format!(
                "lost_by_group: {} views lost for '{}' by group, and {} by end",
                count(&by_group),
                shown(&cause.map(ViewLoss::to_string).unwrap_or_default()),
                count(by_end)
            ));
        }
        Ok(())
    }

    /// Refuses bounds that are not those of the trial's measurements.
    fn check_bounds(
        &self,
        s: &Scenario,
        plan: &PointPlan,
        truth_model: &CpcModel,
    ) -> Result<(), String> {
        let (plain, compensated) = runner::bounds(s, truth_model, &self.data, &plan.test_configs);
        let m = |b: Option<f64>| b.map_or("none".to_string(), |b| format!("{} m", show(b)));
        for (key, stored, again) in [
            ("bound_rms_m", self.bound_rms_m, plain),
            (
                "bound_compensated_rms_m",
                self.bound_compensated_rms_m,
                compensated,
            ),
        ] {
            if stored != again {
                return Err(format!(
                    "{key} is {}, and the bound of its measurements {}",
                    m(stored),
                    m(again)
                ));
            }
        }
        Ok(())
    }
}

/// Refuses measurements whose indices do not fit `robot` (they would be read out of range).
fn fits_robot(data: &MeasurementSet, robot: &Robot) -> Result<(), String> {
    crate::identify::checks::check_rows(robot, data).map_err(|e| e.to_string())?;
    // The approach signs, which the identifiers' rows do not carry.
    let dof = robot.dof();
    match (data.samples.iter()).find(|s| s.approach.as_ref().is_some_and(|a| a.len() != dof)) {
        Some(s) => Err(format!(
            "sample {} of group {} has approach signs that do not fit a robot of {dof} movable joints",
            s.id,
            s.group.name(robot)
        )),
        None => Ok(()),
    }
}

/// Refuses measurements that no run of `s` (its plan `plan`) gives: values a measurement file
/// may not hold, samples the plan does not command, points of other ends or out of the
/// tracker's reach.
fn check_data(data: &MeasurementSet, s: &Scenario, plan: &PointPlan) -> Result<(), String> {
    let robot = &s.robot;
    fits_robot(data, robot)?;
    data.check_values(robot).map_err(|e| e.to_string())?;
    let range = match &s.measurement {
        Measurement::Instrument(Instrument::Tracker(t)) => Some(t.measured_range_m()),
        _ => None,
    };
    let mut next = 0;
    for sample in &data.samples {
        let name = || {
            format!(
                "sample {} of group '{}'",
                sample.id,
                sample.group.name(robot)
            )
        };
        let Some(&c) = plan.at.get(&(sample.group, sample.id)) else {
            return Err(format!("{}: not a configuration the plan commands", name()));
        };
        if c < next {
            return Err(format!(
                "{}: given twice, or out of the plan's order",
                name()
            ));
        }
        next = c + 1;
        if sample.q != plan.cmds[c].q {
            return Err(format!(
                "{}: joint values other than those the plan commands",
                name()
            ));
        }
        if sample.approach.as_ref() != plan.approach.as_ref().map(|a| &a[c]) {
            return Err(format!(
                "{}: approach signs other than those of the plan's moves",
                name()
            ));
        }
        if sample.points.is_empty() {
            return Err(format!(
                "{}: no point (such a command leaves no sample)",
                name()
            ));
        }
        let mut last = None;
        for p in &sample.points {
            let end = &robot.link(p.end).name;
            let k = s.ends.iter().position(|&e| e == p.end);
            if k.is_none() || k <= last {
                return Err(format!(
                    "{}: end '{end}' is not one the scenario measures, or measured twice or out of order",
                    name()
                ));
            }
            last = k;
            let r = p.point_in_world.coords.norm();
            if let Some((lo, hi)) = range.filter(|(lo, hi)| !(r >= *lo && r <= *hi)) {
                return Err(format!(
                    "{}, end '{end}': the point is {} m from the tracker, outside its range widened by its noise ({} to {} m)",
                    name(),
                    show(r),
                    show(lo),
                    show(hi)
                ));
            }
            let extras = expected_extras(&s.measurement, &p.point_in_world);
            let carried = (p.world_from_plate_rotation, p.covariance_m2);
            if p.line != 0 || extras.is_some_and(|cov| (None, cov) != carried) {
                return Err(format!(
                    "{}, end '{end}': a line number, orientation or covariance other than its instrument gives",
                    name()
                ));
            }
        }
    }
    Ok(())
}

/// The orientation and covariance a point measured at `point` by `measurement` carries where
/// they are functions of the point: none and σ²·I for bare points, none and the tracker's
/// first-order covariance for the tracker; `None` for the camera (its plate's orientation and
/// covariance come from the disks' images, which are not stored).
fn expected_extras(measurement: &Measurement, point: &Point3<f64>) -> Option<Option<Matrix3<f64>>> {
    match measurement {
        Measurement::Points { noise_m } => Some(point_covariance(*noise_m)),
        Measurement::Instrument(Instrument::Tracker(t)) => {
            Some(t.measured_covariance(&point.coords))
        }
        Measurement::Instrument(Instrument::Camera(_)) => None,
    }
}

/// What a stored method score of one trial is checked against.
struct Scoring<'a> {
    s: &'a Scenario,
    plan: &'a PointPlan,
    data: &'a MeasurementSet,
    /// The trial's true robot and its model.
    truth: &'a Robot,
    truth_model: &'a CpcModel,
}

/// `v` m in mm, for a message.
fn mm(v: f64) -> String {
    show(v * 1e3)
}

impl Scoring<'_> {
    /// Refuses a score of `method` that is not the one its model and the trial give.
    fn check(&self, method: &MethodSpec, score: &MethodScore) -> Result<(), String> {
        check_model(&score.model).map_err(|e| e.to_string())?;
        if !score.model.same_structure(self.truth_model) {
            return Err("the identified model's joints or ends are not the robot's".into());
        }
        let truth = against_truth(&score.model, self.truth_model, &self.plan.test_configs);
        if truth != score.truth {
            return Err(format!(
                "its score against the truth (mean {} mm) is not its model's (mean {} mm)",
                mm(score.truth.position.mean_m),
                mm(truth.position.mean_m)
            ));
        }
        self.check_test(method, score.test.as_ref(), &score.model)?;
        check_accuracy(self.s, score.accuracy.as_ref())?;
        match (&score.refine, method.refines()) {
            (Some(r), true) => check_refine(r, self.data)?,
            (None, false) => {}
            (r, refines) => {
                return Err(format!(
                    "{} refinement report, and the method {}",
                    if r.is_some() { "a" } else { "no" },
                    if refines {
                        "refines"
                    } else {
                        "does not refine"
                    }
                ));
            }
        }
        if *method == Method::Compensated {
            score
                .nongeometric
                .iter()
                .try_for_each(|q| self.check_quantity(q))
        } else if score.nongeometric.is_empty() {
            Ok(())
        } else {
            Err("stiffness and backlash scores, which only the compensated method has".into())
        }
    }

    /// Refuses a held-out score (`test`) against the measured test points that is not `model`'s;
    /// of the compensated method, whose prediction is not stored, one that is not of the same
    /// points or whose figures are not sane.
    fn check_test(
        &self,
        method: &MethodSpec,
        test: Option<&PointScore>,
        model: &CpcModel,
    ) -> Result<(), String> {
        let plain = against_test_points(model, &self.s.robot, self.data);
        let mean = |p: Option<&PointScore>| p.map_or("none".into(), |p| mm(p.position.mean_m));
        let differs = || {
            format!(
                "its score against the measured test points (mean {} mm) is not its model's (mean {} mm)",
                mean(test),
                mean(plain.as_ref())
            )
        };
        if *method != Method::Compensated {
            return if plain.as_ref() == test {
                Ok(())
            } else {
                Err(differs())
            };
        }
        let Some(test) = test else { return Ok(()) };
        let shape = |p: &PointScore| {
            let ends: Vec<(String, usize)> = (p.ends.iter())
                .map(|e| (e.end.clone(), e.position.count))
                .collect();
            (p.configurations, p.position.count, ends)
        };
        let stats = std::iter::once(&test.position).chain(test.ends.iter().map(|e| &e.position));
        if plain.as_ref().map(shape) != Some(shape(test)) || !stats.into_iter().all(sane_stats) {
            return Err(format!(
                "its score against the measured test points (mean {} mm) is not one of its data's test points",
                mean(Some(test))
            ));
        }
        Ok(())
    }

    /// Refuses a stiffness or backlash score that is not one of the robot's, whose true value
    /// or relative error is not what the scenario and its identified value give, or whose
    /// figures are not within ±[`MAX_FIGURE`].
    fn check_quantity(&self, q: &QuantityScore) -> Result<(), String> {
        let truth = true_quantity(q, self.truth, &self.plan.params)?;
        let figures = [q.identified, q.standard_error, q.relative_error];
        let sane = q.truth == truth.is_finite().then_some(truth)
            && q.relative_error == score::relative_error(q.identified, truth)
            && figures
                .iter()
                .flatten()
                .all(|v| within(v.abs(), 0.0, MAX_FIGURE))
            && q.standard_error.is_none_or(|e| e >= 0.0);
        if !sane {
            return Err(format!(
                "the {} of '{}': its true value, identified value, standard error or relative error is not one the scenario and its identification give",
                q.quantity, q.name
            ));
        }
        Ok(())
    }
}

/// The true value of the stored quantity `q` of the true robot `truth` under `params`, or why
/// `q` (its name, quantity and kind) is not one of the robot's.
fn true_quantity(q: &QuantityScore, truth: &Robot, params: &NonGeometric) -> Result<f64, String> {
    let unknown = || {
        format!(
            "'{}' {}: not a stiffness or backlash of the robot",
            shown(&q.name),
            shown(&q.quantity)
        )
    };
    if let Some(m) = truth.movable_index_by_name(&q.name) {
        let p = params.joint(truth, m);
        return match q.quantity.as_str() {
            _ if q.motion != truth.movable_motion(m) => Err(unknown()),
            "stiffness" => Ok(p.stiffness),
            "backlash" => Ok(p.backlash),
            _ => Err(unknown()),
        };
    }
    let (link, axis) = q.name.rsplit_once(" about ").ok_or_else(unknown)?;
    let a = (["x", "y", "z"].iter().position(|x| *x == axis)).ok_or_else(unknown)?;
    if truth.link_index(link).is_none() || q.quantity != "stiffness" || q.motion != Motion::Rotary {
        return Err(unknown());
    }
    Ok(score::true_link_stiffness(params, link)[a])
}

/// Whether error statistics are finite, non-negative, within [`MAX_FIGURE`] and ordered (the
/// mean and the RMS at most the largest, to rounding).
fn sane_stats(e: &ErrorStats) -> bool {
    let below_max = |v: f64| v <= e.max_m * (1.0 + 1e-9);
    [e.mean_m, e.rms_m, e.max_m]
        .iter()
        .all(|&v| within(v, 0.0, MAX_FIGURE))
        && below_max(e.mean_m)
        && below_max(e.rms_m)
}

/// Refuses a refinement report that a refinement of `data` cannot give: its verdict
/// (`model_mismatch`) not that of its χ² and degrees of freedom, a weighting that is not the
/// data's, more degrees of freedom than the data's coordinates, a count of iterations beyond the
/// refinements' own bound, a χ² below 0 or beyond [`MAX_FIGURE`], a relative singular value
/// outside (0, 1], a termination whose cost change is not finite.
fn check_refine(r: &RefineReport, data: &MeasurementSet) -> Result<(), String> {
    let again = RefineReport::of(
        r.termination,
        r.iterations,
        (r.initial_chi2, r.chi2),
        (r.dof, 0),
        r.weighted,
        r.relative_singular_value,
    )
    .map_err(|e| format!("its refinement report: {e}"))?;
    let coordinates = 3 * (data.samples.iter()).map(|s| s.points.len()).sum::<usize>();
    let most_iterations = MAX_ITERATIONS * crate::identify::compensated::MAX_ROUNDS;
    let sane = again == *r
        && r.weighted == data.has_covariance()
        && r.dof <= coordinates
        && (1..=most_iterations).contains(&r.iterations)
        && within(r.chi2, 0.0, MAX_FIGURE)
        && within(r.initial_chi2, 0.0, MAX_FIGURE)
        && r.relative_singular_value > 0.0
        && r.relative_singular_value <= 1.0
        && match r.termination {
            Termination::Converged { cost_change } => cost_change.is_finite(),
            _ => true,
        };
    if !sane {
        return Err(format!(
            "its refinement report (χ² {} over {} degrees of freedom, {}model mismatch, {} iterations) is not one a refinement of its data gives",
            show(r.chi2),
            r.dof,
            if r.model_mismatch { "" } else { "no " },
            r.iterations
        ));
    }
    Ok(())
}

/// Refuses a stored command output of a method that keeps none, none of one that keeps it and
/// ran, or one longer than what is kept (each stream's last [`MAX_KEPT_OUTPUT_BYTES`], and the
/// line saying it was cut).
fn check_output(
    spec: &MethodSpec,
    output: Option<&CommandOutput>,
    ran: bool,
) -> Result<(), String> {
    let name = spec.name();
    let Some(output) = output else {
        if spec.keeps_output() && ran {
            return Err(format!(
                "method '{name}' keeps its output, and none is stored"
            ));
        }
        return Ok(());
    };
    if !spec.keeps_output() {
        return Err(format!(
            "method '{name}' keeps no output, and one is stored"
        ));
    }
    let most = 3 * MAX_KEPT_OUTPUT_BYTES as usize + 100;
    for (stream, text) in [("stdout", &output.stdout), ("stderr", &output.stderr)] {
        if text.len() > most {
            return Err(format!(
                "method '{name}': a {stream} of {} bytes, more than is kept",
                text.len()
            ));
        }
    }
    Ok(())
}

/// Longest time a stored identification may have taken, s (a year: far beyond any timeout).
pub const MAX_TIMING_S: f64 = 3.2e7;

/// Refuses timings a run cannot give: a method timed in a trial whose ends were not all seen
/// (no method ran), one not timed in a trial where every method ran, or a time that is not a
/// number from 0 to [`MAX_TIMING_S`].
fn check_timings(methods: &[MethodOutcome], unseen: bool) -> Result<(), String> {
    for m in methods {
        let name = m.method.name();
        let Some(t) = m.timing else {
            if unseen {
                continue;
            }
            return Err(format!("method '{name}' ran untimed"));
        };
        if unseen {
            return Err(format!(
                "method '{name}' is timed, though an end was never measured"
            ));
        }
        for (what, value) in [("wall", Some(t.wall_s)), ("CPU", t.cpu_s)] {
            if let Some(v) = value.filter(|&v| !within(v, 0.0, MAX_TIMING_S)) {
                return Err(format!("method '{name}': a {what} time of {} s", show(v)));
            }
        }
    }
    Ok(())
}

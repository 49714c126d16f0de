//! The summary of a scenario run: its trials aggregated per sweep point and method
//! ([`summarize`]), the failure reasons grouped by what they say ([`group_reasons`]), and the
//! refusal of a run in which no method ever succeeded ([`check_successes`]); the methods that
//! never did ([`never_succeeded`]).
//!
//! Every figure is in the unit its field names (mm, deg); the summary is what `summary.json`
//! holds, so the order in which values are summed here is part of the file's bytes.

use serde::Serialize;

pub mod accuracy;

use super::ReportError;
use crate::experiment::runner::{MethodError, MethodScore, RunResult, TrialOutcome};
use crate::experiment::scenario::{Method, MethodSpec, ScenarioSet};

/// Mean, RMS and max of a figure, in the unit its key names.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Figure {
    /// Mean over trials of each trial's mean.
    pub mean: f64,
    /// Root of the mean over trials of each trial's mean square.
    pub rms: f64,
    /// Largest single value.
    pub max: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointSummary {
    pub joint: String,
    /// Mean over trials of the axis direction error, degrees.
    pub direction_deg: f64,
    /// Mean over trials of the axis location error, mm (revolute joints).
    pub location_mm: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EndAxis {
    pub end: String,
    pub joint: String,
    /// Mean over trials of the last axis's orientation error, degrees.
    pub error_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodSummary {
    pub method: String,
    pub trials_ok: usize,
    /// Why the other trials failed (reason, count).
    pub failures: Vec<(String, usize)>,
    /// Held-out position error against the true geometric points, mm.
    pub truth_position_mm: Option<Figure>,
    /// Held-out position error against the measured test points, mm.
    pub test_position_mm: Option<Figure>,
    /// Last-axis orientation error, mean over ends and trials, degrees.
    pub last_axis_deg: Option<f64>,
    pub last_axes: Vec<EndAxis>,
    pub joints: Vec<JointSummary>,
    /// The RMS held-out error against the truth over the Cramér–Rao bound (1: efficient).
    pub rms_over_bound: Option<f64>,
    /// Refined method: trials whose residuals exceed what the stated noise explains, and the
    /// mean χ²/dof.
    pub model_mismatch_trials: Option<usize>,
    pub mean_chi2_per_dof: Option<f64>,
    /// Refining methods: each direction of the parameters the data left undetermined, in words
    /// with its cause where the rig can tell ([`UndeterminedDirection::words`](crate::identify::determined::UndeterminedDirection::words)),
    /// with the number of trials that left it, most frequent first.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub undetermined: Vec<(String, usize)>,
    /// Compensated method: every identified stiffness and backlash against the truth.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub nongeometric: Vec<QuantitySummary>,
    /// The accuracy test with this method's models, when the scenario has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accuracy: Option<accuracy::AccuracySummary>,
}

/// One non-geometric quantity of the compensated method over the trials, SI (`unit`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QuantitySummary {
    /// The joint, or `link about axis`.
    pub name: String,
    /// `stiffness` or `backlash`.
    pub quantity: String,
    pub unit: &'static str,
    /// The true value (of the last trial's truth; `None`: a link the truth keeps rigid).
    pub truth: Option<f64>,
    /// Trials that identified it, and those whose plan could not.
    pub identified_trials: usize,
    pub not_identifiable_trials: usize,
    /// Mean over the identifying trials of the identified value and of the relative error.
    pub mean_identified: Option<f64>,
    pub mean_relative_error: Option<f64>,
    /// The first reason given for not identifying it.
    pub reason: Option<String>,
    /// Trials in which only the payloads made it identifiable.
    #[serde(skip_serializing_if = "is_zero")]
    pub by_payloads_trials: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// A joint the plan holds: it moves no target, so it is neither swept nor calibrated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HeldSummary {
    pub joint: String,
    /// Where it stays in every command, degrees (revolute joints) or mm (prismatic ones).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value_mm: Option<f64>,
    /// Why it is held: `moves no target`.
    pub reason: &'static str,
}

/// Why a plan holds a joint, as reports say it.
pub const HELD_REASON: &str = "moves no target";

/// The joints the plan of `s` holds, with their values in user units.
pub fn held_joints(s: &crate::experiment::scenario::Scenario) -> Vec<HeldSummary> {
    use crate::model::robot::Motion;
    (s.plan.held.iter())
        .map(|&m| {
            let value = s.plan.home[m] / s.robot.movable_motion(m).user_scale();
            let rotary = s.robot.movable_motion(m) == Motion::Rotary;
            HeldSummary {
                joint: s.robot.movable(m).name.clone(),
                value_deg: rotary.then_some(value),
                value_mm: (!rotary).then_some(value),
                reason: HELD_REASON,
            }
        })
        .collect()
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointSummary {
    /// The swept key's value at this point.
    pub value: Option<f64>,
    /// The joints the plan holds (none: every movable joint is calibrated).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub held: Vec<HeldSummary>,
    /// What the plan made visible (`None`: a plan drawn without looking).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub visible_plan: Option<crate::report::visible::VisiblePlan>,
    pub trials: usize,
    pub views_measured: usize,
    pub views_commanded: usize,
    /// The plate views lost over the trials, by group and cause (none: every view measured).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub lost_views: Vec<crate::experiment::plan::LostViews>,
    /// The Cramér–Rao bound on the RMS held-out position error, mm (root mean square over
    /// trials), when the measurements carry covariances.
    pub bound_rms_mm: Option<f64>,
    /// The same for the compensated method's extended model, when the scenario runs it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bound_compensated_rms_mm: Option<f64>,
    /// The accuracy test (`[accuracy]`) and the nominal model's figures, when the scenario has
    /// one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub accuracy: Option<accuracy::PointAccuracy>,
    pub methods: Vec<MethodSummary>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub description: Option<String>,
    pub robot: String,
    pub seed: u64,
    pub sweep_key: Option<String>,
    pub points: Vec<PointSummary>,
}

/// Aggregates a run.
pub fn summarize(set: &ScenarioSet, run: &RunResult) -> Summary {
    let points = (0..set.points.len())
        .map(|p| point_summary(set, run, p))
        .collect();
    let first = &set.points[0];
    Summary {
        scenario: set.name.clone(),
        description: first.description.clone(),
        robot: first.robot.name().to_string(),
        seed: first.seed,
        sweep_key: set.sweep.as_ref().map(|(k, _)| k.clone()),
        points,
    }
}

/// The summary of sweep point `p`: its trials, views, bound and methods.
fn point_summary(set: &ScenarioSet, run: &RunResult, p: usize) -> PointSummary {
    let trials: Vec<&TrialOutcome> = run.trials.iter().filter(|t| t.point == p).collect();
    let rms_mm = |bound: fn(&TrialOutcome) -> Option<f64>| {
        let bounds: Vec<f64> = trials.iter().filter_map(|t| bound(t)).collect();
        (bounds.len() == trials.len() && !bounds.is_empty())
            .then(|| (bounds.iter().map(|b| b * b).sum::<f64>() / bounds.len() as f64).sqrt() * 1e3)
    };
    let bound_rms_mm = rms_mm(|t| t.bound_rms_m);
    let bound_compensated_rms_mm = rms_mm(|t| t.bound_compensated_rms_m);
    let methods = set.points[p]
        .methods
        .iter()
        .enumerate()
        .map(|(mi, method)| {
            let mut tally = MethodTally::default();
            for t in &trials {
                tally.add(&t.methods[mi].result);
            }
            let bound = if *method == Method::Compensated {
                bound_compensated_rms_mm
            } else {
                bound_rms_mm
            };
            MethodSummary {
                accuracy: accuracy::method_summary(&set.points[p], &trials, mi),
                ..tally.finish(method, bound)
            }
        })
        .collect();
    PointSummary {
        value: set.sweep.as_ref().map(|(_, v)| v[p]),
        held: held_joints(&set.points[p]),
        visible_plan: crate::report::visible::VisiblePlan::of(&set.points[p]),
        trials: trials.len(),
        views_measured: trials.iter().map(|t| t.views_measured).sum(),
        views_commanded: trials.iter().map(|t| t.views_commanded).sum(),
        lost_views: {
            let mut tally = Vec::new();
            for t in &trials {
                for l in &t.lost_by_group {
                    crate::experiment::plan::LostViews::add(
                        &mut tally,
                        l.group.clone(),
                        &l.cause,
                        l.views,
                    );
                }
            }
            tally
        },
        bound_rms_mm,
        bound_compensated_rms_mm,
        accuracy: accuracy::point_accuracy(&set.points[p], &trials),
        methods,
    }
}

/// One method's trials at one sweep point, summed as they come (in trial order).
#[derive(Default)]
struct MethodTally {
    ok: usize,
    failures: Vec<(String, usize)>,
    /// Per successful trial: the (mean, RMS, max) held-out error against the truth, mm.
    truth: Vec<(f64, f64, f64)>,
    /// Per successful trial with test rows: the same against the measured test points, mm.
    test: Vec<(f64, f64, f64)>,
    /// Per joint: name, summed direction error (deg), summed location error (mm).
    joints: Vec<(String, f64, Option<f64>)>,
    /// Per end: name, last joint, summed last-axis error (deg).
    axes: Vec<(String, String, f64)>,
    mismatch: usize,
    chi2_per_dof: Vec<f64>,
    /// Refining methods: the undetermined directions (in words) and their trials.
    undetermined: Vec<(String, usize)>,
    /// Per non-geometric quantity: its last score, the identified values and relative errors,
    /// trials not identifying it and the first reason.
    nongeometric: Vec<QuantityTally>,
}

#[derive(Default)]
struct QuantityTally {
    last: Option<crate::score::QuantityScore>,
    values: Vec<f64>,
    errors: Vec<f64>,
    not_identifiable: usize,
    reason: Option<String>,
    by_payloads: usize,
}

impl MethodTally {
    fn add(&mut self, result: &Result<MethodScore, MethodError>) {
        match result {
            Err(error) => {
                let reason = error.to_string();
                match self.failures.iter_mut().find(|(r, _)| *r == reason) {
                    Some((_, n)) => *n += 1,
                    None => self.failures.push((reason, 1)),
                }
            }
            Ok(score) => self.add_score(score),
        }
    }

    fn add_score(&mut self, score: &MethodScore) {
        self.ok += 1;
        if let Some(r) = &score.refine {
            self.mismatch += usize::from(r.model_mismatch);
            for d in &r.undetermined {
                let words = d.words();
                match self.undetermined.iter_mut().find(|(p, _)| *p == words) {
                    Some((_, n)) => *n += 1,
                    None => self.undetermined.push((words, 1)),
                }
            }
            if r.dof > 0 {
                self.chi2_per_dof.push(r.chi2 / r.dof as f64);
            }
        }
        if self.nongeometric.is_empty() {
            self.nongeometric = (0..score.nongeometric.len())
                .map(|_| QuantityTally::default())
                .collect();
        }
        for (acc, q) in self.nongeometric.iter_mut().zip(&score.nongeometric) {
            match q.identified {
                Some(v) => acc.values.push(v),
                None => acc.not_identifiable += 1,
            }
            acc.errors.extend(q.relative_error);
            acc.by_payloads += usize::from(q.by_payloads);
            if acc.reason.is_none() {
                acc.reason.clone_from(&q.reason);
            }
            acc.last = Some(q.clone());
        }
        let mm = |v: f64| v * 1e3;
        let tp = &score.truth.position;
        self.truth.push((mm(tp.mean_m), mm(tp.rms_m), mm(tp.max_m)));
        if let Some(ts) = &score.test {
            let p = &ts.position;
            self.test.push((mm(p.mean_m), mm(p.rms_m), mm(p.max_m)));
        }
        if self.joints.is_empty() {
            self.joints = (score.truth.joints.iter())
                .map(|j| (j.joint.clone(), 0.0, j.location_m.map(|_| 0.0)))
                .collect();
            self.axes = (score.truth.last_axes.iter())
                .map(|a| (a.end.clone(), a.joint.clone(), 0.0))
                .collect();
        }
        for (acc, j) in self.joints.iter_mut().zip(&score.truth.joints) {
            acc.1 += j.direction_rad.to_degrees();
            if let (Some(a), Some(l)) = (acc.2.as_mut(), j.location_m) {
                *a += l * 1e3;
            }
        }
        for (acc, a) in self.axes.iter_mut().zip(&score.truth.last_axes) {
            acc.2 += a.angle_rad.to_degrees();
        }
    }

    /// The method's summary; `bound_rms_mm` is the point's Cramér–Rao bound.
    fn finish(self, method: &MethodSpec, bound_rms_mm: Option<f64>) -> MethodSummary {
        let n = self.ok.max(1) as f64;
        let truth_figure = figure(&self.truth);
        let is_refined = method.refines();
        let last_axes: Vec<EndAxis> = (self.axes.into_iter())
            .map(|(end, joint, sum)| EndAxis {
                end,
                joint,
                error_deg: sum / n,
            })
            .collect();
        let chi2 = &self.chi2_per_dof;
        MethodSummary {
            method: method.name().to_string(),
            trials_ok: self.ok,
            failures: self.failures,
            truth_position_mm: truth_figure,
            rms_over_bound: match (truth_figure, bound_rms_mm) {
                (Some(f), Some(b)) if b > 0.0 => Some(f.rms / b),
                _ => None,
            },
            model_mismatch_trials: is_refined.then_some(self.mismatch),
            undetermined: {
                let mut u = self.undetermined;
                u.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
                u
            },
            mean_chi2_per_dof: (is_refined && !chi2.is_empty())
                .then(|| chi2.iter().sum::<f64>() / chi2.len() as f64),
            test_position_mm: figure(&self.test),
            last_axis_deg: (!last_axes.is_empty()).then(|| {
                last_axes.iter().map(|a| a.error_deg).sum::<f64>() / last_axes.len() as f64
            }),
            last_axes,
            joints: (self.joints.into_iter())
                .map(|(joint, d, l)| JointSummary {
                    joint,
                    direction_deg: d / n,
                    location_mm: l.map(|v| v / n),
                })
                .collect(),
            nongeometric: self
                .nongeometric
                .into_iter()
                .filter_map(QuantityTally::finish)
                .collect(),
            accuracy: None,
        }
    }
}

/// The figure of per-trial (mean, RMS, max) values; `None` without a trial.
fn figure(per_trial: &[(f64, f64, f64)]) -> Option<Figure> {
    if per_trial.is_empty() {
        return None;
    }
    let n = per_trial.len() as f64;
    Some(Figure {
        mean: per_trial.iter().map(|t| t.0).sum::<f64>() / n,
        rms: (per_trial.iter().map(|t| t.1 * t.1).sum::<f64>() / n).sqrt(),
        max: per_trial.iter().map(|t| t.2).fold(0.0, f64::max),
    })
}

/// Failure reasons grouped by what they say, numbers aside (trials that fail alike differ in
/// their figures): per group, the first reason, the trials, and how many distinct texts it
/// holds; most trials first.
pub fn group_reasons(reasons: &[(String, usize)]) -> Vec<(String, usize, usize)> {
    let mut groups: Vec<(String, String, usize, usize)> = Vec::new();
    for (r, n) in reasons {
        let k = reason_class(r);
        match groups.iter_mut().find(|g| g.0 == k) {
            Some(g) => {
                g.2 += n;
                g.3 += 1;
            }
            None => groups.push((k, r.clone(), *n, 1)),
        }
    }
    groups.sort_by_key(|g| std::cmp::Reverse(g.2));
    groups.into_iter().map(|(_, r, n, a)| (r, n, a)).collect()
}

/// A reason with each number replaced by `#`.
fn reason_class(r: &str) -> String {
    let mut c = String::with_capacity(r.len());
    let mut in_number = false;
    for ch in r.chars() {
        let numeric = ch.is_ascii_digit() || (in_number && matches!(ch, '.' | 'e' | '-'));
        if numeric {
            if !in_number {
                c.push('#');
            }
        } else {
            c.push(ch);
        }
        in_number = numeric;
    }
    c
}

/// The methods that succeeded in no trial at any sweep point, each as `method 'x' succeeded in
/// no trial (its reasons with their counts)`. The report keeps them, as failed, beside the
/// others' results.
pub fn never_succeeded(summary: &Summary) -> Vec<String> {
    let Some(first) = summary.points.first() else {
        return Vec::new();
    };
    (first.methods.iter().enumerate())
        .filter(|&(mi, _)| summary.points.iter().all(|p| p.methods[mi].trials_ok == 0))
        .map(|(mi, m)| {
            format!(
                "method '{}' succeeded in no trial ({})",
                m.method,
                failure_list(&method_reasons(summary, mi))
            )
        })
        .collect()
}

/// Refuses a run in which no method succeeded in any trial (with `every`, one in which some
/// method did not): its report would hold no figure, so the run says nothing. The message gives
/// each such method's reasons with their counts.
pub fn check_successes(summary: &Summary, every: bool) -> Result<(), ReportError> {
    let never = never_succeeded(summary);
    let methods = summary.points.first().map_or(0, |p| p.methods.len());
    if never.is_empty() || (!every && never.len() < methods) {
        Ok(())
    } else {
        Err(ReportError::NoSuccess(format!(
            "scenario '{}': {}; no report written",
            summary.scenario,
            never.join("; ")
        )))
    }
}

/// Method `mi`'s failure reasons over every sweep point, with their counts.
fn method_reasons(summary: &Summary, mi: usize) -> Vec<(String, usize)> {
    let mut reasons: Vec<(String, usize)> = Vec::new();
    for p in &summary.points {
        for (r, n) in &p.methods[mi].failures {
            match reasons.iter_mut().find(|(x, _)| x == r) {
                Some((_, c)) => *c += n,
                None => reasons.push((r.clone(), *n)),
            }
        }
    }
    reasons
}

/// The most frequent groups of reasons, each with its share of the failures.
fn failure_list(reasons: &[(String, usize)]) -> String {
    const SHOWN: usize = 3;
    let total: usize = reasons.iter().map(|(_, n)| n).sum();
    let groups = group_reasons(reasons);
    let mut listed: Vec<String> = (groups.iter().take(SHOWN))
        .map(|(r, n, alike)| {
            let alike = if *alike > 1 { ", or alike" } else { "" };
            format!("{n} of {total}: {r}{alike}")
        })
        .collect();
    if groups.len() > SHOWN {
        let rest: usize = groups[SHOWN..].iter().map(|(_, n, _)| n).sum();
        listed.push(format!(
            "{rest} more for {} other reasons",
            groups.len() - SHOWN
        ));
    }
    listed.join("; ")
}

impl QuantityTally {
    fn finish(self) -> Option<QuantitySummary> {
        let last = self.last?;
        let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        Some(QuantitySummary {
            unit: last.unit(),
            name: last.name,
            quantity: last.quantity,
            truth: last.truth,
            identified_trials: self.values.len(),
            not_identifiable_trials: self.not_identifiable,
            mean_identified: mean(&self.values),
            mean_relative_error: mean(&self.errors),
            reason: self.reason,
            by_payloads_trials: self.by_payloads,
        })
    }
}

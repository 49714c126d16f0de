//! Maximum-likelihood refinement of a CPC model (docs/MATH.md §7).
//!
//! Refinement minimises `Σ rᵀ Σ⁻¹ r` over all calibration rows, `r` the measured minus the
//! modelled point and `Σ` the row's covariance (identity when the file has none), by
//! Levenberg–Marquardt in the local parameters of [`crate::identify::likelihood`] from the
//! closed-form (Method-I) solution, or, from data at arbitrary configurations (`pose` rows) without
//! every joint's group, from the nominal model placed by a rigid fit ([`start`]). It reports how it ended ([`Termination`]), its iterations and
//! the χ² of the residuals against the degrees of freedom: a χ² far above them means the
//! residuals are larger than the stated noise explains (non-geometric error, or noise
//! underestimated).
//!
//! Determinacy. Every calibration row is used, or the refinement fails naming it; the weighted
//! Jacobian must have full rank at the start, or the refinement fails naming the parameters of
//! the undetermined direction (see [`crate::identify::likelihood`]).

use std::fmt;
use std::str::FromStr;

use nalgebra::{Cholesky, DMatrix, DVector, Dyn, Isometry3};
use serde::{Deserialize, Serialize};

use crate::identify::likelihood::{Layout, Rows, apply, cost, normal_equations, rank_check};
use crate::identify::{Identification, IdentifyError, check_model, point_method};
use crate::measure::measurement::{Group, MeasurementSet};
use crate::model::cpc::CpcModel;
use crate::model::robot::Robot;

/// Most Levenberg–Marquardt iterations.
pub const MAX_ITERATIONS: usize = 100;
/// The Levenberg–Marquardt damping of the first step, relative to the normal matrix's diagonal.
/// Small, since Method-I starts the descent close to the optimum: nearly a Gauss–Newton step,
/// which on the head converges in about 5 iterations where a damping of 1e-3 took 11 (the
/// damping slows the steps along the weakly determined directions); a step that raises the
/// cost raises the damping.
pub const INITIAL_DAMPING: f64 = 1e-6;

/// Why the refinement stopped (after argmin's `TerminationReason`). Displayed as
/// `converged: cost changed by 1.234e-15`, `converged: no step lowers the cost` or
/// `stopped: 100 iterations`, and written so in JSON files, with the cost change's every digit
/// (`1.2345678901234e-15`) so that it reads back exactly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Termination {
    /// The last accepted step lowered the cost by at most 1e-12 of it, or moved the parameters
    /// by less than 1e-13: `cost_change` is that step's decrease of the cost.
    Converged { cost_change: f64 },
    /// No damped step lowers the cost: the model is at a minimum to rounding.
    NoDescent,
    /// The iteration limit was reached before convergence.
    MaxIterations(usize),
}

impl Termination {
    /// Whether the refinement converged (to a minimum, by either test) rather than ran out of
    /// iterations.
    pub fn converged(&self) -> bool {
        !matches!(self, Termination::MaxIterations(_))
    }
}

impl fmt::Display for Termination {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Termination::Converged { cost_change } => {
                write!(f, "converged: cost changed by {cost_change:.3e}")
            }
            Termination::NoDescent => write!(f, "converged: no step lowers the cost"),
            Termination::MaxIterations(n) => write!(f, "stopped: {n} iterations"),
        }
    }
}

/// A text that is not one of [`Termination`]'s.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("not a refinement termination: '{0}'")]
pub struct UnknownTermination(pub String);

impl FromStr for Termination {
    type Err = UnknownTermination;

    /// Reads the text [`Termination`]'s `Display` writes (the cost change to its three digits).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let unknown = || UnknownTermination(s.to_string());
        if s == "converged: no step lowers the cost" {
            return Ok(Termination::NoDescent);
        }
        if let Some(change) = s.strip_prefix("converged: cost changed by ") {
            let cost_change = change.parse().map_err(|_| unknown())?;
            return Ok(Termination::Converged { cost_change });
        }
        let n = s
            .strip_prefix("stopped: ")
            .and_then(|rest| rest.strip_suffix(" iterations"))
            .ok_or_else(unknown)?;
        Ok(Termination::MaxIterations(
            n.parse().map_err(|_| unknown())?,
        ))
    }
}

impl Serialize for Termination {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            // `{:e}` is the shortest text that reads back as the same number.
            Termination::Converged { cost_change } => {
                serializer.collect_str(&format_args!("converged: cost changed by {cost_change:e}"))
            }
            _ => serializer.collect_str(self),
        }
    }
}

impl<'de> Deserialize<'de> for Termination {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// How the refinement ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RefineReport {
    pub termination: Termination,
    pub iterations: usize,
    /// Weighted cost before and after (χ² when the covariances are the true ones).
    pub initial_chi2: f64,
    pub chi2: f64,
    /// Residual degrees of freedom: 3 × rows − parameters.
    pub dof: usize,
    /// Whether the residuals exceed what the stated noise explains (χ² more than four standard
    /// deviations above `dof`); only meaningful with covariances.
    pub model_mismatch: bool,
    /// Whether the rows carried covariances (else the weights are all one).
    pub weighted: bool,
    /// Smallest singular value of the column-scaled weighted Jacobian at the start, relative to
    /// its largest (at least [`crate::identify::likelihood::RCOND`]).
    pub relative_singular_value: f64,
}

impl RefineReport {
    /// The report of a descent that ended by `termination` after `iterations`, its cost going
    /// from `chi2.0` to `chi2.1`, with `counts.0` residuals and `counts.1` parameters; an error
    /// when a cost is not finite, or when the descent did not converge (a model that is not the
    /// optimum is not an answer).
    pub(crate) fn of(
        termination: Termination,
        iterations: usize,
        (initial, chi2): (f64, f64),
        (residuals, parameters): (usize, usize),
        weighted: bool,
        relative_singular_value: f64,
    ) -> Result<RefineReport, IdentifyError> {
        if let Termination::MaxIterations(n) = termination {
            return Err(IdentifyError::NotConverged {
                iterations: n,
                initial: crate::check::show(initial),
                chi2: crate::check::show(chi2),
            });
        }
        if !(initial.is_finite() && chi2.is_finite()) {
            return Err(IdentifyError::BadModel {
                what: format!(
                    "the refinement's cost is not finite ({} -> {})",
                    crate::check::show(initial),
                    crate::check::show(chi2)
                ),
            });
        }
        let dof = residuals.saturating_sub(parameters);
        Ok(RefineReport {
            termination,
            iterations,
            initial_chi2: initial,
            chi2,
            dof,
            model_mismatch: weighted && chi2 > dof as f64 + 4.0 * (2.0 * dof as f64).sqrt(),
            weighted,
            relative_singular_value,
        })
    }
}

/// A least-squares problem Levenberg–Marquardt descends: a state, its cost, and the state moved
/// by a step of local coordinates.
pub(crate) trait Problem {
    type State: Clone;
    /// The weighted cost at `state`.
    fn cost(&self, state: &Self::State) -> f64;
    /// `state` moved by the local coordinates `delta`.
    fn apply(&self, state: &Self::State, delta: &DVector<f64>) -> Self::State;
}

/// The plain CPC model over its rows.
struct CpcProblem<'a> {
    rows: &'a Rows<'a>,
    layout: Layout,
}

impl Problem for CpcProblem<'_> {
    type State = CpcModel;

    fn cost(&self, state: &CpcModel) -> f64 {
        cost(state, self.rows)
    }

    fn apply(&self, state: &CpcModel, delta: &DVector<f64>) -> CpcModel {
        apply(state, &self.layout, delta)
    }
}

/// The Levenberg–Marquardt state: the problem's state and cost, and the damping.
pub(crate) struct Descent<'a, P: Problem> {
    pub(crate) problem: &'a P,
    pub(crate) state: P::State,
    pub(crate) cost: f64,
    pub(crate) lambda: f64,
}

impl<'a, P: Problem> Descent<'a, P> {
    /// A descent from `state`, damping [`INITIAL_DAMPING`].
    pub(crate) fn new(problem: &'a P, state: P::State) -> Self {
        let cost = problem.cost(&state);
        Descent {
            problem,
            state,
            cost,
            lambda: INITIAL_DAMPING,
        }
    }

    /// One iteration from the normal equations `h`, `g` at the current state: raises the damping
    /// until a step lowers the cost and takes it. Returns how the refinement ends, if it does.
    pub(crate) fn iterate(&mut self, h: &DMatrix<f64>, g: &DVector<f64>) -> Option<Termination> {
        let n = h.nrows();
        while self.lambda < 1e12 {
            let mut damped = h.clone();
            for i in 0..n {
                damped[(i, i)] += self.lambda * h[(i, i)].max(1e-30);
            }
            let Some(chol) = Cholesky::<f64, Dyn>::new(damped) else {
                self.lambda *= 10.0;
                continue;
            };
            let delta = chol.solve(g);
            let candidate = self.problem.apply(&self.state, &delta);
            let new_cost = self.problem.cost(&candidate);
            if new_cost <= self.cost {
                let gain = self.cost - new_cost;
                self.state = candidate;
                self.cost = new_cost;
                self.lambda = (self.lambda / 3.0).max(1e-12);
                let converged = gain <= 1e-12 * self.cost.max(1e-300) || delta.norm() < 1e-13;
                return converged.then_some(Termination::Converged { cost_change: gain });
            }
            self.lambda *= 5.0;
        }
        Some(Termination::NoDescent)
    }
}

/// Refines `start` (usually Method-I's model) against the calibration rows of `data`. Fails,
/// naming the row, when a row cannot be used, and, naming the parameters, when the rows cannot
/// determine the model (see the module docs).
pub fn refine(
    robot: &Robot,
    data: &MeasurementSet,
    start: &CpcModel,
) -> Result<(CpcModel, RefineReport), IdentifyError> {
    let rows = Rows::new(start, robot, data)?;
    let problem = CpcProblem {
        rows: &rows,
        layout: Layout::of(start),
    };
    let mut descent = Descent::new(&problem, start.clone());
    let initial = descent.cost;
    let mut iterations = 0;
    let mut termination = Termination::MaxIterations(MAX_ITERATIONS);
    let mut relative_singular_value = None;
    for it in 1..=MAX_ITERATIONS {
        iterations = it;
        let (h, g, _) = normal_equations(&descent.state, &problem.layout, &rows);
        if relative_singular_value.is_none() {
            relative_singular_value = Some(rank_check(&h, &descent.state, &problem.layout)?);
        }
        if let Some(end) = descent.iterate(&h, &g) {
            termination = end;
            break;
        }
    }
    check_model(&descent.state)?;
    let report = RefineReport::of(
        termination,
        iterations,
        (initial, descent.cost),
        (3 * rows.count, problem.layout.len),
        rows.weighted,
        relative_singular_value.unwrap_or(1.0),
    )?;
    Ok((descent.state, report))
}

/// Where a refining method starts: Method-I's model when every movable joint has its
/// calibration group or the data hold no `pose` rows; else (arbitrary configurations) the
/// nominal model placed in the measurement frame by the rigid motion that best maps its end
/// points at the calibration configurations onto the measured ones (docs/MATH.md §7).
pub fn start(robot: &Robot, data: &MeasurementSet) -> Result<Identification, IdentifyError> {
    let every_group = (0..robot.dof()).all(|m| data.group(Group::Joint(m)).next().is_some());
    let poses = data.samples.iter().any(|s| s.group == Group::Pose);
    if every_group || !poses {
        return point_method(robot, data);
    }
    let ends = crate::identify::measured_ends(robot, data);
    let bad = |e: crate::model::cpc::CpcError| IdentifyError::BadModel {
        what: e.to_string(),
    };
    let nominal = CpcModel::from_robot(robot, &Isometry3::identity(), &ends).map_err(bad)?;
    let (mut modelled, mut measured) = (Vec::new(), Vec::new());
    for s in data.samples.iter().filter(|s| s.group != Group::Test) {
        if s.q.len() != robot.dof() {
            continue;
        }
        let points = nominal.end_points(&s.q);
        for p in &s.points {
            if let Some(e) = nominal.end_index(&robot.links()[p.end].name) {
                modelled.push(points[e]);
                measured.push(p.point_in_world);
            }
        }
    }
    let world_from_root =
        crate::measure::plate::rigid_fit(&modelled, &measured).ok_or_else(|| {
            IdentifyError::NoStart {
                reason: format!(
                    "{} calibration points, fewer than 3 or all on one line",
                    modelled.len()
                ),
            }
        })?;
    Ok(Identification {
        model: CpcModel::from_robot(robot, &world_from_root, &ends).map_err(bad)?,
        fits: Vec::new(),
        compensation: None,
    })
}

/// The refined method: Method-I (or, from arbitrary configurations, the placed nominal model:
/// [`start`]), then refinement.
pub fn refined_method(
    robot: &Robot,
    data: &MeasurementSet,
) -> Result<(Identification, RefineReport), IdentifyError> {
    let mut id = start(robot, data)?;
    let (model, report) = refine(robot, data, &id.model)?;
    id.model = model;
    Ok((id, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn termination_texts_are_the_reports_and_read_back() {
        for (t, text) in [
            (
                Termination::Converged {
                    cost_change: 1.25e-15,
                },
                "converged: cost changed by 1.250e-15",
            ),
            (
                Termination::Converged { cost_change: 0.0 },
                "converged: cost changed by 0.000e0",
            ),
            (Termination::NoDescent, "converged: no step lowers the cost"),
            (Termination::MaxIterations(100), "stopped: 100 iterations"),
        ] {
            assert_eq!(t.to_string(), text);
            let back: Termination = text.parse().unwrap();
            assert_eq!(back.to_string(), text);
            assert_eq!(
                back.converged(),
                !matches!(t, Termination::MaxIterations(_))
            );
            let json = serde_json::to_string(&t).unwrap();
            assert_eq!(serde_json::from_str::<Termination>(&json).unwrap(), t);
        }
        // Every digit is written in JSON files, so the value reads back exactly.
        let t = Termination::Converged {
            cost_change: 7.344169716816396e-11,
        };
        let json = serde_json::to_string(&t).unwrap();
        assert_eq!(json, "\"converged: cost changed by 7.344169716816396e-11\"");
        assert_eq!(serde_json::from_str::<Termination>(&json).unwrap(), t);
        assert!("converged".parse::<Termination>().is_err());
        assert!("stopped: many iterations".parse::<Termination>().is_err());
    }
}

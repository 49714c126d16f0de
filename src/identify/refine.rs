//! Maximum-likelihood refinement of a CPC model (docs/MATH.md §7).
//!
//! Refinement minimises `Σ rᵀ Σ⁻¹ r` over all calibration rows, `r` the measured minus the
//! modelled point and `Σ` the row's covariance (identity when the file has none), by
//! Levenberg–Marquardt ([`crate::identify::lm`]) in the local parameters of [`crate::identify::likelihood`] from the
//! closed-form (Method-I) solution, or, from data at arbitrary configurations (`pose` rows) without
//! every joint's group, from the nominal model placed by a rigid fit ([`start`]). It reports how it ended ([`Termination`]), its iterations and
//! the χ² of the residuals against the degrees of freedom: a χ² far above them means the
//! residuals are larger than the stated noise explains (non-geometric error, or noise
//! underestimated).
//!
//! Determinacy. Every calibration row is used, or the refinement fails naming it; the weighted
//! Jacobian must have full rank at the start, or the refinement fails naming the parameters of
//! the undetermined direction (see [`crate::identify::likelihood`]).

use nalgebra::{DVector, Isometry3};
use serde::{Deserialize, Serialize};

use crate::identify::likelihood::{Layout, Rows, apply, cost, normal_equations, rank_check};
use crate::identify::lm::{Problem, Termination, descend};
use crate::identify::{Identification, IdentifyError, check_model, point_method};
use crate::measure::measurement::{Group, MeasurementSet};
use crate::model::cpc::CpcModel;
use crate::model::robot::Robot;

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
    let mut relative_singular_value = None;
    let descended = descend(&problem, start.clone(), |_, state| {
        let (h, g, _) = normal_equations(state, &problem.layout, &rows);
        if relative_singular_value.is_none() {
            relative_singular_value = Some(rank_check(&h, state, &problem.layout)?);
        }
        Ok((h, g))
    })?;
    check_model(&descended.state)?;
    let report = RefineReport::of(
        descended.termination,
        descended.iterations,
        (descended.initial_cost, descended.cost),
        (3 * rows.count, problem.layout.len),
        rows.weighted,
        relative_singular_value.unwrap_or(1.0),
    )?;
    Ok((descended.state, report))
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
            if let Some(e) = nominal.end_index(&robot.link(p.end).name) {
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
        held: Vec::new(),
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

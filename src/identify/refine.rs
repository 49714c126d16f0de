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
//! Determinacy. Every calibration row is used, or the refinement fails naming it. Where the
//! weighted Jacobian at the start does not determine every direction of the parameters, the
//! refinement steps only within the directions it determines ([`crate::identify::determined`]),
//! every undetermined combination keeping its starting value, and reports those it left
//! ([`RefineReport::undetermined`]).

use std::cell::RefCell;

use nalgebra::{DMatrix, DVector, Isometry3};
use serde::{Deserialize, Serialize};

use crate::identify::determined::{self, Determined, UndeterminedDirection};
use crate::identify::likelihood::{
    Layout, Rows, apply, cost, normal_equations, parameter_names, rank_check,
};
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
    /// its largest (at least [`crate::identify::likelihood::RCOND`]), among the directions
    /// identified.
    pub relative_singular_value: f64,
    /// The directions the rows do not determine, kept at their starting values (none when the
    /// rows determine the whole model).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub undetermined: Vec<UndeterminedDirection>,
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
            undetermined: Vec::new(),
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

/// A problem stepped only within the columns of `basis`: a step `z` moves the inner problem by
/// `basis · z`. The basis is that of the current iterate's normal matrix, set with its normal
/// equations before any step is tried.
struct Within<'a, P> {
    inner: &'a P,
    basis: RefCell<DMatrix<f64>>,
}

impl<P: Problem> Problem for Within<'_, P> {
    type State = P::State;

    fn cost(&self, state: &P::State) -> f64 {
        self.inner.cost(state)
    }

    fn apply(&self, state: &P::State, z: &DVector<f64>) -> P::State {
        self.inner.apply(state, &(&*self.basis.borrow() * z))
    }
}

/// Levenberg–Marquardt on `problem` from `start` within the columns of `basis` at the start
/// (whose full normal equations are `first`), then, at every later iterate, of
/// [`determined::turned_basis`] of its full normal equations (`normal(state)`), the first
/// `names.len()` parameters (called `names`) the geometric ones it splits, any after them kept
/// whole. How the refined and the compensated methods step within what the rows determine
/// (docs/MATH.md §7).
pub(crate) fn descend_within<P: Problem>(
    problem: &P,
    start: P::State,
    basis: DMatrix<f64>,
    first: (DMatrix<f64>, DVector<f64>),
    names: &[String],
    mut normal: impl FnMut(&P::State) -> (DMatrix<f64>, DVector<f64>),
) -> Result<crate::identify::lm::Descended<P::State>, IdentifyError> {
    let within = Within {
        inner: problem,
        basis: RefCell::new(basis),
    };
    let mut first = Some(first);
    descend(&within, start, |_, state| {
        let (h, g) = match first.take() {
            Some(at_start) => at_start,
            None => {
                let (h, g) = normal(state);
                *within.basis.borrow_mut() = determined::turned_basis(&h, names);
                (h, g)
            }
        };
        let basis = within.basis.borrow();
        let ht = basis.transpose();
        Ok((&ht * h * &*basis, ht * g))
    })
}

/// Refines `start` (usually Method-I's model) against the calibration rows of `data`. Fails,
/// naming the row, when a row cannot be used; identifies what the rows determine and reports
/// the rest (see the module docs).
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
    let (h, g, _) = normal_equations(start, &problem.layout, &rows);
    let names = parameter_names(start, &problem.layout);
    let relative_singular_value = match determined::determined(&h, &names) {
        Some(Determined::All {
            relative_singular_value,
        }) => relative_singular_value,
        Some(Determined::Part(subspace)) => {
            return refine_within(&problem, start, (h, g), &names, subspace);
        }
        None => rank_check(&h, start, &problem.layout)?,
    };
    // The first iteration's normal equations are those at the start, just computed.
    let mut first = Some((h, g));
    let descended = descend(&problem, start.clone(), |_, state| {
        if let Some(first) = first.take() {
            return Ok(first);
        }
        let (h, g, _) = normal_equations(state, &problem.layout, &rows);
        Ok((h, g))
    })?;
    check_model(&descended.state)?;
    let report = RefineReport::of(
        descended.termination,
        descended.iterations,
        (descended.initial_cost, descended.cost),
        (3 * rows.count, problem.layout.len),
        rows.weighted,
        relative_singular_value,
    )?;
    Ok((descended.state, report))
}

/// [`refine`] within the determined subspace of each iterate: the start's `subspace` (of its
/// normal equations `first`, parameters called `names`), then at every later iterate the
/// directions at or above [`determined::TURNED_RCOND`] of its own, since the undetermined ones
/// turn as the model moves (docs/MATH.md §7).
fn refine_within(
    problem: &CpcProblem<'_>,
    start: &CpcModel,
    first: (DMatrix<f64>, DVector<f64>),
    names: &[String],
    mut subspace: determined::Subspace,
) -> Result<(CpcModel, RefineReport), IdentifyError> {
    let descended = descend_within(
        problem,
        start.clone(),
        subspace.basis.clone(),
        first,
        names,
        |state| {
            let (h, g, _) = normal_equations(state, &problem.layout, problem.rows);
            (h, g)
        },
    )?;
    check_model(&descended.state)?;
    let mut report = RefineReport::of(
        descended.termination,
        descended.iterations,
        (descended.initial_cost, descended.cost),
        (3 * problem.rows.count, subspace.basis.ncols()),
        problem.rows.weighted,
        subspace.smallest_determined,
    )?;
    crate::identify::undetermined::describe(
        &mut subspace,
        start,
        &problem.layout,
        problem.rows.data(),
    );
    report.undetermined = subspace.undetermined;
    Ok((descended.state, report))
}

/// Where a refining method starts: Method-I's model when every movable joint has its
/// calibration group or the data hold no `pose` rows, unless a group cannot serve as its sweep
/// ([`IdentifyError::group_shape_only`]: no sweep can give the joint's circle, too few usable
/// samples, a coupled joint moving with the swept one); else (arbitrary configurations) the nominal
/// model placed in the measurement frame by the rigid motion that best maps its end
/// points at the calibration configurations onto the measured ones (docs/MATH.md §7).
pub fn start(robot: &Robot, data: &MeasurementSet) -> Result<Identification, IdentifyError> {
    let every_group = (0..robot.dof()).all(|m| data.group(Group::Joint(m)).next().is_some());
    let poses = data.samples.iter().any(|s| s.group == Group::Pose);
    if every_group || !poses {
        return match point_method(robot, data) {
            // A joint whose circle no sweep gives (a target on its axis), or a group the point
            // method cannot use as a sweep, leaves the refinement to identify what the rows
            // determine.
            Err(e) if e.group_shape_only() => placed_nominal(robot, data).map_err(|_| e),
            other => other,
        };
    }
    placed_nominal(robot, data)
}

/// The nominal model placed in the measurement frame by the rigid motion that best maps its
/// end points at the calibration configurations onto the measured ones.
fn placed_nominal(robot: &Robot, data: &MeasurementSet) -> Result<Identification, IdentifyError> {
    let ends = crate::identify::measured_ends(robot, data);
    crate::identify::checks::check_point_scale(robot, data, &ends)?;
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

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

use nalgebra::{DMatrix, DVector, Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::identify::determined::{self, Determined, UndeterminedDirection};
use crate::identify::likelihood::{
    Layout, Rows, apply, cost, normal_equations, parameter_names, rank_check,
};
use crate::identify::lm::{Problem, Termination, descend};
use crate::identify::undetermined::ON_AXIS_M;
use crate::identify::{Identification, IdentifyError, check_model, point_method};
use crate::measure::measurement::{Group, MeasurementSet};
use crate::model::cpc::CpcModel;
use crate::model::robot::{Motion, Robot};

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

/// Most rounds of the start's alternation between the placement and the targets' points.
const PLACEMENT_ROUNDS: usize = 50;
/// How much the placement's RMS residual must fall for the start to take the targets' points
/// from the data (a reflector whose offset was not given): at least this factor.
const OFFSETS_FROM_DATA_GAIN: f64 = 2.0;

/// The nominal model placed in the measurement frame by the rigid motion that best maps its
/// end points at the calibration configurations onto the measured ones (docs/MATH.md §7). An
/// end the URDF puts on its last revolute joint's axis (within [`ON_AXIS_M`]: a reflector given
/// at the flange's frame) is placed where the data put it instead, estimated with the placement
/// in alternation, when that at least halves the placement's residual; else the nominal's point
/// stays (a target truly on the axis: the refinement names what that leaves undetermined).
fn placed_nominal(robot: &Robot, data: &MeasurementSet) -> Result<Identification, IdentifyError> {
    let ends = crate::identify::measured_ends(robot, data);
    crate::identify::checks::check_point_scale(robot, data, &ends)?;
    let bad = |e: crate::model::cpc::CpcError| IdentifyError::BadModel {
        what: e.to_string(),
    };
    let model = CpcModel::from_robot(robot, &Isometry3::identity(), &ends).map_err(bad)?;
    // Per calibration point: its end in the model, the end's frame in the root frame, the point.
    let mut rows: Vec<(usize, Isometry3<f64>, Point3<f64>)> = Vec::new();
    for s in data.samples.iter().filter(|s| s.group != Group::Test) {
        if s.q.len() != robot.dof() {
            continue;
        }
        let frames = model.world_from_moved(&s.q);
        for p in &s.points {
            if let Some(e) = model.end_index(&robot.link(p.end).name) {
                let frame = model.ends[e]
                    .joint
                    .map_or(Isometry3::identity(), |k| frames[k]);
                rows.push((e, frame, p.point_in_world));
            }
        }
    }
    let (world_from_root, rms) = placement(&model, &rows)?;
    let on_axis: Vec<bool> = (model.ends.iter())
        .map(|e| {
            e.joint.is_some_and(|k| {
                robot.movable_motion(k) == Motion::Rotary && e.point_m.xy().norm() < ON_AXIS_M
            })
        })
        .collect();
    let mut in_world = CpcModel::from_robot(robot, &world_from_root, &ends).map_err(bad)?;
    if let Some((at, estimated, _)) = on_axis
        .contains(&true)
        .then(|| points_placed_from_data(&model, &rows, world_from_root, &on_axis))
        .transpose()?
        .filter(|(at, _, left)| left * OFFSETS_FROM_DATA_GAIN <= rms && *at != world_from_root)
    {
        // The points taken into the placed model's own frames (its canonical frames are not
        // the root-frame model's moved by the placement).
        in_world = CpcModel::from_robot(robot, &at, &ends).map_err(bad)?;
        let zero = vec![0.0; robot.dof()];
        let root_frames = estimated.world_from_moved(&zero);
        let world_frames = in_world.world_from_moved(&zero);
        for (end, start) in in_world.ends.iter_mut().zip(&estimated.ends) {
            if let Some(k) = end.joint {
                let point = at * root_frames[k] * Point3::from(start.point_m);
                end.point_m = world_frames[k].inverse_transform_point(&point).coords;
            }
        }
    }
    Ok(Identification {
        model: in_world,
        fits: Vec::new(),
        compensation: None,
        held: Vec::new(),
    })
}

/// `model` (in its root frame) with the `chosen` ends' points estimated from `rows` in
/// alternation with the placement (from `world_from_root`): the placement, the model and the
/// RMS distance the placement leaves.
fn points_placed_from_data(
    model: &CpcModel,
    rows: &[(usize, Isometry3<f64>, Point3<f64>)],
    mut world_from_root: Isometry3<f64>,
    chosen: &[bool],
) -> Result<(Isometry3<f64>, CpcModel, f64), IdentifyError> {
    let mut estimated = model.clone();
    let mut rms = f64::INFINITY;
    for _ in 0..PLACEMENT_ROUNDS {
        let moved = points_from_data(&mut estimated, rows, &world_from_root, chosen);
        (world_from_root, rms) = placement(&estimated, rows)?;
        if moved < 1e-12 {
            break;
        }
    }
    Ok((world_from_root, estimated, rms))
}

/// The rigid motion that best maps `model`'s end points at `rows` (end, end frame in the root
/// frame, measured point) onto the measured ones, and the RMS distance it leaves.
fn placement(
    model: &CpcModel,
    rows: &[(usize, Isometry3<f64>, Point3<f64>)],
) -> Result<(Isometry3<f64>, f64), IdentifyError> {
    let modelled: Vec<Point3<f64>> = (rows.iter())
        .map(|(e, frame, _)| frame * Point3::from(model.ends[*e].point_m))
        .collect();
    let measured: Vec<Point3<f64>> = rows.iter().map(|r| r.2).collect();
    let world_from_root =
        crate::measure::plate::rigid_fit(&modelled, &measured).ok_or_else(|| {
            IdentifyError::NoStart {
                reason: format!(
                    "{} calibration points, fewer than 3 or all on one line",
                    modelled.len()
                ),
            }
        })?;
    let rms = ((modelled.iter().zip(&measured))
        .map(|(m, y)| (world_from_root * m - y).norm_squared())
        .sum::<f64>()
        / modelled.len() as f64)
        .sqrt();
    Ok((world_from_root, rms))
}

/// Sets each end `chosen` to the mean of its measured points taken into its frame placed by
/// `world_from_root` (the least-squares point of rigid frames); returns the largest move, m.
fn points_from_data(
    model: &mut CpcModel,
    rows: &[(usize, Isometry3<f64>, Point3<f64>)],
    world_from_root: &Isometry3<f64>,
    chosen: &[bool],
) -> f64 {
    let mut sums = vec![(Vector3::zeros(), 0usize); model.ends.len()];
    for (e, frame, y) in rows {
        sums[*e].0 += (world_from_root * frame).inverse_transform_point(y).coords;
        sums[*e].1 += 1;
    }
    let mut moved = 0.0f64;
    for ((end, (sum, n)), &chosen) in model.ends.iter_mut().zip(&sums).zip(chosen) {
        if chosen && *n > 0 {
            let point = sum / *n as f64;
            moved = moved.max((point - end.point_m).norm());
            end.point_m = point;
        }
    }
    moved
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

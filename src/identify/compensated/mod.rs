//! The compensated method: maximum likelihood over the CPC parameters together with the
//! non-geometric error a kinematic model cannot hold (docs/MATH.md §10).
//!
//! The link side of movable joint `m` at a sample is modelled as
//! `q_m + c_m·τ_m(q) + b_m·s_m`: `c_m` the servo compliance (rad per N·m, or m per N), `τ_m`
//! the static gravity load on the joint from the nominal robot's inertials at the commanded
//! configuration: where the data state gravity in the measurement frame, the masses carried by
//! a model's geometry (`masses`: the start's, then the first pass's), else on the nominal robot
//! with gravity along its root's −z ([`crate::model::loads`]); `b_m` the backlash (half-play) and
//! `s_m ∈ {−1, 0, +1}` the side of the play the link rests on: the load's sign where the load
//! exceeds the joint's friction, else the side trailing the last move (−approach; 0 before any
//! move, or when the data carry no approach). The friction starts as the nominal URDF's
//! `<dynamics friction>` and is revised per joint where a load threshold clearly explains the
//! data better (see `friction::estimate_friction`).
//!
//! A compliant link (by default the link of each end's last movable joint: the mounts that
//! carry the measured plates) bends at its root by `θ = diag(c_x, c_y, c_z)·T(q)` about its own
//! axes, `T` the gravity torque of the link and everything below it about the link's origin, so
//! every point it carries moves by `R θ × (p − o)` (`R`, `o` the link's frame in the measurement
//! frame, carried by the identified model through a frame of the joint that does not depend on
//! how the model represents it: see `frames::joint_frame`).
//!
//! Identifiability is decided from the data. A term whose column vanishes or is constant over
//! the calibration rows (no load, the same load everywhere, always the same side of the play)
//! cannot be told from an encoder offset; a compliance that only the robot's lean loads (none
//! on the nominal robot standing level) is too little to fit; a term whose column the columns already in the fit
//! nearly explain (its `select::independence` below [`IDENTIFIABLE_INDEPENDENCE`]) cannot be told from
//! the other parameters. Terms are taken in order: joint compliances, backlashes, link
//! compliances. Both are left out of the fit and reported as not identifiable, with the
//! cause ([`Unidentifiable`]); they are never given a value.
//!
//! The parameters are fitted by the one Levenberg–Marquardt driver ([`crate::identify::lm`]),
//! in rounds: choose the identifiable terms, descend, re-estimate the frictions, until they
//! settle. The files: `terms` (what the method reports), `loads` (what a data set gives the
//! model whatever its parameters, each sample's payload included), `masses` (the robot's masses
//! on a model's geometry), `model` (the extended model and its problem), `select`
//! (identifiability), `payloads` (what a data set's payloads make identifiable), `friction`,
//! `describe` (the report from the fit), `predict` (test points from a report), [`bound`] (the
//! extended Cramér–Rao bound).

mod bound;
mod describe;
mod design;
mod frames;
mod friction;
mod inverse;
mod loads;
mod masses;
mod model;
mod payloads;
mod predict;
mod select;
mod terms;

#[cfg(test)]
mod tests;

pub use bound::{ExtendedBound, bound, bound_rms};
pub use design::{NamedTerm, design_information};
pub use inverse::CompensatedInverseError;
pub use loads::default_bending_links;
pub use terms::{
    Compensation, JointCompensation, LinkCompensation, PayloadSet, Term, TermBound, Unidentifiable,
};

use describe::describe;
use friction::{estimate_friction, nominal_friction};
use model::{ExtendedParameters, RowsAndLoads};
use select::select_terms;

use crate::identify::determined::{self, extended_basis};
use crate::identify::likelihood::{check_rank, parameter_names};
use crate::identify::lm::{MAX_ITERATIONS, Problem, Termination, descend};
use crate::identify::refine::RefineReport;
use crate::identify::refine::descend_within;
use crate::identify::{Identification, IdentifyError, check_model};
use crate::measure::measurement::MeasurementSet;
use crate::model::cpc::CpcModel;
use crate::model::robot::Robot;

/// A load (N·m or N) at most this large counts as no load: a joint whose axis is parallel to
/// gravity carries rounding, not load.
pub const LOAD_FLOOR: f64 = 1e-9;
/// Smallest independence of a non-geometric term's column from the columns already in the fit
/// (see `select::independence`) for the term to count as identifiable from the plan. Below it the
/// others explain all but 5 % of the term's column: its standard error is more than 20 times
/// what it would be alone, and fitting it passes that uncertainty on to the geometry. On the
/// realistic head (noisy.toml, 50 trials) leaving such terms out (the camera mounts' bending
/// about their pitch axes, entangled with the tilt) brought the compensated method from
/// 0.067 to 0.042 mm on a bidirectional plan, and from 0.114 to 0.066 mm on the direct one.
pub const IDENTIFIABLE_INDEPENDENCE: f64 = 0.05;
/// Largest motion of any measured point per unit of a term's rotation (m per rad: its distance
/// from the joint's axis, or from the bending link's root), over the calibration rows at the
/// start, at which the term moves no point and is left out ([`Unidentifiable::MovesNoPoint`]):
/// rounding, not a lever. Checked where the geometry leaves directions undetermined (a target
/// on an axis), where such terms arise.
pub const LEVER_FLOOR_M: f64 = 1e-9;
/// Passes of the extended refinement where the data state gravity (the loads are then taken on
/// the geometry a pass starts from, `masses`): from Method-I's model the loads carry its error,
/// which the servo sag has bent; from the first pass's they are the identified robot's. On the
/// UR10e and Kinova Gen3 descriptions (`rig init`, derived physics, 10 trials) the compensated
/// RMS went from 1.74 and 2.16 times its bound with one pass to 0.98 and 1.09 with two; a third
/// changed neither at two decimals.
pub const PASSES_UNDER_STATED_GRAVITY: usize = 2;
/// Most rounds of friction estimation and refit.
pub const MAX_ROUNDS: usize = 4;

/// The compensated method: Method-I, then the extended refinement (see the module docs); where
/// the data state gravity, twice ([`PASSES_UNDER_STATED_GRAVITY`]): the second from the same
/// start with the loads taken on the first's model, and the report counts both.
pub fn compensated_method(
    robot: &Robot,
    data: &MeasurementSet,
) -> Result<(Identification, RefineReport), IdentifyError> {
    let mut id = crate::identify::refine::start(robot, data)?;
    let passes = match data.gravity_in_world {
        Some(_) => PASSES_UNDER_STATED_GRAVITY,
        None => 1,
    };
    let start = id.model.clone();
    let mut loads_on = start.clone();
    let (mut iterations, mut initial_chi2) = (0, None);
    for _ in 1..passes {
        let (model, report, _) = compensate_at(robot, data, &start, &loads_on)?;
        iterations += report.iterations;
        initial_chi2.get_or_insert(report.initial_chi2);
        loads_on = model;
    }
    let (model, mut report, mut compensation) = compensate_at(robot, data, &start, &loads_on)?;
    report.iterations += iterations;
    report.initial_chi2 = initial_chi2.unwrap_or(report.initial_chi2);
    // The masses' placement its predictions take, whatever rows they are of.
    if data.gravity_in_world.is_some() {
        compensation.nominal_placement =
            Some(masses::Masses::placement(robot, &model, &data.samples)?);
    }
    id.model = model;
    id.compensation = Some(compensation);
    Ok((id, report))
}

/// The extended refinement from `start`, with the default bending links. Where the calibration
/// rows do not determine every direction of the geometry at the start, it steps within the
/// geometric directions they determine, as the refined method does
/// (the refinement's descent within the subspace, shared), each term whole, and reports the others.
pub fn compensate(
    robot: &Robot,
    data: &MeasurementSet,
    start: &CpcModel,
) -> Result<(CpcModel, RefineReport, Compensation), IdentifyError> {
    compensate_at(robot, data, start, start)
}

/// [`compensate`], with the loads taken on `loads_on` (a model of the same layout and ends;
/// under a stated gravity the loads depend on its geometry, `masses`).
fn compensate_at(
    robot: &Robot,
    data: &MeasurementSet,
    start: &CpcModel,
    loads_on: &CpcModel,
) -> Result<(CpcModel, RefineReport, Compensation), IdentifyError> {
    let prepared = RowsAndLoads::with_loads_on(robot, data, start, loads_on)?;
    refine_extended(&prepared, robot, data, start)
}

/// The extended refinement over `prepared` (the rows and loads of `data`) from `start`.
fn refine_extended(
    prepared: &RowsAndLoads<'_>,
    robot: &Robot,
    data: &MeasurementSet,
    start: &CpcModel,
) -> Result<(CpcModel, RefineReport, Compensation), IdentifyError> {
    let calibration = &prepared.calibration;
    let loads = &prepared.loads;
    let mut friction = nominal_friction(robot);
    let mut problem = prepared.problem(start, &friction);
    let mut state = ExtendedParameters {
        model: start.clone(),
        values: Vec::new(),
    };
    let names = parameter_names(start, &problem.extended.layout);
    let mut undetermined = undetermined_geometry(&problem, &state, &names);
    let mut reasons = Vec::new();
    let mut iterations = 0;
    let mut termination = Termination::MaxIterations(MAX_ITERATIONS);
    let mut relative_singular_value = undetermined.as_ref().map_or(1.0, |s| s.smallest_determined);
    let mut initial = None;
    // The normal matrix of the last iteration (in the determined directions, when stepping
    // within them): at the final state but for its last, converged step, it gives the
    // standard errors.
    let mut last_h = None;
    let mut left = 0;
    for round in 0..MAX_ROUNDS {
        let basis = undetermined.as_ref().map(|s| match round {
            0 => s.basis.clone(),
            _ => geometric_basis(&problem.normal_equations(&state).0, &names),
        });
        let selection = select_terms(
            &mut problem,
            &state,
            calibration,
            &mut reasons,
            basis.as_ref(),
        )?;
        let descended = match basis {
            None => descend_whole(&problem, selection, round, &mut relative_singular_value)?,
            Some(basis) => {
                left = basis.nrows() - basis.ncols();
                let first = match selection.normal_equations {
                    Some(hg) => hg,
                    None => {
                        let (h, g, _) = problem.normal_equations(&selection.state);
                        (h, g)
                    }
                };
                let basis = extended_basis(&basis, problem.extended.terms.len());
                descend_within(&problem, selection.state, basis, first, &names, |s| {
                    let (h, g, _) = problem.normal_equations(s);
                    (h, g)
                })?
            }
        };
        initial.get_or_insert(descended.initial_cost);
        iterations += descended.iterations;
        termination = descended.termination;
        last_h = descended.last_normal_matrix;
        state = descended.state;
        let estimated = estimate_friction(&problem, &state, calibration, &friction);
        if estimated == friction {
            break;
        }
        friction = estimated;
        problem.extended.sides = loads.sides(&friction);
    }
    check_model(&state.model)?;
    let active = problem.extended.terms.clone();
    let within = undetermined.is_some();
    let payloads = payloads::payload_set(robot, data, &state, &active, &friction, within);
    let chi2 = Problem::cost(&problem, &state);
    let mut report = RefineReport::of(
        termination,
        iterations,
        (initial.unwrap_or(chi2), chi2),
        (3 * prepared.rows.count, problem.extended.len() - left),
        prepared.rows.weighted,
        relative_singular_value,
    )?;
    if let Some(mut subspace) = undetermined.take() {
        let layout = &problem.extended.layout;
        crate::identify::undetermined::describe(&mut subspace, start, layout, data);
        report.undetermined = subspace.undetermined;
    }
    let mut compensation = describe(&problem, &state, last_h, &reasons, &friction);
    compensation.payloads = payloads;
    Ok((state.model, report, compensation))
}

/// The geometric directions the calibration rows leave undetermined at `state` (no term yet;
/// geometric parameters called `names`), if any ([`determined::determined`]).
fn undetermined_geometry(
    problem: &model::ExtendedProblem<'_>,
    state: &ExtendedParameters,
    names: &[String],
) -> Option<determined::Subspace> {
    match determined::determined(&problem.normal_equations(state).0, names) {
        Some(determined::Determined::Part(subspace)) => Some(subspace),
        _ => None,
    }
}

/// The basis of the geometric directions at or above [`determined::TURNED_RCOND`] of the
/// normal matrix `h`, its first `names.len()` columns the geometry.
pub(super) fn geometric_basis(
    h: &nalgebra::DMatrix<f64>,
    names: &[String],
) -> nalgebra::DMatrix<f64> {
    let n = names.len();
    let extended = determined::turned_basis(h, names);
    let extra = h.nrows() - n;
    extended
        .view((0, 0), (n, extended.ncols() - extra))
        .into_owned()
}

/// One round's descent over every parameter of the selection, the geometry determined whole:
/// the rank check at the first round's first iteration sets `relative_singular_value`.
fn descend_whole<'p>(
    problem: &model::ExtendedProblem<'p>,
    selection: select::Selection,
    round: usize,
    relative_singular_value: &mut f64,
) -> Result<crate::identify::lm::Descended<ExtendedParameters>, IdentifyError> {
    let mut known = selection.normal_equations;
    descend(problem, selection.state, |it, state| {
        let (h, g) = match known.take() {
            Some(hg) => hg,
            None => {
                let (h, g, _) = problem.normal_equations(state);
                (h, g)
            }
        };
        if it == 1 && round == 0 {
            *relative_singular_value = check_rank(&h, &problem.extended.names(&state.model))?;
        }
        Ok((h, g))
    })
}

//! What a data set's payloads bring the compensated method ([`PayloadSet`]): the masses and
//! links its calibration samples were measured under, and the terms in the fit that the same
//! choice over the unloaded calibration samples alone would leave out (docs/MATH.md §10).

use super::model::{ExtendedParameters, RowsAndLoads};
use super::select::select_terms;
use super::terms::{NonGeometricTerm, PayloadSet};
use crate::identify::likelihood::parameter_names;
use crate::measure::measurement::{Group, MeasurementSet};
use crate::model::robot::Robot;

/// The payloads of `data`'s calibration samples, if any, and which of the terms in the fit
/// (`state`, its terms `active`, the sides of the play under `friction`) only they make
/// identifiable: those the term choice over the unloaded samples alone (the same rows, loads
/// and rules; within the determined geometric directions where the fit stepped within them,
/// `within`) leaves out.
pub(super) fn payload_set(
    robot: &Robot,
    data: &MeasurementSet,
    state: &ExtendedParameters,
    active: &[NonGeometricTerm],
    friction: &[Option<f64>],
    within: bool,
) -> Option<PayloadSet> {
    let calibration = || data.samples.iter().filter(|s| s.group != Group::Test);
    if calibration().all(|s| s.payload.is_none()) {
        return None;
    }
    let mut masses_kg: Vec<f64> = Vec::new();
    let mut links: Vec<String> = Vec::new();
    for s in calibration() {
        let mass = s.payload.as_ref().map_or(0.0, |p| p.mass_kg);
        if !masses_kg.contains(&mass) {
            masses_kg.push(mass);
        }
        if let Some(p) = s.payload.as_ref().filter(|p| !links.contains(&p.link)) {
            links.push(p.link.clone());
        }
    }
    masses_kg.sort_by(f64::total_cmp);
    let unloaded = MeasurementSet {
        samples: (data.samples.iter())
            .filter(|s| s.payload.is_none())
            .cloned()
            .collect(),
        gravity_in_world: data.gravity_in_world,
        coupled_joints: data.coupled_joints.clone(),
    };
    let made_identifiable = left_out_unloaded(robot, &unloaded, state, active, friction, within);
    Some(PayloadSet {
        masses_kg,
        links,
        made_identifiable,
    })
}

/// The names of the terms of `active` the choice over `unloaded` leaves out; `None` where the
/// unloaded samples give no calibration row or do not determine what the fit needs.
fn left_out_unloaded(
    robot: &Robot,
    unloaded: &MeasurementSet,
    state: &ExtendedParameters,
    active: &[NonGeometricTerm],
    friction: &[Option<f64>],
    within: bool,
) -> Option<Vec<String>> {
    let prepared = RowsAndLoads::new(robot, unloaded, &state.model).ok()?;
    if prepared.calibration.is_empty() {
        return None;
    }
    let mut problem = prepared.problem(&state.model, friction);
    problem.extended.terms = active.to_vec();
    let names = parameter_names(&state.model, &problem.extended.layout);
    let geometry =
        within.then(|| super::geometric_basis(&problem.normal_equations(state).0, &names));
    let calibration = &prepared.calibration;
    select_terms(
        &mut problem,
        state,
        calibration,
        &mut Vec::new(),
        geometry.as_ref(),
    )
    .ok()?;
    let kept = &problem.extended.terms;
    Some(
        (active.iter())
            .filter(|e| !kept.contains(e))
            .map(|&e| prepared.loads.quantity_name(e))
            .collect(),
    )
}

//! The Cramér–Rao bound of the compensated method (docs/MATH.md §10): the extended information
//! at the true model with the terms the plan identifies, each term's smallest standard error,
//! and the predicted RMS held-out position error.

use nalgebra::Cholesky;

use super::describe::{cause_of, per_term};
use super::friction::nominal_friction;
use super::model::{ExtendedParameters, ExtendedProblem, RowsAndLoads};
use super::select::{Selection, select_terms};
use super::terms::{Compensation, NonGeometricTerm, TermBound, Unidentifiable};
use crate::identify::IdentifyError;
use crate::identify::bound::{BoundError, held_out_rms, identifiable_covariance};
use crate::identify::determined::{Determined, Subspace, determined, extended_basis};
use crate::identify::held;
use crate::identify::likelihood::parameter_names;
use crate::measure::measurement::MeasurementSet;
use crate::model::cpc::CpcModel;
use crate::model::robot::Robot;

/// The Cramér–Rao bound of the compensated method (docs/MATH.md §10).
#[derive(Debug, Clone, PartialEq)]
pub struct ExtendedBound {
    /// Predicted RMS held-out position error, metres, or why there is none (the geometric
    /// block cannot be inverted, no test point).
    pub rms_m: Result<f64, BoundError>,
    /// Per non-geometric quantity, the smallest standard error, or why the method would leave it
    /// out.
    pub terms: Compensation<TermBound>,
}

/// The Cramér–Rao bound of the compensated method for a set of calibration rows and the true
/// model `truth`: the extended information with the terms the rows identify (chosen as the
/// method chooses them, every friction taken as zero), its inverse's non-geometric diagonal as
/// the terms' standard errors, and through its geometric block the predicted RMS held-out
/// position error over `test_configs`, metres. An error when the rows carry no covariances or
/// cannot be used. Where they leave geometric directions undetermined, the bound is the
/// identifiable model's, those directions kept fixed (as [`crate::identify::bound::bound_rms`]'s). The joints the rows hold
/// ([`Hold`](held::Hold)) are no parameters of it and have no terms.
pub fn bound(
    truth: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    test_configs: &[Vec<f64>],
) -> Result<ExtendedBound, BoundError> {
    if !data.has_covariance() {
        return Err(BoundError::NoCovariance);
    }
    held::without_held(truth, robot, data, test_configs, every_joint_bound)
}

/// [`bound`] with every movable joint a parameter.
fn every_joint_bound(
    truth: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    test_configs: &[Vec<f64>],
) -> Result<ExtendedBound, BoundError> {
    let prepared = RowsAndLoads::new(robot, data, truth)?;
    let loads = &prepared.loads;
    let friction = nominal_friction(robot);
    let chosen = choose_terms(&prepared, truth, &friction)?;
    let (problem, selection, reasons) = (chosen.problem, chosen.selection, chosen.reasons);
    let undetermined = chosen.undetermined;
    // Every term starts at zero: the selection knows the normal equations.
    let info = match selection.normal_equations {
        Some((h, _)) => h,
        None => problem.normal_equations(&selection.state).0,
    };
    let cov = match &undetermined {
        None => Cholesky::new(info).ok_or(BoundError::Singular)?.inverse(),
        Some(subspace) => {
            // The identifiable model's: the undetermined geometric directions kept fixed.
            let p = extended_basis(&subspace.basis, problem.extended.terms.len());
            let layout = &problem.extended.layout;
            let rows = (data, test_configs);
            identifiable_covariance(truth, layout, &info, (subspace, &p), rows)?
        }
    };
    let n = problem.extended.layout.len;
    let terms = per_term(loads, &friction, |e| {
        match problem.extended.terms.iter().position(|a| *a == e) {
            Some(x) => TermBound::StandardError(cov[(n + x, n + x)].max(0.0).sqrt()),
            None => TermBound::NotIdentifiable {
                reason: cause_of(&reasons, e),
            },
        }
    });
    Ok(ExtendedBound {
        rms_m: held_out_rms(truth, &problem.extended.layout, &cov, test_configs),
        terms,
    })
}

/// The extended problem over prepared rows with the terms the compensated method chooses at the
/// model, every term at zero: what both its bound and its design information start from.
pub(super) struct ChosenTerms<'a> {
    pub(super) problem: ExtendedProblem<'a>,
    pub(super) selection: Selection,
    /// Why each term left out is.
    pub(super) reasons: Vec<(NonGeometricTerm, Unidentifiable)>,
    /// The geometric directions the rows leave undetermined, when they leave any.
    pub(super) undetermined: Option<Subspace>,
}

/// The terms the compensated method chooses on `prepared`'s rows at `truth` (the joints'
/// sides of play under `friction`), independence taken from the geometric directions the rows
/// determine.
pub(super) fn choose_terms<'a>(
    prepared: &'a RowsAndLoads<'a>,
    truth: &CpcModel,
    friction: &[Option<f64>],
) -> Result<ChosenTerms<'a>, IdentifyError> {
    let mut problem = prepared.problem(truth, friction);
    let start = ExtendedParameters {
        model: truth.clone(),
        values: Vec::new(),
    };
    let names = parameter_names(truth, &problem.extended.layout);
    let undetermined = match determined(&problem.normal_equations(&start).0, &names) {
        Some(Determined::Part(subspace)) => Some(subspace),
        _ => None,
    };
    let basis = undetermined.as_ref().map(|s| &s.basis);
    let mut reasons = Vec::new();
    let calibration = &prepared.calibration;
    let selection = select_terms(&mut problem, &start, calibration, &mut reasons, basis)?;
    Ok(ChosenTerms {
        problem,
        selection,
        reasons,
        undetermined,
    })
}

/// The predicted RMS held-out position error of the compensated method ([`bound`]), metres.
pub fn bound_rms(
    truth: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    test_configs: &[Vec<f64>],
) -> Result<f64, BoundError> {
    bound(truth, robot, data, test_configs)?.rms_m
}

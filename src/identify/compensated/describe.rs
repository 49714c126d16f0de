//! How the fitted terms become the [`Compensation`] the compensated method reports: each term
//! in the fit with its value and standard error (from the normal matrix, docs/MATH.md §10),
//! each other with the cause of its absence.

use nalgebra::{Cholesky, DMatrix, Dyn};

use super::loads::Loads;
use super::model::{ExtendedParameters, ExtendedProblem};
use super::terms::{
    Compensation, JointCompensation, LinkCompensation, NonGeometricTerm, Term, Unidentifiable,
};
use crate::identify::lm::Problem;

/// The standard errors of the parameters at `state` (geometry first, then the terms), from
/// the inverse of the normal matrix `h` there, scaled by the residual variance when the rows
/// carry no covariances; `None` when the normal matrix is singular.
pub(super) fn standard_errors(
    problem: &ExtendedProblem<'_>,
    state: &ExtendedParameters,
    h: DMatrix<f64>,
) -> Option<Vec<f64>> {
    let n = h.nrows();
    let observations = 3 * problem.rows.count;
    let scale = if problem.rows.weighted || observations <= n {
        1.0
    } else {
        Problem::cost(problem, state) / (observations - n) as f64
    };
    let covariance = Cholesky::<f64, Dyn>::new(h)?.inverse();
    Some(
        (0..n)
            .map(|i| (covariance[(i, i)] * scale).max(0.0).sqrt())
            .collect(),
    )
}

/// The identified terms with their standard errors, and the reasons of the others.
pub(super) fn describe(
    problem: &ExtendedProblem<'_>,
    state: &ExtendedParameters,
    h: Option<DMatrix<f64>>,
    reasons: &[(NonGeometricTerm, Unidentifiable)],
    friction: &[Option<f64>],
) -> Compensation {
    let h = h.unwrap_or_else(|| problem.normal_equations(state).0);
    // The geometric columns of `h`: every geometric parameter, or the directions determined.
    let n = h.nrows() - problem.extended.terms.len();
    let errors = standard_errors(problem, state, h);
    let term = |e: NonGeometricTerm| -> Term {
        if let Some(x) = problem.extended.terms.iter().position(|a| *a == e) {
            return Term::Identified {
                value: state.values[x],
                standard_error: errors.as_ref().map_or(f64::NAN, |se| se[n + x]),
            };
        }
        Term::NotIdentifiable {
            reason: cause_of(reasons, e),
        }
    };
    per_term(problem.extended.loads, friction, term)
}

/// Why `e` was left out of the fit.
pub(super) fn cause_of(
    reasons: &[(NonGeometricTerm, Unidentifiable)],
    e: NonGeometricTerm,
) -> Unidentifiable {
    reasons
        .iter()
        .find(|(r, _)| *r == e)
        .map_or(Unidentifiable::NotModelled, |(_, r)| r.clone())
}

/// The non-geometric model of `loads`, each quantity given by `term`.
pub(super) fn per_term<T>(
    loads: &Loads<'_>,
    friction: &[Option<f64>],
    term: impl Fn(NonGeometricTerm) -> T,
) -> Compensation<T> {
    Compensation {
        gravity_in_world_mps2: loads.gravity_in_world,
        nominal_placement: None,
        joints: (0..loads.robot.dof())
            .map(|m| JointCompensation {
                joint: loads.robot.movable(m).name.clone(),
                motion: loads.robot.movable_motion(m),
                compliance: term(NonGeometricTerm::JointCompliance(m)),
                backlash: term(NonGeometricTerm::Backlash(m)),
                friction: friction[m],
            })
            .collect(),
        links: loads
            .links
            .iter()
            .enumerate()
            .map(|(l, b)| LinkCompensation {
                link: loads.robot.link(b.link).name.clone(),
                compliance: [0, 1, 2].map(|a| term(NonGeometricTerm::LinkCompliance(l, a))),
            })
            .collect(),
        payloads: None,
    }
}

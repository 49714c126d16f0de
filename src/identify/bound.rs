//! The Cramér–Rao bound of a calibration plan (docs/MATH.md §8): the Fisher information `JᵀΣ⁻¹J`
//! at the true model over the rows of a plan gives the parameter covariance any unbiased
//! estimator exceeds, and through the Jacobian at the test configurations the predicted RMS
//! held-out position error.
//!
//! The information is accumulated like the refinement's normal equations, in the same local
//! parameters, with the same checks of the rows and of the rank
//! ([`crate::identify::likelihood`]): a plan whose rows cannot be used, or that cannot determine
//! the model, has no bound.

use nalgebra::{Cholesky, DMatrix, Vector3};

use crate::identify::likelihood::{
    JointTerms, Layout, Rows, normal_equations, point_and_columns, rank_check,
};
use crate::measure::measurement::MeasurementSet;
use crate::model::cpc::CpcModel;
use crate::model::robot::Robot;

/// The Cramér–Rao bound of a set of calibration rows for the true model `truth`: the predicted
/// RMS held-out position error over `test_configs` and every end, metres. `None` when the rows
/// carry no covariances, a row cannot be used, or the information is rank deficient (see
/// [`crate::identify::likelihood`]): a plan that cannot determine the model has no bound.
pub fn bound_rms(
    truth: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    test_configs: &[Vec<f64>],
) -> Option<f64> {
    if !data.has_covariance() {
        return None;
    }
    let layout = Layout::of(truth);
    let rows = Rows::new(truth, robot, data).ok()?;
    let (info, _, _) = normal_equations(truth, &layout, &rows);
    rank_check(&info, truth, &layout).ok()?;
    let cov = Cholesky::new(info)?.inverse();
    held_out_rms(truth, &layout, &cov, test_configs)
}

/// The RMS held-out position error over `test_configs` and every end, metres, that the
/// covariance `cov` of `truth`'s local parameters (`layout`, the first columns of `cov`)
/// predicts.
pub(crate) fn held_out_rms(
    truth: &CpcModel,
    layout: &Layout,
    cov: &DMatrix<f64>,
    test_configs: &[Vec<f64>],
) -> Option<f64> {
    let cov = cov.view((0, 0), (layout.len, layout.len));
    let terms = JointTerms::of(truth);
    let mut columns = vec![Vector3::zeros(); layout.len];
    let mut sum = 0.0;
    let mut n = 0.0;
    for q in test_configs {
        if q.len() != truth.dof() {
            return None;
        }
        let moved = truth.world_from_moved(q);
        for e in 0..truth.ends.len() {
            point_and_columns(truth, layout, &terms, e, &moved, &mut columns);
            let g = DMatrix::from_fn(3, layout.len, |r, c| columns[c][r]);
            sum += (&g * cov * g.transpose()).trace();
            n += 1.0;
        }
    }
    let rms = (sum / n).sqrt();
    (n > 0.0 && rms.is_finite()).then_some(rms)
}

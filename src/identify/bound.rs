//! The Cramér–Rao bound of a calibration plan (docs/MATH.md §8): the Fisher information `JᵀΣ⁻¹J`
//! at the true model over the rows of a plan gives the parameter covariance any unbiased
//! estimator exceeds, and through the Jacobian at the test configurations the predicted RMS
//! held-out position error.
//!
//! The information is accumulated like the refinement's normal equations, in the same local
//! parameters, with the same checks of the rows and of the rank
//! ([`crate::identify::likelihood`]): a plan whose rows cannot be used, or that cannot determine
//! the model, has no bound; why not is said by a [`BoundError`].

use nalgebra::{Cholesky, DMatrix, Vector3};

use crate::identify::IdentifyError;
use crate::identify::determined::{self, Determined};
use crate::identify::held;
use crate::identify::likelihood::{
    JointTerms, Layout, Rows, normal_equations, parameter_names, point_and_columns, rank_check,
    sample_blocks,
};
use crate::measure::measurement::MeasurementSet;
use crate::model::cpc::CpcModel;
use crate::model::robot::Robot;

/// Why a plan has no Cramér–Rao bound.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoundError {
    /// Without covariances there is no information to invert.
    #[error("the measurements carry no covariances")]
    NoCovariance,
    /// A row cannot be used, or the rows cannot determine the model.
    #[error(transparent)]
    Rows(#[from] IdentifyError),
    /// The information matrix is not positive definite.
    #[error("the information matrix cannot be inverted")]
    Singular,
    /// A test configuration has not one value per joint of the model.
    #[error("test configuration {index} has {values} joint values, the model {dof} joints")]
    TestConfiguration {
        index: usize,
        values: usize,
        dof: usize,
    },
    /// No test point to predict the error at (no configuration, or no end).
    #[error("no test point to predict the error at")]
    NoTestPoint,
    /// The predicted error is not a finite number.
    #[error("the predicted error is not finite")]
    NotFinite,
    /// The non-geometric terms named for the compensated method's bound cannot be used.
    #[error("{0}")]
    Terms(String),
}

/// The Cramér–Rao bound of a set of calibration rows for the true model `truth`: the predicted
/// RMS held-out position error over `test_configs` and every end, metres. An error when the
/// rows carry no covariances or a row cannot be used. Where the rows leave directions of the
/// parameters undetermined ([`crate::identify::determined`]), the bound is the identifiable
/// model's, the covariance of an estimate that keeps those directions fixed; unless a test
/// point moves along one of them, which no plan with these rows bounds (an error naming it).
/// The joints the rows hold ([`Hold`](held::Hold)) are no parameters of it.
pub fn bound_rms(
    truth: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    test_configs: &[Vec<f64>],
) -> Result<f64, BoundError> {
    if !data.has_covariance() {
        return Err(BoundError::NoCovariance);
    }
    held::without_held(truth, robot, data, test_configs, plain_bound_rms)
}

/// [`bound_rms`] with every movable joint a parameter.
fn plain_bound_rms(
    truth: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    test_configs: &[Vec<f64>],
) -> Result<f64, BoundError> {
    let layout = Layout::of(truth);
    let rows = Rows::new(truth, robot, data)?;
    let (info, _, _) = normal_equations(truth, &layout, &rows);
    let cov = match determined::determined(&info, &parameter_names(truth, &layout)) {
        Some(Determined::Part(subspace)) => identifiable_covariance(
            truth,
            &layout,
            &info,
            (&subspace, &subspace.basis),
            (data, test_configs),
        )?,
        every_or_none => {
            if every_or_none.is_none() {
                rank_check(&info, truth, &layout)?;
            }
            Cholesky::new(info).ok_or(BoundError::Singular)?.inverse()
        }
    };
    held_out_rms(truth, &layout, &cov, test_configs)
}

/// The covariance of the estimate that keeps `subspace`'s undetermined directions of the
/// geometric block of `info` fixed, `P (Pᵀ I P)⁻¹ Pᵀ` with `P` the basis `p` (the subspace's
/// own, or one extended by further parameters kept whole after the geometric ones:
/// [`determined::extended_basis`]); an error naming the first undetermined direction a test
/// point moves along.
pub(crate) fn identifiable_covariance(
    truth: &CpcModel,
    layout: &Layout,
    info: &DMatrix<f64>,
    (subspace, p): (&determined::Subspace, &DMatrix<f64>),
    (data, test_configs): (&MeasurementSet, &[Vec<f64>]),
) -> Result<DMatrix<f64>, BoundError> {
    let tests = test_information(truth, layout, test_configs)?;
    if let Some((k, _)) = subspace.seen_by(&tests) {
        // Its cause, where the rig can tell (a target on an axis, which no sweep helps).
        let mut described = subspace.clone();
        crate::identify::undetermined::describe(&mut described, truth, layout, data);
        let direction = &described.undetermined[k];
        return Err(BoundError::Rows(IdentifyError::RankDeficient {
            parameters: direction.parameters.clone(),
            relative_singular_value: direction.relative_singular_value,
            threshold: crate::identify::likelihood::RCOND,
            cause: direction.cause.clone(),
        }));
    }
    let reduced = p.transpose() * info * p;
    let inverse = Cholesky::new(reduced)
        .ok_or(BoundError::Singular)?
        .inverse();
    Ok(p * inverse * p.transpose())
}

/// `Σ GᵀG` over `test_configs` and every end, `G` the end point's Jacobian in `layout`'s
/// parameters: how the test points move with the parameters.
pub(crate) fn test_information(
    truth: &CpcModel,
    layout: &Layout,
    test_configs: &[Vec<f64>],
) -> Result<DMatrix<f64>, BoundError> {
    let mut sum = DMatrix::zeros(layout.len, layout.len);
    for_each_test_jacobian(truth, layout, test_configs, |g| sum += g.transpose() * g)?;
    Ok(sum)
}

/// Calls `f` with the 3 × parameters Jacobian `G` of every end at every one of `test_configs`
/// (configurations in order, ends in order); an error when a configuration does not fit the
/// model.
fn for_each_test_jacobian(
    truth: &CpcModel,
    layout: &Layout,
    test_configs: &[Vec<f64>],
    mut f: impl FnMut(&DMatrix<f64>),
) -> Result<(), BoundError> {
    let terms = JointTerms::of(truth);
    let mut columns = vec![Vector3::zeros(); layout.len];
    for (index, q) in test_configs.iter().enumerate() {
        if q.len() != truth.dof() {
            return Err(BoundError::TestConfiguration {
                index,
                values: q.len(),
                dof: truth.dof(),
            });
        }
        let moved = truth.world_from_moved(q);
        for e in 0..truth.ends.len() {
            point_and_columns(truth, layout, &terms, e, &moved, &mut columns);
            f(&DMatrix::from_fn(3, layout.len, |r, c| columns[c][r]));
        }
    }
    Ok(())
}

/// The RMS held-out position error over `test_configs` and every end, metres, that the
/// covariance `cov` of `truth`'s local parameters (`layout`, the first columns of `cov`)
/// predicts; an error when a configuration does not fit the model, there is no test point, or
/// the figure is not finite.
pub(crate) fn held_out_rms(
    truth: &CpcModel,
    layout: &Layout,
    cov: &DMatrix<f64>,
    test_configs: &[Vec<f64>],
) -> Result<f64, BoundError> {
    let cov = cov.view((0, 0), (layout.len, layout.len));
    let mut sum = 0.0;
    let mut n = 0.0;
    for_each_test_jacobian(truth, layout, test_configs, |g| {
        sum += (g * cov * g.transpose()).trace();
        n += 1.0;
    })?;
    let rms = (sum / n).sqrt();
    if n == 0.0 {
        return Err(BoundError::NoTestPoint);
    }
    if !rms.is_finite() {
        return Err(BoundError::NotFinite);
    }
    Ok(rms)
}

/// What choosing calibration rows needs of a set of candidate rows (docs/MATH.md §8): each
/// calibration sample's whitened Jacobian block `Fᵢ` in coordinates `z` of the directions the
/// candidates together determine (the local parameters are `P z`), so that a subset `S` of them
/// has the information `Σ_{i∈S} FᵢᵀFᵢ`; and the matrices whose trace against its inverse gives
/// the predicted mean squared held-out error and the parameters' total variance.
#[derive(Debug, Clone)]
pub struct DesignInformation {
    /// Per calibration sample of the data that has a row, in order: its index in the data
    /// and its block (3 rows per point × the determined directions).
    pub blocks: Vec<(usize, DMatrix<f64>)>,
    /// `Pᵀ (Σ GᵀG / n) P` over the evaluation configurations and every end: `tr(held_out ·
    /// M⁻¹)` is the predicted mean squared held-out position error, m².
    pub held_out: DMatrix<f64>,
    /// `PᵀP`: `tr(parameters · M⁻¹)` is the sum of the local parameters' variances (m and rad).
    pub parameters: DMatrix<f64>,
}

/// The [`DesignInformation`] of the calibration rows of `data` (the candidates, with
/// covariances) for the model `truth`, evaluated over `evaluation` configurations. An error when
/// the rows cannot be used, or an evaluation point moves along a direction no candidate
/// determines (which no choice among them bounds). Held joints are no parameters of it.
pub fn design_information(
    truth: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    evaluation: &[Vec<f64>],
) -> Result<DesignInformation, BoundError> {
    if !data.has_covariance() {
        return Err(BoundError::NoCovariance);
    }
    held::without_held(truth, robot, data, evaluation, plain_design_information)
}

/// [`design_information`] with every movable joint a parameter.
fn plain_design_information(
    truth: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    evaluation: &[Vec<f64>],
) -> Result<DesignInformation, BoundError> {
    let layout = Layout::of(truth);
    let rows = Rows::new(truth, robot, data)?;
    let (info, _, _) = normal_equations(truth, &layout, &rows);
    let tests = test_information(truth, &layout, evaluation)?;
    let p = match determined::determined(&info, &parameter_names(truth, &layout)) {
        Some(Determined::Part(subspace)) => {
            // Refused as the bound refuses it: a test point along an undetermined direction.
            identifiable_covariance(
                truth,
                &layout,
                &info,
                (&subspace, &subspace.basis),
                (data, evaluation),
            )?;
            subspace.basis
        }
        Some(Determined::All { .. }) => DMatrix::identity(layout.len, layout.len),
        None => {
            rank_check(&info, truth, &layout)?;
            return Err(BoundError::Singular);
        }
    };
    let terms = JointTerms::of(truth);
    let blocks = sample_blocks(
        layout.len,
        &rows,
        |_, s| truth.world_from_moved(&s.q),
        |_, end, moved, columns| point_and_columns(truth, &layout, &terms, end, moved, columns),
    );
    let points = evaluation.len() * truth.ends.len();
    Ok(DesignInformation::in_coordinates(
        blocks, &p, &tests, points,
    ))
}

impl DesignInformation {
    /// The information of the whitened blocks `blocks` (in the local parameters) in the
    /// coordinates `z` of the basis `p` (the parameters `p·z`), with `tests` the sum of `GᵀG`
    /// over `points` evaluation points.
    pub(crate) fn in_coordinates(
        blocks: Vec<(usize, DMatrix<f64>)>,
        p: &DMatrix<f64>,
        tests: &DMatrix<f64>,
        points: usize,
    ) -> DesignInformation {
        DesignInformation {
            blocks: (blocks.into_iter()).map(|(i, f)| (i, f * p)).collect(),
            held_out: p.transpose() * tests * p / points.max(1) as f64,
            parameters: p.transpose() * p,
        }
    }
}

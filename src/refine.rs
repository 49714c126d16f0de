//! Maximum-likelihood refinement of a CPC model and the Cramér–Rao bound of a calibration plan.
//!
//! Parameters. The minimal, identifiable set of MATH.md §1, as local coordinates around a model:
//! per joint, two tangent coordinates of its axis `b` (`b' = normalise(b + δ₁e₁ + δ₂e₂)`, with
//! `e₁, e₂ ⊥ b`), then `(l_x, l_y)` for a revolute joint; per end, its point `y`. Signs stay as
//! the starting model has them. The Jacobian of every end point with respect to them is analytic
//! (tested against finite differences).
//!
//! Refinement minimises `Σ rᵀ Σ⁻¹ r` over all calibration rows, `r` the measured minus the
//! modelled point and `Σ` the row's covariance (identity when the file has none), by
//! Levenberg–Marquardt from the closed-form (Method-I) solution. It reports its termination
//! reason, iterations and the χ² of the residuals against the degrees of freedom: a χ² far above
//! them means the residuals are larger than the stated noise explains (non-geometric error, or
//! noise underestimated).
//!
//! The bound: the Fisher information `JᵀΣ⁻¹J` at the true model over the rows of a plan gives
//! the parameter covariance any unbiased estimator exceeds, and through the Jacobian at the test
//! configurations the predicted RMS held-out position error.

use nalgebra::{Cholesky, DMatrix, DVector, Dyn, Isometry3, Matrix3, Point3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::cpc::{AxisKind, CpcModel, rotation_from_axis};
use crate::identify::{Identification, IdentifyError, point_method};
use crate::measurement::{Group, MeasurementSet};
use crate::robot::Robot;

/// Column layout of the parameter vector.
#[derive(Debug, Clone)]
pub struct Layout {
    /// Per joint: first column of its axis coordinates, and of its `(l_x, l_y)` if revolute.
    pub joints: Vec<(usize, Option<usize>)>,
    /// Per end: first column of its point.
    pub ends: Vec<usize>,
    pub len: usize,
}

impl Layout {
    pub fn of(model: &CpcModel) -> Layout {
        let mut len = 0;
        let mut joints = Vec::with_capacity(model.joints.len());
        for j in &model.joints {
            let axis = len;
            len += 2;
            let l = (j.kind == AxisKind::Revolute).then(|| {
                len += 2;
                len - 2
            });
            joints.push((axis, l));
        }
        let ends = (0..model.ends.len())
            .map(|_| {
                len += 3;
                len - 3
            })
            .collect();
        Layout { joints, ends, len }
    }
}

/// Two unit vectors perpendicular to `b` and to each other.
pub fn tangent_basis(b: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if b.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = b.cross(&helper).normalize();
    (e1, b.cross(&e1))
}

/// The model moved by the local coordinates `delta`.
pub fn apply(model: &CpcModel, layout: &Layout, delta: &DVector<f64>) -> CpcModel {
    let mut out = model.clone();
    for (j, &(a, l)) in out.joints.iter_mut().zip(&layout.joints) {
        let (e1, e2) = tangent_basis(&j.axis);
        j.axis = (j.axis + e1 * delta[a] + e2 * delta[a + 1]).normalize();
        if let Some(c) = l {
            j.offset_m += Vector2::new(delta[c], delta[c + 1]);
        }
    }
    for (e, &c) in out.ends.iter_mut().zip(&layout.ends) {
        e.point_m += Vector3::new(delta[c], delta[c + 1], delta[c + 2]);
    }
    out
}

/// `∂R(b)/∂b_x`, `∂R(b)/∂b_y`, `∂R(b)/∂b_z` of the formula of MATH.md §1.
fn rotation_partials(b: &Vector3<f64>) -> [Matrix3<f64>; 3] {
    let (bx, by, bz) = (b.x, b.y, b.z);
    let c = 1.0 / (1.0 + bz);
    let c2 = c * c;
    [
        Matrix3::new(
            -2.0 * bx * c,
            -by * c,
            1.0,
            -by * c,
            0.0,
            0.0,
            -1.0,
            0.0,
            0.0,
        ),
        Matrix3::new(
            0.0,
            -bx * c,
            0.0,
            -bx * c,
            -2.0 * by * c,
            1.0,
            0.0,
            -1.0,
            0.0,
        ),
        Matrix3::new(
            bx * bx * c2,
            bx * by * c2,
            0.0,
            bx * by * c2,
            by * by * c2,
            0.0,
            0.0,
            0.0,
            1.0,
        ),
    ]
}

/// End `e`'s point at `q` and its Jacobian (3 × `layout.len`) in the local coordinates.
pub fn point_and_jacobian(
    model: &CpcModel,
    layout: &Layout,
    e: usize,
    q: &[f64],
) -> (Point3<f64>, DMatrix<f64>) {
    let moved = model.world_from_moved(q);
    let end = &model.ends[e];
    let frame = end.joint.map_or(Isometry3::identity(), |k| moved[k]);
    let p = frame * Point3::from(end.point_m);
    let mut jac = DMatrix::zeros(3, layout.len);
    let r_end = frame.rotation.to_rotation_matrix().into_inner();
    jac.fixed_view_mut::<3, 3>(0, layout.ends[e])
        .copy_from(&r_end);
    let mut cur = end.joint;
    while let Some(k) = cur {
        let j = &model.joints[k];
        let parent = j.parent.map_or(Isometry3::identity(), |p| moved[p]);
        let a_r = parent.rotation.to_rotation_matrix().into_inner();
        let r_k = rotation_from_axis(&j.axis).into_inner();
        // The point in the parent's moved frame is R_k (w + l), w in frame {k}.
        let in_parent = parent.inverse() * p;
        let w_plus_l = r_k.transpose() * in_parent.coords;
        let partials = rotation_partials(&j.axis);
        let (e1, e2) = tangent_basis(&j.axis);
        let (a_col, l_col) = layout.joints[k];
        for (i, t) in [e1, e2].iter().enumerate() {
            let d_r = partials[0] * t.x + partials[1] * t.y + partials[2] * t.z;
            let col = a_r * d_r * w_plus_l;
            jac.fixed_view_mut::<3, 1>(0, a_col + i).copy_from(&col);
        }
        if let Some(c) = l_col {
            let m = a_r * r_k;
            jac.fixed_view_mut::<3, 1>(0, c).copy_from(&m.column(0));
            jac.fixed_view_mut::<3, 1>(0, c + 1).copy_from(&m.column(1));
        }
        cur = j.parent;
    }
    (p, jac)
}

/// One weighted calibration row: end index in the model, configuration, measured point and the
/// Cholesky factor `L` of its covariance (`None`: unit weight).
struct Row<'a> {
    end: usize,
    q: &'a [f64],
    point: Point3<f64>,
    l_inv: Matrix3<f64>,
}

fn rows<'a>(model: &CpcModel, robot: &Robot, data: &'a MeasurementSet) -> Vec<Row<'a>> {
    let weighted = data.has_covariance();
    data.samples
        .iter()
        .filter(|s| s.group != Group::Test)
        .flat_map(|s| {
            s.points.iter().filter_map(move |p| {
                let end = model.end_index(&robot.links()[p.end].name)?;
                let l_inv = match (weighted, p.covariance_m2) {
                    (true, Some(c)) => Cholesky::new(c)?.l().try_inverse()?,
                    _ => Matrix3::identity(),
                };
                Some(Row {
                    end,
                    q: s.q.as_slice(),
                    point: p.point_in_world,
                    l_inv,
                })
            })
        })
        .collect()
}

/// Weighted residuals and Jacobian of all rows at `model`.
fn system(model: &CpcModel, layout: &Layout, rows: &[Row<'_>]) -> (DVector<f64>, DMatrix<f64>) {
    let mut r = DVector::zeros(3 * rows.len());
    let mut jac = DMatrix::zeros(3 * rows.len(), layout.len);
    for (i, row) in rows.iter().enumerate() {
        let (p, j) = point_and_jacobian(model, layout, row.end, row.q);
        let res = row.l_inv * (row.point - p);
        r.fixed_rows_mut::<3>(3 * i).copy_from(&res);
        let wj = DMatrix::from_fn(3, 3, |a, b| row.l_inv[(a, b)]) * j;
        jac.view_mut((3 * i, 0), (3, layout.len)).copy_from(&wj);
    }
    (r, jac)
}

/// How the refinement ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RefineReport {
    /// `converged: ...` or `stopped: ...`.
    pub termination: String,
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
}

/// Refines `start` (usually Method-I's model) against the calibration rows of `data`.
pub fn refine(robot: &Robot, data: &MeasurementSet, start: &CpcModel) -> (CpcModel, RefineReport) {
    let rows = rows(start, robot, data);
    let mut model = start.clone();
    let mut layout = Layout::of(&model);
    let (r, _) = system(&model, &layout, &rows);
    let initial = r.norm_squared();
    let mut cost = initial;
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut termination = "stopped: 100 iterations".to_string();
    for it in 1..=100 {
        iterations = it;
        let (r, jac) = system(&model, &layout, &rows);
        let jt = jac.transpose();
        let h = &jt * &jac;
        let g = &jt * &r;
        let mut accepted = false;
        while lambda < 1e12 {
            let mut damped = h.clone();
            for i in 0..layout.len {
                damped[(i, i)] += lambda * h[(i, i)].max(1e-30);
            }
            let Some(chol) = Cholesky::<f64, Dyn>::new(damped) else {
                lambda *= 10.0;
                continue;
            };
            let delta = chol.solve(&g);
            let candidate = apply(&model, &layout, &delta);
            let (rc, _) = system(&candidate, &layout, &rows);
            let new_cost = rc.norm_squared();
            if new_cost <= cost {
                let gain = cost - new_cost;
                model = candidate;
                layout = Layout::of(&model);
                cost = new_cost;
                lambda = (lambda / 3.0).max(1e-12);
                accepted = true;
                if gain <= 1e-12 * cost.max(1e-300) || delta.norm() < 1e-13 {
                    termination = format!("converged: cost changed by {gain:.3e}");
                }
                break;
            }
            lambda *= 5.0;
        }
        if !accepted {
            termination = "converged: no step lowers the cost".to_string();
            break;
        }
        if termination.starts_with("converged") {
            break;
        }
    }
    let dof = (3 * rows.len()).saturating_sub(layout.len);
    let weighted = data.has_covariance();
    let model_mismatch = weighted && cost > dof as f64 + 4.0 * (2.0 * dof as f64).sqrt();
    (
        model,
        RefineReport {
            termination,
            iterations,
            initial_chi2: initial,
            chi2: cost,
            dof,
            model_mismatch,
            weighted,
        },
    )
}

/// The refined method: Method-I, then refinement.
pub fn refined_method(
    robot: &Robot,
    data: &MeasurementSet,
) -> Result<(Identification, RefineReport), IdentifyError> {
    let mut id = point_method(robot, data)?;
    let (model, report) = refine(robot, data, &id.model);
    id.model = model;
    Ok((id, report))
}

/// The Cramér–Rao bound of a set of calibration rows for the true model `truth`: the predicted
/// RMS held-out position error over `test_configs` and every end, metres. `None` when the rows
/// carry no covariances or the information is singular.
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
    let rows = rows(truth, robot, data);
    let (_, jac) = system(truth, &layout, &rows);
    let info = jac.transpose() * &jac;
    let cov = Cholesky::new(info)?.inverse();
    let mut sum = 0.0;
    let mut n = 0.0;
    for q in test_configs {
        for e in 0..truth.ends.len() {
            let (_, g) = point_and_jacobian(truth, &layout, e, q);
            sum += (&g * &cov * g.transpose()).trace();
            n += 1.0;
        }
    }
    (n > 0.0).then(|| (sum / n).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobian_matches_finite_differences() {
        let head = crate::urdf::load(std::path::Path::new("urdf/iis_head.urdf")).unwrap();
        for seed in 0..3 {
            let truth = crate::perturb::perturb(&head, &Default::default(), seed);
            let model =
                CpcModel::from_robot(&truth, &Isometry3::identity(), &truth.leaf_links()).unwrap();
            let layout = Layout::of(&model);
            let q: Vec<f64> = (0..truth.dof())
                .map(|m| 0.3 * (m as f64 + 1.0) * (-1f64).powi(m as i32 + seed as i32))
                .collect();
            for e in 0..model.ends.len() {
                let (_, jac) = point_and_jacobian(&model, &layout, e, &q);
                let h = 1e-6;
                for c in 0..layout.len {
                    let mut d = DVector::zeros(layout.len);
                    d[c] = h;
                    let plus = apply(&model, &layout, &d).end_points(&q)[e];
                    d[c] = -h;
                    let minus = apply(&model, &layout, &d).end_points(&q)[e];
                    let numeric = (plus - minus) / (2.0 * h);
                    let analytic = jac.column(c);
                    let err = (numeric - analytic).norm();
                    assert!(
                        err < 1e-7 * (1.0 + numeric.norm()),
                        "end {e} column {c}: {err} ({numeric} vs {analytic})"
                    );
                }
            }
        }
    }
}

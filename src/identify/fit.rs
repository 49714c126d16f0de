//! Closed-form geometric fits used by the identifiers (docs/MATH.md §2a, §2b, §3): the 3-D line fit
//! of a prismatic joint and the 3-D circle fit with known angles of a revolute joint, each with
//! the sign rule that keeps the axis's z component non-negative.
//!
//! Both take points already expressed in the moved frame of the previous joint, `{(k-1)'}`, and
//! the joint values at which they were measured, and return the CPC parameters of the joint's
//! link matrix together with the fixed point in the joint's moved frame `{k'}`.
//!
//! Each fit also says how well its data determine it: the standard errors of the axis direction
//! and (revolute joints) of the axis location that the fit's design (the spread of the points and
//! joint values) predicts from its residual, by linearising the fitted model in its minimal CPC
//! parameters (`b`, `l`, `y`): covariance `σ²·(JᵀJ)⁻¹` with `σ²` the residual sum of squares per
//! residual degree of freedom, floored at [`RESIDUAL_FLOOR_M`]² so that noise-free data are judged
//! by their numerical conditioning rather than trusted without limit. The identifiers
//! ([`crate::identify::checks`]) refuse a fit whose predicted errors are too large.

use nalgebra::{Matrix3, Rotation3, SMatrix, Vector2, Vector3};

use crate::model::geometry::{perpendicular_basis, rotation_from_axis, rotation_partials};

/// The smallest per-coordinate point noise a fit's standard errors assume, metres (1 nm): no
/// instrument measures better, and below it the double-precision arithmetic of the chain of
/// frames, not the data, limits what a fit can resolve.
pub const RESIDUAL_FLOOR_M: f64 = 1e-9;

/// The result of fitting one joint.
#[derive(Debug, Clone, PartialEq)]
pub struct JointFitResult {
    /// Unit axis direction in `{(k-1)'}`, `z ≥ 0`.
    pub axis: Vector3<f64>,
    /// `(l_x, l_y)` (zero for a prismatic joint), metres.
    pub offset_m: Vector2<f64>,
    /// `±1`.
    pub sign: f64,
    /// The point's coordinates in `{k'}`, metres.
    pub point_m: Vector3<f64>,
    /// RMS distance between the points and the fitted line or circle, metres.
    pub residual_rms_m: f64,
    /// Radius of the fitted circle (revolute joints), metres.
    pub radius_m: Option<f64>,
    /// The per-coordinate noise the fit's standard errors assume: its residual per degree of
    /// freedom, at least [`RESIDUAL_FLOOR_M`], metres.
    pub sigma_m: f64,
    /// Predicted standard error of the axis direction (the RMS angle by which it may be tilted),
    /// rad; infinite when the data cannot determine it at all.
    pub direction_sd_rad: f64,
    /// Predicted standard error of the axis location across the axis at the foot of the points'
    /// centroid (revolute joints), metres; infinite when undetermined.
    pub location_sd_m: Option<f64>,
    /// Distance of every point from the fitted line or circle, metres, in input order.
    pub deviations_m: Vec<f64>,
    /// When the direction came from plate orientations (the pose methods): the RMS orientation
    /// residual it is judged against, rad.
    pub orientation_residual_rad: Option<f64>,
    /// How far the points move (line fit, m per m) or the plates turn (orientation step, rad per
    /// rad) per unit of the joint value, fitted freely: 1 when the joint values match the
    /// measurements. `None` for the circle fit, whose angles are taken as given.
    pub scale: Option<f64>,
    /// The standard error of `scale`.
    pub scale_sd: f64,
    /// The sample the fit is most sensitive to, and how far it lies from the fit of the others
    /// (`None` when no sample can be left out).
    pub leave_one_out: Option<LeaveOneOut>,
}

impl JointFitResult {
    /// The point the fit predicts at joint value `q`, in `{(k-1)'}`.
    pub fn predict(&self, q: f64) -> Vector3<f64> {
        let r = rotation_from_axis(&self.axis);
        match self.radius_m {
            Some(_) => {
                let l = Vector3::new(self.offset_m.x, self.offset_m.y, 0.0);
                let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), self.sign * q);
                r * (l + rz * self.point_m)
            }
            None => r * self.point_m + self.axis * (self.sign * q),
        }
    }
}

/// Smallest singular value of a fit's column-scaled Jacobian, relative to its largest, below
/// which the fit counts as not determined at all (double precision resolves about 1e-16).
const MIN_RELATIVE_SINGULAR_VALUE: f64 = 1e-14;

/// `(JᵀJ)⁻¹` for the Jacobian stacked from the 3 × P blocks, or `None` when `J` is singular.
/// From the triangular factor `R` of the column-scaled `J` itself (`J·D = Q·R`, built row by row
/// with Givens rotations), not from `JᵀJ`, whose forming would square the conditioning and hide a
/// near-singular design in rounding. `J` counts as singular when the Frobenius condition number
/// `‖R‖·‖R⁻¹‖` (at least the 2-norm one, at most `P` times it) exceeds
/// `1 / MIN_RELATIVE_SINGULAR_VALUE`.
pub(crate) fn inverse_normal<const P: usize>(
    blocks: &[SMatrix<f64, 3, P>],
) -> Option<SMatrix<f64, P, P>> {
    if 3 * blocks.len() < P {
        return None;
    }
    let mut norm2 = [0.0; P];
    for b in blocks {
        for (c, n) in norm2.iter_mut().enumerate() {
            *n += b.column(c).norm_squared();
        }
    }
    if norm2.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return None;
    }
    let scale: [f64; P] = std::array::from_fn(|c| 1.0 / norm2[c].sqrt());
    let mut r = SMatrix::<f64, P, P>::zeros();
    for b in blocks {
        for row in 0..3 {
            let mut x: [f64; P] = std::array::from_fn(|c| b[(row, c)] * scale[c]);
            for i in 0..P {
                if x[i] == 0.0 {
                    continue;
                }
                let rho = (r[(i, i)] * r[(i, i)] + x[i] * x[i]).sqrt();
                let (c, s) = (r[(i, i)] / rho, x[i] / rho);
                for (j, xj) in x.iter_mut().enumerate().skip(i) {
                    let rij = r[(i, j)];
                    r[(i, j)] = c * rij + s * *xj;
                    *xj = c * *xj - s * rij;
                }
            }
        }
    }
    // R⁻¹ by back substitution.
    let mut r_inv = SMatrix::<f64, P, P>::zeros();
    for col in 0..P {
        for i in (0..=col).rev() {
            let mut sum = if i == col { 1.0 } else { 0.0 };
            for j in i + 1..=col {
                sum -= r[(i, j)] * r_inv[(j, col)];
            }
            if r[(i, i)] == 0.0 {
                return None;
            }
            r_inv[(i, col)] = sum / r[(i, i)];
        }
    }
    let condition = r.norm() * r_inv.norm();
    if !(condition.is_finite() && condition * MIN_RELATIVE_SINGULAR_VALUE < 1.0) {
        return None;
    }
    // (JᵀJ)⁻¹ = D·R⁻¹·R⁻ᵀ·D with D the column scaling.
    let inner = r_inv * r_inv.transpose();
    let inv = SMatrix::<f64, P, P>::from_fn(|i, j| inner[(i, j)] * scale[i] * scale[j]);
    inv.iter().all(|v| v.is_finite()).then_some(inv)
}

/// The sample a fit is most sensitive to, left out: its distance from the fit of the others and
/// the others' residual per coordinate (at least [`RESIDUAL_FLOOR_M`]), metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeaveOneOut {
    /// Index of the sample in the fit's input.
    pub index: usize,
    /// Distance of its point from the fit without it, m.
    pub off_m: f64,
    /// Residual per coordinate of the fit without it, m.
    pub sigma_m: f64,
}

/// The sample with the largest externally studentised residual of the linearised fit: for each
/// sample `i`, `d_i = (I − H_ii)⁻¹·r_i` is its residual from the fit without it (exact for a linear
/// fit; `H_ii = B_i·(JᵀJ)⁻¹·B_iᵀ`), and `SSR − r_iᵀ·d_i` the others' residual sum of squares.
/// `None` when no sample can be left out (too few degrees of freedom, or every sample is needed).
pub(crate) fn leave_one_out<const P: usize>(
    blocks: &[SMatrix<f64, 3, P>],
    residuals: &[Vector3<f64>],
    inv_normal: &SMatrix<f64, P, P>,
) -> Option<LeaveOneOut> {
    let n = blocks.len();
    let dof = (3 * n.checked_sub(1)?).checked_sub(P).filter(|&d| d > 0)?;
    let ssr: f64 = residuals.iter().map(|r| r.norm_squared()).sum();
    let mut best: Option<(f64, LeaveOneOut)> = None;
    for (i, (b, r)) in blocks.iter().zip(residuals).enumerate() {
        let h = b * inv_normal * b.transpose();
        let Some(m) = (Matrix3::identity() - h).try_inverse() else {
            continue;
        };
        let d = m * r;
        let rest = (ssr - r.dot(&d)).max(0.0);
        let sigma = (rest / dof as f64).sqrt().max(RESIDUAL_FLOOR_M);
        let off = d.norm();
        if !(off.is_finite() && sigma.is_finite()) {
            continue;
        }
        let ratio = off / sigma;
        if best.as_ref().is_none_or(|(b, _)| ratio > *b) {
            best = Some((
                ratio,
                LeaveOneOut {
                    index: i,
                    off_m: off,
                    sigma_m: sigma,
                },
            ));
        }
    }
    best.map(|(_, l)| l)
}

/// `σ²` from a residual sum of squares over `dof` degrees of freedom, floored.
fn sigma2(ssr: f64, dof: usize) -> f64 {
    (ssr / dof.max(1) as f64).max(RESIDUAL_FLOOR_M * RESIDUAL_FLOOR_M)
}

/// The directional derivatives of `R(b)` along the two tangent directions of `b`.
fn tangent_partials(b: &Vector3<f64>) -> ([Matrix3<f64>; 2], [Vector3<f64>; 2]) {
    let p = rotation_partials(b);
    let (t1, t2) = perpendicular_basis(b);
    let d = |t: &Vector3<f64>| p[0] * t.x + p[1] * t.y + p[2] * t.z;
    ([d(&t1), d(&t2)], [t1, t2])
}

/// Fits `p_j = a + s·q_j·b` (docs/MATH.md §2a). Needs at least two distinct joint values.
pub fn fit_line(points: &[Vector3<f64>], q: &[f64]) -> Option<JointFitResult> {
    if points.len() != q.len() || points.len() < 2 {
        return None;
    }
    let n = points.len() as f64;
    let p_mean = points.iter().sum::<Vector3<f64>>() / n;
    let q_mean = q.iter().sum::<f64>() / n;
    let cross: Vector3<f64> = points
        .iter()
        .zip(q)
        .map(|(p, &qj)| (p - p_mean) * (qj - q_mean))
        .sum();
    let direction = cross.try_normalize(1e-300)?;
    // The free slope c = cross / Σ(q − q̄)²: |c| is the motion per unit joint value (1 when the
    // values match the points), its standard error σ/√Σ(q − q̄)² from the free fit's residual.
    let s_qq: f64 = q.iter().map(|qj| (qj - q_mean).powi(2)).sum();
    let slope = cross / s_qq;
    let scale = slope.norm();
    let free_ssr: f64 = points
        .iter()
        .zip(q)
        .map(|(p, &qj)| (p - p_mean - slope * (qj - q_mean)).norm_squared())
        .sum();
    let scale_sd = (sigma2(free_ssr, (3 * points.len()).saturating_sub(6)) / s_qq).sqrt();
    let (sign, axis) = if direction.z < 0.0 {
        (-1.0, -direction)
    } else {
        (1.0, direction)
    };
    let a = p_mean - direction * q_mean;
    let residuals: Vec<Vector3<f64>> = points
        .iter()
        .zip(q)
        .map(|(p, &qj)| p - a - direction * qj)
        .collect();
    let deviations_m: Vec<f64> = residuals.iter().map(|r| r.norm()).collect();
    let ssr: f64 = deviations_m.iter().map(|d| d * d).sum();
    let residual_rms_m = (ssr / n).sqrt();
    // With V = R(b) (no translation), the point in {k'} is R(b)ᵀ·a.
    let r = rotation_from_axis(&axis);
    let point_m = r.transpose() * a;
    // Standard errors: p_j = R(b)·y + s·q_j·b in (δ₁, δ₂, y).
    let (d_r, t) = tangent_partials(&axis);
    let blocks: Vec<SMatrix<f64, 3, 5>> = q
        .iter()
        .map(|&qj| {
            let mut b = SMatrix::<f64, 3, 5>::zeros();
            for i in 0..2 {
                b.set_column(i, &(d_r[i] * point_m + t[i] * (sign * qj)));
            }
            b.fixed_view_mut::<3, 3>(0, 2).copy_from(r.matrix());
            b
        })
        .collect();
    let s2 = sigma2(ssr, 3 * points.len() - 5);
    let inv = inverse_normal(&blocks);
    let direction_sd_rad = inv.map_or(f64::INFINITY, |c| (s2 * (c[(0, 0)] + c[(1, 1)])).sqrt());
    let leave_one_out = inv.and_then(|c| leave_one_out(&blocks, &residuals, &c));
    Some(JointFitResult {
        axis,
        offset_m: Vector2::zeros(),
        sign,
        point_m,
        residual_rms_m,
        radius_m: None,
        sigma_m: s2.sqrt(),
        direction_sd_rad,
        location_sd_m: None,
        deviations_m,
        orientation_residual_rad: None,
        scale: Some(scale),
        scale_sd,
        leave_one_out,
    })
}

/// Absolute orientation with scale onto the unit circle at known angles:
/// minimises `Σ |R·u_j + t − ρ·v_j|²`, `v_j = (cos q_j, sin q_j, 0)`.
struct CircleSolution {
    rotation: Rotation3<f64>,
    translation: Vector3<f64>,
    radius: f64,
    residual_rms: f64,
    deviations: Vec<f64>,
}

fn solve_circle(points: &[Vector3<f64>], q: &[f64]) -> Option<CircleSolution> {
    let n = points.len() as f64;
    let v: Vec<Vector3<f64>> = q
        .iter()
        .map(|a| Vector3::new(a.cos(), a.sin(), 0.0))
        .collect();
    let u_mean = points.iter().sum::<Vector3<f64>>() / n;
    let v_mean = v.iter().sum::<Vector3<f64>>() / n;
    let mut c = Matrix3::zeros();
    let mut v_var = 0.0;
    for (u, vj) in points.iter().zip(&v) {
        let du = u - u_mean;
        let dv = vj - v_mean;
        c += du * dv.transpose();
        v_var += dv.norm_squared();
    }
    if v_var.is_nan() || v_var <= 1e-24 {
        return None;
    }
    let svd = c.svd(true, true);
    let u = svd.u?;
    let v_t = svd.v_t?;
    let vm = v_t.transpose();
    // Singular values are sorted in descending order: the determinant fix goes on the last.
    let d = (vm * u.transpose()).determinant().signum();
    let r = vm * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rotation = Rotation3::from_matrix_unchecked(r);
    let mut num = 0.0;
    for (uj, vj) in points.iter().zip(&v) {
        num += (vj - v_mean).dot(&(rotation * (uj - u_mean)));
    }
    let radius = num / v_var;
    let translation = v_mean * radius - rotation * u_mean;
    let deviations: Vec<f64> = points
        .iter()
        .zip(&v)
        .map(|(uj, vj)| (rotation * uj + translation - vj * radius).norm())
        .collect();
    let residual_rms = (deviations.iter().map(|d| d * d).sum::<f64>() / n).sqrt();
    if !(residual_rms.is_finite() && radius.is_finite()) {
        return None;
    }
    Some(CircleSolution {
        rotation,
        translation,
        radius,
        residual_rms,
        deviations,
    })
}

/// Fits `V⁻¹·p_j = Rot_z(s·q_j)·y` (docs/MATH.md §2b, §3). Needs at least three distinct angles.
pub fn fit_circle(points: &[Vector3<f64>], q: &[f64]) -> Option<JointFitResult> {
    if points.len() != q.len() || points.len() < 3 {
        return None;
    }
    let mut sign = 1.0;
    let mut sol = solve_circle(points, q)?;
    if sol.rotation.matrix()[(2, 2)] < 0.0 {
        // The axis points down: flip it and use the negated angles.
        sign = -1.0;
        let neg: Vec<f64> = q.iter().map(|a| -a).collect();
        sol = solve_circle(points, &neg)?;
    }
    let r = sol.rotation.matrix();
    let axis = Vector3::new(r[(2, 0)], r[(2, 1)], r[(2, 2)]).try_normalize(1e-300)?;
    let v_r = rotation_from_axis(&axis);
    // Rot_z(ω) = V_Rᵀ·Rᵀ.
    let m = v_r.matrix().transpose() * r.transpose();
    let omega = m[(1, 0)].atan2(m[(0, 0)]);
    let rot_omega = Rotation3::from_axis_angle(&Vector3::z_axis(), omega);
    let w = -(rot_omega * sol.translation);
    let point_m = rot_omega * Vector3::new(sol.radius, 0.0, 0.0) + Vector3::new(0.0, 0.0, w.z);
    let offset_m = Vector2::new(w.x, w.y);
    let errors = circle_errors(points, q, &axis, &offset_m, sign, &point_m);
    Some(JointFitResult {
        axis,
        offset_m,
        sign,
        point_m,
        residual_rms_m: sol.residual_rms,
        radius_m: Some(sol.radius),
        sigma_m: errors.sigma2.sqrt(),
        direction_sd_rad: errors.direction,
        location_sd_m: Some(errors.location),
        deviations_m: sol.deviations,
        orientation_residual_rad: None,
        scale: None,
        scale_sd: 0.0,
        leave_one_out: errors.leave_one_out,
    })
}

/// What a circle fit's linearisation says: the standard errors of its direction (rad) and of its
/// axis location at the foot of the points' centroid (m), the `σ²` they assume, and the sample
/// it is most sensitive to.
struct CircleErrors {
    direction: f64,
    location: f64,
    sigma2: f64,
    leave_one_out: Option<LeaveOneOut>,
}

/// Linearises a circle fit, `p_j = R(b)·((l, 0) + Rot_z(s·q_j)·y)` in `(δ₁, δ₂, l_x, l_y, y)`.
fn circle_errors(
    points: &[Vector3<f64>],
    q: &[f64],
    axis: &Vector3<f64>,
    offset: &Vector2<f64>,
    sign: f64,
    y: &Vector3<f64>,
) -> CircleErrors {
    let r = *rotation_from_axis(axis).matrix();
    let (d_r, t) = tangent_partials(axis);
    let l = Vector3::new(offset.x, offset.y, 0.0);
    let mut residuals = Vec::with_capacity(q.len());
    let blocks: Vec<SMatrix<f64, 3, 7>> = q
        .iter()
        .zip(points)
        .map(|(&qj, p)| {
            let (sn, cs) = (sign * qj).sin_cos();
            let rz = Matrix3::new(cs, -sn, 0.0, sn, cs, 0.0, 0.0, 0.0, 1.0);
            let w = l + rz * y;
            residuals.push(p - r * w);
            let mut b = SMatrix::<f64, 3, 7>::zeros();
            for (i, d) in d_r.iter().enumerate() {
                b.set_column(i, &(d * w));
            }
            b.set_column(2, &r.column(0).into_owned());
            b.set_column(3, &r.column(1).into_owned());
            b.fixed_view_mut::<3, 3>(0, 4).copy_from(&(r * rz));
            b
        })
        .collect();
    let ssr: f64 = residuals.iter().map(|d| d.norm_squared()).sum();
    let s2 = sigma2(ssr, 3 * points.len() - 7);
    let Some(inv) = inverse_normal(&blocks) else {
        return CircleErrors {
            direction: f64::INFINITY,
            location: f64::INFINITY,
            sigma2: s2,
            leave_one_out: None,
        };
    };
    let cov = inv * s2;
    let direction = (cov[(0, 0)] + cov[(1, 1)]).sqrt();
    // The axis line's point nearest the centroid c: f = a + b·(b·(c − a)), a = R·l; its motion
    // across the axis, P·df with P = I − b·bᵀ.
    let c = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let a = r * l;
    let h = axis.dot(&(c - a));
    let p = Matrix3::identity() - axis * axis.transpose();
    let mut g = SMatrix::<f64, 3, 7>::zeros();
    for (i, (d, ti)) in d_r.iter().zip(&t).enumerate() {
        g.set_column(i, &(p * (d * l + ti * h)));
    }
    g.set_column(2, &r.column(0).into_owned());
    g.set_column(3, &r.column(1).into_owned());
    let location = (g * cov * g.transpose()).trace().max(0.0).sqrt();
    CircleErrors {
        direction,
        location,
        sigma2: s2,
        leave_one_out: leave_one_out(&blocks, &residuals, &inv),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::cpc::{AxisKind, CpcJoint};
    use nalgebra::Point3;

    fn joint(kind: AxisKind, axis: Vector3<f64>, offset: Vector2<f64>, sign: f64) -> CpcJoint {
        CpcJoint {
            name: "j".into(),
            kind,
            parent: None,
            axis: axis.normalize(),
            offset_m: offset,
            sign,
        }
    }

    fn sweep(j: &CpcJoint, y: Vector3<f64>, q: &[f64]) -> Vec<Vector3<f64>> {
        q.iter()
            .map(|&qj| (j.parent_from_joint() * j.joint_from_moved(qj) * Point3::from(y)).coords)
            .collect()
    }

    #[test]
    fn circle_recovers_exact_parameters_for_both_signs() {
        let q: Vec<f64> = (0..7).map(|i| -0.6 + 0.2 * i as f64).collect();
        let y = Vector3::new(0.05, -0.02, 0.03);
        for sign in [1.0, -1.0] {
            let j = joint(
                AxisKind::Revolute,
                Vector3::new(0.1, -0.2, 0.95),
                Vector2::new(0.2, -0.1),
                sign,
            );
            let fit = fit_circle(&sweep(&j, y, &q), &q).unwrap();
            assert_eq!(fit.sign, sign);
            assert!((fit.axis - j.axis).norm() < 1e-12, "{:?}", fit.axis);
            assert!((fit.offset_m - j.offset_m).norm() < 1e-12);
            assert!((fit.point_m - y).norm() < 1e-12);
            assert!(fit.residual_rms_m < 1e-12);
            assert!((fit.radius_m.unwrap() - (y.x * y.x + y.y * y.y).sqrt()).abs() < 1e-12);
        }
    }

    #[test]
    fn line_recovers_exact_parameters_for_both_signs() {
        let q: Vec<f64> = (0..5).map(|i| -0.1 + 0.05 * i as f64).collect();
        let y = Vector3::new(0.3, 0.1, -0.2);
        for sign in [1.0, -1.0] {
            let j = joint(
                AxisKind::Prismatic,
                Vector3::new(0.8, 0.1, 0.05),
                Vector2::zeros(),
                sign,
            );
            let fit = fit_line(&sweep(&j, y, &q), &q).unwrap();
            assert_eq!(fit.sign, sign);
            assert!((fit.axis - j.axis).norm() < 1e-12);
            assert!((fit.point_m - y).norm() < 1e-12);
        }
    }

    #[test]
    fn degenerate_inputs_give_none() {
        let p = vec![Vector3::new(1.0, 0.0, 0.0); 3];
        assert!(fit_circle(&p, &[0.1, 0.1, 0.1]).is_none());
        assert!(fit_line(&p, &[0.0, 0.0, 0.0]).is_none());
        assert!(fit_circle(&p[..2], &[0.0, 0.1]).is_none());
    }
}

#[cfg(test)]
mod standard_error_tests {
    use super::*;
    use crate::model::cpc::{AxisKind, CpcJoint};
    use crate::model::geometry::angle_between;
    use nalgebra::Point3;

    /// Monte Carlo of a fit against its predicted standard errors: the RMS direction error over
    /// many noisy draws must match the mean predicted standard error within 15 %.
    fn check(kind: AxisKind, q: &[f64], noise: f64) -> (f64, f64, f64, f64) {
        let j = CpcJoint {
            name: "j".into(),
            kind,
            parent: None,
            axis: Vector3::new(0.1, -0.2, 0.95).normalize(),
            offset_m: if kind == AxisKind::Revolute {
                Vector2::new(0.2, -0.1)
            } else {
                Vector2::zeros()
            },
            sign: 1.0,
        };
        let y = Vector3::new(0.05, -0.02, 0.03);
        let mut rng = crate::truth::random::rng(7, 0);
        let (mut err2, mut sd2, mut loc_err2, mut loc_sd2) = (0.0, 0.0, 0.0, 0.0);
        let trials = 400;
        for _ in 0..trials {
            let pts: Vec<Vector3<f64>> = q
                .iter()
                .map(|&qj| {
                    let p =
                        (j.parent_from_joint() * j.joint_from_moved(qj) * Point3::from(y)).coords;
                    p + Vector3::from_fn(|_, _| crate::truth::random::normal(&mut rng)) * noise
                })
                .collect();
            let fit = match kind {
                AxisKind::Revolute => fit_circle(&pts, q),
                AxisKind::Prismatic => fit_line(&pts, q),
            }
            .unwrap();
            err2 += angle_between(&fit.axis, &j.axis).powi(2);
            sd2 += fit.direction_sd_rad.powi(2);
            if let Some(sd) = fit.location_sd_m {
                // Across the axis, at the foot of the centroid of the true points.
                let c = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
                let a_true = j.parent_from_joint().translation.vector;
                let foot = crate::model::geometry::project_onto_line(&c, &a_true, &j.axis);
                let r = rotation_from_axis(&fit.axis);
                let a_fit = r * Vector3::new(fit.offset_m.x, fit.offset_m.y, 0.0);
                let on_fit = crate::model::geometry::project_onto_line(&foot, &a_fit, &fit.axis);
                loc_err2 += (foot - on_fit).norm_squared();
                loc_sd2 += sd * sd;
            }
        }
        let n = trials as f64;
        (
            (err2 / n).sqrt(),
            (sd2 / n).sqrt(),
            (loc_err2 / n).sqrt(),
            (loc_sd2 / n).sqrt(),
        )
    }

    #[test]
    fn predicted_standard_errors_match_monte_carlo() {
        let wide: Vec<f64> = (0..20).map(|i| -0.6 + 0.06 * i as f64).collect();
        let narrow: Vec<f64> = (0..20).map(|i| -0.05 + 0.005 * i as f64).collect();
        // (The narrow sweep with less noise, so that its errors stay small enough for the
        // linearisation: at 0.1 mm its direction is off by tens of degrees.)
        for (kind, q, noise) in [
            (AxisKind::Revolute, &wide, 1e-4),
            (AxisKind::Revolute, &narrow, 2e-7),
            (AxisKind::Prismatic, &wide, 1e-4),
            (AxisKind::Prismatic, &narrow, 1e-4),
        ] {
            let (err, sd, loc_err, loc_sd) = check(kind, q, noise);
            println!(
                "{kind:?} range {:.2}: direction RMS error {err:.3e} rad, predicted {sd:.3e}; location {loc_err:.3e} m, predicted {loc_sd:.3e}",
                q[19] - q[0]
            );
            assert!((err / sd - 1.0).abs() < 0.15, "{kind:?}: {err} vs {sd}");
            if kind == AxisKind::Revolute {
                assert!(
                    (loc_err / loc_sd - 1.0).abs() < 0.15,
                    "{kind:?}: {loc_err} vs {loc_sd}"
                );
            }
        }
    }
}

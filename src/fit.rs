//! Closed-form geometric fits used by the identifiers (MATH.md §2a, §2b, §3): the 3-D line fit
//! of a prismatic joint and the 3-D circle fit with known angles of a revolute joint, each with
//! the sign rule that keeps the axis's z component non-negative.
//!
//! Both take points already expressed in the moved frame of the previous joint, `{(k-1)'}`, and
//! the joint values at which they were measured, and return the CPC parameters of the joint's
//! link matrix together with the fixed point in the joint's moved frame `{k'}`.

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};

use crate::cpc::rotation_from_axis;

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
}

/// Fits `p_j = a + s·q_j·b` (MATH.md §2a). Needs at least two distinct joint values.
pub fn fit_line(points: &[Vector3<f64>], q: &[f64]) -> Option<JointFitResult> {
    assert_eq!(points.len(), q.len());
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let p_mean = points.iter().sum::<Vector3<f64>>() / n;
    let q_mean = q.iter().sum::<f64>() / n;
    let cross: Vector3<f64> = points
        .iter()
        .zip(q)
        .map(|(p, &qj)| (p - p_mean) * (qj - q_mean))
        .sum();
    let direction = cross.try_normalize(1e-300)?;
    let (sign, axis) = if direction.z < 0.0 {
        (-1.0, -direction)
    } else {
        (1.0, direction)
    };
    let a = p_mean - direction * q_mean;
    let residual_rms_m = (points
        .iter()
        .zip(q)
        .map(|(p, &qj)| (p - a - direction * qj).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    // With V = R(b) (no translation), the point in {k'} is R(b)ᵀ·a.
    let point_m = rotation_from_axis(&axis).transpose() * a;
    Some(JointFitResult {
        axis,
        offset_m: Vector2::zeros(),
        sign,
        point_m,
        residual_rms_m,
        radius_m: None,
    })
}

/// Absolute orientation with scale onto the unit circle at known angles:
/// minimises `Σ |R·u_j + t − ρ·v_j|²`, `v_j = (cos q_j, sin q_j, 0)`.
struct CircleSolution {
    rotation: Rotation3<f64>,
    translation: Vector3<f64>,
    radius: f64,
    residual_rms: f64,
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
    let residual_rms = (points
        .iter()
        .zip(&v)
        .map(|(uj, vj)| (rotation * uj + translation - vj * radius).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    Some(CircleSolution {
        rotation,
        translation,
        radius,
        residual_rms,
    })
}

/// Fits `V⁻¹·p_j = Rot_z(s·q_j)·y` (MATH.md §2b, §3). Needs at least three distinct angles.
pub fn fit_circle(points: &[Vector3<f64>], q: &[f64]) -> Option<JointFitResult> {
    assert_eq!(points.len(), q.len());
    if points.len() < 3 {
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
    let axis = Vector3::new(r[(2, 0)], r[(2, 1)], r[(2, 2)]).normalize();
    let v_r = rotation_from_axis(&axis);
    // Rot_z(ω) = V_Rᵀ·Rᵀ.
    let m = v_r.matrix().transpose() * r.transpose();
    let omega = m[(1, 0)].atan2(m[(0, 0)]);
    let rot_omega = Rotation3::from_axis_angle(&Vector3::z_axis(), omega);
    let w = -(rot_omega * sol.translation);
    let point_m = rot_omega * Vector3::new(sol.radius, 0.0, 0.0) + Vector3::new(0.0, 0.0, w.z);
    Some(JointFitResult {
        axis,
        offset_m: Vector2::new(w.x, w.y),
        sign,
        point_m,
        residual_rms_m: sol.residual_rms,
        radius_m: Some(sol.radius),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpc::{AxisKind, CpcJoint};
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

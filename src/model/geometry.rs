//! Geometry helpers every stage shares: the rotation `R(b)` that takes `e_z` onto an axis and its
//! partial derivatives (docs/MATH.md §1), a basis perpendicular to a vector, the angle between
//! two vectors, and points and lines (projection onto a line, the distance between two lines).
//!
//! Each exists once here; the CPC model, the fits, the refinement, the camera, the measurement
//! system and the perturbation of the truth all call these.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// `R(b)`: the rotation taking `e_z` onto the unit vector `b` about `e_z × b` (docs/MATH.md §1).
/// Singular only at `b_z = -1`.
pub fn rotation_from_axis(b: &Vector3<f64>) -> Rotation3<f64> {
    let (bx, by, bz) = (b.x, b.y, b.z);
    let c = 1.0 / (1.0 + bz);
    Rotation3::from_matrix_unchecked(Matrix3::new(
        1.0 - bx * bx * c,
        -bx * by * c,
        bx,
        -bx * by * c,
        1.0 - by * by * c,
        by,
        -bx,
        -by,
        bz,
    ))
}

/// `∂R(b)/∂b_x`, `∂R(b)/∂b_y`, `∂R(b)/∂b_z` of the formula of [`rotation_from_axis`]
/// (docs/MATH.md §1).
pub fn rotation_partials(b: &Vector3<f64>) -> [Matrix3<f64>; 3] {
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

/// Two vectors perpendicular to `n` and to each other: `e₁ = normalise(n × h)` with the seed `h`
/// the x axis (the y axis when a unit `n` lies within about 26° of the x axis either way,
/// `|n_x| ≥ 0.9`), and `e₂ = n × e₁`.
/// For a unit `n`, `(e₁, e₂, n)` is a right-handed orthonormal basis (else `|e₂| = |n|`).
pub fn perpendicular_basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let seed = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = n.cross(&seed).normalize();
    (e1, n.cross(&e1))
}

/// The angle between two vectors, accurate for small angles (`acos` of a dot product is not:
/// it cannot resolve angles below about 1e-8 rad).
pub fn angle_between(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

/// The point on the line through `a` with unit direction `d` nearest to `x`.
pub fn project_onto_line(x: &Vector3<f64>, a: &Vector3<f64>, d: &Vector3<f64>) -> Vector3<f64> {
    a + d * d.dot(&(x - a))
}

/// Distance between two lines (`a1 + t·d1`, `a2 + t·d2`, unit directions): the length of the
/// common normal, or the distance between parallel lines.
pub fn line_distance(
    a1: &Vector3<f64>,
    d1: &Vector3<f64>,
    a2: &Vector3<f64>,
    d2: &Vector3<f64>,
) -> f64 {
    let n = d1.cross(d2);
    let w = a2 - a1;
    if n.norm() < 1e-9 {
        (w - d1 * d1.dot(&w)).norm()
    } else {
        w.dot(&n).abs() / n.norm()
    }
}

/// A pose given as a URDF `origin` is: a translation (m) and fixed-axis roll, pitch, yaw (rad),
/// `R = Rz(yaw)·Ry(pitch)·Rx(roll)`.
pub fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> nalgebra::Isometry3<f64> {
    let [x, y, z] = xyz;
    let [roll, pitch, yaw] = rpy;
    nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(x, y, z),
        nalgebra::UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn r_of_b_maps_z_onto_b_and_is_orthonormal() {
        for b in [
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.3, -0.2, 0.9).normalize(),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(-0.6, 0.8, 1e-3).normalize(),
        ] {
            let r = rotation_from_axis(&b);
            assert!((r * Vector3::z() - b).norm() < 1e-15);
            let m = r.matrix();
            assert!((m.transpose() * m - Matrix3::identity()).norm() < 1e-15);
            assert!((m.determinant() - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn perpendicular_basis_is_right_handed_and_orthonormal() {
        // Both seeds: far from x (seed x) and near x (seed y).
        for n in [
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.3, -0.2, 0.9).normalize(),
            Vector3::new(0.95, 0.1, -0.2).normalize(),
            Vector3::new(-1.0, 0.0, 0.0),
        ] {
            let (e1, e2) = perpendicular_basis(&n);
            assert!(e1.dot(&n).abs() < 1e-15 && e2.dot(&n).abs() < 1e-15);
            assert!(e1.dot(&e2).abs() < 1e-15);
            assert!((e1.norm() - 1.0).abs() < 1e-15 && (e2.norm() - 1.0).abs() < 1e-15);
            assert!((e1.cross(&e2) - n).norm() < 1e-15, "{n}");
        }
    }

    #[test]
    fn line_distance_cases() {
        let z = Vector3::z();
        let x = Vector3::x();
        // Skew lines 0.2 apart.
        let d = line_distance(&Vector3::zeros(), &z, &Vector3::new(0.0, 0.2, 5.0), &x);
        assert!((d - 0.2).abs() < 1e-15);
        // Parallel lines 0.3 apart.
        let d = line_distance(&Vector3::zeros(), &z, &Vector3::new(0.3, 0.0, 1.0), &z);
        assert!((d - 0.3).abs() < 1e-15);
    }
}

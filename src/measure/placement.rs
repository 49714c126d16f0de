//! Where the robot stands in the measurement frame (`world_from_root`): given by the user, or
//! placed so that its targets at home face the instrument at its working distance.
//!
//! The measurement frame is the instrument's: the stereo rig's (between the cameras, `+z` ahead,
//! `−y` up) or the tracker station's (the same axes). Automatic placement turns the robot so
//! that the mean of its targets' normals (each target frame's `+z`) at home points back at the
//! instrument (`−z`) with the robot's `+z` as near up (`−y`) as that allows (its `+x` when the
//! normal is vertical), and moves it so that the mean of the targets stands `distance_m` ahead
//! on the `z` axis. The IIS head's plates face its `+x`, so the head stands with `+x` towards
//! the cameras.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::model::robot::{LinkIndex, Robot};

/// Why a robot cannot be placed automatically.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlacementError {
    #[error(
        "the targets at home face opposite ways (their mean normal has length {}), so no placement faces them all to the instrument: give the base pose (a scenario's [placement] base_xyz_mm, base_rpy_deg) or a home where they face one way",
        crate::check::show(*.0)
    )]
    Opposed(f64),
}

/// A normal within this of a root axis (per component) is taken as that axis, so that a
/// drawing's right angles stay exact.
const AXIS_SNAP: f64 = 1e-9;

/// The placement that faces the targets `ends` of `robot` at home to the instrument, their mean
/// `distance_m` ahead of it.
pub fn facing(
    robot: &Robot,
    ends: &[LinkIndex],
    distance_m: f64,
) -> Result<Isometry3<f64>, PlacementError> {
    let poses = robot.root_from_links(&robot.home());
    let count = ends.len().max(1) as f64;
    let mean_normal = ends
        .iter()
        .map(|&e| poses[e].rotation * Vector3::<f64>::z())
        .sum::<Vector3<f64>>()
        / count;
    let length = mean_normal.norm();
    if length.is_nan() || length <= 0.1 {
        return Err(PlacementError::Opposed(length));
    }
    let normal = snap(mean_normal / length);
    // The root's up, or its x when the targets face up or down.
    let up = if normal.z.abs() < 0.99 {
        Vector3::z()
    } else {
        Vector3::x()
    };
    let e3 = normal;
    let e2 = snap((up - e3 * up.dot(&e3)).normalize());
    let e1 = e2.cross(&e3);
    // world_from_root maps e3 to −z, e2 to −y and e1 to (−y) × (−z) = x.
    let world_from_basis =
        Matrix3::from_columns(&[Vector3::<f64>::x(), -Vector3::y(), -Vector3::z()]);
    let basis = Matrix3::from_columns(&[e1, e2, e3]);
    let r = Rotation3::from_matrix_unchecked(world_from_basis * basis.transpose());
    let rotation = UnitQuaternion::from_rotation_matrix(&r);
    let mean = ends
        .iter()
        .map(|&e| poses[e].translation.vector)
        .sum::<Vector3<f64>>()
        / count;
    let t = Vector3::new(0.0, 0.0, distance_m) - rotation * mean;
    Ok(Isometry3::from_parts(Translation3::from(t), rotation))
}

/// `v` with its components within [`AXIS_SNAP`] of 0 or ±1 set to them (a unit vector along a
/// root axis comes out exact).
fn snap(v: Vector3<f64>) -> Vector3<f64> {
    v.map(|c| {
        if c.abs() < AXIS_SNAP {
            0.0
        } else if (c.abs() - 1.0).abs() < AXIS_SNAP {
            c.signum()
        } else {
            c
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(name: &str) -> Robot {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("urdf")
            .join(name);
        crate::model::urdf::load(&path).unwrap()
    }

    #[test]
    fn placed_targets_face_the_instrument_at_its_distance() {
        for name in ["iis_head.urdf", "arm6.urdf", "scara.urdf"] {
            let robot = load(name);
            let ends = crate::model::target::default_ends(&robot);
            let world_from_root = facing(&robot, &ends, 1.7).unwrap();
            let poses = robot.root_from_links(&robot.home());
            let mut mean = Vector3::zeros();
            let mut normal = Vector3::zeros();
            for &e in &ends {
                let p = world_from_root * poses[e];
                mean += p.translation.vector / ends.len() as f64;
                normal += p.rotation * Vector3::z();
            }
            assert!(
                (mean - Vector3::new(0.0, 0.0, 1.7)).norm() < 1e-12,
                "{name}"
            );
            let facing_back = normal.normalize().dot(&-Vector3::z());
            assert!((facing_back - 1.0).abs() < 1e-12, "{name}: {facing_back}");
        }
    }

    #[test]
    fn the_head_stands_with_its_x_towards_the_cameras_exactly() {
        let robot = load("iis_head.urdf");
        let ends = crate::model::target::default_ends(&robot);
        let r = facing(&robot, &ends, 1.5).unwrap().rotation;
        assert_eq!(r * Vector3::x(), -Vector3::z());
        assert_eq!(r * Vector3::z(), -Vector3::y());
    }
}

//! A frame of a joint's moving side that every model of the robot agrees on, whatever its
//! representation (docs/MATH.md §10): what the compliant links' bending and the masses of
//! `super::masses` are carried in.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use crate::model::cpc::{AxisKind, CpcModel};

/// A frame on the moving side of joint `m` that does not depend on how the model represents
/// the joint (which way its axis points, how its moved frame is turned about the axis): z the
/// direction of positive motion, x from the axis towards `point` (a point the joint carries),
/// at right angles to the axis; the origin the foot of `point` on the axis of a revolute joint,
/// the moved frame's origin for a prismatic one. `moved`: the model's moved frames.
pub(super) fn joint_frame(
    model: &CpcModel,
    m: usize,
    moved: &[Isometry3<f64>],
    point: &Point3<f64>,
) -> Isometry3<f64> {
    let j = &model.joints[m];
    let z = moved[m].rotation * Vector3::z() * j.sign;
    let o = Point3::from(moved[m].translation.vector);
    let r = point - o;
    let along = r.dot(&z);
    // A point on the axis gives no direction: any square to the axis will do.
    let x = (r - z * along)
        .try_normalize(1e-9)
        .or_else(|| z.cross(&Vector3::x()).try_normalize(1e-6))
        .unwrap_or_else(|| z.cross(&Vector3::y()).normalize());
    let rotation = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
        x,
        z.cross(&x),
        z,
    ]));
    let origin = match j.kind {
        AxisKind::Revolute => o + z * along,
        AxisKind::Prismatic => o,
    };
    Isometry3::from_parts(
        nalgebra::Translation3::from(origin.coords),
        UnitQuaternion::from_rotation_matrix(&rotation),
    )
}

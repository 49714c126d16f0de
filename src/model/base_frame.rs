//! A calibrated robot in its own base frame, as a controller takes it (docs/MATH.md §1, "The
//! calibrated robot in its base frame"; docs/guide/deploy.md): the nominal's joint origins with corrections, and the measurement frame's pose beside it.
//!
//! [`crate::model::cpc::CpcModel::to_robot`] roots the calibrated robot at the measurement
//! frame: exact kinematics, but every origin up to the first moving link holds where the robot
//! stood. [`in_base_frame`] moves that pose out into `measurement_from_base`, chosen so that
//! the links up to the first movable joint's child are the nominal's: joint 1 keeps its nominal
//! origin and every correction sits in the joints after it (the base's yaw about joint 1 and
//! joint 1's encoder offset cannot be told apart; the base takes both). [`corrections`] lists
//! each joint's origin against the nominal's (ROS `robot_calibration` style).

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use serde::Serialize;

use crate::model::robot::{LinkIndex, Robot, RobotError};

/// A calibrated robot in its base frame and where that frame stands in the measurement frame.
#[derive(Debug, Clone)]
pub struct InBaseFrame {
    /// Rooted at the nominal's root link, its forward kinematics the calibrated robot's moved by
    /// `measurement_from_base⁻¹`.
    pub robot: Robot,
    pub measurement_from_base: Isometry3<f64>,
}

/// `calibrated` (rooted at the measurement frame, as `CpcModel::to_robot` makes it from
/// `nominal`) in the base frame of `nominal`; a robot without movable joints stays as it is.
pub fn in_base_frame(calibrated: &Robot, nominal: &Robot) -> Result<InBaseFrame, RobotError> {
    // Not made from `nominal` (another robot's links or joints): nothing to take from it.
    if calibrated.dof() == 0
        || nominal.dof() != calibrated.dof()
        || nominal.links().len() != calibrated.links().len()
        || nominal.movable_names() != calibrated.movable_names()
    {
        return Ok(InBaseFrame {
            robot: calibrated.clone(),
            measurement_from_base: Isometry3::identity(),
        });
    }
    let zero = vec![0.0; calibrated.dof()];
    let measured = calibrated.root_from_links(&zero);
    let drawn = nominal.root_from_links(&zero);
    let (_, first_child) = calibrated.joint_links(calibrated.movable_joint(0));
    let measured_first = measured[first_child] * gauge(calibrated, nominal, &measured, &drawn);
    let measurement_from_base = measured_first * drawn[first_child].inverse();
    let base_only = base_links(calibrated, first_child);
    // The first moving link takes the gauge's frame (the nominal's pose in the base frame);
    // every link after it keeps its measured pose.
    let base_from_link: Vec<Isometry3<f64>> = (0..measured.len())
        .map(|l| match base_only[l] || l == first_child.get() {
            true => drawn[l],
            false => measurement_from_base.inverse() * measured[l],
        })
        .collect();
    let base_from_link = fitted_gauges(calibrated, nominal, base_from_link);
    let mut joints = calibrated.joints().to_vec();
    for &j in calibrated.joint_order() {
        let (p, c) = calibrated.joint_links(j);
        // At zero every joint's motion is the identity: its origin is the child's pose.
        joints[j.get()].parent_from_joint = base_from_link[p].inverse() * base_from_link[c];
    }
    let robot = Robot::new(
        calibrated.name(),
        calibrated.links().to_vec(),
        joints,
        calibrated.materials().to_vec(),
    )?;
    Ok(InBaseFrame {
        robot,
        measurement_from_base,
    })
}

/// The pose, in the calibrated first moving link's frame, that link takes in the base frame: its
/// turn about joint 1's axis and shift along it (anywhere, for a prismatic joint 1), which no
/// measurement tells from the base's pose and joint 1's zero (they commute with joint 1's
/// motion), chosen so that the next movable joint's origin is nearest the nominal's; for a
/// prismatic joint 1, whose frame's place no measurement fixes, so that the revolute joints it
/// carries lie nearest their nominal places ([`axis_line_shift`]). The identity when no movable
/// joint follows.
fn gauge(
    calibrated: &Robot,
    nominal: &Robot,
    measured: &[Isometry3<f64>],
    drawn: &[Isometry3<f64>],
) -> Isometry3<f64> {
    let first = calibrated.joint(calibrated.movable_joint(0));
    let (_, c1) = calibrated.joint_links(calibrated.movable_joint(0));
    let (Some(next), Some(axis)) = (
        (1..calibrated.dof()).find(|&m| calibrated.movable_parent(m) == Some(0)),
        first.kind.axis(),
    ) else {
        return Isometry3::identity();
    };
    let (_, c2) = calibrated.joint_links(calibrated.movable_joint(next));
    let (_, n2) = nominal.joint_links(nominal.movable_joint(next));
    let (_, n1) = nominal.joint_links(nominal.movable_joint(0));
    // The turn and shift of the first link's frame that bring the next joint's origin nearest
    // the nominal's, within what joint 1's gauge can take.
    let found = measured[c1].inverse() * measured[c2];
    let drawn_next = drawn[n1].inverse() * drawn[n2];
    let next_axes = next_axes(calibrated, nominal, calibrated.movable_joint(next));
    let turn =
        UnitQuaternion::from_axis_angle(&axis, turn_towards(&found, &drawn_next, &axis, next_axes));
    let shift = match first.kind.is_rotary() {
        true => {
            let shift = found.translation.vector - turn * drawn_next.translation.vector;
            axis.into_inner() * shift.dot(&axis)
        }
        // A prismatic joint's frame stands anywhere: no measurement places it. The revolute
        // joints it carries do stand somewhere, each on its axis line: the shift brings their
        // nominal origins nearest those lines (least squares across each axis).
        false => axis_line_shift(calibrated, nominal, (measured, drawn), turn)
            .unwrap_or_else(|| found.translation.vector - turn * drawn_next.translation.vector),
    };
    Isometry3::from_parts(shift.into(), turn)
}

/// For a prismatic joint 1 turned by `turn`: the shift of its child's frame that brings every
/// revolute joint it carries nearest its axis line, the nominal's origin (`drawn`) against the
/// calibrated line (`measured`), both in that frame; `None` when it carries none, or their
/// lines leave a direction free (parallel axes only: the shift then matches the next joint).
fn axis_line_shift(
    calibrated: &Robot,
    nominal: &Robot,
    (measured, drawn): (&[Isometry3<f64>], &[Isometry3<f64>]),
    turn: UnitQuaternion<f64>,
) -> Option<Vector3<f64>> {
    let (_, c1) = calibrated.joint_links(calibrated.movable_joint(0));
    let (_, n1) = nominal.joint_links(nominal.movable_joint(0));
    let mut normal = nalgebra::Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    for m in (1..calibrated.dof()).filter(|&m| calibrated.is_movable_ancestor(0, m)) {
        let joint = calibrated.joint(calibrated.movable_joint(m));
        let Some(axis) = joint.kind.axis().filter(|_| joint.kind.is_rotary()) else {
            continue;
        };
        let (_, c) = calibrated.joint_links(calibrated.movable_joint(m));
        let (_, n) = nominal.joint_links(nominal.movable_joint(m));
        let found = measured[c1].inverse() * measured[c];
        let drawn_at = drawn[n1].inverse() * drawn[n];
        let u = found.rotation * axis.into_inner();
        let across = nalgebra::Matrix3::identity() - u * u.transpose();
        normal += across;
        rhs += across * (found.translation.vector - turn * drawn_at.translation.vector);
    }
    let svd = normal.svd(true, true);
    let free = svd.singular_values.iter().any(|s| *s < 1e-6);
    (!free).then(|| svd.solve(&rhs, 1e-12).ok()).flatten()
}

/// `base_from_link` with every movable joint after the first turned about and slid along its
/// own axis, its child link frame moved with it and every other link kept: neither is seen in
/// any measurement (both commute with the joint's motion). The turn brings the next joint's
/// origin nearest the nominal's (so that an encoder offset shows as the joint's own turn), the
/// slide the joint's origin (a revolute joint's along its axis, a prismatic one's anywhere).
fn fitted_gauges(
    calibrated: &Robot,
    nominal: &Robot,
    mut base_from_link: Vec<Isometry3<f64>>,
) -> Vec<Isometry3<f64>> {
    let drawn = nominal.root_from_links(&vec![0.0; nominal.dof()]);
    for m in 1..calibrated.dof() {
        let j = calibrated.movable_joint(m);
        let joint = calibrated.joint(j);
        let Some(axis) = joint.kind.axis() else {
            continue;
        };
        let (p, c) = calibrated.joint_links(j);
        let next = (calibrated.joint_order().iter())
            .copied()
            .find(|&n| calibrated.joint_links(n).0 == c);
        if let Some(n) = next {
            let after = calibrated.joint_links(n).1;
            let found = base_from_link[c].inverse() * base_from_link[after];
            let drawn_next = drawn[c].inverse() * drawn[after];
            let axes = next_axes(calibrated, nominal, n);
            let angle = turn_towards(&found, &drawn_next, &axis, axes);
            base_from_link[c] *= UnitQuaternion::from_axis_angle(&axis, angle);
        }
        let origin = base_from_link[p].inverse() * base_from_link[c];
        let drawn_origin = nominal.joint(nominal.movable_joint(m)).parent_from_joint;
        let towards = drawn_origin.translation.vector - origin.translation.vector;
        let along = origin.rotation * axis.into_inner();
        let shift = match joint.kind.is_rotary() {
            true => along * towards.dot(&along),
            false => towards,
        };
        // The shift, in the parent's frame, taken into the child's.
        let in_child = origin.rotation.inverse() * shift;
        base_from_link[c] *= nalgebra::Translation3::from(in_child);
    }
    base_from_link
}

/// The axis of joint `j` of `calibrated` in its own frame, and the nominal's, when it moves.
fn next_axes(
    calibrated: &Robot,
    nominal: &Robot,
    j: crate::model::robot::JointIndex,
) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let joint = calibrated.joint(j);
    let drawn = nominal.joint(nominal.joint_index(&joint.name)?);
    Some((
        joint.kind.axis()?.into_inner(),
        drawn.kind.axis()?.into_inner(),
    ))
}

/// Per link: whether it lies on the path from the root to the parent of `first_child` (the
/// base, before the first movable joint).
fn base_links(robot: &Robot, first_child: LinkIndex) -> Vec<bool> {
    let mut base = vec![false; robot.links().len()];
    let mut link = first_child;
    while let Some(j) = robot.parent_joint(link) {
        link = robot.joint_links(j).0;
        base[link.get()] = true;
    }
    base
}

/// One joint's origin in a calibrated robot against the nominal's, in the parent link's frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointCorrection {
    pub joint: String,
    /// Calibrated minus nominal origin translation, mm.
    pub dxyz_mm: [f64; 3],
    /// The rotation from the nominal origin to the calibrated one (`nominal⁻¹ · calibrated`)
    /// as URDF roll, pitch, yaw, degrees.
    pub drpy_deg: [f64; 3],
    /// Of that rotation, the part about the joint's own axis (a movable joint's encoder
    /// offset; the rest tilts the axis), degrees; `None` for a fixed joint.
    pub about_axis_deg: Option<f64>,
    /// The angle between the nominal and the calibrated axis in the parent link's frame,
    /// degrees; `None` for a fixed joint.
    pub axis_tilt_deg: Option<f64>,
}

/// Every joint of `calibrated` whose origin differs from `nominal`'s, in the URDF's joint
/// order (the two robots have the same joints: `calibrated` made from `nominal`).
pub fn corrections(calibrated: &Robot, nominal: &Robot) -> Vec<JointCorrection> {
    let mut out = Vec::new();
    for joint in calibrated.joints() {
        let Some(j) = nominal.joint_index(&joint.name) else {
            continue;
        };
        let drawn = nominal.joint(j);
        let delta = drawn.parent_from_joint.inverse() * joint.parent_from_joint;
        let dxyz =
            joint.parent_from_joint.translation.vector - drawn.parent_from_joint.translation.vector;
        // Below a micrometre and a microradian: the gauges' rounding, not a correction.
        if dxyz.norm() < 1e-6 && delta.rotation.angle() < 1e-6 {
            continue;
        }
        let (r, p, y) = crate::model::urdf::rpy_from_rotation(&delta.rotation);
        let axes = joint.kind.axis().zip(drawn.kind.axis());
        out.push(JointCorrection {
            joint: joint.name.clone(),
            dxyz_mm: (dxyz * 1e3).into(),
            drpy_deg: [r, p, y].map(f64::to_degrees),
            about_axis_deg: axes.map(|(a, _)| twist_about(&delta.rotation, &a).to_degrees()),
            axis_tilt_deg: axes.map(|(a, n)| {
                let in_parent = joint.parent_from_joint.rotation * a.into_inner();
                let nominal = drawn.parent_from_joint.rotation * n.into_inner();
                in_parent.angle(&nominal).to_degrees()
            }),
        });
    }
    out
}

/// The turn about `axis` of a link frame that brings the next joint (its origin `found` in
/// that frame, the nominal's `drawn`; its axes in its own frame, calibrated and nominal, when it
/// moves) nearest the nominal's, by what the measurements fix: the next axis's direction where
/// it crosses `axis` (at least 10°), the next axis's line where it is parallel (at least 1 mm
/// off), else the next frame's rotation.
fn turn_towards(
    found: &Isometry3<f64>,
    drawn: &Isometry3<f64>,
    axis: &nalgebra::Unit<Vector3<f64>>,
    next_axes: Option<(Vector3<f64>, Vector3<f64>)>,
) -> f64 {
    let across = |t: Vector3<f64>| t - axis.into_inner() * t.dot(axis);
    let angle = |u: Vector3<f64>, v: Vector3<f64>| v.cross(&u).dot(axis).atan2(v.dot(&u));
    if let Some((a_found, a_drawn)) = next_axes {
        let (u, v) = (
            across(found.rotation * a_found),
            across(drawn.rotation * a_drawn),
        );
        let crossing = 10f64.to_radians().sin();
        if u.norm() >= crossing && v.norm() >= crossing {
            return angle(u, v);
        }
        let (u, v) = (
            across(found.translation.vector),
            across(drawn.translation.vector),
        );
        if u.norm() >= 1e-3 && v.norm() >= 1e-3 {
            return angle(u, v);
        }
    }
    twist_about(&(found.rotation * drawn.rotation.inverse()), axis)
}

/// The angle of `rotation`'s twist about `axis` (its swing–twist decomposition), rad.
fn twist_about(rotation: &UnitQuaternion<f64>, axis: &Vector3<f64>) -> f64 {
    let q = rotation.quaternion();
    2.0 * q.imag().dot(axis).atan2(q.w)
}

#[cfg(test)]
mod tests;

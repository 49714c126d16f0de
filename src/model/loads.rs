//! Static gravity loads from the rigid kinematics and the URDF inertials: the load on every
//! movable joint ([`static_loads`]) and the torque on a link's root ([`link_load`]). The physics
//! uses them for its first guess of each backlash side and its deflection check; the compensated
//! identifier uses them, on the nominal robot, as the loads its compliances act on
//! (docs/MATH.md §10).
//!
//! Gravity is a vector in the robot's root frame (m/s²): the physics's along the root's −z
//! ([`down_root_z`]), the compensated identifier's turned as the identified robot stands
//! (docs/MATH.md §10).

use nalgebra::{Isometry3, Vector3};

use crate::model::robot::{LinkIndex, Robot};

/// Earth's standard gravity, m/s²: the identifier's gravity (the physics takes its own).
pub const STANDARD_GRAVITY: f64 = 9.81;

/// The static gravity load on every movable joint at configuration `q`, from the rigid
/// kinematics: the torque about a revolute joint's axis (N·m) or the force along a prismatic
/// joint's axis (N) that gravity exerts on everything the joint carries. Positive loads push
/// the joint towards positive values.
/// Gravity `gravity` (m/s²) acts along −z of the root frame.
pub fn static_loads(robot: &Robot, q: &[f64], gravity: f64) -> Vec<f64> {
    let poses = robot.root_from_links(q);
    static_loads_at(robot, &poses, &down_root_z(gravity))
}

/// Gravity of `gravity` m/s² along −z of the root frame, as a vector in that frame.
pub fn down_root_z(gravity: f64) -> Vector3<f64> {
    Vector3::new(0.0, 0.0, -gravity)
}

/// [`static_loads`] given every link's pose in the root frame at the configuration, and
/// gravity `g` in the root frame (m/s²).
pub fn static_loads_at(robot: &Robot, poses: &[Isometry3<f64>], g: &Vector3<f64>) -> Vec<f64> {
    let mut loads = vec![0.0; robot.dof()];
    for (m, load) in loads.iter_mut().enumerate() {
        let joint = robot.movable(m);
        let (axis, origin) = axis_in_root(robot, poses, m);
        for (i, inertial) in carried(robot, m) {
            let com = (poses[i] * inertial.link_from_inertial).translation.vector;
            let force = *g * inertial.mass;
            *load += if joint.kind.is_rotary() {
                axis.dot(&(com - origin).cross(&force))
            } else {
                axis.dot(&force)
            };
        }
    }
    loads
}

/// What movable joint `m` of `robot` carries at configuration `q`, as its servo feels it: the
/// moment of inertia about a revolute joint's axis (kg·m²) or the mass a prismatic joint moves
/// (kg), from the URDF inertials of every link it moves.
pub fn carried_inertia(robot: &Robot, q: &[f64], m: usize) -> f64 {
    let poses = robot.root_from_links(q);
    let joint = robot.movable(m);
    let (axis, origin) = axis_in_root(robot, &poses, m);
    let mut total = 0.0;
    for (i, inertial) in carried(robot, m) {
        if !joint.kind.is_rotary() {
            total += inertial.mass;
            continue;
        }
        let root_from_inertial = poses[i] * inertial.link_from_inertial;
        let a = root_from_inertial.rotation.inverse() * axis;
        let arm = (root_from_inertial.translation.vector - origin).cross(&axis);
        total += a.dot(&(inertial.inertia * a)) + inertial.mass * arm.norm_squared();
    }
    total
}

/// Movable joint `m`'s axis (unit) and a point on it, in the root frame, with every link at
/// `poses`.
pub fn axis_in_root(
    robot: &Robot,
    poses: &[Isometry3<f64>],
    m: usize,
) -> (Vector3<f64>, Vector3<f64>) {
    let j = robot.movable_joint(m);
    let (parent, _) = robot.joint_links(j);
    let frame = poses[parent] * robot.joint(j).parent_from_joint;
    (
        frame.rotation * robot.movable_axis(m).into_inner(),
        frame.translation.vector,
    )
}

/// The links movable joint `m` moves that have an inertial, with it.
fn carried(
    robot: &Robot,
    m: usize,
) -> impl Iterator<Item = (LinkIndex, &crate::model::robot::Inertial)> {
    robot
        .indexed_links()
        .filter(move |&(i, _)| robot.link_moves_with(i, m))
        .filter_map(|(i, l)| l.inertial.as_ref().map(|inertial| (i, inertial)))
}

/// Whether link `link` is `ancestor` or hangs below it.
pub fn link_is_below(robot: &Robot, link: LinkIndex, ancestor: LinkIndex) -> bool {
    let mut cur = link;
    loop {
        if cur == ancestor {
            return true;
        }
        match robot.parent_joint(cur) {
            Some(j) => cur = robot.joint_links(j).0,
            None => return false,
        }
    }
}

/// The gravity torque (N·m) that link `link` and everything below it exert about the link's
/// origin, in the link's frame, given every link's pose in the root frame (`poses`) and gravity
/// `g` in the root frame (m/s²): what bends a compliant link at its root.
pub fn link_load(
    robot: &Robot,
    poses: &[Isometry3<f64>],
    g: &Vector3<f64>,
    link: LinkIndex,
) -> Vector3<f64> {
    let root_from_link = poses[link];
    let origin = root_from_link.translation.vector;
    let mut torque = Vector3::zeros();
    for (i, l) in robot.indexed_links() {
        let Some(inertial) = &l.inertial else {
            continue;
        };
        if !link_is_below(robot, i, link) {
            continue;
        }
        let com = (poses[i] * inertial.link_from_inertial).translation.vector;
        torque += (com - origin).cross(&(*g * inertial.mass));
    }
    root_from_link.rotation.inverse() * torque
}

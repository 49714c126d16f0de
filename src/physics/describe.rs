//! The world described from the robot: what [`super::insert`] will put into Rapier, derived
//! from a [`Robot`] and its [`NonGeometric`] parameters as plain values (nalgebra and `f64`, no
//! Rapier type), at the zero configuration: one body per link with its mass and colliders, a
//! light root body under every compliant link, and one joint per URDF joint with its servo.
//!
//! Rapier's joints move about or along the x axis of their frames, so every joint frame here is
//! the URDF joint frame turned to take +x onto the joint axis.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use crate::model::robot::{JointIndex, JointKind, Link, LinkIndex, Robot, Shape};
use crate::truth::nongeometric::{JointPhysics, NonGeometric};

use super::SimSettings;

/// Mass below which a link counts as massless and gets a token mass (kg), and that token
/// principal moment of inertia (kg·m²).
pub(super) const TOKEN_MASS: f64 = 1e-6;
pub(super) const TOKEN_INERTIA: f64 = 1e-12;

/// Everything the Rapier world is built from.
pub(super) struct WorldDescription {
    /// Gravity along −z of the root frame, m/s².
    pub gravity: f64,
    /// One body per link, in the robot's link order.
    pub links: Vec<LinkBody>,
    /// One joint per URDF joint, in the robot's joint order (every parent before its children).
    pub joints: Vec<JointDescription>,
}

/// The rigid body of one link.
pub(super) struct LinkBody {
    /// The root link is fixed; every other link is dynamic.
    pub fixed: bool,
    /// The link's pose at the zero configuration.
    pub root_from_link: Isometry3<f64>,
    pub mass: BodyMass,
    pub colliders: Vec<ColliderDescription>,
    /// A compliant link hangs from a light body at its root (same pose as the link).
    pub compliant_root: Option<CompliantRoot>,
}

/// Mass properties of a body, in its own frame.
pub(super) enum BodyMass {
    /// A URDF inertial: the centre of mass and the inertia tensor about it, both in the link
    /// frame.
    Tensor {
        link_from_com: Vector3<f64>,
        mass: f64,
        inertia_in_link: Matrix3<f64>,
    },
    /// A mass at the body's origin with the same principal moment about every axis (kg, kg·m²).
    AtOrigin { mass: f64, moment: f64 },
}

/// The light body under a compliant link and the angular spring between it and the link.
pub(super) struct CompliantRoot {
    pub mass: BodyMass,
    /// N·m/rad about the link frame's x, y and z axes.
    pub stiffness: [f64; 3],
}

/// A collider shape, in Rapier's conventions (cylinders and capsules along y), half sizes in m.
pub(super) enum ColliderShape {
    Cuboid { half_extents: Vector3<f64> },
    CylinderY { half_length: f64, radius: f64 },
    CapsuleY { half_length: f64, radius: f64 },
    Ball { radius: f64 },
}

/// A collider attached to a link body.
pub(super) struct ColliderDescription {
    pub shape: ColliderShape,
    pub link_from_collider: Isometry3<f64>,
}

/// Which axes of a joint move: about x, along x, or none.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum JointMotion {
    Revolute,
    Prismatic,
    Fixed,
}

/// One URDF joint between a parent link's body and the child's root body (the child link's own
/// body, or its light root body if the link is compliant).
pub(super) struct JointDescription {
    pub name: String,
    pub parent_link: LinkIndex,
    pub child_link: LinkIndex,
    /// The joint frame, turned to put +x on the axis, in the parent link frame.
    pub parent_from_joint_x: Isometry3<f64>,
    /// The same frame in the child's root body frame.
    pub child_from_joint_x: Isometry3<f64>,
    pub motion: JointMotion,
    /// The servo of a movable joint.
    pub servo: Option<ServoDescription>,
}

/// The servo that drives a movable joint.
pub(super) struct ServoDescription {
    /// Index of the movable joint.
    pub movable: usize,
    pub physics: JointPhysics,
    /// Speed of the drive's moves: the URDF velocity limit, else the default (rad/s or m/s).
    pub speed: f64,
}

/// Describes the world for `robot` with `params` at the zero configuration. `params` must have
/// passed [`NonGeometric::validate`] for `robot`.
pub(super) fn describe(
    robot: &Robot,
    params: &NonGeometric,
    settings: &SimSettings,
) -> WorldDescription {
    let zero = vec![0.0; robot.dof()];
    let poses = robot.root_from_links(&zero);
    let links = robot
        .indexed_links()
        .map(|(i, link)| LinkBody {
            fixed: i == robot.root(),
            root_from_link: poses[i],
            mass: link_mass(link),
            colliders: link
                .collisions
                .iter()
                .filter_map(|g| collider(&g.shape, &g.link_from_shape))
                .collect(),
            compliant_root: compliant_root(link, params),
        })
        .collect();
    let joints = robot
        .joint_order()
        .iter()
        .map(|&j| joint(robot, params, settings, j))
        .collect();
    WorldDescription {
        gravity: params.gravity,
        links,
        joints,
    }
}

/// The URDF mass of a link, the inertial `rpy` rotating the tensor into the link frame; a token
/// mass for a massless link.
pub(super) fn link_mass(link: &Link) -> BodyMass {
    match &link.inertial {
        Some(i) if i.mass > TOKEN_MASS => {
            let r = i
                .link_from_inertial
                .rotation
                .to_rotation_matrix()
                .into_inner();
            BodyMass::Tensor {
                link_from_com: i.link_from_inertial.translation.vector,
                mass: i.mass,
                inertia_in_link: r * i.inertia * r.transpose(),
            }
        }
        _ => BodyMass::AtOrigin {
            mass: TOKEN_MASS,
            moment: TOKEN_INERTIA,
        },
    }
}

/// The light root body of `link` if the parameters make it compliant (the last entry naming the
/// link counts): a thousandth of the link's mass.
fn compliant_root(link: &Link, params: &NonGeometric) -> Option<CompliantRoot> {
    let stiffness = params
        .links
        .iter()
        .rev()
        .find(|c| c.link == link.name)?
        .stiffness;
    let mass = link.inertial.as_ref().map_or(TOKEN_MASS, |m| m.mass) * 1e-3;
    Some(CompliantRoot {
        mass: BodyMass::AtOrigin {
            mass: mass.max(TOKEN_MASS),
            moment: (mass * 1e-4).max(TOKEN_INERTIA),
        },
        stiffness,
    })
}

/// A collider for a URDF shape (URDF cylinders and capsules lie along z, Rapier's along y); none
/// for a mesh.
fn collider(shape: &Shape, link_from_shape: &Isometry3<f64>) -> Option<ColliderDescription> {
    let along_z = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    let (shape, link_from_collider) = match shape {
        Shape::Box { size } => (
            ColliderShape::Cuboid {
                half_extents: Vector3::new(size.x / 2.0, size.y / 2.0, size.z / 2.0),
            },
            *link_from_shape,
        ),
        Shape::Cylinder { radius, length } => (
            ColliderShape::CylinderY {
                half_length: length / 2.0,
                radius: *radius,
            },
            link_from_shape * along_z,
        ),
        Shape::Capsule { radius, length } => (
            ColliderShape::CapsuleY {
                half_length: length / 2.0,
                radius: *radius,
            },
            link_from_shape * along_z,
        ),
        Shape::Sphere { radius } => (ColliderShape::Ball { radius: *radius }, *link_from_shape),
        Shape::Mesh { .. } => return None,
    };
    Some(ColliderDescription {
        shape,
        link_from_collider,
    })
}

/// The rotation taking +x onto `axis`.
fn x_onto(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// Joint `j` of `robot`, with its servo if it is movable.
fn joint(
    robot: &Robot,
    params: &NonGeometric,
    settings: &SimSettings,
    j: JointIndex,
) -> JointDescription {
    let joint = robot.joint(j);
    let (parent_link, child_link) = robot.joint_links(j);
    let joint_from_joint_x = Isometry3::from_parts(
        Translation3::identity(),
        x_onto(&joint.kind.axis().map_or(Vector3::x(), |a| a.into_inner())),
    );
    let servo = robot.movable_index(j).map(|m| ServoDescription {
        movable: m,
        physics: params.joint(robot, m),
        speed: joint
            .kind
            .limits()
            .map(|l| l.velocity)
            .filter(|v| v.is_finite() && *v > 0.0)
            .unwrap_or(settings.default_speed),
    });
    JointDescription {
        name: joint.name.clone(),
        parent_link,
        child_link,
        parent_from_joint_x: joint.parent_from_joint * joint_from_joint_x,
        child_from_joint_x: joint_from_joint_x,
        motion: match joint.kind {
            JointKind::Revolute { .. } | JointKind::Continuous { .. } => JointMotion::Revolute,
            JointKind::Prismatic { .. } => JointMotion::Prismatic,
            JointKind::Fixed => JointMotion::Fixed,
        },
        servo,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_head_is_described_link_by_link_and_joint_by_joint() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/iis_head.urdf");
        let head = crate::model::urdf::load(&path).unwrap();
        let params = NonGeometric::realistic_head();
        let world = describe(&head, &params, &SimSettings::default());
        assert_eq!(world.links.len(), head.links().len());
        assert_eq!(world.joints.len(), head.joints().len());
        let fixed: Vec<LinkIndex> = head
            .link_indices()
            .filter(|&i| world.links[i].fixed)
            .collect();
        assert_eq!(fixed, vec![head.root()]);
        // The realistic head bends at its two camera mounts, and nowhere else.
        let compliant: Vec<&str> = head
            .links()
            .iter()
            .zip(&world.links)
            .filter(|(_, b)| b.compliant_root.is_some())
            .map(|(l, _)| l.name.as_str())
            .collect();
        assert_eq!(compliant, vec!["verge_left_link", "verge_right_link"]);
        // One servo per movable joint, with the parameters' stiffness.
        let mut servos: Vec<(usize, f64)> = world
            .joints
            .iter()
            .filter_map(|j| j.servo.as_ref())
            .map(|s| (s.movable, s.physics.stiffness))
            .collect();
        servos.sort_by_key(|s| s.0);
        assert_eq!(servos.len(), head.dof());
        let pan = head.movable_index_by_name("pan").unwrap();
        assert_eq!(servos[pan], (pan, 800.0));
        // Every joint frame puts +x on the URDF axis (to 1e-12).
        for (description, &j) in world.joints.iter().zip(head.joint_order()) {
            let joint = head.joint(j);
            let x_in_joint = (joint.parent_from_joint.inverse() * description.parent_from_joint_x)
                .rotation
                * Vector3::x();
            assert!(
                (x_in_joint - joint.kind.axis().map_or(Vector3::x(), |a| a.into_inner())).norm()
                    < 1e-12,
                "joint '{}': x along {x_in_joint:?}",
                joint.name
            );
        }
    }
}

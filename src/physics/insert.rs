//! The described world inserted into Rapier: bodies and colliders link by link, multibody
//! joints in joint order, then the servo and compliance springs and their critical damping. The
//! order of insertion is part of the simulation's determinism: it is the description's order.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::math::{Matrix as RMatrix, Pose as RPose, Vector as RVector};
use rapier3d_f64::prelude::{
    ActiveCollisionTypes, ColliderBuilder, GenericJointBuilder, InteractionGroups, JointAxesMask,
    MassProperties, MultibodyJointHandle, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle,
};

use crate::model::robot::LinkIndex;
use crate::truth::nongeometric::JointPhysics;

use super::describe::{
    BodyMass, ColliderDescription, ColliderShape, JointDescription, JointMotion, LinkBody,
    WorldDescription,
};
use super::{PhysicsError, SimSettings};

/// The inserted servo of a movable joint.
pub(super) struct Servo {
    pub handle: MultibodyJointHandle,
    /// Spatial axis of the spring: 0 (linear x) or 3 (angular x).
    pub axis: usize,
    pub physics: JointPhysics,
    pub speed: f64,
}

/// One axis of a compliant link's spring: a revolute joint about the link frame's x, y or z
/// axis, with its stiffness (N·m/rad).
#[derive(Debug, Clone, Copy)]
pub(super) struct CompliantAxis {
    pub handle: MultibodyJointHandle,
    /// The compliant link.
    pub link: LinkIndex,
    /// 0, 1, 2: about the link frame's x, y, z.
    pub axis: usize,
    pub stiffness: f64,
    /// The mass of the light body this axis's joint carries from (kg), at the link's origin.
    pub light_mass: f64,
}
type CompliantJoint = CompliantAxis;

/// A world ready to step, at the zero configuration with every spring at rest.
pub(super) struct InsertedWorld {
    pub world: PhysicsWorld,
    /// Per link, in link order: the link's own body.
    pub link_bodies: Vec<RigidBodyHandle>,
    /// Per movable joint.
    pub servos: Vec<Servo>,
    /// Every compliant link's three axes, in insertion order.
    pub compliant: Vec<CompliantAxis>,
}

/// Builds the Rapier world of `description`.
pub(super) fn insert(
    description: &WorldDescription,
    settings: &SimSettings,
) -> Result<InsertedWorld, PhysicsError> {
    let mut world = PhysicsWorld::new();
    world.gravity = RVector::new(0.0, 0.0, -description.gravity);
    world.integration_parameters.dt = settings.dt;
    world.integration_parameters.num_solver_iterations = 1;
    let (link_bodies, root_bodies, mid_bodies) = insert_bodies(&mut world, &description.links);
    let bodies = BodyHandles {
        links: &link_bodies,
        roots: &root_bodies,
        mids: &mid_bodies,
    };
    let (servos, compliant) = insert_joints(&mut world, description, &bodies)?;
    // One step of zero length makes Rapier compute the mass properties.
    world.integration_parameters.dt = 0.0;
    world.step();
    world.integration_parameters.dt = settings.dt;
    set_springs(&mut world, &servos, &compliant);
    set_critical_damping(&mut world, &servos, &compliant, settings.damping_ratio);
    Ok(InsertedWorld {
        world,
        link_bodies,
        servos,
        compliant,
    })
}

/// Inserts every link's body with its colliders, and a compliant link's light root body right
/// after it. Returns per link its own body and the body its parent joint attaches to.
type Bodies = (
    Vec<RigidBodyHandle>,
    Vec<RigidBodyHandle>,
    Vec<Option<[RigidBodyHandle; 2]>>,
);

fn insert_bodies(world: &mut PhysicsWorld, links: &[LinkBody]) -> Bodies {
    let mut link_bodies = Vec::with_capacity(links.len());
    let mut root_bodies = Vec::with_capacity(links.len());
    let mut mid_bodies = Vec::with_capacity(links.len());
    for link in links {
        let builder = if link.fixed {
            RigidBodyBuilder::fixed()
        } else {
            RigidBodyBuilder::dynamic()
        };
        let body = builder
            .pose(to_pose(&link.root_from_link))
            .additional_mass_properties(mass_properties(&link.mass))
            .can_sleep(false)
            .build();
        let handle = world.insert_body(body);
        for c in &link.colliders {
            world.insert_collider(collider(c), Some(handle));
        }
        link_bodies.push(handle);
        let root_body = match &link.compliant_root {
            Some(root) => {
                // The root body and two more between the three axes' joints, all light.
                let light = |world: &mut PhysicsWorld| {
                    let body = RigidBodyBuilder::dynamic()
                        .pose(to_pose(&link.root_from_link))
                        .additional_mass_properties(mass_properties(&root.mass))
                        .can_sleep(false)
                        .build();
                    world.insert_body(body)
                };
                let root = light(world);
                let mids = [light(world), light(world)];
                mid_bodies.push(Some(mids));
                root
            }
            None => {
                mid_bodies.push(None);
                handle
            }
        };
        root_bodies.push(root_body);
    }
    (link_bodies, root_bodies, mid_bodies)
}

/// Inserts every joint as a multibody joint from the parent's body to the child's root body,
/// and a compliant child's spherical joint right after it. Returns the servos in movable-joint
/// order and the compliant joints in insertion order.
/// The bodies of every link: its own, the one its parent joint attaches to, and a compliant
/// link's two light bodies between its spring's axes.
struct BodyHandles<'a> {
    links: &'a [RigidBodyHandle],
    roots: &'a [RigidBodyHandle],
    mids: &'a [Option<[RigidBodyHandle; 2]>],
}

fn insert_joints(
    world: &mut PhysicsWorld,
    description: &WorldDescription,
    bodies: &BodyHandles<'_>,
) -> Result<(Vec<Servo>, Vec<CompliantJoint>), PhysicsError> {
    let (link_bodies, root_bodies) = (bodies.links, bodies.roots);
    let mut servo_slots: Vec<Option<Servo>> = Vec::new();
    let mut compliant = Vec::new();
    for joint in &description.joints {
        let (p, c) = (joint.parent_link, joint.child_link);
        let handle = world
            .multibody_joints
            .insert(link_bodies[p], root_bodies[c], multibody_joint(joint), true)
            .ok_or_else(|| PhysicsError::Build(joint.name.clone()))?;
        if let Some(s) = &joint.servo {
            if servo_slots.len() <= s.movable {
                servo_slots.resize_with(s.movable + 1, || None);
            }
            servo_slots[s.movable] = Some(Servo {
                handle,
                axis: if joint.motion == JointMotion::Prismatic {
                    0
                } else {
                    3
                },
                physics: s.physics,
                speed: s.speed,
            });
        }
        if let (Some(root), Some([a, b])) = (&description.links[c].compliant_root, bodies.mids[c]) {
            // Three revolute joints about the link frame's x, y and z (each with its own exact
            // coordinate: a three-axis joint's summed angles drift from its rotation).
            let chain = [(root_bodies[c], a), (a, b), (b, link_bodies[c])];
            for (axis, (from, to)) in chain.into_iter().enumerate() {
                let x_onto_axis = match axis {
                    0 => UnitQuaternion::identity(),
                    1 => UnitQuaternion::from_axis_angle(
                        &Vector3::z_axis(),
                        std::f64::consts::FRAC_PI_2,
                    ),
                    _ => UnitQuaternion::from_axis_angle(
                        &Vector3::y_axis(),
                        -std::f64::consts::FRAC_PI_2,
                    ),
                };
                let frame = to_pose(&Isometry3::from_parts(
                    Translation3::identity(),
                    x_onto_axis,
                ));
                let revolute = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                    .local_frame1(frame)
                    .local_frame2(frame)
                    .contacts_enabled(false)
                    .build();
                let h = world
                    .multibody_joints
                    .insert(from, to, revolute, true)
                    .ok_or_else(|| PhysicsError::Build(format!("{} (compliance)", joint.name)))?;
                compliant.push(CompliantAxis {
                    handle: h,
                    link: c,
                    axis,
                    stiffness: root.stiffness[axis],
                    light_mass: match root.mass {
                        super::describe::BodyMass::AtOrigin { mass, .. } => mass,
                        super::describe::BodyMass::Tensor { mass, .. } => mass,
                    },
                });
            }
        }
    }
    let servos = servo_slots
        .into_iter()
        .enumerate()
        .map(|(m, s)| s.ok_or_else(|| PhysicsError::Build(format!("movable joint #{m}"))))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((servos, compliant))
}

/// The Rapier joint of a described joint: every axis locked but the joint's own.
fn multibody_joint(joint: &JointDescription) -> rapier3d_f64::prelude::GenericJoint {
    let mask = match joint.motion {
        JointMotion::Revolute => JointAxesMask::LOCKED_REVOLUTE_AXES,
        JointMotion::Prismatic => JointAxesMask::LOCKED_PRISMATIC_AXES,
        JointMotion::Fixed => JointAxesMask::LOCKED_FIXED_AXES,
    };
    GenericJointBuilder::new(mask)
        .local_frame1(to_pose(&joint.parent_from_joint_x))
        .local_frame2(to_pose(&joint.child_from_joint_x))
        .contacts_enabled(false)
        .build()
}

/// Every servo spring at rest at drive position 0, every compliance spring at rest unbent.
fn set_springs(world: &mut PhysicsWorld, servos: &[Servo], compliant: &[CompliantJoint]) {
    for s in servos {
        // A handle `insert_joints` just got from this world, which never removes a joint.
        let (mb, link) = world
            .multibody_joints
            .get_mut(s.handle)
            .expect("servo joint");
        mb.link_mut(link)
            .expect("servo link")
            .joint
            .set_spring(s.axis, s.physics.stiffness, 0.0);
    }
    for c in compliant {
        // As above.
        let (mb, link) = world
            .multibody_joints
            .get_mut(c.handle)
            .expect("compliant joint");
        let joint = &mut mb.link_mut(link).expect("compliant link").joint;
        joint.set_spring(3, c.stiffness, 0.0);
    }
}

/// Critical damping (times `damping_ratio`) of every sprung degree of freedom, from its
/// effective inertia. The robot is one tree, hence one multibody: any of its joints finds it.
fn set_critical_damping(
    world: &mut PhysicsWorld,
    servos: &[Servo],
    compliant: &[CompliantJoint],
    damping_ratio: f64,
) {
    let any_joint = servos
        .first()
        .map(|s| s.handle)
        .or_else(|| compliant.first().map(|c| c.handle));
    let Some(h) = any_joint else {
        return;
    };
    // A handle `insert_joints` just got from this world, which never removes a joint.
    let (mb, _) = world.multibody_joints.get_mut(h).expect("joint");
    let inv_inertia = mb.dof_inverse_inertia(&world.bodies);
    let mut stiffness = vec![0.0; inv_inertia.len()];
    for link in mb.links() {
        let joint = link.joint();
        let mut dof = link.assembly_id();
        for a in 0..6 {
            if (joint.data.locked_axes.bits() >> a) & 1 == 0 {
                stiffness[dof] = joint.spring(a).0;
                dof += 1;
            }
        }
    }
    for (dof, k) in stiffness.iter().enumerate() {
        if *k > 0.0 && inv_inertia[dof] > 0.0 {
            mb.damping_mut()[dof] = 2.0 * damping_ratio * (k / inv_inertia[dof]).sqrt();
        }
    }
}

pub(super) fn to_pose(iso: &Isometry3<f64>) -> RPose {
    RPose::from(*iso)
}

fn to_rvector(v: &Vector3<f64>) -> RVector {
    RVector::new(v.x, v.y, v.z)
}

fn to_rmatrix(m: &Matrix3<f64>) -> RMatrix {
    // Column-major.
    RMatrix::from_cols_array(&[
        m[(0, 0)],
        m[(1, 0)],
        m[(2, 0)],
        m[(0, 1)],
        m[(1, 1)],
        m[(2, 1)],
        m[(0, 2)],
        m[(1, 2)],
        m[(2, 2)],
    ])
}

/// Rapier's mass properties of a described body mass.
fn mass_properties(mass: &BodyMass) -> MassProperties {
    match mass {
        BodyMass::Tensor {
            link_from_com,
            mass,
            inertia_in_link,
        } => MassProperties::with_inertia_matrix(
            to_rvector(link_from_com),
            *mass,
            to_rmatrix(inertia_in_link),
        ),
        BodyMass::AtOrigin { mass, moment } => {
            MassProperties::new(RVector::ZERO, *mass, RVector::splat(*moment))
        }
    }
}

/// A collider that takes part in no contact and adds no mass: there to be looked at.
fn collider(c: &ColliderDescription) -> ColliderBuilder {
    let builder = match c.shape {
        ColliderShape::Cuboid { half_extents: h } => ColliderBuilder::cuboid(h.x, h.y, h.z),
        ColliderShape::CylinderY {
            half_length,
            radius,
        } => ColliderBuilder::cylinder(half_length, radius),
        ColliderShape::CapsuleY {
            half_length,
            radius,
        } => ColliderBuilder::capsule_y(half_length, radius),
        ColliderShape::Ball { radius } => ColliderBuilder::ball(radius),
    };
    builder
        .position(to_pose(&c.link_from_collider))
        .density(0.0)
        .collision_groups(InteractionGroups::none())
        .active_collision_types(ActiveCollisionTypes::empty())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::robot::{Inertial, Link};
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn inertial_rpy_rotates_the_inertia_tensor_into_the_link_frame() {
        // A rod along the inertial frame's x axis, turned 90° about z: along y in the link frame.
        let inertial = Inertial {
            link_from_inertial: Isometry3::from_parts(
                Translation3::new(0.1, 0.2, 0.3),
                UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2),
            ),
            mass: 2.0,
            inertia: Matrix3::from_diagonal(&Vector3::new(0.001, 0.05, 0.05)),
        };
        let link = Link {
            name: "rod".into(),
            inertial: Some(inertial),
            visuals: vec![],
            collisions: vec![],
        };
        let mp = mass_properties(&super::super::describe::link_mass(&link));
        let m = mp.reconstruct_inertia_matrix();
        assert!((mp.mass() - 2.0).abs() < 1e-15);
        assert!((mp.local_com - RVector::new(0.1, 0.2, 0.3)).length() < 1e-15);
        // About the link's y axis (the rod's axis) the inertia is the small one. (Rapier stores
        // principal moments from an eigen-decomposition that holds two equal moments to ~3e-10.)
        assert!((m.y_axis.y - 0.001).abs() < 1e-9, "{m:?}");
        assert!((m.x_axis.x - 0.05).abs() < 1e-9, "{m:?}");
        assert!((m.z_axis.z - 0.05).abs() < 1e-9, "{m:?}");
        assert!(m.x_axis.y.abs() < 1e-9 && m.x_axis.z.abs() < 1e-9, "{m:?}");
    }
}

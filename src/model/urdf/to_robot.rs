//! Stages 2 and 3 of reading a URDF: `urdf-rs`'s types mapped one to one onto the rig's own
//! ([`from_urdf`]), refusing what the rig does not model, and validated by
//! [`Robot::new`], whose errors are placed at the element they name.

use nalgebra::{Isometry3, Matrix3, Unit, Vector3};

use super::UrdfError;
use super::outline::Outline;
use crate::model::robot::{
    Dynamics, Geometry, Inertial, Joint, JointKind, JointRange, Limits, Link, Material, Mimic,
    Robot, RobotError, Shape,
};

pub(super) fn from_urdf(urdf: urdf_rs::Robot, outline: &Outline<'_>) -> Result<Robot, UrdfError> {
    let mut joints = Vec::with_capacity(urdf.joints.len());
    for j in &urdf.joints {
        joints.push(joint_from_urdf(j, outline)?);
    }
    let mut links = Vec::with_capacity(urdf.links.len());
    for l in &urdf.links {
        links.push(link_from_urdf(l).map_err(|e| outline.robot_error(e))?);
    }
    let materials = urdf.materials.iter().map(material_from_urdf).collect();
    Robot::new(urdf.name, links, joints, materials).map_err(|e| outline.robot_error(e))
}

/// One joint in the rig's types; refuses the joint types the rig does not model and a movable
/// joint's zero axis. A fixed joint's axis, limits and `<mimic>`, and a continuous joint's
/// position limits, are dropped (their numbers have been checked in stage 1). A movable joint's
/// `<mimic>` is kept (multiplier 1 and offset 0 when not given); [`Robot::new`] checks it.
fn joint_from_urdf(j: &urdf_rs::Joint, outline: &Outline<'_>) -> Result<Joint, UrdfError> {
    type Movable = fn(Unit<Vector3<f64>>, Limits) -> JointKind;
    let unsupported = |what: &str| UrdfError::Unsupported {
        at: outline.joint(&j.name),
        joint: j.name.clone(),
        what: what.to_string(),
    };
    let movable: Option<Movable> = match j.joint_type {
        urdf_rs::JointType::Revolute => Some(|axis, limits| JointKind::Revolute { axis, limits }),
        urdf_rs::JointType::Continuous => Some(|axis, limits| JointKind::Continuous {
            axis,
            effort: limits.effort,
            velocity: limits.velocity,
        }),
        urdf_rs::JointType::Prismatic => Some(|axis, limits| JointKind::Prismatic { axis, limits }),
        urdf_rs::JointType::Fixed => None,
        urdf_rs::JointType::Floating => return Err(unsupported("a floating joint")),
        urdf_rs::JointType::Planar => return Err(unsupported("a planar joint")),
        urdf_rs::JointType::Spherical => return Err(unsupported("a spherical joint")),
    };
    let kind = match movable {
        None => JointKind::Fixed,
        Some(make) => {
            let raw_axis = Vector3::from(j.axis.xyz.0);
            if !raw_axis.iter().all(|v| v.is_finite()) || raw_axis.norm() <= 1e-12 {
                return Err(outline.robot_error(RobotError::BadAxis(j.name.clone())));
            }
            // Scaled first, so that an axis of huge components does not overflow its norm.
            let axis = Unit::new_normalize(raw_axis / raw_axis.amax().max(f64::MIN_POSITIVE));
            let kind = make(axis, limits_from_urdf(&j.limit));
            if let JointKind::Continuous {
                effort, velocity, ..
            } = kind
            {
                // Checked here, before the links, as when the rig dropped these values, so
                // that a file with several faults reports the same one first.
                crate::model::robot::check_effort_velocity(&j.name, kind, effort, velocity)
                    .map_err(|e| outline.robot_error(e))?;
            }
            kind
        }
    };
    Ok(Joint {
        name: j.name.clone(),
        kind,
        parent: j.parent.link.clone(),
        child: j.child.link.clone(),
        parent_from_joint: pose_from_urdf(&j.origin),
        dynamics: j.dynamics.as_ref().map(|d| Dynamics {
            damping: d.damping,
            friction: d.friction,
        }),
        // A fixed joint does not move: its `<mimic>` means nothing and is dropped.
        mimic: match (&j.mimic, kind) {
            (_, JointKind::Fixed) | (None, _) => None,
            (Some(m), _) => Some(Mimic {
                joint: m.joint.clone(),
                multiplier: m.multiplier.unwrap_or(1.0),
                offset: m.offset.unwrap_or(0.0),
            }),
        },
    })
}

/// A `<limit>` as the rig keeps it. URDF 1.2 reads an effort or velocity not given as
/// infinite: the rig's "not given" is 0.
fn limits_from_urdf(l: &urdf_rs::JointLimit) -> Limits {
    let given = |v: f64| if v.is_infinite() && v > 0.0 { 0.0 } else { v };
    Limits {
        range: JointRange::new(l.lower, l.upper),
        effort: given(l.effort),
        velocity: given(l.velocity),
    }
}

/// URDF `origin` (xyz, then fixed-axis roll-pitch-yaw) as an isometry.
fn pose_from_urdf(p: &urdf_rs::Pose) -> Isometry3<f64> {
    crate::model::geometry::pose_from_xyz_rpy(p.xyz.0, p.rpy.0)
}

fn material_from_urdf(m: &urdf_rs::Material) -> Material {
    Material {
        name: m.name.clone(),
        rgba: m.color.as_ref().map(|c| c.rgba.0),
    }
}

fn shape_from_urdf(g: &urdf_rs::Geometry) -> Shape {
    match g {
        urdf_rs::Geometry::Box { size } => Shape::Box {
            size: Vector3::from(size.0),
        },
        urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
        urdf_rs::Geometry::Mesh { filename, scale } => Shape::Mesh {
            filename: filename.clone(),
            scale: scale.map(|s| Vector3::from(s.0)),
            loaded: None,
        },
    }
}

/// One link in the rig's types; shapes without extent ([`is_empty_shape`]) are dropped.
fn link_from_urdf(l: &urdf_rs::Link) -> Result<Link, RobotError> {
    let i = &l.inertial.inertia;
    let mass = l.inertial.mass.value;
    let inertia = Matrix3::new(
        i.ixx, i.ixy, i.ixz, //
        i.ixy, i.iyy, i.iyz, //
        i.ixz, i.iyz, i.izz,
    );
    // Checked even when the mass is zero and the inertial is dropped.
    if let Some(problem) = crate::model::robot::bad_mass_properties(mass, &inertia) {
        return Err(RobotError::BadLink {
            link: l.name.clone(),
            element: "<inertial>".to_string(),
            problem,
        });
    }
    let inertial = (mass > 0.0).then(|| Inertial {
        link_from_inertial: pose_from_urdf(&l.inertial.origin),
        mass,
        inertia,
    });
    Ok(Link {
        name: l.name.clone(),
        inertial,
        visuals: l
            .visual
            .iter()
            .filter(|v| !is_empty_shape(&v.geometry))
            .map(|v| Geometry {
                name: v.name.clone(),
                link_from_shape: pose_from_urdf(&v.origin),
                shape: shape_from_urdf(&v.geometry),
                material: v.material.as_ref().map(material_from_urdf),
            })
            .collect(),
        collisions: l
            .collision
            .iter()
            .filter(|c| !is_empty_shape(&c.geometry))
            .map(|c| Geometry {
                name: c.name.clone(),
                link_from_shape: pose_from_urdf(&c.origin),
                shape: shape_from_urdf(&c.geometry),
                material: None,
            })
            .collect(),
    })
}

/// Whether a shape is a point, with nothing to draw or to hide anything behind: a box of sides
/// 0 0 0, a sphere of radius 0, or a cylinder or capsule of radius and length 0 (upstream files
/// give such placeholders). Such a shape is dropped; any other size is checked by
/// [`Robot::new`] (a flat box or a line is refused there).
fn is_empty_shape(g: &urdf_rs::Geometry) -> bool {
    match g {
        urdf_rs::Geometry::Box { size } => size.0 == [0.0; 3],
        urdf_rs::Geometry::Sphere { radius } => *radius == 0.0,
        urdf_rs::Geometry::Cylinder { radius, length }
        | urdf_rs::Geometry::Capsule { radius, length } => *radius == 0.0 && *length == 0.0,
        urdf_rs::Geometry::Mesh { .. } => false,
    }
}

//! Writing a [`Robot`] as `urdf-rs` types ([`to_urdf`]): gimbal-safe roll-pitch-yaw, numbers
//! cleaned so that they read back (no `-0`, no subnormals), and a fixed or continuous joint's
//! `<limit>` as the reader expects it.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use crate::model::robot::{Joint, JointKind, JointRange, Link, Material, Robot, Shape};

/// URDF roll-pitch-yaw of a rotation (`R = Rz(yaw)·Ry(pitch)·Rx(roll)`), accurate to rounding
/// everywhere, including at and near pitch = ±90° (where `asin`-based formulas lose half the
/// digits). Yaw is taken first from the first column; with it removed, the rest is
/// `Ry(pitch)·Rx(roll)`, whose entries give pitch and roll by `atan2` of well-scaled numbers.
pub fn rpy_from_rotation(rotation: &UnitQuaternion<f64>) -> (f64, f64, f64) {
    let r = rotation.to_rotation_matrix().into_inner();
    let yaw = r[(1, 0)].atan2(r[(0, 0)]);
    let rest = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), -yaw).into_inner() * r;
    let pitch = (-rest[(2, 0)]).atan2(rest[(0, 0)]);
    let roll = (-rest[(1, 2)]).atan2(rest[(1, 1)]);
    (roll, pitch, yaw)
}

fn pose_to_urdf(p: &Isometry3<f64>) -> urdf_rs::Pose {
    let (roll, pitch, yaw) = rpy_from_rotation(&p.rotation);
    let t = p.translation.vector;
    urdf_rs::Pose {
        xyz: clean3(&t),
        rpy: urdf_rs::Vec3([clean(roll), clean(pitch), clean(yaw)]),
    }
}

/// Writes `-0` as `0` and a subnormal number (which the reader refuses, as it would read a
/// `1e-400`: too small to represent) as `0`, so files read cleanly.
fn clean(v: f64) -> f64 {
    if v == 0.0 || v.is_subnormal() { 0.0 } else { v }
}

fn clean3(v: &Vector3<f64>) -> urdf_rs::Vec3 {
    urdf_rs::Vec3([clean(v.x), clean(v.y), clean(v.z)])
}

fn material_to_urdf(m: &Material) -> urdf_rs::Material {
    urdf_rs::Material {
        name: m.name.clone(),
        color: m.rgba.map(|rgba| urdf_rs::Color {
            rgba: urdf_rs::Vec4(rgba.map(clean)),
        }),
        texture: None,
    }
}

fn shape_to_urdf(s: &Shape) -> urdf_rs::Geometry {
    match s {
        Shape::Box { size } => urdf_rs::Geometry::Box { size: clean3(size) },
        Shape::Cylinder { radius, length } => urdf_rs::Geometry::Cylinder {
            radius: clean(*radius),
            length: clean(*length),
        },
        Shape::Capsule { radius, length } => urdf_rs::Geometry::Capsule {
            radius: clean(*radius),
            length: clean(*length),
        },
        Shape::Sphere { radius } => urdf_rs::Geometry::Sphere {
            radius: clean(*radius),
        },
        Shape::Mesh {
            filename, scale, ..
        } => urdf_rs::Geometry::Mesh {
            filename: filename.clone(),
            scale: scale.as_ref().map(clean3),
        },
    }
}

fn link_to_urdf(l: &Link) -> urdf_rs::Link {
    let inertial = match &l.inertial {
        Some(i) => urdf_rs::Inertial {
            origin: pose_to_urdf(&i.link_from_inertial),
            mass: urdf_rs::Mass {
                value: clean(i.mass),
            },
            inertia: urdf_rs::Inertia {
                ixx: clean(i.inertia[(0, 0)]),
                ixy: clean(i.inertia[(0, 1)]),
                ixz: clean(i.inertia[(0, 2)]),
                iyy: clean(i.inertia[(1, 1)]),
                iyz: clean(i.inertia[(1, 2)]),
                izz: clean(i.inertia[(2, 2)]),
            },
        },
        None => urdf_rs::Inertial::default(),
    };
    urdf_rs::Link {
        name: l.name.clone(),
        inertial,
        visual: l
            .visuals
            .iter()
            .map(|v| urdf_rs::Visual {
                name: v.name.clone(),
                origin: pose_to_urdf(&v.link_from_shape),
                geometry: shape_to_urdf(&v.shape),
                material: v.material.as_ref().map(material_to_urdf),
            })
            .collect(),
        collision: l
            .collisions
            .iter()
            .map(|c| urdf_rs::Collision {
                name: c.name.clone(),
                origin: pose_to_urdf(&c.link_from_shape),
                geometry: shape_to_urdf(&c.shape),
            })
            .collect(),
    }
}

pub(super) fn to_urdf(robot: &Robot) -> urdf_rs::Robot {
    urdf_rs::Robot {
        name: robot.name().to_string(),
        version: None,
        links: robot.links().iter().map(link_to_urdf).collect(),
        joints: robot.joints().iter().map(joint_to_urdf).collect(),
        materials: robot.materials().iter().map(material_to_urdf).collect(),
    }
}

/// One joint as URDF. A fixed joint is written with urdf-rs's default axis (1 0 0) and limit
/// (all 0), which the reader drops; a continuous joint's `<limit>` holds only its effort and
/// velocity (urdf-rs leaves out the infinite position limits).
fn joint_to_urdf(j: &Joint) -> urdf_rs::Joint {
    let limit = |range: JointRange, effort: f64, velocity: f64| urdf_rs::JointLimit {
        lower: clean(range.lower),
        upper: clean(range.upper),
        effort: clean(effort),
        velocity: clean(velocity),
        ..Default::default()
    };
    let (joint_type, limit) = match j.kind {
        JointKind::Revolute { limits: l, .. } => (
            urdf_rs::JointType::Revolute,
            limit(l.range, l.effort, l.velocity),
        ),
        JointKind::Continuous {
            effort, velocity, ..
        } => (
            urdf_rs::JointType::Continuous,
            limit(
                JointRange::new(f64::NEG_INFINITY, f64::INFINITY),
                effort,
                velocity,
            ),
        ),
        JointKind::Prismatic { limits: l, .. } => (
            urdf_rs::JointType::Prismatic,
            limit(l.range, l.effort, l.velocity),
        ),
        JointKind::Fixed => (urdf_rs::JointType::Fixed, urdf_rs::JointLimit::default()),
    };
    urdf_rs::Joint {
        name: j.name.clone(),
        joint_type,
        origin: pose_to_urdf(&j.parent_from_joint),
        parent: urdf_rs::LinkName {
            link: j.parent.clone(),
        },
        child: urdf_rs::LinkName {
            link: j.child.clone(),
        },
        axis: match j.kind.axis() {
            Some(a) => urdf_rs::Axis {
                xyz: clean3(&a.into_inner()),
            },
            None => urdf_rs::Axis::default(),
        },
        limit,
        calibration: None,
        dynamics: j.dynamics.map(|d| urdf_rs::Dynamics {
            damping: clean(d.damping),
            friction: clean(d.friction),
        }),
        mimic: j.mimic.as_ref().map(|m| urdf_rs::Mimic {
            joint: m.joint.clone(),
            multiplier: Some(clean(m.multiplier)),
            offset: Some(clean(m.offset)),
        }),
        safety_controller: None,
    }
}

//! The URDF boundary: reading URDF files into a [`Robot`] and writing a `Robot` back as URDF.
//!
//! This is the only module that sees `urdf-rs` types. It maps URDF elements one to one onto the
//! rig's own types and rejects what the rig cannot model, naming the joint at fault:
//! floating, planar and spherical joints, `mimic` joints, zero axes, and (through
//! [`Robot::new`]) closed loops and a missing or ambiguous root.
//!
//! # Limitations
//! * `calibration` and `safety_controller` elements are dropped.
//! * Mesh geometry is kept for round trips but no stage of the rig reads mesh files.
//! * A link without `<inertial>` has no mass (urdf-rs reads it as mass 0; the rig treats a zero
//!   mass as "none given").
//! * Numbers are written with Rust's shortest round-trip formatting, so a written file reads back
//!   to the same `f64` values.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::robot::{
    Dynamics, Geometry, Inertial, Joint, JointKind, Limits, Link, Material, Robot, RobotError,
    Shape,
};

/// Why a URDF could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{source_name}: not valid URDF: {message}")]
    Parse {
        source_name: String,
        message: String,
    },
    #[error("{source_name}: joint '{joint}' is {what}, which the rig does not model")]
    Unsupported {
        source_name: String,
        joint: String,
        what: String,
    },
    #[error("{source_name}: {source}")]
    Robot {
        source_name: String,
        source: RobotError,
    },
    #[error("cannot write URDF: {0}")]
    Write(String),
}

/// Reads and validates a URDF file.
pub fn load(path: &Path) -> Result<Robot, UrdfError> {
    let text = std::fs::read_to_string(path).map_err(|source| UrdfError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(&text, &path.display().to_string())
}

/// Parses and validates URDF text; `source_name` (usually the file name) prefixes every error.
pub fn parse(text: &str, source_name: &str) -> Result<Robot, UrdfError> {
    let parsed = urdf_rs::read_from_string(text).map_err(|e| UrdfError::Parse {
        source_name: source_name.to_string(),
        message: e.to_string(),
    })?;
    from_urdf(parsed, source_name)
}

/// Writes a robot as URDF text.
pub fn to_string(robot: &Robot) -> Result<String, UrdfError> {
    let urdf = to_urdf(robot);
    let body = urdf_rs::write_to_string(&urdf).map_err(|e| UrdfError::Write(e.to_string()))?;
    Ok(format!("<?xml version=\"1.0\"?>\n{body}\n"))
}

fn from_urdf(urdf: urdf_rs::Robot, source_name: &str) -> Result<Robot, UrdfError> {
    let unsupported = |joint: &str, what: &str| UrdfError::Unsupported {
        source_name: source_name.to_string(),
        joint: joint.to_string(),
        what: what.to_string(),
    };
    let mut joints = Vec::with_capacity(urdf.joints.len());
    for j in &urdf.joints {
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            urdf_rs::JointType::Floating => return Err(unsupported(&j.name, "a floating joint")),
            urdf_rs::JointType::Planar => return Err(unsupported(&j.name, "a planar joint")),
            urdf_rs::JointType::Spherical => return Err(unsupported(&j.name, "a spherical joint")),
        };
        if let Some(m) = &j.mimic {
            return Err(unsupported(
                &j.name,
                &format!("a mimic joint (of '{}')", m.joint),
            ));
        }
        let raw_axis = Vector3::from(j.axis.xyz.0);
        let axis = if kind.is_movable() {
            if !raw_axis.iter().all(|v| v.is_finite()) || raw_axis.norm() <= 1e-12 {
                return Err(UrdfError::Robot {
                    source_name: source_name.to_string(),
                    source: RobotError::BadAxis(j.name.clone()),
                });
            }
            Unit::new_normalize(raw_axis)
        } else {
            // A fixed joint's axis means nothing; keep a valid unit vector.
            Unit::try_new(raw_axis, 1e-12).unwrap_or(Vector3::x_axis())
        };
        let limits = match kind {
            JointKind::Revolute | JointKind::Prismatic => Some(Limits {
                lower: j.limit.lower,
                upper: j.limit.upper,
                effort: j.limit.effort,
                velocity: j.limit.velocity,
            }),
            JointKind::Continuous | JointKind::Fixed => None,
        };
        joints.push(Joint {
            name: j.name.clone(),
            kind,
            parent: j.parent.link.clone(),
            child: j.child.link.clone(),
            parent_from_joint: pose_from_urdf(&j.origin),
            axis,
            limits,
            dynamics: j.dynamics.as_ref().map(|d| Dynamics {
                damping: d.damping,
                friction: d.friction,
            }),
        });
    }
    let links = urdf.links.iter().map(link_from_urdf).collect();
    let materials = urdf.materials.iter().map(material_from_urdf).collect();
    Robot::new(urdf.name, links, joints, materials).map_err(|source| UrdfError::Robot {
        source_name: source_name.to_string(),
        source,
    })
}

/// URDF `origin` (xyz, then fixed-axis roll-pitch-yaw) as an isometry.
fn pose_from_urdf(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [roll, pitch, yaw] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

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
        xyz: urdf_rs::Vec3([clean(t.x), clean(t.y), clean(t.z)]),
        rpy: urdf_rs::Vec3([clean(roll), clean(pitch), clean(yaw)]),
    }
}

/// Writes `-0` as `0`, so files read cleanly.
fn clean(v: f64) -> f64 {
    if v == 0.0 { 0.0 } else { v }
}

fn material_from_urdf(m: &urdf_rs::Material) -> Material {
    Material {
        name: m.name.clone(),
        rgba: m.color.as_ref().map(|c| c.rgba.0),
    }
}

fn material_to_urdf(m: &Material) -> urdf_rs::Material {
    urdf_rs::Material {
        name: m.name.clone(),
        color: m.rgba.map(|rgba| urdf_rs::Color {
            rgba: urdf_rs::Vec4(rgba),
        }),
        texture: None,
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
        },
    }
}

fn shape_to_urdf(s: &Shape) -> urdf_rs::Geometry {
    match s {
        Shape::Box { size } => urdf_rs::Geometry::Box {
            size: urdf_rs::Vec3([size.x, size.y, size.z]),
        },
        Shape::Cylinder { radius, length } => urdf_rs::Geometry::Cylinder {
            radius: *radius,
            length: *length,
        },
        Shape::Capsule { radius, length } => urdf_rs::Geometry::Capsule {
            radius: *radius,
            length: *length,
        },
        Shape::Sphere { radius } => urdf_rs::Geometry::Sphere { radius: *radius },
        Shape::Mesh { filename, scale } => urdf_rs::Geometry::Mesh {
            filename: filename.clone(),
            scale: scale.map(|s| urdf_rs::Vec3([s.x, s.y, s.z])),
        },
    }
}

fn link_from_urdf(l: &urdf_rs::Link) -> Link {
    let i = &l.inertial.inertia;
    let inertial = (l.inertial.mass.value > 0.0).then(|| Inertial {
        link_from_inertial: pose_from_urdf(&l.inertial.origin),
        mass: l.inertial.mass.value,
        inertia: Matrix3::new(
            i.ixx, i.ixy, i.ixz, //
            i.ixy, i.iyy, i.iyz, //
            i.ixz, i.iyz, i.izz,
        ),
    });
    Link {
        name: l.name.clone(),
        inertial,
        visuals: l
            .visual
            .iter()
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
            .map(|c| Geometry {
                name: c.name.clone(),
                link_from_shape: pose_from_urdf(&c.origin),
                shape: shape_from_urdf(&c.geometry),
                material: None,
            })
            .collect(),
    }
}

fn link_to_urdf(l: &Link) -> urdf_rs::Link {
    let inertial = match &l.inertial {
        Some(i) => urdf_rs::Inertial {
            origin: pose_to_urdf(&i.link_from_inertial),
            mass: urdf_rs::Mass { value: i.mass },
            inertia: urdf_rs::Inertia {
                ixx: i.inertia[(0, 0)],
                ixy: i.inertia[(0, 1)],
                ixz: i.inertia[(0, 2)],
                iyy: i.inertia[(1, 1)],
                iyz: i.inertia[(1, 2)],
                izz: i.inertia[(2, 2)],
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

fn to_urdf(robot: &Robot) -> urdf_rs::Robot {
    let joints = robot
        .joints()
        .iter()
        .map(|j| {
            let a = j.axis.into_inner();
            urdf_rs::Joint {
                name: j.name.clone(),
                joint_type: match j.kind {
                    JointKind::Revolute => urdf_rs::JointType::Revolute,
                    JointKind::Continuous => urdf_rs::JointType::Continuous,
                    JointKind::Prismatic => urdf_rs::JointType::Prismatic,
                    JointKind::Fixed => urdf_rs::JointType::Fixed,
                },
                origin: pose_to_urdf(&j.parent_from_joint),
                parent: urdf_rs::LinkName {
                    link: j.parent.clone(),
                },
                child: urdf_rs::LinkName {
                    link: j.child.clone(),
                },
                axis: urdf_rs::Axis {
                    xyz: urdf_rs::Vec3([clean(a.x), clean(a.y), clean(a.z)]),
                },
                limit: match j.limits {
                    Some(l) => urdf_rs::JointLimit {
                        lower: l.lower,
                        upper: l.upper,
                        effort: l.effort,
                        velocity: l.velocity,
                        ..Default::default()
                    },
                    None => urdf_rs::JointLimit::default(),
                },
                calibration: None,
                dynamics: j.dynamics.map(|d| urdf_rs::Dynamics {
                    damping: d.damping,
                    friction: d.friction,
                }),
                mimic: None,
                safety_controller: None,
            }
        })
        .collect();
    urdf_rs::Robot {
        name: robot.name().to_string(),
        version: None,
        links: robot.links().iter().map(link_to_urdf).collect(),
        joints,
        materials: robot.materials().iter().map(material_to_urdf).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_LINK: &str = r#"<robot name="t">
      <link name="a"/>
      <link name="b"><inertial><origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><mass value="1.5"/>
        <inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial>
        <visual><geometry><box size="0.1 0.2 0.3"/></geometry></visual>
        <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.02" length="0.1"/></geometry></collision>
      </link>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
        <origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 1.1"/><axis xyz="0 0 2"/>
        <limit lower="-1" upper="1" effort="5" velocity="2"/></joint>
    </robot>"#;

    #[test]
    fn reads_and_round_trips() {
        let r = parse(TWO_LINK, "two.urdf").unwrap();
        assert_eq!(r.dof(), 1);
        let j = &r.joints()[0];
        assert!((j.axis.z - 1.0).abs() < 1e-15, "axis normalised");
        assert_eq!(j.limits.unwrap().effort, 5.0);
        assert_eq!(r.links()[1].inertial.as_ref().unwrap().mass, 1.5);
        let text = to_string(&r).unwrap();
        let back = parse(&text, "back.urdf").unwrap();
        let d = back.joints()[0].parent_from_joint.inverse() * j.parent_from_joint;
        assert!(d.translation.vector.norm() < 1e-15);
        // rpy -> quaternion -> rpy is exact to rounding, not bit for bit.
        assert!(d.rotation.imag().norm() < 1e-15);
        let (a, b) = (&back.links()[1], &r.links()[1]);
        assert_eq!((&a.visuals, &a.collisions), (&b.visuals, &b.collisions));
        let (ia, ib) = (a.inertial.as_ref().unwrap(), b.inertial.as_ref().unwrap());
        assert_eq!((ia.mass, ia.inertia), (ib.mass, ib.inertia));
        let di = ia.link_from_inertial.inverse() * ib.link_from_inertial;
        assert!(di.translation.vector.norm() < 1e-15 && di.rotation.imag().norm() < 1e-15);
    }

    #[test]
    fn rpy_is_exact_near_gimbal_lock() {
        let half_pi = std::f64::consts::FRAC_PI_2;
        for (roll, pitch, yaw) in [
            (0.0, half_pi, 0.0),
            (0.3, half_pi, -1.2),
            (0.3, -half_pi, 0.7),
            (0.1, half_pi - 1e-9, 0.2),
            (-2.0, half_pi - 1e-5, 3.0),
            (1.0, -0.4, 2.5),
            (3.1, 0.0, -3.1),
        ] {
            let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
            let (r, p, y) = rpy_from_rotation(&q);
            let back = UnitQuaternion::from_euler_angles(r, p, y);
            let err = (q.inverse() * back).imag().norm() * 2.0;
            assert!(err < 1e-15, "rpy ({roll}, {pitch}, {yaw}): error {err} rad");
        }
    }

    #[test]
    fn rejects_what_it_cannot_model() {
        let floating = TWO_LINK.replace("type=\"revolute\"", "type=\"floating\"");
        let e = parse(&floating, "f.urdf").unwrap_err().to_string();
        assert!(
            e.contains("f.urdf") && e.contains("'j'") && e.contains("floating"),
            "{e}"
        );
        let planar = TWO_LINK.replace("type=\"revolute\"", "type=\"planar\"");
        assert!(
            parse(&planar, "p.urdf")
                .unwrap_err()
                .to_string()
                .contains("planar")
        );
        let mimic = TWO_LINK.replace("<axis", "<mimic joint=\"k\"/><axis");
        let e = parse(&mimic, "m.urdf").unwrap_err().to_string();
        assert!(e.contains("mimic") && e.contains("'j'"), "{e}");
        let zero = TWO_LINK.replace("0 0 2", "0 0 0");
        let e = parse(&zero, "z.urdf").unwrap_err().to_string();
        assert!(e.contains("'j'") && e.contains("axis"), "{e}");
        let no_limit = TWO_LINK.replace(
            "<limit lower=\"-1\" upper=\"1\" effort=\"5\" velocity=\"2\"/>",
            "",
        );
        let e = parse(&no_limit, "n.urdf").unwrap_err().to_string();
        assert!(
            e.starts_with("n.urdf: joint 'j' has an empty or inverted range"),
            "{e}"
        );
        let unknown = TWO_LINK.replace("<child link=\"b\"/>", "<child link=\"c\"/>");
        let e = parse(&unknown, "u.urdf").unwrap_err().to_string();
        assert!(e.contains("unknown link 'c'"), "{e}");
        assert!(
            parse("<robot", "bad.urdf")
                .unwrap_err()
                .to_string()
                .contains("bad.urdf")
        );
    }
}

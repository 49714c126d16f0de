//! The value checks of [`Robot::new`](super::Robot::new): every number of a link, joint and
//! material finite and within the ranges of [`crate::check`], inertia tensors symmetric
//! positive semi-definite, the robot's size within the rig's bounds, and the names of its links
//! and joints by the rules of [`super::names`].

use nalgebra::{Isometry3, Matrix3};

use super::error::NameKind;
use super::error::RobotError;
use super::joint::{Joint, JointKind, JointRange, Limits};
use super::link::{Link, Material, Shape};
use super::names::{MEASUREMENT_FRAME_JOINT, MEASUREMENT_FRAME_LINK, bad_name, is_reserved_name};

/// What is wrong with a number that must lie in `[lo, hi]`, in words, or `None` if it does.
/// `unit` follows each number (e.g. `" m"`); `lo_open` makes the lower bound exclusive.
fn out_of_range(v: f64, lo: f64, lo_open: bool, hi: f64, unit: &str) -> Option<String> {
    use crate::check::show;
    let ok = v.is_finite() && v <= hi && if lo_open { v > lo } else { v >= lo };
    (!ok).then(|| {
        let need = if lo_open { ">" } else { "≥" };
        format!(
            "is {}{unit}; it must be finite, {need} {} and at most {}{unit}",
            crate::check::given(v),
            show(lo),
            show(hi)
        )
    })
}

/// What is wrong with a pose (a URDF `origin`), or `None`: a finite translation within
/// [`crate::check::MAX_LENGTH_M`] of the frame's origin on each axis, and a finite unit rotation.
fn bad_pose(pose: &Isometry3<f64>) -> Option<String> {
    use crate::check::{MAX_LENGTH_M, show};
    let t = pose.translation.vector;
    for (v, axis) in t.iter().zip(["x", "y", "z"]) {
        if !crate::check::within(*v, -MAX_LENGTH_M, MAX_LENGTH_M) {
            return Some(format!(
                "xyz ({axis}) is {} m; it must be finite and at most {} m in magnitude",
                crate::check::given(*v),
                show(MAX_LENGTH_M)
            ));
        }
    }
    let q = pose.rotation.coords;
    if !q.iter().all(|v| v.is_finite()) || (q.norm() - 1.0).abs() > 1e-9 {
        return Some("rpy does not give a finite rotation".to_string());
    }
    None
}

/// What is wrong with a shape's dimensions, or `None`: every size finite, > 0 (a capsule's
/// length may be 0) and at most [`crate::check::MAX_LENGTH_M`]; a mesh scale finite and non-zero.
fn bad_shape(shape: &Shape) -> Option<String> {
    use crate::check::{MAX_LENGTH_M, show};
    let size = |v: f64, what: &str, lo_open: bool| {
        out_of_range(v, 0.0, lo_open, MAX_LENGTH_M, " m").map(|p| format!("{what} {p}"))
    };
    match shape {
        Shape::Box { size: s } => s
            .iter()
            .zip(["x", "y", "z"])
            .find_map(|(v, axis)| size(*v, &format!("<box> size ({axis})"), true)),
        Shape::Cylinder { radius, length } => size(*radius, "<cylinder> radius", true)
            .or_else(|| size(*length, "<cylinder> length", true)),
        Shape::Capsule { radius, length } => size(*radius, "<capsule> radius", true)
            .or_else(|| size(*length, "<capsule> length", false)),
        Shape::Sphere { radius } => size(*radius, "<sphere> radius", true),
        Shape::Mesh {
            filename, scale, ..
        } => {
            if filename.chars().any(char::is_control) {
                return Some("<mesh> filename contains a control character".to_string());
            }
            scale.and_then(|s| {
                s.iter().zip(["x", "y", "z"]).find_map(|(v, axis)| {
                    (!v.is_finite() || *v == 0.0 || v.abs() > MAX_SCALE).then(|| {
                        format!(
                            "<mesh> scale ({axis}) is {}; it must be finite, non-zero and at most {} in magnitude",
                            crate::check::given(*v),
                            show(MAX_SCALE)
                        )
                    })
                })
            })
        }
    }
}

/// Largest magnitude of a mesh scale factor.
pub const MAX_SCALE: f64 = 1e6;

/// What is wrong with a colour, or `None`: four finite components in `[0, 1]`.
fn bad_rgba(rgba: &[f64; 4]) -> Option<String> {
    rgba.iter().zip(["r", "g", "b", "a"]).find_map(|(v, c)| {
        (!crate::check::within(*v, 0.0, 1.0)).then(|| {
            format!(
                "<color> rgba ({c}) is {}; it must be finite and within [0, 1]",
                crate::check::given(*v)
            )
        })
    })
}

/// What is wrong with mass properties, or `None`: a finite mass in `[0, MAX_MASS_KG]`; a
/// finite, symmetric, positive semi-definite inertia tensor (eigenvalues ≥ −1e-12 × its largest
/// entry) whose principal moments are at most [`crate::check::MAX_INERTIA_KG_M2`].
pub(crate) fn bad_mass_properties(mass: f64, inertia: &Matrix3<f64>) -> Option<String> {
    use crate::check::{MAX_INERTIA_KG_M2, MAX_MASS_KG, show};
    if let Some(p) = out_of_range(mass, 0.0, false, MAX_MASS_KG, " kg") {
        return Some(format!("<mass> value {p}"));
    }
    const ENTRIES: [(usize, usize, &str); 6] = [
        (0, 0, "ixx"),
        (0, 1, "ixy"),
        (0, 2, "ixz"),
        (1, 1, "iyy"),
        (1, 2, "iyz"),
        (2, 2, "izz"),
    ];
    for (r, c, name) in ENTRIES {
        let v = inertia[(r, c)];
        if !v.is_finite() || v.abs() > MAX_INERTIA_KG_M2 {
            return Some(format!(
                "<inertia> {name} is {} kg·m²; it must be finite and at most {} kg·m² in magnitude",
                crate::check::given(v),
                show(MAX_INERTIA_KG_M2)
            ));
        }
    }
    let scale = inertia.amax();
    if (inertia - inertia.transpose()).amax() > 1e-12 * scale {
        return Some("<inertia> is not symmetric".to_string());
    }
    let eigen = inertia.symmetric_eigen().eigenvalues;
    let (low, high) = (eigen.min(), eigen.max());
    if low < -1e-12 * scale {
        return Some(format!(
            "<inertia> is not positive semi-definite: its principal moments are {}, {} and {} kg·m² (none may be negative)",
            show(eigen[0]),
            show(eigen[1]),
            show(eigen[2])
        ));
    }
    if high > MAX_INERTIA_KG_M2 {
        return Some(format!(
            "<inertia> has a principal moment of {} kg·m²; the rig allows at most {} kg·m²",
            show(high),
            show(MAX_INERTIA_KG_M2)
        ));
    }
    None
}

pub(super) fn check_link(link: &Link) -> Result<(), RobotError> {
    let bad = |element: String, problem: String| RobotError::BadLink {
        link: link.name.clone(),
        element,
        problem,
    };
    if let Some(i) = &link.inertial {
        if let Some(p) = bad_pose(&i.link_from_inertial) {
            return Err(bad("<inertial> <origin>".into(), p));
        }
        if let Some(p) = bad_mass_properties(i.mass, &i.inertia) {
            return Err(bad("<inertial>".into(), p));
        }
    }
    for (kind, list) in [("visual", &link.visuals), ("collision", &link.collisions)] {
        for (n, g) in list.iter().enumerate() {
            let element = match &g.name {
                Some(name) => format!("{kind} {} ('{name}')", n + 1),
                None => format!("{kind} {}", n + 1),
            };
            if let Some(p) = bad_pose(&g.link_from_shape) {
                return Err(bad(format!("{element} <origin>"), p));
            }
            if let Some(p) = bad_shape(&g.shape) {
                return Err(bad(element, p));
            }
            if let Some(name) = &g.name
                && name.chars().any(char::is_control)
            {
                return Err(bad(element, "has a name with a control character".into()));
            }
            if let Some(m) = &g.material {
                if m.name.chars().any(char::is_control) {
                    return Err(bad(
                        element,
                        "has a material name with a control character".into(),
                    ));
                }
                if let Some(p) = m.rgba.as_ref().and_then(bad_rgba) {
                    return Err(bad(format!("{element} <material> '{}'", m.name), p));
                }
            }
        }
    }
    Ok(())
}

/// Checks a joint's `<limit>` effort and velocity: finite, ≥ 0 (0: not given) and at most
/// [`crate::check::MAX_JOINT_DYNAMICS`].
pub(crate) fn check_effort_velocity(
    joint: &str,
    kind: JointKind,
    effort: f64,
    velocity: f64,
) -> Result<(), RobotError> {
    let (effort_unit, speed_unit) = match kind {
        JointKind::Prismatic { .. } => (" N", " m/s"),
        _ => (" N·m", " rad/s"),
    };
    for (v, name, unit) in [
        (effort, "effort", effort_unit),
        (velocity, "velocity", speed_unit),
    ] {
        if let Some(problem) = out_of_range(v, 0.0, false, crate::check::MAX_JOINT_DYNAMICS, unit) {
            return Err(RobotError::BadJoint {
                joint: joint.to_string(),
                element: format!("<limit> {name}"),
                problem,
            });
        }
    }
    Ok(())
}

/// Checks the limits of a revolute or prismatic joint: finite, within the rig's bound for its
/// type, `lower < upper`, and the effort and velocity.
fn check_limits(joint: &Joint, limits: &Limits) -> Result<(), RobotError> {
    use crate::check::{MAX_PRISMATIC_LIMIT_M, MAX_REVOLUTE_LIMIT_RAD};
    let (limit, unit) = match joint.kind {
        JointKind::Prismatic { .. } => (MAX_PRISMATIC_LIMIT_M, " m"),
        _ => (MAX_REVOLUTE_LIMIT_RAD, " rad"),
    };
    let JointRange { lower, upper } = limits.range;
    for (v, name) in [(lower, "lower"), (upper, "upper")] {
        if let Some(mut problem) = out_of_range(v, -limit, false, limit, unit) {
            if !matches!(joint.kind, JointKind::Prismatic { .. }) && v.abs() > limit {
                problem.push_str(
                    " (two turns each way): a joint that turns without end is continuous",
                );
            }
            return Err(RobotError::BadJoint {
                joint: joint.name.clone(),
                element: format!("<limit> {name}"),
                problem,
            });
        }
    }
    if lower >= upper {
        return Err(RobotError::BadLimits {
            joint: joint.name.clone(),
            lower,
            upper,
        });
    }
    check_effort_velocity(&joint.name, joint.kind, limits.effort, limits.velocity)
}

pub(super) fn check_joint(joint: &Joint) -> Result<(), RobotError> {
    let bad = |element: &str, problem: String| RobotError::BadJoint {
        joint: joint.name.clone(),
        element: element.to_string(),
        problem,
    };
    if let Some(axis) = joint.kind.axis() {
        let axis = axis.into_inner();
        if !axis.iter().all(|v| v.is_finite()) || (axis.norm() - 1.0).abs() > 1e-9 {
            return Err(RobotError::BadAxis(joint.name.clone()));
        }
    }
    if let Some(p) = bad_pose(&joint.parent_from_joint) {
        return Err(bad("<origin>", p));
    }
    match &joint.kind {
        JointKind::Revolute { limits, .. } | JointKind::Prismatic { limits, .. } => {
            check_limits(joint, limits)?;
        }
        JointKind::Continuous {
            effort, velocity, ..
        } => check_effort_velocity(&joint.name, joint.kind, *effort, *velocity)?,
        JointKind::Fixed => {}
    }
    if let Some(d) = joint.dynamics {
        for (v, name) in [(d.damping, "damping"), (d.friction, "friction")] {
            if let Some(p) = out_of_range(v, 0.0, false, crate::check::MAX_JOINT_DYNAMICS, "") {
                return Err(bad(&format!("<dynamics> {name}"), p));
            }
        }
    }
    Ok(())
}

/// Every `<mimic>` follows another movable joint of the robot, with a finite multiplier of at
/// most [`MAX_MIMIC_MULTIPLIER`] in magnitude and an offset within the bound of the joint's
/// limits.
pub(super) fn check_mimics(joints: &[Joint]) -> Result<(), RobotError> {
    use crate::check::{MAX_PRISMATIC_LIMIT_M, MAX_REVOLUTE_LIMIT_RAD};
    for joint in joints {
        let Some(m) = &joint.mimic else { continue };
        let bad = |problem: String| RobotError::BadMimic {
            joint: joint.name.clone(),
            problem,
        };
        let leader = joints.iter().find(|j| j.name == m.joint);
        if m.joint == joint.name || leader.is_none_or(|l| l.kind.axis().is_none()) {
            return Err(bad(format!(
                "names joint '{}', which is not another movable joint of the robot: name the joint it follows, or delete <mimic>",
                m.joint
            )));
        }
        let (limit, unit) = match joint.kind {
            JointKind::Prismatic { .. } => (MAX_PRISMATIC_LIMIT_M, " m"),
            _ => (MAX_REVOLUTE_LIMIT_RAD, " rad"),
        };
        let problem = out_of_range(
            m.multiplier,
            -MAX_MIMIC_MULTIPLIER,
            false,
            MAX_MIMIC_MULTIPLIER,
            "",
        )
        .map(|p| format!("multiplier {p}"))
        .or_else(|| {
            out_of_range(m.offset, -limit, false, limit, unit).map(|p| format!("offset {p}"))
        });
        if let Some(p) = problem {
            return Err(bad(p));
        }
    }
    Ok(())
}

/// The largest `<mimic multiplier>` magnitude the rig reads.
pub const MAX_MIMIC_MULTIPLIER: f64 = 1e3;

/// The robot is not empty, within [`crate::check::MAX_LINKS`] links (not counting the
/// measurement-frame link the rig adds) and [`crate::check::MAX_MOVABLE_JOINTS`] movable
/// joints, and its name has no control character.
pub(super) fn check_sizes(name: &str, links: &[Link], joints: &[Joint]) -> Result<(), RobotError> {
    if links.is_empty() {
        return Err(RobotError::NoLinks);
    }
    // The measurement-frame link the rig adds does not count against the limit.
    let added = links.iter().any(|l| l.name == MEASUREMENT_FRAME_LINK) as usize;
    if links.len() - added > crate::check::MAX_LINKS {
        return Err(RobotError::TooManyLinks {
            count: links.len() - added,
            max: crate::check::MAX_LINKS,
        });
    }
    let movable_count = joints.iter().filter(|j| j.kind.is_movable()).count();
    if movable_count > crate::check::MAX_MOVABLE_JOINTS {
        return Err(RobotError::TooManyMovableJoints {
            count: movable_count,
            max: crate::check::MAX_MOVABLE_JOINTS,
        });
    }
    if name.chars().any(char::is_control) {
        return Err(RobotError::BadRobotName(
            "contains a control character".into(),
        ));
    }
    Ok(())
}

/// The top-level materials have names without control characters and valid colours.
pub(super) fn check_materials(materials: &[Material]) -> Result<(), RobotError> {
    for m in materials {
        if m.name.chars().any(char::is_control) {
            return Err(RobotError::BadMaterial {
                material: m.name.clone(),
                problem: "its name contains a control character".into(),
            });
        }
        if let Some(problem) = m.rgba.as_ref().and_then(bad_rgba) {
            return Err(RobotError::BadMaterial {
                material: m.name.clone(),
                problem,
            });
        }
    }
    Ok(())
}

/// The reserved names appear only as the rig's own measurement frame: an empty root link
/// [`MEASUREMENT_FRAME_LINK`] whose one joint is the fixed joint [`MEASUREMENT_FRAME_JOINT`]
/// (as [`Robot::in_measurement_frame`](super::Robot::in_measurement_frame) builds it and the
/// rig writes it in `*_true.urdf`).
pub(super) fn check_measurement_frame(
    links: &[Link],
    joints: &[Joint],
    root: usize,
    joint_links: &[(usize, usize)],
) -> Result<(), RobotError> {
    let reserved = |kind, name: &str| RobotError::ReservedFrameName {
        kind,
        name: name.to_string(),
    };
    for (i, link) in links.iter().enumerate() {
        if link.name == MEASUREMENT_FRAME_JOINT {
            return Err(reserved(NameKind::Link, &link.name));
        }
        if link.name == MEASUREMENT_FRAME_LINK {
            let children: Vec<usize> = (0..joints.len())
                .filter(|&j| joint_links[j].0 == i)
                .collect();
            let is_mount = |j: usize| {
                joints[j].name == MEASUREMENT_FRAME_JOINT && joints[j].kind == JointKind::Fixed
            };
            let empty =
                link.inertial.is_none() && link.visuals.is_empty() && link.collisions.is_empty();
            if i != root || !empty || children.len() != 1 || !is_mount(children[0]) {
                return Err(reserved(NameKind::Link, &link.name));
            }
        }
    }
    for (j, joint) in joints.iter().enumerate() {
        let parent = &links[joint_links[j].0].name;
        if joint.name == MEASUREMENT_FRAME_LINK
            || (joint.name == MEASUREMENT_FRAME_JOINT
                && (parent != MEASUREMENT_FRAME_LINK || joint.kind != JointKind::Fixed))
        {
            return Err(reserved(NameKind::Joint, &joint.name));
        }
    }
    Ok(())
}

/// Every link and joint name is non-empty and well formed ([`bad_name`]), and no joint takes a
/// column name of the measurement file.
pub(super) fn check_names(links: &[Link], joints: &[Joint]) -> Result<(), RobotError> {
    for (kind, names) in [
        (
            NameKind::Link,
            links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(),
        ),
        (
            NameKind::Joint,
            joints.iter().map(|j| j.name.as_str()).collect(),
        ),
    ] {
        for (i, n) in names.iter().enumerate() {
            if n.is_empty() {
                return Err(RobotError::EmptyName {
                    kind,
                    number: i + 1,
                });
            }
            if let Some(problem) = bad_name(n) {
                return Err(RobotError::BadName {
                    kind,
                    name: n.to_string(),
                    problem,
                });
            }
        }
    }
    for joint in joints {
        if is_reserved_name(&joint.name) {
            return Err(RobotError::ReservedJointName(joint.name.clone()));
        }
    }
    Ok(())
}

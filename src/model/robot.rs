//! The robot as a kinematic tree: links, joints, their geometry and mass, in the rig's own types.
//!
//! This module owns the [`Robot`] type that every other stage reads: the URDF loader
//! ([`crate::model::urdf`]) builds it, the perturbation ([`crate::truth::perturb`]) derives a "true" robot from
//! it, the CPC conversion ([`crate::model::cpc`]) turns it into the identifier's model, and the physics
//! and camera stages will take mass and collision shapes from it.
//!
//! A `Robot` is validated once, in [`Robot::new`]: a single root link, every link reached from it
//! by exactly one chain of joints (no closed loops), unique names, unit joint axes and ordered
//! limits; at most [`crate::check::MAX_LINKS`] links and [`crate::check::MAX_MOVABLE_JOINTS`]
//! movable joints; every number finite and within the ranges of [`crate::check`] (origins,
//! shape sizes, limits, efforts, velocities, damping, friction, masses, colours), every
//! inertia tensor symmetric positive semi-definite, and every link within
//! [`crate::check::MAX_LENGTH_M`] of the root at any configuration (the lengths of the joint
//! origins and the prismatic ranges along its chain add up to at most that). Names are non-empty, without whitespace at
//! their ends, control characters, `,` `"` `=` or a leading `#` (they become fields of the
//! measurement file and `--q NAME=VALUE` arguments); no joint, movable or fixed, may take a
//! name of the measurement file's own columns ([`crate::measure::measurement::is_reserved_name`]), and
//! the names [`MEASUREMENT_FRAME_LINK`] and [`MEASUREMENT_FRAME_JOINT`] are kept for the frame
//! the rig adds ([`Robot::in_measurement_frame`]). Nothing downstream re-checks these, except
//! that [`Robot::set_joint_frame`] trusts its caller.
//!
//! Conventions (those of URDF): a joint's `parent_from_joint` maps joint-frame coordinates to the
//! parent link's frame; its motion is a rotation about (revolute, continuous) or a translation
//! along (prismatic) the `axis` its [`JointKind`] holds, given in the joint frame (a fixed joint
//! has no axis); the child link's frame is the joint frame after that motion. Ranges of joint
//! values are [`JointRange`]s. Configurations are slices of joint values, one per *movable* joint, in the
//! order of [`Robot::movable_joints`] (parents before children), in metres or radians.

use std::collections::HashMap;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

/// The values a joint may take, in joint units (m or rad), `lower` to `upper` inclusive.
///
/// [`Robot::new`] requires `lower < upper` of every revolute and prismatic joint's limits; a
/// continuous joint's range is ±π and a fixed joint's is the single value 0 (see
/// [`Joint::range`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct JointRange {
    pub lower: f64,
    pub upper: f64,
}

impl JointRange {
    pub const fn new(lower: f64, upper: f64) -> JointRange {
        JointRange { lower, upper }
    }

    /// `upper − lower`.
    pub fn span(self) -> f64 {
        self.upper - self.lower
    }

    /// The midpoint, `(lower + upper) / 2`.
    pub fn mid(self) -> f64 {
        0.5 * (self.lower + self.upper)
    }

    /// Whether `v` lies in the range, ends included (false for NaN).
    pub fn contains(self, v: f64) -> bool {
        self.lower <= v && v <= self.upper
    }

    /// `v` clamped into the range (as [`f64::clamp`], which panics unless `lower ≤ upper`).
    pub fn clamp(self, v: f64) -> f64 {
        v.clamp(self.lower, self.upper)
    }
}

/// The URDF `<limit>` of a revolute or prismatic joint, in joint units (m or rad; N or N·m;
/// m/s or rad/s). An effort or velocity of 0 means "not given".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub range: JointRange,
    pub effort: f64,
    pub velocity: f64,
}

/// The type of a joint, with what that type has: the axis of a movable joint (a unit vector in
/// the joint frame), the limits of a revolute or prismatic one, the effort and velocity of a
/// continuous one (its `<limit>` without position limits; 0 means "not given"). A fixed joint
/// has none of these. Floating, planar and spherical joints are not modelled. (As openrr/k's
/// `JointType` carries the axis in its movable variants.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// Rotation about the axis, within limits.
    Revolute {
        axis: Unit<Vector3<f64>>,
        limits: Limits,
    },
    /// Rotation about the axis, without limits.
    Continuous {
        axis: Unit<Vector3<f64>>,
        effort: f64,
        velocity: f64,
    },
    /// Translation along the axis, within limits.
    Prismatic {
        axis: Unit<Vector3<f64>>,
        limits: Limits,
    },
    /// No motion.
    Fixed,
}

impl JointKind {
    /// Whether the joint has a degree of freedom.
    pub fn is_movable(self) -> bool {
        !matches!(self, JointKind::Fixed)
    }

    /// Whether the joint rotates (revolute or continuous).
    pub fn is_rotary(self) -> bool {
        matches!(
            self,
            JointKind::Revolute { .. } | JointKind::Continuous { .. }
        )
    }

    /// The URDF spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Revolute { .. } => "revolute",
            JointKind::Continuous { .. } => "continuous",
            JointKind::Prismatic { .. } => "prismatic",
            JointKind::Fixed => "fixed",
        }
    }

    /// The unit axis of the motion, in the joint frame; `None` for a fixed joint.
    pub fn axis(self) -> Option<Unit<Vector3<f64>>> {
        match self {
            JointKind::Revolute { axis, .. }
            | JointKind::Continuous { axis, .. }
            | JointKind::Prismatic { axis, .. } => Some(axis),
            JointKind::Fixed => None,
        }
    }

    /// The limits of a revolute or prismatic joint; `None` for a continuous or fixed one.
    pub fn limits(self) -> Option<Limits> {
        match self {
            JointKind::Revolute { limits, .. } | JointKind::Prismatic { limits, .. } => {
                Some(limits)
            }
            JointKind::Continuous { .. } | JointKind::Fixed => None,
        }
    }

    /// Replaces the axis of a movable joint; a fixed joint has none and is left as it is.
    pub fn set_axis(&mut self, new_axis: Unit<Vector3<f64>>) {
        match self {
            JointKind::Revolute { axis, .. }
            | JointKind::Continuous { axis, .. }
            | JointKind::Prismatic { axis, .. } => *axis = new_axis,
            JointKind::Fixed => {}
        }
    }
}

impl std::fmt::Display for JointKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Joint `dynamics` from the URDF (viscous damping and Coulomb friction), kept for the physics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics {
    pub damping: f64,
    pub friction: f64,
}

/// One joint of the tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    /// Its type, axis and limits.
    pub kind: JointKind,
    /// Name of the parent link.
    pub parent: String,
    /// Name of the child link.
    pub child: String,
    /// The URDF `origin`: parent link frame from joint frame.
    pub parent_from_joint: Isometry3<f64>,
    pub dynamics: Option<Dynamics>,
}

impl Joint {
    /// The motion of the joint at value `q`: child link frame seen from the joint frame.
    pub fn joint_from_child(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Revolute { axis, .. } | JointKind::Continuous { axis, .. } => {
                Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(&axis, q),
                )
            }
            JointKind::Prismatic { axis, .. } => Isometry3::from_parts(
                Translation3::from(axis.into_inner() * q),
                UnitQuaternion::identity(),
            ),
            JointKind::Fixed => Isometry3::identity(),
        }
    }

    /// The range a user may command: the limits, ±π for a continuous joint, 0 to 0 for a
    /// fixed one.
    pub fn range(&self) -> JointRange {
        match self.kind {
            JointKind::Revolute { limits, .. } | JointKind::Prismatic { limits, .. } => {
                limits.range
            }
            JointKind::Continuous { .. } => {
                JointRange::new(-std::f64::consts::PI, std::f64::consts::PI)
            }
            JointKind::Fixed => JointRange::new(0.0, 0.0),
        }
    }
}

/// Mass properties of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertial {
    /// Link frame from the inertial frame (whose origin is the centre of mass).
    pub link_from_inertial: Isometry3<f64>,
    /// kg.
    pub mass: f64,
    /// Inertia tensor about the centre of mass, in the inertial frame, kg·m².
    pub inertia: Matrix3<f64>,
}

/// A primitive shape of a link's visual or collision geometry (metres).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Full edge lengths along x, y, z.
    Box {
        size: Vector3<f64>,
    },
    /// Along the shape frame's z axis.
    Cylinder {
        radius: f64,
        length: f64,
    },
    /// Along the shape frame's z axis; `length` excludes the caps.
    Capsule {
        radius: f64,
        length: f64,
    },
    Sphere {
        radius: f64,
    },
    /// A mesh file, kept so that it survives a round trip; no stage reads meshes.
    Mesh {
        filename: String,
        scale: Option<Vector3<f64>>,
    },
}

/// A named material (colour as RGBA in 0..1), kept for visual round trips.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    pub name: String,
    pub rgba: Option<[f64; 4]>,
}

/// A visual or collision element of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    pub name: Option<String>,
    /// Link frame from the shape frame.
    pub link_from_shape: Isometry3<f64>,
    pub shape: Shape,
    pub material: Option<Material>,
}

/// One link (rigid body) of the tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub name: String,
    /// `None` when the URDF gives no mass.
    pub inertial: Option<Inertial>,
    pub visuals: Vec<Geometry>,
    pub collisions: Vec<Geometry>,
}

/// Whether a name belongs to a link or a joint (for messages).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NameKind {
    Link,
    Joint,
}

impl std::fmt::Display for NameKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NameKind::Link => "link",
            NameKind::Joint => "joint",
        })
    }
}

/// The link or joint an error is about, so that a reader (the URDF loader) can point at its
/// element: its kind, its name and which element of that name (0 for the first, 1 for the
/// second, ...) is at fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Culprit<'a> {
    pub kind: NameKind,
    pub name: &'a str,
    pub occurrence: usize,
}

/// Name of the root link that [`Robot::in_measurement_frame`] adds; reserved.
pub const MEASUREMENT_FRAME_LINK: &str = "measurement_frame";
/// Name of the fixed joint that [`Robot::in_measurement_frame`] adds; reserved.
pub const MEASUREMENT_FRAME_JOINT: &str = "measurement_frame_mount";

/// Characters a link or joint name may not contain: the measurement file's separator and
/// quote, and the `=` of `--q NAME=VALUE`.
const NAME_FORBIDDEN: [char; 3] = [',', '"', '='];

/// Why a set of links and joints is not a robot the rig can use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobotError {
    #[error("the robot has no links")]
    NoLinks,
    #[error("the robot has {count} links; the rig handles at most {max}")]
    TooManyLinks { count: usize, max: usize },
    #[error("the robot has {count} movable joints; the rig handles at most {max}")]
    TooManyMovableJoints { count: usize, max: usize },
    #[error("{kind} number {number} has an empty name")]
    EmptyName { kind: NameKind, number: usize },
    #[error("{kind} name '{name}' {problem}")]
    BadName {
        kind: NameKind,
        name: String,
        problem: String,
    },
    #[error(
        "joint name '{0}' is a column name of the measurement file (or its 'test' group), so the file could not tell the two apart: rename the joint"
    )]
    ReservedJointName(String),
    #[error(
        "{kind} name '{name}' is reserved for the measurement frame the rig adds ('{MEASUREMENT_FRAME_LINK}' may only be an empty root link whose one joint is the fixed joint '{MEASUREMENT_FRAME_JOINT}'): rename the {kind}"
    )]
    ReservedFrameName { kind: NameKind, name: String },
    #[error("the robot's name {0}")]
    BadRobotName(String),
    #[error("link name '{0}' is used twice")]
    DuplicateLink(String),
    #[error("joint name '{0}' is used twice")]
    DuplicateJoint(String),
    #[error("joint '{joint}' refers to unknown link '{link}'")]
    UnknownLink { joint: String, link: String },
    #[error("joint '{joint}' has link '{link}' as both parent and child")]
    SelfLoop { joint: String, link: String },
    #[error(
        "joint '{joint}' closes a loop: link '{link}' is already the child of joint '{other}' (closed chains are not supported)"
    )]
    ClosedLoop {
        joint: String,
        link: String,
        other: String,
    },
    #[error("no root link: every link is the child of a joint; joints {0} form a loop")]
    NoRoot(String),
    #[error(
        "ambiguous root: links {0} are not the child of any joint (the tree must be connected)"
    )]
    SeveralRoots(String),
    #[error("joints {0} form a loop unreachable from the root")]
    Unreachable(String),
    #[error("joint '{0}' has a zero or non-finite axis")]
    BadAxis(String),
    #[error(
        "joint '{joint}' has an empty or inverted range (lower limit {}, upper limit {}): a revolute or prismatic joint needs <limit> with lower < upper; make a joint that cannot move fixed",
        crate::check::given(*.lower),
        crate::check::given(*.upper)
    )]
    BadLimits {
        joint: String,
        lower: f64,
        upper: f64,
    },
    /// A value of a joint out of range: `element` names the element and attribute (e.g.
    /// `<limit> velocity`), `problem` says what is wrong (e.g. `is NaN; it must be ...`).
    #[error("joint '{joint}': {element} {problem}")]
    BadJoint {
        joint: String,
        element: String,
        problem: String,
    },
    /// A value of a link out of range: `element` names the element (e.g. `collision 1` or
    /// `<inertial>`), `problem` the attribute and what is wrong with it (e.g.
    /// `<cylinder> radius is -0.04 m; ...`).
    #[error("link '{link}': {element} {problem}")]
    BadLink {
        link: String,
        element: String,
        problem: String,
    },
    #[error("material '{material}': {problem}")]
    BadMaterial { material: String, problem: String },
    #[error(
        "joint '{joint}' puts link '{link}' up to {} m from the root link '{root}' (the joint origins and prismatic ranges along its chain add up to that); the rig allows at most {} m",
        crate::check::show(*.reach_m),
        crate::check::show(crate::check::MAX_LENGTH_M)
    )]
    TooFar {
        joint: String,
        link: String,
        root: String,
        reach_m: f64,
    },
}

impl RobotError {
    /// The link or joint the error is about, if it is about one.
    pub fn culprit(&self) -> Option<Culprit<'_>> {
        use RobotError as E;
        fn first(kind: NameKind, name: &str) -> Culprit<'_> {
            Culprit {
                kind,
                name,
                occurrence: 0,
            }
        }
        Some(match self {
            E::BadName { kind, name, .. } | E::ReservedFrameName { kind, name } => {
                first(*kind, name)
            }
            E::DuplicateLink(name) => Culprit {
                kind: NameKind::Link,
                name,
                occurrence: 1,
            },
            E::DuplicateJoint(name) => Culprit {
                kind: NameKind::Joint,
                name,
                occurrence: 1,
            },
            E::ReservedJointName(joint)
            | E::UnknownLink { joint, .. }
            | E::SelfLoop { joint, .. }
            | E::ClosedLoop { joint, .. }
            | E::BadAxis(joint)
            | E::BadLimits { joint, .. }
            | E::BadJoint { joint, .. }
            | E::TooFar { joint, .. } => first(NameKind::Joint, joint),
            E::BadLink { link, .. } => first(NameKind::Link, link),
            _ => return None,
        })
    }
}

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
        Shape::Mesh { filename, scale } => {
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

/// A joint move smaller than this (rad or m) leaves the joint's approach direction unchanged.
pub const MOVE_THRESHOLD: f64 = 1e-12;

/// After a move from `from` to `to`: per movable joint, `approach` becomes the sign of the
/// move (−1 or +1) where the joint moved by more than [`MOVE_THRESHOLD`], and stays as it was
/// elsewhere. The approach of a joint is the sign of the last move that changed it.
pub fn track_approach(approach: &mut [f64], from: &[f64], to: &[f64]) {
    for ((a, f), t) in approach.iter_mut().zip(from).zip(to) {
        let delta = t - f;
        if delta.abs() > MOVE_THRESHOLD {
            *a = delta.signum();
        }
    }
}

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

/// What is wrong with a name, or `None`: names are non-empty, have no whitespace at either end
/// and no control characters (the measurement file trims its fields), and none of `,` `"` `=`.
fn bad_name(name: &str) -> Option<String> {
    if name.trim() != name {
        return Some("has whitespace at its start or end".to_string());
    }
    if name.chars().any(char::is_control) {
        return Some("contains a control character".to_string());
    }
    if name.starts_with('#') {
        return Some("starts with '#', which starts a comment in the measurement file".to_string());
    }
    NAME_FORBIDDEN
        .iter()
        .find(|c| name.contains(**c))
        .map(|c| format!("contains '{c}', which the measurement file and --q use as a separator"))
}

/// The reserved names appear only as the rig's own measurement frame: an empty root link
/// [`MEASUREMENT_FRAME_LINK`] whose one joint is the fixed joint [`MEASUREMENT_FRAME_JOINT`]
/// (as [`Robot::in_measurement_frame`] builds it and the rig writes it in `*_true.urdf`).
fn check_measurement_frame(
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

fn check_link(link: &Link) -> Result<(), RobotError> {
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
        if let Some(problem) = out_of_range(v, -limit, false, limit, unit) {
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

fn check_joint(joint: &Joint) -> Result<(), RobotError> {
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

/// The robot is not empty, within [`crate::check::MAX_LINKS`] links (not counting the
/// measurement-frame link the rig adds) and [`crate::check::MAX_MOVABLE_JOINTS`] movable
/// joints, and its name has no control character.
fn check_sizes(name: &str, links: &[Link], joints: &[Joint]) -> Result<(), RobotError> {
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

/// Every link and joint name is non-empty and well formed ([`bad_name`]), and no joint takes a
/// column name of the measurement file.
fn check_names(links: &[Link], joints: &[Joint]) -> Result<(), RobotError> {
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
        if crate::measure::measurement::is_reserved_name(&joint.name) {
            return Err(RobotError::ReservedJointName(joint.name.clone()));
        }
    }
    Ok(())
}

/// The top-level materials have names without control characters and valid colours.
fn check_materials(materials: &[Material]) -> Result<(), RobotError> {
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

/// The links and joints of a robot being built, joined into a tree by [`Tree::connect`].
struct Tree<'a> {
    links: &'a [Link],
    joints: &'a [Joint],
    /// Per link: the joint whose child it is (`None` for the root).
    parent_joint: Vec<Option<usize>>,
    /// Per joint: parent and child link indices.
    joint_links: Vec<(usize, usize)>,
}

/// The configuration order and the chains of the movable joints (see the fields of [`Robot`]).
struct MovableChains {
    movable: Vec<usize>,
    movable_index: Vec<Option<usize>>,
    link_last_movable: Vec<Option<usize>>,
    movable_parent: Vec<Option<usize>>,
}

impl<'a> Tree<'a> {
    /// Links every joint to its parent and child link by name, joint by joint in declaration
    /// order, checking each joint's values as it goes: unique link and joint names, known
    /// links, no joint from a link to itself, at most one parent joint per link.
    fn connect(links: &'a [Link], joints: &'a [Joint]) -> Result<Tree<'a>, RobotError> {
        let mut link_index = HashMap::new();
        for (i, link) in links.iter().enumerate() {
            if link_index.insert(link.name.clone(), i).is_some() {
                return Err(RobotError::DuplicateLink(link.name.clone()));
            }
        }
        let mut joint_names = HashMap::new();
        let mut parent_joint: Vec<Option<usize>> = vec![None; links.len()];
        let mut joint_links = Vec::with_capacity(joints.len());
        for (j, joint) in joints.iter().enumerate() {
            if joint_names.insert(joint.name.clone(), j).is_some() {
                return Err(RobotError::DuplicateJoint(joint.name.clone()));
            }
            let find = |link: &str| {
                link_index
                    .get(link)
                    .copied()
                    .ok_or_else(|| RobotError::UnknownLink {
                        joint: joint.name.clone(),
                        link: link.to_string(),
                    })
            };
            let parent = find(&joint.parent)?;
            let child = find(&joint.child)?;
            if parent == child {
                return Err(RobotError::SelfLoop {
                    joint: joint.name.clone(),
                    link: joint.child.clone(),
                });
            }
            if let Some(other) = parent_joint[child] {
                return Err(RobotError::ClosedLoop {
                    joint: joint.name.clone(),
                    link: joint.child.clone(),
                    other: joints[other].name.clone(),
                });
            }
            parent_joint[child] = Some(j);
            joint_links.push((parent, child));
            check_joint(joint)?;
        }
        Ok(Tree {
            links,
            joints,
            parent_joint,
            joint_links,
        })
    }

    /// The one link that is the child of no joint; without one, an error naming the joints of
    /// the loop found by walking up from the first link.
    fn root(&self) -> Result<usize, RobotError> {
        let (links, joints) = (self.links, self.joints);
        let roots: Vec<usize> = (0..links.len())
            .filter(|&i| self.parent_joint[i].is_none())
            .collect();
        match roots.as_slice() {
            [] => {
                // Walk up from any link until a link repeats: the joints walked form a loop.
                let mut seen = vec![false; links.len()];
                let mut link = 0;
                let mut walked = Vec::new();
                while !seen[link] {
                    seen[link] = true;
                    // This arm is reached only when no link lacks a parent joint (`roots` is
                    // empty), so every link has one.
                    let j = self.parent_joint[link].expect("every link has a parent joint");
                    walked.push((link, j));
                    link = self.joint_links[j].0;
                }
                let start = walked.iter().position(|&(l, _)| l == link).unwrap_or(0);
                let names: Vec<String> = walked[start..]
                    .iter()
                    .rev()
                    .map(|&(_, j)| format!("'{}'", joints[j].name))
                    .collect();
                Err(RobotError::NoRoot(names.join(", ")))
            }
            [r] => Ok(*r),
            many => Err(RobotError::SeveralRoots(
                many.iter()
                    .map(|&i| format!("'{}'", links[i].name))
                    .collect::<Vec<_>>()
                    .join(", "),
            )),
        }
    }

    /// All joints, parents before children (depth first from `root`, in declaration order);
    /// an error naming the joints not reached (a loop apart from the root's tree).
    fn depth_first(&self, root: usize) -> Result<Vec<usize>, RobotError> {
        let joints = self.joints;
        // Children of each link, in declaration order.
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); self.links.len()];
        for (j, &(p, _)) in self.joint_links.iter().enumerate() {
            children[p].push(j);
        }
        let mut joint_order = Vec::with_capacity(joints.len());
        let mut stack: Vec<usize> = children[root].iter().rev().copied().collect();
        while let Some(j) = stack.pop() {
            joint_order.push(j);
            let child = self.joint_links[j].1;
            stack.extend(children[child].iter().rev().copied());
        }
        if joint_order.len() != joints.len() {
            let mut seen = vec![false; joints.len()];
            for &j in &joint_order {
                seen[j] = true;
            }
            let lost: Vec<String> = (0..joints.len())
                .filter(|&j| !seen[j])
                .map(|j| format!("'{}'", joints[j].name))
                .collect();
            return Err(RobotError::Unreachable(lost.join(", ")));
        }
        Ok(joint_order)
    }

    /// Every link within [`crate::check::MAX_LENGTH_M`] of the root at any configuration, so
    /// that no point of the robot (or measured on it) leaves the range the rig reads.
    fn check_reach(&self, joint_order: &[usize], root: usize) -> Result<(), RobotError> {
        let links = self.links;
        let mut reach = vec![0.0_f64; links.len()];
        for &j in joint_order {
            let joint = &self.joints[j];
            let (p, c) = self.joint_links[j];
            let travel = match joint.kind {
                JointKind::Prismatic { limits, .. } => {
                    limits.range.lower.abs().max(limits.range.upper.abs())
                }
                _ => 0.0,
            };
            reach[c] = reach[p] + joint.parent_from_joint.translation.vector.norm() + travel;
            if reach[c] > crate::check::MAX_LENGTH_M {
                return Err(RobotError::TooFar {
                    joint: joint.name.clone(),
                    link: links[c].name.clone(),
                    root: links[root].name.clone(),
                    reach_m: reach[c],
                });
            }
        }
        Ok(())
    }

    /// The movable joints in configuration order and the chains they form.
    fn movable_chains(&self, joint_order: &[usize]) -> MovableChains {
        let movable: Vec<usize> = joint_order
            .iter()
            .copied()
            .filter(|&j| self.joints[j].kind.is_movable())
            .collect();
        let mut movable_index = vec![None; self.joints.len()];
        for (m, &j) in movable.iter().enumerate() {
            movable_index[j] = Some(m);
        }
        let mut link_last_movable = vec![None; self.links.len()];
        let mut movable_parent = vec![None; movable.len()];
        for &j in joint_order {
            let (p, c) = self.joint_links[j];
            let above = link_last_movable[p];
            if let Some(m) = movable_index[j] {
                movable_parent[m] = above;
                link_last_movable[c] = Some(m);
            } else {
                link_last_movable[c] = above;
            }
        }
        MovableChains {
            movable,
            movable_index,
            link_last_movable,
            movable_parent,
        }
    }
}

/// A validated kinematic tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    name: String,
    links: Vec<Link>,
    joints: Vec<Joint>,
    materials: Vec<Material>,
    root: usize,
    /// Per link: the joint whose child it is (`None` for the root).
    parent_joint: Vec<Option<usize>>,
    /// Per joint: parent and child link indices.
    joint_links: Vec<(usize, usize)>,
    /// All joints, parents before children (depth first, in declaration order).
    joint_order: Vec<usize>,
    /// Movable joints, parents before children: the configuration order.
    movable: Vec<usize>,
    /// Per joint: its index in `movable`.
    movable_index: Vec<Option<usize>>,
    /// Per link: the last movable joint on its chain from the root (index in `movable`).
    link_last_movable: Vec<Option<usize>>,
    /// Per movable joint: the previous movable joint on its chain (index in `movable`).
    movable_parent: Vec<Option<usize>>,
}

impl Robot {
    /// Builds and validates a robot. Joints refer to links by name.
    pub fn new(
        name: impl Into<String>,
        links: Vec<Link>,
        joints: Vec<Joint>,
        materials: Vec<Material>,
    ) -> Result<Robot, RobotError> {
        let name = name.into();
        check_sizes(&name, &links, &joints)?;
        check_names(&links, &joints)?;
        check_materials(&materials)?;
        let tree = Tree::connect(&links, &joints)?;
        for link in &links {
            check_link(link)?;
        }
        let root = tree.root()?;
        let joint_order = tree.depth_first(root)?;
        check_measurement_frame(&links, &joints, root, &tree.joint_links)?;
        tree.check_reach(&joint_order, root)?;
        let chains = tree.movable_chains(&joint_order);
        let Tree {
            parent_joint,
            joint_links,
            ..
        } = tree;
        Ok(Robot {
            name,
            links,
            joints,
            materials,
            root,
            parent_joint,
            joint_links,
            joint_order,
            movable: chains.movable,
            movable_index: chains.movable_index,
            link_last_movable: chains.link_last_movable,
            movable_parent: chains.movable_parent,
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// All joints in declaration order.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Top-level named materials, kept for round trips.
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// Index of the root link.
    pub fn root(&self) -> usize {
        self.root
    }

    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Parent and child link indices of joint `j`.
    pub fn joint_links(&self, j: usize) -> (usize, usize) {
        self.joint_links[j]
    }

    /// The joint whose child is link `link` (`None` for the root).
    pub fn parent_joint(&self, link: usize) -> Option<usize> {
        self.parent_joint[link]
    }

    /// All joint indices, parents before children.
    pub fn joint_order(&self) -> &[usize] {
        &self.joint_order
    }

    /// Joint indices of the movable joints, in configuration order.
    pub fn movable_joints(&self) -> &[usize] {
        &self.movable
    }

    /// Number of movable joints (the length of a configuration).
    pub fn dof(&self) -> usize {
        self.movable.len()
    }

    /// The `m`-th movable joint.
    pub fn movable(&self, m: usize) -> &Joint {
        &self.joints[self.movable[m]]
    }

    /// The unit axis of the `m`-th movable joint, in its joint frame.
    pub fn movable_axis(&self, m: usize) -> Unit<Vector3<f64>> {
        match self.movable(m).kind.axis() {
            Some(axis) => axis,
            // `Robot::new` puts in `movable` exactly the joints whose kind is movable, and every
            // movable kind holds an axis; `set_joint_frame` cannot change a joint's kind.
            None => unreachable!("movable joint without an axis"),
        }
    }

    /// Position of a joint in the configuration, if it is movable.
    pub fn movable_index(&self, joint: usize) -> Option<usize> {
        self.movable_index[joint]
    }

    /// Configuration index of the movable joint called `name`.
    pub fn movable_index_by_name(&self, name: &str) -> Option<usize> {
        self.joint_index(name).and_then(|j| self.movable_index[j])
    }

    /// Names of the movable joints, in configuration order.
    pub fn movable_names(&self) -> Vec<&str> {
        self.movable
            .iter()
            .map(|&j| self.joints[j].name.as_str())
            .collect()
    }

    /// The previous movable joint on the chain of movable joint `m`.
    pub fn movable_parent(&self, m: usize) -> Option<usize> {
        self.movable_parent[m]
    }

    /// The last movable joint on the chain from the root to `link`.
    pub fn last_movable_of_link(&self, link: usize) -> Option<usize> {
        self.link_last_movable[link]
    }

    /// Whether movable joint `ancestor` lies on the chain above movable joint `m` (strictly).
    pub fn is_movable_ancestor(&self, ancestor: usize, m: usize) -> bool {
        let mut cur = self.movable_parent[m];
        while let Some(c) = cur {
            if c == ancestor {
                return true;
            }
            cur = self.movable_parent[c];
        }
        false
    }

    /// Whether link `link` moves with movable joint `m` (joint `m` is on its chain).
    pub fn link_moves_with(&self, link: usize, m: usize) -> bool {
        match self.link_last_movable[link] {
            Some(last) => last == m || self.is_movable_ancestor(m, last),
            None => false,
        }
    }

    /// Links that are the parent of no joint.
    pub fn leaf_links(&self) -> Vec<usize> {
        let mut is_parent = vec![false; self.links.len()];
        for &(p, _) in &self.joint_links {
            is_parent[p] = true;
        }
        (0..self.links.len()).filter(|&i| !is_parent[i]).collect()
    }

    /// A configuration of zeros, clamped into each joint's range.
    pub fn home(&self) -> Vec<f64> {
        self.movable
            .iter()
            .map(|&j| self.joints[j].range().clamp(0.0))
            .collect()
    }

    /// Forward kinematics: the pose of every link in the root frame, `root_from_link[i]`.
    ///
    /// Panics if `q` does not have one value per movable joint.
    pub fn root_from_links(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        assert_eq!(q.len(), self.movable.len(), "configuration length");
        let mut poses = vec![Isometry3::identity(); self.links.len()];
        for &j in &self.joint_order {
            let joint = &self.joints[j];
            let (p, c) = self.joint_links[j];
            let value = self.movable_index[j].map_or(0.0, |m| q[m]);
            poses[c] = poses[p] * joint.parent_from_joint * joint.joint_from_child(value);
        }
        poses
    }

    /// Replaces the origin of joint `j` and, when `axis` is given, the axis of a movable joint
    /// (a fixed joint has none: pass `None`). Used by the perturbation.
    pub fn set_joint_frame(
        &mut self,
        j: usize,
        parent_from_joint: Isometry3<f64>,
        axis: Option<Unit<Vector3<f64>>>,
    ) {
        self.joints[j].parent_from_joint = parent_from_joint;
        if let Some(axis) = axis {
            self.joints[j].kind.set_axis(axis);
        }
    }

    /// Renames the robot.
    pub fn set_name(&mut self, name: impl Into<String>) {
        self.name = name.into();
    }

    /// The same robot as it stands in a measurement frame: unchanged when `world_from_root` is the
    /// identity, else on a new root link [`MEASUREMENT_FRAME_LINK`] (fixed joint
    /// [`MEASUREMENT_FRAME_JOINT`]). A robot that already stands on such a frame (a `*_true.urdf`
    /// the rig wrote) keeps its one: the mount then carries `world_from_root` times the old one.
    pub fn in_measurement_frame(
        &self,
        world_from_root: &Isometry3<f64>,
    ) -> Result<Robot, RobotError> {
        if *world_from_root == Isometry3::identity() {
            return Ok(self.clone());
        }
        if self.links[self.root].name == MEASUREMENT_FRAME_LINK {
            // Robot::new allows the name only with one child joint, the fixed mount.
            let mut joints = self.joints.clone();
            if let Some(mount) = joints
                .iter_mut()
                .find(|j| j.name == MEASUREMENT_FRAME_JOINT)
            {
                mount.parent_from_joint = world_from_root * mount.parent_from_joint;
            }
            return Robot::new(
                self.name.clone(),
                self.links.clone(),
                joints,
                self.materials.clone(),
            );
        }
        self.on_base(
            MEASUREMENT_FRAME_LINK,
            MEASUREMENT_FRAME_JOINT,
            *world_from_root,
        )
    }

    /// Number of mesh shapes among the visual and collision geometry. The rig reads no mesh
    /// files: meshes take no part in physics (collisions) or in the camera's occlusion test, so
    /// a front end may want to say so once when this is not zero.
    pub fn mesh_count(&self) -> usize {
        self.links
            .iter()
            .flat_map(|l| l.visuals.iter().chain(&l.collisions))
            .filter(|g| matches!(g.shape, Shape::Mesh { .. }))
            .count()
    }

    /// The same robot standing on a new root link `base_name`, whose frame the old root sits at
    /// `base_from_root` in, through a fixed joint `joint_name`. Movable joints keep their names
    /// and order.
    pub fn on_base(
        &self,
        base_name: &str,
        joint_name: &str,
        base_from_root: Isometry3<f64>,
    ) -> Result<Robot, RobotError> {
        let mut links = vec![Link {
            name: base_name.to_string(),
            inertial: None,
            visuals: vec![],
            collisions: vec![],
        }];
        links.extend(self.links.iter().cloned());
        let mut joints = vec![Joint {
            name: joint_name.to_string(),
            kind: JointKind::Fixed,
            parent: base_name.to_string(),
            child: self.links[self.root].name.clone(),
            parent_from_joint: base_from_root,
            dynamics: None,
        }];
        joints.extend(self.joints.iter().cloned());
        Robot::new(self.name.clone(), links, joints, self.materials.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link(name: &str) -> Link {
        Link {
            name: name.into(),
            inertial: None,
            visuals: vec![],
            collisions: vec![],
        }
    }

    fn turning() -> JointKind {
        JointKind::Continuous {
            axis: Vector3::z_axis(),
            effort: 0.0,
            velocity: 0.0,
        }
    }

    fn joint(name: &str, kind: JointKind, parent: &str, child: &str) -> Joint {
        Joint {
            name: name.into(),
            kind,
            parent: parent.into(),
            child: child.into(),
            parent_from_joint: Isometry3::translation(0.0, 0.0, 0.1),
            dynamics: None,
        }
    }

    #[test]
    fn joint_range_arithmetic() {
        let r = JointRange::new(-0.5, 1.5);
        assert_eq!((r.span(), r.mid()), (2.0, 0.5));
        assert!(r.contains(-0.5) && r.contains(1.5) && r.contains(0.0));
        assert!(!r.contains(-0.500001) && !r.contains(1.6) && !r.contains(f64::NAN));
        assert_eq!(
            (r.clamp(-3.0), r.clamp(0.25), r.clamp(9.0)),
            (-0.5, 0.25, 1.5)
        );
        // The range of each kind: its limits, ±π when continuous, the one value 0 when fixed.
        let limited = Joint {
            kind: JointKind::Prismatic {
                axis: Vector3::x_axis(),
                limits: Limits {
                    range: r,
                    effort: 1.0,
                    velocity: 2.0,
                },
            },
            ..joint("p", JointKind::Fixed, "a", "b")
        };
        assert_eq!(limited.range(), r);
        let pi = std::f64::consts::PI;
        assert_eq!(
            joint("c", turning(), "a", "b").range(),
            JointRange::new(-pi, pi)
        );
        assert_eq!(
            joint("f", JointKind::Fixed, "a", "b").range(),
            JointRange::new(0.0, 0.0)
        );
    }

    #[test]
    fn a_fixed_joint_has_no_axis_to_set() {
        let mut fixed = JointKind::Fixed;
        fixed.set_axis(Vector3::y_axis());
        assert_eq!(
            (fixed, fixed.axis(), fixed.limits()),
            (JointKind::Fixed, None, None)
        );
        let mut turning = turning();
        turning.set_axis(Vector3::y_axis());
        assert_eq!(turning.axis(), Some(Vector3::y_axis()));
        assert_eq!(turning.to_string(), "continuous");
        assert!(turning.limits().is_none() && turning.is_rotary() && turning.is_movable());
    }

    #[test]
    fn order_and_chains() {
        let links = ["a", "b", "c", "d", "e"].map(link).to_vec();
        let joints = vec![
            joint("j1", turning(), "a", "b"),
            joint("f", JointKind::Fixed, "b", "c"),
            joint("j2", turning(), "c", "d"),
            joint("j3", turning(), "b", "e"),
        ];
        let r = Robot::new("t", links, joints, vec![]).unwrap();
        assert_eq!(r.movable_names(), vec!["j1", "j2", "j3"]);
        assert_eq!(r.movable_parent(1), Some(0));
        assert_eq!(r.movable_parent(2), Some(0));
        assert!(r.is_movable_ancestor(0, 2));
        assert!(!r.is_movable_ancestor(1, 2));
        assert_eq!(r.last_movable_of_link(r.link_index("c").unwrap()), Some(0));
        assert_eq!(r.leaf_links(), vec![3, 4]);
        let poses = r.root_from_links(&[0.0, 0.0, 0.0]);
        assert!((poses[3].translation.z - 0.3).abs() < 1e-15);
    }

    #[test]
    fn rejects_loops_and_roots() {
        let links = ["a", "b", "c"].map(link).to_vec();
        let loop_joints = vec![
            joint("j1", JointKind::Fixed, "a", "b"),
            joint("j2", JointKind::Fixed, "a", "c"),
            joint("j3", JointKind::Fixed, "b", "c"),
        ];
        let e = Robot::new("t", links.clone(), loop_joints, vec![]).unwrap_err();
        assert!(e.to_string().contains("'j3'"), "{e}");
        let two_roots = vec![joint("j1", JointKind::Fixed, "a", "b")];
        let e = Robot::new("t", links.clone(), two_roots, vec![]).unwrap_err();
        assert!(e.to_string().contains("'a', 'c'"), "{e}");
        let cycle = vec![
            joint("j1", JointKind::Fixed, "a", "b"),
            joint("j2", JointKind::Fixed, "b", "a"),
            joint("j3", JointKind::Fixed, "b", "c"),
        ];
        let e = Robot::new("t", links, cycle, vec![]).unwrap_err();
        assert_eq!(e, RobotError::NoRoot("'j1', 'j2'".into()));
    }
}

//! Why a set of links and joints is not a robot ([`RobotError`]), and which link or joint an
//! error is about ([`Culprit`]), so that a reader can point at its element.

use super::names::{MEASUREMENT_FRAME_JOINT, MEASUREMENT_FRAME_LINK};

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
    #[error(
        "joint '{0}' has a zero or non-finite axis: give <axis xyz> the direction it moves along or about, or make the joint fixed"
    )]
    BadAxis(String),
    #[error(
        "joint '{joint}' has an empty or inverted range (lower limit {}, upper limit {}{}): a revolute or prismatic joint needs <limit> with lower < upper; make a joint that cannot move fixed, and one that turns without end continuous",
        crate::check::given(*.lower),
        crate::check::given(*.upper),
        if *.lower == 0.0 && *.upper == 0.0 { "; URDF reads a <limit>, or its lower or upper, not given as 0" } else { "" }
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
    /// A `<mimic>` that names no movable joint, or whose numbers are out of range.
    #[error("joint '{joint}': <mimic> {problem}")]
    BadMimic { joint: String, problem: String },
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
            | E::BadMimic { joint, .. }
            | E::TooFar { joint, .. } => first(NameKind::Joint, joint),
            E::BadLink { link, .. } => first(NameKind::Link, link),
            _ => return None,
        })
    }
}

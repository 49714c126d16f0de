//! The joints of a robot: their kinds ([`JointKind`], which carries the axis and limits a
//! kind has), the values they may take ([`JointRange`], [`Limits`]), their dynamics and the
//! motion of a joint at a value ([`Joint::joint_from_child`]).

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

/// The values a joint may take, in joint units (m or rad), `lower` to `upper` inclusive.
///
/// [`Robot::new`](super::Robot::new) requires `lower < upper` of every revolute and prismatic
/// joint's limits; a continuous joint's range is ±π and a fixed joint's is the single value 0
/// (see [`Joint::range`]).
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

/// How a movable joint moves: turning (revolute, continuous) or sliding (prismatic). It sets
/// the units of the joint's value and of its physics (rad or m, N·m/rad or N/m).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Motion {
    /// About the axis: values in rad, shown in degrees.
    Rotary,
    /// Along the axis: values in m, shown in millimetres.
    Linear,
}

impl Motion {
    /// Whether the joint turns.
    pub fn is_rotary(self) -> bool {
        self == Motion::Rotary
    }

    /// The other motion.
    pub fn other(self) -> Motion {
        match self {
            Motion::Rotary => Motion::Linear,
            Motion::Linear => Motion::Rotary,
        }
    }

    /// The SI unit of a joint value: "rad" or "m".
    pub fn unit(self) -> &'static str {
        match self {
            Motion::Rotary => "rad",
            Motion::Linear => "m",
        }
    }

    /// The unit users see joint values in, as written after a number: "°" or " mm".
    pub fn user_unit_suffix(self) -> &'static str {
        match self {
            Motion::Rotary => "°",
            Motion::Linear => " mm",
        }
    }

    /// The factor from the unit users give joint values in (degrees, millimetres) to SI.
    pub fn user_scale(self) -> f64 {
        match self {
            Motion::Rotary => 1f64.to_radians(),
            Motion::Linear => 1e-3,
        }
    }
}

/// Serde for a [`Motion`] kept in reports as the flag `rotary` (true: rotary, false: linear):
/// `#[serde(rename = "rotary", with = "crate::model::robot::rotary_flag")]`.
pub mod rotary_flag {
    use super::Motion;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(motion: &Motion, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bool(motion.is_rotary())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Motion, D::Error> {
        Ok(if bool::deserialize(d)? {
            Motion::Rotary
        } else {
            Motion::Linear
        })
    }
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

    /// How the joint moves; `None` for a fixed joint.
    pub fn motion(self) -> Option<Motion> {
        match self {
            JointKind::Revolute { .. } | JointKind::Continuous { .. } => Some(Motion::Rotary),
            JointKind::Prismatic { .. } => Some(Motion::Linear),
            JointKind::Fixed => None,
        }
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

/// A URDF `<mimic>`: the joint's value is meant to be `multiplier × leader + offset`. The rig
/// keeps it (and writes it back) but moves a mimic joint on its own, like any other joint: a
/// target moved by one is refused ([`crate::model::target::attach`]), and a joint that moves no
/// target only ever stays at one value.
#[derive(Debug, Clone, PartialEq)]
pub struct Mimic {
    /// The movable joint this one follows.
    pub joint: String,
    pub multiplier: f64,
    /// In the joint's units (rad or m).
    pub offset: f64,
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
    /// The URDF `<mimic>` of a movable joint, if it has one.
    pub mimic: Option<Mimic>,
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

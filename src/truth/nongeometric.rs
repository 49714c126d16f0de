//! Non-geometric error parameters: what makes the true robot differ from any kinematic model.
//!
//! This module owns the parameter types the physics ([`crate::physics`]) reads and scenarios will
//! fill in: per joint, the servo stiffness between drive and link, the backlash (half-play) and
//! the friction that decides whether a joint counts as loaded; per link, an optional lumped
//! compliance at the link's root. All in SI: stiffness in N·m/rad (revolute) or N/m (prismatic),
//! backlash in rad or m, friction in N·m or N, link compliance in N·m/rad about the link frame's
//! x, y, z axes.
//!
//! A value given by a user (a scenario key, a command-line flag) is converted and checked here
//! once, by [`Quantity::from_user`].
//!
//! No Rapier type appears here.
//!
//! The mathematics: docs/MATH.md §9.

use serde::{Deserialize, Serialize};

use crate::check::{given, show};
use crate::model::robot::{Motion, Robot};

/// A joint's servo and transmission.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointPhysics {
    /// Stiffness between the drive (commanded position) and the link: N·m/rad or N/m.
    pub stiffness: f64,
    /// Half the play between drive and link, rad or m: the link rests within ±backlash of the
    /// drive, on the side the load pushes it to, or (unloaded) the side it was last driven from.
    pub backlash: f64,
    /// Static friction at the link, N·m or N: a joint whose load is below this counts as unloaded.
    pub friction: f64,
}

impl JointPhysics {
    /// The stiffness of [`JointPhysics::rigid`], N·m/rad or N/m: the largest a scenario
    /// accepts, and what the rig counts as rigid.
    pub const RIGID_STIFFNESS: f64 = 1e15;

    /// A joint that is stiff enough to be rigid for calibration purposes, without play.
    pub fn rigid() -> Self {
        JointPhysics {
            stiffness: Self::RIGID_STIFFNESS,
            backlash: 0.0,
            friction: 1e-3,
        }
    }

    /// The stiffness to score an identified one against: infinite for a joint as stiff as
    /// [`JointPhysics::rigid`], as a rigid link's is, so that a rigid truth is shown as rigid
    /// rather than as 1e15 with a relative error of 100 %.
    pub fn true_stiffness(&self) -> f64 {
        if self.stiffness >= Self::RIGID_STIFFNESS {
            f64::INFINITY
        } else {
            self.stiffness
        }
    }

    /// Sets one of the joint quantities ([`Quantity::JOINT`]) to `si`; the link quantities
    /// ([`Quantity::LinkStiffness`], [`Quantity::Gravity`]) are not a joint's and change nothing.
    pub fn set(&mut self, quantity: Quantity, si: f64) {
        match quantity {
            Quantity::Stiffness => self.stiffness = si,
            Quantity::Backlash => self.backlash = si,
            Quantity::Friction => self.friction = si,
            Quantity::LinkStiffness | Quantity::Gravity => {}
        }
    }
}

/// A lumped compliant joint at a link's root (between its parent joint and the link body).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkCompliance {
    /// The URDF link that bends.
    pub link: String,
    /// Rotational stiffness about the link frame's x, y and z axes, N·m/rad.
    pub stiffness: [f64; 3],
}

/// Every non-geometric parameter of a robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NonGeometric {
    /// Parameters of joints by name; movable joints not listed use `default_revolute` or
    /// `default_prismatic`.
    pub joints: Vec<(String, JointPhysics)>,
    pub default_revolute: JointPhysics,
    pub default_prismatic: JointPhysics,
    /// Links made elastic.
    pub links: Vec<LinkCompliance>,
    /// Gravity along −z of the robot's root frame, m/s².
    pub gravity: f64,
}

/// The URDF effort limit of movable joint `m` (0 when not given).
fn effort_limit(robot: &Robot, m: usize) -> f64 {
    match robot.movable(m).kind {
        crate::model::robot::JointKind::Continuous { effort, .. } => effort,
        kind => kind.limits().map_or(0.0, |l| l.effort),
    }
}

/// The derived preset's servo deflection at a revolute joint's effort limit, rad (0.1°: a
/// harmonic drive's at its rated torque).
pub const RATED_DEFLECTION_RAD: f64 = 0.1 * std::f64::consts::PI / 180.0;

/// The derived preset's servo deflection at a prismatic joint's effort limit, m (20 µm: a ball
/// screw's at its rated load).
pub const RATED_DEFLECTION_M: f64 = 20e-6;

/// The derived preset's natural frequency of a joint without an effort limit, with what it
/// carries at home, Hz.
pub const FALLBACK_FREQUENCY_HZ: f64 = 30.0;

/// A parameter set that does not fit the robot.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParameterError {
    #[error("non-geometric parameters name joint '{0}', which is not a movable joint of the robot")]
    UnknownJoint(String),
    #[error("link compliance names link '{0}', which is not a link of the robot")]
    UnknownLink(String),
    #[error("link compliance on '{0}', the root link: the root is fixed and cannot bend")]
    RootLink(String),
    #[error("{what} must be {rule} (got {})", crate::check::given(*value))]
    OutOfRange {
        what: String,
        rule: &'static str,
        value: f64,
    },
}

impl NonGeometric {
    /// No non-geometric error: rigid joints without play, no compliant links, Earth gravity.
    pub fn ideal() -> Self {
        NonGeometric {
            joints: Vec::new(),
            default_revolute: JointPhysics::rigid(),
            default_prismatic: JointPhysics::rigid(),
            links: Vec::new(),
            gravity: 9.81,
        }
    }

    /// A realistic set for the IIS head (`urdf/iis_head.urdf`): spur-gear backlash of 0.05° on
    /// the rotary joints and 10 µm on the ball-screw table, servo stiffnesses of a small head,
    /// and camera mounts (the vergence links) that bend under the plates they carry. On the head
    /// this moves the plates by up to about 0.2 mm from pure kinematics.
    pub fn realistic_head() -> Self {
        let rotary = |stiffness: f64, backlash_deg: f64, friction: f64| JointPhysics {
            stiffness,
            backlash: backlash_deg.to_radians(),
            friction,
        };
        let table = JointPhysics {
            stiffness: 2e6,
            backlash: 10e-6,
            friction: 2.0,
        };
        NonGeometric {
            joints: vec![
                ("table_x".into(), table),
                ("table_y".into(), table),
                ("pan".into(), rotary(800.0, 0.05, 0.05)),
                ("tilt".into(), rotary(600.0, 0.05, 0.05)),
                ("verge_left".into(), rotary(150.0, 0.05, 0.02)),
                ("verge_right".into(), rotary(150.0, 0.05, 0.02)),
            ],
            default_revolute: rotary(500.0, 0.05, 0.05),
            default_prismatic: table,
            links: vec![
                LinkCompliance {
                    link: "verge_left_link".into(),
                    stiffness: [300.0, 300.0, 2000.0],
                },
                LinkCompliance {
                    link: "verge_right_link".into(),
                    stiffness: [300.0, 300.0, 2000.0],
                },
            ],
            gravity: 9.81,
        }
    }

    /// The realistic set for `robot`: the IIS head's measured set ([`Self::realistic_head`]) when
    /// the robot has the head's joints, else the set derived from the robot itself
    /// ([`Self::derived`]).
    pub fn realistic(robot: &Robot) -> Self {
        let head = Self::realistic_head();
        let is_head = head
            .joints
            .iter()
            .all(|(name, _)| robot.movable_index_by_name(name).is_some());
        if !is_head {
            return Self::derived(robot);
        }
        let mut p = head;
        p.links.retain(|c| robot.link_index(&c.link).is_some());
        p
    }

    /// Physics derived from any robot: every joint's servo deflects [`RATED_DEFLECTION_RAD`]
    /// (revolute) or [`RATED_DEFLECTION_M`] (prismatic) at its URDF effort limit, as a harmonic
    /// drive or a ball screw does at its rated load. A joint without an effort limit is driven
    /// like its nearest ancestor of its kind with one; without such an ancestor, its stiffness
    /// puts its natural frequency, with what it carries at home, at [`FALLBACK_FREQUENCY_HZ`]. Friction is the URDF's `<dynamics friction>`, else 1 % of the
    /// effort limit. No backlash and no compliant link unless the scenario gives them; Earth
    /// gravity.
    pub fn derived(robot: &Robot) -> Self {
        let home = robot.home();
        let mut p = NonGeometric::ideal();
        for m in 0..robot.dof() {
            let joint = robot.movable(m);
            let motion = robot.movable_motion(m);
            // A joint without an effort limit is driven like its nearest ancestor with one.
            let mut effort = effort_limit(robot, m);
            let mut up = robot.movable_parent(m);
            while effort == 0.0
                && let Some(a) = up
            {
                if robot.movable_motion(a) == motion {
                    effort = effort_limit(robot, a);
                }
                up = robot.movable_parent(a);
            }
            let stiffness = if effort > 0.0 {
                effort
                    / match motion {
                        Motion::Rotary => RATED_DEFLECTION_RAD,
                        Motion::Linear => RATED_DEFLECTION_M,
                    }
            } else {
                let omega = 2.0 * std::f64::consts::PI * FALLBACK_FREQUENCY_HZ;
                omega * omega * crate::model::loads::carried_inertia(robot, &home, m)
            };
            let (lo, hi) = Quantity::Stiffness.bounds(motion);
            let friction = joint
                .dynamics
                .map(|d| d.friction)
                .filter(|f| *f > 0.0)
                .unwrap_or(0.01 * effort);
            p.set_joint(
                &joint.name,
                JointPhysics {
                    stiffness: stiffness.clamp(lo, hi),
                    backlash: 0.0,
                    friction: friction.clamp(1e-3, Quantity::Friction.bounds(motion).1),
                },
            );
        }
        p
    }

    /// The parameters of movable joint `m` of `robot`.
    pub fn joint(&self, robot: &Robot, m: usize) -> JointPhysics {
        let joint = robot.movable(m);
        self.joints
            .iter()
            .rev()
            .find(|(name, _)| *name == joint.name)
            .map(|(_, p)| *p)
            .unwrap_or(match robot.movable_motion(m) {
                Motion::Rotary => self.default_revolute,
                Motion::Linear => self.default_prismatic,
            })
    }

    /// Sets (or replaces) the parameters of joint `name`.
    pub fn set_joint(&mut self, name: &str, physics: JointPhysics) {
        self.joints.retain(|(n, _)| n != name);
        self.joints.push((name.to_string(), physics));
    }

    /// Checks every value (against [`Quantity::bounds`]) and every name against `robot`. Joint
    /// values are checked for the kind of joint they act on (a backlash in rad or m).
    pub fn validate(&self, robot: &Robot) -> Result<(), ParameterError> {
        let in_range = |what: String, quantity: Quantity, motion: Motion, value: f64| {
            quantity
                .check(motion, value)
                .map(|_| ())
                .map_err(|rule| ParameterError::OutOfRange { what, rule, value })
        };
        let check = |label: &str, p: &JointPhysics, motion: Motion| -> Result<(), ParameterError> {
            for (quantity, value) in [
                (Quantity::Stiffness, p.stiffness),
                (Quantity::Backlash, p.backlash),
                (Quantity::Friction, p.friction),
            ] {
                in_range(
                    format!("{label} {}", quantity.name()),
                    quantity,
                    motion,
                    value,
                )?;
            }
            Ok(())
        };
        check(
            "default revolute joint",
            &self.default_revolute,
            Motion::Rotary,
        )?;
        check(
            "default prismatic joint",
            &self.default_prismatic,
            Motion::Linear,
        )?;
        for (name, p) in &self.joints {
            let Some(m) = robot.movable_index_by_name(name) else {
                return Err(ParameterError::UnknownJoint(name.clone()));
            };
            check(&format!("joint '{name}'"), p, robot.movable_motion(m))?;
        }
        for c in &self.links {
            let Some(link) = robot.link_index(&c.link) else {
                return Err(ParameterError::UnknownLink(c.link.clone()));
            };
            if link == robot.root() {
                return Err(ParameterError::RootLink(c.link.clone()));
            }
            for (axis, k) in ["x", "y", "z"].iter().zip(c.stiffness) {
                let what = format!("link '{}' compliance stiffness about {axis}", c.link);
                in_range(what, Quantity::LinkStiffness, Motion::Rotary, k)?;
            }
        }
        in_range(
            "gravity".to_string(),
            Quantity::Gravity,
            Motion::Rotary,
            self.gravity,
        )
    }
}

/// The kinds of non-geometric value, each with the range the rig accepts: wide enough for any
/// real machine, narrow enough that the simulation stays meaningful (a backlash of 180° is no
/// longer play; a stiffness of 1e20 makes the integration meaningless).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Servo stiffness, N·m/rad or N/m.
    Stiffness,
    /// Backlash (half-play), rad or m.
    Backlash,
    /// Static friction, N·m or N.
    Friction,
    /// Link compliance stiffness, N·m/rad.
    LinkStiffness,
    /// Gravity, m/s².
    Gravity,
}

impl Quantity {
    /// The quantities of a joint, in the order scenario keys and flags list them.
    pub const JOINT: [Quantity; 3] = [Quantity::Backlash, Quantity::Stiffness, Quantity::Friction];

    /// The accepted range, in SI units, for a joint of this `motion` (a link's stiffness is
    /// rotary; gravity has one range for both).
    pub fn bounds(self, motion: Motion) -> (f64, f64) {
        match self {
            Quantity::Stiffness | Quantity::LinkStiffness => (1e-3, JointPhysics::RIGID_STIFFNESS),
            Quantity::Backlash if motion.is_rotary() => (0.0, 0.1),
            Quantity::Backlash => (0.0, 0.01),
            Quantity::Friction => (0.0, 1e6),
            Quantity::Gravity => (0.0, 100.0),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Quantity::Stiffness => "stiffness",
            Quantity::Backlash => "backlash",
            Quantity::Friction => "friction",
            Quantity::LinkStiffness => "compliance stiffness",
            Quantity::Gravity => "gravity",
        }
    }

    /// The accepted range in words with its SI unit ("from 0 to 0.1 rad (5.73°)").
    pub fn rule(self, motion: Motion) -> &'static str {
        match (self, motion) {
            (Quantity::Stiffness | Quantity::LinkStiffness, Motion::Rotary) => {
                "from 1e-3 to 1e15 N·m/rad"
            }
            (Quantity::Stiffness | Quantity::LinkStiffness, Motion::Linear) => {
                "from 1e-3 to 1e15 N/m"
            }
            (Quantity::Backlash, Motion::Rotary) => "from 0 to 0.1 rad (5.73°)",
            (Quantity::Backlash, Motion::Linear) => "from 0 to 0.01 m (10 mm)",
            (Quantity::Friction, _) => "from 0 to 1e6 N·m (or N)",
            (Quantity::Gravity, _) => "from 0 to 100 m/s²",
        }
    }

    /// The unit a user gives this quantity in for a joint of this `motion` (scenario keys,
    /// command-line flags): degrees or millimetres for a backlash, SI otherwise.
    pub fn user_unit(self, motion: Motion) -> UserUnit {
        match (self, motion) {
            (Quantity::Backlash, Motion::Rotary) => UserUnit::Degree,
            (Quantity::Backlash, Motion::Linear) => UserUnit::Millimetre,
            _ => UserUnit::Si,
        }
    }

    /// The scenario key of a joint quantity for a joint of this `motion`, its unit in its name
    /// ("backlash_deg", "stiffness_n_per_m"; a flag is the same with dashes).
    pub fn joint_key(self, motion: Motion) -> &'static str {
        match (self, motion) {
            (Quantity::Backlash, Motion::Rotary) => "backlash_deg",
            (Quantity::Backlash, Motion::Linear) => "backlash_mm",
            (Quantity::Stiffness, Motion::Rotary) => "stiffness_nm_per_rad",
            (Quantity::Stiffness, Motion::Linear) => "stiffness_n_per_m",
            (Quantity::Friction, Motion::Rotary) => "friction_nm",
            (Quantity::Friction, Motion::Linear) => "friction_n",
            (Quantity::LinkStiffness, _) => "stiffness_nm_per_rad",
            (Quantity::Gravity, _) => "gravity_m_per_s2",
        }
    }

    /// Converts `value`, given in `unit`, to SI and checks it against [`Quantity::bounds`]: the
    /// one check of every physics value a user gives.
    pub fn from_user(self, motion: Motion, value: f64, unit: UserUnit) -> Result<f64, OutOfRange> {
        let si = value * unit.to_si();
        let (lo, hi) = self.bounds(motion);
        if crate::check::within(si, lo, hi) {
            Ok(si)
        } else {
            Err(OutOfRange {
                quantity: self,
                motion,
                unit,
                given: value,
            })
        }
    }

    /// Checks `value` (SI); on failure, the rule it breaks, in words with units.
    pub fn check(self, motion: Motion, value: f64) -> Result<f64, &'static str> {
        self.from_user(motion, value, UserUnit::Si)
            .map_err(|e| e.rule())
    }
}

/// The unit a physics value is given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UserUnit {
    /// The SI unit of the quantity (N·m/rad, N/m, N·m, N, m/s², rad or m).
    Si,
    /// Degrees, for an angle.
    Degree,
    /// Millimetres, for a length.
    Millimetre,
}

impl UserUnit {
    /// The factor that converts a value in this unit to SI.
    pub fn to_si(self) -> f64 {
        match self {
            UserUnit::Si => 1.0,
            UserUnit::Degree => std::f64::consts::PI / 180.0,
            UserUnit::Millimetre => 1e-3,
        }
    }
}

/// A physics value given by a user outside the range the rig accepts (see
/// [`Quantity::from_user`]). Displayed with the range in the unit it was given in:
/// "must be a finite number from 0 to 5.72958 (got -1)".
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("must be a finite number {} (got {})", self.range(), crate::check::given(self.given))]
pub struct OutOfRange {
    pub quantity: Quantity,
    /// The motion of the joint the value is for (rotary for a link's or gravity's).
    pub motion: Motion,
    /// The unit `given` is in.
    pub unit: UserUnit,
    /// The value as given.
    pub given: f64,
}

impl OutOfRange {
    /// The accepted range in the unit the value was given in ("from 0 to 5.72958").
    pub fn range(&self) -> String {
        let (lo, hi) = self.quantity.bounds(self.motion);
        let scale = self.unit.to_si();
        format!("from {} to {}", show(lo / scale), show(hi / scale))
    }

    /// The accepted range in words with its SI unit (see [`Quantity::rule`]).
    pub fn rule(&self) -> &'static str {
        self.quantity.rule(self.motion)
    }

    /// "must be from 1e-3 to 1e15 N·m/rad (got -1)": the rule in SI words, for a value given in
    /// SI.
    pub fn in_si_words(&self) -> String {
        format!("must be {} (got {})", self.rule(), given(self.given))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_user_value_is_converted_to_si_and_checked_in_its_own_unit() {
        // Converted with the same product as `to_radians`, to the bit.
        let backlash = Quantity::Backlash.from_user(Motion::Rotary, 0.05, UserUnit::Degree);
        assert_eq!(backlash, Ok(0.05f64.to_radians()));
        let table = Quantity::Backlash.from_user(Motion::Linear, 2.0, UserUnit::Millimetre);
        assert_eq!(table, Ok(2e-3));
        let refused = |q: Quantity, motion: Motion, v: f64, unit: UserUnit| {
            q.from_user(motion, v, unit).unwrap_err()
        };
        let e = refused(Quantity::Backlash, Motion::Rotary, -1.0, UserUnit::Degree);
        let expected = "must be a finite number from 0 to 5.72958 (got -1)";
        assert_eq!(e.to_string(), expected);
        let e = refused(
            Quantity::Backlash,
            Motion::Linear,
            11.0,
            UserUnit::Millimetre,
        );
        assert_eq!(e.range(), "from 0 to 10");
        let e = refused(Quantity::LinkStiffness, Motion::Rotary, -1.0, UserUnit::Si);
        let expected = "must be from 1e-3 to 1e15 N·m/rad (got -1)";
        assert_eq!(e.in_si_words(), expected);
        refused(Quantity::Friction, Motion::Rotary, f64::NAN, UserUnit::Si);
        assert_eq!(
            Quantity::Gravity.check(Motion::Rotary, 101.0),
            Err("from 0 to 100 m/s²")
        );
    }
}

//! The true robot as a physical body: a Rapier (`rapier3d-f64`) world built from a [`Robot`],
//! with joint compliance, link compliance and backlash, moved from one commanded configuration to
//! the next and settled. This is the only module that sees Rapier types.
//!
//! # The model
//! * One rigid body per link, with the URDF mass and inertia (the inertial `rpy` rotates the
//!   tensor into the link frame) and the URDF collision shapes as colliders that take part in no
//!   contact (they are there to be looked at). The root link is fixed; gravity acts along −z of
//!   the root frame.
//! * Every URDF joint is a multibody (reduced-coordinate) joint. A movable joint is driven by a
//!   servo: an implicit spring of the joint's stiffness (N·m/rad or N/m) whose rest position is
//!   the drive position plus the backlash offset, with critical damping. A loaded joint therefore
//!   deflects by load/stiffness.
//! * A compliant link gets a light intermediate body at its root, joined to the link by three
//!   revolute springs in a chain about the link frame's x, y and z (with two more light bodies
//!   between them), so the link bends under the load it carries.
//! * Backlash (a play of ±δ between drive and link) is a dead band resolved after each move, in
//!   passes: settle, read the load on each joint; where the load exceeds the joint's friction the
//!   link rests at +δ or −δ on the side the load pushes it to; where it does not (pan and vergence
//!   under gravity along their axes), it rests on the side it was last driven from: −δ after a
//!   move in the positive direction, +δ after a negative one, 0 before the first move. Then settle
//!   again, until no side changes; a side still changing after `max_backlash_passes` passes is
//!   an error naming the joint.
//! * A move is checked (its duration at the URDF velocity limits) and the side each joint
//!   arrives from recorded; then the robot is placed at its predicted static equilibrium (every
//!   servo deflected and every compliant link bent by its gravity load, docs/MATH.md §9) and
//!   settles: the largest change of any link's position (m) or orientation (rad) over one step
//!   stays below `settle_tolerance` for `settle_steps` consecutive steps. With
//!   `SimSettings::warm_start` off, the move is simulated instead, a minimum-jerk profile of
//!   every drive. A simulation that does not settle within `max_settle_steps`, or diverges, is an
//!   error naming the joint and the configuration.
//! * The readout gives every link's pose and the encoder readings, which are the drive positions
//!   (the encoders sit on the drive side of the backlash and compliance).
//!
//! The same robot, parameters and sequence of commands give bit-identical poses: the world is
//! stepped on one thread with Rapier's enhanced determinism.
//!
//! # Files
//! * `mod.rs`: the public face: [`PhysicalRobot`], [`SimSettings`], [`Readout`],
//!   [`PhysicsError`].
//! * `describe.rs`: the world described from the robot and its non-geometric parameters: bodies,
//!   colliders, joints, servos and compliant links as plain values, no Rapier type.
//! * `insert.rs`: that description inserted into a Rapier world, springs and damping set.
//! * `motion.rs`: [`PhysicalRobot::move_to`]: the command checks, the placement at the predicted
//!   equilibrium (or the simulated minimum-jerk move), stepping and settling.
//! * `backlash.rs`: the settling passes that put every joint on its side of the play.
//! * `loads.rs`: the check that the servos hold the robot up, from the static gravity loads of
//!   the kinematics ([`static_loads`], which [`crate::model::loads`] owns).
//!
//! The mathematics: docs/MATH.md §9.

mod backlash;
mod describe;
mod insert;
mod loads;
mod motion;

pub use crate::model::loads::static_loads;
pub use loads::{MAX_DEFLECTION_M, MAX_DEFLECTION_RAD, payload_limits};
pub use motion::pose_change;

use rapier3d_f64::prelude::{PhysicsWorld, RigidBodyHandle};

use crate::check::show;
use crate::model::robot::{ApproachSide, Robot};
use crate::truth::nongeometric::{NonGeometric, ParameterError};

/// Numerical settings of the simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSettings {
    /// Time step of settling, s.
    pub dt: f64,
    /// Time step of the moves between configurations, s: coarser, since only where a move ends
    /// and from which side each joint arrives matter for a measurement.
    pub move_dt: f64,
    /// Damping ratio of every servo and compliant joint (1: critical).
    pub damping_ratio: f64,
    /// Largest change of any link pose per step (m or rad) that counts as still.
    pub settle_tolerance: f64,
    /// Consecutive still steps that count as settled.
    pub settle_steps: usize,
    /// Steps after which a robot that has not settled is an error.
    pub max_settle_steps: usize,
    /// Longest move, in simulated seconds: a move that would take longer (a joint with a tiny
    /// velocity limit) is an error rather than a hang.
    pub max_move_s: f64,
    /// Settling passes (backlash side changes) after which an unresolved side is an error.
    pub max_backlash_passes: usize,
    /// Speed of a joint whose URDF gives no velocity limit: rad/s or m/s.
    pub default_speed: f64,
    /// Place the robot at its predicted static equilibrium before settling, instead of
    /// simulating the move to it.
    pub warm_start: bool,
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            dt: 1e-3,
            move_dt: 0.02,
            damping_ratio: 1.0,
            settle_tolerance: 1e-10,
            settle_steps: 10,
            max_settle_steps: 20_000,
            max_move_s: 600.0,
            max_backlash_passes: 4,
            default_speed: 0.5,
            warm_start: true,
        }
    }
}

impl SimSettings {
    /// Checks that every time step, ratio, tolerance and speed is positive and finite, and that
    /// every count is at least 1.
    pub fn validate(&self) -> Result<(), PhysicsError> {
        for (what, value) in [
            ("dt", self.dt),
            ("move_dt", self.move_dt),
            ("damping_ratio", self.damping_ratio),
            ("settle_tolerance", self.settle_tolerance),
            ("default_speed", self.default_speed),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(PhysicsError::Settings(format!(
                    "{what} must be positive (got {value})"
                )));
            }
        }
        if self.settle_steps == 0 || self.max_settle_steps == 0 {
            return Err(PhysicsError::Settings(
                "settle_steps and max_settle_steps must be at least 1".into(),
            ));
        }
        if self.max_backlash_passes == 0 {
            return Err(PhysicsError::Settings(
                "max_backlash_passes must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// The unit of the load on a joint whose motion is in `unit` (`rad`: N·m, else N).
fn load_unit(unit: &str) -> &'static str {
    if unit == "rad" { "N·m" } else { "N" }
}

/// Why the simulation could not give a measurement.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PhysicsError {
    #[error(transparent)]
    Parameters(#[from] ParameterError),
    /// A payload could not be attached to the robot simulated.
    #[error(transparent)]
    Payload(Box<crate::model::payload::PayloadError>),
    #[error("simulation settings: {0}")]
    Settings(String),
    #[error("a configuration needs {expected} joint values, got {got}")]
    WrongLength { expected: usize, got: usize },
    #[error("joint '{joint}': commanded value {value} is not finite")]
    NotFinite { joint: String, value: f64 },
    #[error(
        "joint '{joint}': commanded value {} is outside its limits [{}, {}]",
        show(*value), show(*lower), show(*upper)
    )]
    OutsideLimits {
        joint: String,
        value: f64,
        lower: f64,
        upper: f64,
    },
    #[error(
        "joint '{joint}': moving by {} at its velocity limit of {} per second would take {} s of simulated time; the rig simulates moves of at most {} s (raise the joint's velocity limit in the URDF)",
        show(*distance), show(*speed), show(*seconds), show(*max_seconds)
    )]
    MoveTooLong {
        joint: String,
        distance: f64,
        speed: f64,
        seconds: f64,
        max_seconds: f64,
    },
    #[error(
        "joint '{joint}' at ({configuration}): its gravity load of {} {} against a servo stiffness of {} {}/{unit} would deflect it by {} {unit}, beyond the {} {unit} the rig simulates (stiffen the servo, or lighten what it carries)",
        show(*load), load_unit(unit), show(*stiffness), load_unit(unit), show(*deflection), show(*max)
    )]
    TooCompliant {
        joint: String,
        configuration: String,
        load: f64,
        stiffness: f64,
        deflection: f64,
        max: f64,
        unit: &'static str,
    },
    #[error(
        "the backlash of joint '{joint}' did not come to rest on one side at ({configuration}) within {passes} settling passes"
    )]
    BacklashUnresolved {
        joint: String,
        configuration: String,
        passes: usize,
    },
    #[error("Rapier refused joint '{0}' (the tree could not be built as a multibody)")]
    Build(String),
    #[error(
        "the robot did not settle at ({configuration}) within {steps} steps: joint '{joint}' still moves {} per step", show(*change)
    )]
    NotSettled {
        joint: String,
        configuration: String,
        steps: usize,
        change: f64,
    },
    #[error("the simulation diverged at ({configuration}) after {steps} steps, at joint '{joint}'")]
    Diverged {
        joint: String,
        configuration: String,
        steps: usize,
    },
}

/// The state of the robot after a move.
#[derive(Debug, Clone, PartialEq)]
pub struct Readout {
    /// Every link's pose in the robot's root frame.
    pub root_from_link: Vec<nalgebra::Isometry3<f64>>,
    /// What a drive-side encoder reads: the commanded values, per movable joint.
    pub encoder: Vec<f64>,
    /// The joint values on the link side (drive + backlash + deflection), per movable joint.
    pub link_side: Vec<f64>,
    /// Steps taken by the move.
    pub move_steps: usize,
    /// Steps taken by the settling passes.
    pub settle_steps: usize,
    /// Settling passes (1 + the number of backlash side changes resolved).
    pub passes: usize,
}

/// A physical robot in a Rapier world.
pub struct PhysicalRobot {
    world: PhysicsWorld,
    robot: Robot,
    /// Per link, in the robot's link order: the body that carries the link's pose.
    link_bodies: Vec<RigidBodyHandle>,
    /// Per movable joint.
    servos: Vec<insert::Servo>,
    /// Every compliant link's three spring axes.
    compliant: Vec<insert::CompliantAxis>,
    settings: SimSettings,
    /// Per movable joint: the drive position the last move ended at.
    drive: Vec<f64>,
    /// Per movable joint: the backlash offset of the servo's rest from the drive.
    offsets: Vec<f64>,
    /// Per movable joint: the side of the last move that changed it (unknown before any).
    approach: Vec<ApproachSide>,
    /// Per joint: the side (±backlash) where the load held the link at the last configuration,
    /// if it was loaded there: the first guess for the next one.
    loaded_side: Vec<Option<f64>>,
    /// m/s², along −z of the root frame.
    gravity: f64,
}

impl PhysicalRobot {
    /// Builds the world for `robot` (usually the true robot) with `params`, at the zero
    /// configuration, then moves it to the robot's home configuration.
    pub fn new(
        robot: &Robot,
        params: &NonGeometric,
        settings: SimSettings,
    ) -> Result<PhysicalRobot, PhysicsError> {
        params.validate(robot)?;
        settings.validate()?;
        let description = describe::describe(robot, params, &settings);
        let inserted = insert::insert(&description, &settings)?;
        let n = robot.dof();
        let mut physical = PhysicalRobot {
            world: inserted.world,
            robot: robot.clone(),
            link_bodies: inserted.link_bodies,
            servos: inserted.servos,
            compliant: inserted.compliant,
            settings,
            drive: vec![0.0; n],
            offsets: vec![0.0; n],
            approach: vec![ApproachSide::Unknown; n],
            loaded_side: vec![None; n],
            gravity: params.gravity,
        };
        physical.move_to(&robot.home())?;
        Ok(physical)
    }

    /// The robot being simulated.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The current drive positions.
    pub fn drive(&self) -> &[f64] {
        &self.drive
    }

    /// Per movable joint, the side of the last move that changed it (unknown before any).
    pub fn approach(&self) -> &[ApproachSide] {
        &self.approach
    }
}

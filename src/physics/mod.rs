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
//! * A compliant link gets a light intermediate body at its root, joined to the link by a
//!   three-axis angular spring (stiffness per link-frame axis), so the link bends under the load
//!   it carries.
//! * Backlash (a play of ±δ between drive and link) is a dead band resolved after each move, in
//!   passes: settle, read the load on each joint; where the load exceeds the joint's friction the
//!   link rests at +δ or −δ on the side the load pushes it to; where it does not (pan and vergence
//!   under gravity along their axes), it rests on the side it was last driven from: −δ after a
//!   move in the positive direction, +δ after a negative one, 0 before the first move. Then settle
//!   again, until no side changes.
//! * A move follows a minimum-jerk profile of every drive, as long as the slowest joint needs at
//!   its URDF velocity limit; then the robot settles: the largest change of any link's position
//!   (m) or orientation (rad) over one step stays below `settle_tolerance` for `settle_steps`
//!   consecutive steps. A simulation that does not settle within `max_settle_steps`, or
//!   diverges, is an error naming the joint and the configuration.
//! * The readout gives every link's pose and the encoder readings, which are the drive positions
//!   (the encoders sit on the drive side of the backlash and compliance).
//!
//! The same robot, parameters and sequence of commands give bit-identical poses: the world is
//! stepped on one thread with Rapier's enhanced determinism.

use std::fmt::Write as _;

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::math::{Matrix as RMatrix, Pose as RPose, Vector as RVector};
use rapier3d_f64::prelude::{
    ActiveCollisionTypes, ColliderBuilder, GenericJointBuilder, InteractionGroups, JointAxesMask,
    MassProperties, MultibodyJointHandle, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle,
};

use crate::check::show;
use crate::model::robot::{JointKind, Link, Robot, Shape};
use crate::truth::nongeometric::{JointPhysics, NonGeometric, ParameterError};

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
        }
    }
}

/// Why the simulation could not give a measurement.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PhysicsError {
    #[error(transparent)]
    Parameters(#[from] ParameterError),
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
        "joint '{joint}' at ({configuration}): its gravity load of {} against a servo stiffness of {} would deflect it by {} {unit}, beyond the {} {unit} the rig simulates (stiffen the servo)",
        show(*load), show(*stiffness), show(*deflection), show(*max)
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
    pub root_from_link: Vec<Isometry3<f64>>,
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

struct Servo {
    handle: MultibodyJointHandle,
    /// Spatial axis of the spring: 0 (linear x) or 3 (angular x).
    axis: usize,
    physics: JointPhysics,
    speed: f64,
}

/// A physical robot in a Rapier world.
pub struct PhysicalRobot {
    world: PhysicsWorld,
    robot: Robot,
    link_bodies: Vec<RigidBodyHandle>,
    servos: Vec<Servo>,
    settings: SimSettings,
    drive: Vec<f64>,
    offsets: Vec<f64>,
    approach: Vec<f64>,
    /// Per joint: the side (±backlash) where the load held the link at the last configuration,
    /// if it was loaded there: the first guess for the next one.
    loaded_side: Vec<Option<f64>>,
    /// m/s², along −z of the root frame.
    gravity: f64,
}

/// Largest static deflection of a servo (load/stiffness) the rig simulates, rad and m: far
/// beyond any real servo's, small enough that the robot still stands where it was commanded.
pub const MAX_DEFLECTION_RAD: f64 = 0.1;
pub const MAX_DEFLECTION_M: f64 = 0.01;

/// Mass below which a link counts as massless and gets a token mass (kg), and that token inertia.
const TOKEN_MASS: f64 = 1e-6;
const TOKEN_INERTIA: f64 = 1e-12;

fn to_pose(iso: &Isometry3<f64>) -> RPose {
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

/// Mass properties of a link in its own frame.
fn mass_properties(link: &Link) -> MassProperties {
    match &link.inertial {
        Some(i) if i.mass > TOKEN_MASS => {
            let r = i
                .link_from_inertial
                .rotation
                .to_rotation_matrix()
                .into_inner();
            let inertia = r * i.inertia * r.transpose();
            MassProperties::with_inertia_matrix(
                to_rvector(&i.link_from_inertial.translation.vector),
                i.mass,
                to_rmatrix(&inertia),
            )
        }
        _ => MassProperties::new(RVector::ZERO, TOKEN_MASS, RVector::splat(TOKEN_INERTIA)),
    }
}

/// The rotation taking +x onto `axis` (Rapier's joints move about/along their frames' x axis).
fn x_onto(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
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
        let bad = |what: &str, v: f64| -> Result<(), PhysicsError> {
            Err(PhysicsError::Settings(format!(
                "{what} must be positive (got {v})"
            )))
        };
        if !(settings.dt.is_finite() && settings.dt > 0.0) {
            bad("dt", settings.dt)?;
        }
        if !(settings.move_dt.is_finite() && settings.move_dt > 0.0) {
            bad("move_dt", settings.move_dt)?;
        }
        if !(settings.damping_ratio.is_finite() && settings.damping_ratio > 0.0) {
            bad("damping_ratio", settings.damping_ratio)?;
        }
        if !(settings.settle_tolerance.is_finite() && settings.settle_tolerance > 0.0) {
            bad("settle_tolerance", settings.settle_tolerance)?;
        }
        if !(settings.default_speed.is_finite() && settings.default_speed > 0.0) {
            bad("default_speed", settings.default_speed)?;
        }
        if settings.settle_steps == 0 || settings.max_settle_steps == 0 {
            return Err(PhysicsError::Settings(
                "settle_steps and max_settle_steps must be at least 1".into(),
            ));
        }

        let mut world = PhysicsWorld::new();
        world.gravity = RVector::new(0.0, 0.0, -params.gravity);
        world.integration_parameters.dt = settings.dt;
        world.integration_parameters.num_solver_iterations = 1;
        let zero = vec![0.0; robot.dof()];
        let poses = robot.root_from_links(&zero);
        let compliance: Vec<Option<[f64; 3]>> = robot
            .links()
            .iter()
            .map(|l| {
                params
                    .links
                    .iter()
                    .rev()
                    .find(|c| c.link == l.name)
                    .map(|c| c.stiffness)
            })
            .collect();

        let mut link_bodies = Vec::with_capacity(robot.links().len());
        let mut root_bodies = Vec::with_capacity(robot.links().len());
        for (i, link) in robot.links().iter().enumerate() {
            let builder = if i == robot.root() {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic()
            };
            let body = builder
                .pose(to_pose(&poses[i]))
                .additional_mass_properties(mass_properties(link))
                .can_sleep(false)
                .build();
            let handle = world.insert_body(body);
            for g in &link.collisions {
                if let Some(c) = collider(&g.shape, &g.link_from_shape) {
                    world.insert_collider(c, Some(handle));
                }
            }
            link_bodies.push(handle);
            // A compliant link hangs from a light body at its root.
            let root_body = if compliance[i].is_some() {
                let mass = link.inertial.as_ref().map_or(TOKEN_MASS, |m| m.mass) * 1e-3;
                let body = RigidBodyBuilder::dynamic()
                    .pose(to_pose(&poses[i]))
                    .additional_mass_properties(MassProperties::new(
                        RVector::ZERO,
                        mass.max(TOKEN_MASS),
                        RVector::splat((mass * 1e-4).max(TOKEN_INERTIA)),
                    ))
                    .can_sleep(false)
                    .build();
                world.insert_body(body)
            } else {
                handle
            };
            root_bodies.push(root_body);
        }

        let mut servo_slots: Vec<Option<Servo>> = (0..robot.dof()).map(|_| None).collect();
        let mut compliant_handles = Vec::new();
        for &j in robot.joint_order() {
            let joint = &robot.joints()[j];
            let (p, c) = robot.joint_links(j);
            let b = x_onto(&joint.kind.axis().map_or(Vector3::x(), |a| a.into_inner()));
            let frame1 =
                joint.parent_from_joint * Isometry3::from_parts(Translation3::identity(), b);
            let frame2 = Isometry3::from_parts(Translation3::identity(), b);
            let mask = match joint.kind {
                JointKind::Revolute { .. } | JointKind::Continuous { .. } => {
                    JointAxesMask::LOCKED_REVOLUTE_AXES
                }
                JointKind::Prismatic { .. } => JointAxesMask::LOCKED_PRISMATIC_AXES,
                JointKind::Fixed => JointAxesMask::LOCKED_FIXED_AXES,
            };
            let generic = GenericJointBuilder::new(mask)
                .local_frame1(to_pose(&frame1))
                .local_frame2(to_pose(&frame2))
                .contacts_enabled(false)
                .build();
            let handle = world
                .multibody_joints
                .insert(link_bodies[p], root_bodies[c], generic, true)
                .ok_or_else(|| PhysicsError::Build(joint.name.clone()))?;
            if let Some(m) = robot.movable_index(j) {
                let physics = params.joint(robot, m);
                let speed = joint
                    .kind
                    .limits()
                    .map(|l| l.velocity)
                    .filter(|v| v.is_finite() && *v > 0.0)
                    .unwrap_or(settings.default_speed);
                servo_slots[m] = Some(Servo {
                    handle,
                    axis: if matches!(joint.kind, JointKind::Prismatic { .. }) {
                        0
                    } else {
                        3
                    },
                    physics,
                    speed,
                });
            }
            if let Some(k) = compliance[c] {
                let spherical = GenericJointBuilder::new(JointAxesMask::LIN_AXES)
                    .contacts_enabled(false)
                    .build();
                let h = world
                    .multibody_joints
                    .insert(root_bodies[c], link_bodies[c], spherical, true)
                    .ok_or_else(|| PhysicsError::Build(format!("{} (compliance)", joint.name)))?;
                compliant_handles.push((h, k));
            }
        }
        let servos: Vec<Servo> = servo_slots
            .into_iter()
            .map(|s| s.expect("every movable joint has a servo"))
            .collect();

        // One step of zero length makes Rapier compute the mass properties.
        world.integration_parameters.dt = 0.0;
        world.step();
        world.integration_parameters.dt = settings.dt;
        for s in &servos {
            let (mb, link) = world
                .multibody_joints
                .get_mut(s.handle)
                .expect("servo joint");
            mb.link_mut(link).expect("servo link").joint.set_spring(
                s.axis,
                s.physics.stiffness,
                0.0,
            );
        }
        for (h, k) in &compliant_handles {
            let (mb, link) = world.multibody_joints.get_mut(*h).expect("compliant joint");
            let joint = &mut mb.link_mut(link).expect("compliant link").joint;
            for (a, stiffness) in k.iter().enumerate() {
                joint.set_spring(3 + a, *stiffness, 0.0);
            }
        }
        // Critical damping of every sprung degree of freedom, from its effective inertia.
        let any_joint = servos
            .first()
            .map(|s| s.handle)
            .or_else(|| compliant_handles.first().map(|c| c.0));
        if let Some(h) = any_joint {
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
                    mb.damping_mut()[dof] =
                        2.0 * settings.damping_ratio * (k / inv_inertia[dof]).sqrt();
                }
            }
        }
        let n = robot.dof();
        let mut physical = PhysicalRobot {
            world,
            robot: robot.clone(),
            link_bodies,
            servos,
            settings,
            drive: vec![0.0; n],
            offsets: vec![0.0; n],
            approach: vec![0.0; n],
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

    fn describe(&self, q: &[f64]) -> String {
        let mut s = String::new();
        for (m, v) in q.iter().enumerate() {
            if m > 0 {
                s.push_str(", ");
            }
            let _ = write!(s, "{}={}", self.robot.movable(m).name, show(*v));
        }
        s
    }

    fn set_rests(&mut self, drive: &[f64]) {
        for (m, s) in self.servos.iter().enumerate() {
            let (mb, link) = self
                .world
                .multibody_joints
                .get_mut(s.handle)
                .expect("servo");
            mb.link_mut(link).expect("servo link").joint.set_spring(
                s.axis,
                s.physics.stiffness,
                drive[m] + self.offsets[m],
            );
        }
    }

    fn link_side(&self) -> Vec<f64> {
        self.servos
            .iter()
            .map(|s| {
                let (mb, link) = self.world.multibody_joints.get(s.handle).expect("servo");
                mb.link(link).expect("servo link").joint().coords()[s.axis]
            })
            .collect()
    }

    fn poses(&self) -> Vec<Isometry3<f64>> {
        self.link_bodies
            .iter()
            .map(|h| Isometry3::from(*self.world.bodies[*h].position()))
            .collect()
    }

    /// The joint whose child link moved most between two pose sets.
    fn busiest_joint(&self, before: &[Isometry3<f64>], after: &[Isometry3<f64>]) -> String {
        let mut best = (f64::NEG_INFINITY, self.robot.root());
        for (i, (a, b)) in before.iter().zip(after).enumerate() {
            let d = pose_change(a, b);
            let d = if d.is_finite() { d } else { f64::INFINITY };
            if d > best.0 {
                best = (d, i);
            }
        }
        let link = best.1;
        match self.robot.parent_joint(link) {
            Some(j) => {
                // Name the movable joint that carries the link.
                match self.robot.last_movable_of_link(link) {
                    Some(m) => self.robot.movable(m).name.clone(),
                    None => self.robot.joints()[j].name.clone(),
                }
            }
            None => self.robot.links()[link].name.clone(),
        }
    }

    fn step(&mut self, q: &[f64], steps: usize) -> Result<Vec<Isometry3<f64>>, PhysicsError> {
        let before = self.poses();
        self.world.step();
        let after = self.poses();
        let runaway = after.iter().any(|p| {
            !p.translation.vector.iter().all(|v| v.is_finite())
                || !p.rotation.coords.iter().all(|v| v.is_finite())
                || p.translation.vector.norm() > 1e3
        });
        if runaway {
            return Err(PhysicsError::Diverged {
                joint: self.busiest_joint(&before, &after),
                configuration: self.describe(q),
                steps,
            });
        }
        Ok(after)
    }

    /// Steps until settled; returns the steps taken.
    fn settle(&mut self, q: &[f64]) -> Result<usize, PhysicsError> {
        let mut still = 0;
        let mut prev = self.poses();
        for steps in 1..=self.settings.max_settle_steps {
            let now = self.step(q, steps)?;
            let change = prev
                .iter()
                .zip(&now)
                .map(|(a, b)| pose_change(a, b))
                .fold(0.0, f64::max);
            still = if change < self.settings.settle_tolerance {
                still + 1
            } else {
                0
            };
            if still >= self.settings.settle_steps {
                return Ok(steps);
            }
            if steps == self.settings.max_settle_steps {
                return Err(PhysicsError::NotSettled {
                    joint: self.busiest_joint(&prev, &now),
                    configuration: self.describe(q),
                    steps,
                    change,
                });
            }
            prev = now;
        }
        unreachable!("the loop returns")
    }

    /// Moves the drives to `q` (one value per movable joint, URDF units), settles, resolves the
    /// backlash, and reads the robot out.
    pub fn move_to(&mut self, q: &[f64]) -> Result<Readout, PhysicsError> {
        let n = self.robot.dof();
        if q.len() != n {
            return Err(PhysicsError::WrongLength {
                expected: n,
                got: q.len(),
            });
        }
        for (m, &v) in q.iter().enumerate() {
            let joint = self.robot.movable(m);
            if !v.is_finite() {
                return Err(PhysicsError::NotFinite {
                    joint: joint.name.clone(),
                    value: v,
                });
            }
            let crate::model::robot::JointRange { lower, upper } = joint.range();
            let slack = 1e-9 * (upper - lower).abs().max(1.0);
            if v < lower - slack || v > upper + slack {
                return Err(PhysicsError::OutsideLimits {
                    joint: joint.name.clone(),
                    value: v,
                    lower,
                    upper,
                });
            }
        }
        // The servos must hold the robot up: a deflection beyond the small-deflection range the
        // rig models (load/stiffness) is a robot that falls over, not a calibration problem, and
        // would only ring for thousands of steps.
        let predicted = static_loads(&self.robot, q, self.gravity);
        for (m, load) in predicted.iter().enumerate() {
            let rotary = self.robot.movable(m).kind.is_rotary();
            let deflection = load.abs() / self.servos[m].physics.stiffness;
            let max = if rotary {
                MAX_DEFLECTION_RAD
            } else {
                MAX_DEFLECTION_M
            };
            if deflection > max {
                return Err(PhysicsError::TooCompliant {
                    joint: self.robot.movable(m).name.clone(),
                    configuration: self.describe(q),
                    load: *load,
                    stiffness: self.servos[m].physics.stiffness,
                    deflection,
                    max,
                    unit: if rotary { "rad" } else { "m" },
                });
            }
        }
        let start = self.drive.clone();
        for m in 0..n {
            let distance = (q[m] - start[m]).abs();
            let speed = self.servos[m].speed;
            let seconds = 1.875 * distance / speed;
            if seconds > self.settings.max_move_s {
                return Err(PhysicsError::MoveTooLong {
                    joint: self.robot.movable(m).name.clone(),
                    distance,
                    speed,
                    seconds,
                    max_seconds: self.settings.max_move_s,
                });
            }
        }
        for m in 0..n {
            let delta = q[m] - start[m];
            if delta.abs() > 1e-12 {
                self.approach[m] = delta.signum();
            }
        }
        // The move: minimum-jerk profiles, as long as the slowest joint needs.
        let duration = (0..n)
            .map(|m| 1.875 * (q[m] - start[m]).abs() / self.servos[m].speed)
            .fold(0.0, f64::max);
        let move_steps = (duration / self.settings.move_dt).ceil() as usize;
        let mut steps = 0;
        let mut cmd = start.clone();
        self.world.integration_parameters.dt = self.settings.move_dt;
        for i in 1..=move_steps {
            let t = i as f64 / move_steps as f64;
            let s = t * t * t * (10.0 - 15.0 * t + 6.0 * t * t);
            for m in 0..n {
                cmd[m] = start[m] + (q[m] - start[m]) * s;
            }
            self.set_rests(&cmd);
            steps += 1;
            if let Err(e) = self.step(q, steps) {
                self.world.integration_parameters.dt = self.settings.dt;
                return Err(e);
            }
        }
        self.world.integration_parameters.dt = self.settings.dt;
        self.drive = q.to_vec();
        // Settle, then resolve the play, until no joint changes side. First guess: the side the
        // load held a joint on last time, else the side it was driven from.
        let hysteresis: Vec<f64> = (0..n)
            .map(|m| -self.servos[m].physics.backlash * self.approach[m])
            .collect();
        let mut offsets: Vec<f64> = (0..n)
            .map(|m| {
                let p = self.servos[m].physics;
                // The kinematic prediction is good to about 1 %: trust it outside a ±2 % band.
                let load = predicted[m].abs();
                if load > 1.02 * p.friction {
                    p.backlash * predicted[m].signum()
                } else if load < 0.98 * p.friction {
                    hysteresis[m]
                } else {
                    self.loaded_side[m].unwrap_or(hysteresis[m])
                }
            })
            .collect();
        let mut passes = 0;
        loop {
            passes += 1;
            self.offsets = offsets.clone();
            self.set_rests(q);
            steps += self.settle(q)?;
            let link = self.link_side();
            let mut changed = None;
            for m in 0..n {
                let p = self.servos[m].physics;
                if p.backlash == 0.0 {
                    continue;
                }
                let rest = q[m] + self.offsets[m];
                let load = p.stiffness * (link[m] - rest);
                let side = if load.abs() > p.friction {
                    p.backlash * load.signum()
                } else {
                    hysteresis[m]
                };
                self.loaded_side[m] = (load.abs() > p.friction).then_some(side);
                if side != offsets[m] {
                    offsets[m] = side;
                    changed = changed.or(Some(m));
                }
            }
            match changed {
                None => break,
                Some(m) if passes >= self.settings.max_backlash_passes => {
                    return Err(PhysicsError::BacklashUnresolved {
                        joint: self.robot.movable(m).name.clone(),
                        configuration: self.describe(q),
                        passes,
                    });
                }
                Some(_) => {}
            }
        }
        Ok(Readout {
            root_from_link: self.poses(),
            encoder: self.drive.clone(),
            link_side: self.link_side(),
            move_steps,
            settle_steps: steps - move_steps,
            passes,
        })
    }
}

/// The static gravity load on every movable joint at configuration `q`, from the rigid
/// kinematics: the torque about a revolute joint's axis (N·m) or the force along a prismatic
/// joint's axis (N) that gravity exerts on everything the joint carries. Positive loads push
/// the joint towards positive values.
pub fn static_loads(robot: &Robot, q: &[f64], gravity: f64) -> Vec<f64> {
    let poses = robot.root_from_links(q);
    let g = Vector3::new(0.0, 0.0, -gravity);
    let mut loads = vec![0.0; robot.dof()];
    for (m, load) in loads.iter_mut().enumerate() {
        let j = robot.movable_joints()[m];
        let joint = &robot.joints()[j];
        let (parent, _) = robot.joint_links(j);
        let frame = poses[parent] * joint.parent_from_joint;
        let axis = frame.rotation * robot.movable_axis(m).into_inner();
        let origin = frame.translation.vector;
        for (i, link) in robot.links().iter().enumerate() {
            let Some(inertial) = &link.inertial else {
                continue;
            };
            if !robot.link_moves_with(i, m) {
                continue;
            }
            let com = (poses[i] * inertial.link_from_inertial).translation.vector;
            let force = g * inertial.mass;
            *load += if joint.kind.is_rotary() {
                axis.dot(&(com - origin).cross(&force))
            } else {
                axis.dot(&force)
            };
        }
    }
    loads
}

/// The larger of the translation change (m) and rotation change (rad) between two poses.
pub fn pose_change(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    let dt = (a.translation.vector - b.translation.vector).norm();
    let dr = (a.rotation.inverse() * b.rotation).imag().norm() * 2.0;
    dt.max(dr)
}

/// A collider for a URDF shape (URDF cylinders and capsules lie along z, Rapier's along y).
fn collider(shape: &Shape, link_from_shape: &Isometry3<f64>) -> Option<ColliderBuilder> {
    let along_z = Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    let (builder, pose) = match shape {
        Shape::Box { size } => (
            ColliderBuilder::cuboid(size.x / 2.0, size.y / 2.0, size.z / 2.0),
            *link_from_shape,
        ),
        Shape::Cylinder { radius, length } => (
            ColliderBuilder::cylinder(length / 2.0, *radius),
            link_from_shape * along_z,
        ),
        Shape::Capsule { radius, length } => (
            ColliderBuilder::capsule_y(length / 2.0, *radius),
            link_from_shape * along_z,
        ),
        Shape::Sphere { radius } => (ColliderBuilder::ball(*radius), *link_from_shape),
        Shape::Mesh { .. } => return None,
    };
    Some(
        builder
            .position(to_pose(&pose))
            .density(0.0)
            .collision_groups(InteractionGroups::none())
            .active_collision_types(ActiveCollisionTypes::empty()),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::robot::Inertial;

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
        let mp = mass_properties(&link);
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

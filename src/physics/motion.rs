//! Moving the physical robot: [`PhysicalRobot::move_to`] checks the command, drives every joint
//! along a minimum-jerk profile, then settles and resolves the backlash ([`super::backlash`]);
//! and the stepping and settling underneath, with the errors that name the joint that moves.

use std::fmt::Write as _;

use nalgebra::Isometry3;

use crate::check::show;
use crate::model::robot::JointRange;

use super::{PhysicalRobot, PhysicsError, Readout};
use crate::model::loads::static_loads;

impl PhysicalRobot {
    /// Moves the drives to `q` (one value per movable joint, URDF units), settles, resolves the
    /// backlash, and reads the robot out.
    pub fn move_to(&mut self, q: &[f64]) -> Result<Readout, PhysicsError> {
        self.check_command(q)?;
        let predicted = static_loads(&self.robot, q, self.gravity);
        self.check_deflections(q, &predicted)?;
        let move_steps = self.drive_to(q)?;
        let settled = self.resolve_backlash(q, &predicted)?;
        Ok(Readout {
            root_from_link: self.poses(),
            encoder: self.drive.clone(),
            link_side: self.link_side(),
            move_steps,
            settle_steps: settled.settle_steps,
            passes: settled.passes,
        })
    }

    /// One finite value per movable joint, each within the joint's limits (to 1e-9 of the range).
    fn check_command(&self, q: &[f64]) -> Result<(), PhysicsError> {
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
            let JointRange { lower, upper } = joint.range();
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
        Ok(())
    }

    /// Drives from the current drive positions to `q` with the move time step; returns the
    /// steps taken. The drive positions become `q` only once the move has succeeded.
    fn drive_to(&mut self, q: &[f64]) -> Result<usize, PhysicsError> {
        let start = self.drive.clone();
        let duration = self.move_duration(q, &start)?;
        crate::model::robot::track_approach(&mut self.approach, &start, q);
        if self.settings.warm_start {
            // Where the move ends and from which side each joint arrives are all a measurement
            // sees; the settling starts from the predicted equilibrium (`place_at_equilibrium`).
            self.drive = q.to_vec();
            return Ok(0);
        }
        let move_steps = (duration / self.settings.move_dt).ceil() as usize;
        self.world.integration_parameters.dt = self.settings.move_dt;
        let moved = self.follow_minimum_jerk(q, &start, move_steps);
        self.world.integration_parameters.dt = self.settings.dt;
        moved?;
        self.drive = q.to_vec();
        Ok(move_steps)
    }

    /// The time the slowest joint needs to go from `start` to `q` on a minimum-jerk profile at
    /// its speed (s); an error if any joint would need more than `max_move_s`.
    fn move_duration(&self, q: &[f64], start: &[f64]) -> Result<f64, PhysicsError> {
        let mut duration: f64 = 0.0;
        for (m, servo) in self.servos.iter().enumerate() {
            let distance = (q[m] - start[m]).abs();
            // A minimum-jerk profile peaks at 1.875 times its mean speed.
            let seconds = 1.875 * distance / servo.speed;
            if seconds > self.settings.max_move_s {
                return Err(PhysicsError::MoveTooLong {
                    joint: self.robot.movable(m).name.clone(),
                    distance,
                    speed: servo.speed,
                    seconds,
                    max_seconds: self.settings.max_move_s,
                });
            }
            duration = duration.max(seconds);
        }
        Ok(duration)
    }

    /// Steps the world `move_steps` times, the servos' rests following the minimum-jerk profile
    /// from `start` to `q`.
    fn follow_minimum_jerk(
        &mut self,
        q: &[f64],
        start: &[f64],
        move_steps: usize,
    ) -> Result<(), PhysicsError> {
        let mut command = start.to_vec();
        for i in 1..=move_steps {
            let t = i as f64 / move_steps as f64;
            let s = t * t * t * (10.0 - 15.0 * t + 6.0 * t * t);
            for (c, (to, from)) in command.iter_mut().zip(q.iter().zip(start)) {
                *c = from + (to - from) * s;
            }
            self.set_rests(&command);
            self.step(q, i)?;
        }
        Ok(())
    }

    /// Puts the robot at its predicted static equilibrium for drive positions `q`, at rest:
    /// every servo joint at the drive plus the backlash offset plus the deflection
    /// `load / stiffness` under the `predicted` static loads, and every compliant link bent by
    /// `torque / stiffness` about each of its axes under the gravity torque it carries there.
    pub(super) fn place_at_equilibrium(&mut self, q: &[f64], predicted: &[f64]) {
        let servo_at = |loads: &[f64]| -> Vec<f64> {
            (self.servos.iter().enumerate())
                .map(|(m, s)| q[m] + self.offsets[m] + loads[m] / s.physics.stiffness)
                .collect()
        };
        // The loads move with the deflections and bending they cause: a few fixed-point steps
        // (each gains the ratio of deflection to lever, about 1e-3).
        let mut servo_targets = servo_at(predicted);
        let mut bends = vec![0.0; self.compliant.len()];
        let g = crate::model::loads::down_root_z(self.gravity);
        for _ in 0..4 {
            let poses = self.bent_poses(&servo_targets, &bends);
            let mut loads = crate::model::loads::static_loads_at(&self.robot, &poses, &g);
            self.add_light_body_loads(&poses, &mut loads);
            // A compliant link's three axes follow each other: one torque serves them.
            let mut torque = None;
            for (b, c) in bends.iter_mut().zip(&self.compliant) {
                let t = match torque {
                    Some((link, t)) if link == c.link => t,
                    _ => {
                        let t = crate::model::loads::link_load(&self.robot, &poses, &g, c.link);
                        torque = Some((c.link, t));
                        t
                    }
                };
                *b = t[c.axis] / c.stiffness;
            }
            servo_targets = servo_at(&loads);
        }
        let mut targets: Vec<(rapier3d_f64::prelude::MultibodyJointHandle, usize, f64)> =
            (self.servos.iter().zip(&servo_targets))
                .map(|(s, &t)| (s.handle, s.axis, t))
                .collect();
        for (c, b) in self.compliant.iter().zip(&bends) {
            targets.push((c.handle, 3, *b));
        }
        let Some(first) = targets.first().map(|t| t.0) else {
            return;
        };
        // The handles come from building this world, which never removes a joint, and the robot
        // is one tree, hence one multibody (as `insert::set_critical_damping` relies on): every
        // handle finds its link in the multibody `first` finds.
        let world = &mut self.world;
        let links: Vec<(usize, usize, f64)> = (targets.iter())
            .map(|(h, axis, t)| (world.multibody_joints.get(*h).expect("joint").1, *axis, *t))
            .collect();
        let (mb, _) = world.multibody_joints.get_mut(first).expect("joint");
        let mut disp = vec![0.0; mb.ndofs()];
        for (link, axis, target) in links {
            let l = mb.link(link).expect("joint link");
            disp[l.assembly_id()] = target - l.joint().coords()[axis];
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(&world.bodies, false);
        mb.update_rigid_bodies(&mut world.bodies, true);
    }

    /// Adds to `loads` (per movable joint) the weight of the light bodies under the compliant
    /// links (one per spring axis, at the link's origin), which the URDF's inertials lack.
    fn add_light_body_loads(&self, poses: &[Isometry3<f64>], loads: &mut [f64]) {
        let g = crate::model::loads::down_root_z(self.gravity);
        for c in &self.compliant {
            let at = poses[c.link].translation.vector;
            for (m, load) in loads.iter_mut().enumerate() {
                if !self.robot.link_moves_with(c.link, m) {
                    continue;
                }
                let (axis, origin) = crate::model::loads::axis_in_root(&self.robot, poses, m);
                let force = g * c.light_mass;
                *load += if self.robot.movable(m).kind.is_rotary() {
                    axis.dot(&(at - origin).cross(&force))
                } else {
                    axis.dot(&force)
                };
            }
        }
    }

    /// Every link's pose (root frame) with the link-side joint values `q` and each compliant
    /// link bent by `bends` (per compliant axis, in `self.compliant`'s order: about x, then y,
    /// then z of the link frame, as the spring's joints chain them) about its origin.
    fn bent_poses(&self, q: &[f64], bends: &[f64]) -> Vec<Isometry3<f64>> {
        let mut poses = self.robot.root_from_links(q);
        for (c, b) in self.compliant.iter().zip(bends) {
            let axis = match c.axis {
                0 => nalgebra::Vector3::x_axis(),
                1 => nalgebra::Vector3::y_axis(),
                _ => nalgebra::Vector3::z_axis(),
            };
            let at = poses[c.link];
            let turn =
                at * Isometry3::from_parts(
                    nalgebra::Translation3::identity(),
                    nalgebra::UnitQuaternion::from_axis_angle(&axis, *b),
                ) * at.inverse();
            for (l, p) in self.robot.link_indices().zip(poses.iter_mut()) {
                if crate::model::loads::link_is_below(&self.robot, l, c.link) {
                    *p = turn * *p;
                }
            }
        }
        poses
    }

    /// `q` in words, for error messages: `name=value, …`.
    pub(super) fn configuration_text(&self, q: &[f64]) -> String {
        let mut s = String::new();
        for (m, v) in q.iter().enumerate() {
            if m > 0 {
                s.push_str(", ");
            }
            let _ = write!(s, "{}={}", self.robot.movable(m).name, show(*v));
        }
        s
    }

    /// Puts every servo's spring at rest at `drive` plus its backlash offset.
    pub(super) fn set_rests(&mut self, drive: &[f64]) {
        for (m, s) in self.servos.iter().enumerate() {
            // The servo handles come from building this world, which never removes a joint.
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

    /// The joint values on the link side, per movable joint.
    pub(super) fn link_side(&self) -> Vec<f64> {
        self.servos
            .iter()
            .map(|s| {
                // As in `set_rests`.
                let (mb, link) = self.world.multibody_joints.get(s.handle).expect("servo");
                mb.link(link).expect("servo link").joint().coords()[s.axis]
            })
            .collect()
    }

    /// Every link's pose in the root frame.
    fn poses(&self) -> Vec<Isometry3<f64>> {
        self.link_bodies
            .iter()
            .map(|h| Isometry3::from(*self.world.bodies[*h].position()))
            .collect()
    }

    /// The joint whose child link moved most between two pose sets.
    fn busiest_joint(&self, before: &[Isometry3<f64>], after: &[Isometry3<f64>]) -> String {
        let mut best = (f64::NEG_INFINITY, self.robot.root());
        for (i, (a, b)) in self.robot.link_indices().zip(before.iter().zip(after)) {
            let d = pose_change(a, b);
            let d = if d.is_finite() { d } else { f64::INFINITY };
            if d > best.0 {
                best = (d, i);
            }
        }
        let link = best.1;
        match self.robot.parent_joint(link) {
            // Name the movable joint that carries the link.
            Some(j) => match self.robot.last_movable_of_link(link) {
                Some(m) => self.robot.movable(m).name.clone(),
                None => self.robot.joint(j).name.clone(),
            },
            None => self.robot.link(link).name.clone(),
        }
    }

    /// One step of the world; an error if any link became non-finite or ran off beyond 1 km.
    /// `steps` (the steps so far, this one included) and `q` are for the message.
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
                configuration: self.configuration_text(q),
                steps,
            });
        }
        Ok(after)
    }

    /// Steps until settled (see the module docs of [`super`]); returns the steps taken.
    pub(super) fn settle(&mut self, q: &[f64]) -> Result<usize, PhysicsError> {
        let mut still = 0;
        let mut prev = self.poses();
        let mut steps = 0;
        loop {
            steps += 1;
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
            if steps >= self.settings.max_settle_steps {
                return Err(PhysicsError::NotSettled {
                    joint: self.busiest_joint(&prev, &now),
                    configuration: self.configuration_text(q),
                    steps,
                    change,
                });
            }
            prev = now;
        }
    }
}

/// The larger of the translation change (m) and rotation change (rad) between two poses.
pub fn pose_change(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    let dt = (a.translation.vector - b.translation.vector).norm();
    let dr = (a.rotation.inverse() * b.rotation).imag().norm() * 2.0;
    dt.max(dr)
}

//! Static gravity loads from the rigid kinematics ([`static_loads`]): the backlash's first guess
//! of each joint's side, and the check that the servos hold the robot up (a deflection beyond
//! [`MAX_DEFLECTION_RAD`] or [`MAX_DEFLECTION_M`] is a robot that falls over, not a calibration
//! problem, and would only ring for thousands of steps).

use nalgebra::Vector3;

use crate::model::robot::Robot;

use super::{PhysicalRobot, PhysicsError};

/// Largest static deflection of a servo (load/stiffness) the rig simulates, rad and m: far
/// beyond any real servo's, small enough that the robot still stands where it was commanded.
pub const MAX_DEFLECTION_RAD: f64 = 0.1;
pub const MAX_DEFLECTION_M: f64 = 0.01;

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

impl PhysicalRobot {
    /// An error naming the first joint whose servo the `predicted` static loads at `q` would
    /// deflect beyond the small-deflection range the rig models.
    pub(super) fn check_deflections(
        &self,
        q: &[f64],
        predicted: &[f64],
    ) -> Result<(), PhysicsError> {
        for (m, load) in predicted.iter().enumerate() {
            let rotary = self.robot.movable(m).kind.is_rotary();
            let stiffness = self.servos[m].physics.stiffness;
            let deflection = load.abs() / stiffness;
            let max = if rotary {
                MAX_DEFLECTION_RAD
            } else {
                MAX_DEFLECTION_M
            };
            if deflection > max {
                return Err(PhysicsError::TooCompliant {
                    joint: self.robot.movable(m).name.clone(),
                    configuration: self.configuration_text(q),
                    load: *load,
                    stiffness,
                    deflection,
                    max,
                    unit: if rotary { "rad" } else { "m" },
                });
            }
        }
        Ok(())
    }
}

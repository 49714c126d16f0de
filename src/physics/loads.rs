//! The check that the servos hold the robot up, from the static gravity loads of the rigid
//! kinematics ([`crate::model::loads::static_loads`], also the backlash's first guess of each
//! side): a deflection beyond [`MAX_DEFLECTION_RAD`] or [`MAX_DEFLECTION_M`] is a robot that
//! falls over, not a calibration problem, and would only ring for thousands of steps. The same
//! bound, with the effort limits, caps the payloads a plan may carry ([`payload_limits`]).

use super::{PhysicalRobot, PhysicsError};
use crate::model::payload::{LoadLimit, effort_limits};
use crate::model::robot::{Motion, Robot};
use crate::truth::nongeometric::NonGeometric;

/// Largest static deflection of a servo (load/stiffness) the rig simulates, rad and m: far
/// beyond any real servo's, small enough that the robot still stands where it was commanded.
pub const MAX_DEFLECTION_RAD: f64 = 0.1;
pub const MAX_DEFLECTION_M: f64 = 0.01;

/// The largest load a payload may put on each movable joint of `robot`: the smaller of its
/// URDF effort limit and, with physics `params`, the load its servo deflects by the largest
/// deflection the rig simulates (0: none).
pub fn payload_limits(robot: &Robot, params: Option<&NonGeometric>) -> Vec<(f64, LoadLimit)> {
    let mut limits = effort_limits(robot);
    let Some(params) = params else {
        return limits;
    };
    for (m, limit) in limits.iter_mut().enumerate() {
        let max = match robot.movable_motion(m) {
            Motion::Rotary => MAX_DEFLECTION_RAD,
            Motion::Linear => MAX_DEFLECTION_M,
        };
        let held = params.joint(robot, m).stiffness * max;
        if held.is_finite() && held > 0.0 && (limit.0 <= 0.0 || held < limit.0) {
            *limit = (held, LoadLimit::Deflection);
        }
    }
    limits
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
            let motion = self.robot.movable_motion(m);
            let stiffness = self.servos[m].physics.stiffness;
            let deflection = load.abs() / stiffness;
            let max = match motion {
                Motion::Rotary => MAX_DEFLECTION_RAD,
                Motion::Linear => MAX_DEFLECTION_M,
            };
            if deflection > max {
                return Err(PhysicsError::TooCompliant {
                    joint: self.robot.movable(m).name.clone(),
                    configuration: self.configuration_text(q),
                    load: *load,
                    stiffness,
                    deflection,
                    max,
                    unit: motion.unit(),
                });
            }
        }
        Ok(())
    }
}

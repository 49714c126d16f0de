//! Method-I, the closed-form point method of Shih, Hung and Lin (1998), for any tree of revolute
//! and prismatic joints (docs/MATH.md §2–3): a line (prismatic) or a circle with known angles
//! (revolute) fitted ([`crate::identify::fit`]) to each joint's pseudo points, joint by joint
//! through the base-first procedure it shares with the pose methods
//! ([`crate::identify::base_first`]).

use crate::identify::base_first::base_first;
use crate::identify::checks::FitInput;
use crate::identify::fit::{JointFitResult, fit_circle, fit_line};
use crate::identify::{Identification, IdentifyError};
use crate::measure::measurement::MeasurementSet;
use crate::model::robot::Robot;

/// Identifies every joint and end of `robot` (only its structure is used) from `data` with the
/// point method.
pub fn point_method(robot: &Robot, data: &MeasurementSet) -> Result<Identification, IdentifyError> {
    base_first(robot, data, |input| point_fit(robot, input))
}

/// Method-I's fit of joint `input.k`: a circle with known angles (revolute) or a line
/// (prismatic) through its pseudo points.
pub fn point_fit(robot: &Robot, input: &FitInput<'_>) -> Result<JointFitResult, IdentifyError> {
    let joint = robot.movable(input.k);
    if joint.kind.is_rotary() {
        fit_circle(&input.points, &input.values).ok_or(IdentifyError::Degenerate {
            joint: joint.name.clone(),
            what: "circle",
        })
    } else {
        fit_line(&input.points, &input.values).ok_or(IdentifyError::Degenerate {
            joint: joint.name.clone(),
            what: "line",
        })
    }
}

//! Units a measurement file's header names (docs/guide/measurement-file.md): a point or joint
//! column may carry its unit as a suffix, `x_mm` or `x_m` for a coordinate (and a payload's
//! offset, `payload_x_mm`), `NAME_deg` or
//! `NAME_rad` for a revolute joint, `NAME_mm` or `NAME_m` for a prismatic one; without one the
//! column is in SI (m, rad). The reader multiplies each value by its column's factor to SI.

use super::values::POINT_COLUMNS;
use crate::model::robot::names::PAYLOAD_COLUMNS;
use crate::model::robot::{Motion, Robot};

/// What a column with a unit suffix holds: the quantity's plain column name and the factor that
/// takes its values to SI.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    pub column: String,
    pub to_si: f64,
}

/// The quantity and factor of `header` when it carries a unit suffix (`None`: no suffix this
/// module reads, or a movable joint's own name); an error naming the unit a joint takes when
/// the suffix does not fit its motion.
pub fn unit_of(header: &str, robot: &Robot) -> Result<Option<Unit>, String> {
    let names = robot.movable_names();
    if names.contains(&header) {
        return Ok(None);
    }
    let unit = |column: &str, to_si: f64| {
        Some(Unit {
            column: column.to_string(),
            to_si,
        })
    };
    for (suffix, to_si) in [("_mm", 1e-3), ("_m", 1.0)] {
        if let Some(stem) = header
            .strip_suffix(suffix)
            .filter(|s| POINT_COLUMNS.contains(s) || PAYLOAD_COLUMNS[2..].contains(s))
        {
            return Ok(unit(stem, to_si));
        }
    }
    for suffix in ["_deg", "_rad", "_mm", "_m"] {
        let Some(stem) = header.strip_suffix(suffix) else {
            continue;
        };
        let Some(m) = names.iter().position(|n| *n == stem) else {
            continue;
        };
        let to_si = match (robot.movable_motion(m), suffix) {
            (Motion::Rotary, "_deg") => 1f64.to_radians(),
            (Motion::Rotary, "_rad") | (Motion::Linear, "_m") => 1.0,
            (Motion::Linear, "_mm") => 1e-3,
            (Motion::Rotary, _) => {
                return Err(format!(
                    "column '{header}': joint '{stem}' is revolute: give its values in degrees ('{stem}_deg') or radians ('{stem}_rad', or '{stem}')"
                ));
            }
            (Motion::Linear, _) => {
                return Err(format!(
                    "column '{header}': joint '{stem}' is prismatic: give its values in millimetres ('{stem}_mm') or metres ('{stem}_m', or '{stem}')"
                ));
            }
        };
        return Ok(unit(stem, to_si));
    }
    Ok(None)
}

//! What `rig compensate` writes and prints: the robot program ([`program_csv`]: one row per
//! step, waypoints and targets, every joint in the controller's values, degrees or mm) and its
//! summary ([`program_text`]: the steps, and how far the nominal model's commands would be).

use std::fmt::Write as _;

use super::{ReportError, format_err};
use crate::experiment::program::{ProgramTarget, Step};
use crate::model::coupling::Couplings;
use crate::model::robot::{Motion, Robot};

/// Steps the printed summary lists before it says how many more `--out` holds.
const SHOWN_STEPS: usize = 20;

/// Every joint's column, the unit in its name (`elbow_deg`, `table_x_mm`).
fn joint_columns(robot: &Robot) -> Vec<String> {
    (0..robot.dof())
        .map(|m| {
            let unit = match robot.movable_motion(m) {
                Motion::Rotary => "deg",
                Motion::Linear => "mm",
            };
            format!("{}_{unit}", robot.movable(m).name)
        })
        .collect()
}

/// A step's joint values in the controller's values (through `couplings`) and user units.
fn controller_values(robot: &Robot, couplings: &Couplings, q: &[f64]) -> Vec<f64> {
    (couplings.file_from_urdf(q).iter().enumerate())
        .map(|(m, v)| v / robot.movable_motion(m).user_scale())
        .collect()
}

/// The program as CSV: `step, kind (waypoint or target), target, line, x_mm, y_mm, z_mm` (the
/// target as the targets file gives it) and every joint's command.
pub fn program_csv(
    robot: &Robot,
    couplings: &Couplings,
    ends: &[String],
    targets: &[ProgramTarget],
    steps: &[Step],
) -> Result<String, ReportError> {
    let err = format_err("the program");
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = ["step", "kind", "target", "line", "x_mm", "y_mm", "z_mm"]
        .map(String::from)
        .to_vec();
    header.extend(joint_columns(robot));
    w.write_record(&header).map_err(|e| err(&e))?;
    for (i, step) in steps.iter().enumerate() {
        let mut row = vec![(i + 1).to_string()];
        match step.target.and_then(|k| targets.get(k)) {
            Some(t) => {
                row.extend([
                    "target".to_string(),
                    ends[t.end].clone(),
                    t.line.to_string(),
                ]);
                row.extend(t.point_given_mm.iter().map(|v| v.to_string()));
            }
            None => row.extend(["waypoint", "", "", "", "", ""].map(String::from)),
        }
        row.extend((controller_values(robot, couplings, &step.q).iter()).map(|v| v.to_string()));
        w.write_record(&row).map_err(|e| err(&e))?;
    }
    let bytes = w.into_inner().map_err(|e| err(&e))?;
    String::from_utf8(bytes).map_err(|e| err(&e))
}

/// The printed program: its first steps (controller values, 4 decimals), and, given the
/// nominal model's commands for the same targets (`nominal`, one per target), the largest
/// difference of the program's from them, per joint.
pub fn program_text(
    robot: &Robot,
    couplings: &Couplings,
    steps: &[Step],
    nominal: Option<&[Vec<f64>]>,
) -> String {
    let columns = joint_columns(robot);
    let mut out = format!("    {:>5}  {:<8}", "step", "kind");
    for c in &columns {
        let _ = write!(out, " {c:>14}");
    }
    out.push('\n');
    for (i, step) in steps.iter().enumerate().take(SHOWN_STEPS) {
        let kind = if step.target.is_some() {
            "target"
        } else {
            "waypoint"
        };
        let _ = write!(out, "    {:>5}  {kind:<8}", i + 1);
        for v in controller_values(robot, couplings, &step.q) {
            let _ = write!(out, " {v:>14.4}");
        }
        out.push('\n');
    }
    if steps.len() > SHOWN_STEPS {
        let _ = writeln!(out, "    … {} more steps", steps.len() - SHOWN_STEPS);
    }
    let Some(nominal) = nominal else {
        return out;
    };
    let targets = steps.iter().filter(|s| s.target.is_some());
    let mut largest = vec![0.0f64; robot.dof()];
    for (step, q0) in targets.zip(nominal) {
        for (m, (a, b)) in step.q.iter().zip(q0).enumerate() {
            largest[m] = largest[m].max((a - b).abs() / robot.movable_motion(m).user_scale());
        }
    }
    let listed: Vec<String> = (columns.iter().zip(&largest))
        .map(|(c, d)| format!("{c} {}", crate::check::show(*d)))
        .collect();
    let _ = writeln!(
        out,
        "the calibrated commands differ from the nominal model's by at most: {}",
        listed.join(", ")
    );
    out
}

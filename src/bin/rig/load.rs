//! Reading the robots and scenarios the flags name, with the note every command gives about
//! mesh geometry (a scenario's robot has its meshes read, a bare URDF's not).

use std::io::Write as _;
use std::path::Path;

use anyhow::Result;

use rig::experiment::scenario::ScenarioSet;
use rig::model::robot::Robot;

/// The robot of a URDF file.
pub fn urdf(path: &Path) -> Result<Robot> {
    let robot = rig::model::urdf::load(path)?;
    mesh_note(path, &robot, false);
    Ok(robot)
}

/// The scenario set of a file (a bare name is looked up in `scenarios/`).
pub fn scenario(file: &Path) -> Result<ScenarioSet> {
    let path = rig::experiment::scenario::resolve(file);
    let set = rig::experiment::scenario::load(&path)?;
    mesh_note(&set.points[0].robot_path, &set.points[0].robot, true);
    Ok(set)
}

/// Says once per file what becomes of the robot's mesh geometry: a scenario's robot has its
/// meshes read (they hide targets; `meshes = "ignore"` skips them), a bare URDF's are not read.
/// No mesh takes part in physics.
fn mesh_note(path: &Path, robot: &Robot, scenario: bool) {
    let n = robot.mesh_count();
    if n == 0 {
        return;
    }
    let file = rig::check::escape(&path.display().to_string()).into_owned();
    let shapes = |n: usize| format!("{n} mesh shape{}", if n == 1 { "" } else { "s" });
    let read = robot.loaded_mesh_count();
    let text = if !scenario {
        format!(
            "{} kept in written URDFs but not used for physics or occlusion (commands given a bare URDF read no mesh; a scenario's robot's meshes hide targets: docs/guide/meshes.md)",
            if n == 1 {
                "1 mesh shape is".to_string()
            } else {
                format!("{n} mesh shapes are")
            }
        )
    } else if read == 0 {
        format!(
            "{} not read (meshes = \"ignore\", or none is seen geometry): no mesh hides a target",
            shapes(n)
        )
    } else {
        format!(
            "{} of {} read: they hide targets (line of sight, camera occlusion, rendered images) but take no part in physics",
            read,
            shapes(n)
        )
    };
    let _ = writeln!(std::io::stderr().lock(), "note: {file}: {text}");
}

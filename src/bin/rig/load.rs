//! Reading the robots and scenarios the flags name, with the note every command gives about
//! mesh geometry.

use std::io::Write as _;
use std::path::Path;

use anyhow::Result;

use rig::experiment::scenario::ScenarioSet;
use rig::model::robot::Robot;

/// The robot of a URDF file.
pub fn urdf(path: &Path) -> Result<Robot> {
    let robot = rig::model::urdf::load(path)?;
    mesh_note(path, &robot);
    Ok(robot)
}

/// The scenario set of a file (a bare name is looked up in `scenarios/`).
pub fn scenario(file: &Path) -> Result<ScenarioSet> {
    let path = rig::experiment::scenario::resolve(file);
    let set = rig::experiment::scenario::load(&path)?;
    mesh_note(&set.points[0].robot_path, &set.points[0].robot);
    Ok(set)
}

/// Says once per file that mesh geometry is kept but not simulated or seen.
fn mesh_note(path: &Path, robot: &Robot) {
    let n = robot.mesh_count();
    if n > 0 {
        let _ = writeln!(
            std::io::stderr().lock(),
            "note: {}: {n} mesh shape{} kept in written URDFs but not used for physics or occlusion (only boxes, cylinders, capsules and spheres are)",
            rig::check::escape(&path.display().to_string()),
            if n == 1 { " is" } else { "s are" }
        );
    }
}

//! Reading the robots and scenarios the flags name, with the notes every command gives about
//! mesh geometry and mimic joints.

use std::io::Write as _;
use std::path::Path;

use anyhow::Result;

use rig::experiment::scenario::ScenarioSet;
use rig::model::robot::Robot;

/// The robot of a URDF file.
pub fn urdf(path: &Path) -> Result<Robot> {
    let robot = rig::model::urdf::load(path)?;
    mesh_note(path, &robot);
    mimic_note(path, &robot);
    Ok(robot)
}

/// The scenario set of a file (a bare name is looked up in `scenarios/`).
pub fn scenario(file: &Path) -> Result<ScenarioSet> {
    let path = rig::experiment::scenario::resolve(file);
    let set = rig::experiment::scenario::load(&path)?;
    mesh_note(&set.points[0].robot_path, &set.points[0].robot);
    mimic_note(&set.points[0].robot_path, &set.points[0].robot);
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

/// Says once per file which joints carry a `<mimic>`: the rig moves them on their own.
fn mimic_note(path: &Path, robot: &Robot) {
    let names: Vec<String> = (robot.joints().iter())
        .filter_map(|j| {
            j.mimic
                .as_ref()
                .map(|m| format!("'{}' (of '{}')", j.name, m.joint))
        })
        .collect();
    if !names.is_empty() {
        let _ = writeln!(
            std::io::stderr().lock(),
            "note: {}: mimic joint{} {}: the rig moves each joint on its own and refuses a target that a mimic joint moves",
            rig::check::escape(&path.display().to_string()),
            if names.len() == 1 { "" } else { "s" },
            rig::check::escape(&names.join(", "))
        );
    }
}

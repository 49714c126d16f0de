//! Reading the robots and scenarios the flags name, with the notes every command gives about
//! mesh geometry (a scenario's robot has its meshes read, a bare URDF's not) and mimic joints.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Result, bail};

use rig::experiment::scenario::ScenarioSet;
use rig::model::robot::Robot;
use rig::model::target::Target;

/// The robot of a URDF file.
pub fn urdf(path: &Path) -> Result<Robot> {
    let robot = rig::model::urdf::load(path)?;
    mesh_note(path, &robot, BARE);
    mimic_note(path, &robot);
    Ok(robot)
}

/// The robot of a URDF file with its meshes read when `meshes` (found relative to the URDF and
/// through `ROS_PACKAGE_PATH`), for a command that casts rays without a scenario (`rig synth`).
pub fn urdf_with_meshes(path: &Path, meshes: bool) -> Result<Robot> {
    urdf_with_mesh_files(path, meshes).map(|(robot, _)| robot)
}

/// [`urdf_with_meshes`], with the mesh files read.
pub fn urdf_with_mesh_files(path: &Path, meshes: bool) -> Result<(Robot, Vec<PathBuf>)> {
    let robot = rig::model::urdf::load(path)?;
    if !meshes || robot.mesh_count() == 0 {
        mesh_note(path, &robot, "--meshes ignore");
        mimic_note(path, &robot);
        return Ok((robot, vec![]));
    }
    let paths = rig::model::mesh::MeshPaths {
        urdf_dir: path.parent().unwrap_or(Path::new(".")).to_path_buf(),
        packages: Default::default(),
        ros_package_path: std::env::var_os("ROS_PACKAGE_PATH")
            .map(|v| rig::model::mesh::MeshPaths::split_ros_package_path(&v))
            .unwrap_or_default(),
    };
    let (robot, files) = rig::model::mesh::load(&robot, &paths).map_err(|e| {
        anyhow::anyhow!(
            "{}: {e}; --meshes ignore skips meshes",
            rig::check::escape(&path.display().to_string())
        )
    })?;
    mesh_note(path, &robot, NONE_SEEN);
    mimic_note(path, &robot);
    Ok((robot, files))
}

/// The scenario set of a file (a bare name is looked up in `scenarios/`).
pub fn scenario(file: &Path) -> Result<ScenarioSet> {
    let path = rig::experiment::scenario::resolve(file);
    let set = rig::experiment::scenario::load(&path)?;
    let robot = &set.points[0].robot;
    let why = if any_seen_mesh(robot) {
        "meshes = \"ignore\""
    } else {
        NONE_SEEN
    };
    mesh_note(&set.points[0].robot_path, robot, why);
    mimic_note(&set.points[0].robot_path, robot);
    Ok(set)
}

/// Says once per file what becomes of the robot's mesh geometry: how many mesh shapes were read
/// (they hide targets), or that none was and why (`unread`). No mesh takes part in physics.
fn mesh_note(path: &Path, robot: &Robot, unread: &str) {
    let n = robot.mesh_count();
    if n == 0 {
        return;
    }
    let file = rig::check::escape(&path.display().to_string()).into_owned();
    let read = robot.loaded_mesh_count();
    let text = if read == 0 {
        format!(
            "{} kept in written URDFs but not used for physics or occlusion ({unread})",
            if n == 1 {
                "1 mesh shape is".to_string()
            } else {
                format!("{n} mesh shapes are")
            }
        )
    } else {
        format!(
            "{read} of {n} mesh shape{} read: they hide targets (line of sight, camera occlusion, rendered images) but take no part in physics",
            if n == 1 { "" } else { "s" }
        )
    };
    let _ = writeln!(std::io::stderr().lock(), "note: {file}: {text}");
}

/// Why a bare URDF's meshes were not read.
const BARE: &str =
    "this command reads no mesh; a scenario's robot's meshes hide targets: docs/guide/meshes.md";
/// Why meshes read were none.
const NONE_SEEN: &str =
    "none is a link's seen geometry: its collision elements, or its visual ones where it has none";

/// Whether some link's seen geometry is a mesh.
fn any_seen_mesh(robot: &Robot) -> bool {
    (robot.links().iter())
        .flat_map(|l| l.seen_geometry())
        .any(|g| matches!(g.shape, rig::model::robot::Shape::Mesh { .. }))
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

/// `--target [NAME=]LINK[,X,Y,Z[,ROLL,PITCH,YAW]]` (mm, degrees).
pub fn target(text: &str) -> Result<Target> {
    let (name, rest) = match text.split_once('=') {
        Some((n, rest)) => (Some(n.trim().to_string()), rest),
        None => (None, text),
    };
    if let Some(n) = &name {
        rig::check::plain_name(n)
            .map_err(|e| anyhow::anyhow!("--target {text}: name '{n}' {e}"))?;
    }
    let parts: Vec<&str> = rest.split(',').map(str::trim).collect();
    let numbers = parts[1..]
        .iter()
        .map(|p| {
            rig::check::parse_f64(p).map_err(|e| anyhow::anyhow!("--target {text}: '{p}': {e}"))
        })
        .collect::<Result<Vec<f64>>>()?;
    if !matches!(numbers.len(), 0 | 3 | 6) || parts[0].is_empty() {
        bail!(
            "--target {text}: give LINK, LINK,X,Y,Z (mm) or LINK,X,Y,Z,ROLL,PITCH,YAW (mm, degrees)"
        );
    }
    let max_mm = rig::check::MAX_LENGTH_M * 1e3;
    if numbers[..numbers.len().min(3)]
        .iter()
        .any(|v| v.abs() > max_mm)
        || numbers.iter().skip(3).any(|v| v.abs() > 360.0)
    {
        bail!("--target {text}: offsets must be within ±{max_mm} mm and angles within ±360°");
    }
    let link_from_target = (!numbers.is_empty()).then(|| {
        let at = |k: usize| numbers.get(k).copied().unwrap_or(0.0);
        rig::model::geometry::pose_from_xyz_rpy(
            [at(0) * 1e-3, at(1) * 1e-3, at(2) * 1e-3],
            [at(3).to_radians(), at(4).to_radians(), at(5).to_radians()],
        )
    });
    Ok(Target {
        name,
        link: parts[0].to_string(),
        link_from_target,
    })
}

/// The `--couple NAME=EXPR` flags for `robot` (none: no coupling).
pub fn couplings(texts: &[String], robot: &Robot) -> Result<rig::model::coupling::Couplings> {
    rig::model::coupling::Couplings::parse(texts, robot)
        .map_err(|e| anyhow::anyhow!("--couple: {e}"))
}

/// The model folder `dir` (`rig identify --out`) for a command that reads `input` with it and
/// writes `out`: the destination checked first (neither the input nor anything in the model's
/// folder, whose URDFs are the deliverable, may be replaced), then the model read and its
/// couplings parsed.
pub fn saved_model(
    dir: &Path,
    input: &Path,
    out: Option<&Path>,
) -> Result<(
    rig::report::predict::SavedModel,
    rig::model::coupling::Couplings,
)> {
    use anyhow::Context as _;
    use rig::report::output::{self, Destination};
    if let Some(out) = out {
        let inputs = [input.to_path_buf(), dir.to_path_buf()];
        output::check_destinations(&[Destination::File(out)], &inputs)?;
    }
    let saved = rig::report::predict::SavedModel::read(dir)?;
    let couplings = rig::model::coupling::Couplings::parse(&saved.couplings, &saved.nominal)
        .with_context(|| {
            format!(
                "{}: the model's couplings",
                dir.join("model.json").display()
            )
        })?;
    Ok((saved, couplings))
}

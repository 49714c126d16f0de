//! The scenario's robot: its URDF read, then its meshes unless `meshes = "ignore"`
//! ([`crate::model::mesh::load`]), found through `[packages]` (each `NAME = "FOLDER"`, a
//! relative folder relative to the scenario file's) and `ROS_PACKAGE_PATH`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::error::ScenarioError;
use super::keys::Keys;
use super::raw::{MeshesName, RawScenario};
use crate::model::mesh::{self, MeshPaths};
use crate::model::robot::Robot;

/// Most entries of `[packages]`.
pub const MAX_PACKAGES: usize = 256;

/// The robot of `raw.robot` (at `robot_path`), with its meshes read when the file says so, and
/// the mesh files read.
pub(super) fn load_robot(
    keys: &Keys,
    raw: &RawScenario,
    base_dir: &Path,
    robot_path: &Path,
) -> Result<(Robot, Vec<PathBuf>), ScenarioError> {
    let policy = raw.meshes.known(|other| {
        keys.error(
            "meshes",
            format!("must be \"load\" or \"ignore\" (got \"{other}\")"),
        )
    })?;
    let packages = validate_packages(keys, &raw.packages, base_dir)?;
    let robot =
        crate::model::urdf::load(robot_path).map_err(|e| keys.error("robot", e.to_string()))?;
    if policy == MeshesName::Ignore || robot.mesh_count() == 0 {
        return Ok((robot, vec![]));
    }
    let paths = MeshPaths {
        urdf_dir: robot_path.parent().unwrap_or(Path::new(".")).to_path_buf(),
        packages,
        ros_package_path: std::env::var_os("ROS_PACKAGE_PATH")
            .map(|v| MeshPaths::split_ros_package_path(&v))
            .unwrap_or_default(),
    };
    mesh::load(&robot, &paths).map_err(|e| {
        keys.error(
            "robot",
            format!(
                "{}: {e}; meshes = \"ignore\" in the scenario skips meshes",
                crate::check::escape(&robot_path.display().to_string())
            ),
        )
    })
}

/// `[packages]`: plain package names, non-empty folders (relative ones joined to `base_dir`).
fn validate_packages(
    keys: &Keys,
    raw: &BTreeMap<String, String>,
    base_dir: &Path,
) -> Result<BTreeMap<String, PathBuf>, ScenarioError> {
    if raw.len() > MAX_PACKAGES {
        return Err(keys.error(
            "packages",
            format!("has {} entries; at most {MAX_PACKAGES}", raw.len()),
        ));
    }
    let mut out = BTreeMap::new();
    for (name, folder) in raw {
        let key = format!("packages.{name}");
        let plain = !name.is_empty()
            && name != "."
            && name != ".."
            && !name.contains(['/', '\\'])
            && !name.chars().any(char::is_control);
        if !plain {
            return Err(keys.error(
                &key,
                "a package name is one folder name (no '/', not empty, not '.' or '..')".into(),
            ));
        }
        if folder.is_empty() || folder.chars().any(char::is_control) {
            return Err(keys.error(
                &key,
                "must be a folder's path (not empty, no control character)".into(),
            ));
        }
        out.insert(name.clone(), base_dir.join(folder));
    }
    Ok(out)
}

//! `[packages]` for `rig init`: where a URDF's `package://NAME/...` meshes are when neither
//! `ROS_PACKAGE_PATH` nor anything else says. A package's folder is guessed only where a
//! description ships as it is published: the URDF's own folder or one of its
//! [`MAX_PACKAGE_LEVELS`] ancestors, or a folder `NAME` beside or above it, the first of them
//! that holds every mesh the URDF names in package `NAME`. A package found through
//! `ROS_PACKAGE_PATH` is left to it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::model::mesh::MeshPaths;
use crate::model::robot::{Robot, Shape};

/// How many folders above the URDF's a package's folder is looked for.
pub const MAX_PACKAGE_LEVELS: usize = 3;

/// The mesh filenames of `robot` that the rig reads (collision geometry, or visual where a link
/// has none) in package `NAME`, by name: the paths inside the package.
fn package_meshes(robot: &Robot) -> BTreeMap<String, Vec<String>> {
    let mut by_package: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for link in robot.links() {
        for g in link.seen_geometry() {
            if let Shape::Mesh { filename, .. } = &g.shape
                && let Some(rest) = filename.strip_prefix("package://")
                && let Some((name, inner)) = rest.split_once('/')
            {
                by_package
                    .entry(name.to_string())
                    .or_default()
                    .push(inner.to_string());
            }
        }
    }
    by_package
}

/// The packages of `robot`'s meshes that `paths` does not find, with the folder guessed for
/// each (the module's rule); packages no folder fits are left out (loading the meshes then
/// names them).
pub fn guess_packages(robot: &Robot, paths: &MeshPaths) -> BTreeMap<String, PathBuf> {
    let mut found = BTreeMap::new();
    for (name, inner) in package_meshes(robot) {
        let probe = format!("package://{name}/{}", inner[0]);
        if paths.resolve(&probe).is_ok_and(|p| p.is_file()) {
            continue;
        }
        let holds_all = |dir: &Path| inner.iter().all(|i| dir.join(i).is_file());
        let candidates = (paths.urdf_dir.ancestors())
            .take(MAX_PACKAGE_LEVELS + 1)
            .flat_map(|d| [d.to_path_buf(), d.join(&name)]);
        if let Some(dir) = candidates.into_iter().find(|d| holds_all(d)) {
            found.insert(name, dir);
        }
    }
    found
}

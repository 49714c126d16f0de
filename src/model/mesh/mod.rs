//! Mesh geometry: the files a URDF's `<mesh filename="...">` names, found and read into the rig's
//! own [`TriangleMesh`]es, which a [`Robot`]'s mesh shapes then carry (`Shape::Mesh`'s `loaded`).
//! This is the only module that sees `mesh-loader` (openrr's reader of STL, OBJ and COLLADA).
//!
//! [`load`] is a pass after the URDF has been read (a scenario's `meshes = "load"`): for each
//! link's seen geometry ([`crate::model::robot::Link::seen_geometry`]: its collision elements,
//! or its visual ones where it has none) each mesh's path is resolved ([`paths`]), the file read
//! through [`crate::input`] (a regular file of at most [`crate::check::MAX_MESH_BYTES`]), parsed
//! ([`read`]), scaled and checked ([`TriangleMesh::new`]: finite, bounded counts, within
//! [`crate::check::MAX_LENGTH_M`]); a robot's meshes together hold at most
//! [`crate::check::MAX_ROBOT_MESH_TRIANGLES`] triangles. A file named twice with the same scale is
//! read once. Every failure is a [`MeshError`] naming the link, the element, the filename as
//! written and the path tried; the caller adds how to skip meshes (a scenario's
//! `meshes = "ignore"`, `rig synth --meshes ignore`).

pub mod paths;
pub mod read;

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

use crate::check::escape;
use crate::model::robot::{Robot, RobotError, Shape, TriangleMesh};

pub use paths::MeshPaths;

/// Why a robot's meshes could not be loaded, in one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// A mesh that could not be found or read: the link, the element (`collision 2`,
    /// `visual 1`), the mesh's filename as the URDF writes it and what went wrong (starting with
    /// the path tried, when there was one).
    #[error(
        "link '{}' {element}: mesh '{}': {}",
        escape(link),
        escape(filename),
        escape(reason)
    )]
    Mesh {
        link: String,
        element: String,
        filename: String,
        /// The file read, when the filename resolved to one.
        path: Option<PathBuf>,
        reason: String,
    },
    /// The robot with its meshes did not validate again (a defect of the rig: reading meshes
    /// changes no value the validation checks).
    #[error("the robot with its meshes does not validate: {0}")]
    Robot(RobotError),
}

/// `robot` with the triangles of every mesh of its seen geometry read (the rest unchanged), and
/// the files read, each once, in the order first read.
pub fn load(robot: &Robot, paths: &MeshPaths) -> Result<(Robot, Vec<PathBuf>), MeshError> {
    let mut links = robot.links().to_vec();
    let mut files: Vec<PathBuf> = Vec::new();
    let mut cache: HashMap<(PathBuf, [u64; 3]), Arc<TriangleMesh>> = HashMap::new();
    let mut total = 0usize;
    for link in &mut links {
        let kind = if link.seen_is_visual() {
            "visual"
        } else {
            "collision"
        };
        let name = link.name.clone();
        let seen = if link.seen_is_visual() {
            &mut link.visuals
        } else {
            &mut link.collisions
        };
        for (i, g) in seen.iter_mut().enumerate() {
            let Shape::Mesh {
                filename,
                scale,
                loaded,
            } = &mut g.shape
            else {
                continue;
            };
            let fail = |path: Option<PathBuf>, reason: String| MeshError::Mesh {
                link: name.clone(),
                element: format!("{kind} {}", i + 1),
                filename: filename.clone(),
                path,
                reason,
            };
            let path = paths.resolve(filename).map_err(|why| fail(None, why))?;
            let s = scale.map_or([1.0; 3], |s| [s.x, s.y, s.z]);
            let key = (path.clone(), s.map(f64::to_bits));
            let mesh = match cache.get(&key) {
                Some(m) => m.clone(),
                None => {
                    let m = read::read(&path, s).map_err(|why| {
                        fail(Some(path.clone()), format!("{}: {why}", path.display()))
                    })?;
                    let m = Arc::new(m);
                    cache.insert(key, m.clone());
                    if !files.contains(&path) {
                        files.push(path.clone());
                    }
                    m
                }
            };
            total += mesh.triangles().len();
            if total > crate::check::MAX_ROBOT_MESH_TRIANGLES {
                return Err(fail(
                    Some(path.clone()),
                    format!(
                        "{}: the robot's meshes hold more than {} triangles together, more than the rig reads",
                        path.display(),
                        crate::check::MAX_ROBOT_MESH_TRIANGLES
                    ),
                ));
            }
            *loaded = Some(mesh);
        }
    }
    Robot::new(
        robot.name(),
        links,
        robot.joints().to_vec(),
        robot.materials().to_vec(),
    )
    .map(|robot| (robot, files))
    .map_err(MeshError::Robot)
}

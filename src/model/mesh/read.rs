//! One mesh file read with `mesh-loader` (STL binary or ASCII, Wavefront OBJ, COLLADA), its
//! meshes merged into one [`TriangleMesh`] with the URDF `scale` applied. The format is told by
//! the extension (`.stl`, `.obj`, `.dae`, either case) or else by the first bytes. An OBJ file's
//! `mtllib` material files are not read (materials play no part). COLLADA's `<unit meter>` and
//! node transforms are applied as mesh-loader applies them; its `up_axis` is not (mesh-loader
//! does not read it).

use std::io;
use std::path::Path;

use nalgebra::Point3;

use crate::input::Kind;
use crate::model::robot::TriangleMesh;

/// The triangles of the mesh file at `path`, each vertex scaled by `scale` (x, y, z), or why
/// there are none (the text names no path: the caller's error does).
pub fn read(path: &Path, scale: [f64; 3]) -> Result<TriangleMesh, String> {
    let bytes = crate::input::read(path, Kind::Mesh).map_err(|e| e.reason())?;
    parse(&bytes, path, scale)
}

/// [`read`] on bytes already read; `path` tells the format by its extension.
pub fn parse(bytes: &[u8], path: &Path, scale: [f64; 3]) -> Result<TriangleMesh, String> {
    let loader = mesh_loader::Loader::default();
    // No file beside the mesh is read (an OBJ's material library).
    let scene = loader
        .load_from_slice_with_reader(bytes, path, |_: &Path| -> io::Result<Vec<u8>> {
            Err(io::Error::other("the rig reads no material file"))
        })
        .map_err(|e| {
            if e.kind() == io::ErrorKind::Unsupported {
                "it is not an STL, OBJ or COLLADA file".to_string()
            } else {
                format!("cannot parse it: {e}")
            }
        })?;
    let mut vertices: Vec<Point3<f64>> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    for mesh in &scene.meshes {
        let n = mesh.vertices.len();
        if mesh
            .faces
            .iter()
            .any(|f| f.iter().any(|&i| i as usize >= n))
        {
            return Err(format!(
                "mesh '{}' has a face naming a vertex beyond its {n}",
                mesh.name
            ));
        }
        let too_many = vertices.len() + n > crate::check::MAX_MESH_VERTICES
            || triangles.len() + mesh.faces.len() > crate::check::MAX_MESH_TRIANGLES;
        if too_many {
            return Err(format!(
                "it has more than {} triangles or {} vertices, more than the rig reads",
                crate::check::MAX_MESH_TRIANGLES,
                crate::check::MAX_MESH_VERTICES
            ));
        }
        // Within MAX_MESH_VERTICES, so the offset fits a u32.
        let offset = vertices.len() as u32;
        vertices.extend(mesh.vertices.iter().map(|v| {
            Point3::new(
                f64::from(v[0]) * scale[0],
                f64::from(v[1]) * scale[1],
                f64::from(v[2]) * scale[2],
            )
        }));
        triangles.extend(mesh.faces.iter().map(|f| f.map(|i| i + offset)));
    }
    TriangleMesh::new(vertices, triangles)
}

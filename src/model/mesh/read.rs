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

#[cfg(test)]
mod tests {
    use super::*;

    const TRIANGLE: &str = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

    #[test]
    fn a_mesh_reads_scaled_and_its_faults_are_named() {
        let obj = Path::new("m.obj");
        let m = parse(TRIANGLE.as_bytes(), obj, [0.5, 2.0, 1.0]).unwrap();
        assert_eq!(m.triangles(), &[[0, 1, 2]]);
        assert_eq!(m.vertices()[1], Point3::new(0.5, 0.0, 0.0));
        assert_eq!(m.vertices()[2], Point3::new(0.0, 2.0, 0.0));
        // A mesh in millimetres, read as metres.
        let far = TRIANGLE.replace("v 1 0 0", "v 20000 0 0");
        assert_eq!(
            parse(far.as_bytes(), obj, [1.0; 3]).unwrap_err(),
            "vertex 1 lies 20000 m from the shape frame; the rig takes at most 10000 m (is the mesh in millimetres without a scale?)"
        );
        let err = parse(b"v 0 0 0\nf 1 2 3\n", obj, [1.0; 3]).unwrap_err();
        assert_eq!(
            err,
            "cannot parse it: face index out of bounds (1) (m.obj:3:1)"
        );
        // A material library is never opened.
        let with_mtl = format!("mtllib /etc/passwd\n{TRIANGLE}");
        assert!(parse(with_mtl.as_bytes(), obj, [1.0; 3]).is_ok());
    }

    #[test]
    fn the_triangle_mesh_checks_its_counts_and_indices() {
        let v = vec![Point3::origin(); 3];
        assert_eq!(
            TriangleMesh::new(v.clone(), vec![]).unwrap_err(),
            "it has no triangles"
        );
        assert_eq!(
            TriangleMesh::new(v.clone(), vec![[0, 1, 3]]).unwrap_err(),
            "triangle 0 names a vertex beyond the 3 there are"
        );
        let mut bad = v.clone();
        bad[2].y = f64::NAN;
        assert_eq!(
            TriangleMesh::new(bad, vec![[0, 1, 2]]).unwrap_err(),
            "vertex 2 is not finite"
        );
        let many = vec![[0, 1, 2]; crate::check::MAX_MESH_TRIANGLES + 1];
        assert!(
            TriangleMesh::new(v, many)
                .unwrap_err()
                .starts_with("it has 1000001 triangles and 3 vertices; the rig reads at most")
        );
    }
}

//! The links of a robot: their mass properties ([`Inertial`]) and their visual and collision
//! geometry ([`Geometry`], [`Shape`], [`Material`]), with the triangles of a mesh once read
//! ([`TriangleMesh`], by [`crate::model::mesh`]).

use std::sync::Arc;

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};

/// Mass properties of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertial {
    /// Link frame from the inertial frame (whose origin is the centre of mass).
    pub link_from_inertial: Isometry3<f64>,
    /// kg.
    pub mass: f64,
    /// Inertia tensor about the centre of mass, in the inertial frame, kg·m².
    pub inertia: Matrix3<f64>,
}

/// A primitive shape of a link's visual or collision geometry (metres).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Full edge lengths along x, y, z.
    Box {
        size: Vector3<f64>,
    },
    /// Along the shape frame's z axis.
    Cylinder {
        radius: f64,
        length: f64,
    },
    /// Along the shape frame's z axis; `length` excludes the caps.
    Capsule {
        radius: f64,
        length: f64,
    },
    Sphere {
        radius: f64,
    },
    /// A mesh file as the URDF names it. `loaded` holds its triangles once
    /// [`crate::model::mesh::load`] has read them (a scenario's `meshes = "load"`); without them
    /// the shape is kept only so that it survives a round trip.
    Mesh {
        filename: String,
        scale: Option<Vector3<f64>>,
        loaded: Option<Arc<TriangleMesh>>,
    },
}

/// A mesh's triangles in the shape frame, metres (the URDF `scale` applied): at least one
/// triangle, every vertex finite, every index a vertex, at most
/// [`crate::check::MAX_MESH_TRIANGLES`] triangles and [`crate::check::MAX_MESH_VERTICES`]
/// vertices.
#[derive(Clone, PartialEq)]
pub struct TriangleMesh {
    vertices: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
}

impl TriangleMesh {
    /// Checks the counts, the vertices and the indices; the error says what is wrong.
    pub fn new(
        vertices: Vec<Point3<f64>>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<TriangleMesh, String> {
        use crate::check::{MAX_MESH_TRIANGLES, MAX_MESH_VERTICES};
        if triangles.is_empty() {
            return Err("it has no triangles".into());
        }
        if triangles.len() > MAX_MESH_TRIANGLES || vertices.len() > MAX_MESH_VERTICES {
            return Err(format!(
                "it has {} triangles and {} vertices; the rig reads at most {MAX_MESH_TRIANGLES} and {MAX_MESH_VERTICES}",
                triangles.len(),
                vertices.len()
            ));
        }
        let max = crate::check::MAX_LENGTH_M;
        if let Some(i) = vertices
            .iter()
            .position(|v| !v.iter().all(|c| c.is_finite()))
        {
            return Err(format!("vertex {i} is not finite"));
        }
        if let Some(i) = vertices.iter().position(|v| v.coords.amax() > max) {
            return Err(format!(
                "vertex {i} lies {} m from the shape frame; the rig takes at most {} m (is the mesh in millimetres without a scale?)",
                crate::check::show(vertices[i].coords.amax()),
                crate::check::show(max)
            ));
        }
        let n = vertices.len();
        if let Some(t) = triangles
            .iter()
            .position(|t| t.iter().any(|&i| i as usize >= n))
        {
            return Err(format!(
                "triangle {t} names a vertex beyond the {n} there are"
            ));
        }
        Ok(TriangleMesh {
            vertices,
            triangles,
        })
    }

    pub fn vertices(&self) -> &[Point3<f64>] {
        &self.vertices
    }

    /// Each triangle as three indices into [`TriangleMesh::vertices`].
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }
}

impl std::fmt::Debug for TriangleMesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TriangleMesh")
            .field("vertices", &self.vertices.len())
            .field("triangles", &self.triangles.len())
            .finish()
    }
}

/// A named material (colour as RGBA in 0..1), kept for visual round trips.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    pub name: String,
    pub rgba: Option<[f64; 4]>,
}

/// A visual or collision element of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    pub name: Option<String>,
    /// Link frame from the shape frame.
    pub link_from_shape: Isometry3<f64>,
    pub shape: Shape,
    pub material: Option<Material>,
}

/// One link (rigid body) of the tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub name: String,
    /// `None` when the URDF gives no mass.
    pub inertial: Option<Inertial>,
    pub visuals: Vec<Geometry>,
    pub collisions: Vec<Geometry>,
}

impl Link {
    /// The geometry that hides targets (line of sight, camera occlusion, rendering): the
    /// collision elements, or the visual ones where the link has no collision element.
    pub fn seen_geometry(&self) -> &[Geometry] {
        if self.collisions.is_empty() {
            &self.visuals
        } else {
            &self.collisions
        }
    }

    /// Whether [`Link::seen_geometry`] is the visual geometry.
    pub fn seen_is_visual(&self) -> bool {
        self.collisions.is_empty()
    }
}

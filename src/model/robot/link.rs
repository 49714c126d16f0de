//! The links of a robot: their mass properties ([`Inertial`]) and their visual and collision
//! geometry ([`Geometry`], [`Shape`], [`Material`]).

use nalgebra::{Isometry3, Matrix3, Vector3};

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
    /// A mesh file, kept so that it survives a round trip; no stage reads meshes.
    Mesh {
        filename: String,
        scale: Option<Vector3<f64>>,
    },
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

//! The robot's seen geometry at its current pose, for ray casts (`parry3d-f64`): what the
//! virtual camera uses to find occluding links and to render image patches, and the tracker's
//! line of sight. This is the only module that sees parry types.
//!
//! Each link's seen geometry is its collision elements, or its visual ones where it has none
//! ([`crate::model::robot::Link::seen_geometry`]). A mesh whose triangles have been read
//! ([`crate::model::mesh::load`], a scenario's `meshes = "load"`) is a parry trimesh (its convex
//! hull should a trimesh not build), made once per mesh and shared by every scene after; a mesh
//! not read (`meshes = "ignore"`, or a robot read from a bare URDF) is skipped, so it hides
//! nothing.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, PoisonError, Weak};

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query::Ray;
use parry3d_f64::shape::{Ball, Capsule, Cuboid, Cylinder, SharedShape};

use crate::model::robot::{LinkIndex, Robot, Shape, TriangleMesh};

/// Distance tolerance deciding whether a ray reaches a surface or is blocked in front of it, m.
pub const SURFACE_EPS: f64 = 1e-7;

struct Item {
    link: LinkIndex,
    shape: SharedShape,
    world_from_shape: Pose,
    /// Bounding sphere in the measurement frame, for a cheap early-out.
    centre: Vector3<f64>,
    radius: f64,
}

/// Every collision shape of a robot, placed in the measurement frame.
pub struct Scene {
    items: Vec<Item>,
}

/// The parry shapes of the meshes read so far, by the address of their [`TriangleMesh`] (whose
/// `Weak` tells a live mesh from a dropped one at the same address).
type MeshShapes = HashMap<usize, (Weak<TriangleMesh>, Option<SharedShape>)>;

static MESH_SHAPES: Mutex<Option<MeshShapes>> = Mutex::new(None);

/// The parry shape of a mesh: a trimesh, or its convex hull should none build (`None`: neither
/// builds, and the mesh hides nothing). Made once per mesh.
fn mesh_shape(mesh: &Arc<TriangleMesh>) -> Option<SharedShape> {
    let key = Arc::as_ptr(mesh) as usize;
    {
        let guard = MESH_SHAPES.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some((weak, shape)) = guard.as_ref().and_then(|m| m.get(&key))
            && weak.upgrade().is_some_and(|m| Arc::ptr_eq(&m, mesh))
        {
            return shape.clone();
        }
    }
    let vertices: Vec<Vector> = (mesh.vertices().iter())
        .map(|v| Vector::new(v.x, v.y, v.z))
        .collect();
    let shape = SharedShape::trimesh(vertices.clone(), mesh.triangles().to_vec())
        .ok()
        .or_else(|| SharedShape::convex_hull(&vertices));
    let mut guard = MESH_SHAPES.lock().unwrap_or_else(PoisonError::into_inner);
    let map = guard.get_or_insert_with(HashMap::new);
    map.retain(|_, (weak, _)| weak.strong_count() > 0);
    map.insert(key, (Arc::downgrade(mesh), shape.clone()));
    shape
}

/// A ray's first hit: distance along the (unit) direction and the link hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub distance: f64,
    pub link: LinkIndex,
}

impl Scene {
    /// The collision shapes of `robot` with its links at `world_from_link`.
    pub fn new(robot: &Robot, world_from_link: &[Isometry3<f64>]) -> Scene {
        let along_z = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
        );
        let mut items = Vec::new();
        for (link, l) in robot.indexed_links() {
            for g in l.seen_geometry() {
                let pose = world_from_link[link] * g.link_from_shape;
                let (shape, pose): (SharedShape, Isometry3<f64>) = match &g.shape {
                    Shape::Box { size } => (
                        SharedShape::new(Cuboid::new(Vector::new(
                            size.x / 2.0,
                            size.y / 2.0,
                            size.z / 2.0,
                        ))),
                        pose,
                    ),
                    Shape::Cylinder { radius, length } => {
                        // parry's cylinders lie along y, URDF's along z.
                        (
                            SharedShape::new(Cylinder::new(length / 2.0, *radius)),
                            pose * along_z,
                        )
                    }
                    Shape::Capsule { radius, length } => (
                        SharedShape::new(Capsule::new_z(length / 2.0, *radius)),
                        pose,
                    ),
                    Shape::Sphere { radius } => (SharedShape::new(Ball::new(*radius)), pose),
                    Shape::Mesh {
                        loaded: Some(mesh), ..
                    } => match mesh_shape(mesh) {
                        Some(shape) => (shape, pose),
                        None => continue,
                    },
                    Shape::Mesh { loaded: None, .. } => continue,
                };
                let sphere = shape.compute_local_bounding_sphere();
                let c = sphere.center();
                let centre = pose * Point3::new(c.x, c.y, c.z);
                items.push(Item {
                    link,
                    shape,
                    world_from_shape: Pose::from(pose),
                    centre: centre.coords,
                    radius: sphere.radius(),
                });
            }
        }
        Scene { items }
    }

    /// The nearest shape hit by the ray from `origin` along the unit vector `direction`, within
    /// `max_distance`.
    pub fn first_hit(
        &self,
        origin: &Point3<f64>,
        direction: &Vector3<f64>,
        max_distance: f64,
    ) -> Option<Hit> {
        let ray = Ray::new(
            Vector::new(origin.x, origin.y, origin.z),
            Vector::new(direction.x, direction.y, direction.z),
        );
        let mut best: Option<Hit> = None;
        for item in &self.items {
            // Early out: the ray misses the bounding sphere.
            let oc = item.centre - origin.coords;
            let along = oc.dot(direction);
            let miss2 = oc.norm_squared() - along * along;
            if miss2 > item.radius * item.radius || along + item.radius < 0.0 {
                continue;
            }
            let limit = best.map_or(max_distance, |b| b.distance);
            if let Some(t) = item
                .shape
                .cast_ray(&item.world_from_shape, &ray, limit, true)
                && best.is_none_or(|b| t < b.distance)
            {
                best = Some(Hit {
                    distance: t,
                    link: item.link,
                });
            }
        }
        best
    }
}

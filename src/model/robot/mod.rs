//! The robot as a kinematic tree: links, joints, their geometry and mass, in the rig's own types.
//!
//! This module owns the [`Robot`] type that every other stage reads: the URDF loader
//! ([`crate::model::urdf`]) builds it, the perturbation ([`crate::truth::perturb`]) derives a "true" robot from
//! it, the CPC conversion ([`crate::model::cpc`]) turns it into the identifier's model, and the physics
//! and camera stages will take mass and collision shapes from it.
//!
//! A `Robot` is validated once, in [`Robot::new`]: a single root link, every link reached from it
//! by exactly one chain of joints (no closed loops), unique names, unit joint axes and ordered
//! limits; at most [`crate::check::MAX_LINKS`] links and [`crate::check::MAX_MOVABLE_JOINTS`]
//! movable joints; every number finite and within the ranges of [`crate::check`] (origins,
//! shape sizes, limits, efforts, velocities, damping, friction, masses, colours), every
//! inertia tensor symmetric positive semi-definite, and every link within
//! [`crate::check::MAX_LENGTH_M`] of the root at any configuration (the lengths of the joint
//! origins and the prismatic ranges along its chain add up to at most that). Names are non-empty, without whitespace at
//! their ends, control characters, `,` `"` `=` or a leading `#` (they become fields of the
//! measurement file and `--q NAME=VALUE` arguments); no joint, movable or fixed, may take a
//! name of the measurement file's own columns ([`is_reserved_name`]), and
//! the names [`MEASUREMENT_FRAME_LINK`] and [`MEASUREMENT_FRAME_JOINT`] are kept for the frame
//! the rig adds ([`Robot::in_measurement_frame`]). Nothing downstream re-checks these, except
//! that [`Robot::set_joint_frame`] trusts its caller.
//!
//! Conventions (those of URDF): a joint's `parent_from_joint` maps joint-frame coordinates to the
//! parent link's frame; its motion is a rotation about (revolute, continuous) or a translation
//! along (prismatic) the `axis` its [`JointKind`] holds, given in the joint frame (a fixed joint
//! has no axis); the child link's frame is the joint frame after that motion. Ranges of joint
//! values are [`JointRange`]s. Configurations are slices of joint values, one per *movable* joint, in the
//! order of [`Robot::movable_joints`] (parents before children), in metres or radians.
//!
//! Index spaces: a link is named by a [`LinkIndex`] (its place in [`Robot::links`], and in every
//! per-link vector such as the poses of [`Robot::root_from_links`]), a joint by a [`JointIndex`]
//! (its place in [`Robot::joints`]); a movable joint by its place `m` in the configuration, a
//! bare `usize` (it indexes `q`, Jacobian columns and the CPC model's joints alike).

mod approach;
mod error;
mod index;
mod joint;
mod link;
pub mod names;
mod topology;
mod validate;

#[cfg(test)]
mod tests;

use nalgebra::{Isometry3, Unit, Vector3};

pub use approach::{ApproachSide, MOVE_THRESHOLD, NotASide, track_approach};
pub use error::{Culprit, NameKind, RobotError};
pub use index::{JointIndex, LinkIndex};
pub use joint::{Dynamics, Joint, JointKind, JointRange, Limits, Mimic, Motion, rotary_flag};
pub use link::{Geometry, Inertial, Link, Material, Shape, TriangleMesh};
pub use names::{MEASUREMENT_FRAME_JOINT, MEASUREMENT_FRAME_LINK, is_reserved_name};
pub use validate::MAX_SCALE;
pub(crate) use validate::{bad_mass_properties, check_effort_velocity};

use topology::Tree;
use validate::{
    check_link, check_materials, check_measurement_frame, check_mimics, check_names, check_sizes,
};

/// A validated kinematic tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    name: String,
    links: Vec<Link>,
    joints: Vec<Joint>,
    materials: Vec<Material>,
    root: LinkIndex,
    /// Per link: the joint whose child it is (`None` for the root).
    parent_joint: Vec<Option<JointIndex>>,
    /// Per joint: parent and child link indices.
    joint_links: Vec<(LinkIndex, LinkIndex)>,
    /// All joints, parents before children (depth first, in declaration order).
    joint_order: Vec<JointIndex>,
    /// Movable joints, parents before children: the configuration order.
    movable: Vec<JointIndex>,
    /// Per joint (by [`JointIndex::get`]): its index in `movable`.
    movable_index: Vec<Option<usize>>,
    /// Per link: the last movable joint on its chain from the root (index in `movable`).
    link_last_movable: Vec<Option<usize>>,
    /// Per movable joint: the previous movable joint on its chain (index in `movable`).
    movable_parent: Vec<Option<usize>>,
}

impl Robot {
    /// Builds and validates a robot. Joints refer to links by name.
    pub fn new(
        name: impl Into<String>,
        links: Vec<Link>,
        joints: Vec<Joint>,
        materials: Vec<Material>,
    ) -> Result<Robot, RobotError> {
        let name = name.into();
        check_sizes(&name, &links, &joints)?;
        check_names(&links, &joints)?;
        check_materials(&materials)?;
        let tree = Tree::connect(&links, &joints)?;
        check_mimics(&joints)?;
        for link in &links {
            check_link(link)?;
        }
        let root = tree.root()?;
        let joint_order = tree.depth_first(root)?;
        check_measurement_frame(&links, &joints, root, &tree.joint_links)?;
        tree.check_reach(&joint_order, root)?;
        let chains = tree.movable_chains(&joint_order);
        let Tree {
            parent_joint,
            joint_links,
            ..
        } = tree;
        let (link, joint) = (LinkIndex, JointIndex);
        Ok(Robot {
            name,
            links,
            joints,
            materials,
            root: link(root),
            parent_joint: parent_joint.into_iter().map(|j| j.map(joint)).collect(),
            joint_links: (joint_links.into_iter())
                .map(|(p, c)| (link(p), link(c)))
                .collect(),
            joint_order: joint_order.into_iter().map(joint).collect(),
            movable: chains.movable.into_iter().map(joint).collect(),
            movable_index: chains.movable_index,
            link_last_movable: chains.link_last_movable,
            movable_parent: chains.movable_parent,
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// All joints in declaration order.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Top-level named materials, kept for round trips.
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// Index of the root link.
    pub fn root(&self) -> LinkIndex {
        self.root
    }

    /// The link at `link`.
    pub fn link(&self, link: LinkIndex) -> &Link {
        &self.links[link.0]
    }

    /// The link at `link`, if `robot` has one there (an index from elsewhere: a stored
    /// measurement set, say).
    pub fn try_link(&self, link: LinkIndex) -> Option<&Link> {
        self.links.get(link.0)
    }

    /// The joint at `joint`.
    pub fn joint(&self, joint: JointIndex) -> &Joint {
        &self.joints[joint.0]
    }

    /// The indices of all links, in declaration order (that of [`Robot::links`]).
    pub fn link_indices(&self) -> impl Iterator<Item = LinkIndex> + use<> {
        (0..self.links.len()).map(LinkIndex)
    }

    /// Every link with its index, in declaration order.
    pub fn indexed_links(&self) -> impl Iterator<Item = (LinkIndex, &Link)> {
        self.links
            .iter()
            .enumerate()
            .map(|(i, l)| (LinkIndex(i), l))
    }

    /// Every joint with its index, in declaration order.
    pub fn indexed_joints(&self) -> impl Iterator<Item = (JointIndex, &Joint)> {
        self.joints
            .iter()
            .enumerate()
            .map(|(j, joint)| (JointIndex(j), joint))
    }

    /// The index of the link called `name`.
    pub fn link_index(&self, name: &str) -> Option<LinkIndex> {
        self.links
            .iter()
            .position(|l| l.name == name)
            .map(LinkIndex)
    }

    /// The index of the joint (movable or fixed) called `name`.
    pub fn joint_index(&self, name: &str) -> Option<JointIndex> {
        self.joints
            .iter()
            .position(|j| j.name == name)
            .map(JointIndex)
    }

    /// Parent and child link indices of joint `j`.
    pub fn joint_links(&self, j: JointIndex) -> (LinkIndex, LinkIndex) {
        self.joint_links[j.0]
    }

    /// The joint whose child is link `link` (`None` for the root).
    pub fn parent_joint(&self, link: LinkIndex) -> Option<JointIndex> {
        self.parent_joint[link]
    }

    /// All joint indices, parents before children.
    pub fn joint_order(&self) -> &[JointIndex] {
        &self.joint_order
    }

    /// Joint indices of the movable joints, in configuration order.
    pub fn movable_joints(&self) -> &[JointIndex] {
        &self.movable
    }

    /// Number of movable joints (the length of a configuration).
    pub fn dof(&self) -> usize {
        self.movable.len()
    }

    /// The `m`-th movable joint.
    pub fn movable(&self, m: usize) -> &Joint {
        self.joint(self.movable[m])
    }

    /// The joint index of the `m`-th movable joint.
    pub fn movable_joint(&self, m: usize) -> JointIndex {
        self.movable[m]
    }

    /// The unit axis of the `m`-th movable joint, in its joint frame.
    pub fn movable_axis(&self, m: usize) -> Unit<Vector3<f64>> {
        match self.movable(m).kind.axis() {
            Some(axis) => axis,
            // `Robot::new` puts in `movable` exactly the joints whose kind is movable, and every
            // movable kind holds an axis; `set_joint_frame` cannot change a joint's kind.
            None => unreachable!("movable joint without an axis"),
        }
    }

    /// How the `m`-th movable joint moves.
    pub fn movable_motion(&self, m: usize) -> Motion {
        match self.movable(m).kind.motion() {
            Some(motion) => motion,
            // As for `movable_axis`: every joint in `movable` has a movable kind.
            None => unreachable!("movable joint without a motion"),
        }
    }

    /// Position of a joint in the configuration, if it is movable.
    pub fn movable_index(&self, joint: JointIndex) -> Option<usize> {
        self.movable_index[joint.0]
    }

    /// Configuration index of the movable joint called `name`.
    pub fn movable_index_by_name(&self, name: &str) -> Option<usize> {
        self.joint_index(name).and_then(|j| self.movable_index(j))
    }

    /// Names of the movable joints, in configuration order.
    pub fn movable_names(&self) -> Vec<&str> {
        self.movable
            .iter()
            .map(|&j| self.joint(j).name.as_str())
            .collect()
    }

    /// The previous movable joint on the chain of movable joint `m`.
    pub fn movable_parent(&self, m: usize) -> Option<usize> {
        self.movable_parent[m]
    }

    /// The last movable joint on the chain from the root to `link`.
    pub fn last_movable_of_link(&self, link: LinkIndex) -> Option<usize> {
        self.link_last_movable[link]
    }

    /// Whether movable joint `ancestor` lies on the chain above movable joint `m` (strictly).
    pub fn is_movable_ancestor(&self, ancestor: usize, m: usize) -> bool {
        let mut cur = self.movable_parent[m];
        while let Some(c) = cur {
            if c == ancestor {
                return true;
            }
            cur = self.movable_parent[c];
        }
        false
    }

    /// Whether link `link` moves with movable joint `m` (joint `m` is on its chain).
    pub fn link_moves_with(&self, link: LinkIndex, m: usize) -> bool {
        match self.link_last_movable[link] {
            Some(last) => last == m || self.is_movable_ancestor(m, last),
            None => false,
        }
    }

    /// Links that are the parent of no joint.
    pub fn leaf_links(&self) -> Vec<LinkIndex> {
        let mut is_parent = vec![false; self.links.len()];
        for &(p, _) in &self.joint_links {
            is_parent[p] = true;
        }
        self.link_indices().filter(|&i| !is_parent[i]).collect()
    }

    /// A configuration of zeros, clamped into each joint's range.
    pub fn home(&self) -> Vec<f64> {
        self.movable
            .iter()
            .map(|&j| self.joint(j).range().clamp(0.0))
            .collect()
    }

    /// Forward kinematics: the pose of every link in the root frame, `root_from_link[i]`.
    ///
    /// Panics if `q` does not have one value per movable joint.
    pub fn root_from_links(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        assert_eq!(q.len(), self.movable.len(), "configuration length");
        let mut poses = vec![Isometry3::identity(); self.links.len()];
        for &j in &self.joint_order {
            let joint = self.joint(j);
            let (p, c) = self.joint_links(j);
            let value = self.movable_index(j).map_or(0.0, |m| q[m]);
            poses[c] = poses[p] * joint.parent_from_joint * joint.joint_from_child(value);
        }
        poses
    }

    /// Forward kinematics of one link: its pose in the root frame at `q` (the chain from the
    /// root only; [`Robot::root_from_links`] gives every link's).
    pub fn root_from_link(&self, q: &[f64], link: LinkIndex) -> Isometry3<f64> {
        let mut child_from_link = Isometry3::identity();
        let mut at = link;
        while let Some(j) = self.parent_joint(at) {
            let joint = self.joint(j);
            let value = self.movable_index(j).map_or(0.0, |m| q[m]);
            child_from_link =
                joint.parent_from_joint * joint.joint_from_child(value) * child_from_link;
            at = self.joint_links(j).0;
        }
        child_from_link
    }

    /// Replaces the origin of joint `j` and, when `axis` is given, the axis of a movable joint
    /// (a fixed joint has none: pass `None`). Used by the perturbation.
    pub fn set_joint_frame(
        &mut self,
        j: JointIndex,
        parent_from_joint: Isometry3<f64>,
        axis: Option<Unit<Vector3<f64>>>,
    ) {
        self.joints[j].parent_from_joint = parent_from_joint;
        if let Some(axis) = axis {
            self.joints[j].kind.set_axis(axis);
        }
    }

    /// Renames the robot.
    pub fn set_name(&mut self, name: impl Into<String>) {
        self.name = name.into();
    }

    /// The same robot as it stands in a measurement frame: unchanged when `world_from_root` is the
    /// identity, else on a new root link [`MEASUREMENT_FRAME_LINK`] (fixed joint
    /// [`MEASUREMENT_FRAME_JOINT`]). A robot that already stands on such a frame (a `*_true.urdf`
    /// the rig wrote) keeps its one: the mount then carries `world_from_root` times the old one.
    pub fn in_measurement_frame(
        &self,
        world_from_root: &Isometry3<f64>,
    ) -> Result<Robot, RobotError> {
        if *world_from_root == Isometry3::identity() {
            return Ok(self.clone());
        }
        if self.link(self.root).name == MEASUREMENT_FRAME_LINK {
            // Robot::new allows the name only with one child joint, the fixed mount.
            let mut joints = self.joints.clone();
            if let Some(mount) = joints
                .iter_mut()
                .find(|j| j.name == MEASUREMENT_FRAME_JOINT)
            {
                mount.parent_from_joint = world_from_root * mount.parent_from_joint;
            }
            return Robot::new(
                self.name.clone(),
                self.links.clone(),
                joints,
                self.materials.clone(),
            );
        }
        self.on_base(
            MEASUREMENT_FRAME_LINK,
            MEASUREMENT_FRAME_JOINT,
            *world_from_root,
        )
    }

    /// Number of mesh shapes among the visual and collision geometry. Meshes take no part in
    /// physics; they hide targets only once read ([`crate::model::mesh::load`],
    /// [`Robot::loaded_mesh_count`]), so a front end may want to say so once when this is not
    /// zero.
    pub fn mesh_count(&self) -> usize {
        self.links
            .iter()
            .flat_map(|l| l.visuals.iter().chain(&l.collisions))
            .filter(|g| matches!(g.shape, Shape::Mesh { .. }))
            .count()
    }

    /// Number of mesh shapes whose triangles have been read (they hide targets).
    pub fn loaded_mesh_count(&self) -> usize {
        self.links
            .iter()
            .flat_map(|l| l.visuals.iter().chain(&l.collisions))
            .filter(|g| {
                matches!(
                    g.shape,
                    Shape::Mesh {
                        loaded: Some(_),
                        ..
                    }
                )
            })
            .count()
    }

    /// The same robot standing on a new root link `base_name`, whose frame the old root sits at
    /// `base_from_root` in, through a fixed joint `joint_name`. Movable joints keep their names
    /// and order.
    pub fn on_base(
        &self,
        base_name: &str,
        joint_name: &str,
        base_from_root: Isometry3<f64>,
    ) -> Result<Robot, RobotError> {
        let mut links = vec![Link {
            name: base_name.to_string(),
            inertial: None,
            visuals: vec![],
            collisions: vec![],
        }];
        links.extend(self.links.iter().cloned());
        let mut joints = vec![Joint {
            name: joint_name.to_string(),
            kind: JointKind::Fixed,
            parent: base_name.to_string(),
            child: self.link(self.root).name.clone(),
            parent_from_joint: base_from_root,
            dynamics: None,
            mimic: None,
        }];
        joints.extend(self.joints.iter().cloned());
        Robot::new(self.name.clone(), links, joints, self.materials.clone())
    }
}

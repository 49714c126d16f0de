//! The robot as a kinematic tree: links, joints, their geometry and mass, in the rig's own types.
//!
//! This module owns the [`Robot`] type that every other stage reads: the URDF loader
//! ([`crate::urdf`]) builds it, the perturbation ([`crate::perturb`]) derives a "true" robot from
//! it, the CPC conversion ([`crate::cpc`]) turns it into the identifier's model, and the physics
//! and camera stages will take mass and collision shapes from it.
//!
//! A `Robot` is validated once, in [`Robot::new`]: a single root link, every link reached from it
//! by exactly one chain of joints (no closed loops), unique names, unit joint axes and ordered
//! limits. Nothing downstream re-checks these.
//!
//! Conventions (those of URDF): a joint's `parent_from_joint` maps joint-frame coordinates to the
//! parent link's frame; its motion is a rotation about (revolute, continuous) or a translation
//! along (prismatic) `axis`, given in the joint frame; the child link's frame is the joint frame
//! after that motion. Configurations are slices of joint values, one per *movable* joint, in the
//! order of [`Robot::movable_joints`] (parents before children), in metres or radians.

use std::collections::HashMap;

use nalgebra::{Isometry3, Matrix3, Translation3, Unit, UnitQuaternion, Vector3};

/// The type of a joint. Floating, planar and spherical joints are not modelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    /// Rotation about the axis, within limits.
    Revolute,
    /// Rotation about the axis, without limits.
    Continuous,
    /// Translation along the axis, within limits.
    Prismatic,
    /// No motion.
    Fixed,
}

impl JointKind {
    /// Whether the joint has a degree of freedom.
    pub fn is_movable(self) -> bool {
        self != JointKind::Fixed
    }

    /// Whether the joint rotates (revolute or continuous).
    pub fn is_rotary(self) -> bool {
        matches!(self, JointKind::Revolute | JointKind::Continuous)
    }

    /// The URDF spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Fixed => "fixed",
        }
    }
}

/// Joint limits, in joint units (m or rad; N or N·m; m/s or rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub lower: f64,
    pub upper: f64,
    pub effort: f64,
    pub velocity: f64,
}

/// Joint `dynamics` from the URDF (viscous damping and Coulomb friction), kept for the physics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics {
    pub damping: f64,
    pub friction: f64,
}

/// One joint of the tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Name of the parent link.
    pub parent: String,
    /// Name of the child link.
    pub child: String,
    /// The URDF `origin`: parent link frame from joint frame.
    pub parent_from_joint: Isometry3<f64>,
    /// Unit axis of the motion, in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Limits; `None` for fixed and continuous joints.
    pub limits: Option<Limits>,
    pub dynamics: Option<Dynamics>,
}

impl Joint {
    /// The motion of the joint at value `q`: child link frame seen from the joint frame.
    pub fn joint_from_child(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Revolute | JointKind::Continuous => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&self.axis, q),
            ),
            JointKind::Prismatic => Isometry3::from_parts(
                Translation3::from(self.axis.into_inner() * q),
                UnitQuaternion::identity(),
            ),
            JointKind::Fixed => Isometry3::identity(),
        }
    }

    /// The range a user may command: the limits, or ±π for a continuous joint.
    pub fn range(&self) -> (f64, f64) {
        match (self.kind, self.limits) {
            (_, Some(l)) => (l.lower, l.upper),
            (JointKind::Continuous, None) => (-std::f64::consts::PI, std::f64::consts::PI),
            _ => (0.0, 0.0),
        }
    }
}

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

/// Why a set of links and joints is not a robot the rig can use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RobotError {
    #[error("the robot has no links")]
    NoLinks,
    #[error("link name '{0}' is used twice")]
    DuplicateLink(String),
    #[error("joint name '{0}' is used twice")]
    DuplicateJoint(String),
    #[error("joint '{joint}' refers to unknown link '{link}'")]
    UnknownLink { joint: String, link: String },
    #[error("joint '{joint}' has link '{link}' as both parent and child")]
    SelfLoop { joint: String, link: String },
    #[error(
        "joint '{joint}' closes a loop: link '{link}' is already the child of joint '{other}' (closed chains are not supported)"
    )]
    ClosedLoop {
        joint: String,
        link: String,
        other: String,
    },
    #[error("no root link: every link is the child of a joint; joints {0} form a loop")]
    NoRoot(String),
    #[error(
        "ambiguous root: links {0} are not the child of any joint (the tree must be connected)"
    )]
    SeveralRoots(String),
    #[error("joints {0} form a loop unreachable from the root")]
    Unreachable(String),
    #[error("joint '{0}' has a zero or non-finite axis")]
    BadAxis(String),
    #[error(
        "joint '{joint}' has an empty or inverted range (lower limit {lower}, upper limit {upper}): a revolute or prismatic joint needs <limit> with lower < upper; make a joint that cannot move fixed"
    )]
    BadLimits {
        joint: String,
        lower: f64,
        upper: f64,
    },
    #[error("joint '{0}' has a non-finite origin")]
    BadOrigin(String),
}

/// A validated kinematic tree.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    name: String,
    links: Vec<Link>,
    joints: Vec<Joint>,
    materials: Vec<Material>,
    root: usize,
    /// Per link: the joint whose child it is (`None` for the root).
    parent_joint: Vec<Option<usize>>,
    /// Per joint: parent and child link indices.
    joint_links: Vec<(usize, usize)>,
    /// All joints, parents before children (depth first, in declaration order).
    joint_order: Vec<usize>,
    /// Movable joints, parents before children: the configuration order.
    movable: Vec<usize>,
    /// Per joint: its index in `movable`.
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
        if links.is_empty() {
            return Err(RobotError::NoLinks);
        }
        let mut link_index = HashMap::new();
        for (i, link) in links.iter().enumerate() {
            if link_index.insert(link.name.clone(), i).is_some() {
                return Err(RobotError::DuplicateLink(link.name.clone()));
            }
        }
        let mut joint_names = HashMap::new();
        let mut parent_joint: Vec<Option<usize>> = vec![None; links.len()];
        let mut joint_links = Vec::with_capacity(joints.len());
        for (j, joint) in joints.iter().enumerate() {
            if joint_names.insert(joint.name.clone(), j).is_some() {
                return Err(RobotError::DuplicateJoint(joint.name.clone()));
            }
            let find = |link: &str| {
                link_index
                    .get(link)
                    .copied()
                    .ok_or_else(|| RobotError::UnknownLink {
                        joint: joint.name.clone(),
                        link: link.to_string(),
                    })
            };
            let parent = find(&joint.parent)?;
            let child = find(&joint.child)?;
            if parent == child {
                return Err(RobotError::SelfLoop {
                    joint: joint.name.clone(),
                    link: joint.child.clone(),
                });
            }
            if let Some(other) = parent_joint[child] {
                return Err(RobotError::ClosedLoop {
                    joint: joint.name.clone(),
                    link: joint.child.clone(),
                    other: joints[other].name.clone(),
                });
            }
            parent_joint[child] = Some(j);
            joint_links.push((parent, child));
            let axis = joint.axis.into_inner();
            if !axis.iter().all(|v| v.is_finite()) || (axis.norm() - 1.0).abs() > 1e-9 {
                return Err(RobotError::BadAxis(joint.name.clone()));
            }
            let o = &joint.parent_from_joint;
            if !o.translation.vector.iter().all(|v| v.is_finite())
                || !o.rotation.coords.iter().all(|v| v.is_finite())
            {
                return Err(RobotError::BadOrigin(joint.name.clone()));
            }
            if let Some(l) = joint.limits
                && (l.lower.is_nan() || l.upper.is_nan() || l.lower >= l.upper)
            {
                return Err(RobotError::BadLimits {
                    joint: joint.name.clone(),
                    lower: l.lower,
                    upper: l.upper,
                });
            }
        }
        let roots: Vec<usize> = (0..links.len())
            .filter(|&i| parent_joint[i].is_none())
            .collect();
        let root = match roots.as_slice() {
            [] => {
                // Walk up from any link until a link repeats: the joints walked form a loop.
                let mut seen = vec![false; links.len()];
                let mut link = 0;
                let mut walked = Vec::new();
                while !seen[link] {
                    seen[link] = true;
                    let j = parent_joint[link].expect("every link has a parent joint");
                    walked.push((link, j));
                    link = joint_links[j].0;
                }
                let start = walked.iter().position(|&(l, _)| l == link).unwrap_or(0);
                let names: Vec<String> = walked[start..]
                    .iter()
                    .rev()
                    .map(|&(_, j)| format!("'{}'", joints[j].name))
                    .collect();
                return Err(RobotError::NoRoot(names.join(", ")));
            }
            [r] => *r,
            many => {
                return Err(RobotError::SeveralRoots(
                    many.iter()
                        .map(|&i| format!("'{}'", links[i].name))
                        .collect::<Vec<_>>()
                        .join(", "),
                ));
            }
        };
        // Children of each link, in declaration order.
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
        for (j, &(p, _)) in joint_links.iter().enumerate() {
            children[p].push(j);
        }
        let mut joint_order = Vec::with_capacity(joints.len());
        let mut stack: Vec<usize> = children[root].iter().rev().copied().collect();
        while let Some(j) = stack.pop() {
            joint_order.push(j);
            let child = joint_links[j].1;
            stack.extend(children[child].iter().rev().copied());
        }
        if joint_order.len() != joints.len() {
            let mut seen = vec![false; joints.len()];
            for &j in &joint_order {
                seen[j] = true;
            }
            let lost: Vec<String> = (0..joints.len())
                .filter(|&j| !seen[j])
                .map(|j| format!("'{}'", joints[j].name))
                .collect();
            return Err(RobotError::Unreachable(lost.join(", ")));
        }
        let movable: Vec<usize> = joint_order
            .iter()
            .copied()
            .filter(|&j| joints[j].kind.is_movable())
            .collect();
        let mut movable_index = vec![None; joints.len()];
        for (m, &j) in movable.iter().enumerate() {
            movable_index[j] = Some(m);
        }
        let mut link_last_movable = vec![None; links.len()];
        let mut movable_parent = vec![None; movable.len()];
        for &j in &joint_order {
            let (p, c) = joint_links[j];
            let above = link_last_movable[p];
            if let Some(m) = movable_index[j] {
                movable_parent[m] = above;
                link_last_movable[c] = Some(m);
            } else {
                link_last_movable[c] = above;
            }
        }
        Ok(Robot {
            name: name.into(),
            links,
            joints,
            materials,
            root,
            parent_joint,
            joint_links,
            joint_order,
            movable,
            movable_index,
            link_last_movable,
            movable_parent,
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
    pub fn root(&self) -> usize {
        self.root
    }

    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Parent and child link indices of joint `j`.
    pub fn joint_links(&self, j: usize) -> (usize, usize) {
        self.joint_links[j]
    }

    /// The joint whose child is link `link` (`None` for the root).
    pub fn parent_joint(&self, link: usize) -> Option<usize> {
        self.parent_joint[link]
    }

    /// All joint indices, parents before children.
    pub fn joint_order(&self) -> &[usize] {
        &self.joint_order
    }

    /// Joint indices of the movable joints, in configuration order.
    pub fn movable_joints(&self) -> &[usize] {
        &self.movable
    }

    /// Number of movable joints (the length of a configuration).
    pub fn dof(&self) -> usize {
        self.movable.len()
    }

    /// The `m`-th movable joint.
    pub fn movable(&self, m: usize) -> &Joint {
        &self.joints[self.movable[m]]
    }

    /// Position of a joint in the configuration, if it is movable.
    pub fn movable_index(&self, joint: usize) -> Option<usize> {
        self.movable_index[joint]
    }

    /// Configuration index of the movable joint called `name`.
    pub fn movable_index_by_name(&self, name: &str) -> Option<usize> {
        self.joint_index(name).and_then(|j| self.movable_index[j])
    }

    /// Names of the movable joints, in configuration order.
    pub fn movable_names(&self) -> Vec<&str> {
        self.movable
            .iter()
            .map(|&j| self.joints[j].name.as_str())
            .collect()
    }

    /// The previous movable joint on the chain of movable joint `m`.
    pub fn movable_parent(&self, m: usize) -> Option<usize> {
        self.movable_parent[m]
    }

    /// The last movable joint on the chain from the root to `link`.
    pub fn last_movable_of_link(&self, link: usize) -> Option<usize> {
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
    pub fn link_moves_with(&self, link: usize, m: usize) -> bool {
        match self.link_last_movable[link] {
            Some(last) => last == m || self.is_movable_ancestor(m, last),
            None => false,
        }
    }

    /// Links that are the parent of no joint.
    pub fn leaf_links(&self) -> Vec<usize> {
        let mut is_parent = vec![false; self.links.len()];
        for &(p, _) in &self.joint_links {
            is_parent[p] = true;
        }
        (0..self.links.len()).filter(|&i| !is_parent[i]).collect()
    }

    /// A configuration of zeros, clamped into each joint's range.
    pub fn home(&self) -> Vec<f64> {
        self.movable
            .iter()
            .map(|&j| {
                let (lo, hi) = self.joints[j].range();
                0.0_f64.clamp(lo, hi)
            })
            .collect()
    }

    /// Forward kinematics: the pose of every link in the root frame, `root_from_link[i]`.
    ///
    /// Panics if `q` does not have one value per movable joint.
    pub fn root_from_links(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        assert_eq!(q.len(), self.movable.len(), "configuration length");
        let mut poses = vec![Isometry3::identity(); self.links.len()];
        for &j in &self.joint_order {
            let joint = &self.joints[j];
            let (p, c) = self.joint_links[j];
            let value = self.movable_index[j].map_or(0.0, |m| q[m]);
            poses[c] = poses[p] * joint.parent_from_joint * joint.joint_from_child(value);
        }
        poses
    }

    /// Replaces the origin and axis of joint `j` (used by the perturbation).
    pub fn set_joint_frame(
        &mut self,
        j: usize,
        parent_from_joint: Isometry3<f64>,
        axis: Unit<Vector3<f64>>,
    ) {
        self.joints[j].parent_from_joint = parent_from_joint;
        self.joints[j].axis = axis;
    }

    /// Renames the robot.
    pub fn set_name(&mut self, name: impl Into<String>) {
        self.name = name.into();
    }

    /// The same robot as it stands in a measurement frame: unchanged when `world_from_root` is the
    /// identity, else on a new root link `measurement_frame` (fixed joint
    /// `measurement_frame_mount`).
    pub fn in_measurement_frame(
        &self,
        world_from_root: &Isometry3<f64>,
    ) -> Result<Robot, RobotError> {
        if *world_from_root == Isometry3::identity() {
            Ok(self.clone())
        } else {
            self.on_base(
                "measurement_frame",
                "measurement_frame_mount",
                *world_from_root,
            )
        }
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
            child: self.links[self.root].name.clone(),
            parent_from_joint: base_from_root,
            axis: Vector3::x_axis(),
            limits: None,
            dynamics: None,
        }];
        joints.extend(self.joints.iter().cloned());
        Robot::new(self.name.clone(), links, joints, self.materials.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link(name: &str) -> Link {
        Link {
            name: name.into(),
            inertial: None,
            visuals: vec![],
            collisions: vec![],
        }
    }

    fn joint(name: &str, kind: JointKind, parent: &str, child: &str) -> Joint {
        Joint {
            name: name.into(),
            kind,
            parent: parent.into(),
            child: child.into(),
            parent_from_joint: Isometry3::translation(0.0, 0.0, 0.1),
            axis: Vector3::z_axis(),
            limits: None,
            dynamics: None,
        }
    }

    #[test]
    fn order_and_chains() {
        let links = ["a", "b", "c", "d", "e"].map(link).to_vec();
        let joints = vec![
            joint("j1", JointKind::Continuous, "a", "b"),
            joint("f", JointKind::Fixed, "b", "c"),
            joint("j2", JointKind::Continuous, "c", "d"),
            joint("j3", JointKind::Continuous, "b", "e"),
        ];
        let r = Robot::new("t", links, joints, vec![]).unwrap();
        assert_eq!(r.movable_names(), vec!["j1", "j2", "j3"]);
        assert_eq!(r.movable_parent(1), Some(0));
        assert_eq!(r.movable_parent(2), Some(0));
        assert!(r.is_movable_ancestor(0, 2));
        assert!(!r.is_movable_ancestor(1, 2));
        assert_eq!(r.last_movable_of_link(r.link_index("c").unwrap()), Some(0));
        assert_eq!(r.leaf_links(), vec![3, 4]);
        let poses = r.root_from_links(&[0.0, 0.0, 0.0]);
        assert!((poses[3].translation.z - 0.3).abs() < 1e-15);
    }

    #[test]
    fn rejects_loops_and_roots() {
        let links = ["a", "b", "c"].map(link).to_vec();
        let loop_joints = vec![
            joint("j1", JointKind::Fixed, "a", "b"),
            joint("j2", JointKind::Fixed, "a", "c"),
            joint("j3", JointKind::Fixed, "b", "c"),
        ];
        let e = Robot::new("t", links.clone(), loop_joints, vec![]).unwrap_err();
        assert!(e.to_string().contains("'j3'"), "{e}");
        let two_roots = vec![joint("j1", JointKind::Fixed, "a", "b")];
        let e = Robot::new("t", links.clone(), two_roots, vec![]).unwrap_err();
        assert!(e.to_string().contains("'a', 'c'"), "{e}");
        let cycle = vec![
            joint("j1", JointKind::Fixed, "a", "b"),
            joint("j2", JointKind::Fixed, "b", "a"),
            joint("j3", JointKind::Fixed, "b", "c"),
        ];
        let e = Robot::new("t", links, cycle, vec![]).unwrap_err();
        assert_eq!(e, RobotError::NoRoot("'j1', 'j2'".into()));
    }
}

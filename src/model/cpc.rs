//! The CPC (complete and parametrically continuous) kinematic model of a tree of revolute and
//! prismatic joints (docs/MATH.md §1): its forward kinematics, the exact conversion from a URDF tree,
//! its export as a calibrated URDF, and the frame-invariant description of consecutive axes.
//!
//! Frames. Movable joint `k` has frame `{k}`, whose z axis is the joint axis; `{k'}` is `{k}`
//! after the joint's motion `Q_k(q) = Rot_z(s_k q)` (revolute) or `Trans(0, 0, s_k q)`
//! (prismatic). The link matrix `V_k = R(b_k) · Trans(l_x, l_y, 0)` maps `{p'}` (the moved frame
//! of the parent joint `p`, or the measurement frame for a first joint) to `{k}`; `R(b)` is the
//! rotation that takes `e_z` to the unit vector `b` about `e_z × b`
//! ([`crate::model::geometry::rotation_from_axis`]). Every end carries a point `y`
//! fixed in the moved frame of the last joint on its chain. The sign `s_k = ±1` keeps `b_z ≥ 0`.
//!
//! Redundant parameters are fixed to zero: `β` always, `l_z` for a revolute joint, and all of `l`
//! for a prismatic one (docs/MATH.md §1). So a prismatic joint has 2 free parameters, a revolute one 4,
//! and every end 3.

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::model::geometry::{angle_between, line_distance, project_onto_line, rotation_from_axis};
use crate::model::robot::{Joint, LinkIndex, Robot};

/// The two kinds of axis the model knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AxisKind {
    Revolute,
    Prismatic,
}

/// One movable joint of a CPC model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CpcJoint {
    /// Joint name (as in the URDF).
    pub name: String,
    pub kind: AxisKind,
    /// Index of the previous movable joint on the chain; `None` if the parent frame is the
    /// measurement frame.
    pub parent: Option<usize>,
    /// Unit direction of this joint's axis in the parent's moved frame, `b_z ≥ 0`.
    pub axis: Vector3<f64>,
    /// `(l_x, l_y)` in metres (zero for a prismatic joint).
    pub offset_m: Vector2<f64>,
    /// `s = ±1`: the joint moves by `s·q` about (along) `+z` of its frame.
    pub sign: f64,
}

impl CpcJoint {
    /// The CPC joint of the URDF movable joint `joint` (its unit `axis`), whose joint frame
    /// sits at `parent_from_urdf_joint` in the moved frame of its parent `parent` (or the
    /// measurement frame) at zero.
    pub fn from_urdf_joint(
        joint: &Joint,
        parent: Option<usize>,
        parent_from_urdf_joint: &Isometry3<f64>,
        axis: &Unit<Vector3<f64>>,
    ) -> CpcJoint {
        let a = parent_from_urdf_joint.rotation * axis.into_inner();
        let p = parent_from_urdf_joint.translation.vector;
        let (sign, b) = if a.z < 0.0 { (-1.0, -a) } else { (1.0, a) };
        let b = b.normalize();
        let kind = if joint.kind.is_rotary() {
            AxisKind::Revolute
        } else {
            AxisKind::Prismatic
        };
        let offset_m = match kind {
            AxisKind::Revolute => {
                let w = rotation_from_axis(&b).transpose() * p;
                Vector2::new(w.x, w.y)
            }
            AxisKind::Prismatic => Vector2::zeros(),
        };
        CpcJoint {
            name: joint.name.clone(),
            kind,
            parent,
            axis: b,
            offset_m,
            sign,
        }
    }

    /// `V`: the parent's moved frame from this joint's frame.
    pub fn parent_from_joint(&self) -> Isometry3<f64> {
        let r = rotation_from_axis(&self.axis);
        let l = Vector3::new(self.offset_m.x, self.offset_m.y, 0.0);
        Isometry3::from_parts(
            Translation3::from(r * l),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }

    /// `Q(q)`: the joint frame from its moved frame.
    pub fn joint_from_moved(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            AxisKind::Revolute => Isometry3::rotation(Vector3::z() * (self.sign * q)),
            AxisKind::Prismatic => Isometry3::translation(0.0, 0.0, self.sign * q),
        }
    }
}

/// A calibration point carried by an end link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CpcEnd {
    /// The URDF link carrying the point.
    pub name: String,
    /// Last movable joint on the chain (`None`: the point is fixed in the measurement frame).
    pub joint: Option<usize>,
    /// The point in the moved frame of `joint`, metres.
    pub point_m: Vector3<f64>,
}

/// A complete CPC model of a tree, in the measurement frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CpcModel {
    /// Movable joints, parents before children; index = configuration index.
    pub joints: Vec<CpcJoint>,
    pub ends: Vec<CpcEnd>,
}

/// The frame-invariant geometry of a joint axis relative to the previous one on its chain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxisPair {
    pub joint: String,
    pub parent: String,
    /// Angle between the two (signed) axis directions, radians in `[0, π]`.
    pub angle_rad: f64,
    /// Length of the common normal of the two axis lines, metres; `None` when either joint is
    /// prismatic (a prismatic axis has no location).
    pub common_normal_m: Option<f64>,
    /// Distance between the two axis lines at the robot, metres: from the child's axis point
    /// nearest the parent's origin (the foot nearest the link they join) to the parent's axis.
    /// For nearly parallel axes the common normal's foot runs off along them (1 052 mm away on a
    /// tracker-calibrated arm) and its length with it; this one stays where the link is. `None`
    /// when either joint is prismatic.
    pub at_robot_m: Option<f64>,
}

/// Nominal axes nearer parallel than this (rad, 10°) are compared by their distance at the
/// robot ([`AxisPair::at_robot_m`]), others by their common normal.
pub const NEAR_PARALLEL_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// Why a model cannot be built or exported.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CpcError {
    #[error("link index {0} is not a link of the robot")]
    NoSuchLink(LinkIndex),
    #[error(
        "the model's movable joints ({model}) do not match the movable joints of robot '{robot_name}' ({robot})"
    )]
    JointMismatch {
        robot_name: String,
        /// The model's joints with their kinds, e.g. `pan (revolute), tilt (revolute)`.
        model: String,
        /// The robot's movable joints with their kinds.
        robot: String,
    },
    #[error("end '{0}' of the model is not a link of the robot")]
    UnknownEnd(String),
    #[error(
        "end '{end}' is the moving link of joint '{joint}' itself, but its point is {} mm off that joint's axis: put the point on a link fixed below the joint",
        crate::check::show(*.distance_mm)
    )]
    EndOffAxis {
        end: String,
        joint: String,
        distance_mm: f64,
    },
    #[error("the calibrated robot built from '{robot_name}' is not valid: {cause}")]
    Export { robot_name: String, cause: String },
}

/// `name (kind), ...`, or `none`.
fn joint_list<'a>(joints: impl Iterator<Item = (&'a str, &'static str)>) -> String {
    let list: Vec<String> = joints.map(|(n, k)| format!("{n} ({k})")).collect();
    if list.is_empty() {
        "none".to_string()
    } else {
        list.join(", ")
    }
}

impl CpcModel {
    /// Number of movable joints (the configuration length).
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Index of the end called `name`.
    pub fn end_index(&self, name: &str) -> Option<usize> {
        self.ends.iter().position(|e| e.name == name)
    }

    /// Index of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The moved frame of every joint at configuration `q`: `world_from_moved[k]` = `{k'}`.
    pub fn world_from_moved(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        assert_eq!(q.len(), self.joints.len(), "configuration length");
        let mut frames: Vec<Isometry3<f64>> = Vec::with_capacity(self.joints.len());
        for (k, j) in self.joints.iter().enumerate() {
            let parent = j.parent.map_or(Isometry3::identity(), |p| frames[p]);
            frames.push(parent * j.parent_from_joint() * j.joint_from_moved(q[k]));
        }
        frames
    }

    /// Frame `{k}` of every joint (before its own motion) at configuration `q`.
    pub fn world_from_joint(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        let moved = self.world_from_moved(q);
        self.joints
            .iter()
            .map(|j| j.parent.map_or(Isometry3::identity(), |p| moved[p]) * j.parent_from_joint())
            .collect()
    }
    /// How many joints move end `end` (the joints on its chain).
    pub fn chain_joints(&self, end: usize) -> usize {
        std::iter::successors(self.ends[end].joint, |&k| self.joints[k].parent).count()
    }

    /// Whether `other` has this model's structure: the same joints (names, kinds, parents)
    /// and ends (names, last joints). The geometry may differ.
    pub fn same_structure(&self, other: &CpcModel) -> bool {
        let joints = |m: &CpcModel| -> Vec<(String, AxisKind, Option<usize>)> {
            (m.joints.iter())
                .map(|j| (j.name.clone(), j.kind, j.parent))
                .collect()
        };
        let ends = |m: &CpcModel| -> Vec<(String, Option<usize>)> {
            m.ends.iter().map(|e| (e.name.clone(), e.joint)).collect()
        };
        joints(self) == joints(other) && ends(self) == ends(other)
    }

    /// Every end's point in the measurement frame at configuration `q`.
    pub fn end_points(&self, q: &[f64]) -> Vec<Point3<f64>> {
        let frames = self.world_from_moved(q);
        self.end_points_from_frames(&frames)
    }

    /// Every end's point, given the moved frames from [`CpcModel::world_from_moved`].
    pub fn end_points_from_frames(&self, frames: &[Isometry3<f64>]) -> Vec<Point3<f64>> {
        self.ends
            .iter()
            .map(|e| {
                let frame = e.joint.map_or(Isometry3::identity(), |k| frames[k]);
                frame * Point3::from(e.point_m)
            })
            .collect()
    }

    /// The axis line of joint `k` at configuration `q`: a point on it and the unit direction of
    /// positive motion (`s·z` of frame `{k}`), in the measurement frame.
    pub fn axis_in_world(&self, k: usize, q: &[f64]) -> (Point3<f64>, Unit<Vector3<f64>>) {
        let frame = self.world_from_joint(q)[k];
        let dir = frame.rotation * Vector3::z() * self.joints[k].sign;
        (
            Point3::from(frame.translation.vector),
            Unit::new_normalize(dir),
        )
    }

    /// The exact CPC model of a robot whose root sits at `world_from_root` in the measurement
    /// frame, with calibration points at the origins of the links `end_links`.
    pub fn from_robot(
        robot: &Robot,
        world_from_root: &Isometry3<f64>,
        end_links: &[LinkIndex],
    ) -> Result<CpcModel, CpcError> {
        let zero = vec![0.0; robot.dof()];
        let world_from_link: Vec<Isometry3<f64>> = robot
            .root_from_links(&zero)
            .into_iter()
            .map(|p| world_from_root * p)
            .collect();
        let mut moved: Vec<Isometry3<f64>> = Vec::with_capacity(robot.dof());
        let mut joints = Vec::with_capacity(robot.dof());
        for k in 0..robot.dof() {
            let j_index = robot.movable_joint(k);
            let joint: &Joint = robot.joint(j_index);
            let parent = robot.movable_parent(k);
            let world_from_parent = parent.map_or(Isometry3::identity(), |p| moved[p]);
            let (parent_link, _) = robot.joint_links(j_index);
            let world_from_urdf_joint = world_from_link[parent_link] * joint.parent_from_joint;
            let parent_from_urdf_joint = world_from_parent.inverse() * world_from_urdf_joint;
            let cj = CpcJoint::from_urdf_joint(
                joint,
                parent,
                &parent_from_urdf_joint,
                &robot.movable_axis(k),
            );
            moved.push(world_from_parent * cj.parent_from_joint());
            joints.push(cj);
        }
        let mut ends = Vec::with_capacity(end_links.len());
        for &link in end_links {
            if robot.try_link(link).is_none() {
                return Err(CpcError::NoSuchLink(link));
            }
            let joint = robot.last_movable_of_link(link);
            let frame = joint.map_or(Isometry3::identity(), |k| moved[k]);
            let point = frame.inverse() * Point3::from(world_from_link[link].translation.vector);
            ends.push(CpcEnd {
                name: robot.link(link).name.clone(),
                joint,
                point_m: point.coords,
            });
        }
        Ok(CpcModel { joints, ends })
    }

    /// For each joint with a parent joint, the angle between the two axes and the length of their
    /// common normal. These do not depend on the measurement frame or the configuration, so they
    /// compare a model identified from real data with the nominal one.
    pub fn axis_pairs(&self) -> Vec<AxisPair> {
        let mut out = Vec::new();
        for j in &self.joints {
            let Some(p) = j.parent else { continue };
            let parent = &self.joints[p];
            // In the parent's moved frame: parent axis along s_p·e_z through the origin.
            let d_parent = Vector3::z() * parent.sign;
            let v = j.parent_from_joint();
            let d_child = v.rotation * Vector3::z() * j.sign;
            let angle_rad = angle_between(&d_parent, &d_child);
            let revolute = (parent.kind, j.kind) == (AxisKind::Revolute, AxisKind::Revolute);
            let child_point = v.translation.vector;
            let common_normal_m = revolute
                .then(|| line_distance(&Vector3::zeros(), &d_parent, &child_point, &d_child));
            let at_robot_m = revolute.then(|| {
                let foot = project_onto_line(&Vector3::zeros(), &child_point, &d_child);
                (foot - d_parent * d_parent.dot(&foot)).norm()
            });
            out.push(AxisPair {
                joint: j.name.clone(),
                parent: parent.name.clone(),
                angle_rad,
                common_normal_m,
                at_robot_m,
            });
        }
        out
    }

    /// Exports the model as a robot with the structure, names, limits and geometry of
    /// `template` (usually the nominal robot): its root frame is the measurement frame, its axes
    /// are the model's, and each end link's origin is that end's calibration point, so its
    /// forward kinematics reproduce the model.
    ///
    /// What points cannot identify is taken from the template, chained from the root: each
    /// link keeps its nominal pose relative to its parent link, turned by the smallest rotation
    /// that aligns its joint axis with the identified one, and (for a revolute joint) moved onto
    /// the identified axis. Links before the first revolute joint therefore keep their nominal
    /// offsets from the measurement frame.
    pub fn to_robot(&self, template: &Robot) -> Result<Robot, CpcError> {
        self.check_structure(template)?;
        let mut end_of_link = vec![None; template.links().len()];
        for (e, end) in self.ends.iter().enumerate() {
            let link = template
                .link_index(&end.name)
                .ok_or_else(|| CpcError::UnknownEnd(end.name.clone()))?;
            end_of_link[link] = Some(e);
        }
        let zero = vec![0.0; self.dof()];
        let nominal = template.root_from_links(&zero);
        let frames = self.world_from_joint(&zero);
        let points = self.end_points(&zero);
        let mut world_from_link = vec![Isometry3::identity(); template.links().len()];
        let mut joints: Vec<Joint> = template.joints().to_vec();
        for &j in template.joint_order() {
            let (p, c) = template.joint_links(j);
            let joint = template.joint(j);
            let mut pose = world_from_link[p] * (nominal[p].inverse() * nominal[c]);
            if let Some(k) = template.movable_index(j) {
                let axis;
                (pose, axis) =
                    self.onto_identified_axis(k, &frames[k], pose, &template.movable_axis(k));
                joints[j].kind.set_axis(axis);
            }
            if let Some(e) = end_of_link[c] {
                let target = points[e].coords;
                if let Some(k) = template.movable_index(j) {
                    self.check_end_on_axis(k, &frames[k], e, &target, &joint.name)?;
                }
                pose.translation.vector = target;
            }
            world_from_link[c] = pose;
            joints[j].parent_from_joint = world_from_link[p].inverse() * pose;
        }
        Robot::new(
            template.name(),
            template.links().to_vec(),
            joints,
            template.materials().to_vec(),
        )
        .map_err(|e| CpcError::Export {
            robot_name: template.name().to_string(),
            cause: e.to_string(),
        })
    }

    /// Refuses a template whose movable joints (names, kinds, count) are not the model's.
    fn check_structure(&self, template: &Robot) -> Result<(), CpcError> {
        let names: Vec<&str> = self.joints.iter().map(|j| j.name.as_str()).collect();
        let kinds_match = self.joints.iter().enumerate().all(|(k, j)| {
            k < template.dof()
                && template.movable(k).kind.is_rotary() == (j.kind == AxisKind::Revolute)
        });
        if names != template.movable_names() || !kinds_match || self.dof() != template.dof() {
            return Err(CpcError::JointMismatch {
                robot_name: template.name().to_string(),
                model: joint_list(self.joints.iter().map(|j| {
                    (
                        j.name.as_str(),
                        match j.kind {
                            AxisKind::Revolute => "revolute",
                            AxisKind::Prismatic => "prismatic",
                        },
                    )
                })),
                robot: joint_list(
                    (0..template.dof())
                        .map(|m| template.movable(m))
                        .map(|j| (j.name.as_str(), j.kind.as_str())),
                ),
            });
        }
        Ok(())
    }

    /// The nominal `pose` of joint `k`'s child link turned by the smallest rotation that aligns
    /// its URDF axis `urdf_axis` with the identified one (frame `{k}` at zero is `frame`) and, for
    /// a revolute joint, moved onto the identified axis; with the axis in the turned link frame.
    fn onto_identified_axis(
        &self,
        k: usize,
        frame: &Isometry3<f64>,
        mut pose: Isometry3<f64>,
        urdf_axis: &Unit<Vector3<f64>>,
    ) -> (Isometry3<f64>, Unit<Vector3<f64>>) {
        let dir = frame.rotation * Vector3::z() * self.joints[k].sign;
        let guess = pose.rotation * urdf_axis.into_inner();
        let turn = UnitQuaternion::rotation_between(&guess, &dir).unwrap_or_else(|| {
            // Opposite directions: half a turn about any perpendicular.
            let perp = guess
                .cross(&Vector3::x())
                .try_normalize(1e-6)
                .unwrap_or(Vector3::y());
            UnitQuaternion::from_axis_angle(&Unit::new_unchecked(perp), std::f64::consts::PI)
        });
        pose.rotation = turn * pose.rotation;
        if self.joints[k].kind == AxisKind::Revolute {
            let on_axis =
                project_onto_line(&pose.translation.vector, &frame.translation.vector, &dir);
            pose.translation.vector = on_axis;
        }
        (pose, Unit::new_normalize(pose.rotation.inverse() * dir))
    }

    /// Refuses end `e`'s point `target` when it is the moving link of revolute joint `k` (URDF
    /// name `joint`) and lies off that joint's axis: the link's origin must stay on it.
    fn check_end_on_axis(
        &self,
        k: usize,
        frame: &Isometry3<f64>,
        e: usize,
        target: &Vector3<f64>,
        joint: &str,
    ) -> Result<(), CpcError> {
        if self.joints[k].kind != AxisKind::Revolute {
            return Ok(());
        }
        let dir = frame.rotation * Vector3::z();
        let foot = project_onto_line(target, &frame.translation.vector, &dir);
        let off = (target - foot).norm();
        if off > 1e-9 {
            return Err(CpcError::EndOffAxis {
                end: self.ends[e].name.clone(),
                joint: joint.to_string(),
                distance_mm: off * 1e3,
            });
        }
        Ok(())
    }
}

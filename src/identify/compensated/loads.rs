//! What the extended model knows of a data set whatever its parameters: per sample the gravity
//! loads on the joints (docs/MATH.md §10) and the compliant links' torques, taken on a model's
//! geometry under the gravity the data state (`super::masses`) or else on the nominal robot with
//! gravity along its root's −z, the approach, the side of each joint's play, and the compliant
//! links with their representation-free joint frames (`frames::joint_frame`). A sample measured
//! under a payload takes its loads with the payload's mass on its link.

use nalgebra::{Isometry3, Point3, Vector3};

use super::LOAD_FLOOR;
use super::frames::joint_frame;
use super::masses::Masses;
use super::terms::NonGeometricTerm;
use crate::identify::IdentifyError;
use crate::measure::measurement::Sample;
use crate::model::cpc::CpcModel;
use crate::model::loads::{
    STANDARD_GRAVITY, down_root_z, link_is_below, link_load, static_loads_at,
};
use crate::model::payload::{Payload, attach};
use crate::model::robot::{ApproachSide, LinkIndex, Robot};

/// A compliant link as the model carries it.
#[derive(Debug, Clone)]
pub(super) struct BendingLink {
    pub(super) link: LinkIndex,
    /// The model joint whose moved frame carries the link.
    pub(super) joint: usize,
    /// The model end, carried by that joint's moved frame, that fixes the link's
    /// [`joint_frame`].
    pub(super) reference: usize,
    /// The link's frame in that joint frame (from the nominal robot).
    pub(super) joint_frame_from_link: Isometry3<f64>,
    /// Per model end: whether it hangs below the link.
    pub(super) carries: Vec<bool>,
}

impl BendingLink {
    /// The link's frame in the measurement frame, given `model`'s moved frames at a sample.
    pub(super) fn world_from_link(
        &self,
        model: &CpcModel,
        moved: &[Isometry3<f64>],
    ) -> Isometry3<f64> {
        let point = moved[self.joint] * Point3::from(model.ends[self.reference].point_m);
        joint_frame(model, self.joint, moved, &point) * self.joint_frame_from_link
    }
}

/// What the extended model knows of a data set, independent of the parameters: per sample the
/// nominal loads, the links' torques and the approach, and the compliant links.
pub(super) struct Loads<'a> {
    pub(super) robot: &'a Robot,
    /// Gravity in the measurement frame, m/s², when the data state it (else along −z of the
    /// robot's root, [`STANDARD_GRAVITY`]).
    pub(super) gravity_in_world: Option<Vector3<f64>>,
    /// Per sample (of the data set), per movable joint.
    pub(super) joint: Vec<Vec<f64>>,
    /// Per sample, per bending link: torque in the link frame.
    pub(super) link: Vec<Vec<Vector3<f64>>>,
    /// [`Loads::joint`] and [`Loads::link`] on the nominal robot standing level (gravity along
    /// its root's −z): a compliance they leave without load is loaded only by the lean
    /// (`select`).
    pub(super) level: (Vec<Vec<f64>>, Vec<Vec<Vector3<f64>>>),
    pub(super) approach: Vec<Option<Vec<ApproachSide>>>,
    pub(super) links: Vec<BendingLink>,
}

impl<'a> Loads<'a> {
    /// The loads of every sample of `samples` for `model`'s ends, with `bending` (robot link
    /// indices) as the compliant links: under gravity `gravity_in_world` (m/s², in the
    /// measurement frame) on `model`'s geometry, or without it on the nominal `robot` with
    /// [`STANDARD_GRAVITY`] along its root's −z; the nominal robot's masses placed at
    /// `placement` (a compensation's [`Compensation::nominal_placement`](super::Compensation)),
    /// or where the calibration samples put it.
    pub(super) fn new(
        robot: &'a Robot,
        model: &CpcModel,
        samples: &[Sample],
        bending: &[LinkIndex],
        gravity_in_world: Option<Vector3<f64>>,
        placement: Option<Isometry3<f64>>,
    ) -> Result<Loads<'a>, IdentifyError> {
        check_joint_order(robot, model)?;
        let links = bending_links(robot, model, bending)?;
        // Every payload's masses placed as the robot's are.
        let placement = match (gravity_in_world, placement) {
            (Some(_), None) => Some(Masses::placement(robot, model, samples)?),
            (_, p) => p,
        };
        let masses = (gravity_in_world)
            .map(|g| Masses::new(robot, model, samples, g, placement))
            .transpose()?;
        let loaded = Loaded::of(robot, model, samples, gravity_in_world, placement)?;
        let down = down_root_z(STANDARD_GRAVITY);
        let mut level = (
            Vec::with_capacity(samples.len()),
            Vec::with_capacity(samples.len()),
        );
        let mut joint = Vec::with_capacity(samples.len());
        let mut link = Vec::with_capacity(samples.len());
        for s in samples {
            if s.q.len() != robot.dof() {
                level.0.push(vec![0.0; robot.dof()]);
                level.1.push(vec![Vector3::zeros(); links.len()]);
                continue;
            }
            let (robot, masses) = loaded.get(s).unwrap_or((robot, masses.as_ref()));
            let poses = robot.root_from_links(&s.q);
            level.0.push(static_loads_at(robot, &poses, &down));
            level.1.push(
                (links.iter())
                    .map(|b| link_load(robot, &poses, &down, b.link))
                    .collect(),
            );
            let Some(masses) = masses else { continue };
            let moved = model.world_from_moved(&s.q);
            joint.push(masses.joint_loads(robot, model, &moved));
            link.push(
                (links.iter())
                    .map(|b| {
                        let at = b.world_from_link(model, &moved);
                        masses.link_load(robot, model, &moved, b.link, &at)
                    })
                    .collect(),
            );
        }
        if masses.is_none() {
            (joint, link) = level.clone();
        }
        Ok(Loads {
            robot,
            gravity_in_world: masses.as_ref().map(Masses::gravity),
            joint,
            link,
            level,
            approach: samples.iter().map(|s| s.approach.clone()).collect(),
            links,
        })
    }

    /// The side of joint `m`'s play at sample `i` under friction `friction`.
    pub(super) fn side(&self, i: usize, m: usize, friction: f64) -> f64 {
        let load = self.joint[i][m];
        if load.abs() > friction.max(LOAD_FLOOR) {
            load.signum()
        } else {
            self.trailing(i, m)
        }
    }

    /// The side of every joint's play at every sample under the frictions `friction` (one per
    /// movable joint; `None`: every load holds the joint).
    pub(super) fn sides(&self, friction: &[Option<f64>]) -> Vec<Vec<f64>> {
        (0..self.joint.len())
            .map(|i| {
                (0..friction.len())
                    .map(|m| self.side(i, m, friction[m].unwrap_or(0.0)))
                    .collect()
            })
            .collect()
    }

    /// The side trailing joint `m`'s last move at sample `i` (0 when unknown or unmoved).
    pub(super) fn trailing(&self, i: usize, m: usize) -> f64 {
        self.approach[i]
            .as_ref()
            .and_then(|a| a.get(m))
            .map_or(0.0, |a| -a.sign())
    }
}

impl Loads<'_> {
    /// A term's quantity as the scores name it: `tilt stiffness`, `tilt backlash`,
    /// `plate_link about y stiffness`.
    pub(super) fn quantity_name(&self, e: NonGeometricTerm) -> String {
        match e {
            NonGeometricTerm::JointCompliance(m) => {
                format!("{} stiffness", self.robot.movable(m).name)
            }
            NonGeometricTerm::Backlash(m) => format!("{} backlash", self.robot.movable(m).name),
            NonGeometricTerm::LinkCompliance(l, a) => format!(
                "{} about {} stiffness",
                self.robot.link(self.links[l].link).name,
                ["x", "y", "z"][a]
            ),
        }
    }

    /// A term's name in reports.
    pub(super) fn name(&self, e: NonGeometricTerm) -> String {
        match e {
            NonGeometricTerm::JointCompliance(m) => {
                format!("joint '{}' compliance", self.robot.movable(m).name)
            }
            NonGeometricTerm::Backlash(m) => {
                format!("joint '{}' backlash", self.robot.movable(m).name)
            }
            NonGeometricTerm::LinkCompliance(l, a) => format!(
                "link '{}' compliance about {}",
                self.robot.link(self.links[l].link).name,
                ["x", "y", "z"][a]
            ),
        }
    }
}

/// The robot carrying each payload of a data set, with its masses under the stated gravity.
struct Loaded(Vec<(Payload, Robot, Option<Masses>)>);

impl Loaded {
    /// Every distinct payload of `samples` on `robot` (its masses placed at `placement` under
    /// `gravity_in_world`, when stated); refused when a payload cannot be attached.
    fn of(
        robot: &Robot,
        model: &CpcModel,
        samples: &[Sample],
        gravity_in_world: Option<Vector3<f64>>,
        placement: Option<Isometry3<f64>>,
    ) -> Result<Loaded, IdentifyError> {
        let mut out: Vec<(Payload, Robot, Option<Masses>)> = Vec::new();
        for p in samples.iter().filter_map(|s| s.payload.as_ref()) {
            if out.iter().any(|(q, ..)| q == p) {
                continue;
            }
            let (with, _) = attach(robot, p).map_err(|e| IdentifyError::BadModel {
                what: format!("a sample's payload: {e}"),
            })?;
            let masses = (gravity_in_world)
                .map(|g| Masses::new(&with, model, samples, g, placement))
                .transpose()?;
            out.push((p.clone(), with, masses));
        }
        Ok(Loaded(out))
    }

    /// The robot carrying sample `s`'s payload and its masses, when it has one.
    fn get(&self, s: &Sample) -> Option<(&Robot, Option<&Masses>)> {
        let p = s.payload.as_ref()?;
        (self.0.iter())
            .find(|(q, ..)| q == p)
            .map(|(_, r, m)| (r, m.as_ref()))
    }
}

/// Refuses a model whose joints are not the robot's movable joints in the robot's order.
fn check_joint_order(robot: &Robot, model: &CpcModel) -> Result<(), IdentifyError> {
    for (k, j) in model.joints.iter().enumerate() {
        if k >= robot.dof() || robot.movable(k).name != j.name {
            return Err(IdentifyError::BadModel {
                what: format!(
                    "model joint '{}' is not movable joint {k} of the robot: the compensated method needs the model's joints in the robot's order",
                    j.name
                ),
            });
        }
    }
    Ok(())
}

/// The compliant links among `bending` (robot link indices) that `model` can carry: each with
/// its last movable joint, an end on that joint fixing its joint frame, and the ends below it.
fn bending_links(
    robot: &Robot,
    model: &CpcModel,
    bending: &[LinkIndex],
) -> Result<Vec<BendingLink>, IdentifyError> {
    let nominal = CpcModel::from_robot(robot, &Isometry3::identity(), &robot.leaf_links())
        .map_err(|e| IdentifyError::BadModel {
            what: e.to_string(),
        })?;
    let zero = vec![0.0; robot.dof()];
    let moved = nominal.world_from_moved(&zero);
    let poses = robot.root_from_links(&zero);
    let mut links = Vec::new();
    for &link in bending {
        let Some(joint) = robot.last_movable_of_link(link) else {
            continue;
        };
        let carries: Vec<bool> = model
            .ends
            .iter()
            .map(|e| {
                robot
                    .link_index(&e.name)
                    .is_some_and(|i| link_is_below(robot, i, link))
            })
            .collect();
        // An end on the link's own joint, in the nominal model too, fixes the joint frame.
        let Some((reference, nominal_end)) = (0..model.ends.len()).find_map(|e| {
            let name = &model.ends[e].name;
            (carries[e] && model.ends[e].joint == Some(joint))
                .then(|| nominal.ends.iter().find(|n| &n.name == name))
                .flatten()
                .map(|n| (e, n))
        }) else {
            continue;
        };
        let point = moved[joint] * Point3::from(nominal_end.point_m);
        links.push(BendingLink {
            link,
            joint,
            reference,
            joint_frame_from_link: joint_frame(&nominal, joint, &moved, &point).inverse()
                * poses[link],
            carries,
        });
    }
    Ok(links)
}

/// The compliant links the compensated method models by default: the link of each end's last
/// movable joint (the mount that carries it).
pub fn default_bending_links(robot: &Robot, model: &CpcModel) -> Vec<LinkIndex> {
    let mut out = Vec::new();
    for e in &model.ends {
        let Some(k) = e.joint else { continue };
        let link = robot.joint_links(robot.movable_joint(k)).1;
        if !out.contains(&link) {
            out.push(link);
        }
    }
    out
}

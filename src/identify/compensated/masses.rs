//! The robot's masses carried by a model's geometry (docs/MATH.md §10), for loads taken under a
//! stated gravity: each link's centre of mass fixed in a frame of the link that the model's
//! geometry determines whatever its representation, so that the loads are those of the robot
//! as the model has it standing in the measurement frame (its lean, its links' turns), not the
//! nominal's.
//!
//! A link moved last by joint `j` carries its mass in `j`'s representation-free frame
//! ([`joint_frame`]) towards an anchor the link holds rigidly: the axis of a joint it carries
//! next where that axis stands at least 30° off `j`'s (the nominal robot's most upright one),
//! else the origin of a revolute joint it carries next or an end it carries itself, whichever
//! the nominal robot has farthest from `j`'s axis. The CPC model's moved frame would not do: it leaves a joint's encoder offset to
//! the joint after it, so a link's own centre of mass would miss the offset's turn. A link with
//! no anchor off its axis (nothing it carries tells its turn) keeps its mass in `j`'s moved frame.

use nalgebra::{Isometry3, Point3, Vector3};

use super::frames::joint_frame;
use crate::identify::IdentifyError;
use crate::measure::measurement::{Group, Sample};
use crate::model::cpc::{AxisKind, CpcModel};
use crate::model::loads::link_is_below;
use crate::model::robot::{LinkIndex, Robot};

/// The smallest distance of an anchor point from its link's axis, m, for it to fix the link's
/// turn.
const ANCHOR_FLOOR_M: f64 = 1e-3;
/// The smallest sine of the angle between a child joint's axis and its link's for the child's
/// axis to fix the link's turn (30°).
const ANCHOR_AXIS_FLOOR: f64 = 0.5;

/// What fixes a link's turn about its joint's axis in a model.
#[derive(Debug, Clone, Copy)]
enum Anchor {
    /// The axis of the model's joint `k`, which the link carries.
    Axis(usize),
    /// The origin of the model's (revolute) joint `k`, which the link carries.
    Joint(usize),
    /// The model's end `e`, on the link's own joint.
    End(usize),
    /// Nothing off the axis: the joint's moved frame.
    Moved,
}

/// One link's mass, as a model carries it.
#[derive(Debug, Clone)]
struct Mass {
    link: LinkIndex,
    /// The model joint that moves it last.
    joint: usize,
    anchor: Anchor,
    /// Its centre of mass in the anchored frame, m.
    com: Point3<f64>,
    kg: f64,
}

/// Every mass of a robot on a model's geometry, with gravity in the measurement frame.
#[derive(Debug, Clone)]
pub(super) struct Masses {
    masses: Vec<Mass>,
    /// Gravity in the measurement frame, m/s².
    gravity: Vector3<f64>,
}

/// The end links of `model` in `robot`, and the nominal model of `robot` at `world_from_root`.
fn nominal_at(
    robot: &Robot,
    model: &CpcModel,
    world_from_root: &Isometry3<f64>,
) -> Result<CpcModel, IdentifyError> {
    let bad = |what: String| IdentifyError::BadModel { what };
    let ends: Vec<LinkIndex> = (model.ends.iter())
        .map(|e| {
            (robot.link_index(&e.name))
                .ok_or_else(|| bad(format!("end '{}' is not a link of the robot", e.name)))
        })
        .collect::<Result<_, _>>()?;
    CpcModel::from_robot(robot, world_from_root, &ends).map_err(|e| bad(e.to_string()))
}

impl Masses {
    /// Where the nominal `robot` stands when `model` does: the rigid motion that best maps its
    /// end points onto the model's at the calibration configurations of `samples`; refused when
    /// they place the ends on a line.
    pub(super) fn placement(
        robot: &Robot,
        model: &CpcModel,
        samples: &[Sample],
    ) -> Result<Isometry3<f64>, IdentifyError> {
        let in_root = nominal_at(robot, model, &Isometry3::identity())?;
        let (mut from, mut to) = (Vec::new(), Vec::new());
        for s in samples.iter().filter(|s| s.q.len() == robot.dof()) {
            if s.group != Group::Test {
                from.extend(in_root.end_points(&s.q));
                to.extend(model.end_points(&s.q));
            }
        }
        crate::measure::plate::rigid_fit(&from, &to).ok_or_else(|| IdentifyError::BadModel {
            what: "the calibration configurations place the model's end points on a line: where the robot stands under gravity is undetermined".to_string(),
        })
    }

    /// The masses of `robot` (the model's joints are its movable joints, in order) under
    /// gravity `gravity` (m/s², in the measurement frame). The nominal robot is placed where
    /// `model` stands (the rigid motion that best maps its end points onto the model's at the
    /// calibration configurations of `samples`) to fix each mass in its frame; refused when an
    /// end is not a link of `robot`, the nominal model cannot be made, or the configurations
    /// place the ends on a line.
    pub(super) fn new(
        robot: &Robot,
        model: &CpcModel,
        samples: &[Sample],
        gravity: Vector3<f64>,
        placement: Option<Isometry3<f64>>,
    ) -> Result<Masses, IdentifyError> {
        let world_from_root = match placement {
            Some(p) => p,
            None => Self::placement(robot, model, samples)?,
        };
        let nominal = nominal_at(robot, model, &world_from_root)?;
        let zero = vec![0.0; robot.dof()];
        let moved = nominal.world_from_moved(&zero);
        let poses = robot.root_from_links(&zero);
        let masses = (robot.indexed_links())
            .filter_map(|(link, l)| {
                let inertial = l.inertial.as_ref().filter(|i| i.mass > 0.0)?;
                let joint = robot.last_movable_of_link(link)?;
                let anchor = anchor(&nominal, joint, &moved);
                let com = world_from_root
                    * poses[link]
                    * Point3::from(inertial.link_from_inertial.translation.vector);
                let frame = anchored_frame(&nominal, joint, anchor, &moved);
                Some(Mass {
                    link,
                    joint,
                    anchor,
                    com: frame.inverse() * com,
                    kg: inertial.mass,
                })
            })
            .collect();
        Ok(Masses { masses, gravity })
    }

    /// Gravity in the measurement frame, m/s².
    pub(super) fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Every mass's centre in the measurement frame with `model`'s moved frames `moved`.
    fn centres<'a>(
        &'a self,
        model: &'a CpcModel,
        moved: &'a [Isometry3<f64>],
    ) -> impl Iterator<Item = (&'a Mass, Point3<f64>)> + 'a {
        (self.masses.iter())
            .map(move |m| (m, anchored_frame(model, m.joint, m.anchor, moved) * m.com))
    }

    /// The static gravity load on every joint of `model` with its moved frames `moved`, as
    /// [`crate::model::loads::static_loads`] gives it on a robot (positive loads push the joint
    /// towards positive values).
    pub(super) fn joint_loads(
        &self,
        robot: &Robot,
        model: &CpcModel,
        moved: &[Isometry3<f64>],
    ) -> Vec<f64> {
        let mut loads = vec![0.0; model.joints.len()];
        for (mass, com) in self.centres(model, moved) {
            let force = self.gravity * mass.kg;
            for (j, load) in loads.iter_mut().enumerate() {
                if !robot.link_moves_with(mass.link, j) {
                    continue;
                }
                let axis = moved[j].rotation * Vector3::z() * model.joints[j].sign;
                *load += match model.joints[j].kind {
                    AxisKind::Revolute => {
                        axis.dot(&(com.coords - moved[j].translation.vector).cross(&force))
                    }
                    AxisKind::Prismatic => axis.dot(&force),
                };
            }
        }
        loads
    }

    /// The torque gravity exerts on `link` (at `world_from_link`) from everything below it, in
    /// the link's frame, as [`crate::model::loads::link_load`] gives it.
    pub(super) fn link_load(
        &self,
        robot: &Robot,
        model: &CpcModel,
        moved: &[Isometry3<f64>],
        link: LinkIndex,
        world_from_link: &Isometry3<f64>,
    ) -> Vector3<f64> {
        let origin = world_from_link.translation.vector;
        let torque: Vector3<f64> = (self.centres(model, moved))
            .filter(|(m, _)| link_is_below(robot, m.link, link))
            .map(|(m, com)| (com.coords - origin).cross(&(self.gravity * m.kg)))
            .sum();
        world_from_link.rotation.inverse() * torque
    }
}

/// The anchor of joint `j`'s link in `model` (moved frames `moved`): the axis of a joint it
/// carries next that is most across its own, if at least [`ANCHOR_AXIS_FLOOR`]; else of the
/// revolute joints it carries next and the ends on it, the farthest from its axis, if at least
/// [`ANCHOR_FLOOR_M`].
fn anchor(model: &CpcModel, j: usize, moved: &[Isometry3<f64>]) -> Anchor {
    let children = || (0..model.joints.len()).filter(move |&k| model.joints[k].parent == Some(j));
    let axis = moved[j].rotation * Vector3::z();
    let across = |k: usize| (moved[k].rotation * Vector3::z()).cross(&axis).norm();
    let turned = children()
        .map(|k| (k, across(k)))
        .filter(|(_, s)| *s >= ANCHOR_AXIS_FLOOR)
        .max_by(|a, b| a.1.total_cmp(&b.1));
    if let Some((k, _)) = turned {
        return Anchor::Axis(k);
    }
    let joints = children()
        .filter(|&k| model.joints[k].kind == AxisKind::Revolute)
        .map(Anchor::Joint);
    let ends = (0..model.ends.len())
        .filter(|&e| model.ends[e].joint == Some(j))
        .map(Anchor::End);
    let origin = Point3::from(moved[j].translation.vector);
    let off_axis = |a: Anchor| {
        let r = anchor_point(model, j, a, moved) - origin;
        (r - axis * r.dot(&axis)).norm()
    };
    joints
        .chain(ends)
        .map(|a| (a, off_axis(a)))
        .filter(|(_, d)| *d >= ANCHOR_FLOOR_M)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(Anchor::Moved, |(a, _)| a)
}

/// The point of anchor `a` of joint `j`'s link in the measurement frame (for an axis, a metre
/// along its direction of positive motion from `j`'s moved frame's origin).
fn anchor_point(model: &CpcModel, j: usize, a: Anchor, moved: &[Isometry3<f64>]) -> Point3<f64> {
    match a {
        Anchor::Axis(k) => {
            let direction = moved[k].rotation * Vector3::z() * model.joints[k].sign;
            Point3::from(moved[j].translation.vector + direction)
        }
        Anchor::Joint(k) => Point3::from(moved[k].translation.vector),
        Anchor::End(e) => moved[j] * Point3::from(model.ends[e].point_m),
        Anchor::Moved => Point3::from(moved[j].translation.vector),
    }
}

/// The frame joint `j`'s link carries its mass in: [`joint_frame`] towards its anchor, or the
/// moved frame.
fn anchored_frame(
    model: &CpcModel,
    j: usize,
    a: Anchor,
    moved: &[Isometry3<f64>],
) -> Isometry3<f64> {
    match a {
        Anchor::Moved => moved[j],
        _ => joint_frame(model, j, moved, &anchor_point(model, j, a, moved)),
    }
}

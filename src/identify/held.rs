//! Held joints: the movable joints a measurement set cannot calibrate and does not need to.
//!
//! A movable joint that moves no measured end (a finger, a gripper, a tool changer beside the
//! targets) tells the data nothing, and nothing the data hold depends on it. When it also keeps
//! one value in every row (to [`STILL_TOLERANCE`]), it is *held*: every identifier
//! ([`crate::identify::run`]) and the Cramér–Rao bounds see the robot with that joint fixed at its
//! value ([`Hold::robot`]) and the data without its column ([`Hold::data`]), so the identified
//! parameters of every other joint are those of the same robot without it, bit for bit, and no
//! check or rank test ever names it. The identified model then gets the held joint back where
//! the nominal robot has it on its parent link ([`Hold::expand`]: the calibrated URDF keeps its
//! nominal origin and axis), and [`crate::identify::Identification::held`] lists it.
//!
//! A joint that moves no measured end but changes value in the data can be neither calibrated
//! nor held: that is an error naming it and two samples ([`NotHeld`]).

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::check::show;
use crate::identify::checks::{STILL_TOLERANCE, check_data};
use crate::identify::{IdentifyError, names};
use crate::measure::measurement::{Group, MeasurementSet, Sample};
use crate::model::cpc::{CpcEnd, CpcJoint, CpcModel};
use crate::model::robot::{JointKind, Motion, Robot};

/// A joint the data hold: it moves no measured end and keeps one value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeldJoint {
    pub joint: String,
    /// Rotary (rad) or linear (m); `rotary` (true or false) in reports.
    #[serde(rename = "rotary", with = "crate::model::robot::rotary_flag")]
    pub motion: Motion,
    /// The value it keeps in every row, rad or m.
    pub value: f64,
}

/// A joint that moves no measured end but changes value in the data: it can be neither
/// calibrated nor held. Two samples where its values differ are named.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "joint '{joint}' moves no measured end (ends in the data: {ends}), so it cannot be calibrated, and it is not held at one value either: group '{group_a}' sample {sample_a} has it at {}, group '{group_b}' sample {sample_b} at {}. Keep it at one value in every row (it is then held: left at its nominal), or measure an end it moves",
    show(*.value_a),
    show(*.value_b)
)]
pub struct NotHeld {
    pub joint: String,
    /// The measured ends, named.
    pub ends: String,
    pub group_a: String,
    pub sample_a: u64,
    /// Its value there, rad or m.
    pub value_a: f64,
    pub group_b: String,
    pub sample_b: u64,
    pub value_b: f64,
}

/// `bound(truth, robot, data, test_configs)` on what `data` leave to calibrate: on the robot,
/// data, model and test configurations without the joints the data hold ([`Hold`]) when there
/// are any, else as given. How both Cramér–Rao bounds leave held joints out.
pub(crate) fn without_held<T, E: From<IdentifyError>>(
    truth: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    test_configs: &[Vec<f64>],
    bound: impl FnOnce(&CpcModel, &Robot, &MeasurementSet, &[Vec<f64>]) -> Result<T, E>,
) -> Result<T, E> {
    match Hold::of(robot, data)? {
        None => bound(truth, robot, data, test_configs),
        Some(hold) => {
            let tests: Vec<Vec<f64>> = test_configs.iter().map(|q| hold.configuration(q)).collect();
            bound(&hold.model(truth), &hold.robot, &hold.data(data), &tests)
        }
    }
}

/// A robot with its held joints fixed, and the maps between its configurations and the full
/// robot's.
#[derive(Debug, Clone)]
pub struct Hold {
    /// The robot with every held joint a fixed joint at its held value (its links, names and
    /// inertials unchanged; the other movable joints in the same order).
    pub robot: Robot,
    /// The held joints, in configuration order.
    pub held: Vec<HeldJoint>,
    /// Per movable joint of the full robot: its index in `robot`, or `None` when held.
    reduced_of: Vec<Option<usize>>,
    /// Per movable joint of `robot`: its index in the full robot.
    kept: Vec<usize>,
}

impl Hold {
    /// The joints of `robot` that `data` hold, or `None` when none is (or when the data do not
    /// pass [`check_data`]: the identifier then says why). An error when a joint moves no
    /// measured end but changes value, or has a calibration group of its own.
    pub fn of(robot: &Robot, data: &MeasurementSet) -> Result<Option<Hold>, IdentifyError> {
        let Ok(ends) = check_data(robot, data) else {
            return Ok(None);
        };
        let mut held = Vec::new();
        for m in 0..robot.dof() {
            if ends.iter().any(|&e| robot.link_moves_with(e, m)) {
                continue;
            }
            let joint = robot.movable(m);
            let ends = || names(robot, &ends);
            if data.group(Group::Joint(m)).next().is_some() {
                return Err(IdentifyError::NoEnd {
                    joint: joint.name.clone(),
                    ends: ends(),
                });
            }
            let first: &Sample = &data.samples[0];
            if let Some(s) =
                (data.samples.iter()).find(|s| (s.q[m] - first.q[m]).abs() > STILL_TOLERANCE)
            {
                return Err(IdentifyError::NotHeld(Box::new(NotHeld {
                    joint: joint.name.clone(),
                    ends: ends(),
                    group_a: first.group.name(robot),
                    sample_a: first.id,
                    value_a: first.q[m],
                    group_b: s.group.name(robot),
                    sample_b: s.id,
                    value_b: s.q[m],
                })));
            }
            held.push((m, first.q[m]));
        }
        if held.is_empty() {
            return Ok(None);
        }
        Hold::new(robot, &held).map(Some)
    }

    /// `robot` with the movable joints `held` (configuration index, value) fixed.
    fn new(robot: &Robot, held: &[(usize, f64)]) -> Result<Hold, IdentifyError> {
        let mut joints = robot.joints().to_vec();
        let mut reduced_of = vec![None; robot.dof()];
        let mut kept = Vec::new();
        for m in 0..robot.dof() {
            match held.iter().find(|(h, _)| *h == m) {
                Some(&(_, value)) => {
                    let j = &mut joints[robot.movable_joint(m).get()];
                    j.parent_from_joint *= j.joint_from_child(value);
                    j.kind = JointKind::Fixed;
                    j.dynamics = None;
                    // A fixed joint follows no other (a gripper's mimic finger, held with
                    // the finger it follows).
                    j.mimic = None;
                }
                None => {
                    reduced_of[m] = Some(kept.len());
                    kept.push(m);
                }
            }
        }
        let fixed = Robot::new(
            robot.name(),
            robot.links().to_vec(),
            joints,
            robot.materials().to_vec(),
        )
        .map_err(|e| IdentifyError::BadModel {
            what: format!("the robot with its held joints fixed is not valid: {e}"),
        })?;
        Ok(Hold {
            robot: fixed,
            held: (held.iter())
                .map(|&(m, value)| HeldJoint {
                    joint: robot.movable(m).name.clone(),
                    motion: robot.movable_motion(m),
                    value,
                })
                .collect(),
            reduced_of,
            kept,
        })
    }

    /// A configuration of the full robot as one of [`Hold::robot`] (the held values left
    /// out); one of another length unchanged.
    pub fn configuration(&self, q: &[f64]) -> Vec<f64> {
        if q.len() != self.reduced_of.len() {
            return q.to_vec();
        }
        self.kept.iter().map(|&m| q[m]).collect()
    }

    /// `data` for [`Hold::robot`]: each sample's joint values and approach sides without the
    /// held joints', each joint group renumbered ([`Hold::of`] refused a held joint's group).
    pub fn data(&self, data: &MeasurementSet) -> MeasurementSet {
        let samples = (data.samples.iter())
            .map(|s| Sample {
                group: match s.group {
                    Group::Joint(m) => Group::Joint(self.reduced_of[m].unwrap_or(m)),
                    other => other,
                },
                id: s.id,
                q: self.configuration(&s.q),
                points: s.points.clone(),
                payload: s.payload.clone(),
                approach: (s.approach.as_ref()).map(|a| {
                    self.kept
                        .iter()
                        .filter_map(|&m| a.get(m).copied())
                        .collect()
                }),
            })
            .collect();
        MeasurementSet {
            samples,
            gravity_in_world: data.gravity_in_world,
            coupled_joints: data.coupled_joints.clone(),
        }
    }

    /// The model of the full robot `full` without its held joints (a model of
    /// [`Hold::robot`]); the held joints move no end, so its end points are `full`'s.
    pub fn model(&self, full: &CpcModel) -> CpcModel {
        let reduce = |k: Option<usize>| k.and_then(|k| self.reduced_of[k]);
        CpcModel {
            joints: (self.kept.iter())
                .map(|&m| CpcJoint {
                    parent: reduce(full.joints[m].parent),
                    ..full.joints[m].clone()
                })
                .collect(),
            ends: (full.ends.iter())
                .map(|e| CpcEnd {
                    joint: reduce(e.joint),
                    ..e.clone()
                })
                .collect(),
        }
    }

    /// The model of the full robot from `reduced`, a model of [`Hold::robot`]: its joints and
    /// ends as identified, each held joint where `nominal` has it on its parent link (its URDF
    /// frame at the nominal pose in that link as the calibrated robot,
    /// [`CpcModel::to_robot`], places it).
    pub fn expand(&self, reduced: &CpcModel, nominal: &Robot) -> Result<CpcModel, IdentifyError> {
        let nominal_model =
            CpcModel::from_robot(nominal, &Isometry3::identity(), &[]).map_err(|e| {
                IdentifyError::BadModel {
                    what: e.to_string(),
                }
            })?;
        let full = |k: Option<usize>| k.map(|k| self.kept[k]);
        let joints = (0..self.reduced_of.len())
            .map(|m| match self.reduced_of[m] {
                Some(k) => CpcJoint {
                    parent: full(reduced.joints[k].parent),
                    ..reduced.joints[k].clone()
                },
                None => nominal_model.joints[m].clone(),
            })
            .collect();
        let ends = (reduced.ends.iter())
            .map(|e| CpcEnd {
                joint: full(e.joint),
                ..e.clone()
            })
            .collect();
        Ok(self.placed(CpcModel { joints, ends }, nominal))
    }

    /// `model` with each held joint where `nominal` has it on its parent link, as the calibrated
    /// robot ([`CpcModel::to_robot`]) places that link: its URDF frame at the nominal pose in
    /// the calibrated parent link, so that the calibrated URDF keeps the held joint's nominal
    /// origin and axis. `model` as it is (the held joints as in `nominal`'s CPC model, in its
    /// root frame) when it cannot be exported.
    fn placed(&self, mut model: CpcModel, nominal: &Robot) -> CpcModel {
        let Ok(exported) = model.to_robot(nominal) else {
            return model;
        };
        let zero = vec![0.0; nominal.dof()];
        let (nominal_links, mut links) = (
            nominal.root_from_links(&zero),
            exported.root_from_links(&zero),
        );
        // Links below a held joint: chained from their parent link as in the nominal robot.
        let mut below = vec![false; links.len()];
        for &j in nominal.joint_order() {
            let (p, c) = nominal.joint_links(j);
            let held = nominal
                .movable_index(j)
                .is_some_and(|m| self.reduced_of[m].is_none());
            if held || below[p.get()] {
                below[c.get()] = true;
                links[c] = links[p] * (nominal_links[p].inverse() * nominal_links[c]);
            }
        }
        let mut moved: Vec<Isometry3<f64>> = Vec::with_capacity(model.dof());
        for m in 0..model.dof() {
            let parent = model.joints[m].parent;
            let world_from_parent = parent.map_or(Isometry3::identity(), |p| moved[p]);
            if self.reduced_of[m].is_none() {
                let j = nominal.movable_joint(m);
                let (p, _) = nominal.joint_links(j);
                let world_from_urdf_joint = links[p] * nominal.joint(j).parent_from_joint;
                model.joints[m] = CpcJoint::from_urdf_joint(
                    nominal.joint(j),
                    parent,
                    &(world_from_parent.inverse() * world_from_urdf_joint),
                    &nominal.movable_axis(m),
                );
            }
            moved.push(world_from_parent * model.joints[m].parent_from_joint());
        }
        model
    }
}

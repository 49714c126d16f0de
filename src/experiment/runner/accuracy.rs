//! A trial's accuracy test (`[accuracy]`, docs/MATH.md §6, "ISO 9283"): a model's inverse gives
//! the commands for the test's poses, the true robot is moved through the cycles by the trial's
//! physics (from its home, first to the cycle's last pose, unmeasured, then every cycle's poses
//! in order, each through the plan's approach waypoints), and the instrument measures where the
//! target went, with its noise.
//!
//! The nominal model's commands are those found when the scenario was read; an identified
//! model's are its geometric inverse from them; the compensated method's are its whole model's
//! inverse, with the backlash side each joint arrives from in the cycle (found from the
//! commands, again until the sides stay).

use nalgebra::Point3;

use super::physics_poses;
use crate::experiment::plan::{self, Command};
use crate::experiment::scenario::{AccuracyTest, Scenario};
use crate::experiment::seeds::accuracy_noise;
use crate::identify::compensated::{CompensatedInverseError, Compensation};
use crate::measure::measurement::Group;
use crate::model::cpc::CpcModel;
use crate::model::inverse::{InverseError, PointTarget, inverse};
use crate::model::robot::{ApproachSide, Robot};
use crate::physics::PhysicsError;
use crate::score::accuracy::{AccuracyScore, Attained};

/// What gives the commands: a controller with the nominal model, or an identified one.
#[derive(Debug, Clone, Copy)]
pub enum Controller<'a> {
    /// The nominal robot (before calibration).
    Nominal,
    /// An identified model's geometry.
    Geometric(&'a CpcModel),
    /// The compensated method's model: its geometry with its compensation.
    Compensated {
        model: &'a CpcModel,
        compensation: &'a Compensation,
    },
}

/// Why a model could not be tested.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AccuracyError {
    #[error("the model's inverse at {pose}: {source}")]
    Inverse { pose: String, source: InverseError },
    #[error("the compensated model's inverse at {pose}: {source}")]
    Compensated {
        pose: String,
        source: CompensatedInverseError,
    },
    #[error("the physics of the accuracy test: {0}")]
    Physics(#[from] PhysicsError),
}

/// The accuracy test `test` of scenario `s` on trial `trial`'s true robot `truth`, the
/// commands given by `controller`.
pub fn accuracy_test(
    s: &Scenario,
    test: &AccuracyTest,
    truth: &Robot,
    trial: usize,
    controller: Controller<'_>,
) -> Result<AccuracyScore, AccuracyError> {
    let q = pose_commands(s, test, controller)?;
    let cmds = cycle(s, test, &q);
    let root_from_links = match &s.physics {
        Some(params) => physics_poses(truth, params, &cmds)?.root_from_links,
        None => cmds.iter().map(|c| truth.root_from_links(&c.q)).collect(),
    };
    // The first move, to the cycle's last pose, is not measured.
    let world_from_links = (root_from_links.iter().skip(1)).map(|links| {
        links
            .iter()
            .map(|p| s.world_from_root * p)
            .collect::<Vec<_>>()
    });
    let mut noise = accuracy_noise(s, trial);
    let end = s.ends[test.end];
    let observer = s.measurement.observer(&mut noise);
    let measured = plan::measure(truth, &[end], &cmds[1..], world_from_links, observer);
    let n = test.order.len();
    let attained = (measured.data.samples.iter())
        .filter_map(|sample| {
            let k = sample.id as usize;
            let point = sample.points.first()?;
            Some(Attained {
                cycle: k / n,
                pose: test.order[k % n],
                measured_in_world: point.point_in_world,
                orientation_in_world: point.world_from_plate_rotation,
            })
        })
        .collect();
    let lost = measured.views_commanded() - measured.views_measured();
    let commanded: Vec<Point3<f64>> = test.poses.iter().map(|p| p.commanded_in_world).collect();
    Ok(AccuracyScore::new(
        &commanded,
        attained,
        lost,
        test.distance_between,
    ))
}

/// The commands that send the target to each pose of `test` (in the test's pose order) under
/// `controller`.
pub fn pose_commands(
    s: &Scenario,
    test: &AccuracyTest,
    controller: Controller<'_>,
) -> Result<Vec<Vec<f64>>, AccuracyError> {
    let geometric = |model: &CpcModel| -> Result<Vec<Vec<f64>>, AccuracyError> {
        (test.poses.iter().enumerate())
            .map(|(k, p)| {
                inverse(model, &test.ranges, &[test.target(model, k)], &p.nominal_q).map_err(
                    |source| AccuracyError::Inverse {
                        pose: p.name.clone(),
                        source,
                    },
                )
            })
            .collect()
    };
    match controller {
        Controller::Nominal => Ok(test.poses.iter().map(|p| p.nominal_q.clone()).collect()),
        Controller::Geometric(model) => geometric(model),
        Controller::Compensated {
            model,
            compensation,
        } => compensated_commands(s, test, model, compensation),
    }
}

/// The compensated model's commands: its inverse with the sides each joint arrives from in the
/// cycle the commands make ([`Compensation::inverse_sequence`]).
fn compensated_commands(
    s: &Scenario,
    test: &AccuracyTest,
    model: &CpcModel,
    compensation: &Compensation,
) -> Result<Vec<Vec<f64>>, AccuracyError> {
    let targets: Vec<Vec<PointTarget>> = (0..test.poses.len())
        .map(|k| vec![test.target(model, k)])
        .collect();
    let starts: Vec<Vec<f64>> = test.poses.iter().map(|p| p.nominal_q.clone()).collect();
    (compensation.inverse_sequence(model, &s.robot, &test.ranges, &targets, &starts, |q| {
        arrival_sides(s, test, q)
    }))
    .map_err(|(k, source)| AccuracyError::Compensated {
        pose: test.poses[k].name.clone(),
        source,
    })
}

/// Each pose's approach sides at its last arrival in the cycle the commands `q` make.
fn arrival_sides(s: &Scenario, test: &AccuracyTest, q: &[Vec<f64>]) -> Vec<Vec<ApproachSide>> {
    let cmds = cycle(s, test, q);
    let sides = plan::approach_of(&s.robot, &cmds);
    let mut at = vec![Vec::new(); test.poses.len()];
    for (c, side) in cmds.iter().zip(sides).skip(1) {
        at[test.order[c.id as usize % test.order.len()]] = side;
    }
    at
}

/// The test's moves with the pose commands `q`: the first, unmeasured, to the cycle's last pose,
/// then every cycle's poses in order (sample number `cycle · poses + k`), each through the
/// plan's approach waypoints.
fn cycle(s: &Scenario, test: &AccuracyTest, q: &[Vec<f64>]) -> Vec<Command> {
    let command = |id: u64, q: &[f64]| Command::approached(Group::Pose, id, q, &s.plan.approach);
    let n = test.order.len();
    let last = test.order[n - 1];
    let mut cmds = Vec::with_capacity(1 + test.cycles * n);
    cmds.push(command(0, &q[last]));
    for c in 0..test.cycles {
        for (k, &pose) in test.order.iter().enumerate() {
            cmds.push(command((c * n + k) as u64, &q[pose]));
        }
    }
    cmds
}

//! `[accuracy]`: ISO 9283's pose accuracy test of a scenario (docs/MATH.md §6, "ISO 9283"):
//! the poses one target is sent to (the standard's cube, or the user's own points, in the
//! robot's base frame), the cycles, and each pose's nominal solution, found when the file is
//! read so that a pose the nominal robot cannot reach is refused then, naming it.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::Serialize;

use super::error::ScenarioError;
use super::keys::Keys;
use super::raw::RawAccuracy;
use crate::check::{self, show};
use crate::experiment::plan::Plan;
use crate::experiment::visible::Sight;
use crate::model::cpc::CpcModel;
use crate::model::inverse::{PointTarget, inverse};
use crate::model::robot::{JointRange, LinkIndex, Motion, Robot};
use crate::score::accuracy::iso_poses;

/// The visiting order of ISO 9283's cycle, after a first move to P1: P5, P4, P3, P2, P1
/// (indices into the cube's poses P1–P5).
const ISO_ORDER: [usize; 5] = [4, 3, 2, 1, 0];
/// The poses ISO 9283 takes the distance accuracy between: P2 and P4.
const ISO_DISTANCE: [usize; 2] = [1, 3];

/// A scenario's accuracy test: one target sent to each pose, every cycle, through each
/// model's inverse (the runner's `accuracy`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AccuracyTest {
    /// The target sent: its index in the scenario's ends.
    pub end: usize,
    /// The poses, in the test's own order (P1–P5 for the cube, the user's order otherwise).
    pub poses: Vec<TestPose>,
    /// The order every cycle visits the poses in (indices into `poses`); the robot first
    /// moves, unmeasured, to the last of them, so each pose is approached from the same one.
    pub order: Vec<usize>,
    pub cycles: usize,
    /// The poses the distance accuracy is taken between.
    pub distance_between: [usize; 2],
    /// The cube's edge, m (`None`: the user's points).
    pub cube_edge_m: Option<f64>,
    /// The ranges every inverse keeps within: each joint's limits, less the pre-travel of its
    /// approach.
    pub ranges: Vec<JointRange>,
    /// The configuration the test is centred on (the plan's home but for `centre_joints_deg`
    /// and `centre_joints_mm`).
    pub centre_q: Vec<f64>,
    /// Whether every pose holds the end frame's orientation at `centre_q` (each model its own:
    /// the orientation that model gives there), as ISO 9283's poses keep theirs.
    pub hold_orientation: bool,
}

impl AccuracyTest {
    /// The target of pose `k` for `model`: the pose's point, and with a held orientation the
    /// end frame's orientation `model` gives at the centre configuration.
    pub fn target(&self, model: &CpcModel, k: usize) -> PointTarget {
        let orientation = (self.hold_orientation)
            .then(|| model.ends[self.end].joint)
            .flatten()
            .map(|j| model.world_from_moved(&self.centre_q)[j].rotation);
        PointTarget {
            end: self.end,
            point: self.poses[k].commanded_in_world,
            orientation,
        }
    }
}

/// One pose of the test.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TestPose {
    /// `P1`…`P5` for the cube, `points_mm[i]` for the user's points.
    pub name: String,
    /// Where the target is sent, in the measurement frame.
    pub commanded_in_world: Point3<f64>,
    /// The same in the robot's base frame.
    pub commanded_in_base: Point3<f64>,
    /// The nominal model's joint values for it (from the plan's home): the commands before
    /// calibration, and where the identified models' inverses start.
    pub nominal_q: Vec<f64>,
}

/// `[accuracy]` of a scenario whose robot (with its targets), ends, placement and plan are
/// `robot`, `ends`, `world_from_root` and `plan`; with an instrument (`sight`), every pose
/// must be one it measures on the nominal robot, with its planning margins.
pub(super) fn validate_accuracy(
    keys: &Keys,
    raw: Option<&RawAccuracy>,
    robot: &Robot,
    ends: &[LinkIndex],
    world_from_root: &Isometry3<f64>,
    plan: &Plan,
    sight: Option<&Sight>,
) -> Result<Option<AccuracyTest>, ScenarioError> {
    let Some(raw) = raw else {
        return Ok(None);
    };
    check_cycles(keys, raw.cycles)?;
    let end = target_end(keys, raw.target.as_deref(), robot, ends)?;
    let model = CpcModel::from_robot(robot, world_from_root, ends)
        .map_err(|e| keys.error("accuracy", e.to_string()))?;
    let start = centre_configuration(keys, raw, robot, plan)?;
    let home_in_base = world_from_root.inverse() * model.end_points(&start)[end];
    let (key, named, order, distance_between, cube_edge_m) =
        poses_in_base(keys, raw, home_in_base)?;
    let arrivals = raw.cycles * named.len();
    if arrivals > check::MAX_ACCURACY_ARRIVALS {
        return Err(keys.error(
            "accuracy.cycles",
            format!(
                "{} cycles of {} poses are {arrivals} moves per model and trial, more than {}",
                raw.cycles,
                named.len(),
                check::MAX_ACCURACY_ARRIVALS
            ),
        ));
    }
    let joints = model.chain_joints(end);
    if raw.hold_orientation == Some(true) && joints < 6 {
        return Err(keys.error(
            "accuracy.hold_orientation",
            format!(
                "target '{}' is moved by {joints} joints: holding its orientation as well as its position takes six",
                robot.link(ends[end]).name
            ),
        ));
    }
    let mut test = AccuracyTest {
        end,
        poses: Vec::with_capacity(named.len()),
        order,
        cycles: raw.cycles,
        distance_between,
        cube_edge_m,
        ranges: inverse_ranges(robot, plan),
        hold_orientation: raw.hold_orientation.unwrap_or(joints >= 6),
        centre_q: start,
    };
    let world = PoseContext {
        model: &model,
        robot,
        world_from_root,
        sight,
    };
    for (name, commanded_in_base) in named {
        add_pose(keys, key, &mut test, &world, name, commanded_in_base)?;
    }
    Ok(Some(test))
}

/// What a pose of the test is solved and seen with.
struct PoseContext<'a> {
    model: &'a CpcModel,
    robot: &'a Robot,
    world_from_root: &'a Isometry3<f64>,
    sight: Option<&'a Sight<'a>>,
}

/// Adds pose `name` at `commanded_in_base` to `test`, solved for the nominal robot (the first
/// pose from the centre configuration, the others from the first's solution, so that a
/// redundant robot keeps its posture through the test) and seen by the instrument, or the
/// error naming it under `key`.
fn add_pose(
    keys: &Keys,
    key: &str,
    test: &mut AccuracyTest,
    world: &PoseContext<'_>,
    name: String,
    commanded_in_base: Point3<f64>,
) -> Result<(), ScenarioError> {
    let c = commanded_in_base.coords * 1e3;
    let at = format!(
        "{name} at ({}, {}, {}) mm in the robot's base frame",
        show(c.x),
        show(c.y),
        show(c.z)
    );
    test.poses.push(TestPose {
        name,
        commanded_in_world: world.world_from_root * commanded_in_base,
        commanded_in_base,
        nominal_q: Vec::new(),
    });
    let k = test.poses.len() - 1;
    let start = (test.poses.first())
        .filter(|_| k > 0)
        .map_or(&test.centre_q, |p| &p.nominal_q);
    let target = [test.target(world.model, k)];
    let nominal_q = inverse(world.model, &test.ranges, &target, start)
        .map_err(|e| keys.error(key, format!("{at}, for the nominal robot: {e}")))?;
    if let Some((link, loss)) = world.sight.and_then(|sight| sight.loss(&nominal_q)) {
        return Err(keys.error(
            key,
            format!(
                "{at}: the instrument would not measure target '{}' there on the nominal robot ({loss}): place the test where the instrument sees the target",
                world.robot.link(link).name
            ),
        ));
    }
    test.poses[k].nominal_q = nominal_q;
    Ok(())
}

/// `cycles` from 2 to [`check::MAX_ACCURACY_CYCLES`].
fn check_cycles(keys: &Keys, cycles: usize) -> Result<(), ScenarioError> {
    if (2..=check::MAX_ACCURACY_CYCLES).contains(&cycles) {
        return Ok(());
    }
    Err(keys.error(
        "accuracy.cycles",
        format!(
            "must be from 2 to {} (got {cycles}){}",
            check::MAX_ACCURACY_CYCLES,
            match cycles < 2 {
                true => ": repeatability needs two cycles at least",
                false => "",
            }
        ),
    ))
}

/// The key a pose's error names, the poses (named, in the base frame), the cycle's order, the
/// distance's pair and the cube's edge.
type Poses = (
    &'static str,
    Vec<(String, Point3<f64>)>,
    Vec<usize>,
    [usize; 2],
    Option<f64>,
);

/// The poses `[accuracy]` asks for: the cube of `edge_mm` about `centre_mm` (default: the
/// target at the centre configuration, `home_in_base`), or `points_mm`.
fn poses_in_base(
    keys: &Keys,
    raw: &RawAccuracy,
    home_in_base: Point3<f64>,
) -> Result<Poses, ScenarioError> {
    let max_mm = check::MAX_LENGTH_M * 1e3;
    match (raw.edge_mm, &raw.points_mm) {
        (Some(edge_mm), None) => {
            // From a micrometre: smaller, the poses' distances are below what any instrument
            // tells apart.
            let edge_mm = keys.bounded("accuracy.edge_mm", edge_mm, 1e-3, max_mm)?;
            let centre = match raw.centre_mm {
                Some(c) => {
                    for v in c {
                        keys.bounded("accuracy.centre_mm", v, -max_mm, max_mm)?;
                    }
                    Point3::from(Vector3::from(c) * 1e-3)
                }
                None => home_in_base,
            };
            let key = match raw.centre_mm {
                Some(_) => "accuracy.centre_mm",
                None => "accuracy.edge_mm",
            };
            let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
            let poses = iso_poses(&centre, edge_mm * 1e-3, axes);
            let named = (poses.iter().enumerate())
                .map(|(i, p)| (format!("P{}", i + 1), *p))
                .collect();
            Ok((key, named, ISO_ORDER.to_vec(), ISO_DISTANCE, Some(edge_mm * 1e-3)))
        }
        (None, Some(points)) => {
            let key = "accuracy.points_mm";
            if !(2..=check::MAX_ACCURACY_POSES).contains(&points.len()) {
                return Err(keys.error(
                    key,
                    format!(
                        "must give from 2 to {} points (got {})",
                        check::MAX_ACCURACY_POSES,
                        points.len()
                    ),
                ));
            }
            if raw.centre_mm.is_some() {
                return Err(keys.error(
                    "accuracy.centre_mm",
                    "places the cube of edge_mm: give it with edge_mm, not with points_mm".into(),
                ));
            }
            let mut named = Vec::with_capacity(points.len());
            for (i, p) in points.iter().enumerate() {
                for v in p.0 {
                    keys.bounded(&format!("{key}[{i}]"), v, -max_mm, max_mm)?;
                }
                if let Some(j) = points[..i].iter().position(|q| q.0 == p.0) {
                    return Err(keys.error(
                        &format!("{key}[{i}]"),
                        format!("is points_mm[{j}] again: each point once (the test's distance is between two of them)"),
                    ));
                }
                named.push((format!("points_mm[{i}]"), Point3::from(Vector3::from(p.0) * 1e-3)));
            }
            let last = points.len() - 1;
            Ok((key, named, (0..points.len()).collect(), [0, last], None))
        }
        (Some(_), Some(_)) => Err(keys.error(
            "accuracy",
            "give edge_mm (ISO 9283's cube) or points_mm (your own points), not both".into(),
        )),
        (None, None) => Err(keys.error(
            "accuracy",
            "give edge_mm (ISO 9283's cube about centre_mm, or about the target at the plan's home) or points_mm (your own points, in the robot's base frame)".into(),
        )),
    }
}

/// The configuration the test starts from: the plan's home, but for the joints
/// `centre_joints_deg` and `centre_joints_mm` name (each of its kind, within its limits).
fn centre_configuration(
    keys: &Keys,
    raw: &RawAccuracy,
    robot: &Robot,
    plan: &Plan,
) -> Result<Vec<f64>, ScenarioError> {
    let mut q = plan.home.clone();
    for (unit, values, motion) in [
        ("deg", &raw.centre_joints_deg, Motion::Rotary),
        ("mm", &raw.centre_joints_mm, Motion::Linear),
    ] {
        let prefix = format!("accuracy.centre_joints_{unit}");
        keys.movable_names(&prefix, values.keys(), robot)?;
        for (name, &v) in values {
            let key = format!("{prefix}.{name}");
            let Some(m) = robot.movable_index_by_name(name) else {
                continue;
            };
            if robot.movable_motion(m) != motion {
                let other = if motion == Motion::Rotary {
                    "mm"
                } else {
                    "deg"
                };
                return Err(keys.error(
                    &key,
                    format!(
                        "'{name}' is not a joint of this unit: give it in centre_joints_{other}"
                    ),
                ));
            }
            let r = robot.movable(m).range();
            let scale = robot.movable_motion(m).user_scale();
            q[m] = keys.bounded(&key, v, r.lower / scale, r.upper / scale)? * scale;
        }
    }
    Ok(q)
}

/// The end `target` names (default: the first), which some joint must move.
fn target_end(
    keys: &Keys,
    target: Option<&str>,
    robot: &Robot,
    ends: &[LinkIndex],
) -> Result<usize, ScenarioError> {
    let names: Vec<&str> = ends.iter().map(|&l| robot.link(l).name.as_str()).collect();
    let end = match target {
        None => 0,
        Some(t) => names.iter().position(|n| *n == t).ok_or_else(|| {
            keys.error(
                "accuracy.target",
                format!(
                    "'{}' is not a target of the scenario ({})",
                    check::escape(t),
                    names.join(", ")
                ),
            )
        })?,
    };
    Ok(end)
}

/// Each joint's limits, less the pre-travel its approach backs off by
/// ([`crate::experiment::plan::approach_ranges`]); a held joint stays at its home.
fn inverse_ranges(robot: &Robot, plan: &Plan) -> Vec<JointRange> {
    let mut ranges = crate::experiment::plan::approach_ranges(robot, &plan.approach);
    for &m in &plan.held {
        ranges[m] = JointRange::new(plan.home[m], plan.home[m]);
    }
    ranges
}

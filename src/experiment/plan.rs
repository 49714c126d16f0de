//! The calibration plan at work, once for the runner, `synth` and `design`: a [`Plan`] turned
//! into the configurations the robot is commanded to ([`commands`]), and the commanded
//! configurations, posed and observed, turned into the measurement set with its tally of plate
//! views ([`measure`]).
//!
//! The plan: for each movable joint in configuration order, `samples_per_joint` values evenly
//! spaced over its swept range, every other joint at home, or, with `move_earlier_joints`, the
//! joints before it at random values within their swept ranges; then `test_configurations`
//! held-out configurations drawn uniformly within the test ranges. Random values come from the
//! seed's configuration stream ([`crate::truth::random::stream::CONFIGURATIONS`]), in that order.
//! A held joint ([`Plan::held`]: one that moves no target, [`joints_moving_no_end`]) has no
//! sweep and stays at its home in every command; no value is drawn for it, so the other joints'
//! values are those the same robot without it would get.
//!
//! A joint approached [`Approach::Unidirectional`] reaches every commanded value by a final move
//! in the + direction, as in the unidirectional positioning tests of ISO 230-2: each command is
//! preceded by one waypoint with every such joint at its value − pre-travel (the other joints at
//! their targets), so the backlash of such a joint is always taken up on the same side.
//!
//! Payloads (`plan.payloads_kg`, [`PlanPayloads`]): every calibration configuration measured
//! under each payload, as elastostatic calibration measures a robot, in the order that changes
//! the payload least (every configuration under the first mass, then every one under the next,
//! …), the test configurations unloaded (with the 0 kg block where the set has one, else after
//! the payload comes off). The physics runs each block of one payload from the robot's start
//! ([`payload_blocks`]).

use std::collections::HashMap;

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::check;
use crate::measure::instrument::Instrument;
use crate::measure::measurement::{
    Group, MeasurementSet, PointMeasurement, Sample, point_measurements,
};
use crate::measure::view::{EndViews, ViewLoss};
use crate::model::payload::Payload;

mod payloads;
use crate::model::robot::{ApproachSide, JointRange, LinkIndex, Robot, track_approach};
use crate::truth::random::{self, Rng, uniform};
pub use payloads::{MAX_PAYLOADS, PlanPayloads, check_masses, load_payloads, payload_blocks};

/// Calibration samples per joint when a scenario or `synth` names none.
pub const DEFAULT_SAMPLES_PER_JOINT: usize = 20;
/// Held-out test configurations when a scenario or `synth` names none.
pub const DEFAULT_TEST_CONFIGURATIONS: usize = 19;
/// Fraction of each joint's range swept when a scenario or `synth` names none.
pub const DEFAULT_RANGE_FRACTION: f64 = 0.8;
/// Fewest calibration samples per joint: a joint's fit needs three.
pub const MIN_SAMPLES_PER_JOINT: usize = 3;

/// The calibration plan: what the robot is commanded to.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    pub samples_per_joint: usize,
    pub test_configurations: usize,
    /// Swept range of every movable joint (m or rad), in configuration order.
    pub ranges: Vec<JointRange>,
    /// Range the test configurations are drawn from, per joint (the calibration ranges unless
    /// a scenario's `test_range_fraction` is given).
    pub test_ranges: Vec<JointRange>,
    /// Value of every joint when it is not the one swept.
    pub home: Vec<f64>,
    pub move_earlier_joints: bool,
    /// How every movable joint reaches its commanded values, in configuration order.
    pub approach: Vec<Approach>,
    /// `Some(n)`: instead of the joint-by-joint groups, `n` configurations drawn uniformly
    /// within the ranges, every joint at once (`plan.kind = "poses"`; the `pose` group).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub poses: Option<usize>,
    /// The held joints (configuration indices, ascending): joints that move no target. Each
    /// stays at its `home` value in every command (calibration, test and waypoint) and has no
    /// calibration group; its range and approach are not used.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub held: Vec<usize>,
    /// The joints whose swept range is `range = "visible"` (configuration indices, ascending;
    /// their `ranges` already the visible ones, [`crate::experiment::visible::visible_range`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub visible: Vec<usize>,
    /// A visible plan's configurations, drawn when the scenario was loaded
    /// ([`crate::experiment::visible::draw`]): [`commands`] takes its poses and tests instead
    /// of drawing its own.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub drawn: Option<Drawn>,
    /// `plan.kind = "list"`: the configurations a file lists, commanded in its order instead of
    /// the joint-by-joint groups or poses (then the test configurations drawn, unless it lists
    /// its own).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub list: Option<ListPlan>,
    /// `plan.payloads_kg`: the payloads every calibration configuration is measured under.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub payloads: Option<PlanPayloads>,
}

/// A list plan's configurations ([`crate::experiment::configurations`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ListPlan {
    /// The file, as the scenario resolves it.
    pub file: std::path::PathBuf,
    /// Every configuration listed (calibration and test), in the file's order.
    pub configurations: Vec<ListedCommand>,
}

/// One configuration of a list plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ListedCommand {
    pub group: Group,
    pub id: u64,
    pub q: Vec<f64>,
}

impl ListPlan {
    /// Whether the file lists test configurations (else the plan draws them).
    pub fn lists_tests(&self) -> bool {
        self.configurations.iter().any(|c| c.group == Group::Test)
    }
}

/// What drawing a visible plan took.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Acceptance {
    /// Configurations kept (calibration and test).
    pub accepted: usize,
    /// Configurations drawn.
    pub drawn: usize,
}

impl Acceptance {
    /// The fraction of the draws kept.
    pub fn rate(&self) -> f64 {
        self.accepted as f64 / self.drawn.max(1) as f64
    }
}

/// The configurations of a visible plan, drawn when the scenario is loaded
/// ([`crate::experiment::visible::draw`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Drawn {
    /// The calibration configurations of a poses plan (empty for a joint plan).
    pub poses: Vec<Vec<f64>>,
    /// The test configurations.
    pub tests: Vec<Vec<f64>>,
    pub acceptance: Acceptance,
}

/// How a joint reaches its commanded values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Approach {
    /// Straight from wherever the previous command left it.
    Direct,
    /// From `pre_travel` (rad or m, positive) below, by a final move in the + direction.
    Unidirectional { pre_travel: f64 },
    /// Alternately from `pre_travel` below and above: even sample numbers of a group by a final
    /// move in the + direction, odd ones in the − direction (ISO 230-2's bidirectional test).
    Bidirectional { pre_travel: f64 },
}

impl Approach {
    /// The distance the joint backs off from each target before reaching it (0 for direct).
    pub fn pre_travel(self) -> f64 {
        match self {
            Approach::Direct => 0.0,
            Approach::Unidirectional { pre_travel } | Approach::Bidirectional { pre_travel } => {
                pre_travel
            }
        }
    }

    /// Where the joint's waypoint before sample number `id` of a group lies relative to the
    /// target: −pre-travel (approached from below), +pre-travel (from above) or 0 (direct).
    pub fn waypoint_offset(self, id: u64) -> f64 {
        match self {
            Approach::Direct => 0.0,
            Approach::Unidirectional { pre_travel } => -pre_travel,
            Approach::Bidirectional { pre_travel } if id.is_multiple_of(2) => -pre_travel,
            Approach::Bidirectional { pre_travel } => pre_travel,
        }
    }

    /// The scenario key's name of this approach (`direct`, `unidirectional`, `bidirectional`).
    pub fn name(self) -> &'static str {
        match self {
            Approach::Direct => "direct",
            Approach::Unidirectional { .. } => "unidirectional",
            Approach::Bidirectional { .. } => "bidirectional",
        }
    }
}

impl Plan {
    /// Every joint of `robot` swept over the central `range_fraction` of its limits
    /// ([`swept_range`]), the test configurations drawn from the same ranges, home at
    /// [`Robot::home`].
    pub fn swept(
        robot: &Robot,
        samples_per_joint: usize,
        test_configurations: usize,
        range_fraction: f64,
        move_earlier_joints: bool,
    ) -> Plan {
        let ranges: Vec<JointRange> = (0..robot.dof())
            .map(|m| swept_range(robot, m, range_fraction))
            .collect();
        Plan {
            samples_per_joint,
            test_configurations,
            test_ranges: ranges.clone(),
            ranges,
            home: robot.home(),
            move_earlier_joints,
            approach: vec![Approach::Direct; robot.dof()],
            poses: None,
            held: Vec::new(),
            visible: Vec::new(),
            drawn: None,
            list: None,
            payloads: None,
        }
    }

    /// The lowest and highest value movable joint `m` may be commanded to: over its range, its
    /// test range and its home, or over a list plan's values, its home and (when the plan draws
    /// its tests) its test range.
    pub fn commanded_span(&self, m: usize) -> (f64, f64) {
        let mut values = vec![self.home[m]];
        match &self.list {
            Some(list) => {
                values.extend(list.configurations.iter().map(|c| c.q[m]));
                if !list.lists_tests() {
                    values.extend([self.test_ranges[m].lower, self.test_ranges[m].upper]);
                }
            }
            None => values.extend([
                self.ranges[m].lower,
                self.ranges[m].upper,
                self.test_ranges[m].lower,
                self.test_ranges[m].upper,
            ]),
        }
        let lowest = values.iter().copied().fold(f64::INFINITY, f64::min);
        let highest = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (lowest, highest)
    }

    /// Whether movable joint `m` is held (see [`Plan::held`]).
    pub fn is_held(&self, m: usize) -> bool {
        self.held.contains(&m)
    }

    /// The number of calibrated (not held) joints of a robot of `dof` movable joints.
    pub fn calibrated_count(&self, dof: usize) -> usize {
        dof - self.held.len()
    }

    /// A value drawn uniformly within `range` for joint `m`, or its home when it is held (no
    /// draw: the other joints' draws are those of the same robot without it).
    pub(crate) fn draw(&self, rng: &mut Rng, m: usize, range: &JointRange) -> f64 {
        if self.is_held(m) {
            self.home[m]
        } else {
            uniform(rng, range.lower, range.upper)
        }
    }
}

/// The movable joints of `robot` that move none of `ends` (configuration indices, ascending):
/// the joints a plan holds.
pub fn joints_moving_no_end(robot: &Robot, ends: &[LinkIndex]) -> Vec<usize> {
    (0..robot.dof())
        .filter(|&m| !ends.iter().any(|&e| robot.link_moves_with(e, m)))
        .collect()
}

/// A number of calibration samples per joint the rig does not accept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "must be from {min} to {max} (got {0})",
    min = MIN_SAMPLES_PER_JOINT,
    max = check::MAX_SAMPLES_PER_JOINT
)]
pub struct SamplesPerJointError(pub usize);

/// Checks a number of calibration samples per joint (from [`MIN_SAMPLES_PER_JOINT`] to
/// [`check::MAX_SAMPLES_PER_JOINT`]).
pub fn check_samples_per_joint(n: usize) -> Result<usize, SamplesPerJointError> {
    if (MIN_SAMPLES_PER_JOINT..=check::MAX_SAMPLES_PER_JOINT).contains(&n) {
        Ok(n)
    } else {
        Err(SamplesPerJointError(n))
    }
}

/// The range of movable joint `m` covering `fraction` of its limits, centred on the limits'
/// middle.
pub fn swept_range(robot: &Robot, m: usize, fraction: f64) -> JointRange {
    let JointRange {
        lower: lo,
        upper: hi,
    } = robot.movable(m).range();
    let centre = 0.5 * (lo + hi);
    let half = 0.5 * (hi - lo) * fraction;
    JointRange::new(centre - half, centre + half)
}

/// One commanded configuration of the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Command {
    pub group: Group,
    /// The sample number within its group.
    pub id: u64,
    /// Joint values, one per movable joint of the robot, in configuration order.
    pub q: Vec<f64>,
    /// The configurations the robot passes through, in order, before `q` (nothing is measured
    /// there): empty when every joint is approached directly.
    pub waypoints: Vec<Vec<f64>>,
    /// The payload the robot carries at `q` (none: unloaded).
    pub payload: Option<Payload>,
}

impl Command {
    /// Sample `id` of `group` at `q`, reached through its waypoints under `approach` (one per
    /// joint, [`waypoints`]).
    pub fn approached(group: Group, id: u64, q: &[f64], approach: &[Approach]) -> Command {
        Command {
            group,
            id,
            q: q.to_vec(),
            waypoints: waypoints(approach, q, id),
            payload: None,
        }
    }
}

/// The waypoints before `q`, sample number `id` of its group, under `approach` (one per
/// joint): none when every joint is direct, else one with every other joint at its value plus
/// its [`Approach::waypoint_offset`], the direct ones at `q`.
pub fn waypoints(approach: &[Approach], q: &[f64], id: u64) -> Vec<Vec<f64>> {
    if approach.iter().all(|a| *a == Approach::Direct) {
        return Vec::new();
    }
    vec![
        q.iter()
            .zip(approach)
            .map(|(v, a)| v + a.waypoint_offset(id))
            .collect(),
    ]
}

/// Each joint's limits, less the pre-travel its approach (one per movable joint) backs off by:
/// below for a unidirectional joint, on both sides for a bidirectional one, so that every
/// waypoint stays within the limits too (a range narrower than that: its lower end).
pub fn approach_ranges(robot: &Robot, approach: &[Approach]) -> Vec<JointRange> {
    (0..robot.dof())
        .map(|m| {
            let r = robot.movable(m).range();
            let (below, above) = match approach.get(m) {
                Some(Approach::Unidirectional { pre_travel }) => (*pre_travel, 0.0),
                Some(Approach::Bidirectional { pre_travel }) => (*pre_travel, *pre_travel),
                _ => (0.0, 0.0),
            };
            let lower = (r.lower + below).min(r.upper);
            JointRange::new(lower, (r.upper - above).max(lower))
        })
        .collect()
}

/// The commanded configurations of `plan` for `robot`, in the order the robot visits them:
/// every joint's calibration sweep, base first (or a poses plan's configurations, or a list
/// plan's in its file's order), then the test configurations (unless the list gives them).
/// Random values come from `seed`'s configuration stream.
pub fn commands(robot: &Robot, plan: &Plan, seed: u64) -> Vec<Command> {
    let mut rng = random::rng(seed, random::stream::CONFIGURATIONS);
    let mut out = Vec::new();
    let m_count = plan.samples_per_joint;
    let command =
        |group, i: usize, q: Vec<f64>| Command::approached(group, i as u64, &q, &plan.approach);
    for i in 0..plan.poses.unwrap_or(0) {
        let q: Vec<f64> = match &plan.drawn {
            Some(drawn) => drawn.poses[i].clone(),
            None => (plan.ranges.iter().enumerate())
                .map(|(m, r)| plan.draw(&mut rng, m, r))
                .collect(),
        };
        out.push(command(Group::Pose, i, q));
    }
    if let Some(list) = &plan.list {
        for c in &list.configurations {
            out.push(Command::approached(c.group, c.id, &c.q, &plan.approach));
        }
        if list.lists_tests() {
            return with_payloads(out, plan);
        }
    }
    let sweeps = plan.poses.is_none() && plan.list.is_none();
    for k in (0..robot.dof()).filter(|&k| sweeps && !plan.is_held(k)) {
        let JointRange {
            lower: lo,
            upper: hi,
        } = plan.ranges[k];
        for i in 0..m_count {
            let mut q = plan.home.clone();
            if plan.move_earlier_joints {
                for (a, value) in q.iter_mut().enumerate() {
                    if robot.is_movable_ancestor(a, k) {
                        *value = uniform(&mut rng, plan.ranges[a].lower, plan.ranges[a].upper);
                    }
                }
            }
            q[k] = lo + (hi - lo) * i as f64 / (m_count - 1) as f64;
            out.push(command(Group::Joint(k), i, q));
        }
    }
    for i in 0..plan.test_configurations {
        let q = match &plan.drawn {
            Some(drawn) => drawn.tests[i].clone(),
            None => (plan.test_ranges.iter().enumerate())
                .map(|(m, r)| plan.draw(&mut rng, m, r))
                .collect::<Vec<f64>>(),
        };
        out.push(command(Group::Test, i, q));
    }
    with_payloads(out, plan)
}

/// `cmds` under `plan`'s payloads, if it has them.
fn with_payloads(cmds: Vec<Command>, plan: &Plan) -> Vec<Command> {
    match &plan.payloads {
        Some(p) => load_payloads(cmds, p),
        None => cmds,
    }
}

/// Gives every sample of `data` the approach sides of its command (`approach`, one per command
/// of `cmds`, in order).
pub fn record_approach(
    data: &mut MeasurementSet,
    cmds: &[Command],
    approach: &[Vec<ApproachSide>],
) {
    let of: HashMap<_, _> = cmds
        .iter()
        .zip(approach)
        .map(|(c, a)| ((c.group, c.id), a))
        .collect();
    for s in &mut data.samples {
        s.approach = of.get(&(s.group, s.id)).map(|a| a.to_vec());
    }
}

/// Per command of `cmds`, in order, the approach side of every joint when `robot` executes them
/// from its start (the zero configuration, then home) through every waypoint, each block of one
/// payload from the start again: what the physics reports, known from the commands alone.
pub fn approach_of(robot: &Robot, cmds: &[Command]) -> Vec<Vec<ApproachSide>> {
    let mut out = Vec::with_capacity(cmds.len());
    for block in payload_blocks(cmds) {
        let mut approach = vec![ApproachSide::Unknown; robot.dof()];
        let mut at = vec![0.0; robot.dof()];
        let mut go = |to: &[f64], approach: &mut Vec<ApproachSide>| {
            track_approach(approach, &at, to);
            at = to.to_vec();
        };
        go(&robot.home(), &mut approach);
        for c in &cmds[block] {
            for w in &c.waypoints {
                go(w, &mut approach);
            }
            go(&c.q, &mut approach);
            out.push(approach.clone());
        }
    }
    out
}

/// The configurations of the test commands, in order.
pub fn test_configurations(cmds: &[Command]) -> Vec<Vec<f64>> {
    cmds.iter()
        .filter(|c| c.group == Group::Test)
        .map(|c| c.q.clone())
        .collect()
}

/// How the ends are measured at each commanded configuration.
#[derive(Debug)]
pub enum Observer<'a> {
    /// The true points plus N(0, σ²) per coordinate, σ = `noise_m`, drawn from `rng` (none
    /// drawn without it; the points still carry the covariance σ²·I).
    Points {
        noise_m: f64,
        rng: Option<&'a mut Rng>,
    },
    /// An instrument (the stereo camera or the tracker), its noise drawn from `rng`.
    Instrument {
        instrument: &'a Instrument,
        rng: &'a mut Rng,
    },
    /// An instrument without noise, the points carrying the covariances its noise would give
    /// ([`Instrument::observe_expected`]).
    Expected { instrument: &'a Instrument },
}

impl Observer<'_> {
    /// The points measured of `ends` of `truth` with its links at `world_from_link`; the lost
    /// plate views are counted in `views`.
    fn observe(
        &mut self,
        truth: &Robot,
        world_from_link: &[Isometry3<f64>],
        ends: &[LinkIndex],
        views: &mut [EndViews],
    ) -> Vec<PointMeasurement> {
        let observed = match self {
            Observer::Points { noise_m, rng } => {
                return point_measurements(ends, world_from_link, *noise_m, rng.as_deref_mut());
            }
            Observer::Instrument { instrument, rng } => {
                instrument.observe(truth, world_from_link, ends, rng)
            }
            Observer::Expected { instrument } => {
                instrument.observe_expected(truth, world_from_link, ends)
            }
        };
        EndViews::count_losses(views, &observed);
        observed.into_iter().filter_map(Result::ok).collect()
    }
}

/// What the measurement system made of a plan's commands.
#[derive(Debug, Clone)]
pub struct Measured {
    /// One sample per commanded configuration at which some end was measured.
    pub data: MeasurementSet,
    /// Per end: its views commanded (one per command), measured and lost by cause.
    pub views: Vec<EndViews>,
    /// The views lost, by group and cause, in the order the plan first lost them.
    pub lost_by_group: Vec<LostViews>,
}

impl Measured {
    /// Plate (end) views measured, over all ends and commands.
    pub fn views_measured(&self) -> usize {
        self.views.iter().map(|v| v.measured).sum()
    }

    /// Plate (end) views commanded: one per end and command, counted whether or not the
    /// command left a sample.
    pub fn views_commanded(&self) -> usize {
        self.views.iter().map(|v| v.commanded).sum()
    }
}

/// Measures the ends `ends` of `truth` at every command of `cmds`, its links standing at
/// `world_from_links` (one pose per link for each command, in the measurement frame), with
/// `observer`. A command at which no end is measured leaves no sample, but its views are
/// counted as commanded (and lost).
pub fn measure<I>(
    truth: &Robot,
    ends: &[LinkIndex],
    cmds: &[Command],
    world_from_links: I,
    mut observer: Observer<'_>,
) -> Measured
where
    I: IntoIterator,
    I::Item: AsRef<[Isometry3<f64>]>,
{
    let mut views = EndViews::for_ends(truth, ends, cmds.len());
    let mut samples = Vec::with_capacity(cmds.len());
    let mut lost_by_group: Vec<LostViews> = Vec::new();
    for (c, world_from_link) in cmds.iter().zip(world_from_links) {
        let before: Vec<Vec<(ViewLoss, usize)>> = views.iter().map(|v| v.lost.clone()).collect();
        let points = observer.observe(truth, world_from_link.as_ref(), ends, &mut views);
        EndViews::count_measured(&mut views, ends, &points);
        // The causes this command's views were lost for, under its group.
        for (v, was) in views.iter().zip(&before) {
            for (cause, n) in &v.lost {
                let old = was.iter().find(|(w, _)| w == cause).map_or(0, |(_, m)| *m);
                if *n > old {
                    LostViews::add(&mut lost_by_group, c.group.name(truth), cause, n - old);
                }
            }
        }
        if !points.is_empty() {
            samples.push(Sample {
                group: c.group,
                id: c.id,
                q: c.q.clone(),
                points,
                approach: None,
                payload: c.payload.clone(),
            });
        }
    }
    Measured {
        data: MeasurementSet {
            samples,
            gravity_in_world: None,
            coupled_joints: Vec::new(),
        },
        views,
        lost_by_group,
    }
}

/// Plate views lost for one cause in one group of the plan.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LostViews {
    /// The group: a joint's name, `pose` or `test`.
    pub group: String,
    /// Why (shown as its text).
    pub cause: ViewLoss,
    pub views: usize,
}

impl LostViews {
    /// Adds `views` lost for `cause` in `group` to `tally` (in the order first seen).
    pub fn add(tally: &mut Vec<LostViews>, group: String, cause: &ViewLoss, views: usize) {
        match tally
            .iter_mut()
            .find(|l| l.group == group && l.cause == *cause)
        {
            Some(l) => l.views += views,
            None => tally.push(LostViews {
                group,
                cause: cause.clone(),
                views,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plan_commands_every_sweep_then_the_tests_and_counts_every_view() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/scara.urdf");
        let robot = crate::model::urdf::load(&path).unwrap();
        let n = robot.dof();
        let plan = Plan::swept(&robot, 3, 4, 0.5, true);
        assert_eq!(plan.test_ranges, plan.ranges);
        let cmds = commands(&robot, &plan, 7);
        assert_eq!(cmds.len(), n * 3 + 4);
        for k in 0..n {
            // The central half of the joint's limits, to rounding.
            let JointRange {
                lower: lo,
                upper: hi,
            } = robot.movable(k).range();
            let JointRange { lower: a, upper: b } = plan.ranges[k];
            assert!((a - (0.75 * lo + 0.25 * hi)).abs() < 1e-12, "joint {k}");
            assert!((b - (0.25 * lo + 0.75 * hi)).abs() < 1e-12, "joint {k}");
            // Joint k's sweep: evenly spaced over its range; earlier joints at random within
            // theirs, later ones at home.
            for (i, c) in cmds[3 * k..3 * k + 3].iter().enumerate() {
                assert_eq!((c.group, c.id), (Group::Joint(k), i as u64));
                let expected = a + (b - a) * i as f64 / 2.0;
                assert!((c.q[k] - expected).abs() < 1e-12, "joint {k} sample {i}");
                for (j, &v) in c.q.iter().enumerate().filter(|&(j, _)| j != k) {
                    if robot.is_movable_ancestor(j, k) {
                        assert!(v >= plan.ranges[j].lower && v < plan.ranges[j].upper);
                    } else {
                        assert_eq!(v, plan.home[j]);
                    }
                }
            }
        }
        let tests = test_configurations(&cmds);
        assert_eq!(tests.len(), 4);
        assert!(
            tests
                .iter()
                .flatten()
                .zip(plan.test_ranges.iter().cycle())
                .all(|(&v, r)| v >= r.lower && v < r.upper)
        );
        // The same seed, the same commands.
        assert_eq!(commands(&robot, &plan, 7), cmds);
        let ends = robot.leaf_links();
        let poses = cmds.iter().map(|c| robot.root_from_links(&c.q));
        let observer = Observer::Points {
            noise_m: 0.0,
            rng: None,
        };
        let measured = measure(&robot, &ends, &cmds, poses, observer);
        assert_eq!(measured.data.samples.len(), cmds.len());
        assert_eq!(measured.views_commanded(), cmds.len() * ends.len());
        assert_eq!(measured.views_measured(), cmds.len() * ends.len());
    }
}

//! `[plan]`: the counts, each joint's range and home, the test ranges, the kind (joint by joint
//! or random poses) and each joint's approach, into the [`Plan`]; the joints that move no
//! target held, each at its home or its `hold_deg`/`hold_mm` (the keys of its table checked:
//! a hold only on a held joint, within its limits, and no range or approach on one).

use super::error::ScenarioError;
use super::keys::Keys;
use std::path::Path;

use super::list;
use super::payloads;
use super::raw::{ApproachName, PlanKind, RawJointPlan, RawPlan, RawRange};
use super::visible;
use crate::check::{self, given, show};
use crate::experiment::plan::{self, Approach, Plan};
use crate::experiment::visible::Sight;
use crate::model::coupling::Couplings;
use crate::model::robot::{JointRange, LinkIndex, Motion, Robot};
use crate::truth::nongeometric::NonGeometric;

/// `[plan]`: the counts, the ranges and homes of every joint, the test ranges, the approach;
/// the joints that move none of `ends` held (at their home or `hold_deg`/`hold_mm`); with
/// `sight` (the scenario's instrument), the visible ranges and the visible draw from `seed`; a
/// list plan's file read from `dir` through `couplings`.
pub(super) fn validate_plan(
    keys: &Keys,
    p: &RawPlan,
    robot: &Robot,
    ends: &[LinkIndex],
    physics: Option<&NonGeometric>,
    sight: Option<&Sight>,
    (seed, couplings, dir): (u64, &Couplings, &Path),
) -> Result<Plan, ScenarioError> {
    plan::check_samples_per_joint(p.samples_per_joint)
        .map_err(|e| keys.error("plan.samples_per_joint", e.to_string()))?;
    let test_configurations = test_count(keys, p)?;
    if !(p.range_fraction > 0.0 && p.range_fraction <= 1.0) {
        return Err(keys.error(
            "plan.range_fraction",
            format!("must be in (0, 1] (got {})", given(p.range_fraction)),
        ));
    }
    keys.movable_names("plan.joints", p.joints.keys(), robot)?;
    let held = plan::joints_moving_no_end(robot, ends);
    let (ranges, home) = ranges_and_homes(keys, p, robot, ends, &held)?;
    let test_ranges = match p.test_range_fraction {
        None => ranges.clone(),
        Some(f) if f > 0.0 && f <= 1.0 => (0..robot.dof())
            .map(|m| plan::swept_range(robot, m, f))
            .collect(),
        Some(f) => {
            return Err(keys.error(
                "plan.test_range_fraction",
                format!("must be in (0, 1] (got {})", given(f)),
            ));
        }
    };
    let poses = plan_poses(keys, p, robot.dof() - held.len(), !held.is_empty())?;
    let (list, test_configurations) = list::of_plan(
        keys,
        p,
        (robot, couplings),
        (&held, &home),
        dir,
        test_configurations,
    )?;
    let mut plan = Plan {
        samples_per_joint: p.samples_per_joint,
        test_configurations,
        ranges,
        test_ranges,
        home,
        move_earlier_joints: p.move_earlier_joints,
        approach: Vec::new(),
        poses,
        held,
        visible: Vec::new(),
        drawn: None,
        list,
        payloads: payloads::of_plan(keys, p, robot, ends)?,
    };
    let visible_joints = visible::visible_joints(keys, p, robot, &plan)?;
    if let Some(sight) = sight {
        visible::make_visible(keys, p, &mut plan, visible_joints, sight, seed)?;
    }
    plan.approach = (0..robot.dof())
        .map(|m| match plan.is_held(m) {
            true => Ok(Approach::Direct),
            false => joint_approach(keys, p, robot, m, physics, &plan),
        })
        .collect::<Result<_, _>>()?;
    payloads::check_efforts(keys, &plan, robot, physics, seed)?;
    Ok(plan)
}

/// `plan.test_configurations`, or its default, checked.
fn test_count(keys: &Keys, p: &RawPlan) -> Result<usize, ScenarioError> {
    let n = (p.test_configurations).unwrap_or(plan::DEFAULT_TEST_CONFIGURATIONS);
    if !(1..=check::MAX_TEST_CONFIGURATIONS).contains(&n) {
        return Err(keys.error(
            "plan.test_configurations",
            format!(
                "must be from 1 to {} (got {n})",
                check::MAX_TEST_CONFIGURATIONS
            ),
        ));
    }
    Ok(n)
}

/// Every joint's swept range and home: the central `range_fraction` of its limits and
/// [`Robot::home`], or its own `[plan.joints.NAME]` keys; a joint in `held` (moving none of
/// `ends`) at its hold.
fn ranges_and_homes(
    keys: &Keys,
    p: &RawPlan,
    robot: &Robot,
    ends: &[LinkIndex],
    held: &[usize],
) -> Result<(Vec<JointRange>, Vec<f64>), ScenarioError> {
    let mut ranges = Vec::with_capacity(robot.dof());
    let mut home = robot.home();
    for (m, home_m) in home.iter_mut().enumerate() {
        let joint = robot.movable(m);
        let mut range = plan::swept_range(robot, m, p.range_fraction);
        if let Some(jp) = p.joints.get(&joint.name) {
            let own = JointKeys {
                keys,
                key: format!("plan.joints.{}", joint.name),
                robot,
                m,
                jp,
            };
            if held.contains(&m) {
                *home_m = own.held_home(*home_m)?;
            } else {
                own.refuse_hold(ends)?;
                let (motion, limits) = (robot.movable_motion(m), joint.range());
                if let Some(given) = joint_range(keys, &own.key, jp, motion, limits)? {
                    range = given;
                }
                if let Some(given) = joint_home(keys, &own.key, jp, motion, limits)? {
                    *home_m = given;
                }
            }
        }
        ranges.push(range);
    }
    Ok((ranges, home))
}

/// `plan.kind` and `plan.poses`: `None` for the joint-by-joint groups (`"joints"`), else the
/// number of random configurations (`"poses"`; by default as many as the joint-by-joint plan
/// would measure, `samples_per_joint` per calibrated joint, of which there are `calibrated`;
/// `held`: some joints are held).
fn plan_poses(
    keys: &Keys,
    p: &RawPlan,
    calibrated: usize,
    held: bool,
) -> Result<Option<usize>, ScenarioError> {
    let kind = p.kind.known(|other| {
        keys.error(
            "plan.kind",
            format!("must be \"joints\", \"poses\" or \"list\" (got \"{other}\")"),
        )
    })?;
    match kind {
        PlanKind::List => Ok(None),
        PlanKind::Joints => match p.poses {
            None => Ok(None),
            Some(_) => Err(keys.error(
                "plan.poses",
                "is for plan.kind = \"poses\" (this plan is joint by joint)".into(),
            )),
        },
        PlanKind::Poses => {
            if p.move_earlier_joints {
                return Err(keys.error(
                    "plan.move_earlier_joints",
                    "is for joint-by-joint plans: in a poses plan every joint moves".into(),
                ));
            }
            let n = p.poses.unwrap_or(p.samples_per_joint * calibrated);
            let per_joint = plan::MIN_SAMPLES_PER_JOINT..=check::MAX_SAMPLES_PER_JOINT;
            let dof = calibrated.max(1);
            let which = if held { "calibrated" } else { "movable" };
            let (min, max) = (per_joint.start() * dof, per_joint.end() * dof);
            if !(min..=max).contains(&n) {
                return Err(keys.error(
                    "plan.poses",
                    format!(
                        "must be from {min} to {max}, {} to {} per {which} joint of the {dof} (got {n})",
                        per_joint.start(),
                        per_joint.end()
                    ),
                ));
            }
            Ok(Some(n))
        }
    }
}

/// The default pre-travel of a joint of this `motion`: 3 × the largest backlash of the joints
/// of that motion in `physics`, at least 0.1° or 0.1 mm (rad or m).
fn default_pre_travel(robot: &Robot, motion: Motion, physics: Option<&NonGeometric>) -> f64 {
    let largest = physics.map_or(0.0, |p| {
        (0..robot.dof())
            .filter(|&m| robot.movable_motion(m) == motion)
            .map(|m| p.joint(robot, m).backlash)
            .fold(0.0, f64::max)
    });
    let least = match motion {
        Motion::Rotary => 0.1f64.to_radians(),
        Motion::Linear => 1e-4,
    };
    (3.0 * largest).max(least)
}

/// The approach of movable joint `m`: `plan.approach`, or its own `[plan.joints.NAME]
/// approach`; for a unidirectional joint, the pre-travel (its own key, `[plan]`'s, or
/// [`default_pre_travel`]), refused when a commanded value − pre-travel leaves the joint's
/// lower limit.
fn joint_approach(
    keys: &Keys,
    p: &RawPlan,
    robot: &Robot,
    m: usize,
    physics: Option<&NonGeometric>,
    plan: &Plan,
) -> Result<Approach, ScenarioError> {
    let joint = robot.movable(m);
    let motion = robot.movable_motion(m);
    let own = p.joints.get(&joint.name);
    let prefix = format!("plan.joints.{}", joint.name);
    let (name, name_key) = match own.and_then(|jp| jp.approach.as_ref()) {
        Some(a) => (a, format!("{prefix}.approach")),
        None => (&p.approach, "plan.approach".to_string()),
    };
    let name = name.known(|other| {
        keys.error(
            &name_key,
            format!("unknown approach '{other}' (direct, unidirectional or bidirectional)"),
        )
    })?;
    let given = given_pre_travel(keys, p, own, &prefix, motion)?;
    if name == ApproachName::Direct {
        return Ok(Approach::Direct);
    }
    let pre_travel = given.map_or_else(
        || default_pre_travel(robot, motion, physics),
        |v| v * motion.user_scale(),
    );
    let reach = Reach {
        keys,
        key: &name_key,
        robot,
        m,
        plan,
        pre_travel,
    };
    reach.within(true)?;
    if name == ApproachName::Unidirectional {
        return Ok(Approach::Unidirectional { pre_travel });
    }
    reach.within(false)?;
    Ok(Approach::Bidirectional { pre_travel })
}

/// The pre-travel given for a joint of this `motion`, user units: its own key
/// (in `own`, the joint's table `prefix`), else `[plan]`'s of its kind (the other kind's is for
/// the other joints); each checked positive.
fn given_pre_travel(
    keys: &Keys,
    p: &RawPlan,
    own: Option<&RawJointPlan>,
    prefix: &str,
    motion: Motion,
) -> Result<Option<f64>, ScenarioError> {
    let all = match motion {
        Motion::Rotary => (p.pre_travel_deg).map(|v| (v, "plan.pre_travel_deg".to_string())),
        Motion::Linear => (p.pre_travel_mm).map(|v| (v, "plan.pre_travel_mm".to_string())),
    };
    let mine = match own {
        Some(jp) => key_of_kind(
            keys,
            prefix,
            "pre_travel",
            motion,
            jp.pre_travel_deg,
            jp.pre_travel_mm,
        )?
        .map(|(v, k)| (v, format!("{prefix}.{k}"))),
        None => None,
    };
    let given = mine.or(all);
    if let Some((v, key)) = &given {
        keys.positive(key, *v)?;
    }
    Ok(given.map(|(v, _)| v))
}

/// Whether the waypoints of movable joint `m`, `pre_travel` (SI) beyond its commanded values
/// in `plan`, stay within its limits; `key` names the approach in the error.
struct Reach<'a> {
    keys: &'a Keys<'a>,
    key: &'a str,
    robot: &'a Robot,
    m: usize,
    plan: &'a Plan,
    pre_travel: f64,
}

impl Reach<'_> {
    /// The waypoints below the commanded values (`below`), or above them, within the limits.
    fn within(&self, below: bool) -> Result<(), ScenarioError> {
        let (plan, m, pre_travel) = (self.plan, self.m, self.pre_travel);
        let joint = self.robot.movable(m);
        let limits = joint.range();
        let (lowest, highest) = plan.commanded_span(m);
        let (side, which, value, sign, reached, limit, end) = if below {
            let v = lowest;
            let reached = v - pre_travel;
            let leaves = reached < limits.lower - 1e-12;
            if !leaves {
                return Ok(());
            }
            ("below", "lowest", v, "−", reached, "lower", limits.lower)
        } else {
            let v = highest;
            let reached = v + pre_travel;
            let leaves = reached > limits.upper + 1e-12;
            if !leaves {
                return Ok(());
            }
            ("above", "highest", v, "+", reached, "upper", limits.upper)
        };
        let motion = self.robot.movable_motion(m);
        let scale = motion.user_scale();
        let unit = motion.user_unit_suffix();
        Err(self.keys.error(
            self.key,
            format!(
                "joint '{}' is approached from {side}, but its {which} commanded value {}{unit} \
                 {sign} pre-travel {}{unit} = {}{unit} leaves its {limit} limit {}{unit}",
                joint.name,
                show(value / scale),
                show(pre_travel / scale),
                show(reached / scale),
                show(end / scale)
            ),
        ))
    }
}

/// The range a joint's plan gives (`range_deg` or `range_mm` by its kind), within its
/// `limits`; `key` is the joint's table.
fn joint_range(
    keys: &Keys,
    key: &str,
    jp: &RawJointPlan,
    motion: Motion,
    limits: JointRange,
) -> Result<Option<JointRange>, ScenarioError> {
    let value = key_of_kind(
        keys,
        key,
        "range",
        motion,
        jp.range_deg.as_ref(),
        jp.range_mm.as_ref(),
    )?;
    let Some((r, unit_key)) = value else {
        return Ok(None);
    };
    let scale = motion.user_scale();
    // The interval as given (user units), and in SI.
    let [a, b] = match r {
        RawRange::Symmetric(v) => [-v, *v],
        RawRange::Interval(ab) => *ab,
    };
    let (lo, hi) = (a * scale, b * scale);
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(keys.error(
            &format!("{key}.{unit_key}"),
            format!(
                "must be an interval with lower < upper (got [{}, {}])",
                given(a),
                given(b)
            ),
        ));
    }
    if lo < limits.lower - 1e-12 || hi > limits.upper + 1e-12 {
        return Err(keys.error(
            &format!("{key}.{unit_key}"),
            format!(
                "[{}, {}] leaves the joint's limits [{}, {}]",
                given(a),
                given(b),
                show(limits.lower / scale),
                show(limits.upper / scale)
            ),
        ));
    }
    Ok(Some(JointRange::new(lo, hi)))
}

/// The home a joint's plan gives (`home_deg` or `home_mm` by its kind), within its `limits`.
fn joint_home(
    keys: &Keys,
    key: &str,
    jp: &RawJointPlan,
    motion: Motion,
    limits: JointRange,
) -> Result<Option<f64>, ScenarioError> {
    let value = key_of_kind(keys, key, "home", motion, jp.home_deg, jp.home_mm)?;
    let Some((shown, unit_key)) = value else {
        return Ok(None);
    };
    let v = shown * motion.user_scale();
    if !limits.contains(v) {
        return Err(keys.error(
            &format!("{key}.{unit_key}"),
            format!("{} leaves the joint's limits", given(shown)),
        ));
    }
    Ok(Some(v))
}

/// The value of a joint's `{what}_deg` key (`deg`) or `{what}_mm` key (`mm`), whichever its
/// kind takes (revolute: degrees, prismatic: millimetres), with that key's name; a key of the
/// other kind is refused. `key` is the joint's table.
fn key_of_kind<T>(
    keys: &Keys,
    key: &str,
    what: &str,
    motion: Motion,
    deg: Option<T>,
    mm: Option<T>,
) -> Result<Option<(T, String)>, ScenarioError> {
    match (motion, deg, mm) {
        (Motion::Rotary, Some(v), None) => Ok(Some((v, format!("{what}_deg")))),
        (Motion::Linear, None, Some(v)) => Ok(Some((v, format!("{what}_mm")))),
        (Motion::Rotary, _, Some(_)) => Err(keys.error(
            key,
            format!("unexpected {what}_mm (a revolute joint takes {what}_deg)"),
        )),
        (Motion::Linear, Some(_), _) => Err(keys.error(
            key,
            format!("unexpected {what}_deg (a prismatic joint takes {what}_mm)"),
        )),
        _ => Ok(None),
    }
}

/// The table `[plan.joints.NAME]` of movable joint `m` (`key` its name).
struct JointKeys<'a> {
    keys: &'a Keys<'a>,
    key: String,
    robot: &'a Robot,
    m: usize,
    jp: &'a RawJointPlan,
}

impl JointKeys<'_> {
    /// The value a held joint stays at: `hold_deg`/`hold_mm` (by its kind) or `home_deg`/
    /// `home_mm` (not both), within its limits, else `home`; its keys for sweeping and
    /// approaching refused (it does not move).
    fn held_home(&self, home: f64) -> Result<f64, ScenarioError> {
        let (keys, key, jp) = (self.keys, &self.key, self.jp);
        let joint = self.robot.movable(self.m);
        let motion = self.robot.movable_motion(self.m);
        let unused = [
            ("range", jp.range.is_some(), "swept"),
            ("range_deg", jp.range_deg.is_some(), "swept"),
            ("range_mm", jp.range_mm.is_some(), "swept"),
            ("approach", jp.approach.is_some(), "moved"),
            ("pre_travel_deg", jp.pre_travel_deg.is_some(), "moved"),
            ("pre_travel_mm", jp.pre_travel_mm.is_some(), "moved"),
        ];
        if let Some((unit_key, _, what)) = unused.iter().find(|(_, given, _)| *given) {
            return Err(keys.error(
                &format!("{key}.{unit_key}"),
                format!(
                    "joint '{}' moves no target, so it is held (at its home, or at {}), not {what}",
                    joint.name,
                    match motion {
                        Motion::Rotary => "hold_deg",
                        Motion::Linear => "hold_mm",
                    }
                ),
            ));
        }
        let hold = key_of_kind(keys, key, "hold", motion, jp.hold_deg, jp.hold_mm)?;
        let given_home = joint_home(keys, key, jp, motion, joint.range())?;
        let Some((shown, unit_key)) = hold else {
            return Ok(given_home.unwrap_or(home));
        };
        if given_home.is_some() {
            return Err(keys.error(
                key,
                format!(
                    "give {unit_key} or home_{}, not both: a held joint stays at its home",
                    &unit_key[5..]
                ),
            ));
        }
        let v = shown * motion.user_scale();
        let limits = joint.range();
        if !limits.contains(v) {
            let scale = motion.user_scale();
            return Err(keys.error(
                &format!("{key}.{unit_key}"),
                format!(
                    "{} leaves the joint's limits [{}, {}]",
                    given(shown),
                    show(limits.lower / scale),
                    show(limits.upper / scale)
                ),
            ));
        }
        Ok(v)
    }

    /// Refuses `hold_deg`/`hold_mm` on a joint that moves one of `ends` (it is calibrated).
    fn refuse_hold(&self, ends: &[LinkIndex]) -> Result<(), ScenarioError> {
        let unit_key = match (self.jp.hold_deg, self.jp.hold_mm) {
            (Some(_), _) => "hold_deg",
            (None, Some(_)) => "hold_mm",
            (None, None) => return Ok(()),
        };
        let robot = self.robot;
        let moved = ends.iter().find(|&&e| robot.link_moves_with(e, self.m));
        let target = moved.map_or(String::new(), |&e| robot.link(e).name.clone());
        Err(self.keys.error(
            &format!("{}.{unit_key}", self.key),
            format!(
                "joint '{}' moves target '{target}', so it is calibrated, not held (only a joint that moves no target is held)",
                robot.movable(self.m).name
            ),
        ))
    }
}

//! `range = "visible"` (in `[plan]` for every calibrated joint, or in `[plan.joints.NAME]`)
//! and the visible draw of a poses plan: the plan's ranges and configurations made measurable
//! by the scenario's instrument on the nominal robot ([`crate::experiment::visible`]).

use super::error::ScenarioError;
use super::keys::Keys;
use super::raw::{Choice, RangeName, RawPlan};
use crate::experiment::plan::Plan;
use crate::experiment::visible::{self, Sight};
use crate::model::robot::Robot;

/// The joints `range = "visible"` names (configuration indices, ascending): every calibrated
/// joint with `plan.range`, else those with their own key. Refused with a poses plan (it draws
/// only visible configurations anyway), with `move_earlier_joints` (the range is the one seen
/// with the other joints at home) and beside the joint's own `range_deg`/`range_mm`.
pub(super) fn visible_joints(
    keys: &Keys,
    p: &RawPlan,
    robot: &Robot,
    plan: &Plan,
) -> Result<Vec<usize>, ScenarioError> {
    let refuse = |key: &str, what: &str| {
        keys.error(key, format!("must be \"visible\" (got \"{what}\"): the widest range about home over which every target stays measurable; give a range as range_deg or range_mm"))
    };
    let all = match &p.range {
        None => false,
        Some(c) => c.known(|what| refuse("plan.range", what)).map(|_| true)?,
    };
    let mut joints = Vec::new();
    for m in (0..robot.dof()).filter(|&m| !plan.is_held(m)) {
        let name = &robot.movable(m).name;
        let key = format!("plan.joints.{name}.range");
        let own = p.joints.get(name);
        let mine = match own.and_then(|jp| jp.range.as_ref()) {
            None => false,
            Some(c) => c.known(|what| refuse(&key, what)).map(|_| true)?,
        };
        if !(all || mine) {
            continue;
        }
        let given = own.and_then(|jp| {
            (jp.range_deg.as_ref().map(|_| "range_deg"))
                .or(jp.range_mm.as_ref().map(|_| "range_mm"))
        });
        if let Some(unit_key) = given {
            let whose = if mine { "range" } else { "plan.range" };
            return Err(keys.error(
                &format!("plan.joints.{name}.{unit_key}"),
                format!("joint '{name}' has {whose} = \"visible\": give its range as {unit_key} or as \"visible\", not both"),
            ));
        }
        joints.push(m);
    }
    let key = if all {
        "plan.range".to_string()
    } else if let Some(&m) = joints.first() {
        format!("plan.joints.{}.range", robot.movable(m).name)
    } else {
        return Ok(joints);
    };
    if plan.poses.is_some() {
        return Err(keys.error(&key, "is for joint plans: plan.kind = \"poses\" draws only configurations in which every target is measurable".into()));
    }
    if p.move_earlier_joints {
        return Err(keys.error(&key, "cannot go with plan.move_earlier_joints: a visible range is the one measurable with the other joints at home".into()));
    }
    Ok(joints)
}

/// Makes `plan` visible to `sight`: each joint of `joints` swept over its visible range (and
/// tested over it unless `plan.test_range_fraction` is given), and, for a poses plan or a
/// plan with visible joints, its configurations drawn measurable from `seed`.
pub(super) fn make_visible(
    keys: &Keys,
    p: &RawPlan,
    plan: &mut Plan,
    joints: Vec<usize>,
    sight: &Sight,
    seed: u64,
) -> Result<(), ScenarioError> {
    for &m in &joints {
        let range = visible::visible_range(sight, plan, m, plan.ranges[m]).map_err(|e| {
            let key = match &p.range {
                Some(Choice::Known(RangeName::Visible)) => "plan.range".to_string(),
                _ => format!("plan.joints.{}.range", sight.robot().movable(m).name),
            };
            keys.error(&key, e.to_string())
        })?;
        plan.ranges[m] = range;
        if p.test_range_fraction.is_none() {
            plan.test_ranges[m] = range;
        }
    }
    plan.visible = joints;
    if plan.poses.is_none() && plan.visible.is_empty() {
        return Ok(());
    }
    let key = match plan.poses {
        Some(_) => "plan.kind",
        None => "plan.test_configurations",
    };
    let drawn = visible::draw(sight, plan, plan.poses.unwrap_or(0), seed)
        .map_err(|e| keys.error(key, e.to_string()))?;
    plan.drawn = Some(drawn);
    Ok(())
}

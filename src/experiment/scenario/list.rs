//! `plan.kind = "list"` and `plan.file`: the configurations a file lists
//! ([`crate::experiment::configurations`]), read relative to the scenario file, through the
//! scenario's couplings, each held joint at its hold; with the test configurations the file
//! lists (then `plan.test_configurations` is not given) or the plan's own draw.

use std::path::Path;

use super::error::ScenarioError;
use super::keys::Keys;
use super::raw::{Choice, PlanKind, RawPlan};
use crate::check::{self, show};
use crate::experiment::configurations;
use crate::experiment::plan::{ListPlan, ListedCommand};
use crate::measure::measurement::Group;
use crate::model::coupling::Couplings;
use crate::model::robot::Robot;

/// A list plan's configurations when `p` is one (`plan.kind = "list"`), and the plan's test
/// configurations: its file's, or `drawn` (the key's or its default). `plan.file` is refused
/// for another kind.
pub(super) fn of_plan(
    keys: &Keys,
    p: &RawPlan,
    robot: (&Robot, &Couplings),
    hold: (&[usize], &[f64]),
    dir: &Path,
    drawn: usize,
) -> Result<(Option<ListPlan>, usize), ScenarioError> {
    match p.kind {
        Choice::Known(PlanKind::List) => {
            let list = list_plan(keys, p, robot, hold, dir)?;
            let tests = test_count(keys, p, &list, drawn)?;
            Ok((Some(list), tests))
        }
        _ if p.file.is_some() => Err(keys.error(
            "plan.file",
            "is for plan.kind = \"list\" (this plan draws its own configurations)".into(),
        )),
        _ => Ok((None, drawn)),
    }
}

/// The list plan of `p` (`plan.file`, read from `dir`), checked for `robot`: each held joint
/// (`held`, at `home`) listed at its hold. An error naming `plan.file` when the file cannot be
/// used.
fn list_plan(
    keys: &Keys,
    p: &RawPlan,
    (robot, couplings): (&Robot, &Couplings),
    (held, home): (&[usize], &[f64]),
    dir: &Path,
) -> Result<ListPlan, ScenarioError> {
    let Some(name) = &p.file else {
        return Err(keys.error(
            "plan.file",
            "a list plan names its configuration file (plan.file = \"configurations.csv\")".into(),
        ));
    };
    for (key, given) in [
        ("plan.poses", p.poses.is_some()),
        ("plan.move_earlier_joints", p.move_earlier_joints),
        ("plan.range", p.range.is_some()),
    ] {
        if given {
            return Err(keys.error(
                key,
                "is not for plan.kind = \"list\": the file gives every configuration".into(),
            ));
        }
    }
    let file = dir.join(name);
    let listed = configurations::read(&file, robot, couplings)
        .map_err(|e| keys.error("plan.file", e.to_string()))?;
    for l in &listed {
        for &m in held {
            if (l.q[m] - home[m]).abs() > 1e-12 {
                let motion = robot.movable_motion(m);
                return Err(keys.error(
                    "plan.file",
                    format!(
                        "{} line {}: joint '{}' moves no target, so it is held at {}{unit}, and the line has it at {}{unit} (give it its hold, or plan.joints.{}.hold_{})",
                        check::escape(&file.display().to_string()),
                        l.line,
                        robot.movable(m).name,
                        show(home[m] / motion.user_scale()),
                        show(l.q[m] / motion.user_scale()),
                        robot.movable(m).name,
                        if motion == crate::model::robot::Motion::Rotary { "deg" } else { "mm" },
                        unit = motion.user_unit_suffix(),
                    ),
                ));
            }
        }
    }
    let list = ListPlan {
        file,
        configurations: (listed.into_iter())
            .map(|l| ListedCommand {
                group: l.group,
                id: l.id,
                q: l.q,
            })
            .collect(),
    };
    Ok(list)
}

/// The test configurations of a list plan: those its file lists (then `plan.test_configurations`
/// is not given), else `drawn` (the key's or its default); the file must list some calibration
/// configuration.
fn test_count(
    keys: &Keys,
    p: &RawPlan,
    list: &ListPlan,
    drawn: usize,
) -> Result<usize, ScenarioError> {
    let tests = (list.configurations.iter())
        .filter(|c| c.group == Group::Test)
        .count();
    if tests == list.configurations.len() {
        return Err(keys.error(
            "plan.file",
            format!(
                "{} lists only test configurations: a plan needs calibration configurations (group 'pose' or a joint's)",
                check::escape(&list.file.display().to_string())
            ),
        ));
    }
    if tests == 0 {
        return Ok(drawn);
    }
    if let Some(n) = p.test_configurations {
        return Err(keys.error(
            "plan.test_configurations",
            format!(
                "is {n}, and the plan's file lists its own {tests} test configurations: give one or the other"
            ),
        ));
    }
    if tests > check::MAX_TEST_CONFIGURATIONS {
        return Err(keys.error(
            "plan.file",
            format!(
                "lists {tests} test configurations, more than {}",
                check::MAX_TEST_CONFIGURATIONS
            ),
        ));
    }
    Ok(tests)
}

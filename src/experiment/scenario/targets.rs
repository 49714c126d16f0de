//! `[[targets]]` and `[placement]`: the links measured (the robot carrying its targets) and where
//! the robot's root stands in the measurement frame.

use nalgebra::Isometry3;

use super::error::ScenarioError;
use super::instrument::Measurement;
use super::keys::Keys;
use super::raw::{Choice, RawPlacement, RawTarget, TargetKindName};
use crate::measure::instrument::TargetKind;
use crate::model::robot::{LinkIndex, Robot};
use crate::model::target::Target;

/// `[[targets]]`: the robot with its targets' links, and the ends; without the table, the
/// robot as it is and its default ends (the leaf links some joint moves). Each target's `kind`
/// must be what the measurement measures (plates for the camera, reflectors for the tracker).
pub(super) fn validate_targets(
    keys: &Keys,
    raw: Option<&[RawTarget]>,
    robot: &Robot,
    measurement: &Measurement,
) -> Result<(Robot, Vec<LinkIndex>), ScenarioError> {
    let wanted = match measurement {
        Measurement::Points { .. } => None,
        Measurement::Instrument(i) => Some(i.target_kind()),
    };
    let Some(raw) = raw else {
        let ends = crate::model::target::default_ends(robot);
        if ends.is_empty() {
            return Err(keys.error(
                "targets",
                format!(
                    "no link of '{}' moves with a joint and ends the tree: give [[targets]]",
                    robot.name()
                ),
            ));
        }
        return Ok((robot.clone(), ends));
    };
    let targets = (raw.iter().enumerate())
        .map(|(i, t)| target(keys, &|k| format!("targets[{i}].{k}"), t, wanted))
        .collect::<Result<Vec<_>, _>>()?;
    crate::model::target::attach(robot, &targets).map_err(|e| {
        use crate::model::target::TargetError;
        let at = match &e {
            TargetError::UnknownLink { index, .. }
            | TargetError::Unmoved { index, .. }
            | TargetError::MovedByMimic { index, .. } => {
                format!("targets[{index}].link")
            }
            TargetError::Duplicate { index, .. } | TargetError::Robot { index, .. } => {
                format!("targets[{index}].name")
            }
            _ => "targets".to_string(),
        };
        keys.error(&at, e.to_string())
    })
}

/// One `[[targets]]` table (its keys named by `key`), of a kind the measurement measures
/// (`wanted`; `None`: any).
fn target(
    keys: &Keys,
    key: &dyn Fn(&str) -> String,
    t: &RawTarget,
    wanted: Option<TargetKind>,
) -> Result<Target, ScenarioError> {
    let Some(link) = &t.link else {
        return Err(keys.error(
            &key("link"),
            "is required: the link that carries the target".into(),
        ));
    };
    if let Some(kind) = &t.kind {
        check_target_kind(keys, &key("kind"), kind, wanted)?;
    }
    let link_from_target = match (t.xyz_mm, t.rpy_deg) {
        (None, None) => None,
        (xyz, rpy) => Some(keys.pose(
            (&key("xyz_mm"), xyz.unwrap_or([0.0; 3])),
            (&key("rpy_deg"), rpy.unwrap_or([0.0; 3])),
        )?),
    };
    if let Some(n) = &t.name {
        crate::check::plain_name(n).map_err(|m| keys.error(&key("name"), m.to_string()))?;
    }
    Ok(Target {
        name: t.name.clone(),
        link: link.clone(),
        link_from_target,
    })
}

/// A target's `kind` (`key`): known, and what the measurement measures (`wanted`).
fn check_target_kind(
    keys: &Keys,
    key: &str,
    kind: &Choice<TargetKindName>,
    wanted: Option<TargetKind>,
) -> Result<(), ScenarioError> {
    let k = match kind
        .known(|kind| keys.error(key, format!("unknown kind '{kind}' (plate or reflector)")))?
    {
        TargetKindName::Plate => TargetKind::Plate,
        TargetKindName::Reflector => TargetKind::Reflector,
    };
    match wanted.filter(|w| *w != k) {
        None => Ok(()),
        Some(w) => Err(keys.error(
            key,
            format!(
                "a {} cannot be measured by this scenario's {}, which measures {}s",
                k.name(),
                if w == TargetKind::Plate {
                    "camera"
                } else {
                    "tracker"
                },
                w.name()
            ),
        )),
    }
}

/// `[placement]`: the robot's base pose in the measurement frame; without it, placed so that its
/// targets at home face the instrument `distance_m` ahead (the robot's own frame for points).
pub(super) fn validate_placement(
    keys: &Keys,
    raw: Option<&RawPlacement>,
    robot: &Robot,
    ends: &[LinkIndex],
    distance_m: Option<f64>,
) -> Result<Isometry3<f64>, ScenarioError> {
    if let Some(p) = raw {
        let Some(xyz) = p.base_xyz_mm else {
            return Err(keys.error(
                "placement.base_xyz_mm",
                "is required with [placement]: where the robot's root stands in the measurement frame (leave [placement] out to place the robot automatically)".into(),
            ));
        };
        return keys.pose(
            ("placement.base_xyz_mm", xyz),
            ("placement.base_rpy_deg", p.base_rpy_deg.unwrap_or([0.0; 3])),
        );
    }
    match distance_m {
        None => Ok(Isometry3::identity()),
        Some(d) => crate::measure::placement::facing(robot, ends, d)
            .map_err(|e| keys.error("placement", e.to_string())),
    }
}

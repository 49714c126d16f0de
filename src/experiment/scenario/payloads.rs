//! `plan.payloads_kg`, `plan.payload_link`, `plan.payload_offset_mm` and
//! `plan.payload_box_mm`: the payloads every calibration configuration is measured under
//! ([`PlanPayloads`]), on the first target's link unless another is named; each mass one the
//! robot can hold at every configuration it is carried through (its joints' static loads within
//! their URDF effort limits, at the measured configurations and the waypoints before them).

use super::error::ScenarioError;
use super::keys::Keys;
use super::raw::RawPlan;
use crate::check::{self, given, show};
use crate::experiment::plan::{self, Plan, PlanPayloads};
use crate::model::payload::{MAX_PAYLOAD_EXTENT_M, Rated, attach, check_effort, rating};
use crate::model::robot::{LinkIndex, Robot};
use crate::truth::nongeometric::NonGeometric;

/// The payloads of `p`, checked against `robot` (the first of `ends` their default link).
pub(super) fn of_plan(
    keys: &Keys,
    p: &RawPlan,
    robot: &Robot,
    ends: &[LinkIndex],
) -> Result<Option<PlanPayloads>, ScenarioError> {
    let Some(masses) = &p.payloads_kg else {
        for (key, given) in [
            ("plan.payload_link", p.payload_link.is_some()),
            ("plan.payload_offset_mm", p.payload_offset_mm.is_some()),
            ("plan.payload_box_mm", p.payload_box_mm.is_some()),
        ] {
            if given {
                return Err(keys.error(
                    key,
                    "places the payloads of plan.payloads_kg, which this plan does not give".into(),
                ));
            }
        }
        return Ok(None);
    };
    plan::check_masses(masses).map_err(|e| keys.error("plan.payloads_kg", e))?;
    let link = match &p.payload_link {
        Some(name) if robot.link_index(name).is_some() => name.clone(),
        Some(name) => {
            let links: Vec<&str> = robot.links().iter().map(|l| l.name.as_str()).collect();
            return Err(keys.error(
                "plan.payload_link",
                format!(
                    "'{}' is not a link of '{}' ({})",
                    check::escape(name),
                    robot.name(),
                    links.join(", ")
                ),
            ));
        }
        None => robot.link(ends[0]).name.clone(),
    };
    let offset_mm = p.payload_offset_mm.unwrap_or([0.0; 3]);
    let extent_mm = 1e3 * MAX_PAYLOAD_EXTENT_M;
    if let Some(&v) = (offset_mm.iter()).find(|v| !check::within(**v, -extent_mm, extent_mm)) {
        return Err(keys.error(
            "plan.payload_offset_mm",
            format!("must be within ±{} mm (got {})", show(extent_mm), given(v)),
        ));
    }
    if let Some(&v) =
        (p.payload_box_mm.iter().flatten()).find(|v| !check::within(**v, 1.0, extent_mm))
    {
        return Err(keys.error(
            "plan.payload_box_mm",
            format!(
                "each edge must be from 1 to {} mm (got {})",
                show(extent_mm),
                given(v)
            ),
        ));
    }
    Ok(Some(PlanPayloads {
        link,
        link_from_mass: nalgebra::Vector3::from(offset_mm) * 1e-3,
        masses_kg: masses.clone(),
        box_m: p.payload_box_mm.map(|b| nalgebra::Vector3::from(b) * 1e-3),
    }))
}

/// Refuses a payload of `plan` that would load a joint of `robot` beyond its effort limit
/// (under `gravity`, m/s²) at a configuration it is carried through (the commands of `seed`,
/// their waypoints too), or deflect its servo (under `physics`) beyond what the rig simulates;
/// and payloads that load no joint.
pub(super) fn check_efforts(
    keys: &Keys,
    plan: &Plan,
    robot: &Robot,
    physics: Option<&NonGeometric>,
    seed: u64,
) -> Result<(), ScenarioError> {
    let Some(payloads) = &plan.payloads else {
        return Ok(());
    };
    let gravity = physics.map_or(crate::model::loads::STANDARD_GRAVITY, |p| p.gravity);
    let cmds = plan::commands(robot, plan, seed);
    for &mass_kg in &payloads.masses_kg {
        let Some(payload) = payloads.payload(mass_kg) else {
            continue;
        };
        let fail =
            |e: crate::model::payload::PayloadError| keys.error("plan.payloads_kg", e.to_string());
        let (with, _) = attach(robot, &payload).map_err(fail)?;
        for c in cmds.iter().filter(|c| c.payload.as_ref() == Some(&payload)) {
            for q in c.waypoints.iter().chain([&c.q]) {
                check_effort(&with, &payload, q, gravity).map_err(fail)?;
            }
        }
    }
    let carried: Vec<Vec<f64>> = (cmds.iter())
        .filter(|c| c.payload.is_some())
        .flat_map(|c| c.waypoints.iter().chain([&c.q]).cloned())
        .collect();
    let limits = crate::physics::payload_limits(robot, physics);
    let mount = (payloads.link.as_str(), &payloads.link_from_mass);
    let rated = rating(robot, mount, &carried, gravity, &limits)
        .map_err(|e| keys.error("plan.payloads_kg", e.to_string()))?;
    let heaviest = payloads.masses_kg.iter().copied().fold(0.0, f64::max);
    match rated {
        Rated::LoadsNoJoint => Err(keys.error(
            "plan.payload_link",
            format!("a payload on '{}' loads no joint at any planned configuration (no joint moves the link, or its weight pulls along every axis that does): it would measure every configuration again and tell nothing", payloads.link),
        )),
        Rated::Bound(r) if heaviest > r.mass_kg => Err(keys.error(
            "plan.payloads_kg",
            r.too_heavy(
                &format!("{} kg on '{}'", show(heaviest), payloads.link),
                "a planned configuration",
            ),
        )),
        _ => Ok(()),
    }
}

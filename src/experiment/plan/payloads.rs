//! Payloads in plans ([`PlanPayloads`], `plan.payloads_kg`): every calibration command once per
//! mass in the order that changes the payload least, the tests unloaded ([`load_payloads`]),
//! and the blocks of one payload the physics runs each from the robot's start
//! ([`payload_blocks`]).

use std::ops::Range;

use nalgebra::Vector3;
use serde::Serialize;

use super::Command;
use crate::measure::measurement::Group;
use crate::model::payload::Payload;

/// Most payloads one plan measures under.
pub const MAX_PAYLOADS: usize = 16;

/// A plan's payloads: the masses, in the order measured, on one link at one offset.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanPayloads {
    /// The link carrying them.
    pub link: String,
    /// Their offset in that link's frame, m.
    pub link_from_mass: Vector3<f64>,
    /// The masses, kg (0: unloaded), distinct, in the order measured.
    pub masses_kg: Vec<f64>,
    /// Each payload a box of these edges, m, for its inertia (none: a point mass).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub box_m: Option<Vector3<f64>>,
}

impl PlanPayloads {
    /// The payload of mass `mass_kg` (none for 0).
    pub fn payload(&self, mass_kg: f64) -> Option<Payload> {
        (mass_kg > 0.0).then(|| Payload {
            link: self.link.clone(),
            mass_kg,
            link_from_mass: self.link_from_mass,
            box_m: self.box_m,
        })
    }
}

/// Refuses a payload set that is empty or longer than [`MAX_PAYLOADS`], has a mass outside 0
/// to [`crate::check::MAX_MASS_KG`] kg or twice, or none above 0: the reason.
pub fn check_masses(masses: &[f64]) -> Result<(), String> {
    use crate::check::{MAX_MASS_KG, given, show, within};
    if masses.is_empty() || masses.len() > MAX_PAYLOADS {
        return Err(format!(
            "must list from 1 to {MAX_PAYLOADS} masses in kg, e.g. [0, 2, 5] (got {})",
            masses.len()
        ));
    }
    for (k, &m) in masses.iter().enumerate() {
        if !within(m, 0.0, MAX_MASS_KG) {
            return Err(format!(
                "masses must be within 0 and {} kg (got {})",
                show(MAX_MASS_KG),
                given(m)
            ));
        }
        if masses[..k].contains(&m) {
            return Err(format!(
                "lists {} kg twice: each mass is measured once",
                show(m)
            ));
        }
    }
    if masses.iter().all(|&m| m == 0.0) {
        return Err(
            "lists no mass above 0 kg: give the payloads to measure under, e.g. [0, 2, 5]".into(),
        );
    }
    Ok(())
}

/// `cmds` measured under `payloads`: every calibration command once per mass, numbered
/// `id + k·stride` under the `k`-th mass (`stride` one more than the largest calibration
/// number), so that a sample's number says its payload's place; the test commands once,
/// unloaded, with the 0 kg block or after the last.
pub fn load_payloads(cmds: Vec<Command>, payloads: &PlanPayloads) -> Vec<Command> {
    let (tests, calibration): (Vec<Command>, Vec<Command>) =
        cmds.into_iter().partition(|c| c.group == Group::Test);
    let stride = calibration.iter().map(|c| c.id + 1).max().unwrap_or(0);
    let mut out = Vec::with_capacity(calibration.len() * payloads.masses_kg.len() + tests.len());
    let mut tests = Some(tests);
    for (k, &mass_kg) in payloads.masses_kg.iter().enumerate() {
        for c in &calibration {
            out.push(Command {
                id: c.id + k as u64 * stride,
                payload: payloads.payload(mass_kg),
                ..c.clone()
            });
        }
        if mass_kg == 0.0 {
            out.extend(tests.take().into_iter().flatten());
        }
    }
    out.extend(tests.into_iter().flatten());
    out
}

/// The runs of consecutive commands of `cmds` under one payload, in order: the physics runs
/// each from the robot's start.
pub fn payload_blocks(cmds: &[Command]) -> Vec<Range<usize>> {
    let mut out: Vec<Range<usize>> = Vec::new();
    for (i, c) in cmds.iter().enumerate() {
        match out.last_mut() {
            Some(r) if cmds[r.start].payload == c.payload => r.end = i + 1,
            _ => out.push(i..i + 1),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn command(group: Group, id: u64) -> Command {
        Command {
            group,
            id,
            q: vec![id as f64],
            waypoints: vec![],
            payload: None,
        }
    }

    #[test]
    fn every_calibration_command_is_measured_under_each_mass_and_the_tests_unloaded() {
        let cmds = vec![
            command(Group::Joint(0), 0),
            command(Group::Joint(0), 1),
            command(Group::Test, 0),
        ];
        let payloads = PlanPayloads {
            link: "tool".into(),
            link_from_mass: Vector3::zeros(),
            masses_kg: vec![2.0, 0.0, 5.0],
            box_m: None,
        };
        let loaded = load_payloads(cmds, &payloads);
        let shown: Vec<(Group, u64, f64)> = (loaded.iter())
            .map(|c| (c.group, c.id, c.payload.as_ref().map_or(0.0, |p| p.mass_kg)))
            .collect();
        let j = Group::Joint(0);
        assert_eq!(
            shown,
            vec![
                (j, 0, 2.0),
                (j, 1, 2.0),
                (j, 2, 0.0),
                (j, 3, 0.0),
                (Group::Test, 0, 0.0),
                (j, 4, 5.0),
                (j, 5, 5.0),
            ]
        );
        assert_eq!(payload_blocks(&loaded), vec![0..2, 2..5, 5..7]);
        // Without a 0 kg mass, the tests come after the payload is taken off.
        let loaded = load_payloads(
            vec![
                loaded[0].clone(),
                loaded[1].clone(),
                command(Group::Test, 0),
            ],
            &PlanPayloads {
                masses_kg: vec![1.0],
                ..payloads
            },
        );
        assert_eq!(payload_blocks(&loaded), vec![0..2, 2..3]);
        assert!(loaded[2].payload.is_none() && loaded[0].payload.is_some());
    }
}

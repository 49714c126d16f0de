//! Designing the payloads of an elastostatic calibration (`rig design --payloads`,
//! `--target-se`, docs/guide/design.md "Payloads"): what the compensated method's extended
//! bound predicts of each servo stiffness when the scenario's calibration configurations are
//! measured under a set of payloads ([`predict_set`]), the heaviest payload the robot's effort
//! limits and the physics's largest deflection allow at those configurations
//! ([`crate::model::payload::rating`], [`crate::physics::payload_limits`]), and the smallest
//! set that brings every targeted stiffness's relative standard error to its target
//! (`recommend`): fewest masses first (0 and the rating, then three and four evenly spaced
//! masses up to it), then the lightest heaviest mass, by bisection.

use nalgebra::Vector3;
use serde::Serialize;

use crate::experiment::design::{QuantityBound, predict_nongeometric};
use crate::experiment::plan::{self, PlanPayloads};
use crate::experiment::scenario::Scenario;
use crate::model::loads::STANDARD_GRAVITY;
use crate::model::payload::{PayloadError, Rated, Rating, rating};

/// Most masses a recommended set has.
pub const MAX_LEVELS: usize = 4;
/// Bisection steps on the heaviest mass (its last step 2⁻²⁰ of the rating).
const BISECTIONS: usize = 20;

/// A relative standard error wanted of one joint's servo stiffness, or of every joint's the
/// payloads load (`joint` none).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StiffnessTarget {
    pub joint: Option<String>,
    /// The standard error over the true stiffness.
    pub relative_se: f64,
}

/// What a payload set tells of every joint's servo stiffness.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SetPrediction {
    /// kg, in the order measured.
    pub masses_kg: Vec<f64>,
    /// One per movable joint: the stiffness's bound (its relative standard error, or why the
    /// compensated method would leave it out).
    pub stiffness: Vec<QuantityBound>,
}

impl SetPrediction {
    /// The relative standard error of `joint`'s stiffness, when identified.
    pub fn relative_se(&self, joint: &str) -> Option<f64> {
        (self.stiffness.iter())
            .find(|q| q.name == joint)
            .and_then(|q| q.relative_standard_error)
    }
}

/// The payload study of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PayloadStudy {
    /// Where the payloads sit: the plan's, else the first target's link.
    pub link: String,
    /// m, in the link's frame.
    pub link_from_mass: Vector3<f64>,
    /// The heaviest payload there that the effort limits allow at every calibration
    /// configuration (none: no limit bounds it).
    pub rating: Option<Rating>,
    /// The plan's calibration configurations measured once, unloaded.
    pub unloaded: SetPrediction,
    /// The sets asked for (`--payloads`).
    pub asked: Vec<SetPrediction>,
    /// With targets: the smallest set that meets them, or why none can.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recommended: Option<Result<SetPrediction, String>>,
    pub targets: Vec<StiffnessTarget>,
}

/// Why a payload study cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PayloadDesignError {
    #[error(transparent)]
    Payload(#[from] PayloadError),
    #[error("--target-se names '{joint}', which is not a movable joint of '{robot}' ({joints})")]
    UnknownJoint {
        joint: String,
        robot: String,
        joints: String,
    },
    #[error("--payloads: {0}")]
    Masses(String),
    #[error(
        "a payload on '{link}' loads no joint at any planned configuration (no joint moves the link, or its weight pulls along every axis that does): it cannot tell a stiffness; put it on a link the joints carry (plan.payload_link)"
    )]
    LoadsNoJoint { link: String },
}

/// Where the study's payloads sit: the plan's payloads' link and offset, else the first
/// target's link at its origin.
fn mount(s: &Scenario) -> (String, Vector3<f64>) {
    match &s.plan.payloads {
        Some(p) => (p.link.clone(), p.link_from_mass),
        None => (s.robot.link(s.ends[0]).name.clone(), Vector3::zeros()),
    }
}

/// The gravity the scenario's physics loads the robot with.
fn gravity(s: &Scenario) -> f64 {
    s.physics.as_ref().map_or(STANDARD_GRAVITY, |p| p.gravity)
}

/// What `s`'s calibration configurations measured under `masses_kg` tell of each servo
/// stiffness (the plan's own payloads replaced).
pub fn predict_set(s: &Scenario, masses_kg: &[f64]) -> SetPrediction {
    let (link, link_from_mass) = mount(s);
    let mut plan = s.plan.clone();
    plan.payloads = (masses_kg != [0.0]).then(|| PlanPayloads {
        link,
        link_from_mass,
        masses_kg: masses_kg.to_vec(),
        box_m: s.plan.payloads.as_ref().and_then(|p| p.box_m),
    });
    let joints = s.robot.movable_names();
    let stiffness = (predict_nongeometric(s, &plan).into_iter())
        .filter(|q| q.quantity == "stiffness" && joints.contains(&q.name.as_str()))
        .collect();
    SetPrediction {
        masses_kg: masses_kg.to_vec(),
        stiffness,
    }
}

/// The payload study of `s`: the unloaded plan, each set of `asked`, and with `targets` the
/// smallest set within the rating that meets them. Refused: a mass of `asked` beyond the
/// rating (naming the joint), a target naming no movable joint.
pub fn study(
    s: &Scenario,
    asked: &[Vec<f64>],
    targets: &[StiffnessTarget],
) -> Result<PayloadStudy, PayloadDesignError> {
    for t in targets {
        if let Some(j) = &t.joint
            && s.robot.movable_index_by_name(j).is_none()
        {
            return Err(PayloadDesignError::UnknownJoint {
                joint: j.clone(),
                robot: s.robot.name().to_string(),
                joints: s.robot.movable_names().join(", "),
            });
        }
    }
    let (link, link_from_mass) = mount(s);
    let mut unloaded_plan = s.plan.clone();
    unloaded_plan.payloads = None;
    // Every configuration a payload is carried through: the calibration ones and their waypoints.
    let cmds = plan::commands(&s.robot, &unloaded_plan, s.seed);
    let configurations: Vec<Vec<f64>> = (cmds.into_iter())
        .filter(|c| c.group != crate::measure::measurement::Group::Test)
        .flat_map(|c| c.waypoints.into_iter().chain([c.q]))
        .collect();
    let limits = crate::physics::payload_limits(&s.robot, s.physics.as_ref());
    let rated = rating(
        &s.robot,
        (&link, &link_from_mass),
        &configurations,
        gravity(s),
        &limits,
    )?;
    let rating = match rated {
        Rated::Bound(r) => Some(r),
        Rated::Unbounded => None,
        Rated::LoadsNoJoint => return Err(PayloadDesignError::LoadsNoJoint { link }),
    };
    for set in asked {
        check_masses(set, rating.as_ref(), &link)?;
    }
    let recommended = (!targets.is_empty()).then(|| recommend(s, targets, rating.as_ref()));
    Ok(PayloadStudy {
        unloaded: predict_set(s, &[0.0]),
        asked: asked.iter().map(|m| predict_set(s, m)).collect(),
        recommended,
        targets: targets.to_vec(),
        link,
        link_from_mass,
        rating,
    })
}

/// Refuses a set [`plan::check_masses`] refuses, or with a mass beyond `rating`.
fn check_masses(
    set: &[f64],
    rating: Option<&Rating>,
    link: &str,
) -> Result<(), PayloadDesignError> {
    plan::check_masses(set).map_err(PayloadDesignError::Masses)?;
    for &m in set {
        if let Some(r) = rating.filter(|r| m > r.mass_kg) {
            let what = format!("{} kg on '{link}'", crate::check::show(m));
            return Err(PayloadDesignError::Masses(
                r.too_heavy(&what, "a planned configuration"),
            ));
        }
    }
    Ok(())
}

/// A fraction as a percentage of three significant digits.
pub fn percent(fraction: f64) -> String {
    crate::check::show(format!("{:.2e}", 100.0 * fraction).parse().unwrap_or(0.0))
}

/// The set of `levels` masses evenly spaced from 0 to `top` kg.
fn levels(levels: usize, top: f64) -> Vec<f64> {
    (0..levels)
        .map(|k| top * k as f64 / (levels - 1) as f64)
        .collect()
}

/// Whether `p` meets every target (a target for every loaded joint: each joint its stiffness
/// identified at the rating).
fn meets(p: &SetPrediction, targets: &[StiffnessTarget], loaded: &[String]) -> bool {
    targets.iter().all(|t| {
        let joints: Vec<&String> = match &t.joint {
            Some(j) => vec![j],
            None => loaded.iter().collect(),
        };
        joints
            .iter()
            .all(|j| p.relative_se(j).is_some_and(|se| se <= t.relative_se))
    })
}

/// The smallest set within `rating` that meets `targets`: fewest masses, then the lightest
/// heaviest; or why none does.
fn recommend(
    s: &Scenario,
    targets: &[StiffnessTarget],
    rating: Option<&Rating>,
) -> Result<SetPrediction, String> {
    let Some(rating) = rating.filter(|r| r.mass_kg > 0.0) else {
        return Err(match rating {
            None => "neither an effort limit in the URDF nor the physics bounds the payload, so the robot's payload rating is unknown: compare sets with --payloads instead".to_string(),
            Some(r) => format!("{} under the robot's own weight at a planned configuration: it can carry no payload", r.reached()),
        });
    };
    let top = predict_set(s, &levels(2, rating.mass_kg));
    let loaded: Vec<String> = (top.stiffness.iter())
        .filter(|q| q.relative_standard_error.is_some())
        .map(|q| q.name.clone())
        .collect();
    for t in targets {
        if let Some(j) = &t.joint
            && !loaded.contains(j)
        {
            let why = (top.stiffness.iter())
                .find(|q| &q.name == j)
                .and_then(|q| q.reason.clone())
                .unwrap_or_else(|| "the bound cannot be formed".to_string());
            return Err(format!(
                "the stiffness of joint '{j}' stays unidentifiable under payloads up to the rating of {} kg: {why}",
                crate::check::show(rating.mass_kg)
            ));
        }
    }
    // Each count of masses at the rating; two masses there were predicted above.
    let mut at_rating = top;
    for n in 2..=MAX_LEVELS {
        if n > 2 {
            at_rating = predict_set(s, &levels(n, rating.mass_kg));
        }
        if !meets(&at_rating, targets, &loaded) {
            continue;
        }
        let (mut lo, mut hi, mut best) = (0.0, rating.mass_kg, at_rating);
        for _ in 0..BISECTIONS {
            let mid = 0.5 * (lo + hi);
            let p = predict_set(s, &levels(n, mid));
            match meets(&p, targets, &loaded) {
                true => (hi, best) = (mid, p),
                false => lo = mid,
            }
        }
        return Ok(best);
    }
    // The most the rating allows, MAX_LEVELS masses up to it, still short.
    let worst = at_rating;
    let short: Vec<String> = (worst.stiffness.iter())
        .filter_map(|q| Some((q, q.relative_standard_error?)))
        .filter(|(q, se)| {
            targets
                .iter()
                .any(|t| t.joint.as_ref().is_none_or(|j| *j == q.name) && *se > t.relative_se)
        })
        .map(|(q, se)| format!("{} at {} %", q.name, percent(se)))
        .collect();
    Err(format!(
        "even {MAX_LEVELS} payloads up to the rating of {} kg leave {}: the rating bounds the deflection a payload can cause, so it takes more configurations (plan.samples_per_joint, plan.poses) or less measurement noise",
        crate::check::show(rating.mass_kg),
        short.join(", ")
    ))
}

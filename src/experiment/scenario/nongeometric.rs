//! `[nongeometric]`: the preset, the keys for every joint and each joint's own, the compliant
//! links and gravity, into the [`NonGeometric`] parameters physics simulates.

use super::error::ScenarioError;
use super::keys::Keys;
use super::raw::{OneOrThree, Preset, RawJointPhysics, RawLinkCompliance, RawNonGeometric};
use crate::model::robot::{Motion, Robot};
use crate::truth::nongeometric::{JointPhysics, LinkCompliance, NonGeometric, Quantity, UserUnit};

/// `[nongeometric]`: the preset, then the keys for every joint, each joint's own keys, the
/// compliant links and gravity; `None` for the kinematic preset (no physics).
pub(super) fn validate_nongeometric(
    keys: &Keys,
    ng: &RawNonGeometric,
    robot: &Robot,
) -> Result<Option<NonGeometric>, ScenarioError> {
    let preset = ng.preset.known(|other| {
        keys.error(
            "nongeometric.preset",
            format!("unknown preset '{other}' (kinematic, ideal, realistic or derived)"),
        )
    })?;
    let mut p = match preset {
        Preset::Kinematic => {
            let overrides_given = ng.all().any()
                || !ng.joints.is_empty()
                || ng.links.is_some()
                || ng.gravity_m_per_s2.is_some();
            if overrides_given {
                return Err(keys.error(
                    "nongeometric",
                    "the kinematic preset simulates no physics, so it takes no other keys".into(),
                ));
            }
            return Ok(None);
        }
        Preset::Ideal => NonGeometric::ideal(),
        Preset::Realistic => NonGeometric::realistic(robot),
        Preset::Derived => NonGeometric::derived(robot),
    };
    for m in 0..robot.dof() {
        let jp = joint_physics(keys, ng, robot, m, &p)?;
        p.set_joint(&robot.movable(m).name, jp);
    }
    keys.movable_names("nongeometric.joints", ng.joints.keys(), robot)?;
    if let Some(links) = &ng.links {
        p.links = link_compliances(keys, links, robot)?;
    }
    if let Some(g) = ng.gravity_m_per_s2 {
        p.gravity = Quantity::Gravity
            .from_user(Motion::Rotary, g, UserUnit::Si)
            .map_err(|e| keys.error("nongeometric.gravity_m_per_s2", e.in_si_words()))?;
    }
    p.validate(robot)
        .map_err(|e| keys.error("nongeometric", e.to_string()))?;
    check_derivable(keys, robot, &p)?;
    Ok(Some(p))
}

/// Refuses a joint whose servo nothing gave a stiffness: no effort limit (its own or an
/// ancestor's) for the derived preset's rated deflection, and no mass it moves for its natural
/// frequency, so the stiffness sits at its floor and the simulation creeps without settling.
fn check_derivable(keys: &Keys, robot: &Robot, p: &NonGeometric) -> Result<(), ScenarioError> {
    let home = robot.home();
    for m in 0..robot.dof() {
        let motion = robot.movable_motion(m);
        let floor = Quantity::Stiffness.bounds(motion).0;
        let carried = crate::model::loads::carried_inertia(robot, &home, m);
        if p.joint(robot, m).stiffness > floor || carried > 0.0 {
            continue;
        }
        let joint = &robot.movable(m).name;
        let massless: Vec<String> = (robot.indexed_links())
            .filter(|(l, link)| robot.link_moves_with(*l, m) && link.inertial.is_none())
            .map(|(_, link)| format!("'{}'", link.name))
            .collect();
        return Err(keys.error(
            "nongeometric",
            format!(
                "nothing gives joint '{joint}''s servo a stiffness: it has no effort limit (effort=\"0\" or none), nor has any joint before it, and the links it moves carry no mass ({} without <inertial>), so the derived physics has neither a rated torque nor a natural frequency to derive it from; give the joint its effort limit or those links their <inertial> in the URDF, or its stiffness in [nongeometric.joints.{joint}] (or preset = \"kinematic\")",
                massless.join(", ")
            ),
        ));
    }
    Ok(())
}

/// The physics of movable joint `m`: `p`'s, then the `[nongeometric]` keys for every joint of
/// its kind, then its own `[nongeometric.joints.NAME]` keys.
pub(super) fn joint_physics(
    keys: &Keys,
    ng: &RawNonGeometric,
    robot: &Robot,
    m: usize,
    p: &NonGeometric,
) -> Result<JointPhysics, ScenarioError> {
    let joint = robot.movable(m);
    let motion = robot.movable_motion(m);
    let mut jp = p.joint(robot, m);
    apply_joint(keys, &mut jp, &ng.all(), motion, "nongeometric")?;
    let Some(own) = ng.joints.get(&joint.name) else {
        return Ok(jp);
    };
    if let Some(key) = own.wrong_kind(motion) {
        let (kind, suffixes) = match motion {
            Motion::Rotary => ("revolute", "_deg/_nm_per_rad/_nm"),
            Motion::Linear => ("prismatic", "_mm/_n_per_m/_n"),
        };
        return Err(keys.error(
            &format!("nongeometric.joints.{}.{key}", joint.name),
            format!("'{}' is {kind}: use the {suffixes} keys", joint.name),
        ));
    }
    let prefix = format!("nongeometric.joints.{}", joint.name);
    apply_joint(keys, &mut jp, own, motion, &prefix)?;
    Ok(jp)
}

/// `nongeometric.links`: the compliant links, replacing the preset's.
pub(super) fn link_compliances(
    keys: &Keys,
    links: &[RawLinkCompliance],
    robot: &Robot,
) -> Result<Vec<LinkCompliance>, ScenarioError> {
    let mut out = Vec::with_capacity(links.len());
    for (i, l) in links.iter().enumerate() {
        let key = format!("nongeometric.links[{i}]");
        if robot.link_index(&l.link).is_none() {
            return Err(keys.error(
                &format!("{key}.link"),
                format!("'{}' is not a link of '{}'", l.link, robot.name()),
            ));
        }
        let stiffness = match l.stiffness_nm_per_rad {
            OneOrThree::One(k) => [k; 3],
            OneOrThree::Three(k) => k,
        };
        for k in stiffness {
            Quantity::LinkStiffness
                .from_user(Motion::Rotary, k, UserUnit::Si)
                .map_err(|e| keys.error(&format!("{key}.stiffness_nm_per_rad"), e.in_si_words()))?;
        }
        out.push(LinkCompliance {
            link: l.link.clone(),
            stiffness,
        });
    }
    Ok(out)
}

impl RawNonGeometric {
    /// The keys that apply to every joint (of the matching kind).
    fn all(&self) -> RawJointPhysics {
        RawJointPhysics {
            backlash_deg: self.backlash_deg,
            backlash_mm: self.backlash_mm,
            stiffness_nm_per_rad: self.stiffness_nm_per_rad,
            stiffness_n_per_m: self.stiffness_n_per_m,
            friction_nm: self.friction_nm,
            friction_n: self.friction_n,
        }
    }
}

impl RawJointPhysics {
    /// The value given for `quantity` by the key for a joint of this `motion`
    /// ([`Quantity::joint_key`]).
    fn value(&self, quantity: Quantity, motion: Motion) -> Option<f64> {
        match (quantity, motion) {
            (Quantity::Backlash, Motion::Rotary) => self.backlash_deg,
            (Quantity::Backlash, Motion::Linear) => self.backlash_mm,
            (Quantity::Stiffness, Motion::Rotary) => self.stiffness_nm_per_rad,
            (Quantity::Stiffness, Motion::Linear) => self.stiffness_n_per_m,
            (Quantity::Friction, Motion::Rotary) => self.friction_nm,
            (Quantity::Friction, Motion::Linear) => self.friction_n,
            (Quantity::LinkStiffness | Quantity::Gravity, _) => None,
        }
    }

    /// A key of the other kind of joint, if one is given.
    fn wrong_kind(&self, motion: Motion) -> Option<&'static str> {
        Quantity::JOINT
            .into_iter()
            .find(|&q| self.value(q, motion.other()).is_some())
            .map(|q| q.joint_key(motion.other()))
    }

    fn any(&self) -> bool {
        Quantity::JOINT.into_iter().any(|q| {
            [Motion::Rotary, Motion::Linear]
                .iter()
                .any(|&m| self.value(q, m).is_some())
        })
    }
}

/// Applies the keys of `raw` that fit a joint of this kind (rotary keys to revolute joints,
/// linear ones to prismatic joints), each converted and checked by [`Quantity::from_user`].
pub(super) fn apply_joint(
    keys: &Keys,
    p: &mut JointPhysics,
    raw: &RawJointPhysics,
    motion: Motion,
    prefix: &str,
) -> Result<(), ScenarioError> {
    for quantity in Quantity::JOINT {
        let Some(v) = raw.value(quantity, motion) else {
            continue;
        };
        let si = quantity
            .from_user(motion, v, quantity.user_unit(motion))
            .map_err(|e| {
                keys.error(
                    &format!("{prefix}.{}", quantity.joint_key(motion)),
                    e.to_string(),
                )
            })?;
        p.set(quantity, si);
    }
    Ok(())
}

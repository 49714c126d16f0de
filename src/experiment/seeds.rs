//! What fixes a trial's random draws and which trials share a physics run: the per-trial seeds
//! (splitmix64 of the scenario's seed and the trial number), the random streams the runner
//! draws from, and the physics cache key ([`PhysicsIdentity`] with the truth's seed).
//!
//! The runner caches physics runs by this key, and the shards ([`crate::experiment::shard`])
//! keep the jobs sharing one together; neither needs the other.

use std::path::PathBuf;

use crate::experiment::plan::{Approach, Plan};
use crate::experiment::scenario::Scenario;
use crate::measure::measurement::Group;
use crate::model::robot::JointRange;
use crate::truth::nongeometric::{JointPhysics, LinkCompliance, NonGeometric};
use crate::truth::perturb::PerturbationSpec;
use crate::truth::random;

/// Stream numbers of the runner's random draws (see [`crate::truth::random`]).
pub mod stream {
    pub const IMAGE_NOISE: u64 = 4;
    /// The instrument's noise in the accuracy test (`[accuracy]`), the same draws for every
    /// model of a trial (common random numbers).
    pub const ACCURACY_NOISE: u64 = 5;
}

/// A seed for trial `trial` derived from the scenario seed (splitmix64).
pub fn trial_seed(seed: u64, trial: usize) -> u64 {
    let mut z = seed ^ (trial as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of trial `trial`'s true robot: its own, or the scenario's for every trial.
pub fn truth_seed(s: &Scenario, trial: usize) -> u64 {
    if s.truth_per_trial {
        trial_seed(s.seed, trial)
    } else {
        s.seed
    }
}

/// The stream of trial `trial`'s measurement noise (the camera's or the tracker's).
pub fn measurement_noise(s: &Scenario, trial: usize) -> random::Rng {
    random::rng(trial_seed(s.seed, trial), stream::IMAGE_NOISE)
}

/// The instrument noise of trial `trial`'s accuracy test, drawn afresh for every model.
pub fn accuracy_noise(s: &Scenario, trial: usize) -> random::Rng {
    random::rng(trial_seed(s.seed, trial), stream::ACCURACY_NOISE)
}

/// A number as its bits: two set-ups share a physics run only when each of their numbers is the
/// same `f64`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct Bits(u64);

impl From<f64> for Bits {
    fn from(v: f64) -> Bits {
        Bits(v.to_bits())
    }
}

/// A joint's physics (stiffness, backlash, friction) as bits.
fn joint_bits(j: &JointPhysics) -> [Bits; 3] {
    let JointPhysics {
        stiffness,
        backlash,
        friction,
    } = *j;
    [stiffness.into(), backlash.into(), friction.into()]
}

/// A joint range (lower, upper) as bits.
fn range_bits(r: &JointRange) -> [Bits; 2] {
    let JointRange { lower, upper } = *r;
    [lower.into(), upper.into()]
}

/// What a sweep point's physics runs depend on besides the truth's seed: the robot, the truth's
/// spread, the non-geometric parameters and the plan, every field of each (they are
/// destructured whole, so a field added to one of them is a compile error here until the key
/// holds it). Trials with the same identity and truth seed share one physics run.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct PhysicsIdentity {
    robot_path: PathBuf,
    /// `origin_mm`, `origin_deg`, `axis_deg`, `encoder_deg`.
    truth: [Bits; 4],
    physics: PhysicsBits,
    plan: PlanBits,
}

/// [`NonGeometric`] as bits.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
struct PhysicsBits {
    joints: Vec<(String, [Bits; 3])>,
    default_revolute: [Bits; 3],
    default_prismatic: [Bits; 3],
    links: Vec<(String, [Bits; 3])>,
    gravity: Bits,
}

/// [`Plan`] as bits.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
struct PlanBits {
    samples_per_joint: usize,
    test_configurations: usize,
    ranges: Vec<[Bits; 2]>,
    test_ranges: Vec<[Bits; 2]>,
    home: Vec<Bits>,
    move_earlier_joints: bool,
    /// Each joint's approach: 0 direct, 1 unidirectional, 2 bidirectional, with its pre-travel.
    approach: Vec<(u8, Bits)>,
    poses: Option<usize>,
    held: Vec<usize>,
    /// A visible plan's drawn calibration and test configurations.
    drawn: Option<[Vec<Vec<Bits>>; 2]>,
    /// A list plan's configurations.
    list: Vec<(Group, u64, Vec<Bits>)>,
    /// The payloads.
    payloads: Option<PayloadBits>,
}

/// [`crate::experiment::plan::PlanPayloads`] as bits: the link, offset, masses and box.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
struct PayloadBits(String, [Bits; 3], Vec<Bits>, Option<[Bits; 3]>);

impl PhysicsIdentity {
    /// The identity of `s`'s physics runs; `None` without physics.
    pub fn of(s: &Scenario) -> Option<PhysicsIdentity> {
        let params = s.physics.as_ref()?;
        let PerturbationSpec {
            origin_mm,
            origin_deg,
            axis_deg,
            encoder_deg,
        } = s.truth;
        Some(PhysicsIdentity {
            robot_path: s.robot_path.clone(),
            truth: [
                origin_mm.into(),
                origin_deg.into(),
                axis_deg.into(),
                encoder_deg.into(),
            ],
            physics: PhysicsBits::of(params),
            plan: PlanBits::of(&s.plan),
        })
    }
}

impl PhysicsBits {
    fn of(p: &NonGeometric) -> PhysicsBits {
        let NonGeometric {
            joints,
            default_revolute,
            default_prismatic,
            links,
            gravity,
        } = p;
        let link_bits = |l: &LinkCompliance| {
            let LinkCompliance { link, stiffness } = l;
            (link.clone(), stiffness.map(Bits::from))
        };
        PhysicsBits {
            joints: (joints.iter())
                .map(|(name, j)| (name.clone(), joint_bits(j)))
                .collect(),
            default_revolute: joint_bits(default_revolute),
            default_prismatic: joint_bits(default_prismatic),
            links: links.iter().map(link_bits).collect(),
            gravity: (*gravity).into(),
        }
    }
}

impl PlanBits {
    fn of(p: &Plan) -> PlanBits {
        let Plan {
            samples_per_joint,
            test_configurations,
            ranges,
            test_ranges,
            home,
            move_earlier_joints,
            approach,
            poses,
            held,
            visible: _,
            drawn,
            list,
            payloads,
        } = p;
        let configuration_bits = |qs: &[Vec<f64>]| -> Vec<Vec<Bits>> {
            qs.iter()
                .map(|q| q.iter().map(|&v| v.into()).collect())
                .collect()
        };
        let approach_bits = |a: &Approach| match *a {
            Approach::Direct => (0, Bits::from(0.0)),
            Approach::Unidirectional { pre_travel } => (1, pre_travel.into()),
            Approach::Bidirectional { pre_travel } => (2, pre_travel.into()),
        };
        PlanBits {
            samples_per_joint: *samples_per_joint,
            test_configurations: *test_configurations,
            ranges: ranges.iter().map(range_bits).collect(),
            test_ranges: test_ranges.iter().map(range_bits).collect(),
            home: home.iter().map(|&v| v.into()).collect(),
            move_earlier_joints: *move_earlier_joints,
            approach: approach.iter().map(approach_bits).collect(),
            poses: *poses,
            held: held.clone(),
            drawn: (drawn.as_ref())
                .map(|d| [configuration_bits(&d.poses), configuration_bits(&d.tests)]),
            list: (list.iter().flat_map(|l| &l.configurations))
                .map(|c| (c.group, c.id, c.q.iter().map(|&v| v.into()).collect()))
                .collect(),
            payloads: payloads.as_ref().map(|p| {
                PayloadBits(
                    p.link.clone(),
                    [0, 1, 2].map(|k| p.link_from_mass[k].into()),
                    p.masses_kg.iter().map(|&m| m.into()).collect(),
                    p.box_m.map(|b| [0, 1, 2].map(|k| b[k].into())),
                )
            }),
        }
    }
}

/// The physics cache key of one trial: its sweep point's [`PhysicsIdentity`] and its truth's
/// seed ([`truth_seed`]).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct PhysicsKey {
    pub identity: PhysicsIdentity,
    pub truth_seed: u64,
}

impl PhysicsKey {
    /// The key of trial `trial` of `s`; `None` without physics.
    pub fn of(s: &Scenario, trial: usize) -> Option<PhysicsKey> {
        Some(PhysicsKey {
            identity: PhysicsIdentity::of(s)?,
            truth_seed: truth_seed(s, trial),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trial_seeds_are_splitmix64_of_the_seed_and_trial() {
        // Fixed values: a change here changes every trial of every scenario.
        assert_eq!(trial_seed(1, 0), 0xe4d9_7177_1b65_2c20);
        assert_ne!(trial_seed(1, 0), trial_seed(1, 1));
        assert_ne!(trial_seed(1, 0), trial_seed(2, 0));
    }

    #[test]
    fn bits_tell_apart_what_equality_of_floats_would_not() {
        assert_ne!(Bits::from(0.0), Bits::from(-0.0));
        assert_eq!(Bits::from(f64::NAN), Bits::from(f64::NAN));
    }
}

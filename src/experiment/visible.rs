//! Plans the instrument can see: which configurations of the nominal robot, placed where the
//! scenario places it, keep every target measurable ([`Sight`]), and the two plans made of them
//! when a scenario is loaded (docs/guide/plans.md, "Plans the instrument can see"):
//!
//! * [`draw`]: a poses plan's calibration configurations and its test configurations, drawn
//!   uniformly within the ranges and kept only where every target is measured (rejection
//!   sampling from the seed's [`stream::VISIBLE_CONFIGURATIONS`], at most
//!   [`DRAWS_PER_CONFIGURATION`] draws per configuration kept), with the acceptance rate;
//! * [`visible_range`]: for a joint plan's `range = "visible"`, the widest range about home,
//!   within the swept range, over which every target stays measurable with the other joints at
//!   home, scanned in [`RANGE_SCAN_STEPS`] steps.
//!
//! A view counts as measurable under the instrument's planning margins
//! ([`Instrument::with_planning_margin`]): the true robot stands off the nominal by its error.

use std::fmt;

use nalgebra::Isometry3;

use crate::experiment::plan::{Acceptance, Drawn, Plan};
use crate::measure::instrument::Instrument;
use crate::measure::view::ViewLoss;
use crate::model::robot::{JointRange, LinkIndex, Robot};
use crate::truth::random::{self, stream};

/// The most draws a visible plan makes per configuration it keeps: a plan whose configurations
/// are measurable in fewer than 1 % of the draws is refused.
pub const DRAWS_PER_CONFIGURATION: usize = 100;

/// Steps a visible range is scanned in, over the joint's swept range.
pub const RANGE_SCAN_STEPS: usize = 400;

/// Which configurations of a robot keep every target measurable by an instrument.
#[derive(Debug)]
pub struct Sight<'a> {
    robot: &'a Robot,
    ends: &'a [LinkIndex],
    instrument: Instrument,
    world_from_root: Isometry3<f64>,
}

impl<'a> Sight<'a> {
    /// The sight of `instrument` (with its planning margins) on the targets `ends` of `robot`,
    /// whose root stands at `world_from_root`.
    pub fn new(
        robot: &'a Robot,
        ends: &'a [LinkIndex],
        instrument: &Instrument,
        world_from_root: Isometry3<f64>,
    ) -> Self {
        Sight {
            robot,
            ends,
            instrument: instrument.with_planning_margin(),
            world_from_root,
        }
    }

    /// The robot seen.
    pub fn robot(&self) -> &Robot {
        self.robot
    }

    /// Why some target is not measurable at `q` (the first target's cause), or `None` when
    /// every target is.
    pub fn loss(&self, q: &[f64]) -> Option<(LinkIndex, ViewLoss)> {
        // The cheap checks first, on the targets' own chains.
        for &end in self.ends {
            let world_from_target = self.world_from_root * self.robot.root_from_link(q, end);
            if let Some(why) = self.instrument.lost_unhidden(&world_from_target) {
                return Some((end, why));
            }
        }
        let world_from_link: Vec<Isometry3<f64>> = (self.robot.root_from_links(q).iter())
            .map(|root_from_link| self.world_from_root * root_from_link)
            .collect();
        let views = (self.instrument).observe_expected(self.robot, &world_from_link, self.ends);
        (self.ends.iter().zip(views)).find_map(|(&end, v)| v.err().map(|why| (end, why)))
    }
}

/// A visible plan that cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VisibleError {
    /// Too few draws keep every target measurable.
    #[error(
        "only {kept} of {drawn} drawn configurations ({rate:.2} %) keep every target measurable, \
         fewer than the 1 in {per} a plan may draw for each it keeps ({wanted} wanted){}",
        cause.as_ref().map_or(String::new(), |c| format!("; the commonest cause: {c}")),
        rate = 100.0 * *kept as f64 / (*drawn).max(1) as f64,
        per = DRAWS_PER_CONFIGURATION
    )]
    TooFewVisible {
        kept: usize,
        drawn: usize,
        wanted: usize,
        cause: Option<Cause>,
    },
    /// At home some target is not measurable, so no range about home is.
    #[error("at home, {cause}: no range about home keeps every target measurable")]
    HomeNotVisible { cause: Cause },
}

/// A cause a target's view is lost for, with the target and how often it happened.
#[derive(Debug, Clone, PartialEq)]
pub struct Cause {
    pub target: String,
    pub loss: ViewLoss,
    /// Of the configurations rejected, how many for this cause (0 when not counted).
    pub count: usize,
    pub of: usize,
}

impl fmt::Display for Cause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "target '{}' {}", self.target, self.loss)?;
        if self.of > 0 {
            let share = 100.0 * self.count as f64 / self.of as f64;
            write!(f, " in {share:.0} % of the rejected configurations")?;
        }
        Ok(())
    }
}

/// Rejected configurations by cause, in the order first seen.
#[derive(Debug, Default)]
pub(crate) struct Rejections(Vec<((LinkIndex, ViewLoss), usize)>);

impl Rejections {
    pub(crate) fn add(&mut self, why: (LinkIndex, ViewLoss)) {
        match self.0.iter_mut().find(|(w, _)| *w == why) {
            Some((_, n)) => *n += 1,
            None => self.0.push((why, 1)),
        }
    }

    /// The commonest cause (the first seen among equals).
    pub(crate) fn commonest(&self, robot: &Robot) -> Option<Cause> {
        let of = self.0.iter().map(|(_, n)| n).sum();
        let mut best: Option<&((LinkIndex, ViewLoss), usize)> = None;
        for r in &self.0 {
            if best.is_none_or(|b| r.1 > b.1) {
                best = Some(r);
            }
        }
        let ((end, loss), count) = best.cloned()?;
        Some(Cause {
            target: robot.link(end).name.clone(),
            loss,
            count,
            of,
        })
    }
}

/// Draws a visible plan for `plan` (its ranges, test ranges and held joints): `poses`
/// calibration configurations within the ranges, then `plan.test_configurations` within the
/// test ranges, each kept only where `sight` measures every target; the draws come from
/// `seed`'s [`stream::VISIBLE_CONFIGURATIONS`].
pub fn draw(sight: &Sight, plan: &Plan, poses: usize, seed: u64) -> Result<Drawn, VisibleError> {
    let mut rng = random::rng(seed, stream::VISIBLE_CONFIGURATIONS);
    let wanted = poses + plan.test_configurations;
    let (mut kept, acceptance) = keep_measurable(Some(sight), wanted, &mut rng, |rng, k| {
        let ranges = match k < poses {
            true => &plan.ranges,
            false => &plan.test_ranges,
        };
        (ranges.iter().enumerate())
            .map(|(m, r)| plan.draw(rng, m, r))
            .collect()
    })?;
    let tests = kept.split_off(poses);
    Ok(Drawn {
        poses: kept,
        tests,
        acceptance,
    })
}

/// `wanted` configurations of `next(rng, number kept so far)`, each kept only where `sight`
/// measures every target (every one without a sight), at most [`DRAWS_PER_CONFIGURATION`]
/// draws for each kept.
pub fn keep_measurable(
    sight: Option<&Sight>,
    wanted: usize,
    rng: &mut random::Rng,
    mut next: impl FnMut(&mut random::Rng, usize) -> Vec<f64>,
) -> Result<(Vec<Vec<f64>>, Acceptance), VisibleError> {
    let cap = wanted * DRAWS_PER_CONFIGURATION;
    let mut rejected = Rejections::default();
    let mut drawn = 0;
    let mut kept: Vec<Vec<f64>> = Vec::with_capacity(wanted);
    while kept.len() < wanted {
        if drawn == cap {
            return Err(VisibleError::TooFewVisible {
                kept: kept.len(),
                drawn,
                wanted,
                cause: sight.and_then(|s| rejected.commonest(s.robot)),
            });
        }
        let q = next(rng, kept.len());
        drawn += 1;
        match sight.and_then(|s| s.loss(&q)) {
            None => kept.push(q),
            Some(why) => rejected.add(why),
        }
    }
    let acceptance = Acceptance {
        accepted: wanted,
        drawn,
    };
    Ok((kept, acceptance))
}

/// The widest range of movable joint `m` about `plan.home[m]`, within `within`, over which
/// `sight` measures every target with every other joint at its home: scanned outwards from
/// home in steps of `within`'s width / [`RANGE_SCAN_STEPS`], each side ending at its last
/// measurable step. Home itself must be measurable.
pub fn visible_range(
    sight: &Sight,
    plan: &Plan,
    m: usize,
    within: JointRange,
) -> Result<JointRange, VisibleError> {
    let home = within.clamp(plan.home[m]);
    let mut q = plan.home.clone();
    q[m] = home;
    if let Some((end, loss)) = sight.loss(&q) {
        return Err(VisibleError::HomeNotVisible {
            cause: Cause {
                target: sight.robot.link(end).name.clone(),
                loss,
                count: 0,
                of: 0,
            },
        });
    }
    let step = (within.upper - within.lower) / RANGE_SCAN_STEPS as f64;
    let mut reach = |limit: f64, sign: f64| {
        let mut last = home;
        loop {
            let next = last + sign * step;
            let next = if sign > 0.0 {
                next.min(limit)
            } else {
                next.max(limit)
            };
            if (next - last).abs() < 1e-15 {
                return last;
            }
            q[m] = next;
            if sight.loss(&q).is_some() {
                return last;
            }
            last = next;
        }
    };
    let upper = reach(within.upper, 1.0);
    let lower = reach(within.lower, -1.0);
    Ok(JointRange::new(lower, upper))
}

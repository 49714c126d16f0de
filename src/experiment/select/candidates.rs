//! The configurations a selection chooses among: drawn uniformly within the plan's ranges
//! (`--candidates-random K`), a grid over them (`--candidates-grid PER_JOINT`), or a user's file
//! of reachable configurations (`--candidates FILE`, read as a list plan's file is:
//! [`crate::experiment::configurations`]); held joints at their hold, every joint within the
//! limits its approach's waypoints leave ([`approach_ranges`]), and with an instrument only the
//! configurations in which it measures every target ([`Sight`], the planning margins).

use std::path::PathBuf;

use crate::experiment::configurations::{self, ConfigurationsError};
use crate::experiment::plan::{Plan, approach_ranges};
use crate::experiment::scenario::{Measurement, Scenario};
use crate::experiment::visible::{Rejections, Sight, VisibleError, keep_measurable};
use crate::model::robot::JointRange;
use crate::truth::random::{self, stream};

/// Most candidates a selection chooses among.
pub const MAX_CANDIDATES: usize = 20_000;

/// Where the candidates come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// `K` configurations drawn uniformly within the plan's ranges.
    Random(usize),
    /// Every combination of `n` evenly spaced values per calibrated joint over its range.
    Grid(usize),
    /// A user's file.
    File(PathBuf),
}

/// The candidates, and what was left out.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidates {
    pub configurations: Vec<Vec<f64>>,
    /// Configurations considered (drawn, on the grid, or in the file).
    pub considered: usize,
    /// The commonest reason one was left out, when some were.
    pub left_out: Option<String>,
}

/// Why there are no candidates.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CandidatesError {
    #[error("{0}")]
    File(#[from] ConfigurationsError),
    #[error("the candidates: {0}")]
    Visible(#[from] VisibleError),
    #[error("{0}")]
    Count(String),
}

/// The candidates of `source` for scenario `s`'s robot, plan and instrument.
pub fn candidates(s: &Scenario, source: &Source) -> Result<Candidates, CandidatesError> {
    let sight = match &s.measurement {
        Measurement::Instrument(i) => Some(Sight::new(&s.robot, &s.ends, i, s.world_from_root)),
        Measurement::Points { .. } => None,
    };
    let plan = &s.plan;
    // Every joint's range, within the limits its approach's waypoints leave.
    let reach = approach_ranges(&s.robot, &plan.approach);
    let ranges: Vec<JointRange> = (plan.ranges.iter().zip(&reach))
        .map(|(r, a)| {
            let lower = r.lower.max(a.lower).min(a.upper);
            JointRange::new(lower, r.upper.min(a.upper).max(lower))
        })
        .collect();
    match source {
        Source::Random(k) => {
            check_count(*k)?;
            let mut rng = random::rng(s.seed, stream::DESIGN_CANDIDATES);
            let (configurations, acceptance) =
                keep_measurable(sight.as_ref(), *k, &mut rng, |rng, _| {
                    (ranges.iter().enumerate())
                        .map(|(m, r)| plan.draw(rng, m, r))
                        .collect()
                })?;
            Ok(Candidates {
                configurations,
                considered: acceptance.drawn,
                left_out: None,
            })
        }
        Source::Grid(per_joint) => filtered(sight.as_ref(), grid(plan, &ranges, *per_joint)?),
        Source::File(path) => {
            let listed = configurations::read(path, &s.robot, &s.couplings)?;
            let qs: Vec<Vec<f64>> = listed.into_iter().map(|l| l.q).collect();
            // A held joint stays at its hold.
            let qs: Vec<Vec<f64>> = (qs.into_iter())
                .map(|mut q| {
                    for &m in &plan.held {
                        q[m] = plan.home[m];
                    }
                    q
                })
                .collect();
            let (qs, out_of_reach): (Vec<Vec<f64>>, Vec<Vec<f64>>) =
                (qs.into_iter()).partition(|q| {
                    q.iter()
                        .zip(&reach)
                        .all(|(v, r)| r.lower <= *v && *v <= r.upper)
                });
            let mut found = filtered(sight.as_ref(), qs)?;
            if !out_of_reach.is_empty() {
                found.considered += out_of_reach.len();
                found.left_out.get_or_insert_with(|| {
                    format!(
                        "{} within a pre-travel of a joint's limit, which its approach's waypoint would leave",
                        out_of_reach.len()
                    )
                });
            }
            Ok(found)
        }
    }
}

/// A count of candidates within bounds.
fn check_count(k: usize) -> Result<(), CandidatesError> {
    if (1..=MAX_CANDIDATES).contains(&k) {
        return Ok(());
    }
    Err(CandidatesError::Count(format!(
        "{k} candidates: from 1 to {MAX_CANDIDATES}"
    )))
}

/// The grid of `per_joint` values per calibrated joint over the plan's ranges (the held ones at
/// their hold), first joint slowest.
fn grid(
    plan: &Plan,
    ranges: &[JointRange],
    per_joint: usize,
) -> Result<Vec<Vec<f64>>, CandidatesError> {
    let calibrated: Vec<usize> = (0..plan.home.len()).filter(|&m| !plan.is_held(m)).collect();
    let total = (per_joint as f64).powi(calibrated.len() as i32);
    if per_joint < 2 || total > MAX_CANDIDATES as f64 {
        return Err(CandidatesError::Count(format!(
            "a grid of {per_joint} values for each of {} joints: at least 2 per joint and at most {MAX_CANDIDATES} in all",
            calibrated.len()
        )));
    }
    let mut out = vec![plan.home.clone()];
    for &m in &calibrated {
        let r = ranges[m];
        out = (out.into_iter())
            .flat_map(|q| {
                (0..per_joint).map(move |i| {
                    let mut q = q.clone();
                    q[m] = r.lower + (r.upper - r.lower) * i as f64 / (per_joint - 1) as f64;
                    q
                })
            })
            .collect();
    }
    Ok(out)
}

/// `qs` without those `sight` cannot measure.
fn filtered(sight: Option<&Sight>, qs: Vec<Vec<f64>>) -> Result<Candidates, CandidatesError> {
    check_count(qs.len())?;
    let considered = qs.len();
    let mut rejected = Rejections::default();
    let mut kept = Vec::with_capacity(qs.len());
    for q in qs {
        match sight.and_then(|s| s.loss(&q)) {
            None => kept.push(q),
            Some(why) => rejected.add(why),
        }
    }
    Ok(Candidates {
        configurations: kept,
        considered,
        left_out: sight
            .and_then(|s| rejected.commonest(s.robot()))
            .map(|c| c.to_string()),
    })
}

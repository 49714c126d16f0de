//! Shards of a scenario run: which (sweep point, trial) jobs shard K of N runs.
//!
//! The jobs are ordered so that those sharing one physics run (the runner's cache) are
//! together, and otherwise trial by trial, each trial's sweep points together ([`order`]); the
//! order is cut into N contiguous blocks whose sizes differ by at most one. A shard then repeats
//! as little physics as it can of another's, and a sweep whose points cost unequally is spread
//! evenly where the physics allows. Which shard runs a job changes nothing in its result: every
//! trial draws from its own fixed streams ([`super::seeds`]). The shard reports themselves are written and merged by
//! [`crate::report::shard`].

use std::collections::HashMap;
use std::fmt;
use std::str::FromStr;

use super::scenario::ScenarioSet;
use super::seeds::{PhysicsIdentity, truth_seed};

/// The most shards a run may be cut into.
pub const MAX_SHARDS: usize = 100_000;

/// Shard `index` of `count` (`index` from 0, as a Slurm array's task id or a Kubernetes
/// indexed Job's completion index).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// Why a shard cannot be run.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// `K/N` could not be read.
    #[error("'{text}': {reason}")]
    Syntax { text: String, reason: String },
    /// More shards than jobs: some would run nothing.
    #[error(
        "the scenario has {jobs} trial(s) in all (sweep points × trials), so it can be cut into at most {jobs} shards, not {}", shard.count
    )]
    TooMany { shard: Shard, jobs: usize },
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = ShardError;

    /// Reads `K/N`: shard K of N, 0 ≤ K < N ≤ [`MAX_SHARDS`].
    fn from_str(text: &str) -> Result<Shard, ShardError> {
        let err = |reason: String| ShardError::Syntax {
            text: text.to_string(),
            reason,
        };
        let (k, n) = text
            .split_once('/')
            .ok_or_else(|| err("expected K/N, shard K of N (K from 0 to N-1), e.g. 0/4".into()))?;
        let number = |s: &str, what: &str| {
            s.trim()
                .parse::<usize>()
                .map_err(|_| err(format!("{what} '{s}' is not a whole number")))
        };
        let (index, count) = (number(k, "K")?, number(n, "N")?);
        if count == 0 || count > MAX_SHARDS {
            return Err(err(format!(
                "N must be from 1 to {MAX_SHARDS} (the number of shards)"
            )));
        }
        if index >= count {
            return Err(err(format!(
                "K must be below N: shards are numbered 0 to {}",
                count - 1
            )));
        }
        Ok(Shard { index, count })
    }
}

/// Every (sweep point, trial) job of `set` in the order shards are cut from: by trial, then
/// sweep point, except that jobs sharing one physics run (the same true robot, non-geometric
/// parameters and plan: [`PhysicsIdentity`]) are kept together, where the first of them
/// comes. Without physics, and when every trial has its own true robot and physics, that is
/// plain trial-major order; with one true robot for all trials (the default) and a swept plan or
/// physics key, it is sweep point by sweep point, so that no shard repeats another's physics.
pub fn order(set: &ScenarioSet) -> Vec<(usize, usize)> {
    let most = set.points.iter().map(|s| s.trials).max().unwrap_or(0);
    let trial_major = (0..most).flat_map(|t| {
        (set.points.iter().enumerate())
            .filter(move |(_, s)| t < s.trials)
            .map(move |(p, _)| (p, t))
    });
    // Each sweep point's physics identity, numbered (equal identities, one number).
    let mut identities: HashMap<PhysicsIdentity, usize> = HashMap::new();
    let identity: Vec<Option<usize>> = (set.points.iter())
        .map(|s| {
            let next = identities.len();
            PhysicsIdentity::of(s).map(|id| *identities.entry(id).or_insert(next))
        })
        .collect();
    let mut groups: Vec<Vec<(usize, usize)>> = Vec::new();
    let mut group_of: HashMap<(usize, u64), usize> = HashMap::new();
    for (p, t) in trial_major {
        let shared = identity[p].map(|id| (id, truth_seed(&set.points[p], t)));
        match shared.and_then(|key| group_of.get(&key)) {
            Some(&g) => groups[g].push((p, t)),
            None => {
                if let Some(key) = shared {
                    group_of.insert(key, groups.len());
                }
                groups.push(vec![(p, t)]);
            }
        }
    }
    groups.concat()
}

impl Shard {
    /// The jobs of `set` this shard runs, as (sweep point, trial), ordered by sweep point then
    /// trial (the order of a run's results).
    pub fn jobs(&self, set: &ScenarioSet) -> Result<Vec<(usize, usize)>, ShardError> {
        self.cut(&order(set))
    }

    /// This shard's jobs of `all`, a run's jobs in [`order`] (for a caller that cuts it for
    /// many shards), ordered by sweep point then trial.
    pub fn cut(&self, all: &[(usize, usize)]) -> Result<Vec<(usize, usize)>, ShardError> {
        if self.count > all.len() {
            return Err(ShardError::TooMany {
                shard: *self,
                jobs: all.len(),
            });
        }
        let mut jobs = all[self.block(all.len())].to_vec();
        jobs.sort_unstable();
        Ok(jobs)
    }

    /// This shard's block of `len` jobs in [`order`].
    fn block(&self, len: usize) -> std::ops::Range<usize> {
        self.index * len / self.count..(self.index + 1) * len / self.count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_k_of_n_and_refuses_what_is_not_one() {
        assert_eq!("2/7".parse(), Ok(Shard { index: 2, count: 7 }));
        assert_eq!(" 0 / 1 ".parse(), Ok(Shard { index: 0, count: 1 }));
        for (text, says) in [
            ("7/7", "below N"),
            ("0/0", "from 1"),
            ("3", "K/N"),
            ("a/2", "K 'a'"),
            ("1/-2", "N '-2'"),
            ("0/100001", "from 1 to 100000"),
        ] {
            let e = text.parse::<Shard>().unwrap_err().to_string();
            assert!(e.contains(text) && e.contains(says), "{text}: {e}");
        }
    }

    #[test]
    fn the_blocks_cover_every_job_once_and_differ_by_at_most_one() {
        for len in 1..40 {
            for count in 1..=len {
                let blocks: Vec<_> = (0..count)
                    .map(|index| Shard { index, count }.block(len))
                    .collect();
                assert_eq!(blocks[0].start, 0);
                assert_eq!(blocks[count - 1].end, len);
                for w in blocks.windows(2) {
                    assert_eq!(w[0].end, w[1].start, "{len} jobs, {count} shards");
                }
                let sizes: Vec<usize> = blocks.iter().map(|b| b.len()).collect();
                let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
                assert!(
                    *lo >= 1 && hi - lo <= 1,
                    "{len} jobs, {count} shards: {sizes:?}"
                );
            }
        }
    }
}

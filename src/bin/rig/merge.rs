//! `rig merge`: the shard reports of one run joined ([`rig::report::shard::merge`]) and reported
//! exactly as `rig scenario` reports a run on one machine ([`crate::scenario::report`]).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;

use crate::Outcome;
use crate::args::MergeArgs;
use crate::scenario;

pub fn run(args: &MergeArgs) -> Result<Outcome> {
    let start = Instant::now();
    // A destination given is checked before the shards are read.
    if let Some(out) = &args.out {
        scenario::check_destinations(out, "scenario", args.junit.as_deref(), &args.dirs)?;
    }
    let scenario_file = (args.scenario.as_deref()).map(rig::experiment::scenario::resolve);
    let (set, result) = rig::report::shard::merge(&args.dirs, scenario_file.as_deref())?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&set.name));
    let mut inputs = args.dirs.clone();
    inputs.extend(set.input_files());
    scenario::check_destinations(&out_dir, "scenario", args.junit.as_deref(), &inputs)?;
    scenario::report(&set, &result, &out_dir, args.junit.as_deref(), start)
}

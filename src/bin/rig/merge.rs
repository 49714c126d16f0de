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
    let mut given = args.dirs.clone();
    given.extend(args.scenario.clone());
    match (&args.out, &args.junit) {
        (Some(out), junit) => {
            scenario::check_destinations(out, "scenario", junit.as_deref(), &given)?;
        }
        (None, Some(junit)) => {
            rig::report::output::check_destinations(
                &[rig::report::output::Destination::Junit(junit)],
                &given,
            )?;
        }
        (None, None) => {}
    }
    let scenario_file = (args.scenario.as_deref()).map(rig::experiment::scenario::resolve);
    let (set, result) = rig::report::shard::merge(&args.dirs, scenario_file.as_deref())?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&set.name));
    let mut inputs = given;
    inputs.extend(set.input_files());
    scenario::check_destinations(&out_dir, "scenario", args.junit.as_deref(), &inputs)?;
    scenario::report(&set, &result, &out_dir, args.junit.as_deref(), start)
}

//! `rig scenario`: a scenario run over all its trials, its summary printed
//! ([`rig::report::tables`]) and its report directory written ([`rig::report::write`]).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;

use crate::args::ScenarioArgs;
use crate::load;
use rig::experiment::runner::{self, RunOptions};

pub fn run(args: &ScenarioArgs) -> Result<String> {
    let set = load::scenario(&args.file)?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&set.name));
    // Refuse a destination that cannot take the report before spending the run on it.
    rig::report::output::check_report_destination(&out_dir)?;
    let start = Instant::now();
    let options = RunOptions {
        threads: args.threads,
        progress: true,
    };
    let result = runner::run(&set, options)?;
    let summary = rig::report::summarize(&set, &result);
    // `write` refuses a run in which a method never succeeded (report::check_successes).
    rig::report::write(&set, &result, &summary, &out_dir)?;
    let seconds = start.elapsed().as_secs_f64();
    Ok(rig::report::tables(&summary)
        + &rig::report::files::written_line(&out_dir, set.sweep.is_some(), seconds))
}

//! `rig render`: one trial of a scenario drawn as its cameras see it ([`rig::experiment::render`]),
//! written by [`rig::report::images`] into a report directory.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};

use crate::args::RenderArgs;
use crate::load;
use rig::report::output;

pub fn run(args: &RenderArgs) -> Result<String> {
    let set = load::scenario(&args.file)?;
    let Some(s) = set.points.get(args.point) else {
        bail!(
            "--point {}: the scenario has {} sweep point(s) (0 to {})",
            args.point,
            set.points.len(),
            set.points.len() - 1
        );
    };
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(format!("{}_render", set.name)));
    // Pictures replace only pictures: a scenario's or a design's report is not theirs to take.
    let outputs = [output::Destination::Report {
        dir: &out_dir,
        kind: "render",
    }];
    output::check_destinations(&outputs, &set.input_files())?;
    let start = Instant::now();
    let mut cmds = rig::experiment::runner::commands(s);
    if let Some(n) = args.limit {
        cmds.truncate(n);
    }
    let rendering = rig::experiment::render::observe_trial(s, args.trial, &cmds)?;
    let written = rig::report::images::write(&rendering, &out_dir)?;
    Ok(format!(
        "{written}wrote {} in {:.1} s\n",
        out_dir.display(),
        start.elapsed().as_secs_f64()
    ))
}

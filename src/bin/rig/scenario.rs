//! `rig scenario`: a scenario run over all its trials, its summary printed
//! ([`rig::report::tables`]), its report directory written ([`rig::report::write`]), its
//! expectations checked ([`rig::report::expect`]) and, with `--junit`, written as JUnit XML;
//! with `--shard K/N`, one shard's trials and its partial report ([`rig::report::shard`]).

use std::io::{IsTerminal as _, Write as _};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result};

use crate::Outcome;
use crate::args::ScenarioArgs;
use crate::load;
use crate::progress::{Bar, Log};
use rig::experiment::runner::{self, Progress, RunOptions, RunResult};
use rig::experiment::scenario::ScenarioSet;
use rig::experiment::shard::Shard;
use rig::report::expect::{self, EXIT_EXPECTATION_FAILED, EXIT_METHOD_FAILED};
use rig::report::output::{self, Destination};

pub fn run(args: &ScenarioArgs) -> Result<Outcome> {
    let set = load::scenario(&args.file)?;
    if let Some(shard) = args.shard {
        return run_shard(&set, shard, args);
    }
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&set.name));
    // Refuse destinations that cannot take the outputs before spending the run on them.
    check_destinations(
        &out_dir,
        "scenario",
        args.junit.as_deref(),
        &set.input_files(),
    )?;
    announce_commands(&set);
    let start = Instant::now();
    let options = RunOptions {
        threads: args.threads,
        progress: &Bar::default(),
        shard: None,
    };
    let result = runner::run(&set, options)?;
    report(&set, &result, &out_dir, args.junit.as_deref(), start)
}

/// Refuses a report directory (`out_dir`, for a report of `kind`) and JUnit file that cannot
/// take the report, or that would replace the command's `inputs` (or each other).
pub fn check_destinations(
    out_dir: &Path,
    kind: &str,
    junit: Option<&Path>,
    inputs: &[PathBuf],
) -> Result<()> {
    let mut outputs = vec![Destination::Report { dir: out_dir, kind }];
    outputs.extend(junit.map(Destination::Junit));
    output::check_destinations(&outputs, inputs)?;
    Ok(())
}

/// Says on stderr, before the run, which external commands the scenario runs (with the
/// user's rights: a scenario file from someone else runs their commands).
pub fn announce_commands(set: &ScenarioSet) {
    let mut commands: Vec<(&str, Vec<String>)> = Vec::new();
    for m in set.points.iter().flat_map(|s| &s.methods) {
        if let Some(argv) = m.command_line()
            && !commands.iter().any(|(n, a)| *n == m.name() && *a == argv)
        {
            commands.push((m.name(), argv));
        }
    }
    let mut stderr = std::io::stderr().lock();
    for (name, argv) in commands {
        let shown: Vec<String> = argv.iter().map(|a| format!("{a:?}")).collect();
        let _ = writeln!(
            stderr,
            "note: {}: method '{name}' runs the command [{}] once per trial",
            set.source.display(),
            shown.join(", ")
        );
    }
}

/// Summarizes a whole run (`rig scenario`'s, or the shards `rig merge` joined), writes its report
/// and JUnit XML, and checks its expectations: the tables printed and the exit code.
pub fn report(
    set: &ScenarioSet,
    result: &RunResult,
    out_dir: &Path,
    junit: Option<&Path>,
    start: Instant,
) -> Result<Outcome> {
    let summary = rig::report::summarize(set, result);
    // `build` refuses a run in which no method ever succeeded (report::check_successes).
    // Once, for timings.json and the printed line.
    let timings = rig::report::timings::summarize(set, result);
    let report = rig::report::files::build(set, result, &summary, &timings, out_dir)?;
    let results = expect::check(&set.expectations, &summary);
    let sweep_key = summary.sweep_key.as_deref();
    // The report and its JUnit file are put in place together: a stop leaves both of the
    // previous run or both of this one.
    let mut outputs = output::Outputs::new();
    outputs.add_report(report)?;
    if let Some(junit) = junit {
        let xml = expect::junit(&set.name, &results, sweep_key)?;
        outputs.add(junit, &xml)?;
    }
    outputs.commit()?;
    let seconds = start.elapsed().as_secs_f64();
    let mut text = rig::report::tables(&summary);
    if !results.is_empty() {
        text.push_str(&expect::section(&results, sweep_key));
    }
    text.push_str(&rig::report::timings::line(&timings));
    text.push_str(&rig::report::files::written_line(
        out_dir,
        result,
        set.sweep.is_some(),
        seconds,
    ));
    if let Some(junit) = junit {
        text.push_str(&format!("JUnit XML: {}\n", junit.display()));
    }
    // A failed expectation outranks a method that never succeeded; the note names both.
    let never = rig::report::never_succeeded(&summary);
    let failed = results.iter().filter(|r| !r.passed).count();
    let mut notes = Vec::new();
    if failed > 0 {
        notes.push(failure_note(&results, sweep_key));
    }
    if !never.is_empty() {
        notes.push(format!(
            "{}: in the report as failed, beside the others' results{}",
            never.join("; "),
            match failed {
                0 => format!(" (exit code {EXIT_METHOD_FAILED})"),
                _ => String::new(),
            }
        ));
    }
    let code = match (failed, never.is_empty()) {
        (0, true) => return Ok(Outcome::success(text)),
        (0, false) => EXIT_METHOD_FAILED,
        _ => EXIT_EXPECTATION_FAILED,
    };
    Ok(Outcome {
        text,
        code,
        note: Some(notes.join("\n")),
    })
}

/// `rig scenario FILE --shard K/N`: runs the shard's trials and writes its partial report; a
/// progress bar in a terminal, else a line per tenth of the trials (a batch job's log).
fn run_shard(set: &ScenarioSet, shard: Shard, args: &ScenarioArgs) -> Result<Outcome> {
    let out_dir = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("results")
            .join(format!("{}_shards", set.name))
            .join(format!("shard-{}-of-{}", shard.index, shard.count))
    });
    check_destinations(&out_dir, rig::report::shard::KIND, None, &set.input_files())?;
    let manifest = rig::report::shard::manifest(set, shard)
        .with_context(|| format!("{}: --shard {shard}", set.source.display()))?;
    announce_commands(set);
    let start = Instant::now();
    let (bar, log) = (Bar::default(), Log::default());
    let progress: &dyn Progress = if std::io::stderr().is_terminal() {
        &bar
    } else {
        &log
    };
    let options = RunOptions {
        threads: args.threads,
        progress,
        shard: Some(shard),
    };
    let result = runner::run(set, options)?;
    rig::report::shard::write(set, &result, &manifest, &out_dir)?;
    let next = if shard.count == 1 {
        "make it the report with rig merge DIR [--out REPORT]".to_string()
    } else {
        format!(
            "join the {} shards with rig merge DIR... [--out REPORT]",
            shard.count
        )
    };
    Ok(Outcome::success(format!(
        "{} shard {shard}: {} of {} trials in {:.1} s\nwrote {} (shard.json, outcomes.json, trials.csv, data/): {next}\n",
        set.name,
        manifest.trials.len(),
        manifest.jobs,
        start.elapsed().as_secs_f64(),
        out_dir.display(),
    )))
}

/// The stderr line of a run whose expectations failed: how many, and each failed one named.
fn failure_note(results: &[expect::ExpectationResult], sweep_key: Option<&str>) -> String {
    let failed: Vec<String> = (results.iter().filter(|r| !r.passed))
        .map(|r| {
            format!(
                "expect[{}]: {} (measured {})",
                r.index,
                r.name(sweep_key),
                r.measured_text()
            )
        })
        .collect();
    format!(
        "{} of {} expectations failed (exit code {EXIT_EXPECTATION_FAILED}): {}",
        failed.len(),
        results.len(),
        failed.join("; ")
    )
}

//! `rig scenario`: a scenario run over all its trials, its summary printed
//! ([`rig::report::tables`]), its report directory written ([`rig::report::write`]), its
//! expectations checked ([`rig::report::expect`]) and, with `--junit`, written as JUnit XML.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;

use crate::Outcome;
use crate::args::ScenarioArgs;
use crate::load;
use rig::experiment::runner::{self, RunOptions};
use rig::report::expect::{self, EXIT_EXPECTATION_FAILED};
use rig::report::output;

pub fn run(args: &ScenarioArgs) -> Result<Outcome> {
    let set = load::scenario(&args.file)?;
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&set.name));
    // Refuse destinations that cannot take the outputs before spending the run on them.
    output::check_report_destination(&out_dir)?;
    if let Some(junit) = &args.junit {
        output::check_file_destination(junit)?;
    }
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
    let results = expect::check(&set.expectations, &summary);
    let sweep_key = summary.sweep_key.as_deref();
    if let Some(junit) = &args.junit {
        let xml = expect::junit(&set.name, &results, sweep_key)?;
        output::write_atomic(junit, &xml)?;
    }
    let mut text = rig::report::tables(&summary);
    if !results.is_empty() {
        text.push_str(&expect::section(&results, sweep_key));
    }
    text.push_str(&rig::report::files::written_line(
        &out_dir,
        set.sweep.is_some(),
        rig::report::files::has_nongeometric(&result),
        seconds,
    ));
    if let Some(junit) = &args.junit {
        text.push_str(&format!("JUnit XML: {}\n", junit.display()));
    }
    let failed = results.iter().filter(|r| !r.passed).count();
    if failed == 0 {
        return Ok(Outcome::success(text));
    }
    Ok(Outcome {
        text,
        code: EXIT_EXPECTATION_FAILED,
        note: Some(failure_note(&results, sweep_key)),
    })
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

//! `rig design`: the design study of a scenario ([`study`]), and with `--confirm` a Monte Carlo
//! of the recommended plan; printed and written by [`rig::report::design`].

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};

use crate::args::DesignArgs;
use crate::load;
use rig::check;
use rig::experiment::design::{Recommendation, study};
use rig::experiment::payload_design::{PayloadStudy, StiffnessTarget};
use rig::experiment::runner::{self, RunOptions};
use rig::experiment::scenario::{Method, Scenario, ScenarioSet};
use rig::report::design::{Confirmation, DesignRun};
use rig::report::output::{Destination, ReportDir};
use rig::report::summary::Summary;

/// The samples per joint the study tries.
const SAMPLE_COUNTS: [usize; 10] = [4, 6, 8, 10, 12, 16, 20, 25, 30, 40];

pub fn run(args: &DesignArgs) -> Result<String> {
    let start = Instant::now();
    let set = load::scenario(&args.file)?;
    let s = &set.points[0];
    if args.confirm.is_some() && args.target_mm.is_none() {
        bail!("--confirm needs --target-mm (the plan to confirm) or --select");
    }
    if let Some(t) = args.target_mm
        && !check::within(t, 1e-6, 1e6)
    {
        bail!(
            "--target-mm must be a positive number of mm, at most 1e6 (got {})",
            check::given(t)
        );
    }
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(format!("{}_design", s.name)));
    // Refuse a destination that cannot take the design before studying.
    let outputs = [Destination::Report {
        dir: &dir,
        kind: "design",
    }];
    rig::report::output::check_destinations(&outputs, &set.input_files())?;
    // The payload study's refusals come before the design's work.
    let payloads = payload_study(s, args)?;
    let report = ReportDir::create(&dir, "design")?;
    let fractions: Vec<f64> = (1..=10).map(|i| i as f64 / 10.0).collect();
    let design = study(
        s,
        &fractions,
        &SAMPLE_COUNTS,
        args.target_mm.map(|t| t * 1e-3),
    );
    let confirmation = match (args.confirm, &design.recommendation) {
        (Some(trials), Some(r)) => Some(confirm(&set, r, trials)?),
        _ => None,
    };
    let run = DesignRun {
        set: &set,
        fractions: &fractions,
        design: &design,
        confirmation,
        payloads,
    };
    let files = rig::report::design::write(report, &run)?;
    let seconds = start.elapsed().as_secs_f64();
    Ok(rig::report::design::text(&run) + &rig::report::design::written_line(&dir, &files, seconds))
}

/// The payload study `--payloads` and `--target-se` ask for (none without them).
fn payload_study(s: &Scenario, args: &DesignArgs) -> Result<Option<PayloadStudy>> {
    if args.payloads.is_empty() && args.target_se.is_empty() {
        return Ok(None);
    }
    if !s.methods.iter().any(|m| *m == Method::Compensated) {
        bail!(
            "--payloads and --target-se predict the compensated method's servo stiffness: scenario '{}' does not run it (add \"compensated\" to methods)",
            s.name
        );
    }
    let asked = (args.payloads.iter())
        .map(|set| masses(set))
        .collect::<Result<Vec<_>>>()?;
    let targets = (args.target_se.iter())
        .map(|t| target(t))
        .collect::<Result<Vec<StiffnessTarget>>>()?;
    for (k, t) in targets.iter().enumerate() {
        if targets[..k].iter().any(|u| u.joint == t.joint) {
            bail!(
                "--target-se is given twice for {}: give one target each",
                t.joint
                    .as_ref()
                    .map_or("every loaded joint".to_string(), |j| format!("joint '{j}'"))
            );
        }
    }
    Ok(Some(rig::experiment::payload_design::study(
        s, &asked, &targets,
    )?))
}

/// `--payloads 0,2,5`: masses in kg.
fn masses(text: &str) -> Result<Vec<f64>> {
    (text.split(','))
        .map(|m| {
            check::parse_f64(m.trim()).map_err(|e| {
                anyhow::anyhow!(
                    "--payloads '{}': {e} (give masses in kg, e.g. 0,2,5)",
                    check::escape(text)
                )
            })
        })
        .collect()
}

/// `--target-se 10%` or `--target-se tilt=5%`.
fn target(text: &str) -> Result<StiffnessTarget> {
    let (joint, percent) = match text.split_once('=') {
        Some((j, p)) => (Some(j.trim().to_string()), p),
        None => (None, text),
    };
    let shown = check::escape(text);
    let value = (percent.trim().strip_suffix('%')).ok_or_else(|| {
        anyhow::anyhow!("--target-se '{shown}': give a percentage, e.g. 10% or tilt=5%")
    })?;
    let v = check::parse_f64(value.trim())
        .map_err(|e| anyhow::anyhow!("--target-se '{shown}': {e}"))?;
    if !check::within(v, 1e-6, 100.0) {
        bail!("--target-se '{shown}': the percentage must be more than 0 and at most 100");
    }
    Ok(StiffnessTarget {
        joint,
        relative_se: v / 100.0,
    })
}

/// A Monte Carlo of `trials` trials of the recommended plan, point and refined methods, which
/// both must succeed in some trial.
fn confirm(set: &ScenarioSet, r: &Recommendation, trials: usize) -> Result<Confirmation> {
    let mut point = set.points[0].clone();
    point.plan = r.plan.clone();
    point.trials = trials;
    point.methods = vec![Method::Point.into(), Method::Refined.into()];
    let summary = monte_carlo(set, point)?;
    Ok(Confirmation { trials, summary })
}

/// The summary of a run of `set` with its one point `point` (no sweep), every method of it
/// succeeding in some trial.
pub fn monte_carlo(set: &ScenarioSet, point: Scenario) -> Result<Summary> {
    let mut confirm = set.clone();
    confirm.sweep = None;
    confirm.points = vec![point];
    let options = RunOptions {
        threads: None,
        progress: &crate::progress::Bar::default(),
        shard: None,
    };
    let result = runner::run(&confirm, options)?;
    let summary = rig::report::summarize(&confirm, &result);
    // The recommendation is confirmed only by a run in which every method succeeded.
    rig::report::check_successes(&summary, true)?;
    Ok(summary)
}

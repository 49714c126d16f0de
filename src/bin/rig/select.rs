//! `rig design --select N`: the selection of [`rig::experiment::select`], printed and written by
//! [`rig::report::select`], and with `--confirm` a Monte Carlo of the selected plan.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, bail};

use crate::args::{CriterionArg, DesignArgs, ModelArg};
use rig::check;
use rig::experiment::scenario::ScenarioSet;
use rig::experiment::select::candidates::Source;
use rig::experiment::select::{Criterion, ModelFor, SelectSpec, Selection, select};
use rig::identify::compensated::NamedTerm;
use rig::report::output::{Destination, ReportDir};

pub fn run(args: &DesignArgs) -> Result<String> {
    let start = Instant::now();
    let set = &crate::load::scenario(&args.file)?;
    let s = &set.points[0];
    let Some(n) = args.select else {
        bail!("--select names the number of configurations");
    };
    if let Some(t) = args.target_mm
        && !check::within(t, 1e-6, 1e6)
    {
        bail!(
            "--target-mm must be a positive number of mm, at most 1e6 (got {})",
            check::given(t)
        );
    }
    let source = match (&args.candidates, args.candidates_grid) {
        (Some(file), _) => Source::File(file.clone()),
        (None, Some(per_joint)) => Source::Grid(per_joint),
        (None, None) => Source::Random(args.candidates_random.unwrap_or(1000)),
    };
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(format!("{}_select", s.name)));
    let mut inputs = set.input_files();
    inputs.extend(args.candidates.iter().cloned());
    let outputs = [Destination::Report {
        dir: &dir,
        kind: "selection",
    }];
    rig::report::output::check_destinations(&outputs, &inputs)?;
    let report = ReportDir::create(&dir, "selection")?;
    let spec = SelectSpec {
        n,
        criterion: match args.criterion {
            CriterionArg::Heldout => Criterion::Heldout,
            CriterionArg::D => Criterion::D,
            CriterionArg::A => Criterion::A,
        },
        model: model_for(args, s)?,
        source,
        evaluation: args.evaluation,
        target_m: args.target_mm.map(|t| t * 1e-3),
        compare: true,
    };
    let selection = select(s, &spec)?;
    let mut text = rig::report::select::text(s, &selection);
    if let Some(trials) = args.confirm {
        text += &confirm(set, &selection, trials)?;
    }
    let files = rig::report::select::write(report, s, &selection)?;
    let seconds = start.elapsed().as_secs_f64();
    Ok(text + &rig::report::design::written_line(&dir, &files, seconds))
}

/// The model of `--for` and `--identify`, the named terms' joints of `s`'s robot.
fn model_for(args: &DesignArgs, s: &rig::experiment::scenario::Scenario) -> Result<ModelFor> {
    if args.for_model == ModelArg::Geometric {
        if !args.identify.is_empty() {
            bail!(
                "--identify names terms of the compensated method's model: give --for compensated"
            );
        }
        return Ok(ModelFor::Geometric);
    }
    if args.identify.is_empty() {
        return Ok(ModelFor::Compensated { named: None });
    }
    let mut named = Vec::new();
    for entry in &args.identify {
        let (joint, quantity) = entry.rsplit_once('.').unwrap_or((entry.as_str(), ""));
        let Some(m) = s.robot.movable_index_by_name(joint) else {
            bail!(
                "--identify '{}': '{}' is not a movable joint of the robot ({})",
                check::escape(entry),
                check::escape(joint),
                s.robot.movable_names().join(", ")
            );
        };
        named.push(match quantity {
            "stiffness" => NamedTerm::Stiffness(m),
            "backlash" => NamedTerm::Backlash(m),
            _ => bail!(
                "--identify '{}': give JOINT.stiffness or JOINT.backlash",
                check::escape(entry)
            ),
        });
    }
    Ok(ModelFor::Compensated { named: Some(named) })
}

/// A Monte Carlo of `trials` trials of the selected plan by the scenario's refining methods.
fn confirm(set: &ScenarioSet, selection: &Selection, trials: usize) -> Result<String> {
    let mut point = set.points[0].clone();
    point.plan = selection.plan.clone();
    point.trials = trials;
    point
        .methods
        .retain(|m| m.builtin().is_none_or(|b| b.refines()));
    if point.methods.is_empty() {
        bail!(
            "--confirm: the scenario runs no method that identifies from any configurations (refined, compensated)"
        );
    }
    let summary = crate::design::monte_carlo(set, point)?;
    let p = &summary.points[0];
    let mut out = format!("\nMonte Carlo of the selected plan ({trials} trials):\n");
    for m in &p.methods {
        let rms = m.truth_position_mm.map(|f| f.rms);
        // The compensated method's bound is its extended model's.
        let bound = match m.method.as_str() {
            "compensated" => p.bound_compensated_rms_mm,
            _ => p.bound_rms_mm,
        };
        let ratio = rms.zip(bound).map(|(r, b)| r / b);
        out += &format!(
            "  {:<11} RMS held-out error {} mm against the truth (bound {} mm, ratio {})\n",
            m.method,
            rms.map_or("none".into(), |v| format!("{v:.4}")),
            bound.map_or("none".into(), |v| format!("{v:.4}")),
            ratio.map_or("none".into(), |v| format!("{v:.3}")),
        );
    }
    Ok(out)
}

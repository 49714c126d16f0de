//! The report directory of `rig scenario`: `summary.json` (every figure), `trials.csv` (one row
//! per trial and method), `nongeometric.csv` when the compensated method ran (one row per
//! trial, method and identified stiffness or backlash, against the truth), `data/` (every trial's measurements in the identifier's format), the
//! true and calibrated URDFs of the first trial, and, for a sweep, an SVG plot of each figure.
//!
//! The directory is built beside its destination and renamed into place
//! ([`super::output::ReportDir`]), so a reader never sees half a report. Nothing here depends
//! on timing or thread count: the same run gives the same bytes.

use std::path::Path;

use super::accuracy::{self, ACCURACY_CSV, ACCURACY_SVG};
use super::output::ReportDir;
use super::plots::{SWEEP_PLOTS, sweep_plot};
use super::summary::{Summary, check_successes};
use super::{ReportError, format_err, header, sweep_cell};
use crate::experiment::runner::{MethodOutcome, RunResult, TrialOutcome};
use crate::experiment::scenario::ScenarioSet;

/// Writes the report into `out_dir`, which must be absent, empty or a previous report of the
/// rig (see [`ReportDir`]); it appears whole or not at all ([`build`], then the commit).
pub fn write(
    set: &ScenarioSet,
    run: &RunResult,
    summary: &Summary,
    out_dir: &Path,
) -> Result<(), ReportError> {
    let timings = super::timings::summarize(set, run);
    build(set, run, summary, &timings, out_dir)?.commit()?;
    Ok(())
}

/// Builds the report for `out_dir` beside it, to be committed (with the command's other
/// outputs, a JUnit file: [`super::output::Outputs`]). A run in which no method succeeded in
/// any trial is refused ([`check_successes`]); a method that never did is in the report as
/// failed, with its reasons. A trial that measured nothing has no data file.
pub fn build(
    set: &ScenarioSet,
    run: &RunResult,
    summary: &Summary,
    timings: &super::timings::Timings,
    out_dir: &Path,
) -> Result<ReportDir, ReportError> {
    check_successes(summary, false)?;
    let report = ReportDir::create(out_dir, "scenario")?;
    let json = serde_json::to_string_pretty(summary).map_err(|e| format_err("summary.json")(&e))?;
    report.write("summary.json", (json + "\n").as_bytes())?;
    write_rows(&report, set, run)?;
    report.write(super::timings::TIMINGS_CSV, &super::timings::csv(set, run)?)?;
    report.write(
        super::timings::TIMINGS_JSON,
        &super::timings::json(timings)?,
    )?;
    write_outputs(&report, set, run)?;
    if let Some(t) = run.trials.first() {
        write_robots(&report, set, t)?;
    }
    if set.points.iter().any(|s| s.accuracy.is_some()) {
        report.write(ACCURACY_CSV, &accuracy::csv(set, run)?)?;
        if let Some(p) = summary.points.first() {
            report.write(
                ACCURACY_SVG,
                accuracy::plot(&summary.scenario, p)?.as_bytes(),
            )?;
        }
    }
    if let Some((key, _)) = &set.sweep {
        for (file, caption, value) in SWEEP_PLOTS {
            let svg = sweep_plot(summary, key, caption, value)?;
            report.write(&format!("{file}.svg"), svg.as_bytes())?;
        }
    }
    Ok(report)
}

/// The per-trial files of `run`: `trials.csv`, `nongeometric.csv` (when the compensated method
/// ran) and `data/` (a shard report has them too).
pub(crate) fn write_rows(
    report: &ReportDir,
    set: &ScenarioSet,
    run: &RunResult,
) -> Result<(), ReportError> {
    report.write(TRIALS_CSV, &trials_csv(set, run)?)?;
    if has_nongeometric(run) {
        report.write(NONGEOMETRIC_CSV, &nongeometric_csv(set, run)?)?;
    }
    write_data(report, set, run)
}

/// The name of trial `t`'s file in a per-trial folder: `trialNNN`, or `pointPP_trialNNN` in a
/// sweep.
fn trial_file(set: &ScenarioSet, t: &TrialOutcome) -> String {
    match &set.sweep {
        Some(_) => format!("point{:02}_trial{:03}", t.point, t.trial),
        None => format!("trial{:03}", t.trial),
    }
}

/// The output of every command run with `keep_output`: `outputs/<method>/<trial>.stdout.txt`
/// and `.stderr.txt` (method names are letters, digits, `-` and `_`).
fn write_outputs(
    report: &ReportDir,
    set: &ScenarioSet,
    run: &RunResult,
) -> Result<(), ReportError> {
    for t in &run.trials {
        for m in &t.methods {
            let Some(output) = &m.output else { continue };
            let stem = format!("outputs/{}/{}", m.method.name(), trial_file(set, t));
            report.write(&format!("{stem}.stdout.txt"), output.stdout.as_bytes())?;
            report.write(&format!("{stem}.stderr.txt"), output.stderr.as_bytes())?;
        }
    }
    Ok(())
}

/// The measurements of every trial, re-identifiable with `rig identify`.
fn write_data(report: &ReportDir, set: &ScenarioSet, run: &RunResult) -> Result<(), ReportError> {
    for t in run.trials.iter().filter(|t| !t.data.samples.is_empty()) {
        let robot = &set.points[t.point].robot;
        let name = format!("data/{}.csv", trial_file(set, t));
        let mut bytes = Vec::new();
        let format = crate::measure::measurement::FileFormat {
            couplings: set.points[t.point].couplings.clone(),
            ..Default::default()
        };
        t.data
            .write_csv_as(&mut bytes, robot, &format)
            .map_err(|e| format_err(&name)(&e))?;
        report.write(&name, &bytes)?;
    }
    Ok(())
}

/// The true robot of trial `t` (in the measurement frame) and the robot each method
/// calibrated from it.
fn write_robots(
    report: &ReportDir,
    set: &ScenarioSet,
    t: &TrialOutcome,
) -> Result<(), ReportError> {
    let s = &set.points[t.point];
    let truth = t
        .truth
        .in_measurement_frame(&t.world_from_root)
        .map_err(|e| format_err("truth.urdf")(&e))?;
    let text = crate::model::urdf::to_string(&truth).map_err(|e| format_err("truth.urdf")(&e))?;
    report.write("truth.urdf", text.as_bytes())?;
    // The nominal robot with the scenario's targets: the URDF `rig identify` reads data/ with.
    let text =
        crate::model::urdf::to_string(&s.robot).map_err(|e| format_err("nominal.urdf")(&e))?;
    report.write("nominal.urdf", text.as_bytes())?;
    for m in &t.methods {
        if let Ok(score) = &m.result {
            let file = format!("calibrated_{}.urdf", m.method.name());
            let text = score
                .model
                .to_robot(&s.robot)
                .map_err(|e| format_err(&file)(&e))
                .and_then(|r| {
                    crate::model::urdf::to_string(&r).map_err(|e| format_err(&file)(&e))
                })?;
            report.write(&file, text.as_bytes())?;
        }
    }
    Ok(())
}

/// Formats a number for a report file, refusing a non-finite one (a report holds only finite
/// numbers).
fn finite_cell(file: &str, what: &str, v: f64) -> Result<String, ReportError> {
    if v.is_finite() {
        Ok(v.to_string())
    } else {
        Err(ReportError::Format {
            file: file.to_string(),
            message: format!("{what} is not finite ({v})"),
        })
    }
}

const TRIALS_CSV: &str = "trials.csv";

/// `trials.csv`: one row per trial and method.
fn trials_csv(set: &ScenarioSet, run: &RunResult) -> Result<Vec<u8>, ReportError> {
    let e = format_err(TRIALS_CSV);
    let mut csv = csv::Writer::from_writer(Vec::new());
    let header = header(
        set,
        &[
            "trial",
            "method",
            "status",
            "true_mean_mm",
            "true_rms_mm",
            "true_max_mm",
            "meas_mean_mm",
            "meas_rms_mm",
            "meas_max_mm",
            "last_axis_deg",
            "views_measured",
            "views_commanded",
        ],
    );
    csv.write_record(&header).map_err(|x| e(&x))?;
    for t in &run.trials {
        for m in &t.methods {
            let mut row = sweep_cell(set, t);
            row.push(t.trial.to_string());
            row.push(m.method.name().to_string());
            row.extend(method_cells(m)?);
            row.push(t.views_measured.to_string());
            row.push(t.views_commanded.to_string());
            csv.write_record(&row).map_err(|x| e(&x))?;
        }
    }
    csv.into_inner().map_err(|x| e(&x))
}

const NONGEOMETRIC_CSV: &str = "nongeometric.csv";

/// Whether some method identified non-geometric parameters in some trial (the compensated
/// method ran): then the report has `nongeometric.csv`.
pub fn has_nongeometric(run: &RunResult) -> bool {
    run.trials.iter().any(|t| {
        t.methods
            .iter()
            .any(|m| m.result.as_ref().is_ok_and(|s| !s.nongeometric.is_empty()))
    })
}

/// `nongeometric.csv`: one row per trial, method and non-geometric quantity, identified
/// against the truth, in the unit the row names (backlash in deg or mm, stiffness in N·m/rad
/// or N/m).
fn nongeometric_csv(set: &ScenarioSet, run: &RunResult) -> Result<Vec<u8>, ReportError> {
    let e = format_err(NONGEOMETRIC_CSV);
    let mut csv = csv::Writer::from_writer(Vec::new());
    let header = header(
        set,
        &[
            "trial",
            "method",
            "joint_or_link",
            "quantity",
            "unit",
            "true",
            "identified",
            "standard_error",
            "relative_error",
            "not_identifiable_because",
        ],
    );
    csv.write_record(&header).map_err(|x| e(&x))?;
    for t in &run.trials {
        for m in &t.methods {
            let Ok(score) = &m.result else { continue };
            for q in &score.nongeometric {
                let (scale, unit) = super::tables::shown_unit(q.unit());
                let cell = |what: &str, v: Option<f64>| {
                    v.map_or(Ok(String::new()), |v| {
                        finite_cell(NONGEOMETRIC_CSV, what, v * scale)
                    })
                };
                let mut row = sweep_cell(set, t);
                row.extend([
                    t.trial.to_string(),
                    m.method.name().to_string(),
                    q.name.clone(),
                    q.quantity.clone(),
                    unit.to_string(),
                    // A link the truth keeps rigid.
                    q.truth.map_or(Ok("rigid".to_string()), |v| {
                        finite_cell(NONGEOMETRIC_CSV, "a true value", v * scale)
                    })?,
                    cell("an identified value", q.identified)?,
                    cell("a standard error", q.standard_error)?,
                    q.relative_error.map_or(Ok(String::new()), |v| {
                        finite_cell(NONGEOMETRIC_CSV, "a relative error", v)
                    })?,
                    q.reason.clone().unwrap_or_default(),
                ]);
                csv.write_record(&row).map_err(|x| e(&x))?;
            }
        }
    }
    csv.into_inner().map_err(|x| e(&x))
}

/// The status and figures of one method in one trial (8 cells; empty figures when it failed).
fn method_cells(m: &MethodOutcome) -> Result<Vec<String>, ReportError> {
    let mm = |what: &str, v: f64| finite_cell(TRIALS_CSV, what, v * 1e3);
    let s = match &m.result {
        Ok(s) => s,
        Err(reason) => {
            let mut row = vec![format!("failed: {reason}")];
            row.extend(std::iter::repeat_n(String::new(), 7));
            return Ok(row);
        }
    };
    let mut row = vec!["ok".to_string()];
    let p = &s.truth.position;
    for v in [p.mean_m, p.rms_m, p.max_m] {
        row.push(mm("the held-out error against the truth", v)?);
    }
    match &s.test {
        Some(ts) => {
            let p = &ts.position;
            for v in [p.mean_m, p.rms_m, p.max_m] {
                row.push(mm("the held-out error against the test points", v)?);
            }
        }
        None => row.extend(["", "", ""].map(String::from)),
    }
    let axes = &s.truth.last_axes;
    let mean =
        axes.iter().map(|a| a.angle_rad.to_degrees()).sum::<f64>() / axes.len().max(1) as f64;
    row.push(finite_cell(TRIALS_CSV, "the last-axis error", mean)?);
    Ok(row)
}

/// The line naming the report directory of `rig scenario` and its files (with plots for a
/// sweep), and the time taken.
pub fn written_line(dir: &Path, run: &RunResult, swept: bool, seconds: f64) -> String {
    let outputs = (run.trials.iter()).any(|t| t.methods.iter().any(|m| m.output.is_some()));
    format!(
        "\nwrote {} (summary.json, trials.csv, {}timings.csv, timings.json, data/, {}nominal.urdf, truth.urdf, calibrated_*.urdf{}) in {seconds:.1} s\n",
        dir.display(),
        if has_nongeometric(run) {
            "nongeometric.csv, "
        } else {
            ""
        },
        if outputs { "outputs/, " } else { "" },
        if swept { ", *.svg" } else { "" },
    )
}

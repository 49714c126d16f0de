//! Reports of a scenario run: the summary (per sweep point and method), the printed tables, and
//! the output directory: `summary.json` (every figure), `trials.csv` (one row per trial and
//! method), `data/` (every trial's measurements in the identifier's format), the true and
//! calibrated URDFs of the first trial, and SVG plots of each figure against a sweep's values.
//!
//! The directory is built beside its destination and renamed into place, so a reader never sees
//! half a report. Nothing here depends on timing or thread count: the same run gives the same
//! bytes.

pub mod output;

use std::fmt::Write as _;
use std::path::Path;

use plotters::prelude::*;
use serde::Serialize;

use crate::experiment::runner::RunResult;
use crate::experiment::scenario::ScenarioSet;

/// Mean, RMS and max of a figure, in the unit its key names.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Figure {
    /// Mean over trials of each trial's mean.
    pub mean: f64,
    /// Root of the mean over trials of each trial's mean square.
    pub rms: f64,
    /// Largest single value.
    pub max: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointSummary {
    pub joint: String,
    /// Mean over trials of the axis direction error, degrees.
    pub direction_deg: f64,
    /// Mean over trials of the axis location error, mm (revolute joints).
    pub location_mm: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EndAxis {
    pub end: String,
    pub joint: String,
    /// Mean over trials of the last axis's orientation error, degrees.
    pub error_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodSummary {
    pub method: String,
    pub trials_ok: usize,
    /// Why the other trials failed (reason, count).
    pub failures: Vec<(String, usize)>,
    /// Held-out position error against the true geometric points, mm.
    pub truth_position_mm: Option<Figure>,
    /// Held-out position error against the measured test points, mm.
    pub test_position_mm: Option<Figure>,
    /// Last-axis orientation error, mean over ends and trials, degrees.
    pub last_axis_deg: Option<f64>,
    pub last_axes: Vec<EndAxis>,
    pub joints: Vec<JointSummary>,
    /// The RMS held-out error against the truth over the Cramér–Rao bound (1: efficient).
    pub rms_over_bound: Option<f64>,
    /// Refined method: trials whose residuals exceed what the stated noise explains, and the
    /// mean χ²/dof.
    pub model_mismatch_trials: Option<usize>,
    pub mean_chi2_per_dof: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointSummary {
    /// The swept key's value at this point.
    pub value: Option<f64>,
    pub trials: usize,
    pub views_measured: usize,
    pub views_commanded: usize,
    /// The Cramér–Rao bound on the RMS held-out position error, mm (root mean square over
    /// trials), when the measurements carry covariances.
    pub bound_rms_mm: Option<f64>,
    pub methods: Vec<MethodSummary>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub description: Option<String>,
    pub robot: String,
    pub seed: u64,
    pub sweep_key: Option<String>,
    pub points: Vec<PointSummary>,
}

fn figure(per_trial: &[(f64, f64, f64)]) -> Option<Figure> {
    if per_trial.is_empty() {
        return None;
    }
    let n = per_trial.len() as f64;
    Some(Figure {
        mean: per_trial.iter().map(|t| t.0).sum::<f64>() / n,
        rms: (per_trial.iter().map(|t| t.1 * t.1).sum::<f64>() / n).sqrt(),
        max: per_trial.iter().map(|t| t.2).fold(0.0, f64::max),
    })
}

/// Aggregates a run.
pub fn summarize(set: &ScenarioSet, run: &RunResult) -> Summary {
    let mut points = Vec::new();
    for (p, s) in set.points.iter().enumerate() {
        let trials: Vec<_> = run.trials.iter().filter(|t| t.point == p).collect();
        let bounds: Vec<f64> = trials.iter().filter_map(|t| t.bound_rms_m).collect();
        let bound_rms_mm = (bounds.len() == trials.len() && !bounds.is_empty()).then(|| {
            (bounds.iter().map(|b| b * b).sum::<f64>() / bounds.len() as f64).sqrt() * 1e3
        });
        let mut methods = Vec::new();
        for (mi, method) in s.methods.iter().enumerate() {
            let mut failures: Vec<(String, usize)> = Vec::new();
            let mut truth = Vec::new();
            let mut test = Vec::new();
            let mut joints: Vec<(String, f64, Option<f64>)> = Vec::new();
            let mut axes: Vec<(String, String, f64)> = Vec::new();
            let mut ok = 0;
            let mut mismatch = 0;
            let mut chi2 = Vec::new();
            for t in &trials {
                match &t.methods[mi].result {
                    Err(reason) => {
                        match failures.iter_mut().find(|(r, _)| *r == reason.to_string()) {
                            Some((_, n)) => *n += 1,
                            None => failures.push((reason.to_string(), 1)),
                        }
                    }
                    Ok(score) => {
                        ok += 1;
                        if let Some(r) = &score.refine {
                            mismatch += usize::from(r.model_mismatch);
                            if r.dof > 0 {
                                chi2.push(r.chi2 / r.dof as f64);
                            }
                        }
                        let mm = |v: f64| v * 1e3;
                        let tp = &score.truth.position;
                        truth.push((mm(tp.mean_m), mm(tp.rms_m), mm(tp.max_m)));
                        if let Some(ts) = &score.test {
                            let p = &ts.position;
                            test.push((mm(p.mean_m), mm(p.rms_m), mm(p.max_m)));
                        }
                        if joints.is_empty() {
                            joints = score
                                .truth
                                .joints
                                .iter()
                                .map(|j| (j.joint.clone(), 0.0, j.location_m.map(|_| 0.0)))
                                .collect();
                            axes = score
                                .truth
                                .last_axes
                                .iter()
                                .map(|a| (a.end.clone(), a.joint.clone(), 0.0))
                                .collect();
                        }
                        for (acc, j) in joints.iter_mut().zip(&score.truth.joints) {
                            acc.1 += j.direction_rad.to_degrees();
                            if let (Some(a), Some(l)) = (acc.2.as_mut(), j.location_m) {
                                *a += l * 1e3;
                            }
                        }
                        for (acc, a) in axes.iter_mut().zip(&score.truth.last_axes) {
                            acc.2 += a.angle_rad.to_degrees();
                        }
                    }
                }
            }
            let n = ok.max(1) as f64;
            let truth_figure = figure(&truth);
            let is_refined = *method == crate::experiment::scenario::Method::Refined;
            let last_axes: Vec<EndAxis> = axes
                .into_iter()
                .map(|(end, joint, sum)| EndAxis {
                    end,
                    joint,
                    error_deg: sum / n,
                })
                .collect();
            methods.push(MethodSummary {
                method: method.name().to_string(),
                trials_ok: ok,
                failures,
                truth_position_mm: truth_figure,
                rms_over_bound: match (truth_figure, bound_rms_mm) {
                    (Some(f), Some(b)) if b > 0.0 => Some(f.rms / b),
                    _ => None,
                },
                model_mismatch_trials: is_refined.then_some(mismatch),
                mean_chi2_per_dof: (is_refined && !chi2.is_empty())
                    .then(|| chi2.iter().sum::<f64>() / chi2.len() as f64),
                test_position_mm: figure(&test),
                last_axis_deg: (!last_axes.is_empty()).then(|| {
                    last_axes.iter().map(|a| a.error_deg).sum::<f64>() / last_axes.len() as f64
                }),
                last_axes,
                joints: joints
                    .into_iter()
                    .map(|(joint, d, l)| JointSummary {
                        joint,
                        direction_deg: d / n,
                        location_mm: l.map(|v| v / n),
                    })
                    .collect(),
            });
        }
        points.push(PointSummary {
            value: set.sweep.as_ref().map(|(_, v)| v[p]),
            trials: trials.len(),
            views_measured: trials.iter().map(|t| t.views_measured).sum(),
            views_commanded: trials.iter().map(|t| t.views_commanded).sum(),
            bound_rms_mm,
            methods,
        });
    }
    let first = &set.points[0];
    Summary {
        scenario: set.name.clone(),
        description: first.description.clone(),
        robot: first.robot.name().to_string(),
        seed: first.seed,
        sweep_key: set.sweep.as_ref().map(|(k, _)| k.clone()),
        points,
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".to_string(), |v| format!("{v:.digits$}"))
}

/// The summary tables printed on stdout.
pub fn tables(summary: &Summary) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "scenario '{}' (robot '{}', seed {})",
        summary.scenario, summary.robot, summary.seed
    );
    if let Some(d) = &summary.description {
        let _ = writeln!(out, "{d}");
    }
    let _ = writeln!(
        out,
        "\nheld-out position error (mm) against the true points and against the measured test points; last-axis orientation error (deg)"
    );
    let value_col = summary.sweep_key.clone().unwrap_or_default();
    let _ = writeln!(
        out,
        "{:>14} {:<8} {:>6}  {:>9} {:>9} {:>9}  {:>9} {:>9} {:>9}  {:>9}  {:>11}",
        value_col,
        "method",
        "ok",
        "true mean",
        "RMS",
        "max",
        "meas mean",
        "RMS",
        "max",
        "axis deg",
        "views"
    );
    for p in &summary.points {
        for m in &p.methods {
            let t = m.truth_position_mm;
            let s = m.test_position_mm;
            let _ = writeln!(
                out,
                "{:>14} {:<10} {:>6}  {:>9} {:>9} {:>9}  {:>9} {:>9} {:>9}  {:>9}  {:>9}  {:>11}",
                p.value.map_or(String::new(), |v| format!("{v}")),
                m.method,
                format!("{}/{}", m.trials_ok, p.trials),
                opt(t.map(|f| f.mean), 4),
                opt(t.map(|f| f.rms), 4),
                opt(t.map(|f| f.max), 4),
                opt(s.map(|f| f.mean), 4),
                opt(s.map(|f| f.rms), 4),
                opt(s.map(|f| f.max), 4),
                opt(m.last_axis_deg, 4),
                opt(m.rms_over_bound, 3),
                format!("{}/{}", p.views_measured, p.views_commanded)
            );
            if let (Some(n), Some(c)) = (m.model_mismatch_trials, m.mean_chi2_per_dof) {
                let _ = writeln!(
                    out,
                    "{:>14} {:<10} χ²/dof {c:.2} on average; {n} of {} trials have residuals beyond what the stated noise explains{}",
                    "",
                    "",
                    m.trials_ok,
                    if n > 0 {
                        " (non-geometric error, or noise underestimated)"
                    } else {
                        ""
                    }
                );
            }
            for (reason, n, alike) in group_reasons(&m.failures) {
                let alike = if alike > 1 {
                    format!(" (and {} more alike but for their numbers)", alike - 1)
                } else {
                    String::new()
                };
                let _ = writeln!(
                    out,
                    "{:>14} {:<10} {n} trial(s) failed: {reason}{alike}",
                    "", ""
                );
            }
        }
    }
    if summary.points.iter().any(|p| p.bound_rms_mm.is_some()) {
        let _ = writeln!(
            out,
            "\nCramér–Rao bound on the RMS held-out position error (mm):"
        );
        for p in &summary.points {
            let _ = writeln!(
                out,
                "{:>14} {}",
                p.value.map_or(String::new(), |v| format!("{v}")),
                opt(p.bound_rms_mm, 4)
            );
        }
    }
    // Per-joint errors: the only point, or the last one of a sweep.
    if let Some(p) = summary.points.last() {
        let at = p
            .value
            .map_or(String::new(), |v| format!(" at {} = {v}", value_col));
        let _ = writeln!(
            out,
            "\nper-joint axis errors against the truth{at} (mean over trials)"
        );
        for m in &p.methods {
            let _ = writeln!(out, "  {}:", m.method);
            let _ = writeln!(
                out,
                "    {:<14} {:>16} {:>16}",
                "joint", "direction (deg)", "location (mm)"
            );
            for j in &m.joints {
                let _ = writeln!(
                    out,
                    "    {:<14} {:>16.5} {:>16}",
                    j.joint,
                    j.direction_deg,
                    opt(j.location_mm, 4)
                );
            }
            for a in &m.last_axes {
                let _ = writeln!(
                    out,
                    "    last axis of {} ({}): {:.5} deg",
                    a.end, a.joint, a.error_deg
                );
            }
        }
    }
    out
}

/// Picks one figure of a method's summary, for a plot.
type PickFigure = fn(&MethodSummary) -> Option<f64>;

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Output(#[from] crate::report::output::OutputError),
    #[error("cannot write {file}: {message}")]
    Format { file: String, message: String },
    #[error("{0}")]
    NoSuccess(String),
}

/// Failure reasons grouped by what they say, numbers aside (trials that fail alike differ in
/// their figures): per group, the first reason, the trials, and how many distinct texts it
/// holds; most trials first.
pub fn group_reasons(reasons: &[(String, usize)]) -> Vec<(String, usize, usize)> {
    let class = |r: &str| -> String {
        let mut c = String::with_capacity(r.len());
        let mut in_number = false;
        for ch in r.chars() {
            let numeric = ch.is_ascii_digit() || (in_number && matches!(ch, '.' | 'e' | '-'));
            if numeric {
                if !in_number {
                    c.push('#');
                }
            } else {
                c.push(ch);
            }
            in_number = numeric;
        }
        c
    };
    let mut groups: Vec<(String, String, usize, usize)> = Vec::new();
    for (r, n) in reasons {
        let k = class(r);
        match groups.iter_mut().find(|g| g.0 == k) {
            Some(g) => {
                g.2 += n;
                g.3 += 1;
            }
            None => groups.push((k, r.clone(), *n, 1)),
        }
    }
    groups.sort_by_key(|g| std::cmp::Reverse(g.2));
    groups.into_iter().map(|(_, r, n, a)| (r, n, a)).collect()
}

/// Refuses a run in which some method succeeded in no trial (at any sweep point): its figures
/// would be empty, so the run says nothing about it. The message gives each such method's
/// reasons with their counts.
pub fn check_successes(summary: &Summary) -> Result<(), ReportError> {
    let Some(first) = summary.points.first() else {
        return Ok(());
    };
    let mut lines = Vec::new();
    for (mi, m) in first.methods.iter().enumerate() {
        let ok: usize = summary.points.iter().map(|p| p.methods[mi].trials_ok).sum();
        if ok > 0 {
            continue;
        }
        let mut reasons: Vec<(String, usize)> = Vec::new();
        for p in &summary.points {
            for (r, n) in &p.methods[mi].failures {
                match reasons.iter_mut().find(|(x, _)| x == r) {
                    Some((_, c)) => *c += n,
                    None => reasons.push((r.clone(), *n)),
                }
            }
        }
        let total: usize = reasons.iter().map(|(_, n)| n).sum();
        let groups = group_reasons(&reasons);
        const SHOWN: usize = 3;
        let mut listed: Vec<String> = groups
            .iter()
            .take(SHOWN)
            .map(|(r, n, alike)| {
                let alike = if *alike > 1 { ", or alike" } else { "" };
                format!("{n} of {total}: {r}{alike}")
            })
            .collect();
        if groups.len() > SHOWN {
            let rest: usize = groups[SHOWN..].iter().map(|(_, n, _)| n).sum();
            listed.push(format!(
                "{rest} more for {} other reasons",
                groups.len() - SHOWN
            ));
        }
        lines.push(format!(
            "method '{}' succeeded in no trial ({})",
            m.method,
            listed.join("; ")
        ));
    }
    if lines.is_empty() {
        Ok(())
    } else {
        Err(ReportError::NoSuccess(format!(
            "scenario '{}': {}; no report written",
            summary.scenario,
            lines.join("; ")
        )))
    }
}

fn format_err(file: &str) -> impl Fn(&dyn std::fmt::Display) -> ReportError + '_ {
    move |e| ReportError::Format {
        file: file.to_string(),
        message: e.to_string(),
    }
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

/// Writes the report into `out_dir`, which must be absent, empty or a previous report of the
/// rig (see [`crate::report::output::ReportDir`]); it appears whole or not at all. A run in which some
/// method succeeded in no trial is refused ([`check_successes`]); a trial that measured nothing
/// has no data file.
pub fn write(
    set: &ScenarioSet,
    run: &RunResult,
    summary: &Summary,
    out_dir: &Path,
) -> Result<(), ReportError> {
    check_successes(summary)?;
    let report = crate::report::output::ReportDir::create(out_dir, "scenario")?;
    let json = serde_json::to_string_pretty(summary).map_err(|e| format_err("summary.json")(&e))?;
    report.write("summary.json", (json + "\n").as_bytes())?;
    report.write("trials.csv", &trials_csv(set, run)?)?;
    // Measurements of every trial, re-identifiable with `rig identify`.
    for t in run.trials.iter().filter(|t| !t.data.samples.is_empty()) {
        let robot = &set.points[t.point].robot;
        let name = match &set.sweep {
            Some(_) => format!("data/point{:02}_trial{:03}.csv", t.point, t.trial),
            None => format!("data/trial{:03}.csv", t.trial),
        };
        let mut bytes = Vec::new();
        t.data
            .write_csv(&mut bytes, robot)
            .map_err(|e| format_err(&name)(&e))?;
        report.write(&name, &bytes)?;
    }
    // The first trial's true and calibrated robots.
    if let Some(t) = run.trials.first() {
        let s = &set.points[t.point];
        let truth = t
            .truth
            .in_measurement_frame(&t.world_from_root)
            .map_err(|e| format_err("truth.urdf")(&e))?;
        let text =
            crate::model::urdf::to_string(&truth).map_err(|e| format_err("truth.urdf")(&e))?;
        report.write("truth.urdf", text.as_bytes())?;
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
    }
    if let Some((key, _)) = &set.sweep {
        let plots: [(&str, &str, PickFigure); 3] = [
            (
                "truth_position_mm",
                "held-out position error against the truth (mm)",
                |m| m.truth_position_mm.map(|f| f.mean),
            ),
            (
                "test_position_mm",
                "held-out position error against the measured points (mm)",
                |m| m.test_position_mm.map(|f| f.mean),
            ),
            ("last_axis_deg", "last-axis orientation error (deg)", |m| {
                m.last_axis_deg
            }),
        ];
        for (file, caption, value) in plots {
            let svg = plot(summary, key, caption, value)?;
            report.write(&format!("{file}.svg"), svg.as_bytes())?;
        }
    }
    report.commit()?;
    Ok(())
}

/// `trials.csv`: one row per trial and method.
fn trials_csv(set: &ScenarioSet, run: &RunResult) -> Result<Vec<u8>, ReportError> {
    const FILE: &str = "trials.csv";
    let e = format_err(FILE);
    let mut csv = csv::Writer::from_writer(Vec::new());
    let mut header = Vec::new();
    if let Some((k, _)) = &set.sweep {
        header.push(k.clone());
    }
    header.extend(
        [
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
        ]
        .map(String::from),
    );
    csv.write_record(&header).map_err(|x| e(&x))?;
    let mm = |what: &str, v: f64| finite_cell(FILE, what, v * 1e3);
    for t in &run.trials {
        for m in &t.methods {
            let mut row = Vec::new();
            if let Some((_, values)) = &set.sweep {
                row.push(values[t.point].to_string());
            }
            row.push(t.trial.to_string());
            row.push(m.method.name().to_string());
            match &m.result {
                Ok(s) => {
                    row.push("ok".into());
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
                    let mean = axes.iter().map(|a| a.angle_rad.to_degrees()).sum::<f64>()
                        / axes.len().max(1) as f64;
                    row.push(finite_cell(FILE, "the last-axis error", mean)?);
                }
                Err(reason) => {
                    row.push(format!("failed: {reason}"));
                    row.extend(std::iter::repeat_n(String::new(), 7));
                }
            }
            row.push(t.views_measured.to_string());
            row.push(t.views_commanded.to_string());
            csv.write_record(&row).map_err(|x| e(&x))?;
        }
    }
    csv.into_inner().map_err(|x| e(&x))
}

const COLOURS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// One SVG: a figure against the swept value, a line per method.
fn plot(
    summary: &Summary,
    key: &str,
    caption: &str,
    value: impl Fn(&MethodSummary) -> Option<f64>,
) -> Result<String, ReportError> {
    let methods: Vec<String> = summary.points[0]
        .methods
        .iter()
        .map(|m| m.method.clone())
        .collect();
    let series: Vec<(String, Vec<(f64, f64)>)> = methods
        .iter()
        .enumerate()
        .map(|(mi, name)| {
            (
                name.clone(),
                summary
                    .points
                    .iter()
                    .filter_map(|p| Some((p.value?, value(&p.methods[mi])?)))
                    .collect(),
            )
        })
        .collect();
    plot_series(
        &format!("{}: {caption}", summary.scenario),
        key,
        caption,
        &series,
    )
}

/// An SVG line plot of named series of (x, y) points, as SVG text (empty when there is no
/// point to plot).
pub fn plot_series(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<String, ReportError> {
    let xs: Vec<f64> = series.iter().flat_map(|s| &s.1).map(|p| p.0).collect();
    let ys: Vec<f64> = series.iter().flat_map(|s| &s.1).map(|p| p.1).collect();
    if xs.is_empty() {
        return Ok(String::new());
    }
    let (x0, x1) = (
        xs.iter().copied().fold(f64::INFINITY, f64::min),
        xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    let y1 = ys.iter().copied().fold(0.0, f64::max);
    let (x0, x1) = if x1 > x0 {
        (x0, x1)
    } else {
        (x0 - 1.0, x1 + 1.0)
    };
    let y1 = if y1 > 0.0 { y1 * 1.1 } else { 1.0 };
    let mut svg = String::new();
    let root = SVGBackend::with_string(&mut svg, (720, 480)).into_drawing_area();
    let e = format_err(title);
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, 0.0..y1)
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()
        .map_err(|x| e(&x))?;
    for (i, (name, pts)) in series.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        chart
            .draw_series(
                pts.iter()
                    .map(|&(x, y)| Circle::new((x, y), 3, colour.filled())),
            )
            .map_err(|x| e(&x))?;
    }
    // The legend goes in the upper corner the curves leave empty.
    let rising = series
        .iter()
        .map(|s| &s.1)
        .filter(|p| p.len() > 1)
        .any(|p| p[p.len() - 1].1 > p[0].1);
    chart
        .configure_series_labels()
        .position(if rising {
            SeriesLabelPosition::UpperLeft
        } else {
            SeriesLabelPosition::UpperRight
        })
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))?;
    drop(chart);
    drop(root);
    Ok(svg)
}

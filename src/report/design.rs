//! What `rig design` prints and writes, from a [`DesignRun`]: the bound against each joint's
//! range and against the samples per joint, the recommended plan and its Monte Carlo; and the
//! design directory: `bound_vs_range.svg`, `bound_vs_samples.svg`, with a recommendation the
//! plan as joint configurations a robot can run (`plan.csv`) and as the scenario's `[plan]`
//! table (`plan.toml`), and `design.json` (every figure).
//!
//! Bounds are printed in mm; joint ranges in the joint's display unit (deg or mm).

use std::fmt::Write as _;
use std::path::Path;

use super::output::ReportDir;
use super::plots::plot_series;
use super::summary::Summary;
use super::tables::shown_unit;
use super::{ReportError, format_err, opt_4};
use crate::experiment::design::{Design, Prediction, QuantityBound, Recommendation};
use crate::experiment::plan::{Approach, Command};
use crate::experiment::scenario::{Scenario, ScenarioSet};
use crate::score::quantity_unit;

/// A design study of a scenario set's first point, and the Monte Carlo of its recommended plan
/// when one was asked for.
#[derive(Debug, Clone)]
pub struct DesignRun<'a> {
    pub set: &'a ScenarioSet,
    /// The fractions of each joint's limits the study swept.
    pub fractions: &'a [f64],
    pub design: &'a Design,
    pub confirmation: Option<Confirmation>,
    /// `--payloads`, `--target-se`: the payload study.
    pub payloads: Option<crate::experiment::payload_design::PayloadStudy>,
}

/// The Monte Carlo of a recommended plan.
#[derive(Debug, Clone)]
pub struct Confirmation {
    pub trials: usize,
    pub summary: Summary,
}

impl DesignRun<'_> {
    fn scenario(&self) -> &Scenario {
        &self.set.points[0]
    }
}

/// A prediction as printed: the bound in mm (then the compensated method's, after a slash,
/// when the scenario runs it), bracketed when plates are lost.
fn mm(p: &Prediction) -> String {
    let bound = match p.compensated_rms_m {
        Some(c) => p
            .bound_rms_m
            .map(|b| format!("{:.4}/{:.4}", b * 1e3, c * 1e3)),
        None => p.bound_rms_m.map(|b| format!("{:.4}", b * 1e3)),
    };
    match (bound, p.all_visible) {
        (Some(b), true) => b,
        (Some(b), false) => format!("({b}) plates lost"),
        (None, _) => "not identifiable".to_string(),
    }
}

/// What a plan's compensated bound tells of each non-geometric quantity: its true value, the
/// smallest standard error an identification can reach, relative to the value; or why the
/// compensated method would leave it out.
fn nongeometric_table(title: &str, rows: &[QuantityBound]) -> String {
    if rows.is_empty() {
        return String::new();
    }
    let mut out = format!(
        "
{title}
"
    );
    let _ = writeln!(
        out,
        "    {:<24} {:<10} {:>12} {:>12} {:>10}",
        "joint or link", "quantity", "true", "bound (SE)", "relative"
    );
    let mut reasons = Vec::new();
    for q in rows {
        let (scale, unit) = shown_unit(quantity_unit(&q.quantity, q.motion));
        let show = |v: Option<f64>, missing: &str| {
            v.map_or(missing.to_string(), |v| format!("{:.4}", v * scale))
        };
        let _ = writeln!(
            out,
            "    {:<24} {:<10} {:>12} {:>12} {:>10} {unit}",
            q.name,
            q.quantity,
            show(q.truth, "rigid"),
            show(q.standard_error, "-"),
            q.relative_standard_error
                .map_or("-".to_string(), |e| format!("{:.1} %", 100.0 * e)),
        );
        if let Some(r) = &q.reason {
            reasons.push(format!("      {} {}: {r}", q.name, q.quantity));
        }
    }
    if !reasons.is_empty() {
        let _ = writeln!(
            out,
            "    not identifiable from this plan:\n{}",
            reasons.join("\n")
        );
    }
    out
}

/// What `rig design` prints, but for the line naming the files written ([`written_line`]).
pub fn text(run: &DesignRun) -> String {
    let s = run.scenario();
    let d = run.design;
    let planned = match (&s.plan.list, s.plan.poses) {
        (Some(l), _) => format!("{} configurations listed", l.configurations.len()),
        (None, Some(n)) => format!("{n} poses planned"),
        (None, None) => format!("{} samples per joint planned", s.plan.samples_per_joint),
    };
    let mut out = format!(
        "rig design: scenario '{}' ({planned}{}): predicted RMS held-out position error (Cramér–Rao bound, mm) {}\n\n",
        s.name,
        if run.set.sweep.is_some() {
            "; the sweep is ignored"
        } else {
            ""
        },
        mm(&d.planned)
    );
    if d.planned.compensated_rms_m.is_some() {
        out.push_str("(bounds shown as plain/compensated: the refinement's, then the compensated method's)\n\n");
    }
    out.push_str(&range_table(d, run.fractions));
    out.push_str("\nagainst samples per joint (ranges as planned):\n");
    for (n, p) in &d.samples {
        let _ = writeln!(out, "  M = {n:>3}: {}", mm(p));
    }
    let (kind, p) = &d.other_kind;
    let _ = writeln!(
        out,
        "\n{} with the same number of configurations and ranges: {}",
        if kind == "poses" {
            "random poses (plan.kind = \"poses\", the refining methods only)"
        } else {
            "joint by joint (plan.kind = \"joints\")"
        },
        mm(p)
    );
    out.push_str(&nongeometric_table(
        "what the planned plan tells of the non-geometric parameters (compensated method's bound):",
        &d.planned_nongeometric,
    ));
    if let Some(r) = &d.recommendation {
        out.push_str(&recommendation_text(r));
        out.push_str(&nongeometric_table(
            "what the recommended plan tells of the non-geometric parameters:",
            &r.nongeometric,
        ));
        if let Some(c) = &run.confirmation {
            out.push_str(&confirmation_text(c));
        }
    }
    if let Some(p) = &run.payloads {
        out.push_str(&super::payload_design::text(p));
    }
    out
}

/// The bound against each joint's range: a row per fraction, a column per joint.
fn range_table(d: &Design, fractions: &[f64]) -> String {
    let mut out = String::from(
        "against each joint's range (fraction of its limits; the other joints as planned):\n",
    );
    let _ = write!(out, "{:>8}", "fraction");
    for t in &d.joints {
        let _ = write!(out, " {:>20}", t.joint);
    }
    out.push('\n');
    for (i, f) in fractions.iter().enumerate() {
        let _ = write!(out, "{f:>8.1}");
        for t in &d.joints {
            let r = &t.rows[i];
            let cell = format!(
                "±{:.0}{} {}",
                (r.hi - r.lo) / 2.0,
                t.unit,
                mm(&r.prediction)
            );
            let _ = write!(out, " {cell:>20}");
        }
        out.push('\n');
    }
    out
}

fn recommendation_text(r: &Recommendation) -> String {
    let mut out = format!(
        "\n{} for {:.3} mm: M = {}, predicted {}\n",
        if r.reached {
            "recommended plan"
        } else {
            "target not reachable; best plan found"
        },
        r.target_m * 1e3,
        r.samples_per_joint,
        mm(&r.prediction)
    );
    for (name, unit, lo, hi) in &r.ranges {
        let _ = writeln!(out, "  {name:<14} [{lo:.1}, {hi:.1}] {unit}");
    }
    out
}

fn confirmation_text(c: &Confirmation) -> String {
    let mut out = format!(
        "\nMonte Carlo of the recommended plan ({} trials):\n",
        c.trials
    );
    let point = &c.summary.points[0];
    for m in &point.methods {
        let _ = writeln!(
            out,
            "  {:<8} RMS held-out error {} mm against the truth (bound {})",
            m.method,
            opt_4(m.truth_position_mm.map(|f| f.rms)),
            opt_4(point.bound_rms_mm)
        );
    }
    out
}

/// The line naming the design directory and its files, and the time taken.
pub fn written_line(dir: &Path, files: &[&str], seconds: f64) -> String {
    format!(
        "\nwrote {} ({}) in {seconds:.1} s\n",
        dir.display(),
        files.join(", ")
    )
}

/// Writes the design directory and swaps it in ([`ReportDir::commit`]); returns the names of
/// the files written, in groups.
pub fn write(report: ReportDir, run: &DesignRun) -> Result<Vec<&'static str>, ReportError> {
    let d = run.design;
    report.write("bound_vs_range.svg", range_plot(run)?.as_bytes())?;
    report.write("bound_vs_samples.svg", samples_plot(run)?.as_bytes())?;
    let mut files = vec!["bound_vs_range.svg, bound_vs_samples.svg"];
    if let Some(r) = &d.recommendation {
        report.write("plan.csv", &plan_csv(run.scenario(), r)?)?;
        report.write("plan.toml", plan_toml(r)?.as_bytes())?;
        files.push("plan.csv, plan.toml");
    }
    let json = serde_json::to_string_pretty(d).map_err(|e| format_err("design.json")(&e))?;
    report.write("design.json", (json + "\n").as_bytes())?;
    files.push("design.json");
    if let Some(p) = &run.payloads {
        let json = serde_json::to_string_pretty(p).map_err(|e| format_err("payloads.json")(&e))?;
        report.write("payloads.json", (json + "\n").as_bytes())?;
        files.push("payloads.json");
    }
    report.commit()?;
    Ok(files)
}

/// The bound against each joint's range, a series per joint (ranges that lose plates left
/// out).
fn range_plot(run: &DesignRun) -> Result<String, ReportError> {
    let series: Vec<(String, Vec<(f64, f64)>)> = (run.design.joints.iter())
        .map(|t| {
            let points = (t.rows.iter())
                .filter_map(|r| {
                    let p = r.prediction;
                    Some((r.fraction, p.bound_rms_m.filter(|_| p.all_visible)? * 1e3))
                })
                .collect();
            (t.joint.clone(), points)
        })
        .collect();
    plot_series(
        &format!(
            "{}: predicted RMS error against each joint's range",
            run.scenario().name
        ),
        "range (fraction of the joint's limits)",
        "Cramér–Rao bound (mm)",
        &series,
    )
}

/// The bound against the samples per joint.
fn samples_plot(run: &DesignRun) -> Result<String, ReportError> {
    let points = (run.design.samples.iter())
        .filter_map(|(n, p)| Some((*n as f64, p.bound_rms_m? * 1e3)))
        .collect();
    plot_series(
        &format!(
            "{}: predicted RMS error against samples per joint",
            run.scenario().name
        ),
        "samples per joint",
        "Cramér–Rao bound (mm)",
        &[("bound".to_string(), points)],
    )
}

/// The `[plan]` table of a recommendation, written by the toml crate so that any joint name is
/// quoted as TOML needs.
pub fn plan_toml(r: &Recommendation) -> Result<String, ReportError> {
    let mut joints = toml::Table::new();
    // The ranges are the calibrated joints', in configuration order.
    let calibrated = (0..r.plan.approach.len()).filter(|&m| !r.plan.is_held(m));
    for (m, (name, unit, lo, hi)) in calibrated.zip(&r.ranges) {
        let mut joint = toml::Table::new();
        joint.insert(
            format!("range_{unit}"),
            toml::Value::Array(vec![toml::Value::Float(*lo), toml::Value::Float(*hi)]),
        );
        // A joint that is not approached directly keeps its approach and pre-travel (in the
        // range's unit).
        if let Some(&approach) = r.plan.approach.get(m)
            && approach != Approach::Direct
        {
            let pre_travel = approach.pre_travel();
            let shown = if *unit == "deg" {
                pre_travel.to_degrees()
            } else {
                pre_travel * 1e3
            };
            joint.insert(
                "approach".into(),
                toml::Value::String(approach.name().into()),
            );
            joint.insert(format!("pre_travel_{unit}"), toml::Value::Float(shown));
        }
        joints.insert(name.clone(), toml::Value::Table(joint));
    }
    for (name, unit, value) in &r.held {
        let mut joint = toml::Table::new();
        joint.insert(format!("hold_{unit}"), toml::Value::Float(*value));
        joints.insert(name.clone(), toml::Value::Table(joint));
    }
    let mut plan = toml::Table::new();
    plan.insert(
        "samples_per_joint".into(),
        toml::Value::Integer(r.samples_per_joint as i64),
    );
    plan.insert("joints".into(), toml::Value::Table(joints));
    let mut root = toml::Table::new();
    root.insert("plan".into(), toml::Value::Table(plan));
    let table = toml::to_string(&root).map_err(|e| format_err("plan.toml")(&e))?;
    Ok(format!(
        "# rig design: plan for a {:.3} mm RMS held-out error (predicted {})\n{table}",
        r.target_m * 1e3,
        mm(&r.prediction),
    ))
}

/// The recommended plan as the joint configurations a robot can command ([`program_csv`]).
pub fn plan_csv(s: &Scenario, r: &Recommendation) -> Result<Vec<u8>, ReportError> {
    let mut plan_s = s.clone();
    plan_s.plan = r.plan.clone();
    program_csv(s, &crate::experiment::runner::commands(&plan_s))
}

/// A plan's commands `cmds` as the joint configurations a robot can command, in order: a row
/// per configuration (group, sample, then every movable joint in the controller's values
/// through `s`'s couplings, SI, then its `kind`): `sample` where the robot is measured,
/// `waypoint` where it only passes through on its way to the sample of the same group and
/// number (a unidirectional approach). A list plan reads it back
/// ([`crate::experiment::configurations`]).
pub fn program_csv(s: &Scenario, cmds: &[Command]) -> Result<Vec<u8>, ReportError> {
    let e = format_err("plan.csv");
    let mut csv = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["group".to_string(), "sample".to_string()];
    header.extend(s.robot.movable_names().iter().map(|n| n.to_string()));
    header.push("kind".to_string());
    csv.write_record(&header).map_err(|x| e(&x))?;
    for c in cmds {
        let group = c.group.name(&s.robot);
        let waypoints = c.waypoints.iter().map(|w| (w, "waypoint"));
        for (q, kind) in waypoints.chain(std::iter::once((&c.q, "sample"))) {
            let mut row = vec![group.clone(), c.id.to_string()];
            row.extend(s.couplings.file_from_urdf(q).iter().map(|v| v.to_string()));
            row.push(kind.to_string());
            csv.write_record(&row).map_err(|x| e(&x))?;
        }
    }
    csv.into_inner().map_err(|x| e(&x))
}

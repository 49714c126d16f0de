//! The summary tables `rig scenario` prints: the held-out errors per sweep point and method,
//! the Cramér–Rao bound, and the per-joint axis errors.
//!
//! A table is a list of columns; its header and its rows are laid out by the same function
//! from arrays of one cell per column, so they cannot disagree in their number of columns, and
//! each column is as wide as its widest cell or label (at least its stated width).

use std::fmt::Write as _;

use super::summary::{MethodSummary, PointSummary, Summary, group_reasons};

/// One column of a printed table.
#[derive(Debug, Clone, Copy)]
struct Column<'a> {
    label: &'a str,
    /// The least width, in characters.
    width: usize,
    /// Left-aligned (names) rather than right-aligned (numbers).
    left: bool,
    /// Spaces before the column (none before the first).
    gap: usize,
}

const fn right(label: &str, width: usize, gap: usize) -> Column<'_> {
    Column {
        label,
        width,
        left: false,
        gap,
    }
}

const fn left(label: &str, width: usize, gap: usize) -> Column<'_> {
    Column {
        label,
        width,
        left: true,
        gap,
    }
}

/// The held-out error table; the first column's label is the swept key (set at print time).
const ERROR_COLUMNS: [Column<'static>; 12] = [
    right("", 14, 0),
    left("method", 10, 1),
    right("ok", 6, 1),
    right("true mean", 9, 2),
    right("RMS", 9, 1),
    right("max", 9, 1),
    right("meas mean", 9, 2),
    right("RMS", 9, 1),
    right("max", 9, 1),
    right("axis deg", 9, 2),
    right("RMS/bound", 9, 2),
    right("views", 11, 2),
];

/// The per-joint axis error table of one method.
const JOINT_COLUMNS: [Column<'static>; 3] = [
    left("joint", 14, 4),
    right("direction (deg)", 16, 1),
    right("location (mm)", 16, 1),
];

/// The widths of `columns` that fit their labels and every row of `rows`.
fn widths<const N: usize>(columns: &[Column<'_>; N], rows: &[[String; N]]) -> [usize; N] {
    std::array::from_fn(|c| {
        (rows.iter().map(|r| r[c].chars().count()))
            .chain([columns[c].width, columns[c].label.chars().count()])
            .max()
            .unwrap_or(0)
    })
}

/// One line of a table: each cell padded to its column's width, after the column's gap.
fn line<const N: usize>(
    columns: &[Column<'_>; N],
    widths: &[usize; N],
    cells: &[String; N],
) -> String {
    let mut out = String::new();
    for ((col, &w), cell) in columns.iter().zip(widths).zip(cells) {
        out.push_str(&" ".repeat(col.gap));
        if col.left {
            let _ = write!(out, "{cell:<w$}");
        } else {
            let _ = write!(out, "{cell:>w$}");
        }
    }
    out
}

/// The header line of `columns`.
fn header<const N: usize>(columns: &[Column<'_>; N], widths: &[usize; N]) -> String {
    line(columns, widths, &columns.map(|c| c.label.to_string()))
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".to_string(), |v| format!("{v:.digits$}"))
}

/// A sweep point's value as printed (empty without a sweep).
fn value_cell(p: &PointSummary) -> String {
    p.value.map_or(String::new(), |v| format!("{v}"))
}

/// The summary tables printed on stdout.
pub fn tables(summary: &Summary) -> String {
    let mut out = heading(summary);
    out.push_str(&held_table(summary));
    out.push_str(&error_table(summary));
    for p in &summary.points {
        out.push_str(&super::accuracy::table(p));
    }
    out.push_str(&lost_views_table(summary));
    out.push_str(&bound_table(summary));
    out.push_str(&joint_tables(summary));
    out.push_str(&nongeometric_tables(summary));
    out
}

/// The target views lost over the trials, by group and cause, at every point (of a sweep) that
/// lost any. Nothing when every view was measured.
fn lost_views_table(summary: &Summary) -> String {
    let mut out = String::new();
    for p in summary.points.iter().filter(|p| !p.lost_views.is_empty()) {
        let _ = writeln!(
            out,
            "\ntarget views lost ({} of {}{}), by group and cause:",
            p.views_commanded - p.views_measured,
            p.views_commanded,
            match (&summary.sweep_key, p.value) {
                (Some(k), Some(v)) => format!(", at {k} = {v}"),
                _ => String::new(),
            }
        );
        for l in &p.lost_views {
            let _ = writeln!(out, "    {:<14} {:>7}  {}", l.group, l.views, l.cause);
        }
    }
    out
}

/// What each point's plan made visible, and the joints held at every point (of a sweep) that
/// holds any: each with its value and why. Nothing when no plan looked and every movable joint
/// is calibrated.
fn held_table(summary: &Summary) -> String {
    let mut out = String::new();
    let at = |p: &PointSummary| match (&summary.sweep_key, p.value) {
        (Some(k), Some(v)) => format!(" at {k} = {v}"),
        _ => String::new(),
    };
    for p in &summary.points {
        if let Some(v) = &p.visible_plan {
            out.push_str(&v.lines(&at(p)));
        }
    }
    for p in summary.points.iter().filter(|p| !p.held.is_empty()) {
        let at = at(p);
        let _ = writeln!(
            out,
            "\nheld joints{at} (not swept, not calibrated: one value in every command):"
        );
        for h in &p.held {
            let value = match (h.value_deg, h.value_mm) {
                (Some(v), _) => format!("{} deg", crate::check::show(v)),
                (None, Some(v)) => format!("{} mm", crate::check::show(v)),
                (None, None) => String::new(),
            };
            let _ = writeln!(out, "    {:<14} held at {value}: {}", h.joint, h.reason);
        }
    }
    out
}

/// The scenario, its robot and seed, and its description.
fn heading(summary: &Summary) -> String {
    let mut out = format!(
        "scenario '{}' (robot '{}', seed {})\n",
        summary.scenario, summary.robot, summary.seed
    );
    if let Some(d) = &summary.description {
        let _ = writeln!(out, "{d}");
    }
    out
}

/// A method's row of the error table at one sweep point, and the notes printed under it.
struct MethodRow {
    cells: [String; 12],
    /// Printed after the indent of the value and method columns.
    notes: Vec<String>,
}

/// The held-out error table: one row per sweep point and method, with notes on the refined
/// method's χ² and on failed trials.
fn error_table(summary: &Summary) -> String {
    let mut columns: [Column<'_>; 12] = ERROR_COLUMNS;
    columns[0].label = summary.sweep_key.as_deref().unwrap_or("");
    let rows: Vec<MethodRow> = (summary.points.iter())
        .flat_map(|p| p.methods.iter().map(move |m| method_row(p, m)))
        .collect();
    let cells: Vec<[String; 12]> = rows.iter().map(|r| r.cells.clone()).collect();
    let widths = widths(&columns, &cells);
    let indent = " ".repeat(widths[0] + columns[1].gap + widths[1] + columns[2].gap);
    let mut out = String::from(
        "\nheld-out position error (mm) against the true points and against the measured test points; last-axis orientation error (deg)\n",
    );
    let _ = writeln!(out, "{}", header(&columns, &widths));
    for r in &rows {
        let _ = writeln!(out, "{}", line(&columns, &widths, &r.cells));
        for note in &r.notes {
            let _ = writeln!(out, "{indent}{note}");
        }
    }
    out
}

/// A method's row at a sweep point, with its notes.
fn method_row(p: &PointSummary, m: &MethodSummary) -> MethodRow {
    let t = m.truth_position_mm;
    let s = m.test_position_mm;
    let cells = [
        value_cell(p),
        m.method.clone(),
        format!("{}/{}", m.trials_ok, p.trials),
        opt(t.map(|f| f.mean), 4),
        opt(t.map(|f| f.rms), 4),
        opt(t.map(|f| f.max), 4),
        opt(s.map(|f| f.mean), 4),
        opt(s.map(|f| f.rms), 4),
        opt(s.map(|f| f.max), 4),
        opt(m.last_axis_deg, 4),
        opt(m.rms_over_bound, 3),
        format!("{}/{}", p.views_measured, p.views_commanded),
    ];
    let mut notes = Vec::new();
    if let (Some(n), Some(c)) = (m.model_mismatch_trials, m.mean_chi2_per_dof) {
        notes.push(format!(
            "χ²/dof {c:.2} on average; {n} of {} trials have residuals beyond what the stated noise explains{}",
            m.trials_ok,
            if n > 0 {
                " (non-geometric error, or noise underestimated)"
            } else {
                ""
            }
        ));
    }
    for (parameters, n) in &m.undetermined {
        notes.push(format!(
            "undetermined by the data in {n} of {} trials, kept at the start: {parameters}",
            m.trials_ok
        ));
    }
    for (reason, n, alike) in group_reasons(&m.failures) {
        let alike = if alike > 1 {
            format!(" (and {} more alike but for their numbers)", alike - 1)
        } else {
            String::new()
        };
        notes.push(format!("{n} trial(s) failed: {reason}{alike}"));
    }
    MethodRow { cells, notes }
}

/// The Cramér–Rao bound per sweep point, when the measurements carry covariances.
fn bound_table(summary: &Summary) -> String {
    let mut out = String::new();
    if summary.points.iter().any(|p| p.bound_rms_mm.is_some()) {
        out.push_str("\nCramér–Rao bound on the RMS held-out position error (mm):\n");
        for p in &summary.points {
            let _ = writeln!(out, "{:>14} {}", value_cell(p), opt(p.bound_rms_mm, 4));
        }
        if summary
            .points
            .iter()
            .any(|p| p.bound_compensated_rms_mm.is_some())
        {
            out.push_str("with the compensated method's extended model:\n");
            for p in &summary.points {
                let _ = writeln!(
                    out,
                    "{:>14} {}",
                    value_cell(p),
                    opt(p.bound_compensated_rms_mm, 4)
                );
            }
        }
    }
    out
}

/// Per-joint errors per method: at the only point, or at the last one of a sweep.
fn joint_tables(summary: &Summary) -> String {
    let mut out = String::new();
    let Some(p) = summary.points.last() else {
        return out;
    };
    let at = p.value.map_or(String::new(), |v| {
        format!(" at {} = {v}", summary.sweep_key.as_deref().unwrap_or(""))
    });
    let _ = writeln!(
        out,
        "\nper-joint axis errors against the truth{at} (mean over trials)"
    );
    for m in &p.methods {
        if m.trials_ok == 0 {
            let _ = writeln!(out, "  {}: no trial succeeded", m.method);
            continue;
        }
        let _ = writeln!(out, "  {}:", m.method);
        let rows: Vec<[String; 3]> = (m.joints.iter())
            .map(|j| {
                [
                    j.joint.clone(),
                    format!("{:.5}", j.direction_deg),
                    opt(j.location_mm, 4),
                ]
            })
            .collect();
        let widths = widths(&JOINT_COLUMNS, &rows);
        let _ = writeln!(out, "{}", header(&JOINT_COLUMNS, &widths));
        for r in &rows {
            let _ = writeln!(out, "{}", line(&JOINT_COLUMNS, &widths, r));
        }
        for a in &m.last_axes {
            let _ = writeln!(
                out,
                "    last axis of {} ({}): {:.5} deg",
                a.end, a.joint, a.error_deg
            );
        }
    }
    out
}

/// The scale and unit a non-geometric quantity in SI unit `si` is shown in: backlash in deg
/// or mm, stiffness in its SI unit.
pub(super) fn shown_unit(si: &str) -> (f64, &str) {
    match si {
        "rad" => (1f64.to_degrees(), "deg"),
        "m" => (1e3, "mm"),
        u => (1.0, u),
    }
}

/// The compensated method's identified stiffness and backlash against the truth: at the only
/// point, or at the last one of a sweep. Backlash in degrees or mm, stiffness in N·m/rad or N/m.
fn nongeometric_tables(summary: &Summary) -> String {
    let mut out = String::new();
    let Some(p) = summary.points.last() else {
        return out;
    };
    for m in p.methods.iter().filter(|m| !m.nongeometric.is_empty()) {
        let _ = writeln!(
            out,
            "\n{}: identified non-geometric parameters against the truth (mean over trials)",
            m.method
        );
        let _ = writeln!(
            out,
            "    {:<24} {:<10} {:>12} {:>12} {:>10} {:>10}",
            "joint or link", "quantity", "true", "identified", "rel. error", "trials"
        );
        let mut reasons: Vec<(String, String)> = Vec::new();
        for q in &m.nongeometric {
            let (scale, unit) = shown_unit(q.unit);
            let show = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.4}", v * scale));
            let _ = writeln!(
                out,
                "    {:<24} {:<10} {:>12} {:>12} {:>10} {:>4}/{:<5} {unit}",
                q.name,
                q.quantity,
                q.truth
                    .map_or("rigid".to_string(), |t| format!("{:.4}", t * scale)),
                show(q.mean_identified),
                q.mean_relative_error
                    .map_or("-".to_string(), |e| format!("{:.1} %", 100.0 * e)),
                q.identified_trials,
                q.identified_trials + q.not_identifiable_trials,
            );
            if let Some(r) = &q.reason {
                reasons.push((format!("{} {}", q.name, q.quantity), r.clone()));
            }
        }
        let by_payloads: Vec<String> = (m.nongeometric.iter())
            .filter(|q| q.by_payloads_trials > 0)
            .map(|q| {
                let all = q.identified_trials + q.not_identifiable_trials;
                format!(
                    "{} {} ({}/{all} trials)",
                    q.name, q.quantity, q.by_payloads_trials
                )
            })
            .collect();
        if !by_payloads.is_empty() {
            let _ = writeln!(
                out,
                "    identifiable only with the payloads (the unloaded samples alone leave them out): {}",
                by_payloads.join(", ")
            );
        }
        if !reasons.is_empty() {
            let _ = writeln!(out, "    not identifiable from this plan:");
            for (what, why) in reasons {
                let _ = writeln!(out, "      {what}: {why}");
            }
        }
    }
    out
}

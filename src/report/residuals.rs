//! What `rig identify` says of every measured row against the identified model: the fit's RMS
//! residual over the calibration rows, the largest residuals with their rows (printed and in
//! `model.json`), and every row in `residuals.csv` ([`crate::score::row_residuals`]).

use std::fmt::Write as _;

use serde::Serialize;

use super::{ReportError, format_err};
use crate::check::show;
use crate::score::RowResidual;

/// How many of the largest calibration residuals (and held-out errors) are printed and kept in
/// `model.json`.
pub const LARGEST: usize = 5;
/// The outlier gate on a row with a covariance: a residual beyond this many of its standard
/// deviations (`√(rᵀ Σ⁻¹ r)`; χ² with 3 degrees of freedom passes it once in about 10⁵ rows).
pub const GATE_SIGMAS: f64 = 5.0;

/// The residuals in brief.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResidualSummary {
    /// RMS distance between the measured and the predicted calibration points, mm.
    pub fit_rms_mm: f64,
    pub calibration_points: usize,
    /// The largest calibration residuals, largest first.
    pub largest: Vec<RowResidual>,
    /// The largest held-out errors, largest first (none without test rows).
    pub largest_held_out: Vec<RowResidual>,
    /// The calibration rows beyond the outlier gate ([`GATE_SIGMAS`]); `None` when the rows
    /// carry no covariances (no gate).
    pub beyond_gate: Option<usize>,
}

/// The summary of `rows` (`None` without a calibration row).
pub fn summary(rows: &[RowResidual]) -> Option<ResidualSummary> {
    let mut calibration: Vec<&RowResidual> = rows.iter().filter(|r| !r.held_out).collect();
    if calibration.is_empty() {
        return None;
    }
    let n = calibration.len();
    let fit_rms_mm = (calibration
        .iter()
        .map(|r| r.distance_mm.powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt();
    let beyond_gate = (calibration.iter().all(|r| r.sigmas.is_some())).then(|| {
        (calibration.iter())
            .filter(|r| r.sigmas.is_some_and(|s| s > GATE_SIGMAS))
            .count()
    });
    calibration.sort_by(|a, b| b.distance_mm.total_cmp(&a.distance_mm));
    let mut held_out: Vec<&RowResidual> = rows.iter().filter(|r| r.held_out).collect();
    held_out.sort_by(|a, b| b.distance_mm.total_cmp(&a.distance_mm));
    Some(ResidualSummary {
        fit_rms_mm,
        calibration_points: n,
        largest: calibration.into_iter().take(LARGEST).cloned().collect(),
        largest_held_out: held_out.into_iter().take(LARGEST).cloned().collect(),
        beyond_gate,
    })
}

/// The printed lines of `s`, with the outlier gate's verdict when `gate` (a fit's residuals;
/// not a prediction's).
pub fn text(s: &ResidualSummary, gate: bool) -> String {
    let mut out = format!(
        "fit residuals: RMS {:.4} mm over {} calibration points; the largest:\n",
        s.fit_rms_mm, s.calibration_points
    );
    rows_text(&mut out, &s.largest);
    if gate {
        let _ = writeln!(
            out,
        "    outlier gate ({} standard deviations of a row's covariance): {}",
        show(GATE_SIGMAS),
        match s.beyond_gate {
            None => "not applied, the rows carry no covariances (give the instrument's noise: --tracker or --noise-mm)".to_string(),
            Some(0) => "no calibration row beyond it".to_string(),
            Some(n) if 10 * n > s.calibration_points => format!("{n} of {} calibration rows beyond it: not a few outliers, the model does not explain the data (a non-geometric error it lacks: the compensated method models servo sag and backlash; or the noise stated is too small)", s.calibration_points),
            Some(n) => format!("{n} calibration rows beyond it: check them (a wrong value or unit, a configuration outside the rest's range)"),
        }
    );
    }
    if !s.largest_held_out.is_empty() {
        out.push_str("largest held-out errors:\n");
        rows_text(&mut out, &s.largest_held_out);
    }
    out.push('\n');
    out
}

/// One line per row: its distance, in standard deviations when known, and where it is.
fn rows_text(out: &mut String, rows: &[RowResidual]) {
    for r in rows {
        let _ = writeln!(
            out,
            "    {:.4} mm{}  group '{}', sample {}, end '{}'{}",
            r.distance_mm,
            r.sigmas.map_or(String::new(), |v| format!(" ({v:.1} σ)")),
            r.group,
            r.sample,
            r.end,
            if r.line > 0 {
                format!(" (line {})", r.line)
            } else {
                String::new()
            }
        );
    }
}

/// `residuals.csv`: one row per measured point, its residual (measured − predicted) in mm.
pub fn csv(rows: &[RowResidual]) -> Result<String, ReportError> {
    let err = format_err("residuals.csv");
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "group",
        "sample",
        "end",
        "line",
        "dx_mm",
        "dy_mm",
        "dz_mm",
        "distance_mm",
        "held_out",
        "sigmas",
    ])
    .map_err(|e| err(&e))?;
    for r in rows {
        let [x, y, z] = r.residual_mm;
        w.write_record([
            r.group.clone(),
            r.sample.to_string(),
            r.end.clone(),
            r.line.to_string(),
            x.to_string(),
            y.to_string(),
            z.to_string(),
            r.distance_mm.to_string(),
            r.held_out.to_string(),
            r.sigmas.map_or(String::new(), |v| v.to_string()),
        ])
        .map_err(|e| err(&e))?;
    }
    let bytes = w.into_inner().map_err(|e| err(&e))?;
    String::from_utf8(bytes).map_err(|e| err(&e))
}

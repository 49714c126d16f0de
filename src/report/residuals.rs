//! What `rig identify` says of every measured row against the identified model: the fit's RMS
//! residual over the calibration rows, the largest residuals with their rows (printed and in
//! `model.json`), and every row in `residuals.csv` ([`crate::score::row_residuals`]).

use std::fmt::Write as _;

use serde::Serialize;

use super::{ReportError, format_err};
use crate::score::RowResidual;

/// How many of the largest calibration residuals are printed and kept in `model.json`.
pub const LARGEST: usize = 5;

/// The residuals in brief.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResidualSummary {
    /// RMS distance between the measured and the predicted calibration points, mm.
    pub fit_rms_mm: f64,
    pub calibration_points: usize,
    /// The largest calibration residuals, largest first.
    pub largest: Vec<RowResidual>,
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
    calibration.sort_by(|a, b| b.distance_mm.total_cmp(&a.distance_mm));
    Some(ResidualSummary {
        fit_rms_mm,
        calibration_points: n,
        largest: calibration.into_iter().take(LARGEST).cloned().collect(),
    })
}

/// The printed lines of `s`.
pub fn text(s: &ResidualSummary) -> String {
    let mut out = format!(
        "fit residuals: RMS {:.4} mm over {} calibration points; the largest:\n",
        s.fit_rms_mm, s.calibration_points
    );
    for r in &s.largest {
        let _ = writeln!(
            out,
            "    {:.4} mm  group '{}', sample {}, end '{}'{}",
            r.distance_mm,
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
    out.push('\n');
    out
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
        ])
        .map_err(|e| err(&e))?;
    }
    let bytes = w.into_inner().map_err(|e| err(&e))?;
    String::from_utf8(bytes).map_err(|e| err(&e))
}

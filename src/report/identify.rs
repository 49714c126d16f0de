//! What `rig identify` prints (the fits, the refinement, the consecutive-axis invariants, the
//! held-out scores) and writes (`calibrated.urdf` and `model.json`, both or neither), from an
//! [`IdentifyOutcome`].
//!
//! Lengths are printed in mm, angles in degrees; a joint's kind is the nominal robot's
//! (`continuous` stays `continuous`, though the CPC model treats it as revolute).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::output::Outputs;
use super::{ReportError, format_err};
use crate::experiment::scenario::Method;
use crate::identify::refine::RefineReport;
use crate::identify::{Identification, JointFit};
use crate::measure::measurement::{Group, MeasurementSet};
use crate::model::cpc::{AxisKind, CpcModel};
use crate::model::robot::{Motion, Robot};
use crate::score::{ErrorStats, InvariantComparison, PointScore, TruthScore};

/// Everything `rig identify` found about a robot from one measurement file.
#[derive(Debug, Clone)]
pub struct IdentifyOutcome {
    pub method: Method,
    /// The measurement file, as the user named it.
    pub data_file: String,
    pub identification: Identification,
    /// The refinement's report (refined method only).
    pub refinement: Option<RefineReport>,
    /// Consecutive axes, nominal against identified.
    pub invariants: Vec<InvariantComparison>,
    /// Against the measured test points, when the data has test rows.
    pub test: Option<PointScore>,
    /// Against the true robot (its file as the user named it), when given.
    pub truth: Option<(String, TruthScore)>,
    /// Every measured point against the identified model's prediction, when it can predict them.
    pub residuals: Option<Vec<crate::score::RowResidual>>,
    /// The couplings the file's joint values were read through (`--couple`), written out.
    pub couplings: Vec<String>,
}

/// The files written by [`write_files`].
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyFiles {
    /// The calibrated robot in its base frame.
    pub calibrated_urdf: PathBuf,
    /// The calibrated robot under a `measurement_frame` root.
    pub calibrated_measurement_urdf: PathBuf,
    /// The nominal robot with its targets, as identified (for `rig predict`).
    pub nominal_urdf: PathBuf,
    pub model_json: PathBuf,
    pub residuals_csv: PathBuf,
    pub corrections_csv: PathBuf,
    /// The compensated method's terms (`null` for the other methods).
    pub compensation_json: PathBuf,
}

impl IdentifyFiles {
    /// Every file path, the compensation's included.
    pub fn all(&self) -> [&PathBuf; 7] {
        [
            &self.calibrated_urdf,
            &self.calibrated_measurement_urdf,
            &self.nominal_urdf,
            &self.model_json,
            &self.residuals_csv,
            &self.corrections_csv,
            &self.compensation_json,
        ]
    }
}

/// Everything `rig identify` writes to model.json.
#[derive(Debug, Serialize)]
struct ModelJson<'a> {
    robot: &'a str,
    method: &'static str,
    data: &'a str,
    /// The couplings the file's joint values were read through: the URDF joint values the
    /// model takes are these combinations of the controller's.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    couplings: &'a [String],
    model: &'a CpcModel,
    fits: &'a [JointFit],
    invariants: &'a [InvariantComparison],
    test: Option<&'a PointScore>,
    truth: Option<&'a TruthScore>,
    refinement: Option<&'a RefineReport>,
    /// The compensated method's identified compliance and backlash.
    #[serde(skip_serializing_if = "Option::is_none")]
    compensation: Option<&'a crate::identify::compensated::Compensation>,
    /// The joints the data hold (kept at their nominal in `model`).
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    held: &'a [crate::identify::held::HeldJoint],
    /// The directions the data left undetermined (kept at the start in `model`), in words with
    /// their causes: the refinement's, at the top level.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    undetermined: &'a [crate::identify::determined::UndeterminedDirection],
    /// The fit's RMS residual and its largest residuals (every row in residuals.csv).
    residuals: Option<super::residuals::ResidualSummary>,
    /// Where calibrated.urdf's base frame stands in the measurement frame.
    measurement_from_base: super::deploy::PoseJson,
    /// calibrated.urdf's joint origins against the nominal's.
    corrections: &'a [crate::model::base_frame::JointCorrection],
}

/// Writes every file of [`IdentifyFiles`] into `dir`, all or none.
pub fn write_files(
    dir: &Path,
    nominal: &Robot,
    outcome: &IdentifyOutcome,
    calibrated: &super::deploy::Calibrated,
) -> Result<IdentifyFiles, ReportError> {
    let id = &outcome.identification;
    let json = ModelJson {
        robot: nominal.name(),
        method: outcome.method.name(),
        data: &outcome.data_file,
        couplings: &outcome.couplings,
        model: &id.model,
        fits: &id.fits,
        invariants: &outcome.invariants,
        test: outcome.test.as_ref(),
        truth: outcome.truth.as_ref().map(|(_, t)| t),
        refinement: outcome.refinement.as_ref(),
        compensation: id.compensation.as_ref(),
        held: &id.held,
        undetermined: outcome
            .refinement
            .as_ref()
            .map_or(&[][..], |r| &r.undetermined[..]),
        residuals: (outcome.residuals.as_deref()).and_then(super::residuals::summary),
        measurement_from_base: super::deploy::PoseJson::of(&calibrated.base.measurement_from_base),
        corrections: &calibrated.corrections,
    };
    let json = serde_json::to_string_pretty(&json).map_err(|e| format_err("model.json")(&e))?;
    let urdf = |robot: &Robot, file: &str| {
        crate::model::urdf::to_string(robot).map_err(|e| format_err(file)(&e))
    };
    let files = file_paths(dir);
    let residuals = super::residuals::csv(outcome.residuals.as_deref().unwrap_or_default())?;
    let mut set = Outputs::new();
    set.add(
        &files.calibrated_urdf,
        urdf(&calibrated.base.robot, "calibrated.urdf")?.as_bytes(),
    )?;
    set.add(
        &files.calibrated_measurement_urdf,
        urdf(
            &calibrated.in_measurement_frame,
            "calibrated_measurement_frame.urdf",
        )?
        .as_bytes(),
    )?;
    set.add(
        &files.nominal_urdf,
        urdf(nominal, "nominal.urdf")?.as_bytes(),
    )?;
    set.add(&files.model_json, (json + "\n").as_bytes())?;
    set.add(&files.residuals_csv, residuals.as_bytes())?;
    set.add(
        &files.corrections_csv,
        super::deploy::corrections_csv(&calibrated.corrections)?.as_bytes(),
    )?;
    // Every method writes it, so that a folder never keeps another run's compensation.
    set.add(
        &files.compensation_json,
        super::deploy::compensation_json(id.compensation.as_ref(), outcome.method)?.as_bytes(),
    )?;
    set.commit()?;
    Ok(files)
}

/// The files `rig identify --out DIR` writes.
pub fn file_paths(dir: &Path) -> IdentifyFiles {
    IdentifyFiles {
        calibrated_urdf: dir.join("calibrated.urdf"),
        calibrated_measurement_urdf: dir.join("calibrated_measurement_frame.urdf"),
        nominal_urdf: dir.join("nominal.urdf"),
        model_json: dir.join("model.json"),
        residuals_csv: dir.join("residuals.csv"),
        corrections_csv: dir.join("corrections.csv"),
        compensation_json: dir.join("compensation.json"),
    }
}

/// What `rig identify` prints: the outcome, then the files written (or how to write them).
pub fn text(
    nominal: &Robot,
    data: &MeasurementSet,
    outcome: &IdentifyOutcome,
    calibrated: &super::deploy::Calibrated,
    written: Option<&IdentifyFiles>,
) -> String {
    let n_cal = data
        .samples
        .iter()
        .filter(|s| s.group != Group::Test)
        .count();
    let mut out = format!(
        "rig identify: robot '{}', {} method ({})\ndata: {}: {} calibration samples, {} test configurations\n\n",
        nominal.name(),
        outcome.method.name(),
        outcome.method.description(),
        outcome.data_file,
        n_cal,
        data.group(Group::Test).count()
    );
    if !outcome.couplings.is_empty() {
        let _ = writeln!(
            out,
            "couplings: {} (the URDF's joint values from the file's)\n",
            outcome.couplings.join("; ")
        );
    }
    out.push_str(&fits_table(nominal, &outcome.identification));
    out.push_str(&held_lines(&outcome.identification.held));
    if let Some(r) = &outcome.refinement {
        out.push_str(&refinement_line(r));
    }
    match &outcome.identification.compensation {
        Some(c) => out.push_str(&compensation_table(c)),
        None if data.samples.iter().any(|s| s.payload.is_some()) => out.push_str(
            "the file's payload columns: only the compensated method (--method compensated) takes a payload into its loads; this method fits every row as if unloaded, the payloads' deflections left in its residuals\n\n",
        ),
        None => {}
    }
    out.push_str(&invariants_table(&outcome.invariants));
    if let Some(s) = (outcome.residuals.as_deref()).and_then(super::residuals::summary) {
        out.push_str(&super::residuals::text(&s, true));
    }
    match &outcome.test {
        Some(t) => out.push_str(&point_score(t)),
        None => out.push_str("no test rows: no held-out position errors\n\n"),
    }
    if let Some((path, t)) = &outcome.truth {
        out.push_str(&truth_score(t, path));
    }
    out.push_str(&super::deploy::corrections_text(calibrated));
    if outcome.identification.compensation.is_some() {
        out.push_str("the URDFs carry the identified geometry only: the compensation (servo compliance, backlash, friction, link compliance) is in compensation.json and model.json, and rig predict --model DIR applies both\n");
    }
    match written {
        Some(f) => {
            let names: Vec<String> = (f.all().iter())
                .map(|p| p.display().to_string())
                .collect();
            let _ = writeln!(out, "wrote {}", names.join(", "));
        }
        None => out.push_str(
            "(use --out DIR to write calibrated.urdf (base frame), calibrated_measurement_frame.urdf, nominal.urdf, model.json, residuals.csv, corrections.csv and compensation.json)\n",
        ),
    }
    out
}

/// The joints the data hold, each with its value: nothing when none is.
pub fn held_lines(held: &[crate::identify::held::HeldJoint]) -> String {
    let mut out = String::new();
    if held.is_empty() {
        return out;
    }
    out.push_str("held joints (not calibrated, kept at their nominal in the model):\n");
    for h in held {
        let (value, unit) = match h.motion {
            Motion::Rotary => (h.value.to_degrees(), "deg"),
            Motion::Linear => (h.value * 1e3, "mm"),
        };
        let _ = writeln!(
            out,
            "    {:<14} held at {} {unit}: moves no measured end, one value in every row",
            h.joint,
            crate::check::show(value)
        );
    }
    out.push('\n');
    out
}

/// A joint's motion range over its samples, in degrees or mm.
pub fn fmt_range(kind: AxisKind, range: f64) -> String {
    match kind {
        AxisKind::Revolute => format!("{:.2} deg", range.to_degrees()),
        AxisKind::Prismatic => format!("{:.2} mm", range * 1e3),
    }
}

/// The kind of joint `fit` as the nominal robot names it.
fn kind_name(nominal: &Robot, fit: &JointFit) -> &'static str {
    match nominal.movable_index_by_name(&fit.joint) {
        Some(m) => nominal.movable(m).kind.as_str(),
        None => match fit.kind {
            AxisKind::Revolute => "revolute",
            AxisKind::Prismatic => "prismatic",
        },
    }
}

/// One row per joint fit: kind, sign, samples, range, radius, residual and the identified axis
/// in the measurement frame at home.
pub fn fits_table(nominal: &Robot, id: &Identification) -> String {
    if id.fits.is_empty() {
        return "no joint-by-joint fits: the refinement started from the nominal robot placed in the measurement frame by a rigid fit of its end points (the data have pose rows and not every joint's group, a group the point method cannot use as a sweep: too few usable samples or values, a coupled joint moving with the swept one, or no sweep gives some joint's circle: a target on its axis)\n".to_string();
    }
    let home = nominal.home();
    let kinds: Vec<&str> = id.fits.iter().map(|f| kind_name(nominal, f)).collect();
    let kw = kinds.iter().map(|k| k.len()).chain([9]).max().unwrap_or(9);
    let mut out = format!(
        "{:<14} {:<kw$} {:>4} {:>7} {:>12} {:>10} {:>11}   {:<33} ends\n",
        "joint",
        "kind",
        "sign",
        "samples",
        "range",
        "radius_mm",
        "residual_mm",
        "axis (measurement frame, home)"
    );
    for (k, (f, kind)) in id.fits.iter().zip(&kinds).enumerate() {
        let (_, dir) = id.model.axis_in_world(k, &home);
        let radius = f
            .radius_m
            .map_or("-".to_string(), |r| format!("{:.3}", r * 1e3));
        let skipped = if f.skipped > 0 {
            format!(" ({} skipped)", f.skipped)
        } else {
            String::new()
        };
        let _ = writeln!(
            out,
            "{:<14} {:<kw$} {:>+4} {:>7} {:>12} {:>10} {:>11.4}   ({:+.6}, {:+.6}, {:+.6})  {}{}",
            f.joint,
            kind,
            f.sign as i32,
            f.samples,
            fmt_range(f.kind, f.range),
            radius,
            f.residual_rms_m * 1e3,
            dir.x,
            dir.y,
            dir.z,
            f.ends.join("+"),
            skipped
        );
    }
    out.push('\n');
    out
}

/// How the refinement ended, and its χ² before and after; then the directions it left
/// undetermined, one per line.
pub fn refinement_line(r: &RefineReport) -> String {
    let mut out = refinement_summary(r);
    if !r.undetermined.is_empty() {
        out.pop();
        out.push_str("undetermined by the data, kept at the start (nominal or Method-I):\n");
        for d in &r.undetermined {
            out.push_str(&format!(
                "  {}; relative singular value {:.1e}\n",
                d.words(),
                d.relative_singular_value
            ));
        }
        out.push('\n');
    }
    out
}

/// How the refinement ended, and its χ² before and after.
fn refinement_summary(r: &RefineReport) -> String {
    format!(
        "refinement: {} after {} iterations; {} χ² {:.1} -> {:.1} on {} degrees of freedom ({:.2} per dof){}\n\n",
        r.termination,
        r.iterations,
        if r.weighted {
            "weighted by the point covariances,"
        } else {
            "unweighted (no covariance columns),"
        },
        r.initial_chi2,
        r.chi2,
        r.dof,
        r.chi2 / r.dof.max(1) as f64,
        if r.model_mismatch {
            ": the residuals are larger than the stated noise explains (non-geometric error, or noise underestimated)"
        } else {
            ""
        }
    )
}

/// Consecutive axes against the nominal: angle and distance (the common normal, or at the robot
/// for nearly parallel axes, marked `*`; empty without a pair).
pub fn invariants_table(inv: &[InvariantComparison]) -> String {
    if inv.is_empty() {
        return String::new();
    }
    let mut out = format!(
        "consecutive axes against the nominal: angle (deg) and distance (mm: the common normal, or * at the robot where the nominal axes are within 10° of parallel)\n{:<14} {:<14} {:>11} {:>11} {:>9} {:>11} {:>11} {:>9}\n",
        "joint", "after", "nominal", "identified", "diff", "nominal", "identified", "diff"
    );
    let mm = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.3}", v * 1e3));
    for c in inv {
        let diff = match (c.nominal_distance_m, c.identified_distance_m) {
            (Some(a), Some(b)) => format!("{:+.3}", (b - a) * 1e3),
            _ => "-".to_string(),
        };
        let star = if c.at_robot { "*" } else { " " };
        let _ = writeln!(
            out,
            "{:<14} {:<14} {:>11.4} {:>11.4} {:>+9.4} {:>10}{star} {:>11} {:>9}",
            c.joint,
            c.parent,
            c.nominal_angle_rad.to_degrees(),
            c.identified_angle_rad.to_degrees(),
            (c.identified_angle_rad - c.nominal_angle_rad).to_degrees(),
            mm(c.nominal_distance_m),
            mm(c.identified_distance_m),
            diff
        );
    }
    out.push('\n');
    out
}

/// One line of error statistics, in mm.
pub fn stats_line(label: &str, s: &ErrorStats) -> String {
    format!(
        "  {:<16} mean {:>9.4} mm   RMS {:>9.4} mm   max {:>9.4} mm   ({} points)\n",
        label,
        s.mean_m * 1e3,
        s.rms_m * 1e3,
        s.max_m * 1e3,
        s.count
    )
}

/// The held-out position error against the measured test points, in all and per end.
pub fn point_score(t: &PointScore) -> String {
    let mut out = format!(
        "held-out position error against the measured test points ({} configurations):\n",
        t.configurations
    );
    out.push_str(&stats_line("all ends", &t.position));
    for e in &t.ends {
        out.push_str(&stats_line(&e.end, &e.position));
    }
    out.push('\n');
    out
}

/// The score against the true robot (file `path`): position errors, per-joint axis errors and
/// last-axis errors.
pub fn truth_score(t: &TruthScore, path: &str) -> String {
    let mut out = format!("against the true robot {path}, at the test configurations:\n");
    out.push_str(&stats_line("position, all", &t.position));
    for e in &t.ends {
        out.push_str(&stats_line(&e.end, &e.position));
    }
    let _ = writeln!(
        out,
        "  {:<14} {:>20} {:>20}",
        "joint", "direction err (deg)", "location err (mm)"
    );
    for j in &t.joints {
        let loc = j
            .location_m
            .map_or("-".to_string(), |v| format!("{:.4}", v * 1e3));
        let _ = writeln!(
            out,
            "  {:<14} {:>20.5} {:>20}",
            j.joint,
            j.direction_rad.to_degrees(),
            loc
        );
    }
    for a in &t.last_axes {
        let _ = writeln!(
            out,
            "  last axis of {} ({}): {:.5} deg",
            a.end,
            a.joint,
            a.angle_rad.to_degrees()
        );
    }
    out.push('\n');
    out
}

/// The heading of [`compensation_table`]: which loads the compensation took.
fn compensation_heading(c: &crate::identify::compensated::Compensation) -> String {
    // Millimetres per second squared: rounding's -0 printed as 0.
    let mm = |v: f64| (v * 1e3).round() / 1e3 + 0.0;
    match c.gravity_in_world_mps2 {
        Some(g) => format!(
            "identified non-geometric parameters (loads on the identified geometry under the gravity the data state, ({}, {}, {}) m/s² in the measurement frame):\n",
            mm(g.x),
            mm(g.y),
            mm(g.z)
        ),
        None => String::from(
            "identified non-geometric parameters (loads on the nominal robot, gravity along its root's -z: the data state no gravity_*_mps2, docs/guide/compensated.md#gravity):\n",
        ),
    }
}

/// One identified term as printed: a compliance as its stiffness (`invert`) with its value and
/// standard error, a backlash in `unit` (`scale` from SI), or why it is not identifiable; flagged
/// when within two standard errors of zero, or negative beyond them.
fn term_text(
    term: &crate::identify::compensated::Term,
    scale: f64,
    unit: &str,
    invert: bool,
) -> String {
    use crate::identify::compensated::Term;
    let mut text = match term {
        Term::Identified {
            value,
            standard_error,
        } if invert => {
            let k = 1.0 / value;
            format!(
                "{:.4} {unit} (compliance {value:.4e} ± {standard_error:.1e})",
                k
            )
        }
        Term::Identified {
            value,
            standard_error,
        } => format!(
            "{:.5} ± {:.5} {unit}",
            value * scale,
            standard_error * scale
        ),
        Term::NotIdentifiable { reason } => {
            format!("not identifiable from this plan: {reason}")
        }
    };
    if let Term::Identified {
        value,
        standard_error,
    } = term
        && value.abs() < 2.0 * standard_error
    {
        text.push_str(": within 2 standard errors of zero, not determined by these data");
    } else if let Term::Identified {
        value,
        standard_error,
    } = term
        && *value < 0.0
    {
        let _ = write!(
            text,
            ": negative, {:.0} standard errors below zero, which no {} is: the loads or sides the data state disagree with the motion they show ({})",
            -value / standard_error,
            if invert { "compliance" } else { "play" },
            if invert {
                "a payload_kg label, a payload's link, offset or unit, or a load the URDF's inertials lack"
            } else {
                "the approach_* columns, or a friction the model does not have"
            }
        );
    }
    text
}

/// The compensated method's identified terms: value ± standard error (backlash in degrees or mm,
/// compliance as a stiffness in N·m/rad or N/m), or why the data cannot determine them.
fn compensation_table(c: &crate::identify::compensated::Compensation) -> String {
    use crate::identify::compensated::Term;
    let mut out = compensation_heading(c);
    let mut line = |what: String, term: &Term, scale: f64, unit: &str, invert: bool| {
        let text = term_text(term, scale, unit, invert);
        let _ = writeln!(out, "  {what:<34} {text}");
    };
    for j in &c.joints {
        let (stiffness, backlash, scale) = match j.motion {
            Motion::Rotary => ("N·m/rad", "deg", 1f64.to_degrees()),
            Motion::Linear => ("N/m", "mm", 1e3),
        };
        line(
            format!("{} stiffness", j.joint),
            &j.compliance,
            1.0,
            stiffness,
            true,
        );
        line(
            format!("{} backlash", j.joint),
            &j.backlash,
            scale,
            backlash,
            false,
        );
    }
    for l in &c.links {
        for (a, term) in l.compliance.iter().enumerate() {
            line(
                format!("{} stiffness about {}", l.link, ["x", "y", "z"][a]),
                term,
                1.0,
                "N·m/rad",
                true,
            );
        }
    }
    if let Some(p) = &c.payloads {
        out.push_str(&payload_lines(p));
    }
    out.push('\n');
    out
}

/// The payloads the calibration samples were measured under and what only they made
/// identifiable.
fn payload_lines(p: &crate::identify::compensated::PayloadSet) -> String {
    let masses: Vec<String> = p.masses_kg.iter().map(|m| crate::check::show(*m)).collect();
    let links: Vec<String> = p.links.iter().map(|l| format!("'{l}'")).collect();
    let mut out = format!(
        "  measured under payloads of {} kg on {}",
        masses.join(", "),
        links.join(", ")
    );
    out += &match &p.made_identifiable {
        None => {
            "; no calibration sample unloaded that determines the geometry alone, to compare with\n"
                .to_string()
        }
        Some(made) if made.is_empty() => {
            "; the unloaded samples alone identify the same terms\n".to_string()
        }
        Some(made) => format!(
            "; identifiable only with them (the unloaded samples alone leave them out): {}\n",
            made.join(", ")
        ),
    };
    out
}

//! The checks every identifier makes of its data and of its fits (docs/MATH.md §2–4).
//!
//! What is refused, naming the robot, group, joint, sample or line: a robot with no movable
//! joint, rows that do not fit the robot or are not finite (data made in memory), a missing
//! group, fewer than three usable samples, a joint that never moves (or a revolute joint at fewer
//! than three distinct angles), a joint after the calibrated one that moves, a joint that no
//! measured end moves with, a calibration point that does not trace a circle about its joint (on
//! the axis), joint values that do not match the measurements (a wrong unit), a held-out (`test`)
//! row of an end no calibration row measures (it could not be scored), a single sample far off
//! the fit of the others (an outlier), a fit its data cannot determine, and an identified model
//! that is not finite.
//!
//! Determinacy. Every closed-form fit ([`crate::identify::fit`], and the pose methods'
//! orientation step in [`crate::identify::pose`]) predicts the standard errors of its axis
//! direction and (revolute joints) of its axis location from its residual and its design (the
//! spread of the points and joint values), assuming at least
//! [`crate::identify::fit::RESIDUAL_FLOOR_M`] of noise. A fit is refused when
//!
//! * the direction's standard error exceeds [`MAX_DIRECTION_SD_RAD`] (15°), or
//! * the location's standard error exceeds [`MAX_LOCATION_SD_M`] (10 mm).
//!
//! These are standard errors, not tolerances: a fit passing them may still be poor, but one
//! failing them is not determined by its data (a 15° standard error leaves the axis anywhere
//! within ±45°). The bounds were set against the shipped scenarios (all four methods): every fit
//! of fig15, fig16, fig17, ideal and noisy predicts at most 4.2° and 1.6 mm, the pose methods at
//! a 4.5° vergence sweep (scenarios/range.toml at 5 %) at most 7.6° and 2.6 mm, while the point
//! method at 5 % and 10 % of the range predicts up to 106° and 26° (its actual errors there reach
//! 180° and 160°: those trials are now refused), at 15 % at most 11.7°; a sweep of 1e-5 of the
//! range predicts tens of degrees even without noise (the 1 nm floor), and one of 3e-6 rad
//! against points that move further is rejected by its residual. (With image noise, which is
//! larger along the line of sight, the predicted errors are two to four times the actual ones;
//! with isotropic noise they match, see the tests of [`crate::identify::fit`].)
//!
//! Units. The line fit and the orientation step also fit the motion per unit joint value freely
//! (the slope of the points, the rotation of the plates per radian); when that motion is resolved
//! (its standard error, times √2, within the direction bound) but differs from 1 by more than
//! [`SCALE_TOLERANCE`] (20 %) and three of its standard errors, the joint values do not match the
//! measurements (mm for m, a gear ratio) and the fit is refused, naming the group.
//!
//! Outliers. Every fit finds the sample it is most sensitive to and how far that sample lies from
//! the fit of the others (the externally studentised residual of the linearised fit, see
//! [`crate::identify::fit::LeaveOneOut`]). When the fit without it keeps at least
//! [`OUTLIER_MIN_DOF`] residual degrees of freedom and the sample lies more than
//! [`OUTLIER_FACTOR`] (100) standard deviations of the others' residual from it, the sample is
//! refused as an outlier, naming its sample and lines (the shipped scenarios' worst sample lies
//! 19 standard deviations off: image noise is not uniform). When a fit fails the checks above,
//! the sample farthest from it is left out and the fit repeated: if the refit passes them and the
//! sample lies more than [`DIAGNOSIS_OUTLIER_FACTOR`] (20) standard deviations off it, the sample
//! is named as the cause instead of the design.

use nalgebra::Vector3;

use crate::check::show;
use crate::identify::fit::{JointFitResult, LeaveOneOut, RESIDUAL_FLOOR_M};
use crate::identify::{IdentifyError, link_name, names};
use crate::measure::measurement::{Group, MeasurementSet, PointMeasurement, Sample};
use crate::model::cpc::{CpcJoint, CpcModel};
use crate::model::robot::{LinkIndex, Motion, Robot};

/// Joint values that differ by less than this (m or rad) count as equal: a joint "stays fixed"
/// and "moves" by this threshold.
pub const STILL_TOLERANCE: f64 = 1e-6;
/// Largest predicted standard error of a fitted axis direction, rad (15°).
pub const MAX_DIRECTION_SD_RAD: f64 = 15.0 * std::f64::consts::PI / 180.0;
/// Largest predicted standard error of a fitted revolute axis's location near its points, m.
pub const MAX_LOCATION_SD_M: f64 = 10e-3;
/// A sample farther than this many standard deviations from the fit of the other samples of its
/// group is an outlier, whatever the fit (a gross error: a wrong value or unit in the file).
pub const OUTLIER_FACTOR: f64 = 100.0;
/// When a fit fails its other checks: a sample farther than this many standard deviations from
/// the fit of the others, which passes them, is named as the outlier that made the fit fail.
pub const DIAGNOSIS_OUTLIER_FACTOR: f64 = 20.0;
/// Residual degrees of freedom the fit without the worst sample needs before every fit is tested
/// for an outlier.
pub const OUTLIER_MIN_DOF: usize = 10;
/// Largest relative deviation from 1 of a fit's motion per unit joint value (points of a
/// prismatic joint move 1 m per m, the plates of a revolute joint turn 1 rad per rad), beyond
/// three standard errors: beyond it the joint values do not match the measurements (a wrong unit:
/// mm for m, degrees for radians).
pub const SCALE_TOLERANCE: f64 = 0.2;
/// Largest length in an identified model (axis offsets, end points), m: a hundred times
/// [`crate::check::MAX_LENGTH_M`], the largest coordinate read.
pub const MAX_MODEL_LENGTH_M: f64 = 100.0 * crate::check::MAX_LENGTH_M;

/// Checks that every row of `data` fits `robot` (its group is a movable joint's, `test` or
/// `pose`, it has a value per movable joint and its end is a link) and is finite. (Data read
/// from a file satisfy these; data made in memory, or read back from a shard, are checked
/// rather than trusted.)
pub fn check_rows(robot: &Robot, data: &MeasurementSet) -> Result<(), IdentifyError> {
    for s in &data.samples {
        let bad =
            |p: &PointMeasurement, reason: String| IdentifyError::unusable_row(robot, s, p, reason);
        for p in &s.points {
            if matches!(s.group, Group::Joint(m) if m >= robot.dof()) {
                return Err(bad(
                    p,
                    "the group is not a movable joint of the robot".into(),
                ));
            }
            if s.q.len() != robot.dof() {
                return Err(bad(
                    p,
                    format!(
                        "{} joint values for a robot of {} movable joints",
                        s.q.len(),
                        robot.dof()
                    ),
                ));
            }
            if robot.try_link(p.end).is_none() {
                return Err(bad(p, "the end is not a link of the robot".into()));
            }
            let finite =
                s.q.iter().all(|v| v.is_finite()) && p.point_in_world.iter().all(|v| v.is_finite());
            if !finite {
                return Err(bad(p, "a joint value or coordinate is not finite".into()));
            }
        }
    }
    Ok(())
}

/// The checks every identifier makes of the data as a whole: the robot has a movable joint, every
/// row fits the robot (its group, joint values and end) and is finite, some end is measured
/// outside the test group, and every held-out row is of a calibrated end (else the score would
/// silently leave it out). Returns the calibrated ends (link indices).
pub fn check_data(robot: &Robot, data: &MeasurementSet) -> Result<Vec<LinkIndex>, IdentifyError> {
    if robot.dof() == 0 {
        return Err(IdentifyError::NothingToCalibrate {
            robot: robot.name().to_string(),
        });
    }
    check_rows(robot, data)?;
    let ends = measured_ends(robot, data);
    if ends.is_empty() {
        return Err(IdentifyError::NoData);
    }
    check_point_scale(robot, data, &ends)?;
    for s in data.group(Group::Test) {
        if let Some(p) = s.points.iter().find(|p| !ends.contains(&p.end)) {
            return Err(IdentifyError::TestEndNotCalibrated {
                sample: s.id,
                line: p.line,
                end: link_name(robot, p.end),
                ends: names(robot, &ends),
            });
        }
    }
    Ok(ends)
}

/// One end's measured points and the nominal robot's at the same configurations.
type EndPoints = (Vec<Vector3<f64>>, Vec<Vector3<f64>>);

/// How many times the measured points' spread may exceed the nominal robot's: a unit mistake is
/// 1000 (mm), 100 (cm) or 39.4 (inches); the true robot's own error is a few per cent.
pub const SCALE_MISMATCH: f64 = 10.0;

/// Refuses measured points at another scale than the nominal robot: the RMS distance of the
/// calibration points from their centre against that of the nominal robot's targets at the same
/// configurations (frame-free: a rigid motion leaves it), more than [`SCALE_MISMATCH`] times as
/// much, naming the likely unit. Nominal targets spreading less than 1 mm are not judged, nor are
/// points spreading less than the nominal's: a joint's values in another unit do that, and its
/// group's fit names the joint.
pub fn check_point_scale(
    robot: &Robot,
    data: &MeasurementSet,
    ends: &[LinkIndex],
) -> Result<(), IdentifyError> {
    let Ok(nominal) = CpcModel::from_robot(robot, &nalgebra::Isometry3::identity(), ends) else {
        return Ok(());
    };
    // Per end of the model: its measured and its nominal points.
    let mut per_end: Vec<EndPoints> = vec![(Vec::new(), Vec::new()); nominal.ends.len()];
    for s in data
        .samples
        .iter()
        .filter(|s| s.group != Group::Test && s.q.len() == robot.dof())
    {
        let points = nominal.end_points(&s.q);
        for p in &s.points {
            if let Some(e) = nominal.end_index(&robot.link(p.end).name) {
                per_end[e].0.push(p.point_in_world.coords);
                per_end[e].1.push(points[e].coords);
            }
        }
    }
    let spread = |v: &[Vector3<f64>]| {
        let n = v.len().max(1) as f64;
        let centre = v.iter().sum::<Vector3<f64>>() / n;
        (v.iter().map(|p| (p - centre).norm_squared()).sum::<f64>() / n).sqrt()
    };
    let measured: Vec<Vector3<f64>> = per_end.iter().flat_map(|e| e.0.clone()).collect();
    let modelled: Vec<Vector3<f64>> = per_end.iter().flat_map(|e| e.1.clone()).collect();
    let (measured_m, nominal_m) = (spread(&measured), spread(&modelled));
    let out_of_scale = |(m, n): &EndPoints| {
        !m.is_empty() && spread(n) >= 1e-3 && spread(m) > SCALE_MISMATCH * spread(n)
    };
    let at_fault: Vec<String> = (per_end.iter().zip(&nominal.ends))
        .filter(|(e, _)| out_of_scale(e))
        .map(|(_, end)| format!("'{}'", end.name))
        .collect();
    let measured_ends = per_end.iter().filter(|e| !e.0.is_empty()).count();
    if nominal_m < 1e-3 {
        return Ok(());
    }
    let ratio = measured_m / nominal_m;
    if ratio <= SCALE_MISMATCH {
        return Ok(());
    }
    let hint = match ratio {
        r if (500.0..2000.0).contains(&r) => {
            "the points look like millimetres: name the columns x_mm, y_mm, z_mm, or give metres"
        }
        r if (50.0..200.0).contains(&r) => {
            "the points look like centimetres: give them in metres (or millimetres as x_mm, y_mm, z_mm)"
        }
        r if (30.0..50.0).contains(&r) => {
            "the points look like inches: give them in metres (or millimetres as x_mm, y_mm, z_mm)"
        }
        _ => {
            "the points are not in metres, or not of this robot: check the URDF, the end column and the points' unit"
        }
    };
    Err(IdentifyError::UnitMismatch {
        measured_m,
        nominal_m,
        hint,
        ends_at_fault: match at_fault.len() < measured_ends {
            true => at_fault,
            false => Vec::new(),
        },
    })
}

/// Checks that every number of an identified model is finite, every axis a unit vector away
/// from the singularity of `R(b)` at `b_z = -1` (`b_z > -0.5`), every sign ±1 and every length
/// within [`MAX_MODEL_LENGTH_M`].
pub fn check_model(model: &CpcModel) -> Result<(), IdentifyError> {
    let bad = |what: String| Err(IdentifyError::BadModel { what });
    let long = |v: f64| !crate::check::within(v, -MAX_MODEL_LENGTH_M, MAX_MODEL_LENGTH_M);
    for j in &model.joints {
        // R(b) is singular at b_z = -1 (the refinement may carry an axis a little below b_z = 0).
        let axis_ok = j.axis.iter().all(|v| v.is_finite())
            && (j.axis.norm() - 1.0).abs() < 1e-6
            && j.axis.z > -0.5;
        if !axis_ok {
            let turned = j.axis.iter().all(|v| v.is_finite()) && (j.axis.norm() - 1.0).abs() < 1e-6;
            return bad(format!(
                "joint '{}' has axis ({}, {}, {}), {}",
                j.name,
                show(j.axis.x),
                show(j.axis.y),
                show(j.axis.z),
                match turned {
                    true =>
                        "more than 120° from its parent joint's axis, near where the CPC model is singular: the data do not fit the robot's kinematics (a joint the controller measures from another, given without its --couple; a joint's sign, unit or column)",
                    false => "not a finite unit vector",
                }
            ));
        }
        if j.offset_m.iter().any(|&v| long(v)) {
            return bad(format!(
                "joint '{}' has axis offset ({}, {}) m, beyond ±{} m",
                j.name,
                show(j.offset_m.x),
                show(j.offset_m.y),
                show(MAX_MODEL_LENGTH_M)
            ));
        }
        if j.sign != 1.0 && j.sign != -1.0 {
            return bad(format!("joint '{}' has sign {}", j.name, show(j.sign)));
        }
    }
    for e in &model.ends {
        if e.point_m.iter().any(|&v| long(v)) {
            return bad(format!(
                "end '{}' has point ({}, {}, {}) m, beyond ±{} m",
                e.name,
                show(e.point_m.x),
                show(e.point_m.y),
                show(e.point_m.z),
                show(MAX_MODEL_LENGTH_M)
            ));
        }
    }
    Ok(())
}

/// The ends measured outside the test group, as robot link indices in link order.
pub fn measured_ends(robot: &Robot, data: &MeasurementSet) -> Vec<LinkIndex> {
    let mut seen = vec![false; robot.links().len()];
    for s in data.samples.iter().filter(|s| s.group != Group::Test) {
        for p in &s.points {
            if let Some(seen) = seen.get_mut(p.end.get()) {
                *seen = true;
            }
        }
    }
    robot.link_indices().filter(|&i| seen[i]).collect()
}

/// The samples of one joint's group, checked, with the ends that move with the joint.
pub struct GroupData<'a> {
    pub joint: usize,
    /// Ends that move with the joint and are measured in the group.
    pub ends: Vec<LinkIndex>,
    /// Samples that measure every one of `ends`.
    pub usable: Vec<&'a Sample>,
    /// All samples of the group.
    pub all: Vec<&'a Sample>,
}

/// What a per-joint fit gets from the base-first driver ([`crate::identify::base_first`]),
/// and what its checks judge it on.
pub struct FitInput<'a> {
    /// The movable joint being calibrated.
    pub k: usize,
    /// Its checked group.
    pub group: &'a GroupData<'a>,
    /// The joints identified so far (all of `k`'s chain).
    pub joints: &'a [CpcJoint],
    /// The pseudo point (mean of the group's ends) of every usable sample, in `{(k-1)'}`.
    pub points: Vec<Vector3<f64>>,
    /// The joint's value in every usable sample.
    pub values: Vec<f64>,
}

/// Collects and checks the group of movable joint `k`.
pub fn group_data<'a>(
    robot: &Robot,
    data: &'a MeasurementSet,
    k: usize,
    ends: &[LinkIndex],
) -> Result<GroupData<'a>, IdentifyError> {
    let name = robot.movable(k).name.clone();
    let all: Vec<&Sample> = data.group(Group::Joint(k)).collect();
    if all.is_empty() {
        let poses = data.samples.iter().any(|s| s.group == Group::Pose);
        return Err(IdentifyError::MissingGroup {
            joint: name,
            hint: if poses {
                " (the data's pose rows are for the refining methods: refined, compensated)"
            } else {
                ""
            },
        });
    }
    let moving: Vec<LinkIndex> = ends
        .iter()
        .copied()
        .filter(|&e| robot.link_moves_with(e, k))
        .collect();
    if moving.is_empty() {
        return Err(IdentifyError::NoEnd {
            joint: name,
            ends: names(robot, ends),
        });
    }
    check_later_joints_still(robot, k, &all, &data.coupled_joints)?;
    let in_group: Vec<LinkIndex> = moving
        .iter()
        .copied()
        .filter(|&e| all.iter().any(|s| s.point_of(e).is_some()))
        .collect();
    if in_group.is_empty() {
        return Err(IdentifyError::TooFewSamples {
            joint: name,
            usable: 0,
            ends: names(robot, &moving),
        });
    }
    let usable: Vec<&Sample> = all
        .iter()
        .copied()
        .filter(|s| in_group.iter().all(|&e| s.point_of(e).is_some()))
        .collect();
    if usable.len() < 3 {
        return Err(IdentifyError::TooFewSamples {
            joint: name,
            usable: usable.len(),
            ends: names(robot, &in_group),
        });
    }
    check_joint_moves(robot, k, &usable)?;
    Ok(GroupData {
        joint: k,
        ends: in_group,
        usable,
        all,
    })
}

/// Refuses a group of joint `k` (its samples `all`) in which a joint after `k` moves, saying
/// whether it follows `k` exactly and was given through a coupling (`coupled`: the file's
/// coupled joints).
fn check_later_joints_still(
    robot: &Robot,
    k: usize,
    all: &[&Sample],
    coupled: &[String],
) -> Result<(), IdentifyError> {
    for m in 0..robot.dof() {
        if !robot.is_movable_ancestor(k, m) {
            continue;
        }
        let (lo, hi) = extremes(all, m);
        if hi.q[m] - lo.q[m] > STILL_TOLERANCE {
            let joint = robot.movable(m).name.clone();
            return Err(IdentifyError::LaterJointMoves {
                group: robot.movable(k).name.clone(),
                coupled: coupled.contains(&joint),
                joint,
                sample_a: lo.id,
                value_a: lo.q[m],
                sample_b: hi.id,
                value_b: hi.q[m],
                moves_with: super::diagnose::follows(all, k, m, STILL_TOLERANCE),
            });
        }
    }
    Ok(())
}

/// Refuses a group of joint `k` (its usable samples) in which the joint never moves, or, for a
/// revolute joint, takes fewer than three distinct values.
fn check_joint_moves(robot: &Robot, k: usize, usable: &[&Sample]) -> Result<(), IdentifyError> {
    let name = robot.movable(k).name.clone();
    let (lo, hi) = extremes(usable, k);
    if hi.q[k] - lo.q[k] <= STILL_TOLERANCE {
        return Err(IdentifyError::NeverMoves {
            joint: name,
            value: lo.q[k],
        });
    }
    if robot.movable(k).kind.is_rotary() {
        let mut values: Vec<f64> = usable.iter().map(|s| s.q[k]).collect();
        values.sort_by(f64::total_cmp);
        values.dedup_by(|a, b| (*a - *b).abs() <= STILL_TOLERANCE);
        if values.len() < 3 {
            return Err(IdentifyError::TooFewAngles {
                joint: name,
                distinct: values.len(),
            });
        }
    }
    Ok(())
}

/// The samples holding the smallest and largest value of joint `m`.
pub(crate) fn extremes<'a>(samples: &[&'a Sample], m: usize) -> (&'a Sample, &'a Sample) {
    let mut lo = samples[0];
    let mut hi = samples[0];
    for s in samples {
        if s.q[m] < lo.q[m] {
            lo = s;
        }
        if s.q[m] > hi.q[m] {
            hi = s;
        }
    }
    (lo, hi)
}

/// A joint's sweep for a message: `0.00017°` or `0.0024 mm`.
fn sweep_text(motion: Motion, range: f64) -> String {
    match motion {
        Motion::Rotary => format!("{}°", show(range.to_degrees())),
        Motion::Linear => format!("{} mm", show(range * 1e3)),
    }
}

/// An uncertainty of a direction for a message.
fn angle_text(sd_rad: f64) -> String {
    if sd_rad.is_finite() && sd_rad.to_degrees() < 180.0 {
        format!("direction uncertain by ±{}°", show(sd_rad.to_degrees()))
    } else {
        "direction not determined at all".to_string()
    }
}

/// What the fit's uncertainties are judged against, for a message.
fn residual_text(fit: &JointFitResult) -> String {
    match fit.orientation_residual_rad {
        Some(r) => format!(
            "against an orientation residual of {}° RMS",
            show(r.to_degrees())
        ),
        None if fit.residual_rms_m < RESIDUAL_FLOOR_M => format!(
            "against a fit residual of {} mm (taken as at least {} mm, the numerical floor)",
            show(fit.residual_rms_m * 1e3),
            show(RESIDUAL_FLOOR_M * 1e3)
        ),
        None => format!(
            "against a fit residual of {} mm RMS",
            show(fit.residual_rms_m * 1e3)
        ),
    }
}

/// Judges the fit `result` of joint `k` (see the module docs): the outlier its most influential
/// sample may be, a point on the axis, the scale of the joint values, determinacy; and, when the
/// fit fails, whether one sample is to blame (refitting without it with `fit`).
pub(crate) fn verdict(
    robot: &Robot,
    input: &FitInput<'_>,
    result: &JointFitResult,
    fit: &mut impl FnMut(&FitInput<'_>) -> Result<JointFitResult, IdentifyError>,
) -> Result<(), IdentifyError> {
    let verdict = judge(robot, input, result);
    let n = input.points.len();
    let n_par = fit_parameters(robot.movable_motion(input.k));
    let refit_dof = (3 * n.saturating_sub(1)).saturating_sub(n_par);
    match &verdict {
        // A fit that passed: its most influential sample, from the linearised fit without it.
        Ok(()) => {
            if refit_dof >= OUTLIER_MIN_DOF
                && let Some(l) = result.leave_one_out
                && l.off_m > OUTLIER_FACTOR * l.sigma_m
            {
                return Err(outlier_error(robot, input, l, result.radius_m.is_some()));
            }
        }
        // A fit that failed: is one sample to blame? Refit without the worst.
        Err(_) => {
            if refit_dof >= 1
                && let Some(outlier) = diagnose_outlier(robot, input, result, fit)
            {
                return Err(outlier);
            }
        }
    }
    verdict
}

/// Whether the fit of joint `input.k` is determined by its data and traces a proper circle.
fn judge(robot: &Robot, input: &FitInput<'_>, fit: &JointFitResult) -> Result<(), IdentifyError> {
    check_circle(robot, input, fit)?;
    check_scale(robot, input.k, fit)?;
    check_determined(robot, input, fit)
}

/// Refuses a circle fit whose radius is within three times its residual: the point lies on the
/// axis (or the joint values do not match the points).
fn check_circle(
    robot: &Robot,
    input: &FitInput<'_>,
    fit: &JointFitResult,
) -> Result<(), IdentifyError> {
    let Some(radius) = fit.radius_m else {
        return Ok(());
    };
    if !(radius.is_nan() || radius <= (3.0 * fit.residual_rms_m).max(1e-6)) {
        return Ok(());
    }
    let n = input.points.len() as f64;
    let mean = input.points.iter().sum::<Vector3<f64>>() / n;
    let spread = (input
        .points
        .iter()
        .map(|p| (p - mean).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    let ends = names(robot, &input.group.ends);
    let quoted: Vec<String> = ends.split(", ").map(|e| format!("'{e}'")).collect();
    Err(IdentifyError::PointOnAxis {
        joint: robot.movable(input.k).name.clone(),
        to_move: format!(
            "{} {}",
            if quoted.len() == 1 { "end" } else { "ends" },
            quoted.join(" and ")
        ),
        ends,
        radius_mm: radius * 1e3,
        residual_mm: fit.residual_rms_m * 1e3,
        spread_mm: spread * 1e3,
        least_offset_mm: crate::identify::least_offset_m(fit.residual_rms_m) * 1e3,
    })
}

/// Refuses a fit whose resolved motion per unit joint value is not 1 (a wrong unit). Only when
/// the motion itself is resolved: else the direction check refuses the fit.
fn check_scale(robot: &Robot, k: usize, fit: &JointFitResult) -> Result<(), IdentifyError> {
    if let Some(scale) = fit.scale
        && std::f64::consts::SQRT_2 * fit.scale_sd <= MAX_DIRECTION_SD_RAD
        && !crate::check::within(
            (scale - 1.0).abs(),
            0.0,
            SCALE_TOLERANCE.max(3.0 * fit.scale_sd),
        )
    {
        let rotary = fit.orientation_residual_rad.is_some();
        return Err(IdentifyError::ScaleMismatch {
            joint: robot.movable(k).name.clone(),
            what: if rotary { "plates turn" } else { "points move" },
            scale,
            unit: if rotary { "rad" } else { "m" },
            one: if rotary {
                "turns them 1 rad per rad"
            } else {
                "moves them 1 m per m"
            },
        });
    }
    Ok(())
}

/// What else helps a circle fit whose point lies closer to the axis than the least offset
/// ([`crate::identify::least_offset_m`]): `; or give end 'E' an offset of at least N mm across
/// the axis (it lies R mm from it)`; nothing for a line fit or a point far enough out.
pub(super) fn offset_advice(robot: &Robot, input: &FitInput<'_>, fit: &JointFitResult) -> String {
    let least = crate::identify::least_offset_m(fit.residual_rms_m);
    match fit.radius_m {
        Some(r) if r.is_finite() && r < least => {
            let ends: Vec<String> = names(robot, &input.group.ends)
                .split(", ")
                .map(|e| format!("'{e}'"))
                .collect();
            format!(
                "; or give {} {} an offset of at least {} mm across the axis (it lies {:.1} mm from it)",
                if ends.len() == 1 { "end" } else { "ends" },
                ends.join(" and "),
                show(least * 1e3),
                r * 1e3
            )
        }
        _ => String::new(),
    }
}

/// Refuses a fit whose axis direction or location its data cannot determine.
fn check_determined(
    robot: &Robot,
    input: &FitInput<'_>,
    fit: &JointFitResult,
) -> Result<(), IdentifyError> {
    let k = input.k;
    let joint = robot.movable(k);
    let sweep = || {
        let (lo, hi) = extremes(&input.group.usable, k);
        sweep_text(robot.movable_motion(k), hi.q[k] - lo.q[k])
    };
    if !crate::check::within(fit.direction_sd_rad, 0.0, MAX_DIRECTION_SD_RAD) {
        return Err(IdentifyError::Undetermined {
            joint: joint.name.clone(),
            quantity: "direction",
            reason: format!(
                "the sweep of {} over {} samples cannot determine the axis: {} {} (at most ±{}° is accepted); {}",
                sweep(),
                input.points.len(),
                angle_text(fit.direction_sd_rad),
                residual_text(fit),
                show(MAX_DIRECTION_SD_RAD.to_degrees()),
                super::diagnose::sweep_advice(
                    robot,
                    k,
                    &input.points,
                    offset_advice(robot, input, fit),
                    fit
                )
            ),
        });
    }
    if let Some(loc) = fit.location_sd_m
        && !crate::check::within(loc, 0.0, MAX_LOCATION_SD_M)
    {
        let location = if loc.is_finite() {
            format!("location uncertain by ±{} mm", show(loc * 1e3))
        } else {
            "location not determined at all".to_string()
        };
        return Err(IdentifyError::Undetermined {
            joint: joint.name.clone(),
            quantity: "location",
            reason: format!(
                "the sweep of {} over {} samples cannot locate the axis: {location} against a fit residual of {} mm RMS (at most ±{} mm is accepted); {}",
                sweep(),
                input.points.len(),
                show(fit.residual_rms_m * 1e3),
                show(MAX_LOCATION_SD_M * 1e3),
                super::diagnose::sweep_advice(
                    robot,
                    k,
                    &input.points,
                    offset_advice(robot, input, fit),
                    fit
                )
            ),
        });
    }
    Ok(())
}

/// Parameters of a joint's fit (for residual degrees of freedom).
fn fit_parameters(motion: Motion) -> usize {
    match motion {
        Motion::Rotary => 7,
        Motion::Linear => 5,
    }
}

/// The outlier error for sample `l.index` of the usable samples of `input`'s group, against
/// the line or `circle` fitted to the others.
fn outlier_error(
    robot: &Robot,
    input: &FitInput<'_>,
    l: LeaveOneOut,
    circle: bool,
) -> IdentifyError {
    let g = input.group;
    let sample = g.usable[l.index];
    IdentifyError::Outlier {
        joint: robot.movable(input.k).name.clone(),
        sample: sample.id,
        lines: g
            .ends
            .iter()
            .filter_map(|&e| sample.point_of(e))
            .map(|p| p.line)
            .collect(),
        shape: if circle { "circle" } else { "line" },
        others: input.points.len() - 1,
        off_mm: l.off_m * 1e3,
        sigma_mm: l.sigma_m * 1e3,
    }
}

/// For a fit that failed its checks: leaves out the sample farthest from it and refits; the
/// outlier error when the refit passes the checks and the sample lies more than
/// [`DIAGNOSIS_OUTLIER_FACTOR`] standard deviations of its residual from it, else `None`.
fn diagnose_outlier(
    robot: &Robot,
    input: &FitInput<'_>,
    result: &JointFitResult,
    fit: &mut impl FnMut(&FitInput<'_>) -> Result<JointFitResult, IdentifyError>,
) -> Option<IdentifyError> {
    let worst = result
        .deviations_m
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))?
        .0;
    let g = input.group;
    let reduced = GroupData {
        joint: g.joint,
        ends: g.ends.clone(),
        usable: without(&g.usable, worst),
        all: g.all.clone(),
    };
    let reduced_input = FitInput {
        k: input.k,
        group: &reduced,
        joints: input.joints,
        points: without(&input.points, worst),
        values: without(&input.values, worst),
    };
    let refit = fit(&reduced_input).ok()?;
    judge(robot, &reduced_input, &refit).ok()?;
    let off = (refit.predict(input.values[worst]) - input.points[worst]).norm();
    if off.is_nan() || off <= DIAGNOSIS_OUTLIER_FACTOR * refit.sigma_m {
        return None;
    }
    let l = LeaveOneOut {
        index: worst,
        off_m: off,
        sigma_m: refit.sigma_m,
    };
    Some(outlier_error(robot, input, l, refit.radius_m.is_some()))
}

/// `v` without its element `i`.
fn without<T: Copy>(v: &[T], i: usize) -> Vec<T> {
    v.iter()
        .enumerate()
        .filter(|&(j, _)| j != i)
        .map(|(_, x)| *x)
        .collect()
}

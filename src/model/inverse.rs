//! The inverse of a CPC model's geometry (docs/MATH.md §1, "The inverse"): the joint values
//! that bring target points where they are sent, by damped least squares (Levenberg–Marquardt
//! on the points' residual) from a start such as the nominal solution, every value kept within
//! its joint's range. A target the model cannot reach within the ranges, or a solution at which
//! the targets' motion loses a direction (a singularity), is refused with the reason.

use nalgebra::{DMatrix, DVector, Point3, Vector3};

use crate::model::cpc::{AxisKind, CpcModel};
use crate::model::robot::JointRange;

/// One end sent to a point of the measurement frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointTarget {
    /// The end's index in the model.
    pub end: usize,
    pub point: Point3<f64>,
}

/// How close the solution must bring every target, m (1e-9 mm).
pub const REACHED_M: f64 = 1e-12;
/// The smallest singular value of the targets' Jacobian, relative to its largest, at which a
/// solution is not singular.
pub const SINGULAR_RCOND: f64 = 1e-8;
/// Most iterations of the descent.
const MAX_ITERATIONS: usize = 500;

/// Why there are no joint values for the targets.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InverseError {
    #[error("end index {0} is not an end of the model")]
    NoSuchEnd(usize),
    #[error("end '{end}' is measured in the measurement frame: no joint moves it")]
    Fixed { end: String },
    #[error("the start has {given} joint values and the ranges {ranges}, the model {dof} joints")]
    Shape {
        given: usize,
        ranges: usize,
        dof: usize,
    },
    #[error(
        "unreachable: end '{end}' stays {} mm from its target{}",
        crate::check::show(*.miss_mm),
        limits_text(.at_limits)
    )]
    Unreachable {
        end: String,
        miss_mm: f64,
        /// The joints at a limit of their range where the descent stopped.
        at_limits: Vec<String>,
    },
    #[error(
        "singular: at the solution the targets move along only {rank} of their {wanted} directions (relative singular value {}): a small error of a target would need a large joint motion",
        crate::check::show(*.relative_singular_value)
    )]
    Singular {
        rank: usize,
        wanted: usize,
        relative_singular_value: f64,
    },
}

fn limits_text(joints: &[String]) -> String {
    match joints.is_empty() {
        true => " (out of reach)".to_string(),
        false => format!(
            " with {} at a limit of its range: outside the joints' ranges",
            joints.join(", ")
        ),
    }
}

/// The joint values, within `ranges` (one per joint), that bring every target of `targets` to
/// its point under `model`, found from `start`.
pub fn inverse(
    model: &CpcModel,
    ranges: &[JointRange],
    targets: &[PointTarget],
    start: &[f64],
) -> Result<Vec<f64>, InverseError> {
    check_shape(model, ranges, targets, start)?;
    let clamp = |q: &mut [f64]| {
        for (v, r) in q.iter_mut().zip(ranges) {
            *v = v.clamp(r.lower, r.upper);
        }
    };
    let mut q = start.to_vec();
    clamp(&mut q);
    let mut residual = residuals(model, targets, &q);
    let mut lambda = 1e-3;
    for _ in 0..MAX_ITERATIONS {
        if max_miss(&residual) <= REACHED_M {
            break;
        }
        let j = jacobian(model, targets, &q);
        let jt = j.transpose();
        let normal = &jt * &j;
        let gradient = &jt * &residual;
        let scale = normal.diagonal().max().max(1e-12);
        let mut accepted = false;
        for _ in 0..30 {
            let damped = &normal + DMatrix::identity(q.len(), q.len()) * (lambda * scale);
            let Some(step) = damped.cholesky().map(|c| c.solve(&gradient)) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial: Vec<f64> = q.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
            clamp(&mut trial);
            let r = residuals(model, targets, &trial);
            if r.norm_squared() < residual.norm_squared() {
                (q, residual) = (trial, r);
                lambda = (lambda / 3.0).max(1e-15);
                accepted = true;
                break;
            }
            lambda *= 3.0;
        }
        if !accepted {
            break;
        }
    }
    if max_miss(&residual) > REACHED_M {
        return Err(unreachable(model, ranges, targets, &q, &residual));
    }
    check_singular(&jacobian(model, targets, &q), targets.len())?;
    Ok(q)
}

/// Refuses targets, a start or ranges that do not fit `model`.
fn check_shape(
    model: &CpcModel,
    ranges: &[JointRange],
    targets: &[PointTarget],
    start: &[f64],
) -> Result<(), InverseError> {
    if start.len() != model.dof() || ranges.len() != model.dof() {
        return Err(InverseError::Shape {
            given: start.len(),
            ranges: ranges.len(),
            dof: model.dof(),
        });
    }
    for t in targets {
        let end = model
            .ends
            .get(t.end)
            .ok_or(InverseError::NoSuchEnd(t.end))?;
        if end.joint.is_none() {
            return Err(InverseError::Fixed {
                end: end.name.clone(),
            });
        }
    }
    Ok(())
}

/// Target minus modelled point, stacked per target, m.
fn residuals(model: &CpcModel, targets: &[PointTarget], q: &[f64]) -> DVector<f64> {
    let points = model.end_points(q);
    let mut r = DVector::zeros(3 * targets.len());
    for (i, t) in targets.iter().enumerate() {
        let d = t.point - points[t.end];
        r.fixed_rows_mut::<3>(3 * i).copy_from(&d);
    }
    r
}

/// The largest distance of a target from its point, m.
fn max_miss(residual: &DVector<f64>) -> f64 {
    (0..residual.len() / 3)
        .map(|i| residual.fixed_rows::<3>(3 * i).norm())
        .fold(0.0, f64::max)
}

/// `∂ point / ∂ q` of every target (3 rows each): a revolute joint turns the point about its
/// axis line, a prismatic one moves it along its axis; joints not on the end's chain, not at
/// all.
fn jacobian(model: &CpcModel, targets: &[PointTarget], q: &[f64]) -> DMatrix<f64> {
    let frames = model.world_from_joint(q);
    let points = model.end_points(q);
    let mut j = DMatrix::zeros(3 * targets.len(), model.dof());
    for (i, t) in targets.iter().enumerate() {
        let mut at = model.ends[t.end].joint;
        while let Some(k) = at {
            let joint = &model.joints[k];
            let dir = frames[k].rotation * Vector3::z() * joint.sign;
            let column = match joint.kind {
                AxisKind::Revolute => {
                    dir.cross(&(points[t.end].coords - frames[k].translation.vector))
                }
                AxisKind::Prismatic => dir,
            };
            j.fixed_view_mut::<3, 1>(3 * i, k).copy_from(&column);
            at = joint.parent;
        }
    }
    j
}

/// Refuses a solution at which the targets' Jacobian `j` loses a direction: fewer independent
/// directions than the targets ask (3 each, at most the joints).
fn check_singular(j: &DMatrix<f64>, targets: usize) -> Result<(), InverseError> {
    let wanted = (3 * targets).min(j.ncols());
    let sv = j.clone().svd(false, false).singular_values;
    let largest = sv.max();
    let mut sorted: Vec<f64> = sv.iter().copied().collect();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let rank = sorted
        .iter()
        .filter(|s| **s > SINGULAR_RCOND * largest)
        .count();
    if largest > 0.0 && rank >= wanted {
        return Ok(());
    }
    Err(InverseError::Singular {
        rank,
        wanted,
        relative_singular_value: sorted
            .get(wanted.saturating_sub(1))
            .map_or(0.0, |s| s / largest.max(f64::MIN_POSITIVE)),
    })
}

/// The unreachable error: the end farthest from its target, and the joints at their limits.
fn unreachable(
    model: &CpcModel,
    ranges: &[JointRange],
    targets: &[PointTarget],
    q: &[f64],
    residual: &DVector<f64>,
) -> InverseError {
    let (i, miss) = (0..targets.len())
        .map(|i| (i, residual.fixed_rows::<3>(3 * i).norm()))
        .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    let at_limits = (q.iter().zip(ranges).enumerate())
        .filter(|(_, (v, r))| {
            let tol = 1e-9 * (r.upper - r.lower).abs().max(1.0);
            (*v - r.lower).abs() <= tol || (r.upper - *v).abs() <= tol
        })
        .map(|(k, _)| model.joints[k].name.clone())
        .collect();
    InverseError::Unreachable {
        end: model.ends[targets[i].end].name.clone(),
        miss_mm: miss * 1e3,
        at_limits,
    }
}

#[cfg(test)]
mod tests;

//! The inverse of a CPC model's geometry (docs/MATH.md §1, "The inverse"): the joint values
//! that bring target points where they are sent, by damped least squares (Levenberg–Marquardt
//! on the points' residual) from a start such as the nominal solution, every value kept within
//! its joint's range. A target the model cannot reach within the ranges, or a solution at which
//! the targets' motion loses a direction (a singularity), is refused with the reason.

use nalgebra::{DMatrix, DVector, Matrix3, Point3, UnitQuaternion, Vector3};

use crate::model::cpc::{AxisKind, CpcModel};
use crate::model::robot::JointRange;

/// One end sent to a point of the measurement frame, and, where it is held, an orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointTarget {
    /// The end's index in the model.
    pub end: usize,
    pub point: Point3<f64>,
    /// The orientation the end's frame (its last joint's frame, moved) must have in the
    /// measurement frame (`None`: any).
    pub orientation: Option<UnitQuaternion<f64>>,
}

impl PointTarget {
    /// End `end` sent to `point`, in any orientation.
    pub fn at(end: usize, point: Point3<f64>) -> PointTarget {
        PointTarget {
            end,
            point,
            orientation: None,
        }
    }
}

/// The length an orientation residual of one radian counts as in the descent, m: a lever of
/// a tool's size.
const ORIENTATION_LEVER_M: f64 = 0.1;

/// How close the solution must bring every target, m (1e-9 mm).
pub const REACHED_M: f64 = 1e-12;
/// How close it must bring every held orientation, rad.
pub const REACHED_RAD: f64 = 1e-12;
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
        "unreachable: end '{end}' stays {} mm from its target{}{}",
        crate::check::show(*.miss_mm),
        turned_text(*.turned_deg),
        limits_text(.at_limits)
    )]
    Unreachable {
        end: String,
        miss_mm: f64,
        /// The largest angle of a held orientation from its target, when one is missed, deg.
        turned_deg: Option<f64>,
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

fn turned_text(deg: Option<f64>) -> String {
    deg.map_or(String::new(), |d| {
        format!(
            " and turned {} deg from its orientation",
            crate::check::show(d)
        )
    })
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
        if reached(targets, &residual) {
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
    if !reached(targets, &residual) {
        return Err(unreachable(model, ranges, targets, &q, &residual));
    }
    check_singular(&jacobian(model, targets, &q))?;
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

/// The rows of each target in the stacked residual and Jacobian: 3 for its point, 3 more for
/// its orientation when held; each target's first row.
fn rows(targets: &[PointTarget]) -> (usize, Vec<usize>) {
    let mut at = Vec::with_capacity(targets.len());
    let mut n = 0;
    for t in targets {
        at.push(n);
        n += if t.orientation.is_some() { 6 } else { 3 };
    }
    (n, at)
}

/// Target minus modelled point, m, and for a held orientation the rotation from the modelled
/// one to the target's (its axis-angle vector, in the measurement frame) times
/// [`ORIENTATION_LEVER_M`], stacked per target.
fn residuals(model: &CpcModel, targets: &[PointTarget], q: &[f64]) -> DVector<f64> {
    let points = model.end_points(q);
    let moved = model.world_from_moved(q);
    let (n, at) = rows(targets);
    let mut r = DVector::zeros(n);
    for (t, &i) in targets.iter().zip(&at) {
        let d = t.point - points[t.end];
        r.fixed_rows_mut::<3>(i).copy_from(&d);
        if let (Some(wanted), Some(k)) = (t.orientation, model.ends[t.end].joint) {
            let turn = (wanted * moved[k].rotation.inverse()).scaled_axis();
            r.fixed_rows_mut::<3>(i + 3)
                .copy_from(&(turn * ORIENTATION_LEVER_M));
        }
    }
    r
}

/// The largest distance of a target from its point, m, and the largest angle of a held
/// orientation from its target, rad.
fn misses(targets: &[PointTarget], residual: &DVector<f64>) -> (f64, f64) {
    let (_, at) = rows(targets);
    let mut miss = (0.0f64, 0.0f64);
    for (t, &i) in targets.iter().zip(&at) {
        miss.0 = miss.0.max(residual.fixed_rows::<3>(i).norm());
        if t.orientation.is_some() {
            miss.1 = miss
                .1
                .max(residual.fixed_rows::<3>(i + 3).norm() / ORIENTATION_LEVER_M);
        }
    }
    miss
}

/// Whether every target is reached.
fn reached(targets: &[PointTarget], residual: &DVector<f64>) -> bool {
    let (m, rad) = misses(targets, residual);
    m <= REACHED_M && rad <= REACHED_RAD
}

/// `∂ residual / ∂ q`'s negative of every target: per point 3 rows (a revolute joint turns the
/// point about its axis line, a prismatic one moves it along its axis), per held orientation 3
/// more (a revolute joint turns the frame about its axis: the turn's effect on the residual's
/// rotation vector through the inverse right Jacobian of SO(3) at it, times
/// [`ORIENTATION_LEVER_M`]); joints not on the end's chain, not at all.
fn jacobian(model: &CpcModel, targets: &[PointTarget], q: &[f64]) -> DMatrix<f64> {
    let frames = model.world_from_joint(q);
    let moved = model.world_from_moved(q);
    let points = model.end_points(q);
    let (n, at) = rows(targets);
    let mut j = DMatrix::zeros(n, model.dof());
    for (t, &i) in targets.iter().zip(&at) {
        let turn_rows = match (t.orientation, model.ends[t.end].joint) {
            (Some(wanted), Some(k)) => {
                let phi = (wanted * moved[k].rotation.inverse()).scaled_axis();
                inverse_right_jacobian(&phi) * ORIENTATION_LEVER_M
            }
            _ => Matrix3::zeros(),
        };
        let mut chain = model.ends[t.end].joint;
        while let Some(k) = chain {
            let joint = &model.joints[k];
            let dir = frames[k].rotation * Vector3::z() * joint.sign;
            let column = match joint.kind {
                AxisKind::Revolute => {
                    dir.cross(&(points[t.end].coords - frames[k].translation.vector))
                }
                AxisKind::Prismatic => dir,
            };
            j.fixed_view_mut::<3, 1>(i, k).copy_from(&column);
            if t.orientation.is_some() && joint.kind == AxisKind::Revolute {
                j.fixed_view_mut::<3, 1>(i + 3, k)
                    .copy_from(&(turn_rows * dir));
            }
            chain = joint.parent;
        }
    }
    j
}

/// The inverse right Jacobian of SO(3) at rotation vector `phi`: how `log(R · exp(−δ))`
/// changes with a small turn `δ` (`−J_r⁻¹(φ) δ`), docs/MATH.md §1, "The inverse".
fn inverse_right_jacobian(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta = phi.norm();
    let k = phi.cross_matrix();
    // (1/θ² − (1 + cos θ)/(2 θ sin θ)), with its series 1/12 + θ²/720 near 0.
    let c = if theta < 1e-4 {
        1.0 / 12.0 + theta * theta / 720.0
    } else {
        1.0 / (theta * theta) - (1.0 + theta.cos()) / (2.0 * theta * theta.sin())
    };
    Matrix3::identity() + k * 0.5 + k * k * c
}

/// Refuses a solution at which the targets' Jacobian `j` loses a direction: fewer independent
/// directions than the targets ask (3 each, 3 more for a held orientation, at most the joints).
fn check_singular(j: &DMatrix<f64>) -> Result<(), InverseError> {
    let wanted = j.nrows().min(j.ncols());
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

/// The unreachable error: the end farthest from its target (or from its orientation, when
/// every point is reached), and the joints at their limits.
fn unreachable(
    model: &CpcModel,
    ranges: &[JointRange],
    targets: &[PointTarget],
    q: &[f64],
    residual: &DVector<f64>,
) -> InverseError {
    let (_, at) = rows(targets);
    let (i, miss) = (at.iter().enumerate())
        .map(|(i, &r)| (i, residual.fixed_rows::<3>(r).norm()))
        .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    let at_limits = (q.iter().zip(ranges).enumerate())
        .filter(|(_, (v, r))| {
            let tol = 1e-9 * (r.upper - r.lower).abs().max(1.0);
            (*v - r.lower).abs() <= tol || (r.upper - *v).abs() <= tol
        })
        .map(|(k, _)| model.joints[k].name.clone())
        .collect();
    let (_, turned_rad) = misses(targets, residual);
    InverseError::Unreachable {
        end: model.ends[targets[i].end].name.clone(),
        miss_mm: miss * 1e3,
        turned_deg: (turned_rad > REACHED_RAD).then_some(turned_rad.to_degrees()),
        at_limits,
    }
}

#[cfg(test)]
mod tests;

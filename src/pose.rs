//! The paper's pose-based baselines (MATH.md §4), calibrated base first like Method-I:
//!
//! * the orientation step, shared by both: a revolute joint's axis comes from the measured plate
//!   orientations alone. In the previous joint's moved frame every relative rotation
//!   `R_j·R_iᵀ` of a plate turns about `b` by `s·(q_j − q_i)`, so its rotation vector is
//!   `s·b·Δq`; the least-squares direction over all sample pairs (and every plate that moves
//!   with the joint) is `Σ Δq·r / Σ Δq²`, and the sign rule makes `b_z ≥ 0`;
//! * **Method-III** (`pose-joint`, after Shih et al. 1995): with the rotation fixed, the plate
//!   position in the previous joint's moved frame satisfies `V_Rᵀ·t_j = l + Rot_z(s·q_j)·y`,
//!   linear in `(l_x, l_y, y)`, solved joint by joint;
//! * **Method-II** (`pose-all`, after Zhuang and Roth 1993/95): with every rotation fixed, every
//!   measured position is linear in all translation parameters of all joints and ends, solved in
//!   one least-squares problem over all calibration rows.
//!
//! Prismatic joints have no orientation signal: both use Method-I's line fit for them. Both need
//! the plate orientations (`qw,qx,qy,qz`) of the measurement file.

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, UnitQuaternion, Vector2, Vector3};

use crate::cpc::{AxisKind, CpcModel, rotation_from_axis};
use crate::fit::{JointFitResult, fit_line};
use crate::identify::{FitInput, Identification, IdentifyError, base_first, chain_frame};
use crate::measurement::{Group, MeasurementSet};
use crate::robot::Robot;

/// The axis of revolute joint `input.k` from plate orientations: `(b, s)` with `b_z ≥ 0`.
fn orientation_axis(
    robot: &Robot,
    input: &FitInput<'_>,
) -> Result<(Vector3<f64>, f64), IdentifyError> {
    let k = input.k;
    let joint = robot.movable(k);
    let parent = robot.movable_parent(k);
    let mut num = Vector3::zeros();
    let mut den = 0.0;
    for &e in &input.group.ends {
        // Plate orientations in {(k-1)'}, with the joint value.
        let mut rotations: Vec<(f64, UnitQuaternion<f64>)> = Vec::new();
        for s in &input.group.usable {
            let p = s.point_of(e).expect("usable sample measures the end");
            let Some(world_from_plate) = p.world_from_plate_rotation else {
                return Err(IdentifyError::NoOrientation {
                    joint: joint.name.clone(),
                    end: robot.links()[e].name.clone(),
                    sample: s.id,
                });
            };
            let frame = chain_frame(input.joints, parent, &s.q);
            rotations.push((s.q[k], frame.rotation.inverse() * world_from_plate));
        }
        for (i, (qi, ri)) in rotations.iter().enumerate() {
            for (qj, rj) in &rotations[i + 1..] {
                let dq = qj - qi;
                if dq.abs() < 1e-9 || dq.abs() > 0.9 * std::f64::consts::PI {
                    continue;
                }
                num += (rj * ri.inverse()).scaled_axis() * dq;
                den += dq * dq;
            }
        }
    }
    let d = (num / den.max(1e-300))
        .try_normalize(1e-12)
        .ok_or(IdentifyError::Degenerate {
            joint: joint.name.clone(),
            what: "orientation",
        })?;
    Ok(if d.z < 0.0 { (-d, -1.0) } else { (d, 1.0) })
}

/// Method-III's translation step for a revolute joint whose rotation is known.
fn joint_translation(
    input: &FitInput<'_>,
    axis: Vector3<f64>,
    sign: f64,
    name: &str,
) -> Result<JointFitResult, IdentifyError> {
    let v_r = rotation_from_axis(&axis);
    let n = input.points.len();
    let mut a = DMatrix::zeros(3 * n, 5);
    let mut u = DVector::zeros(3 * n);
    for (j, (t, q)) in input.points.iter().zip(&input.values).enumerate() {
        let w = v_r.transpose() * t;
        let (sn, c) = (sign * q).sin_cos();
        let r = 3 * j;
        // u = (lx, ly, 0) + Rot_z(s q)·y
        a[(r, 0)] = 1.0;
        a[(r, 2)] = c;
        a[(r, 3)] = -sn;
        a[(r + 1, 1)] = 1.0;
        a[(r + 1, 2)] = sn;
        a[(r + 1, 3)] = c;
        a[(r + 2, 4)] = 1.0;
        u[r] = w.x;
        u[r + 1] = w.y;
        u[r + 2] = w.z;
    }
    let x = a
        .clone()
        .svd(true, true)
        .solve(&u, 1e-12)
        .map_err(|_| IdentifyError::Degenerate {
            joint: name.to_string(),
            what: "translation",
        })?;
    let residual = (&a * &x - &u).norm_squared() / n as f64;
    Ok(JointFitResult {
        axis,
        offset_m: Vector2::new(x[0], x[1]),
        sign,
        point_m: Vector3::new(x[2], x[3], x[4]),
        residual_rms_m: residual.sqrt(),
        radius_m: Some(x[2].hypot(x[3])),
    })
}

/// Method-III: orientation step, then translations joint by joint.
pub fn pose_joint_method(
    robot: &Robot,
    data: &MeasurementSet,
) -> Result<Identification, IdentifyError> {
    base_first(robot, data, |input| {
        let joint = robot.movable(input.k);
        if joint.kind.is_rotary() {
            let (axis, sign) = orientation_axis(robot, input)?;
            joint_translation(input, axis, sign, &joint.name)
        } else {
            fit_line(&input.points, &input.values).ok_or(IdentifyError::Degenerate {
                joint: joint.name.clone(),
                what: "line",
            })
        }
    })
}

/// Method-II: the rotations of Method-III, then every translation parameter of every joint and
/// end at once, by linear least squares over all calibration rows.
pub fn pose_all_method(
    robot: &Robot,
    data: &MeasurementSet,
) -> Result<Identification, IdentifyError> {
    let mut id = pose_joint_method(robot, data)?;
    let model = &id.model;
    // Unknowns: (l_x, l_y) of every revolute joint, then y of every end.
    let mut col = vec![None; model.joints.len()];
    let mut n_unknowns = 0;
    for (k, j) in model.joints.iter().enumerate() {
        if j.kind == AxisKind::Revolute {
            col[k] = Some(n_unknowns);
            n_unknowns += 2;
        }
    }
    let end_col: Vec<usize> = (0..model.ends.len()).map(|e| n_unknowns + 3 * e).collect();
    n_unknowns += 3 * model.ends.len();
    let rows: Vec<(usize, &[f64], Vector3<f64>)> = data
        .samples
        .iter()
        .filter(|s| s.group != Group::Test)
        .flat_map(|s| {
            s.points.iter().filter_map(move |p| {
                let e = model.end_index(&robot.links()[p.end].name)?;
                Some((e, s.q.as_slice(), p.point_in_world.coords))
            })
        })
        .collect();
    let mut a = DMatrix::zeros(3 * rows.len(), n_unknowns);
    let mut b = DVector::zeros(3 * rows.len());
    for (r, (e, q, p)) in rows.iter().enumerate() {
        // The chain of the end, root first.
        let mut chain = Vec::new();
        let mut cur = model.ends[*e].joint;
        while let Some(c) = cur {
            chain.push(c);
            cur = model.joints[c].parent;
        }
        chain.reverse();
        let mut rot = Matrix3::identity();
        let mut known = Vector3::zeros();
        let mut block = DMatrix::zeros(3, n_unknowns);
        for &k in &chain {
            let j = &model.joints[k];
            let r_v = rotation_from_axis(&j.axis).into_inner();
            let frame: Matrix3<f64> = rot * r_v;
            if let Some(c) = col[k] {
                block
                    .fixed_view_mut::<3, 1>(0, c)
                    .copy_from(&frame.column(0));
                block
                    .fixed_view_mut::<3, 1>(0, c + 1)
                    .copy_from(&frame.column(1));
            }
            rot = frame;
            match j.kind {
                AxisKind::Revolute => {
                    rot *=
                        Rotation3::from_axis_angle(&Vector3::z_axis(), j.sign * q[k]).into_inner();
                }
                AxisKind::Prismatic => known += rot * Vector3::z() * (j.sign * q[k]),
            }
        }
        block.fixed_view_mut::<3, 3>(0, end_col[*e]).copy_from(&rot);
        a.view_mut((3 * r, 0), (3, n_unknowns)).copy_from(&block);
        let rhs = p - known;
        b.fixed_rows_mut::<3>(3 * r).copy_from(&rhs);
    }
    let x = a
        .clone()
        .svd(true, true)
        .solve(&b, 1e-12)
        .map_err(|_| IdentifyError::Degenerate {
            joint: "all joints".into(),
            what: "translation",
        })?;
    let residual = ((&a * &x - &b).norm_squared() / rows.len().max(1) as f64).sqrt();
    let mut model: CpcModel = id.model.clone();
    for (k, j) in model.joints.iter_mut().enumerate() {
        if let Some(c) = col[k] {
            j.offset_m = Vector2::new(x[c], x[c + 1]);
        }
    }
    for (e, end) in model.ends.iter_mut().enumerate() {
        let c = end_col[e];
        end.point_m = Vector3::new(x[c], x[c + 1], x[c + 2]);
    }
    for f in id.fits.iter_mut() {
        if f.kind == AxisKind::Revolute {
            f.residual_rms_m = residual;
        }
    }
    id.model = model;
    Ok(id)
}

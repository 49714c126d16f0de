//! The paper's pose-based baselines (docs/MATH.md §4), calibrated base first like Method-I:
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
//!
//! Determinacy (see [`crate::identify::checks`] for the bounds). The orientation step predicts the
//! standard error of its direction from the spread of the joint values and the residual of the
//! relative rotations (`σ_R² / Σ(q − q̄)²` per component, `σ_R` the per-plate orientation noise
//! it implies, at least [`ORIENTATION_FLOOR_RAD`]); the translation step predicts that of the
//! axis location from its design and residual, like the circle fit. Method-II's joint solve is
//! refused when its design is rank deficient (relative singular value below
//! [`POSE_ALL_RCOND`]), naming the parameters of the undetermined direction.

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, SMatrix, UnitQuaternion, Vector2, Vector3};

use crate::identify::base_first::{base_first, chain_frame};
use crate::identify::checks::FitInput;
use crate::identify::fit::{JointFitResult, RESIDUAL_FLOOR_M, inverse_normal, leave_one_out};
use crate::identify::point::point_fit;
use crate::identify::{Identification, IdentifyError, check_model};
use crate::measure::measurement::{Group, MeasurementSet};
use crate::model::cpc::{AxisKind, CpcModel};
use crate::model::geometry::rotation_from_axis;
use crate::model::robot::{LinkIndex, Robot};

/// The smallest per-plate orientation noise the orientation step's standard error assumes, rad.
pub const ORIENTATION_FLOOR_RAD: f64 = 1e-9;
/// Smallest relative singular value (smallest over largest) of Method-II's joint design.
pub const POSE_ALL_RCOND: f64 = 1e-10;

/// The orientation step's axis with its predicted standard error.
struct OrientationAxis {
    axis: Vector3<f64>,
    sign: f64,
    direction_sd_rad: f64,
    /// The per-plate orientation noise implied by the residual, rad.
    residual_rad: f64,
    /// The plates' rotation per unit joint value (1 when the values match), and its standard
    /// error.
    scale: f64,
    scale_sd: f64,
}

/// The axis of revolute joint `input.k` from plate orientations: `(b, s)` with `b_z ≥ 0`, and
/// its predicted standard error.
fn orientation_axis(robot: &Robot, input: &FitInput<'_>) -> Result<OrientationAxis, IdentifyError> {
    let k = input.k;
    let joint = robot.movable(k);
    let mut sums = RotationSums {
        num: Vector3::zeros(),
        den: 0.0,
        pairs: Vec::new(),
        n2s: 0.0,
        ns: 0.0,
    };
    for &e in &input.group.ends {
        let rotations = plate_rotations(robot, input, e)?;
        for (i, (qi, ri)) in rotations.iter().enumerate() {
            for (qj, rj) in &rotations[i + 1..] {
                let dq = qj - qi;
                if dq.abs() < 1e-9 || dq.abs() > 0.9 * std::f64::consts::PI {
                    continue;
                }
                let r = (rj * ri.inverse()).scaled_axis();
                sums.num += r * dq;
                sums.den += dq * dq;
                sums.pairs.push((dq, r));
            }
        }
        let n = rotations.len() as f64;
        if n > 0.0 {
            let mean = rotations.iter().map(|(q, _)| q).sum::<f64>() / n;
            let spread: f64 = rotations.iter().map(|(q, _)| (q - mean).powi(2)).sum();
            sums.n2s += n * n * spread;
            sums.ns += n * spread;
        }
    }
    if sums.pairs.is_empty() {
        let values: Vec<f64> = input.group.usable.iter().map(|s| s.q[k]).collect();
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        return Err(IdentifyError::Undetermined {
            joint: joint.name.clone(),
            quantity: "direction",
            reason: format!(
                "no two samples' joint values differ by between 1e-9 rad and 0.9π rad, as the orientation step needs to compare their plate orientations (the values span {} to {} rad: a wrong unit?)",
                crate::check::show(lo),
                crate::check::show(hi)
            ),
        });
    }
    sums.axis().ok_or_else(|| IdentifyError::Degenerate {
        joint: joint.name.clone(),
        what: "orientation",
    })
}

/// The orientations of end `e`'s plate over the group's usable samples, in the moved frame of
/// the joint's parent `{(k-1)'}`, with the joint value.
fn plate_rotations(
    robot: &Robot,
    input: &FitInput<'_>,
    e: LinkIndex,
) -> Result<Vec<(f64, UnitQuaternion<f64>)>, IdentifyError> {
    let k = input.k;
    let parent = robot.movable_parent(k);
    let mut rotations: Vec<(f64, UnitQuaternion<f64>)> = Vec::new();
    for s in &input.group.usable {
        let Some(p) = s.point_of(e) else { continue };
        let Some(world_from_plate) = p.world_from_plate_rotation else {
            return Err(IdentifyError::NoOrientation {
                joint: robot.movable(k).name.clone(),
                end: robot.link(e).name.clone(),
                sample: s.id,
            });
        };
        let frame = chain_frame(input.joints, parent, &s.q);
        rotations.push((s.q[k], frame.rotation.inverse() * world_from_plate));
    }
    Ok(rotations)
}

/// What the orientation step accumulates over the sample pairs of every plate.
struct RotationSums {
    /// `Σ Δq·r` and `Σ Δq²` over the pairs.
    num: Vector3<f64>,
    den: f64,
    /// Relative rotation vectors with their joint differences, for the residual.
    pairs: Vec<(f64, Vector3<f64>)>,
    /// `Σ n_e²·S_e` and `Σ n_e·S_e` over the ends, `S_e = Σ (q − q̄)²`.
    n2s: f64,
    ns: f64,
}

impl RotationSums {
    /// The least-squares axis with its standard error; `None` when the rotations give no
    /// direction.
    fn axis(&self) -> Option<OrientationAxis> {
        let g = self.num / self.den.max(1e-300);
        let d = g.try_normalize(1e-12)?;
        // e_ij = r_ij − g·Δq ≈ ε_j − ε_i: E|e|² = 6 σ_R².
        let ssr: f64 = self
            .pairs
            .iter()
            .map(|(dq, r)| (r - g * *dq).norm_squared())
            .sum();
        let sigma_r = (ssr / (6.0 * self.pairs.len().max(1) as f64))
            .sqrt()
            .max(ORIENTATION_FLOOR_RAD);
        // var(g) per component = σ_R²·Σ n_e²S_e / (Σ n_e S_e)²; two components across the axis.
        let component_sd = if self.ns > 0.0 {
            (sigma_r * sigma_r * self.n2s / (self.ns * self.ns)).sqrt()
        } else {
            f64::INFINITY
        };
        let direction_sd_rad = 2f64.sqrt() * component_sd / g.norm();
        let (axis, sign) = if d.z < 0.0 { (-d, -1.0) } else { (d, 1.0) };
        let finite_or_inf = |v: f64| if v.is_finite() { v } else { f64::INFINITY };
        Some(OrientationAxis {
            axis,
            sign,
            direction_sd_rad: finite_or_inf(direction_sd_rad),
            residual_rad: sigma_r,
            scale: g.norm(),
            scale_sd: finite_or_inf(component_sd),
        })
    }
}

/// Method-III's translation step for a revolute joint whose rotation is known.
fn joint_translation(
    input: &FitInput<'_>,
    orientation: &OrientationAxis,
    name: &str,
) -> Result<JointFitResult, IdentifyError> {
    let (axis, sign) = (orientation.axis, orientation.sign);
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
    let degenerate = || IdentifyError::Degenerate {
        joint: name.to_string(),
        what: "translation",
    };
    let svd = a.clone().svd(true, true);
    let x = svd.solve(&u, 1e-12).map_err(|_| degenerate())?;
    let res = &a * &x - &u;
    let deviations_m: Vec<f64> = (0..n).map(|j| res.fixed_rows::<3>(3 * j).norm()).collect();
    let ssr = res.norm_squared();
    let s2 = (ssr / (3 * n).saturating_sub(5).max(1) as f64).max(RESIDUAL_FLOOR_M.powi(2));
    let blocks: Vec<SMatrix<f64, 3, 5>> = (0..n)
        .map(|j| SMatrix::<f64, 3, 5>::from_fn(|r, c| a[(3 * j + r, c)]))
        .collect();
    let residuals: Vec<Vector3<f64>> = (0..n)
        .map(|j| res.fixed_rows::<3>(3 * j).into_owned())
        .collect();
    let leave_one_out =
        inverse_normal(&blocks).and_then(|inv| leave_one_out(&blocks, &residuals, &inv));
    // cov = σ²·V·Σ⁻²·Vᵀ; the location across the (fixed) axis is (l_x, l_y).
    let location_sd_m = match &svd.v_t {
        Some(v_t) => {
            let smax = svd.singular_values.max();
            let mut var = 0.0;
            for (i, &sv) in svd.singular_values.iter().enumerate() {
                if sv.is_nan() || sv <= 1e-12 * smax {
                    var = f64::INFINITY;
                    break;
                }
                var += (v_t[(i, 0)].powi(2) + v_t[(i, 1)].powi(2)) / (sv * sv);
            }
            (s2 * var).sqrt()
        }
        None => f64::INFINITY,
    };
    Ok(JointFitResult {
        axis,
        offset_m: Vector2::new(x[0], x[1]),
        sign,
        point_m: Vector3::new(x[2], x[3], x[4]),
        residual_rms_m: (ssr / n as f64).sqrt(),
        radius_m: Some(x[2].hypot(x[3])),
        sigma_m: s2.sqrt(),
        direction_sd_rad: orientation.direction_sd_rad,
        location_sd_m: Some(location_sd_m),
        deviations_m,
        orientation_residual_rad: Some(orientation.residual_rad),
        scale: Some(orientation.scale),
        scale_sd: orientation.scale_sd,
        leave_one_out,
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
            let orientation = orientation_axis(robot, input)?;
            joint_translation(input, &orientation, &joint.name)
        } else {
            // No orientation signal: Method-I's line fit.
            point_fit(robot, input)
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
    let unknowns = Translations::of(&id.model);
    let rows = calibration_rows(robot, data, &id.model)?;
    let n = unknowns.len;
    let mut a = DMatrix::zeros(3 * rows.len(), n);
    let mut b = DVector::zeros(3 * rows.len());
    for (r, row) in rows.iter().enumerate() {
        let (block, known) = unknowns.design(&id.model, row.end, row.q);
        a.view_mut((3 * r, 0), (3, n)).copy_from(&block);
        let rhs = row.point - known;
        b.fixed_rows_mut::<3>(3 * r).copy_from(&rhs);
    }
    let svd = a.clone().svd(true, true);
    unknowns.check_rank(&id.model, &svd)?;
    let x = svd
        .solve(&b, 1e-12)
        .map_err(|_| IdentifyError::Degenerate {
            joint: "all joints".into(),
            what: "translation",
        })?;
    let residual = ((&a * &x - &b).norm_squared() / rows.len().max(1) as f64).sqrt();
    let mut model: CpcModel = id.model.clone();
    for (k, j) in model.joints.iter_mut().enumerate() {
        if let Some(c) = unknowns.joint[k] {
            j.offset_m = Vector2::new(x[c], x[c + 1]);
        }
    }
    for (e, end) in model.ends.iter_mut().enumerate() {
        let c = unknowns.end[e];
        end.point_m = Vector3::new(x[c], x[c + 1], x[c + 2]);
    }
    for f in id.fits.iter_mut() {
        if f.kind == AxisKind::Revolute {
            f.residual_rms_m = residual;
        }
    }
    check_model(&model)?;
    id.model = model;
    Ok(id)
}

/// One calibration row of Method-II.
struct PoseRow<'a> {
    /// The model's end.
    end: usize,
    /// The configuration.
    q: &'a [f64],
    /// The measured point, in the measurement frame.
    point: Vector3<f64>,
}

/// Every calibration row of `data`. Its end is an end of the model (check_data and base_first
/// make every measured end one), so none is left out.
fn calibration_rows<'a>(
    robot: &Robot,
    data: &'a MeasurementSet,
    model: &CpcModel,
) -> Result<Vec<PoseRow<'a>>, IdentifyError> {
    let mut rows = Vec::new();
    for s in data.samples.iter().filter(|s| s.group != Group::Test) {
        for p in &s.points {
            let name = &robot.link(p.end).name;
            let e = model.end_index(name).ok_or_else(|| {
                IdentifyError::unusable_row(
                    robot,
                    s,
                    p,
                    "the end is not an end of the identified model".to_string(),
                )
            })?;
            rows.push(PoseRow {
                end: e,
                q: s.q.as_slice(),
                point: p.point_in_world.coords,
            });
        }
    }
    Ok(rows)
}

/// Method-II's unknowns: `(l_x, l_y)` of every revolute joint, then `y` of every end.
struct Translations {
    /// Per joint: first column of its `(l_x, l_y)` (revolute joints).
    joint: Vec<Option<usize>>,
    /// Per end: first column of its point.
    end: Vec<usize>,
    len: usize,
}

impl Translations {
    fn of(model: &CpcModel) -> Translations {
        let mut joint = vec![None; model.joints.len()];
        let mut len = 0;
        for (k, j) in model.joints.iter().enumerate() {
            if j.kind == AxisKind::Revolute {
                joint[k] = Some(len);
                len += 2;
            }
        }
        let end: Vec<usize> = (0..model.ends.len()).map(|e| len + 3 * e).collect();
        len += 3 * model.ends.len();
        Translations { joint, end, len }
    }

    /// The rows of the design for end `e` at `q` (3 × `len`), and the part of its position the
    /// fixed rotations and prismatic motions give.
    fn design(&self, model: &CpcModel, e: usize, q: &[f64]) -> (DMatrix<f64>, Vector3<f64>) {
        // The chain of the end, root first.
        let mut chain = Vec::new();
        let mut cur = model.ends[e].joint;
        while let Some(c) = cur {
            chain.push(c);
            cur = model.joints[c].parent;
        }
        chain.reverse();
        let mut rot = Matrix3::identity();
        let mut known = Vector3::zeros();
        let mut block = DMatrix::zeros(3, self.len);
        for &k in &chain {
            let j = &model.joints[k];
            let r_v = rotation_from_axis(&j.axis).into_inner();
            let frame: Matrix3<f64> = rot * r_v;
            if let Some(c) = self.joint[k] {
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
        block.fixed_view_mut::<3, 3>(0, self.end[e]).copy_from(&rot);
        (block, known)
    }

    /// The joint solve must be of full rank: names the parameters of its weakest direction.
    fn check_rank(
        &self,
        model: &CpcModel,
        svd: &nalgebra::SVD<f64, nalgebra::Dyn, nalgebra::Dyn>,
    ) -> Result<(), IdentifyError> {
        let smax = svd.singular_values.max();
        let Some((i, &smin)) = svd
            .singular_values
            .iter()
            .enumerate()
            .min_by(|x, y| x.1.total_cmp(y.1))
        else {
            return Ok(());
        };
        if !(smin.is_nan() || smin <= POSE_ALL_RCOND * smax) {
            return Ok(());
        }
        let parameters = match &svd.v_t {
            Some(v_t) => weak_parameters(&v_t.row(i).transpose(), &self.names(model)),
            None => "the translation parameters".to_string(),
        };
        Err(IdentifyError::RankDeficient {
            parameters,
            relative_singular_value: if smax > 0.0 { smin / smax } else { 0.0 },
            threshold: POSE_ALL_RCOND,
            cause: None,
        })
    }

    /// The names of the unknowns, in column order.
    fn names(&self, model: &CpcModel) -> Vec<String> {
        let mut names: Vec<String> = Vec::with_capacity(self.len);
        for (k, j) in model.joints.iter().enumerate() {
            if self.joint[k].is_some() {
                names.push(format!("joint '{}' l_x", j.name));
                names.push(format!("joint '{}' l_y", j.name));
            }
        }
        for e in &model.ends {
            for c in ["x", "y", "z"] {
                names.push(format!("end '{}' {c}", e.name));
            }
        }
        names
    }
}

/// The parameters that make up a direction of parameter space: those whose components carry
/// at least a tenth of its weight, largest first.
pub(crate) fn weak_parameters(direction: &DVector<f64>, names: &[String]) -> String {
    let mut parts: Vec<(usize, f64)> = direction
        .iter()
        .map(|v| v * v)
        .enumerate()
        .filter(|&(_, w)| w >= 0.1)
        .collect();
    parts.sort_by(|a, b| b.1.total_cmp(&a.1));
    let list: Vec<&str> = parts
        .iter()
        .filter_map(|&(i, _)| names.get(i).map(String::as_str))
        .collect();
    if list.is_empty() {
        "a combination of many parameters".to_string()
    } else {
        list.join(", ")
    }
}

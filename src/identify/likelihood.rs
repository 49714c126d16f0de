//! The weighted least-squares problem of a CPC model over the calibration rows of a measurement
//! set, shared by the maximum-likelihood refinement ([`crate::identify::refine`]) and the
//! Cramér–Rao bound ([`crate::identify::bound`]): the local parameters, the analytic Jacobian of
//! every end point, the rows with their whitening, the cost and the normal equations, and the
//! rank check of the weighted Jacobian (docs/MATH.md §7, §8).
//!
//! Parameters. The minimal, identifiable set of docs/MATH.md §1, as local coordinates around a
//! model: per joint, two tangent coordinates of its axis `b` (`b' = normalise(b + δ₁e₁ + δ₂e₂)`,
//! with `e₁, e₂ ⊥ b` from [`crate::model::geometry::perpendicular_basis`]), then `(l_x, l_y)` for
//! a revolute joint; per end, its point `y`. Signs stay as the model has them. The Jacobian of
//! every end point with respect to them is analytic (tested against finite differences).
//!
//! Rows. Every calibration row is used, or reading the rows fails naming it (an end the model
//! lacks, a covariance outside [`crate::measure::measurement::check_covariance`]'s range, or one
//! more than [`MAX_WEIGHT_RATIO`] times smaller than the median row's, which would swamp the
//! others in rounding). The cost is `Σ rᵀ Σ⁻¹ r`, `r` the measured minus the modelled point and
//! `Σ` the row's covariance (identity when the file has none).
//!
//! Size. Nothing here forms the whole Jacobian: the normal equations `JᵀWJ`, `JᵀWr` are
//! accumulated block by block of [`BLOCK_ROWS`] rows, so the memory beyond the measurements is a
//! few parameter-sized matrices, whatever the number of rows.
//!
//! Determinacy. The weighted Jacobian must have full rank: its singular values, relative to the
//! largest, after scaling every parameter column to unit norm (the square roots of the
//! eigenvalues of the scaled normal matrix), must all exceed [`RCOND`]; otherwise
//! the rank check fails naming the parameters of the undetermined direction.

use nalgebra::{Cholesky, DMatrix, DVector, Isometry3, Matrix3, Point3, Vector2, Vector3};

use crate::identify::IdentifyError;
use crate::measure::measurement::{
    Group, MeasurementSet, PointMeasurement, Sample, check_covariance,
};
use crate::model::cpc::{AxisKind, CpcModel};
use crate::model::geometry::{perpendicular_basis, rotation_from_axis, rotation_partials};
use crate::model::robot::Robot;

/// Rows per block of the accumulated normal equations.
pub const BLOCK_ROWS: usize = 64;
/// Largest ratio of the median row's covariance to the smallest row's (along their narrowest
/// directions): a row weighted more than this against the others would swamp them in the
/// double-precision normal equations.
pub const MAX_WEIGHT_RATIO: f64 = 1e8;
/// Smallest singular value of the column-scaled weighted Jacobian, relative to its largest, that
/// counts as determined.
pub const RCOND: f64 = 1e-6;

/// Column layout of the parameter vector.
#[derive(Debug, Clone)]
pub struct Layout {
    /// Per joint: first column of its axis coordinates, and of its `(l_x, l_y)` if revolute.
    pub joints: Vec<(usize, Option<usize>)>,
    /// Per end: first column of its point.
    pub ends: Vec<usize>,
    pub len: usize,
}

impl Layout {
    /// The layout of `model`'s parameters: joints in order, then ends.
    pub fn of(model: &CpcModel) -> Layout {
        let mut len = 0;
        let mut joints = Vec::with_capacity(model.joints.len());
        for j in &model.joints {
            let axis = len;
            len += 2;
            let l = (j.kind == AxisKind::Revolute).then(|| {
                len += 2;
                len - 2
            });
            joints.push((axis, l));
        }
        let ends = (0..model.ends.len())
            .map(|_| {
                len += 3;
                len - 3
            })
            .collect();
        Layout { joints, ends, len }
    }
}

/// The model moved by the local coordinates `delta`.
pub fn apply(model: &CpcModel, layout: &Layout, delta: &DVector<f64>) -> CpcModel {
    let mut out = model.clone();
    for (j, &(a, l)) in out.joints.iter_mut().zip(&layout.joints) {
        let (e1, e2) = perpendicular_basis(&j.axis);
        j.axis = (j.axis + e1 * delta[a] + e2 * delta[a + 1]).normalize();
        if let Some(c) = l {
            j.offset_m += Vector2::new(delta[c], delta[c + 1]);
        }
    }
    for (e, &c) in out.ends.iter_mut().zip(&layout.ends) {
        e.point_m += Vector3::new(delta[c], delta[c + 1], delta[c + 2]);
    }
    out
}

/// End `e`'s point at `q` and its Jacobian (3 × `layout.len`) in the local coordinates.
pub fn point_and_jacobian(
    model: &CpcModel,
    layout: &Layout,
    e: usize,
    q: &[f64],
) -> (Point3<f64>, DMatrix<f64>) {
    let moved = model.world_from_moved(q);
    let terms = JointTerms::of(model);
    let mut columns = vec![Vector3::zeros(); layout.len];
    let p = point_and_columns(model, layout, &terms, e, &moved, &mut columns);
    let jac = DMatrix::from_fn(3, layout.len, |r, c| columns[c][r]);
    (p, jac)
}

/// What the Jacobian needs of every joint, independent of the configuration: `R(b)` and its
/// derivatives along the two tangent coordinates.
pub(crate) struct JointTerms {
    r: Vec<Matrix3<f64>>,
    d_r: Vec<[Matrix3<f64>; 2]>,
}

impl JointTerms {
    pub(crate) fn of(model: &CpcModel) -> JointTerms {
        let mut r = Vec::with_capacity(model.joints.len());
        let mut d_r = Vec::with_capacity(model.joints.len());
        for j in &model.joints {
            r.push(rotation_from_axis(&j.axis).into_inner());
            let partials = rotation_partials(&j.axis);
            let (e1, e2) = perpendicular_basis(&j.axis);
            let d = |t: &Vector3<f64>| partials[0] * t.x + partials[1] * t.y + partials[2] * t.z;
            d_r.push([d(&e1), d(&e2)]);
        }
        JointTerms { r, d_r }
    }
}

/// End `e`'s point given the moved frames of every joint, and the columns of its Jacobian
/// (`columns` has `layout.len` entries; those the end does not depend on are set to zero).
pub(crate) fn point_and_columns(
    model: &CpcModel,
    layout: &Layout,
    terms: &JointTerms,
    e: usize,
    moved: &[Isometry3<f64>],
    columns: &mut [Vector3<f64>],
) -> Point3<f64> {
    columns.iter_mut().for_each(|c| *c = Vector3::zeros());
    let end = &model.ends[e];
    let frame = end.joint.map_or(Isometry3::identity(), |k| moved[k]);
    let p = frame * Point3::from(end.point_m);
    let r_end = frame.rotation.to_rotation_matrix().into_inner();
    for i in 0..3 {
        columns[layout.ends[e] + i] = r_end.column(i).into_owned();
    }
    let mut cur = end.joint;
    while let Some(k) = cur {
        let j = &model.joints[k];
        let parent = j.parent.map_or(Isometry3::identity(), |p| moved[p]);
        let a_r = parent.rotation.to_rotation_matrix().into_inner();
        let r_k = terms.r[k];
        // The point in the parent's moved frame is R_k (w + l), w in frame {k}.
        let in_parent = parent.inverse() * p;
        let w_plus_l = r_k.transpose() * in_parent.coords;
        let (a_col, l_col) = layout.joints[k];
        for (i, d_r) in terms.d_r[k].iter().enumerate() {
            columns[a_col + i] = a_r * (d_r * w_plus_l);
        }
        if let Some(c) = l_col {
            let m = a_r * r_k;
            columns[c] = m.column(0).into_owned();
            columns[c + 1] = m.column(1).into_owned();
        }
        cur = j.parent;
    }
    p
}

/// The calibration rows of `data` against a model: for every sample outside the test group, its
/// configuration and, per point, the model's end index, the measured point and the inverse `L⁻¹`
/// of the Cholesky factor of its covariance (identity when unweighted). Checked once; every row
/// is used or the whole refinement fails naming it.
pub(crate) struct Rows<'a> {
    data: &'a MeasurementSet,
    /// Model end index of every robot link (`None`: not an end of the model).
    end_of_link: Vec<Option<usize>>,
    /// Whether the rows carry covariances (else every weight is one).
    pub(crate) weighted: bool,
    /// Number of rows.
    pub(crate) count: usize,
}

impl<'a> Rows<'a> {
    /// The calibration rows of `data` against `model` (`robot` names them), each checked.
    pub(crate) fn new(
        model: &CpcModel,
        robot: &Robot,
        data: &'a MeasurementSet,
    ) -> Result<Rows<'a>, IdentifyError> {
        let end_of_link: Vec<Option<usize>> = robot
            .links()
            .iter()
            .map(|l| model.end_index(&l.name))
            .collect();
        let weighted = data.has_covariance();
        let mut count = 0;
        // Per row: the smallest eigenvalue of its covariance, for the weight check below.
        let mut smallest: Vec<f64> = Vec::new();
        for s in data.samples.iter().filter(|s| s.group != Group::Test) {
            for p in &s.points {
                let unusable = |reason: String| IdentifyError::unusable_row(robot, s, p, reason);
                if end_of_link.get(p.end.get()).copied().flatten().is_none() {
                    return Err(unusable(
                        "the end is not an end of the model being refined".to_string(),
                    ));
                }
                if s.q.len() != model.dof() {
                    return Err(unusable(format!(
                        "{} joint values for a model of {} joints",
                        s.q.len(),
                        model.dof()
                    )));
                }
                if weighted {
                    let c = p.covariance_m2.unwrap_or_else(Matrix3::zeros);
                    let (lo, _) = check_covariance(&c).map_err(|e| unusable(e.to_string()))?;
                    if whitening(&c).is_none() {
                        return Err(unusable(
                            "covariance (cov_*_m2) cannot be factorised".to_string(),
                        ));
                    }
                    smallest.push(lo);
                }
                count += 1;
            }
        }
        if weighted && !smallest.is_empty() {
            check_weights(robot, data, &mut smallest)?;
        }
        Ok(Rows {
            data,
            end_of_link,
            weighted,
            count,
        })
    }

    /// Calls `f(end, measured point, L⁻¹, moved frames)` for every row, sample by sample, the
    /// frames those of `model` at the sample's configuration.
    pub(crate) fn for_each(
        &self,
        model: &CpcModel,
        mut f: impl FnMut(usize, &Point3<f64>, &Matrix3<f64>, &[Isometry3<f64>]),
    ) {
        self.for_each_at(
            |_, s| model.world_from_moved(&s.q),
            |_, end, point, l_inv, moved| f(end, point, l_inv, moved),
        );
    }

    /// The measurement set the rows come from.
    pub(crate) fn data(&self) -> &MeasurementSet {
        self.data
    }

    /// Calls `f(end, measured point, L⁻¹)` for every row of sample `i` (none for a test sample).
    pub(crate) fn for_sample(
        &self,
        i: usize,
        mut f: impl FnMut(usize, &Point3<f64>, &Matrix3<f64>),
    ) {
        let s = &self.data.samples[i];
        if s.group == Group::Test {
            return;
        }
        for p in &s.points {
            if let Some(end) = self.end_of_link[p.end] {
                f(end, &p.point_in_world, &self.l_inv(p));
            }
        }
    }

    /// `L⁻¹` of a row (identity when unweighted).
    fn l_inv(&self, p: &PointMeasurement) -> Matrix3<f64> {
        match (self.weighted, p.covariance_m2) {
            (true, Some(c)) => whitening(&c).unwrap_or_else(Matrix3::identity),
            _ => Matrix3::identity(),
        }
    }

    /// Calls `f(sample index, end, measured point, L⁻¹, frames)` for every row, sample by
    /// sample, with the frames `frames(sample index, sample)` gives once per sample (the index is
    /// the sample's in the measurement set).
    pub(crate) fn for_each_at(
        &self,
        mut frames: impl FnMut(usize, &Sample) -> Vec<Isometry3<f64>>,
        mut f: impl FnMut(usize, usize, &Point3<f64>, &Matrix3<f64>, &[Isometry3<f64>]),
    ) {
        for (i, s) in self.data.samples.iter().enumerate() {
            if s.group == Group::Test {
                continue;
            }
            let moved = frames(i, s);
            for p in &s.points {
                let Some(end) = self.end_of_link[p.end] else {
                    continue; // excluded by `new`
                };
                f(i, end, &p.point_in_world, &self.l_inv(p), &moved);
            }
        }
    }
}

/// Refuses the row with the smallest covariance (along its narrowest direction, `smallest` per
/// row) when it is more than [`MAX_WEIGHT_RATIO`] times smaller than the median row's.
fn check_weights(
    robot: &Robot,
    data: &MeasurementSet,
    smallest: &mut [f64],
) -> Result<(), IdentifyError> {
    let lowest = smallest.iter().copied().fold(f64::INFINITY, f64::min);
    let mid = smallest.len() / 2;
    let median = *smallest.select_nth_unstable_by(mid, f64::total_cmp).1;
    if median <= MAX_WEIGHT_RATIO * lowest {
        return Ok(());
    }
    // Name the row.
    for s in data.samples.iter().filter(|s| s.group != Group::Test) {
        for p in &s.points {
            let c = p.covariance_m2.unwrap_or_else(Matrix3::zeros);
            if check_covariance(&c).is_ok_and(|(lo, _)| lo == lowest) {
                return Err(IdentifyError::unusable_row(
                    robot,
                    s,
                    p,
                    format!(
                        "its covariance ({} m² along its narrowest direction) is more than {} times smaller than the median row's ({} m²): weighted by it, the other rows would be lost in rounding",
                        crate::check::show(lowest),
                        crate::check::show(MAX_WEIGHT_RATIO),
                        crate::check::show(median)
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// `L⁻¹` for a covariance `L·Lᵀ`.
fn whitening(c: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let l_inv = Cholesky::new(*c)?.l().try_inverse()?;
    l_inv.iter().all(|v| v.is_finite()).then_some(l_inv)
}

/// The weighted cost `Σ |L⁻¹ (measured − modelled)|²` at `model`.
pub(crate) fn cost(model: &CpcModel, rows: &Rows<'_>) -> f64 {
    let mut sum = 0.0;
    rows.for_each(model, |end, point, l_inv, moved| {
        let e = &model.ends[end];
        let frame = e.joint.map_or(Isometry3::identity(), |k| moved[k]);
        let p = frame * Point3::from(e.point_m);
        sum += (l_inv * (point - p)).norm_squared();
    });
    sum
}

/// The weighted normal equations at `model`: `JᵀWJ`, `JᵀWr` and the cost, accumulated block by
/// block of [`BLOCK_ROWS`] rows.
pub(crate) fn normal_equations(
    model: &CpcModel,
    layout: &Layout,
    rows: &Rows<'_>,
) -> (DMatrix<f64>, DVector<f64>, f64) {
    let terms = JointTerms::of(model);
    accumulate(
        layout.len,
        rows,
        |_, s| model.world_from_moved(&s.q),
        |_, end, moved, columns| point_and_columns(model, layout, &terms, end, moved, columns),
    )
}

/// The weighted normal equations of any model of the rows with `n` parameters: `JᵀWJ`, `JᵀWr`
/// and the cost, accumulated block by block of [`BLOCK_ROWS`] rows. `frames(sample index,
/// sample)` gives the frames of a sample once; `row(sample index, end, frames, columns)`
/// returns the modelled point and fills its `n` Jacobian columns.
pub(crate) fn accumulate(
    n: usize,
    rows: &Rows<'_>,
    frames: impl FnMut(usize, &Sample) -> Vec<Isometry3<f64>>,
    mut row: impl FnMut(usize, usize, &[Isometry3<f64>], &mut [Vector3<f64>]) -> Point3<f64>,
) -> (DMatrix<f64>, DVector<f64>, f64) {
    let mut h = DMatrix::zeros(n, n);
    let mut g = DVector::zeros(n);
    let mut total = 0.0;
    let mut jb = DMatrix::zeros(3 * BLOCK_ROWS, n);
    let mut rb = DVector::zeros(3 * BLOCK_ROWS);
    let mut columns = vec![Vector3::zeros(); n];
    let mut filled = 0;
    let flush = |jb: &DMatrix<f64>,
                 rb: &DVector<f64>,
                 filled: usize,
                 h: &mut DMatrix<f64>,
                 g: &mut DVector<f64>| {
        let j = jb.rows(0, 3 * filled);
        let r = rb.rows(0, 3 * filled);
        h.gemm_tr(1.0, &j, &j, 1.0);
        g.gemv_tr(1.0, &j, &r, 1.0);
    };
    rows.for_each_at(frames, |i, end, point, l_inv, moved| {
        let p = row(i, end, moved, &mut columns);
        let res = l_inv * (point - p);
        total += res.norm_squared();
        for i in 0..3 {
            rb[3 * filled + i] = res[i];
        }
        for (c, col) in columns.iter().enumerate() {
            if col.x != 0.0 || col.y != 0.0 || col.z != 0.0 {
                let w = l_inv * col;
                for i in 0..3 {
                    jb[(3 * filled + i, c)] = w[i];
                }
            } else {
                for i in 0..3 {
                    jb[(3 * filled + i, c)] = 0.0;
                }
            }
        }
        filled += 1;
        if filled == BLOCK_ROWS {
            flush(&jb, &rb, filled, &mut h, &mut g);
            filled = 0;
        }
    });
    if filled > 0 {
        flush(&jb, &rb, filled, &mut h, &mut g);
    }
    (h, g, total)
}

/// Each calibration sample's whitened Jacobian block (3 rows per point × `n` columns) of any
/// model of the rows with `n` parameters, with the sample's index; `frames` and `row` as
/// [`accumulate`] takes them.
pub(crate) fn sample_blocks(
    n: usize,
    rows: &Rows<'_>,
    frames: impl FnMut(usize, &Sample) -> Vec<Isometry3<f64>>,
    mut row: impl FnMut(usize, usize, &[Isometry3<f64>], &mut [Vector3<f64>]) -> Point3<f64>,
) -> Vec<(usize, DMatrix<f64>)> {
    let mut columns = vec![Vector3::zeros(); n];
    // Per sample: its index, and its points' whitened columns, point by point.
    let mut blocks: Vec<(usize, Vec<Vector3<f64>>)> = Vec::new();
    rows.for_each_at(frames, |i, end, _, l_inv, moved| {
        row(i, end, moved, &mut columns);
        if blocks.last().is_none_or(|b| b.0 != i) {
            blocks.push((i, Vec::new()));
        }
        if let Some(b) = blocks.last_mut() {
            b.1.extend(columns.iter().map(|c| l_inv * c));
        }
    });
    (blocks.into_iter())
        .map(|(i, whitened)| {
            let count = 3 * whitened.len() / n.max(1);
            let f = DMatrix::from_fn(count, n, |r, c| whitened[(r / 3) * n + c][r % 3]);
            (i, f)
        })
        .collect()
}

/// Names of the parameter columns of `layout` for `model`.
pub(crate) fn parameter_names(model: &CpcModel, layout: &Layout) -> Vec<String> {
    let mut names = vec![String::new(); layout.len];
    for (j, &(a, l)) in model.joints.iter().zip(&layout.joints) {
        names[a] = format!("joint '{}' axis direction", j.name);
        names[a + 1] = format!("joint '{}' axis direction", j.name);
        if let Some(c) = l {
            names[c] = format!("joint '{}' axis location", j.name);
            names[c + 1] = format!("joint '{}' axis location", j.name);
        }
    }
    for (e, &c) in model.ends.iter().zip(&layout.ends) {
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            names[c + i] = format!("end '{}' {axis}", e.name);
        }
    }
    names
}

/// The smallest singular value of the column-scaled weighted Jacobian relative to its largest,
/// from the normal matrix `h`, and the parameters of its direction when it is below [`RCOND`].
pub(crate) fn rank_check(
    h: &DMatrix<f64>,
    model: &CpcModel,
    layout: &Layout,
) -> Result<f64, IdentifyError> {
    check_rank(h, &parameter_names(model, layout))
}

/// [`rank_check`] of a normal matrix whose columns are called `names`.
pub(crate) fn check_rank(h: &DMatrix<f64>, names: &[String]) -> Result<f64, IdentifyError> {
    if h.nrows() == 0 {
        return Ok(1.0);
    }
    let d: Vec<f64> = (0..h.nrows()).map(|i| h[(i, i)]).collect();
    if let Some(i) = d.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(IdentifyError::RankDeficient {
            parameters: names[i].clone(),
            relative_singular_value: 0.0,
            threshold: RCOND,
            cause: None,
        });
    }
    let (ratio, v) = scaled_conditioning(h);
    if ratio.is_nan() || ratio < RCOND {
        let mut seen = Vec::new();
        let listed = crate::identify::pose::weak_parameters(&v, names);
        for part in listed.split(", ") {
            if !seen.contains(&part) {
                seen.push(part);
            }
        }
        return Err(IdentifyError::RankDeficient {
            parameters: seen.join(", "),
            relative_singular_value: if ratio.is_finite() { ratio } else { 0.0 },
            threshold: RCOND,
            cause: None,
        });
    }
    Ok(ratio)
}

/// The smallest singular value of the column-scaled weighted Jacobian relative to its largest
/// (from the normal matrix `h`, whose diagonal must be positive) and the unit direction, in the
/// scaled columns, of the smallest.
pub(crate) fn scaled_conditioning(h: &DMatrix<f64>) -> (f64, DVector<f64>) {
    let n = h.nrows();
    let d: Vec<f64> = (0..n).map(|i| h[(i, i)]).collect();
    let scaled = DMatrix::from_fn(n, n, |i, j| h[(i, j)] / (d[i] * d[j]).sqrt());
    let eigen = scaled.symmetric_eigen();
    let (mut imin, mut imax) = (0, 0);
    for i in 0..n {
        if eigen.eigenvalues[i] < eigen.eigenvalues[imin] {
            imin = i;
        }
        if eigen.eigenvalues[i] > eigen.eigenvalues[imax] {
            imax = i;
        }
    }
    let ratio = (eigen.eigenvalues[imin].max(0.0) / eigen.eigenvalues[imax]).sqrt();
    (ratio, eigen.eigenvectors.column(imin).into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocked_normal_equations_equal_the_dense_ones() {
        // More rows than one block, so that several blocks and a partial one are accumulated.
        let head = crate::model::urdf::load(std::path::Path::new("urdf/iis_head.urdf")).unwrap();
        let spec = crate::experiment::synth::SynthSpec {
            noise_m: 0.1e-3,
            ..Default::default()
        };
        let problem = crate::experiment::synth::synthesize(&head, &spec).unwrap();
        let start = crate::identify::point_method(&head, &problem.data)
            .unwrap()
            .model;
        let layout = Layout::of(&start);
        let rows = Rows::new(&start, &head, &problem.data).unwrap();
        assert!(rows.count > 3 * BLOCK_ROWS && !rows.count.is_multiple_of(BLOCK_ROWS));
        let (h, g, c) = normal_equations(&start, &layout, &rows);
        // Dense reference: stack every row's whitened Jacobian and residual.
        let mut jac = DMatrix::zeros(3 * rows.count, layout.len);
        let mut r = DVector::zeros(3 * rows.count);
        let mut i = 0;
        for s in problem
            .data
            .samples
            .iter()
            .filter(|s| s.group != Group::Test)
        {
            for p in &s.points {
                let e = start.end_index(&head.link(p.end).name).unwrap();
                let (model_p, j) = point_and_jacobian(&start, &layout, e, &s.q);
                let l_inv = whitening(&p.covariance_m2.unwrap()).unwrap();
                let l = DMatrix::from_fn(3, 3, |a, b| l_inv[(a, b)]);
                jac.view_mut((3 * i, 0), (3, layout.len))
                    .copy_from(&(&l * j));
                r.fixed_rows_mut::<3>(3 * i)
                    .copy_from(&(l_inv * (p.point_in_world - model_p)));
                i += 1;
            }
        }
        let h_dense = jac.transpose() * &jac;
        let g_dense = jac.transpose() * &r;
        assert!((&h - &h_dense).norm() <= 1e-12 * h_dense.norm());
        assert!((&g - &g_dense).norm() <= 1e-12 * g_dense.norm().max(1e-300));
        assert!((c - r.norm_squared()).abs() <= 1e-12 * c);
        assert!((c - cost(&start, &rows)).abs() <= 1e-12 * c);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let head = crate::model::urdf::load(std::path::Path::new("urdf/iis_head.urdf")).unwrap();
        for seed in 0..3 {
            let truth = crate::truth::perturb::perturb(&head, &Default::default(), seed);
            let model =
                CpcModel::from_robot(&truth, &Isometry3::identity(), &truth.leaf_links()).unwrap();
            let layout = Layout::of(&model);
            let q: Vec<f64> = (0..truth.dof())
                .map(|m| 0.3 * (m as f64 + 1.0) * (-1f64).powi(m as i32 + seed as i32))
                .collect();
            for e in 0..model.ends.len() {
                let (_, jac) = point_and_jacobian(&model, &layout, e, &q);
                let h = 1e-6;
                for c in 0..layout.len {
                    let mut d = DVector::zeros(layout.len);
                    d[c] = h;
                    let plus = apply(&model, &layout, &d).end_points(&q)[e];
                    d[c] = -h;
                    let minus = apply(&model, &layout, &d).end_points(&q)[e];
                    let numeric = (plus - minus) / (2.0 * h);
                    let analytic = jac.column(c);
                    let err = (numeric - analytic).norm();
                    assert!(
                        err < 1e-7 * (1.0 + numeric.norm()),
                        "end {e} column {c}: {err} ({numeric} vs {analytic})"
                    );
                }
            }
        }
    }
}

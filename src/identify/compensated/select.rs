//! Which non-geometric terms the data identify (docs/MATH.md §10): a term whose own values are
//! absent or constant over the calibration samples cannot be told from an encoder offset; a term
//! whose column the columns already in the fit nearly explain (its [`independence`] below
//! [`IDENTIFIABLE_INDEPENDENCE`]) cannot be told from the other parameters. Terms are taken in
//! order: joint compliances, backlashes, link compliances; each one left out gets its cause
//! ([`Unidentifiable`]).

use nalgebra::{Cholesky, DMatrix, DVector, Vector3};

use super::loads::Loads;
use super::model::joint_column;
use super::model::{ExtendedParameters, ExtendedProblem};
use super::terms::{NonGeometricTerm, Unidentifiable};
use super::{IDENTIFIABLE_INDEPENDENCE, LEVER_FLOOR_M, LOAD_FLOOR};
use crate::identify::IdentifyError;
use crate::identify::determined::extended_basis;
use crate::identify::likelihood::{check_rank, scaled_conditioning};
use crate::model::robot::Robot;

/// Every term the robot could have: compliance and backlash of every joint, three compliances
/// of every bending link.
pub(super) fn all_terms(robot: &Robot, links: usize) -> Vec<NonGeometricTerm> {
    let mut all: Vec<NonGeometricTerm> = (0..robot.dof())
        .map(NonGeometricTerm::JointCompliance)
        .collect();
    all.extend((0..robot.dof()).map(NonGeometricTerm::Backlash));
    for l in 0..links {
        all.extend((0..3).map(|a| NonGeometricTerm::LinkCompliance(l, a)));
    }
    all
}

/// The terms chosen at a state: the state with only them, and, when known already, the normal
/// equations there.
pub(super) struct Selection {
    pub(super) state: ExtendedParameters,
    pub(super) normal_equations: Option<(DMatrix<f64>, DVector<f64>)>,
}

/// Chooses the identifiable terms at `state` (values of the previously active terms carried
/// over), recording why each other one is not. With `geometry`, a basis of the geometric
/// directions the rows determine (the others undetermined, [`crate::identify::determined`]),
/// a term's independence is that from those directions; without, the geometry must be
/// determined whole (the rank check).
pub(super) fn select_terms(
    problem: &mut ExtendedProblem<'_>,
    state: &ExtendedParameters,
    calibration: &[usize],
    reasons: &mut Vec<(NonGeometricTerm, Unidentifiable)>,
    geometry: Option<&DMatrix<f64>>,
) -> Result<Selection, IdentifyError> {
    let previous: Vec<(NonGeometricTerm, f64)> = problem
        .extended
        .terms
        .iter()
        .copied()
        .zip(state.values.iter().copied())
        .collect();
    reasons.clear();
    let mut candidates = varying_terms(problem, calibration, reasons);
    if geometry.is_some() {
        candidates.retain(|e| {
            let moves = lever(problem, &state.model, *e, calibration) > LEVER_FLOOR_M;
            if !moves {
                reasons.push((*e, Unidentifiable::MovesNoPoint));
            }
            moves
        });
    }
    let value_of = |e: &NonGeometricTerm| {
        previous
            .iter()
            .find(|(p, _)| p == e)
            .map_or(0.0, |(_, v)| *v)
    };
    problem.extended.terms = candidates.clone();
    let full = ExtendedParameters {
        model: state.model.clone(),
        values: candidates.iter().map(value_of).collect(),
    };
    let (h, g, _) = problem.normal_equations(&full);
    let n = problem.extended.layout.len;
    let names = problem.extended.names(&state.model);
    let active = match geometry {
        None => {
            check_rank(&h.view((0, 0), (n, n)).into_owned(), &names[..n])?;
            independent_terms(&h, n, &candidates, &names, reasons)
        }
        Some(basis) => {
            let p = extended_basis(basis, candidates.len());
            let reduced = p.transpose() * &h * &p;
            let r = basis.ncols();
            let mut columns: Vec<String> = (1..=r)
                .map(|i| format!("determined geometric direction {i}"))
                .collect();
            columns.extend_from_slice(&names[n..]);
            independent_terms(&reduced, r, &candidates, &columns, reasons)
        }
    };
    problem.extended.terms = active.clone();
    // Dropped terms at zero leave the active ones' normal equations a block of these.
    let dropped_at_zero = candidates
        .iter()
        .zip(&full.values)
        .all(|(e, v)| active.contains(e) || *v == 0.0);
    let normal_equations = dropped_at_zero.then(|| active_block(&h, &g, n, &candidates, &active));
    Ok(Selection {
        state: ExtendedParameters {
            model: state.model.clone(),
            values: active.iter().map(value_of).collect(),
        },
        normal_equations,
    })
}

/// The largest motion of any measured point per unit rotation of term `e` (per rad of its
/// joint, or of its link about the term's axis) over the calibration samples `calibration`, at
/// `model` and the commanded configurations, metres.
fn lever(
    problem: &ExtendedProblem<'_>,
    model: &crate::model::cpc::CpcModel,
    e: NonGeometricTerm,
    calibration: &[usize],
) -> f64 {
    let mut largest = 0.0f64;
    for &i in calibration {
        let s = &problem.rows.data().samples[i];
        if s.q.len() != model.dof() {
            continue;
        }
        let moved = model.world_from_moved(&s.q);
        problem.rows.for_sample(i, |end, _, _| {
            let end_model = &model.ends[end];
            let frame = end_model
                .joint
                .map_or(nalgebra::Isometry3::identity(), |k| moved[k]);
            let p = frame * nalgebra::Point3::from(end_model.point_m);
            let motion = match e {
                NonGeometricTerm::JointCompliance(m) | NonGeometricTerm::Backlash(m) => {
                    joint_column(model, end, m, &moved, &p).norm()
                }
                NonGeometricTerm::LinkCompliance(l, a) => {
                    let b = &problem.extended.loads.links[l];
                    if b.carries[end] {
                        let world_from_link = b.world_from_link(model, &moved);
                        let axis = world_from_link.rotation * Vector3::ith(a, 1.0);
                        let root = nalgebra::Point3::from(world_from_link.translation.vector);
                        axis.cross(&(p - root)).norm()
                    } else {
                        0.0
                    }
                }
            };
            largest = largest.max(motion);
        });
    }
    largest
}

/// The terms whose own values vary over the calibration samples under the problem's sides; the
/// cause of each other one goes to `reasons`.
fn varying_terms(
    problem: &ExtendedProblem<'_>,
    calibration: &[usize],
    reasons: &mut Vec<(NonGeometricTerm, Unidentifiable)>,
) -> Vec<NonGeometricTerm> {
    let loads = problem.extended.loads;
    all_terms(loads.robot, loads.links.len())
        .into_iter()
        .filter(
            |e| match loads.constant_cause(*e, calibration, &problem.extended.sides) {
                Some(reason) => {
                    reasons.push((*e, reason));
                    false
                }
                None => true,
            },
        )
        .collect()
}

/// Of `candidates` (columns `n..` of the normal matrix `h`, after the `n` geometric ones, named
/// by `names`), in order, those independent enough of the geometry and of those taken before
/// them; the cause of each other one goes to `reasons`.
fn independent_terms(
    h: &DMatrix<f64>,
    n: usize,
    candidates: &[NonGeometricTerm],
    names: &[String],
    reasons: &mut Vec<(NonGeometricTerm, Unidentifiable)>,
) -> Vec<NonGeometricTerm> {
    let mut kept: Vec<usize> = (0..n).collect();
    let mut active = Vec::new();
    for (x, e) in candidates.iter().enumerate() {
        kept.push(n + x);
        let sub = DMatrix::from_fn(kept.len(), kept.len(), |a, b| h[(kept[a], kept[b])]);
        let independence = independence(&sub);
        if independence >= IDENTIFIABLE_INDEPENDENCE {
            active.push(*e);
            continue;
        }
        let columns: Vec<String> = kept.iter().map(|&c| names[c].clone()).collect();
        kept.pop();
        reasons.push((
            *e,
            Unidentifiable::Entangled {
                entangled_with: entangled_with(&sub, &columns),
                independence,
            },
        ));
    }
    active
}

/// The block of the normal equations `h`, `g` (the `n` geometric columns, then `candidates`)
/// that the geometry and the `active` terms span.
fn active_block(
    h: &DMatrix<f64>,
    g: &DVector<f64>,
    n: usize,
    candidates: &[NonGeometricTerm],
    active: &[NonGeometricTerm],
) -> (DMatrix<f64>, DVector<f64>) {
    let index: Vec<usize> = (0..n)
        .chain(
            candidates
                .iter()
                .enumerate()
                .filter(|(_, e)| active.contains(e))
                .map(|(x, _)| n + x),
        )
        .collect();
    (
        DMatrix::from_fn(index.len(), index.len(), |a, b| h[(index[a], index[b])]),
        DVector::from_fn(index.len(), |a, _| g[index[a]]),
    )
}

impl Loads<'_> {
    /// Why term `e` cannot be identified from the calibration samples (`calibration`) under
    /// `sides`, when that shows in its own values alone.
    pub(super) fn constant_cause(
        &self,
        e: NonGeometricTerm,
        calibration: &[usize],
        sides: &[Vec<f64>],
    ) -> Option<Unidentifiable> {
        let values: Vec<f64> = calibration
            .iter()
            .map(|&i| match e {
                NonGeometricTerm::JointCompliance(m) => self.joint[i][m],
                NonGeometricTerm::Backlash(m) => sides[i][m],
                NonGeometricTerm::LinkCompliance(l, a) => self.link[i][l][a],
            })
            .collect();
        let largest = values.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let level = calibration.iter().map(|&i| match e {
            NonGeometricTerm::JointCompliance(m) => self.level.0[i][m].abs(),
            NonGeometricTerm::Backlash(_) => f64::INFINITY,
            NonGeometricTerm::LinkCompliance(l, a) => self.level.1[i][l][a].abs(),
        });
        if level.fold(0.0f64, f64::max) <= LOAD_FLOOR {
            return Some(match largest <= LOAD_FLOOR {
                true => Unidentifiable::NoLoad,
                false => Unidentifiable::LeanOnly,
            });
        }
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        match e {
            NonGeometricTerm::Backlash(_) if largest == 0.0 => Some(Unidentifiable::NoKnownSide),
            NonGeometricTerm::Backlash(_) if hi == lo => {
                Some(Unidentifiable::SameSide { positive: hi > 0.0 })
            }
            _ if largest <= LOAD_FLOOR => Some(Unidentifiable::NoLoad),
            _ if hi - lo <= 1e-6 * largest => Some(Unidentifiable::SameLoad),
            _ => None,
        }
    }
}

/// The parameters the last column of the normal matrix `h` (named by `columns`) is entangled
/// with: those whose estimates its estimate would correlate with most (|correlation| ≥ 0.5,
/// at most three, the correlation given), or, where `h` is singular, those of the direction it
/// leaves undetermined; none: the other parameters.
fn entangled_with(h: &DMatrix<f64>, columns: &[String]) -> Vec<String> {
    let last = h.nrows() - 1;
    let named: Vec<String> = match Cholesky::new(h.clone()) {
        Some(c) => {
            let cov = c.inverse();
            let mut correlated: Vec<(f64, &String)> = (0..last)
                .map(|j| {
                    let r = cov[(last, j)] / (cov[(last, last)] * cov[(j, j)]).sqrt();
                    (r, &columns[j])
                })
                .filter(|(r, _)| r.abs() >= 0.5)
                .collect();
            correlated.sort_by(|a, b| b.0.abs().total_cmp(&a.0.abs()));
            let mut named: Vec<String> = Vec::new();
            for (r, name) in correlated {
                // A joint's two axis-direction (or location) parameters share one name.
                if named.len() < 3 && !named.iter().any(|n| n.starts_with(name.as_str())) {
                    named.push(format!("{name} (correlation {r:+.2})"));
                }
            }
            named
        }
        None => {
            let (_, v) = scaled_conditioning(h);
            crate::identify::pose::weak_parameters(&v, columns)
                .split(", ")
                .filter(|w| *w != columns[last])
                .map(String::from)
                .collect()
        }
    };
    named
}

/// How far the last column of the column-scaled normal matrix `h` stands from the span of the
/// others: `1/sqrt((H⁻¹)ₙₙ)` of the scaled matrix, 1 for a column orthogonal to them, 0 for one
/// they explain.
fn independence(h: &DMatrix<f64>) -> f64 {
    let n = h.nrows();
    let d: Vec<f64> = (0..n).map(|i| h[(i, i)]).collect();
    let scaled = DMatrix::from_fn(n, n, |i, j| h[(i, j)] / (d[i] * d[j]).sqrt());
    match Cholesky::new(scaled) {
        Some(c) => {
            let mut e = DVector::zeros(n);
            e[n - 1] = 1.0;
            let x = c.solve(&e);
            1.0 / x[n - 1].max(1e-300).sqrt()
        }
        None => 0.0,
    }
}

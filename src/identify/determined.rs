//! What a set of rows determines (docs/MATH.md §7, "Undetermined directions"): the split of the
//! local parameters into the directions the weighted Jacobian determines and those it does not,
//! read from the eigen-decomposition of the column-scaled normal matrix. The refinement steps
//! only within the determined subspace ([`Subspace::basis`]), so that every undetermined
//! combination keeps its starting value, and reports each undetermined direction by the
//! parameters it moves ([`UndeterminedDirection`]).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::identify::likelihood::RCOND;

/// One direction of the local parameters the rows do not determine: the parameters it moves
/// (joint and end names, largest first), its relative singular value (below [`RCOND`]), and,
/// once [`crate::identify::undetermined`] has seen the model and the rows, the
/// direction in words (joint and quantity) and its cause where the rig can tell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UndeterminedDirection {
    pub parameters: String,
    pub relative_singular_value: f64,
    /// The quantities it moves, largest first: "axis direction of joint 'wrist_3' together
    /// with the point of end 'tool' across joint 'wrist_3''s axis".
    #[serde(default)]
    pub description: String,
    /// Why the rows do not determine it, where the rig can tell (a target on a joint's axis).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cause: Option<String>,
}

impl UndeterminedDirection {
    /// The direction in words with its cause: how reports print it and how summaries count it.
    pub fn words(&self) -> String {
        let what = if self.description.is_empty() {
            &self.parameters
        } else {
            &self.description
        };
        match &self.cause {
            Some(cause) => format!("{what} ({cause})"),
            None => what.clone(),
        }
    }
}

/// The determined subspace of a normal matrix with undetermined directions.
#[derive(Debug, Clone)]
pub struct Subspace {
    /// Columns spanning the determined directions in the local parameters: a step is
    /// `basis · z` for `z` with one entry per determined direction.
    pub basis: DMatrix<f64>,
    /// The directions left out.
    pub undetermined: Vec<UndeterminedDirection>,
    /// Each of them as a step of the local parameters (in the order of `undetermined`), scaled
    /// as the columns are: a unit step of the column-scaled problem. They span the eigenvectors
    /// left out, combined so that each moves one pivot parameter that no other moves (see
    /// `canonical`), which makes them the same from trial to trial.
    pub directions: Vec<DVector<f64>>,
    /// The smallest relative singular value among the determined directions.
    pub smallest_determined: f64,
    /// The scale of each column of the normal matrix it was split from (its diagonal, 1 where
    /// that is not positive).
    column_scales: Vec<f64>,
}

/// What a normal matrix determines.
#[derive(Debug, Clone)]
pub enum Determined {
    /// Every direction: every column has a positive diagonal and every relative singular value
    /// of the column-scaled Jacobian is at least the threshold; the smallest of them.
    All { relative_singular_value: f64 },
    /// Some directions only.
    Part(Subspace),
}

/// What the normal matrix `h` (columns called `names`) determines, at [`RCOND`]; `None` when its
/// decomposition has no finite positive eigenvalue (the likelihood's rank check then says why).
pub fn determined(h: &DMatrix<f64>, names: &[String]) -> Option<Determined> {
    below(h, names, RCOND)
}

/// The relative singular value below which a descent that started with undetermined
/// directions keeps leaving a direction out at later iterates: away from the start's exact
/// symmetry (a target on a joint's axis), the directions it left are determined only by the
/// noise, to relative singular values of about 1e-5 on the arm at 0.1 mm.
pub const TURNED_RCOND: f64 = 1e-4;

/// As [`determined`], with `threshold` in place of [`RCOND`].
pub fn below(h: &DMatrix<f64>, names: &[String], threshold: f64) -> Option<Determined> {
    let split = Split::of(h)?;
    let left: Vec<usize> = (0..h.nrows())
        .filter(|&i| split.ratio(i) < threshold)
        .collect();
    Some(if left.is_empty() {
        Determined::All {
            relative_singular_value: (0..h.nrows()).map(|i| split.ratio(i)).fold(1.0, f64::min),
        }
    } else {
        Determined::Part(split.subspace(&left, names))
    })
}

/// `basis` (n × r) with `extra` more parameters after its `n`, each kept whole: the block
/// diagonal of `basis` and the identity of size `extra`.
pub(crate) fn extended_basis(basis: &DMatrix<f64>, extra: usize) -> DMatrix<f64> {
    let (n, r) = basis.shape();
    let mut out = DMatrix::zeros(n + extra, r + extra);
    out.view_mut((0, 0), (n, r)).copy_from(basis);
    for i in 0..extra {
        out[(n + i, r + i)] = 1.0;
    }
    out
}

/// The basis a descent that started with undetermined directions steps in at a later iterate
/// whose normal matrix is `h`, its first `names.len()` columns the geometric parameters (called
/// `names`), the others kept whole: the geometric block's directions at or above
/// [`TURNED_RCOND`] (every direction when none is below it).
pub(crate) fn turned_basis(h: &DMatrix<f64>, names: &[String]) -> DMatrix<f64> {
    let n = names.len();
    let geometric = h.view((0, 0), (n, n)).into_owned();
    let basis = match below(&geometric, names, TURNED_RCOND) {
        Some(Determined::Part(turned)) => turned.basis,
        _ => DMatrix::identity(n, n),
    };
    extended_basis(&basis, h.nrows() - n)
}

/// The eigen-decomposition of a normal matrix with its columns scaled to a unit diagonal.
struct Split {
    /// The column scales: the diagonal (1 where it is not positive).
    d: Vec<f64>,
    eigen: nalgebra::SymmetricEigen<f64, nalgebra::Dyn>,
    largest: f64,
}

impl Split {
    /// The split of `h`; `None` when no direction is determined at all.
    fn of(h: &DMatrix<f64>) -> Option<Split> {
        let n = h.nrows();
        // A column no row moves has a zero diagonal: scaled by 1 it is a zero column, an
        // eigenvector of eigenvalue 0, and so undetermined.
        let d: Vec<f64> = (0..n)
            .map(|i| h[(i, i)])
            .map(|v| if v.is_finite() && v > 0.0 { v } else { 1.0 })
            .collect();
        let scaled = DMatrix::from_fn(n, n, |i, j| {
            if h[(i, i)] > 0.0 && h[(j, j)] > 0.0 {
                h[(i, j)] / (d[i] * d[j]).sqrt()
            } else {
                0.0
            }
        });
        let eigen = scaled.symmetric_eigen();
        let largest = eigen.eigenvalues.max();
        (largest.is_finite() && largest > 0.0).then_some(Split { d, eigen, largest })
    }

    /// The relative singular value of eigen-direction `i`.
    fn ratio(&self, i: usize) -> f64 {
        (self.eigen.eigenvalues[i].max(0.0) / self.largest).sqrt()
    }

    /// The relative singular value of the unit scaled direction `v`, which lies in the span of
    /// the eigen-directions `left`.
    fn rayleigh(&self, v: &DVector<f64>, left: &[usize]) -> f64 {
        let quotient: f64 = left
            .iter()
            .map(|&i| {
                self.eigen.eigenvalues[i].max(0.0)
                    * self.eigen.eigenvectors.column(i).dot(v).powi(2)
            })
            .sum();
        (quotient / self.largest).sqrt()
    }

    /// The subspace without the eigen-directions `left` (parameters called `names`).
    fn subspace(&self, left: &[usize], names: &[String]) -> Subspace {
        let n = self.d.len();
        let determined: Vec<usize> = (0..n).filter(|i| !left.contains(i)).collect();
        let basis = DMatrix::from_fn(n, determined.len(), |r, c| {
            self.eigen.eigenvectors[(r, determined[c])] / self.d[r].sqrt()
        });
        let vectors = DMatrix::from_fn(n, left.len(), |r, c| self.eigen.eigenvectors[(r, left[c])]);
        let (undetermined, directions) = canonical(&vectors)
            .into_iter()
            .map(|v| {
                let direction = UndeterminedDirection {
                    parameters: direction_parameters(&v, names),
                    relative_singular_value: self.rayleigh(&v, left),
                    description: String::new(),
                    cause: None,
                };
                (
                    direction,
                    DVector::from_fn(n, |r, _| v[r] / self.d[r].sqrt()),
                )
            })
            .unzip();
        Subspace {
            basis,
            undetermined,
            directions,
            smallest_determined: determined
                .iter()
                .map(|&i| self.ratio(i))
                .fold(1.0, f64::min),
            column_scales: self.d.clone(),
        }
    }
}

impl Subspace {
    /// Undetermined direction `k` as a unit step of the column-scaled problem.
    pub(crate) fn scaled_direction(&self, k: usize) -> DVector<f64> {
        let u = &self.directions[k];
        DVector::from_fn(u.len(), |r, _| u[r] * self.column_scales[r].sqrt())
    }

    /// The first undetermined direction that `other` (a normal matrix over other points, such
    /// as the test points, in the same parameters as the one this subspace was split from)
    /// sees: its relative singular value in `other`, column-scaled as that matrix is, at least
    /// [`RCOND`]. With its index in [`Subspace::undetermined`] and that value.
    pub fn seen_by(&self, other: &DMatrix<f64>) -> Option<(usize, f64)> {
        let (n, d) = (other.nrows(), &self.column_scales);
        let scaled = DMatrix::from_fn(n, n, |i, j| other[(i, j)] / (d[i] * d[j]).sqrt());
        let largest = scaled.symmetric_eigen().eigenvalues.max();
        if !(largest.is_finite() && largest > 0.0) {
            return None;
        }
        self.directions.iter().enumerate().find_map(|(k, u)| {
            let seen = ((u.transpose() * other * u)[(0, 0)].max(0.0) / largest).sqrt();
            (seen >= RCOND).then_some((k, seen))
        })
    }
}

/// The unit columns spanning the same space as the orthonormal columns `v` (n × m), each
/// moving one pivot parameter that the others do not move: pivots chosen greedily, the parameter
/// with the largest part of the space not yet pivoted first; then `v · v_P⁻¹`, `v_P` the pivot
/// rows (the reduced echelon form of `vᵀ`, as a rank-revealing QR with column pivoting gives
/// it), each column normalised. Pivots in parameter order.
fn canonical(v: &DMatrix<f64>) -> Vec<DVector<f64>> {
    let (n, m) = v.shape();
    let mut rest = v.clone();
    let mut pivots = Vec::with_capacity(m);
    for _ in 0..m {
        let Some(i) = (0..n).filter(|i| !pivots.contains(i)).max_by(|&a, &b| {
            rest.row(a)
                .norm()
                .total_cmp(&rest.row(b).norm())
                .then(b.cmp(&a))
        }) else {
            break;
        };
        let row = rest.row(i).transpose() / rest.row(i).norm().max(f64::MIN_POSITIVE);
        rest -= &rest * &row * row.transpose();
        pivots.push(i);
    }
    pivots.sort_unstable();
    let at_pivots = DMatrix::from_fn(m, m, |r, c| v[(pivots[r], c)]);
    let Some(inverse) = at_pivots.try_inverse() else {
        return v.column_iter().map(|c| c.into_owned()).collect();
    };
    let combined = v * inverse;
    combined.column_iter().map(|c| c.normalize()).collect()
}

/// The parameters a direction `v` (scaled columns, unit) moves: the names of its components
/// above a tenth of its largest, each once, largest first.
fn direction_parameters(v: &DVector<f64>, names: &[String]) -> String {
    let biggest = v.amax();
    let mut order: Vec<usize> = (0..v.len()).collect();
    order.sort_by(|&a, &b| v[b].abs().total_cmp(&v[a].abs()).then(a.cmp(&b)));
    let mut seen: Vec<&str> = Vec::new();
    for i in order {
        if v[i].abs() >= 0.1 * biggest && !seen.contains(&names[i].as_str()) {
            seen.push(&names[i]);
        }
    }
    seen.join(" together with ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("p{i}")).collect()
    }

    /// The subspace of `h` (of `n` columns), which must leave a direction undetermined.
    fn part(h: &DMatrix<f64>, n: usize) -> Subspace {
        match determined(h, &names(n)) {
            Some(Determined::Part(s)) => s,
            other => panic!("{h}: {other:?}"),
        }
    }

    #[test]
    fn a_full_rank_matrix_has_no_undetermined_direction() {
        let h = DMatrix::from_row_slice(2, 2, &[4.0, 1.0, 1.0, 3.0]);
        let Some(Determined::All {
            relative_singular_value,
        }) = determined(&h, &names(2))
        else {
            panic!("{h} determines every direction");
        };
        // Scaled to a unit diagonal: [[1, a], [a, 1]], a = 1/√12, eigenvalues 1 ± a.
        let a = 1.0 / 12f64.sqrt();
        assert!((relative_singular_value - ((1.0 - a) / (1.0 + a)).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn a_combination_no_row_sees_is_left_out_and_named() {
        // Rows see p0 + p1 and p2, never p0 − p1.
        let j = DMatrix::from_row_slice(2, 3, &[1.0, 1.0, 0.0, 0.0, 0.0, 2.0]);
        let h = j.transpose() * &j;
        let s = part(&h, 3);
        assert_eq!(s.basis.ncols(), 2);
        assert_eq!(s.undetermined.len(), 1);
        assert_eq!(s.undetermined[0].parameters, "p0 together with p1");
        assert!(s.undetermined[0].relative_singular_value < 1e-7);
        // Every step the basis spans keeps p0 − p1 where it was.
        for c in 0..s.basis.ncols() {
            assert!(
                (s.basis[(0, c)] - s.basis[(1, c)]).abs() < 1e-12,
                "{}",
                s.basis
            );
        }
        // A parameter with no influence at all is undetermined by itself.
        let h = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0]);
        let s = part(&h, 2);
        assert_eq!(s.undetermined[0].parameters, "p1");
        assert_eq!(s.basis.ncols(), 1);
        assert!((s.basis[(0, 0)].abs() - 1.0).abs() < 1e-15 && s.basis[(1, 0)] == 0.0);
    }

    #[test]
    fn the_directions_left_out_are_the_same_whatever_basis_spans_them() {
        // Rows see p0 + p1, p2 + p3 and p4, never p0 − p1 or p2 − p3: any rotation of those two
        // spans the undetermined space, and the canonical directions are them, each alone.
        let a = std::f64::consts::FRAC_1_SQRT_2;
        let u = DVector::from_row_slice(&[a, -a, 0.0, 0.0, 0.0]);
        let w = DVector::from_row_slice(&[0.0, 0.0, a, -a, 0.0]);
        for angle in [0.0f64, 0.3, 1.1, 2.5] {
            let (c, s) = (angle.cos(), angle.sin());
            let v = DMatrix::from_columns(&[&u * c + &w * s, &w * c - &u * s]);
            let out = canonical(&v);
            assert_eq!(out.len(), 2);
            for (got, want) in out.iter().zip([&u, &w]) {
                assert!((got.dot(want).abs() - 1.0).abs() < 1e-12, "{angle}: {got}");
            }
        }
        // Through the subspace: named each by its own pair.
        let j = DMatrix::from_row_slice(
            3,
            5,
            &[
                1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0,
            ],
        );
        let s = part(&(j.transpose() * &j), 5);
        let named: Vec<&str> = s
            .undetermined
            .iter()
            .map(|d| d.parameters.as_str())
            .collect();
        assert_eq!(named, ["p0 together with p1", "p2 together with p3"]);
        for d in &s.undetermined {
            assert!(d.relative_singular_value < 1e-7, "{d:?}");
        }
    }
}

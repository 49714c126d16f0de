//! The exchange algorithm that chooses `n` of a set of candidate rows (docs/MATH.md §8): each
//! candidate `i` brings the information `FᵢᵀFᵢ` (its whitened Jacobian block, a few rows by the
//! determined directions), a choice `S` the information `M = Σ_{i∈S} FᵢᵀFᵢ`, and the objective
//! is `tr(A M⁻¹)` (the predicted mean squared held-out error with `A` the evaluation matrix;
//! A-optimal with `A = PᵀP`) or `−log det M` (D-optimal).
//!
//! First the D-optimal choice: a greedy forward choice on `M + εI` (ε a millionth of the mean
//! information per direction per candidate, so that the first choices fill the rank), then
//! Fedorov's exchange; a trace objective's exchange then starts from it. Fedorov's exchange:
//! each chosen candidate in turn is replaced by the candidate that lowers the objective most,
//! each pair scored through one update of rank `rᵢ + rⱼ` of `M⁻¹` (Woodbury, so that even a
//! saturated choice, which no candidate can leave alone, exchanges), sweep after sweep until a
//! sweep lowers the objective by no more than [`IMPROVEMENT`] of it (at most [`MAX_SWEEPS`]). Every step is a
//! deterministic function of the blocks: candidates are scored in parallel and the best taken
//! with ties to the lowest index.

use nalgebra::{Cholesky, DMatrix};
use rayon::prelude::*;

/// A sweep that lowers the objective by less than this fraction ends the exchange.
pub const IMPROVEMENT: f64 = 1e-9;

/// The most exchange sweeps.
pub const MAX_SWEEPS: usize = 50;

/// What the exchange minimises.
#[derive(Debug, Clone, Copy)]
pub enum Objective<'a> {
    /// `tr(A M⁻¹)`.
    Trace(&'a DMatrix<f64>),
    /// `−log det M`.
    LogDet,
}

/// Why no choice was made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExchangeError {
    #[error("{n} of {candidates} candidates cannot be chosen")]
    TooMany { n: usize, candidates: usize },
    #[error(
        "{n} configurations give {rows} rows, fewer than the {directions} directions of the model they must determine: choose at least {least}"
    )]
    TooFew {
        n: usize,
        rows: usize,
        directions: usize,
        least: usize,
    },
    #[error(
        "no {n} of the candidates determine the model's {directions} directions: the candidates' information is singular"
    )]
    Singular { n: usize, directions: usize },
}

/// A choice and how it was reached.
#[derive(Debug, Clone, PartialEq)]
pub struct Chosen {
    /// The candidates chosen (indices into the blocks), in the order of the choice.
    pub chosen: Vec<usize>,
    /// The objective at the choice: `tr(A M⁻¹)`, or `−log det M`.
    pub objective: f64,
    /// Exchange sweeps made, and candidates exchanged.
    pub sweeps: usize,
    pub exchanges: usize,
}

/// `M⁻¹` and the objective of a choice, kept through rank-`r` updates.
struct State<'a> {
    blocks: &'a [DMatrix<f64>],
    objective: Objective<'a>,
    m_inv: DMatrix<f64>,
    /// `log det M` (for the D objective).
    log_det: f64,
}

impl State<'_> {
    fn value(&self) -> f64 {
        match self.objective {
            Objective::Trace(a) => (a * &self.m_inv).trace(),
            Objective::LogDet => -self.log_det,
        }
    }

    /// The objective after adding each candidate (`None` for those in `taken`), scored in
    /// parallel.
    fn scores(&self, taken: &[bool]) -> Vec<Option<f64>> {
        let base = self.value();
        let d = match self.objective {
            Objective::Trace(a) => Some(&self.m_inv * a * &self.m_inv),
            Objective::LogDet => None,
        };
        (0..self.blocks.len())
            .into_par_iter()
            .map(|j| {
                if taken[j] {
                    return None;
                }
                let f = &self.blocks[j];
                let u = f * &self.m_inv;
                let s = DMatrix::identity(f.nrows(), f.nrows()) + &u * f.transpose();
                let chol = Cholesky::new(s)?;
                Some(match &d {
                    Some(d) => base - (chol.solve(&(f * d * f.transpose()))).trace(),
                    None => base - 2.0 * chol.l().diagonal().iter().map(|v| v.ln()).sum::<f64>(),
                })
            })
            .collect()
    }

    /// Adds candidate `j` (Woodbury).
    fn add(&mut self, j: usize) {
        let f = &self.blocks[j];
        let u = f * &self.m_inv;
        let s = DMatrix::identity(f.nrows(), f.nrows()) + &u * f.transpose();
        if let Some(chol) = Cholesky::new(s) {
            self.log_det += 2.0 * chol.l().diagonal().iter().map(|v| v.ln()).sum::<f64>();
            self.m_inv -= u.transpose() * chol.solve(&u);
        }
    }
}

/// The best candidate of `scores` (lowest objective, ties to the lowest index).
fn best(scores: &[Option<f64>]) -> Option<(usize, f64)> {
    let mut out: Option<(usize, f64)> = None;
    for (j, s) in scores.iter().enumerate() {
        if let Some(v) = s.filter(|v| v.is_finite())
            && out.is_none_or(|(_, b)| v < b)
        {
            out = Some((j, v));
        }
    }
    out
}

/// `M⁻¹` and `log det M` of the candidates `chosen`, exactly; `None` when `M` is singular.
fn exact(blocks: &[DMatrix<f64>], chosen: &[usize], dim: usize) -> Option<(DMatrix<f64>, f64)> {
    let mut m = DMatrix::zeros(dim, dim);
    for &i in chosen {
        m.gemm_tr(1.0, &blocks[i], &blocks[i], 1.0);
    }
    let chol = Cholesky::new(m)?;
    let log_det = 2.0 * chol.l().diagonal().iter().map(|v| v.ln()).sum::<f64>();
    let inv = chol.inverse();
    inv.iter().all(|v| v.is_finite()).then_some((inv, log_det))
}

/// Chooses `n` of `blocks` (each the same number of columns, `dim`) minimising `objective`
/// (see the module docs).
pub fn choose(
    blocks: &[DMatrix<f64>],
    dim: usize,
    objective: Objective<'_>,
    n: usize,
) -> Result<Chosen, ExchangeError> {
    if n > blocks.len() || n == 0 {
        return Err(ExchangeError::TooMany {
            n,
            candidates: blocks.len(),
        });
    }
    let rows_each = blocks.iter().map(DMatrix::nrows).max().unwrap_or(0).max(1);
    if n * rows_each < dim {
        return Err(ExchangeError::TooFew {
            n,
            rows: n * rows_each,
            directions: dim,
            least: dim.div_ceil(rows_each),
        });
    }
    // The D-optimal choice first, by its own greedy start and exchange (it fills the rank
    // and rarely ends in a poor local optimum); a trace objective's exchange starts from it.
    let d = improve(blocks, dim, Objective::LogDet, greedy(blocks, dim, n))?;
    match objective {
        Objective::LogDet => Ok(d),
        Objective::Trace(_) => {
            let chosen = improve(blocks, dim, objective, d.chosen)?;
            Ok(Chosen {
                sweeps: d.sweeps + chosen.sweeps,
                exchanges: d.exchanges + chosen.exchanges,
                ..chosen
            })
        }
    }
}

/// The exchange of `objective` from the choice `start`.
fn improve(
    blocks: &[DMatrix<f64>],
    dim: usize,
    objective: Objective<'_>,
    start: Vec<usize>,
) -> Result<Chosen, ExchangeError> {
    let singular = ExchangeError::Singular {
        n: start.len(),
        directions: dim,
    };
    let (m_inv, log_det) = exact(blocks, &start, dim).ok_or(singular.clone())?;
    let mut state = State {
        blocks,
        objective,
        m_inv,
        log_det,
    };
    exchange(&mut state, start).ok_or(singular)
}

/// The greedy forward choice of `n` candidates for the D objective on the ridged information.
fn greedy(blocks: &[DMatrix<f64>], dim: usize, n: usize) -> Vec<usize> {
    let total: f64 = blocks.iter().map(|f| f.norm_squared()).sum();
    let ridge = (1e-6 * total / (dim * blocks.len()).max(1) as f64).max(f64::MIN_POSITIVE);
    let mut state = State {
        blocks,
        objective: Objective::LogDet,
        m_inv: DMatrix::identity(dim, dim) / ridge,
        log_det: dim as f64 * ridge.ln(),
    };
    let mut taken = vec![false; blocks.len()];
    let mut chosen = Vec::with_capacity(n);
    while chosen.len() < n {
        let Some((j, _)) = best(&state.scores(&taken)) else {
            break;
        };
        state.add(j);
        taken[j] = true;
        chosen.push(j);
    }
    // Too few could be scored (a defect of the blocks): fill in index order.
    let rest: Vec<usize> = (0..blocks.len()).filter(|&j| !taken[j]).collect();
    chosen.extend(rest.into_iter().take(n - chosen.len()));
    chosen
}

/// Each candidate's `Fⱼ M⁻¹` and `Fⱼ M⁻¹ A M⁻¹` (the latter for the trace objective) at the
/// current choice, and their products with its own `Fⱼᵀ`.
struct Products {
    u: Vec<DMatrix<f64>>,
    v: Vec<Option<DMatrix<f64>>>,
    uf: Vec<DMatrix<f64>>,
    vf: Vec<Option<DMatrix<f64>>>,
}

impl Products {
    fn of(state: &State<'_>) -> Products {
        let d = match state.objective {
            Objective::Trace(a) => Some(&state.m_inv * a * &state.m_inv),
            Objective::LogDet => None,
        };
        let each: Vec<_> = (state.blocks.par_iter())
            .map(|f| {
                let u = f * &state.m_inv;
                let v = d.as_ref().map(|d| f * d);
                let uf = &u * f.transpose();
                let vf = v.as_ref().map(|v| v * f.transpose());
                (u, v, uf, vf)
            })
            .collect();
        let mut p = Products {
            u: Vec::with_capacity(each.len()),
            v: Vec::with_capacity(each.len()),
            uf: Vec::with_capacity(each.len()),
            vf: Vec::with_capacity(each.len()),
        };
        for (u, v, uf, vf) in each {
            p.u.push(u);
            p.v.push(v);
            p.uf.push(uf);
            p.vf.push(vf);
        }
        p
    }
}

/// The objective after exchanging chosen candidate `out` for candidate `j` (`base` the
/// objective now): `M' = M + Gᵀ Σ G` with `G = [Fⱼ; F_out]` and `Σ = diag(I, −I)`, through
/// `K = Σ + G M⁻¹ Gᵀ`; `None` when `M'` would be singular.
fn exchanged(state: &State<'_>, p: &Products, (out, j): (usize, usize), base: f64) -> Option<f64> {
    let fo = &state.blocks[out];
    let (rj, ro) = (state.blocks[j].nrows(), fo.nrows());
    // The blocks of G M⁻¹ Gᵀ (and G D Gᵀ): Fⱼ M⁻¹ F_outᵀ off the diagonal, M⁻¹ symmetric.
    let square = |own_j: &DMatrix<f64>, own_o: &DMatrix<f64>, across: &DMatrix<f64>| {
        let mut k = DMatrix::zeros(rj + ro, rj + ro);
        k.view_mut((0, 0), (rj, rj)).copy_from(own_j);
        k.view_mut((rj, rj), (ro, ro)).copy_from(own_o);
        k.view_mut((0, rj), (rj, ro)).copy_from(across);
        k.view_mut((rj, 0), (ro, rj)).copy_from(&across.transpose());
        k
    };
    let mut k = square(&p.uf[j], &p.uf[out], &(&p.u[j] * fo.transpose()));
    for i in 0..rj {
        k[(i, i)] += 1.0;
    }
    for i in rj..rj + ro {
        k[(i, i)] -= 1.0;
    }
    let lu = k.lu();
    // det M'/det M = det(Σ) det K.
    let ratio = if ro % 2 == 0 { 1.0 } else { -1.0 } * lu.determinant();
    if ratio.is_nan() || ratio <= 1e-10 {
        return None;
    }
    Some(match state.objective {
        Objective::LogDet => base - ratio.ln(),
        Objective::Trace(_) => {
            let across = p.v[j].as_ref()? * fo.transpose();
            let gdg = square(p.vf[j].as_ref()?, p.vf[out].as_ref()?, &across);
            base - lu.solve(&gdg)?.trace()
        }
    })
}

/// Fedorov's exchange from `chosen`; `None` when the choice turns singular.
fn exchange(state: &mut State<'_>, mut chosen: Vec<usize>) -> Option<Chosen> {
    let dim = state.m_inv.nrows();
    let mut taken = vec![false; state.blocks.len()];
    for &i in &chosen {
        taken[i] = true;
    }
    let (mut sweeps, mut exchanges) = (0, 0);
    let mut products = Products::of(state);
    while sweeps < MAX_SWEEPS {
        sweeps += 1;
        let start = state.value();
        for s in 0..chosen.len() {
            let current = state.value();
            let out = chosen[s];
            let scores: Vec<Option<f64>> = (0..state.blocks.len())
                .into_par_iter()
                .map(|j| match taken[j] {
                    true => None,
                    false => exchanged(state, &products, (out, j), current),
                })
                .collect();
            let Some((j, v)) = best(&scores) else {
                continue;
            };
            if v >= current - IMPROVEMENT * current.abs() {
                continue;
            }
            (taken[out], taken[j]) = (false, true);
            chosen[s] = j;
            exchanges += 1;
            (state.m_inv, state.log_det) = exact(state.blocks, &chosen, dim)?;
            products = Products::of(state);
        }
        if state.value() >= start - IMPROVEMENT * start.abs() {
            break;
        }
    }
    Some(Chosen {
        objective: state.value(),
        chosen,
        sweeps,
        exchanges,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows `[1, x, x²]` of a quadratic fit at `x` in [−1, 1]: the D-optimal design of three
    /// points is {−1, 0, 1}, and so is the one that minimises the integrated variance.
    fn quadratic(xs: &[f64]) -> Vec<DMatrix<f64>> {
        xs.iter()
            .map(|&x| DMatrix::from_row_slice(1, 3, &[1.0, x, x * x]))
            .collect()
    }

    #[test]
    fn the_exchange_finds_the_known_optimal_designs_of_a_quadratic_fit() {
        let xs: Vec<f64> = (0..41).map(|i| -1.0 + i as f64 / 20.0).collect();
        let blocks = quadratic(&xs);
        let mut d = choose(&blocks, 3, Objective::LogDet, 3).unwrap().chosen;
        d.sort();
        assert_eq!(d, [0, 20, 40]);
        // Integrated variance over [−1, 1]: A = ∫ f fᵀ dx / 2.
        let a = DMatrix::from_row_slice(
            3,
            3,
            &[
                1.0,
                0.0,
                1.0 / 3.0,
                0.0,
                1.0 / 3.0,
                0.0,
                1.0 / 3.0,
                0.0,
                0.2,
            ],
        );
        let c = choose(&blocks, 3, Objective::Trace(&a), 3).unwrap();
        let mut i = c.chosen.clone();
        i.sort();
        assert_eq!(i, [0, 20, 40]);
        // Its objective: the integrated variance of the three-point design, exactly.
        let m: DMatrix<f64> = [0, 20, 40]
            .iter()
            .map(|&k| blocks[k].transpose() * &blocks[k])
            .sum();
        let exact = (&a * m.try_inverse().unwrap()).trace();
        assert!(
            (c.objective - exact).abs() < 1e-12 * exact,
            "{} against {exact}",
            c.objective
        );
        // Six points of the quadratic: the I-optimal design weights the middle more than the
        // D-optimal one (the D-optimal puts two at each of −1, 0, 1; with distinct points:
        // the neighbours).
        let d6 = choose(&blocks, 3, Objective::LogDet, 6).unwrap();
        let i6 = choose(&blocks, 3, Objective::Trace(&a), 6).unwrap();
        let value = |chosen: &[usize]| {
            let m: DMatrix<f64> = chosen
                .iter()
                .map(|&k| blocks[k].transpose() * &blocks[k])
                .sum();
            (&a * m.try_inverse().unwrap()).trace()
        };
        assert!(value(&i6.chosen) <= value(&d6.chosen) + 1e-15);
    }

    #[test]
    fn too_few_rows_and_a_singular_set_are_refused() {
        let blocks = quadratic(&[-1.0, 0.0, 1.0]);
        assert_eq!(
            choose(&blocks, 3, Objective::LogDet, 2).unwrap_err(),
            ExchangeError::TooFew {
                n: 2,
                rows: 2,
                directions: 3,
                least: 3
            }
        );
        let same = quadratic(&[0.5, 0.5, 0.5, 0.5]);
        assert!(matches!(
            choose(&same, 3, Objective::LogDet, 3),
            Err(ExchangeError::Singular { .. })
        ));
    }
}

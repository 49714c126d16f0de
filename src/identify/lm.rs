//! The one Levenberg–Marquardt driver (docs/MATH.md §7), shared by the maximum-likelihood
//! refinement ([`crate::identify::refine`]) and the compensated method
//! ([`crate::identify::compensated`]): a `Problem` says its cost and how a step moves its
//! state; the caller gives the normal equations at each iterate; `descend` damps, steps and
//! decides when to stop, and says how it ended ([`Termination`]).

use std::fmt;

use nalgebra::{Cholesky, DMatrix, DVector, Dyn};
use serde::{Deserialize, Serialize};

use crate::identify::IdentifyError;

/// Most Levenberg–Marquardt iterations.
pub const MAX_ITERATIONS: usize = 100;
/// The Levenberg–Marquardt damping of the first step, relative to the normal matrix's diagonal.
/// Small, since Method-I starts the descent close to the optimum: nearly a Gauss–Newton step,
/// which on the head converges in about 5 iterations where a damping of 1e-3 took 11 (the
/// damping slows the steps along the weakly determined directions); a step that raises the
/// cost raises the damping.
pub const INITIAL_DAMPING: f64 = 1e-6;

/// Why the descent stopped (after argmin's `TerminationReason`). Displayed as
/// `converged: cost changed by 1.234e-15`, `converged: no step lowers the cost` or
/// `stopped: 100 iterations`; written in JSON files by serde with its fields
/// (`{"converged":{"cost_change":1.2345678901234e-15}}`, `"no_descent"`,
/// `{"max_iterations":100}`), the cost change with every digit, so that it reads back exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The last accepted step lowered the cost by at most 1e-12 of it, or moved the parameters
    /// by less than 1e-13: `cost_change` is that step's decrease of the cost.
    Converged { cost_change: f64 },
    /// No damped step lowers the cost: the model is at a minimum to rounding.
    NoDescent,
    /// The iteration limit was reached before convergence.
    MaxIterations(usize),
}

impl Termination {
    /// Whether the descent converged (to a minimum, by either test) rather than ran out of
    /// iterations.
    pub fn converged(&self) -> bool {
        !matches!(self, Termination::MaxIterations(_))
    }
}

impl fmt::Display for Termination {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Termination::Converged { cost_change } => {
                write!(f, "converged: cost changed by {cost_change:.3e}")
            }
            Termination::NoDescent => write!(f, "converged: no step lowers the cost"),
            Termination::MaxIterations(n) => write!(f, "stopped: {n} iterations"),
        }
    }
}

/// A least-squares problem Levenberg–Marquardt descends: a state, its cost, and the state moved
/// by a step of local coordinates.
pub(crate) trait Problem {
    type State: Clone;
    /// The weighted cost at `state`.
    fn cost(&self, state: &Self::State) -> f64;
    /// `state` moved by the local coordinates `delta`.
    fn apply(&self, state: &Self::State, delta: &DVector<f64>) -> Self::State;
}

/// Where a descent ended: the state and its cost, the cost it started from, the iterations it
/// took, why it stopped, and the normal matrix of its last iteration (at the final state but
/// for its last step).
pub(crate) struct Descended<S> {
    pub(crate) state: S,
    pub(crate) cost: f64,
    pub(crate) initial_cost: f64,
    pub(crate) iterations: usize,
    pub(crate) termination: Termination,
    pub(crate) last_normal_matrix: Option<DMatrix<f64>>,
}

/// Levenberg–Marquardt on `problem` from `start`, at most [`MAX_ITERATIONS`] iterations, the
/// damping starting at [`INITIAL_DAMPING`]. `normal_equations(it, state)` gives the normal
/// matrix and gradient at the state of iteration `it` (from 1), or an error that ends the
/// descent (a rank check, say).
pub(crate) fn descend<P: Problem>(
    problem: &P,
    start: P::State,
    mut normal_equations: impl FnMut(
        usize,
        &P::State,
    ) -> Result<(DMatrix<f64>, DVector<f64>), IdentifyError>,
) -> Result<Descended<P::State>, IdentifyError> {
    let mut descent = Descent::new(problem, start);
    let initial_cost = descent.cost;
    let mut iterations = 0;
    let mut termination = Termination::MaxIterations(MAX_ITERATIONS);
    let mut last_normal_matrix = None;
    for it in 1..=MAX_ITERATIONS {
        iterations = it;
        let (h, g) = normal_equations(it, &descent.state)?;
        let end = descent.iterate(&h, &g);
        last_normal_matrix = Some(h);
        if let Some(end) = end {
            termination = end;
            break;
        }
    }
    Ok(Descended {
        state: descent.state,
        cost: descent.cost,
        initial_cost,
        iterations,
        termination,
        last_normal_matrix,
    })
}

/// The Levenberg–Marquardt state: the problem's state and cost, and the damping.
struct Descent<'a, P: Problem> {
    problem: &'a P,
    state: P::State,
    cost: f64,
    lambda: f64,
}

impl<'a, P: Problem> Descent<'a, P> {
    /// A descent from `state`, damping [`INITIAL_DAMPING`].
    fn new(problem: &'a P, state: P::State) -> Self {
        let cost = problem.cost(&state);
        Descent {
            problem,
            state,
            cost,
            lambda: INITIAL_DAMPING,
        }
    }

    /// One iteration from the normal equations `h`, `g` at the current state: raises the damping
    /// until a step lowers the cost and takes it. Returns how the descent ends, if it does.
    fn iterate(&mut self, h: &DMatrix<f64>, g: &DVector<f64>) -> Option<Termination> {
        let n = h.nrows();
        while self.lambda < 1e12 {
            let mut damped = h.clone();
            for i in 0..n {
                damped[(i, i)] += self.lambda * h[(i, i)].max(1e-30);
            }
            let Some(chol) = Cholesky::<f64, Dyn>::new(damped) else {
                self.lambda *= 10.0;
                continue;
            };
            let delta = chol.solve(g);
            let candidate = self.problem.apply(&self.state, &delta);
            let new_cost = self.problem.cost(&candidate);
            if new_cost <= self.cost {
                let gain = self.cost - new_cost;
                self.state = candidate;
                self.cost = new_cost;
                self.lambda = (self.lambda / 3.0).max(1e-12);
                let converged = gain <= 1e-12 * self.cost.max(1e-300) || delta.norm() < 1e-13;
                return converged.then_some(Termination::Converged { cost_change: gain });
            }
            self.lambda *= 5.0;
        }
        Some(Termination::NoDescent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn termination_texts_are_the_reports_and_its_json_keeps_its_fields() {
        for (t, text, json) in [
            (
                Termination::Converged {
                    cost_change: 1.25e-15,
                },
                "converged: cost changed by 1.250e-15",
                r#"{"converged":{"cost_change":1.25e-15}}"#,
            ),
            (
                Termination::Converged { cost_change: 0.0 },
                "converged: cost changed by 0.000e0",
                r#"{"converged":{"cost_change":0.0}}"#,
            ),
            (
                Termination::NoDescent,
                "converged: no step lowers the cost",
                r#""no_descent""#,
            ),
            (
                Termination::MaxIterations(100),
                "stopped: 100 iterations",
                r#"{"max_iterations":100}"#,
            ),
        ] {
            assert_eq!(t.to_string(), text);
            assert_eq!(t.converged(), !matches!(t, Termination::MaxIterations(_)));
            assert_eq!(serde_json::to_string(&t).unwrap(), json);
            assert_eq!(serde_json::from_str::<Termination>(json).unwrap(), t);
        }
        // Every digit is written in JSON files, so the value reads back exactly.
        let t = Termination::Converged {
            cost_change: 7.344169716816396e-11,
        };
        let json = serde_json::to_string(&t).unwrap();
        assert_eq!(serde_json::from_str::<Termination>(&json).unwrap(), t);
        // The display text is not its JSON.
        for text in [
            r#""converged: no step lowers the cost""#,
            r#""converged""#,
            r#"{"max_iterations":"many"}"#,
        ] {
            assert!(serde_json::from_str::<Termination>(text).is_err(), "{text}");
        }
    }
}

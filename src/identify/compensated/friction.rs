//! The frictions of the compensated method: the nominal URDF's as the first guess, then per
//! joint the load threshold that, with its backlash refitted, explains the calibration samples
//! best (docs/MATH.md §10).

use super::LOAD_FLOOR;
use super::model::{ExtendedParameters, ExtendedProblem};
use super::terms::NonGeometricTerm;
use crate::identify::lm::Problem;
use crate::model::robot::Robot;

/// Per movable joint of `robot`, the friction its URDF declares (`<dynamics friction>`, when
/// positive): the first guess of the load that holds the joint on its load's side. `None`:
/// every load holds it until the data say otherwise.
pub(super) fn nominal_friction(robot: &Robot) -> Vec<Option<f64>> {
    (0..robot.dof())
        .map(|m| {
            robot
                .movable(m)
                .dynamics
                .map(|d| d.friction)
                .filter(|f| *f > 0.0 && f.is_finite())
        })
        .collect()
}

/// The friction of every joint with a backlash term at `state`, as the load threshold that,
/// with the backlash refitted for it, explains the calibration samples best: the samples whose
/// load side and trailing side differ are sorted by load; for each split (below it they trail,
/// from it on the load holds them) the backlash that fits the samples best, the rest of the
/// model fixed, is a one-dimensional least-squares solution, and the split with the smallest cost
/// gives the friction, halfway across it. Refitting the backlash per split (its profile, rather
/// than the current value) keeps a backlash the previous sides got wrong from deciding the
/// sides.
pub(super) fn estimate_friction(
    problem: &ExtendedProblem<'_>,
    state: &ExtendedParameters,
    calibration: &[usize],
    current: &[Option<f64>],
) -> Vec<Option<f64>> {
    let loads = problem.extended.loads;
    // The gains in χ² units: unweighted rows are scaled by their residual variance.
    let scale = if problem.rows.weighted {
        1.0
    } else {
        let observations = 3 * problem.rows.count;
        let parameters = problem.extended.len();
        (Problem::cost(problem, state) / observations.saturating_sub(parameters).max(1) as f64)
            .max(f64::MIN_POSITIVE)
    };
    (0..loads.robot.dof())
        .map(|m| joint_friction(problem, state, calibration, m, current[m], scale))
        .collect()
}

/// A calibration sample whose side of joint `m`'s play depends on the friction: its load's
/// magnitude, the side trailing the last move and the load's side, and its projection on the
/// joint's backlash column (`wᵀe`, `wᵀw`: [`ExtendedProblem::backlash_projection`]).
struct TellingSample {
    load: f64,
    trailing: f64,
    load_side: f64,
    we: f64,
    ww: f64,
}

/// The friction of joint `m` ([`estimate_friction`]): `current` unless the joint has a
/// backlash term and a split of its telling samples explains them clearly better; `scale`
/// turns cost into χ².
fn joint_friction(
    problem: &ExtendedProblem<'_>,
    state: &ExtendedParameters,
    calibration: &[usize],
    m: usize,
    current: Option<f64>,
    scale: f64,
) -> Option<f64> {
    let loads = problem.extended.loads;
    let Some(x) = problem
        .extended
        .terms
        .iter()
        .position(|e| *e == NonGeometricTerm::Backlash(m))
    else {
        return current;
    };
    let backlash = state.values[x];
    // Samples whose side is the same whatever the friction, and the telling ones.
    let (mut fixed_we, mut fixed_ww) = (0.0, 0.0);
    let mut telling: Vec<TellingSample> = Vec::new();
    for &i in calibration {
        let load = loads.joint[i][m];
        let trailing = loads.trailing(i, m);
        let (we, ww) = problem.backlash_projection(state, i, m, backlash);
        if load.abs() > LOAD_FLOOR && load.signum() != trailing {
            telling.push(TellingSample {
                load: load.abs(),
                trailing,
                load_side: load.signum(),
                we,
                ww,
            });
        } else {
            let side = if load.abs() > LOAD_FLOOR {
                load.signum()
            } else {
                trailing
            };
            fixed_we += side * we;
            fixed_ww += side * side * ww;
        }
    }
    if telling.is_empty() {
        return current;
    }
    telling.sort_by(|a, b| a.load.total_cmp(&b.load));
    // The split the current friction makes.
    let now = current.unwrap_or(0.0);
    let now_split = telling
        .iter()
        .filter(|t| t.load <= now.max(LOAD_FLOOR))
        .count();
    let ((j, best_gain), now_gain) = best_split(&telling, (fixed_we, fixed_ww), now_split, scale);
    // A split found among many fits some of the noise: it replaces the current one only
    // when it lowers the χ² by more than a change point's penalty, 2·ln(candidates).
    if best_gain - now_gain <= 2.0 * ((telling.len() + 1) as f64).ln() {
        return current;
    }
    Some(if j == 0 {
        0.0
    } else if j == telling.len() {
        telling[j - 1].load
    } else {
        0.5 * (telling[j - 1].load + telling[j].load)
    })
}

/// The best split of `telling` (sorted by load) and its gain in χ², and the gain of the split
/// `now_split`: split j has the samples below j trail and the load hold them from j on. The
/// cost is Σ|e|² − (Σ s·wᵀe)² / Σ s²·wᵀw at the best (non-negative) backlash; `fixed` holds
/// the sums over the samples whose side does not depend on the split.
fn best_split(
    telling: &[TellingSample],
    (fixed_we, fixed_ww): (f64, f64),
    now_split: usize,
    scale: f64,
) -> ((usize, f64), f64) {
    let mut now_gain = 0.0;
    let (mut a, mut d) = (fixed_we, fixed_ww);
    for t in telling {
        a += t.load_side * t.we;
        d += t.load_side * t.load_side * t.ww;
    }
    let gain = |a: f64, d: f64| {
        if a > 0.0 && d > 0.0 {
            a * a / d / scale
        } else {
            0.0
        }
    };
    let mut best = (0, gain(a, d));
    if now_split == 0 {
        now_gain = best.1;
    }
    for (j, t) in telling.iter().enumerate() {
        a += t.trailing * t.we - t.load_side * t.we;
        d += t.trailing * t.trailing * t.ww - t.load_side * t.load_side * t.ww;
        let g = gain(a, d);
        if j + 1 == now_split {
            now_gain = g;
        }
        if g > best.1 {
            best = (j + 1, g);
        }
    }
    (best, now_gain)
}

//! The approach direction of each movable joint: the sign of the last move that changed it.

/// A joint move smaller than this (rad or m) leaves the joint's approach direction unchanged.
pub const MOVE_THRESHOLD: f64 = 1e-12;

/// After a move from `from` to `to`: per movable joint, `approach` becomes the sign of the
/// move (−1 or +1) where the joint moved by more than [`MOVE_THRESHOLD`], and stays as it was
/// elsewhere. The approach of a joint is the sign of the last move that changed it.
pub fn track_approach(approach: &mut [f64], from: &[f64], to: &[f64]) {
    for ((a, f), t) in approach.iter_mut().zip(from).zip(to) {
        let delta = t - f;
        if delta.abs() > MOVE_THRESHOLD {
            *a = delta.signum();
        }
    }
}

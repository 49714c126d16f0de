//! The order a selection's configurations are visited in: a short path from the plan's home,
//! the time between two configurations taken as the slowest joint's (each joint's move over its
//! URDF velocity limit, 1 rad/s or 1 m/s where none is given), built nearest neighbour first and
//! shortened by 2-opt (reversing a stretch of the path wherever that shortens it) until no
//! reversal helps (at most [`MAX_PASSES`] passes).

use crate::model::robot::Robot;

/// The most 2-opt passes.
pub const MAX_PASSES: usize = 50;

/// The time from `a` to `b`, s.
fn time(speeds: &[f64], a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).zip(speeds))
        .map(|((x, y), v)| (x - y).abs() / v)
        .fold(0.0, f64::max)
}

/// Each movable joint's speed: its velocity limit, or 1 where none is given.
fn speeds(robot: &Robot) -> Vec<f64> {
    (0..robot.dof())
        .map(|m| {
            let v = robot.movable(m).kind.limits().map_or(0.0, |l| l.velocity);
            if v > 0.0 { v } else { 1.0 }
        })
        .collect()
}

/// The order (indices into `qs`) of a short path through `qs` from `home`, and its time, s.
pub fn short_path(robot: &Robot, home: &[f64], qs: &[Vec<f64>]) -> (Vec<usize>, f64) {
    let v = speeds(robot);
    let mut left: Vec<usize> = (0..qs.len()).collect();
    let mut path: Vec<usize> = Vec::with_capacity(qs.len());
    let mut at = home.to_vec();
    while !left.is_empty() {
        let mut best = 0;
        for (k, &i) in left.iter().enumerate() {
            if time(&v, &at, &qs[i]) < time(&v, &at, &qs[left[best]]) {
                best = k;
            }
        }
        let i = left.remove(best);
        at = qs[i].clone();
        path.push(i);
    }
    // 2-opt on the open path home → path[0] → … → path[n−1].
    let point =
        |path: &[usize], k: isize| -> &[f64] { if k < 0 { home } else { &qs[path[k as usize]] } };
    for _ in 0..MAX_PASSES {
        let mut better = false;
        for a in 0..path.len() {
            for b in a + 1..path.len() {
                // Reversing path[a..=b]: edges (a−1, a) and (b, b+1) become (a−1, b), (a, b+1).
                let (pa, qa) = (point(&path, a as isize - 1), point(&path, a as isize));
                let pb = point(&path, b as isize);
                let after = path.get(b + 1).map(|&i| &qs[i][..]);
                let before = time(&v, pa, qa) + after.map_or(0.0, |n| time(&v, pb, n));
                let reversed = time(&v, pa, pb) + after.map_or(0.0, |n| time(&v, qa, n));
                if reversed < before - 1e-12 {
                    path[a..=b].reverse();
                    better = true;
                }
            }
        }
        if !better {
            break;
        }
    }
    let mut total = 0.0;
    let mut at: &[f64] = home;
    for &i in &path {
        total += time(&v, at, &qs[i]);
        at = &qs[i];
    }
    (path, total)
}

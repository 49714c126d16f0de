//! A stored accuracy test held to the scenario's `[accuracy]`: one arrival per cycle and pose
//! (measured or lost), every measured position within ±[`crate::check::MAX_LENGTH_M`], and the
//! figures those positions give, recomputed bit for bit. (The arrivals themselves need the
//! trial's physics and, for the compensated method, its compensation, which is not stored.)

use std::collections::HashSet;

use nalgebra::Point3;

use crate::check::{MAX_LENGTH_M, within};
use crate::experiment::scenario::Scenario;
use crate::score::accuracy::AccuracyScore;

/// Refuses a stored accuracy test (`stored`) that a run of `s` could not give.
pub(super) fn check_accuracy(
    s: &Scenario,
    stored: Option<&Result<AccuracyScore, String>>,
) -> Result<(), String> {
    let (test, score) = match (&s.accuracy, stored) {
        (None, None) | (Some(_), Some(Err(_))) => return Ok(()),
        (None, Some(_)) => return Err("an accuracy test, and the scenario has none".into()),
        (Some(_), None) => return Err("no accuracy test, and the scenario has one".into()),
        (Some(test), Some(Ok(score))) => (test, score),
    };
    let arrivals = test.cycles * test.order.len();
    if score.attained.len() > arrivals || score.attained.len() + score.views_lost != arrivals {
        return Err(format!(
            "accuracy test: {} arrivals measured and {} lost, where the test has {arrivals}",
            score.attained.len(),
            score.views_lost
        ));
    }
    let mut seen = HashSet::new();
    for a in &score.attained {
        let inside = a
            .measured_in_world
            .iter()
            .all(|v| within(*v, -MAX_LENGTH_M, MAX_LENGTH_M))
            && (a.orientation_in_world.iter()).all(|q| (q.into_inner().norm() - 1.0).abs() < 1e-9);
        if a.cycle >= test.cycles || a.pose >= test.poses.len() || !inside {
            return Err(format!(
                "accuracy test: an arrival (cycle {}, pose {}) outside the test or the sane lengths, or not a rotation",
                a.cycle, a.pose
            ));
        }
        if !seen.insert((a.cycle, a.pose)) {
            return Err(format!(
                "accuracy test: pose {} measured twice in cycle {}",
                a.pose, a.cycle
            ));
        }
    }
    let commanded: Vec<Point3<f64>> = test.poses.iter().map(|p| p.commanded_in_world).collect();
    let again = AccuracyScore::new(
        &commanded,
        score.attained.clone(),
        score.views_lost,
        test.distance_between,
    );
    if again != *score {
        return Err("accuracy test: figures its measured positions do not give".into());
    }
    Ok(())
}

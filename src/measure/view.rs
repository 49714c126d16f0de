//! What an instrument makes of one target: its [`View`], the measured point or why the view was
//! lost, and the tallies of the views of each end over a plan ([`EndViews`]). Below the
//! instruments (the camera's [`crate::measure::observe`], the [`crate::measure::tracker`]) and
//! the face that joins them ([`crate::measure::instrument`]), so that each gives its views
//! without knowing the others.

use serde::{Deserialize, Serialize};

use crate::measure::measurement::PointMeasurement;
use crate::model::robot::Robot;

/// Per target: its measured point, or why its view was lost.
pub type View = Result<PointMeasurement, String>;

/// How often one end (plate) was measured over a set of commanded configurations, and why its
/// views were lost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EndViews {
    pub end: String,
    pub commanded: usize,
    pub measured: usize,
    /// Lost views by cause (see [`crate::measure::observe::PlateObservation::loss_cause`] and the tracker's), most frequent first once
    /// [`EndViews::unseen`] has sorted them.
    pub lost: Vec<(String, usize)>,
}

impl EndViews {
    /// One tally per end of `robot` (link indices `ends`), each commanded `commanded` times.
    pub fn for_ends(robot: &Robot, ends: &[usize], commanded: usize) -> Vec<EndViews> {
        ends.iter()
            .map(|&e| EndViews {
                end: robot.links()[e].name.clone(),
                commanded,
                measured: 0,
                lost: Vec::new(),
            })
            .collect()
    }

    /// Counts the causes of the lost views among `observed` (one view per tally, in the order
    /// of the ends).
    pub fn count_losses(views: &mut [EndViews], observed: &[View]) {
        for (v, o) in views.iter_mut().zip(observed) {
            if let Err(why) = o {
                tally(&mut v.lost, why.clone());
            }
        }
    }

    /// Counts the measured `points` of `ends` (the link indices the tallies were made for).
    pub fn count_measured(views: &mut [EndViews], ends: &[usize], points: &[PointMeasurement]) {
        for p in points {
            if let Some(k) = ends.iter().position(|&e| e == p.end) {
                views[k].measured += 1;
            }
        }
    }

    /// Sorts every tally's causes, most frequent first, and describes the ends never measured.
    pub fn unseen(views: &mut [EndViews]) -> Vec<String> {
        for v in views.iter_mut() {
            v.lost
                .sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
        }
        views
            .iter()
            .filter(|v| v.measured == 0)
            .map(EndViews::describe)
            .collect()
    }

    /// "plate_left: 0 of 120 views measured: 120 outside the image".
    pub fn describe(&self) -> String {
        let lost: Vec<String> = self.lost.iter().map(|(w, n)| format!("{n} {w}")).collect();
        let mut s = format!(
            "{}: {} of {} views measured",
            self.end, self.measured, self.commanded
        );
        if !lost.is_empty() {
            s.push_str(": ");
            s.push_str(&lost.join(", "));
        }
        s
    }
}

/// Counts one more `why` in `counts`, which keep the order in which causes first appear.
pub(crate) fn tally(counts: &mut Vec<(String, usize)>, why: String) {
    match counts.iter_mut().find(|(w, _)| *w == why) {
        Some((_, n)) => *n += 1,
        None => counts.push((why, 1)),
    }
}

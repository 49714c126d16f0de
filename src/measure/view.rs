//! What an instrument makes of one target: its [`View`], the measured point or why the view was
//! lost, and the tallies of the views of each end over a plan ([`EndViews`]). Below the
//! instruments (the camera's [`crate::measure::observe`], the [`crate::measure::tracker`]) and
//! the face that joins them ([`crate::measure::instrument`]), so that each gives its views
//! without knowing the others.

use serde::{Deserialize, Serialize};

use crate::measure::measurement::PointMeasurement;
use crate::model::robot::{LinkIndex, Robot};

/// Per target: its measured point, or why its view was lost.
pub type View = Result<PointMeasurement, ViewLoss>;

/// Why an instrument lost its view of a target: for a plate, the most common reason among its
/// lost disks ([`crate::measure::observe::PlateObservation::loss_cause`]); for a reflector,
/// the first check it fails ([`crate::measure::tracker`]). Its text is what the reports and
/// the stored shards show; causes are ordered by their texts, as the reports list them.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize, thiserror::Error)]
#[serde(into = "String", try_from = "String")]
pub enum ViewLoss {
    /// A plate's disks lay behind a camera.
    #[error("behind the camera")]
    BehindCamera,
    /// A plate's disk images fell outside an image (or its margin).
    #[error("outside the image")]
    OutsideImage,
    /// Seen at more than the largest angle from its normal (a plate's disks by a camera, a
    /// reflector beyond its acceptance angle).
    #[error("too oblique")]
    TooOblique,
    /// A link of the robot lies between the instrument and the target.
    #[error("hidden by {link}")]
    HiddenBy { link: String },
    /// A plate's disk images did not triangulate.
    #[error("not triangulated")]
    NotTriangulated,
    /// No disk of the plate was lost, yet no pose: its measured disks lie on one line (or are
    /// fewer than the pose needs).
    #[error("disks in a line")]
    DisksInLine,
    /// A reflector nearer or farther than the tracker measures.
    #[error("out of the tracker's range")]
    OutOfRange,
}

/// The prefix of [`ViewLoss::HiddenBy`]'s text, before the link's name.
const HIDDEN_BY: &str = "hidden by ";

impl From<ViewLoss> for String {
    fn from(loss: ViewLoss) -> String {
        loss.to_string()
    }
}

/// A text that is not one of a [`ViewLoss`]'s (in a stored file).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("'{}' is not a cause of a lost view", .0.escape_debug())]
pub struct UnknownViewLoss(pub String);

impl TryFrom<String> for ViewLoss {
    type Error = UnknownViewLoss;

    /// The cause whose text is `text` (the inverse of its `Display`).
    fn try_from(text: String) -> Result<ViewLoss, UnknownViewLoss> {
        let fixed = [
            ViewLoss::BehindCamera,
            ViewLoss::OutsideImage,
            ViewLoss::TooOblique,
            ViewLoss::NotTriangulated,
            ViewLoss::DisksInLine,
            ViewLoss::OutOfRange,
        ];
        if let Some(loss) = fixed.into_iter().find(|l| l.to_string() == text) {
            return Ok(loss);
        }
        match text.strip_prefix(HIDDEN_BY) {
            Some(link) => Ok(ViewLoss::HiddenBy {
                link: link.to_string(),
            }),
            None => Err(UnknownViewLoss(text)),
        }
    }
}

impl Ord for ViewLoss {
    /// By text, the order the tallies list causes of equal counts in.
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.to_string().cmp(&other.to_string())
    }
}

impl PartialOrd for ViewLoss {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

/// How often one end (plate) was measured over a set of commanded configurations, and why its
/// views were lost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EndViews {
    pub end: String,
    pub commanded: usize,
    pub measured: usize,
    /// Lost views by cause, most frequent first (then by text) once [`EndViews::unseen`] has
    /// sorted them.
    pub lost: Vec<(ViewLoss, usize)>,
}

impl EndViews {
    /// One tally per end of `robot` (link indices `ends`), each commanded `commanded` times.
    pub fn for_ends(robot: &Robot, ends: &[LinkIndex], commanded: usize) -> Vec<EndViews> {
        ends.iter()
            .map(|&e| EndViews {
                end: robot.link(e).name.clone(),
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
    pub fn count_measured(views: &mut [EndViews], ends: &[LinkIndex], points: &[PointMeasurement]) {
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
pub(crate) fn tally<T: PartialEq>(counts: &mut Vec<(T, usize)>, why: T) {
    match counts.iter_mut().find(|(w, _)| *w == why) {
        Some((_, n)) => *n += 1,
        None => counts.push((why, 1)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn every_cause() -> Vec<ViewLoss> {
        vec![
            ViewLoss::BehindCamera,
            ViewLoss::OutsideImage,
            ViewLoss::TooOblique,
            ViewLoss::HiddenBy {
                link: "pan_link".to_string(),
            },
            ViewLoss::NotTriangulated,
            ViewLoss::DisksInLine,
            ViewLoss::OutOfRange,
        ]
    }

    #[test]
    fn every_cause_is_stored_as_its_text_and_read_back() {
        let texts = [
            "behind the camera",
            "outside the image",
            "too oblique",
            "hidden by pan_link",
            "not triangulated",
            "disks in a line",
            "out of the tracker's range",
        ];
        for (cause, text) in every_cause().into_iter().zip(texts) {
            assert_eq!(cause.to_string(), text);
            let json = serde_json::to_string(&cause).unwrap();
            assert_eq!(json, serde_json::to_string(text).unwrap());
            assert_eq!(serde_json::from_str::<ViewLoss>(&json).unwrap(), cause);
        }
        // A link's name is read whole, whatever it holds.
        let odd = ViewLoss::try_from("hidden by too oblique".to_string()).unwrap();
        assert!(matches!(&odd, ViewLoss::HiddenBy { link } if link == "too oblique"));
        let unknown = serde_json::from_str::<ViewLoss>("\"lost in the fog\"").unwrap_err();
        assert!(
            unknown
                .to_string()
                .contains("'lost in the fog' is not a cause"),
            "{unknown}"
        );
    }

    #[test]
    fn causes_are_ordered_by_their_texts() {
        let mut causes = every_cause();
        causes.sort();
        let texts: Vec<String> = causes.iter().map(ToString::to_string).collect();
        let mut sorted = texts.clone();
        sorted.sort();
        assert_eq!(texts, sorted);
        assert_eq!(texts[0], "behind the camera");
    }

    #[test]
    fn unseen_sorts_the_causes_most_frequent_first_then_by_text() {
        let mut views = vec![EndViews {
            end: "plate".to_string(),
            commanded: 9,
            measured: 0,
            lost: vec![
                (ViewLoss::TooOblique, 2),
                (ViewLoss::OutsideImage, 5),
                (ViewLoss::BehindCamera, 2),
            ],
        }];
        let unseen = EndViews::unseen(&mut views);
        assert_eq!(
            unseen,
            [
                "plate: 0 of 9 views measured: 5 outside the image, 2 behind the camera, 2 too oblique"
            ]
        );
    }
}

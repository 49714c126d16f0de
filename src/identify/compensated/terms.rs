//! What the compensated method gives and what its bound predicts: per joint and per compliant
//! link, each non-geometric quantity identified with its standard error, or the typed cause
//! ([`Unidentifiable`]) of its absence; and the key of a term in the fit ([`NonGeometricTerm`]).

use std::fmt;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::IDENTIFIABLE_INDEPENDENCE;
use crate::model::robot::Motion;

/// One identified non-geometric quantity, or why the data cannot determine it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Term {
    /// The value (SI) and its standard error from the fit's covariance.
    Identified { value: f64, standard_error: f64 },
    /// Left out of the fit: the reason.
    NotIdentifiable { reason: Unidentifiable },
}

impl Term {
    /// The identified value, if any.
    pub fn value(&self) -> Option<f64> {
        match self {
            Term::Identified { value, .. } => Some(*value),
            Term::NotIdentifiable { .. } => None,
        }
    }
}

/// What the Cramér–Rao bound predicts of one non-geometric quantity.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TermBound {
    /// The smallest standard error (SI) an unbiased identification from such data can have.
    StandardError(f64),
    /// The compensated method would leave it out: the reason.
    NotIdentifiable { reason: Unidentifiable },
}

/// A joint's identified servo compliance and backlash (`T` = [`Term`]), or what the bound
/// predicts of them (`T` = [`TermBound`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointCompensation<T = Term> {
    pub joint: String,
    /// Rotary (rad, N·m) or linear (m, N); `rotary` (true or false) in reports.
    #[serde(rename = "rotary", with = "crate::model::robot::rotary_flag")]
    pub motion: Motion,
    /// Compliance, rad/(N·m) or m/N.
    pub compliance: T,
    /// Half-play, rad or m.
    pub backlash: T,
    /// The estimated friction, N·m or N: a load above it holds the joint on the load's side.
    /// `None` when no calibration sample tells it (then every load counts as holding).
    pub friction: Option<f64>,
}

impl JointCompensation {
    /// The identified stiffness (1 / compliance), when the compliance is identified and positive.
    pub fn stiffness(&self) -> Option<f64> {
        self.compliance
            .value()
            .filter(|c| *c > 0.0)
            .map(|c| 1.0 / c)
    }
}

/// A link's identified compliance about its own x, y and z axes, rad/(N·m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkCompensation<T = Term> {
    pub link: String,
    pub compliance: [T; 3],
}

/// The identified non-geometric model that goes with a CPC model (`T` = [`Term`]), or what
/// the bound predicts of it (`T` = [`TermBound`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Compensation<T = Term> {
    /// Gravity in the measurement frame, m/s², that the loads were taken under on the model's
    /// geometry, as the data state it; `None`: the data state none, and the loads are the
    /// nominal robot's with [`crate::model::loads::STANDARD_GRAVITY`] along its root's −z
    /// (docs/MATH.md §10).
    pub gravity_in_world_mps2: Option<Vector3<f64>>,
    /// Where the nominal robot stands, in the measurement frame, for its masses on the model's
    /// geometry (under a stated gravity): fixed when the model was identified, so that its
    /// predictions do not depend on the rows predicted (a file of test rows only, one
    /// configuration of the inverse). `None`: placed by the rows' calibration samples.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nominal_placement: Option<nalgebra::Isometry3<f64>>,
    /// Per movable joint, in configuration order.
    pub joints: Vec<JointCompensation<T>>,
    pub links: Vec<LinkCompensation<T>>,
    /// The payloads the calibration samples were measured under, when some were, and the terms
    /// that only they make identifiable.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payloads: Option<PayloadSet>,
}

/// The payloads of a data set's calibration samples, and what they bring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PayloadSet {
    /// Every mass measured under, kg, ascending (0 where some samples are unloaded).
    pub masses_kg: Vec<f64>,
    /// The links carrying them.
    pub links: Vec<String>,
    /// The identified quantities (`tilt stiffness`, `plate_link about y stiffness`) that the
    /// same choice over the unloaded calibration samples alone would leave out; `None` where
    /// no calibration sample is unloaded or those alone do not determine the geometry (no
    /// comparison can be made).
    pub made_identifiable: Option<Vec<String>>,
}

/// Why a non-geometric term is left out of the fit (see the module docs of
/// [`crate::identify::compensated`]). Its text is the report's, and it is written so in JSON
/// files.
#[derive(Debug, Clone, PartialEq)]
pub enum Unidentifiable {
    /// A backlash: no calibration sample puts the joint on a known side of its play.
    NoKnownSide,
    /// A backlash: the joint rests on the same side of its play (`positive`: the + side) in
    /// every calibration sample.
    SameSide { positive: bool },
    /// A compliance: no calibration sample loads it.
    NoLoad,
    /// A compliance: only the robot's lean loads it (the nominal robot standing level loads it
    /// in no calibration sample: a vertical axis), too little to fit. On the realistic head
    /// (noisy.toml, 50 trials) fitting such terms (the pan's, the vergences', the camera
    /// mounts') made the compensated method worse in 39 trials, 0.0654 to 0.0689 mm on average.
    LeanOnly,
    /// A compliance: every calibration sample loads it alike.
    SameLoad,
    /// The columns already in the fit nearly explain the term's: its `independence` (below
    /// [`IDENTIFIABLE_INDEPENDENCE`]) and the parameters it is `entangled_with` (none named:
    /// the other parameters).
    Entangled {
        entangled_with: Vec<String>,
        independence: f64,
    },
    /// The method does not model the term.
    NotModelled,
    /// The term moves no measured point: every point it could move lies on its joint's axis
    /// (or at its bending link's root), within [`LEVER_FLOOR_M`](super::LEVER_FLOOR_M).
    MovesNoPoint,
    /// A reason as a stored report states it, read back (`rig predict`'s model.json) where it is
    /// none of the other causes' texts.
    Stated(String),
}

impl fmt::Display for Unidentifiable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Unidentifiable::NoKnownSide => f.write_str(
                "no calibration sample puts the joint on a known side of its play (no approach direction, no load above friction)",
            ),
            Unidentifiable::SameSide { positive } => write!(
                f,
                "the joint rests on the same side of its play ({}) in every calibration sample: the backlash cannot be told from an encoder offset",
                if *positive { "+" } else { "−" }
            ),
            Unidentifiable::NoLoad => f.write_str("no gravity load in any calibration sample"),
            Unidentifiable::LeanOnly => f.write_str(
                "no gravity load on the nominal robot standing level: only the lean and offsets of the robot as modelled load it, too little to fit",
            ),
            Unidentifiable::SameLoad => f.write_str(
                "the same load in every calibration sample: the compliance cannot be told from an encoder offset",
            ),
            Unidentifiable::Entangled {
                entangled_with,
                independence,
            } => {
                let others = if entangled_with.is_empty() {
                    "the other parameters".to_string()
                } else {
                    entangled_with.join(", ")
                };
                write!(
                    f,
                    "cannot be told apart from {others} in these calibration samples (independence {:.1e} < {:.0e})",
                    independence, IDENTIFIABLE_INDEPENDENCE
                )
            }
            Unidentifiable::NotModelled => f.write_str("not modelled"),
            Unidentifiable::Stated(text) => f.write_str(text),
            Unidentifiable::MovesNoPoint => f.write_str(
                "it moves no measured point: every point it could move lies on its joint's axis (or at its link's root)",
            ),
        }
    }
}

impl Serialize for Unidentifiable {
    /// As its text, as the reports give it.
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Unidentifiable {
    /// From its text: the cause whose text it is, else [`Unidentifiable::Stated`].
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        let causes = [
            Unidentifiable::NoKnownSide,
            Unidentifiable::SameSide { positive: true },
            Unidentifiable::SameSide { positive: false },
            Unidentifiable::NoLoad,
            Unidentifiable::LeanOnly,
            Unidentifiable::SameLoad,
            Unidentifiable::NotModelled,
            Unidentifiable::MovesNoPoint,
        ];
        Ok(causes
            .into_iter()
            .find(|c| c.to_string() == text)
            .unwrap_or(Unidentifiable::Stated(text)))
    }
}

/// A non-geometric parameter of the extended model, as the fit and its reports key it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum NonGeometricTerm {
    /// Compliance of movable joint `m`.
    JointCompliance(usize),
    /// Backlash of movable joint `m`.
    Backlash(usize),
    /// Compliance of compensated link `l` about its axis `a`.
    LinkCompliance(usize, usize),
}

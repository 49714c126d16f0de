//! The approach side of each movable joint: which way the last move that changed it went.

use serde::{Deserialize, Serialize};

/// A joint move smaller than this (rad or m) leaves the joint's approach side unchanged.
pub const MOVE_THRESHOLD: f64 = 1e-12;

/// The side a joint reached its value from: the sign of the last move that changed it. An
/// unloaded link rests on the opposite side of the joint's play, trailing the drive.
///
/// Files and reports hold it as its sign, −1, 0 or +1 ([`ApproachSide::as_i8`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(into = "i8", try_from = "i8")]
pub enum ApproachSide {
    /// Not known, or the joint has not moved yet: 0.
    #[default]
    Unknown,
    /// By a final move in the + direction: +1.
    FromBelow,
    /// By a final move in the − direction: −1.
    FromAbove,
}

/// An approach sign other than −1, 0 or +1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("an approach side is -1, 0 or 1, not {0}")]
pub struct NotASide(pub i8);

impl ApproachSide {
    /// The side of a move by `delta` (rad or m): `None` when it is within [`MOVE_THRESHOLD`].
    pub fn of_move(delta: f64) -> Option<ApproachSide> {
        if delta > MOVE_THRESHOLD {
            Some(ApproachSide::FromBelow)
        } else if delta < -MOVE_THRESHOLD {
            Some(ApproachSide::FromAbove)
        } else {
            None
        }
    }

    /// The sign of the last move: +1, −1 or 0.
    pub fn sign(self) -> f64 {
        f64::from(self.as_i8())
    }

    /// The sign of the last move as written in files: 1, −1 or 0.
    pub fn as_i8(self) -> i8 {
        match self {
            ApproachSide::Unknown => 0,
            ApproachSide::FromBelow => 1,
            ApproachSide::FromAbove => -1,
        }
    }

    /// Whether the side is known.
    pub fn is_known(self) -> bool {
        self != ApproachSide::Unknown
    }
}

impl From<ApproachSide> for i8 {
    fn from(side: ApproachSide) -> i8 {
        side.as_i8()
    }
}

impl TryFrom<i8> for ApproachSide {
    type Error = NotASide;

    fn try_from(sign: i8) -> Result<ApproachSide, NotASide> {
        match sign {
            0 => Ok(ApproachSide::Unknown),
            1 => Ok(ApproachSide::FromBelow),
            -1 => Ok(ApproachSide::FromAbove),
            other => Err(NotASide(other)),
        }
    }
}

impl std::fmt::Display for ApproachSide {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.as_i8())
    }
}

/// After a move from `from` to `to`: per movable joint, `approach` becomes the side of the move
/// where the joint moved by more than [`MOVE_THRESHOLD`], and stays as it was elsewhere.
pub fn track_approach(approach: &mut [ApproachSide], from: &[f64], to: &[f64]) {
    for ((a, f), t) in approach.iter_mut().zip(from).zip(to) {
        if let Some(side) = ApproachSide::of_move(t - f) {
            *a = side;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sides_round_trip_through_their_signs_and_refuse_others() {
        for side in [
            ApproachSide::Unknown,
            ApproachSide::FromBelow,
            ApproachSide::FromAbove,
        ] {
            assert_eq!(ApproachSide::try_from(side.as_i8()), Ok(side));
            assert_eq!(side.sign(), f64::from(side.as_i8()));
        }
        assert_eq!(ApproachSide::try_from(2), Err(NotASide(2)));
        let json = serde_json::to_string(&[ApproachSide::FromAbove, ApproachSide::FromBelow]);
        assert_eq!(json.unwrap(), "[-1,1]");
        assert!(serde_json::from_str::<ApproachSide>("3").is_err());
    }

    #[test]
    fn a_move_within_the_threshold_keeps_the_side() {
        let mut approach = [ApproachSide::FromAbove; 3];
        track_approach(&mut approach, &[0.0, 0.0, 1.0], &[1e-13, 0.5, 0.2]);
        assert_eq!(
            approach,
            [
                ApproachSide::FromAbove,
                ApproachSide::FromBelow,
                ApproachSide::FromAbove
            ]
        );
    }
}

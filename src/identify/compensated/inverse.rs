//! The inverse of the compensated method's whole model (docs/MATH.md §10, "The inverse"): the
//! commands that bring the targets where they are sent when the robot sags under its load and
//! rests on the approach side of its play. The geometric inverse ([`crate::model::inverse`])
//! of the targets moved back by the deflection the compensation predicts at the commands, again
//! until the compensated prediction meets every target.

use nalgebra::Point3;

use super::terms::Compensation;
use crate::measure::measurement::{Group, MeasurementSet, PointMeasurement, Sample};
use crate::model::cpc::CpcModel;
use crate::model::inverse::{InverseError, PointTarget, REACHED_M, inverse};
use crate::model::robot::{ApproachSide, JointRange, Robot};

/// Most rounds of deflection and geometric inverse.
const ROUNDS: usize = 30;

/// Why the compensated model has no commands for the targets.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompensatedInverseError {
    #[error(transparent)]
    Geometry(#[from] InverseError),
    #[error("the compensation cannot predict the ends at the commands: {0}")]
    Prediction(String),
    #[error(
        "the deflection does not settle: after {ROUNDS} rounds an end stays {} mm from its target (compliances too large for the loads to be predicted at the commands)",
        crate::check::show(*.miss_mm)
    )]
    Unsettled { miss_mm: f64 },
}

impl Compensation {
    /// The commands, within `ranges`, that bring every target to its point under `model` with
    /// this compensation (`robot`: the nominal robot, its masses; `approach`: each joint's side
    /// of its final move, as the plan approaches), found from `start`.
    pub fn inverse(
        &self,
        model: &CpcModel,
        robot: &Robot,
        ranges: &[JointRange],
        targets: &[PointTarget],
        start: &[f64],
        approach: Option<&[ApproachSide]>,
    ) -> Result<Vec<f64>, CompensatedInverseError> {
        let mut q = inverse(model, ranges, targets, start)?;
        let mut miss = f64::INFINITY;
        for _ in 0..ROUNDS {
            let predicted = self.at(model, robot, &q, approach)?;
            let geometric = model.end_points(&q);
            miss = (targets.iter())
                .map(|t| (predicted[t.end] - t.point).norm())
                .fold(0.0, f64::max);
            if miss <= REACHED_M {
                return Ok(q);
            }
            // Each target moved back by the deflection the compensation adds at `q`.
            let moved: Vec<PointTarget> = (targets.iter())
                .map(|t| PointTarget {
                    point: t.point - (predicted[t.end] - geometric[t.end]),
                    ..*t
                })
                .collect();
            q = inverse(model, ranges, &moved, &q)?;
        }
        Err(CompensatedInverseError::Unsettled {
            miss_mm: miss * 1e3,
        })
    }

    /// The commands for a sequence of targets visited in order (`targets[k]` from
    /// `starts[k]`), each joint's backlash on the side it arrives from: first with no side
    /// known, then with the sides `sides` finds from the commands (one list per target), again
    /// until the sides stay (at most 30 times). The error names the target at fault.
    pub fn inverse_sequence(
        &self,
        model: &CpcModel,
        robot: &Robot,
        ranges: &[JointRange],
        targets: &[Vec<PointTarget>],
        starts: &[Vec<f64>],
        sides: impl Fn(&[Vec<f64>]) -> Vec<Vec<ApproachSide>>,
    ) -> Result<Vec<Vec<f64>>, (usize, CompensatedInverseError)> {
        let solve = |k: usize, start: &[f64], side: Option<&[ApproachSide]>| {
            (self.inverse(model, robot, ranges, &targets[k], start, side)).map_err(|e| (k, e))
        };
        let mut q = (0..targets.len())
            .map(|k| solve(k, &starts[k], None))
            .collect::<Result<Vec<_>, _>>()?;
        let mut at = sides(&q);
        for _ in 0..ROUNDS {
            q = (0..targets.len())
                .map(|k| solve(k, &q[k], Some(&at[k])))
                .collect::<Result<Vec<_>, _>>()?;
            let now = sides(&q);
            if now == at {
                break;
            }
            at = now;
        }
        Ok(q)
    }

    /// Every end's compensated point at commands `q` (approached from `approach`).
    fn at(
        &self,
        model: &CpcModel,
        robot: &Robot,
        q: &[f64],
        approach: Option<&[ApproachSide]>,
    ) -> Result<Vec<Point3<f64>>, CompensatedInverseError> {
        // Every end measured, as in the calibration data, so that the joints held are those
        // the identification held (only the targets' points are used).
        let points = (model.ends.iter())
            .filter_map(|e| robot.link_index(&e.name))
            .map(|end| PointMeasurement {
                end,
                point_in_world: Point3::origin(),
                world_from_plate_rotation: None,
                covariance_m2: None,
                line: 0,
            })
            .collect();
        let data = MeasurementSet {
            samples: vec![Sample {
                group: Group::Pose,
                id: 0,
                q: q.to_vec(),
                points,
                approach: approach.map(<[ApproachSide]>::to_vec),
                payload: None,
            }],
            gravity_in_world: self.gravity_in_world_mps2,
            coupled_joints: Vec::new(),
        };
        let mut predicted = (self.predict(model, robot, &data))
            .map_err(|e| CompensatedInverseError::Prediction(e.to_string()))?;
        predicted
            .pop()
            .filter(|p| p.len() == model.ends.len())
            .ok_or_else(|| CompensatedInverseError::Prediction("no point predicted".to_string()))
    }
}

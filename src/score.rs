//! Scoring an identified model (docs/MATH.md §6): against ground truth on held-out configurations,
//! against measured test points, and against the nominal robot by frame-invariant axis geometry.
//!
//! * Position error: distance between an end's point predicted by the identified model and the
//!   true (or measured) one, over every end and held-out configuration: mean, RMS, max.
//! * Axis direction error of every joint: the angle between the true and identified directions
//!   of positive motion in the measurement frame; RMS over the held-out configurations.
//! * Axis location error of every revolute joint: the distance from the identified axis line of
//!   the point of the true axis nearest the joint's ends (the working volume); RMS over the
//!   held-out configurations.
//! * Last-axis orientation error of every end: the direction error of the last joint on its chain
//!   (the paper's vergence-axis error).
//! * Invariant comparison: for consecutive axes, the angle between them and the length of their
//!   common normal, nominal against identified. Needs no ground truth, so works on real data.
//!
//! Held-out rows are never silently left out: the identifiers refuse a test row of an end no
//! calibration row measures (see [`against_test_points`]).

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::measure::measurement::{Group, MeasurementSet};
use crate::model::cpc::{AxisKind, CpcModel};
use crate::model::robot::Robot;

/// Summary of a set of distances, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ErrorStats {
    pub count: usize,
    pub mean_m: f64,
    pub rms_m: f64,
    pub max_m: f64,
}

impl ErrorStats {
    /// Statistics of `errors` (all zeros when empty).
    pub fn from_errors(errors: &[f64]) -> ErrorStats {
        if errors.is_empty() {
            return ErrorStats {
                count: 0,
                mean_m: 0.0,
                rms_m: 0.0,
                max_m: 0.0,
            };
        }
        let n = errors.len() as f64;
        ErrorStats {
            count: errors.len(),
            mean_m: errors.iter().sum::<f64>() / n,
            rms_m: (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
            max_m: errors.iter().copied().fold(0.0, f64::max),
        }
    }
}

/// Position errors of one end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EndError {
    pub end: String,
    pub position: ErrorStats,
}

/// Axis errors of one joint against the truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointError {
    pub joint: String,
    pub direction_rad: f64,
    /// Revolute joints only.
    pub location_m: Option<f64>,
}

/// The orientation error of the last axis of one end's chain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LastAxisError {
    pub end: String,
    pub joint: String,
    pub angle_rad: f64,
}

/// An identified model scored against the truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthScore {
    pub position: ErrorStats,
    pub ends: Vec<EndError>,
    pub joints: Vec<JointError>,
    pub last_axes: Vec<LastAxisError>,
}

/// Position errors against measured points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointScore {
    pub configurations: usize,
    pub position: ErrorStats,
    pub ends: Vec<EndError>,
}

/// Consecutive-axis geometry, nominal against identified.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InvariantComparison {
    pub joint: String,
    pub parent: String,
    pub nominal_angle_rad: f64,
    pub identified_angle_rad: f64,
    pub nominal_common_normal_m: Option<f64>,
    pub identified_common_normal_m: Option<f64>,
}

fn rms(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    (values.iter().map(|v| v * v).sum::<f64>() / values.len() as f64).sqrt()
}

/// Whether end `e` of `model` moves with joint `k`.
fn end_moves_with(model: &CpcModel, e: usize, k: usize) -> bool {
    let mut cur = model.ends[e].joint;
    while let Some(c) = cur {
        if c == k {
            return true;
        }
        cur = model.joints[c].parent;
    }
    false
}

/// Scores `identified` against `truth` (same joints, in the same measurement frame) at the
/// held-out configurations `configs`. Ends are matched by name; ends the identified model lacks
/// are left out.
pub fn against_truth(identified: &CpcModel, truth: &CpcModel, configs: &[Vec<f64>]) -> TruthScore {
    assert_eq!(identified.dof(), truth.dof(), "models of different robots");
    let pairs: Vec<(usize, usize)> = truth
        .ends
        .iter()
        .enumerate()
        .filter_map(|(t, e)| identified.end_index(&e.name).map(|i| (t, i)))
        .collect();
    let mut all = Vec::new();
    let mut per_end: Vec<Vec<f64>> = vec![Vec::new(); pairs.len()];
    let n = truth.dof();
    let mut dir_err: Vec<Vec<f64>> = vec![Vec::new(); n];
    let mut loc_err: Vec<Vec<f64>> = vec![Vec::new(); n];
    for q in configs {
        let p_true = truth.end_points(q);
        let p_id = identified.end_points(q);
        for (slot, &(t, i)) in pairs.iter().enumerate() {
            let e = (p_true[t] - p_id[i]).norm();
            all.push(e);
            per_end[slot].push(e);
        }
        let f_true = truth.world_from_joint(q);
        let f_id = identified.world_from_joint(q);
        for k in 0..n {
            let d_true = f_true[k].rotation * Vector3::z() * truth.joints[k].sign;
            let d_id = f_id[k].rotation * Vector3::z() * identified.joints[k].sign;
            dir_err[k].push(crate::model::geometry::angle_between(&d_true, &d_id));
            if truth.joints[k].kind == AxisKind::Revolute {
                let c_true = f_true[k].translation.vector;
                let c_id = f_id[k].translation.vector;
                let near: Vec<Point3<f64>> = (0..truth.ends.len())
                    .filter(|&e| end_moves_with(truth, e, k))
                    .map(|e| p_true[e])
                    .collect();
                let reference = if near.is_empty() {
                    c_true
                } else {
                    near.iter().map(|p| p.coords).sum::<Vector3<f64>>() / near.len() as f64
                };
                let foot = crate::model::geometry::project_onto_line(&reference, &c_true, &d_true);
                let on_id = crate::model::geometry::project_onto_line(&foot, &c_id, &d_id);
                loc_err[k].push((foot - on_id).norm());
            }
        }
    }
    let joints = (0..n)
        .map(|k| JointError {
            joint: truth.joints[k].name.clone(),
            direction_rad: rms(&dir_err[k]),
            location_m: (truth.joints[k].kind == AxisKind::Revolute).then(|| rms(&loc_err[k])),
        })
        .collect::<Vec<_>>();
    let last_axes = pairs
        .iter()
        .filter_map(|&(t, _)| {
            let e = &truth.ends[t];
            e.joint.map(|k| LastAxisError {
                end: e.name.clone(),
                joint: truth.joints[k].name.clone(),
                angle_rad: rms(&dir_err[k]),
            })
        })
        .collect();
    TruthScore {
        position: ErrorStats::from_errors(&all),
        ends: pairs
            .iter()
            .zip(&per_end)
            .map(|(&(t, _), errs)| EndError {
                end: truth.ends[t].name.clone(),
                position: ErrorStats::from_errors(errs),
            })
            .collect(),
        joints,
        last_axes,
    }
}

/// Position errors of `model` against the measured points of the `test` group of `data`.
/// `None` when there are no test rows for the model's ends.
///
/// A test row of an end the model lacks cannot be scored: the identifiers refuse such data
/// ([`crate::identify::check_data`], naming the line and the end), so for a model identified
/// from `data` every test row is scored. Every figure is finite for a model that passed
/// [`crate::identify::check_model`] and points within the measurement file's ranges.
pub fn against_test_points(
    model: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
) -> Option<PointScore> {
    let mut all = Vec::new();
    let mut per_end: Vec<Vec<f64>> = vec![Vec::new(); model.ends.len()];
    let mut configurations = 0;
    for s in data.group(Group::Test) {
        let predicted = model.end_points(&s.q);
        let mut used = false;
        for p in &s.points {
            let name = &robot.links()[p.end].name;
            if let Some(i) = model.end_index(name) {
                let e = (predicted[i] - p.point_in_world).norm();
                all.push(e);
                per_end[i].push(e);
                used = true;
            }
        }
        configurations += usize::from(used);
    }
    if all.is_empty() {
        return None;
    }
    Some(PointScore {
        configurations,
        position: ErrorStats::from_errors(&all),
        ends: model
            .ends
            .iter()
            .zip(&per_end)
            .filter(|(_, errs)| !errs.is_empty())
            .map(|(e, errs)| EndError {
                end: e.name.clone(),
                position: ErrorStats::from_errors(errs),
            })
            .collect(),
    })
}

/// Consecutive-axis invariants of `identified` next to those of `nominal`, matched by joint name.
pub fn compare_invariants(nominal: &CpcModel, identified: &CpcModel) -> Vec<InvariantComparison> {
    let nominal_pairs = nominal.axis_pairs();
    identified
        .axis_pairs()
        .into_iter()
        .filter_map(|id| {
            let nom = nominal_pairs.iter().find(|p| p.joint == id.joint)?;
            Some(InvariantComparison {
                joint: id.joint.clone(),
                parent: id.parent.clone(),
                nominal_angle_rad: nom.angle_rad,
                identified_angle_rad: id.angle_rad,
                nominal_common_normal_m: nom.common_normal_m,
                identified_common_normal_m: id.common_normal_m,
            })
        })
        .collect()
}

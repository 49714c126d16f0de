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
use crate::model::robot::{Motion, Robot};

pub mod accuracy;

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
    /// The distance between the two axes, nominal and identified, metres: the common normal's
    /// length, or where the nominal axes are within [`crate::model::cpc::NEAR_PARALLEL_RAD`] of
    /// parallel the distance at the robot (`at_robot`), whose foot stays by the link.
    pub nominal_distance_m: Option<f64>,
    pub identified_distance_m: Option<f64>,
    /// Whether the distances are those at the robot rather than the common normals.
    pub at_robot: bool,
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
/// are left out, and so are the axis errors of joints that move no end (held joints).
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
    // A joint that moves no end (a held one) has no axis error the ends could tell.
    let joints = (0..n)
        .filter(|&k| (0..truth.ends.len()).any(|e| end_moves_with(truth, e, k)))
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
    against_test_points_with(model, robot, data, |_, s| model.end_points(&s.q))
}

/// [`against_test_points`] with the model's end points at a sample given by `predict(sample
/// index in data, sample)` (a model that knows more than the configuration, such as the
/// compensated method's).
pub fn against_test_points_with(
    model: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    predict: impl Fn(usize, &crate::measure::measurement::Sample) -> Vec<Point3<f64>>,
) -> Option<PointScore> {
    let mut all = Vec::new();
    let mut per_end: Vec<Vec<f64>> = vec![Vec::new(); model.ends.len()];
    let mut configurations = 0;
    for (index, s) in data.samples.iter().enumerate() {
        if s.group != Group::Test {
            continue;
        }
        let predicted = predict(index, s);
        let mut used = false;
        for p in &s.points {
            let name = &robot.link(p.end).name;
            if let Some(i) = model.end_index(name)
                && let Some(at) = predicted.get(i)
            {
                let e = (at - p.point_in_world).norm();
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
            let at_robot = nom.angle_rad.min(std::f64::consts::PI - nom.angle_rad)
                < crate::model::cpc::NEAR_PARALLEL_RAD;
            let distance = |p: &crate::model::cpc::AxisPair| match at_robot {
                true => p.at_robot_m,
                false => p.common_normal_m,
            };
            Some(InvariantComparison {
                joint: id.joint.clone(),
                parent: id.parent.clone(),
                nominal_angle_rad: nom.angle_rad,
                identified_angle_rad: id.angle_rad,
                nominal_distance_m: distance(nom),
                identified_distance_m: distance(&id),
                at_robot,
            })
        })
        .collect()
}

/// [`against_test_points`] of an identification: with its compensation when it has one (the
/// compensated method predicts every test point with its compliances and backlash), else of
/// its model alone. `None` also when the compensation cannot predict the data's test samples.
pub fn identification_against_test_points(
    id: &crate::identify::Identification,
    robot: &Robot,
    data: &MeasurementSet,
) -> Option<PointScore> {
    if id.compensation.is_none() {
        return against_test_points(&id.model, robot, data);
    }
    let points = identification_points(id, robot, data)?;
    against_test_points_with(&id.model, robot, data, |i, _| points[i].clone())
}

/// Every end's point an identification predicts at every sample of `data` (indexed like
/// `data.samples`, ends like the model's): with its compensation when it has one, else of its
/// model alone; `None` when the compensation cannot predict them.
pub fn identification_points(
    id: &crate::identify::Identification,
    robot: &Robot,
    data: &MeasurementSet,
) -> Option<Vec<Vec<Point3<f64>>>> {
    let Some(c) = &id.compensation else {
        let at = |s: &crate::measure::measurement::Sample| match s.q.len() == id.model.dof() {
            true => id.model.end_points(&s.q),
            false => Vec::new(),
        };
        return Some(data.samples.iter().map(at).collect());
    };
    c.predict(&id.model, robot, data).ok()
}

/// One measured point against the identified model's prediction: its row, the residual
/// (measured − predicted, mm, measurement frame) and its length.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RowResidual {
    pub group: String,
    pub sample: u64,
    pub end: String,
    /// The file's line (0 for points made elsewhere).
    pub line: u64,
    pub residual_mm: [f64; 3],
    pub distance_mm: f64,
    /// A held-out (`test`) row: an error of prediction rather than a residual of the fit.
    pub held_out: bool,
    /// The residual in standard deviations of the point's covariance, `√(rᵀ Σ⁻¹ r)`, when the
    /// point has one.
    pub sigmas: Option<f64>,
}

/// Every measured point of `data` against `predicted`, the ends' points (of `model`) that an
/// identification predicts at each sample ([`identification_points`]), in the data's order.
pub fn row_residuals(
    model: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    predicted: &[Vec<Point3<f64>>],
) -> Vec<RowResidual> {
    let mut out = Vec::new();
    for (s, predicted) in data.samples.iter().zip(predicted) {
        for p in &s.points {
            let name = &robot.link(p.end).name;
            let Some(at) = model.end_index(name).and_then(|i| predicted.get(i)) else {
                continue;
            };
            let r_m = p.point_in_world - at;
            let sigmas = (p.covariance_m2)
                .and_then(|c| c.try_inverse())
                .map(|w| r_m.dot(&(w * r_m)).max(0.0).sqrt());
            let r = r_m * 1e3;
            out.push(RowResidual {
                group: s.group.name(robot),
                sample: s.id,
                end: name.clone(),
                line: p.line,
                residual_mm: [r.x, r.y, r.z],
                distance_mm: r.norm(),
                held_out: s.group == Group::Test,
                sigmas,
            });
        }
    }
    out
}

/// One identified non-geometric quantity against the truth, SI.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QuantityScore {
    /// The joint, or `link about axis`.
    pub name: String,
    /// `stiffness` (N·m/rad, N/m) or `backlash` (rad, m).
    pub quantity: String,
    /// Rotary for a revolute joint or a link, linear for a prismatic joint; `rotary` (true or
    /// false) in reports.
    #[serde(rename = "rotary", with = "crate::model::robot::rotary_flag")]
    pub motion: Motion,
    /// `None` for a link the truth does not make compliant (infinitely stiff).
    pub truth: Option<f64>,
    /// `None`: not identifiable from the plan.
    pub identified: Option<f64>,
    /// |identified − truth| / truth, when both are known and the truth is not zero.
    pub relative_error: Option<f64>,
    /// The standard error of the identified value, the fit's (for a stiffness, first order:
    /// the compliance's times the stiffness squared).
    pub standard_error: Option<f64>,
    /// Why it was not identified.
    pub reason: Option<String>,
    /// Identified only thanks to the payloads: the unloaded calibration samples alone would
    /// leave it out ([`crate::identify::compensated::PayloadSet`]).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub by_payloads: bool,
}

impl QuantityScore {
    /// The SI unit of the values.
    pub fn unit(&self) -> &'static str {
        quantity_unit(&self.quantity, self.motion)
    }
}

/// The SI unit of a non-geometric `quantity` (`stiffness` or `backlash`) of a joint of this
/// `motion` (a link's is rotary).
pub fn quantity_unit(quantity: &str, motion: Motion) -> &'static str {
    match (quantity, motion) {
        ("stiffness", Motion::Rotary) => "N·m/rad",
        ("stiffness", Motion::Linear) => "N/m",
        (_, motion) => motion.unit(),
    }
}

/// The compensated method's identified servo stiffness and backlash of every joint, and link
/// stiffness of every modelled link axis, against the true non-geometric parameters (`truth`
/// the true robot they belong to).
pub fn against_true_nongeometric(
    compensation: &crate::identify::compensated::Compensation,
    truth: &Robot,
    params: &crate::truth::nongeometric::NonGeometric,
) -> Vec<QuantityScore> {
    use crate::identify::compensated::Term;
    with_true_nongeometric(
        compensation,
        truth,
        params,
        |name, quantity, motion, truth, term| {
            let invert = quantity == "stiffness";
            let what = format!("{name} {quantity}");
            let by_payloads = (compensation.payloads.as_ref())
                .and_then(|p| p.made_identifiable.as_ref())
                .is_some_and(|made| made.contains(&what));
            let identified = term.value().map(|v| if invert { 1.0 / v } else { v });
            let standard_error = match term {
                Term::Identified {
                    value,
                    standard_error,
                } if invert => Some(standard_error / (value * value)),
                Term::Identified { standard_error, .. } => Some(*standard_error),
                Term::NotIdentifiable { .. } => None,
            };
            QuantityScore {
                name,
                quantity: quantity.to_string(),
                motion,
                truth: truth.is_finite().then_some(truth),
                identified: identified.filter(|v| v.is_finite()),
                relative_error: relative_error(identified, truth),
                standard_error: standard_error.filter(|v| v.is_finite()),
                reason: match term {
                    Term::NotIdentifiable { reason } => Some(reason.to_string()),
                    Term::Identified { .. } => None,
                },
                by_payloads,
            }
        },
    )
}

/// |identified − truth| / truth of a non-geometric quantity, when the identified value is known
/// and finite and the truth finite and not zero.
pub fn relative_error(identified: Option<f64>, truth: f64) -> Option<f64> {
    identified
        .filter(|v| v.is_finite() && truth != 0.0 && truth.is_finite())
        .map(|v| ((v - truth) / truth).abs())
}

/// The true stiffness of link `link` about its frame's x, y and z axes in `params`, N·m/rad
/// (infinite where `params` keeps the link rigid).
pub fn true_link_stiffness(
    params: &crate::truth::nongeometric::NonGeometric,
    link: &str,
) -> [f64; 3] {
    (params.links.iter().rev())
        .find(|c| c.link == link)
        .map_or([f64::INFINITY; 3], |c| c.stiffness)
}

/// Every quantity of `compensation` (identified terms, or their bounds) with its true value in
/// `params`, through `pair(name, quantity, motion, truth, term)`: per joint its stiffness
/// (truth N·m/rad or N/m, infinite where the truth has the joint rigid; the term is a
/// compliance) and backlash (rad or m), per compensated link its stiffness about x, y and z
/// (infinite where the truth has the link rigid).
pub fn with_true_nongeometric<T, R>(
    compensation: &crate::identify::compensated::Compensation<T>,
    truth: &Robot,
    params: &crate::truth::nongeometric::NonGeometric,
    pair: impl Fn(String, &'static str, Motion, f64, &T) -> R,
) -> Vec<R> {
    let mut out = Vec::new();
    for j in &compensation.joints {
        let Some(m) = truth.movable_index_by_name(&j.joint) else {
            continue;
        };
        let p = params.joint(truth, m);
        out.push(pair(
            j.joint.clone(),
            "stiffness",
            j.motion,
            p.true_stiffness(),
            &j.compliance,
        ));
        out.push(pair(
            j.joint.clone(),
            "backlash",
            j.motion,
            p.backlash,
            &j.backlash,
        ));
    }
    for l in &compensation.links {
        let stiffness = true_link_stiffness(params, &l.link);
        for (a, term) in l.compliance.iter().enumerate() {
            out.push(pair(
                format!("{} about {}", l.link, ["x", "y", "z"][a]),
                "stiffness",
                Motion::Rotary,
                stiffness[a],
                term,
            ));
        }
    }
    out
}

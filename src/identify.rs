//! Method-I, the closed-form point method of Shih, Hung and Lin (1998), for any tree of revolute
//! and prismatic joints (MATH.md §2–3), and the checks every identifier makes of its data.
//!
//! Joints are calibrated base first, in configuration order. For joint `k`, the samples of group
//! `k` are brought into the moved frame of the previous joint with the joints already identified
//! (joints before `k` may move within the group), the points of every measured end that moves
//! with `k` are averaged into one pseudo point (the paper's mean of the branch points on shared
//! links), and a line (prismatic) or a circle with known angles (revolute) is fitted. Each end's
//! own point is then found in the moved frame of its last joint.
//!
//! What this module refuses, naming the group and joint: a missing group, fewer than three usable
//! samples, a joint that never moves (or a revolute joint at fewer than three distinct angles), a
//! joint after the calibrated one that moves, a joint that no measured end moves with, and a
//! calibration point on the joint's own axis.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::cpc::{AxisKind, CpcEnd, CpcJoint, CpcModel};
use crate::fit::{JointFitResult, fit_circle, fit_line};
use crate::measurement::{Group, MeasurementSet, Sample};
use crate::robot::Robot;

/// Joint values that differ by less than this (m or rad) count as equal: a joint "stays fixed"
/// and "moves" by this threshold.
pub const STILL_TOLERANCE: f64 = 1e-6;

/// Why the robot could not be identified from the data.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    #[error("no samples in group '{joint}': every movable joint needs its own calibration group")]
    MissingGroup { joint: String },
    #[error(
        "joint '{joint}': no measured end moves with it (ends in the data: {ends}), so it cannot be calibrated"
    )]
    NoEnd { joint: String, ends: String },
    #[error(
        "group '{joint}': {usable} usable samples, at least 3 are needed (a sample is usable when it measures every end that moves with the joint: {ends})"
    )]
    TooFewSamples {
        joint: String,
        usable: usize,
        ends: String,
    },
    #[error("group '{joint}': the joint never moves (it stays at {value} in every sample)")]
    NeverMoves { joint: String, value: f64 },
    #[error(
        "group '{joint}': the joint takes only {distinct} distinct values; a circle fit needs at least 3"
    )]
    TooFewAngles { joint: String, distinct: usize },
    #[error(
        "group '{group}': joint '{joint}' comes after '{group}' but moves (sample {sample_a}: {value_a}, sample {sample_b}: {value_b}); joints after the calibrated one must stay fixed"
    )]
    LaterJointMoves {
        group: String,
        joint: String,
        sample_a: u64,
        value_a: f64,
        sample_b: u64,
        value_b: f64,
    },
    #[error(
        "group '{joint}': the calibration point ({ends}) lies on the joint's axis (circle radius {radius_mm:.4} mm, fit residual {residual_mm:.4} mm): move the point off the axis"
    )]
    PointOnAxis {
        joint: String,
        ends: String,
        radius_mm: f64,
        residual_mm: f64,
    },
    #[error("group '{joint}': the {what} fit is degenerate")]
    Degenerate { joint: String, what: &'static str },
    #[error(
        "group '{joint}': end '{end}' is carried by joint '{joint}' (its last joint) but is never measured in that group"
    )]
    EndNotInGroup { joint: String, end: String },
    #[error(
        "group '{joint}': the pose methods need plate orientations (columns qw, qx, qy, qz), and sample {sample} has none for end '{end}'"
    )]
    NoOrientation {
        joint: String,
        end: String,
        sample: u64,
    },
    #[error("the data measure no end of the robot outside the test group")]
    NoData,
}

/// What the fit of one joint used and how well it fitted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointFit {
    pub joint: String,
    pub kind: AxisKind,
    /// Ends averaged into the pseudo point.
    pub ends: Vec<String>,
    /// Samples used.
    pub samples: usize,
    /// Samples of the group left out because they missed one of `ends`.
    pub skipped: usize,
    /// Range of the joint over the samples used (m or rad).
    pub range: f64,
    /// RMS distance of the points from the fitted line or circle, metres.
    pub residual_rms_m: f64,
    /// Radius of the fitted circle, metres (revolute joints).
    pub radius_m: Option<f64>,
    pub sign: f64,
}

/// An identified model and how it was obtained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Identification {
    pub model: CpcModel,
    pub fits: Vec<JointFit>,
}

/// The ends measured outside the test group, as robot link indices in link order.
pub fn measured_ends(robot: &Robot, data: &MeasurementSet) -> Vec<usize> {
    let mut seen = vec![false; robot.links().len()];
    for s in data.samples.iter().filter(|s| s.group != Group::Test) {
        for p in &s.points {
            seen[p.end] = true;
        }
    }
    (0..seen.len()).filter(|&i| seen[i]).collect()
}

fn names(robot: &Robot, links: &[usize]) -> String {
    links
        .iter()
        .map(|&l| robot.links()[l].name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The samples of one joint's group, checked, with the ends that move with the joint.
pub struct GroupData<'a> {
    pub joint: usize,
    /// Ends that move with the joint and are measured in the group.
    pub ends: Vec<usize>,
    /// Samples that measure every one of `ends`.
    pub usable: Vec<&'a Sample>,
    /// All samples of the group.
    pub all: Vec<&'a Sample>,
}

/// Collects and checks the group of movable joint `k`.
pub fn group_data<'a>(
    robot: &Robot,
    data: &'a MeasurementSet,
    k: usize,
    ends: &[usize],
) -> Result<GroupData<'a>, IdentifyError> {
    let name = robot.movable(k).name.clone();
    let all: Vec<&Sample> = data.group(Group::Joint(k)).collect();
    if all.is_empty() {
        return Err(IdentifyError::MissingGroup { joint: name });
    }
    let moving: Vec<usize> = ends
        .iter()
        .copied()
        .filter(|&e| robot.link_moves_with(e, k))
        .collect();
    if moving.is_empty() {
        return Err(IdentifyError::NoEnd {
            joint: name,
            ends: names(robot, ends),
        });
    }
    // Joints after k must not move within the group.
    for m in 0..robot.dof() {
        if !robot.is_movable_ancestor(k, m) {
            continue;
        }
        let (lo, hi) = extremes(&all, m);
        if hi.q[m] - lo.q[m] > STILL_TOLERANCE {
            return Err(IdentifyError::LaterJointMoves {
                group: name,
                joint: robot.movable(m).name.clone(),
                sample_a: lo.id,
                value_a: lo.q[m],
                sample_b: hi.id,
                value_b: hi.q[m],
            });
        }
    }
    let in_group: Vec<usize> = moving
        .iter()
        .copied()
        .filter(|&e| all.iter().any(|s| s.point_of(e).is_some()))
        .collect();
    if in_group.is_empty() {
        return Err(IdentifyError::TooFewSamples {
            joint: name,
            usable: 0,
            ends: names(robot, &moving),
        });
    }
    let usable: Vec<&Sample> = all
        .iter()
        .copied()
        .filter(|s| in_group.iter().all(|&e| s.point_of(e).is_some()))
        .collect();
    if usable.len() < 3 {
        return Err(IdentifyError::TooFewSamples {
            joint: name,
            usable: usable.len(),
            ends: names(robot, &in_group),
        });
    }
    let (lo, hi) = extremes(&usable, k);
    if hi.q[k] - lo.q[k] <= STILL_TOLERANCE {
        return Err(IdentifyError::NeverMoves {
            joint: name,
            value: lo.q[k],
        });
    }
    if robot.movable(k).kind.is_rotary() {
        let mut values: Vec<f64> = usable.iter().map(|s| s.q[k]).collect();
        values.sort_by(f64::total_cmp);
        values.dedup_by(|a, b| (*a - *b).abs() <= STILL_TOLERANCE);
        if values.len() < 3 {
            return Err(IdentifyError::TooFewAngles {
                joint: name,
                distinct: values.len(),
            });
        }
    }
    Ok(GroupData {
        joint: k,
        ends: in_group,
        usable,
        all,
    })
}

/// The samples holding the smallest and largest value of joint `m`.
fn extremes<'a>(samples: &[&'a Sample], m: usize) -> (&'a Sample, &'a Sample) {
    let mut lo = samples[0];
    let mut hi = samples[0];
    for s in samples {
        if s.q[m] < lo.q[m] {
            lo = s;
        }
        if s.q[m] > hi.q[m] {
            hi = s;
        }
    }
    (lo, hi)
}

/// The moved frame `{p'}` of joint `p` (or the measurement frame for `None`) at `q`, from the
/// joints identified so far (all of `p`'s chain must be in `joints`).
pub fn chain_frame(joints: &[CpcJoint], p: Option<usize>, q: &[f64]) -> Isometry3<f64> {
    let mut chain = Vec::new();
    let mut cur = p;
    while let Some(c) = cur {
        chain.push(c);
        cur = joints[c].parent;
    }
    chain.iter().rev().fold(Isometry3::identity(), |acc, &c| {
        acc * joints[c].parent_from_joint() * joints[c].joint_from_moved(q[c])
    })
}

/// What a per-joint fit gets from the base-first driver.
pub struct FitInput<'a> {
    /// The movable joint being calibrated.
    pub k: usize,
    /// Its checked group.
    pub group: &'a GroupData<'a>,
    /// The joints identified so far (all of `k`'s chain).
    pub joints: &'a [CpcJoint],
    /// The pseudo point (mean of the group's ends) of every usable sample, in `{(k-1)'}`.
    pub points: Vec<Vector3<f64>>,
    /// The joint's value in every usable sample.
    pub values: Vec<f64>,
}

/// Identifies every joint and end of `robot` (only its structure is used) from `data` with the
/// point method.
pub fn point_method(robot: &Robot, data: &MeasurementSet) -> Result<Identification, IdentifyError> {
    base_first(robot, data, |input| {
        let joint = robot.movable(input.k);
        if joint.kind.is_rotary() {
            fit_circle(&input.points, &input.values).ok_or(IdentifyError::Degenerate {
                joint: joint.name.clone(),
                what: "circle",
            })
        } else {
            fit_line(&input.points, &input.values).ok_or(IdentifyError::Degenerate {
                joint: joint.name.clone(),
                what: "line",
            })
        }
    })
}

/// The base-first procedure shared by the closed-form methods: for each joint in configuration
/// order, check its group, bring the pseudo points into the previous joint's moved frame with
/// the joints identified so far, fit the joint with `fit`, then find the points of the ends it
/// carries last.
pub fn base_first(
    robot: &Robot,
    data: &MeasurementSet,
    mut fit: impl FnMut(&FitInput<'_>) -> Result<JointFitResult, IdentifyError>,
) -> Result<Identification, IdentifyError> {
    let ends = measured_ends(robot, data);
    if ends.is_empty() {
        return Err(IdentifyError::NoData);
    }
    let mut joints: Vec<CpcJoint> = Vec::with_capacity(robot.dof());
    let mut fits = Vec::with_capacity(robot.dof());
    let mut end_points: Vec<Option<Vector3<f64>>> = vec![None; ends.len()];
    for k in 0..robot.dof() {
        let g = group_data(robot, data, k, &ends)?;
        let joint = robot.movable(k);
        let parent = robot.movable_parent(k);
        let mut points = Vec::with_capacity(g.usable.len());
        let mut values = Vec::with_capacity(g.usable.len());
        for s in &g.usable {
            let mean = g
                .ends
                .iter()
                .map(|&e| s.point_of(e).expect("usable sample").point_in_world.coords)
                .sum::<Vector3<f64>>()
                / g.ends.len() as f64;
            let in_parent = chain_frame(&joints, parent, &s.q).inverse() * Point3::from(mean);
            points.push(in_parent.coords);
            values.push(s.q[k]);
        }
        let kind = if joint.kind.is_rotary() {
            AxisKind::Revolute
        } else {
            AxisKind::Prismatic
        };
        let fit: JointFitResult = fit(&FitInput {
            k,
            group: &g,
            joints: &joints,
            points,
            values,
        })?;
        if let Some(radius) = fit.radius_m
            && radius <= (3.0 * fit.residual_rms_m).max(1e-6)
        {
            return Err(IdentifyError::PointOnAxis {
                joint: joint.name.clone(),
                ends: names(robot, &g.ends),
                radius_mm: radius * 1e3,
                residual_mm: fit.residual_rms_m * 1e3,
            });
        }
        let (lo, hi) = extremes(&g.usable, k);
        fits.push(JointFit {
            joint: joint.name.clone(),
            kind,
            ends: g
                .ends
                .iter()
                .map(|&e| robot.links()[e].name.clone())
                .collect(),
            samples: g.usable.len(),
            skipped: g.all.len() - g.usable.len(),
            range: hi.q[k] - lo.q[k],
            residual_rms_m: fit.residual_rms_m,
            radius_m: fit.radius_m,
            sign: fit.sign,
        });
        joints.push(CpcJoint {
            name: joint.name.clone(),
            kind,
            parent,
            axis: fit.axis,
            offset_m: fit.offset_m,
            sign: fit.sign,
        });
        // Ends whose last joint is k: their own point in {k'}, from every sample measuring them.
        for (i, &e) in ends.iter().enumerate() {
            if robot.last_movable_of_link(e) != Some(k) {
                continue;
            }
            let mut sum = Vector3::zeros();
            let mut n = 0.0;
            for s in &g.all {
                if let Some(p) = s.point_of(e) {
                    let frame = chain_frame(&joints, Some(k), &s.q);
                    sum += (frame.inverse() * p.point_in_world).coords;
                    n += 1.0;
                }
            }
            if n == 0.0 {
                return Err(IdentifyError::EndNotInGroup {
                    joint: joint.name.clone(),
                    end: robot.links()[e].name.clone(),
                });
            }
            end_points[i] = Some(sum / n);
        }
    }
    // Ends fixed in the measurement frame: the mean of all their calibration measurements.
    for (i, &e) in ends.iter().enumerate() {
        if end_points[i].is_none() {
            let pts: Vec<Vector3<f64>> = data
                .samples
                .iter()
                .filter(|s| s.group != Group::Test)
                .filter_map(|s| s.point_of(e))
                .map(|p| p.point_in_world.coords)
                .collect();
            end_points[i] = Some(pts.iter().sum::<Vector3<f64>>() / pts.len() as f64);
        }
    }
    let ends = ends
        .iter()
        .zip(end_points)
        .map(|(&e, p)| CpcEnd {
            name: robot.links()[e].name.clone(),
            joint: robot.last_movable_of_link(e),
            point_m: p.expect("every end has a point"),
        })
        .collect();
    Ok(Identification {
        model: CpcModel { joints, ends },
        fits,
    })
}

//! The base-first procedure the closed-form methods share (Method-I and the pose methods;
//! docs/MATH.md §2–3).
//!
//! Joints are calibrated base first, in configuration order. For joint `k`, the samples of group
//! `k` are brought into the moved frame of the previous joint with the joints already identified
//! (joints before `k` may move within the group), the points of every measured end that moves
//! with `k` are averaged into one pseudo point (the paper's mean of the branch points on shared
//! links), and the method's fit is made ([`crate::identify::point::point_fit`], or the pose
//! methods' in [`crate::identify::pose`]). Each fit is judged ([`crate::identify::checks`])
//! before the next joint is calibrated. Each end's own point is then found in the moved frame of
//! its last joint.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::identify::checks::{
    FitInput, GroupData, check_data, check_model, extremes, group_data, verdict,
};
use crate::identify::fit::JointFitResult;
use crate::identify::{Identification, IdentifyError, JointFit};
use crate::measure::measurement::{Group, MeasurementSet};
use crate::model::cpc::{AxisKind, CpcEnd, CpcJoint, CpcModel};
use crate::model::robot::{LinkIndex, Robot};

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

/// The base-first procedure shared by the closed-form methods: for each joint in configuration
/// order, check its group, bring the pseudo points into the previous joint's moved frame with
/// the joints identified so far, fit the joint with `fit`, judge the fit (outliers, a point on
/// the axis, determinacy: see [`crate::identify::checks`]), then find the points of the ends it
/// carries last.
pub fn base_first(
    robot: &Robot,
    data: &MeasurementSet,
    mut fit: impl FnMut(&FitInput<'_>) -> Result<JointFitResult, IdentifyError>,
) -> Result<Identification, IdentifyError> {
    let ends = check_data(robot, data)?;
    let mut joints: Vec<CpcJoint> = Vec::with_capacity(robot.dof());
    let mut fits = Vec::with_capacity(robot.dof());
    let mut end_points: Vec<Option<Vector3<f64>>> = vec![None; ends.len()];
    for k in 0..robot.dof() {
        let g = group_data(robot, data, k, &ends)?;
        let joint = robot.movable(k);
        let parent = robot.movable_parent(k);
        let input = pseudo_points(&g, &joints, parent);
        let result: JointFitResult = fit(&input)?;
        verdict(robot, &input, &result, &mut fit)?;
        let kind = if joint.kind.is_rotary() {
            AxisKind::Revolute
        } else {
            AxisKind::Prismatic
        };
        fits.push(joint_fit(robot, &g, kind, &result));
        joints.push(CpcJoint {
            name: joint.name.clone(),
            kind,
            parent,
            axis: result.axis,
            offset_m: result.offset_m,
            sign: result.sign,
        });
        // Ends whose last joint is k: their own point in {k'}, from every sample measuring them.
        for (i, &e) in ends.iter().enumerate() {
            if robot.last_movable_of_link(e) == Some(k) {
                end_points[i] = Some(own_point(robot, &g, &joints, e)?);
            }
        }
    }
    let model = CpcModel {
        joints,
        ends: model_ends(robot, data, &ends, &end_points),
    };
    check_model(&model)?;
    Ok(Identification {
        model,
        fits,
        compensation: None,
        held: Vec::new(),
    })
}

/// The fit input of group `g`: per usable sample, the mean of the group's ends in the moved
/// frame of the joint's parent `parent` (by the joints identified so far), and the joint value.
fn pseudo_points<'a>(
    g: &'a GroupData<'a>,
    joints: &'a [CpcJoint],
    parent: Option<usize>,
) -> FitInput<'a> {
    let k = g.joint;
    let mut points = Vec::with_capacity(g.usable.len());
    let mut values = Vec::with_capacity(g.usable.len());
    for s in &g.usable {
        let mut sum = Vector3::zeros();
        for &e in &g.ends {
            if let Some(p) = s.point_of(e) {
                sum += p.point_in_world.coords;
            }
        }
        let mean = sum / g.ends.len() as f64;
        let in_parent = chain_frame(joints, parent, &s.q).inverse() * Point3::from(mean);
        points.push(in_parent.coords);
        values.push(s.q[k]);
    }
    FitInput {
        k,
        group: g,
        joints,
        points,
        values,
    }
}

/// What the fit `result` of group `g` used and how well it fitted.
fn joint_fit(
    robot: &Robot,
    g: &GroupData<'_>,
    kind: AxisKind,
    result: &JointFitResult,
) -> JointFit {
    let k = g.joint;
    let (lo, hi) = extremes(&g.usable, k);
    JointFit {
        joint: robot.movable(k).name.clone(),
        kind,
        ends: g.ends.iter().map(|&e| robot.link(e).name.clone()).collect(),
        samples: g.usable.len(),
        skipped: g.all.len() - g.usable.len(),
        range: hi.q[k] - lo.q[k],
        residual_rms_m: result.residual_rms_m,
        radius_m: result.radius_m,
        sign: result.sign,
        direction_sd_rad: result.direction_sd_rad,
        location_sd_m: result.location_sd_m,
    }
}

/// The point of end `e`, whose last joint is the group's, in that joint's moved frame: the mean
/// over every sample of the group measuring it (`joints` include the group's).
fn own_point(
    robot: &Robot,
    g: &GroupData<'_>,
    joints: &[CpcJoint],
    e: LinkIndex,
) -> Result<Vector3<f64>, IdentifyError> {
    let k = g.joint;
    let mut sum = Vector3::zeros();
    let mut n = 0.0;
    for s in &g.all {
        if let Some(p) = s.point_of(e) {
            let frame = chain_frame(joints, Some(k), &s.q);
            sum += (frame.inverse() * p.point_in_world).coords;
            n += 1.0;
        }
    }
    if n == 0.0 {
        return Err(IdentifyError::EndNotInGroup {
            joint: robot.movable(k).name.clone(),
            end: robot.link(e).name.clone(),
        });
    }
    Ok(sum / n)
}

/// The model's ends: each end's point found with its last joint (`end_points`), or, for an end
/// fixed in the measurement frame, the mean of all its calibration measurements (every
/// calibrated end has at least one, see [`crate::identify::checks::measured_ends`]).
fn model_ends(
    robot: &Robot,
    data: &MeasurementSet,
    ends: &[LinkIndex],
    end_points: &[Option<Vector3<f64>>],
) -> Vec<CpcEnd> {
    let mut model_ends = Vec::with_capacity(ends.len());
    for (i, &e) in ends.iter().enumerate() {
        let point_m = match end_points[i] {
            Some(p) => p,
            None => {
                let pts: Vec<Vector3<f64>> = data
                    .samples
                    .iter()
                    .filter(|s| s.group != Group::Test)
                    .filter_map(|s| s.point_of(e))
                    .map(|p| p.point_in_world.coords)
                    .collect();
                pts.iter().sum::<Vector3<f64>>() / pts.len().max(1) as f64
            }
        };
        model_ends.push(CpcEnd {
            name: robot.link(e).name.clone(),
            joint: robot.last_movable_of_link(e),
            point_m,
        });
    }
    model_ends
}

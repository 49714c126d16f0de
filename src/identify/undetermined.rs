//! Each undetermined direction in words (docs/MATH.md §7, "Undetermined directions"): the
//! quantities it moves, by joint and end, and its cause where the rig can tell.
//!
//! A direction ([`crate::identify::determined::Subspace::directions`]) is a unit step of the
//! column-scaled parameters. Its parameter groups are a joint's axis direction (two tangent
//! coordinates), a revolute joint's axis location (two coordinates across the axis) and an
//! end's point (three coordinates in the moved frame of its last joint); a group's weight is the
//! norm of the step's part in it, and the groups of at least a tenth of the largest weight are
//! named, largest first. An end's point is said to move along or across its joint's axis when
//! the step's part there is that close to the axis (within [`ALIGNED`]) or to its normal plane.
//!
//! The cause the rig can tell is a target on a revolute joint's axis: an end the joint carries
//! that lies within [`ON_AXIS_M`] of the axis at every calibration row of the joint's group (at
//! every calibration row when the data have no such group), so that turning the joint does not
//! move it and the rows see nothing of that axis. The CPC model has no other structural
//! degeneracy: it has no encoder offsets (a joint's zero is carried by the next link matrix),
//! the base frame is the first link matrix, and parallel consecutive axes are no singularity of
//! its parameters (docs/MATH.md §1), so the classical degeneracies of DH models (location along
//! the common normal of parallel axes, offsets the base absorbs) never appear. Any other
//! undetermined direction comes from the plan (a joint never moved in the rows the direction
//! needs) and is named without a cause.

use nalgebra::{DVector, Point3, Vector3};

use crate::identify::determined::Subspace;
use crate::identify::likelihood::Layout;
use crate::measure::measurement::{Group, MeasurementSet};
use crate::model::cpc::{AxisKind, CpcModel};

/// Largest distance of an end from a revolute joint's axis, metres, over the joint's calibration
/// rows, at which the end counts as on the axis (a cause of an undetermined direction).
pub const ON_AXIS_M: f64 = 1e-3;
/// Cosine above which an end's point step counts as along its joint's axis (and below whose
/// complement, `√(1 − ALIGNED²)`, as across it).
pub const ALIGNED: f64 = 0.95;
/// Share of the largest group's weight above which a group is named.
const NAMED_SHARE: f64 = 0.1;

/// Fills the description and the cause of every undetermined direction of `subspace`, split
/// from the normal matrix of `model` (parameters in `layout`) over the calibration rows of
/// `data`.
pub(crate) fn describe(
    subspace: &mut Subspace,
    model: &CpcModel,
    layout: &Layout,
    data: &MeasurementSet,
) {
    for k in 0..subspace.undetermined.len() {
        let scaled = subspace.scaled_direction(k);
        let step = subspace.directions[k].clone();
        let groups = named_groups(model, layout, &scaled);
        let description = in_words(&groups, model, &step, layout);
        let joints: Vec<usize> = groups.iter().filter_map(Quantity::joint).collect();
        let causes: Vec<String> = on_axis(model, data, &joints)
            .into_iter()
            .map(|(end, joint, distance)| {
                format!(
                    "end '{}' lies {:.1} mm from joint '{}''s axis in its calibration rows, so turning the joint does not move it",
                    model.ends[end].name,
                    distance * 1e3,
                    model.joints[joint].name
                )
            })
            .collect();
        let d = &mut subspace.undetermined[k];
        d.description = description;
        d.cause = (!causes.is_empty()).then(|| causes.join("; "));
    }
}

/// `groups` in words, joined by "together with"; a joint's axis direction and location, both
/// named, are said once, where the first of them comes.
fn in_words(groups: &[Quantity], model: &CpcModel, step: &DVector<f64>, layout: &Layout) -> String {
    let mut words: Vec<String> = Vec::new();
    for (i, g) in groups.iter().enumerate() {
        let both = |j: usize| {
            groups.contains(&Quantity::Direction(j)) && groups.contains(&Quantity::Location(j))
        };
        let first_of_joint = |j: usize| !groups[..i].iter().any(|h| h.joint() == Some(j));
        match *g {
            Quantity::Direction(j) | Quantity::Location(j) if both(j) => {
                if first_of_joint(j) {
                    words.push(format!(
                        "axis direction and location of joint '{}'",
                        model.joints[j].name
                    ));
                }
            }
            _ => words.push(g.words(model, step, layout)),
        }
    }
    words.join(" together with ")
}

/// One parameter group.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Quantity {
    /// A joint's axis direction.
    Direction(usize),
    /// A revolute joint's axis location.
    Location(usize),
    /// An end's point.
    Point(usize),
}

impl Quantity {
    /// The joint whose axis the group is, if it is one.
    fn joint(&self) -> Option<usize> {
        match *self {
            Quantity::Direction(j) | Quantity::Location(j) => Some(j),
            Quantity::Point(_) => None,
        }
    }

    /// Its columns in `layout`.
    fn columns(&self, layout: &Layout) -> std::ops::Range<usize> {
        match *self {
            Quantity::Direction(j) => layout.joints[j].0..layout.joints[j].0 + 2,
            Quantity::Location(j) => {
                let c = layout.joints[j].1.unwrap_or(0);
                c..c + 2
            }
            Quantity::Point(e) => layout.ends[e]..layout.ends[e] + 3,
        }
    }

    /// The group in words, with how `step` (unscaled) moves an end's point.
    fn words(&self, model: &CpcModel, step: &DVector<f64>, layout: &Layout) -> String {
        match *self {
            Quantity::Direction(j) => format!("axis direction of joint '{}'", model.joints[j].name),
            Quantity::Location(j) => format!(
                "axis location of joint '{}' across its axis",
                model.joints[j].name
            ),
            Quantity::Point(e) => {
                let end = &model.ends[e];
                let c = layout.ends[e];
                let u = Vector3::new(step[c], step[c + 1], step[c + 2]);
                let how = match end.joint {
                    Some(j) if u.norm() > 0.0 => {
                        let along = u.z.abs() / u.norm();
                        let name = &model.joints[j].name;
                        if along >= ALIGNED {
                            format!(" along joint '{name}''s axis")
                        } else if along <= (1.0 - ALIGNED * ALIGNED).sqrt() {
                            format!(" across joint '{name}''s axis")
                        } else {
                            String::new()
                        }
                    }
                    _ => String::new(),
                };
                format!("the point of end '{}'{how}", end.name)
            }
        }
    }
}

/// The groups of the scaled unit step `v` of at least [`NAMED_SHARE`] of the largest weight,
/// largest first.
fn named_groups(model: &CpcModel, layout: &Layout, v: &DVector<f64>) -> Vec<Quantity> {
    let mut groups = Vec::new();
    for (j, joint) in model.joints.iter().enumerate() {
        groups.push(Quantity::Direction(j));
        if joint.kind == AxisKind::Revolute {
            groups.push(Quantity::Location(j));
        }
    }
    groups.extend((0..model.ends.len()).map(Quantity::Point));
    let mut weighted: Vec<(Quantity, f64)> = groups
        .into_iter()
        .map(|g| (g, v.rows_range(g.columns(layout)).norm()))
        .collect();
    let largest = weighted.iter().map(|w| w.1).fold(0.0, f64::max);
    weighted.retain(|w| w.1 >= NAMED_SHARE * largest && w.1 > 0.0);
    weighted.sort_by(|a, b| b.1.total_cmp(&a.1));
    weighted.into_iter().map(|w| w.0).collect()
}

/// Whether end `e`'s chain holds joint `j`.
fn carries(model: &CpcModel, j: usize, e: usize) -> bool {
    let mut cur = model.ends[e].joint;
    while let Some(k) = cur {
        if k == j {
            return true;
        }
        cur = model.joints[k].parent;
    }
    false
}

/// For every revolute joint of `joints` and every end it carries that lies within
/// [`ON_AXIS_M`] of its axis at every calibration row of its group (of every calibration row
/// when the data have none), the end, the joint and the largest of those distances, metres.
pub(crate) fn on_axis(
    model: &CpcModel,
    data: &MeasurementSet,
    joints: &[usize],
) -> Vec<(usize, usize, f64)> {
    let mut out = Vec::new();
    let mut seen = Vec::new();
    for &j in joints {
        if seen.contains(&j) || model.joints[j].kind != AxisKind::Revolute {
            continue;
        }
        seen.push(j);
        for e in (0..model.ends.len()).filter(|&e| carries(model, j, e)) {
            if let Some(d) = largest_distance(model, data, j, e)
                && d < ON_AXIS_M
            {
                out.push((e, j, d));
            }
        }
    }
    out
}

/// The largest distance of end `e` from joint `j`'s axis over the calibration rows of `j`'s
/// group (every calibration row when there is none), metres; `None` without such a row.
fn largest_distance(model: &CpcModel, data: &MeasurementSet, j: usize, e: usize) -> Option<f64> {
    let usable = |s: &&crate::measure::measurement::Sample| {
        s.group != Group::Test && s.q.len() == model.dof()
    };
    let own = data
        .samples
        .iter()
        .filter(usable)
        .any(|s| s.group == Group::Joint(j));
    let mut largest: Option<f64> = None;
    for s in data.samples.iter().filter(usable) {
        if own && s.group != Group::Joint(j) {
            continue;
        }
        let moved = model.world_from_moved(&s.q);
        let end = &model.ends[e];
        let frame = end
            .joint
            .map_or(nalgebra::Isometry3::identity(), |k| moved[k]);
        let p = frame * Point3::from(end.point_m);
        let axis = moved[j].rotation * Vector3::z();
        let d = (p - Point3::from(moved[j].translation.vector))
            .cross(&axis)
            .norm();
        largest = Some(largest.map_or(d, |l: f64| l.max(d)));
    }
    largest
}

//! Where `rig init` puts the target on its link, and the instrument's working distance.
//!
//! The target's normal (`+z`) lies along the last joint's axis, pointing out of the link (away
//! from that joint's origin), so that turning the last joint spins the target about its own
//! normal and keeps it facing the instrument. It sits [`ACROSS_M`] across that axis (the first
//! of them that works), so that the last joint's circle has a radius, and [`STANDOFF_M`] out
//! along it (the first that works), so that the link's own shapes do not hide it; of eight
//! directions across the axis (every 45° from the link frame's axis most nearly across it) the
//! one farthest from every calibrated joint's axis at home is taken, and it must lie at least
//! [`MIN_AXIS_DISTANCE_M`] from each. Each place is then measured at home by the scenario's own
//! instrument with the margins a visible plan keeps ([`Instrument::with_planning_margin`]), the
//! robot placed as the scenario will place it (facing the instrument at its working distance):
//! the first measured one is kept.
//!
//! Working distance: the tracker's is its default 2 m, or more for a big robot, so that no
//! configuration brings the target within 0.2 m of the tracker's shortest range (the target
//! moves at most twice the reach from where it is at home); the camera's is the paper's 1.5 m.
//! A camera's view must hold the plate over a sweep of [`MIN_SWEEP_RAD`] of each calibrated
//! joint (joint plans) or of all of them at once (poses plans), else the robot is too big for
//! it.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use super::{CameraView, InitError, InitInstrument, PlanChoice};
use crate::check::show;
use crate::measure::camera::Intrinsics;
use crate::measure::instrument::Instrument;
use crate::measure::observe::{MeasurementSystem, ObservationModel};
use crate::measure::tracker::{DEFAULT_DISTANCE_M, Tracker};
use crate::model::robot::{JointKind, LinkIndex, Robot};
use crate::model::target::Target;

/// How far across the last joint's axis the target sits, m: the first that works.
pub const ACROSS_M: [f64; 2] = [0.05, 0.1];
/// How far out along the last joint's axis the target sits, m: the first that works.
pub const STANDOFF_M: [f64; 3] = [0.02, 0.05, 0.1];
/// The nearest a target may lie to any calibrated joint's axis at home, m.
pub const MIN_AXIS_DISTANCE_M: f64 = 0.03;
/// The smallest sweep of a joint worth calibrating, rad (10°).
pub const MIN_SWEEP_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;
/// The nearest the target may come to the tracker's shortest range, m.
const RANGE_MARGIN_M: f64 = 0.2;
/// The camera's image noise `rig init` writes, px.
pub(super) const CAMERA_NOISE_PX: f64 = 0.1;
/// Directions across the last joint's axis tried.
const DIRECTIONS: usize = 8;

/// Where the target goes, and the working distance.
#[derive(Debug, Clone, PartialEq)]
pub struct Placed {
    /// The target's own name (`smr` or `plate`, or with a number when the robot has a link or
    /// joint of that name).
    pub target_name: String,
    /// The last movable joint on the link's chain: the target sits across its axis.
    pub last_joint: String,
    /// Where the target sits on the link (m), and its orientation (URDF rpy, rad): its `+z`
    /// along the last joint's axis, out of the link.
    pub xyz_m: Vector3<f64>,
    pub rpy_rad: [f64; 3],
    /// How far the target sits across the last joint's axis and out along it, m.
    pub across_m: f64,
    pub standoff_m: f64,
    /// The joint whose axis passes nearest the target at home, and that distance (m).
    pub nearest_axis: (String, f64),
    /// Where automatic placement puts the target from the instrument, m.
    pub distance_m: f64,
    /// The robot's reach from its root to the target (an upper bound), m.
    pub reach_m: f64,
    /// For the camera: how the plate's motion fits its view.
    pub camera_view: Option<CameraView>,
}

/// A calibrated joint's axis at home, in the root frame.
struct Axis {
    name: String,
    point: Vector3<f64>,
    direction: Vector3<f64>,
    rotary: bool,
}

/// The axes of the calibrated joints `calibrated` at home.
fn axes(robot: &Robot, calibrated: &[usize]) -> Vec<Axis> {
    let poses = robot.root_from_links(&robot.home());
    (calibrated.iter())
        .map(|&m| {
            let j = robot.movable_joint(m);
            let joint = robot.joint(j);
            let frame = poses[robot.joint_links(j).0] * joint.parent_from_joint;
            Axis {
                name: joint.name.clone(),
                point: frame.translation.vector,
                direction: frame.rotation * robot.movable_axis(m).into_inner(),
                rotary: joint.kind.is_rotary(),
            }
        })
        .collect()
}

/// The nearest of the rotary `axes` to `p` (root frame): its name and distance.
fn nearest(axes: &[Axis], p: &Vector3<f64>) -> (String, f64) {
    let mut best = (String::new(), f64::INFINITY);
    for a in axes.iter().filter(|a| a.rotary) {
        let d = (p - crate::model::geometry::project_onto_line(p, &a.point, &a.direction)).norm();
        if d < best.1 {
            best = (a.name.clone(), d);
        }
    }
    best
}

/// A bound on how far the link `link` can be from its first movable joint's origin (which no
/// joint moves): the joint origins' lengths and the prismatic joints' travel along its chain
/// below that origin, m.
fn reach(robot: &Robot, link: LinkIndex) -> f64 {
    // Per joint from the link up: its origin's length, and its travel (prismatic).
    let mut chain: Vec<(f64, f64, bool)> = Vec::new();
    let mut at = link;
    while let Some(j) = robot.parent_joint(at) {
        let joint = robot.joint(j);
        let travel = match joint.kind {
            JointKind::Prismatic { limits, .. } => {
                limits.range.lower.abs().max(limits.range.upper.abs())
            }
            _ => 0.0,
        };
        let origin = joint.parent_from_joint.translation.vector.norm();
        chain.push((origin, travel, joint.kind.is_movable()));
        at = robot.joint_links(j).0;
    }
    // The first movable joint is the last in this list: its travel counts, its origin (where
    // its axis stands) does not, nor anything above it.
    let first = chain.iter().rposition(|c| c.2).unwrap_or(0);
    let below: f64 = chain[..first].iter().map(|c| c.0 + c.1).sum();
    below + chain.get(first).map_or(0.0, |c| c.1)
}

/// The instrument the scenario will have, and the working distance for a robot of reach
/// `reach_m`.
fn instrument(kind: InitInstrument, reach_m: f64) -> Result<(Instrument, f64), InitError> {
    match kind {
        InitInstrument::Camera => {
            let model = ObservationModel::Gaussian {
                sigma_px: CAMERA_NOISE_PX,
            };
            let d = crate::measure::paper::FIXATION_DISTANCE_M;
            let camera: Instrument = MeasurementSystem::paper(model).into();
            Ok((camera.with_planning_margin(), d))
        }
        InitInstrument::Tracker => {
            let t = Tracker::default();
            let (min, max) = t.measured_range_m();
            let needed = min + RANGE_MARGIN_M + 2.0 * reach_m;
            let d = (DEFAULT_DISTANCE_M.max(needed) * 10.0).ceil() / 10.0;
            if d + 2.0 * reach_m > max {
                return Err(InitError::TooBigForTracker {
                    reach_mm: show(reach_m * 1e3),
                    distance_mm: show(d * 1e3),
                    max_mm: show(max * 1e3),
                });
            }
            Ok((Instrument::Tracker(t).with_planning_margin(), d))
        }
    }
}

/// `base`, or `base_2`, `base_3`, ...: the first name no link or joint of `robot` has.
fn free_name(robot: &Robot, base: &str) -> String {
    let taken = |n: &str| {
        let mount = format!("{n}_mount");
        robot.link_index(n).is_some()
            || robot.joint_index(n).is_some()
            || robot.link_index(&mount).is_some()
            || robot.joint_index(&mount).is_some()
    };
    (1..)
        .map(|i| match i {
            1 => base.to_string(),
            i => format!("{base}_{i}"),
        })
        .find(|n| !taken(n))
        .unwrap_or_else(|| base.to_string())
}

/// The rotation taking `+z` to the unit vector `v`, as URDF rpy.
fn rpy_of_normal(v: &Vector3<f64>) -> [f64; 3] {
    let r = UnitQuaternion::rotation_between(&Vector3::z(), v).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    });
    let (roll, pitch, yaw) = r.euler_angles();
    [roll, pitch, yaw].map(|a| if a.abs() < 1e-12 { 0.0 } else { a })
}

/// The last joint's axis in the frame of `link` (a point on it and its direction, pointing
/// out of the link), and a unit vector across it along the link's axes where it can. Out of
/// the link: away from the first link origin up the chain (the joint's parent link's, then its
/// ancestors') that lies more than [`OUT_TOLERANCE_M`] along the axis from the link's origin
/// (a flange frame often sits on its joint's origin); along the axis as the URDF gives it when
/// none does.
fn last_axis_in_link(
    robot: &Robot,
    link: LinkIndex,
    last: &Axis,
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let poses = robot.root_from_links(&robot.home());
    let link_pose = poses[link];
    let inv = link_pose.inverse();
    let a = inv.rotation * last.direction;
    let c = (inv * nalgebra::Point3::from(last.point)).coords;
    let mut behind = vec![c];
    let mut at = link;
    while let Some(j) = robot.parent_joint(at) {
        at = robot.joint_links(j).0;
        behind.push((inv * poses[at]).translation.vector);
    }
    let out = (behind.iter())
        .map(|p| a.dot(&(-p)))
        .find(|d| d.abs() > OUT_TOLERANCE_M)
        .unwrap_or(1.0);
    let a = if out < 0.0 { -a } else { a };
    // The origin's foot on the axis.
    let foot = c - a * a.dot(&c);
    let e = (0..3)
        .map(Vector3::ith_axis)
        .min_by(|x, y| a.dot(x).abs().total_cmp(&a.dot(y).abs()))
        .map_or(Vector3::x(), |u| u.into_inner());
    let b1 = (e - a * a.dot(&e)).normalize();
    (foot, a, b1)
}

/// How far along the last joint's axis a link origin up the chain must lie from the target's
/// link for "out of the link" to follow it, m.
const OUT_TOLERANCE_M: f64 = 1e-3;

/// What every place tried shares: the robot and link, the axes, the instrument.
struct Search<'a> {
    robot: &'a Robot,
    link_name: String,
    name: String,
    axes: Vec<Axis>,
    link_pose: Isometry3<f64>,
    instrument: Instrument,
    distance_m: f64,
}

/// A place that is off every axis and measured at home.
struct Found {
    normal: Vector3<f64>,
    p: Vector3<f64>,
    rpy: [f64; 3],
    across: f64,
    standoff: f64,
    near: (String, f64),
}

/// The target's place (the module's rule) on `link`, with the joints `calibrated`, for
/// `kind` and `plan`.
pub(super) fn place(
    robot: &Robot,
    link: LinkIndex,
    calibrated: &[usize],
    kind: InitInstrument,
    plan: PlanChoice,
) -> Result<Placed, InitError> {
    let axes = axes(robot, calibrated);
    let Some(last) = axes.last() else {
        return Err(InitError::Unmoved {
            link: robot.link(link).name.clone(),
            known: super::moved_links(robot),
        });
    };
    let last_joint = last.name.clone();
    let (foot, a, b1) = last_axis_in_link(robot, link, last);
    let reach_m = reach(robot, link) + ACROSS_M[1] + STANDOFF_M[2];
    let (instrument, distance_m) = instrument(kind, reach_m)?;
    let base = match kind {
        InitInstrument::Camera => "plate",
        InitInstrument::Tracker => "smr",
    };
    let search = Search {
        robot,
        link_name: robot.link(link).name.clone(),
        name: free_name(robot, base),
        link_pose: robot.root_from_links(&robot.home())[link],
        axes,
        instrument,
        distance_m,
    };
    let f = search.first_seen(kind, foot, (a, b1))?;
    let in_root = (search.link_pose * nalgebra::Point3::from(f.p)).coords;
    let camera_view = camera_fits(&search.axes, &in_root, kind, plan, distance_m)?;
    debug_assert!(f.normal.norm() > 0.5);
    Ok(Placed {
        target_name: search.name,
        last_joint,
        xyz_m: f.p,
        rpy_rad: f.rpy,
        across_m: f.across,
        standoff_m: f.standoff,
        nearest_axis: f.near,
        distance_m,
        reach_m,
        camera_view,
    })
}

impl Search<'_> {
    /// The first place (out along the axis, then the other way; the standoffs, then the
    /// distances across in order) off every axis and measured at home.
    fn first_seen(
        &self,
        kind: InitInstrument,
        foot: Vector3<f64>,
        (a, b1): (Vector3<f64>, Vector3<f64>),
    ) -> Result<Found, InitError> {
        let b2 = a.cross(&b1);
        let mut best_off: (String, f64) = (String::new(), 0.0);
        let mut last_loss: Option<(String, Vector3<f64>)> = None;
        for normal in [a, -a] {
            let rpy = rpy_of_normal(&normal);
            for standoff in STANDOFF_M {
                for across in ACROSS_M {
                    let centre = foot + normal * standoff;
                    let (p, near) =
                        farthest_across(&self.axes, &self.link_pose, centre, (b1, b2), across);
                    if near.1 > best_off.1 {
                        best_off = near.clone();
                    }
                    if near.1 < MIN_AXIS_DISTANCE_M {
                        continue;
                    }
                    let pose = crate::model::geometry::pose_from_xyz_rpy(p.into(), rpy);
                    match self.home_view(pose) {
                        Ok(()) => {
                            return Ok(Found {
                                normal,
                                p,
                                rpy,
                                across,
                                standoff,
                                near,
                            });
                        }
                        Err(cause) => last_loss = Some((cause, p)),
                    }
                }
            }
        }
        Err(self.refusal(kind, last_loss, best_off))
    }

    /// Why no place worked: the last place's loss, or how near the axes the best one was.
    fn refusal(
        &self,
        kind: InitInstrument,
        last_loss: Option<(String, Vector3<f64>)>,
        best_off: (String, f64),
    ) -> InitError {
        match last_loss {
            Some((cause, p)) => InitError::NotSeen {
                kind: match kind {
                    InitInstrument::Camera => "plate",
                    InitInstrument::Tracker => "reflector",
                },
                link: self.link_name.clone(),
                cause,
                xyz_mm: format!(
                    "[{}]",
                    (p.iter().map(|v| show(v * 1e3)))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            },
            None => InitError::OnAxes {
                link: self.link_name.clone(),
                across_mm: show(ACROSS_M[1] * 1e3),
                min_mm: show(MIN_AXIS_DISTANCE_M * 1e3),
                best_mm: show(best_off.1 * 1e3),
                joint: best_off.0,
            },
        }
    }

    /// Whether the target at `pose` on the link, the robot placed facing the instrument at its
    /// working distance, is measured at home; else why not.
    fn home_view(&self, pose: Isometry3<f64>) -> Result<(), String> {
        let target = Target {
            name: Some(self.name.clone()),
            link: self.link_name.clone(),
            link_from_target: Some(pose),
        };
        let (with, ends) =
            crate::model::target::attach(self.robot, &[target]).map_err(|e| e.to_string())?;
        let world_from_root = crate::measure::placement::facing(&with, &ends, self.distance_m)
            .map_err(|e| e.to_string())?;
        let world: Vec<Isometry3<f64>> = (with.root_from_links(&with.home()).iter())
            .map(|p| world_from_root * p)
            .collect();
        match self
            .instrument
            .observe_expected(&with, &world, &ends)
            .first()
        {
            Some(Ok(_)) => Ok(()),
            Some(Err(loss)) => Err(super::loss_text(loss)),
            None => Err("not measured".into()),
        }
    }
}

/// Of the [`DIRECTIONS`] places `across` from `centre` (link frame) across the axis (in the
/// plane of `b1`, `b2`), the one farthest from every rotary axis at home, with its nearest
/// axis.
fn farthest_across(
    axes: &[Axis],
    link_pose: &Isometry3<f64>,
    centre: Vector3<f64>,
    (b1, b2): (Vector3<f64>, Vector3<f64>),
    across: f64,
) -> (Vector3<f64>, (String, f64)) {
    let place = |k: usize| {
        let t = k as f64 * std::f64::consts::TAU / DIRECTIONS as f64;
        let u = b1 * t.cos() + b2 * t.sin();
        let p = (centre + u * across).map(|v| if v.abs() < 1e-12 { 0.0 } else { v });
        let in_root = (link_pose * nalgebra::Point3::from(p)).coords;
        (p, nearest(axes, &in_root))
    };
    // The first direction, then any later one farther from every axis (ties keep the first).
    let mut best = place(0);
    for k in 1..DIRECTIONS {
        let other = place(k);
        if other.1.1 > best.1.1 + 1e-9 {
            best = other;
        }
    }
    best
}

/// For the camera: the view's half extent at `distance_m`, and the joint whose smallest useful
/// sweep moves the plate at `p` (root frame) farthest (joint plans), or every joint's together
/// (poses plans); refused when that leaves the view.
fn camera_fits(
    axes: &[Axis],
    p: &Vector3<f64>,
    kind: InitInstrument,
    plan: PlanChoice,
    distance_m: f64,
) -> Result<Option<CameraView>, InitError> {
    if kind != InitInstrument::Camera {
        return Ok(None);
    }
    let lens = Intrinsics::paper();
    let plate = crate::measure::plate::PlateModel::default();
    let plate_half = (plate.disks.iter())
        .map(|d| d.coords.norm())
        .fold(0.0, f64::max)
        + plate.disk_diameter_m;
    let pixels = f64::from(lens.size_px[0].min(lens.size_px[1]));
    let half = 0.5 * pixels / lens.focal_px() * distance_m - plate_half;
    let moves: Vec<(String, f64)> = (axes.iter().filter(|a| a.rotary))
        .map(|a| {
            let foot = crate::model::geometry::project_onto_line(p, &a.point, &a.direction);
            (a.name.clone(), (p - foot).norm() * MIN_SWEEP_RAD)
        })
        .collect();
    let worst = (moves.iter())
        .max_by(|x, y| x.1.total_cmp(&y.1))
        .cloned()
        .unwrap_or_default();
    let (moved, why) = match plan {
        PlanChoice::VisibleJoints => (
            worst.1,
            format!(
                "a sweep of 10° of joint '{}' moves the plate {} mm",
                worst.0,
                show(worst.1 * 1e3)
            ),
        ),
        PlanChoice::VisiblePoses => {
            let sum: f64 = moves.iter().map(|m| m.1).sum();
            (
                sum,
                format!(
                    "sweeps of 10° of its {} joints at once (a poses plan) move the plate up to {} mm, '{}' the most",
                    moves.len(),
                    show(sum * 1e3),
                    worst.0
                ),
            )
        }
    };
    if moved > half {
        return Err(InitError::TooBigForCamera {
            why,
            view_mm: show(half * 1e3),
            distance_mm: show(distance_m * 1e3),
        });
    }
    Ok(Some(CameraView {
        half_view_m: half,
        joint: worst.0,
        moved_m: moved,
    }))
}

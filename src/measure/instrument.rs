//! The measurement instruments the rig simulates, behind one face: the stereo camera
//! ([`MeasurementSystem`], nine-disk plates) and the laser tracker ([`Tracker`], reflectors).
//! Each measures the targets (the ends) of a posed robot and gives, per target, its point with
//! covariance or why the view was lost ([`View`]).

use nalgebra::Isometry3;
use serde::Serialize;

use crate::measure::observe::{MeasurementSystem, PlateObservation};
use crate::measure::tracker::Tracker;
use crate::measure::view::{View, ViewLoss};
use crate::model::robot::{LinkIndex, Robot};
use crate::truth::random::Rng;

/// What a target is, for the instrument that measures it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum TargetKind {
    /// A nine-disk plate (its frame: the plate's centre, `+z` its normal), for the camera.
    Plate,
    /// A reflector (its frame: the ball's centre, `+z` the direction it accepts light from),
    /// for the tracker.
    Reflector,
}

impl TargetKind {
    /// The name a scenario file uses.
    pub fn name(self) -> &'static str {
        match self {
            TargetKind::Plate => "plate",
            TargetKind::Reflector => "reflector",
        }
    }
}

/// A simulated instrument.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Instrument {
    Camera(Box<MeasurementSystem>),
    Tracker(Tracker),
}

impl From<MeasurementSystem> for Instrument {
    fn from(system: MeasurementSystem) -> Self {
        Instrument::Camera(Box::new(system))
    }
}

impl Instrument {
    /// The kind of target this instrument measures.
    pub fn target_kind(&self) -> TargetKind {
        match self {
            Instrument::Camera(_) => TargetKind::Plate,
            Instrument::Tracker(_) => TargetKind::Reflector,
        }
    }

    /// Measures the targets on the links `ends` of `robot`, its links at `world_from_link`;
    /// noise from `rng`.
    pub fn observe(
        &self,
        robot: &Robot,
        world_from_link: &[Isometry3<f64>],
        ends: &[LinkIndex],
        rng: &mut Rng,
    ) -> Vec<View> {
        match self {
            Instrument::Camera(system) => views(system.observe(robot, world_from_link, ends, rng)),
            Instrument::Tracker(t) => t.observe(robot, world_from_link, ends, Some(rng)),
        }
    }

    /// What the instrument measures on average: the exact points, with the covariances its
    /// noise gives (for predictions).
    pub fn observe_expected(
        &self,
        robot: &Robot,
        world_from_link: &[Isometry3<f64>],
        ends: &[LinkIndex],
    ) -> Vec<View> {
        match self {
            Instrument::Camera(system) => {
                views(system.observe_expected(robot, world_from_link, ends))
            }
            Instrument::Tracker(t) => t.observe(robot, world_from_link, ends, None),
        }
    }
}

impl Instrument {
    /// Why this instrument cannot measure a target at `world_from_target` for a reason that
    /// needs no line of sight, if it cannot: a reflector out of range or turned away, a plate
    /// whose centre is turned beyond the view angle from either camera. The cheap checks a
    /// plan makes before it casts rays.
    pub fn lost_unhidden(&self, world_from_target: &Isometry3<f64>) -> Option<ViewLoss> {
        match self {
            Instrument::Tracker(t) => t.lost_unhidden(world_from_target),
            Instrument::Camera(system) => {
                let normal = world_from_target.rotation * nalgebra::Vector3::z();
                let centre = nalgebra::Point3::from(world_from_target.translation.vector);
                let oblique = [&system.rig.left, &system.rig.right].iter().any(|c| {
                    system
                        .visibility
                        .too_oblique(&normal, &(c.centre() - centre))
                        .0
                });
                oblique.then_some(ViewLoss::TooOblique)
            }
        }
    }
}

/// How much a planned view keeps clear of the instrument's limits, so that the true robot, off
/// the nominal by its geometric and non-geometric error, is measured where the nominal was
/// planned to be: angles from a target's normal 5° inside the largest, distances 2 % inside the
/// tracker's range, lines of sight to a reflector clear by 20 mm, disk images 20 px inside the
/// image margin, and every disk of a plate seen.
pub const PLANNING_ANGLE_MARGIN_RAD: f64 = 5.0 * (std::f64::consts::PI / 180.0);
/// See [`PLANNING_ANGLE_MARGIN_RAD`].
pub const PLANNING_RANGE_MARGIN: f64 = 0.02;
/// See [`PLANNING_ANGLE_MARGIN_RAD`].
pub const PLANNING_CLEARANCE_M: f64 = 0.020;
/// See [`PLANNING_ANGLE_MARGIN_RAD`].
pub const PLANNING_IMAGE_MARGIN_PX: f64 = 20.0;

impl Instrument {
    /// This instrument with the planning margins ([`PLANNING_ANGLE_MARGIN_RAD`] and the
    /// others): what a plan asks of a view on the nominal robot.
    pub fn with_planning_margin(&self) -> Instrument {
        match self {
            Instrument::Camera(system) => {
                let mut s = system.as_ref().clone();
                let v = &mut s.visibility;
                v.max_angle_rad =
                    (v.max_angle_rad - PLANNING_ANGLE_MARGIN_RAD).max(0.5 * v.max_angle_rad);
                v.margin_px += PLANNING_IMAGE_MARGIN_PX;
                v.min_disks = s.plate.disks.len();
                Instrument::Camera(Box::new(s))
            }
            Instrument::Tracker(t) => {
                let mut t = *t;
                t.acceptance_rad =
                    (t.acceptance_rad - PLANNING_ANGLE_MARGIN_RAD).max(0.5 * t.acceptance_rad);
                t.min_range_m *= 1.0 + PLANNING_RANGE_MARGIN;
                t.max_range_m *= 1.0 - PLANNING_RANGE_MARGIN;
                t.clearance_m = PLANNING_CLEARANCE_M;
                Instrument::Tracker(t)
            }
        }
    }
}

/// The camera's plate observations as views.
fn views(observed: Vec<PlateObservation>) -> Vec<View> {
    observed.iter().map(PlateObservation::view).collect()
}

//! `[camera]` and `[tracker]`: the measurement system (bare points, the stereo camera or the
//! laser tracker), and the working distance automatic placement puts the targets at.

use serde::Serialize;

use super::error::ScenarioError;
use super::keys::Keys;
use super::raw::{CameraModel, RawCamera, RawScenario, RawTracker};
use crate::check::{self, given, show};
use crate::experiment::plan::Observer;
use crate::measure::camera::{Intrinsics, StereoRig};
use crate::measure::instrument::Instrument;
use crate::measure::observe::{MeasurementSystem, ObservationModel, Visibility};
use crate::measure::paper;
use crate::measure::plate::PlateModel;
use crate::measure::render::RenderSettings;
use crate::measure::tracker::Tracker;

/// How the calibration points are measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum Measurement {
    /// The true (physical) points plus Gaussian noise per coordinate, metres.
    Points { noise_m: f64 },
    /// A simulated instrument: the stereo camera or the laser tracker.
    Instrument(Instrument),
}

impl Measurement {
    /// The observer that measures with this measurement's noise, drawn from `rng`.
    pub fn observer<'a>(&'a self, rng: &'a mut crate::truth::random::Rng) -> Observer<'a> {
        match self {
            Measurement::Points { noise_m } => Observer::Points {
                noise_m: *noise_m,
                rng: Some(rng),
            },
            Measurement::Instrument(instrument) => Observer::Instrument { instrument, rng },
        }
    }
}

/// `[camera]` or `[tracker]` (not both): the measurement, and the working distance at which
/// automatic placement puts the targets (`None` for bare points).
pub(super) fn validate_measurement(
    keys: &Keys,
    raw: &RawScenario,
) -> Result<(Measurement, Option<f64>), ScenarioError> {
    match (&raw.camera, &raw.tracker) {
        (Some(_), Some(_)) => Err(keys.error(
            "tracker",
            "a scenario has one measurement system: give [camera] or [tracker], not both".into(),
        )),
        (None, Some(t)) => {
            let (tracker, distance_m) = validate_tracker(keys, t)?;
            Ok((
                Measurement::Instrument(Instrument::Tracker(tracker)),
                Some(distance_m),
            ))
        }
        (camera, None) => {
            let default = RawCamera::default();
            let c = camera.as_ref().unwrap_or(&default);
            let m = validate_camera(keys, c)?;
            let distance = match m {
                Measurement::Points { .. } => None,
                Measurement::Instrument(_) => Some(c.distance_mm * 1e-3),
            };
            Ok((m, distance))
        }
    }
}

/// `[tracker]`: the station's noise, range and reflectors, and its working distance (m).
pub(super) fn validate_tracker(
    keys: &Keys,
    t: &RawTracker,
) -> Result<(Tracker, f64), ScenarioError> {
    let max_mm = check::MAX_LENGTH_M * 1e3;
    // 0 (none), or from a nanometre (a nanoradian, a thousandth of a ppm): the covariances
    // then stay within what the refinement accepts.
    let range_noise_um = keys.noise("tracker.range_noise_um", t.range_noise_um, 1e-3, 1e5)?;
    let ppm = keys.noise("tracker.range_noise_ppm", t.range_noise_ppm, 1e-3, 1e4)?;
    let angle_urad = keys.noise("tracker.angle_noise_urad", t.angle_noise_urad, 1e-3, 1e5)?;
    let zero = match (range_noise_um + ppm == 0.0, angle_urad == 0.0) {
        (true, false) => Some("tracker.range_noise_um"),
        (false, true) => Some("tracker.angle_noise_urad"),
        _ => None,
    };
    if let Some(key) = zero {
        return Err(keys.error(
            key,
            "is 0 while the other noise is not: give both the range and the angle noise, or neither (with one of them 0 the points' covariances are singular)".into(),
        ));
    }
    let [lo, hi] = t.range_mm;
    for v in [lo, hi] {
        keys.bounded("tracker.range_mm", v, 0.0, max_mm)?;
    }
    if lo >= hi {
        return Err(keys.error(
            "tracker.range_mm",
            format!(
                "must be [SHORTEST, LONGEST] with SHORTEST < LONGEST (got [{}, {}])",
                given(lo),
                given(hi)
            ),
        ));
    }
    let distance_mm = keys.positive("tracker.distance_mm", t.distance_mm)?;
    if !(distance_mm >= lo && distance_mm <= hi) {
        return Err(keys.error(
            "tracker.distance_mm",
            format!(
                "{} is outside the tracker's range [{}, {}] mm",
                show(distance_mm),
                show(lo),
                show(hi)
            ),
        ));
    }
    let angle = t.acceptance_deg;
    if !(angle > 0.0 && angle < 90.0) {
        return Err(keys.error(
            "tracker.acceptance_deg",
            format!("must be in (0, 90) (got {})", given(angle)),
        ));
    }
    let diameter = keys.positive("tracker.reflector_diameter_mm", t.reflector_diameter_mm)?;
    keys.bounded("tracker.reflector_diameter_mm", diameter, 0.1, 1000.0)?;
    let tracker = Tracker {
        range_noise_m: range_noise_um * 1e-6,
        range_noise_per_m: ppm * 1e-6,
        angle_noise_rad: angle_urad * 1e-6,
        min_range_m: lo * 1e-3,
        max_range_m: hi * 1e-3,
        acceptance_rad: angle.to_radians(),
        reflector_radius_m: diameter * 0.5e-3,
        clearance_m: 0.0,
    };
    tracker.validate().map_err(|m| keys.error("tracker", m))?;
    Ok((tracker, distance_mm * 1e-3))
}

/// `[camera]`: every key is checked, whichever model uses it, so that a bad value never waits
/// silently for the day the model changes; then the model.
pub(super) fn validate_camera(keys: &Keys, c: &RawCamera) -> Result<Measurement, ScenarioError> {
    let point_noise_m = keys.noise(
        "camera.point_noise_mm",
        c.point_noise_mm,
        check::MIN_POINT_NOISE_M * 1e3,
        check::MAX_POINT_NOISE_M * 1e3,
    )? * 1e-3;
    keys.noise(
        "camera.noise_px",
        c.noise_px,
        check::MIN_IMAGE_NOISE_PX,
        check::MAX_IMAGE_NOISE_PX,
    )?;
    check_camera_sizes(keys, c)?;
    let model = c.model.known(|other| {
        keys.error(
            "camera.model",
            format!("unknown model '{other}' (gaussian, render or points)"),
        )
    })?;
    match model {
        CameraModel::Points => Ok(Measurement::Points {
            noise_m: point_noise_m,
        }),
        CameraModel::Gaussian | CameraModel::Render => camera_measurement(keys, c, model),
    }
}

/// The camera's lengths, image size and plate grid, each within what the rig can represent.
pub(super) fn check_camera_sizes(keys: &Keys, c: &RawCamera) -> Result<(), ScenarioError> {
    let max_mm = check::MAX_LENGTH_M * 1e3;
    // (key, value, smallest sane value): a camera pair a hair apart cannot triangulate.
    for (key, v, min) in [
        ("camera.focal_mm", c.focal_mm, 0.1),
        ("camera.pixel_um", c.pixel_um, 0.01),
        ("camera.baseline_mm", c.baseline_mm, 1.0),
        ("camera.distance_mm", c.distance_mm, 1.0),
        ("camera.plate.pitch_mm", c.plate.pitch_mm, 0.01),
        (
            "camera.plate.disk_diameter_mm",
            c.plate.disk_diameter_mm,
            0.01,
        ),
    ] {
        keys.positive(key, v)?;
        keys.bounded(key, v, min, max_mm)?;
    }
    for (i, px) in c.image_px.iter().enumerate() {
        if !(2..=100_000).contains(px) {
            return Err(keys.error(
                "camera.image_px",
                format!("image size {i} must be from 2 to 100000 pixels (got {px})"),
            ));
        }
    }
    for (key, n) in [
        ("camera.plate.rows", c.plate.rows),
        ("camera.plate.cols", c.plate.cols),
    ] {
        if !(1..=check::MAX_PLATE_GRID).contains(&n) {
            return Err(keys.error(
                key,
                format!("must be from 1 to {} (got {n})", check::MAX_PLATE_GRID),
            ));
        }
    }
    Ok(())
}

/// The stereo camera of `[camera]` (model `gaussian` or `render`).
pub(super) fn camera_measurement(
    keys: &Keys,
    c: &RawCamera,
    model: CameraModel,
) -> Result<Measurement, ScenarioError> {
    let intrinsics = Intrinsics {
        focal_mm: keys.positive("camera.focal_mm", c.focal_mm)?,
        pixel_um: keys.positive("camera.pixel_um", c.pixel_um)?,
        principal_px: paper::centred_principal_point_px(c.image_px),
        size_px: c.image_px,
    };
    intrinsics
        .validate()
        .map_err(|m| keys.error("camera.image_px", m.to_string()))?;
    let distance_m = keys.positive("camera.distance_mm", c.distance_mm)? * 1e-3;
    let rig = StereoRig::converging(
        keys.positive("camera.baseline_mm", c.baseline_mm)? * 1e-3,
        distance_m,
        intrinsics,
    );
    let model = if model == CameraModel::Gaussian {
        ObservationModel::Gaussian {
            sigma_px: keys.non_negative("camera.noise_px", c.noise_px)?,
        }
    } else {
        ObservationModel::Render(RenderSettings::default())
    };
    let (plate, visibility) = plate_and_visibility(keys, c)?;
    Ok(Measurement::Instrument(Instrument::Camera(Box::new(
        MeasurementSystem {
            rig,
            plate,
            model,
            visibility,
            eccentricity_correction: c.eccentricity_correction,
            covariance_sigma_px: None,
        },
    ))))
}

/// The plate of `[camera.plate]` and what counts as a seen disk and plate.
pub(super) fn plate_and_visibility(
    keys: &Keys,
    c: &RawCamera,
) -> Result<(PlateModel, Visibility), ScenarioError> {
    let angle = c.max_angle_deg;
    if !(angle > 0.0 && angle < 90.0) {
        return Err(keys.error(
            "camera.max_angle_deg",
            format!("must be in (0, 90) (got {})", given(angle)),
        ));
    }
    if c.min_disks < 3 {
        return Err(keys.error(
            "camera.min_disks",
            format!("must be at least 3 (got {})", c.min_disks),
        ));
    }
    let plate = PlateModel::grid(
        c.plate.rows,
        c.plate.cols,
        keys.positive("camera.plate.pitch_mm", c.plate.pitch_mm)? * 1e-3,
        keys.positive("camera.plate.disk_diameter_mm", c.plate.disk_diameter_mm)? * 1e-3,
    );
    plate
        .validate()
        .map_err(|m| keys.error("camera.plate", m.to_string()))?;
    if c.min_disks > plate.disks.len() {
        return Err(keys.error(
            "camera.min_disks",
            format!("is more than the plate's {} disks", plate.disks.len()),
        ));
    }
    let visibility = Visibility {
        max_angle_rad: angle.to_radians(),
        margin_px: paper::IMAGE_MARGIN_PX,
        min_disks: c.min_disks,
    };
    Ok((plate, visibility))
}

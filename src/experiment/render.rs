//! What the camera sees in one trial of a scenario (`rig render`): the trial's true robot posed
//! at every command of the plan as the run poses it (physics included), observed by the
//! scenario's camera with the run's own noise stream in the run's order, so that every disk's
//! fate is the one the run met; and each camera's picture of it ([`crate::measure::picture`]).

use nalgebra::Isometry3;

use crate::experiment::plan::Command;
use crate::experiment::runner::{TrialError, trial_poses};
use crate::experiment::scenario::{Measurement, Scenario};
use crate::experiment::seeds::measurement_noise;
use crate::measure::instrument::Instrument;
use crate::measure::observe::{MeasurementSystem, PlateObservation};
use crate::measure::picture::{Picture, picture};
use crate::measure::render::RenderSettings;
use crate::measure::scene::Scene;
use crate::model::robot::Robot;

/// Why a trial cannot be rendered.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "rig render draws what the stereo camera sees, and this scenario measures with {0}: give it a [camera] with model gaussian or render"
    )]
    NoCamera(&'static str),
    #[error("trial {trial} does not exist: the scenario has {trials} (0 to {})", .trials - 1)]
    NoTrial { trial: usize, trials: usize },
    #[error(
        "camera.image_px: {0} × {1} pixels is more than rig render draws ({MAX_PIXELS} pixels per image, e.g. 4096 × 4096)"
    )]
    TooLarge(u32, u32),
    #[error(transparent)]
    Trial(#[from] TrialError),
}

/// Most pixels in one rendered image (a 4096 × 4096 image: 16.8 million rays and 50 MB).
pub const MAX_PIXELS: u64 = 4096 * 4096;

/// One command as the camera saw it.
pub struct Frame {
    /// Its index in the plan's commands.
    pub index: usize,
    pub command: Command,
    /// Every link's pose in the measurement frame.
    pub world_from_link: Vec<Isometry3<f64>>,
    /// The plates, in the order of the scenario's ends.
    pub observed: Vec<PlateObservation>,
}

/// A trial's commands as the camera saw them.
pub struct Rendering<'a> {
    pub scenario: &'a Scenario,
    pub system: &'a MeasurementSystem,
    pub truth: Robot,
    pub frames: Vec<Frame>,
}

/// Poses and observes trial `trial` of `s` at every command of `cmds`.
pub fn observe_trial<'a>(
    s: &'a Scenario,
    trial: usize,
    cmds: &[Command],
) -> Result<Rendering<'a>, RenderError> {
    let system = match &s.measurement {
        Measurement::Instrument(Instrument::Camera(system)) => system.as_ref(),
        Measurement::Instrument(Instrument::Tracker(_)) => {
            return Err(RenderError::NoCamera("the laser tracker"));
        }
        Measurement::Points { .. } => return Err(RenderError::NoCamera("bare points")),
    };
    let [w, h] = system.rig.left.intrinsics.size_px;
    if u64::from(w) * u64::from(h) > MAX_PIXELS {
        return Err(RenderError::TooLarge(w, h));
    }
    if trial >= s.trials {
        return Err(RenderError::NoTrial {
            trial,
            trials: s.trials,
        });
    }
    let (truth, poses) = trial_poses(s, trial, cmds)?;
    let mut noise = measurement_noise(s, trial);
    let frames = cmds
        .iter()
        .zip(poses)
        .enumerate()
        .map(|(index, (c, world_from_link))| {
            let observed = system.observe(&truth, &world_from_link, &s.ends, &mut noise);
            Frame {
                index,
                command: c.clone(),
                world_from_link,
                observed,
            }
        })
        .collect();
    Ok(Rendering {
        scenario: s,
        system,
        truth,
        frames,
    })
}

impl Rendering<'_> {
    /// Both cameras' pictures of frame `frame`.
    pub fn pictures(&self, frame: &Frame) -> [Picture; 2] {
        let scene = Scene::new(&self.truth, &frame.world_from_link);
        let plates: Vec<Isometry3<f64>> = (self.scenario.ends.iter())
            .map(|&e| frame.world_from_link[e])
            .collect();
        let settings = RenderSettings::default();
        let draw = |cam| picture(cam, &scene, &plates, &self.system.plate, &settings);
        let (left, right) = rayon::join(
            || draw(&self.system.rig.left),
            || draw(&self.system.rig.right),
        );
        [left, right]
    }
}

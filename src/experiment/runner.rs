//! Running a scenario: for every sweep point and trial, the truth, the physics, the measurement,
//! the identification with every method, and the scores against ground truth.
//!
//! Trials run in parallel (rayon) and are collected in order, and every random draw comes from a
//! stream fixed by the scenario's seed and the trial number, so results are identical whatever
//! the thread count. The image noise of trial `t` is the same at every sweep point (common
//! random numbers), so a sweep's curves are smooth. Physics runs are cached by their inputs (the
//! true robot, the non-geometric parameters and the motion): trials and sweep points that only
//! change the measurement reuse them.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use nalgebra::Isometry3;
use rayon::prelude::*;

use crate::experiment::scenario::{Measurement, Method, Scenario, ScenarioSet};
use crate::measure::measurement::{
    Group, MeasurementSet, PointMeasurement, Sample, point_measurements,
};
use crate::measure::observe::EndViews;
use crate::model::cpc::CpcModel;
use crate::model::robot::Robot;
use crate::physics::{PhysicalRobot, SimSettings};
use crate::score::{PointScore, TruthScore, against_test_points, against_truth};
use crate::truth::perturb::perturb;
use crate::truth::random::{self, uniform};

/// Stream numbers of the runner's random draws (see [`crate::truth::random`]).
pub mod stream {
    pub const IMAGE_NOISE: u64 = 4;
}

/// How to run.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunOptions {
    /// Worker threads (`None`: one per core).
    pub threads: Option<usize>,
    /// Show a progress bar on stderr (hidden anyway when stderr is not a terminal).
    pub progress: bool,
}

/// Why a scenario could not run.
#[derive(Debug, Clone, thiserror::Error)]
pub enum RunError {
    #[error("{file}: scenario '{scenario}', trial {trial}: {message}")]
    Trial {
        file: String,
        scenario: String,
        trial: usize,
        message: String,
    },
    #[error("cannot start {0} worker threads")]
    Threads(String),
}

/// What one method gave in one trial.
#[derive(Debug, Clone)]
pub struct MethodOutcome {
    pub method: Method,
    /// The identified model and its scores, or why identification failed.
    pub result: Result<MethodScore, String>,
}

/// An identified model with its scores.
#[derive(Debug, Clone)]
pub struct MethodScore {
    pub model: CpcModel,
    /// Against the true geometric points at the test configurations.
    pub truth: TruthScore,
    /// Against the measured test points.
    pub test: Option<PointScore>,
    /// The refinement's report (refined method only).
    pub refine: Option<crate::identify::refine::RefineReport>,
}

/// One trial of one sweep point.
#[derive(Debug, Clone)]
pub struct TrialOutcome {
    pub point: usize,
    pub trial: usize,
    /// The true robot (in its own root frame) and where its root stands.
    pub truth: Robot,
    pub world_from_root: Isometry3<f64>,
    pub data: MeasurementSet,
    /// Plate (end) views measured, out of those commanded.
    pub views_measured: usize,
    pub views_commanded: usize,
    /// Per end: views measured and lost.
    pub views: Vec<EndViews>,
    /// The Cramér–Rao bound on the RMS held-out position error of this trial's plan and
    /// measurements, metres (when the measurements carry covariances).
    pub bound_rms_m: Option<f64>,
    pub methods: Vec<MethodOutcome>,
}

/// All trials of a scenario set, ordered by sweep point then trial.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub trials: Vec<TrialOutcome>,
}

/// One commanded configuration of the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Command {
    pub group: Group,
    pub id: u64,
    pub q: Vec<f64>,
}

/// The commanded configurations of a scenario's plan, in the order the robot visits them:
/// every joint's calibration sweep, base first, then the test configurations.
pub fn commands(s: &Scenario) -> Vec<Command> {
    let robot = &s.robot;
    let plan = &s.plan;
    let mut rng = random::rng(s.seed, random::stream::CONFIGURATIONS);
    let mut out = Vec::new();
    let m_count = plan.samples_per_joint;
    for k in 0..robot.dof() {
        let (lo, hi) = plan.ranges[k];
        for i in 0..m_count {
            let mut q = plan.home.clone();
            if plan.move_earlier_joints {
                for (a, value) in q.iter_mut().enumerate() {
                    if robot.is_movable_ancestor(a, k) {
                        *value = uniform(&mut rng, plan.ranges[a].0, plan.ranges[a].1);
                    }
                }
            }
            q[k] = lo + (hi - lo) * i as f64 / (m_count - 1) as f64;
            out.push(Command {
                group: Group::Joint(k),
                id: i as u64,
                q,
            });
        }
    }
    for i in 0..plan.test_configurations {
        let q = plan
            .test_ranges
            .iter()
            .map(|&(lo, hi)| uniform(&mut rng, lo, hi))
            .collect();
        out.push(Command {
            group: Group::Test,
            id: i as u64,
            q,
        });
    }
    out
}

/// A seed for trial `trial` derived from the scenario seed (splitmix64).
pub fn trial_seed(seed: u64, trial: usize) -> u64 {
    let mut z = seed ^ (trial as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

type Poses = Vec<Vec<Isometry3<f64>>>;
type Cache = Mutex<HashMap<String, Arc<OnceLock<Result<Arc<Poses>, String>>>>>;

/// Every link's pose (root frame) at every command: from physics, or pure kinematics.
fn physical_poses(
    s: &Scenario,
    truth: &Robot,
    truth_seed: u64,
    cmds: &[Command],
    cache: &Cache,
) -> Result<Arc<Poses>, String> {
    let Some(params) = &s.physics else {
        return Ok(Arc::new(
            cmds.iter().map(|c| truth.root_from_links(&c.q)).collect(),
        ));
    };
    let key = format!(
        "{}|{}|{}|{}|{}",
        s.robot_path.display(),
        truth_seed,
        serde_json::to_string(&s.truth).unwrap_or_default(),
        serde_json::to_string(params).unwrap_or_default(),
        serde_json::to_string(&s.plan).unwrap_or_default()
    );
    let cell = {
        let mut map = cache.lock().expect("physics cache");
        map.entry(key).or_default().clone()
    };
    // Physics errors name the section and the robot they come from.
    let context = |e: crate::physics::PhysicsError| {
        format!(
            "[nongeometric] physics of the true {}: {e}",
            s.robot_path.display()
        )
    };
    cell.get_or_init(|| {
        let mut phys =
            PhysicalRobot::new(truth, params, SimSettings::default()).map_err(context)?;
        let mut poses = Vec::with_capacity(cmds.len());
        for c in cmds {
            poses.push(phys.move_to(&c.q).map_err(context)?.root_from_link);
        }
        Ok(Arc::new(poses))
    })
    .clone()
}

fn run_trial(
    s: &Scenario,
    point: usize,
    trial: usize,
    cmds: &[Command],
    cache: &Cache,
) -> Result<TrialOutcome, String> {
    let nominal = &s.robot;
    let ends = nominal.leaf_links();
    let truth_seed = if s.truth_per_trial {
        trial_seed(s.seed, trial)
    } else {
        s.seed
    };
    let truth = perturb(nominal, &s.truth, truth_seed);
    let poses = physical_poses(s, &truth, truth_seed, cmds, cache)?;
    let world_from_root = s.measurement.world_from_root(nominal, &ends);
    let mut noise = random::rng(trial_seed(s.seed, trial), stream::IMAGE_NOISE);
    let mut samples = Vec::with_capacity(cmds.len());
    let mut views_measured = 0;
    let mut views = EndViews::for_ends(nominal, &ends, cmds.len());
    for (c, root_from_link) in cmds.iter().zip(poses.iter()) {
        let world: Vec<Isometry3<f64>> =
            root_from_link.iter().map(|p| world_from_root * p).collect();
        let points: Vec<PointMeasurement> = match &s.measurement {
            Measurement::Points { noise_m } => {
                point_measurements(&ends, &world, *noise_m, Some(&mut noise))
            }
            Measurement::Camera { system, .. } => {
                let observed = system.observe(&truth, &world, &ends, &mut noise);
                EndViews::count_losses(&mut views, &observed);
                observed.iter().filter_map(|o| o.to_point()).collect()
            }
        };
        EndViews::count_measured(&mut views, &ends, &points);
        views_measured += points.len();
        if !points.is_empty() {
            samples.push(Sample {
                group: c.group,
                id: c.id,
                q: c.q.clone(),
                points,
            });
        }
    }
    let data = MeasurementSet { samples };
    let truth_model =
        CpcModel::from_robot(&truth, &world_from_root, &ends).map_err(|e| e.to_string())?;
    let test_configs: Vec<Vec<f64>> = cmds
        .iter()
        .filter(|c| c.group == Group::Test)
        .map(|c| c.q.clone())
        .collect();
    for v in &mut views {
        v.lost
            .sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
    }
    // An end the camera never measured is the true cause of any failure: say so, rather than
    // what the identifier makes of the hole.
    let unseen: Vec<String> = views
        .iter()
        .filter(|v| v.measured == 0)
        .map(EndViews::describe)
        .collect();
    let methods = s
        .methods
        .iter()
        .map(|&method| {
            let identified = if unseen.is_empty() {
                method
                    .identify_with_report(nominal, &data)
                    .map_err(|e| e.to_string())
            } else {
                Err(unseen.join("; "))
            };
            MethodOutcome {
                method,
                result: identified.map(|(id, refine)| MethodScore {
                    truth: against_truth(&id.model, &truth_model, &test_configs),
                    test: against_test_points(&id.model, nominal, &data),
                    model: id.model,
                    refine,
                }),
            }
        })
        .collect();
    let bound_rms_m =
        crate::identify::refine::bound_rms(&truth_model, nominal, &data, &test_configs);
    Ok(TrialOutcome {
        point,
        trial,
        bound_rms_m,
        truth,
        world_from_root,
        data,
        views_measured,
        views_commanded: cmds.len() * ends.len(),
        views,
        methods,
    })
}

/// Runs every sweep point and trial of `set`.
pub fn run(set: &ScenarioSet, options: RunOptions) -> Result<RunResult, RunError> {
    let jobs: Vec<(usize, usize)> = set
        .points
        .iter()
        .enumerate()
        .flat_map(|(p, s)| (0..s.trials).map(move |t| (p, t)))
        .collect();
    let cmds: Vec<Vec<Command>> = set.points.iter().map(commands).collect();
    let cache: Cache = Mutex::new(HashMap::new());
    let bar = if options.progress {
        let bar = indicatif::ProgressBar::new(jobs.len() as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg} [{bar:40}] {pos}/{len} trials, {elapsed} elapsed, ETA {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar.set_message(set.name.clone());
        bar
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = options.threads {
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| RunError::Threads(e.to_string()))?;
    // A trial that cannot run (the physics fails) ends the run: the trials not yet started are
    // skipped rather than each spending its own time on the same failure.
    let failed = std::sync::atomic::AtomicBool::new(false);
    let results: Vec<Option<Result<TrialOutcome, RunError>>> = pool.install(|| {
        jobs.par_iter()
            .map(|&(p, t)| {
                if failed.load(std::sync::atomic::Ordering::Relaxed) {
                    return None;
                }
                let s = &set.points[p];
                let r = run_trial(s, p, t, &cmds[p], &cache).map_err(|message| RunError::Trial {
                    file: set.source.display().to_string(),
                    scenario: match &set.sweep {
                        Some((key, values)) => {
                            format!("{} ({key} = {})", set.name, crate::check::show(values[p]))
                        }
                        None => set.name.clone(),
                    },
                    trial: t,
                    message,
                });
                if r.is_err() {
                    failed.store(true, std::sync::atomic::Ordering::Relaxed);
                }
                bar.inc(1);
                Some(r)
            })
            .collect()
    });
    bar.finish_and_clear();
    if let Some(e) = results.iter().flatten().find_map(|r| r.as_ref().err()) {
        return Err(e.clone());
    }
    let trials = results
        .into_iter()
        .flatten()
        .collect::<Result<Vec<_>, _>>()?;
    Ok(RunResult { trials })
}

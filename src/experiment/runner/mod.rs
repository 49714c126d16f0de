//! Running a scenario: for every sweep point and trial, the truth, the physics, the measurement,
//! the identification with every method, and the scores against ground truth; with an
//! `[accuracy]` table, ISO 9283's test of the nominal model and of every method's on the true
//! robot ([`accuracy`]).
//!
//! Trials run in parallel (rayon) and are collected in order, and every random draw comes from a
//! stream fixed by the scenario's seed and the trial number, so results are identical whatever
//! the thread count, and a shard ([`RunOptions::shard`]) gives its trials exactly as the whole
//! run does. The image noise of trial `t` is the same at every sweep point (common
//! random numbers), so a sweep's curves are smooth. Physics runs are cached by their inputs (the
//! true robot, the non-geometric parameters and the motion): trials and sweep points that only
//! change the measurement reuse them.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock, PoisonError};

use nalgebra::Isometry3;
use rayon::prelude::*;

use crate::experiment::plan::{self, Command};
use crate::experiment::scenario::{Method, MethodSpec, Scenario, ScenarioSet};
use crate::experiment::seeds::{PhysicsKey, measurement_noise, truth_seed};
use crate::experiment::shard::{Shard, ShardError};
use crate::identify::IdentifyError;
use crate::identify::identifier::IdentifierError;
use crate::measure::measurement::MeasurementSet;
use crate::measure::view::EndViews;
use crate::model::cpc::{CpcError, CpcModel};
use crate::model::robot::{ApproachSide, Robot};
use crate::physics::{PhysicalRobot, PhysicsError, SimSettings};
use crate::score::accuracy::AccuracyScore;
use crate::score::{
    PointScore, QuantityScore, TruthScore, against_true_nongeometric, against_truth,
    identification_against_test_points,
};
use crate::truth::perturb::perturb;

pub mod accuracy;
use accuracy::Controller;

/// How to run.
#[derive(Clone, Copy)]
pub struct RunOptions<'p> {
    /// Worker threads (`None`: one per core).
    pub threads: Option<usize>,
    /// What is told of the trials' progress while they run.
    pub progress: &'p dyn Progress,
    /// Run only this shard's trials ([`Shard::jobs`]); `None`: every trial.
    pub shard: Option<Shard>,
}

impl Default for RunOptions<'_> {
    /// One worker per core, no progress shown, every trial.
    fn default() -> Self {
        RunOptions {
            threads: None,
            progress: &NoProgress,
            shard: None,
        }
    }
}

/// An observer of a run's progress: the runner calls it, the caller shows it (the `rig` binary
/// as a bar or log lines). It is called from the worker threads.
pub trait Progress: Sync {
    /// The run `label` (the scenario's name, with the shard it runs) starts its `total` trials.
    fn start(&self, label: &str, total: usize);
    /// One more trial is done.
    fn advance(&self);
    /// The run's trials are done (or it ended at a trial that could not run).
    fn finish(&self);
}

/// A run that shows nothing of its progress.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn start(&self, _label: &str, _total: usize) {}
    fn advance(&self) {}
    fn finish(&self) {}
}

/// Why a scenario could not run.
#[derive(Debug, Clone, thiserror::Error)]
pub enum RunError {
    #[error("{file}: scenario '{scenario}', trial {trial}: {error}")]
    Trial {
        file: String,
        /// The scenario's name, with the sweep value of the failing point.
        scenario: String,
        trial: usize,
        #[source]
        error: Box<TrialError>,
    },
    #[error("cannot start {0} worker threads")]
    Threads(String),
    #[error("{file}: {error}")]
    Shard {
        file: String,
        #[source]
        error: ShardError,
    },
}

/// Why one trial could not run (which ends the run).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrialError {
    /// The physics of the true robot failed; `robot` is the path of the nominal URDF.
    #[error("[nongeometric] physics of the true {robot}: {source}")]
    Physics {
        robot: String,
        #[source]
        source: PhysicsError,
    },
    /// The true robot has no CPC model in the measurement frame.
    #[error(transparent)]
    Cpc(#[from] CpcError),
}

/// Why one method identified nothing in one trial.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MethodError {
    /// Some ends were never measured (one description per end, see [`EndViews::describe`]):
    /// the true cause of any failure, said rather than what the identifier makes of the hole.
    #[error("{}", .0.join("; "))]
    Unseen(Vec<String>),
    #[error(transparent)]
    Identify(#[from] IdentifyError),
    /// Any other identifier's reason (an external command's, say).
    #[error("{0}")]
    Failed(String),
    /// A joint's group had too few samples because the instrument lost its views: the
    /// identifier's complaint, with the cause.
    #[error("{source}, because views were lost in that group: {lost}")]
    Starved {
        source: IdentifyError,
        /// `18 outside the image, 2 too oblique`.
        lost: String,
    },
}

impl MethodError {
    /// The error, with the views lost in the group it names when it is a group without enough
    /// samples and the trial lost views there (`lost`, by group and cause).
    fn with_lost_views(self, lost: &[crate::experiment::plan::LostViews]) -> MethodError {
        let MethodError::Identify(source) = self else {
            return self;
        };
        let (IdentifyError::MissingGroup { joint, .. }
        | IdentifyError::TooFewSamples { joint, .. }) = &source
        else {
            return MethodError::Identify(source);
        };
        let causes: Vec<String> = (lost.iter())
            .filter(|l| l.group == *joint)
            .map(|l| format!("{} {}", l.views, l.cause))
            .collect();
        if causes.is_empty() {
            return MethodError::Identify(source);
        }
        MethodError::Starved {
            source,
            lost: causes.join(", "),
        }
    }
}

/// `e` with the ends it asks to move said as the scenario's `[[targets]]` entries
/// (`targets[0]`), when the scenario gives them.
fn naming_targets(s: &Scenario, e: MethodError) -> MethodError {
    let MethodError::Identify(e) = e else {
        return e;
    };
    if !s.ends_are_targets {
        return MethodError::Identify(e);
    }
    MethodError::Identify(e.naming_targets(|end| {
        (s.ends.iter())
            .position(|&l| s.robot.link(l).name == end)
            .map(|i| format!("targets[{i}]"))
    }))
}

impl From<IdentifierError> for MethodError {
    fn from(e: IdentifierError) -> Self {
        match e {
            IdentifierError::Identify(e) => MethodError::Identify(e),
            IdentifierError::Failed(why) => MethodError::Failed(why),
        }
    }
}

/// What one method gave in one trial.
#[derive(Debug, Clone)]
pub struct MethodOutcome {
    pub method: MethodSpec,
    /// The identified model and its scores, or why identification failed.
    pub result: Result<MethodScore, MethodError>,
    /// What the identification cost (`None`: it did not run, the ends being unseen). The
    /// scores, which do not depend on it, are not timed.
    pub timing: Option<crate::clock::Timing>,
    /// The output of the command it ran, for a method with `keep_output`.
    pub output: Option<crate::experiment::external::CommandOutput>,
}

/// An identified model with its scores.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MethodScore {
    pub model: CpcModel,
    /// Against the true geometric points at the test configurations.
    pub truth: TruthScore,
    /// Against the measured test points.
    pub test: Option<PointScore>,
    /// The refinement's report (refined and compensated methods).
    pub refine: Option<crate::identify::refine::RefineReport>,
    /// The compensated method's stiffness and backlash against the truth (else empty).
    pub nongeometric: Vec<QuantityScore>,
    /// The accuracy test with this model's commands, when the scenario has one: its figures,
    /// or why it could not run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accuracy: Option<Result<AccuracyScore, String>>,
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
    /// The plate views lost, by group and cause.
    pub lost_by_group: Vec<plan::LostViews>,
    /// The Cramér–Rao bound on the RMS held-out position error of this trial's plan and
    /// measurements, metres (when the measurements carry covariances).
    pub bound_rms_m: Option<f64>,
    /// The same for the compensated method's extended model (when the scenario runs it).
    pub bound_compensated_rms_m: Option<f64>,
    pub methods: Vec<MethodOutcome>,
    /// The accuracy test with the nominal model's commands (before calibration), when the
    /// scenario has one: its figures, or why it could not run.
    pub accuracy_nominal: Option<Result<AccuracyScore, String>>,
}

/// All trials of a scenario set, ordered by sweep point then trial.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub trials: Vec<TrialOutcome>,
}

/// The commanded configurations of a scenario's plan ([`plan::commands`] with the scenario's
/// robot, plan and seed).
pub fn commands(s: &Scenario) -> Vec<Command> {
    plan::commands(&s.robot, &s.plan, s.seed)
}

/// What the robot did at every command: every link's pose (root frame), and, from physics,
/// the side of every joint's final move into the command.
#[derive(Debug)]
struct Poses {
    root_from_links: Vec<Vec<Isometry3<f64>>>,
    approach: Option<Vec<Vec<ApproachSide>>>,
}
type Cache = Mutex<HashMap<PhysicsKey, Arc<OnceLock<Result<Arc<Poses>, TrialError>>>>>;

/// Every link's pose (root frame) at every command, with the approach sides: from
/// physics, or pure kinematics (approach not recorded).
fn physical_poses(
    s: &Scenario,
    truth: &Robot,
    trial: usize,
    cmds: &[Command],
    cache: &Cache,
) -> Result<Arc<Poses>, TrialError> {
    let (Some(params), Some(key)) = (&s.physics, PhysicsKey::of(s, trial)) else {
        return Ok(Arc::new(Poses {
            root_from_links: cmds.iter().map(|c| truth.root_from_links(&c.q)).collect(),
            approach: None,
        }));
    };
    let cell = {
        // A worker that panicked holding the lock left the map whole (an entry is a cell that
        // is filled once or not at all): go on with it.
        let mut map = cache.lock().unwrap_or_else(PoisonError::into_inner);
        map.entry(key).or_default().clone()
    };
    // Physics errors name the section and the robot they come from.
    let context = |source: PhysicsError| TrialError::Physics {
        robot: s.robot_path.display().to_string(),
        source,
    };
    cell.get_or_init(|| {
        physics_poses(truth, params, cmds)
            .map(Arc::new)
            .map_err(context)
    })
    .clone()
}

/// Every link's pose (root frame) and every joint's approach side at every command of `cmds`,
/// `truth` moved by the physics of `params` from its home, through each command's waypoints;
/// each block of one payload ([`plan::payload_blocks`]) a run of its own, the payload attached.
fn physics_poses(
    truth: &Robot,
    params: &crate::truth::nongeometric::NonGeometric,
    cmds: &[Command],
) -> Result<Poses, PhysicsError> {
    let mut poses = Vec::with_capacity(cmds.len());
    let mut approach = Vec::with_capacity(cmds.len());
    for block in plan::payload_blocks(cmds) {
        let loaded = match &cmds[block.start].payload {
            Some(p) => Some(
                (crate::model::payload::attach(truth, p))
                    .map_err(|e| PhysicsError::Payload(Box::new(e)))?
                    .0,
            ),
            None => None,
        };
        let robot = loaded.as_ref().unwrap_or(truth);
        let mut phys = PhysicalRobot::new(robot, params, SimSettings::default())?;
        for c in &cmds[block] {
            // The waypoints are passed through, not measured (the plan's approach, which the
            // cache key holds with the rest of the plan).
            for w in &c.waypoints {
                phys.move_to(w)?;
            }
            let mut root_from_link = phys.move_to(&c.q)?.root_from_link;
            // The payload's own link (the last) is not the truth's.
            root_from_link.truncate(truth.links().len());
            poses.push(root_from_link);
            approach.push(phys.approach().to_vec());
        }
    }
    Ok(Poses {
        root_from_links: poses,
        approach: Some(approach),
    })
}

/// Trial `trial`'s true robot (in its root frame): the scenario's robot perturbed from the
/// trial's truth seed.
pub fn true_robot(s: &Scenario, trial: usize) -> Robot {
    perturb(&s.robot, &s.truth, truth_seed(s, trial))
}

/// Every link's pose in the measurement frame, at every command.
pub type PosesInWorld = Vec<Vec<Isometry3<f64>>>;

/// Trial `trial` of `s` posed as its run poses it: the true robot, and every link's pose in the
/// measurement frame at every command of `cmds` (through the physics, when the scenario has it).
pub fn trial_poses(
    s: &Scenario,
    trial: usize,
    cmds: &[Command],
) -> Result<(Robot, PosesInWorld), TrialError> {
    let truth = true_robot(s, trial);
    let poses = physical_poses(s, &truth, trial, cmds, &Cache::default())?;
    let world_from_links = poses
        .root_from_links
        .iter()
        .map(|links| links.iter().map(|p| s.world_from_root * p).collect())
        .collect();
    Ok((truth, world_from_links))
}

fn run_trial(
    s: &Scenario,
    point: usize,
    trial: usize,
    cmds: &[Command],
    cache: &Cache,
) -> Result<TrialOutcome, TrialError> {
    let ends = &s.ends;
    let truth = true_robot(s, trial);
    let poses = physical_poses(s, &truth, trial, cmds, cache)?;
    let world_from_root = s.world_from_root;
    let mut noise = measurement_noise(s, trial);
    let observer = s.measurement.observer(&mut noise);
    let world_from_links = poses.root_from_links.iter().map(|root_from_link| {
        root_from_link
            .iter()
            .map(|p| world_from_root * p)
            .collect::<Vec<_>>()
    });
    let mut measured = plan::measure(&truth, ends, cmds, world_from_links, observer);
    if let Some(approach) = &poses.approach {
        plan::record_approach(&mut measured.data, cmds, approach);
    }
    measured.data.gravity_in_world = s.stated_gravity();
    let truth_model = CpcModel::from_robot(&truth, &world_from_root, ends)?;
    let test_configs = plan::test_configurations(cmds);
    let unseen = EndViews::unseen(&mut measured.views);
    let trial_truth = TrialTruth {
        trial,
        robot: &truth,
        model: &truth_model,
    };
    let methods = identify_all(
        s,
        &measured.data,
        unseen,
        &measured.lost_by_group,
        &trial_truth,
        &test_configs,
    );
    let accuracy_nominal = accuracy_of(s, &trial_truth, Controller::Nominal);
    let (bound_rms_m, bound_compensated_rms_m) =
        bounds(s, &truth_model, &measured.data, &test_configs);
    Ok(TrialOutcome {
        point,
        trial,
        bound_rms_m,
        bound_compensated_rms_m,
        truth,
        world_from_root,
        views_measured: measured.views_measured(),
        views_commanded: measured.views_commanded(),
        data: measured.data,
        views: measured.views,
        lost_by_group: measured.lost_by_group,
        methods,
        accuracy_nominal,
    })
}

/// The Cramér–Rao bounds on the RMS held-out position error of a trial of `s` that measured
/// `data` (the truth's model `truth_model`, the plan's test configurations `test_configs`),
/// metres: the plain one (when the measurements carry covariances), and the compensated
/// method's extended one where the scenario runs that method.
pub fn bounds(
    s: &Scenario,
    truth_model: &CpcModel,
    data: &MeasurementSet,
    test_configs: &[Vec<f64>],
) -> (Option<f64>, Option<f64>) {
    let plain = crate::identify::bound::bound_rms(truth_model, &s.robot, data, test_configs).ok();
    // The extended bound only where the compensated method runs (it costs a normal matrix).
    let compensated = (s.methods.iter().any(|m| *m == Method::Compensated))
        .then(|| {
            crate::identify::compensated::bound_rms(truth_model, &s.robot, data, test_configs).ok()
        })
        .flatten();
    (plain, compensated)
}

/// A trial's truth, as the scoring sees it.
struct TrialTruth<'a> {
    trial: usize,
    robot: &'a Robot,
    model: &'a CpcModel,
}

/// Identifies the scenario's robot from `data` with every method of the scenario, and scores
/// each model against the truth at `test_configs` (and, with `[accuracy]`, by the accuracy test
/// on the true robot). With ends never measured (`unseen`, their descriptions), every method
/// fails with that cause; a group starved of samples says which of its views were `lost`, and
/// why.
fn identify_all(
    s: &Scenario,
    data: &MeasurementSet,
    unseen: Vec<String>,
    lost: &[crate::experiment::plan::LostViews],
    truth: &TrialTruth<'_>,
    test_configs: &[Vec<f64>],
) -> Vec<MethodOutcome> {
    let nominal = &s.robot;
    let params =
        (s.physics.clone()).unwrap_or_else(crate::truth::nongeometric::NonGeometric::ideal);
    s.methods
        .iter()
        .map(|method| {
            let (identified, timing) = if unseen.is_empty() {
                // The output kept by this thread's previous command, if any, is not this one's.
                let _ = crate::experiment::external::take_kept_output();
                let (identified, timing) = crate::clock::timed(|| method.identify(nominal, data));
                let identified = identified
                    .map(|i| (i.identification, i.refine))
                    .map_err(|e| naming_targets(s, MethodError::from(e)).with_lost_views(lost));
                (identified, Some(timing))
            } else {
                (Err(MethodError::Unseen(unseen.clone())), None)
            };
            MethodOutcome {
                method: method.clone(),
                timing,
                output: crate::experiment::external::take_kept_output(),
                result: identified.map(|(id, refine)| {
                    let controller = match &id.compensation {
                        Some(compensation) => Controller::Compensated {
                            model: &id.model,
                            compensation,
                        },
                        None => Controller::Geometric(&id.model),
                    };
                    MethodScore {
                        truth: against_truth(&id.model, truth.model, test_configs),
                        test: identification_against_test_points(&id, nominal, data),
                        nongeometric: (id.compensation.as_ref())
                            .map(|c| against_true_nongeometric(c, truth.robot, &params))
                            .unwrap_or_default(),
                        accuracy: accuracy_of(s, truth, controller),
                        model: id.model,
                        refine,
                    }
                }),
            }
        })
        .collect()
}

/// The accuracy test of `s` (when it has one) on the trial's true robot, the commands given by
/// `controller`, or why it could not run.
fn accuracy_of(
    s: &Scenario,
    truth: &TrialTruth<'_>,
    controller: Controller<'_>,
) -> Option<Result<AccuracyScore, String>> {
    let test = s.accuracy.as_ref()?;
    Some(
        accuracy::accuracy_test(s, test, truth.robot, truth.trial, controller)
            .map_err(|e| e.to_string()),
    )
}

/// The scenario's name in an error about sweep point `p`: with the swept key and its value.
fn point_label(set: &ScenarioSet, p: usize) -> String {
    match &set.sweep {
        Some((key, values)) => {
            format!("{} ({key} = {})", set.name, crate::check::show(values[p]))
        }
        None => set.name.clone(),
    }
}

/// Runs every sweep point and trial of `set`, or those of `options.shard`.
pub fn run(set: &ScenarioSet, options: RunOptions<'_>) -> Result<RunResult, RunError> {
    let jobs: Vec<(usize, usize)> = match options.shard {
        None => (set.points.iter().enumerate())
            .flat_map(|(p, s)| (0..s.trials).map(move |t| (p, t)))
            .collect(),
        Some(shard) => shard.jobs(set).map_err(|error| RunError::Shard {
            file: set.source.display().to_string(),
            error,
        })?,
    };
    let cmds: Vec<Vec<Command>> = set.points.iter().map(commands).collect();
    let cache: Cache = Mutex::new(HashMap::new());
    let label = match options.shard {
        Some(shard) => format!("{} shard {shard}", set.name),
        None => set.name.clone(),
    };
    let progress = options.progress;
    progress.start(&label, jobs.len());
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
                let r = run_trial(s, p, t, &cmds[p], &cache).map_err(|error| RunError::Trial {
                    file: set.source.display().to_string(),
                    scenario: point_label(set, p),
                    trial: t,
                    error: Box::new(error),
                });
                if r.is_err() {
                    failed.store(true, std::sync::atomic::Ordering::Relaxed);
                }
                progress.advance();
                Some(r)
            })
            .collect()
    });
    progress.finish();
    if let Some(e) = results.iter().flatten().find_map(|r| r.as_ref().err()) {
        return Err(e.clone());
    }
    let trials = results
        .into_iter()
        .flatten()
        .collect::<Result<Vec<_>, _>>()?;
    Ok(RunResult { trials })
}

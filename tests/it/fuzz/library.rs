//! Library cases: each generates one mutated input (from its target, the suite's seed and its
//! index alone) and calls the library's entry points on it, with the checks that decide how it
//! ended. Run inside the worker process (see `super::worker`).
//!
//! * `urdf`: `rig::model::urdf::parse`; when accepted, the robot written back (`urdf::to_string`) and
//!   re-read, a small kinematic synthesis, its CSV written and re-read, the point method, the
//!   calibrated URDF written and re-read; for one case in eight also the physics
//!   (`PhysicalRobot::new` and one `move_to`).
//! * `csv`: `MeasurementSet::from_reader`; when accepted, every method through
//!   `identify::run`, the held-out score, the score against the true robot, and
//!   the calibrated URDF written and re-read.
//! * `scenario`: `rig::experiment::scenario::parse` (one case in seven with a mutated robot URDF); for one
//!   accepted case in eight a cheap run (`rig::experiment::runner::run` on a copy reduced to one trial, one
//!   sweep point, at most four samples per joint and three test configurations), its summary and
//!   its report written and re-read.

use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use rig::experiment::scenario::Method;
use rig::measure::measurement::MeasurementSet;
use rig::model::robot::{LinkIndex, Robot};

use super::inputs::Bases;
use super::mutate::{self, Format, Rng, chance, pick};
use super::oracle::{self, Failure, Kind, check_written_urdf, fail, finite_value};

/// What a library case feeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    Urdf,
    Csv,
    Scenario,
}

impl Target {
    pub const ALL: [Target; 3] = [Target::Urdf, Target::Csv, Target::Scenario];

    pub fn name(self) -> &'static str {
        match self {
            Target::Urdf => "urdf",
            Target::Csv => "csv",
            Target::Scenario => "scenario",
        }
    }

    pub fn from_name(name: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|t| t.name() == name)
    }

    fn extension(self) -> &'static str {
        match self {
            Target::Urdf => "urdf",
            Target::Csv => "csv",
            Target::Scenario => "toml",
        }
    }
}

/// One generated library case.
pub struct LibCase {
    pub target: Target,
    pub index: u64,
    /// Which base input it mutates.
    pub base_name: String,
    pub base: Vec<u8>,
    pub input: Vec<u8>,
    pub ops: Vec<String>,
    /// A scenario case's mutated robot, as (file name, base, text).
    pub robot: Option<(String, Vec<u8>, Vec<u8>)>,
    /// Whether the expensive stage runs (physics for `urdf`, the runner for `scenario`).
    pub expensive: bool,
}

impl LibCase {
    /// The file the input is saved as for a reproducer.
    pub fn file_name(&self) -> String {
        format!(
            "{}-{:05}.{}",
            self.target.name(),
            self.index,
            self.target.extension()
        )
    }
}

/// Generates case `index` of `target`.
pub fn generate(target: Target, seed: u64, index: u64, bases: &Bases) -> LibCase {
    let mut rng = mutate::case_rng(seed, target.name(), index);
    match target {
        Target::Urdf => {
            let base = pick(&mut rng, &bases.urdfs);
            let m = mutate::mutate(&mut rng, base.text.as_bytes(), Format::Urdf);
            LibCase {
                target,
                index,
                base_name: format!("urdf/{}.urdf", base.name),
                base: base.text.as_bytes().to_vec(),
                input: m.bytes,
                ops: m.ops,
                robot: None,
                expensive: chance(&mut rng, 1.0 / 6.0),
            }
        }
        Target::Csv => {
            let k = rng.random_index(bases.csvs.len());
            let base = &bases.csvs[k];
            let m = mutate::mutate(&mut rng, &base.csv, Format::Csv);
            LibCase {
                target,
                index,
                base_name: format!("{} (synthesized for urdf/{}.urdf)", base.name, base.urdf),
                base: base.csv.clone(),
                input: m.bytes,
                ops: m.ops,
                robot: None,
                expensive: false,
            }
        }
        Target::Scenario => {
            let base = pick(&mut rng, &bases.scenarios);
            let mut m = mutate::mutate_scenario(&mut rng, &base.text);
            let mut robot = None;
            if chance(&mut rng, 1.0 / 7.0) {
                let u = bases.urdf(base.urdf);
                let r = mutate::mutate(&mut rng, u.text.as_bytes(), Format::Urdf);
                let text = String::from_utf8_lossy(&m.bytes).to_string();
                let pointed = text.replace(
                    &format!("../urdf/{}.urdf", base.urdf),
                    "../urdf/mutated.urdf",
                );
                if pointed != text {
                    m.bytes = pointed.into_bytes();
                    m.ops
                        .push("robot = \"../urdf/mutated.urdf\" (mutated, below)".to_string());
                    m.ops
                        .extend(r.ops.iter().map(|o| format!("mutated.urdf: {o}")));
                    robot = Some((
                        format!("urdf/{}.urdf", base.urdf),
                        u.text.as_bytes().to_vec(),
                        r.bytes,
                    ));
                }
            }
            let (base_name, base_text) = match m.rewritten_base.take() {
                Some(b) => (
                    format!("scenarios/{}.toml (as re-written by toml)", base.name),
                    b,
                ),
                None => (
                    format!("scenarios/{}.toml", base.name),
                    base.text.as_bytes().to_vec(),
                ),
            };
            LibCase {
                target,
                index,
                base_name,
                base: base_text,
                input: m.bytes,
                ops: m.ops,
                robot,
                expensive: chance(&mut rng, 1.0 / 8.0),
            }
        }
    }
}

trait RandomIndex {
    fn random_index(&mut self, n: usize) -> usize;
}

impl RandomIndex for Rng {
    fn random_index(&mut self, n: usize) -> usize {
        use rand::RngExt;
        self.random_range(0..n)
    }
}

/// The running record of a case: its stages (announced before they start, so that a hang or a
/// crash can be placed) and notes.
pub struct Ctx<'a> {
    pub stages: Vec<String>,
    pub notes: Vec<String>,
    pub current: String,
    announce: &'a dyn Fn(&str),
    input_text: String,
}

impl<'a> Ctx<'a> {
    pub fn new(announce: &'a dyn Fn(&str), input: &[u8]) -> Ctx<'a> {
        Ctx {
            stages: Vec::new(),
            notes: Vec::new(),
            current: String::new(),
            announce,
            input_text: String::from_utf8_lossy(input).to_string(),
        }
    }

    fn stage(&mut self, name: &str) {
        self.current = name.to_string();
        (self.announce)(name);
    }

    fn ok(&mut self) {
        self.stages.push(format!("{}=ok", self.current));
    }

    fn err(&mut self, message: &str) {
        self.stages.push(format!("{}=err", self.current));
        for n in oracle::message_notes(message, &self.input_text) {
            self.notes.push(format!("{}: {n}", self.current));
        }
    }
}

/// Runs a case: `Ok(Success)` if the first entry point accepted the input and every check
/// passed, `Ok(CleanError)` if it refused it; `Err` for a failed check. Panics propagate.
pub fn run(case: &LibCase, bases: &Bases, work: &Path, ctx: &mut Ctx) -> Result<Kind, Failure> {
    match case.target {
        Target::Urdf => run_urdf(case, ctx),
        Target::Csv => run_csv(case, bases, ctx),
        Target::Scenario => run_scenario(case, bases, work, ctx),
    }
}

fn run_urdf(case: &LibCase, ctx: &mut Ctx) -> Result<Kind, Failure> {
    let text = String::from_utf8_lossy(&case.input).to_string();
    ctx.stage("urdf::parse");
    let robot = match rig::model::urdf::parse(&text, "fuzz.urdf") {
        Ok(r) => r,
        Err(e) => {
            ctx.err(&e.to_string());
            return Ok(Kind::CleanError);
        }
    };
    ctx.ok();
    finite_value("the robot urdf::parse returned", &robot)?;
    if let Some(what) = non_physical(&robot) {
        ctx.notes.push(format!(
            "urdf::parse: accepted a non-physical value: {what}"
        ));
    }
    ctx.stage("urdf::to_string");
    let written = rig::model::urdf::to_string(&robot).map_err(|e| {
        fail(
            Kind::Violation,
            "an accepted URDF cannot be written back",
            e.to_string(),
        )
    })?;
    ctx.ok();
    check_written_urdf("the URDF written back from the parsed robot", &written)?;
    if robot.dof() > 0 {
        synth_and_identify(&robot, case.index, ctx)?;
    }
    if case.expensive && robot.dof() > 0 {
        physics(&robot, ctx)?;
    }
    Ok(Kind::Success)
}

/// The first non-physical value of an accepted robot (a shape size, a mass or a principal
/// inertia that is not positive; a negative velocity limit, effort, damping or friction;
/// limits the wrong way round), if any.
fn non_physical(robot: &Robot) -> Option<String> {
    use rig::model::robot::Shape;
    // NaN counts as non-physical too: `positive(NaN)` is false.
    let positive = |v: f64| v > 0.0;
    let non_negative = |v: f64| v >= 0.0;
    for link in robot.links() {
        for g in link.visuals.iter().chain(&link.collisions) {
            let sizes: Vec<f64> = match &g.shape {
                Shape::Box { size } => size.iter().copied().collect(),
                Shape::Cylinder { radius, length } | Shape::Capsule { radius, length } => {
                    vec![*radius, *length]
                }
                Shape::Sphere { radius } => vec![*radius],
                Shape::Mesh { .. } => vec![],
            };
            if let Some(v) = sizes.iter().find(|v| !positive(**v)) {
                return Some(format!("link '{}': shape size {v}", link.name));
            }
        }
        if let Some(i) = &link.inertial {
            if !positive(i.mass) {
                return Some(format!("link '{}': mass {}", link.name, i.mass));
            }
            if let Some(v) = (0..3)
                .map(|k| i.inertia[(k, k)])
                .find(|v| !non_negative(*v))
            {
                return Some(format!("link '{}': inertia diagonal {v}", link.name));
            }
        }
    }
    for j in robot.joints() {
        if let Some(l) = j.kind.limits()
            && (!positive(l.velocity) || !non_negative(l.effort) || !non_negative(l.range.span()))
        {
            return Some(format!(
                "joint '{}': limits lower {} upper {} effort {} velocity {}",
                j.name, l.range.lower, l.range.upper, l.effort, l.velocity
            ));
        }
        if let Some(d) = &j.dynamics
            && (!non_negative(d.damping) || !non_negative(d.friction))
        {
            return Some(format!(
                "joint '{}': damping {} friction {}",
                j.name, d.damping, d.friction
            ));
        }
    }
    None
}

/// A small kinematic synthesis on an accepted robot, written and re-read as `rig synth` would,
/// and identified with the point method, as `rig identify` would.
fn synth_and_identify(robot: &Robot, seed: u64, ctx: &mut Ctx) -> Result<(), Failure> {
    use rig::experiment::synth::{SynthSpec, synthesize};
    ctx.stage("synth::synthesize");
    let spec = SynthSpec {
        seed,
        samples_per_joint: 4,
        test_samples: 3,
        noise_m: 1e-5,
        ..SynthSpec::default()
    };
    let problem = match synthesize(robot, &spec) {
        Ok(p) => p,
        Err(e) => {
            ctx.err(&e.to_string());
            return Ok(());
        }
    };
    ctx.ok();
    finite_value("the synthesized measurements", &problem.data)?;
    ctx.stage("MeasurementSet::write_csv");
    let mut csv = Vec::new();
    if let Err(e) = problem.data.write_csv(&mut csv, &problem.truth) {
        ctx.err(&e.to_string());
        return Ok(());
    }
    ctx.ok();
    ctx.stage("synth: true robot in the measurement frame");
    match problem.truth.in_measurement_frame(&problem.world_from_root) {
        Ok(truth) => {
            ctx.ok();
            let text = rig::model::urdf::to_string(&truth).map_err(|e| {
                fail(
                    Kind::Violation,
                    "the true robot of an accepted URDF cannot be written",
                    e.to_string(),
                )
            })?;
            check_written_urdf("the true URDF synth writes", &text)?;
        }
        Err(e) => ctx.err(&e.to_string()),
    }
    ctx.stage("MeasurementSet::from_reader (re-read of the synthesized CSV)");
    let data = MeasurementSet::from_reader(csv.as_slice(), "synth.csv", robot).map_err(|e| {
        fail(
            Kind::Violation,
            "the CSV synthesized from an accepted URDF does not read back",
            e.to_string(),
        )
    })?;
    ctx.ok();
    ctx.stage("point::identify::run (synthesized data)");
    match rig::identify::run(Method::Point, robot, &data) {
        Ok((id, _)) => {
            ctx.ok();
            finite_value("the identification of synthesized data", &id)?;
            export(&id.model, robot, ctx)?;
        }
        Err(e) => ctx.err(&e.to_string()),
    }
    Ok(())
}

/// The calibrated URDF, written and re-read, as `rig identify --out` would.
fn export(
    model: &rig::model::cpc::CpcModel,
    nominal: &Robot,
    ctx: &mut Ctx,
) -> Result<(), Failure> {
    let stage = ctx.current.clone();
    ctx.stage(&format!("{stage}: CpcModel::to_robot"));
    match model.to_robot(nominal) {
        Ok(calibrated) => {
            ctx.ok();
            let text = rig::model::urdf::to_string(&calibrated).map_err(|e| {
                fail(
                    Kind::Violation,
                    "a calibrated robot cannot be written",
                    e.to_string(),
                )
            })?;
            check_written_urdf("the calibrated URDF", &text)?;
        }
        Err(e) => ctx.err(&e.to_string()),
    }
    ctx.current = stage;
    Ok(())
}

fn physics(robot: &Robot, ctx: &mut Ctx) -> Result<(), Failure> {
    use rig::physics::{PhysicalRobot, SimSettings};
    use rig::truth::nongeometric::NonGeometric;
    let mut params = NonGeometric::realistic_head();
    params
        .joints
        .retain(|(name, _)| robot.movable_index_by_name(name).is_some());
    params.links.retain(|c| robot.link_index(&c.link).is_some());
    ctx.stage("physics::PhysicalRobot::new");
    let mut phys = match PhysicalRobot::new(robot, &params, SimSettings::default()) {
        Ok(p) => p,
        Err(e) => {
            ctx.err(&e.to_string());
            return Ok(());
        }
    };
    ctx.ok();
    // A quarter of the way into every joint's range.
    let q: Vec<f64> = (0..robot.dof())
        .map(|m| rig::experiment::plan::swept_range(robot, m, 0.5).upper)
        .collect();
    ctx.stage("physics::move_to");
    match phys.move_to(&q) {
        Ok(r) => {
            ctx.ok();
            finite_value("the physics readout", &r)?;
        }
        Err(e) => ctx.err(&e.to_string()),
    }
    Ok(())
}

fn run_csv(case: &LibCase, bases: &Bases, ctx: &mut Ctx) -> Result<Kind, Failure> {
    let base = bases
        .csvs
        .iter()
        .find(|b| case.base_name.starts_with(&format!("{} ", b.name)))
        .expect("the case's base");
    let robot = &base.robot;
    ctx.stage("MeasurementSet::from_reader");
    let data = match MeasurementSet::from_reader(case.input.as_slice(), "fuzz.csv", robot) {
        Ok(d) => d,
        Err(e) => {
            ctx.err(&e.to_string());
            return Ok(Kind::CleanError);
        }
    };
    ctx.ok();
    finite_value("the measurements from_reader returned", &data)?;
    let truth =
        rig::model::urdf::parse(&base.truth_urdf, "truth.urdf").expect("the base truth parses");
    for method in Method::ALL {
        ctx.stage(&format!("{}::identify::run", method.name()));
        let (id, report) = match rig::identify::run(method, robot, &data) {
            Ok(r) => r,
            Err(e) => {
                ctx.err(&e.to_string());
                continue;
            }
        };
        ctx.ok();
        finite_value(
            &format!("the identification of method {}", method.name()),
            &id,
        )?;
        finite_value(
            &format!("the refinement report of method {}", method.name()),
            &report,
        )?;
        let test = rig::score::against_test_points(&id.model, robot, &data);
        finite_value(
            &format!("the held-out score of method {}", method.name()),
            &test,
        )?;
        if let Some(t) = &test
            && t.position.rms_m > 1.0
        {
            ctx.notes.push(format!(
                "{}: implausible success: held-out RMS error {} m",
                method.name(),
                rig::check::show(t.position.rms_m)
            ));
        }
        // Against the true robot, as `rig identify --truth` does.
        let links: Option<Vec<LinkIndex>> = id
            .model
            .ends
            .iter()
            .map(|e| truth.link_index(&e.name))
            .collect();
        let configs: Vec<Vec<f64>> = data
            .group(rig::measure::measurement::Group::Test)
            .map(|s| s.q.clone())
            .collect();
        if let Some(links) = links
            && !configs.is_empty()
            && truth.movable_names() == robot.movable_names()
            && let Ok(truth_model) =
                rig::model::cpc::CpcModel::from_robot(&truth, &Isometry3::identity(), &links)
        {
            let score = rig::score::against_truth(&id.model, &truth_model, &configs);
            finite_value(
                &format!("the truth score of method {}", method.name()),
                &score,
            )?;
        }
        // The consecutive axes against the nominal, as `rig identify` prints them.
        let ends: Option<Vec<LinkIndex>> = id
            .model
            .ends
            .iter()
            .map(|e| robot.link_index(&e.name))
            .collect();
        if let Some(ends) = ends
            && let Ok(nominal) =
                rig::model::cpc::CpcModel::from_robot(robot, &Isometry3::identity(), &ends)
        {
            let inv = rig::score::compare_invariants(&nominal, &id.model);
            finite_value(&format!("the invariants of method {}", method.name()), &inv)?;
        }
        export(&id.model, robot, ctx)?;
    }
    Ok(Kind::Success)
}

fn run_scenario(
    case: &LibCase,
    _bases: &Bases,
    work: &Path,
    ctx: &mut Ctx,
) -> Result<Kind, Failure> {
    let text = String::from_utf8_lossy(&case.input).to_string();
    let anchor = work.join("scenarios").join("case.toml");
    let mutated = work.join("urdf").join("mutated.urdf");
    match &case.robot {
        Some((_, _, robot)) => std::fs::write(&mutated, robot).expect("the worker writes"),
        None => {
            let _ = std::fs::remove_file(&mutated);
        }
    }
    ctx.stage("scenario::parse");
    let set = match rig::experiment::scenario::parse(&text, &anchor) {
        Ok(s) => s,
        Err(e) => {
            ctx.err(&e.to_string());
            return Ok(Kind::CleanError);
        }
    };
    ctx.ok();
    for p in &set.points {
        finite_value(
            "the scenario scenario::parse returned",
            &(&p.truth, &p.physics, &p.measurement, &p.plan),
        )?;
    }
    if !case.expensive {
        return Ok(Kind::Success);
    }
    let mut reduced = set.clone();
    reduced.points.truncate(1);
    if let Some((_, values)) = &mut reduced.sweep {
        values.truncate(1);
    }
    for p in &mut reduced.points {
        p.trials = 1;
        p.plan.samples_per_joint = p.plan.samples_per_joint.min(4);
        p.plan.test_configurations = p.plan.test_configurations.min(3);
    }
    ctx.stage("runner::run (reduced)");
    let result = match rig::experiment::runner::run(
        &reduced,
        rig::experiment::runner::RunOptions {
            threads: Some(1),
            ..Default::default()
        },
    ) {
        Ok(r) => r,
        Err(e) => {
            ctx.err(&e.to_string());
            return Ok(Kind::Success);
        }
    };
    ctx.ok();
    finite_value("the run result", &result)?;
    if let Some(reason) = all_failed(&result) {
        ctx.notes.push(format!(
            "runner::run: Ok although no method succeeded in any trial: {reason}"
        ));
    }
    ctx.stage("report::summarize");
    let summary = rig::report::summarize(&reduced, &result);
    ctx.ok();
    finite_value("the summary", &summary)?;
    let out = work.join("report");
    let _ = std::fs::remove_dir_all(&out);
    ctx.stage("report::write");
    if let Err(e) = rig::report::write(&reduced, &result, &summary, &out) {
        ctx.err(&format!("{e:#}"));
        // Nothing may be left behind: no report folder, no temporary one.
        let left: Vec<String> = std::fs::read_dir(work)
            .map(|d| {
                d.flatten()
                    .map(|e| e.file_name().to_string_lossy().to_string())
                    .filter(|n| n == "report" || n.starts_with(".rig-") || n.starts_with(".tmp"))
                    .collect()
            })
            .unwrap_or_default();
        if !left.is_empty() {
            return Err(fail(
                Kind::Violation,
                "report::write failed but left files",
                format!("{e:#}; left {}", left.join(", ")),
            ));
        }
        return Ok(Kind::Success);
    }
    ctx.ok();
    ctx.stage("re-read of the report");
    let mut names = oracle::input_names("case.toml", &case.input);
    if let Some((_, _, robot)) = &case.robot {
        names.extend(oracle::input_names("mutated.urdf", robot));
    }
    for file in oracle::files_under(&out) {
        let notes = oracle::check_file(&file, Some(&reduced.points[0].robot), &names)?;
        ctx.notes.extend(notes);
    }
    ctx.ok();
    Ok(Kind::Success)
}

/// If no method succeeded in any trial, the first reason.
fn all_failed(result: &rig::experiment::runner::RunResult) -> Option<String> {
    let mut reason = None;
    for t in &result.trials {
        for m in &t.methods {
            match &m.result {
                Ok(_) => return None,
                Err(e) => {
                    reason.get_or_insert_with(|| oracle::short(&e.to_string(), 160));
                }
            }
        }
    }
    reason
}

/// Prepares the worker's scratch directory: `urdf/` with the shipped robots (scenarios name
/// them as `../urdf/NAME.urdf` relative to `scenarios/`), and `scenarios/`.
pub fn prepare_work(dir: &Path, bases: &Bases) -> PathBuf {
    std::fs::create_dir_all(dir.join("urdf")).expect("work dir");
    std::fs::create_dir_all(dir.join("scenarios")).expect("work dir");
    for u in &bases.urdfs {
        std::fs::write(dir.join("urdf").join(format!("{}.urdf", u.name)), &u.text)
            .expect("work dir");
    }
    dir.to_path_buf()
}

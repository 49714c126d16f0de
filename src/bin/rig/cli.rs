//! The `rig` command line: argument parsing (clap) and the subcommands, which call the library
//! stages and print reports. The binary `src/bin/rig.rs` only calls [`main`].
//!
//! Units at this edge: millimetres and degrees in flags and printed tables, SI inside.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use nalgebra::Isometry3;
use serde::Serialize;

use rig::check;
use rig::experiment::synth::{SynthSpec, synthesize};
use rig::identify::{Identification, JointFit};
use rig::measure::measurement::{Group, MeasurementSet};
use rig::measure::observe::{MeasurementSystem, ObservationModel, RenderSettings};
use rig::model::cpc::{AxisKind, CpcModel};
use rig::model::robot::Robot;
use rig::model::urdf;
use rig::report::output::FileSet;
use rig::score::{self, InvariantComparison, PointScore, TruthScore};
use rig::truth::perturb::PerturbationSpec;

/// A virtual test rig for robot kinematic calibration.
#[derive(Debug, Parser)]
#[command(name = "rig", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Identify a robot's kinematic parameters from a measurement CSV file (point method).
    Identify(IdentifyArgs),
    /// Write purely kinematic synthetic measurements of a perturbed robot (and its true URDF).
    #[command(allow_negative_numbers = true)]
    Synth(SynthArgs),
    /// Run a scenario (TOML): truth, physics, camera, identification and scoring over many
    /// trials, with a report. A bare name like `noisy.toml` is looked up in `scenarios/`.
    Scenario(ScenarioArgs),
    /// Design a calibration plan: the Cramér–Rao bound on the held-out error against each
    /// joint's motion range and the samples per joint, and (with --target-mm) the smallest plan
    /// that reaches a target.
    #[command(allow_negative_numbers = true)]
    Design(DesignArgs),
    /// Simulate a robot with backlash and compliance at one or more configurations and show how
    /// far physics moves its end links from pure kinematics.
    #[command(allow_negative_numbers = true)]
    Sim(SimArgs),
}

#[derive(Debug, Args)]
pub struct ScenarioArgs {
    /// The scenario file.
    pub file: PathBuf,
    /// Report directory (default `results/<scenario name>/`); replaced atomically.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads (default: one per core; at most 256). Results do not depend on it.
    #[arg(long, value_parser = count::<1, { check::MAX_THREADS }>)]
    pub threads: Option<usize>,
}

#[derive(Debug, Args)]
pub struct DesignArgs {
    /// The scenario file (its robot, truth, measurement system and plan; a sweep is ignored).
    pub file: PathBuf,
    /// Target RMS held-out position error, mm: recommend the smallest plan that reaches it.
    #[arg(long, value_parser = number)]
    pub target_mm: Option<f64>,
    /// Confirm the recommended plan by a Monte Carlo of this many trials (point and refined);
    /// needs --target-mm.
    #[arg(long, requires = "target_mm", value_parser = count::<1, { check::MAX_TRIALS }>)]
    pub confirm: Option<usize>,
    /// Output directory (default `results/<scenario name>_design/`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct SimArgs {
    /// The robot (nominal, or a true robot written by `rig synth`).
    #[arg(long)]
    pub urdf: PathBuf,
    /// Starting parameter set: `ideal` (rigid, no play) or `realistic` (the IIS head's).
    #[arg(long, default_value = "realistic")]
    pub preset: String,
    /// Backlash (half-play) of every revolute joint, degrees.
    #[arg(long, value_parser = number)]
    pub backlash_deg: Option<f64>,
    /// Backlash (half-play) of every prismatic joint, mm.
    #[arg(long, value_parser = number)]
    pub backlash_mm: Option<f64>,
    /// Servo stiffness of every revolute joint, N·m/rad.
    #[arg(long, value_parser = number)]
    pub stiffness_nm_per_rad: Option<f64>,
    /// Servo stiffness of every prismatic joint, N/m.
    #[arg(long, value_parser = number)]
    pub stiffness_n_per_m: Option<f64>,
    /// Make a link compliant: LINK=K (N·m/rad about all three axes) or LINK=KX,KY,KZ. Repeatable.
    #[arg(long, value_name = "LINK=K")]
    pub compliance: Vec<String>,
    /// A configuration to move to: NAME=VALUE[,NAME=VALUE...], values in URDF units (rad, m)
    /// or with a unit: 10deg, 0.2rad, 15mm, 0.015m. Joints not named keep their previous value
    /// (home at first). Repeatable: the configurations are visited in order.
    #[arg(long, value_name = "NAME=VALUE,...", required = true)]
    pub q: Vec<String>,
}

#[derive(Debug, Args)]
pub struct IdentifyArgs {
    /// The nominal URDF of the robot (its structure and joint names).
    #[arg(long)]
    pub urdf: PathBuf,
    /// The measurement file (CSV; see the README for the format).
    #[arg(long)]
    pub data: PathBuf,
    /// Directory to write calibrated.urdf and model.json into.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The true URDF, when known (e.g. from `rig synth`): also score against it.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Identification method: `point` (Method-I), `pose-joint` (Method-III), `pose-all`
    /// (Method-II) or `refined` (maximum likelihood from Method-I); the pose methods need the
    /// qw,qx,qy,qz columns, the refinement uses the cov_*_m2 columns when present.
    #[arg(long, default_value = "point")]
    pub method: String,
}

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// The nominal URDF.
    #[arg(long)]
    pub urdf: PathBuf,
    /// The measurement file to write; the true URDF goes beside it as <stem>_true.urdf.
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of every random draw (truth, motion, noise).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Standard deviation of the point noise per coordinate, mm.
    #[arg(long, default_value_t = 0.0, value_parser = number)]
    pub noise_mm: f64,
    /// Calibration samples per joint (3 to 1000).
    #[arg(long, default_value_t = 20, value_parser = count::<3, { check::MAX_SAMPLES_PER_JOINT }>)]
    pub samples_per_joint: usize,
    /// Held-out test configurations (at most 10 000).
    #[arg(long, default_value_t = 19, value_parser = count::<0, { check::MAX_TEST_CONFIGURATIONS }>)]
    pub test_samples: usize,
    /// Std of joint-origin position errors of the true robot, mm.
    #[arg(long, default_value_t = PerturbationSpec::default().origin_mm, value_parser = number)]
    pub origin_mm: f64,
    /// Std of joint-origin rotation errors, degrees.
    #[arg(long, default_value_t = PerturbationSpec::default().origin_deg, value_parser = number)]
    pub origin_deg: f64,
    /// Std of joint-axis tilts, degrees.
    #[arg(long, default_value_t = PerturbationSpec::default().axis_deg, value_parser = number)]
    pub axis_deg: f64,
    /// Std of encoder zero offsets of revolute joints, degrees.
    #[arg(long, default_value_t = PerturbationSpec::default().encoder_deg, value_parser = number)]
    pub encoder_deg: f64,
    /// Fraction of each joint's range that its sweep covers, in (0, 1].
    #[arg(long, default_value_t = 0.8, value_parser = number)]
    pub range_fraction: f64,
    /// Move the joints before the calibrated one at random within each group.
    #[arg(long)]
    pub move_earlier_joints: bool,
    /// How points are measured: `none` (the true points plus --noise-mm), or through the virtual
    /// stereo camera: `gaussian` (disk images plus --noise-px) or `render` (rendered images).
    #[arg(long, default_value = "none")]
    pub camera: String,
    /// Image noise of the `gaussian` camera, pixels per coordinate.
    #[arg(long, default_value_t = 0.1, value_parser = number)]
    pub noise_px: f64,
}

/// Parses the command line, runs it, prints its report on stdout, and reports an error chain on
/// stderr. Exit codes: 0 success (also when stdout is a closed pipe), 1 an error, 2 a command
/// line clap rejects.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(report) => print_stdout(&report),
        Err(e) => {
            let mut stderr = std::io::stderr().lock();
            let _ = writeln!(stderr, "error: {}", error_text(&e));
            ExitCode::FAILURE
        }
    }
}

/// Prints the report; a closed pipe ends the program quietly, any other failure (a full disk) is
/// an error exit.
fn print_stdout(text: &str) -> ExitCode {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => {
            let _ = writeln!(
                std::io::stderr().lock(),
                "error: cannot write to standard output: {e}"
            );
            ExitCode::FAILURE
        }
    }
}

/// An error and its causes in one line, each cause once: a cause whose text its context already
/// contains is not repeated.
fn error_text(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
    }
    check::shorten_numbers(&text)
}

/// A number flag: finite, and not so small that it reads as 0.
fn number(text: &str) -> Result<f64, check::NumberError> {
    check::parse_f64(text)
}

/// A count flag within `LO..=HI`.
fn count<const LO: usize, const HI: usize>(text: &str) -> Result<usize, String> {
    let n: usize = text
        .trim()
        .parse()
        .map_err(|_| format!("'{text}' is not a whole number from {LO} to {HI}"))?;
    if (LO..=HI).contains(&n) {
        Ok(n)
    } else {
        Err(format!("{n} is not from {LO} to {HI}"))
    }
}

/// Runs a parsed command; returns what it prints on stdout.
pub fn run(cli: Cli) -> Result<String> {
    match cli.command {
        Command::Identify(args) => identify(&args),
        Command::Synth(args) => synth(&args),
        Command::Sim(args) => sim(&args),
        Command::Scenario(args) => scenario(&args),
        Command::Design(args) => design(&args),
    }
}

fn load_urdf(path: &Path) -> Result<Robot> {
    let robot = urdf::load(path)?;
    mesh_note(path, &robot);
    Ok(robot)
}

/// Says once per file that mesh geometry is kept but not simulated or seen.
fn mesh_note(path: &Path, robot: &Robot) {
    let n = robot.mesh_count();
    if n > 0 {
        let _ = writeln!(
            std::io::stderr().lock(),
            "note: {}: {n} mesh shape{} kept in written URDFs but not used for physics or occlusion (only boxes, cylinders, capsules and spheres are)",
            path.display(),
            if n == 1 { " is" } else { "s are" }
        );
    }
}

/// Everything `rig identify` writes to model.json.
#[derive(Debug, Serialize)]
struct IdentifyReport<'a> {
    robot: &'a str,
    method: &'static str,
    data: String,
    model: &'a CpcModel,
    fits: &'a [JointFit],
    invariants: &'a [InvariantComparison],
    test: Option<&'a PointScore>,
    truth: Option<&'a TruthScore>,
    refinement: Option<&'a rig::identify::refine::RefineReport>,
}

fn identify(args: &IdentifyArgs) -> Result<String> {
    if let Some(dir) = &args.out
        && dir.exists()
        && !dir.is_dir()
    {
        bail!("--out {}: exists and is not a directory", dir.display());
    }
    let nominal = load_urdf(&args.urdf)?;
    let method = rig::experiment::scenario::Method::from_name(&args.method).with_context(|| {
        format!(
            "--method: unknown method '{}' (point, pose-joint, pose-all or refined)",
            args.method
        )
    })?;
    let data = MeasurementSet::read_csv(&args.data, &nominal)?;
    if method.needs_orientation() && !data.has_orientation() {
        bail!(
            "{}: method '{}' needs the plate orientation columns qw, qx, qy, qz on every row",
            args.data.display(),
            method.name()
        );
    }
    let (id, refine_report): (Identification, _) = method
        .identify_with_report(&nominal, &data)
        .with_context(|| {
            format!(
                "{}: cannot identify '{}'",
                args.data.display(),
                nominal.name()
            )
        })?;
    let end_links: Vec<usize> = id
        .model
        .ends
        .iter()
        .map(|e| {
            nominal
                .link_index(&e.name)
                .expect("ends come from the robot")
        })
        .collect();
    let nominal_model = CpcModel::from_robot(&nominal, &Isometry3::identity(), &end_links)?;
    let invariants = score::compare_invariants(&nominal_model, &id.model);
    let test = score::against_test_points(&id.model, &nominal, &data);
    let truth = match &args.truth {
        Some(path) => {
            let truth = load_urdf(path)?;
            if truth.movable_names() != nominal.movable_names() {
                bail!(
                    "{}: its movable joints ({}) differ from those of {} ({})",
                    path.display(),
                    truth.movable_names().join(", "),
                    args.urdf.display(),
                    nominal.movable_names().join(", ")
                );
            }
            let links: Vec<usize> = id
                .model
                .ends
                .iter()
                .map(|e| {
                    truth.link_index(&e.name).with_context(|| {
                        format!(
                            "{}: no link '{}' (an end in the data)",
                            path.display(),
                            e.name
                        )
                    })
                })
                .collect::<Result<_>>()?;
            let truth_model = CpcModel::from_robot(&truth, &Isometry3::identity(), &links)?;
            let configs: Vec<Vec<f64>> = data.group(Group::Test).map(|s| s.q.clone()).collect();
            if configs.is_empty() {
                bail!(
                    "{}: --truth needs test rows (group 'test') to score on",
                    args.data.display()
                );
            }
            Some(score::against_truth(&id.model, &truth_model, &configs))
        }
        None => None,
    };
    let calibrated = id.model.to_robot(&nominal).with_context(|| {
        format!(
            "{}: cannot export the calibrated URDF of '{}'",
            args.urdf.display(),
            nominal.name()
        )
    })?;

    let mut out = String::new();
    let n_cal = data
        .samples
        .iter()
        .filter(|s| s.group != Group::Test)
        .count();
    let n_test = data.group(Group::Test).count();
    writeln!(
        out,
        "rig identify: robot '{}', {} method ({})\ndata: {}: {} calibration samples, {} test configurations\n",
        nominal.name(),
        method.name(),
        match method {
            rig::experiment::scenario::Method::Point => "Method-I",
            rig::experiment::scenario::Method::PoseJoint => "Method-III",
            rig::experiment::scenario::Method::PoseAll => "Method-II",
            rig::experiment::scenario::Method::Refined => "maximum likelihood from Method-I",
        },
        args.data.display(),
        n_cal,
        n_test
    )?;
    write_fits(&mut out, &id, &nominal.home())?;
    if let Some(r) = &refine_report {
        writeln!(
            out,
            "refinement: {} after {} iterations; {} χ² {:.1} -> {:.1} on {} degrees of freedom ({:.2} per dof){}\n",
            r.termination,
            r.iterations,
            if r.weighted {
                "weighted by the point covariances,"
            } else {
                "unweighted (no covariance columns),"
            },
            r.initial_chi2,
            r.chi2,
            r.dof,
            r.chi2 / r.dof.max(1) as f64,
            if r.model_mismatch {
                ": the residuals are larger than the stated noise explains (non-geometric error, or noise underestimated)"
            } else {
                ""
            }
        )?;
    }
    write_invariants(&mut out, &invariants)?;
    match &test {
        Some(t) => write_point_score(&mut out, t)?,
        None => writeln!(out, "no test rows: no held-out position errors\n")?,
    }
    if let (Some(t), Some(path)) = (&truth, &args.truth) {
        write_truth_score(&mut out, t, &path.display().to_string())?;
    }
    match &args.out {
        Some(dir) => {
            let report = IdentifyReport {
                robot: nominal.name(),
                method: method.name(),
                data: args.data.display().to_string(),
                model: &id.model,
                fits: &id.fits,
                invariants: &invariants,
                test: test.as_ref(),
                truth: truth.as_ref(),
                refinement: refine_report.as_ref(),
            };
            let json = serde_json::to_string_pretty(&report)?;
            let urdf_path = dir.join("calibrated.urdf");
            let json_path = dir.join("model.json");
            // Both files or neither.
            let mut files = FileSet::new();
            files.add(&urdf_path, urdf::to_string(&calibrated)?.as_bytes())?;
            files.add(&json_path, (json + "\n").as_bytes())?;
            files.commit()?;
            writeln!(
                out,
                "wrote {} and {}",
                urdf_path.display(),
                json_path.display()
            )?;
        }
        None => writeln!(
            out,
            "(use --out DIR to write calibrated.urdf and model.json)"
        )?,
    }
    Ok(out)
}

fn fmt_range(kind: AxisKind, range: f64) -> String {
    match kind {
        AxisKind::Revolute => format!("{:.2} deg", range.to_degrees()),
        AxisKind::Prismatic => format!("{:.2} mm", range * 1e3),
    }
}

fn write_fits(out: &mut String, id: &Identification, home: &[f64]) -> Result<()> {
    writeln!(
        out,
        "{:<14} {:<9} {:>4} {:>7} {:>12} {:>10} {:>11}   {:<33} ends",
        "joint",
        "kind",
        "sign",
        "samples",
        "range",
        "radius_mm",
        "residual_mm",
        "axis (measurement frame, home)"
    )?;
    for (k, f) in id.fits.iter().enumerate() {
        let (_, dir) = id.model.axis_in_world(k, home);
        let kind = match f.kind {
            AxisKind::Revolute => "revolute",
            AxisKind::Prismatic => "prismatic",
        };
        let radius = f
            .radius_m
            .map_or("-".to_string(), |r| format!("{:.3}", r * 1e3));
        let skipped = if f.skipped > 0 {
            format!(" ({} skipped)", f.skipped)
        } else {
            String::new()
        };
        writeln!(
            out,
            "{:<14} {:<9} {:>+4} {:>7} {:>12} {:>10} {:>11.4}   ({:+.6}, {:+.6}, {:+.6})  {}{}",
            f.joint,
            kind,
            f.sign as i32,
            f.samples,
            fmt_range(f.kind, f.range),
            radius,
            f.residual_rms_m * 1e3,
            dir.x,
            dir.y,
            dir.z,
            f.ends.join("+"),
            skipped
        )?;
    }
    writeln!(out)?;
    Ok(())
}

fn write_invariants(out: &mut String, inv: &[InvariantComparison]) -> Result<()> {
    if inv.is_empty() {
        return Ok(());
    }
    writeln!(
        out,
        "consecutive axes against the nominal: angle (deg) and common normal (mm)\n{:<14} {:<14} {:>11} {:>11} {:>9} {:>11} {:>11} {:>9}",
        "joint", "after", "nominal", "identified", "diff", "nominal", "identified", "diff"
    )?;
    let mm = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.3}", v * 1e3));
    for c in inv {
        let diff = match (c.nominal_common_normal_m, c.identified_common_normal_m) {
            (Some(a), Some(b)) => format!("{:+.3}", (b - a) * 1e3),
            _ => "-".to_string(),
        };
        writeln!(
            out,
            "{:<14} {:<14} {:>11.4} {:>11.4} {:>+9.4} {:>11} {:>11} {:>9}",
            c.joint,
            c.parent,
            c.nominal_angle_rad.to_degrees(),
            c.identified_angle_rad.to_degrees(),
            (c.identified_angle_rad - c.nominal_angle_rad).to_degrees(),
            mm(c.nominal_common_normal_m),
            mm(c.identified_common_normal_m),
            diff
        )?;
    }
    writeln!(out)?;
    Ok(())
}

fn write_stats_line(out: &mut String, label: &str, s: &rig::score::ErrorStats) -> Result<()> {
    writeln!(
        out,
        "  {:<16} mean {:>9.4} mm   RMS {:>9.4} mm   max {:>9.4} mm   ({} points)",
        label,
        s.mean_m * 1e3,
        s.rms_m * 1e3,
        s.max_m * 1e3,
        s.count
    )?;
    Ok(())
}

fn write_point_score(out: &mut String, t: &PointScore) -> Result<()> {
    writeln!(
        out,
        "held-out position error against the measured test points ({} configurations):",
        t.configurations
    )?;
    write_stats_line(out, "all ends", &t.position)?;
    for e in &t.ends {
        write_stats_line(out, &e.end, &e.position)?;
    }
    writeln!(out)?;
    Ok(())
}

fn write_truth_score(out: &mut String, t: &TruthScore, path: &str) -> Result<()> {
    writeln!(
        out,
        "against the true robot {path}, at the test configurations:"
    )?;
    write_stats_line(out, "position, all", &t.position)?;
    for e in &t.ends {
        write_stats_line(out, &e.end, &e.position)?;
    }
    writeln!(
        out,
        "  {:<14} {:>20} {:>20}",
        "joint", "direction err (deg)", "location err (mm)"
    )?;
    for j in &t.joints {
        let loc = j
            .location_m
            .map_or("-".to_string(), |v| format!("{:.4}", v * 1e3));
        writeln!(
            out,
            "  {:<14} {:>20.5} {:>20}",
            j.joint,
            j.direction_rad.to_degrees(),
            loc
        )?;
    }
    for a in &t.last_axes {
        writeln!(
            out,
            "  last axis of {} ({}): {:.5} deg",
            a.end,
            a.joint,
            a.angle_rad.to_degrees()
        )?;
    }
    writeln!(out)?;
    Ok(())
}

fn synth(args: &SynthArgs) -> Result<String> {
    let nominal = load_urdf(&args.urdf)?;
    let spec = SynthSpec {
        seed: args.seed,
        noise_m: args.noise_mm * 1e-3,
        samples_per_joint: args.samples_per_joint,
        test_samples: args.test_samples,
        perturbation: PerturbationSpec {
            origin_mm: args.origin_mm,
            origin_deg: args.origin_deg,
            axis_deg: args.axis_deg,
            encoder_deg: args.encoder_deg,
        },
        range_fraction: args.range_fraction,
        move_earlier_joints: args.move_earlier_joints,
        camera: match args.camera.as_str() {
            "none" => None,
            "gaussian" => Some(MeasurementSystem::paper(ObservationModel::Gaussian {
                sigma_px: args.noise_px,
            })),
            "render" => Some(MeasurementSystem::paper(ObservationModel::Render(
                RenderSettings::default(),
            ))),
            other => bail!("invalid option: --camera '{other}' (none, gaussian or render)"),
        },
    };
    if let Err(msg) = spec.validate() {
        bail!("invalid option: {msg}");
    }
    let problem = synthesize(&nominal, &spec)?;
    let mut csv = Vec::new();
    problem.data.write_csv(&mut csv, &problem.truth)?;
    let stem = args
        .out
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "data".to_string());
    let truth_path = args.out.with_file_name(format!("{stem}_true.urdf"));
    // The true robot as it stands in the measurement frame, so that `identify --truth` compares
    // like with like. Everything is made before anything is written; then both files or neither.
    let truth_in_world = problem
        .truth
        .in_measurement_frame(&problem.world_from_root)?;
    let mut files = FileSet::new();
    files.add(&args.out, &csv)?;
    files.add(&truth_path, urdf::to_string(&truth_in_world)?.as_bytes())?;
    files.commit()?;
    let ends: Vec<&str> = problem
        .ends
        .iter()
        .map(|&e| problem.truth.links()[e].name.as_str())
        .collect();
    let noise = match args.camera.as_str() {
        "none" => format!("point noise {} mm", args.noise_mm),
        "gaussian" => format!("stereo camera, image noise {} px", args.noise_px),
        _ => "stereo camera, rendered images".to_string(),
    };
    let rows = problem.views_measured();
    let possible = problem.views_commanded();
    let seen = if rows < possible {
        format!("; {} of {} plate views measured", rows, possible)
    } else {
        String::new()
    };
    Ok(format!(
        "wrote {} ({} calibration samples per joint for {} joints, {} test configurations, ends {}, {noise}, seed {}{seen}) and the true robot {}\n",
        args.out.display(),
        spec.samples_per_joint,
        nominal.dof(),
        spec.test_samples,
        ends.join(", "),
        args.seed,
        truth_path.display()
    ))
}

/// `v` with a negative zero (or a value that prints as one at `decimals`) shown as 0.
fn tidy(v: f64, decimals: i32) -> f64 {
    if v.abs() < 0.5 * 10f64.powi(-decimals) {
        0.0
    } else {
        v
    }
}

/// Parses `10deg`, `0.2rad`, `15mm`, `0.015m` or a bare number (URDF units) for a joint.
fn parse_joint_value(text: &str, rotary: bool, joint: &str) -> Result<f64> {
    let t = text.trim();
    let (number, scale, unit_rotary) = if let Some(v) = t.strip_suffix("deg") {
        (v, std::f64::consts::PI / 180.0, Some(true))
    } else if let Some(v) = t.strip_suffix("rad") {
        (v, 1.0, Some(true))
    } else if let Some(v) = t.strip_suffix("mm") {
        (v, 1e-3, Some(false))
    } else if let Some(v) = t.strip_suffix('m') {
        (v, 1.0, Some(false))
    } else {
        (t, 1.0, None)
    };
    if let Some(u) = unit_rotary
        && u != rotary
    {
        bail!(
            "--q: joint '{joint}' is {} but '{text}' is {}",
            if rotary { "revolute" } else { "prismatic" },
            if u { "an angle" } else { "a length" }
        );
    }
    let v = check::parse_f64(number).with_context(|| format!("--q: joint '{joint}'"))?;
    Ok(v * scale)
}

fn sim(args: &SimArgs) -> Result<String> {
    use rig::physics::{PhysicalRobot, SimSettings};
    use rig::truth::nongeometric::{LinkCompliance, NonGeometric, Quantity};
    use std::f64::consts::PI;

    let robot = load_urdf(&args.urdf)?;
    let mut params = match args.preset.as_str() {
        "ideal" => NonGeometric::ideal(),
        "realistic" => NonGeometric::realistic_head(),
        other => bail!("--preset: unknown preset '{other}' (ideal or realistic)"),
    };
    if args.preset == "realistic" {
        // The realistic set names the head's joints and links; keep those the robot has.
        params
            .joints
            .retain(|(name, _)| robot.movable_index_by_name(name).is_some());
        params.links.retain(|c| robot.link_index(&c.link).is_some());
    }
    // A physics flag in its own unit (`scale` converts to SI), checked against its range.
    let flag = |name: &str, quantity: Quantity, rotary: bool, v: f64, scale: f64| -> Result<f64> {
        quantity.check(rotary, v * scale).map_err(|_| {
            let (lo, hi) = quantity.bounds(rotary);
            anyhow::anyhow!(
                "{name} must be a number from {} to {} (got {})",
                check::show(lo / scale),
                check::show(hi / scale),
                check::show(v)
            )
        })
    };
    let revolute: Vec<String> = (0..robot.dof())
        .filter(|&m| robot.movable(m).kind.is_rotary())
        .map(|m| robot.movable(m).name.clone())
        .collect();
    let prismatic: Vec<String> = (0..robot.dof())
        .filter(|&m| !robot.movable(m).kind.is_rotary())
        .map(|m| robot.movable(m).name.clone())
        .collect();
    let mut apply = |names: &[String], f: &dyn Fn(&mut rig::truth::nongeometric::JointPhysics)| {
        for name in names {
            let m = robot.movable_index_by_name(name).expect("movable");
            let mut p = params.joint(&robot, m);
            f(&mut p);
            params.set_joint(name, p);
        }
    };
    if let Some(v) = args.backlash_deg {
        let v = flag("--backlash-deg", Quantity::Backlash, true, v, PI / 180.0)?;
        apply(&revolute, &|p| p.backlash = v);
    }
    if let Some(v) = args.backlash_mm {
        let v = flag("--backlash-mm", Quantity::Backlash, false, v, 1e-3)?;
        apply(&prismatic, &|p| p.backlash = v);
    }
    if let Some(v) = args.stiffness_nm_per_rad {
        let v = flag("--stiffness-nm-per-rad", Quantity::Stiffness, true, v, 1.0)?;
        apply(&revolute, &|p| p.stiffness = v);
    }
    if let Some(v) = args.stiffness_n_per_m {
        let v = flag("--stiffness-n-per-m", Quantity::Stiffness, false, v, 1.0)?;
        apply(&prismatic, &|p| p.stiffness = v);
    }
    for spec in &args.compliance {
        let (link, values) = spec
            .split_once('=')
            .with_context(|| format!("--compliance '{spec}': expected LINK=K or LINK=KX,KY,KZ"))?;
        if robot.link_index(link).is_none() {
            bail!("--compliance: '{link}' is not a link of '{}'", robot.name());
        }
        let ks: Vec<f64> = values
            .split(',')
            .map(|v| {
                check::parse_f64(v)
                    .ok()
                    .and_then(|k| Quantity::LinkStiffness.check(true, k).ok())
                    .with_context(|| {
                        format!(
                            "--compliance '{spec}': '{v}' is not a stiffness from 1e-3 to 1e15 N·m/rad"
                        )
                    })
            })
            .collect::<Result<_>>()?;
        let stiffness = match ks.as_slice() {
            [k] => [*k; 3],
            [x, y, z] => [*x, *y, *z],
            _ => bail!("--compliance '{spec}': give one stiffness or three"),
        };
        params.links.retain(|c| c.link != link);
        params.links.push(LinkCompliance {
            link: link.to_string(),
            stiffness,
        });
    }
    params
        .validate(&robot)
        .context("the physics parameters (--preset and the physics flags)")?;
    // Parse every configuration before simulating anything.
    if robot.dof() == 0 {
        bail!(
            "{}: robot '{}' has no movable joint: there is nothing to move",
            args.urdf.display(),
            robot.name()
        );
    }
    let mut configs = Vec::new();
    let mut q = robot.home();
    for spec in &args.q {
        let mut named = vec![false; robot.dof()];
        for item in spec.split(',').filter(|s| !s.trim().is_empty()) {
            let (name, value) = item
                .split_once('=')
                .with_context(|| format!("--q '{item}': expected NAME=VALUE"))?;
            let name = name.trim();
            let m = robot.movable_index_by_name(name).with_context(|| {
                format!(
                    "--q: '{name}' is not a movable joint of '{}' ({})",
                    robot.name(),
                    robot.movable_names().join(", ")
                )
            })?;
            if std::mem::replace(&mut named[m], true) {
                bail!("--q '{spec}': joint '{name}' is given twice");
            }
            let joint = robot.movable(m);
            let v = parse_joint_value(value, joint.kind.is_rotary(), name)?;
            let range = joint.range();
            if !range.contains(v) {
                let show = |x: f64| {
                    if joint.kind.is_rotary() {
                        format!("{}deg", check::show(x.to_degrees()))
                    } else {
                        format!("{}mm", check::show(x * 1e3))
                    }
                };
                bail!(
                    "--q: joint '{name}': {} is outside its limits [{}, {}]",
                    value.trim(),
                    show(range.lower),
                    show(range.upper)
                );
            }
            q[m] = v;
        }
        configs.push(q.clone());
    }
    let start = std::time::Instant::now();
    let mut phys = PhysicalRobot::new(&robot, &params, SimSettings::default())?;
    let mut out = String::new();
    writeln!(
        out,
        "rig sim: robot '{}', preset {}, {} configuration(s); built and homed in {:.1} ms\n",
        robot.name(),
        args.preset,
        configs.len(),
        start.elapsed().as_secs_f64() * 1e3
    )?;
    let ends = robot.leaf_links();
    for (i, q) in configs.iter().enumerate() {
        let t = std::time::Instant::now();
        let r = phys.move_to(q)?;
        let elapsed = t.elapsed().as_secs_f64() * 1e3;
        let fk = robot.root_from_links(q);
        writeln!(
            out,
            "configuration {}: {}\n  moved in {} steps, settled in {} steps ({} pass{}), {:.1} ms",
            i + 1,
            (0..robot.dof())
                .map(|m| {
                    let j = robot.movable(m);
                    if j.kind.is_rotary() {
                        format!("{}={:.3}deg", j.name, q[m].to_degrees())
                    } else {
                        format!("{}={:.3}mm", j.name, q[m] * 1e3)
                    }
                })
                .collect::<Vec<_>>()
                .join(", "),
            r.move_steps,
            r.settle_steps,
            r.passes,
            if r.passes == 1 { "" } else { "es" },
            elapsed
        )?;
        writeln!(
            out,
            "  {:<16} {:>10} {:>10} {:>10} {:>14} {:>16}",
            "end link", "x_mm", "y_mm", "z_mm", "from_kin_um", "from_kin_urad"
        )?;
        for &e in &ends {
            let p = r.root_from_link[e].translation.vector;
            let d = (p - fk[e].translation.vector).norm();
            let rot = (fk[e].rotation.inverse() * r.root_from_link[e].rotation)
                .imag()
                .norm()
                * 2.0;
            writeln!(
                out,
                "  {:<16} {:>10.4} {:>10.4} {:>10.4} {:>14.2} {:>16.2}",
                robot.links()[e].name,
                p.x * 1e3,
                p.y * 1e3,
                p.z * 1e3,
                d * 1e6,
                rot * 1e6
            )?;
        }
        writeln!(
            out,
            "  {:<16} {:>14} {:>14} {:>16}",
            "joint", "encoder", "link side", "link - encoder"
        )?;
        for m in 0..robot.dof() {
            let j = robot.movable(m);
            let (scale, unit, dunit, dscale) = if j.kind.is_rotary() {
                (180.0 / std::f64::consts::PI, "deg", "urad", 1e6)
            } else {
                (1e3, "mm", "um", 1e6)
            };
            writeln!(
                out,
                "  {:<16} {:>10.4} {:<3} {:>10.4} {:<3} {:>12.2} {}",
                j.name,
                tidy(r.encoder[m] * scale, 4),
                unit,
                tidy(r.link_side[m] * scale, 4),
                unit,
                tidy((r.link_side[m] - r.encoder[m]) * dscale, 2),
                dunit
            )?;
        }
        writeln!(out)?;
    }
    Ok(out)
}

fn scenario(args: &ScenarioArgs) -> Result<String> {
    use rig::experiment::runner::{RunOptions, run};
    let path = rig::experiment::scenario::resolve(&args.file);
    let set = rig::experiment::scenario::load(&path)?;
    mesh_note(&set.points[0].robot_path, &set.points[0].robot);
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(&set.name));
    // Refuse a destination that cannot take the report before spending the run on it.
    rig::report::output::check_report_destination(&out_dir)?;
    let start = std::time::Instant::now();
    let result = run(
        &set,
        RunOptions {
            threads: args.threads,
            progress: true,
        },
    )?;
    let summary = rig::report::summarize(&set, &result);
    // `write` refuses a run in which a method never succeeded (report::check_successes).
    rig::report::write(&set, &result, &summary, &out_dir)?;
    let mut out = rig::report::tables(&summary);
    writeln!(
        out,
        "\nwrote {} (summary.json, trials.csv, data/, truth.urdf, calibrated_*.urdf{}) in {:.1} s",
        out_dir.display(),
        if set.sweep.is_some() { ", *.svg" } else { "" },
        start.elapsed().as_secs_f64()
    )?;
    Ok(out)
}

fn design(args: &DesignArgs) -> Result<String> {
    use rig::experiment::design::study;
    let start = std::time::Instant::now();
    let path = rig::experiment::scenario::resolve(&args.file);
    let set = rig::experiment::scenario::load(&path)?;
    let s = &set.points[0];
    mesh_note(&s.robot_path, &s.robot);
    if let Some(t) = args.target_mm
        && !check::within(t, 1e-6, 1e6)
    {
        bail!(
            "--target-mm must be a positive number of mm, at most 1e6 (got {})",
            check::show(t)
        );
    }
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(format!("{}_design", s.name)));
    let report = rig::report::output::ReportDir::create(&dir, "design")?;
    let fractions: Vec<f64> = (1..=10).map(|i| i as f64 / 10.0).collect();
    let counts = [4, 6, 8, 10, 12, 16, 20, 25, 30, 40];
    let d = study(s, &fractions, &counts, args.target_mm.map(|t| t * 1e-3));
    let mm = |p: &rig::experiment::design::Prediction| match (p.bound_rms_m, p.all_visible) {
        (Some(b), true) => format!("{:.4}", b * 1e3),
        (Some(b), false) => format!("({:.4}) plates lost", b * 1e3),
        (None, _) => "not identifiable".to_string(),
    };
    let mut out = String::new();
    writeln!(
        out,
        "rig design: scenario '{}' ({} samples per joint planned{}): predicted RMS held-out position error (Cramér–Rao bound, mm) {}\n",
        s.name,
        s.plan.samples_per_joint,
        if set.sweep.is_some() {
            "; the sweep is ignored"
        } else {
            ""
        },
        mm(&d.planned)
    )?;
    writeln!(
        out,
        "against each joint's range (fraction of its limits; the other joints as planned):"
    )?;
    write!(out, "{:>8}", "fraction")?;
    for t in &d.joints {
        write!(out, " {:>20}", t.joint)?;
    }
    writeln!(out)?;
    for (i, f) in fractions.iter().enumerate() {
        write!(out, "{f:>8.1}")?;
        for t in &d.joints {
            let r = &t.rows[i];
            let cell = format!(
                "±{:.0}{} {}",
                (r.hi - r.lo) / 2.0,
                t.unit,
                mm(&r.prediction)
            );
            write!(out, " {cell:>20}")?;
        }
        writeln!(out)?;
    }
    writeln!(out, "\nagainst samples per joint (ranges as planned):")?;
    for (n, p) in &d.samples {
        writeln!(out, "  M = {n:>3}: {}", mm(p))?;
    }
    let series: Vec<(String, Vec<(f64, f64)>)> = d
        .joints
        .iter()
        .map(|t| {
            (
                t.joint.clone(),
                t.rows
                    .iter()
                    .filter_map(|r| {
                        Some((
                            r.fraction,
                            r.prediction
                                .bound_rms_m
                                .filter(|_| r.prediction.all_visible)?
                                * 1e3,
                        ))
                    })
                    .collect(),
            )
        })
        .collect();
    report.write(
        "bound_vs_range.svg",
        rig::report::plot_series(
            &format!("{}: predicted RMS error against each joint's range", s.name),
            "range (fraction of the joint's limits)",
            "Cramér–Rao bound (mm)",
            &series,
        )?
        .as_bytes(),
    )?;
    report.write(
        "bound_vs_samples.svg",
        rig::report::plot_series(
            &format!("{}: predicted RMS error against samples per joint", s.name),
            "samples per joint",
            "Cramér–Rao bound (mm)",
            &[(
                "bound".to_string(),
                d.samples
                    .iter()
                    .filter_map(|(n, p)| Some((*n as f64, p.bound_rms_m? * 1e3)))
                    .collect(),
            )],
        )?
        .as_bytes(),
    )?;
    let mut files = vec!["bound_vs_range.svg, bound_vs_samples.svg".to_string()];
    if let Some(r) = &d.recommendation {
        writeln!(
            out,
            "\n{} for {:.3} mm: M = {}, predicted {}",
            if r.reached {
                "recommended plan"
            } else {
                "target not reachable; best plan found"
            },
            r.target_m * 1e3,
            r.samples_per_joint,
            mm(&r.prediction)
        )?;
        // The `[plan]` snippet, written by the toml crate so that any joint name is quoted as
        // TOML needs.
        let mut joints = toml::Table::new();
        for (name, unit, lo, hi) in &r.ranges {
            writeln!(out, "  {name:<14} [{lo:.1}, {hi:.1}] {unit}")?;
            let mut joint = toml::Table::new();
            joint.insert(
                format!("range_{unit}"),
                toml::Value::Array(vec![toml::Value::Float(*lo), toml::Value::Float(*hi)]),
            );
            joints.insert(name.clone(), toml::Value::Table(joint));
        }
        let mut plan = toml::Table::new();
        plan.insert(
            "samples_per_joint".into(),
            toml::Value::Integer(r.samples_per_joint as i64),
        );
        plan.insert("joints".into(), toml::Value::Table(joints));
        let mut root = toml::Table::new();
        root.insert("plan".into(), toml::Value::Table(plan));
        let snippet = format!(
            "# rig design: plan for a {:.3} mm RMS held-out error (predicted {})\n{}",
            r.target_m * 1e3,
            mm(&r.prediction),
            toml::to_string(&root)?
        );
        // The plan as joint configurations a user can command.
        let mut plan_s = s.clone();
        plan_s.plan = r.plan.clone();
        let cmds = rig::experiment::runner::commands(&plan_s);
        let mut csv = csv::Writer::from_writer(Vec::new());
        let mut header = vec!["group".to_string(), "sample".to_string()];
        header.extend(s.robot.movable_names().iter().map(|n| n.to_string()));
        csv.write_record(&header)?;
        for c in &cmds {
            let mut row = vec![
                match c.group {
                    Group::Joint(m) => s.robot.movable(m).name.clone(),
                    Group::Test => "test".to_string(),
                },
                c.id.to_string(),
            ];
            row.extend(c.q.iter().map(|v| v.to_string()));
            csv.write_record(&row)?;
        }
        report.write("plan.csv", &csv.into_inner()?)?;
        report.write("plan.toml", snippet.as_bytes())?;
        files.push("plan.csv, plan.toml".to_string());
        if let Some(trials) = args.confirm {
            let mut confirm = set.clone();
            confirm.sweep = None;
            let mut p = plan_s.clone();
            p.trials = trials;
            p.methods = vec![
                rig::experiment::scenario::Method::Point,
                rig::experiment::scenario::Method::Refined,
            ];
            confirm.points = vec![p];
            let result = rig::experiment::runner::run(
                &confirm,
                rig::experiment::runner::RunOptions {
                    threads: None,
                    progress: true,
                },
            )?;
            let summary = rig::report::summarize(&confirm, &result);
            rig::report::check_successes(&summary)?;
            writeln!(
                out,
                "\nMonte Carlo of the recommended plan ({trials} trials):"
            )?;
            for m in &summary.points[0].methods {
                writeln!(
                    out,
                    "  {:<8} RMS held-out error {} mm against the truth (bound {})",
                    m.method,
                    opt_mm(m.truth_position_mm.map(|f| f.rms)),
                    opt_mm(summary.points[0].bound_rms_mm)
                )?;
            }
        }
    }
    report.write(
        "design.json",
        (serde_json::to_string_pretty(&d)? + "\n").as_bytes(),
    )?;
    files.push("design.json".to_string());
    report.commit()?;
    writeln!(
        out,
        "\nwrote {} ({}) in {:.1} s",
        dir.display(),
        files.join(", "),
        start.elapsed().as_secs_f64()
    )?;
    Ok(out)
}

fn opt_mm(v: Option<f64>) -> String {
    v.map_or("-".to_string(), |v| format!("{v:.4}"))
}

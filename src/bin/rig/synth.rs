//! `rig synth`: synthetic measurements of a perturbed robot ([`synthesize`]) written as a
//! measurement file, with the true robot beside it.

use std::path::PathBuf;

use anyhow::{Result, bail};

use crate::args::{CameraArg, LayoutArg, MeshesArg, SynthArgs, UnitsArg};
use crate::load;
use rig::experiment::synth::{SynthProblem, SynthSpec, synthesize};
use rig::measure::instrument::Instrument;
use rig::measure::measurement::{FileFormat, Layout};
use rig::measure::observe::{MeasurementSystem, ObservationModel};
use rig::measure::render::RenderSettings;
use rig::measure::tracker::Tracker;
use rig::model::robot::Robot;
use rig::model::urdf;
use rig::report::output::{Destination, Outputs};
use rig::truth::perturb::PerturbationSpec;

pub fn run(args: &SynthArgs) -> Result<String> {
    let mut spec = spec(args);
    spec.targets = args
        .targets
        .iter()
        .map(|t| load::target(t))
        .collect::<Result<_>>()?;
    // None of the files written may be the URDF read (`--out robot.urdf`, or `--out head.csv`
    // beside an input `head_true.urdf`).
    let paths = OutputPaths::of(&args.out);
    let mut outputs = vec![
        Destination::File(&args.out),
        Destination::File(&paths.truth),
    ];
    if spec.targets.iter().any(|t| t.link_from_target.is_some()) {
        outputs.push(Destination::File(&paths.nominal));
    }
    rig::report::output::check_destinations(&outputs, std::slice::from_ref(&args.urdf))?;
    let nominal = load::urdf_with_meshes(&args.urdf, args.meshes == MeshesArg::Load)?;
    let couplings = load::couplings(&args.couplings, &nominal)?;
    if let Some(home) = &args.home {
        let mut configs =
            crate::sim::configurations(&nominal, std::slice::from_ref(home), "--home", &couplings)?;
        spec.home = configs.pop();
    }
    if let Err(msg) = spec.validate() {
        bail!("invalid option: {msg}");
    }
    // A noise flag the chosen measurement does not use is refused rather than ignored.
    if args.noise_mm.is_some() && args.camera != CameraArg::None {
        bail!(
            "--noise-mm is the point noise of --camera none; --camera {} has its own (--noise-px for gaussian)",
            camera_name(args.camera)
        );
    }
    if args.noise_px.is_some() && args.camera != CameraArg::Gaussian {
        bail!(
            "--noise-px is the image noise of --camera gaussian; --camera {} does not use it",
            camera_name(args.camera)
        );
    }
    let problem = synthesize(&nominal, &spec).map_err(|e| match e {
        rig::experiment::synth::SynthError::Target(t) => anyhow::anyhow!("--target: {t}"),
        other => other.into(),
    })?;
    let format = FileFormat {
        layout: match args.layout {
            LayoutArg::Long => Layout::Long,
            LayoutArg::Wide => Layout::Wide,
        },
        millimetres_degrees: args.units == UnitsArg::MmDeg,
        couplings,
    };
    if format.layout == Layout::Wide
        && matches!(args.camera, CameraArg::Gaussian | CameraArg::Render)
    {
        bail!(
            "--layout wide carries positions only, and the camera measures plates with their orientations: use --layout long, or --camera tracker or none"
        );
    }
    let (truth_path, nominal_path) = write_files(args, &problem, nominal.links().len(), &format)?;
    let mut line = summary_line(args, &spec, &nominal, &problem, &truth_path);
    line.push_str(&format_line(&format, &problem));
    if let Some(p) = nominal_path {
        line.push_str(&format!(
            "and the nominal robot with its targets {} (the URDF to identify it with)
",
            p.display()
        ));
    }
    Ok(line)
}

/// The library's specification of the flags (mm and degrees as the perturbation takes them).
fn spec(args: &SynthArgs) -> SynthSpec {
    SynthSpec {
        seed: args.seed,
        noise_m: args.noise_mm.unwrap_or(0.0) * 1e-3,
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
        home: None,
        instrument: match args.camera {
            CameraArg::None => None,
            CameraArg::Gaussian => Some(camera(ObservationModel::Gaussian {
                sigma_px: noise_px(args),
            })),
            CameraArg::Render => Some(camera(ObservationModel::Render(RenderSettings::default()))),
            CameraArg::Tracker => Some(Instrument::Tracker(Tracker::default())),
        },
        targets: Vec::new(),
    }
}

/// The image noise of the gaussian camera: `--noise-px`, else the paper's.
fn noise_px(args: &SynthArgs) -> f64 {
    args.noise_px.unwrap_or(rig::measure::paper::IMAGE_NOISE_PX)
}

/// The spelling of `--camera`'s value.
fn camera_name(c: CameraArg) -> &'static str {
    match c {
        CameraArg::None => "none",
        CameraArg::Gaussian => "gaussian",
        CameraArg::Render => "render",
        CameraArg::Tracker => "tracker",
    }
}

fn camera(model: ObservationModel) -> Instrument {
    Instrument::Camera(Box::new(MeasurementSystem::paper(model)))
}

/// The files written beside the measurement file `out`: the true robot
/// (`<stem>_true.urdf`) and the nominal robot with its targets' links (`<stem>_nominal.urdf`).
struct OutputPaths {
    truth: PathBuf,
    nominal: PathBuf,
}

impl OutputPaths {
    fn of(out: &std::path::Path) -> OutputPaths {
        let stem = out
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_else(|| "data".to_string());
        OutputPaths {
            truth: out.with_file_name(format!("{stem}_true.urdf")),
            nominal: out.with_file_name(format!("{stem}_nominal.urdf")),
        }
    }
}

/// Writes the measurement file and the true robot beside it (`<stem>_true.urdf`), and the
/// nominal robot with its targets' links (`<stem>_nominal.urdf`) when targets added links to the
/// `given_links` of the URDF given; returns both paths.
fn write_files(
    args: &SynthArgs,
    problem: &SynthProblem,
    given_links: usize,
    format: &FileFormat,
) -> Result<(PathBuf, Option<PathBuf>)> {
    let mut csv = Vec::new();
    problem
        .data
        .write_csv_as(&mut csv, &problem.truth, format)?;
    let OutputPaths {
        truth: truth_path,
        nominal,
    } = OutputPaths::of(&args.out);
    // The true robot as it stands in the measurement frame, so that `identify --truth` compares
    // like with like. Everything is made before anything is written; then both files or neither.
    let truth_in_world = problem
        .truth
        .in_measurement_frame(&problem.world_from_root)?;
    let mut files = Outputs::new();
    files.add(&args.out, &csv)?;
    files.add(&truth_path, urdf::to_string(&truth_in_world)?.as_bytes())?;
    // Targets with offsets are links the given URDF lacks: `rig identify` needs them.
    let nominal_path = (problem.nominal.links().len() != given_links).then_some(nominal);
    if let Some(path) = &nominal_path {
        files.add(path, urdf::to_string(&problem.nominal)?.as_bytes())?;
    }
    files.commit()?;
    Ok((truth_path, nominal_path))
}

/// How the file is written, when not the default: layout, units, couplings.
fn format_line(format: &FileFormat, problem: &SynthProblem) -> String {
    let mut parts = Vec::new();
    if format.layout == Layout::Wide {
        let covariances = match problem.data.has_covariance() {
            true => ", no covariances: rig identify --tracker (or --noise-mm) gives them",
            false => "",
        };
        parts.push(format!(
            "wide layout (one row per configuration, positions only{covariances})"
        ));
    }
    if format.millimetres_degrees {
        parts.push("points in mm, revolute joints in degrees, prismatic ones in mm".to_string());
    }
    if !format.couplings.is_empty() {
        parts.push(format!(
            "joint values the controller's: read them with --couple {}",
            format
                .couplings
                .texts()
                .iter()
                .map(|t| format!("'{}'", t.replace(' ', "")))
                .collect::<Vec<_>>()
                .join(" --couple ")
        ));
    }
    match parts.is_empty() {
        true => String::new(),
        false => format!("the file: {}\n", parts.join("; ")),
    }
}

/// What `rig synth` prints: the files written and what they hold.
fn summary_line(
    args: &SynthArgs,
    spec: &SynthSpec,
    nominal: &Robot,
    problem: &SynthProblem,
    truth_path: &std::path::Path,
) -> String {
    let ends: Vec<&str> = problem
        .ends
        .iter()
        .map(|&e| problem.truth.link(e).name.as_str())
        .collect();
    let noise = match args.camera {
        CameraArg::None => format!("point noise {} mm", args.noise_mm.unwrap_or(0.0)),
        CameraArg::Gaussian => format!("stereo camera, image noise {} px", noise_px(args)),
        CameraArg::Render => "stereo camera, rendered images".to_string(),
        CameraArg::Tracker => "laser tracker".to_string(),
    };
    let rows = problem.views_measured();
    let possible = problem.views_commanded();
    let seen = if rows < possible {
        let what = if args.camera == CameraArg::Tracker {
            "reflector"
        } else {
            "plate"
        };
        format!("; {rows} of {possible} {what} views measured")
    } else {
        String::new()
    };
    format!(
        "wrote {} ({} calibration samples per joint for {} joints, {} test configurations, ends {}, {noise}, seed {}{seen}) and the true robot {}\n",
        args.out.display(),
        spec.samples_per_joint,
        nominal.dof(),
        spec.test_samples,
        ends.join(", "),
        args.seed,
        truth_path.display()
    )
}

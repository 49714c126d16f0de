//! `rig init`: a scenario file for a robot ([`rig::experiment::init`] makes every choice and
//! writes the text); this module finds the paths, refuses a destination it must not write, reads
//! the text back through the scenario loader and writes it atomically.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result, bail};

use crate::args::{InitArgs, MeshesArg};
use crate::load;
use rig::check;
use rig::experiment::init::{self, InitInstrument, Invocation, PlanChoice};
use rig::model::robot::Robot;
use rig::report::output::{self, Destination, Outputs};

pub fn run(args: &InitArgs) -> Result<String> {
    let start = Instant::now();
    let instrument = if args.camera {
        InitInstrument::Camera
    } else {
        InitInstrument::Tracker
    };
    let shown = check::escape(&args.urdf.display().to_string()).into_owned();
    let (robot, mesh_files, packages) = read_robot(args)?;
    let out = match &args.out {
        Some(o) => o.clone(),
        None => PathBuf::from(format!("{}_{}.toml", stem(&args.urdf), instrument.name())),
    };
    let mut inputs = vec![args.urdf.clone()];
    inputs.extend(mesh_files);
    output::check_destinations(&[Destination::File(&out)], &inputs)?;
    if !args.force && std::fs::symlink_metadata(&out).is_ok() {
        bail!(
            "{}: exists; give --force to replace it, or --out another file",
            check::escape(&out.display().to_string())
        );
    }
    let out_dir = folder_of(&out)?;
    let robot_in_file = relative(&out_dir, &args.urdf)?;
    let packages = (packages.iter())
        .map(|(name, dir)| Ok((name.clone(), relative(&out_dir, dir)?)))
        .collect::<Result<Vec<_>>>()?;
    let name = init::plain_name_from(&stem(&out));
    let setup = init::set_up(&robot, args.target.as_deref(), instrument)
        .with_context(|| format!("{shown}: rig init cannot set this robot up"))?;
    let command = command_line(args, instrument);
    let invocation = Invocation {
        command: &command,
        robot_in_file: &robot_in_file,
        name: &name,
        trials: args.trials,
        meshes_ignored: args.meshes == MeshesArg::Ignore,
        packages,
    };
    let text = init::scenario_text(&setup, &invocation);
    init::check_loads(&text, &out).with_context(|| {
        format!(
            "{shown}: rig init cannot set this robot up: the scenario it would write does not load"
        )
    })?;
    let mut outputs = Outputs::new();
    // Without --force, a file made meanwhile is not replaced either.
    match args.force {
        true => outputs.add(&out, text.as_bytes())?,
        false => outputs.add_new(&out, text.as_bytes())?,
    }
    outputs.commit()?;
    Ok(summary(&setup, &out, start.elapsed().as_secs_f64()))
}

/// A path's file stem, or `robot`.
fn stem(path: &Path) -> String {
    path.file_stem()
        .map_or_else(|| "robot".into(), |s| s.to_string_lossy().into_owned())
}

/// The robot with its meshes read as the scenario will read them (unless --meshes ignore), the
/// mesh files, and the packages whose folders were guessed ([`init::packages`]).
fn read_robot(args: &InitArgs) -> Result<(Robot, Vec<PathBuf>, BTreeMap<String, PathBuf>)> {
    if args.meshes == MeshesArg::Ignore {
        let (robot, files) = load::urdf_with_mesh_files(&args.urdf, false)?;
        return Ok((robot, files, BTreeMap::new()));
    }
    let bare = rig::model::urdf::load(&args.urdf)?;
    let mut paths = rig::model::mesh::MeshPaths {
        urdf_dir: args.urdf.parent().unwrap_or(Path::new(".")).to_path_buf(),
        packages: BTreeMap::new(),
        ros_package_path: std::env::var_os("ROS_PACKAGE_PATH")
            .map(|v| rig::model::mesh::MeshPaths::split_ros_package_path(&v))
            .unwrap_or_default(),
    };
    let packages = init::packages::guess_packages(&bare, &paths);
    if bare.mesh_count() == 0 {
        let (robot, files) = load::urdf_with_mesh_files(&args.urdf, false)?;
        return Ok((robot, files, packages));
    }
    paths.packages = packages.clone();
    let (robot, files) = rig::model::mesh::load(&bare, &paths).map_err(|e| {
        anyhow::anyhow!(
            "{}: {e}; set ROS_PACKAGE_PATH, or --meshes ignore skips meshes",
            check::escape(&args.urdf.display().to_string())
        )
    })?;
    Ok((robot, files, packages))
}

/// The folder of the scenario file `out`, which must exist, as an absolute path.
fn folder_of(out: &Path) -> Result<PathBuf> {
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::canonicalize(&dir).with_context(|| {
        format!(
            "{}: the scenario's folder must exist (make it first)",
            check::escape(&dir.display().to_string())
        )
    })
}

/// `path` as a scenario in the folder `dir` (absolute) names it.
fn relative(dir: &Path, path: &Path) -> Result<String> {
    let abs = std::fs::canonicalize(path)
        .with_context(|| check::escape(&path.display().to_string()).into_owned())?;
    init::relative_path(dir, &abs).with_context(|| {
        format!(
            "{} and {} share no root, so the scenario cannot name it relative to its folder",
            dir.display(),
            abs.display()
        )
    })
}

/// The command line as the file's header shows it (without --out and --force).
fn command_line(args: &InitArgs, instrument: InitInstrument) -> String {
    let mut c = format!("rig init {} --{}", args.urdf.display(), instrument.name());
    if let Some(t) = &args.target {
        c.push_str(&format!(" --target {t}"));
    }
    if args.trials != 20 {
        c.push_str(&format!(" --trials {}", args.trials));
    }
    if args.meshes == MeshesArg::Ignore {
        c.push_str(" --meshes ignore");
    }
    check::escape(&c).into_owned()
}

/// What `rig init` prints: the choices, and how to run the scenario.
fn summary(s: &init::Setup, out: &Path, seconds: f64) -> String {
    let plan = match s.plan {
        PlanChoice::VisibleJoints => "joint by joint, each over its visible range",
        PlanChoice::VisiblePoses => "configurations where the target is measurable (poses)",
    };
    let shown = check::escape(&out.display().to_string()).into_owned();
    let note = if s.massless {
        format!(
            "note      {}\n",
            init::MASSLESS
                .strip_prefix("Note: ")
                .unwrap_or(init::MASSLESS)
        )
    } else {
        String::new()
    };
    note + &format!(
        "target    {} on {} ({}), {} mm across {}'s axis, {} mm from the nearest axis ({})\n\
         instrument {} at {} mm\n\
         plan      {plan}: {} calibrated joint(s){}\n\
         methods   {}\n\
         wrote {shown} in {seconds:.2} s; run it with: rig scenario {shown}\n",
        s.placed.target_name,
        s.link,
        if s.link_given {
            "--target"
        } else {
            "where the arm ends"
        },
        check::show(s.placed.across_m * 1e3),
        s.placed.last_joint,
        check::show((s.placed.nearest_axis.1 * 1e3 * 10.0).round() / 10.0),
        s.placed.nearest_axis.0,
        s.instrument.name(),
        check::show(s.placed.distance_m * 1e3),
        s.calibrated.len(),
        if s.held.is_empty() {
            String::new()
        } else {
            format!(", held {}", s.held.join(", "))
        },
        s.methods().join(", "),
    )
}

//! `rig identify`: a robot's kinematic parameters from a measurement file, scored against the
//! test rows and, when given, the true robot; printed and written by
//! [`rig::report::identify`].

use std::path::Path;

use anyhow::{Context, Result, bail};
use nalgebra::Isometry3;

use crate::args::IdentifyArgs;
use crate::load;
use rig::experiment::scenario::Method;
use rig::identify::Identification;
use rig::measure::measurement::{Group, MeasurementSet, ReadOptions};
use rig::model::coupling::Couplings;
use rig::model::cpc::CpcModel;
use rig::model::robot::{LinkIndex, Robot};
use rig::report::deploy::Calibrated;
use rig::report::identify::IdentifyOutcome;
use rig::report::output::{self, Destination};
use rig::score::{self, InvariantComparison, TruthScore};

/// `robot` with the `--target` links added (each named: the measurement file's `end`).
fn with_targets(robot: Robot, texts: &[String]) -> Result<Robot> {
    if texts.is_empty() {
        return Ok(robot);
    }
    let targets = (texts.iter())
        .map(|t| {
            let target = load::target(t)?;
            if target.name.is_none() {
                bail!("--target {t}: name it as the measurement file's end column does: NAME=LINK[,X,Y,Z]");
            }
            Ok(target)
        })
        .collect::<Result<Vec<_>>>()?;
    let (robot, _) = rig::model::target::attach(&robot, &targets)
        .map_err(|e| anyhow::anyhow!("--target: {e}"))?;
    Ok(robot)
}

pub fn run(args: &IdentifyArgs) -> Result<String> {
    if let Some(dir) = &args.out {
        if dir.exists() && !dir.is_dir() {
            bail!("--out {}: exists and is not a directory", dir.display());
        }
        // Neither file may be one of the inputs (`--urdf DIR/calibrated.urdf --out DIR`, the
        // natural way to iterate a calibration, would replace its own input).
        let files = rig::report::identify::file_paths(dir);
        let mut inputs = vec![args.urdf.clone(), args.data.clone()];
        inputs.extend(args.truth.clone());
        let destinations: Vec<Destination> = files
            .all()
            .into_iter()
            .map(|p| Destination::File(p))
            .collect();
        output::check_destinations(&destinations, &inputs)?;
    }
    check_noise_flags(args)?;
    let nominal = with_targets(load::urdf(&args.urdf)?, &args.targets)?;
    let method = Method::from(args.method);
    let couplings = load::couplings(&args.couplings, &nominal)?;
    let mut data = read_data(&args.data, &nominal, method, &couplings)?;
    check_targets_measured(args, &nominal, &data)?;
    with_noise(&mut data, args)?;
    let (identification, refinement) =
        rig::identify::run(method, &nominal, &data).with_context(|| {
            let data = args.data.display();
            format!("{data}: cannot identify '{}'", nominal.name())
        })?;
    let invariants = invariants(&nominal, &identification)?;
    // One prediction of every sample serves the test score and the residuals.
    let predicted = score::identification_points(&identification, &nominal, &data);
    let model = &identification.model;
    let test = (predicted.as_ref())
        .and_then(|p| score::against_test_points_with(model, &nominal, &data, |i, _| p[i].clone()));
    let residuals = (predicted.as_ref()).map(|p| score::row_residuals(model, &nominal, &data, p));
    let truth = match &args.truth {
        Some(path) => Some((
            path.display().to_string(),
            truth_score(path, args, &nominal, &data, &identification)?,
        )),
        None => None,
    };
    let export = |e: &dyn std::fmt::Display| {
        let urdf = args.urdf.display();
        anyhow::anyhow!(
            "{urdf}: cannot export the calibrated URDF of '{}': {e}",
            nominal.name()
        )
    };
    let calibrated = identification
        .model
        .to_robot(&nominal)
        .map_err(|e| export(&e))?;
    let calibrated = Calibrated::new(&calibrated, &nominal).map_err(|e| export(&e))?;
    let outcome = IdentifyOutcome {
        method,
        data_file: args.data.display().to_string(),
        identification,
        refinement,
        invariants,
        test,
        truth,
        residuals,
        couplings: couplings.texts(),
    };
    let written = (args.out.as_deref())
        .map(|dir| rig::report::identify::write_files(dir, &nominal, &outcome, &calibrated))
        .transpose()?;
    Ok(rig::report::identify::text(
        &nominal,
        &data,
        &outcome,
        &calibrated,
        written.as_ref(),
    ))
}

/// Refuses a `--target` the data never measure: it could not be identified.
fn check_targets_measured(
    args: &IdentifyArgs,
    nominal: &Robot,
    data: &MeasurementSet,
) -> Result<()> {
    for t in &args.targets {
        let name = t.split_once('=').map_or(t.as_str(), |(n, _)| n.trim());
        let measured =
            (data.samples.iter().flat_map(|s| &s.points)).any(|p| nominal.link(p.end).name == name);
        if !measured {
            bail!(
                "--target {t}: {} measures no end '{name}': a target the data do not measure cannot be identified (check its name against the file's end column or END_x headers)",
                args.data.display()
            );
        }
    }
    Ok(())
}

/// The measurement file, which must have what `method` needs.
fn read_data(
    path: &Path,
    nominal: &Robot,
    method: Method,
    couplings: &Couplings,
) -> Result<MeasurementSet> {
    let options = ReadOptions {
        couplings: couplings.clone(),
        ..ReadOptions::default()
    };
    let data = MeasurementSet::read_csv_with(path, nominal, &options)?;
    if method.needs_orientation() && !data.has_orientation() {
        bail!(
            "{}: method '{}' needs the plate orientation columns qw, qx, qy, qz on every row",
            path.display(),
            method.name()
        );
    }
    Ok(data)
}

/// Refuses a noise flag out of its range, before anything is read.
fn check_noise_flags(args: &IdentifyArgs) -> Result<()> {
    if let Some(mm) = args
        .noise_mm
        .filter(|mm| !rig::check::within(*mm, 1e-6, 100.0))
    {
        bail!("--noise-mm {mm}: give a standard deviation from 1e-6 to 100 mm");
    }
    if let Some(px) = args
        .camera_noise_px
        .filter(|px| !rig::check::within(*px, 1e-6, 100.0))
    {
        bail!("--camera-noise-px {px}: give a standard deviation from 1e-6 to 100 px");
    }
    Ok(())
}

/// Gives the points the covariance of the instrument `--tracker` or `--noise-mm` names.
fn with_noise(data: &mut MeasurementSet, args: &IdentifyArgs) -> Result<()> {
    let source = args.data.display().to_string();
    if let Some(text) = &args.tracker {
        let numbers = (text.split(','))
            .map(|v| rig::check::parse_f64(v.trim()).ok().filter(|v| *v >= 0.0 && *v <= 1e5))
            .collect::<Option<Vec<f64>>>()
            .filter(|v| v.len() == 3 && v.iter().any(|x| *x > 0.0))
            .with_context(|| format!("--tracker {text}: give UM,PPM,URAD, three numbers from 0 to 1e5, not all 0 (e.g. 5,1,3)"))?;
        let tracker = rig::measure::tracker::Tracker {
            range_noise_m: numbers[0] * 1e-6,
            range_noise_per_m: numbers[1] * 1e-6,
            angle_noise_rad: numbers[2] * 1e-6,
            ..Default::default()
        };
        data.assign_covariances(
            &source,
            |p| Ok(tracker.covariance(&p.point_in_world.coords)),
        )?;
    }
    if let Some(mm) = args.noise_mm {
        let c = nalgebra::Matrix3::identity() * (mm * 1e-3).powi(2);
        data.assign_covariances(&source, |_| Ok(c))?;
    }
    if let Some(px) = args.camera_noise_px {
        let camera = rig::measure::observe::MeasurementSystem::paper(
            rig::measure::observe::ObservationModel::Gaussian { sigma_px: px },
        );
        data.assign_covariances(&source, |p| {
            let rotation = p.world_from_plate_rotation.ok_or("--camera-noise-px needs the plate's orientation (qw, qx, qy, qz) on every row, in the long layout (the wide one carries positions only): a plate's point covariance depends on how it faces the cameras")?;
            let pose = nalgebra::Isometry3::from_parts(p.point_in_world.coords.into(), rotation);
            camera.plate_point_covariance(&pose, px).ok_or_else(|| "the plate is not in view of both cameras of the paper's stereo rig (the measurement frame is the rig's, as in rig synth --camera and the camera scenarios)".to_string())
        })?;
    }
    Ok(())
}

/// Consecutive axes of the identified model against the nominal robot's.
fn invariants(nominal: &Robot, id: &Identification) -> Result<Vec<InvariantComparison>> {
    let end_links: Vec<LinkIndex> = (id.model.ends.iter())
        .map(|e| {
            nominal
                .link_index(&e.name)
                .with_context(|| format!("end '{}' is not a link of '{}'", e.name, nominal.name()))
        })
        .collect::<Result<_>>()?;
    let nominal_model = CpcModel::from_robot(nominal, &Isometry3::identity(), &end_links)?;
    // A held joint keeps its nominal: its axes tell nothing of the data.
    let mut pairs = score::compare_invariants(&nominal_model, &id.model);
    pairs.retain(|p| !id.held.iter().any(|h| h.joint == p.joint));
    Ok(pairs)
}

/// The identified model scored against the true robot of `path` at the data's test
/// configurations; the true robot must have the nominal one's movable joints and the data's
/// ends.
fn truth_score(
    path: &Path,
    args: &IdentifyArgs,
    nominal: &Robot,
    data: &MeasurementSet,
    id: &Identification,
) -> Result<TruthScore> {
    let truth = load::urdf(path)?;
    if truth.movable_names() != nominal.movable_names() {
        bail!(
            "{}: its movable joints ({}) differ from those of {} ({})",
            path.display(),
            truth.movable_names().join(", "),
            args.urdf.display(),
            nominal.movable_names().join(", ")
        );
    }
    let links: Vec<LinkIndex> = (id.model.ends.iter())
        .map(|e| {
            truth.link_index(&e.name).with_context(|| {
                let path = path.display();
                format!("{path}: no link '{}' (an end in the data)", e.name)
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
    Ok(score::against_truth(&id.model, &truth_model, &configs))
}

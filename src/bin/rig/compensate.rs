//! `rig compensate`: a saved model ([`rig::report::predict::SavedModel`]) turned into a robot
//! program for a file of target points ([`rig::experiment::program`]), printed and, with
//! `--out`, written.

use anyhow::{Result, bail};
use nalgebra::Isometry3;

use crate::args::{ApproachArg, CompensateArgs, FrameArg};
use rig::experiment::plan::Approach;
use rig::experiment::program::{self, ProgramTarget};
use rig::identify::Identification;
use rig::model::cpc::CpcModel;
use rig::model::robot::{Motion, Robot};
use rig::report::output::Outputs;

pub fn run(args: &CompensateArgs) -> Result<String> {
    let (saved, couplings) =
        crate::load::saved_model(&args.model, &args.targets, args.out.as_deref())?;
    let nominal = &saved.nominal;
    let model_json = args.model.join("model.json");
    let base = saved.measurement_from_base;
    let world_from_given = frame(args, base, &model_json)?;
    let id = &saved.identification;
    let targets = program::read_targets(
        &args.targets,
        &id.model,
        nominal,
        &couplings,
        &world_from_given,
    )?;
    let approach = approach(args, nominal)?;
    let file = args.targets.display().to_string();
    let hold = args.hold_orientation;
    let steps = program::program(id, nominal, &targets, &approach, hold, &file)?;
    let nominal_q = base
        .and_then(|b| nominal_commands(nominal, &id.model, &b, &targets, (&approach, hold), &file));
    let frame = match args.frame {
        FrameArg::Base => "the robot's base frame",
        FrameArg::Measurement => "the measurement frame",
    };
    let mut text = format!(
        "rig compensate: robot '{}', {} method's model from {}{}\ntargets: {}: {} in {frame}; {}\n\n",
        nominal.name(),
        saved.method,
        args.model.display(),
        match saved.couplings.is_empty() {
            true => String::new(),
            false => format!(
                ", joint values through the couplings {}",
                saved.couplings.join("; ")
            ),
        },
        args.targets.display(),
        targets.len(),
        match args.approach {
            ApproachArg::Direct => "every joint straight to each target".to_string(),
            ApproachArg::Unidirectional => format!(
                "a waypoint before each target, every joint {} deg (or {} mm) below it",
                rig::check::given(args.pre_travel_deg.unwrap_or(1.0)),
                rig::check::given(args.pre_travel_mm.unwrap_or(1.0))
            ),
        }
    );
    text.push_str(&rig::report::program::program_text(
        nominal,
        &couplings,
        &steps,
        nominal_q.as_deref(),
    ));
    text.push_str(&posture_note(id, &targets, hold, nominal_q.is_some()));

    if let Some(out) = &args.out {
        let ends: Vec<String> = id.model.ends.iter().map(|e| e.name.clone()).collect();
        let csv = rig::report::program::program_csv(nominal, &couplings, &ends, &targets, &steps)?;
        let mut files = Outputs::new();
        files.add(out, csv.as_bytes())?;
        files.commit()?;
        text.push_str(&format!("wrote {}\n", out.display()));
    }
    Ok(text)
}

/// Without taught joint values (and no held orientation), that a robot with joints to spare
/// takes the posture its inverse finds, so the difference from the nominal model's commands
/// (when there are some) includes it; and, where the chain could hold the end's orientation,
/// the flag that would.
fn posture_note(
    id: &Identification,
    targets: &[ProgramTarget],
    hold: bool,
    compared: bool,
) -> String {
    let taught = targets.iter().all(|t| t.start.is_some());
    let most = (targets.iter())
        .map(|t| id.model.chain_joints(t.end))
        .max()
        .unwrap_or(0);
    if hold || taught || most <= 3 || !compared {
        return String::new();
    }
    format!(
        "(no taught joint values: a robot with more joints than a point needs takes the posture its inverse finds, so the difference from the nominal model's commands includes posture; give every joint's value per target{})\n",
        match most >= 6 {
            true => ", and --hold-orientation",
            false => "",
        }
    )
}

/// Where the targets' frame stands in the measurement frame: the base's pose (`base`, from
/// `model_json`) or the measurement frame itself.
fn frame(
    args: &CompensateArgs,
    base: Option<Isometry3<f64>>,
    model_json: &std::path::Path,
) -> Result<Isometry3<f64>> {
    match (args.frame, base) {
        (FrameArg::Measurement, _) => Ok(Isometry3::identity()),
        (FrameArg::Base, Some(base)) => Ok(base),
        (FrameArg::Base, None) => bail!(
            "{}: no measurement_from_base (a model of an older rig): give the targets in the measurement frame (--frame measurement)",
            model_json.display()
        ),
    }
}

/// Every joint's approach: direct, or unidirectional with the flags' pre-travel (1° and 1 mm
/// unless given). A pre-travel given where it does nothing is refused.
fn approach(args: &CompensateArgs, robot: &Robot) -> Result<Vec<Approach>> {
    let given = |v: Option<f64>| v.map(rig::check::given);
    if args.approach == ApproachArg::Direct {
        if let Some(v) = given(args.pre_travel_deg).or(given(args.pre_travel_mm)) {
            bail!(
                "a pre-travel ({v}) is for --approach unidirectional: the direct approach has none"
            );
        }
        return Ok(vec![Approach::Direct; robot.dof()]);
    }
    let has = |motion| (0..robot.dof()).any(|m| robot.movable_motion(m) == motion);
    for (v, motion, flag, kind) in [
        (
            args.pre_travel_deg,
            Motion::Rotary,
            "--pre-travel-deg",
            "revolute",
        ),
        (
            args.pre_travel_mm,
            Motion::Linear,
            "--pre-travel-mm",
            "prismatic",
        ),
    ] {
        if v.is_some() && !has(motion) {
            bail!("{flag}: robot '{}' has no {kind} joint", robot.name());
        }
    }
    let deg = args.pre_travel_deg.unwrap_or(1.0);
    let mm = args.pre_travel_mm.unwrap_or(1.0);
    if !rig::check::within(deg, 1e-6, 90.0) || !rig::check::within(mm, 1e-6, 1e3) {
        bail!(
            "--pre-travel-deg must be from 1e-6 to 90 and --pre-travel-mm from 1e-6 to 1000 (got {} deg, {} mm)",
            rig::check::given(deg),
            rig::check::given(mm)
        );
    }
    Ok((0..robot.dof())
        .map(|m| Approach::Unidirectional {
            pre_travel: match robot.movable_motion(m) {
                Motion::Rotary => deg.to_radians(),
                Motion::Linear => mm * 1e-3,
            },
        })
        .collect())
}

/// The nominal model's commands for the same targets, its base where the calibrated one
/// stands (`None` where the nominal robot cannot reach them).
fn nominal_commands(
    nominal: &Robot,
    model: &CpcModel,
    measurement_from_base: &Isometry3<f64>,
    targets: &[ProgramTarget],
    (approach, hold_orientation): (&[Approach], bool),
    file: &str,
) -> Option<Vec<Vec<f64>>> {
    let ends: Option<Vec<_>> = model
        .ends
        .iter()
        .map(|e| nominal.link_index(&e.name))
        .collect();
    let nominal_model = CpcModel::from_robot(nominal, measurement_from_base, &ends?).ok()?;
    let id = Identification {
        model: nominal_model,
        fits: Vec::new(),
        compensation: None,
        held: Vec::new(),
    };
    let steps = program::program(&id, nominal, targets, approach, hold_orientation, file).ok()?;
    Some(
        steps
            .into_iter()
            .filter(|s| s.target.is_some())
            .map(|s| s.q)
            .collect(),
    )
}

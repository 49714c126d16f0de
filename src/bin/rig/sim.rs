//! `rig sim`: a robot with backlash and compliance moved through the configurations of `--q`
//! in the Rapier world; printed by [`rig::report::sim`].
//!
//! The physics flags are in their own units (degrees, mm, N·m/rad, N/m) and checked against the
//! library's ranges ([`Quantity`]); `--q` values are in URDF units or carry a unit.

use std::f64::consts::PI;
use std::time::Instant;

use anyhow::{Context, Result, bail};

use crate::args::{PresetArg, SimArgs};
use crate::load;
use rig::check;
use rig::model::coupling::Couplings;
use rig::model::robot::{Motion, Robot};
use rig::physics::{PhysicalRobot, SimSettings};
use rig::report::sim::{SimMove, SimRun};
use rig::truth::nongeometric::{JointPhysics, LinkCompliance, NonGeometric, Quantity, UserUnit};

pub fn run(args: &SimArgs) -> Result<String> {
    let robot = load::urdf(&args.urdf)?;
    let params = physics_params(&robot, args)?;
    // Parse every configuration before simulating anything.
    if robot.dof() == 0 {
        bail!(
            "{}: robot '{}' has no movable joint: there is nothing to move",
            args.urdf.display(),
            robot.name()
        );
    }
    let couplings = load::couplings(&args.couplings, &robot)?;
    let configs = configurations(&robot, &args.q, "--q", &couplings)?;
    let Some(spec) = &args.payload else {
        let run = simulate(&robot, &params, args.preset.name(), &configs)?;
        return Ok(rig::report::sim::text(&robot, &run));
    };
    let payload = payload(spec, &robot)?;
    let (loaded, link) = rig::model::payload::attach(&robot, &payload)
        .map_err(|e| anyhow::anyhow!("--payload '{}': {e}", check::escape(spec)))?;
    for q in &configs {
        rig::model::payload::check_effort(&loaded, &payload, q, params.gravity)
            .map_err(|e| anyhow::anyhow!("--payload '{}': {e}", check::escape(spec)))?;
    }
    // The physics's own bound: the largest deflection it simulates.
    let limits = rig::physics::payload_limits(&robot, Some(&params));
    let mount = (payload.link.as_str(), &payload.link_from_mass);
    let rated = rig::model::payload::rating(&robot, mount, &configs, params.gravity, &limits)?;
    if let rig::model::payload::Rated::Bound(r) = rated
        && payload.mass_kg > r.mass_kg
    {
        let what = format!("{} kg", check::show(payload.mass_kg));
        let at = format!("configuration {} of --q", r.at + 1);
        bail!(
            "--payload '{}': {}",
            check::escape(spec),
            r.too_heavy(&what, &at)
        );
    }
    let run = simulate(&loaded, &params, args.preset.name(), &configs)?;
    let unloaded = simulate(&robot, &params, args.preset.name(), &configs)?;
    let effect = rig::report::sim::PayloadEffect {
        payload: &payload,
        link,
        unloaded: &unloaded,
    };
    Ok(rig::report::sim::text(&loaded, &run)
        + &rig::report::sim::payload_text(&loaded, &run, &effect))
}

/// `robot` under `params` moved through `configs`.
fn simulate(
    robot: &Robot,
    params: &NonGeometric,
    preset: &'static str,
    configs: &[Vec<f64>],
) -> Result<SimRun> {
    let start = Instant::now();
    let mut phys = PhysicalRobot::new(robot, params, SimSettings::default())?;
    let build_ms = start.elapsed().as_secs_f64() * 1e3;
    let mut moves = Vec::new();
    for q in configs {
        let t = Instant::now();
        let readout = phys.move_to(q)?;
        let elapsed_ms = t.elapsed().as_secs_f64() * 1e3;
        moves.push(SimMove {
            q: q.clone(),
            readout,
            elapsed_ms,
        });
    }
    Ok(SimRun {
        preset,
        build_ms,
        moves,
    })
}

/// `--payload LINK=KG[,X,Y,Z]` (the offset in mm).
fn payload(spec: &str, robot: &Robot) -> Result<rig::model::payload::Payload> {
    let shown = check::escape(spec);
    let Some((link, values)) = spec.split_once('=') else {
        bail!("--payload '{shown}': give LINK=KG or LINK=KG,X,Y,Z (the offset in mm)");
    };
    let numbers: Vec<f64> = (values.split(','))
        .map(|v| check::parse_f64(v.trim()))
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow::anyhow!("--payload '{shown}': {e}"))?;
    let offset_mm = match numbers[..] {
        [_] => [0.0; 3],
        [_, x, y, z] => [x, y, z],
        _ => bail!("--payload '{shown}': give LINK=KG or LINK=KG,X,Y,Z (the offset in mm)"),
    };
    let extent_mm = 1e3 * rig::model::payload::MAX_PAYLOAD_EXTENT_M;
    if let Some(v) = offset_mm.iter().find(|v| v.abs() > extent_mm) {
        bail!(
            "--payload '{shown}': the offset must be within ±{} mm of the link's origin (got {} mm)",
            check::show(extent_mm),
            check::given(*v)
        );
    }
    if robot.link_index(link.trim()).is_none() {
        let links: Vec<&str> = robot.links().iter().map(|l| l.name.as_str()).collect();
        bail!(
            "--payload '{shown}': '{}' is not a link of robot '{}' ({})",
            check::escape(link.trim()),
            robot.name(),
            links.join(", ")
        );
    }
    Ok(rig::model::payload::Payload {
        link: link.trim().to_string(),
        mass_kg: numbers[0],
        link_from_mass: nalgebra::Vector3::from(offset_mm) * 1e-3,
        box_m: None,
    })
}

/// The physics parameters: the preset, then the joint flags, then each `--compliance`; checked
/// against the robot.
fn physics_params(robot: &Robot, args: &SimArgs) -> Result<NonGeometric> {
    let mut params = match args.preset {
        PresetArg::Ideal => NonGeometric::ideal(),
        PresetArg::Realistic => NonGeometric::realistic(robot),
        PresetArg::Derived => NonGeometric::derived(robot),
    };
    joint_flags(robot, args, &mut params)?;
    for spec in &args.compliance {
        let c = link_compliance(robot, spec)?;
        params.links.retain(|l| l.link != c.link);
        params.links.push(c);
    }
    params
        .validate(robot)
        .context("the physics parameters (--preset and the physics flags)")?;
    Ok(params)
}

/// A physics flag in its quantity's user unit (degrees, mm, N·m/rad, N/m), checked against its
/// range and returned in SI.
fn flag(name: &str, quantity: Quantity, motion: Motion, v: f64) -> Result<f64> {
    quantity
        .from_user(motion, v, quantity.user_unit(motion))
        .map_err(|e| {
            anyhow::anyhow!(
                "{name} must be a number {} (got {})",
                e.range(),
                check::given(e.given)
            )
        })
}

/// Applies the backlash and stiffness flags to every revolute or every prismatic joint.
fn joint_flags(robot: &Robot, args: &SimArgs, params: &mut NonGeometric) -> Result<()> {
    let mut apply = |motion: Motion, set: &dyn Fn(&mut JointPhysics)| {
        for m in (0..robot.dof()).filter(|&m| robot.movable_motion(m) == motion) {
            let mut p = params.joint(robot, m);
            set(&mut p);
            params.set_joint(&robot.movable(m).name, p);
        }
    };
    if let Some(v) = args.backlash_deg {
        let v = flag("--backlash-deg", Quantity::Backlash, Motion::Rotary, v)?;
        apply(Motion::Rotary, &|p| p.backlash = v);
    }
    if let Some(v) = args.backlash_mm {
        let v = flag("--backlash-mm", Quantity::Backlash, Motion::Linear, v)?;
        apply(Motion::Linear, &|p| p.backlash = v);
    }
    if let Some(v) = args.stiffness_nm_per_rad {
        let v = flag(
            "--stiffness-nm-per-rad",
            Quantity::Stiffness,
            Motion::Rotary,
            v,
        )?;
        apply(Motion::Rotary, &|p| p.stiffness = v);
    }
    if let Some(v) = args.stiffness_n_per_m {
        let v = flag(
            "--stiffness-n-per-m",
            Quantity::Stiffness,
            Motion::Linear,
            v,
        )?;
        apply(Motion::Linear, &|p| p.stiffness = v);
    }
    Ok(())
}

/// One `--compliance LINK=K` or `LINK=KX,KY,KZ`.
fn link_compliance(robot: &Robot, spec: &str) -> Result<LinkCompliance> {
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
                .and_then(|k| {
                    Quantity::LinkStiffness
                        .from_user(Motion::Rotary, k, UserUnit::Si)
                        .ok()
                })
                .with_context(|| {
                    format!(
                        "--compliance '{spec}': '{v}' is not a stiffness {}",
                        Quantity::LinkStiffness.rule(Motion::Rotary)
                    )
                })
        })
        .collect::<Result<_>>()?;
    let stiffness = match ks.as_slice() {
        [k] => [*k; 3],
        [x, y, z] => [*x, *y, *z],
        _ => bail!("--compliance '{spec}': give one stiffness or three"),
    };
    Ok(LinkCompliance {
        link: link.to_string(),
        stiffness,
    })
}

/// The configurations of the `flag` flags (`NAME=VALUE,...`), in the URDF's joint values: each
/// starts from the one before (home at first). With `couplings` the values named are the
/// controller's, and the URDF's they give are checked against the limits.
pub(crate) fn configurations(
    robot: &Robot,
    specs: &[String],
    flag: &str,
    couplings: &Couplings,
) -> Result<Vec<Vec<f64>>> {
    if couplings.is_empty() {
        return uncoupled_configurations(robot, specs, flag);
    }
    let mut configs = Vec::new();
    let mut file_q = couplings.file_from_urdf(&robot.home());
    for spec in specs {
        for (m, value) in named_values(robot, spec, flag)? {
            let joint = robot.movable(m);
            file_q[m] = parse_joint_value(
                value,
                joint.kind.as_str(),
                robot.movable_motion(m),
                &joint.name,
            )?;
        }
        let q = couplings.urdf_from_file(&file_q);
        for (m, &v) in q.iter().enumerate() {
            let joint = robot.movable(m);
            let range = joint.range();
            if !range.contains(v) {
                let show = |x: f64| match robot.movable_motion(m) {
                    Motion::Rotary => format!("{}deg", check::show(x.to_degrees())),
                    Motion::Linear => format!("{}mm", check::show(x * 1e3)),
                };
                bail!(
                    "{flag} '{spec}': joint '{}' would be at {} (by the coupling {}), outside its limits [{}, {}]",
                    joint.name,
                    show(v),
                    couplings.of_joint(m).unwrap_or_else(|| joint.name.clone()),
                    show(range.lower),
                    show(range.upper)
                );
            }
        }
        configs.push(q);
    }
    Ok(configs)
}

/// Each `NAME=VALUE` of `spec`: the movable joint and its value's text, each joint once.
fn named_values<'a>(robot: &Robot, spec: &'a str, flag: &str) -> Result<Vec<(usize, &'a str)>> {
    let mut named = Vec::new();
    for item in spec.split(',').filter(|s| !s.trim().is_empty()) {
        let (name, value) = item
            .split_once('=')
            .with_context(|| format!("{flag} '{item}': expected NAME=VALUE"))?;
        let name = name.trim();
        let m = robot.movable_index_by_name(name).with_context(|| {
            format!(
                "{flag}: '{name}' is not a movable joint of '{}' ({})",
                robot.name(),
                robot.movable_names().join(", ")
            )
        })?;
        if named.iter().any(|&(n, _)| n == m) {
            bail!("{flag} '{spec}': joint '{name}' is given twice");
        }
        named.push((m, value));
    }
    Ok(named)
}

/// [`configurations`] without couplings: each value checked against its joint's limits.
fn uncoupled_configurations(robot: &Robot, specs: &[String], flag: &str) -> Result<Vec<Vec<f64>>> {
    let mut configs = Vec::new();
    let mut q = robot.home();
    for spec in specs {
        for (m, value) in named_values(robot, spec, flag)? {
            q[m] = joint_value(robot, m, value, flag)?;
        }
        configs.push(q.clone());
    }
    Ok(configs)
}

/// The value of `FLAG NAME=VALUE` for movable joint `m`, within its limits.
fn joint_value(robot: &Robot, m: usize, value: &str, flag: &str) -> Result<f64> {
    let joint = robot.movable(m);
    let motion = robot.movable_motion(m);
    let v = parse_joint_value(value, joint.kind.as_str(), motion, &joint.name)?;
    let range = joint.range();
    if !range.contains(v) {
        let show = |x: f64| match motion {
            Motion::Rotary => format!("{}deg", check::show(x.to_degrees())),
            Motion::Linear => format!("{}mm", check::show(x * 1e3)),
        };
        bail!(
            "{flag}: joint '{}': {} is outside its limits [{}, {}]",
            joint.name,
            value.trim(),
            show(range.lower),
            show(range.upper)
        );
    }
    Ok(v)
}

/// Parses `10deg`, `0.2rad`, `15mm`, `0.015m` or a bare number (URDF units) for a joint of
/// kind `kind` (its URDF name).
fn parse_joint_value(text: &str, kind: &str, motion: Motion, joint: &str) -> Result<f64> {
    let t = text.trim();
    let (number, scale, unit_motion) = if let Some(v) = t.strip_suffix("deg") {
        (v, PI / 180.0, Some(Motion::Rotary))
    } else if let Some(v) = t.strip_suffix("rad") {
        (v, 1.0, Some(Motion::Rotary))
    } else if let Some(v) = t.strip_suffix("mm") {
        (v, 1e-3, Some(Motion::Linear))
    } else if let Some(v) = t.strip_suffix('m') {
        (v, 1.0, Some(Motion::Linear))
    } else {
        (t, 1.0, None)
    };
    if let Some(u) = unit_motion
        && u != motion
    {
        let what = match u {
            Motion::Rotary => "an angle",
            Motion::Linear => "a length",
        };
        bail!("--q: joint '{joint}' is {kind} but '{text}' is {what}");
    }
    let v = check::parse_f64(number).with_context(|| format!("--q: joint '{joint}'"))?;
    Ok(v * scale)
}

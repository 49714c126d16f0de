//! The scenario file `rig init` writes: every key it sets, with a TOML comment saying why.

use std::fmt::Write as _;

use super::end::{FINGER_TRAVEL_M, MAX_HAND_DEPTH};
use super::place::{CAMERA_NOISE_PX, MIN_AXIS_DISTANCE_M};
use super::{InitInstrument, MAX_JOINT_PLAN_JOINTS, PlanChoice, Setup};

/// What the file records of how it was made.
#[derive(Debug, Clone)]
pub struct Invocation<'a> {
    /// The command line, as the header shows it (`rig init ur5.urdf --tracker`).
    pub command: &'a str,
    /// The URDF as the file names it: relative to the file's folder.
    pub robot_in_file: &'a str,
    /// The scenario's name (a plain word).
    pub name: &'a str,
    pub trials: usize,
    /// `meshes = "ignore"` (`--meshes ignore`).
    pub meshes_ignored: bool,
    /// `[packages]`: each package `rig init` found a folder for, that folder as the file names
    /// it (relative to the file's folder).
    pub packages: Vec<(String, String)>,
}

/// `x` with at most `decimals` decimals, trailing zeros dropped but one kept (a TOML float).
fn num(x: f64, decimals: usize) -> String {
    let mut t = format!("{x:.decimals$}");
    if t.contains('.') {
        while t.ends_with('0') {
            t.pop();
        }
        if t.ends_with('.') {
            t.push('0');
        }
    }
    if t == "-0.0" { "0.0".into() } else { t }
}

/// A TOML array of floats.
fn array(values: impl IntoIterator<Item = f64>, decimals: usize) -> String {
    let v: Vec<String> = values.into_iter().map(|x| num(x, decimals)).collect();
    format!("[{}]", v.join(", "))
}

/// Width of the comments the file has.
const WIDTH: usize = 96;

/// `text` as `# ` comment lines of at most [`WIDTH`] characters (a longer word alone on its
/// line), each paragraph (`\n` in `text`) on lines of its own.
fn comment(t: &mut String, text: &str) {
    for paragraph in text.split('\n') {
        let mut line = String::from("#");
        for word in paragraph.split_whitespace() {
            if line.len() > 1 && line.chars().count() + 1 + word.chars().count() > WIDTH {
                t.push_str(&line);
                t.push('\n');
                line = String::from("#");
            }
            line.push(' ');
            line.push_str(word);
        }
        t.push_str(&line);
        t.push('\n');
    }
}

/// A TOML key: bare when it can be, else quoted.
fn key(s: &str) -> String {
    let bare = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if bare { s.to_string() } else { string(s) }
}

/// A TOML basic string.
fn string(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

/// `items` as `'a', 'b' and 'c'`.
fn listed(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|i| format!("'{i}'")).collect();
    match quoted.split_last() {
        None => "none".into(),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
    }
}

/// The scenario file for `setup`, made by `inv`.
pub fn scenario_text(setup: &Setup, inv: &Invocation) -> String {
    let mut t = String::new();
    header(&mut t, setup, inv);
    instrument(&mut t, setup);
    target(&mut t, setup);
    plan(&mut t, setup);
    t
}

/// The top level: the robot, trials, methods, physics.
fn header(t: &mut String, s: &Setup, inv: &Invocation) {
    let instrument = match s.instrument {
        InitInstrument::Tracker => "a laser tracker",
        InitInstrument::Camera => "the stereo camera",
    };
    comment(
        t,
        &format!(
            "Made by `{}`: the robot as its URDF gives it, measured by {instrument}. Every \
             choice is commented; scenarios/README.md has every key and docs/guide/init.md how \
             rig init chooses. Run it with `rig scenario` and this file.",
            inv.command
        ),
    );
    let _ = writeln!(t, "name = {}", string(inv.name));
    let what = match s.instrument {
        InitInstrument::Tracker => "tracker, reflector",
        InitInstrument::Camera => "stereo camera, plate",
    };
    let description = format!(
        "{} calibrated joints, {what} on {}, derived physics (made by rig init)",
        s.calibrated.len(),
        s.link
    );
    let _ = writeln!(t, "description = {}", string(&description));
    comment(t, "The robot, relative to this file's folder.");
    let _ = writeln!(t, "robot = {}", string(inv.robot_in_file));
    if inv.meshes_ignored {
        comment(
            t,
            "--meshes ignore: the robot's meshes are not read, so they hide no target.",
        );
        let _ = writeln!(t, "meshes = \"ignore\"");
    }
    let _ = writeln!(t, "seed = 1");
    comment(
        t,
        "Monte-Carlo trials, each a perturbed true robot measured anew (rig init --trials sets it).",
    );
    let _ = writeln!(t, "trials = {}", inv.trials);
    methods(t, s);
    if !inv.packages.is_empty() {
        t.push('\n');
        comment(
            t,
            "Where the URDF's package:// meshes are: the folder near the URDF that holds every \
             mesh of the package (found by rig init; ROS_PACKAGE_PATH is searched after these).",
        );
        let _ = writeln!(t, "[packages]");
        for (name, dir) in &inv.packages {
            let _ = writeln!(t, "{} = {}", key(name), string(dir));
        }
    }
    let _ = writeln!(t, "\n[nongeometric]");
    comment(
        t,
        "Derived from the robot itself: each servo deflects 0.1° (or 20 µm) at its URDF effort \
         limit, as a harmonic drive does at its rated load; no backlash, no compliant link.",
    );
    if s.massless {
        comment(t, MASSLESS);
    }
    let _ = writeln!(t, "preset = \"derived\"");
}

/// The note on a URDF without inertials, in the file and printed.
pub const MASSLESS: &str = "Note: no link of this URDF has an <inertial>, so the derived \
    physics has no mass to take from it (docs/guide/physics.md): give the maker's inertials, or \
    preset = \"kinematic\" for the geometry alone.";

/// `methods`, and why.
fn methods(t: &mut String, s: &Setup) {
    let m: Vec<String> = s.methods().iter().map(|m| string(m)).collect();
    comment(
        t,
        match s.plan {
            PlanChoice::VisibleJoints => {
                "point: the closed-form method, from each joint's own group (this joint plan has \
                 them); refined: maximum likelihood from it; compensated: maximum likelihood \
                 with the servos' compliance that the derived physics below gives."
            }
            PlanChoice::VisiblePoses => {
                "refined: maximum likelihood; compensated: maximum likelihood with the servos' \
                 compliance that the derived physics below gives. The point method needs each \
                 joint's own group, which this poses plan does not measure."
            }
        },
    );
    let _ = writeln!(t, "methods = [{}]", m.join(", "));
}

/// `[tracker]` or `[camera]`, and the placement.
fn instrument(t: &mut String, s: &Setup) {
    let d = num(s.placed.distance_m * 1e3, 1);
    match s.instrument {
        InitInstrument::Tracker => {
            let _ = writeln!(t, "\n[tracker]");
            comment(
                t,
                &format!(
                    "A current tracker's noise (5 µm + 1 ppm in range, 3 µrad per angle), 0.8 to \
                     20 m, reflectors accepting ±30° (the defaults). The target stands {d} mm \
                     ahead at home: 2 m, or more for a robot of this reach ({} mm from its first \
                     joint at most), so that no configuration brings it within 0.2 m of the \
                     tracker's shortest range.",
                    num(s.placed.reach_m * 1e3, 0)
                ),
            );
            let _ = writeln!(t, "distance_mm = {d}");
        }
        InitInstrument::Camera => {
            let (half, joint, moved) = match &s.placed.camera_view {
                Some(v) => (v.half_view_m, v.joint.as_str(), v.moved_m),
                None => (0.0, "", 0.0),
            };
            let _ = writeln!(t, "\n[camera]");
            let all = match s.plan {
                PlanChoice::VisiblePoses => "10° of every joint at once moves",
                PlanChoice::VisibleJoints => "10° of any one joint moves",
            };
            comment(
                t,
                &format!(
                    "The paper's stereo pair (524 mm baseline, f = 1500 px, 768 × 576 pixels) and \
                     3 × 3 plate, disk images with {} px noise. The plate stands {d} mm ahead at \
                     home, where the view is {} mm across: {all} the plate at most {} mm \
                     ('{joint}' the most), so the robot fits the view.",
                    num(CAMERA_NOISE_PX, 2),
                    num(2.0 * half * 1e3, 0),
                    num(moved * 1e3, 0),
                ),
            );
            let _ = writeln!(t, "model = \"gaussian\"");
            let _ = writeln!(t, "noise_px = {}", num(CAMERA_NOISE_PX, 2));
            let _ = writeln!(t, "distance_mm = {d}");
        }
    }
    comment(
        t,
        "No [placement]: the rig turns the robot so that the target at home faces the \
         instrument, distance_mm ahead of it, the robot's +z as near up as that allows.",
    );
}

/// `[[targets]]`, and why.
fn target(t: &mut String, s: &Setup) {
    let (kind, faces) = match s.instrument {
        InitInstrument::Tracker => ("reflector", "the station"),
        InitInstrument::Camera => ("plate", "the cameras"),
    };
    let _ = writeln!(t, "\n[[targets]]");
    if s.link_given {
        comment(t, &format!("On '{}', the link --target named.", s.link));
    } else {
        comment(
            t,
            &format!(
                "On '{}', where the arm ends: the tip of its longest chain of joints, then down \
                 fixed joints while one child leads farthest. A gripper's or tool's joints are \
                 not the arm's: mimic joints and those they follow, the joints starting at a link \
                 that starts two or more going at most {MAX_HAND_DEPTH} joints deep, and a last \
                 prismatic joint of less than {} mm travel.",
                s.link,
                num(FINGER_TRAVEL_M * 1e3, 0)
            ),
        );
    }
    let _ = writeln!(t, "name = {}", string(&s.placed.target_name));
    let _ = writeln!(t, "link = {}", string(&s.link));
    let _ = writeln!(t, "kind = \"{kind}\"");
    comment(
        t,
        &format!(
            "{} mm across the axis of '{}' (the last joint that moves it), so that its circle \
             has a radius, and {} mm out along it, clear of the link. At home it lies {} mm from \
             the nearest joint axis ('{}'); rig init wants at least {} mm from every one.",
            num(s.placed.across_m * 1e3, 1),
            s.placed.last_joint,
            num(s.placed.standoff_m * 1e3, 1),
            num(s.placed.nearest_axis.1 * 1e3, 1),
            s.placed.nearest_axis.0,
            num(MIN_AXIS_DISTANCE_M * 1e3, 0),
        ),
    );
    let _ = writeln!(
        t,
        "xyz_mm = {}",
        array(s.placed.xyz_m.iter().map(|v| v * 1e3), 3)
    );
    comment(
        t,
        &format!(
            "Its normal (+z) along that axis, out of the link: turning '{}' spins the {kind} \
             about its normal, so it keeps facing {faces}.",
            s.placed.last_joint
        ),
    );
    let _ = writeln!(
        t,
        "rpy_deg = {}",
        array(s.placed.rpy_rad.map(f64::to_degrees), 6)
    );
}

/// `[plan]`, and why.
fn plan(t: &mut String, s: &Setup) {
    let n = s.calibrated.len();
    let _ = writeln!(t, "\n[plan]");
    comment(
        t,
        &format!(
            "Calibrated: the {n} joints that move the target ({}).",
            listed(&s.calibrated)
        ),
    );
    if !s.held.is_empty() {
        comment(
            t,
            &format!(
                "Held at home, moving no target (neither swept nor calibrated): {}.",
                listed(&s.held)
            ),
        );
    }
    match s.plan {
        PlanChoice::VisiblePoses => {
            comment(
                t,
                &format!(
                    "More than {MAX_JOINT_PLAN_JOINTS} calibrated joints: configurations drawn \
                     at random within the ranges, every joint at once, keeping only those \
                     (calibration and test) in which the target is measurable on the nominal \
                     robot."
                ),
            );
            let _ = writeln!(t, "kind = \"poses\"");
        }
        PlanChoice::VisibleJoints => {
            comment(
                t,
                &format!(
                    "At most {MAX_JOINT_PLAN_JOINTS} calibrated joints: joint by joint, each \
                     swept over the widest range about home, within range_fraction of its \
                     limits, over which the target stays measurable."
                ),
            );
            let _ = writeln!(t, "range = \"visible\"");
        }
    }
}

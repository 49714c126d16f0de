//! What `rig sim` prints, from a [`SimRun`]: per configuration visited, the moves and settling
//! passes it took, where each end link stands and how far physics moved it from pure
//! kinematics, and every joint's encoder and link-side values.
//!
//! Positions are printed in mm, differences in µm and µrad; joint values in degrees or mm.

use std::fmt::Write as _;

use crate::model::robot::Robot;
use crate::physics::Readout;

/// A simulated robot moved through configurations.
#[derive(Debug, Clone)]
pub struct SimRun {
    /// The name of the starting parameter set (`ideal`, `realistic`).
    pub preset: &'static str,
    /// Time to build the world and home the robot, ms.
    pub build_ms: f64,
    pub moves: Vec<SimMove>,
}

/// One configuration visited.
#[derive(Debug, Clone)]
pub struct SimMove {
    /// The commanded joint values (URDF units).
    pub q: Vec<f64>,
    pub readout: Readout,
    /// Time the move and its settling took, ms.
    pub elapsed_ms: f64,
}

/// What a payload does: the robot carrying it (its link `link`) against the same robot without
/// it, moved through the same configurations (`unloaded`).
#[derive(Debug, Clone)]
pub struct PayloadEffect<'a> {
    pub payload: &'a crate::model::payload::Payload,
    pub link: crate::model::robot::LinkIndex,
    pub unloaded: &'a SimRun,
}

/// The deflection a payload causes, per configuration: how far the payload's point and every
/// end link stand from where they stand without it, and every joint's link-side change.
pub fn payload_text(loaded: &Robot, run: &SimRun, effect: &PayloadEffect) -> String {
    let p = effect.payload;
    let mut out = format!(
        "the deflection a payload of {} kg on '{}' causes (against the robot without it)\n",
        p.mass_kg, p.link
    );
    let carrier = loaded.link_index(&p.link);
    for (i, (with, without)) in run.moves.iter().zip(&effect.unloaded.moves).enumerate() {
        let (a, b) = (&with.readout, &without.readout);
        let at_with = a.root_from_link[effect.link].translation.vector;
        let at_without = carrier.map_or(at_with, |c| {
            (b.root_from_link[c] * nalgebra::Point3::from(p.link_from_mass)).coords
        });
        let _ = writeln!(
            out,
            "  configuration {}: the payload's point moves {:.2} um",
            i + 1,
            (at_with - at_without).norm() * 1e6
        );
        for m in 0..loaded.dof() {
            let j = loaded.movable(m);
            let (scale, unit) = if j.kind.is_rotary() {
                (1e6, "urad")
            } else {
                (1e6, "um")
            };
            let _ = writeln!(
                out,
                "    {:<16} {:>12.2} {unit}",
                j.name,
                tidy((a.link_side[m] - b.link_side[m]) * scale, 2)
            );
        }
    }
    out
}

/// `v` with a negative zero (or a value that prints as one at `decimals`) shown as 0.
fn tidy(v: f64, decimals: i32) -> f64 {
    if v.abs() < 0.5 * 10f64.powi(-decimals) {
        0.0
    } else {
        v
    }
}

/// What `rig sim` prints.
pub fn text(robot: &Robot, run: &SimRun) -> String {
    let mut out = format!(
        "rig sim: robot '{}', preset {}, {} configuration(s); built and homed in {:.1} ms\n\n",
        robot.name(),
        run.preset,
        run.moves.len(),
        run.build_ms
    );
    for (i, m) in run.moves.iter().enumerate() {
        out.push_str(&move_text(robot, i, m));
    }
    out
}

/// One configuration: the move, the end links, the joints.
fn move_text(robot: &Robot, i: usize, m: &SimMove) -> String {
    let r = &m.readout;
    let q = (0..robot.dof())
        .map(|k| {
            let j = robot.movable(k);
            if j.kind.is_rotary() {
                format!("{}={:.3}deg", j.name, m.q[k].to_degrees())
            } else {
                format!("{}={:.3}mm", j.name, m.q[k] * 1e3)
            }
        })
        .collect::<Vec<_>>()
        .join(", ");
    let reached = if r.move_steps == 0 {
        "placed at its predicted equilibrium".to_string()
    } else {
        format!("moved in {} steps", r.move_steps)
    };
    let mut out = format!(
        "configuration {}: {q}\n  {reached}, settled in {} steps ({} pass{}), {:.1} ms\n",
        i + 1,
        r.settle_steps,
        r.passes,
        if r.passes == 1 { "" } else { "es" },
        m.elapsed_ms
    );
    out.push_str(&ends_table(robot, m));
    out.push_str(&joints_table(robot, r));
    out.push('\n');
    out
}

/// Each end link's position, and its distance and rotation from where kinematics puts it.
fn ends_table(robot: &Robot, m: &SimMove) -> String {
    let r = &m.readout;
    let fk = robot.root_from_links(&m.q);
    let mut out = format!(
        "  {:<16} {:>10} {:>10} {:>10} {:>14} {:>16}\n",
        "end link", "x_mm", "y_mm", "z_mm", "from_kin_um", "from_kin_urad"
    );
    for e in robot.leaf_links() {
        let p = r.root_from_link[e].translation.vector;
        let d = (p - fk[e].translation.vector).norm();
        let rot = (fk[e].rotation.inverse() * r.root_from_link[e].rotation)
            .imag()
            .norm()
            * 2.0;
        let _ = writeln!(
            out,
            "  {:<16} {:>10.4} {:>10.4} {:>10.4} {:>14.2} {:>16.2}",
            robot.link(e).name,
            p.x * 1e3,
            p.y * 1e3,
            p.z * 1e3,
            d * 1e6,
            rot * 1e6
        );
    }
    out
}

/// Every joint's encoder and link-side values and their difference.
fn joints_table(robot: &Robot, r: &Readout) -> String {
    let mut out = format!(
        "  {:<16} {:>14} {:>14} {:>16}\n",
        "joint", "encoder", "link side", "link - encoder"
    );
    for m in 0..robot.dof() {
        let j = robot.movable(m);
        let (scale, unit, dunit, dscale) = if j.kind.is_rotary() {
            (180.0 / std::f64::consts::PI, "deg", "urad", 1e6)
        } else {
            (1e3, "mm", "um", 1e6)
        };
        let _ = writeln!(
            out,
            "  {:<16} {:>10.4} {:<3} {:>10.4} {:<3} {:>12.2} {}",
            j.name,
            tidy(r.encoder[m] * scale, 4),
            unit,
            tidy(r.link_side[m] * scale, 4),
            unit,
            tidy((r.link_side[m] - r.encoder[m]) * dscale, 2),
            dunit
        );
    }
    out
}

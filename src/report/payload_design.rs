//! The payload study of `rig design --payloads / --target-se` as text
//! ([`crate::experiment::payload_design`]): the rating, each servo stiffness's relative
//! standard error unloaded, under each set asked for and under the recommended set, and the
//! recommendation or why none can be made.

use std::fmt::Write;

use crate::check::show;
use crate::experiment::payload_design::{PayloadStudy, SetPrediction, percent};

/// A set's masses as printed: `0, 2, 5 kg`.
fn masses(p: &SetPrediction) -> String {
    let m: Vec<String> = p
        .masses_kg
        .iter()
        .map(|m| {
            format!("{m:.3}")
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_string()
        })
        .collect();
    format!("{} kg", m.join(", "))
}

/// The study as text.
pub fn text(p: &PayloadStudy) -> String {
    let o = p.link_from_mass * 1e3;
    let mut out = format!(
        "\npayloads for the servo stiffness (compensated method's bound), on '{}' at ({}, {}, {}) mm:\n",
        p.link,
        show(o.x),
        show(o.y),
        show(o.z)
    );
    match &p.rating {
        Some(r) => {
            let _ = writeln!(
                out,
                "  rating: at most {:.3} kg there ({} at a planned configuration)",
                r.mass_kg,
                r.reached()
            );
        }
        None => out.push_str(
            "  rating: unknown (neither an effort limit nor the physics bounds the payload)\n",
        ),
    }
    let mut columns: Vec<(String, &SetPrediction)> = vec![("unloaded".to_string(), &p.unloaded)];
    columns.extend(p.asked.iter().map(|a| (masses(a), a)));
    if let Some(Ok(r)) = &p.recommended {
        columns.push((format!("recommended {}", masses(r)), r));
    }
    let _ = write!(
        out,
        "  relative standard error of each stiffness (the plan's calibration configurations under each set):\n    {:<16}",
        "joint"
    );
    for (name, _) in &columns {
        let _ = write!(out, " {name:>20}");
    }
    out.push('\n');
    for (k, q) in p.unloaded.stiffness.iter().enumerate() {
        let _ = write!(out, "    {:<16}", q.name);
        for (_, c) in &columns {
            let cell = (c.stiffness.get(k).and_then(|q| q.relative_standard_error))
                .map_or("-".to_string(), |se| format!("{:.1} %", 100.0 * se));
            let _ = write!(out, " {cell:>20}");
        }
        out.push('\n');
    }
    let targets: Vec<String> = (p.targets.iter())
        .map(|t| match &t.joint {
            Some(j) => format!("{j} at {} %", percent(t.relative_se)),
            None => format!("every loaded joint at {} %", percent(t.relative_se)),
        })
        .collect();
    match &p.recommended {
        Some(Ok(r)) => {
            let _ = writeln!(
                out,
                "  recommended for {}: every calibration configuration measured under each of {} ({} passes of the plan)",
                targets.join(", "),
                masses(r),
                r.masses_kg.len()
            );
        }
        Some(Err(why)) => {
            let _ = writeln!(
                out,
                "  no payload set reaches {}: {why}",
                targets.join(", ")
            );
        }
        None => {}
    }
    out
}

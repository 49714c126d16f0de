//! What a scenario's plan made visible, as reports say it: each joint's visible range
//! (`range = "visible"`) and the visible draw's acceptance rate ([`VisiblePlan`], in
//! `summary.json` per point as `visible_plan`), and the lines `rig scenario` prints of it.

use std::fmt::Write as _;

use serde::Serialize;

use crate::check::show;
use crate::experiment::plan::Acceptance;
use crate::experiment::scenario::Scenario;

/// A joint swept over its visible range, in user units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VisibleRange {
    pub joint: String,
    /// `[lower, upper]`, degrees (revolute joints) or mm (prismatic ones).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range_deg: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range_mm: Option<[f64; 2]>,
}

/// What the plan of one sweep point made visible.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VisiblePlan {
    /// The joints with `range = "visible"` (none: no visible range).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub ranges: Vec<VisibleRange>,
    /// The configurations drawn measurable (calibration and test), of those drawn.
    pub accepted: usize,
    pub drawn: usize,
}

impl VisiblePlan {
    /// What the plan of `s` made visible; `None` when it drew nothing visible.
    pub fn of(s: &Scenario) -> Option<VisiblePlan> {
        let Acceptance { accepted, drawn } = s.plan.drawn.as_ref()?.acceptance.clone();
        let ranges = (s.plan.visible.iter())
            .map(|&m| {
                let motion = s.robot.movable_motion(m);
                let scale = motion.user_scale();
                let r = s.plan.ranges[m];
                let range = [r.lower / scale, r.upper / scale];
                let rotary = motion == crate::model::robot::Motion::Rotary;
                VisibleRange {
                    joint: s.robot.movable(m).name.clone(),
                    range_deg: rotary.then_some(range),
                    range_mm: (!rotary).then_some(range),
                }
            })
            .collect();
        Some(VisiblePlan {
            ranges,
            accepted,
            drawn,
        })
    }

    /// The lines printed of it, `at` naming the sweep point (or empty).
    pub fn lines(&self, at: &str) -> String {
        let mut out = String::new();
        let rate = 100.0 * self.accepted as f64 / self.drawn.max(1) as f64;
        let _ = writeln!(
            out,
            "\nvisible plan{at}: {} configurations in which every target is measurable, kept of {} drawn ({rate:.1} %)",
            self.accepted, self.drawn
        );
        for r in &self.ranges {
            let (range, unit) = match (r.range_deg, r.range_mm) {
                (Some(v), _) => (v, "deg"),
                (None, Some(v)) => (v, "mm"),
                (None, None) => continue,
            };
            let _ = writeln!(
                out,
                "    {:<14} visible range [{}, {}] {unit}",
                r.joint,
                show(range[0]),
                show(range[1])
            );
        }
        out
    }
}

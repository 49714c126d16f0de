//! What each method cost: `timings.csv` (the wall and CPU time of every trial's identification
//! by every method), `timings.json` (their medians per sweep point and method, and over the whole
//! run) and the printed line of medians. Kept apart from `summary.json` and `trials.csv`, which
//! depend on nothing but the scenario and its seed: the times depend on the machine, its load and
//! the thread count, so they differ from run to run, and a merge reports the shards' own.
//!
//! A time covers the identification alone (not the scoring): for an external command, the files
//! written for it, its process's start, its run and the reading of its URDF; its CPU time is its
//! own and its waited-for children's plus the rig thread's ([`crate::clock`]).

use serde::Serialize;

use super::{ReportError, format_err, header, sweep_cell};
use crate::experiment::runner::RunResult;
use crate::experiment::scenario::ScenarioSet;

pub const TIMINGS_CSV: &str = "timings.csv";
pub const TIMINGS_JSON: &str = "timings.json";

/// What `timings.json` says the times cover.
const COVERS: &str = "seconds per trial of each method's identification (not its scoring): \
    for an external command, its files, its process's start, its run and the reading of its URDF; \
    CPU time is user and system time of the rig's thread and of the command and the children it \
    waited for. Machine-dependent: not part of the reproducible results";

/// The medians of one method's times, s.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodTimes {
    pub method: String,
    /// Trials timed (succeeded or failed; not those whose ends were never seen).
    pub trials: usize,
    pub median_wall_s: Option<f64>,
    /// `None` where some trial's CPU time is unknown (the system does not tell).
    pub median_cpu_s: Option<f64>,
}

/// The medians at one sweep point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointTimes {
    /// The swept key's value, with a sweep.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    pub methods: Vec<MethodTimes>,
}

/// `timings.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Timings {
    pub scenario: String,
    pub covers: &'static str,
    /// Over every trial of the run.
    pub methods: Vec<MethodTimes>,
    /// Per sweep point (one, without a sweep).
    pub points: Vec<PointTimes>,
}

/// The median of `values` (`None` when empty).
fn median(mut values: Vec<f64>) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(values[n / 2]),
        _ => Some(0.5 * (values[n / 2 - 1] + values[n / 2])),
    }
}

/// The medians of method `mi` over the trials of `run` at sweep point `point` (at every point:
/// `None`).
fn method_times(
    set: &ScenarioSet,
    run: &RunResult,
    mi: usize,
    point: Option<usize>,
) -> MethodTimes {
    let timings: Vec<crate::clock::Timing> = (run.trials.iter())
        .filter(|t| point.is_none_or(|p| t.point == p))
        .filter_map(|t| t.methods.get(mi).and_then(|m| m.timing))
        .collect();
    let cpu: Option<Vec<f64>> = timings.iter().map(|t| t.cpu_s).collect();
    MethodTimes {
        method: set.points[0].methods[mi].name().to_string(),
        trials: timings.len(),
        median_wall_s: median(timings.iter().map(|t| t.wall_s).collect()),
        median_cpu_s: cpu.and_then(median),
    }
}

/// The medians of every method, over the run and per sweep point.
pub fn summarize(set: &ScenarioSet, run: &RunResult) -> Timings {
    let methods = set.points.first().map_or(0, |p| p.methods.len());
    let all = |point| {
        (0..methods)
            .map(|mi| method_times(set, run, mi, point))
            .collect()
    };
    Timings {
        scenario: set.name.clone(),
        covers: COVERS,
        methods: all(None),
        points: (0..set.points.len())
            .map(|p| PointTimes {
                value: set.sweep.as_ref().map(|(_, values)| values[p]),
                methods: all(Some(p)),
            })
            .collect(),
    }
}

/// `timings.json`.
pub fn json(timings: &Timings) -> Result<Vec<u8>, ReportError> {
    let text = serde_json::to_string_pretty(timings).map_err(|e| format_err(TIMINGS_JSON)(&e))?;
    Ok((text + "\n").into_bytes())
}

/// `timings.csv`: one row per trial and method that ran, its status and its times.
pub fn csv(set: &ScenarioSet, run: &RunResult) -> Result<Vec<u8>, ReportError> {
    let e = format_err(TIMINGS_CSV);
    let mut csv = csv::Writer::from_writer(Vec::new());
    let header = header(set, &["trial", "method", "status", "wall_s", "cpu_s"]);
    csv.write_record(&header).map_err(|x| e(&x))?;
    for t in &run.trials {
        for m in &t.methods {
            let Some(timing) = m.timing else { continue };
            let mut row = sweep_cell(set, t);
            row.push(t.trial.to_string());
            row.push(m.method.name().to_string());
            row.push(if m.result.is_ok() { "ok" } else { "failed" }.to_string());
            // To the microsecond: the clocks' grain.
            row.push(format!("{:.6}", timing.wall_s));
            row.push(timing.cpu_s.map_or(String::new(), |c| format!("{c:.6}")));
            csv.write_record(&row).map_err(|x| e(&x))?;
        }
    }
    csv.into_inner().map_err(|x| e(&x))
}

/// The printed line: each method's median wall and CPU time per trial over the run.
pub fn line(timings: &Timings) -> String {
    let cells: Vec<String> = (timings.methods.iter())
        .filter_map(|m| {
            let wall = m.median_wall_s?;
            let cpu = m.median_cpu_s.map_or("-".to_string(), seconds);
            Some(format!("{} {} / {cpu}", m.method, seconds(wall)))
        })
        .collect();
    if cells.is_empty() {
        return String::new();
    }
    format!(
        "\nidentification time per trial, median wall / CPU (an external's process start included; {TIMINGS_CSV}): {}\n",
        cells.join(", ")
    )
}

/// A time in seconds, to 3 significant figures.
fn seconds(s: f64) -> String {
    let exponent = if s > 0.0 { s.log10().floor() as i32 } else { 0 };
    let digits = (2 - exponent.clamp(-7, 2)) as usize;
    format!("{s:.digits$} s")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_and_seconds_are_as_written() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(Vec::new()), None);
        assert_eq!(seconds(0.020512), "0.0205 s");
        assert_eq!(seconds(4.5234), "4.52 s");
        assert_eq!(seconds(123.4), "123 s");
        assert_eq!(seconds(0.0), "0.00 s");
    }
}

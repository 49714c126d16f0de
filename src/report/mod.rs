//! Reports: what the rig's commands print and write, from their typed results.
//!
//! * [`summary`]: a scenario run aggregated per sweep point and method ([`Summary`]).
//! * [`tables`](mod@tables): the summary tables `rig scenario` prints.
//! * [`expect`]: a scenario's expectations checked against its summary, printed and written as
//!   JUnit XML.
//! * [`files`]: the report directory of `rig scenario` (`summary.json`, `trials.csv`, data,
//!   URDFs, plots).
//! * [`timings`]: what each method cost per trial (`timings.csv`, `timings.json`, the printed
//!   line), apart from the reproducible results.
//! * [`accuracy`]: a scenario's ISO 9283 accuracy test per model (`accuracy.csv`,
//!   `accuracy.svg`, the printed section).
//! * [`plots`]: SVG line plots, each series with its own colour and marker.
//! * [`identify`]: what `rig identify` prints and writes (`calibrated.urdf`, `model.json`).
//! * [`design`]: what `rig design` prints and writes (plots, the plan as `plan.csv` and
//!   `plan.toml`, `design.json`).
//! * [`sim`]: what `rig sim` prints.
//! * [`deploy`], [`predict`], [`program`]: what `rig identify` gives a controller, `rig predict`'s
//!   model folder read back, and `rig compensate`'s robot program.
//! * [`images`]: what `rig render` writes: each camera's picture with every disk's fate marked,
//!   and `disks.csv`.
//! * [`shard`]: the partial report of one shard of a run (`rig scenario --shard K/N`), and the
//!   merge of all shards into the report one process would have written (`rig merge`).
//! * [`visible`](mod@visible): what a plan made visible (visible ranges, the draw's acceptance).
//! * [`output`]: files and report directories written so that no file is lost and no half
//!   output is seen.
//!
//! Printed text is in mm and degrees, like the command line; nothing here depends on timing or
//! thread count except the elapsed times the commands hand in to be printed and the methods'
//! times ([`timings`]).

pub mod accuracy;
pub mod deploy;
pub mod design;
pub mod expect;
pub mod files;
pub mod identify;
pub mod images;
pub mod output;
pub mod payload_design;
pub mod plots;
pub mod predict;
pub mod program;
pub mod residuals;
pub mod select;
pub mod shard;
pub mod sim;
pub mod summary;
pub mod tables;
pub mod timings;
pub mod visible;

pub use files::write;
pub use plots::plot_series;
pub use summary::{
    EndAxis, Figure, JointSummary, MethodSummary, PointSummary, Summary, check_successes,
    group_reasons, never_succeeded, summarize,
};
pub use tables::tables;

use crate::experiment::runner::TrialOutcome;
use crate::experiment::scenario::ScenarioSet;

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Output(#[from] output::OutputError),
    #[error("cannot write {file}: {message}")]
    Format { file: String, message: String },
    #[error("{0}")]
    NoSuccess(String),
}

/// Turns an error met while formatting `file` into a [`ReportError::Format`].
fn format_err(file: &str) -> impl Fn(&dyn std::fmt::Display) -> ReportError + '_ {
    move |e| ReportError::Format {
        file: file.to_string(),
        message: e.to_string(),
    }
}

/// A value to 4 decimals, or `-` when there is none.
fn opt_4(v: Option<f64>) -> String {
    v.map_or("-".to_string(), |v| format!("{v:.4}"))
}

/// A per-trial CSV file's header: the swept key first, with a sweep, then `columns`.
fn header(set: &ScenarioSet, columns: &[&str]) -> Vec<String> {
    set.sweep
        .iter()
        .map(|(k, _)| k.clone())
        .chain(columns.iter().map(|c| c.to_string()))
        .collect()
}

/// The start of trial `t`'s row in a per-trial CSV file: its sweep value, with a sweep.
fn sweep_cell(set: &ScenarioSet, t: &TrialOutcome) -> Vec<String> {
    set.sweep
        .iter()
        .map(|(_, values)| values[t.point].to_string())
        .collect()
}

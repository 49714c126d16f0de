//! How `rig` shows a run's progress on stderr ([`rig::experiment::runner::Progress`]): a bar
//! (drawn only when stderr is a terminal), or, for the logs of a batch scheduler where a bar
//! would be noise, a line at the start, at every tenth of the trials and at the end.

use std::sync::{Mutex, OnceLock, PoisonError};
use std::time::Instant;

use rig::experiment::runner::Progress;

/// A progress bar of the run's trials (indicatif's, hidden when stderr is not a terminal).
#[derive(Default)]
pub struct Bar(OnceLock<indicatif::ProgressBar>);

impl Progress for Bar {
    fn start(&self, label: &str, total: usize) {
        let bar = indicatif::ProgressBar::new(total as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg} [{bar:40}] {pos}/{len} trials, {elapsed} elapsed, ETA {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar.set_message(label.to_string());
        let _ = self.0.set(bar);
    }

    fn advance(&self) {
        if let Some(bar) = self.0.get() {
            bar.inc(1);
        }
    }

    fn finish(&self) {
        if let Some(bar) = self.0.get() {
            bar.finish_and_clear();
        }
    }
}

/// Log lines of the run's progress.
#[derive(Default)]
pub struct Log(OnceLock<LogRun>);

/// The run a [`Log`] tells of.
struct LogRun {
    label: String,
    total: usize,
    /// Trials done, held while their line is written, so that the lines come in order.
    done: Mutex<usize>,
    start: Instant,
}

impl Progress for Log {
    fn start(&self, label: &str, total: usize) {
        let s = if total == 1 { "" } else { "s" };
        log_line(&format!("{label}: {total} trial{s} to run"));
        let _ = self.0.set(LogRun {
            label: label.to_string(),
            total,
            done: Mutex::new(0),
            start: Instant::now(),
        });
    }

    /// One more trial done: a line when it completes a tenth of them.
    fn advance(&self) {
        let Some(run) = self.0.get() else {
            return;
        };
        // A worker that panicked holding the count left it a count.
        let mut count = run.done.lock().unwrap_or_else(PoisonError::into_inner);
        *count += 1;
        let (n, total) = (*count, run.total);
        if n * 10 / total > (n - 1) * 10 / total {
            log_line(&format!(
                "{}: {n}/{total} trials, {:.1} s",
                run.label,
                run.start.elapsed().as_secs_f64()
            ));
        }
    }

    fn finish(&self) {}
}

/// Writes a progress line on stderr (a closed stderr is no reason to stop a run).
fn log_line(text: &str) {
    use std::io::Write as _;
    let _ = writeln!(std::io::stderr().lock(), "{text}");
}

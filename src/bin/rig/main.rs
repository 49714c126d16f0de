//! The `rig` command: see `rig --help` and the README.
//!
//! A thin layer over the library, as ripgrep's: [`args`] holds the flags as clap parses them;
//! each subcommand's module ([`identify`], [`synth`], [`sim`], [`scenario`], [`merge`],
//! [`design`], [`render`], [`init`]) turns them into the library's arguments, calls the library and hands
//! the typed result to the library's printers ([`rig::report`]); this file runs the subcommand,
//! prints its report and chooses the exit code; [`progress`] shows a run's progress.

mod args;
mod compensate;
mod design;
mod identify;
mod init;
mod load;
mod merge;
mod predict;
mod progress;
mod render;
mod scenario;
mod select;
mod sim;
mod synth;

use std::io::Write as _;

use clap::Parser as _;

use args::{Cli, Command};

/// The exit code of a command stopped by SIGINT, SIGTERM or SIGHUP (128 + SIGINT's number, as
/// shells report Ctrl-C).
const EXIT_STOPPED: i32 = 130;

/// What a command that ran to its end prints, and its exit code.
pub struct Outcome {
    /// The report, on stdout.
    pub text: String,
    /// 0, or [`rig::report::expect::EXIT_EXPECTATION_FAILED`] or
    /// [`rig::report::expect::EXIT_METHOD_FAILED`] (`rig scenario`, `rig merge`).
    pub code: u8,
    /// A line for stderr (why the code is not 0).
    pub note: Option<String>,
}

impl Outcome {
    /// A report and exit code 0.
    pub fn success(text: String) -> Outcome {
        Outcome {
            text,
            code: 0,
            note: None,
        }
    }
}

/// Parses the command line, runs it, prints its report on stdout, and reports an error chain on
/// stderr. Exit codes: 0 success (also when stdout is a closed pipe), 1 an error, 2 a command
/// line clap rejects, 3 (`rig scenario`, `rig merge`) the run completed and its report was written but an
/// expectation failed, 4 (the same) the report was written but a method succeeded in no trial
/// (both also when stdout is a closed pipe), 130 stopped by a signal.
fn main() {
    // A stop (Ctrl-C, a batch scheduler's SIGTERM at its time limit) waits for a commit in
    // progress, kills the external commands running and removes the outputs being built; it
    // exits holding the stop lock, so nothing starts after it (rig::stop).
    let _ = ctrlc::set_handler(|| {
        let mut held = rig::stop::hold();
        held.undo_all();
        let _ = writeln!(
            std::io::stderr().lock(),
            "error: stopped by a signal; the outputs being written were removed"
        );
        std::process::exit(EXIT_STOPPED);
    });
    let cli = Cli::parse();
    let code = match run(cli) {
        Ok(outcome) => {
            let code = print_stdout(&outcome.text, outcome.code);
            if let Some(note) = &outcome.note {
                let _ = writeln!(std::io::stderr().lock(), "{note}");
            }
            code
        }
        Err(e) => {
            let mut stderr = std::io::stderr().lock();
            let _ = writeln!(stderr, "error: {}", error_text(&e));
            1
        }
    };
    // Exits under the stop lock: a stop that has begun ends the process with its own code,
    // whatever this command was doing; one that comes later finds nothing to undo.
    let _held = rig::stop::hold();
    std::process::exit(i32::from(code))
}

/// Runs a parsed command; returns what it prints on stdout and its exit code.
fn run(cli: Cli) -> anyhow::Result<Outcome> {
    match cli.command {
        Command::Identify(args) => identify::run(&args).map(Outcome::success),
        Command::Predict(args) => predict::run(&args).map(Outcome::success),
        Command::Compensate(args) => compensate::run(&args).map(Outcome::success),
        Command::Synth(args) => synth::run(&args).map(Outcome::success),
        Command::Sim(args) => sim::run(&args).map(Outcome::success),
        Command::Scenario(args) => scenario::run(&args),
        Command::Design(args) if args.select.is_some() => select::run(&args).map(Outcome::success),
        Command::Design(args) => design::run(&args).map(Outcome::success),
        Command::Merge(args) => merge::run(&args),
        Command::Render(args) => render::run(&args).map(Outcome::success),
        Command::Init(args) => init::run(&args).map(Outcome::success),
    }
}

/// Prints the report and returns `code`; a closed pipe ends the program quietly (still with
/// `code`), any other failure (a full disk) is an error exit.
fn print_stdout(text: &str, code: u8) -> u8 {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => code,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => code,
        Err(e) => {
            let _ = writeln!(
                std::io::stderr().lock(),
                "error: cannot write to standard output: {e}"
            );
            1
        }
    }
}

/// An error and its causes in one line, each cause once: a cause whose text its context already
/// contains is not repeated; a value it echoes with a line break or another control character
/// shows it escaped.
fn error_text(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
    }
    rig::check::escape(&rig::check::shorten_numbers(&text)).into_owned()
}

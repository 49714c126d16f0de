//! The `rig` command: see `rig --help` and the README.
//!
//! A thin layer over the library, as ripgrep's: [`args`] holds the flags as clap parses them;
//! each subcommand's module ([`identify`], [`synth`], [`sim`], [`scenario`], [`design`]) turns
//! them into the library's arguments, calls the library and hands the typed result to the
//! library's printers ([`rig::report`]); this file runs the subcommand, prints its report and
//! chooses the exit code.

mod args;
mod design;
mod identify;
mod load;
mod scenario;
mod sim;
mod synth;

use std::io::Write as _;
use std::process::ExitCode;

use clap::Parser as _;

use args::{Cli, Command};

/// Parses the command line, runs it, prints its report on stdout, and reports an error chain on
/// stderr. Exit codes: 0 success (also when stdout is a closed pipe), 1 an error, 2 a command
/// line clap rejects.
fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(report) => print_stdout(&report),
        Err(e) => {
            let mut stderr = std::io::stderr().lock();
            let _ = writeln!(stderr, "error: {}", error_text(&e));
            ExitCode::FAILURE
        }
    }
}

/// Runs a parsed command; returns what it prints on stdout.
fn run(cli: Cli) -> anyhow::Result<String> {
    match cli.command {
        Command::Identify(args) => identify::run(&args),
        Command::Synth(args) => synth::run(&args),
        Command::Sim(args) => sim::run(&args),
        Command::Scenario(args) => scenario::run(&args),
        Command::Design(args) => design::run(&args),
    }
}

/// Prints the report; a closed pipe ends the program quietly, any other failure (a full disk) is
/// an error exit.
fn print_stdout(text: &str) -> ExitCode {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => {
            let _ = writeln!(
                std::io::stderr().lock(),
                "error: cannot write to standard output: {e}"
            );
            ExitCode::FAILURE
        }
    }
}

/// An error and its causes in one line, each cause once: a cause whose text its context already
/// contains is not repeated.
fn error_text(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
    }
    rig::check::shorten_numbers(&text)
}

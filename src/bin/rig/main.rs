//! The `rig` command: see `rig --help` and the README.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}

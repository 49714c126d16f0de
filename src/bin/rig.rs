//! The `rig` command: see `rig --help` and the README.

fn main() -> std::process::ExitCode {
    rig::cli::main()
}

//! Helpers shared by the integration tests.

use std::path::{Path, PathBuf};

use rig::model::robot::Robot;

/// Path of a file in the crate.
pub fn crate_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// One of the shipped robots, by file stem (`iis_head`, `scara`, `arm6`).
pub fn robot(name: &str) -> Robot {
    rig::model::urdf::load(&crate_path(&format!("urdf/{name}.urdf"))).expect("shipped URDF loads")
}

/// Runs the `rig` binary with `args` in `dir`; returns (success, stdout, stderr).
pub fn run_rig(dir: &Path, args: &[&str]) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_rig"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("rig runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

//! What the benchmarks share: the repository's files they run on.

use std::path::PathBuf;

use rig::model::robot::Robot;

/// `relative` (e.g. `scenarios/noisy.toml`) in the repository this package lives in.
pub fn repo_file(relative: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(relative)
}

/// The IIS binocular head as shipped (`urdf/iis_head.urdf`).
pub fn iis_head() -> Robot {
    let path = repo_file("urdf/iis_head.urdf");
    match rig::model::urdf::load(&path) {
        Ok(robot) => robot,
        Err(e) => panic!("{}: {e}", path.display()),
    }
}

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

/// A robot with one end on one prismatic joint: a plate facing the rig, slid sideways across
/// the view over ±1 m. At the rig's 1.5 m the paper's cameras see it only near the middle of the
/// slide (each camera's half field is about 0.38 m wide there).
pub const SLIDER_URDF: &str = r#"<robot name="slider">
  <link name="base"/>
  <link name="carriage"/>
  <link name="plate"/>
  <joint name="slide" type="prismatic">
    <parent link="base"/>
    <child link="carriage"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="100" velocity="1"/>
  </joint>
  <joint name="mount" type="fixed">
    <parent link="carriage"/>
    <child link="plate"/>
    <origin xyz="0 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
</robot>
"#;

//! The FIGAROH example (`examples/figaroh/`): its contest scenario run at 2 trials with the
//! toolbox in the loop, when a Python that imports `figaroh` is found (`FIGAROH_PYTHON`, or
//! `python3` on the PATH); otherwise the test says on stderr that it skipped its run, and why
//! (`.ci/run` prints which happened). `FIGAROH_PYTHON` set to a Python without the toolbox is a
//! failure, not a skip.

use std::process::Command;

use super::common;

/// The Python to run FIGAROH with, or why there is none. `FIGAROH_PYTHON` named but unable to
/// import the toolbox panics: whoever set it meant the test to run.
fn figaroh_python() -> Result<String, String> {
    let named = std::env::var("FIGAROH_PYTHON").ok();
    let python = named.clone().unwrap_or_else(|| "python3".into());
    let imports = Command::new(&python)
        .args(["-c", "import figaroh"])
        .output();
    let why = match imports {
        Ok(out) if out.status.success() => return Ok(python),
        // the traceback's last line: "ModuleNotFoundError: No module named 'figaroh'"
        Ok(out) => (String::from_utf8_lossy(&out.stderr).lines().last())
            .unwrap_or("no error message")
            .to_string(),
        Err(e) => e.to_string(),
    };
    match named {
        Some(p) => panic!("FIGAROH_PYTHON={p} cannot import figaroh: {why}"),
        None => Err(format!(
            "python3 cannot import figaroh ({why}); set FIGAROH_PYTHON to a Python that can"
        )),
    }
}

#[test]
fn the_figaroh_example_identifies_the_rigid_arm_as_well_as_the_refined_method() {
    let python = match figaroh_python() {
        Ok(p) => p,
        Err(why) => {
            eprintln!("tests/it/figaroh.rs: skipped the FIGAROH run: {why}");
            return;
        }
    };
    let file = "examples/figaroh/contest_ideal.toml";
    let text = std::fs::read_to_string(common::crate_path(file)).unwrap();
    let command = format!("command = [\"env\", \"FIGAROH_PYTHON={python}\", \"sh\",");
    let text = common::edited(
        &text,
        &[
            ("trials = 10", "trials = 2"),
            ("command = [\"sh\",", &command),
        ],
    );
    let set = common::scenario(&text, file);
    let (_, summary) = common::run_and_summarise(&set, 2);
    let methods = &summary.points[0].methods;
    let by_name = |name: &str| {
        (methods.iter().find(|m| m.method == name)).unwrap_or_else(|| panic!("no method {name}"))
    };
    let (refined, figaroh) = (by_name("refined"), by_name("figaroh"));
    // Every trial succeeds: the wrapper exits 1 when its export check finds calibrated.urdf
    // more than 1e-9 m from FIGAROH's own predictions, and the rig refuses a URDF in another
    // frame than the measurement frame.
    assert_eq!(figaroh.trials_ok, 2, "{:?}", figaroh.failures);
    let mean = |m: &rig::report::MethodSummary| m.truth_position_mm.as_ref().unwrap().mean;
    let (r, f) = (mean(refined), mean(figaroh));
    // Rigid joints and nearly isotropic tracker noise: FIGAROH's unweighted least squares and
    // the refinement's weighted one fit the same points with the same geometry, so their
    // held-out errors against the truth agree within 10 % (measured: 0.0495 and 0.0493 mm, the
    // trials 4.5 % apart at most; over 10 trials 0.0665 and 0.0661 mm).
    assert!((f - r).abs() <= 0.10 * r, "figaroh {f} mm, refined {r} mm");
}

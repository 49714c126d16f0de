//! The FIGAROH example (`examples/figaroh/`): its contest scenario run with the toolbox in the
//! loop (2 trials, and 1 with a coupling), when a Python that imports `figaroh` is found (`FIGAROH_PYTHON`, or
//! `python3` on the PATH); otherwise the test says on stderr that it skipped its run, and why
//! (`.ci/run` prints which happened). `FIGAROH_PYTHON` set to a Python without the toolbox is a
//! failure, not a skip. The contest files themselves are checked everywhere.

use std::process::Command;

use super::common;

/// The Python to run FIGAROH with, or why there is none. `FIGAROH_PYTHON` named but unable to
/// import the toolbox panics: whoever set it meant the test to run.
fn figaroh_python() -> Result<String, String> {
    // Empty is unset, as `${FIGAROH_PYTHON:-python3}` in figaroh.sh takes it.
    let named = std::env::var("FIGAROH_PYTHON")
        .ok()
        .filter(|p| !p.is_empty());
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

/// `contest_ideal.toml` at `trials` trials with `extra` appended, run with FIGAROH: the
/// refined method's and FIGAROH's mean held-out error against the truth (mm), every trial of
/// FIGAROH's succeeded. `None` (with the reason on stderr) where no Python imports FIGAROH.
fn contest(trials: usize, extra: &str) -> Option<(f64, f64)> {
    let python = match figaroh_python() {
        Ok(p) => p,
        Err(why) => {
            eprintln!("tests/it/figaroh.rs: skipped the FIGAROH run: {why}");
            return None;
        }
    };
    let file = "examples/figaroh/contest_ideal.toml";
    let text = std::fs::read_to_string(common::crate_path(file)).unwrap() + extra;
    let command = format!("command = [\"env\", \"FIGAROH_PYTHON={python}\", \"sh\",");
    let text = common::edited(
        &text,
        &[
            ("trials = 10", &format!("trials = {trials}")),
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
    assert_eq!(figaroh.trials_ok, trials, "{:?}", figaroh.failures);
    let mean = |m: &rig::report::MethodSummary| m.truth_position_mm.as_ref().unwrap().mean;
    Some((mean(refined), mean(figaroh)))
}

#[test]
fn the_figaroh_example_identifies_the_rigid_arm_as_well_as_the_refined_method() {
    let Some((r, f)) = contest(2, "") else {
        return;
    };
    // Rigid joints and nearly isotropic tracker noise: FIGAROH's unweighted least squares and
    // the refinement's weighted one fit the same points with the same geometry, so their
    // held-out errors against the truth agree within 10 % (measured: 0.0495 and 0.0493 mm, the
    // trials 4.5 % apart at most; over 10 trials 0.0665 and 0.0661 mm).
    assert!((f - r).abs() <= 0.10 * r, "figaroh {f} mm, refined {r} mm");
}

#[test]
fn the_figaroh_example_reads_the_controllers_joint_values_through_the_couplings() {
    // {data} holds the controller's elbow, measured from the upper arm's neighbour, and says
    // so on its first line; read as the URDF's, FIGAROH's fit missed by 323 mm.
    let Some((r, f)) = contest(1, "\n[couplings]\nelbow = \"elbow + shoulder_lift\"\n") else {
        return;
    };
    // As above, one trial (measured: 0.0509 and 0.0526 mm, as without the coupling).
    assert!((f - r).abs() <= 0.10 * r, "figaroh {f} mm, refined {r} mm");
}

#[test]
fn the_contest_scenarios_are_valid_and_run_the_wrapper_beside_them() {
    // Checked where FIGAROH is not installed too, so that CI catches a broken contest file.
    for physics in ["ideal", "derived"] {
        let file = format!("examples/figaroh/contest_{physics}.toml");
        let text = std::fs::read_to_string(common::crate_path(&file)).unwrap();
        let set = common::scenario(&text, &file);
        assert_eq!(set.name, format!("figaroh_{physics}"));
        let methods: Vec<&str> = (set.points[0].methods.iter()).map(|m| m.name()).collect();
        assert_eq!(methods, ["point", "refined", "compensated", "figaroh"]);
        assert_eq!(
            set.identifier_files(),
            [common::crate_path("examples/figaroh/figaroh.sh")],
            "{file}"
        );
        assert_eq!(set.points[0].trials, 10, "{file}");
    }
}

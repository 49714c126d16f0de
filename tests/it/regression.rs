//! The project's regression scenarios (`scenarios/regression/*.toml`): each is run through the
//! binary exactly as a user would run it, and must exit 0 with every one of its expectations
//! passed and listed in its JUnit file.

use crate::common::{crate_path, rig_command};

#[test]
fn every_regression_scenario_meets_its_expectations() {
    let mut files: Vec<_> = std::fs::read_dir(crate_path("scenarios/regression"))
        .expect("scenarios/regression exists")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 2, "{files:?}");
    let dir = tempfile::tempdir().unwrap();
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        let expectations = text.matches("[[expect]]").count();
        assert!(expectations > 0, "{}: no [[expect]]", file.display());
        let file_arg = file.to_str().unwrap();
        let out = rig_command(
            dir.path(),
            &[
                "scenario",
                file_arg,
                "--out",
                "out",
                "--junit",
                "junit.xml",
                "--threads",
                "2",
            ],
        )
        .output()
        .expect("rig runs");
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}:\n{stdout}\n{stderr}",
            file.display()
        );
        // Every expectation names one sweep point (`at`) or the only point in these files.
        assert!(
            stdout.contains(&format!("expectations: {expectations} passed, 0 failed")),
            "{}:\n{stdout}",
            file.display()
        );
        let junit = std::fs::read_to_string(dir.path().join("junit.xml")).unwrap();
        assert!(
            junit.contains(&format!("tests=\"{expectations}\" failures=\"0\"")),
            "{junit}"
        );
    }
}

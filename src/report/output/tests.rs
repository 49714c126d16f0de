//! Unit tests of the outputs: atomic files and sets, report directories, destination checks.

use super::*;

#[test]
fn writes_and_replaces_files_with_the_usual_permissions() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sub").join("a.txt");
    write_atomic(&path, b"one").unwrap();
    write_atomic(&path, b"two").unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "two");
    assert_eq!(
        std::fs::read_dir(path.parent().unwrap()).unwrap().count(),
        1
    );
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&path).unwrap().permissions().mode();
        assert_eq!(mode & 0o644, 0o644, "mode {mode:o}");
    }
}

#[test]
fn a_file_set_is_written_whole_or_not_at_all() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.txt");
    std::fs::write(&a, "old").unwrap();
    let sub = dir.path().join("sub");
    std::fs::create_dir(&sub).unwrap();
    let mut set = Outputs::new();
    set.add(&a, b"new").unwrap();
    set.add(&sub.join("b.txt"), b"b").unwrap();
    // Make the second rename fail: its staged file's folder moves away.
    std::fs::rename(&sub, dir.path().join("moved")).unwrap();
    assert!(set.commit().is_err());
    assert_eq!(std::fs::read_to_string(&a).unwrap(), "old", "a restored");
    let names = |d: &Path| {
        let mut n: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        n.sort();
        n
    };
    assert_eq!(names(dir.path()), ["a.txt", "moved"], "no backup left");
    // A destination that is a directory is refused, at staging and at the commit.
    let mut set = Outputs::new();
    assert!(set.add(dir.path(), b"b").is_err());
    let c = dir.path().join("c");
    set.add(&c, b"c").unwrap();
    set.add(&a, b"newer").unwrap();
    std::fs::create_dir(&c).unwrap();
    assert!(set.commit().is_err());
    assert_eq!(std::fs::read_to_string(&a).unwrap(), "old");
    assert_eq!(names(dir.path()), ["a.txt", "c", "moved"]);
    // A set dropped without a commit leaves neither its files nor the folders it made.
    let mut set = Outputs::new();
    set.add(&dir.path().join("new").join("deep").join("d.txt"), b"d")
        .unwrap();
    drop(set);
    assert_eq!(names(dir.path()), ["a.txt", "c", "moved"]);
}

#[test]
fn report_directories_replace_only_reports() {
    let dir = tempfile::tempdir().unwrap();
    let dest = dir.path().join("r");
    let r = ReportDir::create(&dest, "scenario").unwrap();
    r.write("data/one.csv", b"1").unwrap();
    r.commit().unwrap();
    assert!(dest.join(MANIFEST).is_file() && dest.join("data/one.csv").is_file());
    // A previous report is replaced whole.
    let r = ReportDir::create(&dest, "scenario").unwrap();
    r.write("two.csv", b"2").unwrap();
    r.commit().unwrap();
    assert!(!dest.join("data").exists() && dest.join("two.csv").is_file());
    // A directory of other files, a regular file, and `/` are refused.
    let other = dir.path().join("mine");
    std::fs::create_dir(&other).unwrap();
    std::fs::write(other.join("thesis.tex"), "x").unwrap();
    let e = ReportDir::create(&other, "scenario")
        .unwrap_err()
        .to_string();
    assert!(e.contains("mine") && e.contains("not a report"), "{e}");
    let file = dir.path().join("file.txt");
    std::fs::write(&file, "x").unwrap();
    let e = ReportDir::create(&file, "scenario")
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a directory"), "{e}");
    assert!(ReportDir::create(Path::new("/"), "scenario").is_err());
    // A report of another kind is not replaced.
    let e = ReportDir::create(&dest, "design").unwrap_err().to_string();
    assert!(
        e.contains("report of rig scenario") && e.contains("rig design"),
        "{e}"
    );
    assert!(dest.join("two.csv").is_file());
    assert!(ReportDir::create(Path::new("."), "scenario").is_err());
    // Nothing but the two outputs and the refused inputs is left behind.
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["file.txt", "mine", "r"]);
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}

#[test]
fn a_report_and_a_file_are_committed_together_or_not_at_all() {
    let dir = tempfile::tempdir().unwrap();
    let dest = dir.path().join("r");
    let junit = dir.path().join("junit.xml");
    let r = ReportDir::create(&dest, "scenario").unwrap();
    r.write("one.csv", b"1").unwrap();
    let mut set = Outputs::new();
    set.add_report(r).unwrap();
    set.add(&junit, b"first").unwrap();
    set.commit().unwrap();
    assert!(dest.join("one.csv").is_file());
    assert_eq!(std::fs::read_to_string(&junit).unwrap(), "first");
    // The second set's file cannot be put in place (its destination became a folder): the
    // report already swapped in is swapped back.
    let r = ReportDir::create(&dest, "scenario").unwrap();
    r.write("two.csv", b"2").unwrap();
    let mut set = Outputs::new();
    set.add_report(r).unwrap();
    let late = dir.path().join("late");
    set.add(&late, b"x").unwrap();
    std::fs::create_dir(&late).unwrap();
    assert!(set.commit().is_err());
    assert!(dest.join("one.csv").is_file() && !dest.join("two.csv").exists());
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["junit.xml", "late", "r"], "nothing staged is left");
}

#[test]
fn a_failed_report_leaves_no_folder_it_made() {
    let dir = tempfile::tempdir().unwrap();
    let dest = dir.path().join("a").join("b").join("r");
    let r = ReportDir::create(&dest, "scenario").unwrap();
    r.write("x.csv", b"x").unwrap();
    assert!(dir.path().join("a/b").is_dir());
    drop(r);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    // A folder that existed before stays.
    std::fs::create_dir(dir.path().join("a")).unwrap();
    drop(ReportDir::create(&dest, "scenario").unwrap());
    assert!(dir.path().join("a").is_dir() && !dir.path().join("a/b").exists());
}

#[test]
fn a_manifest_must_name_a_kind_of_report() {
    let dir = tempfile::tempdir().unwrap();
    for (manifest, is_report) in [
        (r#"{"rig_report": null}"#, false),
        (r#"{"rig_report": 3}"#, false),
        (r#"{"rig_report": "thesis"}"#, false),
        (r#"{"other": "scenario"}"#, false),
        (r#"{"rig_report": "scenario"}"#, true),
    ] {
        let d = dir.path().join("d");
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir(&d).unwrap();
        std::fs::write(d.join(MANIFEST), manifest).unwrap();
        std::fs::write(d.join("mine.txt"), "user").unwrap();
        assert_eq!(report_kind(&d).is_some(), is_report, "{manifest}");
        assert_eq!(
            check_report_destination(&d, "scenario").is_ok(),
            is_report,
            "{manifest}"
        );
    }
}

#[test]
fn only_the_rigs_own_junit_files_are_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("j.xml");
    assert!(check_junit_destination(&path).is_ok(), "absent");
    let other = "<?xml version=\"1.0\"?>\n<testsuite name=\"pytest\"></testsuite>\n";
    std::fs::write(&path, other).unwrap();
    let e = check_junit_destination(&path).unwrap_err().to_string();
    assert!(e.contains("not a JUnit report of the rig"), "{e}");
    let ours = format!("<?xml version=\"1.0\"?>\n{JUNIT_MARK}\n<testsuite/>\n");
    std::fs::write(&path, ours).unwrap();
    assert!(check_junit_destination(&path).is_ok());
}

#[test]
fn destinations_are_refused_when_their_names_are_too_long_or_they_meet_an_input() {
    let dir = tempfile::tempdir().unwrap();
    let long = dir.path().join("x".repeat(300));
    let e = check_file_destination(&long).unwrap_err().to_string();
    assert!(e.contains("300 bytes"), "{e}");
    assert!(check_report_destination(&long, "scenario").is_err());
    let input = dir.path().join("robot.urdf");
    std::fs::write(&input, "r").unwrap();
    let link = dir.path().join("hard.urdf");
    std::fs::hard_link(&input, &link).unwrap();
    let e = check_apart(&link, std::slice::from_ref(&input))
        .unwrap_err()
        .to_string();
    assert!(e.contains("robot.urdf"), "a hard link of an input: {e}");
    let a = dir.path().join("out");
    let outputs = [
        Destination::Report {
            dir: &a,
            kind: "scenario",
        },
        Destination::File(&a.join("j.xml")),
    ];
    assert!(
        check_destinations(&outputs, &[]).is_err(),
        "an output inside another"
    );
}

#[test]
fn a_new_only_file_is_never_put_over_one_that_exists_or_appears_before_the_commit() {
    let dir = tempfile::tempdir().unwrap();
    let dest = dir.path().join("scenario.toml");
    // Nothing there: written.
    let mut outputs = Outputs::new();
    outputs.add_new(&dest, b"first").unwrap();
    outputs.commit().unwrap();
    assert_eq!(std::fs::read(&dest).unwrap(), b"first");
    // There already: refused at the commit, the file kept.
    let mut outputs = Outputs::new();
    outputs.add_new(&dest, b"second").unwrap();
    let e = outputs.commit().unwrap_err().to_string();
    assert!(e.contains("exists"), "{e}");
    assert_eq!(std::fs::read(&dest).unwrap(), b"first");
    // Made between staging and commit: refused too, the other file kept.
    let late = dir.path().join("late.toml");
    let mut outputs = Outputs::new();
    outputs.add_new(&late, b"mine").unwrap();
    std::fs::write(&late, b"theirs").unwrap();
    assert!(outputs.commit().is_err());
    assert_eq!(std::fs::read(&late).unwrap(), b"theirs");
    // Nothing of the rig's left beside them.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

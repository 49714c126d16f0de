//! Stops at random moments: `rig scenario` (with `--junit`), `rig identify`, `rig synth` and
//! `rig merge`, each alternately writing two different outputs (A, B) to the same destinations,
//! are sent SIGINT, SIGTERM or SIGHUP after a random delay within their run. Every stop must
//! leave the destinations holding the complete previous output or the complete new one (the
//! JUnit file always of the same run as the report), nothing beside them (no staged file, no
//! hidden previous report, no folder made for them when there was nothing before), no
//! temporary folder, and exit with 130; a command the signal reached after its end exits as
//! usual with the new output, one it reached before its handler was installed dies of the
//! signal with the previous output.
//!
//! `RIG_STOP_COUNT=N`: N stops per command (default 25; `RIG_STOP_COUNT=130` makes 520 in
//! one run); `RIG_STOP_SEED=S` another seed. The test prints its tally with `--nocapture`.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustix::process::{Pid, Signal, kill_process};

use crate::common::{crate_path, rig_command, snapshot};
use crate::nothing_lost::quick_scenario;

/// What a folder holds ([`snapshot`]); `None` when it does not exist.
type Contents = Option<BTreeMap<String, Vec<u8>>>;

fn contents(dir: &Path) -> Contents {
    dir.is_dir().then(|| {
        let mut files = snapshot(dir);
        // The methods' times differ from run to run: only that they are there, and parse as the
        // rig's CSV and JSON, is compared.
        for (name, bytes) in files.iter_mut() {
            if name.ends_with("timings.csv") || name.ends_with("timings.json") {
                let text = String::from_utf8(std::mem::take(bytes)).unwrap();
                let whole = match name.ends_with(".json") {
                    true => serde_json::from_str::<serde_json::Value>(&text).is_ok(),
                    false => text.starts_with("trial,method,status,wall_s,cpu_s\n"),
                };
                *bytes = format!("timings, whole: {whole}").into_bytes();
            }
        }
        files
    })
}

/// One command's two versions, writing into `out/`.
struct Case {
    name: &'static str,
    versions: [Vec<&'static str>; 2],
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "scenario",
            versions: [
                vec![
                    "scenario",
                    "a.toml",
                    "--out",
                    "out/r",
                    "--junit",
                    "out/j.xml",
                ],
                vec![
                    "scenario",
                    "b.toml",
                    "--out",
                    "out/r",
                    "--junit",
                    "out/j.xml",
                ],
            ],
        },
        Case {
            name: "identify",
            versions: [
                vec![
                    "identify",
                    "--urdf",
                    "head.urdf",
                    "--data",
                    "a.csv",
                    "--out",
                    "out/cal",
                ],
                vec![
                    "identify",
                    "--urdf",
                    "head.urdf",
                    "--data",
                    "b.csv",
                    "--out",
                    "out/cal",
                ],
            ],
        },
        Case {
            name: "synth",
            versions: [
                vec![
                    "synth",
                    "--urdf",
                    "head.urdf",
                    "--out",
                    "out/s.csv",
                    "--seed",
                    "1",
                ],
                vec![
                    "synth",
                    "--urdf",
                    "head.urdf",
                    "--out",
                    "out/s.csv",
                    "--seed",
                    "2",
                ],
            ],
        },
        Case {
            name: "merge",
            versions: [
                vec![
                    "merge",
                    "sa0",
                    "sa1",
                    "--out",
                    "out/m",
                    "--junit",
                    "out/mj.xml",
                ],
                vec![
                    "merge",
                    "sb0",
                    "sb1",
                    "--out",
                    "out/m",
                    "--junit",
                    "out/mj.xml",
                ],
            ],
        },
    ]
}

/// The inputs of every case.
fn sandbox() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::copy(crate_path("urdf/iis_head.urdf"), d.join("head.urdf")).unwrap();
    std::fs::create_dir(d.join("tmp")).unwrap();
    for (name, seed) in [("a", 1), ("b", 2)] {
        let text = quick_scenario(name, "head.urdf", seed, "[\"point\"]")
            .replace("trials = 3", "trials = 20");
        std::fs::write(d.join(format!("{name}.toml")), text).unwrap();
        for k in 0..2 {
            let (spec, out) = (format!("{k}/2"), format!("s{name}{k}"));
            run_ok(
                d,
                &[
                    "scenario",
                    &format!("{name}.toml"),
                    "--shard",
                    &spec,
                    "--out",
                    &out,
                ],
            );
        }
        let seed = seed.to_string();
        let csv = format!("{name}.csv");
        run_ok(
            d,
            &[
                "synth",
                "--urdf",
                "head.urdf",
                "--out",
                &csv,
                "--seed",
                &seed,
            ],
        );
    }
    dir
}

fn run_ok(d: &Path, args: &[&str]) {
    let out = rig_command(d, args)
        .env("TMPDIR", d.join("tmp"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// How stops ended, for the tally.
#[derive(Default, Debug)]
struct Tally {
    stops: usize,
    /// Exit 130 with the previous output, or with the new one (the stop came after the
    /// commit), or with nothing where nothing was.
    previous: usize,
    new: usize,
    /// Killed by the signal before the handler was installed.
    before_handler: usize,
    /// The command had ended (exit 0) when the signal came.
    completed: usize,
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[test]
fn a_stop_at_any_moment_leaves_the_previous_or_the_new_output_whole() {
    let stops = env_usize("RIG_STOP_COUNT", 25);
    let seed = env_usize("RIG_STOP_SEED", 23) as u64;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dir = sandbox();
    let d = dir.path();
    let mut lines = Vec::new();
    for case in cases() {
        let tally = stress(d, &case, stops, &mut rng);
        lines.push(format!("{}: {tally:?}", case.name));
        assert_eq!(tally.stops, stops);
        // The delays fall within the runs: most stops must have come while the command ran.
        assert!(
            tally.previous + tally.new + tally.before_handler >= stops / 2,
            "{}: {tally:?}",
            case.name
        );
    }
    println!("stops (seed {seed}):\n{}", lines.join("\n"));
}

/// Runs `case`'s versions in turn, each stopped at a random moment, `stops` times.
fn stress(d: &Path, case: &Case, stops: usize, rng: &mut ChaCha8Rng) -> Tally {
    let out = d.join("out");
    let _ = std::fs::remove_dir_all(&out);
    // The reference outputs, and how long a run takes (the shortest of three).
    let mut reference: [Contents; 2] = [None, None];
    let mut took = Duration::MAX;
    for _ in 0..3 {
        for (v, version) in case.versions.iter().enumerate() {
            let start = Instant::now();
            run_ok(d, version);
            took = took.min(start.elapsed());
            reference[v] = contents(&out);
        }
    }
    assert_ne!(reference[0], reference[1], "{}: A and B differ", case.name);
    let mut state: Option<usize> = Some(1);
    let mut tally = Tally::default();
    for i in 0..stops {
        // Now and then from nothing: a stop must then leave nothing, not even `out/`.
        if i % 5 == 4 {
            let _ = std::fs::remove_dir_all(&out);
            state = None;
        }
        let next = state.map_or(0, |s| 1 - s);
        let spawned = Instant::now();
        let mut child = rig_command(d, &case.versions[next])
            .env("TMPDIR", d.join("tmp"))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Half the stops anywhere in the run, half near its end, where the outputs are written
        // and committed.
        let at = if rng.random_range(0..2) == 0 {
            rng.random_range(0.0..1.0)
        } else {
            rng.random_range(0.6..1.1)
        };
        let delay = took.mul_f64(at);
        std::thread::sleep(delay);
        let signal = [Signal::INT, Signal::TERM, Signal::HUP][rng.random_range(0..3)];
        let _ = kill_process(Pid::from_raw(child.id() as i32).unwrap(), signal);
        let stderr = {
            use std::io::Read as _;
            let mut s = String::new();
            child.stderr.take().unwrap().read_to_string(&mut s).unwrap();
            s
        };
        let status = child.wait().unwrap();
        if status.success() {
            // The references may have run while other tests loaded the machine: a run that
            // ended before its stop says how long a run takes now, so that the delays stay
            // within the runs.
            took = took.min(spawned.elapsed());
        }
        let now = contents(&out);
        let is_new = now == reference[next];
        let is_previous = match state {
            Some(s) => now == reference[s],
            None => now.is_none(),
        };
        let what = format!(
            "{} stop {i} ({signal:?} after {delay:?}): {status:?}, new {is_new}, previous {is_previous}: {stderr}",
            case.name
        );
        use std::os::unix::process::ExitStatusExt as _;
        match (status.code(), status.signal()) {
            (Some(130), _) if is_previous => tally.previous += 1,
            (Some(130), _) if is_new => tally.new += 1,
            (Some(0), _) if is_new => tally.completed += 1,
            (None, Some(_)) if is_previous => tally.before_handler += 1,
            _ => panic!(
                "{what}\nnow: {:?}",
                now.map(|n| n.into_keys().collect::<Vec<_>>())
            ),
        }
        let temporaries: Vec<_> = std::fs::read_dir(d.join("tmp")).unwrap().collect();
        assert!(temporaries.is_empty(), "{what}: temporary folders left");
        assert!(
            !std::fs::read_dir(d).unwrap().any(|e| {
                e.unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with(".rig-")
            }),
            "{what}: a staged file beside out/"
        );
        if is_new {
            state = Some(next);
        }
        tally.stops += 1;
    }
    tally
}

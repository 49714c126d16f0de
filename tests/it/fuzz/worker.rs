//! Library cases run in a worker process: this test binary started again on the ignored test
//! `fuzz::library_worker`, under an address-space limit, told which cases to run through an
//! environment variable. A thread cannot be stopped, so a hang would keep a core busy for the
//! rest of the run, and an allocation failure aborts the whole process; in a worker either ends
//! only the worker, which is restarted after the case that hung or crashed.
//!
//! Protocol on the worker's stdout, one line each: `@@fuzz start I`, `@@fuzz stage I NAME`
//! (before every stage), `@@fuzz done I JSON` (the [`Outcome`]).

use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use super::inputs::Bases;
use super::library::{self, Ctx, Target};
use super::oracle::{self, Kind, Outcome};

/// The variable that makes `fuzz::library_worker` a worker: `TARGET START END SEED DIR` (DIR: a
/// scratch directory).
pub const WORKER_ENV: &str = "RIG_FUZZ_WORKER";

/// Address-space limit of worker processes and of the binary under test, KiB: a runaway
/// allocation fails there (and is counted as a crash) instead of exhausting the machine.
pub const MEMORY_LIMIT_KB: u64 = 4 * 1024 * 1024;

/// A command that runs `program` under [`MEMORY_LIMIT_KB`].
pub fn limited(program: &std::path::Path) -> Command {
    let mut c = Command::new("/bin/sh");
    c.arg("-c")
        .arg(format!(
            "ulimit -v {MEMORY_LIMIT_KB} 2>/dev/null; exec \"$0\" \"$@\""
        ))
        .arg(program);
    c
}

/// The worker's side: runs the cases named by [`WORKER_ENV`] and reports each on stdout.
pub fn serve(spec: &str) {
    let parts: Vec<&str> = spec.split_whitespace().collect();
    let [target, start, end, seed, scratch] = parts[..] else {
        panic!("{WORKER_ENV}: expected 'TARGET START END SEED DIR', got '{spec}'");
    };
    let target = Target::from_name(target).expect("a known target");
    let (start, end, seed): (u64, u64, u64) = (
        start.parse().expect("START"),
        end.parse().expect("END"),
        seed.parse().expect("SEED"),
    );
    let bases = Bases::load();
    // The scratch directory belongs to the parent, which removes it even if this worker dies.
    let work = library::prepare_work(std::path::Path::new(scratch), &bases);
    oracle::install_panic_hook();
    let out = std::io::stdout();
    println!();
    let say = |line: String| {
        let mut o = out.lock();
        let _ = writeln!(o, "@@fuzz {line}");
        let _ = o.flush();
    };
    for index in start..end {
        say(format!("start {index}"));
        let case = library::generate(target, seed, index, &bases);
        let announce = |stage: &str| say(format!("stage {index} {stage}"));
        let mut ctx = Ctx::new(&announce, &case.input);
        let _ = oracle::take_panic();
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            library::run(&case, &bases, &work, &mut ctx)
        }));
        let mut outcome = match result {
            Ok(Ok(kind)) => Outcome::new(kind, "", ""),
            Ok(Err(f)) => Outcome::new(
                f.kind,
                format!("{}: {}: {}", target.name(), ctx.current, f.class),
                f.detail,
            ),
            Err(_) => {
                let p = oracle::take_panic().unwrap_or(oracle::PanicRecord {
                    message: "(no panic recorded)".into(),
                    location: "?".into(),
                    backtrace: None,
                });
                let mut o = Outcome::new(
                    Kind::Panic,
                    format!(
                        "{}: {}: panic at {}: {}",
                        target.name(),
                        ctx.current,
                        p.location,
                        oracle::normalise(&p.message)
                    ),
                    format!(
                        "{} panicked at {}: {}",
                        ctx.current,
                        p.location,
                        oracle::short(&p.message, 400)
                    ),
                );
                o.backtrace = p.backtrace;
                o
            }
        };
        outcome.stages = std::mem::take(&mut ctx.stages);
        outcome.notes = std::mem::take(&mut ctx.notes);
        say(format!(
            "done {index} {}",
            serde_json::to_string(&outcome).expect("an outcome serializes")
        ));
    }
}

enum Line {
    Start(u64),
    Stage(u64, String),
    Done(u64, Box<Outcome>),
}

fn parse_line(line: &str) -> Option<Line> {
    // The test harness prints `test NAME ... ` without a newline before the test's own output,
    // so the first line may carry a prefix.
    let rest = &line[line.find("@@fuzz ")? + "@@fuzz ".len()..];
    let (word, rest) = rest.split_once(' ')?;
    let (index, rest) = rest.split_once(' ').unwrap_or((rest, ""));
    let index: u64 = index.parse().ok()?;
    match word {
        "start" => Some(Line::Start(index)),
        "stage" => Some(Line::Stage(index, rest.to_string())),
        "done" => serde_json::from_str(rest)
            .ok()
            .map(|o| Line::Done(index, Box::new(o))),
        _ => None,
    }
}

/// The parent's side: runs cases `range` of `target` in worker processes, each case bounded by
/// `timeout`; a hang kills the worker, a crash ends it, and the next worker resumes after that
/// case. Returns every case's outcome and time.
pub fn run_cases(
    target: Target,
    range: std::ops::Range<u64>,
    seed: u64,
    timeout: Duration,
) -> Vec<(u64, Outcome, Duration)> {
    let exe = std::env::current_exe().expect("the test binary");
    let scratch = tempfile::Builder::new()
        .prefix("rig-fuzz-worker-")
        .tempdir()
        .expect("a scratch directory");
    let mut results = Vec::new();
    let mut next = range.start;
    while next < range.end {
        let mut child = limited(&exe)
            .args([
                "fuzz::library_worker",
                "--exact",
                "--ignored",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(
                WORKER_ENV,
                format!(
                    "{} {next} {} {seed} {}",
                    target.name(),
                    range.end,
                    scratch.path().display()
                ),
            )
            .env("RUST_BACKTRACE", "1")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the worker starts");
        let (tx, rx) = mpsc::channel();
        let stdout = child.stdout.take().expect("piped");
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if let Some(l) = parse_line(&line)
                    && tx.send(l).is_err()
                {
                    break;
                }
            }
        });
        let mut stderr = child.stderr.take().expect("piped");
        let stderr_reader = std::thread::spawn(move || {
            let mut buf = Vec::new();
            let _ = stderr.read_to_end(&mut buf);
            String::from_utf8_lossy(&buf).to_string()
        });
        let started_worker = Instant::now();
        let mut current: Option<(u64, Instant, String)> = None;
        loop {
            match rx.recv_timeout(Duration::from_millis(50)) {
                Ok(Line::Start(i)) => current = Some((i, Instant::now(), "start".into())),
                Ok(Line::Stage(i, s)) => {
                    if let Some(c) = current.as_mut()
                        && c.0 == i
                    {
                        c.2 = s;
                    }
                }
                Ok(Line::Done(i, outcome)) => {
                    let t = current.take().map_or(Duration::ZERO, |c| c.1.elapsed());
                    results.push((i, *outcome, t));
                    next = i + 1;
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if let Some((i, t0, stage)) = &current
                        && t0.elapsed() > timeout
                    {
                        let _ = child.kill();
                        let _ = child.wait();
                        let o = Outcome::new(
                            Kind::Hang,
                            format!("{}: {stage}: hang", target.name()),
                            format!(
                                "no result within {} s; last stage started: {stage}",
                                timeout.as_secs()
                            ),
                        );
                        results.push((*i, o, t0.elapsed()));
                        next = i + 1;
                        break;
                    }
                    if current.is_none() && started_worker.elapsed() > Duration::from_secs(120) {
                        let _ = child.kill();
                        panic!("the fuzz worker for {} did not start", target.name());
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    let status = child.wait().expect("the worker ends");
                    let tail = stderr_reader.join().unwrap_or_default();
                    match current.take() {
                        Some((i, t0, stage)) => {
                            use std::os::unix::process::ExitStatusExt;
                            let how = match status.signal() {
                                Some(s) => format!("signal {s}"),
                                None => format!("exit {}", status.code().unwrap_or(-1)),
                            };
                            let abort = tail
                                .lines()
                                .find(|l| {
                                    l.contains("memory allocation of")
                                        || l.contains("fatal runtime error")
                                        || l.contains("overflow")
                                })
                                .unwrap_or("")
                                .to_string();
                            let why = if abort.contains("memory allocation of") {
                                "allocation failure".to_string()
                            } else {
                                how.clone()
                            };
                            let mut o = Outcome::new(
                                Kind::Crash,
                                format!("{}: {stage}: crash ({why})", target.name()),
                                format!(
                                    "the worker died ({how}) in stage {stage}: {}",
                                    oracle::short(&abort, 300)
                                ),
                            );
                            o.backtrace = Some(oracle::top_frames(&tail));
                            results.push((i, o, t0.elapsed()));
                            next = i + 1;
                        }
                        None => {
                            assert!(
                                next >= range.end,
                                "the fuzz worker for {} ended early ({status}) before case {next}: {tail}",
                                target.name()
                            );
                        }
                    }
                    break;
                }
            }
        }
    }
    results
}

//! Binary cases: the `rig` binary run with mutated files and mutated flag values, in a fresh
//! sandbox each, under a time bound and an address-space limit.
//!
//! The sandbox is `ROOT/a/b/cwd` (the binary runs in `cwd`), with files that belong to the user
//! and must survive every run: `ROOT/precious.txt`, `ROOT/a/b/precious.txt`, `cwd/existing.txt`,
//! `cwd/keep/precious.txt` and `cwd/results/other/keep.txt`. A scenario's `name` decides where
//! the report goes when `--out` is absent; the binary is run without `--out` only when that
//! path (`results/NAME`) stays inside the sandbox, else `--out out` is given.
//!
//! Each case ends as: a clean error (exit 1 or 2, no panic, stderr starting with `error:`, and
//! the sandbox exactly as before), or a success (exit 0, stdout free of non-finite numbers, every
//! new file inside the output location, each one reading back with the rig's own readers and
//! free of non-finite numbers, no temporary file left, the user's files untouched).

use std::collections::BTreeMap;
use std::hash::{Hash, Hasher};
use std::io::Read;
use std::path::{Component, Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

use rand::RngExt;

use super::inputs::{Bases, UrdfBase};
use super::mutate::{self, Format, Rng, chance, pick};
use super::oracle::{self, Kind, Outcome};
use super::worker::limited;

/// An input file of a binary case: its name in `cwd`, its contents, and the base it was
/// mutated from (name and contents) if it was.
pub type InputFile = (String, Vec<u8>, Option<(String, Vec<u8>)>);

/// One generated binary case.
pub struct BinCase {
    pub sub: &'static str,
    pub args: Vec<String>,
    /// Input files in `cwd`: (name, contents, the base it was mutated from if it was).
    pub files: Vec<InputFile>,
    pub ops: Vec<String>,
    /// Where the command may write, relative to `cwd` (`None`: nowhere).
    pub outputs: Vec<PathBuf>,
    pub stdout: StdoutMode,
}

/// Where the binary's stdout goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StdoutMode {
    /// A pipe the test reads.
    Pipe,
    /// `/dev/full`: every write fails; the command must fail with a message.
    Full,
    /// A pipe whose reader is gone: the command must end without a panic (quietly).
    Closed,
}

impl BinCase {
    pub fn label(&self) -> String {
        format!("bin {}", self.sub)
    }

    pub fn command_line(&self) -> String {
        let quoted: Vec<String> = self
            .args
            .iter()
            .map(|a| {
                if a.is_empty()
                    || a.contains(|c: char| c.is_whitespace() || "\"'$;&|<>*?".contains(c))
                {
                    format!("'{}'", a.replace('\'', "'\\''"))
                } else {
                    a.clone()
                }
            })
            .collect();
        format!("rig {}", quoted.join(" "))
    }
}

const FLOATS: &[&str] = &[
    "NaN", "inf", "-inf", "1e308", "-1e308", "-0", "1e-400", "-1", "0", "1e-5", "1e300", "1e12",
    "abc", "", "1e-9", "180",
];
const COUNTS: &[&str] = &[
    "0",
    "1",
    "2",
    "1000",
    "1001",
    "1000000000",
    "18446744073709551615",
    "-1",
    "1e9",
    "",
    "abc",
];
/// Output folders: inside the working directory, but also `.`, `..`, an existing file, a
/// folder of the user's, another report's parent.
const DIR_OUTS: &[&str] = &[
    "out/deep/er",
    ".",
    "..",
    "",
    "existing.txt",
    "keep",
    "results",
    "results/other",
    "robot.urdf",
];

/// A flag of a subcommand: values that must work, and values that must be refused cleanly (or,
/// for some, may work but must not break anything).
struct Flag {
    name: &'static str,
    /// Chance that the flag is given with a valid value when it is not the one mutated.
    p: f64,
    valid: &'static [&'static str],
    special: &'static [&'static str],
}

const fn flag(
    name: &'static str,
    p: f64,
    valid: &'static [&'static str],
    special: &'static [&'static str],
) -> Flag {
    Flag {
        name,
        p,
        valid,
        special,
    }
}

const SYNTH_FLAGS: &[Flag] = &[
    flag("--samples-per-joint", 1.0, &["4"], COUNTS),
    flag(
        "--test-samples",
        1.0,
        &["3"],
        &["0", "1", "100000", "18446744073709551615", "-1", ""],
    ),
    flag(
        "--seed",
        0.2,
        &["1", "7", "42"],
        &["0", "18446744073709551615", "-1", "abc", ""],
    ),
    flag("--noise-mm", 0.3, &["0", "0.05", "0.1"], FLOATS),
    flag("--origin-mm", 0.15, &["0", "1", "2"], FLOATS),
    flag("--origin-deg", 0.15, &["0", "0.5"], FLOATS),
    flag("--axis-deg", 0.15, &["0", "0.5"], FLOATS),
    flag("--encoder-deg", 0.15, &["0", "1"], FLOATS),
    flag(
        "--range-fraction",
        0.15,
        &["0.5", "0.8", "1"],
        &[
            "NaN", "inf", "-1", "0", "-0", "1e-400", "1.5", "1e-5", "3e-6", "1e-300", "abc", "",
        ],
    ),
    flag(
        "--camera",
        0.2,
        &["none", "gaussian", "gaussian"],
        &["render", "bogus", "", "GAUSSIAN"],
    ),
    flag("--noise-px", 0.1, &["0", "0.1", "0.5"], FLOATS),
];

const SIM_FLAGS: &[Flag] = &[
    flag(
        "--preset",
        0.2,
        &["ideal", "realistic"],
        &["bogus", "", "kinematic"],
    ),
    flag(
        "--backlash-deg",
        0.15,
        &["0", "0.05", "0.1"],
        &[
            "NaN", "inf", "-1", "180", "90", "1000", "1e308", "1e-400", "-0", "abc", "",
        ],
    ),
    flag(
        "--backlash-mm",
        0.15,
        &["0", "0.01"],
        &[
            "NaN", "inf", "-1", "1000", "1e308", "1e-400", "-0", "abc", "",
        ],
    ),
    flag("--stiffness-nm-per-rad", 0.1, &["100", "800"], FLOATS),
    flag("--stiffness-n-per-m", 0.1, &["1e5", "2e6"], FLOATS),
    flag(
        "--compliance",
        0.1,
        &["LINK=300", "LINK=300,300,2000"],
        &[
            "nope=1",
            "LINK=1,2",
            "LINK=NaN",
            "LINK=",
            "=5",
            "LINK=1e-300",
            "LINK=1e308",
            "LINK=-1",
            "LINK",
        ],
    ),
];

const IDENTIFY_FLAGS: &[Flag] = &[
    flag(
        "--method",
        0.6,
        &["point", "refined"],
        &["", "bogus", "POINT", "pose-joint", "pose-all"],
    ),
    flag("--out", 0.6, &["out"], DIR_OUTS),
    flag(
        "--truth",
        0.35,
        &["truth.urdf"],
        &["missing.urdf", "", ".", "data.csv", "robot.urdf"],
    ),
    flag(
        "--urdf",
        1.0,
        &["robot.urdf"],
        &["missing.urdf", "", ".", "keep", "data.csv"],
    ),
    flag(
        "--data",
        1.0,
        &["data.csv"],
        &["missing.csv", "", ".", "robot.urdf", "keep"],
    ),
];

const SCENARIO_FLAGS: &[Flag] = &[
    flag("--out", 0.5, &["out"], DIR_OUTS),
    flag(
        "--threads",
        0.2,
        &["1", "2"],
        &[
            "0",
            "100000",
            "257",
            "18446744073709551615",
            "-1",
            "abc",
            "",
        ],
    ),
];

const DESIGN_FLAGS: &[Flag] = &[
    flag("--out", 0.5, &["out"], DIR_OUTS),
    flag(
        "--target-mm",
        0.5,
        &["1", "0.5", "0.1"],
        &[
            "0", "-1", "NaN", "inf", "1e-400", "1e308", "1e-9", "abc", "",
        ],
    ),
    flag(
        "--confirm",
        0.05,
        &["1"],
        &[
            "0",
            "2",
            "18446744073709551615",
            "-1",
            "1e12",
            "1000000",
            "100001",
        ],
    ),
];

/// Adds `flags` to `args`: the one at `mutated` (if any) with a special value, the others
/// with valid values with their chance. `link` replaces `LINK` in values.
fn add_flags(
    rng: &mut Rng,
    flags: &[Flag],
    mutated: Option<usize>,
    link: &str,
    args: &mut Vec<String>,
    ops: &mut Vec<String>,
) -> BTreeMap<&'static str, String> {
    let mut given = BTreeMap::new();
    for (i, f) in flags.iter().enumerate() {
        let value = if Some(i) == mutated {
            let v = pick(rng, f.special).replace("LINK", link);
            ops.push(format!("{} {v:?}", f.name));
            v
        } else if chance(rng, f.p) {
            pick(rng, f.valid).replace("LINK", link)
        } else {
            continue;
        };
        args.push(f.name.to_string());
        args.push(value.clone());
        given.insert(f.name, value);
    }
    given
}

/// A file, mutated when `mutate` is set.
fn file(
    rng: &mut Rng,
    mutate: bool,
    name: &str,
    base_name: &str,
    base: &[u8],
    format: Format,
    ops: &mut Vec<String>,
) -> InputFile {
    if mutate {
        let m = if format == Format::Toml {
            mutate::mutate_scenario(rng, &String::from_utf8_lossy(base))
        } else {
            mutate::mutate(rng, base, format)
        };
        ops.extend(m.ops.iter().map(|o| format!("{name}: {o}")));
        let base = match m.rewritten_base {
            Some(b) => (format!("{base_name}, as re-written by toml"), b),
            None => (base_name.to_string(), base.to_vec()),
        };
        (name.to_string(), m.bytes, Some(base))
    } else {
        (name.to_string(), base.to_vec(), None)
    }
}

/// The case's `robot.urdf`: the shipped URDF `u`, mutated when `mutate` is set.
fn robot_file(rng: &mut Rng, mutate: bool, u: &UrdfBase, ops: &mut Vec<String>) -> InputFile {
    let base_name = format!("urdf/{}.urdf", u.name);
    file(
        rng,
        mutate,
        "robot.urdf",
        &base_name,
        u.text.as_bytes(),
        Format::Urdf,
        ops,
    )
}

/// What one binary case changes: one input file, one flag, or (rarely) both.
#[derive(Clone, Copy, PartialEq)]
enum Focus {
    File(usize),
    Flag,
    Both(usize),
    /// Nothing (the case changes where stdout goes instead).
    Nothing,
}

impl Focus {
    fn file(self, k: usize) -> bool {
        matches!(self, Focus::File(f) | Focus::Both(f) if f == k)
    }
    fn flag(self) -> bool {
        matches!(self, Focus::Flag | Focus::Both(_))
    }
}

/// Chooses the focus: file `k` with weight `weights[k]`, a flag with `flag_weight`, and one in
/// ten cases a file and a flag.
fn focus(rng: &mut Rng, weights: &[u32], flag_weight: u32, stdout: StdoutMode) -> Focus {
    if stdout != StdoutMode::Pipe {
        return Focus::Nothing;
    }
    let total: u32 = weights.iter().sum::<u32>() + flag_weight;
    let mut r = rng.random_range(0..total);
    let both = chance(rng, 0.1);
    for (k, &w) in weights.iter().enumerate() {
        if r < w {
            return if both { Focus::Both(k) } else { Focus::File(k) };
        }
        r -= w;
    }
    if both {
        Focus::Both(rng.random_range(0..weights.len()))
    } else {
        Focus::Flag
    }
}

fn robot_base(rng: &mut Rng, bases: &Bases) -> usize {
    match rng.random_range(0..10) {
        0..=5 => 0,
        6..=7 => 1,
        _ => 2,
    }
    .min(bases.urdfs.len() - 1)
}

/// Generates binary case `index`.
pub fn generate(seed: u64, index: u64, bases: &Bases) -> BinCase {
    let mut rng = mutate::case_rng(seed, "bin", index);
    let sub = match index % 20 {
        0..=5 => "identify",
        6..=10 => "synth",
        11..=14 => "sim",
        15..=17 => "scenario",
        _ => "design",
    };
    let mut ops = Vec::new();
    let mut files = Vec::new();
    let mut args: Vec<String> = vec![sub.to_string()];
    let mut outputs = Vec::new();
    let rng = &mut rng;
    let stdout = match rng.random_range(0..25) {
        0 => StdoutMode::Full,
        1 => StdoutMode::Closed,
        _ => StdoutMode::Pipe,
    };
    match stdout {
        StdoutMode::Full => ops.push("stdout is /dev/full".to_string()),
        StdoutMode::Closed => ops.push("stdout is a pipe nobody reads (closed)".to_string()),
        StdoutMode::Pipe => {}
    }
    match sub {
        "identify" => {
            let k = match rng.random_range(0..20) {
                0..=8 => 0,
                9..=15 => 1,
                16..=17 => 2,
                _ => 3,
            };
            let base = &bases.csvs[k];
            let u = bases.urdf(base.urdf);
            let f = focus(rng, &[55, 15, 10], 20, stdout);
            files.push(file(
                rng,
                f.file(0),
                "data.csv",
                &format!("{} data (synthesized)", base.name),
                &base.csv,
                Format::Csv,
                &mut ops,
            ));
            files.push(robot_file(rng, f.file(1), u, &mut ops));
            files.push(file(
                rng,
                f.file(2),
                "truth.urdf",
                &format!("{} truth (synthesized)", base.name),
                base.truth_urdf.as_bytes(),
                Format::Urdf,
                &mut ops,
            ));
            let mutated = f.flag().then(|| rng.random_range(0..IDENTIFY_FLAGS.len()));
            let mut flags_given = add_flags(rng, IDENTIFY_FLAGS, mutated, "", &mut args, &mut ops);
            if base.name == "head_camera"
                && mutated != Some(0)
                && chance(rng, 0.5)
                && let Some(m) = flags_given.get_mut("--method")
            {
                // The pose methods need the camera's orientation columns.
                let v = pick(rng, &["pose-joint", "pose-all"]).to_string();
                let at = args.iter().position(|a| a == "--method").expect("given") + 1;
                args[at] = v.clone();
                *m = v;
            }
            if let Some(o) = flags_given.get("--out") {
                outputs.push(PathBuf::from(o));
            }
        }
        "synth" => {
            let u = &bases.urdfs[robot_base(rng, bases)];
            let f = focus(rng, &[45, 10], 45, stdout);
            files.push(robot_file(rng, f.file(0), u, &mut ops));
            let out = if f.file(1) {
                let o = pick(
                    rng,
                    &[
                        "sub/missing/head.csv",
                        "",
                        ".",
                        "keep",
                        "head",
                        "robot.urdf",
                        "out/",
                        "..",
                        "existing.txt/x.csv",
                    ],
                )
                .to_string();
                ops.push(format!("--out {o:?}"));
                o
            } else {
                "head.csv".to_string()
            };
            let p = Path::new(&out);
            let stem = p
                .file_stem()
                .map_or("data".to_string(), |s| s.to_string_lossy().to_string());
            outputs.push(p.to_path_buf());
            outputs.push(p.with_file_name(format!("{stem}_true.urdf")));
            args.extend(["--urdf".into(), "robot.urdf".into(), "--out".into(), out]);
            let mutated = f.flag().then(|| rng.random_range(0..SYNTH_FLAGS.len()));
            add_flags(rng, SYNTH_FLAGS, mutated, "", &mut args, &mut ops);
            if chance(rng, 0.1) {
                args.push("--move-earlier-joints".into());
            }
        }
        "sim" => {
            let u = &bases.urdfs[robot_base(rng, bases)];
            let f = focus(rng, &[40, 35], 25, stdout);
            files.push(robot_file(rng, f.file(0), u, &mut ops));
            args.extend(["--urdf".into(), "robot.urdf".into()]);
            let robot = &u.robot;
            // Configurations within the limits; with focus 1, one value (or name) is special.
            let mut specs: Vec<Vec<String>> = Vec::new();
            for _ in 0..rng.random_range(1..=3) {
                let mut items = Vec::new();
                for _ in 0..rng.random_range(1..=3) {
                    let joint = robot.movable(rng.random_range(0..robot.dof()));
                    let range = joint.range();
                    let v = range.lower + range.span() * rng.random_range(0.1..0.9);
                    items.push(format!("{}={v:.4}", joint.name));
                }
                specs.push(items);
            }
            if f.file(1) {
                let s = rng.random_range(0..specs.len());
                let i = rng.random_range(0..specs[s].len());
                let (name, _) = specs[s][i]
                    .split_once('=')
                    .map(|(n, v)| (n.to_string(), v.to_string()))
                    .expect("NAME=VALUE");
                let new = match rng.random_range(0..10) {
                    0 => format!("nope={}", 0),
                    1 => "=0".to_string(),
                    2 => format!("{name}=0,{name}=0.1"),
                    3 => String::new(),
                    _ => {
                        let v = pick(
                            rng,
                            &[
                                "NaN", "inf", "-inf", "1e9mm", "1e308", "-0", "", "10deg", "15mm",
                                "0.2rad", "1e-400", "5m", "1e6", "-1e9deg", "abc", "1e308deg",
                                "100deg", "-1000mm",
                            ],
                        );
                        format!("{name}={v}")
                    }
                };
                ops.push(format!("--q item {:?} -> {new:?}", specs[s][i]));
                specs[s][i] = new;
            }
            for items in specs {
                args.extend(["--q".into(), items.join(",")]);
            }
            let link = (robot.leaf_links().first())
                .map_or("base_link".to_string(), |&l| robot.link(l).name.clone());
            let mutated = f.flag().then(|| rng.random_range(0..SIM_FLAGS.len()));
            add_flags(rng, SIM_FLAGS, mutated, &link, &mut args, &mut ops);
        }
        _ => {
            // scenario, design
            let base = pick(rng, &bases.scenarios);
            let u = bases.urdf(base.urdf);
            let f = focus(rng, &[65, 15], 20, stdout);
            let scenario = file(
                rng,
                f.file(0),
                "case.toml",
                &format!("scenarios/{}.toml (reduced)", base.name),
                base.reduced.as_bytes(),
                Format::Toml,
                &mut ops,
            );
            files.push(robot_file(rng, f.file(1), u, &mut ops));
            let name = scenario_name(&scenario.1);
            files.push(scenario);
            args.push("case.toml".into());
            let flags = if sub == "design" {
                DESIGN_FLAGS
            } else {
                SCENARIO_FLAGS
            };
            let mutated = f.flag().then(|| rng.random_range(0..flags.len()));
            let mut given = add_flags(rng, flags, mutated, "", &mut args, &mut ops);
            let suffix = if sub == "design" { "_design" } else { "" };
            let default_out = name.as_ref().map(|n| format!("results/{n}{suffix}"));
            let safe = default_out
                .as_ref()
                .is_none_or(|p| stays_inside(Path::new(p), 3));
            if !safe && !given.contains_key("--out") {
                ops.push(format!(
                    "name {:?} would leave the sandbox: --out out",
                    name.clone().unwrap_or_default()
                ));
                args.extend(["--out".into(), "out".into()]);
                given.insert("--out", "out".into());
            }
            outputs.push(PathBuf::from(match given.get("--out") {
                Some(o) => o.clone(),
                None => default_out.unwrap_or_else(|| format!("results/case{suffix}")),
            }));
        }
    }
    if ops.is_empty() && stdout == StdoutMode::Pipe {
        // Nothing was changed after all (a flag mutated to its own kind of value cannot
        // happen, but a focus can land on nothing): mutate the first input.
        let (name, bytes, base) = files.first_mut().expect("every case has a file");
        let format = if name.ends_with(".csv") {
            Format::Csv
        } else if name.ends_with(".toml") {
            Format::Toml
        } else {
            Format::Urdf
        };
        let m = if format == Format::Toml {
            mutate::mutate_scenario(rng, &String::from_utf8_lossy(bytes))
        } else {
            mutate::mutate(rng, bytes, format)
        };
        *base = Some(match m.rewritten_base {
            Some(b) => (format!("{name} (unmutated, as re-written by toml)"), b),
            None => (format!("{name} (unmutated)"), bytes.clone()),
        });
        ops.extend(m.ops.iter().map(|o| format!("{name}: {o}")));
        *bytes = m.bytes;
    }
    BinCase {
        sub,
        args,
        files,
        ops,
        outputs,
        stdout,
    }
}

/// The scenario name the rig would take from `text` (`None`: the file stem; also when the
/// file does not parse, in which case the rig does not get as far as the name).
fn scenario_name(text: &[u8]) -> Option<String> {
    let t: toml::Table = std::str::from_utf8(text).ok()?.parse().ok()?;
    match t.get("name")? {
        toml::Value::String(s) => Some(s.clone()),
        _ => None,
    }
}

/// Whether `path`, relative to a directory `depth` levels below the sandbox root, stays strictly
/// inside the sandbox whatever it names.
fn stays_inside(path: &Path, depth: i32) -> bool {
    let mut d = depth;
    for c in path.components() {
        match c {
            Component::Normal(_) => d += 1,
            Component::CurDir => {}
            Component::ParentDir => {
                d -= 1;
                if d < 1 {
                    return false;
                }
            }
            Component::RootDir | Component::Prefix(_) => return false,
        }
    }
    d >= 1
}

/// Every path under `root` with a hash of its contents (directories: `None`).
fn snapshot(root: &Path) -> BTreeMap<PathBuf, Option<u64>> {
    let mut map = BTreeMap::new();
    oracle::walk(root, |p, is_dir| {
        let rel = p.strip_prefix(root).expect("under root").to_path_buf();
        let hash = (is_dir != Some(true)).then(|| {
            let mut h = std::collections::hash_map::DefaultHasher::new();
            std::fs::read(p).unwrap_or_default().hash(&mut h);
            h.finish()
        });
        map.insert(rel, hash);
    });
    map
}

const PRECIOUS: &[(&str, &str)] = &[
    ("precious.txt", "the sandbox root's own file\n"),
    (
        "a/b/precious.txt",
        "a file two levels above the working directory\n",
    ),
    ("a/b/cwd/existing.txt", "an existing regular file\n"),
    (
        "a/b/cwd/keep/precious.txt",
        "a file in a folder the user keeps\n",
    ),
    ("a/b/cwd/results/other/keep.txt", "another report's file\n"),
];

/// A sandbox for case `case`, ready to run in.
pub struct Sandbox {
    pub root: tempfile::TempDir,
    pub cwd: PathBuf,
}

pub fn sandbox(case: &BinCase) -> Sandbox {
    let root = tempfile::Builder::new()
        .prefix("rig-fuzz-")
        .tempdir()
        .expect("a temporary directory");
    for (p, text) in PRECIOUS {
        let path = root.path().join(p);
        std::fs::create_dir_all(path.parent().expect("a parent")).expect("sandbox");
        std::fs::write(&path, text).expect("sandbox");
    }
    let cwd = root.path().join("a/b/cwd");
    for (name, bytes, _) in &case.files {
        let path = cwd.join(name);
        std::fs::create_dir_all(path.parent().expect("a parent")).expect("sandbox");
        std::fs::write(path, bytes).expect("sandbox");
    }
    Sandbox { root, cwd }
}

/// Runs case `case` with `timeout`; the sandbox is left for the caller.
pub fn run(case: &BinCase, bases: &Bases, sb: &Sandbox, timeout: Duration) -> Outcome {
    let root = sb.root.path();
    let before = snapshot(root);
    let stdout_to = match case.stdout {
        StdoutMode::Pipe => Stdio::piped(),
        StdoutMode::Full => Stdio::from(
            std::fs::OpenOptions::new()
                .write(true)
                .open("/dev/full")
                .expect("/dev/full"),
        ),
        StdoutMode::Closed => {
            let (reader, writer) = std::io::pipe().expect("a pipe");
            drop(reader);
            Stdio::from(writer)
        }
    };
    let mut child = limited(Path::new(env!("CARGO_BIN_EXE_rig")))
        .args(&case.args)
        .current_dir(&sb.cwd)
        .env("RUST_BACKTRACE", "1")
        .env_remove("RUST_LOG")
        .stdin(Stdio::null())
        .stdout(stdout_to)
        .stderr(Stdio::piped())
        .spawn()
        .expect("rig starts");
    let out_pipe = child.stdout.take();
    let mut err_pipe = child.stderr.take().expect("piped");
    let out_reader = std::thread::spawn(move || {
        let mut b = Vec::new();
        if let Some(mut p) = out_pipe {
            let _ = p.read_to_end(&mut b);
        }
        b
    });
    let err_reader = std::thread::spawn(move || {
        let mut b = Vec::new();
        let _ = err_pipe.read_to_end(&mut b);
        b
    });
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break Some(s);
        }
        if t0.elapsed() > timeout {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let stdout = String::from_utf8_lossy(&out_reader.join().unwrap_or_default()).to_string();
    let stderr = String::from_utf8_lossy(&err_reader.join().unwrap_or_default()).to_string();
    let label = case.label();
    let Some(status) = status else {
        return Outcome::new(
            Kind::Hang,
            format!("{label}: hang"),
            format!("killed after {} s", timeout.as_secs()),
        );
    };
    use std::os::unix::process::ExitStatusExt;
    if case.stdout == StdoutMode::Closed && status.signal() == Some(13) {
        // Killed by SIGPIPE: the usual quiet end of a command whose reader went away.
        return Outcome::new(Kind::CleanError, "", "SIGPIPE");
    }
    if let Some(sig) = status.signal() {
        let why = if stderr.contains("memory allocation of") {
            "allocation failure".to_string()
        } else {
            format!("signal {sig}")
        };
        let mut o = Outcome::new(
            Kind::Crash,
            format!("{label}: crash ({why})"),
            format!(
                "killed by signal {sig}; stderr: {}",
                oracle::short(stderr.trim(), 400)
            ),
        );
        o.backtrace = Some(oracle::top_frames(&stderr));
        return o;
    }
    let code = status.code().unwrap_or(-1);
    if code == 101 || stderr.contains("panicked at") {
        let (location, message) = panic_of(&stderr);
        let mut o = Outcome::new(
            Kind::Panic,
            format!(
                "{label}: panic at {location}: {}",
                oracle::normalise(&message)
            ),
            format!(
                "exit {code}, panicked at {location}: {}",
                oracle::short(&message, 300)
            ),
        );
        o.backtrace = Some(oracle::top_frames(&stderr));
        return o;
    }
    match case.stdout {
        StdoutMode::Pipe => {}
        StdoutMode::Closed => {
            // Any exit without a panic is a quiet end.
            let kind = if code == 0 {
                Kind::Success
            } else {
                Kind::CleanError
            };
            return Outcome::new(kind, "", "");
        }
        StdoutMode::Full => {
            return if code == 0 {
                Outcome::new(
                    Kind::Violation,
                    format!("{label}: exit 0 although stdout could not be written (/dev/full)"),
                    "exit 0 with stdout on /dev/full",
                )
            } else if stderr.lines().any(|l| l.starts_with("error:")) {
                Outcome::new(Kind::CleanError, "", oracle::short(stderr.trim(), 200))
            } else {
                Outcome::new(
                    Kind::Violation,
                    format!("{label}: exit {code} without an 'error:' message (/dev/full)"),
                    format!("stderr: {}", oracle::short(stderr.trim(), 200)),
                )
            };
        }
    }
    let after = snapshot(root);
    let cwd_rel = PathBuf::from("a/b/cwd");
    let mut names: Vec<String> = Vec::new();
    for (name, bytes, _) in &case.files {
        names.extend(oracle::input_names(name, bytes));
    }
    names.extend(oracle::arg_names(&case.args));
    let mut o = if code == 0 {
        success(case, bases, sb, &before, &after, &cwd_rel, &stdout, &names)
    } else {
        error(case, code, &stderr, &before, &after)
    };
    if o.class.is_empty() && o.kind.is_failure() {
        o.class = label;
    }
    o
}

fn panic_of(stderr: &str) -> (String, String) {
    let Some(at) = stderr.find("panicked at ") else {
        return ("?".into(), oracle::short(stderr, 200));
    };
    let rest = &stderr[at + "panicked at ".len()..];
    let (loc, msg) = rest.split_once('\n').unwrap_or((rest, ""));
    let loc = loc.trim_end_matches(':');
    // file:line:col -> file:line
    let loc = match loc.rsplit_once(':') {
        Some((fl, col)) if col.chars().all(|c| c.is_ascii_digit()) => fl.to_string(),
        _ => loc.to_string(),
    };
    let loc = oracle::short_location(&loc);
    let msg = msg
        .lines()
        .take_while(|l| !l.starts_with("stack backtrace:") && !l.starts_with("note:"))
        .collect::<Vec<_>>()
        .join(" ");
    (loc, msg)
}

fn changes(
    before: &BTreeMap<PathBuf, Option<u64>>,
    after: &BTreeMap<PathBuf, Option<u64>>,
) -> (Vec<PathBuf>, Vec<PathBuf>, Vec<PathBuf>) {
    let created: Vec<PathBuf> = after
        .keys()
        .filter(|p| !before.contains_key(*p))
        .cloned()
        .collect();
    let changed: Vec<PathBuf> = after
        .iter()
        .filter(|(p, h)| before.get(*p).is_some_and(|b| b != *h))
        .map(|(p, _)| p.clone())
        .collect();
    let deleted: Vec<PathBuf> = before
        .keys()
        .filter(|p| !after.contains_key(*p))
        .cloned()
        .collect();
    (created, changed, deleted)
}

fn list(paths: &[PathBuf]) -> String {
    let mut shown: Vec<String> = paths
        .iter()
        .take(4)
        .map(|p| p.display().to_string())
        .collect();
    if paths.len() > 4 {
        shown.push(format!("… {} more", paths.len() - 4));
    }
    shown.join(", ")
}

fn generic(paths: &[PathBuf]) -> String {
    let mut g: Vec<String> = paths
        .iter()
        .map(|p| {
            let s = p.display().to_string();
            let s = s.strip_prefix("a/b/cwd/").unwrap_or(&s).to_string();
            // Group by the top of the path.
            let mut parts = s.splitn(2, '/');
            let top = oracle::generic_name(parts.next().unwrap_or(""));
            match parts.next() {
                Some(_) => format!("{top}/…"),
                None => top,
            }
        })
        .collect();
    g.sort();
    g.dedup();
    g.truncate(3);
    g.join(", ")
}

fn error(
    case: &BinCase,
    code: i32,
    stderr: &str,
    before: &BTreeMap<PathBuf, Option<u64>>,
    after: &BTreeMap<PathBuf, Option<u64>>,
) -> Outcome {
    let label = case.label();
    let first = stderr
        .lines()
        .find(|l| !l.trim().is_empty() && !l.starts_with("warning:"))
        .unwrap_or("");
    if !first.starts_with("error:") {
        return Outcome::new(
            Kind::Violation,
            format!("{label}: exit {code} without an 'error:' message"),
            format!("exit {code}; stderr: {}", oracle::short(stderr.trim(), 300)),
        );
    }
    if code != 1 && code != 2 {
        return Outcome::new(
            Kind::Violation,
            format!("{label}: unexpected exit code {code}"),
            format!("exit {code}; stderr: {}", oracle::short(stderr.trim(), 300)),
        );
    }
    // `rig merge` prints nothing but its error (no progress, no warning).
    if case.sub == "merge" && stderr.trim_end().lines().count() > 1 {
        return Outcome::new(
            Kind::Violation,
            format!("{label}: an error of more than one line"),
            format!("exit {code}; stderr: {}", oracle::short(stderr.trim(), 300)),
        );
    }
    let (created, changed, deleted) = changes(before, after);
    if !created.is_empty() || !changed.is_empty() || !deleted.is_empty() {
        let mut what = Vec::new();
        if !created.is_empty() {
            what.push(format!("created {}", list(&created)));
        }
        if !changed.is_empty() {
            what.push(format!("changed {}", list(&changed)));
        }
        if !deleted.is_empty() {
            what.push(format!("deleted {}", list(&deleted)));
        }
        let all: Vec<PathBuf> = created
            .iter()
            .chain(&changed)
            .chain(&deleted)
            .cloned()
            .collect();
        return Outcome::new(
            Kind::Violation,
            format!("{label}: failed but touched files ({})", generic(&all)),
            format!(
                "exit {code} ({}) but {}",
                oracle::short(first, 200),
                what.join("; ")
            ),
        );
    }
    let mut o = Outcome::new(Kind::CleanError, "", oracle::short(first, 300));
    let input: String = case
        .files
        .iter()
        .map(|(_, b, _)| String::from_utf8_lossy(b).to_string())
        .chain(case.args.iter().cloned())
        .collect();
    if code == 1 {
        o.notes = oracle::message_notes(first, &input)
            .into_iter()
            .map(|n| format!("{label}: {n}"))
            .collect();
    }
    o
}

/// A violation when `paths` is not empty: the class says `what` was done to which kinds of file
/// (so that one finding gathers every case of it), the detail `detail` of the listed paths.
fn none_or_violation(
    label: &str,
    paths: &[PathBuf],
    what: &str,
    detail: impl FnOnce(String) -> String,
) -> Result<(), Box<Outcome>> {
    if paths.is_empty() {
        return Ok(());
    }
    Err(Box::new(Outcome::new(
        Kind::Violation,
        format!("{label}: {what} ({})", generic(paths)),
        detail(list(paths)),
    )))
}

/// After an exit 0: the user's files are kept, files that were there before are replaced only
/// where `synth --out` names them, nothing is deleted or written outside the case's outputs,
/// and no temporary file is left.
fn files_kept(
    case: &BinCase,
    label: &str,
    before: &BTreeMap<PathBuf, Option<u64>>,
    after: &BTreeMap<PathBuf, Option<u64>>,
    cwd_rel: &Path,
    (created, changed, deleted): (&[PathBuf], &[PathBuf], &[PathBuf]),
) -> Result<(), Box<Outcome>> {
    // The user's files.
    let touched: Vec<PathBuf> = PRECIOUS
        .iter()
        .map(|(p, _)| PathBuf::from(p))
        .filter(|p| changed.contains(p) || deleted.contains(p))
        .collect();
    none_or_violation(
        label,
        &touched,
        "replaced or deleted the user's files",
        |l| format!("exit 0 but {l} changed or deleted"),
    )?;
    // Files that were there before may be replaced only when they are what `synth --out`
    // names; a report folder never replaces a file.
    let replaced: Vec<PathBuf> = changed
        .iter()
        .chain(deleted)
        .filter(|p| before.get(*p).is_some_and(|h| h.is_some()))
        .filter(|p| {
            case.sub != "synth"
                || !case
                    .outputs
                    .iter()
                    .any(|o| crate::common::normalise_path(&cwd_rel.join(o)) == **p)
        })
        .cloned()
        .collect();
    none_or_violation(
        label,
        &replaced,
        "replaced or deleted existing files",
        |l| format!("exit 0 but changed or deleted {l}"),
    )?;
    let allowed: Vec<PathBuf> = case
        .outputs
        .iter()
        .map(|o| crate::common::normalise_path(&cwd_rel.join(o)))
        .collect();
    let inside = |p: &Path| {
        allowed
            .iter()
            .any(|a| p.starts_with(a) || (before.get(p).is_none() && a.starts_with(p)))
    };
    let bad_deleted: Vec<PathBuf> = deleted.iter().filter(|p| !inside(p)).cloned().collect();
    none_or_violation(label, &bad_deleted, "deleted files it did not write", |l| {
        format!("exit 0 but deleted {l}")
    })?;
    let outside: Vec<PathBuf> = created
        .iter()
        .chain(changed)
        .filter(|p| !inside(p))
        .cloned()
        .collect();
    none_or_violation(label, &outside, "wrote outside its output location", |l| {
        format!("exit 0; allowed {}, but wrote {l}", list(&allowed))
    })?;
    let leftovers: Vec<PathBuf> = after
        .keys()
        .filter(|p| {
            p.components().any(|c| {
                let s = c.as_os_str().to_string_lossy();
                s.starts_with(".rig-") || s.starts_with(".tmp")
            })
        })
        .cloned()
        .collect();
    none_or_violation(label, &leftovers, "left temporary files", |l| {
        format!("exit 0 but left {l}")
    })
}

#[allow(clippy::too_many_arguments)]
fn success(
    case: &BinCase,
    _bases: &Bases,
    sb: &Sandbox,
    before: &BTreeMap<PathBuf, Option<u64>>,
    after: &BTreeMap<PathBuf, Option<u64>>,
    cwd_rel: &Path,
    stdout: &str,
    names: &[String],
) -> Outcome {
    let label = case.label();
    let root = sb.root.path();
    let (created, changed, deleted) = changes(before, after);
    let changes = (&created[..], &changed[..], &deleted[..]);
    if let Err(o) = files_kept(case, &label, before, after, cwd_rel, changes) {
        return *o;
    }
    if let Some(ctx) = oracle::non_finite_in_text(stdout, names) {
        return Outcome::new(
            Kind::NonFinite,
            format!("{label}: non-finite number on stdout"),
            format!("stdout: …{ctx}…"),
        );
    }
    // The nominal robot the written CSVs are for, as given (the run may overwrite the file).
    let robot = case
        .files
        .iter()
        .find(|(n, _, _)| n == "robot.urdf")
        .and_then(|(_, bytes, _)| {
            std::panic::catch_unwind(|| {
                rig::model::urdf::parse(&String::from_utf8_lossy(bytes), "robot.urdf").ok()
            })
            .ok()
            .flatten()
        });
    let mut notes = Vec::new();
    for p in created.iter().chain(&changed) {
        let path = root.join(p);
        if path.is_dir() {
            continue;
        }
        // The rig's readers run in this process: a panic there is a finding, not the end.
        let checked = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            oracle::check_file(&path, robot.as_ref(), names)
        }));
        match checked {
            Ok(Ok(n)) => notes.extend(n.into_iter().map(|n| format!("{label}: {n}"))),
            Ok(Err(f)) => {
                return Outcome::new(f.kind, format!("{label}: {}", f.class), f.detail);
            }
            Err(_) => {
                return Outcome::new(
                    Kind::Panic,
                    format!("{label}: reading back {} panics", p.display()),
                    "a reader of the rig panicked on a file the binary wrote",
                );
            }
        }
    }
    let mut o = Outcome::new(Kind::Success, "", "");
    o.notes = notes;
    o
}

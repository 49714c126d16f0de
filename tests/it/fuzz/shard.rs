//! Shard cases: `rig merge` of real shards whose `shard.json` and `outcomes.json` were edited,
//! run by the binary cases' sandbox and oracle (`super::binary`): a clean error (exit 1, one line
//! on stderr, nothing written) or a merged report whose numbers are all finite and whose files
//! read back.
//!
//! The bases are made once per test process, each a scenario run as two shards by the binary
//! (the head with points and the point and refined methods; the head's camera over a noise
//! sweep, losing views, with a pose method; the arm and the tracker with the compensated method),
//! and kept in memory. A case edits one shard's `outcomes.json` (the hash in its `shard.json`
//! updated, nine times in ten, so that the edit gets past it), its `shard.json` (one shard's,
//! or both alike, as a consistent edit would), or both: a number of the JSON set to a special
//! value (negative, zero, huge, tiny, beyond `u64`, scaled, off by one), a string, a boolean or
//! a null replaced, an array element dropped, repeated or swapped, a key dropped or added, a
//! value of the wrong type, or, one edit in eight, the text itself (a number swapped for a
//! special one, bytes flipped).

use std::path::Path;
use std::sync::OnceLock;

use rand::RngExt;
use serde_json::{Number, Value};

use super::binary::{BinCase, InputFile, StdoutMode};
use super::mutate::{self, Rng, chance, pick};
use crate::shard::tamper::sha256_hex;

/// A base of the shard cases: the files of a scenario's two shards, by path (`s0/shard.json`),
/// with the scenario `a.toml` and its robot.
pub struct ShardBase {
    pub name: &'static str,
    pub files: Vec<(String, Vec<u8>)>,
}

/// The scenarios of the bases (robot file name, robot URDF, scenario text with `ROBOT`).
const SCENARIOS: &[(&str, &str, &str, &str)] = &[
    (
        "head_points",
        "robot.urdf",
        "urdf/iis_head.urdf",
        "name = \"head_points\"\nrobot = \"ROBOT\"\nseed = 1\ntrials = 2\nmethods = [\"point\", \"refined\"]\n[nongeometric]\npreset = \"kinematic\"\n[camera]\nmodel = \"points\"\npoint_noise_mm = 0.05\n[plan]\nsamples_per_joint = 5\ntest_configurations = 4\n",
    ),
    (
        "head_camera",
        "robot.urdf",
        "urdf/iis_head.urdf",
        "name = \"head_camera\"\nrobot = \"ROBOT\"\nseed = 17\ntrials = 1\nmethods = [\"point\", \"pose-joint\"]\n[nongeometric]\npreset = \"kinematic\"\n[camera]\nmodel = \"gaussian\"\n[plan]\nsamples_per_joint = 6\ntest_configurations = 4\n[plan.joints.pan]\nrange_deg = 80\n[sweep]\nkey = \"camera.noise_px\"\nvalues = [0.1, 0.5]\n",
    ),
    (
        "arm_tracker",
        // Not `robot.urdf`: the data files name the target's link, which the plain arm lacks,
        // so the oracle does not read them back against it.
        "arm6.urdf",
        "urdf/arm6.urdf",
        "name = \"arm_tracker\"\nrobot = \"ROBOT\"\nseed = 1\ntrials = 2\nmethods = [\"point\", \"refined\", \"compensated\"]\n[nongeometric]\npreset = \"realistic\"\n[tracker]\ndistance_mm = 3000.0\n[[targets]]\nname = \"smr\"\nlink = \"tool0\"\nkind = \"reflector\"\nxyz_mm = [0.0, 10.0, 0.0]\nrpy_deg = [-90.0, 0.0, 0.0]\n[plan]\nsamples_per_joint = 8\ntest_configurations = 5\nrange_fraction = 0.5\n[plan.joints.shoulder_pan]\nrange_deg = 15\n[plan.joints.wrist_2]\nrange_deg = 15\n",
    ),
];

/// The bases, made on first use.
pub fn bases() -> &'static [ShardBase] {
    static BASES: OnceLock<Vec<ShardBase>> = OnceLock::new();
    BASES.get_or_init(|| SCENARIOS.iter().map(make_base).collect())
}

fn make_base(&(name, robot_file, urdf, text): &(&'static str, &str, &str, &str)) -> ShardBase {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let d = dir.path();
    let robot = std::fs::read(crate::common::crate_path(urdf)).expect("shipped URDF");
    std::fs::write(d.join(robot_file), &robot).expect("base");
    std::fs::write(d.join("a.toml"), text.replace("ROBOT", robot_file)).expect("base");
    for k in 0..2 {
        let (ok, _, stderr) = crate::common::run_rig(
            d,
            &[
                "scenario",
                "a.toml",
                "--shard",
                &format!("{k}/2"),
                "--out",
                &format!("s{k}"),
            ],
        );
        assert!(ok, "shard base {name}, shard {k}/2: {stderr}");
    }
    let (ok, _, stderr) = crate::common::run_rig(d, &["merge", "s0", "s1", "--out", "m"]);
    assert!(
        ok,
        "shard base {name}: the unmutated shards do not merge: {stderr}"
    );
    let mut files = Vec::new();
    for p in super::oracle::files_under(d) {
        let rel = p.strip_prefix(d).expect("under the base").to_path_buf();
        // The merge reads a shard's manifests and outcomes only (its rows and data files are
        // for a look before the merge).
        let read = ["rig-report.json", "shard.json", "outcomes.json"]
            .iter()
            .any(|f| rel.ends_with(f));
        if rel.parent() == Some(Path::new("")) || (read && !rel.starts_with("m")) {
            let bytes = std::fs::read(&p).expect("base file");
            files.push((rel.display().to_string(), bytes));
        }
    }
    ShardBase { name, files }
}

/// A step into a JSON value.
#[derive(Clone, Debug)]
enum Step {
    Key(String),
    Index(usize),
}

/// Every path into `v` below it, depth first.
fn paths(v: &Value, at: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    let children: Vec<(Step, &Value)> = match v {
        Value::Object(m) => m.iter().map(|(k, c)| (Step::Key(k.clone()), c)).collect(),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .map(|(i, c)| (Step::Index(i), c))
            .collect(),
        _ => return,
    };
    for (step, child) in children {
        at.push(step);
        out.push(at.clone());
        paths(child, at, out);
        at.pop();
    }
}

fn node_ref<'a>(v: &'a Value, path: &[Step]) -> &'a Value {
    path.iter().fold(v, |v, s| match s {
        Step::Key(k) => &v[k.as_str()],
        Step::Index(i) => &v[*i],
    })
}

fn node<'a>(v: &'a mut Value, path: &[Step]) -> &'a mut Value {
    path.iter().fold(v, |v, s| match s {
        Step::Key(k) => &mut v[k.as_str()],
        Step::Index(i) => &mut v[*i],
    })
}

fn show_path(path: &[Step]) -> String {
    (path.iter())
        .map(|s| match s {
            Step::Key(k) => format!(".{k}"),
            Step::Index(i) => format!("[{i}]"),
        })
        .collect()
}

/// Numbers a shard's JSON may be edited to hold.
const NUMBERS: &[&str] = &[
    "-1",
    "0",
    "-0.0",
    "1",
    "2",
    "0.5",
    "1e300",
    "-1e300",
    "1e100",
    "1e101",
    "1e-320",
    "4294967296",
    "1000000000000",
    "9007199254740993",
    "18446744073709551615",
    "-9223372036854775808",
    "1e308",
];

/// Strings a shard's JSON may be edited to hold.
const STRINGS: &[&str] = &[
    "",
    "x\ny",
    "too oblique",
    "test",
    "pose",
    "plate_left",
    "smr",
    "pan",
    // A refinement's termination as stored ({"converged": {"cost_change": ..}}, "no_descent",
    // {"max_iterations": n}), its unit form, and its displayed text.
    "no_descent",
    "converged",
    "max_iterations",
    "converged: no step lowers the cost",
    "stiffness",
    "backlash",
    "tool0 about x",
];

/// A special number for `n`: one of [`NUMBERS`], or `n` negated, scaled or moved by one.
fn special_number(rng: &mut Rng, n: &Number) -> Value {
    let x = n.as_f64().unwrap_or(0.0);
    let text = match rng.random_range(0..10) {
        0 => format!("{:e}", -x),
        1 => format!("{:e}", x * 1e6),
        2 => format!("{:e}", x * (1.0 + 1e-9)),
        3 => match n.as_u64() {
            Some(u) => (u.saturating_add(1)).to_string(),
            None => format!("{:e}", x + 1.0),
        },
        _ => pick(rng, NUMBERS).to_string(),
    };
    serde_json::from_str(&text).unwrap_or(Value::Null)
}

/// One edit of `v`, said as a line.
fn edit(rng: &mut Rng, v: &mut Value) -> String {
    let mut all = Vec::new();
    paths(v, &mut Vec::new(), &mut all);
    if all.is_empty() {
        *v = Value::Array(Vec::new());
        return "the whole document -> []".into();
    }
    // Numbers first: they are what a report is made of.
    let numbers: Vec<&Vec<Step>> = all.iter().filter(|p| node_ref(v, p).is_number()).collect();
    let path = if !numbers.is_empty() && chance(rng, 0.6) {
        (*pick(rng, &numbers)).clone()
    } else {
        pick(rng, &all).clone()
    };
    let at = show_path(&path);
    let target = node(v, &path);
    let before = super::oracle::short(&target.to_string(), 60);
    let roll = rng.random_range(0..100);
    let after = match (&mut *target, roll) {
        (Value::Number(n), _) => special_number(rng, n),
        (Value::String(s), 0..=79) => Value::String(if chance(rng, 0.1) {
            s.repeat(200)
        } else {
            pick(rng, STRINGS).to_string()
        }),
        (Value::Bool(b), 0..=79) => Value::Bool(!*b),
        (Value::Null, 0..=79) => {
            let number: &&str = pick(rng, NUMBERS);
            serde_json::from_str(number).unwrap_or(Value::Null)
        }
        (Value::Array(a), 0..=79) if !a.is_empty() => {
            let i = rng.random_range(0..a.len());
            match rng.random_range(0..4) {
                0 => drop(a.remove(i)),
                1 => a.insert(i, a[i].clone()),
                2 => {
                    let j = rng.random_range(0..a.len());
                    a.swap(i, j);
                }
                _ => a.clear(),
            }
            return format!("{at}: array element {i} dropped, repeated or swapped, or all dropped");
        }
        (Value::Object(m), 0..=79) if !m.is_empty() => {
            let keys: Vec<String> = m.keys().cloned().collect();
            let key = pick(rng, &keys).clone();
            if chance(rng, 0.7) {
                m.remove(&key);
                return format!("{at}: key '{key}' dropped");
            }
            m.insert("extra".into(), Value::from(1));
            return format!("{at}: key 'extra' added");
        }
        _ => pick(
            rng,
            &[
                Value::Null,
                Value::from("x"),
                Value::Array(Vec::new()),
                Value::Object(Default::default()),
                Value::from(-1),
            ],
        )
        .clone(),
    };
    let shown = super::oracle::short(&after.to_string(), 60);
    *target = after;
    format!("{at}: {before} -> {shown}")
}

/// `bytes` (JSON) with one to two edits, or, one time in eight, a text edit; with the lines that
/// say what was done.
fn mutate_json(rng: &mut Rng, bytes: &[u8], ops: &mut Vec<String>, name: &str) -> Vec<u8> {
    if chance(rng, 0.125) {
        let mut text = bytes.to_vec();
        let op = match mutate::swap_number(rng, &mut text) {
            Some(op) if chance(rng, 0.7) => op,
            _ => mutate::flip_bytes(rng, &mut text),
        };
        ops.push(format!("{name}: {op}"));
        return text;
    }
    let mut v: Value = serde_json::from_slice(bytes).expect("a base's JSON");
    for _ in 0..rng.random_range(1..=2) {
        let op = edit(rng, &mut v);
        ops.push(format!("{name}: {op}"));
    }
    serde_json::to_vec(&v).expect("JSON writes")
}

/// `manifest` (a `shard.json`) with its `outcomes_sha256` set to the hash of `outcomes`.
fn rehash(manifest: &[u8], outcomes: &[u8]) -> Vec<u8> {
    let Ok(mut m) = serde_json::from_slice::<Value>(manifest) else {
        return manifest.to_vec();
    };
    if m.get("outcomes_sha256").is_some() {
        m["outcomes_sha256"] = Value::from(sha256_hex(outcomes));
    }
    serde_json::to_vec_pretty(&m).expect("JSON writes")
}

/// Generates shard case `index`: a `rig merge` of a base's shards, one or both edited.
pub fn generate(seed: u64, index: u64) -> BinCase {
    let mut rng = mutate::case_rng(seed, "shard", index);
    let rng = &mut rng;
    let bases = bases();
    let base = &bases[rng.random_range(0..bases.len())];
    let mut files: Vec<InputFile> = (base.files.iter())
        .map(|(n, b)| (n.clone(), b.clone(), None))
        .collect();
    let mut ops = vec![format!("base: {}", base.name)];
    let k = rng.random_range(0..2);
    let file = |name: String, files: &Vec<InputFile>| {
        files
            .iter()
            .position(|f| f.0 == name)
            .expect("a shard's file")
    };
    let (outcomes, manifest) = (
        file(format!("s{k}/outcomes.json"), &files),
        file(format!("s{k}/shard.json"), &files),
    );
    let roll = rng.random_range(0..100);
    if roll < 70 {
        let before = files[outcomes].1.clone();
        files[outcomes].1 = mutate_json(rng, &before, &mut ops, &files[outcomes].0.clone());
        files[outcomes].2 = Some((format!("{} ({})", files[outcomes].0, base.name), before));
        if chance(rng, 0.9) {
            let m = rehash(&files[manifest].1, &files[outcomes].1);
            files[manifest].1 = m;
            ops.push(format!("s{k}/shard.json: outcomes_sha256 updated"));
        }
    }
    if roll >= 55 {
        let before = files[manifest].1.clone();
        let mut manifest_ops = Vec::new();
        let seed_of_edit: u64 = rng.random();
        let edited = |bytes: &[u8], ops: &mut Vec<String>, name: &str| {
            let mut r = mutate::case_rng(seed_of_edit, "shard.json", 0);
            mutate_json(&mut r, bytes, ops, name)
        };
        files[manifest].1 = edited(&before, &mut manifest_ops, &format!("s{k}/shard.json"));
        files[manifest].2 = Some((format!("s{k}/shard.json ({})", base.name), before));
        if chance(rng, 0.4) {
            // The other shard's manifest edited alike, as a consistent edit would.
            let other = file(format!("s{}/shard.json", 1 - k), &files);
            let before = files[other].1.clone();
            files[other].1 = edited(&before, &mut Vec::new(), "");
            files[other].2 = Some((format!("{} ({})", files[other].0, base.name), before));
            manifest_ops.push(format!("s{}/shard.json: edited alike", 1 - k));
        }
        ops.extend(manifest_ops);
    }
    let mut args: Vec<String> = ["merge", "s0", "s1"].map(String::from).to_vec();
    if chance(rng, 0.5) {
        args.swap(1, 2);
    }
    args.extend(["--scenario", "a.toml", "--out", "out"].map(String::from));
    BinCase {
        sub: "merge",
        args,
        files,
        ops,
        outputs: vec![Path::new("out").to_path_buf()],
        stdout: StdoutMode::Pipe,
    }
}

//! Cost of a visible poses plan against the plan build without it: the arm with the tracker
//! (`scenarios/arm6_tracker.toml` planned from 120 random poses over the central half of every
//! joint). `load` is the whole scenario load (file, URDF, checks, placement, the plan with its
//! visible draw), `visible_draw` the draw alone: the plan build without looking costs
//! `load − visible_draw`, so the visible plan costs `load / (load − visible_draw)` times that.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rig::experiment::scenario::Measurement;
use rig::experiment::visible::{self, Sight};

/// The arm's poses plan, as `tests/it/visible.rs` makes it: the scenario's text and path.
fn arm_poses() -> (String, std::path::PathBuf) {
    let path = rig_benches::repo_file("scenarios/arm6_tracker.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let text = text
        .replacen("\"point\", ", "", 1)
        .replacen(
            "range_fraction = 0.5\n",
            "range_fraction = 0.5\nkind = \"poses\"\n",
            1,
        )
        .replacen("[plan.joints.shoulder_pan]\nrange_deg = 15\n", "", 1)
        .replacen("[plan.joints.wrist_2]\nrange_deg = 15\n", "", 1);
    (text, path)
}

fn bench_plan(c: &mut Criterion) {
    let (text, path) = arm_poses();
    let load = || rig::experiment::scenario::parse(black_box(&text), &path).unwrap();
    let s = load().points.remove(0);
    let Measurement::Instrument(instrument) = &s.measurement else {
        unreachable!("the arm's scenario has a tracker")
    };
    let poses = s.plan.poses.unwrap();
    c.bench_function("plan_build/arm6_poses/load", |b| b.iter(load));
    c.bench_function("plan_build/arm6_poses/visible_draw", |b| {
        b.iter(|| {
            let sight = Sight::new(&s.robot, &s.ends, instrument, s.world_from_root);
            visible::draw(&sight, black_box(&s.plan), poses, s.seed).unwrap()
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench_plan
}
criterion_main!(benches);

//! Speed of the inverse of an identified model (issue 27; target: at most 100 µs per target on
//! the arm): the shipped arm with three reflectors on its flange, a reachable pose inverted from
//! a start 0.05 rad per joint away, as a robot program's next pose starts from the last; one
//! reflector with its frame's orientation held, as the accuracy test sends it. And what the
//! accuracy test costs beyond the physics it runs: one trial of `arm6_tracker.toml` (30 cycles
//! of 5 poses, 151 moves), its nominal commands (solved when the scenario is read: physics and
//! measurement only) against the compensated model's (its inverse of every pose too).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Isometry3;
use rig::model::cpc::CpcModel;
use rig::model::inverse::{PointTarget, inverse};
use rig::model::target::{Target, attach};

fn bench_inverse(c: &mut Criterion) {
    let arm = rig::model::urdf::load(&rig_benches::repo_file("urdf/arm6.urdf")).unwrap();
    let reflectors: Vec<Target> = [
        (0.06, 0.0, 0.02),
        (-0.03, 0.052, 0.02),
        (-0.03, -0.052, 0.02),
    ]
    .iter()
    .enumerate()
    .map(|(i, &(x, y, z))| Target {
        name: Some(format!("smr{}", i + 1)),
        link: "tool0".into(),
        link_from_target: Some(Isometry3::translation(x, y, z)),
    })
    .collect();
    let (robot, ends) = attach(&arm, &reflectors).unwrap();
    let model =
        CpcModel::from_robot(&robot, &Isometry3::translation(0.0, 0.0, 2.0), &ends).unwrap();
    let ranges: Vec<_> = (0..robot.dof()).map(|m| robot.movable(m).range()).collect();
    let q = [0.3, -0.6, 0.9, -0.4, 0.5, 1.1];
    let points = model.end_points(&q);
    let targets: Vec<PointTarget> = (0..3)
        .map(|end| PointTarget::at(end, points[end]))
        .collect();
    let start: Vec<f64> = q.iter().map(|v| v + 0.05).collect();
    c.bench_function("inverse/arm6/three_reflectors", |b| {
        b.iter(|| inverse(&model, &ranges, black_box(&targets), black_box(&start)).unwrap())
    });
}

fn bench_held_orientation(c: &mut Criterion) {
    let arm = rig::model::urdf::load(&rig_benches::repo_file("urdf/arm6.urdf")).unwrap();
    let smr = Target {
        name: Some("smr".into()),
        link: "tool0".into(),
        link_from_target: Some(Isometry3::translation(0.0, 0.01, 0.0)),
    };
    let (robot, ends) = attach(&arm, &[smr]).unwrap();
    let model =
        CpcModel::from_robot(&robot, &Isometry3::translation(0.0, 0.0, 2.0), &ends).unwrap();
    let ranges: Vec<_> = (0..robot.dof()).map(|m| robot.movable(m).range()).collect();
    let q = [0.3, 0.6, -1.2, 0.4, 0.7, -0.2];
    let k = model.ends[0].joint.unwrap();
    let target = [PointTarget {
        orientation: Some(model.world_from_moved(&q)[k].rotation),
        ..PointTarget::at(0, model.end_points(&q)[0])
    }];
    let start: Vec<f64> = q.iter().map(|v| v + 0.05).collect();
    c.bench_function("inverse/arm6/one_reflector_orientation_held", |b| {
        b.iter(|| inverse(&model, &ranges, black_box(&target), black_box(&start)).unwrap())
    });
}

fn bench_accuracy_test(c: &mut Criterion) {
    use rig::experiment::runner::{self, accuracy};
    let path = rig_benches::repo_file("scenarios/arm6_tracker.toml");
    let set = rig::experiment::scenario::load(&path).unwrap();
    let s = &set.points[0];
    let test = s.accuracy.as_ref().unwrap();
    let trial = runner::run(&set, runner::RunOptions::default())
        .unwrap()
        .trials
        .remove(0);
    let (id, _) =
        rig::identify::run(rig::identify::Method::Compensated, &s.robot, &trial.data).unwrap();
    let compensated = accuracy::Controller::Compensated {
        model: &id.model,
        compensation: id.compensation.as_ref().unwrap(),
    };
    let mut group = c.benchmark_group("accuracy/arm6_tracker");
    group.sample_size(10);
    group.bench_function("nominal_test", |b| {
        b.iter(|| accuracy::accuracy_test(s, test, &trial.truth, 0, accuracy::Controller::Nominal))
    });
    group.bench_function("compensated_commands", |b| {
        b.iter(|| accuracy::pose_commands(s, test, black_box(compensated)).unwrap())
    });
    group.bench_function("compensated_test", |b| {
        b.iter(|| accuracy::accuracy_test(s, test, &trial.truth, 0, black_box(compensated)))
    });
    group.finish();
}

criterion_group!(
    benches,
    bench_inverse,
    bench_held_orientation,
    bench_accuracy_test
);
criterion_main!(benches);

//! Speed of the inverse of an identified model (issue 27; target: at most 100 µs per target on
//! the arm): the shipped arm with three reflectors on its flange, a reachable pose inverted from
//! a start 0.05 rad per joint away, as a robot program's next pose starts from the last.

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

criterion_group!(benches, bench_inverse);
criterion_main!(benches);

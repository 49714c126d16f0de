//! Speed of the identifier: Method-I on the IIS head with 20 samples per joint (target: well
//! under a millisecond), the pieces around it, the maximum-likelihood refinement and the
//! Cramér–Rao bound of one plan; and, on one trial of the main job (`noisy.toml`: realistic
//! physics, 0.1 px), the plain refinement against the compensated one (target: at most twice
//! the plain refinement's time), both from Method-I's model.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Isometry3;
use rig::experiment::synth::{SynthSpec, synthesize};
use rig::identify::point_method;
use rig::measure::observe::{MeasurementSystem, ObservationModel};
use rig::model::cpc::CpcModel;

fn bench_identify(c: &mut Criterion) {
    let nominal = rig_benches::iis_head();
    let spec = SynthSpec {
        noise_m: 0.1e-3,
        samples_per_joint: 20,
        ..SynthSpec::default()
    };
    let problem = synthesize(&nominal, &spec).unwrap();
    c.bench_function("point_method/iis_head/M=20", |b| {
        b.iter(|| point_method(black_box(&nominal), black_box(&problem.data)).unwrap())
    });
    let ends = problem.ends.clone();
    c.bench_function("cpc_from_urdf/iis_head", |b| {
        b.iter(|| {
            CpcModel::from_robot(black_box(&problem.truth), &Isometry3::identity(), &ends).unwrap()
        })
    });
    let q = nominal.home();
    c.bench_function("cpc_forward_kinematics/iis_head", |b| {
        b.iter(|| problem.truth_model.end_points(black_box(&q)))
    });
    // Refinement and the bound, on the camera's data (with covariances).
    let camera = SynthSpec {
        instrument: Some(rig::measure::instrument::Instrument::from(
            MeasurementSystem::paper(ObservationModel::Gaussian { sigma_px: 0.1 }),
        )),
        ..SynthSpec::default()
    };
    let measured = synthesize(&nominal, &camera).unwrap();
    let start = point_method(&nominal, &measured.data).unwrap().model;
    c.bench_function("refine/iis_head/M=20", |b| {
        b.iter(|| {
            rig::identify::refine::refine(black_box(&nominal), &measured.data, &start).unwrap()
        })
    });
    let tests = measured.test_configurations();
    c.bench_function("cramer_rao_bound/iis_head/M=20", |b| {
        b.iter(|| {
            rig::identify::bound::bound_rms(
                &measured.truth_model,
                &nominal,
                black_box(&measured.data),
                &tests,
            )
        })
    });
}

fn bench_compensated(c: &mut Criterion) {
    let path = rig_benches::repo_file("scenarios/noisy.toml");
    let mut set = rig::experiment::scenario::load(&path).unwrap();
    set.points[0].trials = 1;
    let run = rig::experiment::runner::run(
        &set,
        rig::experiment::runner::RunOptions {
            threads: Some(1),
            ..Default::default()
        },
    )
    .unwrap();
    let nominal = &set.points[0].robot;
    let data = &run.trials[0].data;
    let start = point_method(nominal, data).unwrap().model;
    let mut group = c.benchmark_group("noisy.toml trial 0, from Method-I");
    group.bench_function("refine/iis_head/M=20", |b| {
        b.iter(|| rig::identify::refine::refine(black_box(nominal), data, &start).unwrap())
    });
    group.bench_function("compensate/iis_head/M=20", |b| {
        b.iter(|| rig::identify::compensated::compensate(black_box(nominal), data, &start).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench_identify, bench_compensated);
criterion_main!(benches);

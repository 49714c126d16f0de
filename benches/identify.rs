//! Speed of the identifier: Method-I on the IIS head with 20 samples per joint (target: well
//! under a millisecond), the pieces around it, the maximum-likelihood refinement and the
//! Cramér–Rao bound of one plan.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Isometry3;
use rig::experiment::synth::{SynthSpec, synthesize};
use rig::identify::point_method;
use rig::measure::observe::{MeasurementSystem, ObservationModel};
use rig::model::cpc::CpcModel;

fn head() -> rig::model::robot::Robot {
    rig::model::urdf::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/iis_head.urdf"))
        .unwrap()
}

fn bench_identify(c: &mut Criterion) {
    let nominal = head();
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
        camera: Some(MeasurementSystem::paper(ObservationModel::Gaussian {
            sigma_px: 0.1,
        })),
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

criterion_group!(benches, bench_identify);
criterion_main!(benches);

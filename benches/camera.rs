//! Speed of the virtual camera: observing both plates of the IIS head at one configuration, in
//! each observation model.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rig::measure::observe::{MeasurementSystem, ObservationModel};
use rig::measure::placement::facing;
use rig::measure::render::RenderSettings;

fn bench_camera(c: &mut Criterion) {
    let head = rig_benches::iis_head();
    let ends = head.leaf_links();
    let place = facing(&head, &ends, 1.5).unwrap();
    let mut q = head.home();
    q[2] = 0.2; // pan
    q[3] = -0.1; // tilt
    let poses: Vec<_> = head
        .root_from_links(&q)
        .into_iter()
        .map(|p| place * p)
        .collect();
    for (label, model) in [
        ("gaussian", ObservationModel::Gaussian { sigma_px: 0.1 }),
        (
            "render",
            ObservationModel::Render(RenderSettings::default()),
        ),
    ] {
        let system = MeasurementSystem::paper(model);
        let mut rng = rig::truth::random::rng(1, 1);
        c.bench_function(&format!("observe_both_plates/iis_head/{label}"), |b| {
            b.iter(|| system.observe(black_box(&head), &poses, &ends, &mut rng))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench_camera
}
criterion_main!(benches);

//! Speed of the physical head: moving to and settling one configuration (targets: at most 1 ms for
//! a calibration configuration and 2 ms for a random test configuration, on one core), for the
//! steps of a calibration sweep and for random test configurations, with the realistic
//! non-geometric parameters; settled from the predicted equilibrium (the default) against every
//! move simulated (as before), in one run. The number of steps each takes is printed once.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use rig::physics::{PhysicalRobot, SimSettings};
use rig::truth::nongeometric::NonGeometric;
use rig::truth::random::{self, uniform};

fn bench_physics(c: &mut Criterion) {
    let head = rig_benches::iis_head();
    let params = NonGeometric::realistic_head();
    // A pan sweep as in a calibration plan: 20 samples over 144°, back and forth.
    let pan = head.movable_index_by_name("pan").unwrap();
    let sweep: Vec<Vec<f64>> = (0..40)
        .map(|i| {
            let k = if i < 20 { i } else { 39 - i };
            let mut q = head.home();
            q[pan] = (-72.0 + 144.0 * k as f64 / 19.0_f64).to_radians();
            q
        })
        .collect();
    let mut rng = random::rng(1, 5);
    let tests: Vec<Vec<f64>> = (0..19)
        .map(|_| {
            (0..head.dof())
                .map(|m| {
                    let range = head.movable(m).range();
                    uniform(&mut rng, 0.8 * range.lower, 0.8 * range.upper)
                })
                .collect()
        })
        .collect();
    // From the predicted equilibrium (the default) and with every move simulated (the rig
    // before issue 15), side by side in one run.
    for (path, warm_start) in [("equilibrium", true), ("simulated_moves", false)] {
        let settings = SimSettings {
            warm_start,
            ..SimSettings::default()
        };
        for (label, configs) in [("sweep", &sweep), ("random", &tests)] {
            let mut phys = PhysicalRobot::new(&head, &params, settings).unwrap();
            let (mut moves, mut settles, mut passes) = (0, 0, 0);
            for q in configs.iter() {
                let r = phys.move_to(q).unwrap();
                moves += r.move_steps;
                settles += r.settle_steps;
                passes += r.passes;
            }
            let n = configs.len() as f64;
            println!(
                "{path}/{label}: per configuration {:.1} move steps (20 ms) + {:.1} settle steps (1 ms), {:.2} passes",
                moves as f64 / n,
                settles as f64 / n,
                passes as f64 / n
            );
            let mut phys = PhysicalRobot::new(&head, &params, settings).unwrap();
            let mut i = 0;
            c.bench_function(
                &format!("move_and_settle/iis_head/realistic/{path}/{label}"),
                |b| {
                    b.iter(|| {
                        i = (i + 1) % configs.len();
                        black_box(phys.move_to(&configs[i]).unwrap())
                    })
                },
            );
        }
    }
    c.bench_function("build_and_home/iis_head/realistic", |b| {
        b.iter(|| PhysicalRobot::new(black_box(&head), &params, SimSettings::default()).unwrap())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench_physics
}
criterion_main!(benches);

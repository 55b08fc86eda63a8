//! The certified optimum's run time: Howard's policy iteration for six legs at the defaults, with
//! a leg disabled and with a leg slowed, on one and two threads. docs/performance.md reports it.

use criterion::{Criterion, criterion_group, criterion_main};
use gaitd::body::BodyPlan;
use gaitd::capabilities::{Capabilities, LegCapabilities, LegPatch, LegSelector};
use gaitd::model::Model;
use gaitd::model::optimum::{OptimumLimits, solve_exact};
use std::time::Duration;

fn optimum(c: &mut Criterion) {
    let defaults = Capabilities::defaults(BodyPlan::Six);
    let disabled = defaults
        .patched(
            LegSelector::One(0),
            &LegPatch::from_full(&LegCapabilities::disabled()),
        )
        .unwrap();
    let slowed = defaults
        .patched(
            LegSelector::One(2),
            &LegPatch {
                vertical_rate: Some(5.0),
                horizontal_rate: Some(5.0),
                ..LegPatch::default()
            },
        )
        .unwrap();
    let mut group = c.benchmark_group("optimum_6_legs");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    for (name, caps) in [
        ("defaults", &defaults),
        ("leg0_disabled", &disabled),
        ("leg2_slowed", &slowed),
    ] {
        let model = Model::new(caps).unwrap();
        for threads in [1, 2] {
            let limits = OptimumLimits {
                threads,
                ..OptimumLimits::default()
            };
            group.bench_function(format!("{name}/{threads}_threads"), |b| {
                b.iter(|| solve_exact(&model, &limits).unwrap().unwrap())
            });
        }
    }
    group.finish();
}

criterion_group!(benches, optimum);
criterion_main!(benches);

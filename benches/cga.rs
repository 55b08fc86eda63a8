//! The CGA's speed targets (docs/results.md, "Time per run"): a full run (population 64, 2000
//! generations, every operator of a preset) for six and eight legs, and one generation of a
//! converged eight-legged population. Few samples: a full run is a tenth of a second or more.

use criterion::{Criterion, criterion_group, criterion_main};
use gaitd::body::BodyPlan;
use gaitd::capabilities::Capabilities;
use gaitd::cga::{CgaConfig, Engine};
use gaitd::model::Model;
use std::hint::black_box;

fn full_runs(c: &mut Criterion) {
    let mut group = c.benchmark_group("cga_full_run");
    group.sample_size(10);
    for plan in BodyPlan::ALL {
        let model = Model::new(&Capabilities::defaults(plan)).expect("default model");
        for (name, config) in [
            ("improved", CgaConfig::improved()),
            ("paper", CgaConfig::default()),
        ] {
            let settings = config.check().expect("preset validates");
            group.bench_function(format!("{}_legs_{name}", plan.legs()), |b| {
                b.iter(|| {
                    let mut engine = Engine::new(
                        settings.clone(),
                        gaitd::guard::GuardLimits::default(),
                        model.clone(),
                        1,
                    );
                    for _ in 0..settings.generations {
                        black_box(engine.step());
                    }
                    engine.best().fitness
                })
            });
        }
    }
    group.finish();
}

fn one_generation(c: &mut Criterion) {
    let model = Model::new(&Capabilities::defaults(BodyPlan::Eight)).expect("default model");
    let settings = CgaConfig::improved().check().expect("preset validates");
    let mut engine = Engine::new(settings, gaitd::guard::GuardLimits::default(), model, 1);
    for _ in 0..500 {
        engine.step();
    }
    c.bench_function("cga_generation_8_legs_converged", |b| {
        b.iter(|| black_box(engine.step()))
    });
}

criterion_group!(benches, full_runs, one_generation);
criterion_main!(benches);

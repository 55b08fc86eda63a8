//! One 100-move fitness evaluation, six and eight legs: the reference gaits and random gaits shaped
//! like expanded 13-gene chromosomes. Throughput is in moves, so criterion's time per element is
//! the time per move. Also the time to build a model. docs/performance.md reports the numbers.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use gaitd::activation::Activation;
use gaitd::body::BodyPlan;
use gaitd::capabilities::{Capabilities, LegPatch, LegSelector};
use gaitd::gait::reference;
use gaitd::model::{MOVES_PER_EVALUATION, Model, ModelVersion, StabilityReading, Weights};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use std::hint::black_box;

/// Random primitive gaits shaped like expanded fixed-length chromosomes: a start of 1-3
/// activations, an iterative section of 4-40 built from genes repeated 1-4 times.
fn gaits(plan: BodyPlan, count: usize) -> Vec<(Vec<Activation>, Vec<Activation>)> {
    let mut rng = Pcg64Mcg::seed_from_u64(0x9a17_d000 + plan.legs() as u64);
    (0..count)
        .map(|_| {
            let start_len = rng.random_range(1..=3);
            let start = (0..start_len)
                .map(|_| Activation(rng.random::<u16>() & plan.activation_mask()))
                .collect();
            let mut iterative = Vec::new();
            let target = rng.random_range(4..=40);
            while iterative.len() < target {
                let gene = Activation(rng.random::<u16>() & plan.activation_mask());
                let repetitions = rng.random_range(1..=4);
                for _ in 0..repetitions.min(target - iterative.len()) {
                    iterative.push(gene);
                }
            }
            (start, iterative)
        })
        .collect()
}

/// Capabilities as measured on a damaged robot: values in hundredths, too fine for the kernel's
/// dense score table, so scores come from the formula.
fn measured(plan: BodyPlan) -> Capabilities {
    let patch = LegPatch {
        max_back: Some(13.73),
        horizontal_rate: Some(6.81),
        vertical_rate: Some(9.37),
        ..LegPatch::default()
    };
    Capabilities::defaults(plan)
        .patched(LegSelector::One(3), &patch)
        .unwrap()
}

fn evaluation(c: &mut Criterion) {
    for plan in BodyPlan::ALL {
        let model = Model::new(&Capabilities::defaults(plan)).unwrap();
        let damaged = Model::new(&measured(plan)).unwrap();
        let mut group = c.benchmark_group(format!("evaluate_{}_legs", plan.legs()));
        group.throughput(Throughput::Elements(MOVES_PER_EVALUATION as u64));
        let references = match plan {
            BodyPlan::Six => vec![("tripod", reference::tripod())],
            BodyPlan::Eight => vec![
                ("quadripod", reference::quadripod()),
                ("wave", reference::wave()),
            ],
        };
        for (name, gait) in references {
            group.bench_function(name, |b| {
                b.iter(|| {
                    model.evaluate_sections(
                        black_box(gait.start()),
                        black_box(gait.iterative()),
                        MOVES_PER_EVALUATION,
                        0,
                    )
                })
            });
        }
        let random = gaits(plan, 1024);
        let mut next = 0usize;
        group.bench_function("random", |b| {
            b.iter_batched(
                || {
                    next = (next + 1) % random.len();
                    &random[next]
                },
                |(start, iterative)| {
                    model.evaluate_sections(start, iterative, MOVES_PER_EVALUATION, 0)
                },
                BatchSize::SmallInput,
            )
        });
        let mut next = 0usize;
        group.bench_function("random_measured_capabilities", |b| {
            b.iter_batched(
                || {
                    next = (next + 1) % random.len();
                    &random[next]
                },
                |(start, iterative)| {
                    damaged.evaluate_sections(start, iterative, MOVES_PER_EVALUATION, 0)
                },
                BatchSize::SmallInput,
            )
        });
        if plan == BodyPlan::Eight {
            let mut next = 0usize;
            group.bench_function("random_inhibited", |b| {
                b.iter_batched(
                    || {
                        next = (next + 1) % random.len();
                        (&random[next], (next as u16).wrapping_mul(0x9e37) & 0xff)
                    },
                    |((start, iterative), inhibitors)| {
                        model.evaluate_sections(start, iterative, MOVES_PER_EVALUATION, inhibitors)
                    },
                    BatchSize::SmallInput,
                )
            });
        }
        // Model versions 3 to 6: the reference step with memoised carrying sets (no kernel);
        // the sets (versions 5 and 6: the moves) are computed before the timing starts.
        for (version, name) in [
            (ModelVersion::V3, "random_v3"),
            (ModelVersion::V4, "random_v4"),
            (ModelVersion::V5, "random_v5"),
            (ModelVersion::V6, "random_v6"),
        ] {
            let transit = Model::with_weights(
                &Capabilities::defaults(plan),
                Weights::of(version, plan, StabilityReading::Standard),
            )
            .unwrap();
            for (start, iterative) in &random {
                transit.evaluate_sections(start, iterative, MOVES_PER_EVALUATION, 0);
            }
            let mut next = 0usize;
            group.bench_function(name, |b| {
                b.iter_batched(
                    || {
                        next = (next + 1) % random.len();
                        &random[next]
                    },
                    |(start, iterative)| {
                        transit.evaluate_sections(start, iterative, MOVES_PER_EVALUATION, 0)
                    },
                    BatchSize::SmallInput,
                )
            });
        }
        let mut next = 0usize;
        group.bench_function("random_naive", |b| {
            b.iter_batched(
                || {
                    next = (next + 1) % random.len();
                    &random[next]
                },
                |(start, iterative)| {
                    model.evaluate_naive(start, iterative, MOVES_PER_EVALUATION, 0)
                },
                BatchSize::SmallInput,
            )
        });
        group.finish();
    }
}

/// Building a model, which the learner does on every model change before it can publish the gait
/// re-judged on it (docs/performance.md, "IPC latency"): the defaults; leg 0 `max_back` 19, whose
/// dense score table has the largest size the kernel builds (2^18 entries for six legs); and the
/// measured capabilities above, whose scores come from the formula.
fn model_build(c: &mut Criterion) {
    let mut group = c.benchmark_group("model_new");
    for plan in BodyPlan::ALL {
        let largest_table = Capabilities::defaults(plan)
            .patched(
                LegSelector::One(0),
                &LegPatch {
                    max_back: Some(19.0),
                    ..LegPatch::default()
                },
            )
            .unwrap();
        for (name, capabilities) in [
            ("defaults", Capabilities::defaults(plan)),
            ("max_back_19", largest_table),
            ("measured", measured(plan)),
        ] {
            group.bench_function(format!("{}_legs_{name}", plan.legs()), |b| {
                b.iter(|| Model::new(black_box(&capabilities)).unwrap())
            });
        }
    }
    group.finish();
}

criterion_group!(benches, evaluation, model_build);
criterion_main!(benches);

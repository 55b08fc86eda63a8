//! Howard's policy iteration against the reference gaits, random gaits, damaged legs, an
//! independent Karp solution of small models, and the bounds.

use super::*;
use crate::body::BodyPlan;
use crate::capabilities::{Capabilities, LegCapabilities, LegPatch, LegSelector};
use crate::gait::{GaitClass, classify, reference};
use crate::model::{MOVES_PER_EVALUATION, TICKS_PER_UNIT};

fn limits(threads: usize) -> OptimumLimits {
    OptimumLimits {
        threads,
        ..OptimumLimits::default()
    }
}

fn exact_with(model: &Model, threads: usize) -> Optimum {
    solve_exact(model, &limits(threads))
        .unwrap()
        .expect("within the default limits")
}

/// The paper's model, whose optima docs/optimum.md quotes. Shared with the 100-move optimum's
/// tests.
pub(in crate::model::optimum) fn model(caps: &Capabilities) -> Model {
    Model::with_weights(caps, crate::model::Weights::paper(caps.plan())).unwrap()
}

/// Model version 2 (the default). Shared with the 100-move optimum's tests.
pub(in crate::model::optimum) fn v2(caps: &Capabilities) -> Model {
    Model::new(caps).unwrap()
}

fn quick_lift() -> LegPatch {
    LegPatch {
        lift_time: Some(0.25),
        ..LegPatch::default()
    }
}

/// Shared with the 100-move optimum's tests.
pub(in crate::model::optimum) fn patched(
    plan: BodyPlan,
    patches: &[(usize, LegPatch)],
) -> Capabilities {
    patches
        .iter()
        .fold(Capabilities::defaults(plan), |caps, (leg, patch)| {
            caps.patched(LegSelector::One(*leg), patch).unwrap()
        })
}

/// Shared with the 100-move optimum's tests.
pub(in crate::model::optimum) fn disabled() -> LegPatch {
    LegPatch::from_full(&LegCapabilities::disabled())
}

/// Shared with the 100-move optimum's tests.
pub(in crate::model::optimum) fn weakened() -> LegPatch {
    LegPatch {
        max_back: Some(10.0),
        horizontal_rate: Some(5.0),
        ..LegPatch::default()
    }
}

fn slowed() -> LegPatch {
    LegPatch {
        vertical_rate: Some(5.0),
        horizontal_rate: Some(5.0),
        ..LegPatch::default()
    }
}

/// Models small enough for every test, six legs unless said otherwise. Shared with the 100-move
/// optimum's tests.
pub(in crate::model::optimum) fn test_models() -> Vec<(&'static str, Model)> {
    vec![
        ("defaults", model(&Capabilities::defaults(BodyPlan::Six))),
        (
            "leg 0 disabled",
            model(&patched(BodyPlan::Six, &[(0, disabled())])),
        ),
        (
            "leg 2 weakened",
            model(&patched(BodyPlan::Six, &[(2, weakened())])),
        ),
        (
            "leg 3 slowed",
            model(&patched(BodyPlan::Six, &[(3, slowed())])),
        ),
        (
            "eight legs, 0 and 7 disabled",
            model(&patched(
                BodyPlan::Eight,
                &[(0, disabled()), (7, disabled())],
            )),
        ),
        // Version 2's state holds each leg's stance before the move as well (its early part), so
        // six legs at the defaults have 46,656 states against the paper's 729 and take seconds
        // even optimized; short strokes (two horizontal positions, 4,096 states) keep every case
        // here quick in a debug build. `gaitd optimum` solves the defaults (docs/optimum.md).
        ("v2 short strokes", v2(&short_strokes(&[]))),
        (
            "v2 short strokes, leg 0 disabled",
            v2(&short_strokes(&[(0, disabled())])),
        ),
        (
            "v2 short strokes, leg 2 slowed, leg 4 quick lift",
            v2(&short_strokes(&[(2, slowed()), (4, quick_lift())])),
        ),
    ]
}

/// Six legs with a stroke of one move (`max_back` 10 at rate 10), then `patches`.
fn short_strokes(patches: &[(usize, LegPatch)]) -> Capabilities {
    let short = LegPatch {
        max_back: Some(10.0),
        ..LegPatch::default()
    };
    patches.iter().fold(
        Capabilities::defaults(BodyPlan::Six)
            .patched(LegSelector::All, &short)
            .unwrap(),
        |caps, (leg, patch)| caps.patched(LegSelector::One(*leg), patch).unwrap(),
    )
}

#[test]
fn tripod_is_the_six_legged_optimum_at_defaults_without_start_transient() {
    let six = model(&Capabilities::defaults(BodyPlan::Six));
    let optimum = exact_with(&six, 1);
    assert!(optimum.gain.reaches(95 * TICKS_PER_UNIT / 10));
    assert!(!optimum.gain.reaches(95 * TICKS_PER_UNIT / 10 + 1));
    let tripod = reference::tripod();
    let tripod_gain = long_run_gain(&six, tripod.start(), tripod.iterative(), 0);
    assert!(tripod_gain.cmp_exact(&optimum.gain).is_eq());
    // No start transient: every one of the 100 moves scores the optimum.
    let trace = six.trace_sections(tripod.start(), tripod.iterative(), MOVES_PER_EVALUATION, 0);
    assert!(trace.iter().all(|m| m.score == 9.5));
    let hundred =
        six.evaluate_sections(tripod.start(), tripod.iterative(), MOVES_PER_EVALUATION, 0);
    assert_eq!(hundred.total_ticks, 100 * 95 * TICKS_PER_UNIT / 10);
    assert_eq!(classify(&six, &optimum.witness, 0), GaitClass::Tripod);
    assert_eq!(
        six.evaluate_sections(
            optimum.witness.start(),
            optimum.witness.iterative(),
            MOVES_PER_EVALUATION,
            0
        )
        .fitness(),
        9.5
    );
    assert_eq!(optimum.states, 46_656);
    assert_eq!(optimum.solved_states, 729);
}

#[test]
fn witness_long_run_fitness_equals_the_gain() {
    for (name, m) in test_models() {
        let optimum = exact_with(&m, 2);
        let w = &optimum.witness;
        let gain = long_run_gain(&m, w.start(), w.iterative(), 0);
        assert!(gain.cmp_exact(&optimum.gain).is_eq(), "{name}: {gain:?}");
        // The same from plain evaluations: each further pass of the cycle adds the cycle's ticks.
        let start = w.start().len() as u32;
        let cycle = w.iterative().len() as u32;
        let after = |passes: u32| {
            m.evaluate_sections(w.start(), w.iterative(), start + passes * cycle, 0)
                .total_ticks
        };
        let (ten, twenty) = (after(10), after(20));
        assert_eq!(
            (twenty - ten) as i128 * optimum.gain.cycle_moves as i128,
            optimum.gain.cycle_ticks as i128 * 10 * cycle as i128,
            "{name}"
        );
    }
}

#[test]
fn optimum_beats_reference_and_random_gaits() {
    let mut next = crate::model::tests::xorshift(0x5EED_0F00_714A_11AB);
    for (name, m) in test_models() {
        let optimum = exact_with(&m, 1);
        let plan = m.plan();
        let references = match plan {
            BodyPlan::Six => vec![reference::tripod()],
            BodyPlan::Eight => vec![reference::quadripod(), reference::wave()],
        };
        for gait in references {
            let gain = long_run_gain(&m, gait.start(), gait.iterative(), 0);
            assert!(gain.cmp_exact(&optimum.gain).is_le(), "{name}");
        }
        for _ in 0..300 {
            let start: Vec<Activation> = (0..1 + next() % 3)
                .map(|_| Activation(next() as u16 & plan.activation_mask()))
                .collect();
            // Few distinct activations, repeated, as a 13-gene chromosome expands.
            let genes: Vec<Activation> = (0..1 + next() % 4)
                .map(|_| Activation(next() as u16 & plan.activation_mask()))
                .collect();
            let iterative: Vec<Activation> = (0..4 + next() % 37)
                .map(|_| genes[next() as usize % genes.len()])
                .collect();
            let gain = long_run_gain(&m, &start, &iterative, 0);
            assert!(gain.cmp_exact(&optimum.gain).is_le(), "{name}: {gain:?}");
        }
    }
}

#[test]
fn a_disabled_or_weakened_leg_lowers_the_optimum() {
    let healthy = exact_with(&model(&Capabilities::defaults(BodyPlan::Six)), 2).gain;
    for leg in 0..6 {
        let mut damages = vec![("disabled", disabled())];
        if leg % 3 == 0 {
            damages.push(("weakened", weakened()));
        }
        for (what, patch) in damages {
            let damaged = exact_with(&model(&patched(BodyPlan::Six, &[(leg, patch)])), 2);
            assert!(
                damaged.gain.cmp_exact(&healthy).is_lt(),
                "leg {leg} {what}: {:?}",
                damaged.gain
            );
        }
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let m = model(&patched(BodyPlan::Six, &[(3, weakened())]));
    let one = exact_with(&m, 1);
    for threads in [2, 3] {
        let other = exact_with(&m, threads);
        assert_eq!(other.gain, one.gain);
        assert_eq!(other.witness, one.witness);
        assert_eq!(other.iterations, one.iterations);
    }
}

/// Karp's maximum mean cycle from the relaxed state, on the robot's own states and moves (no
/// quotient, no collapsing): the independent check of Howard's answer.
fn karp(m: &Model, activations: &[Activation]) -> Gain {
    let mut index: HashMap<RobotState, usize> = HashMap::new();
    let mut states = vec![m.initial_state()];
    index.insert(m.initial_state(), 0);
    let mut edges: Vec<Vec<(usize, i64)>> = Vec::new();
    let mut k = 0;
    while k < states.len() {
        let mut out = Vec::new();
        for &a in activations {
            let mut state = states[k];
            let mut stance = m.stance_of(&state);
            let reward = m.step(&mut state, &mut stance, a, 0);
            let target = *index.entry(state).or_insert_with(|| {
                states.push(state);
                states.len() - 1
            });
            out.push((target, reward));
        }
        edges.push(out);
        k += 1;
    }
    let n = states.len();
    // walks[k][v]: best total of a walk of exactly k moves from the relaxed state to v.
    let mut walks = vec![vec![None::<i64>; n]; n + 1];
    walks[0][0] = Some(0);
    for k in 0..n {
        for v in 0..n {
            if let Some(total) = walks[k][v] {
                for &(t, r) in &edges[v] {
                    let candidate = total + r;
                    if walks[k + 1][t].is_none_or(|best| candidate > best) {
                        walks[k + 1][t] = Some(candidate);
                    }
                }
            }
        }
    }
    let mut best: Option<Gain> = None;
    for (v, &full) in walks[n].iter().enumerate() {
        let Some(full) = full else { continue };
        let worst = (0..n)
            .filter_map(|k| {
                walks[k][v].map(|part| Gain {
                    cycle_ticks: full - part,
                    cycle_moves: (n - k) as u64,
                })
            })
            .min_by(|a, b| a.cmp_exact(b))
            .expect("some shorter walk");
        if best.is_none_or(|b| worst.cmp_exact(&b).is_gt()) {
            best = Some(worst);
        }
    }
    best.expect("the relaxed state lies on a walk of every length")
}

#[test]
fn howard_agrees_with_karp_on_small_models() {
    // Four legs that never move and never leave the ground (posts) leave a two-legged problem
    // small enough for Karp's O(V E) algorithm on the unreduced graph.
    let post = LegPatch {
        max_up: Some(0.0),
        max_back: Some(0.0),
        ..LegPatch::default()
    };
    let variants: Vec<(usize, usize, LegPatch)> = vec![
        (0, 1, LegPatch::default()),
        (2, 3, slowed()),
        (
            0,
            5,
            LegPatch {
                max_back: Some(13.5),
                horizontal_rate: Some(6.0),
                vertical_rate: Some(4.0),
                ..LegPatch::default()
            },
        ),
        (1, 4, weakened()),
    ];
    for (a, b, patch) in variants {
        let mut caps = Capabilities::defaults(BodyPlan::Six);
        for leg in (0..6).filter(|&l| l != a && l != b) {
            caps = caps.patched(LegSelector::One(leg), &post).unwrap();
        }
        caps = caps.patched(LegSelector::One(b), &patch).unwrap();
        let activations: Vec<Activation> = (0..16u16)
            .map(|bits| Activation((bits & 3) << (2 * a) | (bits >> 2) << (2 * b)))
            .collect();
        for m in [model(&caps), v2(&caps)] {
            let optimum = exact_with(&m, 1);
            let reference = karp(&m, &activations);
            assert!(
                optimum.gain.cmp_exact(&reference).is_eq(),
                "legs {a},{b} ({}): howard {:?}, karp {reference:?}",
                m.weights().version,
                optimum.gain
            );
        }
    }
}

#[test]
fn bounds_hold_and_are_tight_where_known() {
    for (name, m) in test_models() {
        let optimum = exact_with(&m, 2);
        let bound = upper_bound(&m);
        // Version 2's per-move bound adds its two parts' largest movements, which the duty
        // factor does not always beat; both must hold.
        assert!(
            name.starts_with("v2") || bound.duty_ticks <= bound.per_move_ticks,
            "{name}: {bound:?}"
        );
        assert!(
            !optimum.gain.reaches(bound.ticks() + 1),
            "{name}: optimum {:?} above bound {bound:?}",
            optimum.gain
        );
    }
    // The duty-factor argument is exact for the healthy hexapod: legs push half the time, three
    // at a time, with the tripod's bank deduction.
    let six = model(&Capabilities::defaults(BodyPlan::Six));
    assert_eq!(upper_bound(&six).ticks(), 95 * TICKS_PER_UNIT / 10);
}

#[test]
fn without_an_exact_solution_the_reference_gaits_are_certified_at_defaults() {
    let tiny = OptimumLimits {
        max_pass_moves: 1000,
        ..OptimumLimits::default()
    };
    for (plan, name) in [(BodyPlan::Six, "tripod"), (BodyPlan::Eight, "quadripod")] {
        let m = model(&Capabilities::defaults(plan));
        let Solution::Bounded(bounded) = solve(&m, &tiny).unwrap() else {
            panic!("{plan:?} is beyond 1000 moves per pass");
        };
        assert!(matches!(bounded.reason, NotExact::TooManyMoves { .. }));
        assert_eq!(bounded.best_known_source, name);
        assert!(bounded.certified(), "{bounded:?}");
    }
}

#[test]
fn sub_body_optimum_is_a_real_gait_of_the_whole_body() {
    // Limits that admit five solved legs but not six: the best known gait holds a leg lifted.
    let m = model(&patched(BodyPlan::Six, &[(2, weakened())]));
    let limits = OptimumLimits {
        max_pass_moves: 243 * 1024,
        ..OptimumLimits::default()
    };
    let Solution::Bounded(bounded) = solve(&m, &limits).unwrap() else {
        panic!("six solved legs exceed the limit");
    };
    let exact = exact_with(&m, 1);
    let best = &bounded.best_known;
    let gain = long_run_gain(&m, best.start(), best.iterative(), 0);
    assert!(gain.cmp_exact(&bounded.best_known_gain).is_eq());
    assert!(gain.cmp_exact(&exact.gain).is_le());
    assert!(!bounded.best_known_gain.reaches(bounded.bound.ticks() + 1));
}

#[test]
#[ignore = "about a minute unoptimised; run with cargo test --release -- --ignored"]
fn quadripod_is_the_eight_legged_optimum_at_defaults() {
    let eight = model(&Capabilities::defaults(BodyPlan::Eight));
    let optimum = exact_with(&eight, 2);
    let quadripod = reference::quadripod();
    let gain = long_run_gain(&eight, quadripod.start(), quadripod.iterative(), 0);
    assert!(gain.cmp_exact(&optimum.gain).is_eq());
    assert!(optimum.gain.reaches(10 * TICKS_PER_UNIT));
    assert_eq!(optimum.solved_states, 6561);
}

/// The stop hook: asked during the computation, from every worker; once it says stop the answer
/// is `Stopped`, and a hook that never stops changes nothing.
#[test]
fn a_stop_hook_abandons_both_solvers_and_a_silent_one_changes_nothing() {
    use std::sync::atomic::{AtomicU32, Ordering};
    let m = model(&Capabilities::defaults(BodyPlan::Six));
    for threads in [1, 2] {
        let calls = AtomicU32::new(0);
        let after = |n: u32| {
            let calls = &calls;
            move || calls.fetch_add(1, Ordering::Relaxed) >= n
        };
        calls.store(0, Ordering::Relaxed);
        let stopped = solve_exact_unless(&m, &limits(threads), &after(2));
        assert!(matches!(stopped, Err(OptimumError::Stopped)));
        calls.store(0, Ordering::Relaxed);
        let stopped =
            solve_horizon_unless(&m, MOVES_PER_EVALUATION, &limits(threads), &after(3), None);
        assert!(matches!(stopped, Err(OptimumError::Stopped)));

        let counted = AtomicU32::new(0);
        let silent = || {
            counted.fetch_add(1, Ordering::Relaxed);
            false
        };
        let exact = solve_exact_unless(&m, &limits(threads), &silent)
            .unwrap()
            .unwrap();
        assert_eq!(exact.gain, exact_with(&m, 1).gain);
        assert_eq!(exact.witness, exact_with(&m, 1).witness);
        let horizon =
            solve_horizon_unless(&m, MOVES_PER_EVALUATION, &limits(threads), &silent, None)
                .unwrap()
                .unwrap();
        let plain = solve_horizon(&m, MOVES_PER_EVALUATION, &limits(1))
            .unwrap()
            .unwrap();
        assert_eq!(horizon.evaluation, plain.evaluation);
        assert_eq!(horizon.witness, plain.witness);
        assert!(
            counted.load(Ordering::Relaxed) > 2,
            "the hook is asked during the work"
        );
    }
}

/// Regression (found by the daemon's solver under `gaitd bench soak`): capabilities to the
/// thousandth make the moves' score keys overflow 32 bits (a panic in debug builds, wrapped keys
/// in release); such a model has no exact solution, both solvers say so and nothing overflows.
#[test]
fn displacements_too_fine_for_the_score_keys_are_not_exact() {
    let caps = patched(
        BodyPlan::Six,
        &[
            (
                0,
                LegPatch {
                    max_back: Some(11.296),
                    horizontal_rate: Some(11.726),
                    ..LegPatch::default()
                },
            ),
            (
                5,
                LegPatch {
                    max_back: Some(3.203),
                    horizontal_rate: Some(8.401),
                    ..LegPatch::default()
                },
            ),
        ],
    );
    let m = model(&caps);
    assert!(matches!(
        solve_exact(&m, &limits(1)).unwrap(),
        Err(NotExact::ScoreKeys { .. })
    ));
    assert!(matches!(
        solve_horizon(&m, MOVES_PER_EVALUATION, &limits(1)).unwrap(),
        Err(NotExact::ScoreKeys { .. })
    ));
    assert!(matches!(
        solve(&m, &limits(1)).unwrap(),
        Solution::Bounded(_)
    ));
}

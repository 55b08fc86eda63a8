//! The finite-horizon optimum against the tripod, the long-run optimum, random gaits, the plain
//! dynamic programme without the repetition shortcut, and brute force on the unreduced graph.

use super::*;
use crate::activation::Activation;
use crate::body::BodyPlan;
use crate::capabilities::{Capabilities, LegPatch, LegSelector};
use crate::gait::reference;
use crate::model::optimum::long_run_gain;
use crate::model::optimum::solve_exact;
use crate::model::optimum::tests::{disabled, model, patched, test_models, v2, weakened};
use crate::model::{MOVES_PER_EVALUATION, RobotState, TICKS_PER_UNIT};
use std::collections::HashMap;

fn limits(threads: usize) -> OptimumLimits {
    OptimumLimits {
        threads,
        ..OptimumLimits::default()
    }
}

fn horizon(model: &Model, moves: u32, threads: usize) -> HorizonOptimum {
    solve_horizon(model, moves, &limits(threads))
        .unwrap()
        .expect("within the limits")
}

/// The witness, evaluated as the CGA evaluates a gait.
fn witness_total(m: &Model, h: &HorizonOptimum) -> i64 {
    m.evaluate_sections(
        h.witness.start(),
        h.witness.iterative(),
        h.evaluation.moves,
        0,
    )
    .total_ticks
}

#[test]
fn six_legged_defaults_hundred_moves_beat_the_tripod_at_both_ends() {
    // The tripod scores 9.5 every move, but four legs can push on the first and the last move:
    // 10.0, 9.75, 96 tripod moves, 9.75, 10.0, in all 951.5 u, fitness 9.515.
    let six = model(&Capabilities::defaults(BodyPlan::Six));
    let h = horizon(&six, MOVES_PER_EVALUATION, 1);
    let tripod = reference::tripod();
    let tripod_total = six
        .evaluate_sections(tripod.start(), tripod.iterative(), MOVES_PER_EVALUATION, 0)
        .total_ticks;
    assert_eq!(tripod_total, 100 * 95 * TICKS_PER_UNIT / 10);
    assert_eq!(h.evaluation.total_ticks, 9515 * TICKS_PER_UNIT / 10);
    assert_eq!(h.fitness(), 9.515);
    assert_eq!(witness_total(&six, &h), h.evaluation.total_ticks);
    let two = horizon(&six, MOVES_PER_EVALUATION, 2);
    assert_eq!(two.evaluation, h.evaluation);
    assert_eq!(two.witness, h.witness);
}

#[test]
fn leg_0_disabled_gains_from_the_start_transient() {
    let m = model(&patched(BodyPlan::Six, &[(0, disabled())]));
    let long_run = solve_exact(&m, &limits(1)).unwrap().unwrap();
    assert!(long_run.gain.reaches(5 * TICKS_PER_UNIT));
    let h = horizon(&m, MOVES_PER_EVALUATION, 2);
    assert!(h.evaluation.total_ticks >= 100 * 5 * TICKS_PER_UNIT);
    let w = &long_run.witness;
    let long_run_witness = m.evaluate_sections(w.start(), w.iterative(), MOVES_PER_EVALUATION, 0);
    assert!(h.evaluation.total_ticks >= long_run_witness.total_ticks);
    assert_eq!(witness_total(&m, &h), h.evaluation.total_ticks);
    assert_eq!(horizon(&m, MOVES_PER_EVALUATION, 1).witness, h.witness);
}

#[test]
fn horizon_optimum_beats_random_gaits_and_its_witness_scores_it() {
    let mut next = crate::model::tests::xorshift(0x0123_4567_89AB_CDEFu64);
    let models = [
        model(&Capabilities::defaults(BodyPlan::Six)),
        model(&patched(BodyPlan::Six, &[(0, disabled())])),
        model(&patched(BodyPlan::Six, &[(2, weakened())])),
        v2(&patched(
            BodyPlan::Six,
            &[(0, disabled()), (1, disabled()), (2, disabled())],
        )),
    ];
    for (index, m) in models.iter().enumerate() {
        for moves in [1, 7, MOVES_PER_EVALUATION] {
            let h = horizon(m, moves, 2);
            assert_eq!(
                witness_total(m, &h),
                h.evaluation.total_ticks,
                "model {index}"
            );
            let mask = m.plan().activation_mask();
            for _ in 0..200 {
                let start: Vec<Activation> = (0..next() % 4)
                    .map(|_| Activation(next() as u16 & mask))
                    .collect();
                let iterative: Vec<Activation> = (0..1 + next() % 12)
                    .map(|_| Activation(next() as u16 & mask))
                    .collect();
                let e = m.evaluate_sections(&start, &iterative, moves, 0);
                assert!(e.total_ticks <= h.evaluation.total_ticks, "model {index}");
            }
        }
    }
}

#[test]
fn the_repetition_shortcut_changes_nothing() {
    let m = model(&patched(BodyPlan::Six, &[(0, disabled())]));
    for moves in [0, 1, 2, 37, 100] {
        let fast = solve_horizon_with(&m, moves, &limits(1), Shortcuts::ALL, &|| false, None, None)
            .unwrap()
            .unwrap();
        let plain = solve_horizon_with(
            &m,
            moves,
            &limits(1),
            Shortcuts {
                repetition: false,
                skip_blocks: false,
            },
            &|| false,
            None,
            None,
        )
        .unwrap()
        .unwrap();
        assert_eq!(fast.evaluation, plain.evaluation, "{moves} moves");
        assert_eq!(witness_total(&m, &fast), fast.evaluation.total_ticks);
        assert_eq!(witness_total(&m, &plain), plain.evaluation.total_ticks);
    }
}

/// Every test model with its 100-move optimum and the interim gaits offered on the way: solved
/// once for the tests that read them (each solve takes seconds in a debug build).
struct Solved {
    name: &'static str,
    model: Model,
    horizon: HorizonOptimum,
    interims: Vec<Interim>,
    bounds: Vec<SolveBound>,
}

fn solved_test_models() -> &'static [Solved] {
    static SOLVED: std::sync::OnceLock<Vec<Solved>> = std::sync::OnceLock::new();
    SOLVED.get_or_init(|| {
        test_models()
            .into_iter()
            .map(|(name, model)| {
                let (mut interims, mut bounds) = (Vec::new(), Vec::new());
                let horizon = solve_horizon_unless(
                    &model,
                    MOVES_PER_EVALUATION,
                    &limits(2),
                    &|| false,
                    Some(&mut |progress| match progress {
                        Progress::Interim(interim) => interims.push(interim),
                        Progress::Bound(bound) => bounds.push(bound),
                    }),
                )
                .unwrap()
                .expect("within the limits");
                Solved {
                    name,
                    model,
                    horizon,
                    interims,
                    bounds,
                }
            })
            .collect()
    })
}

#[test]
fn skipping_blocks_that_cannot_win_changes_nothing_and_skips() {
    // The same answer, witness, long-run optimum, interim gaits and bounds, layer by layer, as
    // with every block scanned; some blocks skipped on every model, most on several.
    let mut skipping_models = 0;
    for solved in solved_test_models() {
        let (mut interims, mut bounds) = (Vec::new(), Vec::new());
        let every_block = Shortcuts {
            repetition: true,
            skip_blocks: false,
        };
        let plain = solve_horizon_with(
            &solved.model,
            MOVES_PER_EVALUATION,
            &limits(2),
            every_block,
            &|| false,
            Some(&mut |progress| match progress {
                Progress::Interim(interim) => interims.push(interim),
                Progress::Bound(bound) => bounds.push(bound),
            }),
            None,
        )
        .unwrap()
        .expect("within the limits");
        let (name, skipped) = (solved.name, &solved.horizon);
        assert_eq!(skipped.evaluation, plain.evaluation, "{name}");
        assert_eq!(skipped.witness, plain.witness, "{name}");
        assert_eq!(
            (skipped.layers, skipped.repetition),
            (plain.layers, plain.repetition),
            "{name}"
        );
        assert_eq!(skipped.long_run.witness, plain.long_run.witness, "{name}");
        let offered = |list: &[Interim]| -> Vec<(u32, Gait, i64)> {
            list.iter()
                .map(|i| (i.layers, i.gait.clone(), i.evaluation.total_ticks))
                .collect()
        };
        assert_eq!(offered(&solved.interims), offered(&interims), "{name}");
        assert_eq!(solved.bounds, bounds, "{name}");
        assert_eq!(plain.blocks.scanned, plain.blocks.visited, "{name}");
        assert_eq!(skipped.blocks.visited, plain.blocks.visited, "{name}");
        assert!(
            skipped.blocks.scanned < skipped.blocks.visited,
            "{name}: {:?}",
            skipped.blocks
        );
        if skipped.blocks.scanned * 2 < skipped.blocks.visited {
            skipping_models += 1;
        }
    }
    assert!(
        skipping_models >= 3,
        "{skipping_models} models scanned fewer than half their blocks"
    );
}

#[test]
fn the_long_run_optimum_read_off_the_repetition_is_policy_iterations() {
    let mut read_off = 0;
    for Solved {
        name,
        model: m,
        horizon: h,
        ..
    } in solved_test_models()
    {
        let long_run = &h.long_run;
        if h.repetition.is_none() {
            assert_ne!(long_run.iterations, 0, "{name}: found by policy iteration");
            continue;
        }
        read_off += 1;
        let howard = solve_exact(m, &limits(2)).unwrap().unwrap();
        assert_eq!(
            long_run.gain.cmp_exact(&howard.gain),
            std::cmp::Ordering::Equal,
            "{name}: {:?} against policy iteration's {:?}",
            long_run.gain,
            howard.gain
        );
        let witness = &long_run.witness;
        let played = long_run_gain(m, witness.start(), witness.iterative(), 0);
        assert_eq!(
            played.cmp_exact(&long_run.gain),
            std::cmp::Ordering::Equal,
            "{name}: the witness plays {played:?}, not {:?}",
            long_run.gain
        );
        assert_eq!(
            witness.iterative().len() as u64,
            long_run.gain.cycle_moves,
            "{name}"
        );
        assert_eq!(long_run.iterations, 0);
    }
    assert!(
        read_off >= 6,
        "only {read_off} models repeated within the horizon"
    );
}

/// A horizon shorter than the transient has no repetition: given policy iteration's optimum, the
/// solve answers exactly as when it runs policy iteration itself.
#[test]
fn a_given_long_run_optimum_stands_in_for_a_second_policy_iteration() {
    let mut compared = 0;
    for (name, m) in test_models() {
        let own = solve_horizon(&m, 2, &limits(2)).unwrap().unwrap();
        if own.repetition.is_some() {
            continue;
        }
        compared += 1;
        let howard = solve_exact(&m, &limits(2)).unwrap().unwrap();
        let given = solve_horizon_given_long_run(&m, 2, &limits(2), &|| false, None, &howard)
            .unwrap()
            .unwrap();
        assert_eq!(given.evaluation, own.evaluation, "{name}");
        assert_eq!(given.witness, own.witness, "{name}");
        assert_eq!(given.long_run.witness, own.long_run.witness, "{name}");
        assert_eq!(
            given.long_run.gain.cmp_exact(&own.long_run.gain),
            std::cmp::Ordering::Equal,
            "{name}"
        );
    }
    assert!(compared >= 4, "only {compared} models without a repetition");
}

/// Two moving legs, the other four posts (grounded, immovable): few states, 16 activations.
fn two_legged_models() -> Vec<(Model, Vec<Activation>)> {
    let post = LegPatch {
        max_up: Some(0.0),
        max_back: Some(0.0),
        ..LegPatch::default()
    };
    let variants = [
        (0, 1, LegPatch::default()),
        (1, 4, weakened()),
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
    ];
    variants
        .into_iter()
        .flat_map(|(a, b, patch)| {
            let mut caps = Capabilities::defaults(BodyPlan::Six);
            for leg in (0..6).filter(|&l| l != a && l != b) {
                caps = caps.patched(LegSelector::One(leg), &post).unwrap();
            }
            caps = caps.patched(LegSelector::One(b), &patch).unwrap();
            let activations: Vec<Activation> = (0..16u16)
                .map(|bits| Activation((bits & 3) << (2 * a) | (bits >> 2) << (2 * b)))
                .collect();
            // Both model versions; version 2 also with a quick lift on one leg.
            let quick = caps
                .patched(
                    LegSelector::One(a),
                    &LegPatch {
                        lift_time: Some(0.3),
                        ..LegPatch::default()
                    },
                )
                .unwrap();
            [
                (model(&caps), activations.clone()),
                (v2(&caps), activations.clone()),
                (v2(&quick), activations),
            ]
        })
        .collect()
}

/// Best total over every activation sequence of `moves` moves, by exhaustive search.
fn brute_force(m: &Model, activations: &[Activation], moves: u32) -> i64 {
    fn best(m: &Model, acts: &[Activation], state: RobotState, stance: u16, left: u32) -> i64 {
        if left == 0 {
            return 0;
        }
        acts.iter()
            .map(|&a| {
                let (mut s, mut st) = (state, stance);
                let r = m.step(&mut s, &mut st, a, 0);
                r + best(m, acts, s, st, left - 1)
            })
            .max()
            .unwrap()
    }
    best(m, activations, m.initial_state(), m.initial_stance(), moves)
}

/// The same by forward dynamic programming on the unreduced states (for long horizons).
fn unreduced(m: &Model, activations: &[Activation], moves: u32) -> i64 {
    let mut best: HashMap<RobotState, i64> = HashMap::from([(m.initial_state(), 0)]);
    for _ in 0..moves {
        let mut next: HashMap<RobotState, i64> = HashMap::new();
        for (&state, &total) in &best {
            for &a in activations {
                let (mut s, mut stance) = (state, m.stance_of(&state));
                let t = total + m.step(&mut s, &mut stance, a, 0);
                let entry = next.entry(s).or_insert(i64::MIN);
                *entry = (*entry).max(t);
            }
        }
        best = next;
    }
    best.into_values().max().unwrap()
}

#[test]
fn horizon_agrees_with_brute_force_on_small_models() {
    let mut nonzero = false;
    for (m, activations) in two_legged_models() {
        for moves in 1..=4 {
            let h = horizon(&m, moves, 1);
            assert_eq!(
                h.evaluation.total_ticks,
                brute_force(&m, &activations, moves),
                "{moves} moves"
            );
            assert_eq!(witness_total(&m, &h), h.evaluation.total_ticks);
            nonzero |= h.evaluation.total_ticks != 0;
        }
        for moves in [5, 23, 100] {
            let h = horizon(&m, moves, 2);
            assert_eq!(
                h.evaluation.total_ticks,
                unreduced(&m, &activations, moves),
                "{moves} moves"
            );
            assert_eq!(witness_total(&m, &h), h.evaluation.total_ticks);
        }
    }
    assert!(nonzero, "some small model scores");
}

#[test]
fn the_witness_plays_the_horizon_optimum_and_then_the_long_run_optimum() {
    // Before, the witness repeated the end of the horizon: at the version 2 defaults 6.75 over
    // 100 moves, then 6.0075 per move over 10,000 against the long-run optimum's 6.667.
    for Solved {
        name,
        model: m,
        horizon: h,
        ..
    } in solved_test_models()
    {
        assert_eq!(witness_total(m, h), h.evaluation.total_ticks, "{name}");
        let played = long_run_gain(m, h.witness.start(), h.witness.iterative(), 0);
        assert_eq!(
            played.cmp_exact(&h.long_run.gain),
            std::cmp::Ordering::Equal,
            "{name}: the witness's cycle plays {played:?}, not the long-run optimum {:?}",
            h.long_run.gain
        );
    }
}

#[test]
fn bounds_during_the_solve_tighten_and_hold() {
    let mut bounded = 0;
    for Solved {
        name,
        horizon: h,
        bounds,
        ..
    } in solved_test_models()
    {
        for pair in bounds.windows(2) {
            let (before, after) = (&pair[0], &pair[1]);
            assert!(before.layers < after.layers, "{name}");
            assert!(
                after.horizon.total_ticks <= before.horizon.total_ticks,
                "{name}"
            );
            assert_ne!(
                after.long_run.cmp_exact(&before.long_run),
                std::cmp::Ordering::Greater,
                "{name}"
            );
            assert!(
                after.horizon != before.horizon
                    || after.long_run.cmp_exact(&before.long_run) != std::cmp::Ordering::Equal,
                "{name}: a bound is sent only when it tightens"
            );
        }
        for bound in bounds {
            assert_eq!(bound.horizon.moves, MOVES_PER_EVALUATION);
            assert!(
                bound.horizon.total_ticks >= h.evaluation.total_ticks,
                "{name}: {bound:?} below the optimum {:?}",
                h.evaluation
            );
            assert_ne!(
                bound.long_run.cmp_exact(&h.long_run.gain),
                std::cmp::Ordering::Less,
                "{name}: {bound:?} below the long-run optimum {:?}",
                h.long_run.gain
            );
            assert!(bound.layers < h.layers, "{name}");
        }
        bounded += usize::from(bounds.len() >= 2);
    }
    assert!(bounded >= 6, "{bounded} models had tightening bounds");
}

#[test]
fn interim_gaits_improve_stay_below_the_optimum_and_score_what_they_say() {
    let mut offered_before_the_end = 0;
    for Solved {
        name,
        model: m,
        horizon: h,
        interims,
        ..
    } in solved_test_models()
    {
        for pair in interims.windows(2) {
            assert!(
                pair[0].evaluation.total_ticks < pair[1].evaluation.total_ticks,
                "{name}"
            );
            assert!(pair[0].layers < pair[1].layers, "{name}");
        }
        for interim in interims {
            let gait = &interim.gait;
            let scored =
                m.evaluate_sections(gait.start(), gait.iterative(), MOVES_PER_EVALUATION, 0);
            assert_eq!(scored, interim.evaluation, "{name}");
            assert!(
                interim.evaluation.total_ticks <= h.evaluation.total_ticks,
                "{name}"
            );
            assert!(
                interim.layers < h.layers,
                "{name}: an interim comes before the answer"
            );
        }
        offered_before_the_end += usize::from(!interims.is_empty());
    }
    assert!(
        offered_before_the_end >= 6,
        "{offered_before_the_end} models had interim gaits"
    );
}

//! Worked examples of docs/model.md and the invariants of the evaluator.

use super::*;
use crate::capabilities::{LegCapabilities, LegPatch, LegSelector};
use crate::gait::{Gait, reference};

/// The paper's model (version 1), which the worked examples of docs/model.md sections 8-12 use.
fn model(plan: BodyPlan) -> Model {
    Model::with_weights(&Capabilities::defaults(plan), Weights::paper(plan)).unwrap()
}

/// Every model version on the same capabilities.
fn both_versions(caps: &Capabilities) -> Vec<Model> {
    [
        ModelVersion::V2,
        ModelVersion::V3,
        ModelVersion::V4,
        ModelVersion::V5,
        ModelVersion::V6,
        ModelVersion::Paper,
    ]
    .into_iter()
    .filter_map(|version| {
        let weights = Weights::of(version, caps.plan(), StabilityReading::Standard);
        Model::with_weights(caps, weights).ok()
    })
    .collect()
}

/// A small deterministic generator (xorshift64) that keeps the model's tests free of the CGA and
/// of any crate's stream changing under them.
pub(crate) fn xorshift(mut seed: u64) -> impl FnMut() -> u64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    }
}

fn fitness(model: &Model, gait: &Gait) -> f64 {
    model
        .evaluate_sections(gait.start(), gait.iterative(), MOVES_PER_EVALUATION, 0)
        .fitness()
}

#[test]
fn worked_example_tripod_six_legs() {
    let six = model(BodyPlan::Six);
    let gait = reference::tripod();
    let trace = six.trace_sections(gait.start(), gait.iterative(), 4, 0);
    // Move 1: legs 1, 2, 5 push from 0 to 10; legs 0, 3, 4 rise to 10 and stay forward.
    assert_eq!(trace[0].stance, 0b10_0110);
    assert_eq!(trace[0].up, vec![10.0, 0.0, 0.0, 10.0, 10.0, 0.0]);
    assert_eq!(trace[0].back, vec![0.0, 10.0, 10.0, 0.0, 0.0, 10.0]);
    assert_eq!(trace[0].forward, 10.0);
    assert_eq!(trace[0].balance_deduction, 0.5);
    assert_eq!(trace[0].asymmetry_deduction, 0.0);
    assert_eq!(trace[0].score, 9.5);
    assert!((trace[0].margin - 1.0 / 5f64.sqrt()).abs() < 1e-12);
    // Move 2: the same stance finishes the stroke.
    assert_eq!(trace[1].back, vec![0.0, 20.0, 20.0, 0.0, 0.0, 20.0]);
    assert_eq!(trace[1].score, 9.5);
    // Move 3: the other tripod lowers and pushes; the first swings forward in the air.
    assert_eq!(trace[2].stance, 0b01_1001);
    assert_eq!(trace[2].up, vec![0.0, 10.0, 10.0, 0.0, 0.0, 10.0]);
    assert_eq!(trace[2].back, vec![10.0, 10.0, 10.0, 10.0, 10.0, 10.0]);
    assert_eq!(trace[2].score, 9.5);
    assert_eq!(trace[3].back, vec![20.0, 0.0, 0.0, 20.0, 20.0, 0.0]);
    assert_eq!(fitness(&six, &gait), 9.5);
}

#[test]
fn worked_example_quadripod_eight_legs() {
    let eight = model(BodyPlan::Eight);
    let gait = reference::quadripod();
    let trace = eight.trace_sections(gait.start(), gait.iterative(), 4, 0);
    assert_eq!(trace[0].stance, 0b1001_1001);
    assert_eq!(trace[0].forward, 10.0);
    assert_eq!(trace[0].balance_deduction, 0.0);
    assert_eq!(trace[0].score, 10.0);
    assert_eq!(trace[2].stance, 0b0110_0110);
    assert_eq!(fitness(&eight, &gait), 10.0);
    assert_eq!(eight.per_move_bound_ticks(), 10 * TICKS_PER_UNIT);
}

#[test]
fn paper_two_activation_tripod_is_as_fast() {
    let six = model(BodyPlan::Six);
    let gait = Gait::parse("-1\n100101101001\n011010010110\n").unwrap();
    assert_eq!(fitness(&six, &gait), 9.5);
}

#[test]
fn wave_is_slower_than_quadripod() {
    let eight = model(BodyPlan::Eight);
    let wave = fitness(&eight, &reference::wave());
    // Fixed actuator rates cannot spread a stroke over a long stance phase, so grounded legs stall
    // at the end of their stroke and the one-leg-at-a-time wave drags: see docs/model.md.
    assert!(
        wave < fitness(&eight, &reference::quadripod()),
        "wave {wave}"
    );
}

/// docs/model.md section 11 quotes these: two moves per leg (the reference wave), and one.
#[test]
fn wave_scores_as_documented() {
    let eight = model(BodyPlan::Eight);
    let two_moves = reference::wave();
    assert_eq!(format!("{:.6}", fitness(&eight, &two_moves)), "-0.933333");
    let one_move: Vec<Activation> = two_moves.iterative().iter().step_by(2).copied().collect();
    let one_move = Gait::new(BodyPlan::Eight, vec![], one_move).unwrap();
    assert_eq!(format!("{:.6}", fitness(&eight, &one_move)), "-0.938095");
}

#[test]
fn fast_evaluation_matches_naive_on_many_gaits() {
    let mut next = xorshift(0x9E37_79B9_7F4A_7C15u64);
    for plan in BodyPlan::ALL {
        let mut caps = Capabilities::defaults(plan);
        for variant in 0..3 {
            for m in both_versions(&caps) {
                for _ in 0..300 {
                    let start: Vec<Activation> = (0..next() % 4)
                        .map(|_| Activation(next() as u16 & plan.activation_mask()))
                        .collect();
                    let iterative: Vec<Activation> = (0..1 + next() % 9)
                        .map(|_| Activation(next() as u16 & plan.activation_mask()))
                        .collect();
                    let inhibitors = if plan == BodyPlan::Eight {
                        next() as u16 & 0xff
                    } else {
                        0
                    };
                    let fast = m.evaluate_sections(&start, &iterative, 100, inhibitors);
                    let naive = m.evaluate_naive(&start, &iterative, 100, inhibitors);
                    assert_eq!(fast, naive, "{plan:?} variant {variant}");
                    let trace_total: f64 = m
                        .trace_sections(&start, &iterative, 100, inhibitors)
                        .iter()
                        .map(|t| t.score)
                        .sum();
                    // Version 6's moves keep version 5's scores; only the whole run turns
                    // (its own test checks the straightening).
                    if m.weights().version != ModelVersion::V6 {
                        assert!((trace_total - naive.fitness() * 100.0).abs() < 1e-6);
                    }
                    let (baked_start, baked_cycle) =
                        m.bake_inhibitors(&start, &iterative, inhibitors);
                    assert_eq!(m.evaluate_naive(&baked_start, &baked_cycle, 100, 0), naive);
                }
            }
            let patch = LegPatch {
                max_back: Some(13.5 + variant as f64),
                horizontal_rate: Some(6.0),
                vertical_rate: Some(4.0),
                lift_time: Some(0.25 + 0.6 * variant as f64),
                ..LegPatch::default()
            };
            caps = caps.patched(LegSelector::One(variant), &patch).unwrap();
        }
    }
}

#[test]
fn disabled_leg_never_grounds() {
    let caps = Capabilities::defaults(BodyPlan::Six)
        .patched(
            LegSelector::One(0),
            &LegPatch::from_full(&LegCapabilities::disabled()),
        )
        .unwrap();
    let m = Model::with_weights(&caps, Weights::paper(BodyPlan::Six)).unwrap();
    let trace = m.trace_sections(&[], reference::tripod().iterative(), 8, 0);
    assert!(trace.iter().all(|t| t.stance & 1 == 0));
    // Without leg 0 the {0, 3, 4} tripod is unstable, so half the moves make no progress.
    assert!(fitness(&m, &reference::tripod()) < 5.0);
}

#[test]
fn neighbour_inhibitor_blocks_lift_next_to_airborne_leg() {
    let eight = model(BodyPlan::Eight);
    let all_down = eight.initial_stance();
    assert_eq!(all_down, 0xff);
    let lift_0_and_1 = Activation::from_legs(&[(true, false), (true, false)]);
    // All down: nobody is blocked.
    assert_eq!(
        eight.apply_inhibitors(lift_0_and_1, all_down, eight.inhibitor_bits(0b11)),
        lift_0_and_1
    );
    // Leg 1 already up: leg 0 (inhibited) may not lift, leg 1 keeps its command.
    let applied = eight.apply_inhibitors(lift_0_and_1, 0xff & !0b10, eight.inhibitor_bits(0b11));
    assert!(!applied.lifts(0) && applied.lifts(1));
}

mod fast_equals_naive {
    //! The fast evaluator (pair kernel, cycle skipping) against the reference step, for any
    //! gait, inhibitors and capabilities.
    use super::*;
    use proptest::prelude::*;

    fn leg_capabilities() -> impl Strategy<Value = LegCapabilities> {
        // Half-unit steps, including legs that never ground, never move or move in fractions.
        let rate = prop_oneof![1 => Just(0u32), 6 => 2u32..=24];
        // Lift times in thousandths of a move, beyond two moves (a handover at the move's end).
        let lift = prop_oneof![1 => Just(0u32), 1 => Just(1000u32), 4 => 1u32..=2500];
        (0u32..=40, 0u32..=40, 0u32..=50, rate.clone(), rate, lift).prop_map(
            |(up, down, back, vertical, horizontal, lift)| {
                let max_up = up as f64 / 2.0;
                LegCapabilities {
                    max_up,
                    max_down: (down as f64 / 2.0 - 5.0).min(max_up),
                    max_back: back as f64 / 2.0,
                    vertical_rate: vertical as f64 / 2.0,
                    horizontal_rate: horizontal as f64 / 2.0,
                    lift_time: lift as f64 / 1000.0,
                }
            },
        )
    }

    fn case() -> impl Strategy<Value = (Capabilities, Vec<u16>, Vec<u16>, u16, u32)> {
        prop_oneof![Just(BodyPlan::Six), Just(BodyPlan::Eight)].prop_flat_map(|plan| {
            let legs = plan.legs();
            let mask = plan.activation_mask();
            (
                prop::collection::vec(
                    prop_oneof![
                        3 => Just(LegCapabilities::default()),
                        1 => Just(LegCapabilities::disabled()),
                        4 => leg_capabilities(),
                    ],
                    legs,
                )
                .prop_map(move |legs| {
                    Capabilities::new(plan, legs).expect("valid by construction")
                }),
                prop::collection::vec(any::<u16>().prop_map(move |w| w & mask), 0..5),
                prop::collection::vec(any::<u16>().prop_map(move |w| w & mask), 1..41),
                any::<u16>().prop_map(move |m| m & plan.leg_mask()),
                0u32..=150,
            )
        })
    }

    proptest! {
        /// The daemon acknowledges an update on `Model::check` and builds the model later: the
        /// two must agree on every capability set.
        #[test]
        fn check_accepts_exactly_what_new_builds((caps, _, _, _, _) in case()) {
            prop_assert_eq!(Model::check(&caps), Model::new(&caps).map(|_| ()));
        }

        #[test]
        fn fast_equals_naive((caps, start, iterative, inhibitors, moves) in case()) {
            // Extents too fine for their rates are refused by the model; nothing to compare.
            let start: Vec<Activation> = start.into_iter().map(Activation).collect();
            let iterative: Vec<Activation> = iterative.into_iter().map(Activation).collect();
            for model in both_versions(&caps) {
                for inhibitors in [0, inhibitors] {
                    prop_assert_eq!(
                        model.evaluate_sections(&start, &iterative, moves, inhibitors),
                        model.evaluate_naive(&start, &iterative, moves, inhibitors)
                    );
                }
            }
        }

        /// Version 3's step scores a move as the sum of its tenths (the trace's forward terms
        /// minus its turning deductions), with and without a turning weight.
        #[test]
        fn version_3_steps_score_their_tenths((caps, start, iterative, _inhibitors, moves) in case()) {
            let start: Vec<Activation> = start.into_iter().map(Activation).collect();
            let iterative: Vec<Activation> = iterative.into_iter().map(Activation).collect();
            let weights = Weights::of(ModelVersion::V3, caps.plan(), StabilityReading::Standard);
            for permille in [0, V2_TURNING_PERMILLE] {
                let weights = Weights { asymmetry_permille: permille, ..weights };
                let Ok(model) = Model::with_weights(&caps, weights) else {
                    continue;
                };
                for trace in model.trace_sections(&start, &iterative, moves.min(40), 0) {
                    prop_assert!(
                        (trace.score - (trace.forward - trace.asymmetry_deduction)).abs() < 1e-9,
                        "{:?}", trace
                    );
                }
            }
        }

        /// `max_abs_move_ticks` bounds every move, so at `max_exact_moves` the tick sum and the
        /// fitness divisor stay below 2^53 (docs/model.md section 7), and the fast evaluator still
        /// equals the reference there.
        #[test]
        fn evaluations_up_to_the_exact_limit_stay_below_two_to_the_53(
            (caps, start, iterative, inhibitors, _moves) in case()
        ) {
            for model in both_versions(&caps) {
            let bound = model.max_abs_move_ticks();
            let (mut state, mut stance) = (model.initial_state(), model.initial_stance());
            for &word in start.iter().chain(iterative.iter().cycle().take(200)) {
                let score = model.step(&mut state, &mut stance, Activation(word), 0);
                prop_assert!(score.abs() <= bound, "score {} above bound {}", score, bound);
            }
            let limit = model.max_exact_moves();
            prop_assert!(limit as i64 * TICKS_PER_UNIT < EXACT_INTEGER_LIMIT);
            prop_assert!(limit as i64 * bound < EXACT_INTEGER_LIMIT);
            let start: Vec<Activation> = start.iter().copied().map(Activation).collect();
            let iterative: Vec<Activation> = iterative.iter().copied().map(Activation).collect();
            let at_limit = model.evaluate_sections(&start, &iterative, limit, inhibitors);
            prop_assert!(at_limit.total_ticks.abs() < EXACT_INTEGER_LIMIT);
            if limit <= 20_000 {
                prop_assert_eq!(
                    at_limit,
                    model.evaluate_naive(&start, &iterative, limit, inhibitors)
                );
            }
            }
        }
    }
}

/// The defect of issue 8: past about 1.1e9 moves the tripod's tick sum overflowed i64. The limit
/// on the default capabilities keeps it, and the divisor, below 2^53.
#[test]
fn the_exact_move_limit_of_the_default_robots() {
    for plan in [BodyPlan::Six, BodyPlan::Eight] {
        let model = model(plan);
        let limit = model.max_exact_moves();
        assert!(limit >= 100_000, "{plan:?}: limit {limit}");
        assert!(limit as i64 * model.max_abs_move_ticks() < EXACT_INTEGER_LIMIT);
        assert!((limit as i64 + 1) * model.max_abs_move_ticks() >= EXACT_INTEGER_LIMIT - 1);
    }
    let six = model(BodyPlan::Six);
    let tripod = reference::tripod();
    let limit = six.max_exact_moves();
    let evaluation = six.evaluate_sections(tripod.start(), tripod.iterative(), limit, 0);
    assert_eq!(
        evaluation.total_ticks,
        limit as i64 * 95 * TICKS_PER_UNIT / 10
    );
    assert_eq!(evaluation.fitness(), 9.5);
}

/// docs/model.md section 13's rows: the tripod with one, two and three moves per phase, and the
/// quadripod, on version 2 at the defaults (lift time one move: the handover is half a move in).
#[test]
fn version_2_pays_for_every_switch() {
    let six = Model::new(&Capabilities::defaults(BodyPlan::Six)).unwrap();
    let phases = |moves: usize| {
        let mut text = "-1\n".to_string();
        for word in ["100101101001", "011010010110"] {
            for _ in 0..moves {
                text.push_str(word);
                text.push('\n');
            }
        }
        Gait::parse(&text).unwrap()
    };
    let printed = |m: &Model, gait: &Gait| format!("{:.6}", fitness(m, gait));
    assert_eq!(printed(&six, &phases(1)), "0.073967");
    assert_eq!(printed(&six, &phases(2)), "5.073967");
    assert_eq!(printed(&six, &phases(3)), "3.373967");
    let eight = Model::new(&Capabilities::defaults(BodyPlan::Eight)).unwrap();
    assert_eq!(printed(&eight, &reference::quadripod()), "5.075000");
    // The switch move of the tripod: the old group drags back 5 u in the early part, the new one
    // pushes 5 u in the late part.
    let trace = six.trace_sections(&[], phases(2).iterative(), 4, 0);
    assert_eq!(trace[2].forward, 0.0);
    assert_eq!(trace[3].forward, 10.0);
    // A lift time of a quarter move hands over at an eighth: the switch moves the body 7.5 u.
    let quick = Capabilities::defaults(BodyPlan::Six)
        .patched(
            LegSelector::All,
            &LegPatch {
                lift_time: Some(0.25),
                ..LegPatch::default()
            },
        )
        .unwrap();
    let quick = Model::new(&quick).unwrap();
    let trace = quick.trace_sections(&[], phases(2).iterative(), 4, 0);
    assert_eq!(trace[2].forward, 7.5);
}

/// Version 2 moves the body on an unstable stance at half the mean, and a grounded leg moving
/// forward drags it back there too; the paper's model scores such a stance exactly 0.
#[test]
fn version_2_charges_unstable_stances() {
    let six = Model::new(&Capabilities::defaults(BodyPlan::Six)).unwrap();
    let paper = model(BodyPlan::Six);
    // Legs 0 and 1 stay down and pull back (unstable: two feet); the others lift.
    let gait = Gait::parse("-1\n111111111111\n").unwrap();
    let two_down = Gait::parse("-1\n010111111111\n").unwrap();
    assert_eq!(fitness(&paper, &gait), 0.0);
    assert_eq!(fitness(&paper, &two_down), 0.0);
    let trace = six.trace_sections(two_down.start(), two_down.iterative(), 1, 0);
    assert!(!trace[0].stable);
    // Early part: all six grounded (stable) push 5 each: 30 / 6; late part: legs 0 and 1 push 5
    // each on an unstable stance: 10 / 2 / 2.
    assert_eq!(trace[0].forward, 7.5);
}

/// Version 3 on these capabilities (the physics package's transit rule,
/// physics/gaitd_physics/contacts.py, which these values come from), and the same with version
/// 2's turning weight, whose per-tenth deduction the model still computes for other weights.
fn version_3(caps: &Capabilities) -> (Model, Model) {
    let weights = Weights::of(ModelVersion::V3, caps.plan(), StabilityReading::Standard);
    let turning = Weights {
        asymmetry_permille: V2_TURNING_PERMILLE,
        ..weights
    };
    (
        Model::with_weights(caps, weights).unwrap(),
        Model::with_weights(caps, turning).unwrap(),
    )
}

fn moves_fitness(model: &Model, words: &[u16]) -> f64 {
    let words: Vec<Activation> = words.iter().copied().map(Activation).collect();
    model
        .evaluate_naive(&[], &words, words.len() as u32, 0)
        .fitness()
}

/// The hand-computed moves of physics/tests/test_contacts.py, on version 3 (docs/model.md,
/// section 14).
#[test]
fn version_3_moves_with_the_feet_on_its_plane() {
    let six = Capabilities::defaults(BodyPlan::Six);
    let (v3, turning) = version_3(&six);
    let word = |text: &str| Gait::parse(&format!("-1\n{text}\n")).unwrap().iterative()[0].0;
    let (a, b) = (word("100101101001"), word("011010010110"));
    let all_back = word("010101010101");
    // Every foot down pulls back: 10 u per move until the stroke is spent.
    assert_eq!(moves_fitness(&v3, &[all_back, all_back]), 10.0);
    assert_eq!(moves_fitness(&v3, &[all_back; 3]), 20.0 / 3.0);
    // A switch: the old group carries until the feet cross halfway, dragging 5 u back, and the
    // new one pushes 5 u after that; switching every move leaves only the first push.
    assert_eq!(moves_fitness(&v3, &[a, a, b, b]), 7.5);
    assert_eq!(moves_fitness(&v3, &[a, b, a, b]), 2.5);
    let trace = v3.trace_sections(&[], &[a, a, b, b].map(Activation), 4, 0);
    assert_eq!(trace[2].forward, 0.0);
    // Legs 1, 2, 5 carry for the first five tenths, legs 0, 3, 4 for the last five.
    assert_eq!(
        trace[2].carrying,
        [&[0b10_0110u16; 5][..], &[0b01_1001; 5]].concat()
    );
    // Lifts of a quarter move cross at an eighth: only the first tenth's middle is before it.
    let quick = six
        .patched(
            LegSelector::All,
            &LegPatch {
                lift_time: Some(0.25),
                ..LegPatch::default()
            },
        )
        .unwrap();
    assert_eq!(moves_fitness(&version_3(&quick).0, &[a, a, b, b]), 9.5);
    // A jammed-up leg 4 carries once the body tips back onto it: legs 2, 3, 5 lift, the front
    // pair stays down, leg 4 pulls back. Move 2 rests on legs 0, 1, 4, 5: leg 4's 10 u over
    // four feet, and on the right side (legs 0 and 4) a mean push of 5 u against 0 on the left.
    let jammed = jammed_up(&six, 4);
    let (v3_jammed, turning_jammed) = version_3(&jammed);
    let lift_2_3_5_pull_4 = word("000010100110");
    // The tripod's side means are equal in every tenth: a turning weight changes nothing.
    assert_eq!(moves_fitness(&turning, &[a, a, b, b]), 7.5);
    assert_eq!(
        moves_fitness(&v3_jammed, &[lift_2_3_5_pull_4; 2]),
        (0.0 + 2.5) / 2.0
    );
    let trace = v3_jammed.trace_sections(&[], &[Activation(lift_2_3_5_pull_4)], 2, 0);
    assert_eq!(trace[1].forward, 2.5);
    assert_eq!(trace[1].turn, 5.0);
    assert_eq!(trace[1].asymmetry_deduction, 0.0);
    // With a turning weight of 0.062: 0.062 of the 5 u push difference in each tenth, 0.031 per
    // tenth, 0.31 per move.
    let trace = turning_jammed.trace_sections(&[], &[Activation(lift_2_3_5_pull_4)], 2, 0);
    assert!((trace[1].asymmetry_deduction - 0.31).abs() < 1e-12);
    assert!((trace[1].score - 2.19).abs() < 1e-12);
}

/// `caps` with leg `leg` jammed up: it never reaches the ground (`max_down = 10`).
fn jammed_up(caps: &Capabilities, leg: usize) -> Capabilities {
    caps.patched(
        LegSelector::One(leg),
        &LegPatch {
            max_down: Some(10.0),
            ..LegPatch::default()
        },
    )
    .unwrap()
}

fn version_4(caps: &Capabilities) -> Model {
    let weights = Weights::of(ModelVersion::V4, caps.plan(), StabilityReading::Standard);
    Model::with_weights(caps, weights).unwrap()
}

/// Version 4 (docs/model.md, section 15) carries the body on version 3's feet, each by its
/// elastic share of the weight.
#[test]
fn version_4_weighs_each_carrying_foot_by_its_elastic_share() {
    let six = Capabilities::defaults(BodyPlan::Six);
    let (v3, v4) = (version_3(&six).0, version_4(&six));
    let word = |text: &str| Gait::parse(&format!("-1\n{text}\n")).unwrap().iterative()[0].0;
    let (a, b) = (word("100101101001"), word("011010010110"));
    // Where the carrying feet travel alike, the weighting changes nothing.
    for words in [&[a, a, b, b][..], &[a, b, a, b], &[word("010101010101"); 3]] {
        assert_eq!(moves_fitness(&v4, words), moves_fitness(&v3, words));
    }
    // Rear-left leg 5 jammed up: the other five carry in every tenth, with shares 1/15, 1/5,
    // 1/6, 3/10 and 4/15 (legs 0-4). One of them pulls back 10 u; version 3 moves the body by
    // a fifth of it, version 4 by the foot's share.
    let jammed = jammed_up(&six, 5);
    let (v3, v4) = (version_3(&jammed).0, version_4(&jammed));
    let pull_only = |leg: usize| 1u16 << (2 * leg + 1);
    for (leg, share) in [
        (0, 1.0 / 15.0),
        (1, 0.2),
        (2, 1.0 / 6.0),
        (3, 0.3),
        (4, 4.0 / 15.0),
    ] {
        assert_eq!(moves_fitness(&v3, &[pull_only(leg)]), 2.0, "leg {leg}");
        let moved = moves_fitness(&v4, &[pull_only(leg)]);
        assert!((moved - 10.0 * share).abs() < 1e-12, "leg {leg}: {moved}");
        let trace = v4.trace_sections(&[], &[Activation(pull_only(leg))], 1, 0);
        assert_eq!(trace[0].carrying, [0b01_1111; 10]);
    }
    // The bound is version 3's: the loads are a convex combination of the feet's travel.
    assert_eq!(v4.per_move_bound_ticks(), v3.per_move_bound_ticks());
    assert_eq!(v4.max_abs_move_ticks(), v3.max_abs_move_ticks());
}

/// Version 5 (docs/model.md, section 16): version 4 with every footprint where its stroke has
/// carried it, so the shares follow the feet (the section's worked examples).
#[test]
fn version_5_moves_the_footprints_with_the_strokes() {
    let version_5 = |caps: &Capabilities| {
        let weights = Weights::of(ModelVersion::V5, caps.plan(), StabilityReading::Standard);
        Model::with_weights(caps, weights).unwrap()
    };
    let six = Capabilities::defaults(BodyPlan::Six);
    let word = |text: &str| Gait::parse(&format!("-1\n{text}\n")).unwrap().iterative()[0].0;
    let (a, b) = (word("100101101001"), word("011010010110"));
    let v5 = version_5(&six);
    assert!((moves_fitness(&v5, &[a, a, b, b].repeat(25)) - 5.1).abs() < 1e-12);
    assert!((moves_fitness(&v5, &[a, b].repeat(50)) - 0.1).abs() < 1e-12);
    let jammed = jammed_up(&six, 5);
    let (v4, v5) = (version_4(&jammed), version_5(&jammed));
    let pull_only = |leg: usize| 1u16 << (2 * leg + 1);
    for (leg, body) in [
        (0, 0.103380),
        (1, 1.773734),
        (2, 1.743116),
        (3, 3.293846),
        (4, 3.199702),
    ] {
        let moved = moves_fitness(&v5, &[pull_only(leg)]);
        assert!((moved - body).abs() < 5e-7, "leg {leg}: {moved}");
        assert_ne!(moved, moves_fitness(&v4, &[pull_only(leg)]), "leg {leg}");
        let trace = v5.trace_sections(&[], &[Activation(pull_only(leg))], 1, 0);
        assert_eq!(trace[0].carrying, [0b01_1111; 10]);
    }
    assert_eq!(v5.per_move_bound_ticks(), v4.per_move_bound_ticks());
    // Memoised moves score as fresh ones: a second model, and the first again, agree.
    let again = version_5(&jammed);
    for leg in 0..5 {
        let words = [pull_only(leg), pull_only((leg + 1) % 5)];
        assert_eq!(moves_fitness(&again, &words), moves_fitness(&v5, &words));
    }
}

/// Version 6's factor (docs/model.md section 17): the section's arithmetic, its shape, and how
/// close the rational form stays to `sin θ / θ`.
#[test]
fn version_6_straightening_factor_is_the_documented_pade_form() {
    let width = TRACK_WIDTH_TICKS;
    assert_eq!(straightness_factor(0), STRAIGHT_ONE);
    assert_eq!(straightness_factor(width / 2), 1_054_264_235_686);
    let example = Tally {
        ticks: 420_000_000_000,
        turn_ticks: width / 2,
    };
    assert_eq!(straightened_ticks(example), 402_716_049_383);
    // Halves round away from zero on both signs; a straight run keeps its total exactly.
    for ticks in [-7, 0, 1, 840_000_000, i64::MAX / 2] {
        let straight = Tally {
            ticks,
            turn_ticks: 0,
        };
        assert_eq!(straightened_ticks(straight), ticks);
    }
    let negative = Tally {
        ticks: -420_000_000_000,
        turn_ticks: -width / 2,
    };
    assert_eq!(straightened_ticks(negative), -402_716_049_383);
    let mut previous = STRAIGHT_ONE;
    for step in 1..=400i64 {
        let turn = width * step / 100;
        let factor = straightness_factor(turn);
        assert_eq!(factor, straightness_factor(-turn), "symmetric at {turn}");
        assert!(factor <= previous, "falls with the turn at {turn}");
        previous = factor;
        let theta = turn as f64 / width as f64;
        let exact = theta.sin() / theta;
        let rational = factor as f64 / STRAIGHT_ONE as f64;
        if theta <= 0.5 {
            assert!(
                (rational - exact).abs() < 4e-6,
                "θ = {theta}: {rational} / {exact}"
            );
        } else if theta <= 1.0 {
            assert!(
                (rational - exact).abs() < 2.1e-4,
                "θ = {theta}: {rational} / {exact}"
            );
        }
        if theta >= (60.0f64 / 7.0).sqrt() {
            assert_eq!(factor, 0, "held at 0 beyond 2.93 rad, θ = {theta}");
        } else {
            assert!(factor > 0, "θ = {theta}");
        }
    }
    assert_eq!(straightness_factor(i64::MAX), 0);
    assert_eq!(straightness_factor(i64::MIN + 1), 0);
}

/// Version 6 scores version 5's moves, straightened by the run's turn in whole ticks: equal to
/// version 5 on a straight gait, below it on one that turns, by every evaluation path; a cycle
/// that turns has no long-run gain.
#[test]
fn version_6_scores_version_5_straightened_by_the_turn() {
    use crate::model::optimum::long_run_gain;
    let of = |version: ModelVersion, caps: &Capabilities| {
        let weights = Weights::of(version, caps.plan(), StabilityReading::Standard);
        Model::with_weights(caps, weights).unwrap()
    };
    let six = Capabilities::defaults(BodyPlan::Six);
    let (v5, v6) = (of(ModelVersion::V5, &six), of(ModelVersion::V6, &six));
    let tripod = reference::tripod();
    let tripod_v6 = v6.evaluate_sections(tripod.start(), tripod.iterative(), 100, 0);
    assert_eq!(
        tripod_v6,
        v5.evaluate_sections(tripod.start(), tripod.iterative(), 100, 0)
    );
    assert!((tripod_v6.fitness() - 5.1).abs() < 1e-12);
    assert_eq!(
        v6.turn_sections(tripod.start(), tripod.iterative(), 100, 0),
        0.0
    );

    let mut next = xorshift(0x2545_F491_4F6C_DD1Du64);
    let limits = crate::guard::GuardLimits::uniform(3);
    let mut turned_and_lost = 0;
    for _ in 0..120 {
        let iterative: Vec<Activation> = (0..1 + next() % 6)
            .map(|_| Activation(next() as u16 & BodyPlan::Six.activation_mask()))
            .collect();
        let mut state = v5.initial_state();
        let mut stance = v5.initial_stance();
        let tally: Tally = iterative
            .iter()
            .cycle()
            .take(100)
            .map(|&a| v5.step_tally(&mut state, &mut stance, a, 0))
            .sum();
        let v5_total = v5.evaluate_sections(&[], &iterative, 100, 0).total_ticks;
        assert_eq!(tally.ticks, v5_total);
        let v6_eval = v6.evaluate_sections(&[], &iterative, 100, 0);
        assert_eq!(v6_eval.total_ticks, straightened_ticks(tally));
        assert_eq!(v6_eval, v6.evaluate_naive(&[], &iterative, 100, 0));
        let play = crate::cga::fitness::Play {
            start: &[],
            iterative: &iterative,
            moves: 100,
            neighbour_inhibitors: 0,
        };
        let guarded = crate::cga::fitness::evaluate_guarded(&v6, play, &limits);
        assert_eq!(
            guarded,
            crate::cga::fitness::guarded_ticks(&v6, play, &limits)
        );
        let turn = v6.turn_sections(&[], &iterative, 100, 0);
        assert_eq!(turn, tally.turn_ticks as f64 / TICKS_PER_UNIT as f64);
        if tally.turn_ticks != 0 && v5_total > 0 {
            assert!(v6_eval.total_ticks < v5_total);
            turned_and_lost += 1;
        }
        let gain = long_run_gain(&v6, &[], &iterative, 0);
        let v5_gain = long_run_gain(&v5, &[], &iterative, 0);
        assert_eq!(gain.cycle_moves, v5_gain.cycle_moves);
        assert!(gain.cycle_ticks == 0 || gain.cycle_ticks == v5_gain.cycle_ticks);
    }
    assert!(turned_and_lost > 10, "{turned_and_lost} turning gaits");
}

/// Version 3 has no exact solution: the solver says why and bounds the optimum by the largest
/// travel of any foot (10 u per move at the defaults), which the tripod's steady moves reach.
#[test]
fn version_3_is_bounded_not_solved() {
    use crate::model::optimum::{NotExact, OptimumLimits, Solution, solve};
    let model = version_3(&Capabilities::defaults(BodyPlan::Six)).0;
    assert_eq!(model.per_move_bound_ticks(), 10 * TICKS_PER_UNIT);
    match solve(&model, &OptimumLimits::default()).unwrap() {
        Solution::Bounded(bounded) => {
            assert_eq!(bounded.reason, NotExact::ContactPlanes);
            assert_eq!(bounded.bound.ticks(), 10 * TICKS_PER_UNIT);
        }
        Solution::Exact(_) => panic!("version 3 has no exact solver"),
    }
}

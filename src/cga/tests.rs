//! Engine-level tests: determinism, snapshot and restore, model changes, convergence, and the
//! published gait playing exactly as scored.

use super::*;
use crate::body::BodyPlan;
use crate::capabilities::{Capabilities, LegPatch, LegSelector};
use crate::cga::fitness::{Play, evaluate_guarded};
use crate::gait::{GaitClass, classify};
use crate::guard::GuardLimits;
use crate::model::Model;

fn model(plan: BodyPlan) -> Model {
    Model::paper(&Capabilities::defaults(plan)).unwrap()
}

fn settings(base: CgaConfig, population: usize, generations: u64) -> CgaSettings {
    CgaConfig {
        population,
        generations,
        ..base
    }
    .check()
    .unwrap()
}

#[test]
fn two_runs_with_one_seed_are_identical() {
    let run = || {
        let mut engine = Engine::new(
            settings(CgaConfig::improved(), 32, 60),
            GuardLimits::default(),
            model(BodyPlan::Eight),
            42,
        );
        let summaries: Vec<GenerationSummary> = (0..60).map(|_| engine.step()).collect();
        (summaries, engine.snapshot())
    };
    let (first, second) = (run(), run());
    assert_eq!(first, second);
    // A different seed is a different run.
    let mut other = Engine::new(
        settings(CgaConfig::improved(), 32, 60),
        GuardLimits::default(),
        model(BodyPlan::Eight),
        43,
    );
    (0..60).for_each(|_| {
        other.step();
    });
    assert_ne!(other.snapshot().population, first.1.population);
}

#[test]
fn a_seeded_six_legged_run_converges_to_a_tripod() {
    let six = model(BodyPlan::Six);
    let mut engine = Engine::new(
        CgaSettings::improved(),
        GuardLimits::default(),
        six.clone(),
        1,
    );
    let mut generations = 0;
    while engine.best().fitness < 9.5 && generations < 400 {
        engine.step();
        generations += 1;
    }
    let best = engine.best();
    assert_eq!(best.fitness, 9.5, "after {generations} generations");
    assert_eq!(classify(&six, &best.gait, 0), GaitClass::Tripod);
}

#[test]
fn snapshot_and_restore_continue_bit_identically() {
    for (plan, base) in [
        (BodyPlan::Six, CgaConfig::default()),
        (BodyPlan::Eight, CgaConfig::improved()),
    ] {
        let s = settings(base, 24, 80);
        let mut unbroken = Engine::new(s.clone(), GuardLimits::default(), model(plan), 7);
        let mut first_half = Engine::new(s.clone(), GuardLimits::default(), model(plan), 7);
        for _ in 0..40 {
            unbroken.step();
            first_half.step();
        }
        // Through JSON, as a checkpoint file would carry it.
        let json = serde_json::to_string(&first_half.snapshot()).unwrap();
        let snapshot: EngineSnapshot = serde_json::from_str(&json).unwrap();
        let mut restored =
            Engine::restore(snapshot, s.clone(), GuardLimits::default(), model(plan)).unwrap();
        assert_eq!(restored.snapshot(), unbroken.snapshot());
        for _ in 0..40 {
            assert_eq!(restored.step(), unbroken.step());
        }
        assert_eq!(restored.snapshot(), unbroken.snapshot());
        assert_eq!(restored.best(), unbroken.best());
    }
}

#[test]
fn restore_refuses_a_snapshot_that_does_not_fit() {
    let s = settings(CgaConfig::default(), 16, 10);
    let engine = Engine::new(s.clone(), GuardLimits::default(), model(BodyPlan::Six), 1);
    let snapshot = engine.snapshot();
    let err = Engine::restore(
        snapshot.clone(),
        s.clone(),
        GuardLimits::default(),
        model(BodyPlan::Eight),
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "snapshot legs is 6, the settings or model have 8"
    );
    let bigger = settings(CgaConfig::default(), 17, 10);
    assert!(matches!(
        Engine::restore(
            snapshot.clone(),
            bigger,
            GuardLimits::default(),
            model(BodyPlan::Six)
        ),
        Err(CgaError::SnapshotMismatch {
            what: "population",
            ..
        })
    ));
    let mut broken = snapshot;
    broken.population[3].chromosome.inhibitors = 1 << 20;
    assert!(matches!(
        Engine::restore(broken, s, GuardLimits::default(), model(BodyPlan::Six)),
        Err(CgaError::SnapshotChromosome { index: 3, .. })
    ));
}

#[test]
fn the_best_gait_plays_exactly_as_it_was_scored() {
    for plan in BodyPlan::ALL {
        let m = model(plan);
        let s = settings(CgaConfig::improved(), 32, 60);
        let guard = GuardLimits::default();
        let mut engine = Engine::new(s, GuardLimits::default(), m.clone(), 3);
        for _ in 0..60 {
            let summary = engine.step();
            let best = engine.best();
            assert_eq!(summary.best_fitness, best.fitness);
            // The robot plays the primitive gait with no inhibitors of its own, through the guard.
            let played = evaluate_guarded(&m, Play::gait(&best.gait, 100), &guard);
            assert_eq!(played.fitness(), best.fitness, "{plan:?}");
            let record = Chromosome::from_record(plan, &best.record).unwrap();
            assert!(matches!(record, Chromosome::Fixed(_)));
        }
    }
}

#[test]
fn the_best_never_gets_worse_on_one_model() {
    let mut engine = Engine::new(
        settings(CgaConfig::default(), 32, 100),
        GuardLimits::default(),
        model(BodyPlan::Six),
        5,
    );
    let mut previous = engine.best().fitness;
    // The first step reports the initial population's best as new.
    assert!(engine.step().best_changed);
    for _ in 0..100 {
        let before = engine.best().fitness.max(previous);
        let summary = engine.step();
        assert!(summary.best_fitness >= before);
        assert_eq!(summary.best_changed, summary.best_fitness > before);
        previous = summary.best_fitness;
    }
}

#[test]
fn a_new_model_is_taken_up_by_each_policy() {
    let plan = BodyPlan::Six;
    let weak = Capabilities::defaults(plan)
        .patched(
            LegSelector::One(0),
            &LegPatch {
                max_back: Some(5.0),
                ..LegPatch::default()
            },
        )
        .unwrap();
    let weak = Model::paper(&weak).unwrap();
    let s = settings(CgaConfig::improved(), 32, 200);
    for policy in [
        AdaptationPolicy::Continue,
        AdaptationPolicy::RestartRandom,
        AdaptationPolicy::RandomImmigrants {
            fraction: config::Probability::try_from(0.25).unwrap(),
        },
    ] {
        let mut engine = Engine::new(s.clone(), GuardLimits::default(), model(plan), 11);
        for _ in 0..30 {
            engine.step();
        }
        let before = engine.snapshot();
        let cooled = engine.temperature();
        engine.replace_model(weak.clone(), policy).unwrap();
        // The population is scored on the new model: the best is the new model's.
        let best = engine.best();
        let gait = &best.gait;
        let on_new = evaluate_guarded(&weak, Play::gait(gait, 100), engine.guard());
        assert_eq!(on_new.fitness(), best.fitness, "{policy:?}");
        assert_eq!(engine.model().capabilities(), weak.capabilities());
        let after = engine.snapshot();
        match policy {
            AdaptationPolicy::Continue => {
                assert!(engine.temperature() > cooled);
                let same: Vec<_> = after.population.iter().map(|i| &i.chromosome).collect();
                let was: Vec<_> = before.population.iter().map(|i| &i.chromosome).collect();
                assert_eq!(same, was);
            }
            AdaptationPolicy::RestartRandom => {
                assert_eq!(engine.temperature(), s.temperature.initial);
            }
            AdaptationPolicy::RandomImmigrants { .. } => {
                let kept = after
                    .population
                    .iter()
                    .zip(&before.population)
                    .filter(|(a, b)| a.chromosome == b.chromosome)
                    .count();
                assert_eq!(kept, 32 - 8);
                assert!(engine.temperature() > cooled);
            }
        }
        assert!(
            engine.step().best_changed,
            "the first step reports the new best"
        );
    }
    let mut engine = Engine::new(s.clone(), GuardLimits::default(), model(plan), 11);
    assert!(
        engine
            .replace_model(model(BodyPlan::Eight), AdaptationPolicy::Continue)
            .is_err()
    );
    // A fraction outside [0, 1] cannot even be written down.
    assert!(config::Probability::try_from(1.5).is_err());
}

#[test]
fn variable_length_populations_evolve_within_their_bounds() {
    let config = CgaConfig {
        representation: Representation::Variable,
        ..CgaConfig::default()
    };
    let s = settings(config, 32, 50);
    let bounds = s.variable.clone();
    let mut engine = Engine::new(s, GuardLimits::default(), model(BodyPlan::Six), 9);
    for _ in 0..50 {
        engine.step();
    }
    for member in engine.snapshot().population {
        assert_eq!(
            member.chromosome.kind,
            crate::published::ChromosomeKind::Variable
        );
        assert!(member.chromosome.start.len() <= bounds.max_start);
        assert!((1..=bounds.max_iterative).contains(&member.chromosome.iterative.len()));
    }
    assert!(engine.best().fitness > 0.0);
}

#[test]
fn ablation_switches_reach_the_engine() {
    // Without coordinators and inhibitors the DFS has nothing to search and evaluates nothing.
    let config = CgaConfig {
        coordinators: false,
        inhibitors: false,
        ..CgaConfig::default()
    };
    let mut engine = Engine::new(
        settings(config, 16, 5),
        GuardLimits::default(),
        model(BodyPlan::Six),
        2,
    );
    let before = engine.snapshot();
    engine.step();
    for member in &engine.snapshot().population {
        let chromosome = Chromosome::from_record(BodyPlan::Six, &member.chromosome).unwrap();
        let expression = Expression {
            plan: BodyPlan::Six,
            coordinators: false,
            inhibitors: false,
        };
        // The control genes are ignored in conversion.
        if let Chromosome::Fixed(mut f) = chromosome.clone() {
            f.coordinators ^= 0xfff;
            assert_eq!(
                expression.express(&Chromosome::Fixed(f)),
                expression.express(&chromosome)
            );
        }
    }
    assert_ne!(before.population, engine.snapshot().population);
}

#[test]
fn a_stagnating_population_restarts_and_the_best_survives() {
    let mut config = CgaConfig::improved();
    config.stagnation.generations = 5;
    let s = settings(config, 16, 200);
    let mut engine = Engine::new(s.clone(), GuardLimits::default(), model(BodyPlan::Eight), 4);
    let mut restarts = 0;
    for _ in 0..200 {
        let best_before = engine.best().fitness;
        let population_before = engine.snapshot().population;
        let summary = engine.step();
        assert!(summary.best_fitness >= best_before, "the best is kept");
        if summary.restarted {
            restarts += 1;
            // A new attempt: a fresh population and the temperature schedule from the top.
            let population_after = engine.snapshot().population;
            let kept = population_after
                .iter()
                .filter(|m| population_before.contains(m))
                .count();
            assert!(kept <= 1, "{kept} individuals survived the restart");
            assert_eq!(engine.temperature(), s.temperature.initial);
        }
    }
    assert!(restarts > 0);
}

#[test]
fn the_improved_dfs_works_on_task_genes_of_the_elite() {
    // Only the DFS can change anything: no crossover, mutation or clean-up.
    let mut config = CgaConfig::improved();
    config.crossover.rate = config::Probability::ZERO;
    config.mutation.gene_replace = false;
    config.mutation.gene_mutate = false;
    config.mutation.leg_shift_rate = config::Probability::ZERO;
    config.gene_eval.enabled = false;
    config.stagnation.generations = 0;
    let s = settings(config, 8, 40);
    let mut engine = Engine::new(s, GuardLimits::default(), model(BodyPlan::Six), 6);
    let elite_genes = |e: &Engine| {
        let snapshot = e.snapshot();
        let best = snapshot
            .population
            .iter()
            .max_by_key(|m| m.fitness)
            .unwrap()
            .chromosome
            .clone();
        (best.start, best.iterative)
    };
    let before = (engine.best().fitness, elite_genes(&engine));
    for _ in 0..40 {
        engine.step();
    }
    let after = (engine.best().fitness, elite_genes(&engine));
    assert!(after.0 > before.0, "{} -> {}", before.0, after.0);
    assert_ne!(after.1, before.1, "task genes of the elite changed");
}

#[test]
fn a_stopped_generation_is_undone_and_the_run_goes_on_unchanged() {
    let s = settings(CgaConfig::improved(), 32, 60);
    let mut unbroken = Engine::new(s.clone(), GuardLimits::default(), model(BodyPlan::Six), 5);
    let mut stopped = Engine::new(s, GuardLimits::default(), model(BodyPlan::Six), 5);
    for _ in 0..5 {
        unbroken.step();
        stopped.step();
    }
    let before = stopped.snapshot();
    // Stop at every look at the signal in turn (inside the population's evaluation, the
    // gene-by-gene evaluation and the DFS), until a generation runs to its end.
    let mut looks = 0usize;
    let finished = loop {
        let seen = std::cell::Cell::new(0usize);
        let stop = || {
            seen.set(seen.get() + 1);
            seen.get() > looks
        };
        match stopped.step_unless(&stop) {
            Some(summary) => break summary,
            None => assert_eq!(stopped.snapshot(), before, "stopped at look {looks}"),
        }
        looks += 1;
    };
    assert!(looks > 10, "only {looks} looks in a generation");
    assert_eq!(finished, unbroken.step());
    for _ in 0..10 {
        assert_eq!(stopped.step(), unbroken.step());
    }
    assert_eq!(stopped.snapshot(), unbroken.snapshot());
}

#[test]
fn a_huge_dfs_is_stopped_within_a_slice() {
    let mut config = CgaConfig::improved();
    config.dfs.iterations = crate::cga::config::MAX_DFS_ITERATIONS;
    config.dfs.max_individuals = 16;
    config.dfs.min_individuals = 16;
    let mut engine = Engine::new(
        settings(config, 16, 10),
        GuardLimits::default(),
        model(BodyPlan::Six),
        3,
    );
    let looks = std::cell::Cell::new(0u32);
    let stop = || {
        looks.set(looks.get() + 1);
        looks.get() > 200
    };
    assert_eq!(engine.step_unless(&stop), None);
    // 200 looks at most 64 evaluations apart: far fewer than the 16 * 65536 flips asked for.
    assert!(engine.evaluations() < 200 * 64 + 16 * 2);
}

/// A witness gait taken into the population plays its moves over the evaluation, draws no
/// random number, and replaces the worst individual.
#[test]
fn an_adopted_gait_scores_as_itself_and_draws_no_random_number() {
    use crate::cga::engine::chromosome_playing;
    use crate::gait::Gait;
    use crate::model::optimum::{OptimumLimits, solve_exact, solve_horizon};
    // The paper's model: its optimum solves in a fraction of a second in a debug build, and
    // adoption does not depend on the model version.
    let caps = Capabilities::defaults(BodyPlan::Six);
    let model = Model::paper(&caps).unwrap();
    let limits = OptimumLimits::default();
    let long_run = solve_exact(&model, &limits).unwrap().unwrap().witness;
    let horizon = solve_horizon(&model, 100, &limits)
        .unwrap()
        .unwrap()
        .witness;
    for representation in [Representation::Fixed, Representation::Variable] {
        let mut config = CgaConfig::improved();
        config.representation = representation;
        let settings = config.check().unwrap();
        for gait in [&long_run, &horizon] {
            let Some(chromosome) = chromosome_playing(&settings, gait) else {
                // Only the 100-move witness may not fit (its start holds its first 100 moves).
                assert_eq!(gait, &horizon);
                continue;
            };
            let guard = GuardLimits::default();
            let expression = Expression {
                plan: BodyPlan::Six,
                coordinators: settings.coordinators,
                inhibitors: settings.inhibitors,
            };
            let played = expression
                .primitive_gait(&model, &chromosome, &guard)
                .unwrap();
            let moves = |g: &Gait| model.evaluate_sections(g.start(), g.iterative(), 100, 0);
            assert_eq!(moves(&played), moves(gait), "{representation:?}");
        }
        let mut engine = Engine::new(settings, GuardLimits::default(), model.clone(), 5);
        let before = engine.snapshot();
        assert!(engine.adopt(&long_run));
        let after = engine.snapshot();
        assert_eq!(after.rng, before.rng);
        // The witness as the engine scores it: its own 100-move evaluation (9.5).
        let witness_fitness = model
            .evaluate_sections(long_run.start(), long_run.iterative(), 100, 0)
            .fitness();
        assert_eq!(engine.best().fitness, witness_fitness);
        let changed = before
            .population
            .iter()
            .zip(&after.population)
            .filter(|(a, b)| a != b)
            .count();
        assert_eq!(changed, 1);
    }
}

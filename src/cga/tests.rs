//! Engine-level tests: determinism, snapshot and restore, model changes, convergence.

use super::*;
use crate::body::BodyPlan;
use crate::capabilities::Capabilities;
use crate::model::Model;

fn model(plan: BodyPlan) -> Model {
    Model::new(&Capabilities::defaults(plan)).unwrap()
}

fn settings(population: usize, generations: u64) -> CgaSettings {
    CgaConfig {
        population,
        generations,
        ..CgaConfig::default()
    }
    .validate()
    .unwrap()
}

#[test]
fn two_runs_with_one_seed_are_identical() {
    let run = || {
        let mut engine = Engine::new(settings(32, 60), model(BodyPlan::Eight), 42);
        let summaries: Vec<GenerationSummary> = (0..60).map(|_| engine.step()).collect();
        (summaries, engine.snapshot())
    };
    assert_eq!(run(), run());
}

//! Anytime learning around the CGA engine, sans IO: which gait is active, when the best
//! individual replaces it, and what a new model version does. Time comes in as an argument; the
//! daemon's learner thread is a thin loop around this.

use crate::anytime::Certificate;
use crate::cga::fitness::{Play, evaluate_guarded};
use crate::cga::{AdaptationPolicy, CgaError, Engine, EngineSnapshot, GenerationSummary};
use crate::gait::Gait;
use crate::model::Model;
use crate::published::{ChromosomeKind, ChromosomeRecord, GaitSource, GeneRecord, PublishedGait};

/// What became of a certificate or an interim gait offered to the learner.
#[derive(Clone, Debug, PartialEq)]
pub struct Offered {
    /// It was for an older model version and was dropped.
    pub stale: bool,
    /// Gaits that joined the population.
    pub adopted: usize,
    /// The gait published because the offer beats the active gait.
    pub publication: Option<PublishedGait>,
}

impl Offered {
    const STALE: Offered = Offered {
        stale: true,
        adopted: 0,
        publication: None,
    };
}

/// The learner: the engine, the model version it learns on, and the gait the robot walks.
#[derive(Debug)]
pub struct Learner {
    engine: Engine,
    model_version: u64,
    active: Option<PublishedGait>,
    /// The active gait's fitness judged on the current model (it was published with the fitness
    /// on the model of its day).
    active_fitness: f64,
    publish_margin: f64,
    policy: AdaptationPolicy,
    /// The solver's certificate of the current model version, once it has arrived.
    certificate: Option<Certificate>,
    /// The active gait's total score over the evaluation on the current model, in ticks.
    active_ticks: Option<i64>,
}

impl Learner {
    pub fn new(
        engine: Engine,
        model_version: u64,
        active: Option<PublishedGait>,
        publish_margin: f64,
        policy: AdaptationPolicy,
    ) -> Learner {
        let mut learner = Learner {
            engine,
            model_version,
            active,
            active_fitness: f64::NEG_INFINITY,
            publish_margin,
            policy,
            certificate: None,
            active_ticks: None,
        };
        learner.rejudge_active();
        // A restored gait judged on an older model (the journal held newer capabilities than the
        // checkpoint) is re-stamped, so everything published is of one model version.
        if learner
            .active
            .as_ref()
            .is_some_and(|active| active.model_version != model_version)
        {
            learner.restamp_active(None);
        }
        learner
    }

    /// Stamps the active gait with the current model version and its fitness on that model.
    fn restamp_active(&mut self, now_unix_ns: Option<u64>) -> Option<PublishedGait> {
        let fitness = self.active_fitness;
        let version = self.model_version;
        let active = self.active.as_mut()?;
        active.model_version = version;
        if fitness.is_finite() {
            active.fitness = fitness;
        }
        if let Some(now) = now_unix_ns {
            active.published_unix_ns = now;
        }
        Some(active.clone())
    }

    /// The active gait's fitness and ticks on the current model, as the guard plays it.
    fn rejudge_active(&mut self) {
        let evaluation = self.active.as_ref().map(|active| self.judge(&active.gait));
        self.active_fitness = evaluation.map_or(f64::NEG_INFINITY, |e| e.fitness());
        self.active_ticks = evaluation.map(|e| e.total_ticks);
    }

    fn judge(&self, gait: &Gait) -> crate::model::Evaluation {
        evaluate_guarded(
            self.engine.model(),
            Play::gait(gait, self.engine.settings().moves),
            self.engine.guard(),
        )
    }

    /// The solver's certificate of the current model, if it has arrived.
    pub fn certificate(&self) -> Option<&Certificate> {
        self.certificate.as_ref()
    }

    /// The active gait scores the most any gait can over the evaluation: the exact optimum, or
    /// an upper bound it reaches (model version 3's gaits reach the per-move bound where the solver
    /// has no exact answer). The CGA cannot do better on this model.
    pub fn certified_optimal(&self) -> bool {
        let ceiling = self
            .certificate
            .as_ref()
            .map(Certificate::horizon_ceiling_ticks);
        matches!((ceiling, self.active_ticks), (Some(best), Some(active)) if active >= best)
    }

    /// A gait judged `evaluation` on the current model replaces the active gait when it beats it
    /// by more than `margin`, or by any amount when it scores the certificate's ceiling: the
    /// margin is there against churn between near-equal gaits, and nothing can follow a gait
    /// at the ceiling. Without that second clause a CGA gait at the optimum but within the
    /// margin of the active gait was never published, and the daemon never certified.
    fn replaces_active(&self, evaluation: &crate::model::Evaluation, margin: f64) -> bool {
        let fitness = evaluation.fitness();
        let at_ceiling = self.certificate.as_ref().is_some_and(|certificate| {
            evaluation.total_ticks >= certificate.horizon_ceiling_ticks()
        });
        fitness > self.active_fitness + margin || (fitness > self.active_fitness && at_ceiling)
    }

    /// [`Learner::replaces_active`] for the engine's best individual. The engine may hold a best
    /// just above the active gait for as long as it runs, so the best is judged again (a clone
    /// and an evaluation) only when its fitness could be the ceiling's: the conversion from
    /// ticks to fitness is monotone, so a fitness below the ceiling's is below it in ticks too.
    fn best_replaces_active(&self, margin: f64) -> bool {
        let fitness = self.engine.best_fitness();
        if fitness > self.active_fitness + margin {
            return true;
        }
        let Some(certificate) = &self.certificate else {
            return false;
        };
        fitness > self.active_fitness
            && fitness >= certificate.horizon_fitness()
            && self.replaces_active(&self.judge(&self.engine.best().gait), margin)
    }

    /// Takes the solver's certificate of model version `version`, between two generations. A
    /// certificate of an older version is dropped. Its witness gaits join the population
    /// (`Engine::adopt`: in place of the worst individuals, no random number drawn), and the
    /// 100-move witness is published, marked as the solver's, if it beats the active gait (by any
    /// amount: the margin is there against churn between near-equal CGA gaits, and nothing can
    /// beat a certified optimum). Deterministic: the same state and certificate give the same
    /// population and publication.
    pub fn offer(&mut self, certificate: Certificate, version: u64, now_unix_ns: u64) -> Offered {
        if version != self.model_version {
            return Offered::STALE;
        }
        let witnesses: Vec<Gait> = certificate.witnesses().into_iter().cloned().collect();
        let exact = certificate.exact();
        self.certificate = Some(certificate);
        self.take_gaits(&witnesses, exact, 0.0, now_unix_ns)
    }

    /// Takes an interim gait of the solver for model version `version` (docs/anytime.md,
    /// "Interim gaits"), between two generations, as a certificate's witness is taken: it joins
    /// the population when it fits, and it is published, marked as the solver's, when it beats
    /// the active gait by more than the publish margin (it is not certified: the margin keeps a
    /// run of slightly better interim gaits from being published one after the other).
    /// Deterministic as [`Learner::offer`].
    pub fn offer_interim(&mut self, gait: Gait, version: u64, now_unix_ns: u64) -> Offered {
        if version != self.model_version {
            return Offered::STALE;
        }
        self.take_gaits(
            std::slice::from_ref(&gait),
            true,
            self.publish_margin,
            now_unix_ns,
        )
    }

    /// `gaits` join the population; the first, when it could not join and `publish_unadopted`,
    /// is published itself if it beats both the active gait by more than `margin` and the
    /// engine's best (which may hold another of `gaits`); otherwise the engine's best is
    /// published if the gaits raised it above the active gait by more than `margin`.
    fn take_gaits(
        &mut self,
        gaits: &[Gait],
        publish_unadopted: bool,
        margin: f64,
        now_unix_ns: u64,
    ) -> Offered {
        let before = self.engine.best_fitness();
        let mut adopted = 0;
        let mut unadopted = None;
        for (index, gait) in gaits.iter().enumerate() {
            if self.engine.adopt(gait) {
                adopted += 1;
            } else if index == 0 && publish_unadopted {
                unadopted = Some(gait.clone());
            }
        }
        let best = self.engine.best_fitness();
        let direct = unadopted.and_then(|gait| {
            let evaluation = self.judge(&gait);
            (self.replaces_active(&evaluation, margin) && evaluation.fitness() > best)
                .then_some((gait, evaluation))
        });
        let publication = match direct {
            Some((gait, evaluation)) => {
                let record = |list: &[crate::activation::Activation]| {
                    list.iter()
                        .map(|&activation| GeneRecord {
                            activation,
                            repetitions: 1,
                        })
                        .collect()
                };
                let published = PublishedGait {
                    model_version: self.model_version,
                    generation: self.engine.generation(),
                    fitness: evaluation.fitness(),
                    chromosome: ChromosomeRecord {
                        kind: ChromosomeKind::Variable,
                        coordinators: 0,
                        inhibitors: 0,
                        start: record(gait.start()),
                        iterative: record(gait.iterative()),
                    },
                    gait,
                    published_unix_ns: now_unix_ns,
                    source: GaitSource::Solver,
                };
                self.active_fitness = published.fitness;
                self.active_ticks = Some(evaluation.total_ticks);
                self.active = Some(published.clone());
                Some(published)
            }
            // The engine's best may have been held back by the margin before the offer (the CGA
            // found it first): a certificate can make it replace the active gait all the same.
            None if self.best_replaces_active(margin) => {
                let source = if best > before {
                    GaitSource::Solver
                } else {
                    GaitSource::Cga
                };
                Some(self.publish_best(now_unix_ns, source))
            }
            None => None,
        };
        Offered {
            stale: false,
            adopted,
            publication,
        }
    }

    pub fn engine(&self) -> &Engine {
        &self.engine
    }

    pub fn model_version(&self) -> u64 {
        self.model_version
    }

    pub fn active(&self) -> Option<&PublishedGait> {
        self.active.as_ref()
    }

    /// The active gait's fitness on the current model.
    pub fn active_fitness(&self) -> f64 {
        self.active_fitness
    }

    pub fn snapshot(&self) -> EngineSnapshot {
        self.engine.snapshot()
    }

    /// Makes the engine's best individual the active gait.
    fn publish_best(&mut self, now_unix_ns: u64, source: GaitSource) -> PublishedGait {
        let best = self.engine.best();
        let published = PublishedGait {
            model_version: self.model_version,
            generation: best.generation,
            fitness: best.fitness,
            gait: best.gait,
            chromosome: best.record,
            published_unix_ns: now_unix_ns,
            source,
        };
        self.active = Some(published.clone());
        self.rejudge_active();
        published
    }

    /// Publishes the best at once if there is no active gait yet (a fresh start).
    pub fn publish_if_none(&mut self, now_unix_ns: u64) -> Option<PublishedGait> {
        self.active
            .is_none()
            .then(|| self.publish_best(now_unix_ns, GaitSource::Cga))
    }

    /// One generation; returns the gait to publish when the best beats the active gait by more
    /// than the margin.
    pub fn step(&mut self, now_unix_ns: u64) -> (GenerationSummary, Option<PublishedGait>) {
        self.step_unless(now_unix_ns, &|| false)
            .expect("never stopped")
    }

    /// `step`, unless `stop` turns true during the generation (`Engine::step_unless`): then the
    /// generation is undone and `None` returned, so a stop is honoured whatever the CGA's sizes.
    pub fn step_unless(
        &mut self,
        now_unix_ns: u64,
        stop: &dyn Fn() -> bool,
    ) -> Option<(GenerationSummary, Option<PublishedGait>)> {
        let summary = self.engine.step_unless(stop)?;
        let beats_active = self.best_replaces_active(self.publish_margin);
        let publication = (self.active.is_none() || beats_active)
            .then(|| self.publish_best(now_unix_ns, GaitSource::Cga));
        Some((summary, publication))
    }

    /// A new model version: the population is re-evaluated on it (per the adaptation policy) and,
    /// when the new best beats the active gait judged on the new model, it is published at once,
    /// without the margin, because the robot is walking a gait the model now says is worse.
    /// Otherwise the active gait is re-published stamped with the new version and its re-judged
    /// fitness, so every model change is visible to clients (issue 8 §3). `None` only when there
    /// is no active gait and the engine has no best yet, which cannot happen after a first step.
    pub fn change_model(
        &mut self,
        model: Model,
        version: u64,
        now_unix_ns: u64,
    ) -> Result<Option<PublishedGait>, CgaError> {
        self.engine.replace_model(model, self.policy)?;
        self.model_version = version;
        self.certificate = None;
        self.rejudge_active();
        let best = self.engine.best().fitness;
        if self.active.is_none() || best > self.active_fitness {
            return Ok(Some(self.publish_best(now_unix_ns, GaitSource::Cga)));
        }
        Ok(self.restamp_active(Some(now_unix_ns)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anytime::certify;
    use crate::body::BodyPlan;
    use crate::capabilities::{Capabilities, LegCapabilities, LegPatch, LegSelector};
    use crate::cga::CgaSettings;
    use crate::guard::GuardLimits;
    use crate::model::MOVES_PER_EVALUATION;
    use crate::model::optimum::OptimumLimits;

    // The paper's model: a debug build certifies it in a fraction of a second (version 2's
    // six-legged defaults take about 15 s there), and taking a certificate does not depend on the
    // model version.
    fn healthy() -> Model {
        Model::paper(&Capabilities::defaults(BodyPlan::Six)).unwrap()
    }

    /// Model version 3 at the six-legged defaults: the solver only bounds it (10 u per move).
    fn version_3() -> Model {
        use crate::model::{ModelVersion, StabilityReading, Weights};
        Model::with_weights(
            &Capabilities::defaults(BodyPlan::Six),
            Weights::of(ModelVersion::V3, BodyPlan::Six, StabilityReading::Standard),
        )
        .unwrap()
    }

    fn damaged() -> Model {
        let caps = Capabilities::defaults(BodyPlan::Six)
            .patched(
                LegSelector::One(0),
                &LegPatch::from_full(&LegCapabilities::disabled()),
            )
            .unwrap();
        Model::paper(&caps).unwrap()
    }

    fn certificate(model: &Model) -> Certificate {
        certify(
            model,
            MOVES_PER_EVALUATION,
            &OptimumLimits::default(),
            &|| false,
            None,
        )
        .unwrap()
    }

    fn learner(seed: u64) -> Learner {
        learner_on(healthy(), seed, 0.01)
    }

    /// A learner on `model` with no active gait yet.
    fn learner_on(model: Model, seed: u64, publish_margin: f64) -> Learner {
        let engine = Engine::new(CgaSettings::improved(), GuardLimits::default(), model, seed);
        Learner::new(engine, 1, None, publish_margin, AdaptationPolicy::Continue)
    }

    #[test]
    fn the_witness_is_published_as_the_solvers_and_nothing_beats_it() {
        let mut learner = learner(3);
        learner.publish_if_none(0);
        for _ in 0..20 {
            learner.step(0);
        }
        assert!(!learner.certified_optimal(), "no certificate yet");
        let certificate = certificate(&healthy());
        let optimum = certificate.horizon_fitness();
        let offered = learner.offer(certificate, 1, 7);
        assert!(!offered.stale);
        let published = offered
            .publication
            .expect("the 9.515 witness beats the CGA");
        assert_eq!(published.source, GaitSource::Solver);
        assert_eq!(published.fitness, optimum);
        assert!(learner.certified_optimal());
        for _ in 0..200 {
            assert_eq!(learner.step(0).1, None, "nothing beats a certified optimum");
        }
        // A new model version forgets the certificate.
        learner.change_model(damaged(), 2, 8).unwrap();
        assert!(!learner.certified_optimal());
        assert!(learner.certificate().is_none());
    }

    /// Where the solver only bounds the optimum (model version 3), a gait that reaches the bound
    /// is as optimal as an exact optimum's witness: the learner may idle.
    #[test]
    fn a_gait_that_reaches_the_bound_is_certified_too() {
        let v3 = version_3();
        let mut learner = learner(6);
        learner.publish_if_none(0);
        learner.change_model(v3.clone(), 2, 1).unwrap();
        let certificate = certificate(&v3);
        assert!(!certificate.exact());
        assert_eq!(certificate.horizon_fitness(), 10.0);
        learner.offer(certificate, 2, 2);
        assert!(
            learner.active_fitness() < 10.0,
            "the healthy paper gait is below the bound on version 3"
        );
        assert!(!learner.certified_optimal());
        // Two feet on a diagonal through the centre of gravity carry the body in every tenth
        // (docs/model.md section 14): 10 u per move, the bound.
        let at_bound = Gait::parse(
            "010010101001\n-1\n011000000001\n101001010110\n000111110100\n011110001001\n",
        )
        .unwrap();
        let offered = learner.offer_interim(at_bound, 2, 3);
        assert_eq!(offered.publication.map(|p| p.fitness), Some(10.0));
        assert!(learner.certified_optimal());
    }

    /// Regression (tests/daemon.rs, once its debug build ran faster): the CGA found the damaged
    /// model's optimum before the solver did, but within the publish margin of the active gait,
    /// so it was held back; the certificate's witness raised nothing, and nothing was published.
    /// The daemon then never reported the gait certified.
    #[test]
    fn a_cga_gait_at_the_certified_optimum_replaces_the_active_gait_within_the_margin() {
        let model = damaged();
        // A margin wider than any improvement: only reaching the ceiling can publish.
        let mut learner = learner_on(model.clone(), 7, 100.0);
        learner.publish_if_none(0);
        let certificate = certificate(&model);
        let optimum = certificate.horizon_fitness();
        let mut generations = 0;
        while learner.engine().best_fitness() < optimum {
            assert_eq!(
                learner.step(0).1,
                None,
                "the margin holds improvements back"
            );
            generations += 1;
            assert!(generations < 5_000, "the CGA reaches the damaged optimum");
        }
        assert!(learner.active_fitness() < optimum);
        assert!(!learner.certified_optimal());
        let published = learner
            .offer(certificate, 1, 9)
            .publication
            .expect("the CGA's gait at the optimum is published");
        assert_eq!(published.source, GaitSource::Cga);
        assert_eq!(published.fitness, optimum);
        assert!(learner.certified_optimal());
    }

    /// The same on the learner's own step: with a bound as the certificate (model version 3, no
    /// witness to publish), the CGA's first gait at the bound replaces the active gait although
    /// it beats it by less than the margin.
    #[test]
    fn a_cga_gait_at_the_bound_is_published_by_the_step_within_the_margin() {
        let v3 = version_3();
        let mut learner = learner_on(v3.clone(), 8, 100.0);
        learner.publish_if_none(0);
        let certificate = certificate(&v3);
        let bound = certificate.horizon_fitness();
        assert_eq!(
            learner.offer(certificate, 1, 1).publication,
            None,
            "a bound has no witness"
        );
        let mut generations = 0;
        let published = loop {
            if let Some(published) = learner.step(0).1 {
                break published;
            }
            generations += 1;
            assert!(
                generations < 5_000,
                "the CGA reaches the bound on version 3"
            );
        };
        assert_eq!(
            published.fitness, bound,
            "only a gait at the bound passes the margin"
        );
        assert_eq!(published.source, GaitSource::Cga);
        assert!(learner.certified_optimal());
    }

    #[test]
    fn a_certificate_of_another_version_changes_nothing() {
        let mut learner = learner(4);
        learner.publish_if_none(0);
        learner.change_model(damaged(), 2, 1).unwrap();
        let before = learner.snapshot();
        let offered = learner.offer(certificate(&healthy()), 1, 2);
        assert!(offered.stale);
        assert_eq!(offered.publication, None);
        assert_eq!(learner.snapshot(), before);
        assert!(learner.certificate().is_none());
    }

    /// The solver's best interim gait of `model`.
    fn best_interim(model: &Model) -> Gait {
        let mut best = None;
        crate::model::optimum::solve_horizon_unless(
            model,
            MOVES_PER_EVALUATION,
            &OptimumLimits::default(),
            &|| false,
            Some(&mut |progress| {
                if let crate::model::optimum::Progress::Interim(interim) = progress {
                    best = Some(interim.gait)
                }
            }),
        )
        .unwrap()
        .unwrap();
        best.expect("the solve offers interim gaits")
    }

    #[test]
    fn an_interim_gait_is_published_by_the_margin_and_dropped_for_another_version() {
        let mut learner = learner(5);
        learner.publish_if_none(0);
        learner.change_model(damaged(), 2, 1).unwrap();
        let interim = best_interim(&damaged());

        let before = learner.snapshot();
        let stale = learner.offer_interim(interim.clone(), 1, 2);
        assert!(stale.stale);
        assert_eq!(stale.publication, None);
        assert_eq!(
            learner.snapshot(),
            before,
            "a stale interim changes nothing"
        );

        let active = learner.active_fitness();
        let offered = learner.offer_interim(interim.clone(), 2, 3);
        assert!(!offered.stale);
        let published = offered
            .publication
            .expect("the interim gait beats the CGA's first gait on the damaged model");
        assert_eq!(published.source, GaitSource::Solver);
        assert!(
            published.fitness > active + 0.01,
            "{} vs {active}",
            published.fitness
        );
        assert_eq!(learner.active_fitness(), published.fitness);
        assert!(
            !learner.certified_optimal(),
            "an interim gait is not certified"
        );
        // The same gait again is no better than the active gait by the margin.
        assert_eq!(learner.offer_interim(interim, 2, 4).publication, None);
    }

    /// Determinism: the same seed and the same inputs (model changes, interim gaits and
    /// certificates) taken at the same generations give the same publications, bit for bit.
    #[test]
    fn the_same_inputs_at_the_same_generations_give_the_same_publications() {
        let run = || {
            let mut learner = learner(11);
            let mut published = Vec::new();
            published.extend(learner.publish_if_none(0));
            for generation in 0..120u64 {
                if generation == 30 {
                    published.extend(learner.change_model(damaged(), 2, 0).unwrap());
                }
                if generation == 38 {
                    let offered = learner.offer_interim(best_interim(&damaged()), 2, 0);
                    published.extend(offered.publication);
                }
                if generation == 45 {
                    let offered = learner.offer(certificate(&damaged()), 2, 0);
                    published.extend(offered.publication);
                }
                published.extend(learner.step(0).1);
            }
            (published, learner.snapshot())
        };
        let (first, first_snapshot) = run();
        let (second, second_snapshot) = run();
        assert!(first.iter().any(|g| g.source == GaitSource::Solver));
        assert_eq!(first, second);
        assert_eq!(first_snapshot, second_snapshot);
    }
}

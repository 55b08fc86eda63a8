//! Anytime learning around the CGA engine, sans IO: which gait is active, when the best
//! individual replaces it, and what a new model version does. Time comes in as an argument; the
//! daemon's learner thread is a thin loop around this.

use crate::cga::fitness::{Play, evaluate_guarded};
use crate::cga::{AdaptationPolicy, CgaError, Engine, EngineSnapshot, GenerationSummary};
use crate::model::Model;
use crate::published::PublishedGait;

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
        };
        learner.active_fitness = learner.judge_active();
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

    fn judge_active(&self) -> f64 {
        match &self.active {
            None => f64::NEG_INFINITY,
            Some(active) => {
                let settings = self.engine.settings();
                let gait = &active.gait;
                evaluate_guarded(
                    self.engine.model(),
                    Play::gait(gait, settings.moves),
                    self.engine.guard(),
                )
                .fitness()
            }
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
    fn publish_best(&mut self, now_unix_ns: u64) -> PublishedGait {
        let best = self.engine.best();
        let published = PublishedGait {
            model_version: self.model_version,
            generation: best.generation,
            fitness: best.fitness,
            gait: best.gait,
            chromosome: best.record,
            published_unix_ns: now_unix_ns,
        };
        self.active_fitness = published.fitness;
        self.active = Some(published.clone());
        published
    }

    /// Publishes the best at once if there is no active gait yet (a fresh start).
    pub fn publish_if_none(&mut self, now_unix_ns: u64) -> Option<PublishedGait> {
        self.active
            .is_none()
            .then(|| self.publish_best(now_unix_ns))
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
        let beats_active = summary.best_fitness > self.active_fitness + self.publish_margin;
        let publication =
            (self.active.is_none() || beats_active).then(|| self.publish_best(now_unix_ns));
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
        self.active_fitness = self.judge_active();
        let best = self.engine.best().fitness;
        if self.active.is_none() || best > self.active_fitness {
            return Ok(Some(self.publish_best(now_unix_ns)));
        }
        Ok(self.restamp_active(Some(now_unix_ns)))
    }
}

//! The CGA engine: a population on a model, advanced one generation per `step()`. Sans-IO: the
//! caller owns the thread and the clock; randomness is the engine's own `Pcg64`, seeded once and
//! saved in snapshots, so a run is bit-identical whatever drives it and across a restart.

use super::CgaError;
use super::chromosome::{Chromosome, FixedChromosome, Gene, VariableChromosome};
use super::config::{CgaSettings, DiversityOrder, Probability, Representation};
use super::convert::Expression;
use super::fitness::Evaluator;
use super::operators::{
    MutationRates, Roulette, Temperature, adjacent_equal, fixed_crossover, gene_by_gene,
    mutate_fixed, mutate_variable, variable_crossover, variable_gene_by_gene,
};
use super::special::{
    CleanupThresholds, DfsTargets, clean_up_fixed, clean_up_variable, control_dfs,
};
use crate::activation::Activation;
use crate::body::BodyPlan;
use crate::gait::Gait;
use crate::guard::GuardLimits;
use crate::model::{Model, TICKS_PER_UNIT};
use crate::published::ChromosomeRecord;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// Version of the `EngineSnapshot` layout.
pub const SNAPSHOT_FORMAT: u32 = 1;

/// One member of the population with its cached fitness (total ticks over the evaluation), `None`
/// when it changed since it was last evaluated.
#[derive(Clone, Debug, PartialEq)]
struct Individual {
    chromosome: Chromosome,
    fitness: Option<i64>,
    /// Whether its primitive gait fits a controller (`gait::MAX_SECTION_LEN`); checked only for
    /// candidates for the best, `None` until then.
    playable: Option<bool>,
}

impl Individual {
    fn new(chromosome: Chromosome) -> Individual {
        Individual {
            chromosome,
            fitness: None,
            playable: None,
        }
    }

    fn changed(&mut self) {
        self.fitness = None;
        self.playable = None;
    }

    fn fitness(&self) -> i64 {
        self.fitness.expect("the population is evaluated")
    }
}

/// What the daemon does with its population when the model changes.
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "policy", rename_all = "snake_case")]
pub enum AdaptationPolicy {
    /// Keep the population; re-evaluate it on the new model and raise the temperature.
    Continue,
    /// Start again from a random population, with the temperature schedule restarted.
    RestartRandom,
    /// Re-evaluate, then replace this fraction of the population (the worst, never the best) by
    /// random individuals, and raise the temperature.
    RandomImmigrants { fraction: Probability },
}

/// The report of one generation.
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerationSummary {
    /// Generations completed (1 after the first `step`).
    pub generation: u64,
    /// Best fitness found on the current model so far (u per move).
    pub best_fitness: f64,
    pub mean_fitness: f64,
    /// The temperature this generation's mutations used.
    pub temperature: f64,
    /// The best individual changed in this generation (or the model did).
    pub best_changed: bool,
    /// Fitness evaluations this generation took (unchanged individuals are not re-evaluated).
    pub evaluations: u64,
    /// The population stagnated and was restarted (or received immigrants) after this generation.
    pub restarted: bool,
}

/// The best individual found on the current model.
#[derive(Clone, Debug, PartialEq)]
pub struct BestGait {
    /// The primitive form the robot plays (neighbour inhibitors baked in).
    pub gait: Gait,
    pub record: ChromosomeRecord,
    /// u per move.
    pub fitness: f64,
    /// Generation it was found in (0 = the initial population or the model change).
    pub generation: u64,
}

/// DFS iterations between two looks at the caller's stop signal.
const DFS_SLICE: u32 = 64;

/// What a generation changes besides the population, kept so a stopped generation can be undone.
struct Rollback {
    rng: Pcg64,
    best: Best,
    evaluations: u64,
    attempt_best: i64,
    improved_at: u64,
    generation: u64,
    temperature: Temperature,
}

#[derive(Clone, Debug, PartialEq)]
struct Best {
    chromosome: Chromosome,
    fitness: i64,
    generation: u64,
    gait: Gait,
}

/// A population member in a snapshot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IndividualSnapshot {
    pub chromosome: ChromosomeRecord,
    /// Fitness in ticks when the snapshot was taken (informational: `restore` re-evaluates).
    pub fitness: i64,
}

/// Everything needed to continue a run exactly (serde; docs/cga.md gives the JSON form).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EngineSnapshot {
    pub format: u32,
    pub legs: BodyPlan,
    pub representation: Representation,
    pub generation: u64,
    pub rng: Pcg64,
    pub temperature: Temperature,
    pub population: Vec<IndividualSnapshot>,
    pub best: IndividualSnapshot,
    pub best_generation: u64,
    pub best_changed_pending: bool,
    pub evaluations: u64,
    pub attempt_best: i64,
    pub improved_at: u64,
}

/// The cyclic genetic algorithm on one model.
#[derive(Clone, Debug)]
pub struct Engine {
    settings: CgaSettings,
    /// The guard fitness is computed under: the daemon passes the streamer's, so a gait scores as
    /// the robot will play it.
    guard: GuardLimits,
    model: Model,
    evaluator: Evaluator,
    thresholds: CleanupThresholds,
    rng: Pcg64,
    population: Vec<Individual>,
    generation: u64,
    temperature: Temperature,
    best: Best,
    best_changed_pending: bool,
    evaluations: u64,
    /// Best fitness of the population since the last restart or model change, and when it last
    /// improved (the stagnation clock).
    attempt_best: i64,
    improved_at: u64,
}

fn expression(settings: &CgaSettings, plan: BodyPlan) -> Expression {
    Expression {
        plan,
        coordinators: settings.coordinators,
        inhibitors: settings.inhibitors,
    }
}

/// Run-length genes of a list of activations (runs longer than 255 moves split).
fn runs(list: &[Activation]) -> Vec<Gene> {
    let mut genes: Vec<Gene> = Vec::new();
    for &activation in list {
        match genes.last_mut() {
            Some(last) if last.activation == activation && last.repetitions < u8::MAX => {
                last.repetitions += 1;
            }
            _ => genes.push(Gene::new(activation, 1)),
        }
    }
    genes
}

/// A chromosome of `settings`' representation, with no coordinators and no inhibitors, whose
/// primitive gait plays `gait`'s moves over the evaluation: the gait's own sections when they
/// fit the configured sizes, else the first `moves` moves played once as the sections (so the
/// evaluation is the same, the moves after it may differ); `None` when neither fits.
pub fn chromosome_playing(settings: &CgaSettings, gait: &Gait) -> Option<Chromosome> {
    let moves = settings.moves as usize;
    let played: Vec<Activation> = gait
        .start()
        .iter()
        .chain(gait.iterative().iter().cycle())
        .take(moves)
        .copied()
        .collect();
    match settings.representation {
        Representation::Fixed => {
            let pad = |mut genes: Vec<Gene>, len: usize| {
                genes.resize(len, Gene::new(Activation::RELAX_ALL, 0));
                genes
            };
            let (start, iterative) = (runs(gait.start()), runs(gait.iterative()));
            let (start, iterative) = if start.len() <= settings.start_genes
                && !iterative.is_empty()
                && iterative.len() <= settings.iterative_genes
            {
                (start, iterative)
            } else {
                let mut all = runs(&played);
                let split = settings.start_genes.min(all.len().saturating_sub(1));
                let iterative = all.split_off(split);
                if iterative.is_empty() || iterative.len() > settings.iterative_genes {
                    return None;
                }
                (all, iterative)
            };
            Some(Chromosome::Fixed(FixedChromosome {
                coordinators: 0,
                inhibitors: 0,
                start: pad(start, settings.start_genes).into_iter().collect(),
                iterative: pad(iterative, settings.iterative_genes)
                    .into_iter()
                    .collect(),
            }))
        }
        Representation::Variable => {
            let v = &settings.variable;
            let (start, iterative) =
                if gait.start().len() <= v.max_start && gait.iterative().len() <= v.max_iterative {
                    (gait.start().to_vec(), gait.iterative().to_vec())
                } else if played.len() <= v.max_iterative {
                    (Vec::new(), played)
                } else {
                    return None;
                };
            Some(Chromosome::Variable(VariableChromosome {
                start,
                iterative,
            }))
        }
    }
}

fn random_chromosome(settings: &CgaSettings, plan: BodyPlan, rng: &mut Pcg64) -> Chromosome {
    match settings.representation {
        Representation::Fixed => Chromosome::Fixed(FixedChromosome::random(
            plan,
            settings.start_genes,
            settings.iterative_genes,
            settings.initial_max_repetitions,
            rng,
        )),
        Representation::Variable => Chromosome::Variable(VariableChromosome::random(
            plan,
            settings.variable.initial_start_max,
            settings.variable.initial_iterative_max,
            rng,
        )),
    }
}

/// A chromosome whose gait always fits a controller: every gene relax-all once.
fn quiet_chromosome(settings: &CgaSettings) -> Chromosome {
    match settings.representation {
        Representation::Fixed => Chromosome::Fixed(FixedChromosome {
            coordinators: 0,
            inhibitors: 0,
            start: smallvec::smallvec![Gene::new(Activation::RELAX_ALL, 1); settings.start_genes],
            iterative: smallvec::smallvec![
                Gene::new(Activation::RELAX_ALL, 1);
                settings.iterative_genes
            ],
        }),
        Representation::Variable => Chromosome::Variable(VariableChromosome {
            start: vec![],
            iterative: vec![Activation::RELAX_ALL],
        }),
    }
}

impl Engine {
    /// A random population on `model`, evaluated: generation 0, with gaits scored as `guard`
    /// plays them. The body plan is the model's.
    pub fn new(settings: CgaSettings, guard: GuardLimits, model: Model, seed: u64) -> Engine {
        let mut rng = Pcg64::seed_from_u64(seed);
        let plan = model.plan();
        let population = (0..settings.population)
            .map(|_| Individual::new(random_chromosome(&settings, plan, &mut rng)))
            .collect();
        Engine::assemble(
            settings,
            guard,
            model,
            rng,
            population,
            0,
            Temperature::new(),
        )
    }

    fn assemble(
        settings: CgaSettings,
        guard: GuardLimits,
        model: Model,
        rng: Pcg64,
        population: Vec<Individual>,
        generation: u64,
        temperature: Temperature,
    ) -> Engine {
        let plan = model.plan();
        let evaluator = Evaluator::new(expression(&settings, plan), settings.moves, guard);
        let thresholds = CleanupThresholds::for_model(&settings.gene_eval, &model);
        let placeholder = Best {
            chromosome: quiet_chromosome(&settings),
            fitness: i64::MIN,
            generation,
            gait: Gait::new(plan, vec![], vec![Activation::RELAX_ALL]).expect("relax-all gait"),
        };
        let mut engine = Engine {
            settings,
            guard,
            model,
            evaluator,
            thresholds,
            rng,
            population,
            generation,
            temperature,
            best: placeholder,
            best_changed_pending: true,
            evaluations: 0,
            attempt_best: i64::MIN,
            improved_at: generation,
        };
        engine.evaluate_population();
        engine.reset_best();
        engine.attempt_best = engine.population_best();
        engine
    }

    pub fn settings(&self) -> &CgaSettings {
        &self.settings
    }

    pub fn guard(&self) -> &GuardLimits {
        &self.guard
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Generations completed.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// The temperature the next generation's mutations will use.
    pub fn temperature(&self) -> f64 {
        self.temperature.value(
            &self.settings.temperature,
            self.settings.generations,
            self.generation,
        )
    }

    /// Fitness evaluations so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// How many evaluations the evaluator's phenotype memory answered.
    pub fn cache_stats(&self) -> super::fitness::CacheStats {
        self.evaluator.cache_stats()
    }

    pub fn plan(&self) -> BodyPlan {
        self.model.plan()
    }

    fn expression(&self) -> Expression {
        *self.evaluator.expression()
    }

    fn to_units(&self, ticks: i64) -> f64 {
        ticks as f64 / (self.settings.moves as f64 * TICKS_PER_UNIT as f64)
    }

    /// Population fitnesses in u per move, in population order.
    pub fn fitnesses(&self) -> Vec<f64> {
        self.population
            .iter()
            .map(|i| self.to_units(i.fitness()))
            .collect()
    }

    /// The best individual's fitness in u per move, without copying its gait.
    pub fn best_fitness(&self) -> f64 {
        self.to_units(self.best.fitness)
    }

    pub fn best(&self) -> BestGait {
        BestGait {
            gait: self.best.gait.clone(),
            record: self.best.chromosome.record(),
            fitness: self.to_units(self.best.fitness),
            generation: self.best.generation,
        }
    }

    fn evaluate_population(&mut self) -> u64 {
        self.evaluate_population_unless(&|| false)
            .expect("never stopped")
    }

    /// Evaluates every unevaluated individual; `None` as soon as `stop` says so.
    fn evaluate_population_unless(&mut self, stop: &dyn Fn() -> bool) -> Option<u64> {
        let mut evaluations = 0;
        for individual in &mut self.population {
            if individual.fitness.is_none() {
                if stop() {
                    self.evaluations += evaluations;
                    return None;
                }
                let evaluation = self.evaluator.evaluate(&self.model, &individual.chromosome);
                individual.fitness = Some(evaluation.total_ticks);
                evaluations += 1;
            }
        }
        self.evaluations += evaluations;
        Some(evaluations)
    }

    /// Index of the fittest individual, the earliest on ties (the elite).
    fn elite_index(&self) -> usize {
        let mut best = 0;
        for (i, individual) in self.population.iter().enumerate() {
            if individual.fitness() > self.population[best].fitness() {
                best = i;
            }
        }
        best
    }

    /// The fittest individual better than `than` whose gait a controller can hold, if any. Building
    /// the gait is the check, so only such candidates are checked, best first.
    fn playable_better_than(&mut self, than: i64) -> Option<usize> {
        let mut candidates: Vec<usize> = (0..self.population.len())
            .filter(|&i| self.population[i].fitness() > than)
            .collect();
        candidates.sort_by_key(|&i| std::cmp::Reverse(self.population[i].fitness()));
        for index in candidates {
            let playable = match self.population[index].playable {
                Some(known) => known,
                None => {
                    let fits = self
                        .expression()
                        .primitive_gait(
                            &self.model,
                            &self.population[index].chromosome,
                            &self.guard,
                        )
                        .is_ok();
                    self.population[index].playable = Some(fits);
                    fits
                }
            };
            if playable {
                return Some(index);
            }
        }
        None
    }

    fn best_from(&self, index: usize) -> Best {
        let chromosome = self.population[index].chromosome.clone();
        let gait = self
            .expression()
            .primitive_gait(&self.model, &chromosome, &self.guard)
            .expect("the elite is playable");
        Best {
            chromosome,
            fitness: self.population[index].fitness(),
            generation: self.generation,
            gait,
        }
    }

    /// Makes the best the population's elite (after a new model), ensuring one exists: if no
    /// individual's gait fits a controller, the first becomes the always-playable quiet one.
    fn reset_best(&mut self) {
        let index = match self.playable_better_than(i64::MIN) {
            Some(index) => index,
            None => {
                self.population[0] = Individual::new(quiet_chromosome(&self.settings));
                self.evaluate_population();
                self.population[0].playable = Some(true);
                0
            }
        };
        self.best = self.best_from(index);
        self.best_changed_pending = true;
    }

    /// Takes the elite as the best if it is better than the best so far.
    fn update_best(&mut self) -> bool {
        match self.playable_better_than(self.best.fitness) {
            Some(index) => {
                self.best = self.best_from(index);
                true
            }
            None => false,
        }
    }

    fn crossover(&mut self, a: &mut Chromosome, b: &mut Chromosome) {
        let c = &self.settings.crossover;
        let plan = self.model.plan();
        let standard = c.start_single_point || c.circular;
        let gene_by_gene_now =
            c.gene_by_gene && (!standard || self.rng.random_bool(c.gene_by_gene_share.get()));
        match (a, b) {
            (Chromosome::Fixed(a), Chromosome::Fixed(b)) => {
                if gene_by_gene_now {
                    gene_by_gene(plan, a, b, &mut self.rng);
                } else {
                    fixed_crossover(a, b, c.start_single_point, c.circular, &mut self.rng);
                }
            }
            (Chromosome::Variable(a), Chromosome::Variable(b)) => {
                if gene_by_gene_now {
                    variable_gene_by_gene(plan, a, b, &mut self.rng);
                } else {
                    variable_crossover(
                        a,
                        b,
                        &self.settings.variable,
                        c.start_single_point,
                        c.circular,
                        &mut self.rng,
                    );
                }
            }
            _ => unreachable!("a population holds one representation"),
        }
    }

    fn mutate(&mut self, chromosome: &mut Chromosome, rates: MutationRates) -> bool {
        let plan = self.model.plan();
        match chromosome {
            Chromosome::Fixed(c) => mutate_fixed(
                plan,
                c,
                rates,
                self.settings.initial_max_repetitions,
                &mut self.rng,
            ),
            Chromosome::Variable(c) => mutate_variable(plan, c, rates, &mut self.rng),
        }
    }

    /// Selection, crossover and mutation: the next population, unevaluated where changed. Returns
    /// the population it replaced.
    fn breed(&mut self, rates: MutationRates) -> Vec<Individual> {
        let n = self.population.len();
        let fitness: Vec<i64> = self.population.iter().map(|i| i.fitness()).collect();
        let wheel = Roulette::new(&fitness, self.settings.selection);
        let mut next = Vec::with_capacity(n);
        if self.settings.elitism {
            next.push(self.population[self.elite_index()].clone());
        }
        while next.len() < n {
            let mut a = self.population[wheel.pick(&mut self.rng)].clone();
            let mut b = self.population[wheel.pick(&mut self.rng)].clone();
            // Crossing identical mates changes nothing; a change may also leave a chromosome as it
            // was, which only costs an evaluation the evaluator's memory answers.
            if self.rng.random_bool(self.settings.crossover.rate.get())
                && a.chromosome != b.chromosome
            {
                self.crossover(&mut a.chromosome, &mut b.chromosome);
                a.changed();
                b.changed();
            }
            if self.mutate(&mut a.chromosome, rates) {
                a.changed();
            }
            if self.mutate(&mut b.chromosome, rates) {
                b.changed();
            }
            next.push(a);
            if next.len() < n {
                next.push(b);
            }
        }
        std::mem::replace(&mut self.population, next)
    }

    /// Indices the special operators may pick: everyone but the elite copy.
    fn pick_for_special(&mut self, min: usize, max: usize) -> Vec<usize> {
        let first = usize::from(self.settings.elitism);
        let n = self.population.len();
        if first >= n {
            return vec![];
        }
        let count = self.rng.random_range(min..=max);
        (0..count)
            .map(|_| self.rng.random_range(first..n))
            .collect()
    }

    fn gene_by_gene_evaluation(&mut self, stop: &dyn Fn() -> bool) -> Option<u64> {
        let g = self.settings.gene_eval.clone();
        if !g.enabled {
            return Some(0);
        }
        let mut evaluations = 0;
        let plan = self.model.plan();
        for index in self.pick_for_special(g.min_individuals, g.max_individuals) {
            if stop() {
                return None;
            }
            let original = self.population[index].clone();
            let scores = self
                .evaluator
                .move_scores(&self.model, &original.chromosome);
            evaluations += 1;
            let mut chromosome = original.chromosome.clone();
            match &mut chromosome {
                Chromosome::Fixed(c) => {
                    clean_up_fixed(plan, c, &scores, self.thresholds, &g, &mut self.rng);
                }
                Chromosome::Variable(c) => {
                    clean_up_variable(
                        plan,
                        c,
                        &scores,
                        self.thresholds,
                        &g,
                        &self.settings.variable,
                        &mut self.rng,
                    );
                }
            }
            if chromosome == original.chromosome {
                continue;
            }
            let fitness = self
                .evaluator
                .evaluate(&self.model, &chromosome)
                .total_ticks;
            evaluations += 1;
            let keep = match g.acceptance {
                super::config::CleanupAcceptance::Always => true,
                super::config::CleanupAcceptance::IfNotWorse => fitness >= original.fitness(),
            };
            if keep {
                self.population[index] = Individual {
                    chromosome,
                    fitness: Some(fitness),
                    playable: None,
                };
            }
        }
        Some(evaluations)
    }

    fn dfs(&mut self, stop: &dyn Fn() -> bool) -> Option<u64> {
        let d = self.settings.dfs.clone();
        let targets = DfsTargets {
            coordinators: self.settings.coordinators,
            inhibitors: self.settings.inhibitors,
            task_genes: d.task_genes,
            repetition_step: self.settings.mutation.repetition_step,
            leg_shift: d.leg_shift,
        };
        if !d.enabled || !targets.any() || self.settings.representation != Representation::Fixed {
            return Some(0);
        }
        let mut evaluations = 0;
        let plan = self.model.plan();
        let mut picks = self.pick_for_special(d.min_individuals, d.max_individuals);
        if d.elite && self.settings.elitism && !picks.is_empty() {
            // The elite copy sits at index 0; the DFS never lowers its fitness.
            picks[0] = 0;
        }
        let bound = self.model.per_move_bound_ticks() * self.settings.moves as i64;
        for index in picks {
            let before = self.population[index].fitness();
            if before >= bound {
                // Nothing can score more; searching would only drift.
                continue;
            }
            let mut chromosome = self.population[index].chromosome.clone();
            // In slices, so that a stop is seen within one slice of evaluations; the search
            // carries only the chromosome and its fitness from one iteration to the next, so the
            // slices search exactly as one call would.
            let mut fitness = before;
            let mut left = d.iterations;
            while left > 0 {
                if stop() {
                    return None;
                }
                let slice = left.min(DFS_SLICE);
                let used;
                (fitness, used) = control_dfs(
                    plan,
                    &mut chromosome,
                    fitness,
                    targets,
                    slice,
                    d.accept_equal,
                    &mut self.evaluator,
                    &self.model,
                    &mut self.rng,
                );
                evaluations += used as u64;
                left -= slice;
            }
            if chromosome != self.population[index].chromosome {
                self.population[index] = Individual {
                    chromosome,
                    fitness: Some(fitness),
                    playable: None,
                };
            }
        }
        Some(evaluations)
    }

    fn population_best(&self) -> i64 {
        self.population
            .iter()
            .map(Individual::fitness)
            .max()
            .unwrap_or(i64::MIN)
    }

    /// A new attempt: a random population and a fresh temperature schedule. The best found so far
    /// stays the engine's best until the new population beats it.
    fn restart(&mut self) {
        self.restart_unless(&|| false).expect("never stopped");
    }

    fn restart_unless(&mut self, stop: &dyn Fn() -> bool) -> Option<()> {
        let plan = self.model.plan();
        for i in 0..self.population.len() {
            self.population[i] =
                Individual::new(random_chromosome(&self.settings, plan, &mut self.rng));
        }
        self.evaluate_population_unless(stop)?;
        self.temperature = Temperature {
            origin: self.generation,
            heat: 0.0,
        };
        Some(())
    }

    /// Replaces `fraction` of the population, the worst first and never the best, by random
    /// individuals (evaluated).
    fn immigrate(&mut self, fraction: f64) {
        self.immigrate_unless(fraction, &|| false)
            .expect("never stopped");
    }

    fn immigrate_unless(&mut self, fraction: f64, stop: &dyn Fn() -> bool) -> Option<()> {
        let plan = self.model.plan();
        let n = self.population.len();
        let immigrants = ((fraction * n as f64).round() as usize).min(n - 1);
        let mut order: Vec<usize> = (0..n).collect();
        // Worst first; the stable sort keeps the choice deterministic on ties.
        order.sort_by_key(|&i| self.population[i].fitness());
        for &i in order.iter().take(immigrants) {
            self.population[i] =
                Individual::new(random_chromosome(&self.settings, plan, &mut self.rng));
        }
        self.evaluate_population_unless(stop).map(|_| ())
    }

    /// One generation: selection with elitism, crossover, mutation at the current temperature,
    /// evaluation of changed individuals, the special operators, then the temperature update.
    pub fn step(&mut self) -> GenerationSummary {
        self.step_unless(&|| false).expect("never stopped")
    }

    /// `step`, unless `stop` turns true first: the operators that can run long (evaluation of the
    /// population, gene-by-gene evaluation, the DFS, a restart) ask it before each individual or
    /// slice of evaluations. A stopped generation is undone: the engine is as before the call and
    /// `None` is returned, so a checkpoint taken afterwards is one of a whole generation. `stop` is
    /// the caller's (an atomic flag, a deadline): the engine has no clock.
    pub fn step_unless(&mut self, stop: &dyn Fn() -> bool) -> Option<GenerationSummary> {
        let before = Rollback {
            rng: self.rng.clone(),
            best: self.best.clone(),
            evaluations: self.evaluations,
            attempt_best: self.attempt_best,
            improved_at: self.improved_at,
            generation: self.generation,
            temperature: self.temperature,
        };
        let evaluations_before = self.evaluations;
        let temperature = self.temperature();
        let rates = MutationRates::at(&self.settings.mutation, temperature);
        let previous = self.breed(rates);
        let bred = (|| {
            self.evaluate_population_unless(stop)?;
            let special = self.gene_by_gene_evaluation(stop)? + self.dfs(stop)?;
            self.evaluations += special;
            Some(())
        })();
        if bred.is_none() {
            self.undo(before, previous);
            return None;
        }
        self.generation += 1;
        let improved = self.update_best();
        let population_best = self.population_best();
        let gain = (self.settings.stagnation.min_gain
            * self.model.per_move_bound_ticks() as f64
            * self.settings.moves as f64) as i64;
        if population_best > self.attempt_best.saturating_add(gain) {
            self.attempt_best = population_best;
            self.improved_at = self.generation;
        }
        let stall = self.settings.stagnation.generations;
        // A best at the model's per-move bound cannot be improved on; no new attempt is needed.
        let at_bound =
            self.best.fitness >= self.model.per_move_bound_ticks() * self.settings.moves as i64;
        let restarted = stall > 0 && !at_bound && self.generation - self.improved_at >= stall;
        if restarted {
            let done = if self.settings.stagnation.restart {
                self.restart_unless(stop)
            } else {
                self.immigrate_unless(self.settings.stagnation.immigrant_fraction.get(), stop)
            };
            if done.is_none() {
                self.undo(before, previous);
                return None;
            }
            self.attempt_best = self.population_best();
            self.improved_at = self.generation;
        }
        let fitness: Vec<i64> = self.population.iter().map(|i| i.fitness()).collect();
        let equal_pairs = match self.settings.temperature.diversity_order {
            DiversityOrder::Population => adjacent_equal(&fitness),
            DiversityOrder::Fitness => {
                let mut sorted = fitness.clone();
                sorted.sort_unstable();
                adjacent_equal(&sorted)
            }
        };
        self.temperature.update(
            &self.settings.temperature,
            equal_pairs,
            fitness.len().saturating_sub(1),
        );
        let best_changed = improved || self.best_changed_pending;
        self.best_changed_pending = false;
        let mean = fitness.iter().map(|&f| f as f64).sum::<f64>() / fitness.len() as f64;
        Some(GenerationSummary {
            generation: self.generation,
            best_fitness: self.to_units(self.best.fitness),
            mean_fitness: mean / (self.settings.moves as f64 * TICKS_PER_UNIT as f64),
            temperature,
            best_changed,
            evaluations: self.evaluations - evaluations_before,
            restarted,
        })
    }

    fn undo(&mut self, before: Rollback, population: Vec<Individual>) {
        self.population = population;
        self.rng = before.rng;
        self.best = before.best;
        self.evaluations = before.evaluations;
        self.attempt_best = before.attempt_best;
        self.improved_at = before.improved_at;
        self.generation = before.generation;
        self.temperature = before.temperature;
    }

    /// Takes a gait from outside the CGA (the certified solver's witness) into the population, in
    /// place of the worst individual (the earliest on ties; never the elite), written as a
    /// chromosome of the configured representation that plays the same moves over the
    /// evaluation ([`chromosome_playing`]). The best is updated if it is better. No random number
    /// is drawn, so the run that follows depends only on when it was adopted. `false`, changing
    /// nothing, when the configured chromosome sizes cannot play it or the population has one
    /// member.
    pub fn adopt(&mut self, gait: &Gait) -> bool {
        let Some(chromosome) = chromosome_playing(&self.settings, gait) else {
            return false;
        };
        let elite = self.elite_index();
        let worst = (0..self.population.len())
            .filter(|&i| i != elite)
            .min_by_key(|&i| self.population[i].fitness());
        let Some(worst) = worst else {
            return false;
        };
        self.population[worst] = Individual::new(chromosome);
        self.evaluate_population();
        if self.update_best() {
            self.best_changed_pending = true;
        }
        let population_best = self.population_best();
        if population_best > self.attempt_best {
            self.attempt_best = population_best;
            self.improved_at = self.generation;
        }
        true
    }

    /// Anytime learning: continue on a new model (new capabilities) of the same body plan.
    pub fn replace_model(
        &mut self,
        model: Model,
        policy: AdaptationPolicy,
    ) -> Result<(), CgaError> {
        if model.plan() != self.model.plan() {
            return Err(CgaError::WrongBodyPlan {
                expected: self.model.plan().legs(),
                found: model.plan().legs(),
            });
        }
        self.model = model;
        self.evaluator.forget();
        self.thresholds = CleanupThresholds::for_model(&self.settings.gene_eval, &self.model);
        match policy {
            AdaptationPolicy::Continue => {
                self.population.iter_mut().for_each(Individual::changed);
                self.temperature
                    .reheat(self.settings.temperature.model_change_heat);
            }
            AdaptationPolicy::RestartRandom => self.restart(),
            AdaptationPolicy::RandomImmigrants { fraction } => {
                self.population.iter_mut().for_each(Individual::changed);
                self.evaluate_population();
                self.immigrate(fraction.get());
                self.temperature
                    .reheat(self.settings.temperature.model_change_heat);
            }
        }
        self.evaluate_population();
        self.reset_best();
        self.attempt_best = self.population_best();
        self.improved_at = self.generation;
        Ok(())
    }

    pub fn snapshot(&self) -> EngineSnapshot {
        EngineSnapshot {
            format: SNAPSHOT_FORMAT,
            legs: self.model.plan(),
            representation: self.settings.representation,
            generation: self.generation,
            rng: self.rng.clone(),
            temperature: self.temperature,
            population: self
                .population
                .iter()
                .map(|i| IndividualSnapshot {
                    chromosome: i.chromosome.record(),
                    fitness: i.fitness(),
                })
                .collect(),
            best: IndividualSnapshot {
                chromosome: self.best.chromosome.record(),
                fitness: self.best.fitness,
            },
            best_generation: self.best.generation,
            best_changed_pending: self.best_changed_pending,
            evaluations: self.evaluations,
            attempt_best: self.attempt_best,
            improved_at: self.improved_at,
        }
    }

    /// Continues a snapshotted run. Fitness is recomputed on `model`, so with the model the
    /// snapshot was taken on the run continues bit-identically; on another model it continues as
    /// after `replace_model(.., Continue)` without the reheat.
    pub fn restore(
        snapshot: EngineSnapshot,
        settings: CgaSettings,
        guard: GuardLimits,
        model: Model,
    ) -> Result<Engine, CgaError> {
        let plan = model.plan();
        let mismatch = |what: &'static str, snapshot: String, settings: String| {
            Err(CgaError::SnapshotMismatch {
                what,
                snapshot,
                settings,
            })
        };
        if snapshot.format != SNAPSHOT_FORMAT {
            return mismatch(
                "format",
                snapshot.format.to_string(),
                SNAPSHOT_FORMAT.to_string(),
            );
        }
        if snapshot.legs != plan {
            return mismatch("legs", snapshot.legs.to_string(), plan.to_string());
        }
        if snapshot.representation != settings.representation {
            return mismatch(
                "representation",
                format!("{:?}", snapshot.representation),
                format!("{:?}", settings.representation),
            );
        }
        if snapshot.population.len() != settings.population {
            return mismatch(
                "population",
                snapshot.population.len().to_string(),
                settings.population.to_string(),
            );
        }
        let convert = |index: usize, record: &ChromosomeRecord| -> Result<Chromosome, CgaError> {
            let chromosome = Chromosome::from_record(plan, record)
                .map_err(|reason| CgaError::SnapshotChromosome { index, reason })?;
            if let Chromosome::Fixed(c) = &chromosome
                && (c.start.len() != settings.start_genes
                    || c.iterative.len() != settings.iterative_genes)
            {
                return Err(CgaError::SnapshotChromosome {
                    index,
                    reason: format!(
                        "{} start and {} iterative genes, the settings have {} and {}",
                        c.start.len(),
                        c.iterative.len(),
                        settings.start_genes,
                        settings.iterative_genes
                    ),
                });
            }
            Ok(chromosome)
        };
        let population = snapshot
            .population
            .iter()
            .enumerate()
            .map(|(i, member)| convert(i, &member.chromosome).map(Individual::new))
            .collect::<Result<Vec<_>, _>>()?;
        let best_chromosome = convert(snapshot.population.len(), &snapshot.best.chromosome)?;
        let mut engine = Engine::assemble(
            settings,
            guard,
            model,
            snapshot.rng,
            population,
            snapshot.generation,
            snapshot.temperature,
        );
        engine.evaluations = snapshot.evaluations;
        let best_fitness = engine
            .evaluator
            .evaluate(&engine.model, &best_chromosome)
            .total_ticks;
        if let Ok(gait) =
            engine
                .expression()
                .primitive_gait(&engine.model, &best_chromosome, &engine.guard)
            && best_fitness >= engine.best.fitness
        {
            engine.best = Best {
                chromosome: best_chromosome,
                fitness: best_fitness,
                generation: snapshot.best_generation,
                gait,
            };
        }
        engine.best_changed_pending = snapshot.best_changed_pending;
        engine.attempt_best = snapshot.attempt_best;
        engine.improved_at = snapshot.improved_at;
        Ok(engine)
    }
}

//! Fitness: a chromosome's primitive form scored as the streamer will play it, exactly
//! `guard::evaluate_guarded`, computed with the guard as event times and repeated cycles skipped;
//! a memory of recent phenotypes' scores; and the move-by-move scores gene-by-gene evaluation
//! reads.

use super::chromosome::Chromosome;
use super::convert::{Expression, Phenotype};
use crate::activation::Activation;
use crate::guard::{ActuatorGuard, GuardLimits};
use crate::model::{Evaluation, Model};
use rustc_hash::FxHashMap;

/// The streamer's guard as event times: an actuator contracted without a break since move `s` is
/// relaxed at moves `s + limit`, `s + 2 * limit + 1`, ... (every `limit + 1`-th move of its run),
/// exactly as `ActuatorGuard` does, but only rising actuators and due events cost work.
struct EventGuard<'a> {
    limits: &'a GuardLimits,
    /// Move at which each held actuator is next relaxed.
    due: [u64; crate::guard::ACTUATORS],
    next_due: u64,
    /// The previous move's input (after the inhibitors).
    previous: u16,
}

impl EventGuard<'_> {
    const NEVER: u64 = u64::MAX;

    /// The guarded word at move `t`, and whether the guard relaxed anything.
    #[inline(always)]
    fn apply(&mut self, t: u64, input: u16) -> (u16, bool) {
        let mut word = input;
        let mut rising = input & !self.previous;
        self.previous = input;
        while rising != 0 {
            let bit = rising.trailing_zeros() as usize;
            rising &= rising - 1;
            self.due[bit] = t + self.limits.0[bit] as u64;
            self.next_due = self.next_due.min(self.due[bit]);
        }
        if t < self.next_due {
            return (word, false);
        }
        self.next_due = Self::NEVER;
        let mut held = input;
        while held != 0 {
            let bit = held.trailing_zeros() as usize;
            held &= held - 1;
            if self.due[bit] == t {
                word &= !(1 << bit);
                self.due[bit] = t + self.limits.0[bit] as u64 + 1;
            }
            self.next_due = self.next_due.min(self.due[bit]);
        }
        (word, word != input)
    }
}

/// `guard::evaluate_guarded` (inhibitors, then the guard, then the model), with repeated cycles
/// skipped where that is exact. At each iterative pass boundary the robot state, the held actuators
/// and their due times are noted. When they repeat a boundary of `k` passes ago (the run lengths of
/// actuators released in between equal, those held throughout only longer) and the guard relaxed
/// nothing since, the following `k`-pass cycles repeat too, until an actuator held throughout comes
/// due; whole cycles up to then are added by multiplication, as `Model::evaluate_sections` does.
pub fn guarded_ticks(
    model: &Model,
    start: &[Activation],
    iterative: &[Activation],
    moves: u32,
    neighbour_inhibitors: u16,
    limits: &GuardLimits,
) -> Evaluation {
    const ACTUATORS: usize = crate::guard::ACTUATORS;
    const MAX_BOUNDARIES: usize = 64;
    #[derive(Copy, Clone)]
    struct Boundary {
        state: crate::model::RobotState,
        previous: u16,
        due: [u64; ACTUATORS],
        t: u64,
        total: i64,
        /// AND of the inputs of the pass that starts here (actuators held throughout it).
        pass_held: u16,
    }
    let inhibitor_bits = model.inhibitor_bits(neighbour_inhibitors);
    let mut state = model.initial_state();
    let mut stance = model.initial_stance();
    let mut guard = EventGuard {
        limits,
        due: [EventGuard::NEVER; ACTUATORS],
        next_due: EventGuard::NEVER,
        previous: 0,
    };
    let moves = moves as u64;
    let mut total = 0i64;
    let mut t = 0u64;
    for &requested in start.iter().take(moves as usize) {
        let input = model.apply_inhibitors(requested, stance, inhibitor_bits).0;
        let (word, _) = guard.apply(t, input);
        total += model.step(&mut state, &mut stance, Activation(word), 0);
        t += 1;
    }
    if iterative.is_empty() {
        return Evaluation {
            moves: t as u32,
            total_ticks: total,
        };
    }
    let period = iterative.len() as u64;
    let mut boundaries: Vec<Boundary> = Vec::with_capacity(8);
    // Actuators held through every pass since the last recorded boundary's (when the record is
    // full, passes go unrecorded but still count).
    let mut unrecorded_held = u16::MAX;
    while t < moves {
        let mut held_since = unrecorded_held;
        let repeat = boundaries.iter().rposition(|b| {
            held_since &= b.pass_held;
            b.state == state
                && b.previous == guard.previous
                && (0..ACTUATORS)
                    .filter(|&bit| (guard.previous & !held_since) >> bit & 1 == 1)
                    .all(|bit| guard.due[bit] - t == b.due[bit] - b.t)
        });
        if let Some(index) = repeat {
            let b = boundaries[index];
            let held_through = boundaries[index..]
                .iter()
                .fold(unrecorded_held, |acc, x| acc & x.pass_held);
            let released = guard.previous & !held_through;
            let cycle = t - b.t;
            let horizon = (0..ACTUATORS)
                .filter(|&bit| held_through >> bit & 1 == 1)
                .map(|bit| guard.due[bit])
                .min()
                .unwrap_or(u64::MAX)
                .min(moves);
            let cycles = horizon.saturating_sub(t) / cycle;
            if cycles > 0 {
                total += cycles as i64 * (total - b.total);
                t += cycles * cycle;
                for bit in 0..ACTUATORS {
                    if released >> bit & 1 == 1 {
                        guard.due[bit] += cycles * cycle;
                    }
                }
                guard.next_due = (0..ACTUATORS)
                    .filter(|&bit| guard.previous >> bit & 1 == 1)
                    .map(|bit| guard.due[bit])
                    .min()
                    .unwrap_or(EventGuard::NEVER);
                boundaries.clear();
                unrecorded_held = u16::MAX;
                continue;
            }
        }
        let record = boundaries.len() < MAX_BOUNDARIES;
        if record {
            boundaries.push(Boundary {
                state,
                previous: guard.previous,
                due: guard.due,
                t,
                total,
                pass_held: u16::MAX,
            });
        }
        let mut relaxed_any = false;
        let mut pass_held = u16::MAX;
        let pass = (moves - t).min(period) as usize;
        for &requested in &iterative[..pass] {
            let input = model.apply_inhibitors(requested, stance, inhibitor_bits).0;
            pass_held &= input;
            let (word, relaxed) = guard.apply(t, input);
            relaxed_any |= relaxed;
            total += model.step(&mut state, &mut stance, Activation(word), 0);
            t += 1;
        }
        if relaxed_any {
            // A relaxation breaks the repetition: only boundaries after it can repeat.
            boundaries.clear();
            unrecorded_held = u16::MAX;
        } else if record && let Some(last) = boundaries.last_mut() {
            last.pass_held = pass_held;
        } else {
            unrecorded_held &= pass_held;
        }
    }
    Evaluation {
        moves: t as u32,
        total_ticks: total,
    }
}

/// Most phenotypes the evaluator remembers; the memory is dropped when full.
const CACHE_CAPACITY: usize = 1 << 15;

/// How often the evaluator found a phenotype it had scored before.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct CacheStats {
    pub hits: u64,
    pub misses: u64,
}

/// Scores chromosomes, reusing its buffers. It remembers the scores of recent phenotypes (the
/// activations an evaluation plays and the neighbour inhibitors), since crossover, mutation and
/// the DFS often produce a chromosome that plays exactly like one already scored (an unused gene,
/// an idle coordinator bit). Scores are a function of the phenotype, so the memory changes speed,
/// never results.
#[derive(Clone, Debug)]
pub struct Evaluator {
    expression: Expression,
    moves: u32,
    guard: GuardLimits,
    scratch: Phenotype,
    key: Vec<u16>,
    cache: FxHashMap<Box<[u16]>, Evaluation>,
    stats: CacheStats,
}

impl Evaluator {
    pub fn new(expression: Expression, moves: u32, guard: GuardLimits) -> Evaluator {
        Evaluator {
            expression,
            moves,
            guard,
            scratch: Phenotype::default(),
            key: Vec::new(),
            cache: FxHashMap::default(),
            stats: CacheStats::default(),
        }
    }

    pub fn expression(&self) -> &Expression {
        &self.expression
    }

    pub fn moves(&self) -> u32 {
        self.moves
    }

    pub fn cache_stats(&self) -> CacheStats {
        self.stats
    }

    /// Forgets every remembered score (the model changed).
    pub fn forget(&mut self) {
        self.cache.clear();
    }

    /// The fitness of a chromosome: exactly `guard::evaluate_guarded` of its primitive form.
    pub fn evaluate(&mut self, model: &Model, chromosome: &Chromosome) -> Evaluation {
        self.phenotype_key(chromosome);
        if let Some(&known) = self.cache.get(self.key.as_slice()) {
            self.stats.hits += 1;
            return known;
        }
        self.stats.misses += 1;
        // Expand the key's runs: the start section, then the iterative section.
        let p = &mut self.scratch;
        p.start.clear();
        p.iterative.clear();
        p.neighbour_inhibitors = self.key[0];
        let start_runs = self.key[1] as usize;
        for (index, run) in self.key[2..].chunks_exact(2).enumerate() {
            let section = if index < start_runs {
                &mut p.start
            } else {
                &mut p.iterative
            };
            section.extend(std::iter::repeat_n(Activation(run[0]), run[1] as usize));
        }
        let evaluation = if self.guard.tightest() == u16::MAX {
            model.evaluate_sections(&p.start, &p.iterative, self.moves, p.neighbour_inhibitors)
        } else {
            guarded_ticks(
                model,
                &p.start,
                &p.iterative,
                self.moves,
                p.neighbour_inhibitors,
                &self.guard,
            )
        };
        if self.cache.len() >= CACHE_CAPACITY {
            self.cache.clear();
        }
        self.cache.insert(self.key.as_slice().into(), evaluation);
        evaluation
    }

    /// The memory's key: the neighbour inhibitors, the number of start runs, then (activation,
    /// count) runs of the start and iterative sections as `Expression::express_into` cut to the
    /// evaluation's moves would expand them, equal neighbours merged. Equal keys expand to equal
    /// lists, so they score the same.
    fn phenotype_key(&mut self, chromosome: &Chromosome) {
        let key = &mut self.key;
        key.clear();
        key.push(self.expression.neighbour_inhibitors(chromosome));
        key.push(0);
        let mut remaining = self.moves as usize;
        let push = |key: &mut Vec<u16>, first_of_section: bool, a: Activation, n: usize| {
            let len = key.len();
            if !first_of_section && key[len - 2] == a.0 {
                key[len - 1] += n as u16;
            } else {
                key.push(a.0);
                key.push(n as u16);
            }
        };
        let iterative_from;
        match chromosome {
            Chromosome::Fixed(c) => {
                let masks = self.expression.coordinator_masks(c);
                for &gene in &c.start {
                    let n = (gene.repetitions as usize).min(remaining);
                    if n > 0 {
                        let first = key.len() == 2;
                        push(
                            key,
                            first,
                            self.expression.gene_activation(c, &masks, gene),
                            n,
                        );
                        remaining -= n;
                    }
                }
                iterative_from = key.len();
                for &gene in &c.iterative {
                    if remaining == 0 {
                        break;
                    }
                    let n = (gene.repetitions as usize).min(remaining);
                    if n > 0 {
                        let first = key.len() == iterative_from;
                        push(
                            key,
                            first,
                            self.expression.gene_activation(c, &masks, gene),
                            n,
                        );
                        remaining -= n;
                    }
                }
            }
            Chromosome::Variable(c) => {
                for &a in c.start.iter().take(remaining) {
                    let first = key.len() == 2;
                    push(key, first, a, 1);
                }
                remaining -= c.start.len().min(remaining);
                iterative_from = key.len();
                for &a in c.iterative.iter().take(remaining) {
                    let first = key.len() == iterative_from;
                    push(key, first, a, 1);
                }
            }
        }
        if key.len() == iterative_from {
            key.push(Activation::RELAX_ALL.0);
            key.push(1);
        }
        key[1] = ((iterative_from - 2) / 2) as u16;
    }

    /// Every move's score in ticks, as `evaluate` counts them (inhibitors, then guard, then model).
    pub fn move_scores(&mut self, model: &Model, chromosome: &Chromosome) -> Vec<i64> {
        self.expression
            .express_into(chromosome, Some(self.moves as usize), &mut self.scratch);
        let p = &self.scratch;
        let inhibitor_bits = model.inhibitor_bits(p.neighbour_inhibitors);
        let mut guard = ActuatorGuard::new(self.guard);
        let mut state = model.initial_state();
        let mut stance = model.initial_stance();
        p.start
            .iter()
            .chain(p.iterative.iter().cycle())
            .take(self.moves as usize)
            .map(|&requested| {
                let inhibited = model.apply_inhibitors(requested, stance, inhibitor_bits);
                let (guarded, _) = guard.apply(inhibited);
                model.step(&mut state, &mut stance, guarded, 0)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::BodyPlan;
    use crate::capabilities::Capabilities;
    use crate::cga::chromosome::{FixedChromosome, VariableChromosome};
    use crate::guard::evaluate_guarded;
    use proptest::prelude::*;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    proptest! {
        #[test]
        fn pass_skipping_guard_equals_evaluate_guarded(
            eight in any::<bool>(),
            start in proptest::collection::vec(any::<u16>(), 0..4),
            iterative in proptest::collection::vec(any::<u16>(), 1..5),
            held in any::<u16>(),
            limits in proptest::collection::vec(0u16..12, 16),
            uniform in proptest::option::of(0u16..40),
            moves in 0u32..400,
            inhibitors in any::<u8>(),
            odd_strokes in any::<bool>(),
        ) {
            let plan = if eight { BodyPlan::Eight } else { BodyPlan::Six };
            let mut caps = Capabilities::defaults(plan);
            if odd_strokes {
                // Strokes that do not divide into whole moves give cycles over several passes.
                let patch = crate::capabilities::LegPatch {
                    max_back: Some(25.0),
                    vertical_rate: Some(6.0),
                    ..Default::default()
                };
                caps = caps.patched(crate::capabilities::LegSelector::All, &patch).unwrap();
            }
            let model = Model::new(&caps).unwrap();
            let mask = plan.activation_mask();
            // Some actuators held in every activation, so the guard has work to do.
            let start: Vec<Activation> = start.iter().map(|&w| Activation(w & mask)).collect();
            let iterative: Vec<Activation> =
                iterative.iter().map(|&w| Activation((w | held) & mask)).collect();
            let limits = match uniform {
                Some(limit) => GuardLimits::uniform(limit),
                None => GuardLimits(limits.try_into().unwrap()),
            };
            let inhibitors = if eight { inhibitors as u16 } else { 0 };
            prop_assert_eq!(
                guarded_ticks(&model, &start, &iterative, moves, inhibitors, &limits),
                evaluate_guarded(&model, &start, &iterative, moves, inhibitors, &limits)
            );
        }
    }

    #[test]
    fn evaluator_equals_evaluate_guarded_of_the_full_gait() {
        let mut rng = Pcg64::seed_from_u64(11);
        for plan in BodyPlan::ALL {
            let model = Model::new(&Capabilities::defaults(plan)).unwrap();
            let mut uneven = GuardLimits::uniform(4);
            uneven.0[3] = 0;
            uneven.0[6] = 9;
            uneven.0[11] = u16::MAX;
            for guard in [
                GuardLimits::uniform(3),
                GuardLimits::uniform(30),
                GuardLimits::unlimited(),
                uneven,
            ] {
                let expression = Expression {
                    plan,
                    coordinators: true,
                    inhibitors: true,
                };
                let mut evaluator = Evaluator::new(expression, 100, guard);
                for round in 0..300 {
                    let max_reps = if round % 2 == 0 { 255 } else { 6 };
                    let chromosome = if round % 5 == 4 {
                        Chromosome::Variable(VariableChromosome::random(plan, 4, 16, &mut rng))
                    } else {
                        Chromosome::Fixed(FixedChromosome::random(plan, 1, 12, max_reps, &mut rng))
                    };
                    let full = expression.express(&chromosome);
                    let expected = evaluate_guarded(
                        &model,
                        &full.start,
                        &full.iterative,
                        100,
                        full.neighbour_inhibitors,
                        &guard,
                    );
                    assert_eq!(evaluator.evaluate(&model, &chromosome), expected);
                    assert_eq!(
                        guarded_ticks(
                            &model,
                            &full.start,
                            &full.iterative,
                            100,
                            full.neighbour_inhibitors,
                            &guard
                        ),
                        expected
                    );
                    let total: i64 = evaluator.move_scores(&model, &chromosome).iter().sum();
                    assert_eq!(total, expected.total_ticks);
                }
            }
        }
    }
}

//! Fitness: a chromosome's primitive form scored as the streamer will play it
//! (`guard::evaluate_guarded`), with a fast exact test that lets the common case, where no actuator
//! is held past the guard's limit, skip straight to the model's cycle-skipping evaluator; and the
//! move-by-move trace, attributed to genes, that gene-by-gene evaluation reads.

use super::chromosome::Chromosome;
use super::convert::{Expression, Phenotype};
use crate::activation::Activation;
use crate::guard::{ActuatorGuard, GuardLimits};
use crate::model::{Evaluation, Model};
use rustc_hash::FxHashMap;

/// Whether some actuator is contracted in more than `limit` consecutive activations among the
/// first `moves` the gait plays. Equivalent to `guard::longest_hold(..) > limit`, but word-parallel:
/// a bit held over a window of `limit + 1` moves is set in the AND of the window, and a window's AND
/// is the AND of two overlapping power-of-two windows (a sparse table).
pub fn holds_longer_than(
    start: &[Activation],
    iterative: &[Activation],
    moves: usize,
    limit: u16,
) -> bool {
    holds_longer_than_in(start, iterative, moves, limit, &mut Vec::new())
}

fn holds_longer_than_in(
    start: &[Activation],
    iterative: &[Activation],
    moves: usize,
    limit: u16,
    buffer: &mut Vec<u16>,
) -> bool {
    let window = limit as usize + 1;
    if moves < window {
        return false;
    }
    buffer.clear();
    buffer.extend(
        start
            .iter()
            .chain(iterative.iter().cycle())
            .take(moves)
            .map(|a| a.0),
    );
    if buffer.len() < window {
        return false;
    }
    let mut span = 1usize;
    while span * 2 <= window {
        // buffer[i] becomes the AND of moves i .. i + 2 * span.
        let len = buffer.len() - span;
        for i in 0..len {
            buffer[i] &= buffer[i + span];
        }
        buffer.truncate(len);
        span *= 2;
    }
    let shift = window - span;
    (0..buffer.len() - shift).any(|i| buffer[i] & buffer[i + shift] != 0)
}

/// `guard::evaluate_guarded`'s move loop (inhibitors, then the guard, then the model) with the guard
/// kept as event times instead of per-actuator counters: an actuator contracted without a break
/// from move `s` is relaxed at moves `s + limit`, `s + 2 * limit + 1`, ... (every `limit + 1`-th
/// move of the run), which is exactly what `ActuatorGuard` does, but only rising actuators and due
/// events cost work.
pub fn guarded_ticks(
    model: &Model,
    start: &[Activation],
    iterative: &[Activation],
    moves: u32,
    neighbour_inhibitors: u16,
    limits: &GuardLimits,
) -> Evaluation {
    const NEVER: u64 = u64::MAX;
    let inhibitor_bits = model.inhibitor_bits(neighbour_inhibitors);
    let mut state = model.initial_state();
    let mut stance = model.initial_stance();
    let mut due = [NEVER; crate::guard::ACTUATORS];
    let mut next_due = NEVER;
    let mut previous = 0u16;
    let mut total = 0i64;
    let moves = moves as usize;
    let played = start.len().min(moves)
        + if iterative.is_empty() {
            0
        } else {
            moves.saturating_sub(start.len())
        };
    let mut position = 0usize;
    for t in 0..played as u64 {
        let requested = if (t as usize) < start.len() {
            start[t as usize]
        } else {
            let a = iterative[position];
            position += 1;
            if position == iterative.len() {
                position = 0;
            }
            a
        };
        let mut word = model.apply_inhibitors(requested, stance, inhibitor_bits).0;
        let input = word;
        let mut rising = input & !previous;
        previous = input;
        while rising != 0 {
            let bit = rising.trailing_zeros() as usize;
            rising &= rising - 1;
            due[bit] = t + limits.0[bit] as u64;
            next_due = next_due.min(due[bit]);
        }
        if t >= next_due {
            next_due = NEVER;
            let mut held = input;
            while held != 0 {
                let bit = held.trailing_zeros() as usize;
                held &= held - 1;
                if due[bit] == t {
                    word &= !(1 << bit);
                    due[bit] = t + limits.0[bit] as u64 + 1;
                }
                next_due = next_due.min(due[bit]);
            }
        }
        total += model.step(&mut state, &mut stance, Activation(word), 0);
    }
    Evaluation {
        moves: played as u32,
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
    window: Vec<u16>,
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
            window: Vec::new(),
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
        self.expression
            .express_into(chromosome, Some(self.moves as usize), &mut self.scratch);
        let p = &self.scratch;
        self.key.clear();
        self.key.push(p.neighbour_inhibitors);
        self.key.push(p.start.len() as u16);
        self.key.extend(p.start.iter().map(|a| a.0));
        self.key.extend(p.iterative.iter().map(|a| a.0));
        if let Some(&known) = self.cache.get(self.key.as_slice()) {
            self.stats.hits += 1;
            return known;
        }
        self.stats.misses += 1;
        let tightest = self.guard.tightest();
        let evaluation = if tightest == u16::MAX
            || !holds_longer_than_in(
                &p.start,
                &p.iterative,
                self.moves as usize,
                tightest,
                &mut self.window,
            ) {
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
    use crate::guard::{evaluate_guarded, longest_hold};
    use proptest::prelude::*;
    use rand::SeedableRng;
    use rand_pcg::Pcg64;

    proptest! {
        #[test]
        fn hold_test_matches_longest_hold(
            start in proptest::collection::vec(0u16..16, 0..40),
            iterative in proptest::collection::vec(0u16..16, 0..40),
            moves in 0usize..150,
            limit in 0u16..70,
        ) {
            let start: Vec<Activation> = start.into_iter().map(Activation).collect();
            let iterative: Vec<Activation> = iterative.into_iter().map(Activation).collect();
            prop_assert_eq!(
                holds_longer_than(&start, &iterative, moves, limit),
                longest_hold(&start, &iterative, moves) > limit as u32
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

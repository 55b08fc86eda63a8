//! Fitness: a gait scored as the streamer will play it (`evaluate_guarded`: neighbour inhibition,
//! then the guard, then the model), and its fast twin for chromosomes, exactly equal to it: gaits
//! the guard leaves alone go to the model's kernel, the others to
//! a bit-sliced guard with repeated cycles skipped; the eight-legged gait baked with the guard;
//! a memory of recent phenotypes' scores; and the move-by-move scores gene-by-gene evaluation
//! reads.

use super::chromosome::Chromosome;
use super::convert::{Expression, Phenotype};
use crate::activation::Activation;
use crate::gait::{Gait, GaitError, MAX_SECTION_LEN};
use crate::guard::{ActuatorGuard, GuardLimits, longest_hold};
use crate::model::{Evaluation, Model, Tally};
use rustc_hash::FxHashMap;

/// Whether some actuator is contracted in more than `limit` consecutive activations among the
/// first `moves` the gait plays (`guard::longest_hold(..) > limit`), word-parallel: an actuator
/// held over a window of `limit + 1` moves is set in the AND of the window, and a window's AND is
/// the AND of two overlapping power-of-two windows (a sparse table, built by doubling).
pub fn holds_longer_than(
    start: &[Activation],
    iterative: &[Activation],
    moves: usize,
    limit: u16,
) -> bool {
    let mut words = Vec::new();
    played_words(start, iterative, moves, &mut words);
    held_past(&words, limit, &mut Vec::new(), &mut Vec::new()) != 0
}

/// The first `moves` words the gait plays.
fn played_words(
    start: &[Activation],
    iterative: &[Activation],
    moves: usize,
    words: &mut Vec<u16>,
) {
    let head = start.len().min(moves);
    let total = if iterative.is_empty() { head } else { moves };
    words.resize(total, 0);
    for (w, a) in words.iter_mut().zip(&start[..head]) {
        *w = a.0;
    }
    if !iterative.is_empty() {
        for chunk in words[head..].chunks_mut(iterative.len()) {
            for (w, a) in chunk.iter_mut().zip(iterative) {
                *w = a.0;
            }
        }
    }
}

/// The actuators contracted in more than `limit` consecutive `words` (those the guard will relax).
fn held_past(words: &[u16], limit: u16, this: &mut Vec<u16>, next: &mut Vec<u16>) -> u16 {
    let window = limit as usize + 1;
    if words.len() < window {
        return 0;
    }
    this.clear();
    this.extend_from_slice(words);
    let mut span = 1usize;
    while span * 2 <= window {
        // next[i] = AND of moves i .. i + 2 * span; separate buffers let this vectorise.
        let len = this.len() - span;
        next.resize(len, 0);
        let (low, high) = (&this[..len], &this[span..span + len]);
        for ((n, a), b) in next.iter_mut().zip(low).zip(high) {
            *n = a & b;
        }
        std::mem::swap(this, next);
        this.truncate(len);
        span *= 2;
    }
    let shift = window - span;
    let len = this.len() - shift;
    let (low, high) = (&this[..len], &this[shift..shift + len]);
    low.iter().zip(high).fold(0u16, |acc, (a, b)| acc | (a & b))
}

/// The guard on a stream (no inhibitors between them), for the actuators in `held` only (the
/// others never reach their limit): each is relaxed whenever its run would exceed its limit, and
/// its count restarts, as `ActuatorGuard` does.
fn relax_held(words: &[u16], held: u16, limits: &GuardLimits, out: &mut Vec<Activation>) {
    out.clear();
    out.extend(words.iter().map(|&w| Activation(w)));
    let mut bits = held;
    while bits != 0 {
        let bit = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        let mask = 1u16 << bit;
        let limit = limits.0[bit] as u32;
        let mut count = 0u32;
        // Branch-free: the run length restarts at a released move and after a relaxation.
        for a in out.iter_mut() {
            let on = u32::from(a.0 & mask != 0);
            count = (count + 1) * on;
            let relax = u32::from(count > limit);
            a.0 &= !((relax as u16) << bit);
            count *= 1 - relax;
        }
    }
}

/// Bit planes of a guard counter: enough for any `u16` limit.
const PLANES: usize = 16;

/// The streamer's guard (`ActuatorGuard`) for all sixteen actuators at once: each actuator's count
/// of consecutive contracted moves is kept in bit-sliced form (plane `k` holds bit `k` of every
/// count), so one move costs a few word operations whatever the number of held actuators. As in
/// `ActuatorGuard`, an actuator whose count has reached its limit is relaxed for the move and its
/// count restarts; a relaxed input clears the count.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
struct SlicedGuard {
    planes: usize,
    /// Plane `k` of every actuator's limit (limits above the evaluation's length never bind, so
    /// they are cut to it and fit the planes).
    limit: [u16; PLANES],
    count: [u16; PLANES],
}

impl SlicedGuard {
    fn new(limits: &GuardLimits, moves: u64) -> SlicedGuard {
        let cut = limits.0.map(|l| (l as u64).min(moves));
        let largest = cut.iter().copied().max().unwrap_or(0);
        let planes = ((u64::BITS - largest.leading_zeros()) as usize).clamp(1, PLANES);
        let mut limit = [0u16; PLANES];
        for (bit, &l) in cut.iter().enumerate() {
            for (k, plane) in limit.iter_mut().enumerate().take(planes) {
                *plane |= ((l >> k & 1) as u16) << bit;
            }
        }
        SlicedGuard {
            planes,
            limit,
            count: [0; PLANES],
        }
    }

    /// The guarded word for one move's input.
    #[inline(always)]
    fn apply(&mut self, input: u16) -> u16 {
        macro_rules! by_planes {
            ($($n:literal)*) => {
                match self.planes {
                    $($n => self.apply_planes::<$n>(input),)*
                    _ => unreachable!("1 to 16 planes"),
                }
            };
        }
        by_planes!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
    }

    /// `apply` with the number of planes known to the compiler, so the loops unroll.
    #[inline(always)]
    fn apply_planes<const N: usize>(&mut self, input: u16) -> u16 {
        let mut due = input;
        for k in 0..N {
            due &= !(self.count[k] ^ self.limit[k]);
        }
        let counting = input & !due;
        let mut carry = counting;
        for k in 0..N {
            let plane = self.count[k] & counting;
            self.count[k] = plane ^ carry;
            carry &= plane;
        }
        input & !due
    }

    /// One actuator's count.
    fn count_of(&self, bit: usize) -> u64 {
        (0..self.planes).fold(0, |acc, k| acc | ((self.count[k] >> bit & 1) as u64) << k)
    }

    /// Every actuator's count.
    fn counts(&self) -> [u32; crate::guard::ACTUATORS] {
        unslice(&self.count[..self.planes])
    }

    /// Every actuator's limit (cut to the evaluation's length).
    fn limits(&self) -> [u32; crate::guard::ACTUATORS] {
        unslice(&self.limit[..self.planes])
    }

    fn set_count(&mut self, bit: usize, value: u64) {
        for k in 0..self.planes {
            self.count[k] = (self.count[k] & !(1 << bit)) | (((value >> k & 1) as u16) << bit);
        }
    }

    /// Whether the counts of the actuators in `mask` equal those of `other`.
    fn same_counts(&self, other: &SlicedGuard, mask: u16) -> bool {
        (0..self.planes).all(|k| (self.count[k] ^ other.count[k]) & mask == 0)
    }
}

/// The eight-legged primitive gait: the activations the robot must be sent so that, played through
/// the streamer's guard, it moves as the model scored it. Like `Model::bake_inhibitors`, but the
/// guard runs inside the simulation, since a relaxation changes the stance the inhibitors see: the
/// applied (inhibited, then guarded) activations are recorded until the robot state and the
/// guard's counts at a pass boundary repeat; what came before is the start section, the rest the
/// cycle. The result never holds an actuator past its limit, so the streamer's guard passes it
/// unchanged (from a fresh guard, as at a gait's start). Fails (`GaitError::NoRepeat`) if no
/// repetition comes within `2 * MAX_SECTION_LEN` activations: the guard's counters and the robot
/// state can have a joint cycle longer than a controller's list, even under uniform limits.
pub fn bake_guarded(
    model: &Model,
    start: &[Activation],
    iterative: &[Activation],
    neighbour_inhibitors: u16,
    limits: &GuardLimits,
) -> Result<(Vec<Activation>, Vec<Activation>), GaitError> {
    let inhibitor_bits = model.inhibitor_bits(neighbour_inhibitors);
    let mut guard = SlicedGuard::new(limits, u16::MAX as u64);
    let mut state = model.initial_state();
    let mut stance = model.initial_stance();
    let mut applied = Vec::with_capacity(start.len() + iterative.len());
    let play = |requested: Activation,
                state: &mut crate::model::RobotState,
                stance: &mut u16,
                guard: &mut SlicedGuard,
                applied: &mut Vec<Activation>| {
        let input = model.apply_inhibitors(requested, *stance, inhibitor_bits).0;
        let word = Activation(guard.apply(input));
        model.step(state, stance, word, 0);
        applied.push(word);
    };
    for &a in start {
        play(a, &mut state, &mut stance, &mut guard, &mut applied);
    }
    if iterative.is_empty() {
        return Ok((applied, vec![]));
    }
    let mut boundaries: Vec<(crate::model::RobotState, SlicedGuard, usize)> = Vec::new();
    loop {
        if let Some(&(_, _, at)) = boundaries
            .iter()
            .find(|(s, g, _)| *s == state && *g == guard)
        {
            let cycle = applied.split_off(at);
            return Ok((applied, cycle));
        }
        if applied.len() + iterative.len() > 2 * MAX_SECTION_LEN {
            // Past two sections' worth, whatever split a later repeat gives overflows one of them.
            return Err(GaitError::NoRepeat {
                searched: applied.len(),
            });
        }
        boundaries.push((state, guard, applied.len()));
        for &a in iterative {
            play(a, &mut state, &mut stance, &mut guard, &mut applied);
        }
    }
}

/// Per actuator, the number whose bit `k` is bit `actuator` of `planes[k]`.
fn unslice(planes: &[u16]) -> [u32; crate::guard::ACTUATORS] {
    let mut values = [0u32; crate::guard::ACTUATORS];
    for (k, &plane) in planes.iter().enumerate() {
        for (bit, value) in values.iter_mut().enumerate() {
            *value |= ((plane >> bit & 1) as u32) << k;
        }
    }
    values
}

/// What the streamer plays: the start section once, then the iterative section repeated, for
/// `moves` moves, each activation first cut by the neighbour inhibitors of `neighbour_inhibitors`
/// (a leg mask; a primitive gait carries none, see `Play::gait`).
#[derive(Copy, Clone, Debug)]
pub struct Play<'a> {
    pub start: &'a [Activation],
    pub iterative: &'a [Activation],
    pub moves: u32,
    pub neighbour_inhibitors: u16,
}

impl<'a> Play<'a> {
    /// A primitive gait over `moves` moves: no neighbour inhibitors.
    pub fn gait(gait: &'a Gait, moves: u32) -> Play<'a> {
        Play {
            start: gait.start(),
            iterative: gait.iterative(),
            moves,
            neighbour_inhibitors: 0,
        }
    }
}

/// Scores `play` as the streamer plays it: neighbour inhibition, then the guard. Gaits whose
/// actuators never exceed the tightest limit take the fast exact evaluator.
pub fn evaluate_guarded(model: &Model, play: Play<'_>, limits: &GuardLimits) -> Evaluation {
    let Play {
        start,
        iterative,
        moves,
        neighbour_inhibitors,
    } = play;
    let tightest = limits.tightest();
    if tightest == u16::MAX || longest_hold(start, iterative, moves as usize) <= tightest as u32 {
        return model.evaluate_sections(start, iterative, moves, neighbour_inhibitors);
    }
    let inhibitor_bits = model.inhibitor_bits(neighbour_inhibitors);
    let mut guard = ActuatorGuard::new(*limits);
    let mut state = model.initial_state();
    let mut stance = model.initial_stance();
    let mut total = Tally::default();
    let mut done = 0u32;
    for &requested in start
        .iter()
        .chain(iterative.iter().cycle())
        .take(moves as usize)
    {
        let inhibited = model.apply_inhibitors(requested, stance, inhibitor_bits);
        let (guarded, _) = guard.apply(inhibited);
        total += model.step_tally(&mut state, &mut stance, guarded, 0);
        done += 1;
    }
    model.evaluation(done, total)
}

/// `evaluate_guarded` (inhibitors, then the guard, then the model), with repeated cycles
/// skipped where that is exact. At each iterative pass boundary the robot state and the guard's
/// counts are noted. When they repeat a boundary of some passes ago, except for the counts of
/// actuators contracted throughout (which only grow), and the guard relaxed nothing since, the
/// following cycles repeat too, until an actuator contracted throughout reaches its limit; whole
/// cycles up to then are added by multiplication, as `Model::evaluate_sections` does.
pub fn guarded_ticks(model: &Model, play: Play<'_>, limits: &GuardLimits) -> Evaluation {
    let guard = SlicedGuard::new(limits, play.moves as u64);
    guarded_ticks_with(
        model,
        play.start,
        play.iterative,
        play.moves,
        play.neighbour_inhibitors,
        guard,
    )
}

fn guarded_ticks_with(
    model: &Model,
    start: &[Activation],
    iterative: &[Activation],
    moves: u32,
    neighbour_inhibitors: u16,
    mut guard: SlicedGuard,
) -> Evaluation {
    const MAX_BOUNDARIES: usize = 64;
    #[derive(Copy, Clone)]
    struct Boundary {
        state: crate::model::RobotState,
        guard: SlicedGuard,
        t: u64,
        total: Tally,
        /// AND of the inputs of the pass that starts here (actuators contracted throughout it).
        pass_held: u16,
    }
    let inhibitor_bits = model.inhibitor_bits(neighbour_inhibitors);
    let mut state = model.initial_state();
    let mut stance = model.initial_stance();
    let moves = moves as u64;
    let mut total = Tally::default();
    let mut t = 0u64;
    for &requested in start.iter().take(moves as usize) {
        let input = model.apply_inhibitors(requested, stance, inhibitor_bits).0;
        let word = guard.apply(input);
        total += model.step_tally(&mut state, &mut stance, Activation(word), 0);
        t += 1;
    }
    if iterative.is_empty() {
        return model.evaluation(t as u32, total);
    }
    let period = iterative.len() as u64;
    let mut boundaries: Vec<Boundary> = Vec::with_capacity(8);
    // Actuators contracted through every pass since the last recorded boundary's (when the record
    // is full, passes go unrecorded but still count).
    let mut unrecorded_held = u16::MAX;
    while t < moves {
        let mut held_since = unrecorded_held;
        let repeat = boundaries.iter().rposition(|b| {
            held_since &= b.pass_held;
            b.state == state && guard.same_counts(&b.guard, !held_since)
        });
        if let Some(index) = repeat {
            let b = boundaries[index];
            let held_through = boundaries[index..]
                .iter()
                .fold(unrecorded_held, |acc, x| acc & x.pass_held);
            let cycle = t - b.t;
            // An actuator contracted throughout comes due after `limit - count` more moves.
            let (counts, limits) = (guard.counts(), guard.limits());
            let horizon = (0..crate::guard::ACTUATORS)
                .filter(|&bit| held_through >> bit & 1 == 1)
                .map(|bit| t + limits[bit] as u64 - counts[bit] as u64)
                .min()
                .unwrap_or(u64::MAX)
                .min(moves);
            let cycles = horizon.saturating_sub(t) / cycle;
            if cycles > 0 {
                total += (total - b.total) * cycles as i64;
                t += cycles * cycle;
                for bit in 0..crate::guard::ACTUATORS {
                    if held_through >> bit & 1 == 1 {
                        let count = guard.count_of(bit) + cycles * cycle;
                        guard.set_count(bit, count);
                    }
                }
                boundaries.clear();
                unrecorded_held = u16::MAX;
                continue;
            }
        }
        let record = boundaries.len() < MAX_BOUNDARIES;
        if record {
            boundaries.push(Boundary {
                state,
                guard,
                t,
                total,
                pass_held: u16::MAX,
            });
        }
        let mut relaxed_any = 0u16;
        let mut pass_held = u16::MAX;
        let pass = (moves - t).min(period) as usize;
        for &requested in &iterative[..pass] {
            let input = model.apply_inhibitors(requested, stance, inhibitor_bits).0;
            pass_held &= input;
            let word = guard.apply(input);
            relaxed_any |= input ^ word;
            total += model.step_tally(&mut state, &mut stance, Activation(word), 0);
            t += 1;
        }
        if relaxed_any != 0 {
            // A relaxation breaks the repetition: only boundaries after it can repeat.
            boundaries.clear();
            unrecorded_held = u16::MAX;
        } else if record && let Some(last) = boundaries.last_mut() {
            last.pass_held = pass_held;
        } else {
            unrecorded_held &= pass_held;
        }
    }
    model.evaluation(t as u32, total)
}

/// Most phenotypes the evaluator remembers; the memory is dropped when full.
const CACHE_CAPACITY: usize = 1 << 12;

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
    /// The guard at the start of an evaluation (the limits cut to the evaluation's length).
    fresh_guard: SlicedGuard,
    words: Vec<u16>,
    doubled: Vec<u16>,
    played_spare: Vec<u16>,
    played: Vec<Activation>,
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
            fresh_guard: SlicedGuard::new(&guard, moves as u64),
            words: Vec::new(),
            doubled: Vec::new(),
            played_spare: Vec::new(),
            played: Vec::new(),
            key: Vec::new(),
            cache: FxHashMap::with_capacity_and_hasher(CACHE_CAPACITY, Default::default()),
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

    /// The fitness of a chromosome: exactly `evaluate_guarded` of its primitive form.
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
            section.resize(section.len() + run[1] as usize, Activation(run[0]));
        }
        // As `evaluate_guarded`: gaits the guard leaves alone take the model's fast kernel.
        let tightest = self.guard.tightest();
        let held = if tightest == u16::MAX {
            0
        } else {
            played_words(&p.start, &p.iterative, self.moves as usize, &mut self.words);
            held_past(
                &self.words,
                tightest,
                &mut self.doubled,
                &mut self.played_spare,
            )
        };
        let evaluation = if held == 0 {
            model.evaluate_sections(&p.start, &p.iterative, self.moves, p.neighbour_inhibitors)
        } else if p.neighbour_inhibitors == 0 {
            // Without neighbour inhibitors the guard's input is the gait itself: relax the played
            // moves as the guard would, then let the kernel run them. (`held` came from the
            // tightest limit, so it covers every actuator that can reach its own.)
            relax_held(&self.words, held, &self.guard, &mut self.played);
            model.evaluate_sections(&self.played, &[], self.moves, 0)
        } else {
            guarded_ticks_with(
                model,
                &p.start,
                &p.iterative,
                self.moves,
                p.neighbour_inhibitors,
                self.fresh_guard,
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
                let control = self.expression.control_genes(c);
                for &gene in &c.start {
                    let n = (gene.repetitions as usize).min(remaining);
                    if n > 0 {
                        let first = key.len() == 2;
                        push(
                            key,
                            first,
                            self.expression.gene_activation(&control, gene),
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
                            self.expression.gene_activation(&control, gene),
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

    /// Every move's score in ticks, as `evaluate` plays them (inhibitors, then guard, then model).
    /// Their sum is `evaluate`'s total except on model version 6, whose total is that sum
    /// straightened by the run's turn (docs/model.md section 17); the gene-by-gene clean-up
    /// judges each gene by its moves' own scores either way.
    pub fn move_scores(&mut self, model: &Model, chromosome: &Chromosome) -> Vec<i64> {
        self.expression
            .express_into(chromosome, Some(self.moves as usize), &mut self.scratch);
        let p = &self.scratch;
        let inhibitor_bits = model.inhibitor_bits(p.neighbour_inhibitors);
        let mut guard = self.fresh_guard;
        let mut state = model.initial_state();
        let mut stance = model.initial_stance();
        let moves = self.moves as usize;
        let mut scores = Vec::with_capacity(moves);
        let mut play = |requested: Activation| {
            let input = model.apply_inhibitors(requested, stance, inhibitor_bits).0;
            let word = guard.apply(input);
            scores.push(model.step(&mut state, &mut stance, Activation(word), 0));
        };
        for &a in p.start.iter().take(moves) {
            play(a);
        }
        let mut left = moves.saturating_sub(p.start.len());
        while left > 0 && !p.iterative.is_empty() {
            let n = left.min(p.iterative.len());
            for &a in &p.iterative[..n] {
                play(a);
            }
            left -= n;
        }
        scores
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::BodyPlan;
    use crate::capabilities::Capabilities;
    use crate::cga::chromosome::{FixedChromosome, VariableChromosome};
    use crate::gait::reference;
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
            let model = Model::paper(&caps).unwrap();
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
            let play = Play { start: &start, iterative: &iterative, moves, neighbour_inhibitors: inhibitors };
            let expected = evaluate_guarded(&model, play, &limits);
            prop_assert_eq!(
                guarded_ticks(&model, play, &limits),
                expected
            );
            // The baked form plays the same through the guard alone, and never trips it, unless the
            // joint cycle of the guard's counters and the robot is too long to bake: then the
            // engine treats the chromosome as unplayable (`baked_cycle_too_long_is_refused`).
            let (baked_start, baked_cycle) =
                match bake_guarded(&model, &start, &iterative, inhibitors, &limits) {
                    Ok(baked) => baked,
                    Err(GaitError::NoRepeat { .. }) => return Ok(()),
                    Err(other) => return Err(TestCaseError::fail(other.to_string())),
                };
            prop_assert_eq!(
                evaluate_guarded(
                    &model,
                    Play { start: &baked_start, iterative: &baked_cycle, moves, neighbour_inhibitors: 0 },
                    &limits
                ),
                expected
            );
            let mut guard = crate::guard::ActuatorGuard::new(limits);
            for a in baked_start.iter().chain(baked_cycle.iter().cycle()).take(1000) {
                prop_assert_eq!(guard.apply(*a).1, 0);
            }
        }
    }

    /// Found by `pass_skipping_guard_equals_evaluate_guarded` in CI: under the uniform limit the
    /// engine uses, an eight-legged gait whose guard counters and robot state do not repeat within
    /// two controller lists. Baking refuses it (so the engine skips it as unplayable) and says so.
    #[test]
    fn baked_cycle_too_long_is_refused() {
        let model = Model::new(&Capabilities::defaults(BodyPlan::Eight)).unwrap();
        let start = [Activation(42721)];
        let iterative = [Activation(46782), Activation(47071), Activation(63223)];
        let limits = GuardLimits::uniform(39);
        let refused = bake_guarded(&model, &start, &iterative, 45, &limits).unwrap_err();
        assert!(
            matches!(refused, GaitError::NoRepeat { searched } if searched > MAX_SECTION_LEN),
            "{refused:?}"
        );
        assert!(
            refused.to_string().contains("did not repeat within"),
            "{refused}"
        );
        // The same lists with the neighbour inhibitors left out bake at once.
        assert!(bake_guarded(&model, &start, &iterative, 0, &limits).is_ok());
    }

    #[test]
    fn evaluator_equals_evaluate_guarded_of_the_full_gait() {
        let mut rng = Pcg64::seed_from_u64(11);
        for plan in BodyPlan::ALL {
            let model = Model::paper(&Capabilities::defaults(plan)).unwrap();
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
                    let play = Play {
                        start: &full.start,
                        iterative: &full.iterative,
                        moves: 100,
                        neighbour_inhibitors: full.neighbour_inhibitors,
                    };
                    let expected = evaluate_guarded(&model, play, &guard);
                    assert_eq!(evaluator.evaluate(&model, &chromosome), expected);
                    assert_eq!(guarded_ticks(&model, play, &guard), expected);
                    let total: i64 = evaluator.move_scores(&model, &chromosome).iter().sum();
                    assert_eq!(total, expected.total_ticks);
                }
            }
        }
    }

    #[test]
    fn tripod_never_trips_and_a_held_lift_scores_as_guarded() {
        let model = Model::paper(&Capabilities::defaults(BodyPlan::Six)).unwrap();
        let tripod = reference::tripod();
        assert_eq!(longest_hold(tripod.start(), tripod.iterative(), 100), 2);
        assert_eq!(
            evaluate_guarded(&model, Play::gait(&tripod, 100), &GuardLimits::default()),
            model.evaluate_sections(tripod.start(), tripod.iterative(), 100, 0)
        );
        // Holding one tripod stance forever trips the guard; the guarded score differs.
        let held = [tripod.iterative()[0]];
        let play = Play {
            start: &[],
            iterative: &held,
            moves: 100,
            neighbour_inhibitors: 0,
        };
        let guarded = evaluate_guarded(&model, play, &GuardLimits::uniform(5));
        assert_ne!(guarded, model.evaluate_sections(&[], &held, 100, 0));
    }
}

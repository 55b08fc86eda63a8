//! The genetic operators of section 4.4: fitness-proportional selection, the start-section
//! single-point and iterative-section circular two-point crossovers, gene-by-gene crossover,
//! variable-length crossover at non-corresponding points, gene replace and gene mutate, and the
//! temperature that sets the mutation rates. Each operator has a form with its random choices as
//! arguments (what the tests pin down) and a form that draws them.

use super::chromosome::{
    FixedChromosome, Gene, VariableChromosome, coordinator_bits, inhibitor_bits, random_activation,
    width_mask,
};
use super::config::{
    MutationConfig, Probability, SelectionScheme, TemperatureConfig, VariableConfig,
};
use crate::activation::Activation;
use crate::body::BodyPlan;
use rand::RngExt;
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// Fitness-proportional selection over one generation's fitnesses (in ticks).
#[derive(Clone, Debug)]
pub struct Roulette {
    cumulative: Vec<u64>,
}

impl Roulette {
    /// Weights: `Roulette`, fitness itself (negative counts as 0); `WindowedRoulette`, fitness minus
    /// the worst. When every weight is 0, every individual is equally likely.
    pub fn new(fitness: &[i64], scheme: SelectionScheme) -> Roulette {
        let floor = match scheme {
            SelectionScheme::Roulette => 0,
            SelectionScheme::WindowedRoulette => fitness.iter().copied().min().unwrap_or(0),
        };
        let mut total = 0u64;
        let mut cumulative: Vec<u64> = fitness
            .iter()
            .map(|&f| {
                total += (f - floor).max(0) as u64;
                total
            })
            .collect();
        if total == 0 {
            cumulative = (1..=fitness.len() as u64).collect();
        }
        Roulette { cumulative }
    }

    /// The individual whose slice of the wheel holds `ticket` (`0 <= ticket < total()`).
    pub fn index_of(&self, ticket: u64) -> usize {
        self.cumulative.partition_point(|&c| c <= ticket)
    }

    pub fn total(&self) -> u64 {
        self.cumulative.last().copied().unwrap_or(0)
    }

    pub fn pick(&self, rng: &mut Pcg64) -> usize {
        self.index_of(rng.random_range(0..self.total()))
    }
}

/// Index of the best fitness, the earliest on ties (the elite).
pub fn best_index(fitness: &[i64]) -> usize {
    let mut best = 0;
    for (i, &f) in fitness.iter().enumerate() {
        if f > fitness[best] {
            best = i;
        }
    }
    best
}

/// Number of neighbouring pairs `(i, i + 1)` with equal fitness: the paper's diversity count.
pub fn adjacent_equal(fitness: &[i64]) -> usize {
    fitness.windows(2).filter(|w| w[0] == w[1]).count()
}

/// One item of a fixed chromosome's head: the control genes, then the start genes.
fn head_len(c: &FixedChromosome) -> usize {
    2 + c.start.len()
}

/// Single-point crossover of the head (coordinators, inhibitors, start genes): items at positions
/// `point..` are exchanged. `point` is in `0..=2 + start.len()`.
pub fn start_single_point(a: &mut FixedChromosome, b: &mut FixedChromosome, point: usize) {
    debug_assert!(point <= head_len(a) && a.start.len() == b.start.len());
    if point == 0 {
        std::mem::swap(&mut a.coordinators, &mut b.coordinators);
    }
    if point <= 1 {
        std::mem::swap(&mut a.inhibitors, &mut b.inhibitors);
    }
    let from = point.saturating_sub(2);
    a.start[from..].swap_with_slice(&mut b.start[from..]);
}

/// The iterative section as a circle: the arc from `first` (inclusive) forward to `second`
/// (exclusive), wrapping past the end, is exchanged. `first != second`, both in `0..len`.
pub fn circular_two_point(
    a: &mut FixedChromosome,
    b: &mut FixedChromosome,
    first: usize,
    second: usize,
) {
    let n = a.iterative.len();
    debug_assert!(n == b.iterative.len() && first < n && second < n && first != second);
    let mut i = first;
    while i != second {
        std::mem::swap(&mut a.iterative[i], &mut b.iterative[i]);
        i = (i + 1) % n;
    }
}

/// The crossover of Figure 12 with its points drawn: one point in the head, two on the circle.
pub fn fixed_crossover(
    a: &mut FixedChromosome,
    b: &mut FixedChromosome,
    start: bool,
    circular: bool,
    rng: &mut Pcg64,
) {
    if start {
        let point = rng.random_range(0..=head_len(a));
        start_single_point(a, b, point);
    }
    let n = a.iterative.len();
    if circular && n >= 2 {
        let first = rng.random_range(0..n);
        let second = (first + rng.random_range(1..n)) % n;
        circular_two_point(a, b, first, second);
    }
}

/// Exchanges the bits of `mask` between two words.
fn exchange_bits(a: &mut u32, b: &mut u32, mask: u32) {
    let diff = (*a ^ *b) & mask;
    *a ^= diff;
    *b ^= diff;
}

/// A mask for one member of a gene: half the time the whole member goes one way (a cross between
/// list members), otherwise a uniform mask of its bits (a cross within the number).
fn member_mask(bits: u32, rng: &mut Pcg64) -> u32 {
    let all = width_mask(bits);
    let draw = rng.random::<u32>();
    match draw & 3 {
        0 => 0,
        1 => all,
        _ => rng.random::<u32>() & all,
    }
}

/// Gene-by-gene crossover (Figure 13) with given masks, one per member: coordinators, inhibitors,
/// then for each start and iterative gene its activation and repetitions. Bits set in a mask are
/// exchanged between the two chromosomes.
pub fn gene_by_gene_with(a: &mut FixedChromosome, b: &mut FixedChromosome, masks: &[u32]) {
    let mut masks = masks.iter().copied();
    let mut next = || masks.next().unwrap_or(0);
    exchange_bits(&mut a.coordinators, &mut b.coordinators, next());
    exchange_bits(&mut a.inhibitors, &mut b.inhibitors, next());
    let genes = a
        .start
        .iter_mut()
        .zip(b.start.iter_mut())
        .chain(a.iterative.iter_mut().zip(b.iterative.iter_mut()));
    for (x, y) in genes {
        let (mut xa, mut ya) = (x.activation.0 as u32, y.activation.0 as u32);
        exchange_bits(&mut xa, &mut ya, next());
        let (mut xr, mut yr) = (x.repetitions as u32, y.repetitions as u32);
        exchange_bits(&mut xr, &mut yr, next());
        *x = Gene::new(Activation(xa as u16), xr as u8);
        *y = Gene::new(Activation(ya as u16), yr as u8);
    }
}

pub fn gene_by_gene(
    plan: BodyPlan,
    a: &mut FixedChromosome,
    b: &mut FixedChromosome,
    rng: &mut Pcg64,
) {
    let mut masks = vec![
        member_mask(coordinator_bits(plan), rng),
        member_mask(inhibitor_bits(plan), rng),
    ];
    for _ in 0..a.start.len() + a.iterative.len() {
        masks.push(member_mask(plan.activation_bits(), rng));
        masks.push(member_mask(8, rng));
    }
    gene_by_gene_with(a, b, &masks);
}

/// Gene-by-gene crossover of variable-length chromosomes: each pair of corresponding activations
/// (as far as the shorter list goes) is crossed by its mask.
pub fn variable_gene_by_gene_with(
    a: &mut VariableChromosome,
    b: &mut VariableChromosome,
    masks: &[u32],
) {
    let mut masks = masks.iter().copied();
    let pairs = a
        .start
        .iter_mut()
        .zip(b.start.iter_mut())
        .chain(a.iterative.iter_mut().zip(b.iterative.iter_mut()));
    for (x, y) in pairs {
        let (mut xa, mut ya) = (x.0 as u32, y.0 as u32);
        exchange_bits(&mut xa, &mut ya, masks.next().unwrap_or(0));
        *x = Activation(xa as u16);
        *y = Activation(ya as u16);
    }
}

pub fn variable_gene_by_gene(
    plan: BodyPlan,
    a: &mut VariableChromosome,
    b: &mut VariableChromosome,
    rng: &mut Pcg64,
) {
    let pairs = a.start.len().min(b.start.len()) + a.iterative.len().min(b.iterative.len());
    let masks: Vec<u32> = (0..pairs)
        .map(|_| member_mask(plan.activation_bits(), rng))
        .collect();
    variable_gene_by_gene_with(a, b, &masks);
}

/// Variable-length single-point crossover at non-corresponding points: `a[..pa] + b[pb..]` and
/// `b[..pb] + a[pa..]`.
pub fn variable_single_point(
    a: &mut Vec<Activation>,
    b: &mut Vec<Activation>,
    pa: usize,
    pb: usize,
) {
    let tail_a = a.split_off(pa);
    let tail_b = b.split_off(pb);
    a.extend(tail_b);
    b.extend(tail_a);
}

/// The activations of the arc of `len` items starting at `first` on the circle `list`.
fn arc(list: &[Activation], first: usize, len: usize) -> Vec<Activation> {
    (0..len).map(|k| list[(first + k) % list.len()]).collect()
}

/// `list` with its arc (`first`, `len`) replaced by `replacement`. An arc that wraps past the end is
/// replaced in place: as many replacement items as the arc had before the end go there, the rest
/// at the front. With equal lengths this is exactly the fixed-length circular exchange.
fn replace_arc(
    list: &[Activation],
    first: usize,
    len: usize,
    replacement: &[Activation],
) -> Vec<Activation> {
    let n = list.len();
    if first + len <= n {
        let mut out = list[..first].to_vec();
        out.extend_from_slice(replacement);
        out.extend_from_slice(&list[first + len..]);
        out
    } else {
        let before_end = n - first;
        let wrapped = first + len - n;
        let split = before_end.min(replacement.len());
        let mut out = replacement[split..].to_vec();
        out.extend_from_slice(&list[wrapped..first]);
        out.extend_from_slice(&replacement[..split]);
        out
    }
}

/// Variable-length circular crossover at non-corresponding points: the arc of `len_a` items from
/// `first_a` in `a` and the arc of `len_b` items from `first_b` in `b` change places.
pub fn variable_circular(
    a: &mut Vec<Activation>,
    b: &mut Vec<Activation>,
    (first_a, len_a): (usize, usize),
    (first_b, len_b): (usize, usize),
) {
    let arc_a = arc(a, first_a, len_a);
    let arc_b = arc(b, first_b, len_b);
    let new_a = replace_arc(a, first_a, len_a, &arc_b);
    let new_b = replace_arc(b, first_b, len_b, &arc_a);
    *a = new_a;
    *b = new_b;
}

/// Draws a uniform value in `low..=high`, or `None` if the range is empty.
fn draw_in(rng: &mut Pcg64, low: i64, high: i64) -> Option<usize> {
    (low <= high).then(|| rng.random_range(low..=high) as usize)
}

/// Variable-length crossover with drawn points, keeping both children within the length bounds:
/// the first point is uniform, the second uniform among those that keep both children in bounds
/// (such a point always exists for the start section, and almost always for the circle; when none
/// does the sections are left as they are).
pub fn variable_crossover(
    a: &mut VariableChromosome,
    b: &mut VariableChromosome,
    bounds: &VariableConfig,
    start: bool,
    circular: bool,
    rng: &mut Pcg64,
) {
    if start {
        let (la, lb, max) = (
            a.start.len() as i64,
            b.start.len() as i64,
            bounds.max_start as i64,
        );
        let pa = rng.random_range(0..=la);
        if let Some(pb) = draw_in(rng, (pa + lb - max).max(0), lb.min(max + pa - la)) {
            variable_single_point(&mut a.start, &mut b.start, pa as usize, pb);
        }
    }
    if circular && !a.iterative.is_empty() && !b.iterative.is_empty() {
        let (la, lb, max) = (
            a.iterative.len() as i64,
            b.iterative.len() as i64,
            bounds.max_iterative as i64,
        );
        let first_a = rng.random_range(0..la) as usize;
        let len_a = rng.random_range(0..=la);
        let low = 0.max(len_a + lb - max).max(len_a + 1 - la);
        let high = lb.min(len_a + max - la).min(lb + len_a - 1);
        if let Some(len_b) = draw_in(rng, low, high) {
            let first_b = rng.random_range(0..lb) as usize;
            variable_circular(
                &mut a.iterative,
                &mut b.iterative,
                (first_a, len_a as usize),
                (first_b, len_b),
            );
        }
    }
}

/// Rotates one leg's command (its two bits) by one step along the cycle: over the active iterative
/// genes (repetitions above 0) of a fixed chromosome, each takes the leg's bits of the gene before
/// it (`forward`) or after it. Every other leg and the repetitions stay. Returns whether anything
/// changed. (Improvement: a leg whose stroke is out of phase with its neighbours moves to the other
/// phase in one step, where single-bit changes must cross unstable stances.)
pub fn leg_shift(c: &mut FixedChromosome, leg: usize, forward: bool) -> bool {
    let active: Vec<usize> = (0..c.iterative.len())
        .filter(|&i| c.iterative[i].repetitions > 0)
        .collect();
    let words: Vec<u16> = active
        .iter()
        .map(|&i| c.iterative[i].activation.0)
        .collect();
    let shifted = shift_leg_words(&words, leg, forward);
    for (&i, &w) in active.iter().zip(&shifted) {
        c.iterative[i].activation = Activation(w);
    }
    shifted != words
}

/// Exchanges the roles of legs `a` and `b`: their commands in every gene, and their own control
/// genes (coordinators; eight-legged neighbour inhibitors; six-legged pair inhibitors follow the
/// legs, each pair keeping the lower-numbered leg as the one that may pull back). Returns whether
/// anything changed. (Improvement: two legs whose rhythms belong to each other's group swap in one
/// step.)
pub fn leg_swap(plan: BodyPlan, c: &mut FixedChromosome, a: usize, b: usize) -> bool {
    if a == b {
        return false;
    }
    let before = c.clone();
    for gene in c.start.iter_mut().chain(c.iterative.iter_mut()) {
        gene.activation = Activation(swap_fields(gene.activation.0 as u32, 2, a, b) as u16);
    }
    match plan {
        BodyPlan::Six => {
            c.coordinators = swap_fields(c.coordinators, 2, a, b);
            let mut inhibitors = 0u32;
            let image = |leg: usize| {
                if leg == a {
                    b
                } else if leg == b {
                    a
                } else {
                    leg
                }
            };
            for first in 0..6 {
                for second in first + 1..6 {
                    if c.inhibitors >> super::convert::pair_inhibitor_bit(first, second) & 1 == 1 {
                        let (x, y) = (image(first), image(second));
                        let (x, y) = (x.min(y), x.max(y));
                        inhibitors |= 1 << super::convert::pair_inhibitor_bit(x, y);
                    }
                }
            }
            c.inhibitors = inhibitors;
        }
        BodyPlan::Eight => {
            c.coordinators = swap_fields(c.coordinators, 4, a, b);
            c.inhibitors = swap_fields(c.inhibitors, 1, a, b);
        }
    }
    *c != before
}

/// `word` with its `width`-bit fields number `a` and `b` exchanged.
fn swap_fields(word: u32, width: u32, a: usize, b: usize) -> u32 {
    let mask = width_mask(width);
    let (sa, sb) = (width * a as u32, width * b as u32);
    let (fa, fb) = (word >> sa & mask, word >> sb & mask);
    (word & !(mask << sa) & !(mask << sb)) | fa << sb | fb << sa
}

/// Leg swap on a variable-length chromosome (its activations only).
pub fn variable_leg_swap(c: &mut VariableChromosome, a: usize, b: usize) -> bool {
    let mut changed = false;
    for act in c.start.iter_mut().chain(c.iterative.iter_mut()) {
        let new = Activation(swap_fields(act.0 as u32, 2, a, b) as u16);
        changed |= new != *act;
        *act = new;
    }
    changed
}

/// The same rotation on a variable-length chromosome's iterative section.
pub fn variable_leg_shift(c: &mut VariableChromosome, leg: usize, forward: bool) -> bool {
    let words: Vec<u16> = c.iterative.iter().map(|a| a.0).collect();
    let shifted = shift_leg_words(&words, leg, forward);
    for (a, &w) in c.iterative.iter_mut().zip(&shifted) {
        *a = Activation(w);
    }
    shifted != words
}

fn shift_leg_words(words: &[u16], leg: usize, forward: bool) -> Vec<u16> {
    let n = words.len();
    let mask = 0b11u16 << (2 * leg);
    (0..n)
        .map(|i| {
            let from = if forward {
                (i + n - 1) % n
            } else {
                (i + 1) % n
            };
            (words[i] & !mask) | (words[from] & mask)
        })
        .collect()
}

/// Mutation probabilities at the current temperature.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct MutationRates {
    pub replace: Probability,
    pub mutate: Probability,
    /// Repetitions move by one instead of having a bit flipped.
    pub repetition_step: bool,
    /// Probability per individual of one leg shift.
    pub leg_shift: Probability,
}

impl MutationRates {
    pub fn at(settings: &MutationConfig, temperature: f64) -> MutationRates {
        MutationRates {
            replace: if settings.gene_replace {
                settings.replace_rate.scaled(temperature)
            } else {
                Probability::ZERO
            },
            mutate: if settings.gene_mutate {
                settings.mutate_rate.scaled(temperature)
            } else {
                Probability::ZERO
            },
            repetition_step: settings.repetition_step,
            leg_shift: settings.leg_shift_rate.scaled(temperature),
        }
    }
}

/// Biased coins for the many small probabilities of mutation, four per 64-bit draw: a coin shows
/// heads when a 16-bit lane of the draw is below the probability in 65536ths.
#[derive(Default)]
struct Coins {
    lanes: u64,
    left: u32,
}

impl Coins {
    /// Heads with probability `threshold` / 65536.
    #[inline]
    fn toss(&mut self, rng: &mut Pcg64, threshold: u64) -> bool {
        if threshold == 0 {
            return false;
        }
        if self.left == 0 {
            self.lanes = rng.random::<u64>();
            self.left = 4;
        }
        let lane = self.lanes & 0xffff;
        self.lanes >>= 16;
        self.left -= 1;
        lane < threshold
    }
}

pub fn flip_one_bit(value: u32, bits: u32, rng: &mut Pcg64) -> u32 {
    value ^ 1 << rng.random_range(0..bits)
}

/// Gene mutate on a repetition count: one bit flipped (the paper), or with `step` one more or one
/// fewer (saturating at 0 and 255).
pub fn mutate_repetitions(repetitions: u8, step: bool, rng: &mut Pcg64) -> u8 {
    if step {
        if rng.random_bool(0.5) {
            repetitions.saturating_add(1)
        } else {
            repetitions.saturating_sub(1)
        }
    } else {
        flip_one_bit(repetitions as u32, 8, rng) as u8
    }
}

/// Gene replace and gene mutate on a fixed chromosome: every gene (the two control genes
/// included) may be replaced by a random gene; otherwise each of its parts may have one bit
/// flipped. Returns whether it changed anything (a replacement may rarely draw the same gene).
pub fn mutate_fixed(
    plan: BodyPlan,
    c: &mut FixedChromosome,
    rates: MutationRates,
    max_repetitions: u8,
    rng: &mut Pcg64,
) -> bool {
    let mut changed = false;
    let mut coins = Coins::default();
    let (replace, mutate, shift) = (
        rates.replace.in_65536ths(),
        rates.mutate.in_65536ths(),
        rates.leg_shift.in_65536ths(),
    );
    let control = [
        (&mut c.coordinators, coordinator_bits(plan)),
        (&mut c.inhibitors, inhibitor_bits(plan)),
    ];
    for (word, bits) in control {
        if coins.toss(rng, replace) {
            *word = rng.random::<u32>() & width_mask(bits);
            changed = true;
        } else if coins.toss(rng, mutate) {
            *word = flip_one_bit(*word, bits, rng);
            changed = true;
        }
    }
    for gene in c.start.iter_mut().chain(c.iterative.iter_mut()) {
        if coins.toss(rng, replace) {
            *gene = Gene::random(plan, max_repetitions, rng);
            changed = true;
            continue;
        }
        if coins.toss(rng, mutate) {
            let word = flip_one_bit(gene.activation.0 as u32, plan.activation_bits(), rng);
            gene.activation = Activation(word as u16);
            changed = true;
        }
        if coins.toss(rng, mutate) {
            let old = gene.repetitions;
            gene.repetitions = mutate_repetitions(old, rates.repetition_step, rng);
            changed |= gene.repetitions != old;
        }
    }
    if coins.toss(rng, shift) {
        let leg = rng.random_range(0..plan.legs());
        changed |= if rng.random_bool(0.5) {
            leg_shift(c, leg, rng.random_bool(0.5))
        } else {
            leg_swap(plan, c, leg, rng.random_range(0..plan.legs()))
        };
    }
    changed
}

/// Gene replace and gene mutate on a variable-length chromosome (its genes are activations).
pub fn mutate_variable(
    plan: BodyPlan,
    c: &mut VariableChromosome,
    rates: MutationRates,
    rng: &mut Pcg64,
) -> bool {
    let mut changed = false;
    let mut coins = Coins::default();
    let (replace, mutate, shift) = (
        rates.replace.in_65536ths(),
        rates.mutate.in_65536ths(),
        rates.leg_shift.in_65536ths(),
    );
    for a in c.start.iter_mut().chain(c.iterative.iter_mut()) {
        if coins.toss(rng, replace) {
            *a = random_activation(plan, rng);
            changed = true;
        } else if coins.toss(rng, mutate) {
            *a = Activation(flip_one_bit(a.0 as u32, plan.activation_bits(), rng) as u16);
            changed = true;
        }
    }
    if coins.toss(rng, shift) {
        let leg = rng.random_range(0..plan.legs());
        if rng.random_bool(0.5) {
            changed |= variable_leg_shift(c, leg, rng.random_bool(0.5));
        } else {
            changed |= variable_leg_swap(c, leg, rng.random_range(0..plan.legs()));
        }
    }
    changed
}

/// The temperature's state: the falling schedule restarts at `origin`; `heat` is what diversity
/// loss and model changes have added, decaying each generation.
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Temperature {
    pub origin: u64,
    pub heat: f64,
}

impl Temperature {
    pub fn new() -> Temperature {
        Temperature {
            origin: 0,
            heat: 0.0,
        }
    }

    /// The schedule: linear from `initial` at the origin to `last` at `horizon` generations later,
    /// `last` after that; plus the heat; capped at `max`.
    pub fn value(&self, settings: &TemperatureConfig, horizon: u64, generation: u64) -> f64 {
        let elapsed = generation.saturating_sub(self.origin) as f64;
        let progress = (elapsed / horizon as f64).min(1.0);
        let base = settings.initial * (1.0 - progress) + settings.last * progress;
        (base + self.heat).min(settings.max)
    }

    /// After a generation is evaluated: the heat decays, and rises with the fraction of adjacent
    /// individuals of equal fitness above the threshold.
    pub fn update(&mut self, settings: &TemperatureConfig, equal_pairs: usize, pairs: usize) {
        self.heat *= settings.heat_decay.get();
        if settings.diversity_feedback && pairs > 0 {
            let fraction = equal_pairs as f64 / pairs as f64;
            let excess = (fraction - settings.equal_fitness_threshold.get()).max(0.0);
            self.heat += settings.diversity_gain * excess;
        }
    }

    pub fn reheat(&mut self, amount: f64) {
        self.heat += amount;
    }
}

impl Default for Temperature {
    fn default() -> Self {
        Temperature::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cga::config::CgaSettings;
    use rand::SeedableRng;

    fn gene(n: u16) -> Gene {
        Gene::new(Activation(n), n as u8)
    }

    fn fixed(base: u16) -> FixedChromosome {
        FixedChromosome {
            coordinators: 0xA00 | base as u32,
            inhibitors: 0x100 | base as u32,
            start: smallvec::smallvec![gene(base)],
            iterative: (0..12).map(|i| gene(base + i)).collect(),
        }
    }

    #[test]
    fn roulette_is_proportional_to_fitness() {
        let wheel = Roulette::new(&[10, -5, 0, 30], SelectionScheme::Roulette);
        assert_eq!(wheel.total(), 40);
        let picks: Vec<usize> = [0, 9, 10, 39].iter().map(|&t| wheel.index_of(t)).collect();
        assert_eq!(picks, vec![0, 0, 3, 3]);
        let windowed = Roulette::new(&[10, -5, 0, 30], SelectionScheme::WindowedRoulette);
        // Weights 15, 0, 5 and 35 above the worst.
        assert_eq!(windowed.total(), 55);
        assert_eq!(windowed.index_of(15), 2);
        let flat = Roulette::new(&[-1, -1], SelectionScheme::Roulette);
        assert_eq!((flat.index_of(0), flat.index_of(1)), (0, 1));
    }

    #[test]
    fn elite_and_diversity_counts() {
        assert_eq!(best_index(&[3, 7, 7, 1]), 1);
        assert_eq!(adjacent_equal(&[3, 3, 7, 7, 7, 1]), 3);
    }

    #[test]
    fn start_single_point_swaps_the_tail_of_the_head() {
        let (mut a, mut b) = (fixed(0), fixed(100));
        start_single_point(&mut a, &mut b, 1);
        assert_eq!(a.coordinators, fixed(0).coordinators);
        assert_eq!(a.inhibitors, fixed(100).inhibitors);
        assert_eq!(a.start, fixed(100).start);
        assert_eq!(b.start, fixed(0).start);
        assert_eq!(a.iterative, fixed(0).iterative);
        let (mut a, mut b) = (fixed(0), fixed(100));
        start_single_point(&mut a, &mut b, 3);
        assert_eq!((a, b), (fixed(0), fixed(100)));
    }

    #[test]
    fn circular_crossover_swaps_exactly_the_arc() {
        let (mut a, mut b) = (fixed(0), fixed(100));
        circular_two_point(&mut a, &mut b, 10, 2);
        for i in 0..12 {
            let in_arc = [10, 11, 0, 1].contains(&i);
            let (from_a, from_b) = if in_arc { (100, 0) } else { (0, 100) };
            assert_eq!(a.iterative[i], gene(from_a + i as u16), "a {i}");
            assert_eq!(b.iterative[i], gene(from_b + i as u16), "b {i}");
        }
        assert_eq!(a.start, fixed(0).start);
        let (mut a, mut b) = (fixed(0), fixed(100));
        circular_two_point(&mut a, &mut b, 3, 5);
        let swapped: Vec<usize> = (0..12)
            .filter(|&i| a.iterative[i] != fixed(0).iterative[i])
            .collect();
        assert_eq!(swapped, vec![3, 4]);
    }

    #[test]
    fn gene_by_gene_crosses_whole_members_or_bits() {
        let (mut a, mut b) = (fixed(0), fixed(0x0F0));
        // Coordinators whole, inhibitors untouched, start activation low nibble, start reps whole.
        let masks = [u32::MAX, 0, 0x00F, 0xFF];
        gene_by_gene_with(&mut a, &mut b, &masks);
        assert_eq!(a.coordinators, fixed(0x0F0).coordinators);
        assert_eq!(a.inhibitors, fixed(0).inhibitors);
        assert_eq!(a.start[0].activation, Activation(0x000));
        assert_eq!(b.start[0].activation, Activation(0x0F0));
        assert_eq!(a.start[0].repetitions, 0xF0);
        assert_eq!(b.start[0].repetitions, 0x00);
        let (mut a, mut b) = (fixed(0x001), fixed(0x0F2));
        gene_by_gene_with(&mut a, &mut b, &[0, 0, 0x00F, 0]);
        assert_eq!(a.start[0].activation, Activation(0x002));
        assert_eq!(b.start[0].activation, Activation(0x0F1));
        // Iterative genes beyond the given masks are left alone.
        assert_eq!(a.iterative, fixed(0x001).iterative);
    }

    fn acts(list: &[u16]) -> Vec<Activation> {
        list.iter().map(|&w| Activation(w)).collect()
    }

    #[test]
    fn variable_crossover_at_non_corresponding_points_changes_lengths() {
        let (mut a, mut b) = (acts(&[1, 2, 3]), acts(&[7, 8, 9, 10, 11]));
        variable_single_point(&mut a, &mut b, 1, 4);
        assert_eq!((a, b), (acts(&[1, 11]), acts(&[7, 8, 9, 10, 2, 3])));
        let (mut a, mut b) = (acts(&[1, 2, 3, 4]), acts(&[7, 8, 9]));
        variable_circular(&mut a, &mut b, (1, 2), (0, 3));
        assert_eq!((a, b), (acts(&[1, 7, 8, 9, 4]), acts(&[2, 3])));
        // A wrapping arc is replaced where it was.
        let (mut a, mut b) = (acts(&[1, 2, 3, 4]), acts(&[7, 8, 9]));
        variable_circular(&mut a, &mut b, (3, 2), (1, 1));
        assert_eq!(a, acts(&[2, 3, 8]));
        assert_eq!(b, acts(&[7, 4, 1, 9]));
        // Equal arcs at corresponding points are the fixed-length exchange.
        let (mut a, mut b) = (acts(&[1, 2, 3, 4]), acts(&[5, 6, 7, 8]));
        variable_circular(&mut a, &mut b, (3, 2), (3, 2));
        assert_eq!((a, b), (acts(&[5, 2, 3, 8]), acts(&[1, 6, 7, 4])));
    }

    #[test]
    fn drawn_variable_crossover_stays_within_bounds() {
        let settings = CgaSettings::paper();
        let bounds = &settings.variable;
        let mut rng = Pcg64::seed_from_u64(5);
        let mut a = VariableChromosome::random(BodyPlan::Six, 4, 16, &mut rng);
        let mut b = VariableChromosome::random(BodyPlan::Six, 4, 16, &mut rng);
        let total = a.start.len() + b.start.len() + a.iterative.len() + b.iterative.len();
        let mut lengths = std::collections::BTreeSet::new();
        for _ in 0..2000 {
            variable_crossover(&mut a, &mut b, bounds, true, true, &mut rng);
            for c in [&a, &b] {
                assert!(c.start.len() <= bounds.max_start);
                assert!((1..=bounds.max_iterative).contains(&c.iterative.len()));
                lengths.insert(c.iterative.len());
            }
            // Crossover only moves genes between the two.
            let now = a.start.len() + b.start.len() + a.iterative.len() + b.iterative.len();
            assert_eq!(now, total);
        }
        assert!(lengths.len() > 5, "lengths vary: {lengths:?}");
    }

    #[test]
    fn mutation_changes_only_what_its_rates_allow() {
        let mut rng = Pcg64::seed_from_u64(9);
        let original = fixed(0);
        let mut c = original.clone();
        let none = MutationRates {
            replace: Probability::ZERO,
            mutate: Probability::ZERO,
            repetition_step: false,
            leg_shift: Probability::ZERO,
        };
        assert!(!mutate_fixed(BodyPlan::Six, &mut c, none, 255, &mut rng));
        assert_eq!(c, original);
        // Gene mutate alone flips exactly one bit in every part.
        let settings = crate::cga::config::CgaConfig {
            mutation: crate::cga::config::MutationConfig {
                gene_replace: false,
                mutate_rate: Probability::ONE,
                ..crate::cga::config::CgaConfig::default().mutation
            },
            ..Default::default()
        }
        .check()
        .unwrap();
        let all = MutationRates::at(&settings.mutation, 1.0);
        assert!(mutate_fixed(BodyPlan::Six, &mut c, all, 255, &mut rng));
        assert_eq!((c.coordinators ^ original.coordinators).count_ones(), 1);
        assert_eq!((c.inhibitors ^ original.inhibitors).count_ones(), 1);
        for (new, old) in c.iterative.iter().zip(&original.iterative) {
            assert_eq!((new.activation.0 ^ old.activation.0).count_ones(), 1);
            assert_eq!((new.repetitions ^ old.repetitions).count_ones(), 1);
            assert_eq!(new.activation.0 & !BodyPlan::Six.activation_mask(), 0);
        }
        // Gene replace at rate 1 replaces every gene by a random one (with repetitions in range).
        let always = MutationRates {
            replace: settings.mutation.mutate_rate,
            mutate: Probability::ZERO,
            repetition_step: false,
            leg_shift: Probability::ZERO,
        };
        let mut replaced = fixed(0);
        assert!(mutate_fixed(
            BodyPlan::Six,
            &mut replaced,
            always,
            3,
            &mut rng
        ));
        let changed = replaced
            .iterative
            .iter()
            .zip(&fixed(0).iterative)
            .filter(|(a, b)| a != b)
            .count();
        assert!(changed >= 10, "{changed} of 12 genes replaced");
        assert!(replaced.iterative.iter().all(|g| g.repetitions <= 3));
        let mut v = VariableChromosome {
            start: acts(&[0]),
            iterative: acts(&[0, 0, 0]),
        };
        assert!(mutate_variable(BodyPlan::Six, &mut v, always, &mut rng));
        assert_eq!(v.iterative.len(), 3);
        // The repetition step moves a count by exactly one, saturating.
        for _ in 0..20 {
            let r = mutate_repetitions(7, true, &mut rng);
            assert!(r == 6 || r == 8);
            assert!(mutate_repetitions(0, true, &mut rng) <= 1);
            assert_eq!((mutate_repetitions(7, false, &mut rng) ^ 7).count_ones(), 1);
        }
    }

    #[test]
    fn leg_shift_rotates_one_legs_commands_over_the_active_genes() {
        // Leg 1's bits (2, 3) differ per gene: 01, 10, 11 in the active genes 0, 2, 3.
        let genes = [
            Gene::new(Activation(0b0100 | 0x800), 2),
            Gene::new(Activation(0b1111_0000), 0),
            Gene::new(Activation(0b1000), 1),
            Gene::new(Activation(0b1100 | 0x001), 3),
        ];
        let mut c = FixedChromosome {
            coordinators: 0,
            inhibitors: 0,
            start: smallvec::smallvec![],
            iterative: genes.iter().copied().collect(),
        };
        assert!(leg_shift(&mut c, 1, true));
        let leg1: Vec<u16> = c
            .iterative
            .iter()
            .map(|g| g.activation.0 >> 2 & 0b11)
            .collect();
        // Forward: each active gene takes the previous active gene's command (the idle gene 1 is
        // skipped and keeps its own).
        assert_eq!(leg1, vec![0b11, 0b00, 0b01, 0b10]);
        // Other legs and the repetitions are untouched.
        for (new, old) in c.iterative.iter().zip(&genes) {
            assert_eq!(new.activation.0 & !0b1100, old.activation.0 & !0b1100);
            assert_eq!(new.repetitions, old.repetitions);
        }
        assert!(leg_shift(&mut c, 1, false));
        assert_eq!(c.iterative.as_slice(), genes);
        // Identical commands in every active gene: nothing to shift.
        assert!(!leg_shift(&mut c, 3, true));
        let mut v = VariableChromosome {
            start: acts(&[0]),
            iterative: acts(&[0b01, 0b10, 0b00]),
        };
        assert!(variable_leg_shift(&mut v, 0, true));
        assert_eq!(v.iterative, acts(&[0b00, 0b01, 0b10]));
    }

    #[test]
    fn leg_swap_exchanges_two_legs_everywhere() {
        // Eight legs: leg 0 pushes (10), leg 3 swings (01); coordinators and inhibitors per leg.
        let a = Activation(0b10 | 0b01 << 6);
        let mut c = FixedChromosome {
            coordinators: 0x5 | 0xA << 12,
            inhibitors: 0b0000_0001,
            start: smallvec::smallvec![Gene::new(a, 1)],
            iterative: smallvec::smallvec![Gene::new(a, 2)],
        };
        assert!(leg_swap(BodyPlan::Eight, &mut c, 0, 3));
        let swapped = Activation(0b01 | 0b10 << 6);
        assert_eq!(c.start[0], Gene::new(swapped, 1));
        assert_eq!(c.iterative[0], Gene::new(swapped, 2));
        assert_eq!(c.coordinators, 0xA | 0x5 << 12);
        assert_eq!(c.inhibitors, 0b0000_1000);
        // Six legs: the pair inhibitor (0, 2) becomes (2, 4) when legs 0 and 4 swap.
        let mut six = FixedChromosome {
            coordinators: 0b01,
            inhibitors: 1 << crate::cga::convert::pair_inhibitor_bit(0, 2),
            start: smallvec::smallvec![],
            iterative: smallvec::smallvec![Gene::new(Activation(0b11), 1)],
        };
        assert!(leg_swap(BodyPlan::Six, &mut six, 0, 4));
        assert_eq!(
            six.inhibitors,
            1 << crate::cga::convert::pair_inhibitor_bit(2, 4)
        );
        assert_eq!(six.coordinators, 0b01 << 8);
        assert_eq!(six.iterative[0].activation, Activation(0b11 << 8));
        assert!(!leg_swap(BodyPlan::Six, &mut six, 2, 2));
    }

    #[test]
    fn temperature_falls_with_generations_and_rises_with_equal_neighbours() {
        let settings = CgaSettings::paper();
        let t = &settings.temperature;
        let mut temperature = Temperature::new();
        assert_eq!(temperature.value(t, 2000, 0), t.initial);
        assert!((temperature.value(t, 2000, 1000) - (t.initial + t.last) / 2.0).abs() < 1e-12);
        assert_eq!(temperature.value(t, 2000, 2000), t.last);
        assert_eq!(temperature.value(t, 2000, 5000), t.last);
        // Few equal neighbours: no heat.
        temperature.update(t, 5, 63);
        assert_eq!(temperature.heat, 0.0);
        // A converged population heats up, and the heat decays once diversity returns.
        temperature.update(t, 63, 63);
        let hot = temperature.value(t, 2000, 2000);
        assert!(hot > t.last);
        temperature.update(t, 0, 63);
        assert!(temperature.value(t, 2000, 2000) < hot);
    }
}

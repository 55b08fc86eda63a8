//! The fast evaluation kernel: the same moves and scores as [`Model::step`], with the legs taken in
//! pairs (the two legs of a segment) and the score looked up in one dense table.
//!
//! Each pair's table maps (pair state, the pair's four actuator bits) to the next pair state and
//! an additive `key`: the pair's grounded bits and its grounded feet's backward movements in
//! separate bit fields (stance | right sum + offset | left sum + offset), so that the keys of all
//! pairs add up to the move's whole key. A move is then one load and two adds per pair, and the
//! score is either one load from a dense table indexed by the key (when the displacements are
//! coarse enough for it to be small; scores are then held in units of their greatest common
//! divisor so they fit 32 bits, and the total is multiplied back) or the reference formula on the
//! key's fields. Every result is exactly that of the reference step. Capabilities whose pair
//! tables would be too large get no kernel and evaluate with the reference step.

use super::{GROUNDED_BIT, Model, StanceScore, Transition};
use crate::activation::Activation;
use crate::body::BodyPlan;

/// Largest pair table (entries of 8 bytes) and score table (entries of 4 bytes) the kernel builds.
const MAX_PAIR_ENTRIES: usize = 1 << 16;
const MAX_SCORE_ENTRIES: usize = 1 << 18;

/// Most pairs (eight legs).
pub(super) const MAX_PAIRS: usize = 4;

/// The kernel's robot state: per pair, the first entry of its current state's row.
pub(super) type PairState = [u32; MAX_PAIRS];

/// Where the key keeps its fields: left sum (plus offset) in the low `right_shift` bits, right sum
/// (plus offset) above it up to `stance_shift`, the stance above that.
#[derive(Copy, Clone, Debug)]
struct KeyFields {
    right_shift: u32,
    stance_shift: u32,
    right_offset: i64,
    left_offset: i64,
    /// Ticks per displacement unit of the sums.
    unit: i64,
}

impl KeyFields {
    /// The reference score of a move from its key.
    #[inline(always)]
    fn score(&self, scores: &[StanceScore], key: i64) -> i64 {
        let stance = (key >> self.stance_shift) as usize;
        let right = ((key >> self.right_shift)
            & ((1 << (self.stance_shift - self.right_shift)) - 1))
            - self.right_offset;
        let left = (key & ((1 << self.right_shift) - 1)) - self.left_offset;
        score_ticks(&scores[stance], right * self.unit, left * self.unit)
    }
}

#[derive(Copy, Clone, Debug, Default)]
struct PairEntry {
    key: i64,
    /// The same for the move's early part (model version 2): the pair's grounded bits before the
    /// move and its feet's early backward movements.
    early_key: i64,
    /// First entry of the next state's row (the row's 16 entries are the 16 actions); top bits:
    /// the pair's grounded legs (bit 30 the right leg, bit 31 the left), for the inhibitors.
    next_row: u32,
}

const ROW_MASK: u32 = (1 << 30) - 1;

#[derive(Clone, Debug)]
pub(super) struct Kernel {
    pairs: usize,
    /// All pairs' rows, padded to a power of two so `index & entry_mask` needs no bounds check.
    entries: Vec<PairEntry>,
    entry_mask: usize,
    /// Score by key, in `score_unit` ticks, when small enough (empty otherwise).
    scores: Vec<i32>,
    /// The early part's score by early key, likewise (empty when the model has no early part).
    early_scores: Vec<i32>,
    /// Whether the model has an early part (version 2).
    has_early: bool,
    score_unit: i64,
    /// Per stance, the multipliers of the reference formula (for keys without a dense table),
    /// with the right and left multipliers already times the displacement unit.
    stance_scores: Vec<StanceScore>,
    /// The same for the early part, by the stance before the move.
    early_stance_scores: Vec<StanceScore>,
    fields: KeyFields,
    /// Added to the sum of the pairs' keys (offsets that make the side sums non-negative).
    key_base: i64,
    initial: PairState,
    /// Per stance, the vertical-actuator bits a neighbour inhibitor blocks (see `StanceScore`).
    blocked_lift_bits: Vec<u16>,
    /// Per row (entry index / 16), the grounded bits of its state (right leg bit 0, left bit 1).
    row_stance: Vec<u8>,
}

fn gcd(a: i64, b: i64) -> i64 {
    let (mut a, mut b) = (a.unsigned_abs(), b.unsigned_abs());
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a as i64
}

impl Kernel {
    /// The kernel for a model, or `None` when its tables would be too large.
    pub(super) fn build(model: &Model) -> Option<Kernel> {
        // Version 3's score is not a function of per-side sums: it has no kernel (yet) and
        // evaluates with the reference step.
        if model.tables.transit.is_some() {
            return None;
        }
        let legs = model.tables.plan.legs();
        let pairs = legs / 2;
        let leg_rows = |leg: usize| {
            let base = model.tables.leg_base_row[leg] as usize * 4;
            &model.tables.transitions[base..base + model.leg_states(leg) * 4]
        };
        let unit = (0..legs)
            .flat_map(|leg| {
                leg_rows(leg)
                    .iter()
                    .flat_map(|t| [t.grounded_displacement as i64, t.early_displacement as i64])
            })
            .fold(0, gcd)
            .max(1);
        // Largest |sum of displacements| of either part per side, in units.
        let mut reach = [0i64; 2];
        for leg in 0..legs {
            reach[leg % 2] += leg_rows(leg)
                .iter()
                .map(|t| {
                    (t.grounded_displacement as i64 / unit)
                        .abs()
                        .max((t.early_displacement as i64 / unit).abs())
                })
                .max()
                .unwrap_or(0);
        }
        let bits = |span: i64| 64 - (span as u64).leading_zeros();
        let right_shift = bits(2 * reach[1] + 1);
        let stance_shift = right_shift + bits(2 * reach[0] + 1);
        if stance_shift as usize + legs > 62 {
            return None;
        }
        let fields = KeyFields {
            right_shift,
            stance_shift,
            right_offset: reach[0],
            left_offset: reach[1],
            unit,
        };
        let key_base = (reach[0] << right_shift) + reach[1];

        // Dense tables of scores in units of their common divisor, where they are small enough.
        let score_len = 1usize << (stance_shift as usize + legs);
        let scores = if score_len <= MAX_SCORE_ENTRIES {
            let mut tables = vec![&model.tables.stance_scores[..]];
            if model.has_early {
                tables.push(&model.tables.early_scores[..]);
            }
            dense_scores(&tables, &fields, reach, legs, score_len).map(|(mut tables, unit)| {
                let early = if model.has_early {
                    tables.pop().unwrap_or_default()
                } else {
                    Vec::new()
                };
                (tables.pop().unwrap_or_default(), early, unit)
            })
        } else {
            None
        };
        let (scores, early_scores, score_unit) = scores.unwrap_or((Vec::new(), Vec::new(), 1));

        let key_of = |leg: usize, t: &Transition| -> i64 {
            let grounded = (t.next_row_grounded >> 31) as i64;
            let displacement = t.grounded_displacement as i64 / unit;
            (grounded << leg << stance_shift)
                + if leg.is_multiple_of(2) {
                    displacement << right_shift
                } else {
                    displacement
                }
        };
        let early_key_of = |leg: usize, grounded_before: u8, t: &Transition| -> i64 {
            let displacement = t.early_displacement as i64 / unit;
            ((grounded_before as i64) << leg << stance_shift)
                + if leg.is_multiple_of(2) {
                    displacement << right_shift
                } else {
                    displacement
                }
        };
        let mut entries: Vec<PairEntry> = Vec::new();
        let mut row_stance: Vec<u8> = Vec::new();
        let grounded_at = |leg: usize, local: usize| {
            let v = local / model.tables.horizontal[leg].len();
            (model.tables.vertical[leg].positions[v] <= 0) as u8
        };
        // Per leg and (state, action): the next state's index within the leg, whether it is
        // grounded, and the move's parts of the key and of the early key.
        let leg_moves = |leg: usize| -> Vec<(usize, u32, i64, i64)> {
            leg_rows(leg)
                .iter()
                .enumerate()
                .map(|(index, t)| {
                    let next =
                        (t.next_row_grounded & !GROUNDED_BIT) - model.tables.leg_base_row[leg];
                    let early = early_key_of(leg, grounded_at(leg, index / 4), t);
                    (
                        next as usize,
                        t.next_row_grounded >> 31,
                        key_of(leg, t),
                        early,
                    )
                })
                .collect()
        };
        let mut initial = [0u32; MAX_PAIRS];
        for (pair, slot) in initial.iter_mut().enumerate().take(pairs) {
            let (right, left) = (2 * pair, 2 * pair + 1);
            let (right_states, left_states) = (model.leg_states(right), model.leg_states(left));
            if right_states * left_states * 16 > MAX_PAIR_ENTRIES {
                return None;
            }
            let base = entries.len() as u32;
            *slot = base;
            let (right_moves, left_moves) = (leg_moves(right), leg_moves(left));
            entries.reserve(right_states * left_states * 16);
            for r in 0..right_states {
                for l in 0..left_states {
                    row_stance.push(grounded_at(right, r) | grounded_at(left, l) << 1);
                    for action in 0..16 {
                        let (next_r, grounded_r, key_r, early_r) =
                            right_moves[r * 4 + (action & 3)];
                        let (next_l, grounded_l, key_l, early_l) =
                            left_moves[l * 4 + (action >> 2)];
                        let next_row = base + ((next_r * left_states + next_l) * 16) as u32;
                        entries.push(PairEntry {
                            next_row: next_row | grounded_r << 30 | grounded_l << 31,
                            key: key_r + key_l,
                            early_key: early_r + early_l,
                        });
                    }
                }
            }
        }
        if entries.len() > ROW_MASK as usize {
            return None;
        }
        let entry_mask = entries.len().next_power_of_two() - 1;
        entries.resize(entry_mask + 1, PairEntry::default());
        Some(Kernel {
            pairs,
            entries,
            entry_mask,
            scores,
            early_scores,
            has_early: model.has_early,
            score_unit,
            stance_scores: model.tables.stance_scores.clone(),
            early_stance_scores: model.tables.early_scores.clone(),
            fields,
            key_base,
            initial,
            blocked_lift_bits: model
                .tables
                .stance_scores
                .iter()
                .map(|s| s.blocked_lift_bits)
                .collect(),
            row_stance,
        })
    }

    /// Whether scores come from the dense table.
    pub(super) fn is_dense(&self) -> bool {
        !self.scores.is_empty()
    }

    pub(super) fn initial(&self) -> PairState {
        self.initial
    }

    /// Runs a sequence from `state`; returns the summed score in ticks.
    #[inline]
    pub(super) fn run(
        &self,
        plan: BodyPlan,
        state: &mut PairState,
        sequence: &[Activation],
        inhibitor_bits: u16,
    ) -> i64 {
        macro_rules! run {
            ($pairs:literal, $early:literal) => {
                match (inhibitor_bits == 0, self.is_dense()) {
                    (true, true) => {
                        self.run_pairs::<$pairs, false, true, $early>(state, sequence, 0)
                    }
                    (false, true) => self.run_pairs::<$pairs, true, true, $early>(
                        state,
                        sequence,
                        inhibitor_bits,
                    ),
                    (true, false) => {
                        self.run_pairs::<$pairs, false, false, $early>(state, sequence, 0)
                    }
                    (false, false) => self.run_pairs::<$pairs, true, false, $early>(
                        state,
                        sequence,
                        inhibitor_bits,
                    ),
                }
            };
        }
        match (plan, self.has_early) {
            (BodyPlan::Six, false) => run!(3, false),
            (BodyPlan::Six, true) => run!(3, true),
            (BodyPlan::Eight, false) => run!(4, false),
            (BodyPlan::Eight, true) => run!(4, true),
        }
    }

    /// The loop, specialised by pair count, by whether inhibitors can act (without them the
    /// stance is not needed from one move to the next, only the keys) and by whether scores come
    /// from the dense table (in `score_unit` ticks) or the formula (in ticks), and by whether the
    /// move has an early part (model version 2).
    #[inline(always)]
    fn run_pairs<const PAIRS: usize, const INHIBIT: bool, const DENSE: bool, const EARLY: bool>(
        &self,
        state: &mut PairState,
        sequence: &[Activation],
        inhibitor_bits: u16,
    ) -> i64 {
        debug_assert_eq!(PAIRS, self.pairs);
        let entries = &self.entries[..=self.entry_mask];
        let scores = &self.scores[..];
        let score_mask = scores.len().wrapping_sub(1);
        let early_scores = &self.early_scores[..];
        let early_mask = early_scores.len().wrapping_sub(1);
        let blocked = &self.blocked_lift_bits[..1 << (2 * PAIRS)];
        let mut rows: [u32; PAIRS] = std::array::from_fn(|pair| state[pair]);
        let mut current_stance = if INHIBIT { self.stance_of(&rows) } else { 0 };
        let mut total = 0i64;
        for &activation in sequence {
            let word = if INHIBIT {
                let stance_index = current_stance as usize & ((1 << (2 * PAIRS)) - 1);
                activation.0 & !(blocked[stance_index] & inhibitor_bits)
            } else {
                activation.0
            } as usize;
            let mut key = self.key_base;
            let mut early_key = self.key_base;
            let mut new_stance = 0u32;
            for (pair, row) in rows.iter_mut().enumerate() {
                let action = (word >> (4 * pair)) & 15;
                let entry = entries[(*row as usize + action) & self.entry_mask];
                *row = entry.next_row & ROW_MASK;
                key += entry.key;
                if EARLY {
                    early_key += entry.early_key;
                }
                if INHIBIT {
                    new_stance |= (entry.next_row >> 30) << (2 * pair);
                }
            }
            if INHIBIT {
                current_stance = new_stance as u16;
            }
            total += if DENSE {
                scores[key as usize & score_mask] as i64
            } else {
                self.fields.score(&self.stance_scores, key)
            };
            if EARLY {
                total += if DENSE {
                    early_scores[early_key as usize & early_mask] as i64
                } else {
                    self.fields.score(&self.early_stance_scores, early_key)
                };
            }
        }
        state[..PAIRS].copy_from_slice(&rows);
        if DENSE {
            total * self.score_unit
        } else {
            total
        }
    }

    /// The grounded legs of a state.
    fn stance_of<const PAIRS: usize>(&self, rows: &[u32; PAIRS]) -> u16 {
        rows.iter().enumerate().fold(0u16, |stance, (pair, &row)| {
            stance | (self.row_stance[row as usize >> 4] as u16) << (2 * pair)
        })
    }
}

/// The dense score tables (one per table of stance scores: the late and, in version 2, the early
/// part of a move), in units of one divisor of every score, or `None` if a score does not fit 32
/// bits in those units. The divisor is the greatest common divisor of the formula's terms
/// (`score_ticks`: the three multipliers times the displacement unit, and the balance), which
/// divides every score since a score is an integer combination of them; each entry is then the
/// formula on the divided terms, with no division per entry (the tables are rebuilt on every
/// model change and have up to 2^18 entries). Keys outside the fields' ranges never occur and
/// keep 0.
fn dense_scores(
    tables: &[&[StanceScore]],
    fields: &KeyFields,
    reach: [i64; 2],
    legs: usize,
    score_len: usize,
) -> Option<(Vec<Vec<i32>>, i64)> {
    let score_unit = tables
        .iter()
        .flat_map(|table| table.iter())
        .flat_map(|s| {
            [
                s.forward_multiplier * fields.unit,
                s.right_multiplier * fields.unit,
                s.left_multiplier * fields.unit,
                s.balance_ticks,
            ]
        })
        .fold(0, gcd)
        .max(1);
    let mut dense = Vec::with_capacity(tables.len());
    for stance_scores in tables {
        dense.push(dense_table(
            stance_scores,
            fields,
            reach,
            legs,
            score_len,
            score_unit,
        )?);
    }
    Some((dense, score_unit))
}

/// One table of `dense_scores`, in `score_unit` ticks.
fn dense_table(
    stance_scores: &[StanceScore],
    fields: &KeyFields,
    reach: [i64; 2],
    legs: usize,
    score_len: usize,
    score_unit: i64,
) -> Option<Vec<i32>> {
    let mut scores = vec![0i32; score_len];
    for (stance, score) in stance_scores.iter().enumerate().take(1 << legs) {
        let in_units = StanceScore {
            forward_multiplier: score.forward_multiplier * fields.unit / score_unit,
            right_multiplier: score.right_multiplier * fields.unit / score_unit,
            left_multiplier: score.left_multiplier * fields.unit / score_unit,
            balance_ticks: score.balance_ticks / score_unit,
            blocked_lift_bits: 0,
        };
        for right in 0..=2 * reach[0] {
            let row = ((stance as i64) << fields.stance_shift) | (right << fields.right_shift);
            for left in 0..=2 * reach[1] {
                let entry = score_ticks(
                    &in_units,
                    right - fields.right_offset,
                    left - fields.left_offset,
                );
                scores[(row | left) as usize] = i32::try_from(entry).ok()?;
            }
        }
    }
    Some(scores)
}

/// The reference score of one part of a move (step 5), in ticks.
pub(super) fn score_ticks(score: &StanceScore, right_sum: i64, left_sum: i64) -> i64 {
    let asymmetry = (right_sum * score.right_multiplier - left_sum * score.left_multiplier).abs();
    (right_sum + left_sum) * score.forward_multiplier - asymmetry - score.balance_ticks
}

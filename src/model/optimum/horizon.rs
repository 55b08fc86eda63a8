//! The finite-horizon optimum: the best total score over exactly `moves` moves from the relaxed
//! state (the CGA's fitness, docs/model.md section 7), which can exceed the long-run optimum by
//! what the start transient gains. Backward dynamic programming on the same quotient state graph
//! as policy iteration: `value_k(s) = max_a [score(s, a) + value_{k-1}(next(s, a))]`, `value_0 = 0`,
//! exact in integers. docs/optimum.md ("The 100-move optimum") explains the shortcut that stops
//! once the value functions repeat up to a constant, and how the long-run optimum is read off
//! that repetition.

use super::{
    Gain, Graph, NotExact, OptimumError, OptimumLimits, RewardArithmetic, RewardTable, Rewards,
    StopHook, split_states,
};
use crate::gait::Gait;
use crate::model::{Evaluation, Model};
use std::sync::atomic::{AtomicU32, Ordering};

/// Most values (solved states times computed layers `value_k`) [`solve_horizon`] keeps; beyond
/// it the answer is `NotExact::TooManyValues`. Each costs 10 bytes (the value and the best move's
/// activation; its next state is found again from the graph), so the limit is 40 MiB. Eight legs
/// at the paper model's defaults need 6,561 states times at most `moves + 1` layers.
pub const MAX_HORIZON_CELLS: u64 = 1 << 22;

/// The best total over a fixed number of moves from the relaxed state.
#[derive(Clone, Debug)]
pub struct HorizonOptimum {
    /// The best total score in ticks over `evaluation.moves` moves; its `fitness()` is the best
    /// fitness [`Model::evaluate_sections`] can give over that many moves.
    pub evaluation: Evaluation,
    /// A gait scoring exactly that over that many moves (without neighbour inhibitors): an
    /// optimal activation sequence as the start section, continued by a shortest path into the
    /// long-run witness's cycle, which is the iterative section. The robot walks the gait for as
    /// long as it is published, so what follows the horizon's last move must be the best cycle
    /// too, not the repeated end of the horizon (which lost 10 % to 17 % in the long run).
    pub witness: Gait,
    /// Solved states (as in [`super::Optimum::solved_states`]).
    pub solved_states: u64,
    /// Value functions computed: `moves`, or fewer when they started to repeat.
    pub layers: u32,
    /// When `value_layers = value_{layers - period} + period_ticks` everywhere, every later layer
    /// repeats too: the period in moves and the ticks it adds.
    pub repetition: Option<(u32, i64)>,
    /// How many blocks of moves the layers scanned, of how many they visited (docs/optimum.md,
    /// "Blocks that cannot win").
    pub blocks: BlockCounts,
    /// The long-run optimum: read off the repetition when there is one (see
    /// [`long_run_from_repetition`]), the same gain policy iteration finds without one of its
    /// passes; found by policy iteration on the same graph otherwise.
    pub long_run: super::Optimum,
}

/// Blocks of moves (one combination of the outer legs' outcomes with every inner entry) over all
/// layers of a solve.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct BlockCounts {
    /// Blocks whose moves were scored.
    pub scanned: u64,
    /// Blocks visited, scanned or skipped: every state's blocks at every layer.
    pub visited: u64,
}

/// A gait the 100-move solver offers before it is done: after `layers` value functions, layer
/// `layers`'s best moves until `layers` moves are left, then the exact last layers' best moves,
/// then layer `layers`'s best moves again, until and around the loop they settle into. Not
/// optimal, but usually within a percent of it after a few layers (docs/optimum.md, "Interim
/// gaits").
#[derive(Clone, Debug)]
pub struct Interim {
    pub layers: u32,
    pub gait: Gait,
    /// The gait's score over the horizon, as [`Model::evaluate_sections`] gives it.
    pub evaluation: Evaluation,
}

/// Upper bounds on the answer from the layers computed so far (docs/optimum.md, "Bounds during the
/// solve"): no gait scores more than `horizon` over the horizon, and none averages more than
/// `long_run` in the long run.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct SolveBound {
    pub layers: u32,
    pub horizon: Evaluation,
    pub long_run: Gain,
}

impl SolveBound {
    /// Each figure the lower of the two (both hold), at the later layer count.
    fn tightest(&self, other: &SolveBound) -> SolveBound {
        SolveBound {
            layers: self.layers.max(other.layers),
            horizon: std::cmp::min_by_key(self.horizon, other.horizon, |e| e.total_ticks),
            long_run: std::cmp::min_by(self.long_run, other.long_run, Gain::cmp_exact),
        }
    }

    /// The same figures as `other` (whatever the layer count).
    fn same_figures(&self, other: &SolveBound) -> bool {
        (self.horizon, self.long_run) == (other.horizon, other.long_run)
    }
}

/// What the 100-move solver reports before its answer.
#[derive(Clone, Debug)]
pub enum Progress {
    /// An interim gait that beats every one before it.
    Interim(Interim),
    /// Bounds tighter than the ones before (each figure the lowest so far; at least one lower).
    Bound(SolveBound),
}

/// Called with the solver's progress: each interim gait that beats the ones before it, and each
/// tighter bound.
pub type ProgressHook<'a> = &'a mut dyn FnMut(Progress);

/// Periods the bounds during the solve try: the catalogue's values repeat with periods up to 18.
const MAX_BOUND_PERIOD: usize = 32;

/// Most moves an interim gait's settling walk takes before the interim is skipped: loops of a
/// layer's best moves are short (at most 18 moves on the catalogue's models), and each step scans
/// a state's moves.
const MAX_SETTLING_MOVES: usize = 1024;

impl HorizonOptimum {
    /// The best fitness over the horizon, comparable to [`Evaluation::fitness`].
    pub fn fitness(&self) -> f64 {
        self.evaluation.fitness()
    }
}

/// The exact best total over `moves` moves from the relaxed state, with a witness gait;
/// `Ok(Err(reason))` when the state graph is beyond the limits (as for [`super::solve_exact`]) or
/// the values kept would exceed [`MAX_HORIZON_CELLS`].
pub fn solve_horizon(
    model: &Model,
    moves: u32,
    limits: &OptimumLimits,
) -> Result<Result<HorizonOptimum, NotExact>, OptimumError> {
    solve_horizon_with(model, moves, limits, Shortcuts::ALL, &|| false, None, None)
}

/// [`solve_horizon`], abandoned with [`OptimumError::Stopped`] as soon as `stop` says so, handing
/// `progress` each interim gait that beats the ones before it and each tighter bound.
pub fn solve_horizon_unless(
    model: &Model,
    moves: u32,
    limits: &OptimumLimits,
    stop: StopHook,
    progress: Option<ProgressHook>,
) -> Result<Result<HorizonOptimum, NotExact>, OptimumError> {
    solve_horizon_with(model, moves, limits, Shortcuts::ALL, stop, progress, None)
}

/// [`solve_horizon_unless`] for a caller that has the model's long-run optimum already (`gaitd
/// optimum` runs policy iteration for its own figure): when the layers do not repeat within the
/// horizon, `long_run` is the answer's long-run optimum instead of a second policy iteration on
/// the same graph, which would find the same one.
pub fn solve_horizon_given_long_run(
    model: &Model,
    moves: u32,
    limits: &OptimumLimits,
    stop: StopHook,
    progress: Option<ProgressHook>,
    long_run: &super::Optimum,
) -> Result<Result<HorizonOptimum, NotExact>, OptimumError> {
    solve_horizon_with(
        model,
        moves,
        limits,
        Shortcuts::ALL,
        stop,
        progress,
        Some(long_run),
    )
}

/// What a layer may use to skip blocks of moves that cannot win (docs/optimum.md, "Blocks that
/// cannot win"): the memory of each block's last scan, every value function so far, the block of
/// each state's best move one layer back, and the growth bounds since each remembered layer.
struct Skipping<'a> {
    blocks: &'a BlockMemory,
    /// `value_0` to `value_{layer - 1}`.
    values: &'a [Vec<i64>],
    /// The block of each state's best move at `layer - 1`.
    best_block: &'a [u16],
    growth: &'a Growth,
    layer: usize,
}

/// The blocks of moves of every state, and what the last scan of each found. A block is one
/// combination of the outer legs' outcomes with every inner entry (the moves
/// [`Graph::for_each_move_group`] visits together); the blocks of a state depend only on its outer
/// legs' digits, so they are listed once per outer digit combination, in the odometer's order
/// (ties keep the first move enumerated, as without skipping).
struct BlockMemory {
    /// Per outer digit combination `o`: its blocks are `bases[offsets[o]..offsets[o + 1]]`.
    offsets: Vec<u32>,
    bases: Vec<super::Outcome>,
    /// Per block: the outer digits of the states its moves lead to (`base.next / inner_span`).
    groups: Vec<u32>,
    blocks_per_state: usize,
    /// The first layer's block bests, when the scores come from the reward tables.
    first_layer: Option<FirstLayer>,
    /// Per state and block: the layer it was last scanned at and how far its best move fell below
    /// the state's best there, saturated, packed `layer << 16 | gap` (0: never scanned).
    entries: Vec<AtomicU32>,
}

/// Most entries a [`BlockMemory`] may hold (4 bytes each, 32 MiB): beyond it every block is
/// scanned every layer.
const MAX_BLOCK_MEMORY: usize = 1 << 23;

/// Most blocks listed over all outer digit combinations (28 bytes each).
const MAX_BLOCK_BASES: usize = 1 << 18;

/// Most entries of a [`FirstLayer`] table (16 bytes each, 16 MiB); six legs need at most 317,000.
const MAX_FIRST_LAYER: usize = 1 << 20;

/// How many layers back a remembered scan may be used: older ones are scanned again.
const BLOCK_MEMORY_LAYERS: usize = 64;

impl BlockMemory {
    fn for_graph(graph: &Graph, moves: u32) -> Option<BlockMemory> {
        if moves > u16::MAX as u32 {
            return None;
        }
        let outer_span = graph.states / graph.inner_span;
        let blocks_per_state = graph.blocks_per_state();
        let entries = graph.states.checked_mul(blocks_per_state)?;
        if entries > MAX_BLOCK_MEMORY || outer_span.checked_mul(blocks_per_state)? > MAX_BLOCK_BASES
        {
            return None;
        }
        let mut offsets = vec![0u32];
        let mut bases = Vec::new();
        for outer in 0..outer_span {
            graph.for_each_move_group(outer * graph.inner_span, |base, _| bases.push(base));
            offsets.push(bases.len() as u32);
        }
        let groups = bases
            .iter()
            .map(|base| base.next / graph.inner_span as u32)
            .collect();
        let first_layer = graph
            .reward_table
            .as_ref()
            .and_then(|(late, early)| FirstLayer::of(graph, &bases, RewardTable(late, early)));
        Some(BlockMemory {
            offsets,
            bases,
            groups,
            blocks_per_state,
            first_layer,
            entries: (0..entries).map(|_| AtomicU32::new(0)).collect(),
        })
    }
}

/// The first layer's best move of every block without scanning each state's: with `value_0 = 0` a
/// block's moves score their rewards alone, which depend only on the state's inner digits and the
/// block's additive keys, and the 13,824 blocks of six legs have a few hundred distinct keys
/// (880 for the halved stroke or rate), so each (inner digits, keys) block is scanned once.
struct FirstLayer {
    /// Per listed block: the index of its keys.
    ids: Vec<u32>,
    keys: usize,
    /// `inner digits * keys + id`: the block's best reward and the index, among the inner
    /// entries, of the first move that scores it.
    best: Vec<(i64, u16)>,
}

impl FirstLayer {
    /// `None` when the table would exceed [`MAX_FIRST_LAYER`] entries (the first layer is then
    /// scanned like the others).
    fn of(graph: &Graph, bases: &[super::Outcome], rewards: RewardTable) -> Option<FirstLayer> {
        let mut index: std::collections::HashMap<(i32, i32), u32> =
            std::collections::HashMap::new();
        let mut representatives = Vec::new();
        let ids = bases
            .iter()
            .map(|base| {
                *index.entry((base.key, base.early_key)).or_insert_with(|| {
                    representatives.push(*base);
                    representatives.len() as u32 - 1
                })
            })
            .collect();
        if graph.inner_span.saturating_mul(representatives.len()) > MAX_FIRST_LAYER {
            return None;
        }
        let best = (0..graph.inner_span)
            .flat_map(|digits| {
                let inner = graph.inner.of(digits);
                representatives.iter().map(move |base| {
                    inner
                        .iter()
                        .enumerate()
                        .map(|(at, e)| (rewards.reward(base, e), at))
                        // The first of the best: the largest reward, then the smallest index.
                        .max_by_key(|&(reward, at)| (reward, std::cmp::Reverse(at)))
                        .map_or((i64::MIN, 0), |(reward, at)| (reward, at as u16))
                })
            })
            .collect();
        Some(FirstLayer {
            ids,
            keys: representatives.len(),
            best,
        })
    }
}

/// What a layer finds for one state: its best value, the best move's activation and block (its
/// index among the state's blocks, in the odometer's order), and how many of its blocks of moves
/// were scanned, of how many.
#[derive(Copy, Clone)]
struct StateBest {
    value: i64,
    action: u16,
    block: u16,
    scanned: u16,
    blocks: u16,
}

impl StateBest {
    const NONE: StateBest = StateBest {
        value: i64::MIN,
        action: 0,
        block: u16::MAX,
        scanned: 0,
        blocks: 0,
    };

    /// Whether a block enumerated at `block` whose best move is worth `value` holds the first best
    /// move of those seen: it beats the best so far, or ties it and comes earlier.
    fn beaten_by(&self, value: i64, block: usize) -> bool {
        value > self.value
            || (value == self.value && value != i64::MIN && block < self.block as usize)
    }

    /// The move `base` joined with the inner entry `inner`, in block `block`, worth `value`, is
    /// the best so far.
    fn offer(&mut self, value: i64, block: usize, base: &super::Outcome, inner: &super::Outcome) {
        self.value = value;
        self.action = base.action | inner.action;
        self.block = block as u16;
    }
}

/// The best value and move of each state of `range` at the next layer.
fn layer_with<R: Rewards>(
    graph: &Graph,
    previous: &[i64],
    range: std::ops::Range<usize>,
    rewards: R,
    skipping: Option<&Skipping>,
) -> Vec<StateBest> {
    let mut block_bests: Vec<i64> = Vec::new();
    range
        .map(|state| {
            let mut best = StateBest::NONE;
            let inner = graph.inner.of(state % graph.inner_span);
            // A block's best move and the first move that scores it. Most blocks hold nothing
            // better than the best so far: a plain maximum (no index kept, so no dependency
            // between iterations beyond it) finds out, and only a block that wins is scanned
            // again for its first best move, which keeps the earliest move enumerated on ties.
            let value = |base: &super::Outcome, e: &super::Outcome| {
                rewards.reward(base, e) + previous[(base.next + e.next) as usize]
            };
            let block_best = |base: &super::Outcome| {
                inner
                    .iter()
                    .map(|e| value(base, e))
                    .max()
                    .unwrap_or(i64::MIN)
            };
            let first_best = |base: &super::Outcome, block_best: i64| {
                inner
                    .iter()
                    .find(|e| value(base, e) == block_best)
                    .expect("the block's maximum is one of its moves")
            };
            let Some(skip) = skipping else {
                // Every block in the odometer's order: the first of the best is the first to
                // beat the best so far, the definition the skipping scans must reproduce.
                let mut block = 0;
                graph.for_each_move_group(state, |base, _| {
                    let block_value = block_best(&base);
                    if block_value > best.value {
                        best.offer(block_value, block, &base, first_best(&base, block_value));
                    }
                    best.scanned += 1;
                    block += 1;
                });
                best.blocks = best.scanned;
                return best;
            };
            // Blocks out of the odometer's order: a block wins when it beats the best so far
            // or ties it from an earlier place.
            let scan = |block: usize, base: &super::Outcome, best: &mut StateBest| -> i64 {
                let block_value = block_best(base);
                if best.beaten_by(block_value, block) {
                    best.offer(block_value, block, base, first_best(base, block_value));
                }
                best.scanned += 1;
                block_value
            };
            let blocks = skip.blocks;
            let outer = state / graph.inner_span;
            let (from, to) = (
                blocks.offsets[outer] as usize,
                blocks.offsets[outer + 1] as usize,
            );
            let bases = &blocks.bases[from..to];
            let memory = &blocks.entries[state * blocks.blocks_per_state..][..to - from];
            block_bests.clear();
            match (skip.layer, &blocks.first_layer) {
                (1, Some(first)) => {
                    let digits = state % graph.inner_span;
                    for (block, (base, &id)) in bases.iter().zip(&first.ids[from..to]).enumerate() {
                        let (block_best, at) = first.best[digits * first.keys + id as usize];
                        if best.beaten_by(block_best, block) {
                            best.offer(block_best, block, base, &inner[at as usize]);
                        }
                        best.scanned += 1;
                        block_bests.push(block_best);
                    }
                }
                _ => {
                    // Skipped blocks keep i64::MIN (and their memory).
                    block_bests.resize(to - from, i64::MIN);
                    // The block that held the last layer's best move first: that move exists
                    // now too, so its block is worth at least the move played again, and most
                    // often it holds the best again, so every later bound meets the best early.
                    // (Nothing is remembered at the first layer, and nothing skipped.)
                    let held = match skip.layer {
                        1 => None,
                        _ => Some(skip.best_block[state] as usize),
                    };
                    if let Some(held) = held {
                        block_bests[held] = scan(held, &bases[held], &mut best);
                    }
                    // value_k(state) for the remembered layers k, each read once (a state's
                    // blocks were mostly last scanned at a few layers).
                    let mut then_values = [i64::MIN; BLOCK_MEMORY_LAYERS + 1];
                    for (block, ((base, &group), entry)) in bases
                        .iter()
                        .zip(&blocks.groups[from..to])
                        .zip(memory)
                        .enumerate()
                    {
                        if Some(block) == held {
                            continue;
                        }
                        let entry = entry.load(Ordering::Relaxed);
                        if entry != 0 {
                            // The block's best when last scanned, plus the most any state it
                            // leads to has grown in value since, is all it can score now. A block
                            // that cannot beat the best so far, nor tie it from an earlier place
                            // in the order, holds neither the first best move nor a tie before it.
                            let (then, gap) = ((entry >> 16) as usize, (entry & 0xffff) as i64);
                            if then >= skip.growth.oldest {
                                let slot = &mut then_values[then - skip.growth.oldest];
                                if *slot == i64::MIN {
                                    *slot = skip.values[then][state];
                                }
                                let bound = *slot - gap + skip.growth.since(then, group);
                                if !best.beaten_by(bound, block) {
                                    continue;
                                }
                            }
                        }
                        block_bests[block] = scan(block, base, &mut best);
                    }
                }
            }
            for (entry, &block_best) in memory.iter().zip(&block_bests) {
                if block_best != i64::MIN {
                    let gap = (best.value - block_best).min(0xffff) as u32;
                    entry.store((skip.layer as u32) << 16 | gap, Ordering::Relaxed);
                }
            }
            best.blocks = (to - from) as u16;
            best
        })
        .collect()
}

/// `value_k` and its best moves from `value_{k-1}`; ties keep the first move enumerated, so the
/// result does not depend on the thread count, nor on which blocks `skipping` skips (only blocks
/// strictly below a move that exists). `None` when `stop` abandoned it.
fn layer(
    graph: &Graph,
    previous: &[i64],
    threads: usize,
    stop: StopHook,
    skipping: Option<&Skipping>,
) -> Option<Vec<StateBest>> {
    split_states(
        graph.states,
        threads,
        graph.states_per_check(),
        stop,
        |range| match &graph.reward_table {
            Some((late, early)) => {
                layer_with(graph, previous, range, RewardTable(late, early), skipping)
            }
            None => layer_with(
                graph,
                previous,
                range,
                RewardArithmetic(&graph.scores, &graph.early_scores),
                skipping,
            ),
        },
    )
}

/// How much the values have grown since each remembered layer, by outer digits:
/// `since(k, o) = max_t (value_last(t) - value_{k-1}(t))` over the states `t` whose outer digits
/// are `o` (a block's moves all lead to such states), for the layers `k` from `oldest` to `last`
/// that a block memory may use at the layer after `last`.
struct Growth {
    oldest: usize,
    groups: usize,
    /// `(k - oldest) * groups + o`.
    table: Vec<i64>,
}

impl Growth {
    fn of(values: &[Vec<i64>], inner_span: usize) -> Growth {
        let last = values.len() - 1;
        let oldest = last.saturating_sub(BLOCK_MEMORY_LAYERS).max(1);
        let groups = values[last].len() / inner_span;
        let table = (oldest..=last)
            .flat_map(|k| {
                values[last]
                    .chunks(inner_span)
                    .zip(values[k - 1].chunks(inner_span))
                    .map(|(now, then)| {
                        now.iter()
                            .zip(then)
                            .map(|(now, then)| now - then)
                            .max()
                            .unwrap_or(0)
                    })
            })
            .collect();
        Growth {
            oldest,
            groups,
            table,
        }
    }

    #[inline(always)]
    fn since(&self, layer: usize, group: u32) -> i64 {
        self.table[(layer - self.oldest) * self.groups + group as usize]
    }
}

/// The smallest `p` with `values[k] = values[k - p] + c` for one constant `c`, and `c`.
fn repetition(values: &[Vec<i64>], k: usize) -> Option<(usize, i64)> {
    let last = &values[k];
    (1..=k).find_map(|p| {
        let earlier = &values[k - p];
        let c = last[0] - earlier[0];
        last.iter()
            .zip(earlier)
            .all(|(a, b)| a - b == c)
            .then_some((p, c))
    })
}

/// The bounds the layers computed so far prove. The layer operator is monotone and commutes with
/// adding a constant, so `max_s (value_n(s) - value_{n-p}(s))` never grows with `n`: with `K` the
/// last layer and `D_p` that maximum at `K`, `value_{j + m p} <= value_j + m D_p` for any `j` in
/// `(K - p, K]`, which bounds the horizon's total (take `j + m p = moves`) and the long-run mean
/// (`D_p / p`). The smallest over the periods up to [`MAX_BOUND_PERIOD`]; `None` when the total
/// does not fit the ticks' range.
fn bound_after(values: &[Vec<i64>], moves: u32, score_unit: i64) -> Option<SolveBound> {
    let last = values.len() - 1;
    let moves_total = moves as usize;
    let mut horizon: Option<i128> = None;
    let mut long_run: Option<Gain> = None;
    for period in 1..=last.min(MAX_BOUND_PERIOD) {
        let most = values[last]
            .iter()
            .zip(&values[last - period])
            .map(|(now, before)| now - before)
            .max()?;
        let behind = (last as i64 - moves_total as i64).rem_euclid(period as i64) as usize;
        let from = last - behind;
        let repeats = (moves_total - from) / period;
        let total = values[from][0] as i128 + repeats as i128 * most as i128;
        horizon = Some(horizon.map_or(total, |best| best.min(total)));
        let gain = Gain {
            cycle_ticks: most.checked_mul(score_unit)?,
            cycle_moves: period as u64,
        };
        long_run =
            Some(long_run.map_or(gain, |best| std::cmp::min_by(best, gain, Gain::cmp_exact)));
    }
    Some(SolveBound {
        layers: last as u32,
        horizon: Evaluation {
            moves,
            total_ticks: i64::try_from(horizon? * score_unit as i128).ok()?,
        },
        long_run: long_run?,
    })
}

/// The interim gait after the last of `choices` (see [`Interim`]); `None` when the settling walk
/// does not loop within [`MAX_SETTLING_MOVES`].
fn interim_gait(
    model: &Model,
    graph: &Graph,
    choices: &[Vec<u16>],
    moves: usize,
) -> Result<Option<Gait>, crate::gait::GaitError> {
    let last = choices.len() - 1;
    let mut played = Vec::with_capacity(moves);
    let mut state = 0usize;
    for remaining in (1..=moves).rev() {
        let action = choices[remaining.min(last)][state];
        played.push(action);
        state = graph
            .next_state(state, action)
            .expect("a best move is one of the state's moves");
    }
    let mut seen: std::collections::HashMap<usize, usize> = std::collections::HashMap::new();
    let mut settling = Vec::new();
    while !seen.contains_key(&state) {
        if settling.len() == MAX_SETTLING_MOVES {
            return Ok(None);
        }
        seen.insert(state, settling.len());
        let action = choices[last][state];
        settling.push(action);
        state = graph
            .next_state(state, action)
            .expect("a best move is one of the state's moves");
    }
    // The walk itself enters its loop: no shortest path (a breadth-first search costs about a
    // layer, and there is one interim per layer at most).
    let looped = settling.split_off(seen[&state]);
    played.extend(settling);
    super::gait_of(model, played, looped).map(Some)
}

/// The two ways [`solve_horizon`] saves work, each optional so that tests compare the answers with
/// and without it.
#[derive(Copy, Clone, Debug)]
struct Shortcuts {
    /// Stop once the value functions repeat up to a constant.
    repetition: bool,
    /// Skip blocks of moves that cannot win ([`BlockMemory`]).
    skip_blocks: bool,
}

impl Shortcuts {
    const ALL: Shortcuts = Shortcuts {
        repetition: true,
        skip_blocks: true,
    };
}

/// [`solve_horizon`], with its shortcuts optional (tests compare the answers).
fn solve_horizon_with(
    model: &Model,
    moves: u32,
    limits: &OptimumLimits,
    shortcuts: Shortcuts,
    stop: StopHook,
    mut progress: Option<ProgressHook>,
    known_long_run: Option<&super::Optimum>,
) -> Result<Result<HorizonOptimum, NotExact>, OptimumError> {
    let graph = match Graph::build(model, limits) {
        Ok(graph) => graph,
        Err(reason) => return Ok(Err(reason)),
    };
    let n = graph.states;
    let threads = limits.threads.max(1);
    let mut values: Vec<Vec<i64>> = vec![vec![0; n]];
    // choices[k]: the activation of the best move at layer k (index 0 unused).
    let mut choices: Vec<Vec<u16>> = vec![Vec::new()];
    let mut repeat: Option<(usize, i64)> = None;
    let mut best_interim: Option<i64> = None;
    let mut best_bound: Option<SolveBound> = None;
    let mut memory = shortcuts
        .skip_blocks
        .then(|| BlockMemory::for_graph(&graph, moves))
        .flatten();
    let mut best_block: Vec<u16> = Vec::new();
    let mut blocks = BlockCounts::default();
    for k in 1..=moves as usize {
        let kept = (k as u64 + 1) * n as u64;
        if kept > MAX_HORIZON_CELLS {
            return Ok(Err(NotExact::TooManyValues {
                values: kept,
                limit: MAX_HORIZON_CELLS,
            }));
        }
        // Only a solve that remembers blocks needs their growth bounds.
        let growth = memory
            .as_ref()
            .map(|_| Growth::of(&values, graph.inner_span));
        let skipping = memory
            .as_ref()
            .zip(growth.as_ref())
            .map(|(blocks, growth)| Skipping {
                blocks,
                values: &values,
                best_block: &best_block,
                growth,
                layer: k,
            });
        let layer = layer(&graph, &values[k - 1], threads, stop, skipping.as_ref())
            .ok_or(OptimumError::Stopped)?;
        let mut layer_values = Vec::with_capacity(n);
        let mut layer_choices = Vec::with_capacity(n);
        best_block.clear();
        for best in layer {
            layer_values.push(best.value);
            layer_choices.push(best.action);
            best_block.push(best.block);
            blocks.scanned += best.scanned as u64;
            blocks.visited += best.blocks as u64;
        }
        if k == 1 {
            // Its table serves the first layer alone; the solve's memory peaks at the last.
            if let Some(memory) = memory.as_mut() {
                memory.first_layer = None;
            }
        }
        values.push(layer_values);
        choices.push(layer_choices);
        if shortcuts.repetition && k < moves as usize {
            repeat = repetition(&values, k);
            if repeat.is_some() {
                break;
            }
        }
        let Some(hook) = progress.as_mut() else {
            continue;
        };
        if k == moves as usize {
            continue;
        }
        if let Some(gait) = interim_gait(model, &graph, &choices, moves as usize)? {
            let evaluation = model.evaluate_sections(gait.start(), gait.iterative(), moves, 0);
            if best_interim.is_none_or(|ticks| evaluation.total_ticks > ticks) {
                best_interim = Some(evaluation.total_ticks);
                hook(Progress::Interim(Interim {
                    layers: k as u32,
                    gait,
                    evaluation,
                }));
            }
        }
        if let Some(bound) = bound_after(&values, moves, graph.score_unit) {
            let merged = best_bound.map_or(bound, |best| best.tightest(&bound));
            if best_bound.is_none_or(|best| !best.same_figures(&merged)) {
                best_bound = Some(merged);
                hook(Progress::Bound(merged));
            }
        }
    }
    let computed = values.len() - 1;
    // Layer j beyond the computed ones behaves as layer j - m p (values shifted by m c, the same
    // best moves): value_j = value_{j-p} + c for every j >= computed.
    let reduce = |j: usize| -> (usize, i128) {
        match repeat {
            Some((p, c)) if j > computed => {
                let m = (j - computed).div_ceil(p);
                (j - m * p, m as i128 * c as i128)
            }
            _ => (j, 0),
        }
    };
    let (top, shift) = reduce(moves as usize);
    let total_units = values[top][0] as i128 + shift;
    let max_score = values
        .get(1)
        .map_or(0, |v| v.iter().copied().max().unwrap_or(0));
    let total_ticks = i64::try_from(total_units * graph.score_unit as i128).map_err(|_| ());
    let Ok(total_ticks) = total_ticks else {
        return Ok(Err(NotExact::ValueRange {
            states: n as u64,
            max_score,
        }));
    };

    // Forward from the relaxed state (index 0), taking each layer's best move.
    let mut sequence = Vec::with_capacity(moves as usize);
    let (mut state, mut check) = (0usize, 0i128);
    for remaining in (1..=moves as usize).rev() {
        let (j, _) = reduce(remaining);
        let action = choices[j][state];
        let next = graph
            .next_state(state, action)
            .expect("a best move is one of the state's moves");
        sequence.push(action);
        check += (values[j][state] - values[j - 1][next]) as i128;
        state = next;
    }
    debug_assert_eq!(
        check, total_units,
        "the best moves add up to the best total"
    );
    let long_run = match (repeat, known_long_run) {
        (Some((p, _)), _) => long_run_from_repetition(model, &graph, &values, &choices, p)?,
        (None, Some(known)) => known.clone(),
        (None, None) => super::policy_iteration(model, &graph, limits, stop)?,
    };
    let witness = graph.play_then_cycle(model, &sequence, &long_run.witness)?;
    Ok(Ok(HorizonOptimum {
        evaluation: Evaluation { moves, total_ticks },
        witness,
        solved_states: n as u64,
        layers: computed as u32,
        repetition: repeat.map(|(p, c)| (p as u32, c * graph.score_unit)),
        blocks,
        long_run,
    }))
}

/// The long-run optimum from value functions that repeat: `value_K = value_{K-p} + c` in every
/// state (K the last layer computed) makes `value_{K+mp} = value_K + mc` for every m, so every
/// state's best total over t moves grows as `t c / p`, and the best mean of the cycles any state
/// reaches, the long-run optimum, is `c / p`. Following each layer's best moves from the relaxed
/// state, with the layer index taken cyclically among the last p (layer `K - p + 1` is followed by
/// layer K, which behaves as layer `K - p` shifted by c), is a walk on the pairs (state, layer):
/// it enters a loop, and each best move scores exactly `value_j(s) - value_{j-1}(next)`, so a loop
/// of w wraps scores `w c` over `w p` moves: the optimum's mean. The path to the loop is the
/// witness's start, the loop its period.
fn long_run_from_repetition(
    model: &Model,
    graph: &Graph,
    values: &[Vec<i64>],
    choices: &[Vec<u16>],
    period: usize,
) -> Result<super::Optimum, crate::gait::GaitError> {
    let last = values.len() - 1;
    // The walk from (state, layer): each layer's best move, the layer index cyclic among the last
    // `period`, until a pair repeats; returns the loop as (state, activation, score) per move.
    let loop_from = |mut state: usize, mut layer: usize| -> Vec<(usize, u16, i64)> {
        let mut seen: std::collections::HashMap<(usize, usize), usize> =
            std::collections::HashMap::new();
        let mut walk: Vec<(usize, u16, i64)> = Vec::new();
        let loop_start = loop {
            if let Some(&at) = seen.get(&(state, layer)) {
                break at;
            }
            seen.insert((state, layer), walk.len());
            let action = choices[layer][state];
            let next = graph
                .next_state(state, action)
                .expect("a best move is one of the state's moves");
            walk.push((
                state,
                action,
                values[layer][state] - values[layer - 1][next],
            ));
            state = next;
            layer = if layer - 1 == last - period {
                last
            } else {
                layer - 1
            };
        };
        walk.split_off(loop_start)
    };
    // Every loop of these walks is optimal, and its moves repeat from any of its states: the
    // witness enters one by a shortest path from the relaxed state (as policy iteration's
    // witness does), which a short chromosome can hold, rather than by a walk's own start, which
    // follows the 100-move optimum's transient. The walks from the relaxed state at each of the
    // `period` phases offer the loops.
    let mut loops: Vec<Vec<(usize, u16, i64)>> = (last + 1 - period..=last)
        .map(|layer| loop_from(0, layer))
        .collect();
    let mut loop_of = vec![usize::MAX; graph.states];
    for (index, looped) in loops.iter().enumerate() {
        for &(state, _, _) in looped {
            if loop_of[state] == usize::MAX {
                loop_of[state] = index;
            }
        }
    }
    let (mut start, entry) = graph.shortest_entry(|state| loop_of[state] != usize::MAX);
    let mut looped = loops.swap_remove(loop_of[entry]);
    let at = looped
        .iter()
        .position(|&(state, _, _)| state == entry)
        .expect("the entry is on the loop");
    looped.rotate_left(at);
    // The loop of pairs may repeat a shorter cycle of moves (and of scores, so its total divides
    // exactly); keep the shortest, which plays the same moves.
    let len = looped.len();
    let same = |a: &(usize, u16, i64), b: &(usize, u16, i64)| a.1 == b.1 && a.2 == b.2;
    let shortest = (1..=len)
        .find(|&d| {
            len.is_multiple_of(d) && (0..len).all(|k| same(&looped[k], &looped[(k + d) % len]))
        })
        .unwrap_or(len);
    let cycle_units: i64 = looped[..shortest].iter().map(|&(_, _, units)| units).sum();
    let mut cycle: Vec<u16> = looped[..shortest].iter().map(|&(_, a, _)| a).collect();
    super::enter_cycle_early(&mut start, &mut cycle);
    graph.optimum(model, &start, &cycle, cycle_units, 0)
}

#[cfg(test)]
mod tests;

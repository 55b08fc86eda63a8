//! The finite-horizon optimum: the best total score over exactly `moves` moves from the relaxed
//! state (the CGA's fitness, docs/model.md section 7), which can exceed the long-run optimum by
//! what the start transient gains. Backward dynamic programming on the same quotient state graph
//! as policy iteration: `value_k(s) = max_a [score(s, a) + value_{k-1}(next(s, a))]`, `value_0 = 0`,
//! exact in integers. docs/optimum.md ("The 100-move optimum") explains the shortcut that stops
//! once the value functions repeat up to a constant.

use super::{
    Candidate, Graph, NotExact, OptimumError, OptimumLimits, RewardArithmetic, RewardTable,
    Rewards, StopHook, scan_block, split_states,
};
use crate::activation::Activation;
use crate::gait::Gait;
use crate::model::{Evaluation, Model};

/// Most values (solved states times computed layers `value_k`) [`solve_horizon`] keeps; beyond
/// it the answer is `NotExact::TooManyValues`. Each costs 10 bytes (the value and the best move's
/// activation; its next state is found again from the graph), so the limit is 40 MiB. Eight legs at the defaults need 6,561 states times at most
/// `moves + 1` layers.
pub const MAX_HORIZON_CELLS: u64 = 1 << 22;

/// The best total over a fixed number of moves from the relaxed state.
#[derive(Clone, Debug)]
pub struct HorizonOptimum {
    /// The best total score in ticks over `evaluation.moves` moves; its `fitness()` is the best
    /// fitness [`Model::evaluate_sections`] can give over that many moves.
    pub evaluation: Evaluation,
    /// A gait scoring exactly that over that many moves (without neighbour inhibitors): an
    /// optimal activation sequence, written as its shortest start section plus period.
    pub witness: Gait,
    /// Solved states (as in [`super::Optimum::solved_states`]).
    pub solved_states: u64,
    /// Value functions computed: `moves`, or fewer when they started to repeat.
    pub layers: u32,
    /// When `value_layers = value_{layers - period} + period_ticks` everywhere, every later layer
    /// repeats too: the period in moves and the ticks it adds.
    pub repetition: Option<(u32, i64)>,
}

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
    solve_horizon_with(model, moves, limits, true, &|| false)
}

/// [`solve_horizon`], abandoned with [`OptimumError::Stopped`] as soon as `stop` says so.
pub fn solve_horizon_unless(
    model: &Model,
    moves: u32,
    limits: &OptimumLimits,
    stop: StopHook,
) -> Result<Result<HorizonOptimum, NotExact>, OptimumError> {
    solve_horizon_with(model, moves, limits, true, stop)
}

fn layer_with<R: Rewards>(
    graph: &Graph,
    previous: &[i64],
    range: std::ops::Range<usize>,
    rewards: R,
) -> Vec<(i64, u16)> {
    range
        .map(|state| {
            let mut best = Candidate {
                value: i64::MIN,
                ..Candidate::default()
            };
            graph.for_each_move_group(state, |base, inner| {
                scan_block::<R, true>(base, inner, rewards, previous, &[], 1, &mut best);
            });
            (best.value, best.action)
        })
        .collect()
}

/// `value_k` and its best moves from `value_{k-1}`; ties keep the first move enumerated, so the
/// result does not depend on the thread count. `None` when `stop` abandoned it.
fn layer(
    graph: &Graph,
    previous: &[i64],
    threads: usize,
    stop: StopHook,
) -> Option<Vec<(i64, u16)>> {
    split_states(
        graph.states,
        threads,
        graph.states_per_check(),
        stop,
        |range| match &graph.reward_table {
            Some((late, early)) => layer_with(graph, previous, range, RewardTable(late, early)),
            None => layer_with(
                graph,
                previous,
                range,
                RewardArithmetic(&graph.scores, &graph.early_scores),
            ),
        },
    )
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

/// The shortest `start + period` (start first, then period) with `sequence` = start, then the
/// period repeated and cut off.
fn shortest_sections(sequence: &[Activation]) -> (Vec<Activation>, Vec<Activation>) {
    let n = sequence.len();
    if n == 0 {
        return (Vec::new(), vec![Activation(0)]);
    }
    let mut best = (n - 1, 1);
    for p in 1..=n {
        if p >= best.0 + best.1 {
            break;
        }
        // The earliest i from which the sequence has period p.
        let mut i = n - p;
        while i > 0 && sequence[i - 1] == sequence[i - 1 + p] {
            i -= 1;
        }
        if i + p < best.0 + best.1 {
            best = (i, p);
        }
    }
    let (i, p) = best;
    (sequence[..i].to_vec(), sequence[i..i + p].to_vec())
}

/// [`solve_horizon`], with the repetition shortcut optional (tests compare both).
fn solve_horizon_with(
    model: &Model,
    moves: u32,
    limits: &OptimumLimits,
    shortcut: bool,
    stop: StopHook,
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
    for k in 1..=moves as usize {
        let kept = (k as u64 + 1) * n as u64;
        if kept > MAX_HORIZON_CELLS {
            return Ok(Err(NotExact::TooManyValues {
                values: kept,
                limit: MAX_HORIZON_CELLS,
            }));
        }
        let (layer_values, layer_choices): (Vec<i64>, Vec<u16>) =
            layer(&graph, &values[k - 1], threads, stop)
                .ok_or(OptimumError::Stopped)?
                .into_iter()
                .unzip();
        values.push(layer_values);
        choices.push(layer_choices);
        if shortcut && k < moves as usize {
            repeat = repetition(&values, k);
            if repeat.is_some() {
                break;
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
        sequence.push(Activation(action));
        check += (values[j][state] - values[j - 1][next]) as i128;
        state = next;
    }
    debug_assert_eq!(
        check, total_units,
        "the best moves add up to the best total"
    );
    let (start, period) = shortest_sections(&sequence);
    let witness = Gait::new(model.plan(), start, period)?;
    Ok(Ok(HorizonOptimum {
        evaluation: Evaluation { moves, total_ticks },
        witness,
        solved_states: n as u64,
        layers: computed as u32,
        repetition: repeat.map(|(p, c)| (p as u32, c * graph.score_unit)),
    }))
}

#[cfg(test)]
mod tests;

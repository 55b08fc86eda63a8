//! The certified optimum: the best long-run average score per move over all cyclic gaits of a model,
//! found exactly by Howard's policy iteration on the robot's finite state graph, with a witness gait;
//! and, where that graph is too large, an upper bound (see [`bound`]) and the best gait known.
//!
//! The graph: a node is a robot state (every leg's table row), an edge is one of the `4^legs`
//! activations, and its weight is the move's exact integer score. A cyclic gait ends up repeating a
//! cycle of this graph, so its long-run fitness is that cycle's mean; the optimum is the maximum
//! mean cycle reachable from the relaxed state. docs/optimum.md explains the method.

pub mod bound;
pub mod horizon;

use super::{GROUNDED_BIT, Model, RobotState, Tally};
use crate::activation::Activation;
use crate::body::MAX_LEGS;
use crate::gait::{Gait, GaitError};
use std::cmp::Ordering;
use std::collections::HashMap;

pub use bound::{Bounded, UpperBound, best_known, upper_bound};
pub use horizon::{
    HorizonOptimum, Interim, MAX_HORIZON_CELLS, Progress, ProgressHook, SolveBound, solve_horizon,
    solve_horizon_given_long_run, solve_horizon_unless,
};

/// How much work an exact solution may take.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct OptimumLimits {
    /// Most moves one improvement pass may examine: solved states (classes of interchangeable
    /// robot states, see docs/optimum.md) times `4^legs` activations; above it [`solve`] gives the
    /// bound instead. The default, 2^31, admits eight legs at the defaults (6,561 classes) with a
    /// pass of a few seconds on one core.
    pub max_pass_moves: u64,
    /// Policy iteration stops with an error after this many improvement passes (it converges in
    /// a few dozen in practice).
    pub max_iterations: u32,
    /// Threads sharing each improvement pass; results do not depend on it.
    pub threads: usize,
}

impl Default for OptimumLimits {
    fn default() -> Self {
        OptimumLimits {
            max_pass_moves: 1 << 31,
            max_iterations: 1000,
            threads: 1,
        }
    }
}

/// An exact long-run average score: `cycle_ticks` over `cycle_moves` moves.
#[derive(Copy, Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Gain {
    pub cycle_ticks: i64,
    pub cycle_moves: u64,
}

impl Gain {
    pub fn ticks_per_move(&self) -> f64 {
        self.cycle_ticks as f64 / self.cycle_moves as f64
    }

    /// Average forward movement per move in model units (the paper's fitness, in the long run).
    pub fn fitness(&self) -> f64 {
        self.ticks_per_move() / super::TICKS_PER_UNIT as f64
    }

    /// Exact comparison of two averages.
    pub fn cmp_exact(&self, other: &Gain) -> Ordering {
        (self.cycle_ticks as i128 * other.cycle_moves as i128)
            .cmp(&(other.cycle_ticks as i128 * self.cycle_moves as i128))
    }

    /// Whether this average reaches `ticks` per move.
    pub fn reaches(&self, ticks: i64) -> bool {
        self.cycle_ticks as i128 >= ticks as i128 * self.cycle_moves as i128
    }
}

/// The exact optimum of a model.
#[derive(Clone, Debug)]
pub struct Optimum {
    /// The witness cycle's total score and length: the best long-run average of any cyclic gait.
    pub gain: Gain,
    /// A gait achieving it: the shortest path from the relaxed state into an optimal cycle as the
    /// start section, the cycle as the iterative section. Legs that never ground are left relaxed.
    pub witness: Gait,
    /// Robot states of the model (every combination of leg states; all are reachable).
    pub states: u64,
    /// States of the graph actually solved: legs that never ground are left out (their state
    /// cannot change any score) and interchangeable states are merged.
    pub solved_states: u64,
    /// Distinct activations examined per solved state.
    pub activations: u64,
    /// Legs that never ground, as a leg mask.
    pub collapsed_legs: u16,
    /// Improvement passes of policy iteration, the last one confirming optimality; 0 when the
    /// optimum was read off the 100-move optimum's repetition (`HorizonOptimum::long_run`).
    pub iterations: u32,
}

/// Why a model has no exact solution under the limits.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum NotExact {
    /// One improvement pass would examine more moves than allowed.
    TooManyMoves { moves: u64, limit: u64 },
    /// Relative values could exceed 64-bit integers (scores too fine for the state count).
    ValueRange { states: u64, max_score: i64 },
    /// A finite-horizon solution would keep more values (solved states times computed moves)
    /// than allowed ([`horizon::MAX_HORIZON_CELLS`]).
    TooManyValues { values: u64, limit: u64 },
    /// The moves' score keys (stance and summed foot displacements) would not fit 32 bits: the
    /// displacements are too fine (found by the daemon's solver on capabilities to the
    /// thousandth, where the keys overflowed).
    ScoreKeys { keys: u64 },
    /// The model scores a move from its contact planes (version 3), which the solver's additive
    /// move keys do not express.
    ContactPlanes,
}

impl std::fmt::Display for NotExact {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NotExact::ContactPlanes => write!(
                f,
                "models v3, v4 and v5 score a move from the planes its feet rest on, which the exact \
                 solver does not express"
            ),
            NotExact::TooManyMoves { moves, limit } => write!(
                f,
                "an improvement pass would examine {moves} moves, more than the limit of {limit} \
                 for an exact solution"
            ),
            NotExact::ValueRange { states, max_score } => write!(
                f,
                "{states} states with scores up to {max_score} (in the model's score unit) could \
                 overflow exact 64-bit relative values"
            ),
            NotExact::ScoreKeys { keys } => write!(
                f,
                "the moves' score keys would take {keys} values, more than 32 bits hold (the \
                 capabilities' displacements are too fine for an exact solution)"
            ),
            NotExact::TooManyValues { values, limit } => write!(
                f,
                "a finite-horizon solution would keep {values} values, more than the limit of \
                 {limit}"
            ),
        }
    }
}

/// The answer of [`solve`].
#[derive(Clone, Debug)]
pub enum Solution {
    Exact(Optimum),
    Bounded(Bounded),
}

/// Why no answer could be given.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum OptimumError {
    #[error("policy iteration did not converge within {iterations} improvement passes")]
    NotConverged { iterations: u32 },
    #[error("the witness gait is not a valid gait: {0}")]
    Witness(#[from] GaitError),
    /// The caller's stop hook asked to abandon the computation (a `*_unless` function).
    #[error("abandoned at the caller's request")]
    Stopped,
}

/// The caller's hook, asked between pieces of work of about [`MOVES_PER_CHECK`] moves (and
/// between passes): `true` abandons the computation with [`OptimumError::Stopped`]. The core has
/// no clock or flag of its own; the daemon backs it with its cancellation flag and paces its CPU
/// share in it. Called from every worker thread of a pass.
pub type StopHook<'a> = &'a (dyn Fn() -> bool + Sync);

/// Moves examined between two calls of the stop hook: about a millisecond of work.
pub const MOVES_PER_CHECK: u64 = 1 << 20;

/// The exact optimum when the state graph is within `limits`, otherwise the upper bound of
/// [`bound::upper_bound`] with the best gait [`bound::best_known`] finds.
pub fn solve(model: &Model, limits: &OptimumLimits) -> Result<Solution, OptimumError> {
    match solve_exact(model, limits)? {
        Ok(optimum) => Ok(Solution::Exact(optimum)),
        Err(reason) => Ok(Solution::Bounded(bound::bounded(model, reason, limits))),
    }
}

/// Howard's policy iteration on the state graph; `Ok(Err(reason))` when the graph is beyond the
/// limits.
pub fn solve_exact(
    model: &Model,
    limits: &OptimumLimits,
) -> Result<Result<Optimum, NotExact>, OptimumError> {
    solve_exact_unless(model, limits, &|| false)
}

/// [`solve_exact`], abandoned with [`OptimumError::Stopped`] as soon as `stop` says so.
pub fn solve_exact_unless(
    model: &Model,
    limits: &OptimumLimits,
    stop: StopHook,
) -> Result<Result<Optimum, NotExact>, OptimumError> {
    let graph = match Graph::build(model, limits) {
        Ok(graph) => graph,
        Err(reason) => return Ok(Err(reason)),
    };
    Ok(Ok(policy_iteration(model, &graph, limits, stop)?))
}

/// Howard's policy iteration on a built graph, with its witness.
fn policy_iteration(
    model: &Model,
    graph: &Graph,
    limits: &OptimumLimits,
    stop: StopHook,
) -> Result<Optimum, OptimumError> {
    let mut solver = Howard::new(graph);
    let mut iterations = 0;
    loop {
        if stop() {
            return Err(OptimumError::Stopped);
        }
        solver.evaluate();
        iterations += 1;
        if !solver
            .improve(limits.threads.max(1), stop)
            .ok_or(OptimumError::Stopped)?
        {
            break;
        }
        if iterations >= limits.max_iterations {
            return Err(OptimumError::NotConverged { iterations });
        }
    }
    let (start, cycle) = solver.witness();
    let cycle_units: i64 = cycle.iter().map(|&(_, reward)| reward).sum();
    let codes: Vec<u16> = cycle.iter().map(|&(code, _)| code).collect();
    Ok(graph.optimum(model, &start, &codes, cycle_units, iterations)?)
}

/// A start that ends as the cycle does is the cycle entered one move earlier: shortens `start`
/// and turns `cycle` back as long as that holds (the same moves are played).
fn enter_cycle_early(start: &mut Vec<u16>, cycle: &mut [u16]) {
    while start.last().is_some_and(|&a| Some(&a) == cycle.last()) {
        start.pop();
        cycle.rotate_right(1);
    }
}

/// The gait playing `start` (activation codes), then `cycle` over and over, its start as short
/// as [`enter_cycle_early`] makes it.
fn gait_of(model: &Model, mut start: Vec<u16>, mut cycle: Vec<u16>) -> Result<Gait, GaitError> {
    enter_cycle_early(&mut start, &mut cycle);
    let to_activations = |codes: &[u16]| codes.iter().map(|&c| Activation(c)).collect::<Vec<_>>();
    Gait::new(model.plan(), to_activations(&start), to_activations(&cycle))
}

/// The long-run average of a gait: the mean of the cycle its pass-boundary states fall into.
pub fn long_run_gain(
    model: &Model,
    start: &[Activation],
    iterative: &[Activation],
    neighbour_inhibitors: u16,
) -> Gain {
    let inhibitor_bits = model.inhibitor_bits(neighbour_inhibitors);
    let mut state = model.initial_state();
    let mut stance = model.initial_stance();
    for &activation in start {
        model.step(&mut state, &mut stance, activation, inhibitor_bits);
    }
    if iterative.is_empty() {
        return Gain {
            cycle_ticks: 0,
            cycle_moves: 1,
        };
    }
    // The stance is a function of the state, so the state alone decides the future.
    let mut seen: HashMap<RobotState, (u64, Tally)> = HashMap::new();
    let (mut passes, mut total) = (0u64, Tally::default());
    loop {
        if let Some(&(passes_then, total_then)) = seen.get(&state) {
            return Gain {
                cycle_ticks: model.long_run_cycle_ticks(total - total_then),
                cycle_moves: (passes - passes_then) * iterative.len() as u64,
            };
        }
        seen.insert(state, (passes, total));
        for &activation in iterative {
            total += model.step_tally(&mut state, &mut stance, activation, inhibitor_bits);
        }
        passes += 1;
    }
}

/// One distinct outcome of a leg's command (or of a group of legs' commands), in the solver's units:
/// the contribution to the next state's index, the grounded bits, the activation bits, and the
/// backward movement of grounded feet on each side. Every field adds up over legs (grounded bits
/// of different legs are disjoint), including `key`, the outcome's contribution to the index of
/// the move's score in the dense reward table.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
struct Outcome {
    next: u32,
    key: i32,
    /// The early part's key (model version 2): stance before the move and early movements.
    early_key: i32,
    stance: u16,
    /// Grounded legs before the move (version 2; 0 in the paper's model).
    before: u16,
    action: u16,
    right: i16,
    left: i16,
    early_right: i16,
    early_left: i16,
}

impl Outcome {
    #[inline(always)]
    fn join(self, other: Outcome) -> Outcome {
        Outcome {
            next: self.next + other.next,
            key: self.key + other.key,
            early_key: self.early_key + other.early_key,
            stance: self.stance | other.stance,
            before: self.before | other.before,
            action: self.action | other.action,
            right: self.right + other.right,
            left: self.left + other.left,
            early_right: self.early_right + other.early_right,
            early_left: self.early_left + other.early_left,
        }
    }
}

/// Outcome lists indexed by a (leg or leg-group) state, stored contiguously.
#[derive(Clone, Debug, Default)]
struct OutcomeTable {
    offsets: Vec<u32>,
    outcomes: Vec<Outcome>,
}

impl OutcomeTable {
    #[inline(always)]
    fn of(&self, state: usize) -> &[Outcome] {
        &self.outcomes[self.offsets[state] as usize..self.offsets[state + 1] as usize]
    }

    fn states(&self) -> usize {
        self.offsets.len() - 1
    }
}

/// A stance's scoring multipliers in the solver's units (see [`Graph::score_unit`]).
#[derive(Copy, Clone, Debug, Default)]
struct Score {
    forward: i64,
    right: i64,
    left: i64,
    balance: i64,
}

impl Score {
    #[inline(always)]
    fn of(&self, right: i64, left: i64) -> i64 {
        (right + left) * self.forward - (right * self.right - left * self.left).abs() - self.balance
    }
}

/// How a pass gets a move's score from the joined outcome of the outer legs and an inner entry.
trait Rewards: Copy + Sync {
    fn reward(&self, base: &Outcome, inner: &Outcome) -> i64;
}

/// Scores looked up by the additive keys: one load per part of the move (the early table is one
/// zero entry, always at key 0, in the paper's model).
#[derive(Copy, Clone)]
struct RewardTable<'a>(&'a [i32], &'a [i32]);

impl Rewards for RewardTable<'_> {
    #[inline(always)]
    fn reward(&self, base: &Outcome, inner: &Outcome) -> i64 {
        self.0[(base.key + inner.key) as usize] as i64
            + self.1[(base.early_key + inner.early_key) as usize] as i64
    }
}

/// Scores computed from the stance's multipliers, for displacement ranges too wide for a table:
/// the late part by the stance after the move, the early part by the stance before it.
#[derive(Copy, Clone)]
struct RewardArithmetic<'a>(&'a [Score], &'a [Score]);

impl Rewards for RewardArithmetic<'_> {
    #[inline(always)]
    fn reward(&self, base: &Outcome, inner: &Outcome) -> i64 {
        self.0[(base.stance | inner.stance) as usize].of(
            (base.right + inner.right) as i64,
            (base.left + inner.left) as i64,
        ) + self.1[(base.before | inner.before) as usize].of(
            (base.early_right + inner.early_right) as i64,
            (base.early_left + inner.early_left) as i64,
        )
    }
}

/// Largest dense reward table (entries of 4 bytes): beyond it scores are computed.
const MAX_REWARD_TABLE: usize = 1 << 18;

/// One leg's automaton with interchangeable local states merged: the coarsest partition in which
/// states of one class, under each of the four commands, ground the same way, move the foot the
/// same distance and go to states of one class (a bisimulation). Robot states made of
/// interchangeable leg states have the same moves with the same scores into interchangeable
/// states, so the maximum mean cycle of the merged graph is that of the robot's, and an activation
/// sequence scores the same from any of them. At the defaults the height of a foot that lifts or
/// lowers fully in one move is forgotten by the next move, so each leg's 6 states merge into 3.
struct LegQuotient {
    class_of: Vec<u32>,
    /// One local state per class (the first).
    representative: Vec<u32>,
    /// Per local state and command: next local state, grounded after the move, and backward
    /// movement of the foot if grounded (in the solver's displacement unit).
    moves: Vec<[LegMove; 4]>,
}

/// One command's effect on a leg: next local state (or class), grounded after the move, backward
/// movement of the foot while grounded in the move's late part; grounded before the move (only
/// where the model has an early part, version 2) and the foot's movement in the early part.
type LegMove = (u32, bool, i64, bool, i64);

impl LegQuotient {
    fn of(model: &Model, leg: usize, unit_displacement: i64) -> LegQuotient {
        let base = model.tables.leg_base_row[leg];
        let count = model.leg_states(leg);
        let h_len = model.tables.horizontal[leg].len();
        let moves: Vec<[LegMove; 4]> = (0..count)
            .map(|local| {
                let grounded_before =
                    model.has_early() && model.tables.vertical[leg].positions[local / h_len] <= 0;
                std::array::from_fn(|action| {
                    let t = model.tables.transitions[(base as usize + local) * 4 + action];
                    (
                        (t.next_row_grounded & !GROUNDED_BIT) - base,
                        t.next_row_grounded & GROUNDED_BIT != 0,
                        t.grounded_displacement as i64 / unit_displacement,
                        grounded_before,
                        t.early_displacement as i64 / unit_displacement,
                    )
                })
            })
            .collect();
        // Moore's refinement: split classes by (class, per-command label and next class) until
        // the number of classes stops growing. Ids follow first appearance, so local 0 (relaxed)
        // is class 0.
        let mut class_of = vec![0u32; count];
        let mut classes = 1;
        loop {
            let mut signatures: Vec<(u32, [LegMove; 4])> = Vec::new();
            let refined: Vec<u32> = (0..count)
                .map(|local| {
                    let signature = (
                        class_of[local],
                        moves[local].map(|(next, grounded, displacement, before, early)| {
                            (
                                class_of[next as usize],
                                grounded,
                                displacement,
                                before,
                                early,
                            )
                        }),
                    );
                    let id = signatures
                        .iter()
                        .position(|s| *s == signature)
                        .unwrap_or_else(|| {
                            signatures.push(signature);
                            signatures.len() - 1
                        });
                    id as u32
                })
                .collect();
            class_of = refined;
            if signatures.len() == classes {
                break;
            }
            classes = signatures.len();
        }
        let mut representative = vec![u32::MAX; classes];
        for (local, &class) in class_of.iter().enumerate() {
            if representative[class as usize] == u32::MAX {
                representative[class as usize] = local as u32;
            }
        }
        LegQuotient {
            class_of,
            representative,
            moves,
        }
    }

    fn classes(&self) -> usize {
        self.representative.len()
    }
}

/// Inner leg groups larger than this many outcome entries are split further.
const MAX_INNER_ENTRIES: usize = 1 << 20;

/// The quotient state graph in mixed-radix form: state index = sum over solved legs of class
/// index times stride. The lowest digits (the inner legs) have their outcomes combined into one
/// table, so the tight loop of a pass is one flat slice per combination of the outer legs'
/// outcomes.
struct Graph {
    /// Solved legs (those that can ground), lowest digit first.
    legs: Vec<usize>,
    collapsed_legs: u16,
    /// Solved states: products of the solved legs' classes of interchangeable states.
    states: usize,
    /// Number of combined inner states (product of the inner legs' class counts).
    inner_span: usize,
    inner: OutcomeTable,
    /// Per outer leg: its outcome table, by class.
    outer: Vec<OutcomeTable>,
    scores: Vec<Score>,
    /// The early part's multipliers by the stance before the move (zero in the paper's model).
    early_scores: Vec<Score>,
    /// Every move's score by `key` (stance, right sum, left sum), when small enough, and the early
    /// part's by `early_key` (one zero entry in the paper's model).
    reward_table: Option<(Vec<i32>, Vec<i32>)>,
    /// Ticks per solver score unit: every score is a multiple of it.
    score_unit: i64,
}

fn gcd(a: i64, b: i64) -> i64 {
    let (mut a, mut b) = (a.unsigned_abs(), b.unsigned_abs());
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a as i64
}

impl Graph {
    fn build(model: &Model, limits: &OptimumLimits) -> Result<Graph, NotExact> {
        if model.tables.transit.is_some() {
            return Err(NotExact::ContactPlanes);
        }
        let plan = model.plan();
        let grounds = |leg: usize| model.tables.vertical[leg].positions.iter().any(|&p| p <= 0);
        let legs: Vec<usize> = (0..plan.legs()).filter(|&leg| grounds(leg)).collect();
        let collapsed_legs = (0..plan.legs())
            .filter(|&leg| !grounds(leg))
            .fold(0u16, |mask, leg| mask | 1 << leg);

        // Scores in units of their common divisor keep relative values small (see ValueRange).
        let unit_displacement = legs
            .iter()
            .flat_map(|&leg| {
                let base = model.tables.leg_base_row[leg] as usize * 4;
                model.tables.transitions[base..base + model.leg_states(leg) * 4]
                    .iter()
                    .flat_map(|t| [t.grounded_displacement as i64, t.early_displacement as i64])
            })
            .fold(0, gcd)
            .max(1);
        let score_unit = model
            .tables
            .stance_scores
            .iter()
            .chain(&model.tables.early_scores)
            .flat_map(|s| {
                [
                    s.forward_multiplier * unit_displacement,
                    s.right_multiplier * unit_displacement,
                    s.left_multiplier * unit_displacement,
                    s.balance_ticks,
                ]
            })
            .fold(0, gcd)
            .max(1);
        let solver_scores = |stance_scores: &[super::StanceScore]| -> Vec<Score> {
            stance_scores
                .iter()
                .map(|s| Score {
                    forward: s.forward_multiplier * unit_displacement / score_unit,
                    right: s.right_multiplier * unit_displacement / score_unit,
                    left: s.left_multiplier * unit_displacement / score_unit,
                    balance: s.balance_ticks / score_unit,
                })
                .collect()
        };
        let scores = solver_scores(&model.tables.stance_scores);
        let early_scores = solver_scores(&model.tables.early_scores);
        let has_early = model.has_early();

        // The dense reward table's index: stance * (right span * left span) + (right + right
        // offset) * left span + (left + left offset), each part added leg by leg.
        let mut reach = [0i64; 2];
        for &leg in &legs {
            let base = model.tables.leg_base_row[leg] as usize * 4;
            let most = model.tables.transitions[base..base + model.leg_states(leg) * 4]
                .iter()
                .map(|t| {
                    (t.grounded_displacement as i64 / unit_displacement)
                        .abs()
                        .max((t.early_displacement as i64 / unit_displacement).abs())
                })
                .max()
                .unwrap_or(0);
            reach[leg % 2] += most;
        }
        let (right_span, left_span) = (2 * reach[0] + 1, 2 * reach[1] + 1);
        let stance_span = right_span * left_span;
        let key_offset = reach[0] * left_span + reach[1];
        // Every move's score key (stance, right sum, left sum) is an i32: displacements too fine
        // for that (capabilities to the thousandth, say) have no exact solution here.
        let keys = (scores.len() as i64).saturating_mul(stance_span);
        if keys > i32::MAX as i64 {
            return Err(NotExact::ScoreKeys { keys: keys as u64 });
        }

        // Per solved leg: its quotient automaton, and the distinct outcomes from each class.
        let quotients: Vec<LegQuotient> = legs
            .iter()
            .map(|&leg| LegQuotient::of(model, leg, unit_displacement))
            .collect();
        let states: u64 = quotients.iter().map(|q| q.classes() as u64).product();
        let pass_moves = states.saturating_mul(1 << (2 * legs.len()));
        if pass_moves > limits.max_pass_moves {
            return Err(NotExact::TooManyMoves {
                moves: pass_moves,
                limit: limits.max_pass_moves,
            });
        }
        let states = states as usize;
        let mut stride = 1u32;
        let mut leg_tables = Vec::with_capacity(legs.len());
        for (&leg, quotient) in legs.iter().zip(&quotients) {
            let mut table = OutcomeTable {
                offsets: vec![0],
                outcomes: Vec::new(),
            };
            for &representative in &quotient.representative {
                let first = table.outcomes.len();
                for (action, &(next_local, grounded, displacement, before, early)) in
                    quotient.moves[representative as usize].iter().enumerate()
                {
                    let right = leg.is_multiple_of(2);
                    let grounded = grounded as u16;
                    let before = before as u16;
                    let side_key = |d: i64| {
                        if right {
                            d as i32 * left_span as i32
                        } else {
                            d as i32
                        }
                    };
                    let outcome = Outcome {
                        next: quotient.class_of[next_local as usize] * stride,
                        key: ((grounded as i64) << leg) as i32 * stance_span as i32
                            + side_key(displacement),
                        early_key: ((before as i64) << leg) as i32 * stance_span as i32
                            + side_key(early),
                        stance: grounded << leg,
                        before: before << leg,
                        action: (action as u16) << (2 * leg),
                        right: if right { displacement as i16 } else { 0 },
                        left: if right { 0 } else { displacement as i16 },
                        early_right: if right { early as i16 } else { 0 },
                        early_left: if right { 0 } else { early as i16 },
                    };
                    // Commands with the same outcome are interchangeable; keep the first.
                    let same = |o: &Outcome| {
                        o.next == outcome.next
                            && o.key == outcome.key
                            && o.early_key == outcome.early_key
                    };
                    if !table.outcomes[first..].iter().any(same) {
                        table.outcomes.push(outcome);
                    }
                }
                table.offsets.push(table.outcomes.len() as u32);
            }
            leg_tables.push(table);
            stride *= quotient.classes() as u32;
        }
        let most_displacement = reach;

        // Relative values are at most (states moves) x (twice the largest score) x (a cycle
        // length, at most states): refuse what 64 bits cannot hold with room to spare.
        let part_max = |scores: &[Score]| {
            scores
                .iter()
                .map(|s| {
                    let (r, l) = (most_displacement[0], most_displacement[1]);
                    (r + l) * s.forward + (r * s.right).max(l * s.left) + s.balance.abs()
                })
                .max()
                .unwrap_or(0)
        };
        let max_score = part_max(&scores) + part_max(&early_scores);
        let range = (states as i128).pow(2) * 2 * (max_score as i128 + 1);
        if range > (i64::MAX / 4) as i128 {
            return Err(NotExact::ValueRange {
                states: states as u64,
                max_score,
            });
        }

        let table_len = (scores.len() as i64 * stance_span) as usize;
        let dense = |scores: &[Score]| {
            let mut table = vec![0i32; table_len];
            for (stance, score) in scores.iter().enumerate() {
                for right in -reach[0]..=reach[0] {
                    for left in -reach[1]..=reach[1] {
                        let key =
                            stance as i64 * stance_span + right * left_span + left + key_offset;
                        table[key as usize] = score.of(right, left) as i32;
                    }
                }
            }
            table
        };
        let reward_table =
            (table_len <= MAX_REWARD_TABLE && max_score <= i32::MAX as i64).then(|| {
                let early = if has_early {
                    dense(&early_scores)
                } else {
                    vec![0]
                };
                (dense(&scores), early)
            });

        // Combine the lowest legs into the inner table; its size is the product of their outcome
        // counts.
        let mut inner_legs = 0;
        let mut entries = 1usize;
        let mut inner_span = 1usize;
        while inner_legs < legs.len().min(3) {
            let table = &leg_tables[inner_legs];
            if inner_legs > 0 && entries * table.outcomes.len() > MAX_INNER_ENTRIES {
                break;
            }
            entries *= table.outcomes.len();
            inner_span *= table.states();
            inner_legs += 1;
        }
        let mut inner = OutcomeTable {
            offsets: vec![0],
            outcomes: Vec::new(),
        };
        for combined in 0..inner_span {
            let mut partial = vec![Outcome {
                key: key_offset as i32,
                early_key: if has_early { key_offset as i32 } else { 0 },
                ..Outcome::default()
            }];
            let mut rest = combined;
            for table in &leg_tables[..inner_legs] {
                let local = rest % table.states();
                rest /= table.states();
                partial = partial
                    .iter()
                    .flat_map(|p| table.of(local).iter().map(move |o| p.join(*o)))
                    .collect();
            }
            inner.outcomes.extend(partial);
            inner.offsets.push(inner.outcomes.len() as u32);
        }
        let outer = leg_tables.split_off(inner_legs);
        Ok(Graph {
            legs,
            collapsed_legs,
            states,
            inner_span,
            inner,
            outer,
            scores,
            early_scores,
            reward_table,
            score_unit,
        })
    }

    /// States a pass examines between two calls of the stop hook.
    /// Most blocks [`Graph::for_each_move_group`] visits from one state: the product of the outer
    /// legs' largest outcome lists.
    fn blocks_per_state(&self) -> usize {
        self.outer
            .iter()
            .map(|table| {
                (0..table.states())
                    .map(|class| table.of(class).len())
                    .max()
                    .unwrap_or(1)
            })
            .product()
    }

    fn states_per_check(&self) -> usize {
        (MOVES_PER_CHECK >> (2 * self.legs.len())).max(1) as usize
    }

    /// The state the move `action` leads to from `state`: each action is enumerated once, so the
    /// 100-move horizon keeps only its best actions and follows them back through this.
    fn next_state(&self, state: usize, action: u16) -> Option<usize> {
        let mut found = None;
        self.for_each_move_group(state, |base, inner| {
            if found.is_none()
                && let Some(e) = inner.iter().find(|e| base.action | e.action == action)
            {
                found = Some((base.next + e.next) as usize);
            }
        });
        found
    }

    /// Calls `visit(base, inner)` for every combination of the outer legs' outcomes from `state`:
    /// each move from `state` is `base.join(e)` for one `e` of `inner`.
    #[inline(always)]
    fn for_each_move_group<F: FnMut(Outcome, &[Outcome])>(&self, state: usize, mut visit: F) {
        let inner = self.inner.of(state % self.inner_span);
        let count = self.outer.len();
        if count == 0 {
            visit(Outcome::default(), inner);
            return;
        }
        let mut lists: [&[Outcome]; MAX_LEGS] = [&[]; MAX_LEGS];
        let mut rest = state / self.inner_span;
        for (j, table) in self.outer.iter().enumerate() {
            lists[j] = table.of(rest % table.states());
            rest /= table.states();
        }
        let mut position = [0usize; MAX_LEGS];
        // partial[j + 1] = partial[j] joined with outer leg j's current outcome.
        let mut partial = [Outcome::default(); MAX_LEGS + 1];
        for j in 0..count {
            partial[j + 1] = partial[j].join(lists[j][0]);
        }
        loop {
            visit(partial[count], inner);
            // Advance the odometer, last outer leg fastest.
            let mut j = count;
            loop {
                if j == 0 {
                    return;
                }
                j -= 1;
                position[j] += 1;
                if position[j] < lists[j].len() {
                    break;
                }
                position[j] = 0;
            }
            for k in j..count {
                partial[k + 1] = partial[k].join(lists[k][position[k]]);
            }
        }
    }

    /// The move that relaxes every actuator: each leg's first outcome.
    fn relaxing_move(&self, state: usize) -> Outcome {
        let mut outcome = self.inner.of(state % self.inner_span)[0];
        let mut rest = state / self.inner_span;
        for table in &self.outer {
            outcome = outcome.join(table.of(rest % table.states())[0]);
            rest /= table.states();
        }
        outcome
    }

    /// The optimum whose witness plays `start` then repeats `cycle` (activation codes), the cycle
    /// scoring `cycle_units` solver units, found in `iterations` passes of policy iteration (0 when
    /// read off the 100-move optimum's repetition).
    fn optimum(
        &self,
        model: &Model,
        start: &[u16],
        cycle: &[u16],
        cycle_units: i64,
        iterations: u32,
    ) -> Result<Optimum, GaitError> {
        let to_activations =
            |codes: &[u16]| codes.iter().map(|&c| Activation(c)).collect::<Vec<_>>();
        Ok(Optimum {
            gain: Gain {
                cycle_ticks: cycle_units * self.score_unit,
                cycle_moves: cycle.len() as u64,
            },
            witness: Gait::new(model.plan(), to_activations(start), to_activations(cycle))?,
            states: (0..model.plan().legs())
                .map(|leg| model.leg_states(leg) as u64)
                .product(),
            solved_states: self.states as u64,
            activations: 1 << (2 * self.legs.len()),
            collapsed_legs: self.collapsed_legs,
            iterations,
        })
    }

    /// A shortest move sequence from the relaxed state (index 0) to a state where `is_target`
    /// holds, the best-scoring one among the shortest (so a witness loses as little as possible
    /// to its start), and the state it ends in.
    fn shortest_entry(&self, is_target: impl Fn(usize) -> bool) -> (Vec<u16>, usize) {
        self.shortest_path(0, is_target)
    }

    /// [`Graph::shortest_entry`] from state `from`. Layer by layer; within a layer each state
    /// keeps its best-scoring parent.
    fn shortest_path(&self, from: usize, is_target: impl Fn(usize) -> bool) -> (Vec<u16>, usize) {
        if is_target(from) {
            return (Vec::new(), from);
        }
        const UNREACHED: u32 = u32::MAX;
        let mut depth = vec![UNREACHED; self.states];
        let mut score = vec![i64::MIN; self.states];
        let mut parent: Vec<(u32, u16)> = vec![(0, 0); self.states];
        depth[from] = 0;
        score[from] = 0;
        let mut frontier = vec![from];
        let mut layer = 0;
        let entry = loop {
            assert!(!frontier.is_empty(), "the target states are reachable");
            let mut next_frontier = Vec::new();
            for &s in &frontier {
                self.for_each_move_group(s, |base, inner| {
                    for e in inner {
                        let o = base.join(*e);
                        let t = o.next as usize;
                        let total = score[s] + self.score(&o);
                        if depth[t] == UNREACHED {
                            depth[t] = layer + 1;
                            next_frontier.push(t);
                        } else if depth[t] != layer + 1 || total <= score[t] {
                            continue;
                        }
                        score[t] = total;
                        parent[t] = (s as u32, o.action);
                    }
                });
            }
            layer += 1;
            let best = next_frontier
                .iter()
                .copied()
                .filter(|&t| is_target(t))
                .max_by(|&a, &b| score[a].cmp(&score[b]).then(b.cmp(&a)));
            if let Some(t) = best {
                break t;
            }
            frontier = next_frontier;
        };
        let mut start = Vec::new();
        let mut s = entry;
        while s != from {
            let (p, code) = parent[s];
            start.push(code);
            s = p as usize;
        }
        start.reverse();
        (start, entry)
    }

    /// The state `codes` lead to from `from`.
    fn played_from(&self, from: usize, codes: &[u16]) -> usize {
        codes.iter().fold(from, |state, &code| {
            self.next_state(state, code)
                .expect("a played move is one of the state's moves")
        })
    }

    /// `played`, then a shortest path into the cycle of `gait` (a gait from the relaxed state),
    /// then that cycle forever (see [`Graph::play_then_loop`]).
    fn play_then_cycle(
        &self,
        model: &Model,
        played: &[u16],
        gait: &Gait,
    ) -> Result<Gait, GaitError> {
        let codes = |list: &[Activation]| list.iter().map(|a| a.0).collect::<Vec<u16>>();
        let loop_from = self.played_from(0, &codes(gait.start()));
        self.play_then_loop(model, played, loop_from, &codes(gait.iterative()))
    }

    /// `played` (a move sequence from the relaxed state), then a shortest path into the moves of
    /// `looped` repeated from state `loop_from`, then those moves forever: a gait whose first
    /// `played.len()` moves are `played` and whose long run is that of `looped` from
    /// `loop_from`. Every (state, phase) pair the repetition visits until a pair repeats is an
    /// entry (what follows it is the rest of the same walk), including states before its loop:
    /// `loop_from` need not be on it (a witness whose start was shortened by a move that its
    /// cycle ends with starts one state before its loop).
    fn play_then_loop(
        &self,
        model: &Model,
        played: &[u16],
        loop_from: usize,
        looped: &[u16],
    ) -> Result<Gait, GaitError> {
        let mut phase_of: HashMap<usize, usize> = HashMap::new();
        let mut visited: std::collections::HashSet<(usize, usize)> = Default::default();
        let (mut state, mut phase) = (loop_from, 0usize);
        while visited.insert((state, phase)) {
            phase_of.entry(state).or_insert(phase);
            state = self
                .next_state(state, looped[phase])
                .expect("a loop move is one of the state's moves");
            phase = (phase + 1) % looped.len();
        }
        let end = self.played_from(0, played);
        let (path, entry) = self.shortest_path(end, |s| phase_of.contains_key(&s));
        let mut cycle = looped.to_vec();
        cycle.rotate_left(phase_of[&entry]);
        gait_of(model, played.iter().copied().chain(path).collect(), cycle)
    }

    /// The score of a move in solver units.
    fn score(&self, outcome: &Outcome) -> i64 {
        RewardArithmetic(&self.scores, &self.early_scores).reward(&Outcome::default(), outcome)
    }
}

/// The best move a pass found from one state.
#[derive(Copy, Clone, Debug, Default)]
struct Candidate {
    rank: u32,
    value: i64,
    next: u32,
    action: u16,
    reward: i64,
}

/// A cycle's mean, reduced: `ticks / moves` in solver units.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
struct Mean {
    ticks: i64,
    moves: i64,
}

impl Mean {
    fn cmp(&self, other: &Mean) -> Ordering {
        (self.ticks as i128 * other.moves as i128).cmp(&(other.ticks as i128 * self.moves as i128))
    }
}

/// The tight loop of a pass: the moves `base.join(e)` for every `e` of `inner`, against `best`
/// (highest rank of the next state's mean first, then highest `q reward + bias(next)`). Only the
/// winning index is tracked in the loop, so it keeps its state in registers.
#[inline(always)]
fn scan_block<R: Rewards, const SINGLE_GAIN: bool>(
    base: Outcome,
    inner: &[Outcome],
    rewards: R,
    bias: &[i64],
    rank: &[u32],
    q: i64,
    best: &mut Candidate,
) {
    let (mut best_rank, mut best_value) = (best.rank, best.value);
    let mut winner = usize::MAX;
    for (index, e) in inner.iter().enumerate() {
        let next = (base.next + e.next) as usize;
        let next_rank = if SINGLE_GAIN { 0 } else { rank[next] };
        if next_rank < best_rank {
            continue;
        }
        let value = rewards.reward(&base, e) * q + bias[next];
        if next_rank > best_rank || value > best_value {
            (best_rank, best_value, winner) = (next_rank, value, index);
        }
    }
    if winner != usize::MAX {
        let e = &inner[winner];
        *best = Candidate {
            rank: best_rank,
            value: best_value,
            next: base.next + e.next,
            action: base.action | e.action,
            reward: rewards.reward(&base, e),
        };
    }
}

/// `pass(0..n)`, the states cut into chunks of `states_per_check` that `threads` threads take in
/// turn (one thread for small graphs); each state's result depends on nothing shared, so the
/// result does not depend on the thread count. Chunks rather than one range a thread: the solver
/// runs niced beside the learner, and a thread that shares its core gets less of it, so equal
/// ranges would leave the other thread waiting at the end of every pass.
fn split_states<T: Send, F: Fn(std::ops::Range<usize>) -> Vec<T> + Sync>(
    n: usize,
    threads: usize,
    states_per_check: usize,
    stop: StopHook,
    pass: F,
) -> Option<Vec<T>> {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let states_per_check = states_per_check.max(1);
    let chunks = n.div_ceil(states_per_check);
    let chunk_range =
        |chunk: usize| chunk * states_per_check..((chunk + 1) * states_per_check).min(n);
    if threads <= 1 || n < 1024 {
        // Between chunks the hook is asked, so a stop never waits for a pass.
        let mut out = Vec::with_capacity(n);
        for chunk in 0..chunks {
            if stop() {
                return None;
            }
            out.extend(pass(chunk_range(chunk)));
        }
        return Some(out);
    }
    let next_chunk = AtomicUsize::new(0);
    let stopped = AtomicBool::new(false);
    let worker = || -> Vec<(usize, Vec<T>)> {
        let mut done = Vec::new();
        while !stopped.load(Ordering::Relaxed) {
            let chunk = next_chunk.fetch_add(1, Ordering::Relaxed);
            if chunk >= chunks {
                break;
            }
            if stop() {
                stopped.store(true, Ordering::Relaxed);
                break;
            }
            done.push((chunk, pass(chunk_range(chunk))));
        }
        done
    };
    let worker = &worker;
    let mut parts: Vec<Option<Vec<T>>> = (0..chunks).map(|_| None).collect();
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads).map(|_| scope.spawn(worker)).collect();
        for handle in handles {
            for (chunk, out) in handle.join().expect("a pass over the states panicked") {
                parts[chunk] = Some(out);
            }
        }
    });
    if stopped.load(Ordering::Relaxed) {
        return None;
    }
    parts
        .into_iter()
        .try_fold(Vec::with_capacity(n), |mut all, part| {
            all.extend(part?);
            Some(all)
        })
}

const UNSEEN: u32 = 0;
const DONE: u32 = u32::MAX;

/// Policy iteration state: the policy (one move per state) and its evaluation.
struct Howard<'g> {
    graph: &'g Graph,
    next: Vec<u32>,
    action: Vec<u16>,
    reward: Vec<i64>,
    /// Per state: index into `means` of the cycle it falls into.
    class: Vec<u32>,
    on_cycle: Vec<bool>,
    means: Vec<Mean>,
    /// Per state: its relative value, scaled by its mean's denominator.
    bias: Vec<i64>,
    /// Per state: the rank of its mean among the distinct means (equal means, equal ranks).
    rank: Vec<u32>,
    /// Whether every state has the same mean, so a pass can ignore ranks.
    single_gain: bool,
    mark: Vec<u32>,
    position: Vec<u32>,
}

impl<'g> Howard<'g> {
    /// Starts from the policy that relaxes every actuator (the first outcome of every leg).
    fn new(graph: &'g Graph) -> Howard<'g> {
        let n = graph.states;
        let mut next = vec![0u32; n];
        let mut reward = vec![0i64; n];
        for state in 0..n {
            let outcome = graph.relaxing_move(state);
            next[state] = outcome.next;
            reward[state] = graph.score(&outcome);
        }
        Howard {
            graph,
            next,
            action: vec![0; n],
            reward,
            class: vec![0; n],
            on_cycle: vec![false; n],
            means: Vec::new(),
            bias: vec![0; n],
            rank: vec![0; n],
            single_gain: false,
            mark: vec![UNSEEN; n],
            position: vec![0; n],
        }
    }

    /// Policy evaluation: every state's cycle mean (as a rank among the distinct means) and its
    /// relative value, `bias(s) = q (reward(s) - mean) + bias(next(s))` with `q` the mean's
    /// denominator, zero at the lowest-numbered state of each cycle. That choice is a function of
    /// the cycle alone, so a cycle the policy keeps keeps its values, which is what makes policy
    /// iteration terminate.
    fn evaluate(&mut self) {
        let n = self.graph.states;
        self.means.clear();
        self.mark.fill(UNSEEN);
        self.on_cycle.fill(false);
        let mut path: Vec<u32> = Vec::new();
        let mut walk = 0u32;
        for start in 0..n {
            if self.mark[start] == DONE {
                continue;
            }
            walk += 1;
            path.clear();
            let mut u = start;
            while self.mark[u] == UNSEEN {
                self.mark[u] = walk;
                self.position[u] = path.len() as u32;
                path.push(u as u32);
                u = self.next[u] as usize;
            }
            let tree_end = if self.mark[u] == walk {
                // A new cycle: path[position(u)..].
                let begin = self.position[u] as usize;
                let cycle = &path[begin..];
                let ticks: i64 = cycle.iter().map(|&c| self.reward[c as usize]).sum();
                let moves = cycle.len() as i64;
                let divisor = gcd(ticks, moves).max(1);
                let mean = Mean {
                    ticks: ticks / divisor,
                    moves: moves / divisor,
                };
                let class = self.means.len() as u32;
                self.means.push(mean);
                let reference = (0..cycle.len())
                    .min_by_key(|&k| cycle[k])
                    .expect("cycles are not empty");
                let len = cycle.len();
                let root = cycle[reference] as usize;
                self.bias[root] = 0;
                // Walk the cycle backwards from the reference, each node from its successor.
                for back in 1..len {
                    let w = cycle[(reference + len - back) % len] as usize;
                    let successor = self.next[w] as usize;
                    self.bias[w] = self.reward[w] * mean.moves - mean.ticks + self.bias[successor];
                }
                for &c in cycle {
                    self.class[c as usize] = class;
                    self.on_cycle[c as usize] = true;
                    self.mark[c as usize] = DONE;
                }
                begin
            } else {
                path.len()
            };
            for &w in path[..tree_end].iter().rev() {
                let w = w as usize;
                let successor = self.next[w] as usize;
                let class = self.class[successor];
                let mean = self.means[class as usize];
                self.class[w] = class;
                self.bias[w] = self.reward[w] * mean.moves - mean.ticks + self.bias[successor];
                self.mark[w] = DONE;
            }
        }
        // Rank the distinct means so a pass compares gains as integers.
        let mut order: Vec<u32> = (0..self.means.len() as u32).collect();
        order.sort_by(|&a, &b| self.means[a as usize].cmp(&self.means[b as usize]));
        let mut rank_of = vec![0u32; self.means.len()];
        let mut rank = 0u32;
        for (k, &class) in order.iter().enumerate() {
            if k > 0
                && self.means[class as usize].cmp(&self.means[order[k - 1] as usize])
                    == Ordering::Greater
            {
                rank += 1;
            }
            rank_of[class as usize] = rank;
        }
        for state in 0..n {
            self.rank[state] = rank_of[self.class[state] as usize];
        }
        self.single_gain = rank == 0;
    }

    /// The best move from each state of `range`: highest gain rank first, then (for moves into the
    /// state's own gain class) highest `q reward + bias(next)`. The current move starts as best, so
    /// it is kept on ties.
    fn best_moves(&self, range: std::ops::Range<usize>) -> Vec<Candidate> {
        let graph = self.graph;
        let arithmetic = RewardArithmetic(&graph.scores, &graph.early_scores);
        match (&graph.reward_table, self.single_gain) {
            (Some((late, early)), true) => {
                self.best_moves_with::<_, true>(range, RewardTable(late, early))
            }
            (Some((late, early)), false) => {
                self.best_moves_with::<_, false>(range, RewardTable(late, early))
            }
            (None, true) => self.best_moves_with::<_, true>(range, arithmetic),
            (None, false) => self.best_moves_with::<_, false>(range, arithmetic),
        }
    }

    /// The pass for one way of scoring; with `SINGLE_GAIN` every rank is 0 and is not read.
    fn best_moves_with<R: Rewards, const SINGLE_GAIN: bool>(
        &self,
        range: std::ops::Range<usize>,
        rewards: R,
    ) -> Vec<Candidate> {
        let graph = self.graph;
        let (bias, rank) = (&self.bias[..], &self.rank[..]);
        range
            .map(|state| {
                let mean = self.means[self.class[state] as usize];
                let mut best = Candidate {
                    rank: rank[state],
                    value: bias[state] + mean.ticks,
                    next: self.next[state],
                    action: self.action[state],
                    reward: self.reward[state],
                };
                graph.for_each_move_group(state, |base, inner| {
                    scan_block::<R, SINGLE_GAIN>(
                        base, inner, rewards, bias, rank, mean.moves, &mut best,
                    );
                });
                best
            })
            .collect()
    }

    /// One improvement pass; returns whether the policy changed. States whose best move reaches a
    /// higher gain switch first (gain improvement); only when none can, states switch to moves
    /// that raise their relative value (bias improvement).
    /// `None` when `stop` abandoned the pass (nothing changed).
    fn improve(&mut self, threads: usize, stop: StopHook) -> Option<bool> {
        let this = &*self;
        let candidates = split_states(
            self.graph.states,
            threads,
            self.graph.states_per_check(),
            stop,
            |range| this.best_moves(range),
        )?;
        let gain_step = candidates
            .iter()
            .enumerate()
            .any(|(s, c)| c.rank > self.rank[s]);
        let mut changed = false;
        for (state, c) in candidates.iter().enumerate() {
            let mean = self.means[self.class[state] as usize];
            let switch = if gain_step {
                c.rank > self.rank[state]
            } else {
                c.value > self.bias[state] + mean.ticks
            };
            if switch {
                self.next[state] = c.next;
                self.action[state] = c.action;
                self.reward[state] = c.reward;
                changed = true;
            }
        }
        Some(changed)
    }

    /// The witness from the relaxed state (index 0): a shortest path into an optimal cycle of the
    /// final policy, the best-scoring one among the shortest (so the 100-move fitness loses as
    /// little as possible to the start), then that cycle from where the path enters it. Returns
    /// activation codes, and (code, reward) per cycle move.
    fn witness(&self) -> (Vec<u16>, Vec<(u16, i64)>) {
        let graph = self.graph;
        let target_mean = self.means[self.class[0] as usize];
        let is_target = |s: usize| {
            self.on_cycle[s] && self.means[self.class[s] as usize].cmp(&target_mean).is_eq()
        };
        let (start, entry) = graph.shortest_entry(is_target);
        let mut cycle = Vec::new();
        let mut s = entry;
        loop {
            cycle.push((self.action[s], self.reward[s]));
            s = self.next[s] as usize;
            if s == entry {
                break;
            }
        }
        (start, cycle)
    }
}

#[cfg(test)]
mod tests;

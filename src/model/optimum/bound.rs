//! Upper bounds on the long-run average score, for state graphs too large to solve exactly, and the
//! best gait known there.
//!
//! Two bounds, both proved for every cyclic gait (docs/optimum.md):
//! - per move: no move scores more than the largest one-move backward movement of any leg (the
//!   mean over grounded legs is at most their largest, and deductions are never negative);
//! - duty factor: over a cycle a foot moves back exactly as far as it moves forward, at most `r`
//!   per move either way, so it pushes at most `r L / 2` in `L` moves. Pricing each leg's push at
//!   `λ_i` (ticks per quantum) gives, for every `λ >= 0`,
//!   `mean <= Σ λ_i r_i / 2 + max(0, max over stable stances S of Σ_{i in S} r_i (f_S - λ_i)^+ - b_S)`
//!   where `f_S` is the stance's forward multiplier (ticks per quantum per grounded leg) and `b_S`
//!   its balance deduction. The prices are the solution of that linear programme (solved with
//!   microlp), rounded to whole ticks, and the bound is evaluated exactly in integers at them, so
//!   it holds whatever the floating-point solver's accuracy.

use super::{Gain, NotExact, OptimumLimits, long_run_gain, solve_exact};
use crate::activation::Activation;
use crate::body::BodyPlan;
use crate::capabilities::{LegCapabilities, LegPatch, LegSelector};
use crate::gait::{Gait, reference};
use crate::model::{Model, TICKS_PER_QUANTUM, ticks_to_units};

/// An upper bound on every cyclic gait's long-run average, in ticks per move.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UpperBound {
    /// No move scores more than the largest one-move backward movement of any leg.
    pub per_move_ticks: i64,
    /// The duty-factor bound at `duty_prices`.
    pub duty_ticks: i64,
    /// Per leg, the price (ticks per quantum of push) that proves `duty_ticks`; 0 for legs that
    /// never ground.
    pub duty_prices: Vec<i64>,
}

impl UpperBound {
    /// The tightest of the bounds.
    pub fn ticks(&self) -> i64 {
        self.per_move_ticks.min(self.duty_ticks)
    }

    pub fn fitness(&self) -> f64 {
        ticks_to_units(self.ticks())
    }
}

/// The answer for a model without an exact solution: the bound and the best gait known.
#[derive(Clone, Debug)]
pub struct Bounded {
    pub reason: NotExact,
    pub bound: UpperBound,
    pub best_known: Gait,
    pub best_known_gain: Gain,
    /// Where the best known gait came from.
    pub best_known_source: String,
}

impl Bounded {
    /// The best known gait meets the bound, so it is optimal.
    pub fn certified(&self) -> bool {
        self.best_known_gain.reaches(self.bound.ticks())
    }
}

/// What the duty-factor bound needs of the model.
struct DutyData {
    /// Largest one-move horizontal movement per leg (quanta); `None` for legs that never ground.
    stroke_rate: Vec<Option<i64>>,
    /// Stances of grounding legs that move the body (the stable ones, and in version 2 the
    /// unstable ones too): (mask, forward multiplier, balance ticks).
    stances: Vec<(u16, i64, i64)>,
    /// The same for the early part of a move (version 2), by the stance before the move; empty in
    /// the paper's model.
    early_stances: Vec<(u16, i64, i64)>,
}

impl DutyData {
    fn of(model: &Model) -> DutyData {
        let legs = model.plan().legs();
        let stroke_rate: Vec<Option<i64>> = (0..legs)
            .map(|leg| {
                let grounds = model.tables.vertical[leg].positions.iter().any(|&p| p <= 0);
                let axis = &model.tables.horizontal[leg];
                let most = (0..axis.len())
                    .flat_map(|h| {
                        axis.next[h]
                            .iter()
                            .map(move |&n| (axis.positions[n as usize] - axis.positions[h]).abs())
                    })
                    .max()
                    .unwrap_or(0);
                grounds.then_some(most)
            })
            .collect();
        let groundable: u16 = (0..legs)
            .filter(|&leg| stroke_rate[leg].is_some())
            .fold(0, |mask, leg| mask | 1 << leg);
        let moving = |scores: &[crate::model::StanceScore]| -> Vec<(u16, i64, i64)> {
            model
                .tables
                .stances
                .iter()
                .zip(scores)
                .filter(|(info, score)| {
                    score.forward_multiplier > 0 && info.mask & !groundable == 0
                })
                .map(|(info, score)| (info.mask, score.forward_multiplier, score.balance_ticks))
                .collect()
        };
        DutyData {
            stroke_rate,
            stances: moving(&model.tables.stance_scores),
            early_stances: moving(&model.tables.early_scores),
        }
    }

    /// Twice the bound at the given prices, exactly.
    fn doubled_bound(&self, prices: &[i64]) -> i128 {
        let linear: i128 = self
            .stroke_rate
            .iter()
            .zip(prices)
            .map(|(r, &p)| r.unwrap_or(0) as i128 * p as i128)
            .sum();
        // A move's parts (version 2: early by the stance before, late by the stance after) each
        // push at most a stroke rate per grounded leg, and together no more than the whole move.
        let best_stance = |stances: &[(u16, i64, i64)]| {
            stances
                .iter()
                .map(|&(mask, forward, balance)| {
                    let push: i128 = (0..self.stroke_rate.len())
                        .filter(|&leg| mask >> leg & 1 == 1)
                        .map(|leg| {
                            self.stroke_rate[leg].unwrap_or(0) as i128
                                * (forward - prices[leg]).max(0) as i128
                        })
                        .sum();
                    push - balance as i128
                })
                .max()
                .unwrap_or(0)
                .max(0)
        };
        linear + 2 * (best_stance(&self.stances) + best_stance(&self.early_stances))
    }

    /// The prices minimising the bound: the linear programme in model units (prices as fractions
    /// of a unit of forward movement per unit of push), rounded to ticks per quantum.
    fn prices(&self) -> Option<Vec<i64>> {
        use microlp::{ComparisonOp, OptimizationDirection, Problem};
        let unit = TICKS_PER_QUANTUM as f64;
        let quanta = crate::capabilities::QUANTA_PER_UNIT as f64;
        let mut lp = Problem::new(OptimizationDirection::Minimize);
        let prices: Vec<Option<microlp::Variable>> = self
            .stroke_rate
            .iter()
            .map(|r| r.map(|r| lp.add_var(r as f64 / quanta / 2.0, (0.0, f64::INFINITY))))
            .collect();
        let excess = lp.add_var(1.0, (0.0, f64::INFINITY));
        for &(mask, forward, balance) in &self.stances {
            let mut row = vec![(excess, 1.0)];
            for (leg, price) in prices.iter().enumerate() {
                let (Some(price), Some(r)) = (price, self.stroke_rate[leg]) else {
                    continue;
                };
                if mask >> leg & 1 == 0 {
                    continue;
                }
                // surplus >= forward - price, surplus >= 0; the stance row takes r * surplus.
                let surplus = lp.add_var(0.0, (0.0, f64::INFINITY));
                lp.add_constraint(
                    [(surplus, 1.0), (*price, 1.0)],
                    ComparisonOp::Ge,
                    forward as f64 / unit,
                );
                row.push((surplus, -(r as f64) / quanta));
            }
            lp.add_constraint(row, ComparisonOp::Ge, -(balance as f64) / (unit * quanta));
        }
        let solution = lp.solve().ok()?.into_solution().ok()?;
        Some(
            prices
                .iter()
                .map(|p| {
                    p.map_or(0, |p| {
                        (solution.var_value(p) * unit).round().max(0.0) as i64
                    })
                })
                .collect(),
        )
    }
}

/// Both bounds. The duty-factor bound falls back to prices of zero (the best single stance) if the
/// linear programme fails, which keeps it valid.
pub fn upper_bound(model: &Model) -> UpperBound {
    if matches!(
        model.weights().version,
        crate::model::ModelVersion::V3
            | crate::model::ModelVersion::V4
            | crate::model::ModelVersion::V5
            | crate::model::ModelVersion::V6
    ) {
        // Versions 3 and 4: stances carry no multipliers (contacts decide each tenth), so only the
        // per-move bound holds.
        let per_move_ticks = model.per_move_bound_ticks();
        return UpperBound {
            per_move_ticks,
            duty_ticks: per_move_ticks,
            duty_prices: vec![0; model.plan().legs()],
        };
    }
    let duty = DutyData::of(model);
    let zero = vec![0i64; model.plan().legs()];
    let mut duty_prices = duty.prices().unwrap_or_else(|| zero.clone());
    if duty.doubled_bound(&zero) < duty.doubled_bound(&duty_prices) {
        duty_prices = zero;
    }
    let doubled = duty.doubled_bound(&duty_prices);
    UpperBound {
        per_move_ticks: model.per_move_bound_ticks(),
        duty_ticks: ((doubled + 1).div_euclid(2)) as i64,
        duty_prices,
    }
}

/// The best gait known without an exact solution, by long-run average: the reference gaits of the
/// body plan, and exact optima of sub-bodies, where legs are held lifted (treated as disabled by
/// the solver, lifted in every activation of the gait) until the rest fits `limits`.
pub fn best_known(model: &Model, limits: &OptimumLimits) -> (String, Gait, Gain) {
    let mut candidates: Vec<(String, Gait)> = match model.plan() {
        BodyPlan::Six => vec![("tripod".to_string(), reference::tripod())],
        BodyPlan::Eight => vec![
            ("quadripod".to_string(), reference::quadripod()),
            ("wave".to_string(), reference::wave()),
        ],
    };
    if let Some(candidate) = sub_body_optimum(model, limits) {
        candidates.push(candidate);
    }
    candidates
        .into_iter()
        .map(|(name, gait)| {
            let gain = long_run_gain(model, gait.start(), gait.iterative(), 0);
            (name, gait, gain)
        })
        .max_by(|a, b| a.2.cmp_exact(&b.2))
        .expect("every body plan has reference gaits")
}

/// Holds the legs with the most states lifted, one more at a time (at most three), until the rest
/// can be solved exactly.
fn sub_body_optimum(model: &Model, limits: &OptimumLimits) -> Option<(String, Gait)> {
    let plan = model.plan();
    let mut by_states: Vec<usize> = (0..plan.legs()).collect();
    by_states.sort_by_key(|&leg| std::cmp::Reverse(model.leg_states(leg)));
    let disabled = LegPatch::from_full(&LegCapabilities::disabled());
    let mut caps = model.capabilities().clone();
    let mut held = Vec::new();
    for &leg in by_states.iter().take(3) {
        caps = caps.patched(LegSelector::One(leg), &disabled).ok()?;
        held.push(leg);
        let sub = Model::with_weights(&caps, model.weights()).ok()?;
        if let Ok(Ok(optimum)) = solve_exact(&sub, limits) {
            let lift = held.iter().fold(0u16, |bits, &l| bits | 1 << (2 * l));
            let lifted = |list: &[Activation]| -> Vec<Activation> {
                list.iter().map(|a| Activation(a.0 | lift)).collect()
            };
            let gait = Gait::new(
                plan,
                lifted(optimum.witness.start()),
                lifted(optimum.witness.iterative()),
            )
            .ok()?;
            let legs: Vec<String> = held.iter().map(|l| l.to_string()).collect();
            return Some((
                format!("exact optimum with legs {} held lifted", legs.join(",")),
                gait,
            ));
        }
    }
    None
}

pub(super) fn bounded(model: &Model, reason: NotExact, limits: &OptimumLimits) -> Bounded {
    let (best_known_source, best_known, best_known_gain) = best_known(model, limits);
    Bounded {
        reason,
        bound: upper_bound(model),
        best_known,
        best_known_gain,
        best_known_source,
    }
}

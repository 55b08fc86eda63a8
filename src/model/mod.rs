//! The walking model: per-leg automata built from measured capabilities, the stance table, and the
//! move-by-move evaluation of the paper's section 4.4 (steps 1-6) in exact fixed-point arithmetic.
//!
//! Scores are integers ("ticks"): lengths are held in milli-units (quanta) and every per-move score
//! is scaled by 840 000 ticks per quantum, so that the mean over any number of grounded legs (840 is
//! divisible by 1..=8) and every documented weight give whole ticks. Sums are then exact and
//! independent of their order, which lets the evaluator skip repeated cycles without changing a
//! single result. docs/model.md states the model in full.

pub mod automaton;
mod kernel;
pub mod optimum;
pub mod stance;
pub(crate) mod transit;

use crate::activation::Activation;
use crate::body::{BodyPlan, MAX_LEGS};
use crate::capabilities::{Capabilities, QUANTA_PER_UNIT, to_quanta};
use automaton::Axis;
pub use stance::StanceInfo;

/// Moves per fitness evaluation (section 5: average forward movement per move after 100 moves).
pub const MOVES_PER_EVALUATION: u32 = 100;

/// Ticks per quantum: a multiple of every grounded-leg count (1..=8) and of the per-mille weights'
/// denominator, so means and weighted deductions are exact integers.
pub const TICKS_PER_QUANTUM: i64 = 840_000;

/// Ticks per model unit of forward movement.
pub const TICKS_PER_UNIT: i64 = TICKS_PER_QUANTUM * QUANTA_PER_UNIT;

/// Which walking model scores the moves (docs/model.md): version 2, the default, or the paper's.
#[derive(
    Copy, Clone, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum ModelVersion {
    /// Model version 2: contact timing within a move (a lifting foot pushes until the handover,
    /// half its lift time into the move, a lowering one from then on), every grounded foot moves
    /// the body whether or not the stance is stable (an unstable one at half the rate: the body
    /// rests on its belly or a tipped foot), no deduction for a stable stance's balance, and a
    /// turning deduction.
    #[default]
    V2,
    /// Model version 3: the transit-plane contacts of docs/model.md section 14: each move in
    /// tenths, every foot where its wires have carried it by the middle of each tenth, the body
    /// resting on the highest plane under its feet and moving with the mean travel of the feet on
    /// it; no deductions (the turning push is reported, not deducted).
    V3,
    /// Model version 4: version 3's carrying feet, each carrying its elastic share of the weight
    /// (docs/model.md section 15): the body moves with their load-weighted travel.
    V4,
    /// Model version 5: version 4 with every footprint where its stroke has carried it along the
    /// body (docs/model.md section 16), for the carrying feet and their shares alike.
    V5,
    /// Model version 6: version 5 scored by the travel along the initial heading: the evaluation's
    /// total times a rational form of `sin θ / θ` of its predicted turn (docs/model.md section 17).
    V6,
    /// The model of Parker et al. as docs/model.md states it for the paper (model version 1):
    /// vertical movement before horizontal, an unstable stance scores exactly 0.
    Paper,
}

impl ModelVersion {
    pub const fn name(self) -> &'static str {
        match self {
            ModelVersion::V2 => "v2",
            ModelVersion::V3 => "v3",
            ModelVersion::V4 => "v4",
            ModelVersion::V5 => "v5",
            ModelVersion::V6 => "v6",
            ModelVersion::Paper => "paper",
        }
    }
}

impl std::fmt::Display for ModelVersion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ModelVersion {
    type Err = String;
    fn from_str(text: &str) -> Result<ModelVersion, String> {
        match text {
            "v2" => Ok(ModelVersion::V2),
            "v3" => Ok(ModelVersion::V3),
            "v4" => Ok(ModelVersion::V4),
            "v5" => Ok(ModelVersion::V5),
            "v6" => Ok(ModelVersion::V6),
            "paper" => Ok(ModelVersion::Paper),
            other => Err(format!(
                "model {other:?}, expected \"v2\", \"v3\", \"v4\", \"v5\", \"v6\" or \"paper\""
            )),
        }
    }
}

/// The deductions of step 5, in milli-units per move (and per mille for the asymmetry ratio), and
/// the model version they belong to.
#[derive(Copy, Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Weights {
    /// The model the weights belong to.
    pub version: ModelVersion,
    /// Deducted per unit of |sum of bank indicators| of the grounded legs.
    pub bank_milli: i64,
    /// Deducted per unit of |sum of pitch indicators| of the grounded legs.
    pub pitch_milli: i64,
    /// Deducted when no diagonally opposite pair is grounded.
    pub missing_pair_milli: i64,
    /// Per mille of |mean backward movement of grounded right legs - that of grounded left legs|.
    pub asymmetry_permille: i64,
    /// Deducted per extreme leg (the front and rear pairs: 0, 1, n - 2, n - 1) not grounded in a
    /// stable stance: the `spread` reading of docs/model.md ("eight-legged optimum"); 0 by default.
    pub missing_extreme_milli: i64,
}

/// How the balance deduction reads the paper's description of stability (docs/model.md).
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StabilityReading {
    /// Bank, pitch and (eight legs) balanced-pair deductions only: the eight-legged optimum is 10.
    #[default]
    Standard,
    /// Also 0.25 u per extreme leg off the ground ("having the widest spread of legs on the ground
    /// would be the most stable, but no gait can keep all the extreme legs (0,1,6&7) continuously
    /// on the ground"), on eight legs: the quadripod scores the paper's 9.5.
    Spread,
}

impl std::str::FromStr for StabilityReading {
    type Err = String;
    fn from_str(text: &str) -> Result<StabilityReading, String> {
        match text {
            "standard" => Ok(StabilityReading::Standard),
            "spread" => Ok(StabilityReading::Spread),
            other => Err(format!(
                "stability reading {other:?}, expected \"standard\" or \"spread\""
            )),
        }
    }
}

/// Model version 2's turning deduction, per mille of the difference between the sides' mean push
/// (docs/model.md, section 13).
pub const V2_TURNING_PERMILLE: i64 = 62;

impl Weights {
    /// The default model's weights (version 2).
    pub const fn defaults(plan: BodyPlan) -> Weights {
        Weights::of(ModelVersion::V2, plan, StabilityReading::Standard)
    }

    /// The paper's model (version 1). Six legs carry no balanced-pair deduction: a hexapod's
    /// diagonal pairs pass through the centre of gravity, so no minimal (three-leg) stable stance
    /// can hold one.
    pub const fn paper(plan: BodyPlan) -> Weights {
        Weights {
            version: ModelVersion::Paper,
            bank_milli: 500,
            pitch_milli: 250,
            missing_pair_milli: match plan {
                BodyPlan::Six => 0,
                BodyPlan::Eight => 500,
            },
            asymmetry_permille: 500,
            missing_extreme_milli: 0,
        }
    }

    /// The weights of a model version under a stability reading. Version 2 deducts nothing for a
    /// stable stance's balance (docs/model.md, section 13) and turns with the sides' pushes.
    /// `Spread` adds the extreme-leg deduction on eight legs only (the six-legged tripod already
    /// pays the paper's 0.5 in bank), in both versions.
    pub const fn of(version: ModelVersion, plan: BodyPlan, reading: StabilityReading) -> Weights {
        let mut weights = match version {
            ModelVersion::Paper => Weights::paper(plan),
            ModelVersion::V2
            | ModelVersion::V3
            | ModelVersion::V4
            | ModelVersion::V5
            | ModelVersion::V6 => Weights {
                version,
                bank_milli: 0,
                pitch_milli: 0,
                missing_pair_milli: 0,
                asymmetry_permille: match version {
                    // docs/reality.md ("Model version 3 in gaitd"): any such deduction lowered
                    // the ranking against physics, so version 3 scores the travel alone.
                    ModelVersion::V3 | ModelVersion::V4 | ModelVersion::V5 | ModelVersion::V6 => 0,
                    _ => V2_TURNING_PERMILLE,
                },
                missing_extreme_milli: 0,
            },
        };
        if let (StabilityReading::Spread, BodyPlan::Eight) = (reading, plan) {
            weights.missing_extreme_milli = 250;
        }
        weights
    }

    /// The default version's weights under a stability reading.
    pub const fn for_reading(plan: BodyPlan, reading: StabilityReading) -> Weights {
        Weights::of(ModelVersion::V2, plan, reading)
    }
}

/// Why a model could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ModelError {
    #[error(
        "leg {leg} {axis} axis reaches more than {max} distinct positions (its extent is too many \
         steps of its rate); use a larger rate or a smaller extent",
        max = automaton::MAX_AXIS_POSITIONS
    )]
    TooFineGrained { leg: usize, axis: &'static str },
}

/// One entry of a leg's transition table: packed so that a move touches 8 bytes per leg.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
struct Transition {
    /// Row (index of the `[Transition; 4]` block) of the next state; top bit: grounded after the
    /// vertical movement.
    next_row_grounded: u32,
    /// Backward movement of the foot in quanta while it is grounded in the move's late part (from
    /// the handover to the end: grounded after the move), else 0. The paper's model has no early
    /// part, and this is the whole move's movement of a foot grounded after it.
    grounded_displacement: i32,
    /// Backward movement of the foot in quanta while it is grounded in the move's early part (from
    /// the start to the handover: grounded before the move), else 0; always 0 in the paper's model.
    early_displacement: i32,
}

const GROUNDED_BIT: u32 = 1 << 31;

/// Per-stance numbers the hot loop needs; zero multipliers for an unstable stance give it score 0.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct StanceScore {
    forward_multiplier: i64,
    right_multiplier: i64,
    left_multiplier: i64,
    balance_ticks: i64,
    /// Vertical-actuator bits of legs that are grounded and have an airborne neighbour: a neighbour
    /// inhibitor on such a leg stops it lifting.
    blocked_lift_bits: u16,
}

/// The motion multipliers of one part of a move on a stance (no balance deduction): the paper's
/// for a stable stance (mean of the grounded feet; side means for the asymmetry), zero for an
/// unstable one; version 2 also moves an unstable stance's body, at half the mean (docs/model.md,
/// section 13).
fn part_multipliers(weights: Weights, s: &StanceInfo) -> StanceScore {
    let (grounded, right, left) = (s.grounded as i64, s.right as i64, s.left as i64);
    let share = match (s.stable, weights.version) {
        // Version 3 scores moves from its contact planes (`transit`), not from the stance.
        (_, ModelVersion::V3 | ModelVersion::V4 | ModelVersion::V5 | ModelVersion::V6) => {
            return StanceScore::default();
        }
        (true, _) => 1,
        (false, ModelVersion::V2) if grounded > 0 => 2,
        (false, _) => return StanceScore::default(),
    };
    let side = |count: i64| {
        if count == 0 {
            0
        } else {
            weights.asymmetry_permille * (840 / (share * count))
        }
    };
    StanceScore {
        forward_multiplier: TICKS_PER_QUANTUM / (share * grounded),
        right_multiplier: side(right),
        left_multiplier: side(left),
        balance_ticks: 0,
        blocked_lift_bits: 0,
    }
}

/// Version 2's handover time within a move, in thousandths of a move: half the lift time (in
/// thousandths of a move, rounded half up), at most one move.
pub(crate) fn handover_milli(lift_time_milli: i64) -> i64 {
    ((lift_time_milli + 1) / 2).min(1000)
}

/// `numerator / denominator` rounded half away from zero, for a positive denominator.
pub(crate) fn round_half_away_div(numerator: i64, denominator: i64) -> i64 {
    let magnitude = (2 * numerator.abs() + denominator) / (2 * denominator);
    numerator.signum() * magnitude
}

/// The whole robot's state: the table row of every leg.
pub type RobotState = [u32; MAX_LEGS];

/// The walking model of one robot with one set of capabilities.
#[derive(Clone, Debug)]
pub struct Model {
    capabilities: Capabilities,
    weights: Weights,
    /// Whether any early multiplier is non-zero (version 2).
    has_early: bool,
    /// The fast kernel of `evaluate_sections`, when its tables are small enough.
    kernel: Option<kernel::Kernel>,
    /// The tables every score comes from (the kernel is derived from them).
    tables: ScoringTables,
}

/// Everything that decides a model's scores: its tables, not the capability values they were
/// built from. Positions are held in quanta (milli-units), so capability values that differ by
/// less than that, or that reach the same positions, build the same automata; two models with
/// equal tables score every activation sequence alike, so whatever is computed from the scores
/// alone (a certificate, docs/anytime.md) holds for both.
#[derive(Clone, Debug, PartialEq)]
pub struct ScoringTables {
    plan: BodyPlan,
    vertical: Vec<Axis>,
    horizontal: Vec<Axis>,
    /// First row of each leg's block in `transitions`.
    leg_base_row: [u32; MAX_LEGS],
    transitions: Vec<Transition>,
    stances: Vec<StanceInfo>,
    stance_scores: Vec<StanceScore>,
    /// Per stance before the move, the multipliers of the move's early part (version 2; all zero
    /// in the paper's model, which has no early part).
    early_scores: Vec<StanceScore>,
    initial: RobotState,
    initial_stance: u16,
    /// Versions 3 and 4: contact planes and per-tenth travel (`None` in the other versions).
    transit: Option<transit::Transit>,
}

/// The result of an evaluation: exact total score over a number of moves.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash)]
pub struct Evaluation {
    pub moves: u32,
    pub total_ticks: i64,
}

impl Evaluation {
    /// Average forward movement per move, in model units (the paper's fitness).
    pub fn fitness(&self) -> f64 {
        if self.moves == 0 {
            return 0.0;
        }
        self.total_ticks as f64 / (self.moves as f64 * TICKS_PER_UNIT as f64)
    }
}

/// A run's raw sums, in ticks: its moves' scores and their turning push (versions 5 and 6; 0 in
/// the others). Version 6's evaluation is a function of both sums, not the sum of its moves'
/// scores ([`Model::evaluation`]), so every path that plays moves adds tallies.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct Tally {
    pub ticks: i64,
    pub turn_ticks: i64,
}

impl std::ops::Add for Tally {
    type Output = Tally;
    fn add(self, other: Tally) -> Tally {
        Tally {
            ticks: self.ticks + other.ticks,
            turn_ticks: self.turn_ticks + other.turn_ticks,
        }
    }
}

impl std::ops::AddAssign for Tally {
    fn add_assign(&mut self, other: Tally) {
        *self = *self + other;
    }
}

impl std::ops::Sub for Tally {
    type Output = Tally;
    fn sub(self, other: Tally) -> Tally {
        Tally {
            ticks: self.ticks - other.ticks,
            turn_ticks: self.turn_ticks - other.turn_ticks,
        }
    }
}

impl std::ops::Mul<i64> for Tally {
    type Output = Tally;
    /// The tally of `repeats` repetitions of a run (cycles skipped by multiplication).
    fn mul(self, repeats: i64) -> Tally {
        Tally {
            ticks: self.ticks * repeats,
            turn_ticks: self.turn_ticks * repeats,
        }
    }
}

impl std::iter::Sum for Tally {
    fn sum<I: Iterator<Item = Tally>>(tallies: I) -> Tally {
        tallies.fold(Tally::default(), |sum, tally| sum + tally)
    }
}

/// Version 6's track width `W`, in ticks: the feet of the two sides 700/3 u (70 mm) apart, Mills's
/// Stiquito "70 mm wide over the legs" (docs/model.md section 17). A push difference of `W` ticks
/// turns the robot by one radian.
pub const TRACK_WIDTH_TICKS: i64 = 196_000_000_000;

/// One in the fixed point of [`straightness_factor`]: `2^40`.
pub const STRAIGHT_ONE: i128 = 1 << 40;

/// Version 6's factor for an evaluation that turned by `turn_ticks`, in units of `2^-40`: the Padé
/// form `(60 W^2 - 7 T^2) / (60 W^2 + 3 T^2)` of `sin θ / θ` (θ = T / W), rounded half up, held at
/// 0 where it would go negative (θ beyond 2.93 rad). Exactly [`STRAIGHT_ONE`] at `T = 0`.
pub fn straightness_factor(turn_ticks: i64) -> i128 {
    let width = TRACK_WIDTH_TICKS as i128;
    let turn = turn_ticks as i128;
    // Past 3 W the numerator is negative anyway; the test keeps T^2 far inside 128 bits.
    if turn.abs() >= 3 * width {
        return 0;
    }
    let (width2, turn2) = (width * width, turn * turn);
    let numerator = 60 * width2 - 7 * turn2;
    if numerator <= 0 {
        return 0;
    }
    let denominator = 60 * width2 + 3 * turn2;
    (2 * STRAIGHT_ONE * numerator + denominator) / (2 * denominator)
}

/// Version 6's total: the moves' summed score times [`straightness_factor`] of their summed turn,
/// rounded half away from zero to whole ticks.
pub fn straightened_ticks(tally: Tally) -> i64 {
    let product = tally.ticks as i128 * straightness_factor(tally.turn_ticks);
    transit::round_half_away(product, STRAIGHT_ONE)
}

/// The start section once, then the iterative section until `moves`, with `run` playing a
/// sequence from a state and returning its score. Once the state at the start of an iterative pass
/// repeats, the rest is whole repetitions of the same passes, added by multiplication; Brent's
/// cycle detection finds the repetition with one remembered state, compared once per pass, within
/// twice its first occurrence.
#[inline(always)]
fn evaluate_with<S: Copy + PartialEq>(
    start: &[Activation],
    iterative: &[Activation],
    moves: u32,
    state: &mut S,
    mut run: impl FnMut(&mut S, &[Activation]) -> Tally,
) -> (u32, Tally) {
    let moves_total = moves as usize;
    let head = start.len().min(moves_total);
    let mut total = run(state, &start[..head]);
    let mut done = head;
    if done == moves_total || iterative.is_empty() {
        return (done as u32, total);
    }
    let (mut checkpoint, mut checkpoint_done, mut checkpoint_total) = (*state, done, total);
    let (mut power, mut passes) = (1usize, 0usize);
    while done < moves_total {
        let n = iterative.len().min(moves_total - done);
        total += run(state, &iterative[..n]);
        done += n;
        passes += 1;
        if done < moves_total && *state == checkpoint {
            let period_moves = done - checkpoint_done;
            let period = total - checkpoint_total;
            let repeats = (moves_total - done) / period_moves;
            total += period * repeats as i64;
            done += repeats * period_moves;
            while done < moves_total {
                let n = iterative.len().min(moves_total - done);
                total += run(state, &iterative[..n]);
                done += n;
            }
            break;
        }
        if passes == power {
            (checkpoint, checkpoint_done, checkpoint_total) = (*state, done, total);
            power *= 2;
            passes = 0;
        }
    }
    (moves_total as u32, total)
}

/// Ticks to model units.
pub fn ticks_to_units(ticks: i64) -> f64 {
    ticks as f64 / TICKS_PER_UNIT as f64
}

/// One move as the trace shows it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MoveTrace {
    pub index: u32,
    /// The activation requested by the gait.
    pub requested: Activation,
    /// The activation applied after neighbour inhibition (equal to `requested` without inhibitors).
    pub applied: Activation,
    /// Height of each foot after the move (u above the ground).
    pub up: Vec<f64>,
    /// How far back each foot is after the move (u from fully forward).
    pub back: Vec<f64>,
    pub stance: u16,
    pub stable: bool,
    pub margin: f64,
    /// Mean backward movement of the grounded feet (0 when unstable).
    pub forward: f64,
    pub balance_deduction: f64,
    pub asymmetry_deduction: f64,
    /// The move's turning push: mean backward movement of the grounded right feet minus that of
    /// the left ones, per part of the move and summed (u; positive turns left). See
    /// [`Model::turn_sections`].
    pub turn: f64,
    pub score: f64,
    /// Versions 3 and 4: the carrying feet (leg mask) in each tenth of the move; empty otherwise.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub carrying: Vec<u16>,
}

impl Model {
    pub fn new(capabilities: &Capabilities) -> Result<Model, ModelError> {
        Model::with_weights(capabilities, Weights::defaults(capabilities.plan()))
    }

    /// The paper's model (version 1) on these capabilities.
    pub fn paper(capabilities: &Capabilities) -> Result<Model, ModelError> {
        Model::with_weights(capabilities, Weights::paper(capabilities.plan()))
    }

    /// Whether `capabilities` make a model, without building its tables: `Model::with_weights`
    /// fails exactly when this does, whatever the weights. (The daemon checks an update with it
    /// before the acknowledgment, which must not wait for the evaluation kernel.)
    pub fn check(capabilities: &Capabilities) -> Result<(), ModelError> {
        Model::axes(capabilities).map(|_| ())
    }

    /// Per leg, the vertical and horizontal automata: the only step that can refuse capabilities.
    fn axes(capabilities: &Capabilities) -> Result<(Vec<Axis>, Vec<Axis>), ModelError> {
        let legs = capabilities.plan().legs();
        let mut vertical = Vec::with_capacity(legs);
        let mut horizontal = Vec::with_capacity(legs);
        for (leg, caps) in capabilities.legs().iter().enumerate() {
            let v = Axis::build(
                to_quanta(caps.max_down),
                to_quanta(caps.max_up),
                to_quanta(caps.vertical_rate),
            )
            .map_err(|_| ModelError::TooFineGrained {
                leg,
                axis: "vertical",
            })?;
            let h = Axis::build(0, to_quanta(caps.max_back), to_quanta(caps.horizontal_rate))
                .map_err(|_| ModelError::TooFineGrained {
                    leg,
                    axis: "horizontal",
                })?;
            vertical.push(v);
            horizontal.push(h);
        }
        Ok((vertical, horizontal))
    }

    pub fn with_weights(
        capabilities: &Capabilities,
        weights: Weights,
    ) -> Result<Model, ModelError> {
        let plan = capabilities.plan();
        let (vertical, horizontal) = Model::axes(capabilities)?;

        let timed = weights.version == ModelVersion::V2;
        let mut leg_base_row = [0u32; MAX_LEGS];
        let mut transitions = Vec::new();
        for leg in 0..plan.legs() {
            leg_base_row[leg] = (transitions.len() / 4) as u32;
            let (v_axis, h_axis) = (&vertical[leg], &horizontal[leg]);
            let h_len = h_axis.len();
            // Version 2: horizontal travel before the handover (half the lift time into the move,
            // at most the whole move), at the leg's horizontal rate.
            let caps = capabilities.leg(leg);
            let handover_milli = handover_milli(to_quanta(caps.lift_time));
            let early_reach =
                round_half_away_div(to_quanta(caps.horizontal_rate) * handover_milli, 1000);
            for state in 0..v_axis.len() * h_len {
                let (v, h) = (state / h_len, state % h_len);
                let grounded_before = v_axis.positions[v] <= 0;
                for action in 0..4 {
                    let v_next = v_axis.next[v][action & 1] as usize;
                    let h_next = h_axis.next[h][action >> 1] as usize;
                    // Step 3: a foot at or below ground level after the vertical move is grounded.
                    let grounded = v_axis.positions[v_next] <= 0;
                    let displacement = h_axis.positions[h_next] - h_axis.positions[h];
                    let row = leg_base_row[leg] + (v_next * h_len + h_next) as u32;
                    let (early, late) = if timed {
                        let first = displacement.signum() * displacement.abs().min(early_reach);
                        (
                            if grounded_before { first } else { 0 },
                            if grounded { displacement - first } else { 0 },
                        )
                    } else {
                        (0, if grounded { displacement } else { 0 })
                    };
                    transitions.push(Transition {
                        next_row_grounded: row | if grounded { GROUNDED_BIT } else { 0 },
                        grounded_displacement: late as i32,
                        early_displacement: early as i32,
                    });
                }
            }
        }

        let stances = StanceInfo::table(plan);
        let stance_scores: Vec<StanceScore> = stances
            .iter()
            .map(|s| {
                let mut blocked_lift_bits = 0u16;
                for leg in 0..plan.legs() {
                    let grounded = s.mask >> leg & 1 == 1;
                    let airborne_neighbour = plan.adjacent_legs(leg) & !s.mask != 0;
                    if grounded && airborne_neighbour {
                        blocked_lift_bits |= 1 << (2 * leg);
                    }
                }
                let motion = part_multipliers(weights, s);
                if !s.stable {
                    return StanceScore {
                        blocked_lift_bits,
                        ..motion
                    };
                }
                let balance_milli = weights.bank_milli * s.bank.unsigned_abs() as i64
                    + weights.pitch_milli * s.pitch.unsigned_abs() as i64
                    + if s.balanced_pair {
                        0
                    } else {
                        weights.missing_pair_milli
                    }
                    + weights.missing_extreme_milli * s.missing_extremes(plan) as i64;
                StanceScore {
                    balance_ticks: balance_milli * TICKS_PER_QUANTUM,
                    blocked_lift_bits,
                    ..motion
                }
            })
            .collect();
        let early_scores: Vec<StanceScore> = stances
            .iter()
            .map(|s| {
                if timed {
                    part_multipliers(weights, s)
                } else {
                    StanceScore::default()
                }
            })
            .collect();
        let has_early = early_scores.iter().any(|s| {
            s.forward_multiplier != 0 || s.right_multiplier != 0 || s.left_multiplier != 0
        });

        let mut initial = [0u32; MAX_LEGS];
        let mut initial_stance = 0u16;
        for leg in 0..plan.legs() {
            initial[leg] = leg_base_row[leg];
            if vertical[leg].positions[0] <= 0 {
                initial_stance |= 1 << leg;
            }
        }

        let carriers = match weights.version {
            ModelVersion::V3 => Some(transit::Carriers::Mean),
            ModelVersion::V4 => Some(transit::Carriers::Elastic),
            ModelVersion::V5 | ModelVersion::V6 => Some(transit::Carriers::Moving),
            ModelVersion::V2 | ModelVersion::Paper => None,
        };
        let transit = carriers.map(|carriers| {
            let rates: Vec<(i64, i64, i64)> = capabilities
                .legs()
                .iter()
                .map(|caps| {
                    (
                        to_quanta(caps.vertical_rate),
                        to_quanta(caps.horizontal_rate),
                        to_quanta(caps.lift_time),
                    )
                })
                .collect();
            transit::Transit::build(
                plan,
                &vertical,
                &horizontal,
                &rates,
                weights.asymmetry_permille,
                carriers,
            )
        });
        let mut model = Model {
            capabilities: capabilities.clone(),
            weights,
            has_early,
            kernel: None,
            tables: ScoringTables {
                plan,
                vertical,
                horizontal,
                leg_base_row,
                transitions,
                stances,
                stance_scores,
                early_scores,
                initial,
                initial_stance,
                transit,
            },
        };
        model.kernel = kernel::Kernel::build(&model);
        Ok(model)
    }

    pub fn plan(&self) -> BodyPlan {
        self.tables.plan
    }

    pub fn capabilities(&self) -> &Capabilities {
        &self.capabilities
    }

    /// A copy of the tables that decide every score (without the fast kernel, which is derived
    /// from them): equal for two models exactly when they score alike by construction.
    pub fn scoring_tables(&self) -> ScoringTables {
        self.tables.clone()
    }

    pub fn weights(&self) -> Weights {
        self.weights
    }

    pub fn stance(&self, mask: u16) -> &StanceInfo {
        &self.tables.stances[mask as usize]
    }

    pub fn stances(&self) -> &[StanceInfo] {
        &self.tables.stances
    }

    /// The relaxed state every evaluation starts from: legs fully down and fully forward.
    pub fn initial_state(&self) -> RobotState {
        self.tables.initial
    }

    /// Grounded legs in the relaxed state.
    pub fn initial_stance(&self) -> u16 {
        self.tables.initial_stance
    }

    /// Number of states of one leg (vertical positions times horizontal positions).
    pub fn leg_states(&self, leg: usize) -> usize {
        self.tables.vertical[leg].len() * self.tables.horizontal[leg].len()
    }

    /// Index of a leg's state within its own automaton (0 = relaxed).
    pub fn leg_state_index(&self, leg: usize, state: &RobotState) -> usize {
        (state[leg] - self.tables.leg_base_row[leg]) as usize
    }

    /// Builds a robot state from per-leg state indices.
    pub fn state_from_indices(&self, indices: &[usize]) -> RobotState {
        let mut state = [0u32; MAX_LEGS];
        for (leg, &index) in indices.iter().enumerate() {
            state[leg] = self.tables.leg_base_row[leg] + index as u32;
        }
        state
    }

    /// Foot height and back position of a leg in a state, in model units.
    pub fn leg_position(&self, leg: usize, state: &RobotState) -> (f64, f64) {
        let index = self.leg_state_index(leg, state);
        let h_len = self.tables.horizontal[leg].len();
        (
            self.tables.vertical[leg].units(index / h_len),
            self.tables.horizontal[leg].units(index % h_len),
        )
    }

    /// Grounded legs in a state (feet at or below the ground).
    pub fn stance_of(&self, state: &RobotState) -> u16 {
        let mut stance = 0u16;
        for leg in 0..self.tables.plan.legs() {
            let index = self.leg_state_index(leg, state);
            let v = index / self.tables.horizontal[leg].len();
            if self.tables.vertical[leg].positions[v] <= 0 {
                stance |= 1 << leg;
            }
        }
        stance
    }

    /// Converts a leg mask of neighbour inhibitors to the vertical-actuator bits they inhibit.
    pub fn inhibitor_bits(&self, neighbour_inhibitors: u16) -> u16 {
        let mut bits = 0u16;
        for leg in 0..self.tables.plan.legs() {
            if neighbour_inhibitors >> leg & 1 == 1 {
                bits |= 1 << (2 * leg);
            }
        }
        bits
    }

    /// The activation actually applied given the current stance: an inhibited leg that is grounded
    /// with an airborne neighbour is not allowed to lift (its vertical bit is cleared).
    #[inline(always)]
    pub fn apply_inhibitors(
        &self,
        activation: Activation,
        stance: u16,
        inhibitor_bits: u16,
    ) -> Activation {
        let blocked = self.tables.stance_scores[stance as usize].blocked_lift_bits & inhibitor_bits;
        Activation(activation.0 & !blocked)
    }

    /// One move (steps 1-5): updates `state` and `stance`, returns the move's score in ticks. This
    /// is the reference implementation: a plain loop over the legs.
    pub fn step(
        &self,
        state: &mut RobotState,
        stance: &mut u16,
        activation: Activation,
        inhibitor_bits: u16,
    ) -> i64 {
        self.step_tally(state, stance, activation, inhibitor_bits)
            .ticks
    }

    /// [`Model::step`] with the move's turning push in ticks beside its score (versions 5 and 6;
    /// 0 in the others): what an evaluation adds up.
    pub fn step_tally(
        &self,
        state: &mut RobotState,
        stance: &mut u16,
        activation: Activation,
        inhibitor_bits: u16,
    ) -> Tally {
        let word = self.apply_inhibitors(activation, *stance, inhibitor_bits);
        if let Some(transit) = &self.tables.transit {
            let tally = self
                .transit_tenths(transit, state, word)
                .iter()
                .map(|tenth| Tally {
                    ticks: tenth.forward_ticks - tenth.turning_ticks,
                    turn_ticks: tenth.turn_ticks,
                })
                .sum();
            self.advance(state, stance, word);
            return tally;
        }
        let mut new_stance = 0u16;
        let (mut right_sum, mut left_sum) = (0i64, 0i64);
        let (mut early_right, mut early_left) = (0i64, 0i64);
        for (leg, row) in state.iter_mut().enumerate().take(self.tables.plan.legs()) {
            let entry = self.tables.transitions[*row as usize * 4 + word.leg_action(leg)];
            *row = entry.next_row_grounded & !GROUNDED_BIT;
            if entry.next_row_grounded & GROUNDED_BIT != 0 {
                new_stance |= 1 << leg;
            }
            if leg.is_multiple_of(2) {
                right_sum += entry.grounded_displacement as i64;
                early_right += entry.early_displacement as i64;
            } else {
                left_sum += entry.grounded_displacement as i64;
                early_left += entry.early_displacement as i64;
            }
        }
        let before = std::mem::replace(stance, new_stance);
        // The paper's unstable stance has all multipliers zero, so it scores exactly 0; its early
        // part is always 0.
        let ticks = kernel::score_ticks(
            &self.tables.stance_scores[new_stance as usize],
            right_sum,
            left_sum,
        ) + kernel::score_ticks(
            &self.tables.early_scores[before as usize],
            early_right,
            early_left,
        );
        Tally {
            ticks,
            turn_ticks: 0,
        }
    }

    /// The evaluation of a run of `moves` moves that added up to `tally`: its summed score, or in
    /// version 6 that score straightened by the run's turn (docs/model.md section 17).
    pub fn evaluation(&self, moves: u32, tally: Tally) -> Evaluation {
        let total_ticks = match self.weights.version {
            ModelVersion::V6 => straightened_ticks(tally),
            _ => tally.ticks,
        };
        Evaluation { moves, total_ticks }
    }

    /// What a cycle that repeats for ever gains per repetition, in ticks, given its tally: its
    /// summed score, except that on version 6 a cycle that turns gains nothing (it walks a
    /// circle, which gets no farther along any heading: docs/model.md section 17).
    pub fn long_run_cycle_ticks(&self, cycle: Tally) -> i64 {
        match self.weights.version {
            ModelVersion::V6 if cycle.turn_ticks != 0 => 0,
            _ => cycle.ticks,
        }
    }

    /// Moves every leg by the applied activation, without scoring (version 3 scores from the
    /// state before the move).
    fn advance(&self, state: &mut RobotState, stance: &mut u16, applied: Activation) {
        let mut new_stance = 0u16;
        for (leg, row) in state.iter_mut().enumerate().take(self.tables.plan.legs()) {
            let entry = self.tables.transitions[*row as usize * 4 + applied.leg_action(leg)];
            *row = entry.next_row_grounded & !GROUNDED_BIT;
            if entry.next_row_grounded & GROUNDED_BIT != 0 {
                new_stance |= 1 << leg;
            }
        }
        *stance = new_stance;
    }

    /// Version 3: each tenth of the move from `before` with the applied activation, scored from
    /// its carrying feet (docs/model.md, section 14).
    fn transit_tenths(
        &self,
        transit: &transit::Transit,
        before: &RobotState,
        applied: Activation,
    ) -> [transit::TenthScore; transit::TENTHS] {
        let mut combination = 0usize;
        let mut horizontal = 0usize;
        let mut travel = [[0i32; transit::TENTHS]; MAX_LEGS];
        for (leg, leg_travel) in travel.iter_mut().enumerate().take(self.tables.plan.legs()) {
            let local = (before[leg] - self.tables.leg_base_row[leg]) as usize;
            let h_len = self.tables.horizontal[leg].len();
            let action = applied.leg_action(leg);
            combination += transit.combination(leg, local / h_len, action & 1);
            horizontal += transit.horizontal(leg, local % h_len, action >> 1);
            *leg_travel = *transit.travel(leg, local % h_len, action >> 1);
        }
        if transit.is_moving() {
            return transit.moving_tenths(combination, horizontal, &travel);
        }
        let carrying = transit.carrying(combination);
        std::array::from_fn(|tenth| {
            let per_leg: [i32; MAX_LEGS] = std::array::from_fn(|leg| travel[leg][tenth]);
            transit.tenth(carrying[tenth], &per_leg)
        })
    }

    /// Runs a sequence of activations with the reference step, returning the summed score.
    fn run_reference(
        &self,
        state: &mut RobotState,
        stance: &mut u16,
        sequence: &[Activation],
        inhibitor_bits: u16,
    ) -> Tally {
        sequence
            .iter()
            .map(|&a| self.step_tally(state, stance, a, inhibitor_bits))
            .sum()
    }

    /// Fitness of a primitive gait: the start section once, then the iterative section repeated
    /// until `moves` activations in total, from the relaxed state. `neighbour_inhibitors` is a leg
    /// mask (eight-legged chromosomes' inhibitors; 0 for none).
    ///
    /// Once the state at the start of an iterative pass repeats, the rest is whole repetitions of
    /// the same passes; exact integer scores let those be added by multiplication.
    pub fn evaluate_sections(
        &self,
        start: &[Activation],
        iterative: &[Activation],
        moves: u32,
        neighbour_inhibitors: u16,
    ) -> Evaluation {
        let inhibitor_bits = self.inhibitor_bits(neighbour_inhibitors);
        let (done, tally) = match &self.kernel {
            Some(kernel) => {
                let mut state = kernel.initial();
                evaluate_with(start, iterative, moves, &mut state, |state, sequence| {
                    Tally {
                        ticks: kernel.run(self.tables.plan, state, sequence, inhibitor_bits),
                        // The kernel serves only models without a turning push (no transit).
                        turn_ticks: 0,
                    }
                })
            }
            None => {
                let mut state = (self.tables.initial, self.tables.initial_stance);
                evaluate_with(start, iterative, moves, &mut state, |state, sequence| {
                    self.run_reference(&mut state.0, &mut state.1, sequence, inhibitor_bits)
                })
            }
        };
        self.evaluation(done, tally)
    }

    /// The same evaluation, move by move with no shortcuts: the reference the fast path must match.
    pub fn evaluate_naive(
        &self,
        start: &[Activation],
        iterative: &[Activation],
        moves: u32,
        neighbour_inhibitors: u16,
    ) -> Evaluation {
        let inhibitor_bits = self.inhibitor_bits(neighbour_inhibitors);
        let mut state = self.tables.initial;
        let mut stance = self.tables.initial_stance;
        let mut total = Tally::default();
        let mut done = 0u32;
        for activation in start
            .iter()
            .chain(iterative.iter().cycle())
            .take(moves as usize)
        {
            total += self.step_tally(&mut state, &mut stance, *activation, inhibitor_bits);
            done += 1;
        }
        self.evaluation(done, total)
    }

    /// Every move in detail (the `--trace` of `gaitd evaluate` and the worked examples).
    pub fn trace_sections(
        &self,
        start: &[Activation],
        iterative: &[Activation],
        moves: u32,
        neighbour_inhibitors: u16,
    ) -> Vec<MoveTrace> {
        let inhibitor_bits = self.inhibitor_bits(neighbour_inhibitors);
        let mut state = self.tables.initial;
        let mut stance = self.tables.initial_stance;
        let mut traces = Vec::with_capacity(moves as usize);
        let sequence = start
            .iter()
            .chain(iterative.iter().cycle())
            .take(moves as usize);
        for (index, &requested) in sequence.enumerate() {
            let applied = self.apply_inhibitors(requested, stance, inhibitor_bits);
            let before = state;
            let score = self.step(&mut state, &mut stance, requested, inhibitor_bits);
            let info = &self.tables.stances[stance as usize];
            let sc = &self.tables.stance_scores[stance as usize];
            let (late, early) = self.part_sums(&before, applied);
            let early_sc = &self.tables.early_scores[self.stance_of(&before) as usize];
            let (up, back): (Vec<f64>, Vec<f64>) = (0..self.tables.plan.legs())
                .map(|leg| self.leg_position(leg, &state))
                .unzip();
            let mut forward_ticks = (late.0 + late.1) * sc.forward_multiplier
                + (early.0 + early.1) * early_sc.forward_multiplier;
            let mut asymmetry_ticks = (late.0 * sc.right_multiplier - late.1 * sc.left_multiplier)
                .abs()
                + (early.0 * early_sc.right_multiplier - early.1 * early_sc.left_multiplier).abs();
            let mut carrying = Vec::new();
            if let Some(transit) = &self.tables.transit {
                let tenths = self.transit_tenths(transit, &before, applied);
                forward_ticks = tenths.iter().map(|t| t.forward_ticks).sum();
                asymmetry_ticks = tenths.iter().map(|t| t.turning_ticks).sum();
                carrying = tenths.iter().map(|t| t.carrying as u16).collect();
            }
            traces.push(MoveTrace {
                index: index as u32,
                requested,
                applied,
                up,
                back,
                stance,
                stable: info.stable,
                margin: info.margin,
                forward: ticks_to_units(forward_ticks),
                balance_deduction: ticks_to_units(sc.balance_ticks),
                asymmetry_deduction: ticks_to_units(asymmetry_ticks),
                turn: self.move_turn(&before, applied),
                score: ticks_to_units(score),
                carrying,
            });
        }
        traces
    }

    /// The late (grounded after the move) and early (grounded before it) sums of backward
    /// movement, (right, left) each, of a move from `before` with the applied activation.
    fn part_sums(&self, before: &RobotState, applied: Activation) -> ((i64, i64), (i64, i64)) {
        let (mut late, mut early) = ((0i64, 0i64), (0i64, 0i64));
        for (leg, &row) in before.iter().enumerate().take(self.tables.plan.legs()) {
            let entry = self.tables.transitions[row as usize * 4 + applied.leg_action(leg)];
            let (late_side, early_side) = if leg.is_multiple_of(2) {
                (&mut late.0, &mut early.0)
            } else {
                (&mut late.1, &mut early.1)
            };
            *late_side += entry.grounded_displacement as i64;
            *early_side += entry.early_displacement as i64;
        }
        (late, early)
    }

    /// One move's turning push (u): for each part of the move that moves the body, the mean
    /// backward movement of its grounded right feet minus that of its left ones (0 for a side with
    /// none), halved like the motion when the part's stance is unstable (version 2).
    fn move_turn(&self, before: &RobotState, applied: Activation) -> f64 {
        if let Some(transit) = &self.tables.transit {
            let tenths = self.transit_tenths(transit, before, applied);
            let tenth_quanta_per_unit = (transit::TENTHS as i64 * QUANTA_PER_UNIT) as f64;
            if self.weights.version == ModelVersion::V6 {
                // Version 6: the same push, each tenth's in whole ticks, as the score sums it.
                return tenths.iter().map(|t| t.turn_ticks).sum::<i64>() as f64
                    / TICKS_PER_UNIT as f64;
            }
            if transit.is_moving() {
                // Version 5: the load-weighted yaw push, a report (no score depends on it), summed
                // in floating point from each tenth's exact fraction.
                return tenths
                    .iter()
                    .filter(|t| t.weighted_turn.1 != 0)
                    .map(|t| t.weighted_turn.0 as f64 / t.weighted_turn.1 as f64)
                    .sum::<f64>()
                    / tenth_quanta_per_unit;
            }
            let turn_840: i64 = tenths.iter().map(|t| t.turn_840).sum();
            return turn_840 as f64 / (840.0 * tenth_quanta_per_unit);
        }
        let (late, early) = self.part_sums(before, applied);
        let mut after = *before;
        let mut after_stance = self.stance_of(before);
        self.step(&mut after, &mut after_stance, applied, 0);
        let part = |sums: (i64, i64), info: &StanceInfo, score: &StanceScore| {
            if score.forward_multiplier == 0 {
                return 0.0;
            }
            let share = if info.stable { 1.0 } else { 2.0 };
            let mean = |sum: i64, count: u32| {
                if count == 0 {
                    0.0
                } else {
                    sum as f64 / count as f64
                }
            };
            (mean(sums.0, info.right) - mean(sums.1, info.left)) / share / QUANTA_PER_UNIT as f64
        };
        let before_stance = self.stance_of(before) as usize;
        part(
            late,
            &self.tables.stances[after_stance as usize],
            &self.tables.stance_scores[after_stance as usize],
        ) + part(
            early,
            &self.tables.stances[before_stance],
            &self.tables.early_scores[before_stance],
        )
    }

    /// The summed turning push of the moves of an evaluation (u): the model's heading prediction,
    /// in units of push difference (docs/model.md, section 13: a robot turns by this over its track
    /// width, in radians). Inhibitors as in `evaluate_sections`.
    pub fn turn_sections(
        &self,
        start: &[Activation],
        iterative: &[Activation],
        moves: u32,
        neighbour_inhibitors: u16,
    ) -> f64 {
        let inhibitor_bits = self.inhibitor_bits(neighbour_inhibitors);
        let mut state = self.tables.initial;
        let mut stance = self.tables.initial_stance;
        if self.weights.version == ModelVersion::V6 {
            // The exact sum the score straightens by, divided once.
            let tally: Tally = start
                .iter()
                .chain(iterative.iter().cycle())
                .take(moves as usize)
                .map(|&a| self.step_tally(&mut state, &mut stance, a, inhibitor_bits))
                .sum();
            return tally.turn_ticks as f64 / TICKS_PER_UNIT as f64;
        }
        let mut turn = 0.0;
        for &requested in start
            .iter()
            .chain(iterative.iter().cycle())
            .take(moves as usize)
        {
            let applied = self.apply_inhibitors(requested, stance, inhibitor_bits);
            turn += self.move_turn(&state, applied);
            self.step(&mut state, &mut stance, requested, inhibitor_bits);
        }
        turn
    }

    /// Whether the model has an early part of the move (version 2).
    pub(crate) fn has_early(&self) -> bool {
        self.has_early
    }

    /// The activations the robot must be sent to behave as the model does with neighbour
    /// inhibitors, which need the current stance and so cannot live in a primitive controller.
    /// Returns (start, iterative): the applied activations of the start section and of the passes
    /// before the pass-boundary state first repeats, then those of the repeating passes. Evaluating
    /// the result without inhibitors gives the same score as the original with them.
    pub fn bake_inhibitors(
        &self,
        start: &[Activation],
        iterative: &[Activation],
        neighbour_inhibitors: u16,
    ) -> (Vec<Activation>, Vec<Activation>) {
        const MAX_PASSES: usize = 256;
        let inhibitor_bits = self.inhibitor_bits(neighbour_inhibitors);
        if inhibitor_bits == 0 || iterative.is_empty() {
            return (start.to_vec(), iterative.to_vec());
        }
        let mut state = self.tables.initial;
        let mut stance = self.tables.initial_stance;
        let mut applied_start = Vec::with_capacity(start.len());
        for &activation in start {
            applied_start.push(self.apply_inhibitors(activation, stance, inhibitor_bits));
            self.step(&mut state, &mut stance, activation, inhibitor_bits);
        }
        let mut boundaries: Vec<RobotState> = Vec::new();
        let mut passes: Vec<Vec<Activation>> = Vec::new();
        loop {
            if let Some(first_repeat) = boundaries.iter().position(|s| *s == state) {
                for pass in &passes[..first_repeat] {
                    applied_start.extend_from_slice(pass);
                }
                let cycle: Vec<Activation> = passes[first_repeat..].concat();
                return (applied_start, cycle);
            }
            if passes.len() == MAX_PASSES {
                // Not reached for any capabilities the model accepts in practice; keep the last pass
                // as the cycle, exact for every move an evaluation sees.
                let last = passes.pop().unwrap_or_default();
                for pass in &passes {
                    applied_start.extend_from_slice(pass);
                }
                return (applied_start, last);
            }
            boundaries.push(state);
            let mut pass = Vec::with_capacity(iterative.len());
            for &activation in iterative {
                pass.push(self.apply_inhibitors(activation, stance, inhibitor_bits));
                self.step(&mut state, &mut stance, activation, inhibitor_bits);
            }
            passes.push(pass);
        }
    }

    /// Upper bound on any move's score: the largest one-move backward movement of any leg.
    pub fn per_move_bound_ticks(&self) -> i64 {
        if let Some(transit) = &self.tables.transit {
            // Each tenth moves the body by the mean travel of its carrying feet, so by at most
            // the largest travel of any foot in that tenth.
            return transit.largest_push().iter().sum::<i64>() * TICKS_PER_QUANTUM
                / transit::TENTHS as i64;
        }
        // Each part of a move moves the body by at most the mean of its grounded feet's movements
        // in that part (half of it when unstable), so by at most the largest of them.
        let late = self.largest_displacement(|t| t.grounded_displacement as i64);
        let early = self.largest_displacement(|t| t.early_displacement as i64);
        (late.max(0) + early.max(0)) * TICKS_PER_QUANTUM
    }

    /// The largest value of `of` over every leg's transitions.
    fn largest_displacement(&self, of: impl Fn(&Transition) -> i64) -> i64 {
        (0..self.tables.plan.legs())
            .flat_map(|leg| {
                let base = self.tables.leg_base_row[leg] as usize * 4;
                let rows = self.leg_states(leg) * 4;
                self.tables.transitions[base..base + rows].iter().map(&of)
            })
            .max()
            .unwrap_or(0)
    }

    /// Bound on the magnitude of any one move's score, in ticks: per part of the move, forward
    /// movement of at most the part's largest one-move displacement D of any foot (D x 840000
    /// ticks) and an asymmetry deduction of at most twice that scaled by the asymmetry weight; and
    /// the largest balance deduction of any stance. The paper's model has one part.
    pub fn max_abs_move_ticks(&self) -> i64 {
        if let Some(transit) = &self.tables.transit {
            // Per tenth: forward movement of at most its largest travel T (T x 84000 ticks per
            // tenth of a quantum) and a turning deduction of at most 2 x T x 84 x permille.
            let per_tenth = TICKS_PER_QUANTUM / transit::TENTHS as i64;
            return transit
                .largest_travel()
                .iter()
                .map(|&t| {
                    t * per_tenth
                        + 2 * t * (per_tenth / 1000) * self.weights.asymmetry_permille.abs()
                })
                .sum();
        }
        let late = self.largest_displacement(|t| (t.grounded_displacement as i64).abs());
        let early = self.largest_displacement(|t| (t.early_displacement as i64).abs());
        let balance = self
            .tables
            .stance_scores
            .iter()
            .map(|s| s.balance_ticks.abs())
            .max()
            .unwrap_or(0);
        let part = |displacement: i64| {
            displacement * TICKS_PER_QUANTUM
                + 2 * displacement * 840 * self.weights.asymmetry_permille.abs()
        };
        part(late) + part(early) + balance
    }

    /// The most moves an evaluation can have and stay exact: its tick sum and the divisor of its
    /// fitness (moves x 840000 x 1000) both stay below 2^53, so the sum cannot overflow and the
    /// fitness is one correctly rounded division of two integers that a double holds exactly.
    /// At least 1 for any model; about 5 x 10^5 for the default capabilities.
    pub fn max_exact_moves(&self) -> u32 {
        let per_move = self.max_abs_move_ticks().max(TICKS_PER_UNIT);
        let limit = (EXACT_INTEGER_LIMIT - 1) / per_move;
        u32::try_from(limit).unwrap_or(u32::MAX).max(1)
    }
}

/// 2^53: every integer of smaller magnitude is exact in an IEEE-754 double.
pub const EXACT_INTEGER_LIMIT: i64 = 1 << 53;

#[cfg(test)]
mod tests;

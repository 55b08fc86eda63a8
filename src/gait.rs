//! Gaits in primitive form (body plan, start section, iterative section of activations), their
//! Figure 4 text format and JSON form, the reference gaits, and classification by leg phases.

use crate::activation::{Activation, ActivationError};
use crate::body::BodyPlan;
use crate::model::Model;
use serde::{Deserialize, Serialize};
use std::fmt;

/// Longest section a gait may have: what a fixed-length chromosome can expand to (13 genes of up to
/// 255 repetitions) with room to spare, and what the IPC payload reserves.
pub const MAX_SECTION_LEN: usize = 4096;

/// The line that separates the start section from the iterative section in Figure 4.
pub const SECTION_SEPARATOR: &str = "-1";

/// A gait in the primitive form the robot's controller plays: the start section once, then the
/// iterative section forever. Repetitions are already expanded.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "GaitJson", into = "GaitJson")]
pub struct Gait {
    plan: BodyPlan,
    start: Vec<Activation>,
    iterative: Vec<Activation>,
}

/// Why a gait or its text was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GaitError {
    #[error("line {line}: {source}")]
    Activation {
        line: usize,
        #[source]
        source: ActivationError,
    },
    #[error("line {line}: activation has {found} bits, but line {first_line} has {expected}")]
    MixedBodyPlans {
        line: usize,
        found: usize,
        first_line: usize,
        expected: usize,
    },
    #[error(
        "line {line}: activation has {found} bits; gaits have 12 (six legs) or 16 (eight legs)"
    )]
    UnknownWidth { line: usize, found: usize },
    #[error(
        "line {line}: a second {SECTION_SEPARATOR:?} separator; a gait has one start and one iterative section"
    )]
    SecondSeparator { line: usize },
    #[error(
        "no {SECTION_SEPARATOR:?} line separating the start section from the iterative section"
    )]
    MissingSeparator,
    #[error("the iterative section is empty; a gait needs at least one activation to repeat")]
    EmptyIterative,
    #[error("the {section} section has {len} activations, at most {MAX_SECTION_LEN} are allowed")]
    TooLong { section: &'static str, len: usize },
    #[error(
        "the baked gait did not repeat within {searched} activations, so its start or its cycle \
         would exceed {MAX_SECTION_LEN}"
    )]
    NoRepeat { searched: usize },
    #[error("gait is for {found} legs, expected {expected}")]
    WrongBodyPlan { found: usize, expected: usize },
    #[error("gait JSON: {0}")]
    Json(String),
}

impl Gait {
    pub fn new(
        plan: BodyPlan,
        start: Vec<Activation>,
        iterative: Vec<Activation>,
    ) -> Result<Gait, GaitError> {
        if iterative.is_empty() {
            return Err(GaitError::EmptyIterative);
        }
        for (section, list) in [("start", &start), ("iterative", &iterative)] {
            if list.len() > MAX_SECTION_LEN {
                return Err(GaitError::TooLong {
                    section,
                    len: list.len(),
                });
            }
            for (index, a) in list.iter().enumerate() {
                Activation::from_word(plan, a.0 as u32).map_err(|source| {
                    GaitError::Activation {
                        line: index + 1,
                        source,
                    }
                })?;
            }
        }
        Ok(Gait {
            plan,
            start,
            iterative,
        })
    }

    pub fn plan(&self) -> BodyPlan {
        self.plan
    }

    pub fn start(&self) -> &[Activation] {
        &self.start
    }

    pub fn iterative(&self) -> &[Activation] {
        &self.iterative
    }

    /// The first `moves` activations the robot is sent.
    pub fn activations(&self, moves: usize) -> impl Iterator<Item = Activation> + '_ {
        self.start
            .iter()
            .chain(self.iterative.iter().cycle())
            .take(moves)
            .copied()
    }

    /// Parses the Figure 4 text: one activation a line (bits separated by spaces, or written
    /// together), a line `-1` between the sections. Blank lines and surrounding spaces are ignored.
    pub fn parse(text: &str) -> Result<Gait, GaitError> {
        let mut width: Option<(usize, usize)> = None;
        let mut start = Vec::new();
        let mut iterative = Vec::new();
        let mut separator_seen = false;
        for (index, raw) in text.lines().enumerate() {
            let line = index + 1;
            let trimmed = raw.trim();
            if trimmed.is_empty() {
                continue;
            }
            if trimmed == SECTION_SEPARATOR {
                if separator_seen {
                    return Err(GaitError::SecondSeparator { line });
                }
                separator_seen = true;
                continue;
            }
            let bits = trimmed.chars().filter(|c| !c.is_whitespace()).count();
            let plan = match bits {
                12 => BodyPlan::Six,
                16 => BodyPlan::Eight,
                _ => {
                    // Give the precise complaint (a stray character beats a count).
                    Activation::parse(BodyPlan::Six, trimmed).map_err(|source| match source {
                        ActivationError::WrongLength { found, .. } => {
                            GaitError::UnknownWidth { line, found }
                        }
                        other => GaitError::Activation {
                            line,
                            source: other,
                        },
                    })?;
                    return Err(GaitError::UnknownWidth { line, found: bits });
                }
            };
            match width {
                None => width = Some((bits, line)),
                Some((expected, first_line)) if expected != bits => {
                    return Err(GaitError::MixedBodyPlans {
                        line,
                        found: bits,
                        first_line,
                        expected,
                    });
                }
                Some(_) => {}
            }
            let activation = Activation::parse(plan, trimmed)
                .map_err(|source| GaitError::Activation { line, source })?;
            if separator_seen {
                iterative.push(activation);
            } else {
                start.push(activation);
            }
        }
        if !separator_seen {
            return Err(GaitError::MissingSeparator);
        }
        let (bits, _) = width.ok_or(GaitError::EmptyIterative)?;
        let plan = if bits == 12 {
            BodyPlan::Six
        } else {
            BodyPlan::Eight
        };
        Gait::new(plan, start, iterative)
    }

    /// The Figure 4 text, each line ending in a newline.
    pub fn to_text(&self) -> String {
        let mut text = String::new();
        for a in &self.start {
            text.push_str(&a.to_spaced(self.plan));
            text.push('\n');
        }
        text.push_str(SECTION_SEPARATOR);
        text.push('\n');
        for a in &self.iterative {
            text.push_str(&a.to_spaced(self.plan));
            text.push('\n');
        }
        text
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("gaits always serialise")
    }

    pub fn from_json(text: &str) -> Result<Gait, GaitError> {
        serde_json::from_str(text).map_err(|e| GaitError::Json(e.to_string()))
    }

    /// Reads either format: JSON when the text starts with `{`, else Figure 4 text.
    pub fn parse_any(text: &str) -> Result<Gait, GaitError> {
        if text.trim_start().starts_with('{') {
            Gait::from_json(text)
        } else {
            Gait::parse(text)
        }
    }

    pub fn expect_plan(self, plan: BodyPlan) -> Result<Gait, GaitError> {
        if self.plan != plan {
            return Err(GaitError::WrongBodyPlan {
                found: self.plan.legs(),
                expected: plan.legs(),
            });
        }
        Ok(self)
    }
}

impl fmt::Display for Gait {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_text())
    }
}

/// The JSON form: activations as compact bit strings in the paper's order (leg 0's pair first).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GaitJson {
    legs: u8,
    start: Vec<String>,
    iterative: Vec<String>,
}

impl TryFrom<GaitJson> for Gait {
    type Error = GaitError;
    fn try_from(json: GaitJson) -> Result<Gait, GaitError> {
        let plan =
            BodyPlan::from_legs(json.legs as u64).map_err(|e| GaitError::Json(e.to_string()))?;
        let parse = |list: &[String]| -> Result<Vec<Activation>, GaitError> {
            list.iter()
                .enumerate()
                .map(|(i, s)| {
                    Activation::parse(plan, s).map_err(|source| GaitError::Activation {
                        line: i + 1,
                        source,
                    })
                })
                .collect()
        };
        Gait::new(plan, parse(&json.start)?, parse(&json.iterative)?)
    }
}

impl From<Gait> for GaitJson {
    fn from(gait: Gait) -> GaitJson {
        GaitJson {
            legs: gait.plan.legs() as u8,
            start: gait.start.iter().map(|a| a.to_compact(gait.plan)).collect(),
            iterative: gait
                .iterative
                .iter()
                .map(|a| a.to_compact(gait.plan))
                .collect(),
        }
    }
}

/// Builds one activation in which the legs of `pushing` are down and pulling back and every other
/// leg is lifting and swinging forward.
pub fn push_swing(plan: BodyPlan, pushing: &[usize]) -> Activation {
    let pairs: Vec<(bool, bool)> = (0..plan.legs())
        .map(|leg| {
            if pushing.contains(&leg) {
                (false, true)
            } else {
                (true, false)
            }
        })
        .collect();
    Activation::from_legs(&pairs)
}

/// The classic gaits, in primitive form, for tests, benchmarks and comparisons.
pub mod reference {
    use super::*;

    pub const TRIPOD_A: [usize; 3] = [1, 2, 5];
    pub const TRIPOD_B: [usize; 3] = [0, 3, 4];
    pub const QUADRIPOD_A: [usize; 4] = [0, 3, 4, 7];
    pub const QUADRIPOD_B: [usize; 4] = [1, 2, 5, 6];

    /// Alternating tripods, each holding its stroke for two moves (a full stroke at defaults).
    pub fn tripod() -> Gait {
        let a = push_swing(BodyPlan::Six, &TRIPOD_A);
        let b = push_swing(BodyPlan::Six, &TRIPOD_B);
        Gait::new(BodyPlan::Six, vec![], vec![a, a, b, b]).expect("valid reference gait")
    }

    /// Legs 0, 3, 4, 7 alternating with 1, 2, 5, 6, two moves each.
    pub fn quadripod() -> Gait {
        let a = push_swing(BodyPlan::Eight, &QUADRIPOD_A);
        let b = push_swing(BodyPlan::Eight, &QUADRIPOD_B);
        Gait::new(BodyPlan::Eight, vec![], vec![a, a, b, b]).expect("valid reference gait")
    }

    /// The wave gait: one leg at a time swings forward (two moves), back to front on the right,
    /// then on the left, while every other leg keeps pulling back.
    pub fn wave() -> Gait {
        let order = [6usize, 4, 2, 0, 7, 5, 3, 1];
        let all: Vec<usize> = (0..8).collect();
        let mut cycle = Vec::new();
        for swinging in order {
            let pushing: Vec<usize> = all.iter().copied().filter(|&l| l != swinging).collect();
            let a = push_swing(BodyPlan::Eight, &pushing);
            cycle.push(a);
            cycle.push(a);
        }
        Gait::new(BodyPlan::Eight, vec![], cycle).expect("valid reference gait")
    }
}

/// The family a gait belongs to, judged from the legs' stance phases in its steady cycle.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GaitClass {
    /// Six legs: 0, 3, 4 in phase, 1, 2, 5 in phase, the two groups in anti-phase.
    Tripod,
    /// Eight legs: 0, 3, 4, 7 against 1, 2, 5, 6.
    Quadripod,
    /// Two groups of legs, each in phase, in anti-phase with each other (not the named ones).
    Alternating {
        group: Vec<usize>,
    },
    /// At most one leg off the ground at any move, every leg swinging in turn.
    Wave,
    /// Some leg never leaves the ground or never touches it.
    Static,
    Other,
}

impl fmt::Display for GaitClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GaitClass::Tripod => f.write_str("tripod"),
            GaitClass::Quadripod => f.write_str("quadripod"),
            GaitClass::Alternating { group } => {
                let legs: Vec<String> = group.iter().map(|l| l.to_string()).collect();
                write!(f, "alternating ({} against the rest)", legs.join(","))
            }
            GaitClass::Wave => f.write_str("wave"),
            GaitClass::Static => f.write_str("static"),
            GaitClass::Other => f.write_str("other"),
        }
    }
}

/// Grounded-leg masks over the gait's steady cycle: the passes of the iterative section once the
/// state at a pass boundary repeats.
pub fn steady_stances(model: &Model, gait: &Gait, neighbour_inhibitors: u16) -> Vec<u16> {
    let inhibitor_bits = model.inhibitor_bits(neighbour_inhibitors);
    let mut state = model.initial_state();
    let mut stance = model.initial_stance();
    for &a in gait.start() {
        model.step(&mut state, &mut stance, a, inhibitor_bits);
    }
    let mut boundaries = Vec::new();
    let mut stances: Vec<Vec<u16>> = Vec::new();
    loop {
        if let Some(first) = boundaries.iter().position(|s| *s == state) {
            return stances[first..].concat();
        }
        if boundaries.len() == 256 {
            return stances.pop().unwrap_or_default();
        }
        boundaries.push(state);
        let mut pass = Vec::with_capacity(gait.iterative().len());
        for &a in gait.iterative() {
            model.step(&mut state, &mut stance, a, inhibitor_bits);
            pass.push(stance);
        }
        stances.push(pass);
    }
}

/// Classifies a gait by the phase relations of its legs' stances.
pub fn classify(model: &Model, gait: &Gait, neighbour_inhibitors: u16) -> GaitClass {
    let plan = gait.plan();
    let cycle = steady_stances(model, gait, neighbour_inhibitors);
    let legs = plan.legs();
    let leg_phase = |leg: usize| -> Vec<bool> { cycle.iter().map(|s| s >> leg & 1 == 1).collect() };
    let phases: Vec<Vec<bool>> = (0..legs).map(leg_phase).collect();
    if phases
        .iter()
        .any(|p| p.iter().all(|&g| g) || p.iter().all(|&g| !g))
    {
        return GaitClass::Static;
    }
    let complement = |p: &[bool]| -> Vec<bool> { p.iter().map(|g| !g).collect() };
    let group: Vec<usize> = (0..legs).filter(|&l| phases[l] == phases[0]).collect();
    let others_anti = (0..legs)
        .filter(|l| !group.contains(l))
        .all(|l| phases[l] == complement(&phases[0]));
    if others_anti && group.len() * 2 == legs {
        return match (plan, group.as_slice()) {
            (BodyPlan::Six, [0, 3, 4]) => GaitClass::Tripod,
            (BodyPlan::Eight, [0, 3, 4, 7]) => GaitClass::Quadripod,
            _ => GaitClass::Alternating { group },
        };
    }
    let at_most_one_airborne = cycle
        .iter()
        .all(|s| (plan.leg_mask() & !s).count_ones() <= 1);
    if at_most_one_airborne {
        return GaitClass::Wave;
    }
    GaitClass::Other
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capabilities::Capabilities;

    #[test]
    fn figure_4_text_round_trips() {
        let text = " 1 0 0 1 0 1 1 0 1 0 0 1 0 1 1 0\n1 0 0 1 0 1 1 0 1 0 0 1 0 1 1 0\n1 0 0 1 0 1 1 0 1 0 0 1 0 1 1 0\n-1\n1 0 0 1 0 1 1 0 1 0 0 1 0 1 1 0\n";
        let gait = Gait::parse(text).unwrap();
        assert_eq!(gait.plan(), BodyPlan::Eight);
        assert_eq!((gait.start().len(), gait.iterative().len()), (3, 1));
        assert_eq!(Gait::parse(&gait.to_text()).unwrap(), gait);
        assert_eq!(Gait::from_json(&gait.to_json()).unwrap(), gait);
    }

    #[test]
    fn malformed_text_gets_line_numbers() {
        assert_eq!(
            Gait::parse("100101101001\n-1\n1001011010\n")
                .unwrap_err()
                .to_string(),
            "line 3: activation has 10 bits; gaits have 12 (six legs) or 16 (eight legs)"
        );
        assert!(matches!(
            Gait::parse("100101101001\n"),
            Err(GaitError::MissingSeparator)
        ));
        assert!(matches!(
            Gait::parse("-1\n"),
            Err(GaitError::EmptyIterative)
        ));
        assert!(matches!(
            Gait::parse("-1\n100101101001\n-1\n"),
            Err(GaitError::SecondSeparator { line: 3 })
        ));
        assert!(matches!(
            Gait::parse("-1\n100101101001\n1001011010010110\n"),
            Err(GaitError::MixedBodyPlans { line: 3, .. })
        ));
    }

    #[test]
    fn reference_gaits_classify() {
        let six = Model::paper(&Capabilities::defaults(BodyPlan::Six)).unwrap();
        let eight = Model::paper(&Capabilities::defaults(BodyPlan::Eight)).unwrap();
        assert_eq!(classify(&six, &reference::tripod(), 0), GaitClass::Tripod);
        let paper_cycle = Gait::parse("-1\n100101101001\n011010010110\n").unwrap();
        assert_eq!(classify(&six, &paper_cycle, 0), GaitClass::Tripod);
        assert_eq!(
            classify(&eight, &reference::quadripod(), 0),
            GaitClass::Quadripod
        );
        assert_eq!(classify(&eight, &reference::wave(), 0), GaitClass::Wave);
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    fn any_gait() -> impl Strategy<Value = Gait> {
        prop_oneof![Just(BodyPlan::Six), Just(BodyPlan::Eight)].prop_flat_map(|plan| {
            let word = (0u16..=plan.activation_mask()).prop_map(Activation);
            (
                proptest::collection::vec(word.clone(), 0..8),
                proptest::collection::vec(word, 1..16),
            )
                .prop_map(move |(start, iterative)| Gait::new(plan, start, iterative).unwrap())
        })
    }

    proptest! {
        #[test]
        fn parser_never_panics(text in "\\PC{0,200}") {
            let _ = Gait::parse(&text);
            let _ = Gait::parse_any(&text);
        }

        #[test]
        fn parser_never_panics_on_near_gaits(text in "[01 \\n-]{0,300}") {
            let _ = Gait::parse(&text);
        }

        #[test]
        fn printing_then_parsing_gives_the_same_gait(gait in any_gait()) {
            prop_assert_eq!(Gait::parse(&gait.to_text()).unwrap(), gait.clone());
            prop_assert_eq!(Gait::from_json(&gait.to_json()).unwrap(), gait);
        }
    }
}

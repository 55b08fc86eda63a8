//! Per-leg measured capabilities (the fields of the paper's Figure 5, held per leg), their
//! validation, partial updates, and the TOML file in which they are measured and stored.
//!
//! Values are in model units (u): lengths in u, rates in u per move (one move = one activation
//! held for 100 ms). Heights are measured from the ground: a leg whose `max_down` is above 0 never
//! reaches the ground and so never supports the body.

use crate::body::{BodyError, BodyPlan, MAX_LEGS};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// Largest magnitude accepted for any field, so that the model's fixed-point arithmetic
/// (milli-units in 64-bit sums) can never overflow.
pub const MAX_MAGNITUDE: f64 = 1000.0;

/// Capabilities are held to this many steps per model unit (milli-units); finer digits are rounded.
pub const QUANTA_PER_UNIT: i64 = 1000;

/// Default lift height: a lift completes in one move.
pub const DEFAULT_MAX_UP: f64 = 10.0;
/// Default lowest foot height: exactly on the ground.
pub const DEFAULT_MAX_DOWN: f64 = 0.0;
/// Default stroke: a full stroke takes two moves at the default horizontal rate.
pub const DEFAULT_MAX_BACK: f64 = 20.0;
/// Default vertical rate (u per move).
pub const DEFAULT_VERTICAL_RATE: f64 = 10.0;
/// Default horizontal rate (u per move).
pub const DEFAULT_HORIZONTAL_RATE: f64 = 10.0;
/// Default lift time (moves): a full lift or lowering takes one move, as `max_up / vertical_rate`
/// at the defaults. Capability files written before the field existed get this value.
pub const DEFAULT_LIFT_TIME: f64 = 1.0;

/// One of the six measured fields, named as in config files and error messages.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Field {
    MaxUp,
    MaxDown,
    MaxBack,
    VerticalRate,
    HorizontalRate,
    LiftTime,
}

impl Field {
    pub const ALL: [Field; 6] = [
        Field::MaxUp,
        Field::MaxDown,
        Field::MaxBack,
        Field::VerticalRate,
        Field::HorizontalRate,
        Field::LiftTime,
    ];

    /// The fields of the paper's Figure 5, which every stored capability set carries; `lift_time`
    /// (model version 2) came later, and a stored set without it gets [`DEFAULT_LIFT_TIME`].
    pub const FIGURE_5: [Field; 5] = [
        Field::MaxUp,
        Field::MaxDown,
        Field::MaxBack,
        Field::VerticalRate,
        Field::HorizontalRate,
    ];

    pub const fn name(self) -> &'static str {
        match self {
            Field::MaxUp => "max_up",
            Field::MaxDown => "max_down",
            Field::MaxBack => "max_back",
            Field::VerticalRate => "vertical_rate",
            Field::HorizontalRate => "horizontal_rate",
            Field::LiftTime => "lift_time",
        }
    }
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a capability set was refused. Every variant names the leg and the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CapabilityError {
    #[error("leg {leg} {field} is {value}, expected a finite number")]
    NotFinite {
        leg: usize,
        field: Field,
        value: f64,
    },
    #[error("leg {leg} {field} is {value}, expected at least 0")]
    Negative {
        leg: usize,
        field: Field,
        value: f64,
    },
    #[error("leg {leg} {field} is {value}, expected at most {MAX_MAGNITUDE} in magnitude")]
    TooLarge {
        leg: usize,
        field: Field,
        value: f64,
    },
    #[error("leg {leg} max_down is {max_down}, above its max_up {max_up}")]
    DownAboveUp {
        leg: usize,
        max_down: f64,
        max_up: f64,
    },
    #[error(transparent)]
    Body(#[from] BodyError),
    #[error("capabilities are for {found} legs, the model has {expected}")]
    WrongBodyPlan { found: usize, expected: usize },
    #[error("capability file: {0}")]
    Parse(String),
    #[error("capability file: leg key {key:?} is not a leg number")]
    BadLegKey { key: String },
    #[error("capability file: sections [leg.{first}] and [leg.{second}] both name leg {leg}")]
    DuplicateLeg {
        leg: usize,
        first: String,
        second: String,
    },
    #[error("stored capabilities: leg {leg} has no {field} (every field of every leg is required)")]
    Incomplete { leg: usize, field: Field },
    #[error("stored capabilities: leg {leg} is missing (every leg of the body plan is required)")]
    MissingLeg { leg: usize },
}

/// The measured capabilities of one leg.
#[derive(Copy, Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LegCapabilities {
    /// Foot height when the lift actuator is fully contracted (u above the ground).
    pub max_up: f64,
    /// Foot height when fully lowered; above 0 the leg never touches the ground.
    pub max_down: f64,
    /// Stroke: how far back the foot goes from fully forward (u).
    pub max_back: f64,
    /// Vertical movement per move while the lift actuator is contracted or relaxing (u).
    pub vertical_rate: f64,
    /// Horizontal movement per move while the pull actuator is contracted or relaxing (u).
    pub horizontal_rate: f64,
    /// Moves the lift actuator takes for a full lift or lowering (model version 2: a foot that
    /// lifts leaves the ground, and one that lowers reaches it, half this time into the move).
    /// Missing from capability sets stored before it existed: then [`DEFAULT_LIFT_TIME`].
    #[serde(default = "default_lift_time")]
    pub lift_time: f64,
}

fn default_lift_time() -> f64 {
    DEFAULT_LIFT_TIME
}

impl Default for LegCapabilities {
    fn default() -> Self {
        LegCapabilities {
            max_up: DEFAULT_MAX_UP,
            max_down: DEFAULT_MAX_DOWN,
            max_back: DEFAULT_MAX_BACK,
            vertical_rate: DEFAULT_VERTICAL_RATE,
            horizontal_rate: DEFAULT_HORIZONTAL_RATE,
            lift_time: DEFAULT_LIFT_TIME,
        }
    }
}

impl LegCapabilities {
    pub fn get(&self, field: Field) -> f64 {
        match field {
            Field::MaxUp => self.max_up,
            Field::MaxDown => self.max_down,
            Field::MaxBack => self.max_back,
            Field::VerticalRate => self.vertical_rate,
            Field::HorizontalRate => self.horizontal_rate,
            Field::LiftTime => self.lift_time,
        }
    }

    fn set(&mut self, field: Field, value: f64) {
        match field {
            Field::MaxUp => self.max_up = value,
            Field::MaxDown => self.max_down = value,
            Field::MaxBack => self.max_back = value,
            Field::VerticalRate => self.vertical_rate = value,
            Field::HorizontalRate => self.horizontal_rate = value,
            Field::LiftTime => self.lift_time = value,
        }
    }

    /// A leg that can no longer carry the body: it never reaches the ground.
    pub fn disabled() -> Self {
        LegCapabilities {
            max_down: DEFAULT_MAX_UP,
            ..LegCapabilities::default()
        }
    }

    pub fn validate(&self, leg: usize) -> Result<(), CapabilityError> {
        for field in Field::ALL {
            let value = self.get(field);
            if !value.is_finite() {
                return Err(CapabilityError::NotFinite { leg, field, value });
            }
            if value.abs() > MAX_MAGNITUDE {
                return Err(CapabilityError::TooLarge { leg, field, value });
            }
            let must_be_non_negative = matches!(
                field,
                Field::MaxBack | Field::VerticalRate | Field::HorizontalRate | Field::LiftTime
            );
            if must_be_non_negative && value < 0.0 {
                return Err(CapabilityError::Negative { leg, field, value });
            }
        }
        if self.max_down > self.max_up {
            return Err(CapabilityError::DownAboveUp {
                leg,
                max_down: self.max_down,
                max_up: self.max_up,
            });
        }
        Ok(())
    }
}

/// Any subset of a leg's fields: a measurement, or a section of a capability file.
#[derive(Copy, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegPatch {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_up: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_down: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_back: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vertical_rate: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub horizontal_rate: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lift_time: Option<f64>,
}

impl LegPatch {
    pub fn get(&self, field: Field) -> Option<f64> {
        match field {
            Field::MaxUp => self.max_up,
            Field::MaxDown => self.max_down,
            Field::MaxBack => self.max_back,
            Field::VerticalRate => self.vertical_rate,
            Field::HorizontalRate => self.horizontal_rate,
            Field::LiftTime => self.lift_time,
        }
    }

    pub fn set(&mut self, field: Field, value: f64) {
        let slot = match field {
            Field::MaxUp => &mut self.max_up,
            Field::MaxDown => &mut self.max_down,
            Field::MaxBack => &mut self.max_back,
            Field::VerticalRate => &mut self.vertical_rate,
            Field::HorizontalRate => &mut self.horizontal_rate,
            Field::LiftTime => &mut self.lift_time,
        };
        *slot = Some(value);
    }

    pub fn is_empty(&self) -> bool {
        Field::ALL.iter().all(|&f| self.get(f).is_none())
    }

    pub fn from_full(caps: &LegCapabilities) -> Self {
        let mut patch = LegPatch::default();
        for field in Field::ALL {
            patch.set(field, caps.get(field));
        }
        patch
    }

    fn apply_to(&self, caps: &mut LegCapabilities) {
        for field in Field::ALL {
            if let Some(value) = self.get(field) {
                caps.set(field, value);
            }
        }
    }

    /// `self` with every field `over` sets replaced by `over`'s value.
    pub fn overlaid(&self, over: &LegPatch) -> LegPatch {
        let mut merged = *self;
        for field in Field::ALL {
            if let Some(value) = over.get(field) {
                merged.set(field, value);
            }
        }
        merged
    }
}

/// One patch per leg slot, applied together and validated once: a whole capability file (its
/// `[all]` section merged under each `[leg.N]`) is one of these, and so one model version.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct LegPatches(pub [LegPatch; MAX_LEGS]);

impl LegPatches {
    /// The same patch for one leg (`LegSelector::One`) or every leg of `plan`.
    pub fn for_selector(
        plan: BodyPlan,
        selector: LegSelector,
        patch: &LegPatch,
    ) -> Result<LegPatches, CapabilityError> {
        let mut patches = LegPatches::default();
        match selector {
            LegSelector::One(leg) => patches.0[plan.leg(leg as u64)?] = *patch,
            LegSelector::All => patches.0[..plan.legs()].fill(*patch),
        }
        Ok(patches)
    }

    pub fn is_empty(&self) -> bool {
        self.0.iter().all(LegPatch::is_empty)
    }
}

/// Which legs a patch applies to.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LegSelector {
    One(usize),
    All,
}

/// A validated set of capabilities, one entry per leg of its body plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CapabilitiesFile", into = "CapabilitiesFile")]
pub struct Capabilities {
    plan: BodyPlan,
    legs: Vec<LegCapabilities>,
}

impl Capabilities {
    /// The embedded defaults: under them a lift takes one move, a full stroke two, and the paper's
    /// optimal gaits (tripod, quadripod) are optimal in the model.
    pub fn defaults(plan: BodyPlan) -> Self {
        Capabilities {
            plan,
            legs: vec![LegCapabilities::default(); plan.legs()],
        }
    }

    pub fn new(plan: BodyPlan, legs: Vec<LegCapabilities>) -> Result<Self, CapabilityError> {
        if legs.len() != plan.legs() {
            return Err(CapabilityError::WrongBodyPlan {
                found: legs.len(),
                expected: plan.legs(),
            });
        }
        for (leg, caps) in legs.iter().enumerate() {
            caps.validate(leg)?;
        }
        Ok(Capabilities { plan, legs })
    }

    pub fn plan(&self) -> BodyPlan {
        self.plan
    }

    pub fn legs(&self) -> &[LegCapabilities] {
        &self.legs
    }

    pub fn leg(&self, leg: usize) -> &LegCapabilities {
        &self.legs[leg]
    }

    /// Applies a patch and validates the result; on error `self` is untouched.
    pub fn patched(
        &self,
        selector: LegSelector,
        patch: &LegPatch,
    ) -> Result<Self, CapabilityError> {
        let mut legs = self.legs.clone();
        match selector {
            LegSelector::One(leg) => {
                let leg = self.plan.leg(leg as u64)?;
                patch.apply_to(&mut legs[leg]);
            }
            LegSelector::All => legs.iter_mut().for_each(|caps| patch.apply_to(caps)),
        }
        Capabilities::new(self.plan, legs)
    }

    /// Applies one patch per leg at once and validates the merged result once; a patch for a leg
    /// the body plan does not have is refused. On error `self` is untouched.
    pub fn patched_legs(&self, patches: &LegPatches) -> Result<Self, CapabilityError> {
        let mut legs = self.legs.clone();
        for (leg, patch) in patches.0.iter().enumerate() {
            if patch.is_empty() {
                continue;
            }
            let leg = self.plan.leg(leg as u64)?;
            patch.apply_to(&mut legs[leg]);
        }
        Capabilities::new(self.plan, legs)
    }

    /// Applies a whole capability file (its own body plan must match).
    pub fn patched_by_file(&self, file: &CapabilitiesFile) -> Result<Self, CapabilityError> {
        let from_file = file.resolve_onto(self.clone())?;
        if from_file.plan != self.plan {
            return Err(CapabilityError::WrongBodyPlan {
                found: from_file.plan.legs(),
                expected: self.plan.legs(),
            });
        }
        Ok(from_file)
    }

    pub fn from_toml(text: &str) -> Result<Self, CapabilityError> {
        let file: CapabilitiesFile =
            toml::from_str(text).map_err(|e| CapabilityError::Parse(e.to_string()))?;
        file.resolve()
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(&CapabilitiesFile::from(self.clone()))
            .expect("capabilities always serialise to TOML")
    }

    /// Fixed-size copy for hot paths that must not allocate.
    pub fn as_array(&self) -> [LegCapabilities; MAX_LEGS] {
        let mut array = [LegCapabilities::default(); MAX_LEGS];
        array[..self.legs.len()].copy_from_slice(&self.legs);
        array
    }
}

/// The capability file as written by people: a body plan, optional values for every leg, and
/// optional per-leg sections, each with any subset of the fields. Missing fields take the embedded
/// defaults (or, for a patch file, the current values).
///
/// ```toml
/// legs = 6
/// [all]
/// horizontal_rate = 10.0
/// [leg.3]
/// max_back = 3.5
/// ```
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CapabilitiesFile {
    pub legs: u8,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub all: Option<LegPatch>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub leg: BTreeMap<String, LegPatch>,
}

impl CapabilitiesFile {
    pub fn parse(text: &str) -> Result<Self, CapabilityError> {
        toml::from_str(text).map_err(|e| CapabilityError::Parse(e.to_string()))
    }

    /// The per-leg patches with their keys checked against the body plan.
    pub fn leg_patches(&self) -> Result<Vec<(usize, LegPatch)>, CapabilityError> {
        let plan = BodyPlan::from_legs(self.legs as u64)?;
        let mut keys: [Option<&String>; MAX_LEGS] = [None; MAX_LEGS];
        let mut patches = Vec::with_capacity(self.leg.len());
        for (key, patch) in &self.leg {
            let number: u64 = key
                .parse()
                .map_err(|_| CapabilityError::BadLegKey { key: key.clone() })?;
            let leg = plan.leg(number)?;
            if let Some(first) = keys[leg] {
                return Err(CapabilityError::DuplicateLeg {
                    leg,
                    first: first.clone(),
                    second: key.clone(),
                });
            }
            keys[leg] = Some(key);
            patches.push((leg, *patch));
        }
        Ok(patches)
    }

    /// The file as one patch per leg: `[all]` under each leg, its `[leg.N]` over it. Every reader
    /// of capability files (the daemon, `gaitd evaluate`, gaitctl) merges with this one function.
    pub fn patches(&self) -> Result<LegPatches, CapabilityError> {
        let plan = BodyPlan::from_legs(self.legs as u64)?;
        let mut patches = LegPatches::default();
        if let Some(all) = &self.all {
            patches.0[..plan.legs()].fill(*all);
        }
        for (leg, patch) in self.leg_patches()? {
            patches.0[leg] = patches.0[leg].overlaid(&patch);
        }
        Ok(patches)
    }

    /// The strict reading used for stored capabilities (checkpoints, journal): no `[all]`, and
    /// every Figure 5 field of every leg present, so none is ever filled in with a default (only
    /// `lift_time`, which sets stored before model version 2 do not carry).
    pub fn resolve_complete(&self) -> Result<Capabilities, CapabilityError> {
        let plan = BodyPlan::from_legs(self.legs as u64)?;
        let sections = self.leg_patches()?;
        let mut present = [false; MAX_LEGS];
        for (leg, patch) in &sections {
            present[*leg] = true;
            if let Some(field) = Field::FIGURE_5
                .into_iter()
                .find(|&f| patch.get(f).is_none())
            {
                return Err(CapabilityError::Incomplete { leg: *leg, field });
            }
        }
        if let Some(leg) = (0..plan.legs()).find(|&leg| !present[leg]) {
            return Err(CapabilityError::MissingLeg { leg });
        }
        if self.all.as_ref().is_some_and(|all| !all.is_empty()) {
            return Err(CapabilityError::Parse(
                "stored capabilities carry an [all] section".to_string(),
            ));
        }
        self.resolve()
    }

    pub fn resolve(&self) -> Result<Capabilities, CapabilityError> {
        let plan = BodyPlan::from_legs(self.legs as u64)?;
        self.resolve_onto(Capabilities::defaults(plan))
    }

    fn resolve_onto(&self, base: Capabilities) -> Result<Capabilities, CapabilityError> {
        let plan = BodyPlan::from_legs(self.legs as u64)?;
        if plan != base.plan {
            return Err(CapabilityError::WrongBodyPlan {
                found: plan.legs(),
                expected: base.plan.legs(),
            });
        }
        base.patched_legs(&self.patches()?)
    }
}

impl From<Capabilities> for CapabilitiesFile {
    fn from(caps: Capabilities) -> Self {
        CapabilitiesFile {
            legs: caps.plan.legs() as u8,
            all: None,
            leg: caps
                .legs
                .iter()
                .enumerate()
                .map(|(leg, c)| (leg.to_string(), LegPatch::from_full(c)))
                .collect(),
        }
    }
}

/// Deserialising `Capabilities` (checkpoints, the journal) is strict: a missing or null field is an
/// error, never a default. Hand-written files go through [`Capabilities::from_toml`].
impl TryFrom<CapabilitiesFile> for Capabilities {
    type Error = CapabilityError;
    fn try_from(file: CapabilitiesFile) -> Result<Self, CapabilityError> {
        file.resolve_complete()
    }
}

/// Rounds a validated value to the model's fixed-point quanta.
pub(crate) fn to_quanta(value: f64) -> i64 {
    (value * QUANTA_PER_UNIT as f64).round() as i64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_leg_and_field() {
        let base = Capabilities::defaults(BodyPlan::Six);
        let nan = LegPatch {
            max_back: Some(f64::NAN),
            ..LegPatch::default()
        };
        let err = base.patched(LegSelector::One(3), &nan).unwrap_err();
        assert_eq!(
            err.to_string(),
            "leg 3 max_back is NaN, expected a finite number"
        );
        let negative = LegPatch {
            vertical_rate: Some(-1.0),
            ..LegPatch::default()
        };
        let err = base.patched(LegSelector::One(2), &negative).unwrap_err();
        assert_eq!(
            err.to_string(),
            "leg 2 vertical_rate is -1, expected at least 0"
        );
        let inverted = LegPatch {
            max_down: Some(11.0),
            ..LegPatch::default()
        };
        assert!(matches!(
            base.patched(LegSelector::One(0), &inverted),
            Err(CapabilityError::DownAboveUp { leg: 0, .. })
        ));
        let unknown = base.patched(LegSelector::One(6), &LegPatch::default());
        assert!(matches!(
            unknown,
            Err(CapabilityError::Body(BodyError::UnknownLeg { leg: 6, .. }))
        ));
    }

    #[test]
    fn file_round_trips_and_patches_subsets() {
        let text = "legs = 8\n[all]\nhorizontal_rate = 8.0\n[leg.3]\nmax_back = 3.5\n";
        let caps = Capabilities::from_toml(text).unwrap();
        assert_eq!(caps.plan(), BodyPlan::Eight);
        assert_eq!(caps.leg(3).max_back, 3.5);
        assert_eq!(caps.leg(4).horizontal_rate, 8.0);
        assert_eq!(caps.leg(4).max_back, DEFAULT_MAX_BACK);
        let again = Capabilities::from_toml(&caps.to_toml()).unwrap();
        assert_eq!(again, caps);
        assert!(Capabilities::from_toml("legs = 6\n[leg.9]\nmax_up = 1.0\n").is_err());
        assert!(Capabilities::from_toml("legs = 7\n").is_err());
        assert!(Capabilities::from_toml("legs = 6\nspeed = 3\n").is_err());
    }

    /// Issue 8 §2: a file is merged, then validated once (`[all] max_down = 11` is only valid
    /// together with every leg's `max_up = 12`).
    #[test]
    fn a_file_is_validated_as_a_whole() {
        let mut text = "legs = 6\n[all]\nmax_down = 11\n".to_string();
        for leg in 0..6 {
            text.push_str(&format!("[leg.{leg}]\nmax_up = 12\n"));
        }
        let caps = Capabilities::from_toml(&text).unwrap();
        assert!(
            caps.legs()
                .iter()
                .all(|l| l.max_down == 11.0 && l.max_up == 12.0)
        );
        let file = CapabilitiesFile::parse(&text).unwrap();
        let onto = Capabilities::defaults(BodyPlan::Six)
            .patched_by_file(&file)
            .unwrap();
        assert_eq!(onto, caps);
    }

    #[test]
    fn a_leg_named_twice_is_an_error() {
        let text = "legs = 6\n[leg.1]\nmax_up = 12\n[leg.01]\nmax_back = 3\n";
        let error = Capabilities::from_toml(text).unwrap_err();
        assert!(
            matches!(error, CapabilityError::DuplicateLeg { leg: 1, .. }),
            "{error}"
        );
        assert!(error.to_string().contains("[leg.01]"), "{error}");
        assert!(CapabilitiesFile::parse(text).unwrap().patches().is_err());
    }

    /// Issue 8 §7: a stored leg with a missing or null field is refused, never defaulted.
    #[test]
    fn stored_capabilities_are_strict() {
        let mut caps = Capabilities::defaults(BodyPlan::Six);
        caps = caps
            .patched(
                LegSelector::One(2),
                &LegPatch {
                    max_back: Some(7.0),
                    ..LegPatch::default()
                },
            )
            .unwrap();
        let json = serde_json::to_value(&caps).unwrap();
        let back: Capabilities = serde_json::from_value(json.clone()).unwrap();
        assert_eq!(back, caps);
        let mut missing = json.clone();
        missing["leg"]["2"]
            .as_object_mut()
            .unwrap()
            .remove("max_back");
        let error = serde_json::from_value::<Capabilities>(missing).unwrap_err();
        assert!(
            error.to_string().contains("leg 2 has no max_back"),
            "{error}"
        );
        let mut null = json.clone();
        null["leg"]["2"]["max_back"] = serde_json::Value::Null;
        assert!(serde_json::from_value::<Capabilities>(null).is_err());
        let mut no_leg = json;
        no_leg["leg"].as_object_mut().unwrap().remove("5");
        assert!(serde_json::from_value::<Capabilities>(no_leg).is_err());
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn capability_file_parser_never_panics(text in "\\PC{0,200}") {
            let _ = Capabilities::from_toml(&text);
        }

        #[test]
        fn any_patch_is_valid_or_refused_naming_leg_and_field(
            leg in 0usize..8,
            value in prop_oneof![any::<f64>(), Just(f64::NAN), Just(-1.0), Just(5.0)],
            field in 0usize..6,
        ) {
            let base = Capabilities::defaults(BodyPlan::Six);
            let mut patch = LegPatch::default();
            patch.set(Field::ALL[field], value);
            match base.patched(LegSelector::One(leg), &patch) {
                Ok(patched) => {
                    prop_assert!(leg < 6 && value.is_finite());
                    for (index, caps) in patched.legs().iter().enumerate() {
                        prop_assert!(caps.validate(index).is_ok());
                    }
                }
                // Refusals name the leg (and, for a value, the field).
                Err(error) => {
                    let message = error.to_string();
                    prop_assert!(message.contains(&format!("leg {leg}")), "{}", message);
                    if leg < 6 {
                        prop_assert!(message.contains(Field::ALL[field].name()) || message.contains("max_down"), "{}", message);
                    }
                }
            }
        }
    }
}

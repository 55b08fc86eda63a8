//! CGA configuration in one typed stage: `CgaConfig` is what serde reads from a `[cga]` table (each
//! section with its default, unknown keys refused, probabilities checked as they are parsed) or
//! what code builds; `CgaConfig::check` applies every range and the rules across keys, and only
//! it makes the `CgaSettings` the engine runs on. A preset is a TOML table the user's keys are
//! laid over before that one deserialization, so an error still points into the user's text.

use crate::gait::MAX_SECTION_LEN;
use crate::setting::SettingError;
use serde::{Deserialize, Serialize};
use toml::Spanned;
use toml::de::{DeTable, DeValue, Deserializer, ValueDeserializer};

/// Most individuals a population may have: a whole population is evaluated at start-up and on
/// every model change, which must stay well under a second at the longest evaluation.
pub const MAX_POPULATION: usize = 1024;

/// Most DFS bit flips per searched individual (each is one evaluation).
pub const MAX_DFS_ITERATIONS: u32 = 1 << 16;

/// Most generations of the temperature schedule's horizon.
pub const MAX_GENERATIONS: u64 = 1_000_000_000_000;

/// Largest repetition count a fixed-length gene holds (its 8-bit repetitions integer).
pub const MAX_REPETITIONS: u8 = u8::MAX;

/// Most genes a fixed-length section may have: every gene at 255 repetitions must still fit the
/// controller's list (`MAX_SECTION_LEN`).
pub const MAX_SECTION_GENES: usize = MAX_SECTION_LEN / MAX_REPETITIONS as usize;

/// Which chromosome representation the population uses.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Representation {
    /// Coordinators, inhibitors, start genes and iterative genes with repetitions (section 4.1).
    Fixed,
    /// A plain activation list with the start/iterative separator (Figure 10, left).
    Variable,
}

/// What gene-by-gene evaluation does with its cleaned-up individual.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CleanupAcceptance {
    /// The paper: the cleaned-up individual replaces the original.
    Always,
    /// Keep the clean-up only if the individual's fitness does not drop.
    IfNotWorse,
}

/// How mates are drawn.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SelectionScheme {
    /// The paper: probability proportional to fitness (negative fitness counts as 0).
    Roulette,
    /// Probability proportional to fitness minus the population's worst fitness (fitness
    /// windowing), which keeps selection pressure when every fitness is close to the optimum.
    WindowedRoulette,
}

/// Which individuals count as "adjacent" in the paper's diversity count (docs/cga.md,
/// "Temperature").
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DiversityOrder {
    /// Neighbours in population order (mates' children sit side by side).
    #[default]
    Population,
    /// Neighbours in fitness order: the count is the population size minus its distinct fitnesses.
    Fitness,
}

/// A named starting point for a configuration.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// The paper's operators only (`CgaConfig::default()`).
    Paper,
    /// The paper's operators plus the improvements of docs/cga.md (`CgaConfig::improved()`).
    #[default]
    Improved,
}

/// The `paper` preset: every key, with the paper's value where it gives one (population,
/// generations, moves, section sizes, 16 DFS flips, one or two individuals for the special
/// operators, elitism of one) and our documented choices elsewhere (docs/cga.md). Every other
/// configuration is keys laid over this table, so it is the one place each default is written.
const PAPER: &str = r#"
representation = "fixed"
population = 64
generations = 2000
moves = 100
start_genes = 1
iterative_genes = 12
# Random repetitions in 0..=3: measured best of 3, 7 and 15 with the paper's operators (docs/cga.md,
# "The paper preset, point by point"); 255 would play one activation for most of an evaluation.
initial_max_repetitions = 3
elitism = true
selection = "windowed_roulette"
coordinators = true
inhibitors = true

[crossover]
rate = 0.7
start_single_point = true
circular = true
gene_by_gene = true
gene_by_gene_share = 0.3

[mutation]
gene_replace = true
gene_mutate = true
replace_rate = 0.0033
mutate_rate = 0.01
repetition_step = false
leg_shift_rate = 0.0

[temperature]
initial = 1.0
last = 0.1
equal_fitness_threshold = 0.25
diversity_gain = 0.1
heat_decay = 0.9
max = 2.0
model_change_heat = 0.5
diversity_feedback = true
diversity_order = "population"

[gene_eval]
enabled = true
min_individuals = 1
max_individuals = 2
eliminate_below = 0.05
good_at_least = 0.25
trim_below = 0.05
min_genes = 2
min_repetitions = 2
refill_max_repetitions = 4
acceptance = "always"

[dfs]
enabled = true
min_individuals = 1
max_individuals = 2
iterations = 16
accept_equal = true
task_genes = false
elite = false
leg_shift = false

[stagnation]
generations = 0
min_gain = 0.0
restart = true
immigrant_fraction = 0.5

[variable]
initial_start_max = 4
initial_iterative_max = 16
max_start = 16
max_iterative = 32
"#;

/// The `improved` preset: the keys it changes from `paper`. Leg shift and leg swap mutation, the
/// DFS extended to task genes and always applied to the elite, repetitions mutated by one step and
/// drawn from 0..=7, restarts after 200 generations without progress. It predates the paper
/// preset's readings of issue 10 and keeps its own values of the points those changed.
const IMPROVED: &str = r#"
selection = "roulette"
initial_max_repetitions = 7
mutation.repetition_step = true
mutation.leg_shift_rate = 1.0
dfs.task_genes = true
dfs.elite = true
dfs.leg_shift = true
stagnation.generations = 200
"#;

impl std::str::FromStr for Preset {
    type Err = String;
    fn from_str(word: &str) -> Result<Preset, String> {
        crate::setting::parse_word(word)
    }
}

impl Preset {
    pub fn config(self) -> CgaConfig {
        CgaConfig::from_toml("", Some(self)).expect("the presets are valid")
    }

    /// Lays a parsed `[cga]` table over its preset: the one `forced` names, else the one its
    /// `preset` key names (the key is taken out), else the default. Keys of `table` win; sub-tables
    /// merge key by key, so the result is complete and a user's error keeps its place in the
    /// user's text.
    pub fn lay_under(
        table: &mut DeTable<'_>,
        forced: Option<Preset>,
    ) -> Result<(), toml::de::Error> {
        let named = match table.remove("preset") {
            Some(value) => Some(Preset::deserialize(ValueDeserializer::from(value))?),
            None => None,
        };
        fn merge<'i>(into: &mut DeTable<'i>, from: DeTable<'i>) {
            for (key, value) in from {
                match into.get_mut(key.get_ref().as_ref()).map(Spanned::get_mut) {
                    None => drop(into.insert(key, value)),
                    Some(DeValue::Table(mine)) => {
                        if let DeValue::Table(theirs) = value.into_inner() {
                            merge(mine, theirs);
                        }
                    }
                    Some(_) => {}
                }
            }
        }
        let parse = |text| {
            DeTable::parse(text)
                .expect("the presets are TOML")
                .into_inner()
        };
        if forced.or(named).unwrap_or_default() == Preset::Improved {
            merge(table, parse(IMPROVED));
        }
        merge(table, parse(PAPER));
        Ok(())
    }

    /// `lay_under` for the table `parent[key]`, made empty when absent (a value that is not a
    /// table is left for serde to refuse).
    pub fn lay_under_key(
        parent: &mut DeTable<'_>,
        key: &'static str,
        forced: Option<Preset>,
    ) -> Result<(), toml::de::Error> {
        let empty = || Spanned::new(0..0, DeValue::Table(DeTable::new()));
        let entry = parent
            .entry(Spanned::new(0..0, key.into()))
            .or_insert_with(empty);
        match entry.get_mut() {
            DeValue::Table(table) => Preset::lay_under(table, forced),
            _ => Ok(()),
        }
    }
}

/// The configuration as read from a `[cga]` table laid over its preset (`Preset::lay_under`) or
/// built in code; `check` makes it `CgaSettings`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CgaConfig {
    pub representation: Representation,
    /// Individuals per generation.
    pub population: usize,
    /// Generations of an offline run and the horizon over which the temperature falls.
    pub generations: u64,
    /// Moves per fitness evaluation.
    pub moves: u32,
    /// Genes of a fixed-length start section and of its iterative section.
    pub start_genes: usize,
    pub iterative_genes: usize,
    /// Repetitions of a randomly made gene are drawn from `0..=` this.
    pub initial_max_repetitions: u8,
    /// Keep the best individual unchanged into the next generation.
    pub elitism: bool,
    pub selection: SelectionScheme,
    /// Use the global coordinators; off, they are ignored and never searched.
    pub coordinators: bool,
    /// Use the inhibitors; off, they are ignored and never searched.
    pub inhibitors: bool,
    pub crossover: CrossoverConfig,
    pub mutation: MutationConfig,
    pub temperature: TemperatureConfig,
    pub gene_eval: GeneEvalConfig,
    pub dfs: DfsConfig,
    pub stagnation: StagnationConfig,
    pub variable: VariableConfig,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrossoverConfig {
    /// Probability that a pair of mates is crossed at all.
    pub rate: Probability,
    /// Single-point crossover of the head (coordinators, inhibitors, start genes).
    pub start_single_point: bool,
    /// Two-point crossover on the circle of the iterative section (an arc is swapped).
    pub circular: bool,
    pub gene_by_gene: bool,
    /// Share of crossovers that are gene-by-gene when it and one of the others are enabled.
    pub gene_by_gene_share: Probability,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MutationConfig {
    pub gene_replace: bool,
    pub gene_mutate: bool,
    /// Probability per gene of being replaced by a random gene, at temperature 1.
    pub replace_rate: Probability,
    /// Probability per part of a gene (activation, repetitions, coordinators, inhibitors) of one bit
    /// flip, at temperature 1.
    pub mutate_rate: Probability,
    /// Improvement: gene mutate changes a repetition count by one up or down instead of flipping
    /// one of its bits (a flipped high bit adds or removes 64 or 128 moves at once).
    pub repetition_step: bool,
    /// Improvement: probability per individual, at temperature 1, of a leg shift (one leg's
    /// command rotated by one gene along the cycle). 0 = off.
    pub leg_shift_rate: Probability,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TemperatureConfig {
    /// Temperature at generation 0.
    pub initial: f64,
    /// Temperature the schedule reaches at `generations` and keeps afterwards.
    pub last: f64,
    /// Fraction of adjacent equal-fitness pairs above which the population counts as losing
    /// diversity.
    pub equal_fitness_threshold: Probability,
    /// Heat added per generation per unit of equal-fitness fraction above the threshold.
    pub diversity_gain: f64,
    /// Fraction of the accumulated heat kept from one generation to the next.
    pub heat_decay: Probability,
    /// Upper bound of the temperature.
    pub max: f64,
    /// Heat added when the engine is given a new model.
    pub model_change_heat: f64,
    /// Turns the diversity feedback off (the falling schedule alone).
    pub diversity_feedback: bool,
    /// Which neighbours the equal-fitness count compares.
    pub diversity_order: DiversityOrder,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeneEvalConfig {
    pub enabled: bool,
    /// Individuals cleaned up per generation: drawn uniformly from `min_individuals..=max_individuals`.
    pub min_individuals: usize,
    pub max_individuals: usize,
    /// A gene whose mean move score is below this fraction of the model's per-move bound is
    /// eliminated (its repetitions become 0).
    pub eliminate_below: f64,
    /// A gene is "good early" when its first repetition scores at least this fraction of the bound.
    pub good_at_least: f64,
    /// A good-early gene is cut before its first later repetition scoring below this fraction.
    pub trim_below: f64,
    /// Refill with random genes while fewer iterative genes than this are active.
    pub min_genes: usize,
    /// Refill while the active iterative genes' repetitions sum to less than this.
    pub min_repetitions: u32,
    /// Refill genes get repetitions drawn from `1..=refill_max_repetitions`.
    pub refill_max_repetitions: u8,
    pub acceptance: CleanupAcceptance,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DfsConfig {
    pub enabled: bool,
    pub min_individuals: usize,
    pub max_individuals: usize,
    /// Bit flips tried per individual.
    pub iterations: u32,
    /// Keep a flip that leaves the fitness unchanged (drift across plateaus).
    pub accept_equal: bool,
    /// Improvement: the search may also change the task genes (an activation bit, or a
    /// repetition count as gene mutate does), not only the inhibitors and coordinators.
    pub task_genes: bool,
    /// Improvement: the first individual searched is the elite (the search never makes it worse).
    pub elite: bool,
    /// Improvement: with `task_genes`, a third of the moves are leg shifts.
    pub leg_shift: bool,
}

/// Improvement: when the best has not improved for a while, part of the population is replaced by
/// random individuals (the best is kept).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StagnationConfig {
    /// Generations without improvement of the best that trigger the immigration; 0 = never.
    pub generations: u64,
    /// Improvements of the population's best smaller than this fraction of the model's per-move
    /// bound do not count as progress (slow creeping in a poor basin still ends the attempt).
    pub min_gain: f64,
    /// Replace the whole population and restart the temperature schedule (a new attempt; the best
    /// so far stays the engine's best), instead of replacing `immigrant_fraction` of it.
    pub restart: bool,
    /// Fraction of the population replaced when not restarting.
    pub immigrant_fraction: Probability,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariableConfig {
    /// Random start sections have `0..=initial_start_max` activations.
    pub initial_start_max: usize,
    /// Random iterative sections have `1..=initial_iterative_max` activations.
    pub initial_iterative_max: usize,
    /// Crossover never makes a start section longer than this.
    pub max_start: usize,
    /// Crossover never makes an iterative section longer than this (nor shorter than 1).
    pub max_iterative: usize,
}

impl Default for CgaConfig {
    /// The `paper` preset.
    fn default() -> Self {
        Preset::Paper.config()
    }
}

/// A probability, known to lie in [0, 1]: deserializing checks it.
#[derive(Copy, Clone, Debug, PartialEq, PartialOrd, Serialize, Deserialize)]
#[serde(try_from = "f64", into = "f64")]
pub struct Probability(f64);

impl TryFrom<f64> for Probability {
    type Error = String;
    fn try_from(value: f64) -> Result<Probability, String> {
        if value.is_finite() && (0.0..=1.0).contains(&value) {
            Ok(Probability(value))
        } else {
            Err("expected a probability between 0 and 1".to_string())
        }
    }
}

impl From<Probability> for f64 {
    fn from(p: Probability) -> f64 {
        p.0
    }
}

impl Probability {
    pub const ZERO: Probability = Probability(0.0);
    pub const ONE: Probability = Probability(1.0);

    /// The probability `self * factor`, saturated at 1 (a mutation rate at a temperature).
    pub fn scaled(self, factor: f64) -> Probability {
        Probability((self.0 * factor).clamp(0.0, 1.0))
    }

    pub fn get(self) -> f64 {
        self.0
    }

    /// The probability in 65536ths, rounded (what the mutation coins resolve).
    #[inline]
    pub fn in_65536ths(self) -> u64 {
        (self.0 * 65536.0 + 0.5) as u64
    }
}

impl CgaConfig {
    /// The paper's operators with the improvements that reach the targets of docs/results.md
    /// (the `improved` preset).
    pub fn improved() -> CgaConfig {
        Preset::Improved.config()
    }

    /// A file of `[cga]` keys over its preset (`forced` wins over the file's `preset` key; with
    /// neither, `improved`), checked as far as parsing goes; a key out of range or unknown is named
    /// with its line.
    pub fn from_toml(text: &str, forced: Option<Preset>) -> Result<CgaConfig, SettingError> {
        let error = |e| SettingError::from_toml(text, &e);
        let mut table = DeTable::parse(text).map_err(error)?;
        Preset::lay_under(table.get_mut(), forced).map_err(error)?;
        CgaConfig::deserialize(Deserializer::from(table)).map_err(error)
    }

    /// Every range and the rules across keys: the checked settings the engine runs on.
    pub fn check(self) -> Result<CgaSettings, SettingError> {
        let range = |key: &str, value: usize, low: usize, high: usize| {
            SettingError::check_range(&format!("cga.{key}"), value, low, high)
        };
        let (g, d, v) = (&self.gene_eval, &self.dfs, &self.variable);
        let (population, repetitions) = (self.population, MAX_REPETITIONS.into());
        range("population", population, 2, MAX_POPULATION)?;
        SettingError::check_range("cga.generations", self.generations, 1, MAX_GENERATIONS)?;
        for (key, value, low, high) in [
            ("moves", self.moves as usize, 1, MAX_SECTION_LEN),
            ("start_genes", self.start_genes, 0, MAX_SECTION_GENES),
            (
                "iterative_genes",
                self.iterative_genes,
                1,
                MAX_SECTION_GENES,
            ),
            (
                "initial_max_repetitions",
                self.initial_max_repetitions.into(),
                1,
                repetitions,
            ),
            (
                "gene_eval.refill_max_repetitions",
                g.refill_max_repetitions.into(),
                1,
                repetitions,
            ),
            (
                "gene_eval.max_individuals",
                g.max_individuals,
                0,
                population,
            ),
            (
                "gene_eval.min_individuals",
                g.min_individuals,
                0,
                g.max_individuals,
            ),
            ("dfs.max_individuals", d.max_individuals, 0, population),
            (
                "dfs.min_individuals",
                d.min_individuals,
                0,
                d.max_individuals,
            ),
            (
                "dfs.iterations",
                d.iterations as usize,
                0,
                MAX_DFS_ITERATIONS as usize,
            ),
            ("variable.max_start", v.max_start, 0, MAX_SECTION_LEN),
            (
                "variable.max_iterative",
                v.max_iterative,
                1,
                MAX_SECTION_LEN,
            ),
            (
                "variable.initial_start_max",
                v.initial_start_max,
                0,
                v.max_start,
            ),
            (
                "variable.initial_iterative_max",
                v.initial_iterative_max,
                1,
                v.max_iterative,
            ),
        ] {
            range(key, value, low, high)?;
        }
        let t = &self.temperature;
        let unbounded = f64::INFINITY;
        for (key, value, low, high) in [
            ("temperature.max", t.max, 0.0, unbounded),
            ("temperature.initial", t.initial, 0.0, t.max),
            ("temperature.last", t.last, 0.0, t.max),
            (
                "temperature.diversity_gain",
                t.diversity_gain,
                0.0,
                unbounded,
            ),
            (
                "temperature.model_change_heat",
                t.model_change_heat,
                0.0,
                unbounded,
            ),
            (
                "stagnation.min_gain",
                self.stagnation.min_gain,
                0.0,
                unbounded,
            ),
            // Fractions of the model's per-move bound.
            ("gene_eval.eliminate_below", g.eliminate_below, -1.0, 1.0),
            ("gene_eval.good_at_least", g.good_at_least, -1.0, 1.0),
            ("gene_eval.trim_below", g.trim_below, -1.0, 1.0),
        ] {
            SettingError::check_finite(&format!("cga.{key}"), value, low, high)?;
        }
        Ok(CgaSettings(self))
    }
}

/// A configuration that passed `CgaConfig::check`: only that makes one, so the engine never checks
/// a value again. Reads as the `CgaConfig` it holds.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(transparent)]
pub struct CgaSettings(CgaConfig);

impl std::ops::Deref for CgaSettings {
    type Target = CgaConfig;
    fn deref(&self) -> &CgaConfig {
        &self.0
    }
}

impl CgaSettings {
    /// The paper's settings (`CgaConfig::default()`), which always validate.
    pub fn paper() -> CgaSettings {
        CgaConfig::default()
            .check()
            .expect("the default configuration is valid")
    }

    /// `CgaConfig::improved()`, validated.
    pub fn improved() -> CgaSettings {
        CgaConfig::improved()
            .check()
            .expect("the improved configuration is valid")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_and_validate() {
        let s = CgaSettings::paper();
        assert_eq!(s.population, 64);
        assert_eq!(s.generations, 2000);
        assert_eq!(s.moves, crate::model::MOVES_PER_EVALUATION);
        assert_eq!((s.start_genes, s.iterative_genes), (1, 12));
        assert_eq!(s.dfs.iterations, 16);
        assert_eq!((s.dfs.min_individuals, s.dfs.max_individuals), (1, 2));
    }

    #[test]
    fn bad_values_name_the_key_and_value() {
        let paper = Some(Preset::Paper);
        assert_eq!(
            CgaConfig::from_toml("[crossover]\nrate = 1.5\n", paper)
                .unwrap_err()
                .to_string(),
            "crossover.rate = 1.5: expected a probability between 0 and 1 (line 2)"
        );
        for (text, key) in [
            ("[dfs]\niterations = -1\n", "dfs.iterations"),
            ("dfs.elite = 3\n", "dfs.elite"),
            ("populaton = 32\n", "populaton"),
            ("preset = \"fast\"\n", "preset"),
        ] {
            assert_eq!(CgaConfig::from_toml(text, None).unwrap_err().key, key);
        }
        let key = |config: CgaConfig| config.check().unwrap_err().key;
        let config = CgaConfig {
            iterative_genes: 17,
            ..CgaConfig::default()
        };
        assert_eq!(key(config), "cga.iterative_genes");
        let mut config = CgaConfig::default();
        config.dfs.min_individuals = 3;
        assert_eq!(key(config), "cga.dfs.min_individuals");
        let mut config = CgaConfig::default();
        config.temperature.initial = 3.0;
        assert_eq!(key(config), "cga.temperature.initial");
        let mut config = CgaConfig::default();
        config.temperature.diversity_gain = f64::NAN;
        assert_eq!(key(config), "cga.temperature.diversity_gain");
        let config = CgaConfig {
            population: MAX_POPULATION + 1,
            ..CgaConfig::default()
        };
        assert_eq!(
            config.check().unwrap_err().to_string(),
            "cga.population = 1025: expected from 2 to 1024"
        );
    }

    #[test]
    fn presets_are_overlaid_field_by_field() {
        let paper = CgaConfig::from_toml(
            "population = 32\n[dfs]\nenabled = false\n",
            Some(Preset::Paper),
        )
        .unwrap();
        assert_eq!(paper.population, 32);
        assert!(!paper.dfs.enabled);
        assert_eq!(paper.dfs.iterations, 16);
        let inline = "mutation = { mutate_rate = 0.03 }\n";
        let inline = CgaConfig::from_toml(inline, Some(Preset::Paper)).unwrap();
        assert_eq!(inline.mutation.mutate_rate.get(), 0.03);
        assert_eq!(
            inline.mutation.gene_mutate,
            CgaConfig::default().mutation.gene_mutate
        );
        let improved = CgaConfig::from_toml("[dfs]\niterations = 8\n", None).unwrap();
        assert_eq!(improved.dfs.iterations, 8);
        assert!(improved.dfs.task_genes && improved.dfs.elite);
        assert_eq!(improved.stagnation, CgaConfig::improved().stagnation);
        assert_eq!(
            CgaConfig::from_toml("", None).unwrap(),
            CgaConfig::improved()
        );
        let named = "preset = \"paper\"\n";
        assert_eq!(
            CgaConfig::from_toml(named, None).unwrap(),
            CgaConfig::default()
        );
        let forced = CgaConfig::from_toml(named, Some(Preset::Improved)).unwrap();
        assert_eq!(forced, CgaConfig::improved());
        assert_ne!(CgaConfig::improved(), CgaConfig::default());
        assert!(CgaConfig::improved().check().is_ok());
        assert_eq!("paper".parse::<Preset>(), Ok(Preset::Paper));
        assert!("fast".parse::<Preset>().is_err());
    }
}

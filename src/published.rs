//! What the daemon publishes, as domain types: the active gait with its provenance, and the status
//! report. The IPC layer converts these to and from its wire payloads.

use crate::activation::Activation;
use crate::gait::Gait;
use serde::{Deserialize, Serialize};

/// One gene of a chromosome as published: an activation and its repetitions.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct GeneRecord {
    pub activation: Activation,
    pub repetitions: u8,
}

/// Which chromosome representation produced a gait.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ChromosomeKind {
    /// Coordinators, inhibitors, start genes and iterative genes with repetitions.
    Fixed,
    /// A plain activation list (every repetition 1, no coordinators or inhibitors).
    Variable,
}

/// The chromosome a gait came from, representation-neutral, for publication and checkpoints.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ChromosomeRecord {
    pub kind: ChromosomeKind,
    /// Six legs: 12-bit pair coordinators; eight legs: 32-bit coordinators.
    pub coordinators: u32,
    /// Six legs: 15-bit pair inhibitors; eight legs: 8-bit neighbour inhibitors.
    pub inhibitors: u32,
    pub start: Vec<GeneRecord>,
    pub iterative: Vec<GeneRecord>,
}

/// The gait the robot is walking, with where it came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PublishedGait {
    /// Version of the model (capabilities) the fitness was computed on; starts at 1.
    pub model_version: u64,
    /// CGA generation whose best individual this is.
    pub generation: u64,
    /// Fitness on that model (average forward movement per move, u).
    pub fitness: f64,
    pub gait: Gait,
    pub chromosome: ChromosomeRecord,
    /// When it was published, nanoseconds since the Unix epoch (supplied by the daemon's clock).
    pub published_unix_ns: u64,
    /// Whether the CGA found it or it is the certified solver's witness (issue 9). A checkpoint of
    /// an earlier gaitd, which has no such field, reads as `cga`.
    #[serde(default)]
    pub source: GaitSource,
}

/// Where a published gait came from.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GaitSource {
    /// The CGA's best individual.
    #[default]
    Cga,
    /// The witness of the certified 100-move optimum (`model::optimum`), or the CGA's individual
    /// made from it that still plays it.
    Solver,
}

/// What the solver knows of the current model's optimum.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OptimumState {
    /// The solver is off (`[solver] enabled = false`): nothing is known.
    #[default]
    Off,
    /// The solver is working on the current model version.
    Solving,
    /// The figures are the exact optima.
    Exact,
    /// The model is too large for the exact method: the figures are upper bounds.
    Bound,
}

/// How far the active gait is from the best possible one on the current model.
#[derive(Copy, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OptimumStatus {
    pub state: OptimumState,
    /// The model version the figures belong to (0 while none is known).
    pub model_version: u64,
    /// The certified 100-move optimum (the CGA's fitness), or an upper bound on it; 0 while
    /// unknown.
    pub horizon_fitness: f64,
    /// The long-run optimum (best cyclic gait, start transient excluded), or an upper bound; 0
    /// while unknown.
    pub long_run_fitness: f64,
    /// `horizon_fitness` minus the active gait's fitness on the current model; 0 while unknown.
    pub gap: f64,
    /// The active gait scores the exact 100-move optimum: nothing is left to learn.
    pub certified_optimal: bool,
    /// The learner runs at `learner.idle_cpu_share` because the gait is certified optimal.
    pub learner_idle: bool,
    /// How long the solver took for this model version, ms (0 while unknown).
    pub solve_ms: u64,
}

/// State of the robot output.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DriverState {
    /// Not yet opened.
    #[default]
    Starting,
    /// Open and accepting writes.
    Connected,
    /// The device is missing or failed; retrying with backoff.
    Reconnecting,
    /// Stopped after relax-all.
    Stopped,
}

/// Counters of the streaming thread.
#[derive(Copy, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StreamerStats {
    pub ticks_sent: u64,
    pub late_ticks: u64,
    pub missed_ticks: u64,
    pub lateness_p50_us: u32,
    pub lateness_p99_us: u32,
    pub lateness_max_us: u32,
    pub write_errors: u64,
    pub guard_trips: u64,
    pub gait_switches: u64,
    pub driver_state: DriverState,
}

/// The daemon's status report (about 1 Hz and on change).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DaemonStatus {
    pub generation: u64,
    pub generations_per_second: f64,
    pub best_fitness: f64,
    pub mean_fitness: f64,
    pub model_version: u64,
    /// Generation and fitness of the gait being streamed (0, 0 before the first).
    pub active_gait_generation: u64,
    pub active_gait_fitness: f64,
    pub active_gait_model_version: u64,
    pub streamer: StreamerStats,
    pub uptime_ms: u64,
    /// Name of the configured driver (`sim`, `serial`, ...).
    pub driver: String,
    pub storage: StorageStatus,
    /// Where the active gait came from.
    pub active_gait_source: GaitSource,
    pub optimum: OptimumStatus,
}

/// Whether the daemon can make its state durable (docs/state.md).
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StorageStatus {
    /// The last durable write (journal record or checkpoint) failed; capability updates are
    /// rejected (code 7) until one succeeds again.
    pub failing: bool,
    /// Durable writes that failed since the daemon started.
    pub failures: u64,
    /// When the last checkpoint was written (Unix ns); 0 before the first.
    pub last_checkpoint_unix_ns: u64,
}

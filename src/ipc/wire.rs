//! The iceoryx2 payloads, byte for byte as docs/ipc.md lists them: `#[repr(C)]` structs of
//! integers, floats and fixed arrays with length fields (no pointers, so C, Python ctypes and other
//! languages can mirror them), explicit reserved fields instead of implicit padding, and stable
//! type names. Conversions to and from the domain types check every length, body plan and word.
//!
//! Reserved fields are written as 0 and ignored when read, so they can gain a meaning later
//! without breaking old readers; a change of layout changes the type name's version suffix.

use super::command::{CapabilityCommand, CapabilityReply, Rejection, RejectionCode};
use crate::activation::{Activation, ActivationError};
use crate::body::{BodyPlan, MAX_LEGS};
use crate::capabilities::{
    Capabilities, CapabilityError, Field, LegCapabilities, LegPatch, LegPatches, LegSelector,
};
use crate::gait::{Gait, GaitError, MAX_SECTION_LEN};
use crate::published::{
    ChromosomeKind, ChromosomeRecord, DaemonStatus, DriverState, GaitSource, GeneRecord,
    OptimumState, OptimumStatus, PublishedGait, StorageStatus, StreamerStats,
};
use core::mem::{align_of, offset_of, size_of};
use iceoryx2::prelude::ZeroCopySend;
use std::fmt;

/// Genes per chromosome section the payload carries: a variable-length chromosome has one gene
/// per activation, so a section can hold as many genes as a gait section holds activations.
pub const MAX_GENES: usize = MAX_SECTION_LEN;
/// Bytes reserved for the driver name in [`StatusSample`].
pub const DRIVER_NAME_CAPACITY: usize = 64;
/// Bytes reserved for the rejection message in [`CapabilityResponse`].
pub const MESSAGE_CAPACITY: usize = 256;

/// `GaitSample::chromosome_kind` values.
pub const CHROMOSOME_FIXED: u8 = 0;
pub const CHROMOSOME_VARIABLE: u8 = 1;

/// `StatusSample::driver_state` values.
pub const DRIVER_STARTING: u8 = 0;
pub const DRIVER_CONNECTED: u8 = 1;
pub const DRIVER_RECONNECTING: u8 = 2;
pub const DRIVER_STOPPED: u8 = 3;

/// The one mapping of a driver state to its byte: the status sample's `driver_state`, and the
/// streamer's atomic copy of its driver's state.
pub const fn driver_state_byte(state: DriverState) -> u8 {
    match state {
        DriverState::Starting => DRIVER_STARTING,
        DriverState::Connected => DRIVER_CONNECTED,
        DriverState::Reconnecting => DRIVER_RECONNECTING,
        DriverState::Stopped => DRIVER_STOPPED,
    }
}

/// The driver state of a byte, if it names one.
pub const fn driver_state_from_byte(byte: u8) -> Option<DriverState> {
    match byte {
        DRIVER_STARTING => Some(DriverState::Starting),
        DRIVER_CONNECTED => Some(DriverState::Connected),
        DRIVER_RECONNECTING => Some(DriverState::Reconnecting),
        DRIVER_STOPPED => Some(DriverState::Stopped),
        _ => None,
    }
}

/// `CapabilityRequest::op` values.
pub const OP_READ: u8 = 0;
pub const OP_UPDATE_LEG: u8 = 1;
pub const OP_UPDATE_ALL_LEGS: u8 = 2;
/// One patch per leg (`leg_field_masks`, `leg_values`), applied and validated at once.
pub const OP_UPDATE_LEGS: u8 = 3;

/// Fields a request or response carries per leg: `Field::ALL`, the paper's five and `lift_time`.
pub const FIELDS: usize = Field::ALL.len();

/// Every bit of `CapabilityRequest::field_mask`; bit `i` is `Field::ALL[i]`.
pub const ALL_FIELD_BITS: u8 = (1 << FIELDS) - 1;

/// `GaitSample::source` and `StatusSample::active_gait_source` values.
pub const SOURCE_CGA: u8 = 0;
pub const SOURCE_SOLVER: u8 = 1;

/// `StatusSample::optimum_state` values.
pub const OPTIMUM_OFF: u8 = 0;
pub const OPTIMUM_SOLVING: u8 = 1;
pub const OPTIMUM_EXACT: u8 = 2;
pub const OPTIMUM_BOUND: u8 = 3;

const fn source_byte(source: GaitSource) -> u8 {
    match source {
        GaitSource::Cga => SOURCE_CGA,
        GaitSource::Solver => SOURCE_SOLVER,
    }
}

fn source_from_byte(byte: u8) -> Result<GaitSource, WireError> {
    match byte {
        SOURCE_CGA => Ok(GaitSource::Cga),
        SOURCE_SOLVER => Ok(GaitSource::Solver),
        other => Err(WireError::GaitSource(other)),
    }
}

/// `StatusSample::storage_state` values.
pub const STORAGE_OK: u8 = 0;
pub const STORAGE_FAILING: u8 = 1;

/// `CapabilityResponse::accepted` values.
pub const RESPONSE_ACCEPTED: u8 = 1;
pub const RESPONSE_REJECTED: u8 = 0;

/// The bit of `field` in `CapabilityRequest::field_mask`, and its index in `values`.
pub const fn field_index(field: Field) -> usize {
    match field {
        Field::MaxUp => 0,
        Field::MaxDown => 1,
        Field::MaxBack => 2,
        Field::VerticalRate => 3,
        Field::HorizontalRate => 4,
        Field::LiftTime => 5,
    }
}

/// A payload that does not convert: what was wrong and with what value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    #[error("{what} is {len}, the payload holds at most {max}")]
    TooLong {
        what: &'static str,
        len: usize,
        max: usize,
    },
    #[error("legs is {0}, expected 6 or 8")]
    BodyPlan(u8),
    #[error(
        "chromosome kind is {0}, expected {CHROMOSOME_FIXED} (fixed) or {CHROMOSOME_VARIABLE} (variable)"
    )]
    ChromosomeKind(u8),
    #[error("{section} gene {index}: {source}")]
    GeneWord {
        section: &'static str,
        index: usize,
        #[source]
        source: ActivationError,
    },
    #[error("gait: {0}")]
    Gait(#[from] GaitError),
    #[error("driver state is {0}, expected 0 to 3")]
    DriverState(u8),
    #[error("{what} is not valid UTF-8")]
    NotUtf8 { what: &'static str },
    #[error("accepted is {0}, expected 0 or 1")]
    AcceptedFlag(u8),
    #[error("rejection code is {0}, expected 1 to 8")]
    RejectionCode(u8),
    #[error("capabilities in the response: {0}")]
    Capabilities(CapabilityError),
    #[error("leg {0} does not fit the request's 32-bit leg field")]
    LegNumber(usize),
    #[error("storage state is {0}, expected 0 (ok) or 1 (failing)")]
    StorageState(u8),
    #[error("changed is {0}, expected 0 or 1")]
    ChangedFlag(u8),
    #[error("gait source is {0}, expected 0 (cga) or 1 (solver)")]
    GaitSource(u8),
    #[error("optimum state is {0}, expected 0 (off), 1 (solving), 2 (exact) or 3 (bound)")]
    OptimumState(u8),
    #[error("{what} is {value}, expected 0 or 1")]
    Flag { what: &'static str, value: u8 },
}

/// A capability request that cannot be turned into a command; answered with its rejection code.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RequestError {
    #[error(
        "operation {0} is unknown: {OP_READ} reads, {OP_UPDATE_LEG} updates one leg, {OP_UPDATE_ALL_LEGS} updates all legs, {OP_UPDATE_LEGS} updates each leg with its own fields"
    )]
    UnknownOperation(u8),
    #[error("field mask {0:#04x} sets bits beyond the six fields (mask {ALL_FIELD_BITS:#04x})")]
    UnknownFieldBits(u8),
    #[error("update names no field (field mask 0)")]
    NoFields,
    #[error(
        "leg {leg}'s field mask {mask:#04x} sets bits beyond the six fields (mask {ALL_FIELD_BITS:#04x})"
    )]
    UnknownLegFieldBits { leg: usize, mask: u8 },
    #[error("request is for legs {0}: an update must name the robot's body plan, 6 or 8")]
    BodyPlan(u8),
}

impl RequestError {
    pub fn code(&self) -> RejectionCode {
        match self {
            RequestError::BodyPlan(_) => RejectionCode::WrongBodyPlan,
            _ => RejectionCode::MalformedRequest,
        }
    }
}

impl From<&RequestError> for Rejection {
    fn from(error: &RequestError) -> Self {
        Rejection::new(error.code(), error.to_string())
    }
}

fn plan_from_wire(legs: u8) -> Result<BodyPlan, WireError> {
    BodyPlan::from_legs(legs as u64).map_err(|_| WireError::BodyPlan(legs))
}

fn wire_len(what: &'static str, len: usize, max: usize) -> Result<u32, WireError> {
    if len > max {
        return Err(WireError::TooLong { what, len, max });
    }
    Ok(len as u32)
}

fn used(what: &'static str, len: u32, max: usize) -> Result<usize, WireError> {
    let len = len as usize;
    if len > max {
        return Err(WireError::TooLong { what, len, max });
    }
    Ok(len)
}

/// One gene of a chromosome: an activation word held for `repetitions` moves.
#[derive(Copy, Clone, Debug, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("gaitd.Gene.v1")]
pub struct GeneWire {
    pub activation: u16,
    pub repetitions: u8,
    pub reserved: u8,
}

impl GeneWire {
    pub const EMPTY: GeneWire = GeneWire {
        activation: 0,
        repetitions: 0,
        reserved: 0,
    };
}

/// `<prefix>/gait`: the gait the robot walks, with its provenance. 49 216 bytes, alignment 8.
#[derive(Copy, Clone, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("gaitd.GaitSample.v1")]
pub struct GaitSample {
    /// Model (capabilities) version the fitness was computed on; starts at 1.
    pub model_version: u64,
    /// CGA generation that produced the gait.
    pub generation: u64,
    /// Fitness on that model: average forward movement per move (u).
    pub fitness: f64,
    /// Publication time, nanoseconds since the Unix epoch.
    pub published_unix_ns: u64,
    /// Body plan: 6 or 8.
    pub legs: u8,
    /// [`CHROMOSOME_FIXED`] or [`CHROMOSOME_VARIABLE`].
    pub chromosome_kind: u8,
    /// [`SOURCE_CGA`] or [`SOURCE_SOLVER`]: who found the gait. This byte was reserved (0)
    /// before, so v1 readers that ignore it are unaffected and 0 keeps its meaning.
    pub source: u8,
    pub reserved0: u8,
    /// Used entries of `start` and `iterative`.
    pub start_len: u32,
    pub iterative_len: u32,
    /// The chromosome's coordinator and inhibitor bits.
    pub coordinators: u32,
    pub inhibitors: u32,
    /// Used entries of `start_genes` and `iterative_genes`.
    pub start_gene_count: u32,
    pub iterative_gene_count: u32,
    pub reserved1: u32,
    /// Start section (played once), activation words: bit 2k lifts leg k, bit 2k+1 pulls it back.
    pub start: [u16; MAX_SECTION_LEN],
    /// Iterative section (repeated forever).
    pub iterative: [u16; MAX_SECTION_LEN],
    pub start_genes: [GeneWire; MAX_GENES],
    pub iterative_genes: [GeneWire; MAX_GENES],
}

impl GaitSample {
    /// All zero: a valid value of the type (not a valid gait: `legs` is 0).
    pub fn zeroed() -> Self {
        GaitSample {
            model_version: 0,
            generation: 0,
            fitness: 0.0,
            published_unix_ns: 0,
            legs: 0,
            chromosome_kind: 0,
            source: SOURCE_CGA,
            reserved0: 0,
            start_len: 0,
            iterative_len: 0,
            coordinators: 0,
            inhibitors: 0,
            start_gene_count: 0,
            iterative_gene_count: 0,
            reserved1: 0,
            start: [0; MAX_SECTION_LEN],
            iterative: [0; MAX_SECTION_LEN],
            start_genes: [GeneWire::EMPTY; MAX_GENES],
            iterative_genes: [GeneWire::EMPTY; MAX_GENES],
        }
    }

    /// Fills `self` from the domain value (in place, so a sample in shared memory can be
    /// written without a 48 KiB temporary). On error `self` is left partly written.
    pub fn fill_from(&mut self, published: &PublishedGait) -> Result<(), WireError> {
        let gait = &published.gait;
        let plan = gait.plan();
        let chromosome = &published.chromosome;
        let start_len = wire_len("start section length", gait.start().len(), MAX_SECTION_LEN)?;
        let iterative_len = wire_len(
            "iterative section length",
            gait.iterative().len(),
            MAX_SECTION_LEN,
        )?;
        let start_genes = wire_len("start gene count", chromosome.start.len(), MAX_GENES)?;
        let iterative_genes = wire_len(
            "iterative gene count",
            chromosome.iterative.len(),
            MAX_GENES,
        )?;
        for (section, genes) in [
            ("start", &chromosome.start),
            ("iterative", &chromosome.iterative),
        ] {
            check_genes(plan, section, genes)?;
        }
        self.model_version = published.model_version;
        self.generation = published.generation;
        self.fitness = published.fitness;
        self.published_unix_ns = published.published_unix_ns;
        self.legs = plan.legs() as u8;
        self.chromosome_kind = match chromosome.kind {
            ChromosomeKind::Fixed => CHROMOSOME_FIXED,
            ChromosomeKind::Variable => CHROMOSOME_VARIABLE,
        };
        self.source = source_byte(published.source);
        self.reserved0 = 0;
        self.start_len = start_len;
        self.iterative_len = iterative_len;
        self.coordinators = chromosome.coordinators;
        self.inhibitors = chromosome.inhibitors;
        self.start_gene_count = start_genes;
        self.iterative_gene_count = iterative_genes;
        self.reserved1 = 0;
        write_words(&mut self.start, gait.start());
        write_words(&mut self.iterative, gait.iterative());
        write_genes(&mut self.start_genes, &chromosome.start);
        write_genes(&mut self.iterative_genes, &chromosome.iterative);
        Ok(())
    }

    pub fn start_words(&self) -> &[u16] {
        &self.start[..(self.start_len as usize).min(MAX_SECTION_LEN)]
    }

    pub fn iterative_words(&self) -> &[u16] {
        &self.iterative[..(self.iterative_len as usize).min(MAX_SECTION_LEN)]
    }
}

fn check_genes(
    plan: BodyPlan,
    section: &'static str,
    genes: &[GeneRecord],
) -> Result<(), WireError> {
    for (index, gene) in genes.iter().enumerate() {
        Activation::from_word(plan, gene.activation.0 as u32).map_err(|source| {
            WireError::GeneWord {
                section,
                index,
                source,
            }
        })?;
    }
    Ok(())
}

/// Writes the used entries and zeroes the rest, so no stale words of an earlier gait remain.
fn write_words(slots: &mut [u16; MAX_SECTION_LEN], words: &[Activation]) {
    slots.fill(0);
    for (slot, word) in slots.iter_mut().zip(words) {
        *slot = word.0;
    }
}

fn write_genes(slots: &mut [GeneWire; MAX_GENES], genes: &[GeneRecord]) {
    slots.fill(GeneWire::EMPTY);
    for (slot, gene) in slots.iter_mut().zip(genes) {
        *slot = GeneWire {
            activation: gene.activation.0,
            repetitions: gene.repetitions,
            reserved: 0,
        };
    }
}

fn read_genes(
    plan: BodyPlan,
    section: &'static str,
    slots: &[GeneWire],
) -> Result<Vec<GeneRecord>, WireError> {
    slots
        .iter()
        .enumerate()
        .map(|(index, gene)| {
            let activation =
                Activation::from_word(plan, gene.activation as u32).map_err(|source| {
                    WireError::GeneWord {
                        section,
                        index,
                        source,
                    }
                })?;
            Ok(GeneRecord {
                activation,
                repetitions: gene.repetitions,
            })
        })
        .collect()
}

impl fmt::Debug for GaitSample {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let start_genes = (self.start_gene_count as usize).min(MAX_GENES);
        let iterative_genes = (self.iterative_gene_count as usize).min(MAX_GENES);
        f.debug_struct("GaitSample")
            .field("model_version", &self.model_version)
            .field("generation", &self.generation)
            .field("fitness", &self.fitness)
            .field("published_unix_ns", &self.published_unix_ns)
            .field("legs", &self.legs)
            .field("chromosome_kind", &self.chromosome_kind)
            .field("coordinators", &self.coordinators)
            .field("inhibitors", &self.inhibitors)
            .field("start", &self.start_words())
            .field("iterative", &self.iterative_words())
            .field("start_genes", &&self.start_genes[..start_genes])
            .field("iterative_genes", &&self.iterative_genes[..iterative_genes])
            .finish()
    }
}

impl TryFrom<&PublishedGait> for GaitSample {
    type Error = WireError;
    fn try_from(published: &PublishedGait) -> Result<Self, WireError> {
        let mut sample = GaitSample::zeroed();
        sample.fill_from(published)?;
        Ok(sample)
    }
}

impl TryFrom<&GaitSample> for PublishedGait {
    type Error = WireError;
    fn try_from(sample: &GaitSample) -> Result<Self, WireError> {
        let plan = plan_from_wire(sample.legs)?;
        let kind = match sample.chromosome_kind {
            CHROMOSOME_FIXED => ChromosomeKind::Fixed,
            CHROMOSOME_VARIABLE => ChromosomeKind::Variable,
            other => return Err(WireError::ChromosomeKind(other)),
        };
        let start_len = used("start section length", sample.start_len, MAX_SECTION_LEN)?;
        let iterative_len = used(
            "iterative section length",
            sample.iterative_len,
            MAX_SECTION_LEN,
        )?;
        let start_genes = used("start gene count", sample.start_gene_count, MAX_GENES)?;
        let iterative_genes = used(
            "iterative gene count",
            sample.iterative_gene_count,
            MAX_GENES,
        )?;
        let words = |slots: &[u16]| slots.iter().map(|&w| Activation(w)).collect::<Vec<_>>();
        // Gait::new checks every word against the body plan.
        let gait = Gait::new(
            plan,
            words(&sample.start[..start_len]),
            words(&sample.iterative[..iterative_len]),
        )?;
        Ok(PublishedGait {
            model_version: sample.model_version,
            generation: sample.generation,
            fitness: sample.fitness,
            gait,
            chromosome: ChromosomeRecord {
                kind,
                coordinators: sample.coordinators,
                inhibitors: sample.inhibitors,
                start: read_genes(plan, "start", &sample.start_genes[..start_genes])?,
                iterative: read_genes(
                    plan,
                    "iterative",
                    &sample.iterative_genes[..iterative_genes],
                )?,
            },
            published_unix_ns: sample.published_unix_ns,
            source: source_from_byte(sample.source)?,
        })
    }
}

/// `<prefix>/status`: the daemon's status report. 264 bytes, alignment 8. v3 appends the
/// optimum fields (issue 9) to v2's 216 bytes, which keep their offsets.
#[derive(Copy, Clone, Debug, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("gaitd.StatusSample.v3")]
pub struct StatusSample {
    pub generation: u64,
    pub generations_per_second: f64,
    pub best_fitness: f64,
    pub mean_fitness: f64,
    pub model_version: u64,
    pub active_gait_generation: u64,
    pub active_gait_fitness: f64,
    pub active_gait_model_version: u64,
    pub uptime_ms: u64,
    pub ticks_sent: u64,
    pub late_ticks: u64,
    pub missed_ticks: u64,
    pub write_errors: u64,
    pub guard_trips: u64,
    pub gait_switches: u64,
    pub lateness_p50_us: u32,
    pub lateness_p99_us: u32,
    pub lateness_max_us: u32,
    /// [`DRIVER_STARTING`], [`DRIVER_CONNECTED`], [`DRIVER_RECONNECTING`] or [`DRIVER_STOPPED`].
    pub driver_state: u8,
    /// Used bytes of `driver_name` (UTF-8).
    pub driver_name_len: u8,
    /// [`STORAGE_OK`], or [`STORAGE_FAILING`] while the last durable write (journal record or
    /// checkpoint) failed; updates are then rejected with code 7.
    pub storage_state: u8,
    pub reserved0: u8,
    pub driver_name: [u8; DRIVER_NAME_CAPACITY],
    /// Durable writes that failed since the daemon started.
    pub storage_failures: u64,
    /// When the last checkpoint was written, nanoseconds since the Unix epoch; 0 = none yet.
    pub last_checkpoint_unix_ns: u64,
    /// The certified 100-move optimum of model `optimum_model_version`, or an upper bound on it
    /// ([`OPTIMUM_BOUND`]); 0 while unknown.
    pub optimum_fitness: f64,
    /// The long-run optimum (or its upper bound); 0 while unknown.
    pub long_run_optimum_fitness: f64,
    /// `optimum_fitness` minus `active_gait_fitness`; 0 while unknown.
    pub optimum_gap: f64,
    /// The model version the optimum fields are of; 0 while none is known.
    pub optimum_model_version: u64,
    /// How long the solver took for that version, ms.
    pub solve_ms: u64,
    /// [`OPTIMUM_OFF`], [`OPTIMUM_SOLVING`], [`OPTIMUM_EXACT`] or [`OPTIMUM_BOUND`].
    pub optimum_state: u8,
    /// 1: the active gait scores the exact 100-move optimum of the current model.
    pub certified_optimal: u8,
    /// 1: the learner runs at its idle CPU share.
    pub learner_idle: u8,
    /// [`SOURCE_CGA`] or [`SOURCE_SOLVER`]: where the active gait came from.
    pub active_gait_source: u8,
    pub reserved1: u32,
}

fn optimum_state_byte(state: OptimumState) -> u8 {
    match state {
        OptimumState::Off => OPTIMUM_OFF,
        OptimumState::Solving => OPTIMUM_SOLVING,
        OptimumState::Exact => OPTIMUM_EXACT,
        OptimumState::Bound => OPTIMUM_BOUND,
    }
}

fn flag(byte: u8, what: &'static str) -> Result<bool, WireError> {
    match byte {
        0 => Ok(false),
        1 => Ok(true),
        value => Err(WireError::Flag { what, value }),
    }
}

impl TryFrom<&DaemonStatus> for StatusSample {
    type Error = WireError;
    fn try_from(status: &DaemonStatus) -> Result<Self, WireError> {
        let name = status.driver.as_bytes();
        let name_len = wire_len("driver name length", name.len(), DRIVER_NAME_CAPACITY)?;
        let mut driver_name = [0u8; DRIVER_NAME_CAPACITY];
        driver_name[..name.len()].copy_from_slice(name);
        let streamer = &status.streamer;
        Ok(StatusSample {
            generation: status.generation,
            generations_per_second: status.generations_per_second,
            best_fitness: status.best_fitness,
            mean_fitness: status.mean_fitness,
            model_version: status.model_version,
            active_gait_generation: status.active_gait_generation,
            active_gait_fitness: status.active_gait_fitness,
            active_gait_model_version: status.active_gait_model_version,
            uptime_ms: status.uptime_ms,
            ticks_sent: streamer.ticks_sent,
            late_ticks: streamer.late_ticks,
            missed_ticks: streamer.missed_ticks,
            write_errors: streamer.write_errors,
            guard_trips: streamer.guard_trips,
            gait_switches: streamer.gait_switches,
            lateness_p50_us: streamer.lateness_p50_us,
            lateness_p99_us: streamer.lateness_p99_us,
            lateness_max_us: streamer.lateness_max_us,
            driver_state: driver_state_byte(streamer.driver_state),
            driver_name_len: name_len as u8,
            storage_state: if status.storage.failing {
                STORAGE_FAILING
            } else {
                STORAGE_OK
            },
            reserved0: 0,
            driver_name,
            storage_failures: status.storage.failures,
            last_checkpoint_unix_ns: status.storage.last_checkpoint_unix_ns,
            optimum_fitness: status.optimum.horizon_fitness,
            long_run_optimum_fitness: status.optimum.long_run_fitness,
            optimum_gap: status.optimum.gap,
            optimum_model_version: status.optimum.model_version,
            solve_ms: status.optimum.solve_ms,
            optimum_state: optimum_state_byte(status.optimum.state),
            certified_optimal: status.optimum.certified_optimal as u8,
            learner_idle: status.optimum.learner_idle as u8,
            active_gait_source: source_byte(status.active_gait_source),
            reserved1: 0,
        })
    }
}

impl TryFrom<&StatusSample> for DaemonStatus {
    type Error = WireError;
    fn try_from(sample: &StatusSample) -> Result<Self, WireError> {
        let driver_state = driver_state_from_byte(sample.driver_state)
            .ok_or(WireError::DriverState(sample.driver_state))?;
        let name_len = used(
            "driver name length",
            sample.driver_name_len as u32,
            DRIVER_NAME_CAPACITY,
        )?;
        let driver = std::str::from_utf8(&sample.driver_name[..name_len])
            .map_err(|_| WireError::NotUtf8 {
                what: "driver name",
            })?
            .to_string();
        Ok(DaemonStatus {
            generation: sample.generation,
            generations_per_second: sample.generations_per_second,
            best_fitness: sample.best_fitness,
            mean_fitness: sample.mean_fitness,
            model_version: sample.model_version,
            active_gait_generation: sample.active_gait_generation,
            active_gait_fitness: sample.active_gait_fitness,
            active_gait_model_version: sample.active_gait_model_version,
            streamer: StreamerStats {
                ticks_sent: sample.ticks_sent,
                late_ticks: sample.late_ticks,
                missed_ticks: sample.missed_ticks,
                lateness_p50_us: sample.lateness_p50_us,
                lateness_p99_us: sample.lateness_p99_us,
                lateness_max_us: sample.lateness_max_us,
                write_errors: sample.write_errors,
                guard_trips: sample.guard_trips,
                gait_switches: sample.gait_switches,
                driver_state,
            },
            uptime_ms: sample.uptime_ms,
            driver,
            storage: StorageStatus {
                failing: match sample.storage_state {
                    STORAGE_OK => false,
                    STORAGE_FAILING => true,
                    other => return Err(WireError::StorageState(other)),
                },
                failures: sample.storage_failures,
                last_checkpoint_unix_ns: sample.last_checkpoint_unix_ns,
            },
            active_gait_source: source_from_byte(sample.active_gait_source)?,
            optimum: OptimumStatus {
                state: match sample.optimum_state {
                    OPTIMUM_OFF => OptimumState::Off,
                    OPTIMUM_SOLVING => OptimumState::Solving,
                    OPTIMUM_EXACT => OptimumState::Exact,
                    OPTIMUM_BOUND => OptimumState::Bound,
                    other => return Err(WireError::OptimumState(other)),
                },
                model_version: sample.optimum_model_version,
                horizon_fitness: sample.optimum_fitness,
                long_run_fitness: sample.long_run_optimum_fitness,
                gap: sample.optimum_gap,
                certified_optimal: flag(sample.certified_optimal, "certified_optimal")?,
                learner_idle: flag(sample.learner_idle, "learner_idle")?,
                solve_ms: sample.solve_ms,
            },
        })
    }
}

/// `<prefix>/capabilities` request. 448 bytes, alignment 8.
#[derive(Copy, Clone, Debug, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("gaitd.CapabilityRequest.v3")]
pub struct CapabilityRequest {
    /// [`OP_READ`], [`OP_UPDATE_LEG`], [`OP_UPDATE_ALL_LEGS`] or [`OP_UPDATE_LEGS`].
    pub op: u8,
    /// Body plan the client believes the daemon has: 6 or 8; 0 (read only) = any.
    pub legs: u8,
    /// Fields to set: bit `i` = `values[i]` (max_up, max_down, max_back, vertical_rate,
    /// horizontal_rate, lift_time). Ignored by a read.
    pub field_mask: u8,
    pub reserved0: u8,
    /// Leg to update with [`OP_UPDATE_LEG`]; ignored otherwise.
    pub leg: u32,
    /// Values of the fields in the mask (model units); unmasked entries are ignored (send 0).
    pub values: [f64; FIELDS],
    /// [`OP_UPDATE_LEGS`]: leg `l`'s fields to set, as `field_mask`; 0 leaves the leg alone.
    /// Ignored by the other operations.
    pub leg_field_masks: [u8; MAX_LEGS],
    /// [`OP_UPDATE_LEGS`]: leg `l`'s values, as `values`.
    pub leg_values: [[f64; FIELDS]; MAX_LEGS],
}

fn encode_patch(patch: &LegPatch) -> (u8, [f64; FIELDS]) {
    let mut mask = 0;
    let mut values = [0.0; FIELDS];
    for (index, field) in Field::ALL.into_iter().enumerate() {
        if let Some(value) = patch.get(field) {
            mask |= 1 << index;
            values[index] = value;
        }
    }
    (mask, values)
}

fn decode_patch(mask: u8, values: &[f64; FIELDS]) -> LegPatch {
    let mut patch = LegPatch::default();
    for (index, field) in Field::ALL.into_iter().enumerate() {
        if mask & (1 << index) != 0 {
            patch.set(field, values[index]);
        }
    }
    patch
}

impl CapabilityRequest {
    /// A read; with `Some(plan)` the daemon refuses it (code 3) if its plan differs.
    pub fn read(plan: Option<BodyPlan>) -> Self {
        CapabilityRequest {
            op: OP_READ,
            legs: plan.map_or(0, |p| p.legs() as u8),
            field_mask: 0,
            reserved0: 0,
            leg: 0,
            values: [0.0; FIELDS],
            leg_field_masks: [0; MAX_LEGS],
            leg_values: [[0.0; FIELDS]; MAX_LEGS],
        }
    }

    /// The body plan the client named, if any (`legs` 0 names none).
    pub fn expected_plan(&self) -> Result<Option<BodyPlan>, RequestError> {
        match self.legs {
            0 => Ok(None),
            legs => BodyPlan::from_legs(legs as u64)
                .map(Some)
                .map_err(|_| RequestError::BodyPlan(legs)),
        }
    }
}

impl TryFrom<&CapabilityCommand> for CapabilityRequest {
    type Error = WireError;
    fn try_from(command: &CapabilityCommand) -> Result<Self, WireError> {
        match command {
            CapabilityCommand::Read => Ok(CapabilityRequest::read(None)),
            CapabilityCommand::Update {
                plan,
                selector,
                patch,
            } => {
                let (op, leg) = match *selector {
                    LegSelector::One(leg) => (
                        OP_UPDATE_LEG,
                        u32::try_from(leg).map_err(|_| WireError::LegNumber(leg))?,
                    ),
                    LegSelector::All => (OP_UPDATE_ALL_LEGS, 0),
                };
                let (field_mask, values) = encode_patch(patch);
                Ok(CapabilityRequest {
                    op,
                    legs: plan.legs() as u8,
                    field_mask,
                    leg,
                    values,
                    ..CapabilityRequest::read(None)
                })
            }
            CapabilityCommand::UpdateLegs { plan, patches } => {
                let mut request = CapabilityRequest {
                    op: OP_UPDATE_LEGS,
                    legs: plan.legs() as u8,
                    ..CapabilityRequest::read(None)
                };
                for (leg, patch) in patches.0.iter().enumerate() {
                    let (mask, values) = encode_patch(patch);
                    request.leg_field_masks[leg] = mask;
                    request.leg_values[leg] = values;
                }
                Ok(request)
            }
        }
    }
}

impl TryFrom<&CapabilityRequest> for CapabilityCommand {
    type Error = RequestError;
    fn try_from(request: &CapabilityRequest) -> Result<Self, RequestError> {
        let selector = match request.op {
            OP_READ => {
                request.expected_plan()?;
                return Ok(CapabilityCommand::Read);
            }
            OP_UPDATE_LEG => LegSelector::One(request.leg as usize),
            OP_UPDATE_ALL_LEGS => LegSelector::All,
            OP_UPDATE_LEGS => {
                let plan = request
                    .expected_plan()?
                    .ok_or(RequestError::BodyPlan(request.legs))?;
                let mut patches = LegPatches::default();
                for (leg, &mask) in request.leg_field_masks.iter().enumerate() {
                    if mask & !ALL_FIELD_BITS != 0 {
                        return Err(RequestError::UnknownLegFieldBits { leg, mask });
                    }
                    patches.0[leg] = decode_patch(mask, &request.leg_values[leg]);
                }
                if patches.is_empty() {
                    return Err(RequestError::NoFields);
                }
                return Ok(CapabilityCommand::UpdateLegs { plan, patches });
            }
            other => return Err(RequestError::UnknownOperation(other)),
        };
        let plan = request
            .expected_plan()?
            .ok_or(RequestError::BodyPlan(request.legs))?;
        if request.field_mask & !ALL_FIELD_BITS != 0 {
            return Err(RequestError::UnknownFieldBits(request.field_mask));
        }
        if request.field_mask == 0 {
            return Err(RequestError::NoFields);
        }
        let patch = decode_patch(request.field_mask, &request.values);
        Ok(CapabilityCommand::Update {
            plan,
            selector,
            patch,
        })
    }
}

/// One leg's capabilities in a response, fields in `Field::ALL` order. 48 bytes, alignment 8.
#[derive(Copy, Clone, Debug, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("gaitd.LegCapabilities.v2")]
pub struct LegCapabilitiesWire {
    pub max_up: f64,
    pub max_down: f64,
    pub max_back: f64,
    pub vertical_rate: f64,
    pub horizontal_rate: f64,
    /// Thousandths are what the model uses (docs/model.md section 13), in moves.
    pub lift_time: f64,
}

impl LegCapabilitiesWire {
    pub const ZERO: LegCapabilitiesWire = LegCapabilitiesWire {
        max_up: 0.0,
        max_down: 0.0,
        max_back: 0.0,
        vertical_rate: 0.0,
        horizontal_rate: 0.0,
        lift_time: 0.0,
    };
}

impl From<&LegCapabilities> for LegCapabilitiesWire {
    fn from(caps: &LegCapabilities) -> Self {
        LegCapabilitiesWire {
            max_up: caps.max_up,
            max_down: caps.max_down,
            max_back: caps.max_back,
            vertical_rate: caps.vertical_rate,
            horizontal_rate: caps.horizontal_rate,
            lift_time: caps.lift_time,
        }
    }
}

impl From<&LegCapabilitiesWire> for LegCapabilities {
    fn from(wire: &LegCapabilitiesWire) -> Self {
        LegCapabilities {
            max_up: wire.max_up,
            max_down: wire.max_down,
            max_back: wire.max_back,
            vertical_rate: wire.vertical_rate,
            horizontal_rate: wire.horizontal_rate,
            lift_time: wire.lift_time,
        }
    }
}

/// `<prefix>/capabilities` response. 656 bytes, alignment 8.
#[derive(Copy, Clone, Debug, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("gaitd.CapabilityResponse.v3")]
pub struct CapabilityResponse {
    /// After the request: the new version if an update was accepted, else the current one.
    pub model_version: u64,
    /// [`RESPONSE_ACCEPTED`] or [`RESPONSE_REJECTED`].
    pub accepted: u8,
    /// 0 when accepted, else a [`RejectionCode`] (1 to 8).
    pub code: u8,
    /// The daemon's body plan: 6 or 8; `legs` entries of `capabilities` are used.
    pub legs: u8,
    /// 1 when this request made the new model version `model_version` (it is then on stable
    /// storage); 0 for a read, a rejection, or an update equal to the current capabilities.
    pub changed: u8,
    /// Used bytes of `message` (UTF-8); 0 when accepted.
    pub message_len: u16,
    pub reserved1: [u8; 2],
    /// Why the request was rejected, naming the leg and field.
    pub message: [u8; MESSAGE_CAPACITY],
    /// The current capabilities of every leg (after an accepted update: the new ones).
    pub capabilities: [LegCapabilitiesWire; MAX_LEGS],
}

impl From<&CapabilityReply> for CapabilityResponse {
    /// Messages longer than [`MESSAGE_CAPACITY`] are cut at a character boundary.
    fn from(reply: &CapabilityReply) -> Self {
        let mut message = [0u8; MESSAGE_CAPACITY];
        let (accepted, code, message_len) = match &reply.outcome {
            Ok(()) => (RESPONSE_ACCEPTED, 0, 0),
            Err(rejection) => {
                let text = truncate_utf8(&rejection.message, MESSAGE_CAPACITY);
                message[..text.len()].copy_from_slice(text.as_bytes());
                (RESPONSE_REJECTED, rejection.code.value(), text.len() as u16)
            }
        };
        let mut capabilities = [LegCapabilitiesWire::ZERO; MAX_LEGS];
        for (slot, leg) in capabilities.iter_mut().zip(reply.capabilities.legs()) {
            *slot = leg.into();
        }
        CapabilityResponse {
            model_version: reply.model_version,
            accepted,
            code,
            legs: reply.capabilities.plan().legs() as u8,
            changed: u8::from(reply.changed),
            message_len,
            reserved1: [0; 2],
            message,
            capabilities,
        }
    }
}

impl TryFrom<&CapabilityResponse> for CapabilityReply {
    type Error = WireError;
    fn try_from(response: &CapabilityResponse) -> Result<Self, WireError> {
        let plan = plan_from_wire(response.legs)?;
        let legs = response.capabilities[..plan.legs()]
            .iter()
            .map(LegCapabilities::from)
            .collect();
        let capabilities = Capabilities::new(plan, legs).map_err(WireError::Capabilities)?;
        let outcome = match response.accepted {
            RESPONSE_ACCEPTED => Ok(()),
            RESPONSE_REJECTED => {
                let code = RejectionCode::from_value(response.code)
                    .ok_or(WireError::RejectionCode(response.code))?;
                let len = used(
                    "message length",
                    response.message_len as u32,
                    MESSAGE_CAPACITY,
                )?;
                let message = std::str::from_utf8(&response.message[..len])
                    .map_err(|_| WireError::NotUtf8 { what: "message" })?;
                Err(Rejection::new(code, message))
            }
            other => return Err(WireError::AcceptedFlag(other)),
        };
        let changed = match response.changed {
            0 => false,
            1 => true,
            other => return Err(WireError::ChangedFlag(other)),
        };
        Ok(CapabilityReply {
            outcome,
            model_version: response.model_version,
            capabilities,
            changed,
        })
    }
}

fn truncate_utf8(text: &str, max: usize) -> &str {
    if text.len() <= max {
        return text;
    }
    let mut end = max;
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    &text[..end]
}

// The layout docs/ipc.md documents; a change here must change the docs and the type names.
const _: () = {
    assert!(size_of::<GeneWire>() == 4 && align_of::<GeneWire>() == 2);
    assert!(offset_of!(GeneWire, repetitions) == 2);

    assert!(size_of::<GaitSample>() == 49_216 && align_of::<GaitSample>() == 8);
    assert!(offset_of!(GaitSample, fitness) == 16);
    assert!(offset_of!(GaitSample, published_unix_ns) == 24);
    assert!(offset_of!(GaitSample, legs) == 32);
    assert!(offset_of!(GaitSample, chromosome_kind) == 33);
    assert!(offset_of!(GaitSample, start_len) == 36);
    assert!(offset_of!(GaitSample, iterative_len) == 40);
    assert!(offset_of!(GaitSample, coordinators) == 44);
    assert!(offset_of!(GaitSample, inhibitors) == 48);
    assert!(offset_of!(GaitSample, start_gene_count) == 52);
    assert!(offset_of!(GaitSample, iterative_gene_count) == 56);
    assert!(offset_of!(GaitSample, start) == 64);
    assert!(offset_of!(GaitSample, iterative) == 8_256);
    assert!(offset_of!(GaitSample, start_genes) == 16_448);
    assert!(offset_of!(GaitSample, iterative_genes) == 32_832);

    assert!(offset_of!(GaitSample, source) == 34);
    assert!(size_of::<StatusSample>() == 264 && align_of::<StatusSample>() == 8);
    assert!(offset_of!(StatusSample, optimum_fitness) == 216);
    assert!(offset_of!(StatusSample, long_run_optimum_fitness) == 224);
    assert!(offset_of!(StatusSample, optimum_gap) == 232);
    assert!(offset_of!(StatusSample, optimum_model_version) == 240);
    assert!(offset_of!(StatusSample, solve_ms) == 248);
    assert!(offset_of!(StatusSample, optimum_state) == 256);
    assert!(offset_of!(StatusSample, certified_optimal) == 257);
    assert!(offset_of!(StatusSample, learner_idle) == 258);
    assert!(offset_of!(StatusSample, active_gait_source) == 259);
    assert!(offset_of!(StatusSample, storage_state) == 134);
    assert!(offset_of!(StatusSample, storage_failures) == 200);
    assert!(offset_of!(StatusSample, last_checkpoint_unix_ns) == 208);
    assert!(offset_of!(StatusSample, uptime_ms) == 64);
    assert!(offset_of!(StatusSample, ticks_sent) == 72);
    assert!(offset_of!(StatusSample, gait_switches) == 112);
    assert!(offset_of!(StatusSample, lateness_p50_us) == 120);
    assert!(offset_of!(StatusSample, driver_state) == 132);
    assert!(offset_of!(StatusSample, driver_name_len) == 133);
    assert!(offset_of!(StatusSample, driver_name) == 136);

    assert!(size_of::<CapabilityRequest>() == 448 && align_of::<CapabilityRequest>() == 8);
    assert!(offset_of!(CapabilityRequest, leg_field_masks) == 56);
    assert!(offset_of!(CapabilityRequest, leg_values) == 64);
    assert!(offset_of!(CapabilityRequest, legs) == 1);
    assert!(offset_of!(CapabilityRequest, field_mask) == 2);
    assert!(offset_of!(CapabilityRequest, leg) == 4);
    assert!(offset_of!(CapabilityRequest, values) == 8);

    assert!(size_of::<LegCapabilitiesWire>() == 48);
    assert!(size_of::<CapabilityResponse>() == 656 && align_of::<CapabilityResponse>() == 8);
    assert!(offset_of!(CapabilityResponse, accepted) == 8);
    assert!(offset_of!(CapabilityResponse, code) == 9);
    assert!(offset_of!(CapabilityResponse, legs) == 10);
    assert!(offset_of!(CapabilityResponse, changed) == 11);
    assert!(offset_of!(CapabilityResponse, message_len) == 12);
    assert!(offset_of!(CapabilityResponse, message) == 16);
    assert!(offset_of!(CapabilityResponse, capabilities) == 272);
};

#[cfg(test)]
mod tests;

//! The checkpoint payload (docs/state.md): engine snapshot, capabilities and model version, and
//! the active gait — everything a restarted daemon needs to walk at once and learn on where it
//! stopped.

use super::envelope::{self, EnvelopeError};
use crate::body::BodyPlan;
use crate::capabilities::Capabilities;
use crate::cga::EngineSnapshot;
use crate::published::PublishedGait;
use serde::{Deserialize, Serialize};

/// File name of the checkpoint inside the state directory.
pub const CHECKPOINT_FILE: &str = "checkpoint";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    pub gaitd_version: String,
    pub written_unix_ns: u64,
    pub model_version: u64,
    pub capabilities: Capabilities,
    pub active_gait: Option<PublishedGait>,
    pub engine: EngineSnapshot,
}

/// Why a checkpoint cannot be restored.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error(transparent)]
    Envelope(#[from] EnvelopeError),
    #[error("checkpoint is for {found} legs, the daemon is configured for {expected}")]
    WrongBodyPlan { found: usize, expected: usize },
    #[error("checkpoint's active gait is for {found} legs, its capabilities for {expected}")]
    InconsistentGait { found: usize, expected: usize },
    #[error("checkpoint's model version is 0; versions start at 1")]
    NoModelVersion,
}

impl Checkpoint {
    pub fn encode(&self) -> Vec<u8> {
        envelope::encode(self)
    }

    /// Decodes and checks a checkpoint against the configured body plan. The engine snapshot is
    /// checked by `Engine::restore`.
    pub fn decode(bytes: &[u8], plan: BodyPlan) -> Result<Checkpoint, CheckpointError> {
        let checkpoint: Checkpoint = envelope::decode(bytes)?;
        if checkpoint.capabilities.plan() != plan {
            return Err(CheckpointError::WrongBodyPlan {
                found: checkpoint.capabilities.plan().legs(),
                expected: plan.legs(),
            });
        }
        if let Some(active) = &checkpoint.active_gait
            && active.gait.plan() != plan
        {
            return Err(CheckpointError::InconsistentGait {
                found: active.gait.plan().legs(),
                expected: plan.legs(),
            });
        }
        if checkpoint.model_version == 0 {
            return Err(CheckpointError::NoModelVersion);
        }
        Ok(checkpoint)
    }
}

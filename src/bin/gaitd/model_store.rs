//! The daemon's capabilities and model version, and the only place either changes: an update is
//! validated as a whole, written to the journal and synced, and only then acknowledged and handed
//! to the learner (docs/state.md, "What an acknowledgment promises"). Shared by the IPC thread
//! (capability requests) and the daemon loop (SIGHUP reloads, checkpoints, status).

use crate::learner_thread::{ToLearner, unix_now_ns};
use gaitd::capabilities::Capabilities;
use gaitd::ipc::{CapabilityCommand, CapabilityReply, Rejection, RejectionCode};
use gaitd::model::{Model, ModelVersion, StabilityReading, Weights};
use gaitd::published::StorageStatus;
use gaitd::state::journal::{Journal, ModelRecord};
use std::sync::mpsc;
use tracing::{error, info};

/// What a change of capabilities came to.
#[derive(Debug, PartialEq)]
pub enum Committed {
    /// Durable, acknowledged, handed to the learner as this model version.
    NewVersion(u64),
    /// Equal to the current capabilities: no new version.
    Unchanged,
}

pub struct ModelStore {
    capabilities: Capabilities,
    version: u64,
    /// The next version to issue: above every version attempted in this run, also those whose
    /// write failed (such a record may still reach the disk). `None` once `u64::MAX` is issued:
    /// versions never wrap.
    next_version: Option<u64>,
    journal: Journal,
    learner: mpsc::Sender<ToLearner>,
    storage: StorageStatus,
    /// The walking model (`[robot] model`) every new version's capabilities are scored by.
    walking_model: ModelVersion,
}

impl ModelStore {
    pub fn new(
        capabilities: Capabilities,
        version: u64,
        journal: Journal,
        learner: mpsc::Sender<ToLearner>,
        storage: StorageStatus,
        walking_model: ModelVersion,
    ) -> ModelStore {
        ModelStore {
            capabilities,
            version,
            next_version: version.checked_add(1),
            journal,
            learner,
            storage,
            walking_model,
        }
    }

    pub fn capabilities(&self) -> &Capabilities {
        &self.capabilities
    }

    pub fn version(&self) -> u64 {
        self.version
    }

    pub fn storage(&self) -> StorageStatus {
        self.storage
    }

    /// Answers one capability request (on the IPC thread).
    pub fn handle(&mut self, command: CapabilityCommand) -> CapabilityReply {
        let new = match command.apply_to(&self.capabilities) {
            Ok(None) => return self.reply(Ok(false)),
            Err(error) => return self.reply(Err(Rejection::from(&error))),
            Ok(Some(new)) => new,
        };
        match self.commit(new) {
            Ok(Committed::NewVersion(version)) => {
                info!(model_version = version, "capabilities updated over IPC");
                self.reply(Ok(true))
            }
            Ok(Committed::Unchanged) => self.reply(Ok(false)),
            Err(rejection) => self.reply(Err(rejection)),
        }
    }

    fn reply(&self, outcome: Result<bool, Rejection>) -> CapabilityReply {
        let capabilities = self.capabilities.clone();
        match outcome {
            Ok(true) => CapabilityReply::changed(self.version, capabilities),
            Ok(false) => CapabilityReply::accepted(self.version, capabilities),
            Err(rejection) => CapabilityReply::rejected(rejection, self.version, capabilities),
        }
    }

    /// Makes `new` the next model version, durably; on any error nothing changes.
    pub fn commit(&mut self, new: Capabilities) -> Result<Committed, Rejection> {
        if new == self.capabilities {
            return Ok(Committed::Unchanged);
        }
        // The check only: the learner builds the model's tables after the acknowledgment.
        let weights = Weights::of(self.walking_model, new.plan(), StabilityReading::Standard);
        Model::check(&new)
            .map_err(|e| Rejection::new(RejectionCode::InvalidValue, e.to_string()))?;
        let Some(version) = self.next_version else {
            return Err(Rejection::new(
                RejectionCode::VersionExhausted,
                format!(
                    "model version {} is the largest a u64 holds; nothing changed (move the \
                     state directory's journal and checkpoint aside to start over at 1)",
                    self.version
                ),
            ));
        };
        self.next_version = version.checked_add(1);
        let record = ModelRecord {
            model_version: version,
            capabilities: new.clone(),
            written_unix_ns: unix_now_ns(),
        };
        if let Err(e) = self.journal.append(&record) {
            self.storage_failed("journal record", &e.to_string());
            return Err(Rejection::new(
                RejectionCode::NotDurable,
                format!("the update could not be made durable, nothing changed: {e}"),
            ));
        }
        self.storage_succeeded("journal record");
        self.capabilities = new.clone();
        self.version = version;
        // A stopped learner means the daemon is stopping; the update is durable regardless and
        // the next start learns on it.
        let _ = self.learner.send(ToLearner::NewModel {
            capabilities: Box::new(new),
            weights,
            version,
        });
        Ok(Committed::NewVersion(version))
    }

    /// Records a failed durable write: status shows it and updates are refused until one succeeds.
    pub fn storage_failed(&mut self, what: &str, error: &str) {
        self.storage.failing = true;
        self.storage.failures += 1;
        error!(
            what,
            error,
            failures = self.storage.failures,
            "storage failing: could not make state durable"
        );
    }

    pub fn storage_succeeded(&mut self, what: &str) {
        if self.storage.failing {
            info!(what, "storage recovered: writes are durable again");
        }
        self.storage.failing = false;
    }

    pub fn checkpoint_written(&mut self, unix_ns: u64) {
        self.storage_succeeded("checkpoint");
        self.storage.last_checkpoint_unix_ns = unix_ns;
    }
}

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
    /// Required even when null: a checkpoint without the key is damaged, not gait-less.
    #[serde(deserialize_with = "Option::deserialize")]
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cga::{CgaSettings, Engine};
    use crate::model::Model;

    fn checkpoint() -> Checkpoint {
        let capabilities = Capabilities::defaults(BodyPlan::Six);
        let model = Model::new(&capabilities).unwrap();
        let engine = Engine::new(
            CgaSettings::improved(),
            crate::guard::GuardLimits::default(),
            model,
            3,
        )
        .snapshot();
        Checkpoint {
            gaitd_version: "test".into(),
            written_unix_ns: 1,
            model_version: 4,
            capabilities,
            active_gait: None,
            engine,
        }
    }

    /// The checkpoint's JSON with one edit, in a valid envelope (the checksum matches).
    fn with_payload(edit: impl FnOnce(String) -> String) -> Vec<u8> {
        let json = serde_json::to_string(&checkpoint()).unwrap();
        let edited = edit(json.clone());
        assert_ne!(edited, json, "the edit changed nothing");
        envelope::encode_payload(edited.as_bytes())
    }

    /// Issue 8 §7: a checksummed checkpoint with a missing or null field is refused (the daemon
    /// quarantines it), never filled in with defaults.
    #[test]
    fn a_missing_or_null_field_is_refused() {
        let good = checkpoint();
        assert_eq!(
            Checkpoint::decode(&good.encode(), BodyPlan::Six).unwrap(),
            good
        );
        let leg3 = r#""3":{"max_up":10.0,"max_down":0.0,"max_back":20.0,"#;
        type Edit = Box<dyn FnOnce(String) -> String>;
        let cases: [(&str, Edit); 5] = [
            (
                "max_back missing",
                Box::new(move |j| j.replacen(leg3, r#""3":{"max_up":10.0,"max_down":0.0,"#, 1)),
            ),
            (
                "max_back null",
                Box::new(move |j| {
                    j.replacen(
                        leg3,
                        r#""3":{"max_up":10.0,"max_down":0.0,"max_back":null,"#,
                        1,
                    )
                }),
            ),
            (
                "active_gait missing",
                Box::new(|j| j.replacen(r#""active_gait":null,"#, "", 1)),
            ),
            (
                "model_version null",
                Box::new(|j| j.replacen(r#""model_version":4"#, r#""model_version":null"#, 1)),
            ),
            (
                "engine generation missing",
                Box::new(|j| j.replacen(r#""generation":0,"#, "", 1)),
            ),
        ];
        for (what, edit) in cases {
            let bytes = with_payload(edit);
            assert!(
                Checkpoint::decode(&bytes, BodyPlan::Six).is_err(),
                "{what} was accepted"
            );
        }
    }

    /// A checkpoint of a gaitd before issue 9 has no `source` in its active gait: it reads as the
    /// CGA's, and a solver gait round-trips.
    #[test]
    fn an_active_gait_without_a_source_reads_as_the_cgas() {
        use crate::published::{ChromosomeKind, ChromosomeRecord, GaitSource, PublishedGait};
        let mut with_gait = checkpoint();
        with_gait.active_gait = Some(PublishedGait {
            model_version: 4,
            generation: 7,
            fitness: 9.5,
            gait: crate::gait::reference::tripod(),
            chromosome: ChromosomeRecord {
                kind: ChromosomeKind::Variable,
                coordinators: 0,
                inhibitors: 0,
                start: vec![],
                iterative: vec![],
            },
            published_unix_ns: 1,
            source: GaitSource::Solver,
        });
        let decoded = Checkpoint::decode(&with_gait.encode(), BodyPlan::Six).unwrap();
        assert_eq!(decoded, with_gait);
        let json = serde_json::to_string(&with_gait).unwrap();
        let old = json.replacen(r#","source":"solver""#, "", 1);
        assert_ne!(old, json);
        let bytes = envelope::encode_payload(old.as_bytes());
        let decoded = Checkpoint::decode(&bytes, BodyPlan::Six).unwrap();
        assert_eq!(decoded.active_gait.unwrap().source, GaitSource::Cga);
    }
}

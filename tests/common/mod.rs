//! Helpers shared by the IPC integration tests: isolated iceoryx2 settings per test, a synthetic
//! published gait, and a capability handler that behaves as the daemon's does.
#![allow(dead_code)]

use gaitd::activation::Activation;
use gaitd::body::BodyPlan;
use gaitd::capabilities::Capabilities;
use gaitd::gait::{Gait, reference};
use gaitd::ipc::{CapabilityCommand, CapabilityReply, IpcSettings, Rejection};
use gaitd::published::{ChromosomeKind, ChromosomeRecord, GeneRecord, PublishedGait};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use tempfile::TempDir;

/// An iceoryx2 domain no other test (nor a real daemon) uses: a fresh root path and a unique
/// prefix. Dropping it removes what iceoryx2 leaves behind for a prefix (its global management
/// segment in /dev/shm), so test runs do not accumulate files.
pub struct Isolated {
    pub settings: IpcSettings,
    _dir: TempDir,
}

impl Drop for Isolated {
    fn drop(&mut self) {
        // The prefix is unique to this test and every node of it is gone by now (servers and
        // clients are dropped before the `Isolated` they were made from).
        let _ = gaitd::ipc::private::forget_prefix(&self.settings);
    }
}

pub fn isolated(tag: &str) -> Isolated {
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    let dir = tempfile::Builder::new()
        .prefix("gaitd-ipc-")
        .tempdir()
        .expect("temporary directory");
    let unique = format!(
        "gt{}{}x{}",
        tag,
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    );
    let settings = IpcSettings::new(
        Some(dir.path().to_path_buf()),
        &format!("{unique}_"),
        &unique,
    )
    .expect("valid test settings");
    Isolated {
        settings,
        _dir: dir,
    }
}

/// A published six-legged gait with a start section, an iterative section and a fixed
/// chromosome, every field distinct so a mixed-up field cannot go unnoticed.
pub fn synthetic_gait(generation: u64) -> PublishedGait {
    let tripod = reference::tripod();
    let start = vec![Activation(0b0000_0000_0001), Activation(0b1000_0000_0010)];
    let gait = Gait::new(BodyPlan::Six, start, tripod.iterative().to_vec()).expect("valid gait");
    let gene = |word: u16, repetitions: u8| GeneRecord {
        activation: Activation(word),
        repetitions,
    };
    PublishedGait {
        model_version: 7,
        generation,
        fitness: 9.25,
        gait,
        chromosome: ChromosomeRecord {
            kind: ChromosomeKind::Fixed,
            coordinators: 0xABC,
            inhibitors: 0x1234,
            start: vec![gene(0x001, 1), gene(0x802, 1)],
            iterative: vec![
                gene(tripod.iterative()[0].0, 2),
                gene(tripod.iterative()[2].0, 2),
            ],
        },
        published_unix_ns: 1_767_225_600_123_456_789,
        source: gaitd::published::GaitSource::Cga,
    }
}

/// The state a daemon keeps about capabilities, shared with the test to check "changed nothing".
#[derive(Clone, Debug)]
pub struct DaemonCapabilities {
    pub capabilities: Capabilities,
    pub model_version: u64,
}

/// A handler that answers as the daemon does: validate with `apply_to`, bump the version on
/// success, change nothing on failure.
pub fn daemon_handler(
    plan: BodyPlan,
) -> (
    Arc<Mutex<DaemonCapabilities>>,
    impl FnMut(CapabilityCommand) -> CapabilityReply + Send + 'static,
) {
    let state = Arc::new(Mutex::new(DaemonCapabilities {
        capabilities: Capabilities::defaults(plan),
        model_version: 1,
    }));
    let shared = Arc::clone(&state);
    let handler = move |command: CapabilityCommand| {
        let mut state = shared.lock().unwrap();
        match command.apply_to(&state.capabilities) {
            Ok(None) => CapabilityReply::accepted(state.model_version, state.capabilities.clone()),
            Ok(Some(new)) => {
                state.capabilities = new;
                state.model_version += 1;
                CapabilityReply::accepted(state.model_version, state.capabilities.clone())
            }
            Err(error) => CapabilityReply::rejected(
                Rejection::from(&error),
                state.model_version,
                state.capabilities.clone(),
            ),
        }
    };
    (state, handler)
}

/// After a test's daemon under `--ipc-prefix prefix` and root path `root` has exited (killed or
/// not): `gaitd::ipc::private::forget_prefix`, so test runs do not pile up files in /dev/shm.
pub fn forget_prefix(root: &std::path::Path, prefix: &str) {
    let settings = IpcSettings::default()
        .with_root_path(root.to_path_buf())
        .and_then(|settings| settings.with_instance_name(prefix))
        .expect("a test's IPC settings");
    let _ = gaitd::ipc::private::forget_prefix(&settings);
}

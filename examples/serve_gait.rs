//! Serves a fixed gait over gaitd's IPC services without the learner, so a client written from
//! docs/ipc.md (the Python example, say) can be tried without running the daemon:
//!
//!     cargo run --example serve_gait -- [--ipc-prefix NAME] [--root-path DIR] [--legs 6|8] [--seconds N]
//!
//! It publishes the reference tripod (six legs) or quadripod (eight) with its fitness on the
//! default model (it does not re-evaluate after an update), a status every second, and answers
//! capability requests as the daemon does (validated, a new model version on success).

use anyhow::{Context, Result, bail};
use gaitd::body::BodyPlan;
use gaitd::capabilities::Capabilities;
use gaitd::gait::reference;
use gaitd::ipc::{CapabilityReply, IpcServer, IpcSettings, Rejection};
use gaitd::model::{MOVES_PER_EVALUATION, Model};
use gaitd::published::{ChromosomeKind, ChromosomeRecord, DaemonStatus, GeneRecord, PublishedGait};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

fn main() -> Result<()> {
    let mut settings = IpcSettings::default();
    let mut plan = BodyPlan::Six;
    let mut seconds = 60u64;
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let mut value = || args.next().with_context(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--ipc-prefix" => settings = settings.with_instance_name(&value()?)?,
            "--root-path" => settings = settings.with_root_path(PathBuf::from(value()?))?,
            "--legs" => plan = BodyPlan::from_legs(value()?.parse()?)?,
            "--seconds" => seconds = value()?.parse()?,
            other => bail!("unknown argument {other:?}"),
        }
    }

    let mut capabilities = Capabilities::defaults(plan);
    let model_version = Arc::new(AtomicU64::new(1));
    let handler_version = Arc::clone(&model_version);
    let handler = move |command: gaitd::ipc::CapabilityCommand| {
        let version = handler_version.load(Ordering::Relaxed);
        match command.apply_to(&capabilities) {
            Ok(None) => CapabilityReply::accepted(version, capabilities.clone()),
            Ok(Some(new)) => {
                capabilities = new;
                handler_version.store(version + 1, Ordering::Relaxed);
                CapabilityReply::accepted(version + 1, capabilities.clone())
            }
            Err(error) => {
                CapabilityReply::rejected(Rejection::from(&error), version, capabilities.clone())
            }
        }
    };
    let server = IpcServer::spawn(settings.clone(), handler)?;

    let gait = match plan {
        BodyPlan::Six => reference::tripod(),
        BodyPlan::Eight => reference::quadripod(),
    };
    let genes = gait
        .iterative()
        .iter()
        .map(|&activation| GeneRecord {
            activation,
            repetitions: 1,
        })
        .collect();
    let model = Model::new(&Capabilities::defaults(plan))?;
    let fitness = model
        .evaluate_sections(gait.start(), gait.iterative(), MOVES_PER_EVALUATION, 0)
        .fitness();
    let published_unix_ns = SystemTime::now().duration_since(UNIX_EPOCH)?.as_nanos() as u64;
    server.publish_gait(&PublishedGait {
        model_version: 1,
        generation: 0,
        fitness,
        gait,
        chromosome: ChromosomeRecord {
            kind: ChromosomeKind::Variable,
            coordinators: 0,
            inhibitors: 0,
            start: vec![],
            iterative: genes,
        },
        published_unix_ns,
        source: gaitd::published::GaitSource::Cga,
    })?;
    println!(
        "serving {}/gait (iceoryx2 prefix {:?}, root {}) for {seconds} s",
        settings.service_prefix(),
        settings.iceoryx_prefix(),
        settings.effective_root_path()
    );

    let started = Instant::now();
    while started.elapsed() < Duration::from_secs(seconds) {
        server.publish_status(&DaemonStatus {
            uptime_ms: started.elapsed().as_millis() as u64,
            model_version: model_version.load(Ordering::Relaxed),
            active_gait_fitness: fitness,
            active_gait_model_version: 1,
            driver: "none".to_string(),
            ..DaemonStatus::default()
        })?;
        std::thread::sleep(Duration::from_secs(1));
    }
    server.shutdown()?;
    Ok(())
}

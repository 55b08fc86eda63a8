//! `gaitd run`: the daemon, shaped as start, serve, shutdown. `Daemon::start` runs every check
//! that can refuse a start before it touches the robot; `serve` waits on signals, the learner and
//! timers and hands each to one method; `shutdown` stops the parts in the order written there. The
//! CGA, the robot link and IPC run on their own threads; tokio only waits.

use crate::learner_thread::{Budget, FromLearner, LearnerThread, Progress, ToLearner, unix_now_ns};
use crate::model_store::{Committed, ModelStore};
use anyhow::{Context, Result, anyhow};
use gaitd::capabilities::Capabilities;
use gaitd::cga::Engine;
use gaitd::config::{IdlePolicy, Overrides, Settings};
use gaitd::gait::Gait;
use gaitd::ipc::{IpcServer, IpcServerError, IpcServerHandle};
use gaitd::learner::Learner;
use gaitd::link::settings::DriverSpec;
use gaitd::link::streamer::{GaitSender, Streamer, StreamerHandle};
use gaitd::link::{OpenedDriver, open_driver};
use gaitd::model::{Model, StabilityReading, Weights};
use gaitd::published::{DaemonStatus, PublishedGait, StorageStatus};
use gaitd::state::checkpoint::{CHECKPOINT_FILE, Checkpoint};
use gaitd::state::journal::{JOURNAL_FILE, Journal, JournalError, ModelRecord};
use gaitd::state::{ReadOutcome, StateDir, StateError};
use sd_notify::NotifyState;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::signal::unix::{Signal, SignalKind, signal};
use tokio::sync::mpsc::UnboundedReceiver;
use tokio::time::Interval;
use tracing::{error, info, warn};

/// Exit codes of `gaitd run`, documented in docs/operations.md. systemd/gaitd.service does not
/// restart on 2 to 5 (`RestartPreventExitStatus=`): each needs a person, not another try.
pub mod exit {
    pub const CONFIG: u8 = 2;
    pub const STATE_DIR_IN_USE: u8 = 3;
    /// Something in the state directory cannot be read or moved aside (permissions).
    pub const STATE_UNUSABLE: u8 = 4;
    /// Another daemon serves the same IPC prefix.
    pub const IPC_PREFIX_IN_USE: u8 = 5;
}

#[derive(clap::Args)]
pub struct Args {
    /// The config file (every key documented in config/gaitd.toml).
    #[arg(long)]
    config: PathBuf,
    /// State directory (checkpoint, journal, lock); overrides daemon.state_dir.
    #[arg(long)]
    state_dir: Option<PathBuf>,
    /// iceoryx2 prefix and service-name prefix together; overrides [ipc].
    #[arg(long)]
    ipc_prefix: Option<String>,
    /// Body plan; overrides robot.legs.
    #[arg(long)]
    legs: Option<u64>,
    /// Robot output: sim, null, log, serial:PATH or parport:PATH; overrides driver.kind.
    #[arg(long, value_parser = parse_driver)]
    driver: Option<DriverSpec>,
}

/// For clap, so that a bad `--driver` is a command-line error (exit 2) like any other.
fn parse_driver(text: &str) -> Result<DriverSpec, String> {
    text.parse::<DriverSpec>().map_err(|e| e.to_string())
}

impl Args {
    pub fn overrides(&self) -> Overrides {
        Overrides {
            state_dir: self.state_dir.clone(),
            ipc_prefix: self.ipc_prefix.clone(),
            legs: self.legs,
            driver: self.driver.clone(),
        }
    }
}

/// Reads and validates the config with the command line's overrides.
pub fn load_settings(path: &std::path::Path, overrides: &Overrides) -> Result<Settings> {
    let env = |key: &str| std::env::var(key).ok();
    Settings::read(path, overrides, &env)
        .with_context(|| format!("in config file {}", path.display()))
}

/// A start that cannot go on: the exit status and why.
pub struct Refusal {
    pub code: u8,
    pub error: anyhow::Error,
}

impl Refusal {
    fn new(code: u8, error: impl Into<anyhow::Error>) -> Refusal {
        Refusal {
            code,
            error: error.into(),
        }
    }
}

impl From<anyhow::Error> for Refusal {
    fn from(error: anyhow::Error) -> Refusal {
        Refusal::new(1, error)
    }
}

pub fn run(args: Args) -> Result<ExitCode> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("starting the tokio runtime")?;
    runtime.block_on(async {
        let daemon = match Daemon::start(&args).await {
            Ok(daemon) => daemon,
            Err(Refusal { code, error }) => {
                // Once: to the log when it is up (stderr, or the journal under systemd, which
                // also holds the unit's stderr), else to stderr.
                if tracing::dispatcher::has_been_set() {
                    error!("{error:#}");
                } else {
                    eprintln!("gaitd: {error:#}");
                }
                return Ok(ExitCode::from(code));
            }
        };
        let mut daemon = daemon;
        let reason = daemon.serve().await;
        daemon.shutdown(reason).await
    })
}

/// Why `serve` returned.
#[derive(Debug)]
pub enum StopReason {
    Signal(&'static str),
    /// The learner thread ended on its own (a panic in the CGA): exit non-zero so that systemd
    /// restarts the daemon from its checkpoint; the streamer holds relax-all meanwhile.
    LearnerDied,
}

/// Everything `serve` waits on. Installed first thing in `start`, so a signal at any moment after
/// that (also before READY) is a clean stop.
struct Wakeups {
    terminate: Signal,
    interrupt: Signal,
    hangup: Signal,
    learner: UnboundedReceiver<FromLearner>,
    status: Interval,
    checkpoint: Interval,
    watchdog: Interval,
    metrics: Interval,
}

impl Wakeups {
    fn install(learner: UnboundedReceiver<FromLearner>) -> Result<Wakeups> {
        Ok(Wakeups {
            terminate: signal(SignalKind::terminate()).context("installing the SIGTERM handler")?,
            interrupt: signal(SignalKind::interrupt()).context("installing the SIGINT handler")?,
            hangup: signal(SignalKind::hangup()).context("installing the SIGHUP handler")?,
            learner,
            // Placeholders until the settings are known (`set_intervals`).
            status: tokio::time::interval(Duration::from_secs(3600)),
            checkpoint: tokio::time::interval(Duration::from_secs(3600)),
            watchdog: tokio::time::interval(Duration::from_secs(3600)),
            metrics: tokio::time::interval(Duration::from_secs(3600)),
        })
    }

    fn set_intervals(&mut self, settings: &Settings) {
        self.status = tokio::time::interval(settings.daemon.status_interval);
        let first_checkpoint = tokio::time::Instant::now() + settings.daemon.checkpoint_interval;
        self.checkpoint =
            tokio::time::interval_at(first_checkpoint, settings.daemon.checkpoint_interval);
        // Ping at half the watchdog interval; without a watchdog the timer idles.
        let watchdog = sd_notify::watchdog_enabled()
            .map(|interval| interval / 2)
            .unwrap_or(Duration::from_secs(3600));
        self.watchdog = tokio::time::interval(watchdog);
        self.metrics = tokio::time::interval(settings.metrics.interval);
    }

    async fn next(&mut self, metrics_enabled: bool) -> Wakeup {
        tokio::select! {
            _ = self.terminate.recv() => Wakeup::Stop("SIGTERM"),
            _ = self.interrupt.recv() => Wakeup::Stop("SIGINT"),
            _ = self.hangup.recv() => Wakeup::Reload,
            Some(event) = self.learner.recv() => Wakeup::Learner(event),
            _ = self.status.tick() => Wakeup::StatusTick,
            _ = self.checkpoint.tick() => Wakeup::CheckpointTick,
            _ = self.watchdog.tick() => Wakeup::WatchdogTick,
            _ = self.metrics.tick(), if metrics_enabled => Wakeup::MetricsTick,
        }
    }
}

enum Wakeup {
    Stop(&'static str),
    Reload,
    Learner(FromLearner),
    StatusTick,
    CheckpointTick,
    WatchdogTick,
    MetricsTick,
}

/// The running daemon. Fields are declared in shutdown order, so that an early return drops them
/// in the same order `shutdown` uses: the robot is relaxed first, the state directory's lock is
/// released last.
pub struct Daemon {
    streamer: StreamerHandle,
    gait_sender: GaitSender,
    learner: LearnerThread,
    learner_commands: std::sync::mpsc::Sender<ToLearner>,
    ipc: IpcServerHandle,
    store: Arc<Mutex<ModelStore>>,
    state: StateDir,
    wakeups: Option<Wakeups>,
    settings: Settings,
    started: Instant,
    announced_ready: bool,
    /// The OpenMetrics textfile (`[metrics] textfile`), when configured.
    metrics: crate::metrics_file::MetricsFile,
    /// The gait the streamer has; a re-stamped gait (same activations, new model version) is not
    /// handed to it again.
    streamed: Option<Gait>,
}

/// What the state directory gave: the model, the engine and the gait to walk at once.
struct Restored {
    capabilities: Capabilities,
    model_version: u64,
    active: Option<PublishedGait>,
    engine: Engine,
    journal: Journal,
    storage: StorageStatus,
}

impl Daemon {
    /// Starts every part, in this order: signal handlers; config and logging; the state
    /// directory's lock; checkpoint and journal; the IPC server (which refuses a prefix another
    /// daemon serves) — every check that can refuse a start is behind us now — then the robot
    /// link (relax-all first), the checkpointed gait (READY), and the learner thread.
    pub async fn start(args: &Args) -> Result<Daemon, Refusal> {
        let (events_tx, events) = tokio::sync::mpsc::unbounded_channel::<FromLearner>();
        let mut wakeups = Wakeups::install(events)?;
        ignore_file_size_signal();
        let started = Instant::now();
        let settings = load_settings(&args.config, &args.overrides())
            .map_err(|e| Refusal::new(exit::CONFIG, e))?;
        wakeups.set_intervals(&settings);
        let sink = crate::logging::init(&settings.daemon.log_level.to_string());
        info!(
            version = env!("CARGO_PKG_VERSION"),
            logs = sink,
            legs = settings.robot.plan.legs(),
            "gaitd starting"
        );

        let state = match StateDir::open(&settings.daemon.state_dir) {
            Ok(state) => state,
            Err(e @ StateError::Locked { .. }) => {
                return Err(Refusal::new(exit::STATE_DIR_IN_USE, e));
            }
            Err(e) => {
                return Err(Refusal::new(
                    exit::STATE_UNUSABLE,
                    anyhow!(e).context("opening the state directory"),
                ));
            }
        };
        let restored = restore_or_start(&settings, &state)?;

        // The learner's channel exists before the handler that sends on it; requests that arrive
        // before the learner thread runs wait in it.
        let (learner_commands, learner_inbox) = LearnerThread::channel();
        let store = Arc::new(Mutex::new(ModelStore::new(
            restored.capabilities.clone(),
            restored.model_version,
            restored.journal,
            learner_commands.clone(),
            restored.storage,
            settings.robot.model,
        )));
        let handler_store = store.clone();
        let handler = move |command| {
            handler_store
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .handle(command)
        };
        let ipc = IpcServer::spawn(settings.ipc.clone(), handler).map_err(|e| {
            let code = match e {
                IpcServerError::AlreadyServed { .. } => exit::IPC_PREFIX_IN_USE,
                _ => 1,
            };
            Refusal::new(code, anyhow!(e).context("starting the IPC server"))
        })?;

        // The robot only now: nothing above may send it anything.
        let OpenedDriver {
            driver, open_error, ..
        } = open_driver(
            &settings.link.driver,
            &restored.capabilities,
            restored.engine.model().weights(),
        )
        .context("opening the robot driver")?;
        if let Some(e) = open_error {
            warn!(error = %e, "robot device not available yet; the streamer will keep retrying");
        }
        let (gait_sender, streamer) = Streamer::spawn(
            &settings.link.streamer,
            settings.link.reconnect,
            settings.link.guard,
            driver,
        )
        .context("starting the streamer")?;
        streamer.install_panic_hook();

        let learner = Learner::new(
            restored.engine,
            restored.model_version,
            restored.active,
            settings.learner.publish_margin,
            settings.learner.adaptation(),
        );
        let active = learner.active().cloned();
        let budget = Budget {
            cpu_share: settings.learner.cpu_share,
            idle_cpu_share: (settings.learner.idle == IdlePolicy::WhenCertified)
                .then_some(settings.learner.idle_cpu_share),
            max_generations_per_second: settings.learner.max_generations_per_second,
        };
        let learner = LearnerThread::spawn(
            learner,
            budget,
            settings.solver.enabled.then_some(&settings.solver),
            learner_commands.clone(),
            learner_inbox,
            events_tx,
        )
        .context("starting the learner thread")?;

        let metrics = crate::metrics_file::MetricsFile::new(&settings, state.path());
        let mut daemon = Daemon {
            streamer,
            gait_sender,
            learner,
            learner_commands,
            ipc,
            store,
            state,
            wakeups: Some(wakeups),
            settings,
            started,
            announced_ready: false,
            metrics,
            streamed: None,
        };
        // The checkpointed gait before the learner's first new generation reaches the loop: the
        // robot walks at once after a restart.
        if let Some(active) = active {
            daemon.on_gait(&active);
        }
        Ok(daemon)
    }

    /// Waits on signals, the learner and the timers until a stop.
    pub async fn serve(&mut self) -> StopReason {
        let mut wakeups = self.wakeups.take().expect("serve runs once");
        loop {
            match wakeups.next(self.metrics.enabled()).await {
                Wakeup::Stop(signal) => {
                    info!("{signal}: stopping");
                    return StopReason::Signal(signal);
                }
                Wakeup::Reload => self.on_reload(),
                Wakeup::Learner(FromLearner::Published(gait)) => self.on_gait(&gait),
                Wakeup::Learner(FromLearner::ModelRefused(reason)) => {
                    error!(reason, "the learner refused a model change");
                }
                Wakeup::Learner(FromLearner::StatusChanged) => {
                    self.publish_status(&self.progress());
                }
                Wakeup::StatusTick => {
                    if let Some(reason) = self.on_status_tick() {
                        return reason;
                    }
                }
                Wakeup::CheckpointTick => {
                    let written =
                        write_checkpoint(&self.learner_commands, &self.state, &self.store).await;
                    if let Err(e) = written {
                        error!(error = format!("{e:#}"), "periodic checkpoint failed");
                    }
                }
                Wakeup::WatchdogTick => self.on_watchdog(),
                Wakeup::MetricsTick => self.on_metrics_tick(),
            }
        }
    }

    /// Stops in this order: the streamer (its last write is relax-all), a final checkpoint while
    /// the learner still answers, the learner, the IPC server (clients see "server stopping"),
    /// and last the state directory's lock.
    pub async fn shutdown(self, reason: StopReason) -> Result<ExitCode> {
        let Daemon {
            streamer,
            learner,
            learner_commands,
            ipc,
            store,
            state,
            ..
        } = self;
        let _ = sd_notify::notify(&[NotifyState::Stopping]);
        match streamer.stop() {
            Ok(stats) => info!(
                ticks = stats.ticks_sent,
                late = stats.late_ticks,
                "streamer stopped, robot relaxed"
            ),
            Err(e) => error!(error = %e, "streamer stop"),
        }
        // The learner drops out of a long generation at once and answers the snapshot request.
        learner.begin_stop();
        match write_checkpoint(&learner_commands, &state, &store).await {
            Ok(()) => info!("checkpoint written"),
            Err(e) => error!(error = format!("{e:#}"), "final checkpoint failed"),
        }
        learner.stop();
        if let Err(e) = ipc.shutdown() {
            warn!(error = %e, "IPC shutdown");
        }
        drop(store);
        drop(state);
        match reason {
            StopReason::Signal(signal) => {
                info!(signal, "stopped");
                Ok(ExitCode::SUCCESS)
            }
            StopReason::LearnerDied => Err(anyhow!("the learner thread died")),
        }
    }

    /// A gait from the learner (or the checkpoint): to the robot, to IPC, and a status at once,
    /// so that status and gait agree on the model version.
    fn on_gait(&mut self, gait: &PublishedGait) {
        if self.streamed.as_ref() != Some(&gait.gait) {
            match self.gait_sender.publish(gait.gait.clone()) {
                Ok(()) => self.streamed = Some(gait.gait.clone()),
                Err(e) => error!(error = %e, "the streamer refused the gait"),
            }
        }
        if let Err(e) = self.ipc.publish_gait(gait) {
            error!(error = %e, "could not publish the gait over IPC");
        }
        info!(
            generation = gait.generation,
            model_version = gait.model_version,
            fitness = gait.fitness,
            "published gait"
        );
        let mut progress = self.progress();
        progress.active_generation = gait.generation;
        progress.active_fitness = gait.fitness;
        progress.active_model_version = gait.model_version;
        progress.active_source = gait.source;
        self.publish_status(&progress);
        if !self.announced_ready {
            let _ = sd_notify::notify(&[NotifyState::Ready]);
            self.announced_ready = true;
            info!("ready: first gait published");
        }
    }

    fn on_reload(&mut self) {
        info!("SIGHUP: re-reading the capability file");
        // A reload ends an idle learner's rest at once, whatever the file says.
        let _ = self.learner_commands.send(ToLearner::Wake);
        let capabilities = match read_capabilities_file(&self.settings) {
            Ok(Some(capabilities)) => capabilities,
            Ok(None) => {
                warn!("SIGHUP, but robot.capabilities_file is not set; nothing to reload");
                return;
            }
            Err(e) => {
                error!(
                    error = format!("{e:#}"),
                    "capability file refused; nothing changed"
                );
                return;
            }
        };
        let committed = self.lock_store().commit(capabilities);
        match committed {
            Ok(Committed::NewVersion(version)) => {
                info!(model_version = version, "capabilities reloaded");
            }
            Ok(Committed::Unchanged) => info!("capability file unchanged; no new model version"),
            Err(rejection) => error!(%rejection, "capability file refused; nothing changed"),
        }
    }

    fn on_status_tick(&mut self) -> Option<StopReason> {
        if !self.learner.is_alive() {
            error!("the learner thread died; stopping with an error");
            return Some(StopReason::LearnerDied);
        }
        let status = self.publish_status(&self.progress());
        let storage = if status.storage.failing {
            "FAILING"
        } else {
            "ok"
        };
        let _ = sd_notify::notify(&[NotifyState::Status(&format!(
            "generation {} ({:.0}/s), best {:.3}, active {:.3} (model v{}), driver {} {:?}, storage {}",
            status.generation,
            status.generations_per_second,
            status.best_fitness,
            status.active_gait_fitness,
            status.model_version,
            status.driver,
            status.streamer.driver_state,
            storage
        ))]);
        None
    }

    fn on_metrics_tick(&mut self) {
        let status = self.status(&self.progress());
        self.metrics.write(&status, &self.streamer);
    }

    fn on_watchdog(&self) {
        // The watchdog follows the streamer: the robot's output is what must not stall.
        if self.streamer.is_healthy() {
            let _ = sd_notify::notify(&[NotifyState::Watchdog]);
        } else {
            warn!("streamer unhealthy; withholding the watchdog ping");
        }
    }

    fn progress(&self) -> Progress {
        self.learner
            .progress
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
    }

    fn lock_store(&self) -> std::sync::MutexGuard<'_, ModelStore> {
        self.store.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn publish_status(&self, progress: &Progress) -> DaemonStatus {
        let status = self.status(progress);
        if let Err(e) = self.ipc.publish_status(&status) {
            warn!(error = %e, "could not publish the status");
        }
        status
    }

    fn status(&self, progress: &Progress) -> DaemonStatus {
        DaemonStatus {
            generation: progress.generation,
            generations_per_second: progress.generations_per_second,
            best_fitness: progress.best_fitness,
            mean_fitness: progress.mean_fitness,
            model_version: progress.model_version,
            active_gait_generation: progress.active_generation,
            active_gait_fitness: if progress.active_fitness.is_finite() {
                progress.active_fitness
            } else {
                0.0
            },
            active_gait_model_version: progress.active_model_version,
            streamer: self.streamer.stats(),
            uptime_ms: self.started.elapsed().as_millis() as u64,
            driver: self.streamer.driver_name().to_string(),
            storage: self.lock_store().storage(),
            active_gait_source: progress.active_source,
            optimum: progress.optimum,
        }
    }
}

/// Asks the learner for its snapshot and writes the checkpoint atomically and durably; the
/// outcome goes into the storage status.
async fn write_checkpoint(
    learner: &std::sync::mpsc::Sender<ToLearner>,
    state: &StateDir,
    store: &Mutex<ModelStore>,
) -> Result<()> {
    let lock = || store.lock().unwrap_or_else(|p| p.into_inner());
    let (reply, response) = tokio::sync::oneshot::channel();
    learner
        .send(ToLearner::Snapshot(reply))
        .map_err(|_| anyhow!("the learner has stopped"))?;
    let snapshot = tokio::time::timeout(Duration::from_secs(2), response)
        .await
        .map_err(|_| anyhow!("the learner did not answer within 2 s"))?
        .map_err(|_| anyhow!("the learner has stopped"))?;
    // The newest capabilities and their version, read together: when an update raced the
    // snapshot, the engine is restored onto them (and re-evaluated), as the learner does.
    let (capabilities, model_version) = {
        let store = lock();
        (store.capabilities().clone(), store.version())
    };
    let written_unix_ns = unix_now_ns();
    let checkpoint = Checkpoint {
        gaitd_version: env!("CARGO_PKG_VERSION").to_string(),
        written_unix_ns,
        model_version,
        capabilities,
        active_gait: snapshot.active,
        engine: snapshot.engine,
    };
    match state.write_atomic(CHECKPOINT_FILE, &checkpoint.encode()) {
        Ok(()) => {
            lock().checkpoint_written(written_unix_ns);
            Ok(())
        }
        Err(e) => {
            lock().storage_failed("checkpoint", &e.to_string());
            Err(e.into())
        }
    }
}

/// A file-size limit (RLIMIT_FSIZE) must fail the write with EFBIG, reported like a full disk,
/// not kill the daemon with SIGXFSZ.
fn ignore_file_size_signal() {
    use nix::sys::signal::{SigHandler, Signal, signal};
    // SAFETY: SIG_IGN installs no code; nothing else in the daemon handles SIGXFSZ.
    unsafe {
        let _ = signal(Signal::SIGXFSZ, SigHandler::SigIgn);
    }
}

fn read_capabilities_file(settings: &Settings) -> Result<Option<Capabilities>> {
    let Some(path) = &settings.robot.capabilities_file else {
        return Ok(None);
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading capability file {}", path.display()))?;
    let caps = Capabilities::from_toml(&text)
        .with_context(|| format!("in capability file {}", path.display()))?;
    anyhow::ensure!(
        caps.plan() == settings.robot.plan,
        "capability file {} is for {} legs, the daemon for {}",
        path.display(),
        caps.plan().legs(),
        settings.robot.plan.legs()
    );
    Ok(Some(caps))
}

fn quarantine(state: &StateDir, name: &str, reason: &str) -> Result<(), Refusal> {
    let moved = state
        .quarantine(name, unix_now_ns() / 1_000_000_000)
        .map_err(|e| {
            Refusal::new(
                exit::STATE_UNUSABLE,
                anyhow!(e).context(format!(
                    "{name} is unusable ({reason}) and cannot be moved aside"
                )),
            )
        })?;
    warn!(reason, moved_to = %moved.display(), "{name} unusable; moved aside");
    Ok(())
}

/// The checkpoint, if there is a usable one; whatever else is at its path is moved aside.
fn read_checkpoint(settings: &Settings, state: &StateDir) -> Result<Option<Checkpoint>, Refusal> {
    let bytes = match state.read_regular(CHECKPOINT_FILE) {
        Ok(ReadOutcome::Missing) => return Ok(None),
        Ok(ReadOutcome::Bytes(bytes)) => bytes,
        Ok(ReadOutcome::NotRegular(kind)) => {
            quarantine(
                state,
                CHECKPOINT_FILE,
                &format!("it is {kind}, not a regular file"),
            )?;
            return Ok(None);
        }
        Err(e) => {
            return Err(Refusal::new(
                exit::STATE_UNUSABLE,
                anyhow!(e)
                    .context("the checkpoint exists but cannot be read (check its owner and mode)"),
            ));
        }
    };
    match Checkpoint::decode(&bytes, settings.robot.plan) {
        Ok(checkpoint) => Ok(Some(checkpoint)),
        Err(e) => {
            quarantine(state, CHECKPOINT_FILE, &e.to_string())?;
            Ok(None)
        }
    }
}

fn open_journal(
    settings: &Settings,
    state: &StateDir,
) -> Result<gaitd::state::journal::Opened, Refusal> {
    let plan = settings.robot.plan;
    let unusable = |e: JournalError| {
        Refusal::new(
            exit::STATE_UNUSABLE,
            anyhow!(e).context("the journal cannot be opened"),
        )
    };
    match Journal::open(state, plan) {
        Ok(opened) => Ok(opened),
        Err(
            e @ (JournalError::NotRegular { .. }
            | JournalError::BadHeader(_)
            | JournalError::WrongBodyPlan { .. }),
        ) => {
            quarantine(state, JOURNAL_FILE, &e.to_string())?;
            Journal::open(state, plan).map_err(unusable)
        }
        Err(e) => Err(unusable(e)),
    }
}

/// Restores from checkpoint and journal, or starts fresh from the config. The model is the newest
/// of the two (the journal holds every acknowledged update; the checkpoint the engine). Damaged
/// files are moved aside with the reason logged; a file that cannot be read or moved refuses the
/// start.
fn restore_or_start(settings: &Settings, state: &StateDir) -> Result<Restored, Refusal> {
    let plan = settings.robot.plan;
    let checkpoint = read_checkpoint(settings, state)?;
    let opened = open_journal(settings, state)?;
    if let Some(tail) = &opened.discarded_tail {
        // Only a crash in the middle of an append leaves one; that update was never acknowledged.
        warn!(tail, "journal: cut off a torn last record");
    }
    let mut journal = opened.journal;
    let from_journal = opened.last;
    let checkpoint_version = checkpoint.as_ref().map_or(0, |c| c.model_version);
    let newest_in_journal = from_journal
        .as_ref()
        .filter(|record| record.model_version >= checkpoint_version);
    let (capabilities, model_version) = match (newest_in_journal, &checkpoint) {
        (Some(record), _) => (record.capabilities.clone(), record.model_version),
        (None, Some(checkpoint)) => (checkpoint.capabilities.clone(), checkpoint.model_version),
        (None, None) => {
            let capabilities = read_capabilities_file(settings)
                .map_err(|e| Refusal::new(exit::CONFIG, e))?
                .unwrap_or_else(|| Capabilities::defaults(plan));
            (capabilities, 1)
        }
    };
    let weights = Weights::of(settings.robot.model, plan, StabilityReading::Standard);
    let model = Model::with_weights(&capabilities, weights)
        .context("building the model from the restored capabilities")?;

    // The journal always holds the newest version, so that a lost checkpoint never lets a
    // version number be issued again.
    let mut storage = StorageStatus::default();
    if from_journal.as_ref().map_or(0, |r| r.model_version) < model_version {
        let record = ModelRecord {
            model_version,
            capabilities: capabilities.clone(),
            written_unix_ns: unix_now_ns(),
        };
        if let Err(e) = journal.append(&record) {
            storage.failing = true;
            storage.failures += 1;
            error!(error = %e, "storage failing: could not journal the starting model version");
        }
    }

    let (engine, active) = match checkpoint {
        Some(checkpoint) => {
            let restored = Engine::restore(
                checkpoint.engine,
                settings.cga.clone(),
                settings.link.guard,
                model.clone(),
            );
            match restored {
                Ok(engine) => {
                    info!(
                        generation = engine.generation(),
                        model_version,
                        checkpoint_model_version = checkpoint.model_version,
                        "resumed from checkpoint"
                    );
                    (engine, checkpoint.active_gait)
                }
                Err(e) => {
                    quarantine(state, CHECKPOINT_FILE, &format!("engine snapshot: {e}"))?;
                    (
                        Engine::new(
                            settings.cga.clone(),
                            settings.link.guard,
                            model,
                            settings.learner.seed,
                        ),
                        None,
                    )
                }
            }
        }
        None => (
            Engine::new(
                settings.cga.clone(),
                settings.link.guard,
                model,
                settings.learner.seed,
            ),
            None,
        ),
    };
    if model_version > 1 || from_journal.is_some() {
        info!(model_version, "model restored");
    }
    Ok(Restored {
        capabilities,
        model_version,
        active,
        engine,
        journal,
        storage,
    })
}

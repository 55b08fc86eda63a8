//! The learner's own thread: steps the CGA under the CPU budget, applies new model versions between
//! generations, and hands gaits and progress to the rest of the daemon. Never on tokio's workers.

use crate::solver_thread::SolverThread;
use gaitd::anytime::{Certificate, SolverSettings};
use gaitd::capabilities::Capabilities;
use gaitd::cga::EngineSnapshot;
use gaitd::gait::Gait;
use gaitd::learner::Learner;
use gaitd::model::{Model, Weights};
use gaitd::pacing::Pacer;
use gaitd::published::{GaitSource, OptimumState, OptimumStatus, PublishedGait};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// What the rest of the daemon asks of the learner.
pub enum ToLearner {
    /// Learn on a new model version from the next generation on. The capabilities passed
    /// `Model::check`; the learner builds the model, so that its tables (milliseconds for fine
    /// capabilities) are built after the acknowledgment, not before it.
    NewModel {
        capabilities: Box<Capabilities>,
        /// The walking model's weights (`[robot] model`) to build it with.
        weights: Weights,
        version: u64,
    },
    /// Send back an engine snapshot with the active gait, for a checkpoint.
    Snapshot(tokio::sync::oneshot::Sender<LearnerSnapshot>),
    /// The solver's certificate of model version `version` (from the solver thread).
    Certified {
        certificate: Box<Certificate>,
        version: u64,
        solve_ms: u64,
    },
    /// An interim gait of the solver for model version `version`, before its certificate
    /// (docs/anytime.md, "Interim gaits"): `layers` value functions in, scoring `fitness` on the
    /// model without the guard.
    Interim {
        gait: Box<Gait>,
        version: u64,
        layers: u32,
        fitness: f64,
    },
    /// Upper bounds on model version `version`'s optima from the solver's layers so far, before
    /// its certificate (docs/anytime.md, "Bounds while solving"), u per move.
    Bounds {
        version: u64,
        layers: u32,
        horizon_fitness: f64,
        long_run_fitness: f64,
    },
    /// A config reload: back to the full CPU budget at once.
    Wake,
    Stop,
}

impl ToLearner {
    /// Whether the command ends the learner's pacing sleep: a new model version and a reload
    /// bring the full budget back at once (and a stop ends everything); the others are handled
    /// within the sleep.
    fn ends_sleep(&self) -> bool {
        matches!(
            self,
            ToLearner::NewModel { .. } | ToLearner::Wake | ToLearner::Stop
        )
    }
}

/// The learner's CPU budget: its full share, and the idle share it drops to while the active gait
/// is certified optimal (`None`: `learner.idle = "never"`).
#[derive(Copy, Clone, Debug)]
pub struct Budget {
    pub cpu_share: f64,
    pub idle_cpu_share: Option<f64>,
    pub max_generations_per_second: Option<f64>,
}

/// What the learner tells the rest of the daemon.
pub enum FromLearner {
    Published(Box<PublishedGait>),
    /// A model change was refused by the engine (it should not happen: the daemon validates).
    ModelRefused(String),
    /// The optimum or the idle state changed without a new gait: publish a status now.
    StatusChanged,
}

pub struct LearnerSnapshot {
    pub engine: EngineSnapshot,
    pub active: Option<PublishedGait>,
}

/// Progress for the status report, refreshed a few times a second.
#[derive(Clone, Debug, Default)]
pub struct Progress {
    pub generation: u64,
    pub generations_per_second: f64,
    pub best_fitness: f64,
    pub mean_fitness: f64,
    pub model_version: u64,
    pub active_generation: u64,
    pub active_fitness: f64,
    pub active_model_version: u64,
    pub active_source: GaitSource,
    /// The solver's figures of the current model and the gap to the active gait.
    pub optimum: OptimumStatus,
    /// Monotonic time of the last completed generation, for stall detection.
    pub last_step: Option<Instant>,
}

/// The running learner thread. Its command channel is made first ([`LearnerThread::channel`]) so
/// that the IPC handler can hold a sender before the thread exists; commands sent early wait in the
/// channel.
pub struct LearnerThread {
    commands: mpsc::Sender<ToLearner>,
    pub progress: Arc<Mutex<Progress>>,
    /// Set on stop: the CGA looks at it inside long operators, so a stop never waits for a
    /// generation, however large the configured sizes.
    stopping: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

pub fn unix_now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// How often progress is copied out for the status report.
const PROGRESS_EVERY: Duration = Duration::from_millis(200);

/// What the learner thread keeps besides the learner: the solver, and the idle state.
struct Anytime {
    solver: Option<SolverThread>,
    /// How long the solver took for the current model version.
    solve_ms: u64,
    budget: Budget,
    /// The learner runs at its idle share.
    idle: bool,
    /// After a reload the learner keeps its full budget at least until then.
    busy_until: Option<Instant>,
    /// The solver's bounds so far (version, horizon, long run), shown while it solves. Kept with
    /// their version: a model change refreshes the status before it asks for a new solve.
    bounds: Option<(u64, f64, f64)>,
}

/// How far the active gait is below `figure` (the optimum or a bound on it), u per move.
fn gap(figure: f64, learner: &Learner) -> f64 {
    if learner.active_fitness().is_finite() {
        figure - learner.active_fitness()
    } else {
        figure
    }
}

impl Anytime {
    fn optimum(&self, learner: &Learner) -> OptimumStatus {
        let mut status = OptimumStatus {
            learner_idle: self.idle,
            ..OptimumStatus::default()
        };
        if self.solver.is_none() {
            return status;
        }
        let Some(certificate) = learner.certificate() else {
            status.state = OptimumState::Solving;
            if let Some((version, horizon, long_run)) = self.bounds
                && version == learner.model_version()
            {
                status.model_version = version;
                status.horizon_fitness = horizon;
                status.long_run_fitness = long_run;
                status.gap = gap(horizon, learner);
            }
            return status;
        };
        status.state = if certificate.exact() {
            OptimumState::Exact
        } else {
            OptimumState::Bound
        };
        status.model_version = learner.model_version();
        status.horizon_fitness = certificate.horizon_fitness();
        status.long_run_fitness = certificate.long_run_fitness();
        status.gap = gap(status.horizon_fitness, learner);
        status.certified_optimal = learner.certified_optimal();
        status.solve_ms = self.solve_ms;
        status
    }

    /// Asks the solver for the certificate of the learner's current model.
    fn request(&mut self, learner: &Learner) {
        if let Some(solver) = &self.solver {
            self.solve_ms = 0;
            self.bounds = None;
            solver.solve(learner.engine().model().clone(), learner.model_version());
        }
    }

    /// Drops to the idle share once the gait is certified optimal, back to the full one when not;
    /// true when that changed.
    fn settle(&mut self, learner: &Learner, pacer: &mut Pacer) -> bool {
        if self.busy_until.is_some_and(|until| Instant::now() < until) {
            return false;
        }
        let idle = self.budget.idle_cpu_share.is_some() && learner.certified_optimal();
        if idle == self.idle {
            return false;
        }
        self.idle = idle;
        self.set_share(pacer);
        true
    }

    /// Back to the full budget at once, for at least one pacing slice.
    fn wake(&mut self, pacer: &mut Pacer) {
        self.idle = false;
        self.busy_until = Some(Instant::now() + gaitd::pacing::SLICE);
        self.set_share(pacer);
    }

    fn set_share(&self, pacer: &mut Pacer) {
        let share = match (self.idle, self.budget.idle_cpu_share) {
            (true, Some(idle)) => idle,
            _ => self.budget.cpu_share,
        };
        *pacer = Pacer::new(share, self.budget.max_generations_per_second);
    }
}

/// Progress as the learner stands now: every field from its current model version.
fn progress_now(learner: &Learner, anytime: &Anytime, generations_per_second: f64) -> Progress {
    let best = learner.engine().best();
    let fitnesses = learner.engine().fitnesses();
    let mean = if fitnesses.is_empty() {
        0.0
    } else {
        fitnesses.iter().sum::<f64>() / fitnesses.len() as f64
    };
    Progress {
        generation: learner.engine().generation(),
        generations_per_second,
        best_fitness: best.fitness,
        mean_fitness: mean,
        model_version: learner.model_version(),
        active_generation: learner.active().map_or(0, |a| a.generation),
        active_fitness: learner.active_fitness(),
        active_model_version: learner.active().map_or(0, |a| a.model_version),
        active_source: learner.active().map_or(GaitSource::Cga, |a| a.source),
        optimum: anytime.optimum(learner),
        last_step: Some(Instant::now()),
    }
}

impl LearnerThread {
    /// The command channel: the sender goes to whoever needs to reach the learner, the receiver
    /// to [`LearnerThread::spawn`].
    pub fn channel() -> (mpsc::Sender<ToLearner>, mpsc::Receiver<ToLearner>) {
        mpsc::channel()
    }

    /// Starts the learner, and with `solver` set its solver thread, which is asked for the
    /// current model's certificate at once.
    pub fn spawn(
        learner: Learner,
        budget: Budget,
        solver: Option<&SolverSettings>,
        commands: mpsc::Sender<ToLearner>,
        inbox: mpsc::Receiver<ToLearner>,
        events: tokio::sync::mpsc::UnboundedSender<FromLearner>,
    ) -> std::io::Result<LearnerThread> {
        let solver = solver
            .map(|settings| {
                SolverThread::spawn(
                    settings,
                    learner.engine().settings().moves,
                    commands.clone(),
                )
            })
            .transpose()?;
        let mut anytime = Anytime {
            solver,
            solve_ms: 0,
            budget,
            idle: false,
            busy_until: None,
            bounds: None,
        };
        let pacer = Pacer::new(budget.cpu_share, budget.max_generations_per_second);
        anytime.request(&learner);
        let progress = Arc::new(Mutex::new(Progress {
            last_step: None,
            ..progress_now(&learner, &anytime, 0.0)
        }));
        let shared = progress.clone();
        let stopping = Arc::new(AtomicBool::new(false));
        let stop_flag = stopping.clone();
        let mut worker = Worker {
            learner,
            anytime,
            pacer,
            events,
            progress: shared,
        };
        let thread = std::thread::Builder::new()
            .name("gaitd-learner".into())
            .spawn(move || {
                crate::solver_thread::lower_priority("learner");
                let mut window_start = Instant::now();
                let mut window_generations = 0u64;
                // The pacer is charged with all of this thread's CPU time, not only the
                // generations': commands, publications and progress cost CPU too, and the share
                // is a promise about the thread.
                let mut charged_until = thread_cpu_time();
                if let Some(first) = worker.learner.publish_if_none(unix_now_ns()) {
                    publish(&worker.events, first);
                }
                'run: loop {
                    // Commands first, so a new model never waits behind a generation.
                    loop {
                        match inbox.try_recv() {
                            Ok(command) => {
                                if !worker.handle(command) {
                                    break 'run;
                                }
                            }
                            Err(mpsc::TryRecvError::Empty) => break,
                            Err(mpsc::TryRecvError::Disconnected) => break 'run,
                        }
                    }

                    let started = Instant::now();
                    let stop = || stop_flag.load(Ordering::Relaxed);
                    let Some((summary, publication)) =
                        worker.learner.step_unless(unix_now_ns(), &stop)
                    else {
                        // Stopping: the generation was undone; answer what is still asked (the
                        // final checkpoint's snapshot) until told to stop.
                        while let Ok(command) = inbox.recv() {
                            if !worker.handle(command) {
                                break;
                            }
                        }
                        break 'run;
                    };
                    let generation_took = started.elapsed();
                    let settled = worker.anytime.settle(&worker.learner, &mut worker.pacer);
                    if let Some(gait) = publication {
                        refresh(&worker.progress, &worker.learner, &worker.anytime);
                        publish(&worker.events, gait);
                    } else if settled {
                        refresh(&worker.progress, &worker.learner, &worker.anytime);
                        let _ = worker.events.send(FromLearner::StatusChanged);
                    }
                    window_generations += 1;
                    let window = window_start.elapsed();
                    if window >= PROGRESS_EVERY {
                        let mut progress = worker
                            .progress
                            .lock()
                            .unwrap_or_else(|poisoned| poisoned.into_inner());
                        progress.generation = summary.generation;
                        progress.generations_per_second =
                            window_generations as f64 / window.as_secs_f64();
                        progress.best_fitness = summary.best_fitness;
                        progress.mean_fitness = summary.mean_fitness;
                        progress.model_version = worker.learner.model_version();
                        if let Some(active) = worker.learner.active() {
                            progress.active_generation = active.generation;
                            progress.active_model_version = active.model_version;
                        }
                        progress.active_fitness = worker.learner.active_fitness();
                        progress.active_source = worker
                            .learner
                            .active()
                            .map_or(GaitSource::Cga, |a| a.source);
                        progress.optimum = worker.anytime.optimum(&worker.learner);
                        progress.last_step = Some(Instant::now());
                        window_start = Instant::now();
                        window_generations = 0;
                    }
                    let used = match (thread_cpu_time(), charged_until) {
                        (Some(now), Some(before)) => {
                            charged_until = Some(now);
                            now.saturating_sub(before)
                        }
                        _ => generation_took,
                    };
                    if let Some(sleep) = worker.pacer.after_step(used) {
                        // Sleep on the inbox. A model change or a reload ends the sleep (the
                        // full budget returns at once); any other command is handled and the
                        // sleep goes on to its end, so the CPU share and the generation cap hold
                        // however often checkpoints, certificates and interim gaits arrive (a
                        // checkpoint every 0.5 s used to make a 0.05/s cap 2 generations a
                        // second).
                        let until = Instant::now() + sleep;
                        loop {
                            let left = until.saturating_duration_since(Instant::now());
                            if left.is_zero() {
                                break;
                            }
                            match inbox.recv_timeout(left) {
                                Ok(command) => {
                                    let wakes = command.ends_sleep();
                                    if !worker.handle(command) {
                                        break 'run;
                                    }
                                    if wakes {
                                        break;
                                    }
                                }
                                Err(RecvTimeoutError::Timeout) => break,
                                Err(RecvTimeoutError::Disconnected) => break 'run,
                            }
                        }
                    }
                }
            })?;
        Ok(LearnerThread {
            commands,
            progress,
            stopping,
            thread: Some(thread),
        })
    }

    /// Stops the thread and waits for it (a generation takes well under a millisecond).
    /// False once the thread has ended on its own (a panic in the CGA).
    pub fn is_alive(&self) -> bool {
        self.thread
            .as_ref()
            .is_some_and(|thread| !thread.is_finished())
    }

    /// Asks the thread to stop and waits for it (it stops within a generation).
    pub fn stop(self) {
        drop(self);
    }

    /// Ends the generation under way (undone, so the engine stays whole) and stops stepping; the
    /// thread still answers commands, such as the final checkpoint's snapshot, until `stop`.
    pub fn begin_stop(&self) {
        self.stopping.store(true, Ordering::Relaxed);
    }
}

fn publish(events: &tokio::sync::mpsc::UnboundedSender<FromLearner>, gait: PublishedGait) {
    let _ = events.send(FromLearner::Published(Box::new(gait)));
}

/// Copies the learner's state into the shared progress, keeping the measured rate.
fn refresh(progress: &Mutex<Progress>, learner: &Learner, anytime: &Anytime) {
    let mut progress = progress.lock().unwrap_or_else(|p| p.into_inner());
    let rate = progress.generations_per_second;
    *progress = progress_now(learner, anytime, rate);
}

/// What the learner thread owns: the learner, its anytime state and pacer, and where it reports.
struct Worker {
    learner: Learner,
    anytime: Anytime,
    pacer: Pacer,
    events: tokio::sync::mpsc::UnboundedSender<FromLearner>,
    progress: Arc<Mutex<Progress>>,
}

impl Worker {
    /// Carries out one command; false when the thread should stop.
    fn handle(&mut self, command: ToLearner) -> bool {
        let Worker {
            learner,
            anytime,
            pacer,
            events,
            progress,
        } = self;
        handle(learner, anytime, pacer, command, events, progress)
    }
}

/// [`Worker::handle`], on the worker's fields.
fn handle(
    learner: &mut Learner,
    anytime: &mut Anytime,
    pacer: &mut Pacer,
    command: ToLearner,
    events: &tokio::sync::mpsc::UnboundedSender<FromLearner>,
    progress: &Mutex<Progress>,
) -> bool {
    match command {
        ToLearner::Stop => return false,
        ToLearner::Wake => {
            anytime.wake(pacer);
            refresh(progress, learner, anytime);
        }
        ToLearner::Certified {
            certificate,
            version,
            solve_ms,
        } => {
            let offered = learner.offer(*certificate, version, unix_now_ns());
            if offered.stale {
                return true;
            }
            anytime.solve_ms = solve_ms;
            tracing::info!(
                model_version = version,
                generation = learner.engine().generation(),
                adopted = offered.adopted,
                published = offered.publication.is_some(),
                certified_optimal = learner.certified_optimal(),
                "certificate taken by the learner"
            );
            anytime.settle(learner, pacer);
            refresh(progress, learner, anytime);
            match offered.publication {
                Some(gait) => publish(events, gait),
                None => {
                    let _ = events.send(FromLearner::StatusChanged);
                }
            }
        }
        ToLearner::Interim {
            gait,
            version,
            layers,
            fitness,
        } => {
            let offered = learner.offer_interim(*gait, version, unix_now_ns());
            if offered.stale {
                return true;
            }
            tracing::info!(
                model_version = version,
                generation = learner.engine().generation(),
                layers,
                fitness,
                adopted = offered.adopted,
                published = offered.publication.is_some(),
                "interim gait taken by the learner"
            );
            if let Some(gait) = offered.publication {
                refresh(progress, learner, anytime);
                publish(events, gait);
            }
        }
        ToLearner::Bounds {
            version,
            layers,
            horizon_fitness,
            long_run_fitness,
        } => {
            if version == learner.model_version() && learner.certificate().is_none() {
                tracing::debug!(
                    model_version = version,
                    layers,
                    horizon_fitness,
                    long_run_fitness,
                    "bounds while solving"
                );
                anytime.bounds = Some((version, horizon_fitness, long_run_fitness));
                refresh(progress, learner, anytime);
            }
        }
        ToLearner::NewModel {
            capabilities,
            weights,
            version,
        } => {
            let changed = Model::with_weights(&capabilities, weights)
                .map_err(|e| e.to_string())
                .and_then(|model| {
                    learner
                        .change_model(model, version, unix_now_ns())
                        .map_err(|e| e.to_string())
                });
            match changed {
                Ok(publication) => {
                    anytime.wake(pacer);
                    // Progress first, so the status published with this gait is all of the new
                    // model version (its optimum: solving).
                    refresh(progress, learner, anytime);
                    if let Some(gait) = publication {
                        publish(events, gait);
                    }
                    // After the gait: handing the solver its copy of the model (tables of up to a
                    // few MiB) is no part of the update's latency.
                    anytime.request(learner);
                }
                Err(error) => {
                    let _ = events.send(FromLearner::ModelRefused(error));
                }
            }
        }
        ToLearner::Snapshot(reply) => {
            let _ = reply.send(LearnerSnapshot {
                engine: learner.snapshot(),
                active: learner.active().cloned(),
            });
        }
    }
    true
}

impl Drop for LearnerThread {
    fn drop(&mut self) {
        self.stopping.store(true, Ordering::Relaxed);
        let _ = self.commands.send(ToLearner::Stop);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The calling thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`); `None` where the clock is missing,
/// and the learner then charges its pacer with each generation's wall time alone.
fn thread_cpu_time() -> Option<Duration> {
    nix::time::clock_gettime(nix::time::ClockId::CLOCK_THREAD_CPUTIME_ID)
        .ok()
        .map(Duration::from)
}

//! The certified solver's own thread: for each model version the learner hands it, computes the
//! certificate (`gaitd::anytime::certify`: the exact 100-move and long-run optima with witnesses,
//! or bounds) and hands it back to the learner's inbox, with the interim gaits before it. A model
//! that scores as one certified before is answered from a cache at once. A newer version cancels
//! the computation under way at its next stop-hook call (about a millisecond of work); the hook
//! also keeps the thread's CPU share, and the thread runs at a lower scheduling priority than the
//! rest of the daemon, so the streamer and the IPC thread always come first.

use crate::learner_thread::ToLearner;
use gaitd::anytime::{CACHED_CERTIFICATES, CertificateCache, SolverSettings, certify};
use gaitd::model::Model;
use gaitd::model::optimum::{OptimumError, OptimumLimits, Progress};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, mpsc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tracing::{debug, info, warn};

/// Niceness added to the solver's thread (and its pass workers, which inherit it).
const NICENESS: i32 = 10;

/// Work accumulated before the pacing hook sleeps (as the learner's `pacing::SLICE`).
const SLICE: Duration = Duration::from_millis(20);

/// Longest single sleep of the pacing hook, so a cancellation is seen within it.
const SLEEP_STEP: Duration = Duration::from_millis(10);

struct Request {
    model: Box<Model>,
    version: u64,
}

/// The running solver thread; dropping it cancels the computation and joins it.
pub struct SolverThread {
    requests: Option<mpsc::Sender<Request>>,
    /// The newest version asked for: the computation of any other one is abandoned.
    latest: Arc<AtomicU64>,
    stopping: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

thread_local! {
    /// This thread's work since its last sleep, and when the hook last ran.
    static WORKED: Cell<(Option<Instant>, Duration)> = const { Cell::new((None, Duration::ZERO)) };
}

/// Sleeps as long as `share` of one core requires after the work done on this thread since the
/// last call, in steps, returning early once `cancelled` says so.
fn keep_share(share: f64, cancelled: &dyn Fn() -> bool) {
    if share >= 1.0 {
        return;
    }
    WORKED.with(|cell| {
        let (since, worked) = cell.get();
        let now = Instant::now();
        let worked = worked + since.map_or(Duration::ZERO, |since| now - since);
        if worked < SLICE {
            cell.set((Some(now), worked));
            return;
        }
        let mut sleep = worked.div_f64(share).saturating_sub(worked);
        while !sleep.is_zero() && !cancelled() {
            let step = sleep.min(SLEEP_STEP);
            std::thread::sleep(step);
            sleep -= step;
        }
        cell.set((Some(Instant::now()), Duration::ZERO));
    });
}

/// Lowers the calling thread's scheduling priority by 10 nice steps (Linux: niceness is per
/// thread). The learner and the solver both call it: they are background work, while a client's
/// reply and the robot's tick are latency-bound (docs/performance.md, "IPC latency"). Raising
/// nice needs no privilege; a failure only costs latency, so it is logged.
pub fn lower_priority(thread: &str) {
    // SAFETY: gettid and setpriority take plain integers and touch only this thread's priority.
    let result = unsafe {
        let tid = libc::gettid();
        let current = libc::getpriority(libc::PRIO_PROCESS, tid as libc::id_t);
        libc::setpriority(libc::PRIO_PROCESS, tid as libc::id_t, current + NICENESS)
    };
    if result != 0 {
        warn!(
            error = %std::io::Error::last_os_error(),
            thread,
            "could not lower the thread's priority"
        );
    }
}

impl SolverThread {
    /// Starts the thread; certificates go to `learner` as `ToLearner::Certified`.
    pub fn spawn(
        settings: &SolverSettings,
        moves: u32,
        learner: mpsc::Sender<ToLearner>,
    ) -> std::io::Result<SolverThread> {
        let (requests, inbox) = mpsc::channel::<Request>();
        let latest = Arc::new(AtomicU64::new(0));
        let stopping = Arc::new(AtomicBool::new(false));
        let limits = OptimumLimits {
            threads: settings.threads,
            ..OptimumLimits::default()
        };
        let share = settings.cpu_share;
        let (latest_in, stopping_in) = (latest.clone(), stopping.clone());
        let thread = std::thread::Builder::new()
            .name("gaitd-solver".into())
            .spawn(move || {
                lower_priority("solver");
                let mut cache = CertificateCache::new(CACHED_CERTIFICATES);
                while let Ok(mut request) = inbox.recv() {
                    // Only the newest request matters.
                    while let Ok(newer) = inbox.try_recv() {
                        request = newer;
                    }
                    let version = request.version;
                    let cancelled = || {
                        stopping_in.load(Ordering::Relaxed)
                            || latest_in.load(Ordering::Relaxed) != version
                    };
                    if cancelled() {
                        continue;
                    }
                    if let Some(certificate) = cache.get(&request.model, moves) {
                        info!(
                            model_version = version,
                            exact = certificate.exact(),
                            optimum = certificate.horizon_fitness(),
                            "certified optimum from the cache (a model certified before)"
                        );
                        let _ = learner.send(ToLearner::Certified {
                            certificate: Box::new(certificate),
                            version,
                            solve_ms: 0,
                        });
                        continue;
                    }
                    WORKED.with(|cell| cell.set((None, Duration::ZERO)));
                    let stop = || {
                        keep_share(share, &cancelled);
                        cancelled()
                    };
                    let started = Instant::now();
                    // Each interim gait and each tighter bound go to the learner at once: they are
                    // all the robot and the status have from the solver until the certificate,
                    // seconds later on large graphs.
                    let mut progress = |progress: Progress| {
                        if cancelled() {
                            return;
                        }
                        let _ = learner.send(match progress {
                            Progress::Interim(interim) => {
                                debug!(
                                    model_version = version,
                                    layers = interim.layers,
                                    fitness = interim.evaluation.fitness(),
                                    after_ms = started.elapsed().as_millis() as u64,
                                    "interim gait"
                                );
                                ToLearner::Interim {
                                    gait: Box::new(interim.gait),
                                    version,
                                    layers: interim.layers,
                                    fitness: interim.evaluation.fitness(),
                                }
                            }
                            Progress::Bound(bound) => ToLearner::Bounds {
                                version,
                                layers: bound.layers,
                                horizon_fitness: bound.horizon.fitness(),
                                long_run_fitness: bound.long_run.fitness(),
                            },
                        });
                    };
                    match certify(&request.model, moves, &limits, &stop, Some(&mut progress)) {
                        Ok(certificate) => {
                            let solve_ms = started.elapsed().as_millis() as u64;
                            info!(
                                model_version = version,
                                exact = certificate.exact(),
                                optimum = certificate.horizon_fitness(),
                                long_run = certificate.long_run_fitness(),
                                solve_ms,
                                "certified optimum computed"
                            );
                            cache.insert(&request.model, moves, certificate.clone());
                            let _ = learner.send(ToLearner::Certified {
                                certificate: Box::new(certificate),
                                version,
                                solve_ms,
                            });
                        }
                        Err(OptimumError::Stopped) => {
                            debug!(model_version = version, "solver cancelled");
                        }
                        Err(error) => {
                            warn!(model_version = version, %error, "the solver failed");
                        }
                    }
                }
            })?;
        Ok(SolverThread {
            requests: Some(requests),
            latest,
            stopping,
            thread: Some(thread),
        })
    }

    /// Asks for the certificate of `model`, version `version`, cancelling the one under way.
    pub fn solve(&self, model: Model, version: u64) {
        self.latest.store(version, Ordering::Relaxed);
        if let Some(requests) = &self.requests {
            let _ = requests.send(Request {
                model: Box::new(model),
                version,
            });
        }
    }
}

impl Drop for SolverThread {
    fn drop(&mut self) {
        self.stopping.store(true, Ordering::Relaxed);
        drop(self.requests.take());
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

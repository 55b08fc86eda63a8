//! `gaitd bench streamer`: tick lateness and drift of the real streaming thread (monotonic clock,
//! absolute deadlines) playing the tripod on the simulated robot, optionally while load threads
//! evaluating random gaits on the model saturate every core, as the learner would.

use anyhow::{Context, Result};
use gaitd::activation::Activation;
use gaitd::body::BodyPlan;
use gaitd::capabilities::Capabilities;
use gaitd::gait::reference;
use gaitd::guard::GuardLimits;
use gaitd::link::clock::monotonic_now_ns;
use gaitd::link::settings::{ReconnectPolicy, StreamerSettings};
use gaitd::link::sim::SimRobot;
use gaitd::link::{LinkError, RobotDriver, Streamer};
use gaitd::model::{MOVES_PER_EVALUATION, Model};
use gaitd::published::DriverState;
use rand::{Rng, SeedableRng};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::time::Duration;

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    target: Target,
}

#[derive(clap::Subcommand)]
enum Target {
    /// Streamer tick lateness (p50/p99/max) and drift over a run.
    Streamer(StreamerArgs),
    /// Recovery of each anytime-learning policy after a leg is damaged.
    Adaptation(crate::bench_adapt::AdaptationArgs),
    /// kill -9 the daemon at random moments; count acknowledged updates lost after restarts.
    Crash(crate::bench_reliability::CrashArgs),
    /// A long run of the daemon: resident memory, descriptors, threads and late ticks.
    Soak(crate::bench_reliability::SoakArgs),
    /// IPC latency (p50/p99/max) of a real daemon with a busy learner: request-reply and
    /// measurement-to-new-gait.
    Ipc(crate::bench_ipc::IpcArgs),
    /// Mutated config, capability, gait and checkpoint files fed to the real parsers: accepted,
    /// rejected and panicking inputs per kind.
    Inputs(crate::bench_inputs::InputsArgs),
    /// Wall-clock recovery of a real daemon from a catalogue of damage measurements: to 95 %,
    /// 99 %, 100 % of the new 100-move optimum and to certified; learner CPU after convergence.
    Recovery(crate::bench_recovery::RecoveryArgs),
}

#[derive(clap::Args)]
struct StreamerArgs {
    /// Length of the run.
    #[arg(long, default_value_t = 60)]
    seconds: u64,
    /// Saturate every core with model evaluations of random gaits while streaming.
    #[arg(long)]
    load: bool,
    /// Also run the daemon's certified solver on the six-legged model over and over (its thread
    /// at the daemon solver's priority and `[solver]` defaults), as after a stream of measurements.
    #[arg(long)]
    solver: bool,
    /// Tick period.
    #[arg(long, default_value_t = 100)]
    period_ms: u64,
    /// SCHED_FIFO priority for the streamer thread (as `[streamer] realtime_priority`, same
    /// default); 0 = normal scheduling.
    #[arg(long, default_value_t = gaitd::link::settings::DEFAULT_REALTIME_PRIORITY)]
    rt_priority: u8,
    /// Wake this long before each deadline and busy-wait the rest (as `[streamer] spin_us`,
    /// same default, at most a quarter of the period).
    #[arg(long, default_value_t = gaitd::link::settings::DEFAULT_SPIN_US)]
    spin_us: u64,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

/// The simulated robot, with the monotonic time of every write kept in a preallocated,
/// lock-free array (the harness must not allocate in the loop it measures).
struct Timestamped {
    robot: SimRobot,
    times: Arc<[AtomicU64]>,
    len: Arc<AtomicUsize>,
}

impl RobotDriver for Timestamped {
    fn name(&self) -> &str {
        self.robot.name()
    }
    fn state(&self) -> DriverState {
        self.robot.state()
    }
    fn activation_bits(&self) -> u32 {
        self.robot.activation_bits()
    }
    fn write(&mut self, activation: Activation) -> Result<(), LinkError> {
        let now = monotonic_now_ns();
        let i = self.len.load(Ordering::Relaxed);
        if i < self.times.len() {
            self.times[i].store(now, Ordering::Relaxed);
            self.len.store(i + 1, Ordering::Release);
        }
        self.robot.write(activation)
    }
    fn reconnect(&mut self) -> Result<(), LinkError> {
        self.robot.reconnect()
    }
}

pub fn run(args: Args) -> Result<ExitCode> {
    match args.target {
        Target::Streamer(args) => streamer(args),
        Target::Adaptation(args) => crate::bench_adapt::run(args),
        Target::Crash(args) => crate::bench_reliability::crash(args),
        Target::Soak(args) => crate::bench_reliability::soak(args),
        Target::Ipc(args) => crate::bench_ipc::run(args),
        Target::Inputs(args) => crate::bench_inputs::run(args),
        Target::Recovery(args) => crate::bench_recovery::run(args),
    }
}

/// One learner-like worker: evaluates random six-legged gaits until told to stop.
/// The daemon's solver thread without the daemon: certificates of the six-legged model, one
/// after another, until `stop`, on the daemon's default number of pass workers. Six legs: on
/// model version 2 they are the largest exact solve at the defaults (eight legs get bounds at
/// once, which would leave the cores idle).
fn solver_worker(stop: Arc<AtomicBool>, solves: Arc<AtomicU64>) {
    crate::solver_thread::lower_priority("bench solver");
    let model = Model::new(&Capabilities::defaults(BodyPlan::Six)).expect("the default model");
    let limits = gaitd::model::optimum::OptimumLimits {
        threads: gaitd::anytime::SolverSettings::default().threads,
        ..Default::default()
    };
    let moves = gaitd::model::MOVES_PER_EVALUATION;
    while !stop.load(Ordering::Relaxed) {
        let stopped = || stop.load(Ordering::Relaxed);
        if gaitd::anytime::certify(&model, moves, &limits, &stopped, None).is_ok() {
            solves.fetch_add(1, Ordering::Relaxed);
        }
    }
}

fn load_worker(model: Model, seed: u64, stop: Arc<AtomicBool>, done: Arc<AtomicU64>) {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let mask = BodyPlan::Six.activation_mask();
    let mut start = vec![Activation(0); 4];
    let mut iterative = vec![Activation(0); 8];
    let mut sink = 0i64;
    while !stop.load(Ordering::Relaxed) {
        for a in start.iter_mut().chain(iterative.iter_mut()) {
            *a = Activation(rng.next_u32() as u16 & mask);
        }
        sink = sink.wrapping_add(
            model
                .evaluate_naive(&start, &iterative, MOVES_PER_EVALUATION, 0)
                .total_ticks,
        );
        done.fetch_add(1, Ordering::Relaxed);
    }
    std::hint::black_box(sink);
}

fn streamer(args: StreamerArgs) -> Result<ExitCode> {
    anyhow::ensure!(args.seconds >= 1, "--seconds must be at least 1");
    anyhow::ensure!(
        (1..=10_000).contains(&args.period_ms),
        "--period-ms {} must be between 1 and 10000",
        args.period_ms
    );
    let period = Duration::from_millis(args.period_ms);
    // As the streamer does: never spin more than a quarter of the period.
    let args = StreamerArgs {
        spin_us: args.spin_us.min(args.period_ms * 1000 / 4),
        ..args
    };
    let model = Model::new(&Capabilities::defaults(BodyPlan::Six)).context("building the model")?;
    let capacity = (args.seconds * 1000 / args.period_ms + 64) as usize;
    let times: Arc<[AtomicU64]> = (0..capacity).map(|_| AtomicU64::new(0)).collect();
    let len = Arc::new(AtomicUsize::new(0));
    let (robot, sim) = SimRobot::new(model.clone());

    let stop_load = Arc::new(AtomicBool::new(false));
    let evaluations = Arc::new(AtomicU64::new(0));
    let load_threads = if args.load {
        std::thread::available_parallelism().map_or(2, |n| n.get())
    } else {
        0
    };
    let workers: Vec<_> = (0..load_threads)
        .map(|i| {
            let (model, stop, done) = (model.clone(), stop_load.clone(), evaluations.clone());
            std::thread::Builder::new()
                .name(format!("bench-load-{i}"))
                .spawn(move || load_worker(model, 0x5eed + i as u64, stop, done))
                .context("starting a load thread")
        })
        .collect::<Result<_>>()?;
    let solves = Arc::new(AtomicU64::new(0));
    let solver = args
        .solver
        .then(|| {
            let (stop, solves) = (stop_load.clone(), solves.clone());
            std::thread::Builder::new()
                .name("gaitd-solver".into())
                .spawn(move || solver_worker(stop, solves))
                .context("starting the solver thread")
        })
        .transpose()?;

    let settings = StreamerSettings {
        period,
        realtime_priority: (args.rt_priority > 0).then_some(args.rt_priority),
        spin: Duration::from_micros(args.spin_us),
        ..StreamerSettings::default()
    };
    let driver = Timestamped {
        robot,
        times: times.clone(),
        len: len.clone(),
    };
    let (mut sender, handle) = Streamer::spawn(
        &settings,
        ReconnectPolicy::default(),
        GuardLimits::default(),
        driver,
    )?;
    sender.publish(reference::tripod())?;
    std::thread::sleep(Duration::from_secs(args.seconds));
    let stats = handle.stop()?;
    stop_load.store(true, Ordering::Relaxed);
    for worker in workers {
        let _ = worker.join();
    }
    if let Some(solver) = solver {
        let _ = solver.join();
    }
    let solves = solves.load(Ordering::Relaxed);

    // Drift: each write's offset from the grid (first write + k * period); compare the start of
    // the run with its end. Absolute deadlines make this zero up to wake-up jitter.
    let n = len.load(Ordering::Acquire);
    let stamps: Vec<u64> = times[..n]
        .iter()
        .map(|t| t.load(Ordering::Relaxed))
        .collect();
    anyhow::ensure!(n >= 3, "only {n} ticks were written");
    let p = period.as_nanos() as i128;
    let offsets: Vec<i128> = stamps
        .iter()
        .map(|&t| {
            let since = (t - stamps[0]) as i128;
            since - (since + p / 2) / p * p
        })
        .collect();
    let slots = ((stamps[n - 1] - stamps[0]) as i128 + p / 2) / p;
    // Medians of the first and last tenth, so that a few late wake-ups do not pose as drift.
    let tenth = (n / 10).max(1);
    let median = |xs: &[i128]| {
        let mut sorted = xs.to_vec();
        sorted.sort_unstable();
        sorted[sorted.len() / 2] as f64
    };
    let drift_us = (median(&offsets[n - tenth..]) - median(&offsets[..tenth])) / 1000.0;
    let elapsed_s = (stamps[n - 1] - stamps[0]) as f64 / 1e9;
    let evaluations_per_s = evaluations.load(Ordering::Relaxed) as f64 / args.seconds as f64;
    let walked = sim.snapshot();

    if args.json {
        let report = serde_json::json!({
            "seconds": args.seconds,
            "period_ms": args.period_ms,
            "load_threads": load_threads,
            "load_evaluations_per_second": evaluations_per_s,
            "solver": args.solver,
            "eight_legged_certificates": solves,
            "rt_priority": args.rt_priority,
            "spin_us": args.spin_us,
            "stats": stats,
            "slots": slots,
            "drift_us": drift_us,
            "elapsed_s": elapsed_s,
            "sim": walked,
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "streamer: {} s at {} ms, load: {}{}, SCHED_FIFO: {}, spin {} us",
        args.seconds,
        args.period_ms,
        if load_threads > 0 {
            format!("{load_threads} threads, {evaluations_per_s:.0} gait evaluations/s")
        } else {
            "none".into()
        },
        if args.solver {
            format!(", solver: {solves} six-legged certificates")
        } else {
            String::new()
        },
        if args.rt_priority > 0 {
            args.rt_priority.to_string()
        } else {
            "off".into()
        },
        args.spin_us
    );
    println!(
        "ticks sent {}, late (> {} us) {}, missed {}, write errors {}, guard trips {}",
        stats.ticks_sent,
        settings.late_threshold.as_micros(),
        stats.late_ticks,
        stats.missed_ticks,
        stats.write_errors,
        stats.guard_trips
    );
    println!(
        "lateness p50 {} us, p99 {} us, max {} us",
        stats.lateness_p50_us, stats.lateness_p99_us, stats.lateness_max_us
    );
    println!(
        "drift {drift_us:+.1} us over {elapsed_s:.1} s (median offset from the grid, last tenth of \
         the ticks minus first tenth); {slots} periods between the first and last write = {} \
         writes - 1 + {} missed",
        n, stats.missed_ticks
    );
    println!(
        "sim: {} moves, {:.1} u walked, fitness {:.3} u/move",
        walked.moves,
        walked.distance,
        walked.score / walked.moves.max(1) as f64
    );
    Ok(ExitCode::SUCCESS)
}

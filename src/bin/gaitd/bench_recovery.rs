//! `gaitd bench recovery`: anytime learning measured in wall-clock time on a real daemon (this
//! binary's `run`, the simulated robot, its own state directory, iceoryx2 root path and prefix).
//! It lets the daemon converge on the healthy robot, measures the learner's CPU use in the next
//! minute, then sends a catalogue of damage measurements over IPC and times, from each request,
//! the first published gait reaching 95 %, 99 % and 100 % of the damaged model's 100-move optimum
//! (computed here, offline, with the same solver) and the moment the daemon's status says the
//! gait is certified optimal. `--solver off` runs the CGA-only daemon for comparison
//! (docs/anytime.md).

use crate::bench_ipc::{BenchDaemon, Switch};
use anyhow::{Result, bail};
use gaitd::body::BodyPlan;
use gaitd::capabilities::{Capabilities, LegCapabilities, LegPatch, LegPatches};
use gaitd::ipc::{IpcClient, IpcClientError};
use gaitd::model::optimum::{OptimumLimits, solve_horizon};
use gaitd::model::{MOVES_PER_EVALUATION, Model};
use rand::{RngExt, SeedableRng};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct RecoveryArgs {
    /// Body plan: 6 or 8 legs.
    #[arg(long, default_value_t = 6)]
    legs: u64,
    /// `on`: the daemon's certified solver runs (the default); `off`: the CGA alone.
    #[arg(long, value_enum, default_value_t = Switch::On)]
    solver: Switch,
    /// The daemon's `[solver] threads` (workers per solver pass); default: the shipped default.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=64))]
    solver_threads: Option<u64>,
    /// Seconds after convergence over which the learner's CPU use is measured.
    #[arg(long, default_value_t = 60.0)]
    idle_seconds: f64,
    /// Longest wait, per damage, for the certified (or, CGA only, 100 %) gait.
    #[arg(long, default_value_t = 30.0)]
    case_seconds: f64,
    /// Seed of the daemon's CGA and of the random re-measurement.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Run only the damages whose name contains this.
    #[arg(long)]
    only: Option<String>,
    /// The gaitd binary to run as the daemon (default: this one).
    #[arg(long)]
    daemon: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

/// One damage of the catalogue: its name and the per-leg patches it sends.
struct Damage {
    name: String,
    patches: LegPatches,
}

fn catalogue(plan: BodyPlan, seed: u64) -> Vec<Damage> {
    let legs = plan.legs();
    let disabled = LegPatch::from_full(&LegCapabilities::disabled());
    let one = |leg: usize, patch: LegPatch| {
        let mut patches = LegPatches::default();
        patches.0[leg] = patch;
        patches
    };
    let hind = legs - 2;
    let mut damages = vec![
        ("front leg 0 disabled".to_string(), one(0, disabled)),
        ("middle leg 2 disabled".to_string(), one(2, disabled)),
        (format!("hind leg {hind} disabled"), one(hind, disabled)),
        (
            "leg 0 stroke halved".to_string(),
            one(
                0,
                LegPatch {
                    max_back: Some(gaitd::capabilities::DEFAULT_MAX_BACK / 2.0),
                    ..LegPatch::default()
                },
            ),
        ),
        (
            "leg 0 horizontal rate halved".to_string(),
            one(
                0,
                LegPatch {
                    horizontal_rate: Some(gaitd::capabilities::DEFAULT_HORIZONTAL_RATE / 2.0),
                    ..LegPatch::default()
                },
            ),
        ),
    ];
    if plan == BodyPlan::Eight {
        let mut patches = LegPatches::default();
        patches.0[0] = disabled;
        patches.0[7] = disabled;
        damages.push(("legs 0 and 7 disabled".to_string(), patches));
    }
    // Every leg re-measured within +-20 % (to 0.1 u), reproducibly from the seed.
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut within = |nominal: f64| (nominal * rng.random_range(0.8..=1.2) * 10.0).round() / 10.0;
    let mut patches = LegPatches::default();
    for patch in &mut patches.0[..legs] {
        *patch = LegPatch {
            max_up: Some(within(gaitd::capabilities::DEFAULT_MAX_UP)),
            max_back: Some(within(gaitd::capabilities::DEFAULT_MAX_BACK)),
            vertical_rate: Some(within(gaitd::capabilities::DEFAULT_VERTICAL_RATE)),
            horizontal_rate: Some(within(gaitd::capabilities::DEFAULT_HORIZONTAL_RATE)),
            ..LegPatch::default()
        };
    }
    damages.push(("every leg re-measured +-20 %".to_string(), patches));
    damages
        .into_iter()
        .map(|(name, patches)| Damage { name, patches })
        .collect()
}

/// CPU time (user and system) in a `/proc/.../stat` file.
fn stat_cpu(stat: &str) -> Duration {
    let ticks_per_second = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as f64;
    // Fields after the parenthesised name: state is field 3, utime 14 and stime 15.
    let rest = stat.rsplit_once(')').map_or("", |(_, rest)| rest);
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11).and_then(|f| f.parse().ok()).unwrap_or(0.0);
    let stime: f64 = fields.get(12).and_then(|f| f.parse().ok()).unwrap_or(0.0);
    Duration::from_secs_f64((utime + stime) / ticks_per_second)
}

/// CPU time of the daemon's live threads whose name `counts`.
fn thread_cpu(pid: u32, counts: impl Fn(&str) -> bool) -> Result<Duration> {
    let mut total = Duration::ZERO;
    for entry in std::fs::read_dir(format!("/proc/{pid}/task"))? {
        let task = entry?.path();
        let comm = std::fs::read_to_string(task.join("comm")).unwrap_or_default();
        if !counts(comm.trim()) {
            continue;
        }
        total += stat_cpu(&std::fs::read_to_string(task.join("stat"))?);
    }
    Ok(total)
}

/// CPU time of the solver: the pass workers it starts (scoped threads, gone from
/// `/proc/PID/task` once a pass ends) count in the process's total, so it is that total less
/// every live thread but the solver's own. A thread of another kind that ended (an idle tokio
/// blocking thread) would count here too; they do next to no work.
fn solver_cpu_time(pid: u32) -> Result<Duration> {
    let process = stat_cpu(&std::fs::read_to_string(format!("/proc/{pid}/stat"))?);
    Ok(process.saturating_sub(thread_cpu(pid, |name| name != "gaitd-solver")?))
}

/// The daemon's peak resident set (VmHWM), in KiB.
fn peak_rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|line| line.strip_prefix("VmHWM:"))
        .and_then(|value| value.trim().trim_end_matches("kB").trim().parse().ok())
}

/// What one damage (or the healthy start) took.
#[derive(Clone, Debug, Default, serde::Serialize)]
struct Recovery {
    name: String,
    /// The damaged model's exact 100-move optimum (`None`: too large to solve exactly here).
    optimum: Option<f64>,
    /// Milliseconds from the request to the publication of the first gait reaching the fraction.
    to_95_ms: Option<f64>,
    to_99_ms: Option<f64>,
    to_100_ms: Option<f64>,
    /// Milliseconds from the request until a status said `certified_optimal`.
    certified_ms: Option<f64>,
    /// Where the gait reaching 100 % came from.
    source_at_100: Option<String>,
    /// What the daemon's solver reported for the new version: `exact` or `bound`, its figure
    /// and how long it took (its own clock, at its CPU share and priority).
    solver_state: Option<String>,
    solver_figure: Option<f64>,
    solve_ms: Option<u64>,
    /// The best fraction of the optimum a published gait reached within the case's time.
    best_fraction: f64,
    /// Milliseconds from the measurement that repairs the damage (the healthy robot again) until
    /// a status said `certified_optimal`: the solver's cache answers for a model certified before.
    repaired_certified_ms: Option<f64>,
}

fn optimum_of(caps: &Capabilities) -> Result<Option<i64>> {
    let model = Model::new(caps)?;
    let limits = OptimumLimits {
        threads: 1,
        ..OptimumLimits::default()
    };
    Ok(solve_horizon(&model, MOVES_PER_EVALUATION, &limits)?
        .ok()
        .map(|horizon| horizon.evaluation.total_ticks))
}

/// Sends `patches` (one request, one model version) and follows gaits and status until the gait
/// is certified (or, without the solver, reaches 100 %) or `limit` passes.
fn measure(
    client: &mut IpcClient,
    plan: BodyPlan,
    name: &str,
    patches: LegPatches,
    target: &Capabilities,
    solver: bool,
    limit: Duration,
) -> Result<Recovery> {
    let optimum_ticks = optimum_of(target)?;
    let ticks_per_fitness = (MOVES_PER_EVALUATION as i64 * gaitd::model::TICKS_PER_UNIT) as f64;
    let optimum = optimum_ticks.map(|ticks| ticks as f64 / ticks_per_fitness);
    let sent_unix = crate::learner_thread::unix_now_ns();
    let sent = Instant::now();
    let reply = client.update_legs(plan, patches, Duration::from_secs(5))?;
    if let Err(rejection) = &reply.outcome {
        bail!("the daemon refused {name}: {rejection}");
    }
    let version = reply.model_version;
    let mut result = Recovery {
        name: name.to_string(),
        optimum,
        ..Recovery::default()
    };
    let deadline = sent + limit;
    while Instant::now() < deadline {
        match client.wait_for_gait(Duration::from_millis(5)) {
            Ok(gait) if gait.model_version >= version => {
                if let Some(optimum) = optimum {
                    let fraction = gait.fitness / optimum;
                    result.best_fraction = result.best_fraction.max(fraction);
                    let at = (gait.published_unix_ns.saturating_sub(sent_unix)) as f64 / 1e6;
                    // A tiny tolerance for the division: fitness is ticks / (100 * ticks per u).
                    let reached = |share: f64| fraction >= share - 1e-12;
                    for (share, slot) in [
                        (0.95, &mut result.to_95_ms),
                        (0.99, &mut result.to_99_ms),
                        (1.0, &mut result.to_100_ms),
                    ] {
                        if slot.is_none() && reached(share) {
                            *slot = Some(at);
                        }
                    }
                    if result.source_at_100.is_none() && reached(1.0) {
                        result.source_at_100 = Some(format!("{:?}", gait.source).to_lowercase());
                    }
                }
            }
            Ok(_) => {}
            Err(IpcClientError::Timeout { .. }) => {}
            Err(error) => return Err(error.into()),
        }
        let status = client.status(Duration::from_millis(5))?;
        if result.solver_state.is_none() && status.optimum.model_version >= version {
            result.solver_state = Some(format!("{:?}", status.optimum.state).to_lowercase());
            result.solver_figure = Some(status.optimum.horizon_fitness);
            result.solve_ms = Some(status.optimum.solve_ms);
        }
        if result.certified_ms.is_none()
            && status.model_version >= version
            && status.optimum.model_version >= version
            && status.optimum.certified_optimal
        {
            result.certified_ms = Some(sent.elapsed().as_secs_f64() * 1e3);
        }
        let done = if solver {
            (result.certified_ms.is_some() && (optimum.is_none() || result.to_100_ms.is_some()))
                || (optimum.is_none() && result.solver_state.is_some())
        } else {
            result.to_100_ms.is_some()
        };
        if done {
            break;
        }
    }
    Ok(result)
}

fn cell(ms: Option<f64>) -> String {
    ms.map_or("never".to_string(), |ms| format!("{ms:.0}"))
}

pub fn run(args: RecoveryArgs) -> Result<ExitCode> {
    let plan = BodyPlan::from_legs(args.legs)?;
    let solver = args.solver.is_on();
    let solver_threads = args
        .solver_threads
        .unwrap_or(gaitd::anytime::SolverSettings::default().threads as u64);
    let limit = Duration::from_secs_f64(args.case_seconds);
    let healthy = Capabilities::defaults(plan);
    let restore = {
        let mut patches = LegPatches::default();
        for (leg, patch) in patches.0[..plan.legs()].iter_mut().enumerate() {
            *patch = LegPatch::from_full(healthy.leg(leg));
        }
        patches
    };
    let (mut daemon, settings) = BenchDaemon::start(
        "benchrec",
        &format!(
            "[robot]\nlegs = {}\n[learner]\nseed = {}\n\
             [solver]\nenabled = {solver}\nthreads = {solver_threads}\n",
            args.legs, args.seed
        ),
        args.daemon.as_deref(),
    )?;
    let started = Instant::now();
    let mut client = daemon.connect(&settings, Duration::from_secs(5))?;
    let pid = daemon.child.id();

    // Convergence on the healthy robot: certified (solver) or the 100-move optimum reached.
    let healthy_optimum = optimum_of(&healthy)?;
    let ticks_per_fitness = (MOVES_PER_EVALUATION as i64 * gaitd::model::TICKS_PER_UNIT) as f64;
    let mut converged_ms = None;
    while started.elapsed() < limit {
        let status = client.status(Duration::from_millis(50))?;
        let at_optimum = healthy_optimum.is_some_and(|ticks| {
            status.active_gait_fitness >= ticks as f64 / ticks_per_fitness - 1e-12
        });
        if (solver && status.optimum.certified_optimal) || (!solver && at_optimum) {
            converged_ms = Some(started.elapsed().as_secs_f64() * 1e3);
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let learner_before = thread_cpu(pid, |name| name == "gaitd-learner")?;
    let measured_from = Instant::now();
    std::thread::sleep(Duration::from_secs_f64(args.idle_seconds));
    let learner_after = thread_cpu(pid, |name| name == "gaitd-learner")?;
    let idle_share = (learner_after - learner_before).as_secs_f64()
        / measured_from.elapsed().as_secs_f64().max(1e-9);
    let status = client.status(Duration::from_secs(1))?;

    let mut results = Vec::new();
    for damage in catalogue(plan, args.seed) {
        if args
            .only
            .as_ref()
            .is_some_and(|only| !damage.name.contains(only.as_str()))
        {
            continue;
        }
        let target = healthy.patched_legs(&damage.patches)?;
        let mut recovery = measure(
            &mut client,
            plan,
            &damage.name,
            damage.patches,
            &target,
            solver,
            limit,
        )?;
        // Back to the healthy robot, converged, before the next damage.
        let repaired = measure(
            &mut client,
            plan,
            "healthy",
            restore,
            &healthy,
            solver,
            limit,
        )?;
        recovery.repaired_certified_ms = repaired.certified_ms;
        if !args.json {
            eprintln!(
                "{}: 95% {} ms, 99% {} ms, 100% {} ms, certified {} ms; repaired: certified {} ms",
                recovery.name,
                cell(recovery.to_95_ms),
                cell(recovery.to_99_ms),
                cell(recovery.to_100_ms),
                cell(recovery.certified_ms),
                cell(recovery.repaired_certified_ms)
            );
        }
        results.push(recovery);
    }
    let solver_cpu = solver_cpu_time(pid)?;
    let peak_rss = peak_rss_kib(pid);
    drop(client);
    drop(daemon);

    if args.json {
        let report = serde_json::json!({
            "legs": args.legs,
            "solver": solver,
            "solver_threads": solver_threads,
            "seed": args.seed,
            "converged_ms": converged_ms,
            "learner_cpu_share_after_convergence": idle_share,
            "idle_seconds": args.idle_seconds,
            "learner_idle": status.optimum.learner_idle,
            "solver_cpu_seconds": solver_cpu.as_secs_f64(),
            "peak_rss_kib": peak_rss,
            "damages": results,
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{} legs, solver {}: converged {} ms after start; learner CPU {:.2} % of a core over the \
         next {:.0} s (idle {}); solver CPU {:.1} s in all; daemon peak RSS {}",
        args.legs,
        if solver {
            format!("on ({solver_threads} threads)")
        } else {
            "off".to_string()
        },
        cell(converged_ms),
        idle_share * 100.0,
        args.idle_seconds,
        status.optimum.learner_idle,
        solver_cpu.as_secs_f64(),
        peak_rss.map_or("unknown".to_string(), |kib| format!(
            "{:.1} MiB",
            kib as f64 / 1024.0
        )),
    );
    println!(
        "| damage | 100-move optimum | to 95 % (ms) | to 99 % | to 100 % | certified | 100 % from | solver | repaired: certified |"
    );
    println!("|---|---:|---:|---:|---:|---:|---|---|---:|");
    for r in &results {
        let reported = match (&r.solver_state, r.solver_figure, r.solve_ms) {
            (Some(state), Some(figure), Some(ms)) => format!("{state} {figure:.6} in {ms} ms"),
            _ => "-".to_string(),
        };
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {reported} | {} |",
            r.name,
            r.optimum
                .map_or("bound only".to_string(), |o| format!("{o:.6}")),
            cell(r.to_95_ms),
            cell(r.to_99_ms),
            cell(r.to_100_ms),
            cell(r.certified_ms),
            r.source_at_100.as_deref().unwrap_or("-"),
            cell(r.repaired_certified_ms),
        );
    }
    Ok(ExitCode::SUCCESS)
}

//! `gaitd bench crash` and `gaitd bench soak` (docs/reliability.md): the real daemon binary,
//! killed with SIGKILL at random moments (also right after acknowledgments and with an update in
//! flight) and checked for lost or re-issued model versions after each restart; and a long run
//! sampled for resident memory, descriptors, threads and late ticks.

use anyhow::{Context, Result, anyhow, bail};
use gaitd::body::BodyPlan;
use gaitd::capabilities::{Capabilities, LegPatch, LegSelector};
use gaitd::ipc::{IpcClient, IpcSettings};
use rand::{RngExt, SeedableRng};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct CrashArgs {
    /// Kill-and-restart cycles.
    #[arg(long, default_value_t = 1000)]
    cycles: u32,
    /// Seed of the kill moments and measurements.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
    /// Keep the temporary directory (state, daemon log) instead of removing it.
    #[arg(long)]
    keep: bool,
}

#[derive(clap::Args)]
pub struct SoakArgs {
    /// Length of the run (fractions allowed).
    #[arg(long, default_value_t = 60.0)]
    minutes: f64,
    /// Seconds between samples; every sample also connects a fresh client and sends a
    /// measurement.
    #[arg(long, default_value_t = 5.0)]
    every_s: f64,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
    /// Keep the temporary directory (state, daemon log) instead of removing it.
    #[arg(long)]
    keep: bool,
}

/// How long a start may take before it counts as a hang.
const START_LIMIT: Duration = Duration::from_secs(15);
const REQUEST_TIMEOUT: Duration = Duration::from_secs(5);

/// A daemon under test: its own state directory, config and IPC prefix.
struct Harness {
    dir: PathBuf,
    prefix: String,
    settings: IpcSettings,
    child: Option<Child>,
    keep: bool,
}

impl Harness {
    fn new(what: &str, keep: bool) -> Result<Harness> {
        let dir = std::env::temp_dir().join(format!("gaitd-bench-{what}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        // Short checkpoint interval, so kills also land in the middle of checkpoints. Its own
        // iceoryx2 root path: the nodes a thousand kill -9s leave behind stay in this directory
        // (iceoryx2 lists every node under the root path when one is created or dropped).
        let root = dir.join("iceoryx2");
        std::fs::write(
            dir.join("gaitd.toml"),
            format!(
                "[daemon]\ncheckpoint_interval_s = 0.5\nstatus_interval_ms = 200\n[learner]\n\
                 cpu_share = 0.5\n[ipc]\nroot_path = {:?}\n",
                root.display().to_string()
            ),
        )?;
        let prefix = format!("bench{what}{}", std::process::id());
        let settings = IpcSettings::default()
            .with_root_path(root)?
            .with_instance_name(&prefix)?;
        Ok(Harness {
            dir,
            prefix,
            settings,
            child: None,
            keep,
        })
    }

    fn log(&self) -> PathBuf {
        self.dir.join("gaitd.log")
    }

    fn spawn(&mut self) -> Result<u32> {
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.log())?;
        let child = Command::new(std::env::current_exe()?)
            .arg("run")
            .arg("--config")
            .arg(self.dir.join("gaitd.toml"))
            .arg("--state-dir")
            .arg(self.dir.join("state"))
            .args(["--ipc-prefix", &self.prefix, "--driver", "null"])
            .env("RUST_LOG", "gaitd=info")
            .env_remove("NOTIFY_SOCKET")
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .context("starting gaitd run")?;
        let pid = child.id();
        self.child = Some(child);
        Ok(pid)
    }

    /// A client, once the daemon's services exist.
    fn connect(&self, within: Duration) -> Result<IpcClient> {
        let deadline = Instant::now() + within;
        loop {
            match IpcClient::connect(&self.settings) {
                Ok(client) => return Ok(client),
                Err(e) if Instant::now() > deadline => return Err(e.into()),
                Err(_) => std::thread::sleep(Duration::from_millis(2)),
            }
        }
    }

    fn kill9(&mut self) -> Result<()> {
        if let Some(mut child) = self.child.take() {
            child.kill()?;
            child.wait()?;
        }
        Ok(())
    }

    fn stop(&mut self) -> Result<Option<i32>> {
        let Some(mut child) = self.child.take() else {
            return Ok(None);
        };
        nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(child.id() as i32),
            nix::sys::signal::Signal::SIGTERM,
        )?;
        Ok(child.wait()?.code())
    }

    fn panics_in_log(&self) -> usize {
        std::fs::read_to_string(self.log())
            .map(|log| log.matches("panicked").count())
            .unwrap_or(0)
    }
}

impl Drop for Harness {
    fn drop(&mut self) {
        let _ = self.kill9();
        // The prefix was this bench's alone: what iceoryx2 keeps of it in /dev/shm goes too.
        let _ = gaitd::ipc::private::forget_prefix(&self.settings);
        if self.keep {
            eprintln!(
                "kept {} (state directory and daemon log)",
                self.dir.display()
            );
        } else {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let index = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[index.min(sorted.len() - 1)]
}

#[derive(Serialize, Default)]
pub struct CrashReport {
    pub cycles: u32,
    pub restarts: u32,
    pub updates_acknowledged: u64,
    /// Acknowledged updates missing after a restart.
    pub updates_lost: u64,
    /// Model versions seen naming two different capability sets.
    pub versions_reissued: u64,
    /// Updates killed in flight (no acknowledgment) that were nevertheless durable: allowed.
    pub unacknowledged_but_kept: u64,
    /// First gait after a restart whose model version is not the restored one.
    pub stale_first_gaits: u64,
    pub kills_after_ack: u32,
    pub kills_in_flight: u32,
    pub kills_at_random: u32,
    /// Starts that produced no gait within 15 s.
    pub hangs: u32,
    pub panics: usize,
    pub first_gait_ms_p50: f64,
    pub first_gait_ms_p99: f64,
    pub first_gait_ms_max: f64,
    /// Request to acknowledgment of accepted updates (validation, journal append and fdatasync).
    pub ack_ms_p50: f64,
    pub ack_ms_p99: f64,
    pub ack_ms_max: f64,
}

/// What the bench has been told: every acknowledged version and the capabilities it named.
struct Ledger {
    acknowledged: BTreeMap<u64, Capabilities>,
    last: Option<(u64, Capabilities)>,
    in_flight: Option<Capabilities>,
}

fn random_patch(rng: &mut impl RngExt) -> (usize, LegPatch) {
    let leg = rng.random_range(0..6);
    // Thousandths, so that every value is exact in the model's fixed point.
    let mut patch = LegPatch {
        max_back: Some(rng.random_range(1_000..20_000) as f64 / 1000.0),
        ..LegPatch::default()
    };
    if rng.random_bool(0.5) {
        patch.horizontal_rate = Some(rng.random_range(5_000..15_000) as f64 / 1000.0);
    }
    (leg, patch)
}

pub fn crash(args: CrashArgs) -> Result<ExitCode> {
    let report = run_crash(&args)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "gaitd bench crash: {} kill -9 cycles (seed {})",
            report.cycles, args.seed
        );
        println!(
            "  kills: {} right after an acknowledgment, {} with an update in flight, {} at a random moment",
            report.kills_after_ack, report.kills_in_flight, report.kills_at_random
        );
        println!(
            "  updates acknowledged {}, lost {}, versions re-issued {}, unacknowledged but kept {}",
            report.updates_acknowledged,
            report.updates_lost,
            report.versions_reissued,
            report.unacknowledged_but_kept
        );
        println!(
            "  restarts {}, hangs {}, panics {}, stale first gaits {}",
            report.restarts, report.hangs, report.panics, report.stale_first_gaits
        );
        println!(
            "  first gait after restart: p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
            report.first_gait_ms_p50, report.first_gait_ms_p99, report.first_gait_ms_max
        );
        println!(
            "  acknowledgment (durable): p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
            report.ack_ms_p50, report.ack_ms_p99, report.ack_ms_max
        );
    }
    let failed = report.updates_lost + report.versions_reissued + report.stale_first_gaits > 0
        || report.hangs > 0
        || report.panics > 0;
    Ok(if failed {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

pub fn run_crash(args: &CrashArgs) -> Result<CrashReport> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(args.seed);
    let mut harness = Harness::new("crash", args.keep)?;
    let mut report = CrashReport {
        cycles: args.cycles,
        ..CrashReport::default()
    };
    let mut ledger = Ledger {
        acknowledged: BTreeMap::new(),
        last: None,
        in_flight: None,
    };
    let mut first_gait_ms = Vec::new();
    let mut ack_ms = Vec::new();
    for cycle in 0..=args.cycles {
        let started = Instant::now();
        let pid = harness.spawn()?;
        let mut client = match harness.connect(START_LIMIT) {
            Ok(client) => client,
            Err(e) => {
                report.hangs += 1;
                eprintln!("cycle {cycle}: no IPC within {START_LIMIT:?}: {e:#}");
                harness.kill9()?;
                continue;
            }
        };
        let gait = match client.current_gait(START_LIMIT.saturating_sub(started.elapsed())) {
            Ok(gait) => gait,
            Err(e) => {
                report.hangs += 1;
                eprintln!("cycle {cycle}: no gait: {e:#}");
                harness.kill9()?;
                continue;
            }
        };
        if cycle > 0 {
            report.restarts += 1;
            first_gait_ms.push(started.elapsed().as_secs_f64() * 1e3);
        }
        let restored = client.capabilities(REQUEST_TIMEOUT)?;
        check_restored(
            &mut ledger,
            &mut report,
            restored.model_version,
            &restored.capabilities,
        );
        if cycle > 0 && gait.model_version != restored.model_version {
            // A first gait published before a later update is fine; one older than the restored
            // model is not (issue 8 §3).
            if gait.model_version < restored.model_version {
                report.stale_first_gaits += 1;
                eprintln!(
                    "cycle {cycle}: first gait of model version {}, restored {}",
                    gait.model_version, restored.model_version
                );
            }
        }
        if cycle == args.cycles {
            break;
        }

        let updates = rng.random_range(1..=3);
        let scenario = rng.random_range(0..3);
        for index in 0..updates {
            let (leg, patch) = random_patch(&mut rng);
            let current = ledger
                .last
                .as_ref()
                .map(|(_, caps)| caps.clone())
                .unwrap_or_else(|| restored.capabilities.clone());
            let expected = current
                .patched(LegSelector::One(leg), &patch)
                .expect("valid patch");
            let last_of_cycle = index + 1 == updates;
            let killer = (scenario == 1 && last_of_cycle).then(|| {
                let delay = Duration::from_micros(rng.random_range(0..15_000));
                std::thread::spawn(move || {
                    std::thread::sleep(delay);
                    let _ = nix::sys::signal::kill(
                        nix::unistd::Pid::from_raw(pid as i32),
                        nix::sys::signal::Signal::SIGKILL,
                    );
                })
            });
            ledger.in_flight = Some(expected.clone());
            let sent = Instant::now();
            // A killed daemon may never answer; an acknowledgment takes milliseconds.
            let timeout = if killer.is_some() {
                Duration::from_secs(1)
            } else {
                REQUEST_TIMEOUT
            };
            let reply =
                client.update_capabilities(BodyPlan::Six, LegSelector::One(leg), &patch, timeout);
            let took = sent.elapsed();
            if let Some(killer) = killer {
                let _ = killer.join();
                report.kills_in_flight += 1;
            }
            match reply {
                Ok(reply) if reply.is_accepted() && reply.changed => {
                    ack_ms.push(took.as_secs_f64() * 1e3);
                    report.updates_acknowledged += 1;
                    if reply.capabilities != expected {
                        bail!(
                            "cycle {cycle}: the daemon acknowledged other capabilities than sent"
                        );
                    }
                    record_ack(&mut ledger, &mut report, reply.model_version, expected);
                }
                Ok(reply) if reply.is_accepted() => {
                    // Unchanged: the random patch equalled the current value.
                    ledger.in_flight = None;
                }
                Ok(reply) => bail!(
                    "cycle {cycle}: a valid update was rejected: {:?}",
                    reply.outcome
                ),
                Err(_) if scenario == 1 => break,
                Err(e) => return Err(anyhow!(e).context(format!("cycle {cycle}: update"))),
            }
        }
        match scenario {
            0 => report.kills_after_ack += 1,
            2 => {
                report.kills_at_random += 1;
                std::thread::sleep(Duration::from_micros(rng.random_range(0..1_500_000)));
            }
            _ => {}
        }
        drop(client);
        harness.kill9()?;
    }
    harness.stop()?;
    report.panics = harness.panics_in_log();
    for values in [&mut first_gait_ms, &mut ack_ms] {
        values.sort_by(f64::total_cmp);
    }
    report.first_gait_ms_p50 = percentile(&first_gait_ms, 0.5);
    report.first_gait_ms_p99 = percentile(&first_gait_ms, 0.99);
    report.first_gait_ms_max = first_gait_ms.last().copied().unwrap_or(0.0);
    report.ack_ms_p50 = percentile(&ack_ms, 0.5);
    report.ack_ms_p99 = percentile(&ack_ms, 0.99);
    report.ack_ms_max = ack_ms.last().copied().unwrap_or(0.0);
    Ok(report)
}

fn record_ack(ledger: &mut Ledger, report: &mut CrashReport, version: u64, caps: Capabilities) {
    if let Some((last, _)) = &ledger.last
        && version <= *last
    {
        eprintln!("acknowledged version {version} after version {last}");
        report.versions_reissued += 1;
    }
    if let Some(known) = ledger.acknowledged.get(&version)
        && *known != caps
    {
        report.versions_reissued += 1;
    }
    ledger.acknowledged.insert(version, caps.clone());
    ledger.last = Some((version, caps));
    ledger.in_flight = None;
}

fn check_restored(
    ledger: &mut Ledger,
    report: &mut CrashReport,
    version: u64,
    caps: &Capabilities,
) {
    let Some((last_version, last_caps)) = ledger.last.clone() else {
        if let Some(in_flight) = ledger.in_flight.take()
            && in_flight == *caps
        {
            report.unacknowledged_but_kept += 1;
            record_ack(ledger, report, version, in_flight);
        }
        return;
    };
    if version < last_version {
        let lost = ledger.acknowledged.range(version + 1..).count() as u64;
        eprintln!("restored model version {version}, but {last_version} was acknowledged");
        report.updates_lost += lost;
        ledger.acknowledged.retain(|v, _| *v <= version);
        ledger.last = Some((version, caps.clone()));
        ledger.in_flight = None;
        return;
    }
    if version == last_version {
        if *caps != last_caps {
            eprintln!("model version {version} came back with other capabilities");
            report.updates_lost += 1;
            ledger.last = Some((version, caps.clone()));
        }
        ledger.in_flight = None;
        return;
    }
    // A newer version than any acknowledged: only the update killed in flight may explain it.
    match ledger.in_flight.take() {
        Some(in_flight) if in_flight == *caps => {
            report.unacknowledged_but_kept += 1;
            record_ack(ledger, report, version, in_flight);
        }
        _ => {
            eprintln!("restored model version {version} that nobody asked for");
            report.versions_reissued += 1;
            ledger.last = Some((version, caps.clone()));
        }
    }
}

#[derive(Serialize, Clone, Copy, Debug)]
pub struct SoakSample {
    pub at_s: f64,
    pub rss_kib: u64,
    pub descriptors: u64,
    pub threads: u64,
    pub ticks_sent: u64,
    pub late_ticks: u64,
    pub missed_ticks: u64,
    pub model_version: u64,
}

#[derive(Serialize)]
pub struct SoakReport {
    pub minutes: f64,
    pub samples: Vec<SoakSample>,
    pub updates_acknowledged: u64,
    pub panics: usize,
    /// Growth from the first sample after warm-up (the second) to the largest later value.
    pub rss_growth_kib: i64,
    pub descriptor_growth: i64,
    pub thread_growth: i64,
    pub late_ticks: u64,
    pub exit_code: Option<i32>,
}

fn proc_field(pid: u32, key: &str) -> Result<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status"))?;
    status
        .lines()
        .find_map(|line| line.strip_prefix(key))
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|value| value.parse().ok())
        .ok_or_else(|| anyhow!("no {key} in /proc/{pid}/status"))
}

fn count_entries(path: &Path) -> Result<u64> {
    Ok(std::fs::read_dir(path)?.count() as u64)
}

pub fn soak(args: SoakArgs) -> Result<ExitCode> {
    let report = run_soak(&args)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "gaitd bench soak: {:.1} min, {} samples, {} updates acknowledged",
            report.minutes,
            report.samples.len(),
            report.updates_acknowledged
        );
        for sample in &report.samples {
            println!(
                "  {:>7.1} s  rss {:>6} KiB  fds {:>3}  threads {:>2}  ticks {:>6}  late {:>3}  model v{}",
                sample.at_s,
                sample.rss_kib,
                sample.descriptors,
                sample.threads,
                sample.ticks_sent,
                sample.late_ticks,
                sample.model_version
            );
        }
        println!(
            "  growth after warm-up: rss {} KiB, descriptors {}, threads {}; late ticks {}; panics {}; exit {:?}",
            report.rss_growth_kib,
            report.descriptor_growth,
            report.thread_growth,
            report.late_ticks,
            report.panics,
            report.exit_code
        );
    }
    Ok(ExitCode::SUCCESS)
}

pub fn run_soak(args: &SoakArgs) -> Result<SoakReport> {
    if !(args.minutes > 0.0 && args.every_s > 0.0) {
        bail!("--minutes and --every-s must be above 0");
    }
    let mut harness = Harness::new("soak", args.keep)?;
    let pid = harness.spawn()?;
    let started = Instant::now();
    let length = Duration::from_secs_f64(args.minutes * 60.0);
    let every = Duration::from_secs_f64(args.every_s);
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
    let mut samples = Vec::new();
    let mut updates = 0;
    let mut next = started;
    while started.elapsed() < length || samples.len() < 2 {
        next += every;
        std::thread::sleep(next.saturating_duration_since(Instant::now()));
        // A fresh client each time, as gaitctl runs: a leak per client would show.
        let mut client = harness.connect(START_LIMIT)?;
        let (leg, patch) = random_patch(&mut rng);
        let reply = client.update_capabilities(
            BodyPlan::Six,
            LegSelector::One(leg),
            &patch,
            REQUEST_TIMEOUT,
        )?;
        if reply.is_accepted() && reply.changed {
            updates += 1;
        }
        let status = client.status(REQUEST_TIMEOUT)?;
        drop(client);
        samples.push(SoakSample {
            at_s: started.elapsed().as_secs_f64(),
            rss_kib: proc_field(pid, "VmRSS:")?,
            descriptors: count_entries(Path::new(&format!("/proc/{pid}/fd")))?,
            threads: count_entries(Path::new(&format!("/proc/{pid}/task")))?,
            ticks_sent: status.streamer.ticks_sent,
            late_ticks: status.streamer.late_ticks,
            missed_ticks: status.streamer.missed_ticks,
            model_version: status.model_version,
        });
    }
    let exit_code = harness.stop()?;
    let baseline = samples[1];
    let growth = |f: fn(&SoakSample) -> u64| {
        samples[1..].iter().map(f).max().unwrap_or(0) as i64 - f(&baseline) as i64
    };
    Ok(SoakReport {
        minutes: args.minutes,
        updates_acknowledged: updates,
        panics: harness.panics_in_log(),
        rss_growth_kib: growth(|s| s.rss_kib),
        descriptor_growth: growth(|s| s.descriptors),
        thread_growth: growth(|s| s.threads),
        late_ticks: samples.last().map_or(0, |s| s.late_ticks),
        exit_code,
        samples,
    })
}

//! `gaitd bench ipc`: request-reply and measurement-to-new-gait latency against a real daemon
//! (this binary's `run`, the simulated robot, its own state directory, iceoryx2 root path and
//! prefix) whose learner is busy, measured through the same client gaitctl uses.

use anyhow::{Context, Result, anyhow, bail};
use gaitd::capabilities::{LegPatch, LegSelector};
use gaitd::ipc::{IpcClient, IpcSettings};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct IpcArgs {
    /// Capability reads timed (request to decoded reply).
    #[arg(long, default_value_t = 2000)]
    requests: u32,
    /// Capability updates timed (request to the first gait stamped with the new model version).
    #[arg(long, default_value_t = 200)]
    updates: u32,
    /// The learner's `[learner] cpu_share` while measuring (1 = a core kept busy).
    #[arg(long, default_value_t = 1.0)]
    cpu_share: f64,
    /// Whether the daemon's certified solver runs (it starts on every new model version).
    #[arg(long, value_enum, default_value_t = Switch::On)]
    solver: Switch,
    /// The gaitd binary to run as the daemon (default: this one), to compare builds.
    #[arg(long)]
    daemon: Option<PathBuf>,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

/// A bench's on/off choice of a daemon feature (`--solver on|off`).
#[derive(Clone, Copy, PartialEq, Eq, Debug, clap::ValueEnum)]
pub enum Switch {
    On,
    Off,
}

impl Switch {
    pub fn is_on(self) -> bool {
        self == Switch::On
    }
}

/// Longest wait for a reply or a new-model gait; an update that brings none is counted, not timed.
const WAIT: Duration = Duration::from_secs(1);

/// A daemon started for a benchmark (sim driver, its own state directory, iceoryx2 root path and
/// prefix) and its private directory; both go away on drop. `bench ipc` and `bench recovery` use it.
pub struct BenchDaemon {
    pub child: Child,
    pub dir: PathBuf,
    settings: IpcSettings,
}

impl Drop for BenchDaemon {
    fn drop(&mut self) {
        let pid = nix::unistd::Pid::from_raw(self.child.id() as i32);
        let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM);
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        // The prefix was this bench's alone: what iceoryx2 keeps of it in /dev/shm goes too.
        let _ = gaitd::ipc::private::forget_prefix(&self.settings);
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

impl BenchDaemon {
    /// Starts `program` (default: this binary) as `gaitd run` on `config` (TOML without `[ipc]`
    /// and `[driver]`, which are added here) under the prefix `<stem><pid>`.
    pub fn start(
        stem: &str,
        config: &str,
        program: Option<&Path>,
    ) -> Result<(BenchDaemon, IpcSettings)> {
        let name = format!("{stem}{}", std::process::id());
        let dir = std::env::temp_dir().join(format!("gaitd-{name}"));
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let root = dir.join("iceoryx2");
        let config_path = dir.join("gaitd.toml");
        std::fs::write(
            &config_path,
            format!(
                "{config}[ipc]\nroot_path = {:?}\n[driver]\nkind = \"sim\"\n",
                root.display().to_string()
            ),
        )
        .with_context(|| format!("writing {}", config_path.display()))?;
        let log =
            std::fs::File::create(dir.join("gaitd.log")).context("creating the daemon log")?;
        let program = match program {
            Some(path) => path.to_owned(),
            None => std::env::current_exe().context("locating gaitd")?,
        };
        let child = Command::new(program)
            .args(["run", "--config"])
            .arg(&config_path)
            .arg("--state-dir")
            .arg(dir.join("state"))
            .args(["--ipc-prefix", &name])
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .context("starting the daemon")?;
        let settings = IpcSettings::default()
            .with_root_path(root)?
            .with_instance_name(&name)?;
        let daemon = BenchDaemon {
            child,
            dir,
            settings: settings.clone(),
        };
        Ok((daemon, settings))
    }

    /// A client, once the daemon serves and has published its first gait (within `first_gait`).
    pub fn connect(&mut self, settings: &IpcSettings, first_gait: Duration) -> Result<IpcClient> {
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            if let Some(status) = self.child.try_wait()? {
                bail!(
                    "the daemon exited ({status}) before serving; see {}",
                    self.dir.join("gaitd.log").display()
                );
            }
            match IpcClient::connect(settings) {
                Ok(mut client) => {
                    client.current_gait(first_gait)?;
                    return Ok(client);
                }
                Err(error) if Instant::now() > deadline => {
                    return Err(error).context("connecting to the benchmark daemon");
                }
                Err(_) => std::thread::sleep(Duration::from_millis(50)),
            }
        }
    }
}

/// p50, p99 and max in microseconds.
fn percentiles(samples: &mut [Duration]) -> (f64, f64, f64) {
    samples.sort_unstable();
    let at = |q: f64| {
        let index = ((samples.len() as f64 - 1.0) * q).round() as usize;
        samples[index].as_secs_f64() * 1e6
    };
    (at(0.5), at(0.99), at(1.0))
}

pub fn run(args: IpcArgs) -> Result<ExitCode> {
    if args.requests == 0 || args.updates == 0 {
        bail!("--requests and --updates must be at least 1");
    }
    let (mut daemon, settings) = BenchDaemon::start(
        "benchipc",
        &format!(
            "[learner]\ncpu_share = {}\n[solver]\nenabled = {}\n",
            args.cpu_share,
            args.solver.is_on()
        ),
        args.daemon.as_deref(),
    )?;
    let mut client = daemon.connect(&settings, WAIT)?;

    let mut replies = Vec::with_capacity(args.requests as usize);
    for _ in 0..args.requests {
        let start = Instant::now();
        client.capabilities(WAIT)?;
        replies.push(start.elapsed());
    }

    let current = client.capabilities(WAIT)?;
    let plan = current.capabilities.plan();
    let base = current.capabilities.leg(0).max_back;
    let mut new_gait = Vec::with_capacity(args.updates as usize);
    // The gait's own stamp (`published_unix_ns`, taken by the learner as it judges the new model)
    // splits the wait: before it, the acknowledgment and the learner building the model; after
    // it, re-judging the population and the hops to the client.
    let mut to_stamp = Vec::with_capacity(args.updates as usize);
    let mut acknowledged = Vec::with_capacity(args.updates as usize);
    let mut missing = 0u32;
    for i in 0..args.updates {
        // Alternate between two values so every update is a real change.
        let value = if i % 2 == 0 { base - 1.0 } else { base };
        let patch = LegPatch {
            max_back: Some(value),
            ..LegPatch::default()
        };
        let start = Instant::now();
        let start_unix_ns = crate::learner_thread::unix_now_ns();
        let reply = client.update_capabilities(plan, LegSelector::One(0), &patch, WAIT)?;
        if let Err(rejection) = &reply.outcome {
            return Err(anyhow!("the daemon rejected update {i}: {rejection}"));
        }
        acknowledged.push(start.elapsed());
        let deadline = start + WAIT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match client.wait_for_gait(left) {
                Ok(gait) if gait.model_version >= reply.model_version => {
                    new_gait.push(start.elapsed());
                    to_stamp.push(Duration::from_nanos(
                        gait.published_unix_ns.saturating_sub(start_unix_ns),
                    ));
                    break;
                }
                Ok(_) => continue,
                Err(gaitd::ipc::IpcClientError::Timeout { .. }) => {
                    missing += 1;
                    break;
                }
                Err(error) => return Err(error.into()),
            }
        }
    }
    drop(client);
    drop(daemon);

    let (reply_p50, reply_p99, reply_max) = percentiles(&mut replies);
    let gait_figures = (!new_gait.is_empty()).then(|| percentiles(&mut new_gait));
    let (ack_p50, ack_p99, ack_max) = percentiles(&mut acknowledged);
    let stamp_figures = (!to_stamp.is_empty()).then(|| percentiles(&mut to_stamp));
    if args.json {
        let gait_json = gait_figures.map(
            |(p50, p99, max)| serde_json::json!({"p50_us": p50, "p99_us": p99, "max_us": max}),
        );
        let report = serde_json::json!({
            "requests": args.requests,
            "updates": args.updates,
            "cpu_share": args.cpu_share,
            "solver": args.solver.is_on(),
            "reply": {"p50_us": reply_p50, "p99_us": reply_p99, "max_us": reply_max},
            "update_acknowledged": {"p50_us": ack_p50, "p99_us": ack_p99, "max_us": ack_max},
            "new_model_gait": gait_json,
            "update_to_gait_stamp": stamp_figures.map(
                |(p50, p99, max)| serde_json::json!({"p50_us": p50, "p99_us": p99, "max_us": max}),
            ),
            "updates_without_gait": missing,
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "request-reply ({} reads):        p50 {:8.1} us  p99 {:8.1} us  max {:8.1} us",
            args.requests, reply_p50, reply_p99, reply_max
        );
        println!(
            "update acknowledged, durable ({} updates): p50 {:8.1} us  p99 {:8.1} us  max {:8.1} us",
            args.updates, ack_p50, ack_p99, ack_max
        );
        match gait_figures {
            Some((p50, p99, max)) => println!(
                "update to new-model gait ({} updates): p50 {:8.1} us  p99 {:8.1} us  max {:8.1} us",
                new_gait.len(),
                p50,
                p99,
                max
            ),
            None => println!("update to new-model gait: no gait with the new model version"),
        }
        if let Some((p50, p99, max)) = stamp_figures {
            println!(
                "  of which, to the gait's stamp:          p50 {p50:8.1} us  p99 {p99:8.1} us  max {max:8.1} us"
            );
        }
        if missing > 0 {
            println!(
                "{missing} of {} updates brought no gait stamped with the new model version within {WAIT:?}",
                args.updates
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

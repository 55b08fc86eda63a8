//! The gaitctl commands: connect to the daemon over iceoryx2, ask, print, and map failures to the
//! documented exit codes.

use crate::{Cli, Command, GaitFormat, exit, render};
use anyhow::{Context, anyhow};
use gaitd::capabilities::{CapabilitiesFile, Field, LegPatch, LegSelector};
use gaitd::config::ConfigFile;
use gaitd::ipc::{CapabilityReply, IpcClient, IpcClientError, IpcSettings};
use gaitd::model::Model;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Largest capability file read: real ones are a few hundred bytes, and an endless file
/// (`/dev/zero`, a FIFO) must end in an error rather than fill the memory.
const MAX_CAPABILITY_FILE_BYTES: u64 = 64 * 1024;

/// A failed command: the error to print and the exit code.
pub struct Failure {
    pub error: anyhow::Error,
    pub code: u8,
}

impl From<anyhow::Error> for Failure {
    fn from(error: anyhow::Error) -> Failure {
        let code = match error.downcast_ref::<IpcClientError>() {
            Some(IpcClientError::NotRunning { .. }) => exit::NOT_RUNNING,
            Some(IpcClientError::PermissionDenied { .. }) => exit::PERMISSION,
            Some(IpcClientError::Timeout { .. }) => exit::TIMEOUT,
            Some(IpcClientError::Full { .. }) => exit::FULL,
            Some(IpcClientError::NotPrivate(_)) => exit::NOT_PRIVATE,
            _ => exit::ERROR,
        };
        Failure { error, code }
    }
}

/// A bad command line: exit code 2, as clap's own errors.
fn usage(error: anyhow::Error) -> Failure {
    Failure {
        error,
        code: exit::USAGE,
    }
}

/// The error and its causes, each said once: many errors repeat their source's text in their own
/// message, and `{:#}` would then print it twice.
pub fn message(error: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in error.chain() {
        let part = cause.to_string();
        if text.contains(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}

/// Time left until `deadline` (zero once it has passed).
fn remaining(deadline: Instant) -> Duration {
    deadline.saturating_duration_since(Instant::now())
}

impl From<IpcClientError> for Failure {
    fn from(error: IpcClientError) -> Failure {
        Failure::from(anyhow::Error::from(error))
    }
}

#[derive(clap::Args)]
pub struct MeasureArgs {
    /// The leg measured (0 to 7; the daemon refuses one its body plan does not have).
    #[arg(
        long,
        conflicts_with_all = ["all", "file"],
        value_parser = clap::value_parser!(u64).range(0..gaitd::body::MAX_LEGS as u64)
    )]
    leg: Option<u64>,
    /// Apply the values to every leg.
    #[arg(long, conflicts_with = "file")]
    all: bool,
    /// A capability file (`legs = N`, `[all]`, `[leg.N]`) to apply.
    #[arg(long)]
    file: Option<PathBuf>,
    #[arg(long, allow_hyphen_values = true)]
    max_up: Option<f64>,
    #[arg(long, allow_hyphen_values = true)]
    max_down: Option<f64>,
    #[arg(long, allow_hyphen_values = true)]
    max_back: Option<f64>,
    #[arg(long, allow_hyphen_values = true)]
    vertical_rate: Option<f64>,
    #[arg(long, allow_hyphen_values = true)]
    horizontal_rate: Option<f64>,
    /// Time a lift or lowering takes, in moves (model version 2; `calibrate` measures it).
    #[arg(long, allow_hyphen_values = true)]
    lift_time: Option<f64>,
    /// Shortcut: the leg no longer reaches the ground (max_down = max_up).
    #[arg(long, conflicts_with_all = ["max_down", "file"])]
    disable: bool,
}

fn ipc_settings(cli: &Cli) -> anyhow::Result<IpcSettings> {
    let robot_prefix = match &cli.robot {
        Some(robot) => Some(IpcSettings::robot_instance_name(robot).context("--robot")?),
        None => None,
    };
    let robot_config = cli
        .robot
        .as_ref()
        .map(|robot| PathBuf::from(format!("/etc/gaitd/{robot}.toml")))
        .filter(|path| path.exists());
    let mut settings = match cli.config.as_ref().or(robot_config.as_ref()) {
        Some(path) => {
            let file = ConfigFile::read(path)
                .with_context(|| format!("in config file {}", path.display()))?;
            file.ipc
                .check()
                .with_context(|| format!("in config file {}", path.display()))?
        }
        None => IpcSettings::default(),
    };
    if let Some(prefix) = cli.ipc_prefix.as_ref().or(robot_prefix.as_ref()) {
        settings = settings
            .with_instance_name(prefix)
            .context("--ipc-prefix")?;
    }
    Ok(settings)
}

fn timeout(cli: &Cli) -> anyhow::Result<Duration> {
    Duration::try_from_secs_f64(cli.timeout)
        .map_err(|_| anyhow!("--timeout {} is not a duration in seconds", cli.timeout))
}

/// Runs one command within `--timeout`; `alive` tells the watchdog (main.rs) that a long command
/// (`watch`) is still making progress.
pub fn run(cli: &Cli, alive: &dyn Fn()) -> Result<u8, Failure> {
    let timeout = timeout(cli).map_err(usage)?;
    let settings = ipc_settings(cli).map_err(usage)?;
    let deadline = Instant::now() + timeout;
    let mut client = IpcClient::connect_within(&settings, timeout)?;
    match &cli.command {
        Command::Status => {
            let status = client.status(remaining(deadline))?;
            if cli.json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&status).map_err(anyhow::Error::from)?
                );
            } else {
                print!("{}", render::status(&status));
            }
            Ok(exit::SUCCESS)
        }
        Command::Gait { format } => {
            let gait = client.current_gait(remaining(deadline))?;
            let model = daemon_model(&mut client, remaining(deadline), *format)?;
            print!("{}", render::gait(&gait, *format, cli.json, model.as_ref()));
            Ok(exit::SUCCESS)
        }
        Command::Watch { format, count } => {
            let mut shown = 0u64;
            loop {
                // Waiting in slices keeps "daemon went away" noticeable without a busy loop.
                // Each slice ends well within the watchdog's budget (--timeout plus grace).
                let slice = Duration::from_secs(1)
                    .min(timeout)
                    .max(Duration::from_millis(100));
                let gait = client.wait_for_gait(slice);
                alive();
                match gait {
                    Ok(gait) => {
                        let model = daemon_model(&mut client, timeout, *format)?;
                        print!("{}", render::gait(&gait, *format, cli.json, model.as_ref()));
                        if !cli.json {
                            println!();
                        }
                        shown += 1;
                        if count.is_some_and(|c| shown >= c) {
                            return Ok(exit::SUCCESS);
                        }
                    }
                    Err(IpcClientError::Timeout { .. }) => continue,
                    Err(e) => return Err(e.into()),
                }
            }
        }
        Command::Capabilities => {
            let reply = client.capabilities(remaining(deadline))?;
            print_reply(&reply, cli.json, false);
            Ok(exit::SUCCESS)
        }
        Command::Measure(args) => {
            let reply = measure(&mut client, args, deadline)?;
            print_reply(&reply, cli.json, true);
            Ok(if reply.is_accepted() {
                exit::SUCCESS
            } else {
                exit::REJECTED
            })
        }
    }
}

/// The daemon's own model, for the footfall diagram (only fetched when it is drawn).
fn daemon_model(
    client: &mut IpcClient,
    wait: Duration,
    format: GaitFormat,
) -> Result<Option<Model>, Failure> {
    if format != GaitFormat::Diagram {
        return Ok(None);
    }
    let reply = client.capabilities(wait)?;
    Ok(Some(
        Model::new(&reply.capabilities).map_err(anyhow::Error::from)?,
    ))
}

/// Reads a capability file of at most [`MAX_CAPABILITY_FILE_BYTES`].
fn read_capability_file(path: &Path) -> anyhow::Result<String> {
    let file = std::fs::File::open(path)
        .with_context(|| format!("reading capability file {}", path.display()))?;
    let mut bytes = Vec::new();
    file.take(MAX_CAPABILITY_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .with_context(|| format!("reading capability file {}", path.display()))?;
    if bytes.len() as u64 > MAX_CAPABILITY_FILE_BYTES {
        return Err(anyhow!(
            "capability file {} is longer than {MAX_CAPABILITY_FILE_BYTES} bytes: not a \
             capability file",
            path.display()
        ));
    }
    String::from_utf8(bytes)
        .map_err(|_| anyhow!("capability file {} is not UTF-8 text", path.display()))
}

fn measure(
    client: &mut IpcClient,
    args: &MeasureArgs,
    deadline: Instant,
) -> Result<CapabilityReply, Failure> {
    if let Some(path) = &args.file {
        let wait = remaining(deadline);
        let text = read_capability_file(path)?;
        let file = CapabilitiesFile::parse(&text)
            .with_context(|| format!("in capability file {}", path.display()))?;
        return Ok(client.apply_file(&file, wait)?);
    }
    let selector = match (args.leg, args.all) {
        (Some(leg), false) => LegSelector::One(usize::try_from(leg).unwrap_or(usize::MAX)),
        (None, true) => LegSelector::All,
        _ => {
            return Err(usage(anyhow!(
                "say which leg: --leg N, --all, or --file FILE"
            )));
        }
    };
    let mut patch = LegPatch::default();
    for (field, value) in [
        (Field::MaxUp, args.max_up),
        (Field::MaxDown, args.max_down),
        (Field::MaxBack, args.max_back),
        (Field::VerticalRate, args.vertical_rate),
        (Field::HorizontalRate, args.horizontal_rate),
        (Field::LiftTime, args.lift_time),
    ] {
        if let Some(value) = value {
            patch.set(field, value);
        }
    }
    if patch.is_empty() && !args.disable {
        return Err(usage(anyhow!(
            "nothing to measure: give at least one of --max-up, --max-down, --max-back, --vertical-rate, --horizontal-rate, --lift-time, --disable"
        )));
    }
    // The daemon's current values are needed for --disable and for the body plan.
    let current = client.capabilities(remaining(deadline))?;
    if args.disable {
        let max_up = match (patch.max_up, selector) {
            (Some(up), _) => up,
            (None, LegSelector::One(leg)) if leg < current.capabilities.plan().legs() => {
                current.capabilities.leg(leg).max_up
            }
            (None, _) => gaitd::capabilities::DEFAULT_MAX_UP,
        };
        patch.max_down = Some(max_up);
    }
    if patch.is_empty() {
        return Err(anyhow!("nothing to measure: give at least one of --max-up, --max-down, --max-back, --vertical-rate, --horizontal-rate, --lift-time, --disable").into());
    }
    Ok(client.update_capabilities(
        current.capabilities.plan(),
        selector,
        &patch,
        remaining(deadline),
    )?)
}

/// Prints a reply; for an update (`update`), says when it changed nothing.
fn print_reply(reply: &CapabilityReply, json: bool, update: bool) {
    if json {
        let (accepted, code, message) = match &reply.outcome {
            Ok(()) => (true, None, None),
            Err(rejection) => (
                false,
                Some(rejection.code.value()),
                Some(rejection.message.clone()),
            ),
        };
        let report = serde_json::json!({
            "accepted": accepted,
            "code": code,
            "message": message,
            "changed": reply.changed,
            "model_version": reply.model_version,
            "capabilities": reply.capabilities,
        });
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("serialisable")
        );
        return;
    }
    match &reply.outcome {
        Ok(()) => {
            if update && !reply.changed {
                println!("unchanged: the capabilities already had these values");
            }
            print!(
                "{}",
                render::capabilities(&reply.capabilities, reply.model_version)
            )
        }
        Err(rejection) => eprintln!(
            "gaitctl: rejected (code {}): {}",
            rejection.code, rejection.message
        ),
    }
}

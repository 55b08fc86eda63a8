//! `gaitd`: the anytime-learning gait daemon and its offline tools (evaluate, optimum, evolve).

mod bench;
mod bench_adapt;
mod bench_inputs;
mod bench_ipc;
mod bench_recovery;
mod bench_reliability;
mod evaluate;
mod evolve;
mod learner_thread;
mod logging;
mod metrics_file;
mod model_store;
mod optimum;
mod results;
mod run;
mod solver_thread;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "gaitd",
    version,
    about = "Anytime-learning gait daemon for primitive legged robots"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the daemon until SIGTERM or SIGINT.
    Run(run::Args),
    /// Validate a config file without starting anything.
    CheckConfig {
        /// The config file.
        file: PathBuf,
    },
    /// Fitness of a gait file on the model, optionally move by move.
    Evaluate(evaluate::Args),
    /// Benchmarks that need the real machine (`bench streamer`: tick lateness and drift;
    /// `bench inputs`: mutated input files fed to the parsers, counting panics).
    Bench(bench::Args),
    /// The certified best long-run fitness of the model, with a witness gait.
    Optimum(optimum::Args),
    /// Evolve gaits offline with the cyclic genetic algorithm (one or many seeds).
    Evolve(evolve::Args),
    /// Write docs/results.md: the CGA over many seeds, ablations and timings.
    Results(results::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if !matches!(cli.command, Command::Run(_)) {
        // The offline tools are filters (`gaitd optimum | head`): a closed pipe ends them quietly,
        // as it ends any Unix tool, instead of a panic in `println!`. The daemon keeps Rust's
        // ignored SIGPIPE, so a vanished peer is an error it handles, never its death.
        restore_default_sigpipe();
    }
    let result = match cli.command {
        Command::Run(args) => run::run(args),
        Command::CheckConfig { file } => check_config(&file),
        Command::Evaluate(args) => evaluate::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Optimum(args) => optimum::run(args),
        Command::Evolve(args) => evolve::run(args),
        Command::Results(args) => results::run(args),
    };
    match result {
        Ok(code) => code,
        Err(error) => {
            eprintln!("gaitd: {error:#}");
            ExitCode::from(1)
        }
    }
}

fn check_config(file: &std::path::Path) -> anyhow::Result<ExitCode> {
    match run::load_settings(file, &gaitd::config::Overrides::default()) {
        Ok(settings) => {
            println!(
                "{}: valid ({} legs, driver {}, state directory {}, IPC service prefix {})",
                file.display(),
                settings.robot.plan.legs(),
                settings.link.driver.kind(),
                settings.daemon.state_dir.display(),
                settings.ipc.service_prefix()
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("gaitd: {e:#}");
            Ok(ExitCode::from(run::exit::CONFIG))
        }
    }
}

/// Gives SIGPIPE its default action (terminate), which Rust's runtime replaces with "ignore".
fn restore_default_sigpipe() {
    use nix::sys::signal::{SigHandler, Signal, signal};
    // SAFETY: called once at start, before any other thread exists; SIG_DFL runs no handler code.
    let _ = unsafe { signal(Signal::SIGPIPE, SigHandler::SigDfl) };
}

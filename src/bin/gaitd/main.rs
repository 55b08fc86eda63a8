//! `gaitd`: the anytime-learning gait daemon and its offline tools (evaluate, optimum, evolve).

mod evaluate;
mod optimum;

use clap::{Parser, Subcommand};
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
    /// Fitness of a gait file on the model, optionally move by move.
    Evaluate(evaluate::Args),
    /// The certified best long-run fitness of the model, with a witness gait.
    Optimum(optimum::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Evaluate(args) => evaluate::run(args),
        Command::Optimum(args) => optimum::run(args),
    };
    match result {
        Ok(code) => code,
        Err(error) => {
            eprintln!("gaitd: {error:#}");
            ExitCode::from(1)
        }
    }
}

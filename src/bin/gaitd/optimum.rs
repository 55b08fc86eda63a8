//! `gaitd optimum`: the certified best long-run fitness of the model, with a witness gait, or an
//! upper bound and the best gait known where the state graph is too large to solve exactly.

use crate::evaluate::load_capabilities;
use anyhow::{Context, Result};
use gaitd::body::BodyPlan;
use gaitd::gait::{Gait, classify};
use gaitd::model::optimum::{
    Gain, HorizonOptimum, OptimumLimits, Progress, Solution, UpperBound, solve,
    solve_horizon_given_long_run, upper_bound,
};
use gaitd::model::{
    MOVES_PER_EVALUATION, Model, ModelVersion, StabilityReading, TICKS_PER_UNIT, Weights,
};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// Body plan: 6 or 8 legs.
    #[arg(long, value_parser = parse_plan)]
    legs: BodyPlan,
    /// Capability file (TOML); defaults to the embedded capabilities for the body plan.
    #[arg(long)]
    capabilities: Option<PathBuf>,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
    /// Threads for policy iteration (default: all available cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Most moves one improvement pass may examine for an exact solution.
    #[arg(long, default_value_t = OptimumLimits::default().max_pass_moves)]
    max_pass_moves: u64,
    /// Horizon of the finite-horizon optimum (the best fitness over exactly this many moves from
    /// the relaxed state, as the CGA evaluates gaits).
    #[arg(long, default_value_t = MOVES_PER_EVALUATION)]
    moves: u32,
    /// Walking model (docs/model.md): `v2` (the default), `v3` (the transit plane, section 14),
    /// `v4` (its feet weighted by their elastic loads, section 15), `v5` (those feet and loads
    /// where the strokes have carried them, section 16), `v6` (version 5 scored by the travel
    /// along the initial heading, section 17) or `paper` (the paper's model, version 1).
    #[arg(long, default_value = "v2")]
    model: ModelVersion,
    /// Reading of the paper's stability deductions (docs/model.md, "The eight-legged optimum"):
    /// `standard` or `spread` (0.25 u per extreme leg off the ground, eight legs).
    #[arg(long, default_value = "standard")]
    stability: StabilityReading,
}

fn parse_plan(text: &str) -> Result<BodyPlan, String> {
    let legs: u64 = text
        .parse()
        .map_err(|_| format!("{text:?} is not a leg count"))?;
    BodyPlan::from_legs(legs).map_err(|e| e.to_string())
}

fn gain_json(gain: &Gain) -> serde_json::Value {
    serde_json::json!({
        "fitness": gain.fitness(),
        "cycle_ticks": gain.cycle_ticks,
        "cycle_moves": gain.cycle_moves,
    })
}

fn bound_json(bound: &UpperBound) -> serde_json::Value {
    serde_json::json!({
        "fitness": bound.fitness(),
        "ticks_per_move": bound.ticks(),
        "per_move_ticks": bound.per_move_ticks,
        "duty_ticks": bound.duty_ticks,
        "duty_prices": bound.duty_prices,
    })
}

/// An interim gait as `gaitd optimum` reports it: after how many layers, its fitness, and the
/// seconds from the start of the 100-move solve.
struct InterimSeen {
    layers: u32,
    fitness: f64,
    seconds: f64,
}

/// A tighter bound during the 100-move solve, as `gaitd optimum` reports it.
struct BoundSeen {
    layers: u32,
    horizon_fitness: f64,
    long_run_fitness: f64,
    seconds: f64,
}

fn horizon_json(
    horizon: &HorizonOptimum,
    seconds: f64,
    interims: &[InterimSeen],
    bounds: &[BoundSeen],
) -> Result<serde_json::Value> {
    Ok(serde_json::json!({
        "moves": horizon.evaluation.moves,
        "fitness": horizon.fitness(),
        "total_ticks": horizon.evaluation.total_ticks,
        "witness": serde_json::from_str::<serde_json::Value>(&horizon.witness.to_json())?,
        "layers": horizon.layers,
        "period": horizon.repetition.map(|(period, _)| period),
        "blocks_scanned": horizon.blocks.scanned,
        "blocks_visited": horizon.blocks.visited,
        "long_run_fitness": horizon.long_run.gain.fitness(),
        "seconds": seconds,
        "interims": interims
            .iter()
            .map(|interim| serde_json::json!({
                "layers": interim.layers,
                "fitness": interim.fitness,
                "seconds": interim.seconds,
            }))
            .collect::<Vec<_>>(),
        "bounds": bounds
            .iter()
            .map(|bound| serde_json::json!({
                "layers": bound.layers,
                "fitness": bound.horizon_fitness,
                "long_run_fitness": bound.long_run_fitness,
                "seconds": bound.seconds,
            }))
            .collect::<Vec<_>>(),
    }))
}

fn describe_bound(bound: &UpperBound) -> String {
    format!(
        "upper bound {:.6} u per move (per-move bound {:.6}, duty-factor bound {:.6})",
        bound.fitness(),
        bound.per_move_ticks as f64 / TICKS_PER_UNIT as f64,
        bound.duty_ticks as f64 / TICKS_PER_UNIT as f64,
    )
}

pub fn run(args: Args) -> Result<ExitCode> {
    let caps = load_capabilities(args.capabilities.as_ref(), args.legs)?;
    let model = Model::with_weights(&caps, Weights::of(args.model, caps.plan(), args.stability))
        .context("building the model")?;
    let threads = args.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    anyhow::ensure!(threads >= 1, "--threads is 0, expected at least 1");
    let limits = OptimumLimits {
        max_pass_moves: args.max_pass_moves,
        threads,
        ..OptimumLimits::default()
    };
    let started = Instant::now();
    let solution = solve(&model, &limits).context("solving for the optimum")?;
    let seconds = started.elapsed().as_secs_f64();
    let hundred_moves = |gait: &Gait| {
        model
            .evaluate_sections(gait.start(), gait.iterative(), MOVES_PER_EVALUATION, 0)
            .fitness()
    };
    let started = Instant::now();
    let (mut interims, mut bounds) = (Vec::new(), Vec::new());
    let horizon = match &solution {
        // Without repeating layers the horizon takes this policy iteration's long-run optimum.
        Solution::Exact(optimum) => solve_horizon_given_long_run(
            &model,
            args.moves,
            &limits,
            &|| false,
            Some(&mut |progress| match progress {
                Progress::Interim(interim) => interims.push(InterimSeen {
                    layers: interim.layers,
                    fitness: interim.evaluation.fitness(),
                    seconds: started.elapsed().as_secs_f64(),
                }),
                Progress::Bound(bound) => bounds.push(BoundSeen {
                    layers: bound.layers,
                    horizon_fitness: bound.horizon.fitness(),
                    long_run_fitness: bound.long_run.fitness(),
                    seconds: started.elapsed().as_secs_f64(),
                }),
            }),
            optimum,
        )
        .context("solving for the finite-horizon optimum")?
        .map_err(|reason| reason.to_string()),
        Solution::Bounded(_) => Err("no exact solution".to_string()),
    };
    let horizon_seconds = started.elapsed().as_secs_f64();
    match solution {
        Solution::Exact(optimum) => {
            let class = classify(&model, &optimum.witness, 0);
            let bound = upper_bound(&model);
            if args.json {
                let report = serde_json::json!({
                    "legs": args.legs.legs(),
                    "exact": true,
                    "optimum": gain_json(&optimum.gain),
                    "witness": serde_json::from_str::<serde_json::Value>(&optimum.witness.to_json())?,
                    "witness_class": class.to_string(),
                    "witness_fitness_100": hundred_moves(&optimum.witness),
                    "states": optimum.states,
                    "solved_states": optimum.solved_states,
                    "activations": optimum.activations,
                    "collapsed_legs": optimum.collapsed_legs,
                    "iterations": optimum.iterations,
                    "threads": threads,
                    "seconds": seconds,
                    "bound": bound_json(&bound),
                    "horizon": match &horizon {
                        Ok(h) => horizon_json(h, horizon_seconds, &interims, &bounds)?,
                        Err(reason) => serde_json::json!({ "moves": args.moves, "reason": reason }),
                    },
                });
                println!("{}", serde_json::to_string_pretty(&report)?);
                return Ok(ExitCode::SUCCESS);
            }
            println!(
                "optimum {:.6} u per move (exact: {} ticks over a {}-move cycle)",
                optimum.gain.fitness(),
                optimum.gain.cycle_ticks,
                optimum.gain.cycle_moves
            );
            println!(
                "witness gait ({class}; {:.6} over {MOVES_PER_EVALUATION} moves):",
                hundred_moves(&optimum.witness)
            );
            print!("{}", optimum.witness.to_text());
            let collapsed: Vec<String> = (0..args.legs.legs())
                .filter(|l| optimum.collapsed_legs >> l & 1 == 1)
                .map(|l| l.to_string())
                .collect();
            println!(
                "{} states ({} solved{}, {} activations each), {} iterations, {seconds:.3} s on {threads} thread{}",
                optimum.states,
                optimum.solved_states,
                if collapsed.is_empty() {
                    String::new()
                } else {
                    format!(
                        " after collapsing never-grounded legs {}",
                        collapsed.join(",")
                    )
                },
                optimum.activations,
                optimum.iterations,
                if threads == 1 { "" } else { "s" },
            );
            println!("{}", describe_bound(&bound));
            match &horizon {
                Ok(h) => {
                    println!(
                        "best {}-move fitness {:.6} (exact: {} ticks; witness: {} start + {} \
                         iterative activations, {:.3} s):",
                        h.evaluation.moves,
                        h.fitness(),
                        h.evaluation.total_ticks,
                        h.witness.start().len(),
                        h.witness.iterative().len(),
                        horizon_seconds,
                    );
                    print!("{}", h.witness.to_text());
                    for bound in &bounds {
                        println!(
                            "bound after {} layers: at most {:.6} over {} moves, {:.6} in the long \
                             run ({:.3} s)",
                            bound.layers,
                            bound.horizon_fitness,
                            args.moves,
                            bound.long_run_fitness,
                            bound.seconds
                        );
                    }
                    for interim in &interims {
                        println!(
                            "interim gait after {} layers: {:.6} ({:.1} % of the optimum, {:.3} s)",
                            interim.layers,
                            interim.fitness,
                            100.0 * interim.fitness / h.fitness(),
                            interim.seconds
                        );
                    }
                }
                Err(reason) => println!("no exact {}-move optimum: {reason}", args.moves),
            }
        }
        Solution::Bounded(bounded) => {
            let class = classify(&model, &bounded.best_known, 0);
            if args.json {
                let report = serde_json::json!({
                    "legs": args.legs.legs(),
                    "exact": false,
                    "reason": bounded.reason.to_string(),
                    "bound": bound_json(&bounded.bound),
                    "best_known": gain_json(&bounded.best_known_gain),
                    "best_known_source": bounded.best_known_source,
                    "best_known_gait": serde_json::from_str::<serde_json::Value>(&bounded.best_known.to_json())?,
                    "best_known_class": class.to_string(),
                    "best_known_fitness_100": hundred_moves(&bounded.best_known),
                    "certified": bounded.certified(),
                    "seconds": seconds,
                });
                println!("{}", serde_json::to_string_pretty(&report)?);
                return Ok(ExitCode::SUCCESS);
            }
            println!("no exact solution: {}", bounded.reason);
            println!("{}", describe_bound(&bounded.bound));
            println!(
                "best known: {} ({class}), {:.6} u per move in the long run, {:.6} over {MOVES_PER_EVALUATION} moves",
                bounded.best_known_source,
                bounded.best_known_gain.fitness(),
                hundred_moves(&bounded.best_known),
            );
            if bounded.certified() {
                println!("certified optimal: the best known gait meets the upper bound");
            } else {
                println!(
                    "not certified: the best known gait reaches {:.2}% of the bound",
                    100.0 * bounded.best_known_gain.fitness() / bounded.bound.fitness()
                );
            }
            print!("{}", bounded.best_known.to_text());
            println!("{seconds:.3} s");
        }
    }
    Ok(ExitCode::SUCCESS)
}

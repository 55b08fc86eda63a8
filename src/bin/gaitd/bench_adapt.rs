//! `gaitd bench adaptation`: how fast each anytime-learning policy recovers after a leg is damaged.
//! The CGA learns on the healthy model, the model then loses a leg (or has one weakened), and the
//! run continues under each policy; recovery is measured against the damaged model's optimum.

use anyhow::{Context, Result};
use gaitd::body::BodyPlan;
use gaitd::capabilities::{Capabilities, LegCapabilities, LegPatch, LegSelector};
use gaitd::cga::config::Preset;
use gaitd::cga::{AdaptationPolicy, Engine};
use gaitd::model::Model;
use gaitd::model::optimum::{OptimumLimits, Solution, solve, solve_horizon};
use std::process::ExitCode;
use std::time::Instant;

#[derive(clap::Args)]
pub struct AdaptationArgs {
    #[arg(long, default_value_t = 6)]
    legs: u64,
    /// Seeds per policy.
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// Generations on the healthy model before the damage.
    #[arg(long, default_value_t = 500)]
    before: u64,
    /// Generations after the damage.
    #[arg(long, default_value_t = 1000)]
    after: u64,
    /// The damaged leg.
    #[arg(long, default_value_t = 0)]
    leg: u64,
    /// `disable` (the leg never reaches the ground) or `weaken` (half stroke, half horizontal rate).
    #[arg(long, default_value = "disable")]
    damage: String,
    /// CGA preset: `improved` (the daemon's default) or `paper`.
    #[arg(long, default_value = "improved")]
    preset: String,
    #[arg(long)]
    json: bool,
}

/// One policy's results over the seeds.
#[derive(serde::Serialize)]
struct PolicyResult {
    policy: String,
    /// Generations after the damage until the best reached 95% / 99% / 100% of the new 100-move optimum,
    /// per seed (`None`: not within `after`).
    to_95: Vec<Option<u64>>,
    to_99: Vec<Option<u64>>,
    to_optimum: Vec<Option<u64>>,
    /// Mean best fitness as a fraction of the optimum at 10, 50, 100 and `after` generations.
    fraction_at: Vec<(u64, f64)>,
    seconds: f64,
}

fn median(values: &[Option<u64>]) -> String {
    let mut reached: Vec<u64> = values.iter().flatten().copied().collect();
    if reached.len() * 2 <= values.len() {
        return "never".into();
    }
    reached.sort_unstable();
    // Seeds that never reach it count as infinitely late, so the median is over all seeds.
    reached[values.len() / 2].to_string()
}

pub fn run(args: AdaptationArgs) -> Result<ExitCode> {
    let plan = BodyPlan::from_legs(args.legs)?;
    let healthy = Capabilities::defaults(plan);
    let patch = match args.damage.as_str() {
        "disable" => LegPatch::from_full(&LegCapabilities::disabled()),
        "weaken" => LegPatch {
            max_back: Some(gaitd::capabilities::DEFAULT_MAX_BACK / 2.0),
            horizontal_rate: Some(gaitd::capabilities::DEFAULT_HORIZONTAL_RATE / 2.0),
            ..LegPatch::default()
        },
        other => anyhow::bail!("--damage {other}: expected disable or weaken"),
    };
    let damaged = healthy
        .patched(LegSelector::One(args.leg as usize), &patch)
        .context("damaging the leg")?;
    let damaged_model = Model::new(&damaged)?;
    let limits = OptimumLimits {
        threads: 2,
        ..OptimumLimits::default()
    };
    let preset: Preset = args.preset.parse().map_err(anyhow::Error::msg)?;
    let settings = preset.config().check()?;
    // The yardstick is the best fitness over the CGA's own horizon (its moves per evaluation),
    // which includes the start transient; the long-run optimum when that cannot be solved.
    let (optimum, exact) = match solve_horizon(&damaged_model, settings.moves, &limits)? {
        Ok(horizon) => (horizon.evaluation.fitness(), true),
        Err(_) => match solve(&damaged_model, &limits)? {
            Solution::Exact(optimum) => (optimum.gain.fitness(), true),
            Solution::Bounded(bounded) => (bounded.best_known_gain.fitness(), bounded.certified()),
        },
    };
    let policies = [
        ("continue", AdaptationPolicy::Continue),
        ("restart", AdaptationPolicy::RestartRandom),
        (
            "immigrants 0.25",
            AdaptationPolicy::RandomImmigrants {
                fraction: gaitd::cga::config::Probability::try_from(0.25).expect("a probability"),
            },
        ),
    ];
    let checkpoints = [10, 50, 100, args.after];
    let mut results = Vec::new();
    for (name, policy) in policies {
        let started = Instant::now();
        let mut result = PolicyResult {
            policy: name.to_string(),
            to_95: vec![],
            to_99: vec![],
            to_optimum: vec![],
            fraction_at: checkpoints.iter().map(|&g| (g, 0.0)).collect(),
            seconds: 0.0,
        };
        for seed in 1..=args.seeds {
            let mut engine = Engine::new(
                settings.clone(),
                gaitd::guard::GuardLimits::default(),
                Model::new(&healthy)?,
                seed,
            );
            for _ in 0..args.before {
                engine.step();
            }
            engine.replace_model(damaged_model.clone(), policy)?;
            let (mut to_95, mut to_99, mut to_optimum) = (None, None, None);
            for generation in 1..=args.after {
                let best = engine.step().best_fitness;
                let fraction = best / optimum;
                if fraction >= 0.95 && to_95.is_none() {
                    to_95 = Some(generation);
                }
                if fraction >= 0.99 && to_99.is_none() {
                    to_99 = Some(generation);
                }
                if fraction >= 1.0 - 1e-12 && to_optimum.is_none() {
                    to_optimum = Some(generation);
                }
                for (at, sum) in result.fraction_at.iter_mut() {
                    if *at == generation {
                        *sum += fraction / args.seeds as f64;
                    }
                }
            }
            result.to_95.push(to_95);
            result.to_99.push(to_99);
            result.to_optimum.push(to_optimum);
        }
        result.seconds = started.elapsed().as_secs_f64();
        results.push(result);
    }
    if args.json {
        let report = serde_json::json!({
            "legs": args.legs, "leg": args.leg, "damage": args.damage, "seeds": args.seeds,
            "before": args.before, "after": args.after,
            "optimum_after_damage": optimum, "optimum_exact": exact, "policies": results,
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "{}-legged, leg {} {} after {} generations; new optimum {:.6}{}; {} seeds, {} generations after",
        args.legs,
        args.leg,
        if args.damage == "disable" {
            "disabled"
        } else {
            "weakened"
        },
        args.before,
        optimum,
        if exact {
            " (certified)"
        } else {
            " (best known)"
        },
        args.seeds,
        args.after
    );
    println!(
        "{:<16} {:>9} {:>9} {:>9}   mean fraction of optimum at generation {:?}",
        "policy", "med 95%", "med 99%", "med 100%", checkpoints
    );
    for r in &results {
        let fractions: Vec<String> = r
            .fraction_at
            .iter()
            .map(|(_, f)| format!("{f:.4}"))
            .collect();
        println!(
            "{:<16} {:>9} {:>9} {:>9}   {}   ({:.1} s)",
            r.policy,
            median(&r.to_95),
            median(&r.to_99),
            median(&r.to_optimum),
            fractions.join("  "),
            r.seconds
        );
    }
    Ok(ExitCode::SUCCESS)
}

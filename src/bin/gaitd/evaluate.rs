//! `gaitd evaluate`: the fitness of a gait file, and with `--trace` every move in detail.

use anyhow::{Context, Result};
use gaitd::capabilities::Capabilities;
use gaitd::gait::{Gait, classify};
use gaitd::model::{MOVES_PER_EVALUATION, Model, ModelVersion, StabilityReading, Weights};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Gait file: the paper's Figure 4 text, or JSON.
    gait: PathBuf,
    /// Capability file (TOML); defaults to the embedded capabilities for the gait's body plan.
    #[arg(long)]
    capabilities: Option<PathBuf>,
    /// Print every move: grounded legs, margin, forward movement, deductions.
    #[arg(long)]
    trace: bool,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
    /// Print the footfall diagram (stance filled) of the first moves.
    #[arg(long)]
    diagram: bool,
    /// Write the footfall diagram as SVG to this file.
    #[arg(long, value_name = "FILE")]
    svg: Option<PathBuf>,
    /// Moves to evaluate: at least 1, at most the model's exact limit (`Model::max_exact_moves`,
    /// about 5 x 10^5 on the default capabilities), so that the result is exact.
    #[arg(long, default_value_t = MOVES_PER_EVALUATION,
          value_parser = clap::value_parser!(u32).range(1..))]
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

pub fn load_capabilities(
    path: Option<&PathBuf>,
    plan: gaitd::body::BodyPlan,
) -> Result<Capabilities> {
    match path {
        None => Ok(Capabilities::defaults(plan)),
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading capability file {}", path.display()))?;
            let caps = Capabilities::from_toml(&text)
                .with_context(|| format!("in capability file {}", path.display()))?;
            anyhow::ensure!(
                caps.plan() == plan,
                "capability file {} is for {} legs, the gait for {}",
                path.display(),
                caps.plan().legs(),
                plan.legs()
            );
            Ok(caps)
        }
    }
}

pub fn run(args: Args) -> Result<ExitCode> {
    let text = std::fs::read_to_string(&args.gait)
        .with_context(|| format!("reading gait file {}", args.gait.display()))?;
    let gait =
        Gait::parse_any(&text).with_context(|| format!("in gait file {}", args.gait.display()))?;
    let caps = load_capabilities(args.capabilities.as_ref(), gait.plan())?;
    let model = Model::with_weights(&caps, Weights::of(args.model, caps.plan(), args.stability))
        .context("building the model")?;
    let exact_limit = model.max_exact_moves();
    if args.moves > exact_limit {
        // A bad command-line value, like clap's own refusals: exit status 2.
        eprintln!(
            "gaitd: --moves {}: at most {exact_limit} moves on these capabilities (beyond that the \
             tick sum or the fitness divisor reaches 2^53 and the result would not be exact)",
            args.moves
        );
        return Ok(ExitCode::from(2));
    }
    let evaluation = model.evaluate_sections(gait.start(), gait.iterative(), args.moves, 0);
    let class = classify(&model, &gait, 0);
    let trace = args
        .trace
        .then(|| model.trace_sections(gait.start(), gait.iterative(), args.moves, 0));
    if let Some(path) = &args.svg {
        let title = format!(
            "{} ({}-legged, fitness {:.3})",
            class,
            gait.plan().legs(),
            evaluation.fitness()
        );
        let svg = gaitd::diagram::to_svg(
            &model,
            &gait,
            gaitd::diagram::default_moves(&gait),
            0,
            &title,
        );
        std::fs::write(path, svg).with_context(|| format!("writing {}", path.display()))?;
    }
    if args.json {
        let report = serde_json::json!({
            "legs": gait.plan().legs(),
            "moves": evaluation.moves,
            "fitness": evaluation.fitness(),
            "ticks": evaluation.total_ticks,
            "model": args.model,
            "turn": model.turn_sections(gait.start(), gait.iterative(), args.moves, 0),
            "class": class.to_string(),
            "trace": trace,
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(ExitCode::SUCCESS);
    }
    if let Some(trace) = trace {
        let plan = gait.plan();
        println!(
            "{:>4}  {:<width$}  {:<legs$}  {:>6}  {:>8}  {:>8}  {:>9}  {:>8}",
            "move",
            "applied",
            "ground",
            "margin",
            "forward",
            "balance",
            "asymmetry",
            "score",
            width = plan.activation_bits() as usize,
            legs = plan.legs()
        );
        for m in &trace {
            let ground: String = (0..plan.legs())
                .map(|l| if m.stance >> l & 1 == 1 { '#' } else { '.' })
                .collect();
            println!(
                "{:>4}  {}  {}  {:>6.3}  {:>8.3}  {:>8.3}  {:>9.3}  {:>8.3}{}",
                m.index + 1,
                m.applied.to_compact(plan),
                ground,
                m.margin,
                m.forward,
                m.balance_deduction,
                m.asymmetry_deduction,
                m.score,
                if m.stable { "" } else { "  unstable" }
            );
        }
    }
    if args.diagram {
        print!(
            "{}",
            gaitd::diagram::to_terminal(&model, &gait, gaitd::diagram::default_moves(&gait), 0)
        );
    }
    println!(
        "fitness {:.6} over {} moves ({}-legged, {})",
        evaluation.fitness(),
        evaluation.moves,
        gait.plan().legs(),
        class
    );
    Ok(ExitCode::SUCCESS)
}

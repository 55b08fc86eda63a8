//! `gaitd evolve`: offline CGA runs (one seed or many, across threads) to a generation count,
//! writing the best gait, the paper's snapshot table, the learning curve and the winner's diagram.

use crate::evaluate::load_capabilities;
use anyhow::{Context, Result};
use gaitd::body::BodyPlan;
use gaitd::capabilities::Capabilities;
use gaitd::cga::config::{CgaConfig, CleanupAcceptance, Preset, Representation, SelectionScheme};
use gaitd::cga::{BestGait, CgaSettings, Engine};
use gaitd::gait::{classify, reference};
use gaitd::model::{Model, ModelVersion, StabilityReading, Weights};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// The generations at which the paper saved the population's fittest (section 5).
pub const SNAPSHOT_GENERATIONS: [u64; 7] = [0, 10, 100, 200, 500, 1000, 2000];

#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// Body plan: 6 or 8 legs.
    #[arg(long, default_value = "6")]
    pub legs: BodyPlan,
    /// Generations per run (default: the configuration's, 2000).
    #[arg(long)]
    pub generations: Option<u64>,
    /// Individuals per generation (default: the configuration's, 64).
    #[arg(long)]
    pub population: Option<usize>,
    /// Seed of the first run; run k uses seed + k.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of runs (seeds).
    #[arg(long, default_value_t = 1)]
    pub runs: usize,
    /// Threads to spread the runs over; results are the same for any number.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Capability file (TOML); default: the embedded capabilities of the body plan.
    #[arg(long)]
    pub capabilities: Option<PathBuf>,
    /// CGA configuration file (TOML, the fields of docs/cga.md); flags below override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Starting values: `improved` (the default here: the paper's operators and the improvements
    /// of docs/cga.md) or `paper` (the paper's operators only). Overrides the file's `preset`.
    #[arg(long)]
    pub preset: Option<Preset>,
    /// Directory for the best gait, snapshot CSV, learning curve and diagram.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Machine-readable report on stdout.
    #[arg(long)]
    pub json: bool,
    /// Fitness the fractions are taken of (default: six legs the tripod's fitness, eight legs
    /// the model's per-move bound).
    #[arg(long)]
    pub reference: Option<f64>,
    /// Walking model (docs/model.md): `v2` (the default), `v3` (the transit plane, section 14),
    /// `v4` (its feet weighted by their elastic loads, section 15), `v5` (those feet and loads
    /// where the strokes have carried them, section 16), `v6` (version 5 scored by the travel
    /// along the initial heading, section 17) or `paper` (the paper's model, version 1).
    #[arg(long, default_value = "v2")]
    pub model: ModelVersion,
    /// Reading of the paper's stability deductions (docs/model.md, "The eight-legged optimum"):
    /// `standard` or `spread` (0.25 u per extreme leg off the ground, eight legs).
    #[arg(long, default_value = "standard")]
    pub stability: StabilityReading,
    /// Seed the initial population with the certified optimum's witness gaits (the 100-move and
    /// the long-run one, as the daemon's learner takes them from its solver: in place of the worst
    /// individuals, where the chromosome sizes can play them). Without it the CGA runs alone, as
    /// in the paper.
    #[arg(long)]
    pub seed_optimum: bool,
    #[command(flatten)]
    pub ablation: Ablation,
}

/// Switches for ablations and for the improvements over the paper.
#[derive(clap::Args, Clone, Debug, Default, Serialize)]
pub struct Ablation {
    /// Ignore and never search the inhibitors.
    #[arg(long)]
    pub no_inhibitors: bool,
    /// Ignore and never search the coordinators.
    #[arg(long)]
    pub no_coordinators: bool,
    /// No gene-by-gene evaluation (clean-up operator).
    #[arg(long)]
    pub no_gene_eval: bool,
    /// No inhibitor/coordinator DFS.
    #[arg(long)]
    pub no_dfs: bool,
    /// No gene-by-gene crossover.
    #[arg(long)]
    pub no_gene_by_gene: bool,
    /// No single-point crossover of the start section.
    #[arg(long)]
    pub no_start_crossover: bool,
    /// No circular crossover of the iterative section.
    #[arg(long)]
    pub no_circular_crossover: bool,
    /// No gene replace mutation.
    #[arg(long)]
    pub no_gene_replace: bool,
    /// No gene mutate (bit flip) mutation.
    #[arg(long)]
    pub no_gene_mutate: bool,
    /// No diversity feedback on the temperature (the falling schedule alone).
    #[arg(long)]
    pub no_diversity: bool,
    /// Variable-length chromosomes (plain activation lists).
    #[arg(long)]
    pub variable_length: bool,
    /// Selection on fitness minus the population's worst (improvement over plain roulette).
    #[arg(long)]
    pub windowed_selection: bool,
    /// Keep a gene-by-gene clean-up only if it does not lower fitness (improvement).
    #[arg(long)]
    pub guarded_cleanup: bool,
}

impl Ablation {
    pub fn apply(&self, config: &mut CgaConfig) {
        if self.no_inhibitors {
            config.inhibitors = false;
        }
        if self.no_coordinators {
            config.coordinators = false;
        }
        if self.no_gene_eval {
            config.gene_eval.enabled = false;
        }
        if self.no_dfs {
            config.dfs.enabled = false;
        }
        if self.no_gene_by_gene {
            config.crossover.gene_by_gene = false;
        }
        if self.no_start_crossover {
            config.crossover.start_single_point = false;
        }
        if self.no_circular_crossover {
            config.crossover.circular = false;
        }
        if self.no_gene_replace {
            config.mutation.gene_replace = false;
        }
        if self.no_gene_mutate {
            config.mutation.gene_mutate = false;
        }
        if self.no_diversity {
            config.temperature.diversity_feedback = false;
        }
        if self.variable_length {
            config.representation = Representation::Variable;
        }
        if self.windowed_selection {
            config.selection = SelectionScheme::WindowedRoulette;
        }
        if self.guarded_cleanup {
            config.gene_eval.acceptance = CleanupAcceptance::IfNotWorse;
        }
    }
}

/// One finished run.
#[derive(Clone, Debug, Serialize)]
pub struct RunResult {
    pub run: usize,
    pub seed: u64,
    /// Best fitness after each generation, index 0 = the initial population.
    #[serde(skip)]
    pub curve: Vec<f64>,
    pub snapshots: Vec<(u64, f64)>,
    pub final_fitness: f64,
    pub class: String,
    /// First generation whose best reached the reference (within 1e-9), if any.
    pub reached_reference_at: Option<u64>,
    /// First generation whose best reached 99 % of the reference, if any.
    pub reached_99_at: Option<u64>,
    pub seconds: f64,
    pub evaluations: u64,
    /// Witness gaits of the certified optimum that joined the initial population.
    pub seeded: usize,
    #[serde(skip)]
    pub best: BestGait,
}

/// A configured batch of runs.
pub struct Batch {
    pub plan: BodyPlan,
    pub settings: CgaSettings,
    pub model: Model,
    pub generations: u64,
    pub seed: u64,
    pub runs: usize,
    pub jobs: usize,
    pub reference: Reference,
    /// Gaits adopted into every run's initial population (`--seed-optimum`); empty: the CGA alone.
    pub seed_gaits: Vec<gaitd::gait::Gait>,
}

/// What the fractions are taken of.
#[derive(Clone, Debug, Serialize)]
pub struct Reference {
    /// u per move.
    pub fitness: f64,
    /// `optimum` (certified by `gaitd optimum`), `bound` (an upper bound) or `given`.
    pub kind: &'static str,
}

/// Six legs: the certified optimum (exact in well under a second); if the model is too large
/// for an exact answer, or for eight legs (whose exact solution takes seconds), the upper bound of
/// docs/optimum.md, which at the defaults equals the best known gait's fitness (10.0).
pub fn default_reference(model: &Model) -> Reference {
    use gaitd::model::optimum::{OptimumLimits, Solution, solve, upper_bound};
    if model.plan() == BodyPlan::Six
        && let Ok(Solution::Exact(optimum)) = solve(model, &OptimumLimits::default())
    {
        return Reference {
            fitness: optimum.gain.fitness(),
            kind: "optimum",
        };
    }
    Reference {
        fitness: upper_bound(model).fitness(),
        kind: "bound",
    }
}

/// The best known eight-legged gait's fitness on the model (the quadripod).
pub fn quadripod_fitness(model: &Model) -> f64 {
    let q = reference::quadripod();
    model
        .evaluate_sections(q.start(), q.iterative(), 100, 0)
        .fitness()
}

pub fn load_settings(path: Option<&PathBuf>, preset: Option<Preset>) -> Result<CgaConfig> {
    let Some(path) = path else {
        return Ok(preset.unwrap_or_default().config());
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading CGA configuration {}", path.display()))?;
    CgaConfig::from_toml(&text, preset)
        .with_context(|| format!("in CGA configuration {}", path.display()))
}

fn run_one(batch: &Batch, run: usize, progress: Option<&ProgressBar>) -> RunResult {
    let seed = batch.seed.wrapping_add(run as u64);
    let started = Instant::now();
    let mut engine = Engine::new(
        batch.settings.clone(),
        gaitd::guard::GuardLimits::default(),
        batch.model.clone(),
        seed,
    );
    let seeded = batch
        .seed_gaits
        .iter()
        .filter(|gait| engine.adopt(gait))
        .count();
    let mut curve = Vec::with_capacity(batch.generations as usize + 1);
    curve.push(engine.best().fitness);
    for _ in 0..batch.generations {
        curve.push(engine.step().best_fitness);
        if let Some(bar) = progress {
            bar.inc(1);
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    let best = engine.best();
    let class = classify(&batch.model, &best.gait, 0);
    let reached = |target: f64| {
        curve
            .iter()
            .position(|&f| f >= target - 1e-9)
            .map(|g| g as u64)
    };
    RunResult {
        run,
        seed,
        snapshots: SNAPSHOT_GENERATIONS
            .iter()
            .filter(|&&g| g <= batch.generations)
            .map(|&g| (g, curve[g as usize]))
            .collect(),
        final_fitness: best.fitness,
        class: class.to_string(),
        reached_reference_at: reached(batch.reference.fitness),
        reached_99_at: reached(0.99 * batch.reference.fitness),
        curve,
        seconds,
        evaluations: engine.evaluations(),
        seeded,
        best,
    }
}

/// Runs the batch over `jobs` threads; each run depends only on its seed, so the results equal
/// the serial ones.
pub fn run_batch(batch: &Batch, show_progress: bool) -> Vec<RunResult> {
    let progress = show_progress.then(|| {
        let bar = ProgressBar::new(batch.runs as u64 * batch.generations);
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} generations ({eta} left)",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar
    });
    let next = AtomicUsize::new(0);
    let jobs = batch.jobs.clamp(1, batch.runs.max(1));
    let mut results: Vec<RunResult> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..jobs)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let run = next.fetch_add(1, Ordering::Relaxed);
                        if run >= batch.runs {
                            return mine;
                        }
                        mine.push(run_one(batch, run, progress.as_ref()));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().expect("a run panicked"))
            .collect()
    });
    if let Some(bar) = progress {
        bar.finish_and_clear();
    }
    results.sort_by_key(|r| r.run);
    results
}

/// The index of the winning run: highest final fitness, the earliest run on ties.
pub fn winner(results: &[RunResult]) -> usize {
    let mut best = 0;
    for (i, r) in results.iter().enumerate() {
        if r.final_fitness > results[best].final_fitness {
            best = i;
        }
    }
    best
}

/// Mean, min and max of the runs' best fitness at every generation.
pub fn curve_stats(results: &[RunResult]) -> Vec<(f64, f64, f64)> {
    let len = results.iter().map(|r| r.curve.len()).min().unwrap_or(0);
    (0..len)
        .map(|g| {
            let values: Vec<f64> = results.iter().map(|r| r.curve[g]).collect();
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            let min = values.iter().copied().fold(f64::INFINITY, f64::min);
            let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (mean, min, max)
        })
        .collect()
}

/// The learning curve (Figures 14 and 15) as SVG: mean, min and max best fitness per generation.
/// The SVG backend writes text as `<text>` elements for the viewer to lay out, so no font is
/// bundled (plotters' built-in size estimate places the labels).
pub fn write_curve_svg(
    path: &Path,
    title: &str,
    stats: &[(f64, f64, f64)],
    reference: f64,
) -> Result<()> {
    use plotters::prelude::*;
    let generations = stats.len().saturating_sub(1).max(1) as f64;
    let low = stats.iter().map(|s| s.1).fold(reference, f64::min).min(0.0);
    let high = reference.max(stats.iter().map(|s| s.2).fold(0.0, f64::max)) * 1.05;
    let root = SVGBackend::new(path, (800, 500)).into_drawing_area();
    let draw = || -> Result<(), Box<dyn std::error::Error + '_>> {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0f64..generations, low..high)?;
        chart
            .configure_mesh()
            .x_desc("generation")
            .y_desc("best fitness (u per move)")
            .draw()?;
        let series = |pick: fn(&(f64, f64, f64)) -> f64| {
            stats
                .iter()
                .enumerate()
                .map(move |(g, s)| (g as f64, pick(s)))
        };
        chart
            .draw_series(LineSeries::new(series(|s| s.2), BLUE.mix(0.5)))?
            .label("max")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.mix(0.5)));
        chart
            .draw_series(LineSeries::new(series(|s| s.0), BLACK.stroke_width(2)))?
            .label("mean")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(series(|s| s.1), RED.mix(0.5)))?
            .label("min")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.mix(0.5)));
        chart
            .draw_series(LineSeries::new(
                [(0.0, reference), (generations, reference)],
                GREEN.mix(0.6),
            ))?
            .label("reference")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREEN.mix(0.6)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow::anyhow!("drawing {}: {e}", path.display()))
}

/// A chromosome on one line: `activation x repetitions` per gene, `|` between the sections.
pub fn gene_listing(plan: BodyPlan, record: &gaitd::published::ChromosomeRecord) -> String {
    let genes = |list: &[gaitd::published::GeneRecord]| -> String {
        list.iter()
            .map(|g| format!("{}x{}", g.activation.to_compact(plan), g.repetitions))
            .collect::<Vec<_>>()
            .join(" ")
    };
    format!("{} | {}", genes(&record.start), genes(&record.iterative))
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// The snapshot table as CSV: one row per run and snapshot generation.
pub fn snapshots_csv(results: &[RunResult], reference: f64) -> String {
    let mut csv = String::from("run,seed,generation,best_fitness,fraction_of_reference\n");
    for r in results {
        for &(g, f) in &r.snapshots {
            csv.push_str(&format!(
                "{},{},{},{:.6},{:.6}\n",
                r.run,
                r.seed,
                g,
                f,
                f / reference
            ));
        }
    }
    csv
}

fn write_outputs(dir: &Path, batch: &Batch, results: &[RunResult]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let win = &results[winner(results)];
    write(&dir.join("best.txt"), &win.best.gait.to_text())?;
    write(&dir.join("best.json"), &win.best.gait.to_json())?;
    let chromosome = serde_json::json!({
        "seed": win.seed,
        "fitness": win.best.fitness,
        "generation": win.best.generation,
        "class": win.class,
        "chromosome": win.best.record,
    });
    write(
        &dir.join("best-chromosome.json"),
        &serde_json::to_string_pretty(&chromosome)?,
    )?;
    write(
        &dir.join("snapshots.csv"),
        &snapshots_csv(results, batch.reference.fitness),
    )?;
    let title = format!(
        "{}-legged CGA, {} run{}, population {}",
        batch.plan.legs(),
        results.len(),
        if results.len() == 1 { "" } else { "s" },
        batch.settings.population
    );
    write_curve_svg(
        &dir.join("curve.svg"),
        &title,
        &curve_stats(results),
        batch.reference.fitness,
    )?;
    let gait = &win.best.gait;
    let moves = gaitd::diagram::default_moves(gait);
    write(
        &dir.join("best-diagram.txt"),
        &gaitd::diagram::to_terminal(&batch.model, gait, moves, 0),
    )?;
    let caption = format!(
        "seed {}: {} at {:.3} u per move",
        win.seed, win.class, win.final_fitness
    );
    write(
        &dir.join("best-diagram.svg"),
        &gaitd::diagram::to_svg(&batch.model, gait, moves, 0, &caption),
    )?;
    Ok(())
}

/// Builds the batch from the command line.
pub fn batch_from_args(args: &Args) -> Result<Batch> {
    let mut config = load_settings(args.config.as_ref(), args.preset)?;
    if let Some(g) = args.generations {
        config.generations = g;
    }
    if let Some(p) = args.population {
        config.population = p;
    }
    args.ablation.apply(&mut config);
    let settings = config.check().context("CGA settings")?;
    let caps: Capabilities = load_capabilities(args.capabilities.as_ref(), args.legs)?;
    let model = Model::with_weights(&caps, Weights::of(args.model, caps.plan(), args.stability))
        .context("building the model")?;
    anyhow::ensure!(args.runs >= 1, "--runs must be at least 1");
    let reference = match args.reference {
        Some(fitness) => {
            anyhow::ensure!(
                fitness.is_finite() && fitness > 0.0,
                "--reference must be a positive fitness, not {fitness}"
            );
            Reference {
                fitness,
                kind: "given",
            }
        }
        None => default_reference(&model),
    };
    let seed_gaits = if args.seed_optimum {
        let limits = gaitd::model::optimum::OptimumLimits {
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            ..Default::default()
        };
        let certificate = gaitd::anytime::certify(&model, settings.moves, &limits, &|| false, None)
            .context("computing the certified optimum for --seed-optimum")?;
        anyhow::ensure!(
            certificate.exact(),
            "--seed-optimum: the model is too large for an exact optimum (upper bound {:.6}), so \
             there is no witness gait to seed",
            certificate.horizon_fitness()
        );
        certificate.witnesses().into_iter().cloned().collect()
    } else {
        Vec::new()
    };
    Ok(Batch {
        plan: args.legs,
        generations: settings.generations,
        settings,
        model,
        seed: args.seed,
        runs: args.runs,
        jobs: args.jobs.max(1),
        reference,
        seed_gaits,
    })
}

pub fn run(args: Args) -> Result<ExitCode> {
    let batch = batch_from_args(&args)?;
    let results = run_batch(&batch, std::io::stderr().is_terminal());
    if let Some(dir) = &args.out {
        write_outputs(dir, &batch, &results)?;
    }
    let win = &results[winner(&results)];
    if args.json {
        let report = serde_json::json!({
            "legs": batch.plan.legs(),
            "generations": batch.generations,
            "population": batch.settings.population,
            "reference": batch.reference,
            "settings": batch.settings,
            "runs": results,
            "winner": {
                "run": win.run,
                "seed": win.seed,
                "fitness": win.final_fitness,
                "class": win.class,
                "gait": win.best.gait,
            },
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(ExitCode::SUCCESS);
    }
    if !batch.seed_gaits.is_empty() {
        println!(
            "seeded with the certified optimum's witnesses: {} of {} joined the population",
            results[0].seeded,
            batch.seed_gaits.len()
        );
    }
    for r in &results {
        println!(
            "seed {:>4}: best {:.4} ({:.1}% of the {} {:.4}) {} in {:.3} s{}",
            r.seed,
            r.final_fitness,
            100.0 * r.final_fitness / batch.reference.fitness,
            batch.reference.kind,
            batch.reference.fitness,
            r.class,
            r.seconds,
            r.reached_reference_at
                .map(|g| format!(", reference reached at generation {g}"))
                .unwrap_or_default()
        );
    }
    println!(
        "winner: seed {} fitness {:.4} ({}), genes {}",
        win.seed,
        win.final_fitness,
        win.class,
        gene_listing(batch.plan, &win.best.record)
    );
    let gait = &win.best.gait;
    print!(
        "{}",
        gaitd::diagram::to_terminal(&batch.model, gait, gaitd::diagram::default_moves(gait), 0)
    );
    Ok(ExitCode::SUCCESS)
}

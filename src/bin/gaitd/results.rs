//! `gaitd results`: the CGA result tables of docs/results.md (reproduction of the paper, the
//! improved algorithm, ablations, timing) and their learning-curve plots, from one command.

use crate::evolve::{
    Batch, Reference, RunResult, SNAPSHOT_GENERATIONS, curve_stats, default_reference,
    quadripod_fitness, run_batch, write_curve_svg,
};
use anyhow::{Context, Result};
use gaitd::body::BodyPlan;
use gaitd::capabilities::Capabilities;
use gaitd::cga::config::{CgaConfig, Preset, Probability, Representation};
use gaitd::model::optimum::upper_bound;
use gaitd::model::{Model, ModelVersion, StabilityReading, Weights};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// Seeds per configuration (the tables use 30).
    #[arg(long, default_value_t = 30)]
    runs: usize,
    /// Threads to spread the runs over (results do not depend on it; times per run do).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// First seed; run k uses seed + k.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Generations per run.
    #[arg(long, default_value_t = 2000)]
    generations: u64,
    /// Directory for results.md and the plots (results/*.svg).
    #[arg(long, default_value = "docs")]
    out: PathBuf,
    /// Runs timed one at a time, on one thread, for the speed table.
    #[arg(long, default_value_t = 5)]
    timed_runs: usize,
    /// Readings of the paper's under-specified points to measure on the `paper` preset (TOML,
    /// docs/results.md "Readings"); `--readings ""` skips the table.
    #[arg(long, default_value = "docs/paper-readings.toml")]
    readings: PathBuf,
    /// Walking model the runs are scored by (docs/model.md): `v2` (the default), `v3`, `v4`,
    /// `v5`, `v6` or `paper`.
    #[arg(long, default_value = "v2")]
    model: ModelVersion,
}

/// One reading of an under-specified point of the paper: a table of CGA fields over `paper`.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Reading {
    /// The under-specified point.
    point: String,
    /// What this reading takes it to mean.
    reading: String,
    /// The paper's sentence the reading rests on.
    sentence: String,
    /// Fields over the `paper` preset (the fields of docs/cga.md), laid over it as it is read.
    cga: CgaConfig,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ReadingsFile {
    reading: Vec<Reading>,
}

fn load_readings(path: &std::path::Path) -> Result<Vec<(Reading, CgaConfig)>> {
    if path.as_os_str().is_empty() {
        return Ok(vec![]);
    }
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the readings file {}", path.display()))?;
    let context = || format!("in readings file {}", path.display());
    let mut root = toml::de::DeTable::parse(&text).with_context(context)?;
    if let Some(toml::de::DeValue::Array(readings)) = root
        .get_mut()
        .get_mut("reading")
        .map(toml::Spanned::get_mut)
    {
        for reading in readings.iter_mut() {
            if let toml::de::DeValue::Table(reading) = reading.get_mut() {
                Preset::lay_under_key(reading, "cga", Some(Preset::Paper)).with_context(context)?;
            }
        }
    }
    let file =
        ReadingsFile::deserialize(toml::de::Deserializer::from(root)).with_context(context)?;
    Ok(file
        .reading
        .into_iter()
        .map(|r| {
            let config = r.cga.clone();
            (r, config)
        })
        .collect())
}

/// A change to a configuration, for one row of the ablation table.
type Change = fn(&mut CgaConfig);

/// One configuration of the tables.
struct Variant {
    name: String,
    config: CgaConfig,
}

fn variants() -> (Vec<Variant>, Vec<Variant>) {
    let paper = CgaConfig::default;
    let improved = CgaConfig::improved;
    let with = |base: fn() -> CgaConfig, change: Change| {
        let mut config = base();
        change(&mut config);
        config
    };
    let main = vec![
        Variant {
            name: "improved".into(),
            config: improved(),
        },
        Variant {
            name: "paper".into(),
            config: paper(),
        },
    ];
    let mut ablations = vec![Variant {
        name: "bare CGA (paper without coordinators, inhibitors, special operators, gene-by-gene \
               crossover, diversity feedback)"
            .into(),
        config: with(paper, |c| {
            c.coordinators = false;
            c.inhibitors = false;
            c.gene_eval.enabled = false;
            c.dfs.enabled = false;
            c.crossover.gene_by_gene = false;
            c.temperature.diversity_feedback = false;
        }),
    }];
    for (base_name, base) in [
        ("paper", paper as fn() -> CgaConfig),
        ("improved", improved),
    ] {
        let rows: [(&str, Change); 5] = [
            ("without inhibitors", |c| c.inhibitors = false),
            ("without coordinators", |c| c.coordinators = false),
            ("without gene-by-gene evaluation", |c| {
                c.gene_eval.enabled = false
            }),
            ("without DFS", |c| c.dfs.enabled = false),
            ("variable-length chromosomes", |c| {
                c.representation = Representation::Variable
            }),
        ];
        for (what, change) in rows {
            ablations.push(Variant {
                name: format!("{base_name} {what}"),
                config: with(base, change),
            });
        }
    }
    let improvements: [(&str, Change); 5] = [
        ("improved without leg shifts and swaps", |c| {
            c.mutation.leg_shift_rate = gaitd::cga::config::Probability::ZERO;
            c.dfs.leg_shift = false;
        }),
        (
            "improved without task genes in the DFS (and not on the elite)",
            |c| {
                c.dfs.task_genes = false;
                c.dfs.elite = false;
            },
        ),
        ("improved without restarts", |c| {
            c.stagnation.generations = 0
        }),
        ("improved with mutation rates 0.12 and 0.04", |c| {
            c.mutation.mutate_rate = Probability::try_from(0.12).expect("a probability");
            c.mutation.replace_rate = Probability::try_from(0.04).expect("a probability");
        }),
        ("improved with random repetitions in 0-255", |c| {
            c.initial_max_repetitions = u8::MAX
        }),
    ];
    for (name, change) in improvements {
        ablations.push(Variant {
            name: name.into(),
            config: with(improved, change),
        });
    }
    (main, ablations)
}

struct Outcome {
    results: Vec<RunResult>,
    reference: Reference,
}

fn percent(fitness: f64, reference: f64) -> String {
    format!("{:.1}", 100.0 * fitness / reference)
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
    }
}

/// Median over all runs of the generation a target was reached, unreached runs counting as never:
/// `None` when half or more never reached it.
fn median_generation(reached: impl Iterator<Item = Option<u64>>) -> Option<u64> {
    let mut values: Vec<u64> = reached.map(|g| g.unwrap_or(u64::MAX)).collect();
    values.sort_unstable();
    let middle = *values.get(values.len().saturating_sub(1) / 2)?;
    (middle != u64::MAX).then_some(middle)
}

fn generation_text(g: Option<u64>) -> String {
    g.map(|g| g.to_string()).unwrap_or_else(|| "—".into())
}

fn classes(results: &[RunResult]) -> String {
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for r in results {
        *counts.entry(r.class.clone()).or_default() += 1;
    }
    let mut list: Vec<(String, usize)> = counts.into_iter().collect();
    list.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    list.iter()
        .map(|(class, n)| format!("{class} ×{n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Runs whose best had reached `fraction` of the reference by generation `g`.
fn reached_by(o: &Outcome, g: u64, fraction: f64) -> usize {
    o.results
        .iter()
        .filter(|r| {
            r.curve
                .get(g as usize)
                .or(r.curve.last())
                .is_some_and(|&f| f >= fraction * o.reference.fitness - 1e-9)
        })
        .count()
}

/// Mean final best fitness, u per move.
fn mean_final(o: &Outcome) -> f64 {
    o.results.iter().map(|r| r.final_fitness).sum::<f64>() / o.results.len() as f64
}

/// The gait classes of the winners that reached 95 % of the reference (Figure 16's "near
/// optimality"), and how many winners did.
fn near_optimal_classes(o: &Outcome) -> String {
    let near: Vec<RunResult> = o
        .results
        .iter()
        .filter(|r| r.final_fitness >= 0.95 * o.reference.fitness - 1e-9)
        .cloned()
        .collect();
    if near.is_empty() {
        "none".into()
    } else {
        format!("{} of {}: {}", near.len(), o.results.len(), classes(&near))
    }
}

/// The paper's claims (sections 5-6) a configuration is judged by: which it contradicts.
fn verdict(six: &Outcome, eight: &Outcome, generations: u64) -> String {
    let n = six.results.len();
    let most = n / 2 + 1;
    let mut failed = Vec::new();
    if reached_by(six, generations.min(2000), 1.0) < most {
        failed.push("S1");
    }
    if reached_by(six, 500, 1.0) < most {
        failed.push("S2");
    }
    if mean_final(eight) < 0.947 * eight.reference.fitness {
        failed.push("E1");
    }
    if failed.is_empty() {
        "meets S1, S2, E1".into()
    } else {
        format!("contradicts {}", failed.join(", "))
    }
}

const CLAIMS: &str = "The paper's claims, as the verdicts test them (30 seeds; \"most\" = at \
     least 16):\n\n\
     - **S1** (six legs): \"it continued to refine the population's gaits until an optimal one \
     (with a fitness of 9.5) was attained by generation 2000\": most seeds at the optimum by \
     generation 2000.\n\
     - **S2** (six legs): \"This was the result of a tripod gait, which was learned after only 500 \
     generations\": most seeds at the optimum by generation 500.\n\
     - **E1** (eight legs): \"The CGA training on the eight-legged robot simulation resulted in \
     average fitnesses of 9 (9.5 still optimal) by generation 2000\": a mean best of at least \
     94.7 % of the optimum at generation 2000.\n\
     - Figure 16 (eight legs): \"an interesting variation of plausible gaits ... All showed near \
     optimality\": the winners at 95 % or more are of several kinds (quadripod and others).\n";

fn write_summary(
    md: &mut String,
    paper6: &Outcome,
    improved6: &Outcome,
    paper8: &Outcome,
    improved8: &Outcome,
    spread: &[(&str, Outcome)],
) -> Result<()> {
    let spread_of = |name: &str| {
        spread
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, o)| o)
            .expect("spread outcome")
    };
    let six_line = |o: &Outcome| {
        format!(
            "{}/{} reach {:.1} by 2000, {}/{} by 500; mean {} % at 2000",
            reached_by(o, 2000, 1.0),
            o.results.len(),
            o.reference.fitness,
            reached_by(o, 500, 1.0),
            o.results.len(),
            percent(mean_final(o), o.reference.fitness)
        )
    };
    let eight_line = |o: &Outcome| {
        format!(
            "mean {:.2} u/move = {} % of {:.1} at 2000; {}/{} within 99 %",
            mean_final(o),
            percent(mean_final(o), o.reference.fitness),
            o.reference.fitness,
            reached_by(o, 2000, 0.99),
            o.results.len()
        )
    };
    writeln!(
        md,
        "## The paper, the `paper` preset, the `improved` preset\n"
    )?;
    writeln!(
        md,
        "| | the paper (sections 5-6, Figures 14-16) | `paper` preset (the paper's operators only) | `improved` preset |"
    )?;
    writeln!(md, "|---|---|---|---|")?;
    writeln!(
        md,
        "| six legs | fitness 9.5, the optimum, attained by generation 2000; the tripod learned after 500 | {} | {} |",
        six_line(paper6),
        six_line(improved6)
    )?;
    writeln!(
        md,
        "| eight legs | average fitness 9 by generation 2000, \"9.5 still optimal\" (94.7 %) | {} | {} |",
        eight_line(paper8),
        eight_line(improved8)
    )?;
    writeln!(
        md,
        "| eight legs, `spread` stability (docs/model.md: the quadripod scores 9.5) | as above | {} | {} |",
        eight_line(spread_of("paper")),
        eight_line(spread_of("improved"))
    )?;
    writeln!(
        md,
        "| eight-legged winners at ≥ 95 % (Figure 16: quadripod and other near-optimal gaits) | several kinds | {} | {} |",
        near_optimal_classes(paper8),
        near_optimal_classes(improved8)
    )?;
    writeln!(
        md,
        "| eight-legged optimum | 9.5 | 10.0 (the quadripod; the default model); 9.5 with `--stability spread` | same |\n"
    )?;
    writeln!(
        md,
        "Verdicts: `paper` preset {}; `improved` preset {}. The readings of the paper's \
         under-specified points that were measured to choose the `paper` preset are in \
         [Readings](#readings-of-the-papers-under-specified-points) below.\n\n{CLAIMS}",
        verdict(paper6, paper8, 2000),
        verdict(improved6, improved8, 2000)
    )?;
    Ok(())
}

fn write_readings(
    md: &mut String,
    path: &std::path::Path,
    generations: u64,
    rows: &[(&Reading, Outcome, Outcome)],
) -> Result<()> {
    writeln!(md, "\n## Readings of the paper's under-specified points\n")?;
    writeln!(
        md,
        "Each row is the `paper` preset with the fields of one reading changed (the readings and \
         their fields: `{}`); the same seeds as above. Six legs: runs at the optimum by \
         generation 500 and {generations}, the mean best at {generations}. Eight legs: runs within \
         99 % of the bound, the mean best, and the kinds of winner at 95 % or more. The verdict \
         names the claims (above) the result contradicts. The paper's sentence each reading \
         rests on is quoted in docs/cga.md.\n",
        path.display()
    )?;
    writeln!(
        md,
        "| point | reading | 6: optimum by 500 | by {generations} | mean % | 8: ≥ 99 % | mean % | 8: winners ≥ 95 % | verdict |"
    )?;
    writeln!(md, "|---|---|---:|---:|---:|---:|---:|---|---|")?;
    for (reading, six, eight) in rows {
        writeln!(
            md,
            "| {} | {} | {}/{} | {}/{} | {} | {}/{} | {} | {} | {} |",
            reading.point,
            reading.reading,
            reached_by(six, 500, 1.0),
            six.results.len(),
            reached_by(six, generations, 1.0),
            six.results.len(),
            percent(mean_final(six), six.reference.fitness),
            reached_by(eight, generations, 0.99),
            eight.results.len(),
            percent(mean_final(eight), eight.reference.fitness),
            near_optimal_classes(eight),
            verdict(six, eight, generations)
        )?;
    }
    writeln!(md, "\nWhat each reading rests on:\n")?;
    for (reading, _, _) in rows {
        writeln!(md, "- {}: \"{}\"", reading.reading, reading.sentence)?;
    }
    writeln!(md)?;
    Ok(())
}

pub fn run(args: Args) -> Result<ExitCode> {
    anyhow::ensure!(args.runs >= 1, "--runs must be at least 1");
    let started = Instant::now();
    let plot_dir = args.out.join("results");
    std::fs::create_dir_all(&plot_dir)
        .with_context(|| format!("creating {}", plot_dir.display()))?;
    let show = std::io::stderr().is_terminal();
    let (main, ablations) = variants();
    let models: Vec<(BodyPlan, Model, Reference)> = BodyPlan::ALL
        .iter()
        .map(|&plan| {
            let weights = Weights::of(args.model, plan, StabilityReading::Standard);
            let model =
                Model::with_weights(&Capabilities::defaults(plan), weights).expect("default model");
            let reference = default_reference(&model);
            (plan, model, reference)
        })
        .collect();
    let run_on =
        |name: &str, config: &CgaConfig, model: &Model, reference: &Reference| -> Result<Outcome> {
            let plan = model.plan();
            let config = CgaConfig {
                generations: args.generations,
                ..config.clone()
            };
            let settings = config
                .check()
                .with_context(|| format!("settings of {name}"))?;
            if show {
                eprintln!("{}-legged: {name}", plan.legs());
            }
            let batch = Batch {
                plan,
                generations: args.generations,
                settings,
                model: model.clone(),
                seed: args.seed,
                runs: args.runs,
                jobs: args.jobs,
                reference: reference.clone(),
                seed_gaits: Vec::new(),
            };
            Ok(Outcome {
                results: run_batch(&batch, show),
                reference: reference.clone(),
            })
        };
    let run_variant = |variant: &Variant, plan: BodyPlan| -> Result<Outcome> {
        let (_, model, reference) = models.iter().find(|(p, _, _)| *p == plan).unwrap();
        run_on(&variant.name, &variant.config, model, reference)
    };
    let readings = load_readings(&args.readings)?;

    // Main tables.
    let mut main_outcomes = Vec::new();
    for variant in &main {
        for (plan, _, _) in &models {
            let outcome = run_variant(variant, *plan)?;
            let stats = curve_stats(&outcome.results);
            let title = format!(
                "{}-legged CGA ({}), {} seeds: best fitness per generation",
                plan.legs(),
                variant.name,
                args.runs
            );
            let file = plot_dir.join(format!("curve-{}-{}.svg", plan.legs(), variant.name));
            write_curve_svg(&file, &title, &stats, outcome.reference.fitness)?;
            main_outcomes.push((variant.name.as_str(), *plan, outcome));
        }
    }
    let find_main = |name: &str, plan: BodyPlan| -> &Outcome {
        main_outcomes
            .iter()
            .find(|(n, p, _)| *n == name && *p == plan)
            .map(|(_, _, o)| o)
            .expect("main outcome")
    };
    // Eight legs on the model's `spread` stability reading (docs/model.md), where the quadripod
    // scores the paper's 9.5: both presets, against the quadripod's fitness there.
    let spread_model = Model::with_weights(
        &Capabilities::defaults(BodyPlan::Eight),
        Weights::of(args.model, BodyPlan::Eight, StabilityReading::Spread),
    )
    .expect("default model");
    let spread_reference = Reference {
        fitness: quadripod_fitness(&spread_model),
        kind: "quadripod",
    };
    let spread_outcomes: Vec<(&str, Outcome)> = main
        .iter()
        .map(|v| {
            Ok((
                v.name.as_str(),
                run_on(
                    &format!("{} (spread stability)", v.name),
                    &v.config,
                    &spread_model,
                    &spread_reference,
                )?,
            ))
        })
        .collect::<Result<_>>()?;

    let mut md = String::new();
    writeln!(md, "# CGA results\n")?;
    writeln!(
        md,
        "Produced by `gaitd results --model {} --runs {} --jobs {} --seed {} --generations {}` \
         (`cargo run --release -- results ...`), which rewrites this page and the plots in \
         `{}/`. Every number below comes from that run; rerunning it gives the same fitnesses \
         (runs are deterministic per seed) and similar times. Seeds {}..={}. The algorithm and \
         every interpretation of the paper are in docs/cga.md.\n",
        args.model.name(),
        args.runs,
        args.jobs,
        args.seed,
        args.generations,
        plot_dir.display(),
        args.seed,
        args.seed + args.runs as u64 - 1
    )?;
    write_summary(
        &mut md,
        find_main("paper", BodyPlan::Six),
        find_main("improved", BodyPlan::Six),
        find_main("paper", BodyPlan::Eight),
        find_main("improved", BodyPlan::Eight),
        &spread_outcomes,
    )?;
    let six = &models[0];
    let eight = &models[1];
    let bound8 = upper_bound(&eight.1).fitness();
    let quad = quadripod_fitness(&eight.1);
    writeln!(
        md,
        "References: six legs, the certified optimum **{:.4}** u/move (`gaitd optimum --legs 6`, \
         the tripod; docs/optimum.md); eight legs, the upper bound **{:.4}** (docs/optimum.md), \
         which the quadripod's {:.4} meets, so bound = best known = the optimum. Fitness is the \
         average over 100 moves from rest, so a gait with a good start transient can score a \
         little above the long-run optimum (e.g. 9.51 > 9.5): \"reached\" means at least the \
         reference. Percentages are of the reference.\n",
        six.2.fitness, bound8, quad
    )?;

    writeln!(md, "## Best fitness at the paper's snapshot generations\n")?;
    writeln!(
        md,
        "Per configuration and body plan: the best fitness of each of the {} runs after the \
         generation, as a percentage of the reference (mean, median, minimum), and how many runs \
         had reached the reference (six legs) or 99 % of it (eight legs) by then.\n",
        args.runs
    )?;
    for (name, plan, outcome) in &main_outcomes {
        let reference = outcome.reference.fitness;
        writeln!(
            md,
            "### {} legs, {} ({} {:.4})\n",
            plan.legs(),
            name,
            outcome.reference.kind,
            reference
        )?;
        let target = if *plan == BodyPlan::Six { 1.0 } else { 0.99 };
        writeln!(
            md,
            "| generation | mean % | median % | min % | runs ≥ {}% |",
            (target * 100.0) as u32
        )?;
        writeln!(md, "|---:|---:|---:|---:|---:|")?;
        for &g in SNAPSHOT_GENERATIONS
            .iter()
            .filter(|&&g| g <= args.generations)
        {
            let values: Vec<f64> = outcome
                .results
                .iter()
                .map(|r| r.curve[g as usize])
                .collect();
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            let min = values.iter().copied().fold(f64::INFINITY, f64::min);
            let reached = values
                .iter()
                .filter(|&&v| v >= target * reference - 1e-9)
                .count();
            writeln!(
                md,
                "| {g} | {} | {} | {} | {reached}/{} |",
                percent(mean, reference),
                percent(median(values.clone()), reference),
                percent(min, reference),
                values.len()
            )?;
        }
        let reached_at = |r: &RunResult| {
            if *plan == BodyPlan::Six {
                r.reached_reference_at
            } else {
                r.reached_99_at
            }
        };
        let seconds: Vec<f64> = outcome.results.iter().map(|r| r.seconds).collect();
        writeln!(
            md,
            "\nMedian generation reaching it: {}. Gaits of the winners: {}. Time per run \
             (with {} job{} sharing the machine): mean {:.3} s, max {:.3} s. Plot: \
             [results/curve-{}-{}.svg](results/curve-{}-{}.svg).\n",
            generation_text(median_generation(outcome.results.iter().map(reached_at))),
            classes(&outcome.results),
            args.jobs,
            if args.jobs == 1 { "" } else { "s" },
            seconds.iter().sum::<f64>() / seconds.len() as f64,
            seconds.iter().copied().fold(0.0, f64::max),
            plan.legs(),
            name,
            plan.legs(),
            name
        )?;
    }

    // Ablations.
    writeln!(md, "## Ablations\n")?;
    writeln!(
        md,
        "Each row changes one thing. Six legs: runs reaching the optimum by generation {g}, the \
         median generation they did, the mean best at {g} (% of the optimum). Eight legs: the \
         same with 99 % of the bound. \"—\": half or more never did.\n",
        g = args.generations
    )?;
    writeln!(
        md,
        "| configuration | 6 legs: optimum | median gen. | mean % | 8 legs: ≥ 99 % | median gen. | mean % | s/run (6, 8) |"
    )?;
    writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|")?;
    let row = |name: &str, six: &Outcome, eight: &Outcome| -> String {
        let mean = |o: &Outcome| {
            o.results.iter().map(|r| r.final_fitness).sum::<f64>() / o.results.len() as f64
        };
        let secs =
            |o: &Outcome| o.results.iter().map(|r| r.seconds).sum::<f64>() / o.results.len() as f64;
        format!(
            "| {name} | {}/{} | {} | {} | {}/{} | {} | {} | {:.3}, {:.3} |",
            six.results
                .iter()
                .filter(|r| r.reached_reference_at.is_some())
                .count(),
            six.results.len(),
            generation_text(median_generation(
                six.results.iter().map(|r| r.reached_reference_at)
            )),
            percent(mean(six), six.reference.fitness),
            eight
                .results
                .iter()
                .filter(|r| r.reached_99_at.is_some())
                .count(),
            eight.results.len(),
            generation_text(median_generation(
                eight.results.iter().map(|r| r.reached_99_at)
            )),
            percent(mean(eight), eight.reference.fitness),
            secs(six),
            secs(eight)
        )
    };
    for name in ["improved", "paper"] {
        let find = |plan: BodyPlan| find_main(name, plan);
        writeln!(
            md,
            "{}",
            row(
                &format!("**{name}** (all operators)"),
                find(BodyPlan::Six),
                find(BodyPlan::Eight)
            )
        )?;
    }
    for variant in &ablations {
        let six = run_variant(variant, BodyPlan::Six)?;
        let eight = run_variant(variant, BodyPlan::Eight)?;
        writeln!(md, "{}", row(&variant.name, &six, &eight))?;
    }

    if !readings.is_empty() {
        let mut rows = Vec::new();
        for (reading, config) in &readings {
            let six = run_variant(
                &Variant {
                    name: reading.reading.clone(),
                    config: config.clone(),
                },
                BodyPlan::Six,
            )?;
            let eight = run_variant(
                &Variant {
                    name: reading.reading.clone(),
                    config: config.clone(),
                },
                BodyPlan::Eight,
            )?;
            rows.push((reading, six, eight));
        }
        write_readings(&mut md, &args.readings, args.generations, &rows)?;
    }

    // Speed: one run at a time.
    writeln!(md, "\n## Time per run\n")?;
    writeln!(
        md,
        "A full run ({} generations, population 64, every operator of the improved preset) timed \
         alone on one thread, seeds {}..={}; wall-clock seconds (the machine is shared, so the \
         minimum is the best estimate of the cost):\n",
        args.generations,
        args.seed,
        args.seed + args.timed_runs as u64 - 1
    )?;
    writeln!(md, "| body | preset | min s | median s | max s |")?;
    writeln!(md, "|---|---|---:|---:|---:|")?;
    for (plan, model, reference) in &models {
        for variant in &main {
            let settings = CgaConfig {
                generations: args.generations,
                ..variant.config.clone()
            }
            .check()?;
            let batch = Batch {
                plan: *plan,
                generations: args.generations,
                settings,
                model: model.clone(),
                seed: args.seed,
                runs: args.timed_runs.max(1),
                jobs: 1,
                reference: reference.clone(),
                seed_gaits: Vec::new(),
            };
            let times: Vec<f64> = run_batch(&batch, false).iter().map(|r| r.seconds).collect();
            writeln!(
                md,
                "| {} legs | {} | {:.3} | {:.3} | {:.3} |",
                plan.legs(),
                variant.name,
                times.iter().copied().fold(f64::INFINITY, f64::min),
                median(times.clone()),
                times.iter().copied().fold(0.0, f64::max)
            )?;
        }
    }
    writeln!(
        md,
        "\nThe whole page took {:.0} s to produce.",
        started.elapsed().as_secs_f64()
    )?;
    let page = args.out.join("results.md");
    std::fs::write(&page, md).with_context(|| format!("writing {}", page.display()))?;
    println!("wrote {}", page.display());
    Ok(ExitCode::SUCCESS)
}

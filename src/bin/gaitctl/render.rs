//! How gaitctl prints what the daemon publishes: human text, or JSON with `--json`.

use crate::GaitFormat;
use gaitd::capabilities::{Capabilities, Field};
use gaitd::model::Model;
use gaitd::published::{DaemonStatus, GaitSource, OptimumState, PublishedGait};

fn source(source: GaitSource) -> &'static str {
    match source {
        GaitSource::Cga => "the CGA",
        GaitSource::Solver => "the solver",
    }
}

/// The optimum and gap lines of the status.
fn optimum(status: &DaemonStatus) -> String {
    let o = &status.optimum;
    let (figure, gap) = match o.state {
        OptimumState::Off => {
            return "optimum             not computed (solver off)
"
            .into();
        }
        OptimumState::Solving if o.model_version == 0 => {
            return format!(
                "optimum             solving model version {}
",
                status.model_version
            );
        }
        OptimumState::Solving => {
            return format!(
                "optimum (100 moves) at most {:.6}, model version {} (solving: a bound from the \
                 layers so far)\n\
                 long-run optimum    at most {:.6}\n\
                 gap to bound        {:.6}\n",
                o.horizon_fitness, o.model_version, o.long_run_fitness, o.gap,
            );
        }
        OptimumState::Exact => ("exact", "gap"),
        OptimumState::Bound => ("upper bound (no exact solution)", "gap to bound"),
    };
    let verdict = if o.certified_optimal {
        ": certified optimal"
    } else {
        ""
    };
    let idle = if o.learner_idle {
        "learner idle (learner.idle_cpu_share)"
    } else {
        "learner at its full budget"
    };
    format!(
        "optimum (100 moves) {:.6} {figure}, model version {} (solved in {} ms)\n\
         long-run optimum    {:.6}\n\
         {gap:<20}{:.6}{verdict}; {idle}\n",
        o.horizon_fitness, o.model_version, o.solve_ms, o.long_run_fitness, o.gap,
    )
}

pub fn status(status: &DaemonStatus) -> String {
    let s = &status.streamer;
    let uptime = status.uptime_ms / 1000;
    format!(
        "generation          {}\n\
         generations/s       {:.1}\n\
         best fitness        {:.6}\n\
         mean fitness        {:.6}\n\
         model version       {}\n\
         active gait         generation {}, fitness {:.6} (model version {}, from {})\n\
         {}\
         driver              {} ({:?})\n\
         ticks sent          {} (late {}, missed {})\n\
         lateness            p50 {} us, p99 {} us, max {} us\n\
         write errors        {}\n\
         guard trips         {}\n\
         gait switches       {}\n\
         storage             {}\n\
         uptime              {}h {:02}m {:02}s\n",
        status.generation,
        status.generations_per_second,
        status.best_fitness,
        status.mean_fitness,
        status.model_version,
        status.active_gait_generation,
        status.active_gait_fitness,
        status.active_gait_model_version,
        source(status.active_gait_source),
        optimum(status),
        status.driver,
        s.driver_state,
        s.ticks_sent,
        s.late_ticks,
        s.missed_ticks,
        s.lateness_p50_us,
        s.lateness_p99_us,
        s.lateness_max_us,
        s.write_errors,
        s.guard_trips,
        s.gait_switches,
        storage(status),
        uptime / 3600,
        uptime / 60 % 60,
        uptime % 60,
    )
}

fn storage(status: &DaemonStatus) -> String {
    let storage = &status.storage;
    let state = if storage.failing {
        "FAILING: updates are rejected (code 7) until a write succeeds"
    } else {
        "ok"
    };
    let last = match storage.last_checkpoint_unix_ns {
        0 => "no checkpoint yet".to_string(),
        ns => {
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as u64);
            format!(
                "last checkpoint {:.1} s ago",
                now.saturating_sub(ns) as f64 / 1e9
            )
        }
    };
    format!("{state} ({} failed writes, {last})", storage.failures)
}

/// JSON form of a published gait: the gait in its JSON form plus its provenance.
pub fn gait_json(published: &PublishedGait) -> serde_json::Value {
    serde_json::json!({
        "model_version": published.model_version,
        "generation": published.generation,
        "fitness": published.fitness,
        "published_unix_ns": published.published_unix_ns,
        "source": published.source,
        "gait": published.gait,
        "chromosome": published.chromosome,
    })
}

pub fn gait(
    published: &PublishedGait,
    format: GaitFormat,
    json: bool,
    model: Option<&Model>,
) -> String {
    if json || format == GaitFormat::Json {
        return serde_json::to_string_pretty(&gait_json(published)).expect("serialisable") + "\n";
    }
    match format {
        GaitFormat::Text | GaitFormat::Json => published.gait.to_text(),
        GaitFormat::Diagram => {
            let default_model;
            let model = match model {
                Some(model) => model,
                None => {
                    let caps = Capabilities::defaults(published.gait.plan());
                    default_model =
                        Model::new(&caps).expect("default capabilities always build a model");
                    &default_model
                }
            };
            format!(
                "gait of generation {} (model version {}, fitness {:.6}, from {})\n{}",
                published.generation,
                published.model_version,
                published.fitness,
                source(published.source),
                gaitd::diagram::to_terminal(
                    model,
                    &published.gait,
                    gaitd::diagram::default_moves(&published.gait),
                    0
                )
            )
        }
    }
}

pub fn capabilities(caps: &Capabilities, model_version: u64) -> String {
    let mut text = format!(
        "model version {model_version}, {} legs\n",
        caps.plan().legs()
    );
    text.push_str("leg");
    for field in Field::ALL {
        text.push_str(&format!("  {:>15}", field.name()));
    }
    text.push('\n');
    for (leg, c) in caps.legs().iter().enumerate() {
        text.push_str(&format!("{leg:>3}"));
        for field in Field::ALL {
            text.push_str(&format!("  {:>15}", c.get(field)));
        }
        text.push('\n');
    }
    text
}

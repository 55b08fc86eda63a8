//! The daemon's metrics as an OpenMetrics text exposition (docs/operations.md, "Metrics"), for
//! node_exporter's textfile collector: settings of the `[metrics]` table and a pure renderer from
//! the status types. Sans-IO: the daemon shell supplies the clock, reads the checkpoint's age and
//! writes the file atomically.

use crate::published::{DaemonStatus, DriverState};
use serde::{Deserialize, Deserializer};
use std::fmt::Write;
use std::path::PathBuf;
use std::time::Duration;

/// `[metrics]`, checked as it is parsed (every key optional; `crate::setting` names a bad key and
/// its value).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MetricsSettings {
    /// The `.prom` file to keep current; `None` (empty in the file): no metrics file.
    #[serde(deserialize_with = "textfile")]
    pub textfile: Option<PathBuf>,
    #[serde(rename = "interval_s", deserialize_with = "interval_seconds")]
    pub interval: Duration,
    /// The `robot` label of every sample; `None` (empty): the IPC service prefix.
    #[serde(deserialize_with = "robot_label")]
    pub robot: Option<String>,
}

impl Default for MetricsSettings {
    fn default() -> Self {
        MetricsSettings {
            textfile: None,
            interval: Duration::from_secs(5),
            robot: None,
        }
    }
}

fn textfile<'de, D: Deserializer<'de>>(d: D) -> Result<Option<PathBuf>, D::Error> {
    let path = crate::setting::optional_path(d)?;
    if let Some(path) = &path {
        // node_exporter reads only *.prom; anything else would be written and never collected.
        let is_prom = path.extension().is_some_and(|e| e == "prom");
        if !path.is_absolute() || !is_prom {
            return Err(serde::de::Error::custom(
                "expected an absolute path of a file ending in .prom",
            ));
        }
    }
    Ok(path)
}

fn interval_seconds<'de, D: Deserializer<'de>>(d: D) -> Result<Duration, D::Error> {
    let seconds = f64::deserialize(d)?;
    crate::setting::float_in(seconds, 1.0, 3600.0, "seconds").map(Duration::from_secs_f64)
}

fn robot_label<'de, D: Deserializer<'de>>(d: D) -> Result<Option<String>, D::Error> {
    let robot = String::deserialize(d)?;
    if robot.len() > 64 || robot.chars().any(char::is_control) {
        return Err(serde::de::Error::custom(
            "expected at most 64 printable characters",
        ));
    }
    Ok((!robot.is_empty()).then_some(robot))
}

/// What the daemon knows about its checkpoints.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct CheckpointHealth {
    /// When the last checkpoint was written, seconds since the Unix epoch; `None` before the first.
    pub last_success_unix_s: Option<f64>,
    pub interval: Duration,
    /// Checkpoint writes that failed since start; `None` while the daemon does not count them.
    pub failures: Option<u64>,
}

/// Everything one exposition shows: the status report plus what only the daemon shell knows.
#[derive(Clone, Debug)]
pub struct MetricsSnapshot<'a> {
    pub robot: &'a str,
    pub version: &'a str,
    pub status: &'a DaemonStatus,
    pub streamer_healthy: bool,
    pub reconnects: u64,
    pub checkpoint: CheckpointHealth,
    /// Best fitness below the model's optimum (u per move); `None` until the daemon knows the
    /// optimum of its model.
    pub optimality_gap: Option<f64>,
    /// The shell's clock, seconds since the Unix epoch.
    pub now_unix_s: f64,
}

const DRIVER_STATES: [(DriverState, &str); 4] = [
    (DriverState::Starting, "starting"),
    (DriverState::Connected, "connected"),
    (DriverState::Reconnecting, "reconnecting"),
    (DriverState::Stopped, "stopped"),
];

/// A number as OpenMetrics writes it (`+Inf`, `-Inf`, `NaN`; shortest round-trip decimal).
fn number(value: f64) -> String {
    if value.is_nan() {
        "NaN".into()
    } else if value == f64::INFINITY {
        "+Inf".into()
    } else if value == f64::NEG_INFINITY {
        "-Inf".into()
    } else if value.fract() == 0.0 && value.abs() < 1e15 {
        // Counters and versions read as the integers they are.
        format!("{}", value as i64)
    } else {
        format!("{value:?}")
    }
}

/// A label value with `\`, `"` and newlines escaped.
fn escape(value: &str) -> String {
    let mut out = String::with_capacity(value.len());
    for c in value.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '"' => out.push_str("\\\""),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out
}

/// Writes families with their metadata, every sample labelled with the robot.
struct Exposition {
    text: String,
    robot: String,
}

#[derive(Copy, Clone, PartialEq)]
enum Kind {
    Counter,
    Gauge,
    Summary,
}

impl Exposition {
    /// `name` is the family name: counters get their `_total` sample suffix here. `unit` must be the
    /// name's last component (OpenMetrics).
    fn family(&mut self, name: &str, kind: Kind, unit: Option<&str>, help: &str) {
        let kind_name = match kind {
            Kind::Counter => "counter",
            Kind::Gauge => "gauge",
            Kind::Summary => "summary",
        };
        let _ = writeln!(self.text, "# TYPE {name} {kind_name}");
        if let Some(unit) = unit {
            debug_assert!(name.ends_with(&format!("_{unit}")));
            let _ = writeln!(self.text, "# UNIT {name} {unit}");
        }
        let _ = writeln!(self.text, "# HELP {name} {help}");
    }

    fn sample(&mut self, name: &str, labels: &[(&str, &str)], value: f64) {
        let _ = write!(self.text, "{name}{{robot=\"{}\"", self.robot);
        for (key, label) in labels {
            let _ = write!(self.text, ",{key}=\"{}\"", escape(label));
        }
        let _ = writeln!(self.text, "}} {}", number(value));
    }

    fn gauge(&mut self, name: &str, unit: Option<&str>, help: &str, value: f64) {
        self.family(name, Kind::Gauge, unit, help);
        self.sample(name, &[], value);
    }

    fn counter(&mut self, name: &str, unit: Option<&str>, help: &str, value: u64) {
        self.family(name, Kind::Counter, unit, help);
        self.sample(&format!("{name}_total"), &[], value as f64);
    }
}

/// The whole exposition, ending in `# EOF`. Fields the daemon does not know yet (the optimality
/// gap, checkpoint failures, a first checkpoint) are left out rather than written as zero, so an
/// alert on them cannot fire on a made-up value.
pub fn render(snapshot: &MetricsSnapshot) -> String {
    let status = snapshot.status;
    let streamer = &status.streamer;
    let mut out = Exposition {
        text: String::with_capacity(4096),
        robot: escape(snapshot.robot),
    };
    out.family(
        "gaitd_build_info",
        Kind::Gauge,
        None,
        "Always 1; the version label is the gaitd version.",
    );
    out.sample("gaitd_build_info", &[("version", snapshot.version)], 1.0);
    out.gauge(
        "gaitd_uptime_seconds",
        Some("seconds"),
        "Seconds since the daemon started.",
        status.uptime_ms as f64 / 1000.0,
    );

    out.counter(
        "gaitd_learner_generations",
        None,
        "CGA generations of this run (resumed from the checkpoint after a restart).",
        status.generation,
    );
    out.gauge(
        "gaitd_learner_generations_per_second",
        None,
        "Generation rate measured by the learner.",
        status.generations_per_second,
    );
    out.gauge(
        "gaitd_learner_best_fitness",
        None,
        "Fitness of the population's best individual (model units of forward movement per move).",
        status.best_fitness,
    );
    out.gauge(
        "gaitd_learner_mean_fitness",
        None,
        "Mean fitness of the population (units per move).",
        status.mean_fitness,
    );
    if let Some(gap) = snapshot.optimality_gap {
        out.gauge(
            "gaitd_learner_optimality_gap",
            None,
            "The model's optimum fitness minus the best fitness (units per move).",
            gap,
        );
    }
    out.gauge(
        "gaitd_model_version",
        None,
        "Version of the capabilities the learner works on (1 at a fresh start).",
        status.model_version as f64,
    );
    out.gauge(
        "gaitd_active_gait_fitness",
        None,
        "Fitness of the gait being streamed, on the model it was judged on (units per move).",
        status.active_gait_fitness,
    );
    out.gauge(
        "gaitd_active_gait_generation",
        None,
        "Generation that produced the gait being streamed (0 before the first).",
        status.active_gait_generation as f64,
    );
    out.gauge(
        "gaitd_active_gait_model_version",
        None,
        "Model version the streamed gait was judged on.",
        status.active_gait_model_version as f64,
    );

    out.gauge(
        "gaitd_streamer_healthy",
        None,
        "1 while the streamer ticks on time (the systemd watchdog follows this), else 0.",
        if snapshot.streamer_healthy { 1.0 } else { 0.0 },
    );
    out.counter(
        "gaitd_streamer_ticks",
        None,
        "Activations sent to the robot.",
        streamer.ticks_sent,
    );
    out.counter(
        "gaitd_streamer_late_ticks",
        None,
        "Ticks woken later than streamer.late_threshold_us.",
        streamer.late_ticks,
    );
    out.counter(
        "gaitd_streamer_missed_ticks",
        None,
        "Deadlines skipped entirely because the streamer woke a whole period late.",
        streamer.missed_ticks,
    );
    out.family(
        "gaitd_streamer_lateness_seconds",
        Kind::Summary,
        Some("seconds"),
        "How late ticks woke after their deadline, over the streamer's lateness histogram.",
    );
    for (quantile, micros) in [
        ("0.5", streamer.lateness_p50_us),
        ("0.99", streamer.lateness_p99_us),
    ] {
        out.sample(
            "gaitd_streamer_lateness_seconds",
            &[("quantile", quantile)],
            micros as f64 / 1e6,
        );
    }
    out.gauge(
        "gaitd_streamer_lateness_max_seconds",
        Some("seconds"),
        "Largest lateness of any tick since start.",
        streamer.lateness_max_us as f64 / 1e6,
    );
    out.counter(
        "gaitd_streamer_gait_switches",
        None,
        "Times the streamer switched to a newly published gait.",
        streamer.gait_switches,
    );
    out.counter(
        "gaitd_guard_trips",
        None,
        "Activations the actuator guard relaxed (an actuator held contracted too long).",
        streamer.guard_trips,
    );
    out.counter(
        "gaitd_driver_write_errors",
        None,
        "Failed writes to the robot's device.",
        streamer.write_errors,
    );
    out.counter(
        "gaitd_driver_reconnects",
        None,
        "Successful reopenings of the robot's device.",
        snapshot.reconnects,
    );
    out.family(
        "gaitd_driver_state",
        Kind::Gauge,
        None,
        "1 for the robot output's current state, 0 for the others.",
    );
    for (state, name) in DRIVER_STATES {
        let value = if streamer.driver_state == state {
            1.0
        } else {
            0.0
        };
        out.sample(
            "gaitd_driver_state",
            &[("driver", &status.driver), ("state", name)],
            value,
        );
    }

    out.gauge(
        "gaitd_storage_failing",
        None,
        "1 while the last durable write failed: capability updates are refused (code 7) until one succeeds.",
        if status.storage.failing { 1.0 } else { 0.0 },
    );

    let checkpoint = snapshot.checkpoint;
    out.gauge(
        "gaitd_checkpoint_interval_seconds",
        Some("seconds"),
        "Configured seconds between periodic checkpoints (daemon.checkpoint_interval_s).",
        checkpoint.interval.as_secs_f64(),
    );
    if let Some(written) = checkpoint.last_success_unix_s {
        out.gauge(
            "gaitd_checkpoint_last_success_timestamp_seconds",
            Some("seconds"),
            "When the last checkpoint was written (Unix time).",
            written,
        );
        out.gauge(
            "gaitd_checkpoint_age_seconds",
            Some("seconds"),
            "Seconds since the last checkpoint was written.",
            (snapshot.now_unix_s - written).max(0.0),
        );
    }
    if let Some(failures) = checkpoint.failures {
        out.counter(
            "gaitd_checkpoint_failures",
            None,
            "Durable state writes (checkpoint or model journal) that failed since start.",
            failures,
        );
    }
    out.text.push_str("# EOF\n");
    out.text
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::published::StreamerStats;

    fn status() -> DaemonStatus {
        DaemonStatus {
            generation: 1234,
            generations_per_second: 410.5,
            best_fitness: 3.25,
            mean_fitness: 1.5,
            model_version: 3,
            active_gait_generation: 1200,
            active_gait_fitness: 3.0,
            active_gait_model_version: 3,
            streamer: StreamerStats {
                ticks_sent: 9000,
                late_ticks: 7,
                missed_ticks: 1,
                lateness_p50_us: 55,
                lateness_p99_us: 900,
                lateness_max_us: 4200,
                write_errors: 2,
                guard_trips: 5,
                gait_switches: 11,
                driver_state: DriverState::Reconnecting,
            },
            uptime_ms: 61_500,
            driver: "serial:/dev/ttyUSB0".into(),
            storage: Default::default(),
            active_gait_source: Default::default(),
            optimum: Default::default(),
        }
    }

    fn snapshot(status: &DaemonStatus) -> MetricsSnapshot<'_> {
        MetricsSnapshot {
            robot: "left",
            version: "0.1.0",
            status,
            streamer_healthy: true,
            reconnects: 4,
            checkpoint: CheckpointHealth {
                last_success_unix_s: Some(1_000.0),
                interval: Duration::from_secs(30),
                failures: None,
            },
            optimality_gap: None,
            now_unix_s: 1_012.5,
        }
    }

    #[test]
    fn counters_have_total_samples_and_values_are_in_base_units() {
        let status = status();
        let text = render(&snapshot(&status));
        assert!(text.contains("# TYPE gaitd_streamer_ticks counter\n"));
        assert!(text.contains("gaitd_streamer_ticks_total{robot=\"left\"} 9000\n"));
        assert!(text.contains(
            "gaitd_streamer_lateness_seconds{robot=\"left\",quantile=\"0.99\"} 0.0009\n"
        ));
        assert!(text.contains("gaitd_streamer_lateness_max_seconds{robot=\"left\"} 0.0042\n"));
        assert!(text.contains("gaitd_checkpoint_age_seconds{robot=\"left\"} 12.5\n"));
        assert!(text.contains("gaitd_uptime_seconds{robot=\"left\"} 61.5\n"));
        assert!(text.ends_with("# EOF\n"));
        // Every sample of the exposition carries the robot label and the gaitd_ prefix.
        for line in text.lines().filter(|l| !l.starts_with('#')) {
            assert!(line.starts_with("gaitd_"), "{line}");
            assert!(line.contains("{robot=\"left\""), "{line}");
        }
    }

    #[test]
    fn driver_state_is_one_of_four_and_labels_are_escaped() {
        let mut status = status();
        status.driver = "log:\"odd\\name\"".into();
        let text = render(&snapshot(&status));
        let states: Vec<&str> = text
            .lines()
            .filter(|l| l.starts_with("gaitd_driver_state{"))
            .collect();
        assert_eq!(states.len(), 4);
        assert_eq!(states.iter().filter(|l| l.ends_with(" 1")).count(), 1);
        assert!(
            text.contains(
                "gaitd_driver_state{robot=\"left\",driver=\"log:\\\"odd\\\\name\\\"\",state=\"reconnecting\"} 1"
            ),
            "{text}"
        );
    }

    #[test]
    fn unknown_values_are_left_out_and_known_ones_appear() {
        let status = status();
        let mut snap = snapshot(&status);
        snap.checkpoint.last_success_unix_s = None;
        let text = render(&snap);
        assert!(!text.contains("gaitd_learner_optimality_gap"));
        assert!(!text.contains("gaitd_checkpoint_failures"));
        assert!(!text.contains("gaitd_checkpoint_age_seconds"));
        snap.optimality_gap = Some(0.25);
        snap.checkpoint.failures = Some(2);
        let text = render(&snap);
        assert!(text.contains("gaitd_learner_optimality_gap{robot=\"left\"} 0.25\n"));
        assert!(text.contains("gaitd_checkpoint_failures_total{robot=\"left\"} 2\n"));
    }

    #[test]
    fn special_numbers_are_written_as_openmetrics_spells_them() {
        assert_eq!(number(f64::NAN), "NaN");
        assert_eq!(number(f64::INFINITY), "+Inf");
        assert_eq!(number(f64::NEG_INFINITY), "-Inf");
        assert_eq!(number(0.1), "0.1");
        assert_eq!(number(1e-7), "1e-7");
        assert_eq!(number(42.0), "42");
    }

    #[test]
    fn settings_default_to_off_and_refuse_bad_values() {
        let parse = |text: &str| toml::from_str::<MetricsSettings>(text);
        let defaults = parse("").unwrap();
        assert_eq!(defaults, MetricsSettings::default());
        assert_eq!(defaults.textfile, None);
        assert_eq!(defaults.interval, Duration::from_secs(5));
        let set =
            parse("textfile = \"/var/lib/prometheus/node-exporter/gaitd.prom\"\nrobot = \"red\"")
                .unwrap();
        assert_eq!(
            set.textfile,
            Some(PathBuf::from(
                "/var/lib/prometheus/node-exporter/gaitd.prom"
            ))
        );
        assert_eq!(set.robot.as_deref(), Some("red"));
        for bad in [
            "textfile = \"gaitd.prom\"",
            "textfile = \"/tmp/gaitd.txt\"",
            "interval_s = 0.5",
            "interval_s = nan",
            "robot = \"a\\nb\"",
            "intervall_s = 5.0",
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }
}

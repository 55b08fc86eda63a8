//! The metrics textfile of a real daemon, read by a real OpenMetrics parser: `prometheus_client`
//! (examples/python/check_metrics.py, in the venv `bash .ci/python-venv.sh` creates) must accept the
//! file with both its OpenMetrics and its Prometheus-text parser, and the values must be the
//! daemon's. Without the venv the test says how to enable it and passes, except under CI.

mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const GAITD: &str = env!("CARGO_BIN_EXE_gaitd");
const GAITCTL: &str = env!("CARGO_BIN_EXE_gaitctl");

fn repository() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn venv_python() -> Option<PathBuf> {
    let python = repository().join(".venv/bin/python");
    if python.exists() {
        return Some(python);
    }
    let in_ci = std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false");
    assert!(
        !in_ci,
        "CI is set but {} is missing: .ci/run runs .ci/python-venv.sh",
        python.display()
    );
    eprintln!(
        "skipping: {} is missing; enable with `bash .ci/python-venv.sh`",
        python.display()
    );
    None
}

/// A daemon, killed on drop, and then its prefix's iceoryx2 leftovers removed.
struct Running(Child, PathBuf, String);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
        common::forget_prefix(&self.1, &self.2);
    }
}

/// Parses the file with prometheus_client; `Err` with the parser's complaint.
fn parse(python: &Path, file: &Path) -> Result<Value, String> {
    let output = Command::new(python)
        .arg(repository().join("examples/python/check_metrics.py"))
        .arg(file)
        .output()
        .expect("the venv's python runs");
    if output.status.success() {
        Ok(serde_json::from_slice(&output.stdout).expect("check_metrics.py prints JSON"))
    } else {
        Err(String::from_utf8_lossy(&output.stderr).into_owned())
    }
}

/// The value of the one sample of `family` whose labels include `labels`.
fn value(families: &Value, family: &str, labels: &[(&str, &str)]) -> f64 {
    let samples = families[family]["samples"]
        .as_array()
        .unwrap_or_else(|| panic!("no family {family} in {families}"));
    let matching: Vec<&Value> = samples
        .iter()
        .filter(|s| labels.iter().all(|(k, v)| s[1][*k] == *v))
        .collect();
    assert_eq!(matching.len(), 1, "{family} {labels:?}: {samples:?}");
    matching[0][2].as_f64().unwrap()
}

#[test]
fn the_metrics_file_parses_as_openmetrics_and_follows_the_daemon() {
    let Some(python) = venv_python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let textfile = dir.path().join("gaitd.prom");
    let config = dir.path().join("gaitd.toml");
    std::fs::write(
        &config,
        format!(
            "[daemon]\ncheckpoint_interval_s = 0.5\nstatus_interval_ms = 200\n\
             [metrics]\ntextfile = \"{}\"\ninterval_s = 1.0\nrobot = \"left \\\"front\\\"\"\n\
             [ipc]\nroot_path = {:?}\n",
            textfile.display(),
            dir.path().join("iox")
        ),
    )
    .unwrap();
    let prefix = format!("tm{}", std::process::id());
    let log = std::fs::File::create(dir.path().join("gaitd.log")).unwrap();
    let _daemon = Running(
        Command::new(GAITD)
            .args(["run", "--config"])
            .arg(&config)
            .arg("--state-dir")
            .arg(dir.path().join("state"))
            .args(["--ipc-prefix", &prefix, "--driver", "null"])
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .expect("gaitd starts"),
        dir.path().join("iox"),
        prefix.clone(),
    );
    let robot = [("robot", "left \"front\"")];

    // Wait until the daemon has streamed, published and checkpointed, as the file reports it.
    let deadline = Instant::now() + Duration::from_secs(30);
    let families = loop {
        if textfile.exists() {
            let families = parse(&python, &textfile)
                .unwrap_or_else(|e| panic!("{e}\n{}", std::fs::read_to_string(&textfile).unwrap()));
            let ready = families.get("gaitd_checkpoint_age_seconds").is_some()
                && value(&families, "gaitd_active_gait_generation", &robot) > 0.0;
            if ready {
                break families;
            }
        }
        assert!(
            Instant::now() < deadline,
            "the metrics file never showed a published gait and a checkpoint:\n{}",
            std::fs::read_to_string(dir.path().join("gaitd.log")).unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(200));
    };

    for (family, kind) in [
        ("gaitd_streamer_ticks", "counter"),
        ("gaitd_learner_generations", "counter"),
        ("gaitd_guard_trips", "counter"),
        ("gaitd_driver_write_errors", "counter"),
        ("gaitd_driver_reconnects", "counter"),
        ("gaitd_streamer_late_ticks", "counter"),
        ("gaitd_streamer_lateness_seconds", "summary"),
        ("gaitd_learner_best_fitness", "gauge"),
        ("gaitd_active_gait_fitness", "gauge"),
        ("gaitd_model_version", "gauge"),
        ("gaitd_driver_state", "gauge"),
        ("gaitd_checkpoint_age_seconds", "gauge"),
        ("gaitd_checkpoint_failures", "counter"),
        ("gaitd_storage_failing", "gauge"),
    ] {
        assert_eq!(families[family]["type"], kind, "{family}");
    }
    assert_eq!(families["gaitd_checkpoint_age_seconds"]["unit"], "seconds");
    // Absent until the daemon knows it (docs/operations.md).
    assert!(families.get("gaitd_learner_optimality_gap").is_none());
    assert_eq!(value(&families, "gaitd_checkpoint_failures", &robot), 0.0);
    assert_eq!(value(&families, "gaitd_storage_failing", &robot), 0.0);

    assert!(value(&families, "gaitd_streamer_ticks", &robot) > 0.0);
    assert!(value(&families, "gaitd_learner_generations", &robot) > 0.0);
    assert_eq!(value(&families, "gaitd_streamer_healthy", &robot), 1.0);
    assert_eq!(value(&families, "gaitd_model_version", &robot), 1.0);
    assert!(value(&families, "gaitd_checkpoint_age_seconds", &robot) < 10.0);
    let connected = [
        ("robot", robot[0].1),
        ("driver", "null"),
        ("state", "connected"),
    ];
    assert_eq!(value(&families, "gaitd_driver_state", &connected), 1.0);
    let best = value(&families, "gaitd_learner_best_fitness", &robot);
    let active = value(&families, "gaitd_active_gait_fitness", &robot);
    assert!(best.is_finite() && active.is_finite(), "{best} {active}");

    // A measurement shows up as a new model version at the next rewrite.
    let output = Command::new(GAITCTL)
        .arg("--config")
        .arg(&config)
        .args([
            "--ipc-prefix",
            &prefix,
            "measure",
            "--leg",
            "2",
            "--disable",
        ])
        .output()
        .unwrap();
    assert!(output.status.success(), "{output:?}");
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let families = parse(&python, &textfile).unwrap();
        if value(&families, "gaitd_model_version", &robot) == 2.0 {
            break;
        }
        assert!(Instant::now() < deadline, "model version 2 never appeared");
        std::thread::sleep(Duration::from_millis(200));
    }
}

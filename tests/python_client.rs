//! The Python example client (examples/python/print_gait.py, official `iceoryx2` PyPI package)
//! against a real IPC server in this process: it must print the published gait in Figure 4 text.
//! Runs in the venv `bash .ci/python-venv.sh` creates; without it the test explains how to
//! enable it and passes, except under CI, where a missing venv fails.

mod common;

use common::{daemon_handler, isolated};
use gaitd::activation::Activation;
use gaitd::body::BodyPlan;
use gaitd::gait::{Gait, reference};
use gaitd::ipc::{IpcServer, IpcSettings};
use gaitd::published::{
    ChromosomeKind, ChromosomeRecord, DaemonStatus, GaitSource, GeneRecord, OptimumState,
    OptimumStatus, PublishedGait,
};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repository() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The venv's interpreter, or `None` (after saying how to create it) when it is missing.
fn venv_python() -> Option<PathBuf> {
    let python = repository().join(".venv/bin/python");
    if python.exists() {
        return Some(python);
    }
    let in_ci = std::env::var("CI").is_ok_and(|value| !value.is_empty() && value != "false");
    assert!(
        !in_ci,
        "CI is set but {} is missing: .ci/run must run `bash .ci/python-venv.sh` first",
        python.display()
    );
    eprintln!(
        "skipping the Python client test: {} is missing.\n\
         Enable it with `bash .ci/python-venv.sh` (creates .venv and installs \
         examples/python/requirements.txt), then run `cargo test --test python_client` again.",
        python.display()
    );
    None
}

fn run_client(python: &Path, args: &[String]) -> Output {
    Command::new(python)
        .arg(repository().join("examples/python/print_gait.py"))
        .args(args)
        .output()
        .expect("the venv's python runs")
}

fn settings_args(settings: &IpcSettings) -> Vec<String> {
    vec![
        "--root-path".to_string(),
        settings.root_path().unwrap().display().to_string(),
        "--prefix".to_string(),
        settings.iceoryx_prefix().to_string(),
        "--service-prefix".to_string(),
        settings.service_prefix().to_string(),
        "--timeout".to_string(),
        "20".to_string(),
    ]
}

/// An eight-legged gait with a start section, so both 16-bit lines and the `-1` separator show.
fn eight_legged_gait() -> PublishedGait {
    let quadripod = reference::quadripod();
    let start = vec![Activation(0x0001), Activation(0x8000), Activation(0x5A5A)];
    let gait = Gait::new(BodyPlan::Eight, start, quadripod.iterative().to_vec()).unwrap();
    PublishedGait {
        model_version: 12,
        generation: 3456,
        fitness: 10.0,
        chromosome: ChromosomeRecord {
            kind: ChromosomeKind::Variable,
            coordinators: 0,
            inhibitors: 0,
            start: gait
                .start()
                .iter()
                .map(|&activation| GeneRecord {
                    activation,
                    repetitions: 1,
                })
                .collect(),
            iterative: quadripod
                .iterative()
                .iter()
                .map(|&activation| GeneRecord {
                    activation,
                    repetitions: 1,
                })
                .collect(),
        },
        gait,
        published_unix_ns: 1_767_225_600_000_000_000,
        source: GaitSource::Solver,
    }
}

#[test]
fn python_client_prints_the_published_gait() {
    let Some(python) = venv_python() else {
        return;
    };
    let domain = isolated("py");
    let (_, handler) = daemon_handler(BodyPlan::Eight);
    let server = IpcServer::spawn(domain.settings.clone(), handler).unwrap();
    let published = eight_legged_gait();
    server.publish_gait(&published).unwrap();

    let output = run_client(&python, &settings_args(&domain.settings));
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "{}\nstderr: {stderr}",
        output.status
    );
    assert_eq!(stdout, published.gait.to_text(), "stderr: {stderr}");
    assert!(
        stderr.contains(
            "8 legs, model version 12, generation 3456, fitness 10.0, variable chromosome, found \
             by the solver"
        ),
        "{stderr}"
    );
    // What it printed is a gait gaitd itself reads back.
    assert_eq!(Gait::parse(&stdout).unwrap(), published.gait);
    server.shutdown().unwrap();
}

#[test]
fn python_client_reports_a_missing_daemon() {
    let Some(python) = venv_python() else {
        return;
    };
    let domain = isolated("pynone");
    // `--ipc-prefix NAME` must mean what `IpcSettings::with_instance_name` means.
    let name = domain.settings.service_prefix().to_string();
    let by_name = domain.settings.clone().with_instance_name(&name).unwrap();
    assert_eq!(by_name, domain.settings);
    let args = vec![
        "--root-path".to_string(),
        domain.settings.root_path().unwrap().display().to_string(),
        "--ipc-prefix".to_string(),
        name.clone(),
    ];
    let output = run_client(&python, &args);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "stderr: {stderr}");
    assert!(
        stderr.contains(&format!(
            "gaitd is not running: service '{name}/gait' does not exist"
        )),
        "{stderr}"
    );
    assert!(output.stdout.is_empty());
}

#[test]
fn python_client_prints_the_optimum_and_gap_of_the_status() {
    let Some(python) = venv_python() else {
        return;
    };
    let domain = isolated("pystat");
    let (_, handler) = daemon_handler(BodyPlan::Six);
    let server = IpcServer::spawn(domain.settings.clone(), handler).unwrap();
    server.publish_gait(&eight_legged_gait()).unwrap();
    let status = DaemonStatus {
        model_version: 4,
        active_gait_fitness: 9.5,
        active_gait_model_version: 4,
        active_gait_source: GaitSource::Cga,
        optimum: OptimumStatus {
            state: OptimumState::Exact,
            model_version: 4,
            horizon_fitness: 9.515,
            long_run_fitness: 9.5,
            gap: 0.015,
            certified_optimal: false,
            learner_idle: false,
            solve_ms: 37,
        },
        driver: "sim".to_string(),
        ..DaemonStatus::default()
    };
    server.publish_status(&status).unwrap();
    let mut args = settings_args(&domain.settings);
    args.push("--status".to_string());
    let output = run_client(&python, &args);
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "{}\nstderr: {stderr}",
        output.status
    );
    assert_eq!(
        stdout,
        "model_version 4\n\
         active_gait_fitness 9.5\n\
         active_gait_source cga\n\
         optimum_state exact\n\
         optimum_model_version 4\n\
         optimum_fitness 9.515\n\
         long_run_optimum_fitness 9.5\n\
         optimum_gap 0.015\n\
         certified_optimal False\n\
         learner_idle False\n\
         solve_ms 37\n",
        "stderr: {stderr}"
    );
    server.shutdown().unwrap();
}

//! Integration tests of the daemon and gaitctl, driving the real binaries: each test runs its own
//! daemon with a temporary state directory and its own iceoryx2 prefix, so tests run in parallel.

mod common;

use gaitd::body::BodyPlan;
use gaitd::state::checkpoint::{CHECKPOINT_FILE, Checkpoint};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

const GAITD: &str = env!("CARGO_BIN_EXE_gaitd");
const GAITCTL: &str = env!("CARGO_BIN_EXE_gaitctl");

fn unique_prefix(test: &str) -> String {
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    format!(
        "t{}{}{}",
        std::process::id(),
        test,
        COUNTER.fetch_add(1, Ordering::Relaxed)
    )
}

struct Daemon {
    child: Option<Child>,
    dir: tempfile::TempDir,
    prefix: String,
}

impl Daemon {
    fn config(dir: &Path, extra: &str) -> PathBuf {
        let path = dir.join("gaitd.toml");
        // Its own iceoryx2 root path (first, so `extra` continues `[learner]`): nodes a killed
        // daemon leaves behind never slow another test's node creation or shutdown.
        let root = dir.join("iox");
        let text = format!(
            "[ipc]\nroot_path = {root:?}\n[daemon]\ncheckpoint_interval_s = 0.5\nstatus_interval_ms = 200\n[learner]\ncpu_share = 0.5\n{extra}"
        );
        std::fs::write(&path, text).unwrap();
        path
    }

    fn start(test: &str, extra: &str) -> Daemon {
        let dir = tempfile::tempdir().unwrap();
        let prefix = unique_prefix(test);
        let mut daemon = Daemon {
            child: None,
            dir,
            prefix,
        };
        daemon.child = Some(daemon.spawn(extra));
        daemon
    }

    fn log_path(&self) -> PathBuf {
        self.dir.path().join("gaitd.log")
    }

    fn state_dir(&self) -> PathBuf {
        self.dir.path().join("state")
    }

    /// `gaitd run` on this daemon's config and state directory, with the given IPC prefix.
    fn run_command(&self, prefix: &str) -> Command {
        let mut command = Command::new(GAITD);
        command
            .args(["run", "--config"])
            .arg(self.dir.path().join("gaitd.toml"))
            .arg("--state-dir")
            .arg(self.state_dir())
            .args(["--ipc-prefix", prefix, "--driver", "null"]);
        command
    }

    fn spawn(&self, extra: &str) -> Child {
        Daemon::config(self.dir.path(), extra);
        // The log goes to a file, appended across restarts: a pipe nobody drains would block it.
        let log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.log_path())
            .unwrap();
        self.run_command(&self.prefix)
            .env("RUST_LOG", "gaitd=info")
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .expect("gaitd starts")
    }

    fn gaitctl(&self, args: &[&str]) -> Output {
        Command::new(GAITCTL)
            .arg("--config")
            .arg(self.dir.path().join("gaitd.toml"))
            .args(["--ipc-prefix", &self.prefix])
            .args(args)
            .output()
            .expect("gaitctl runs")
    }

    fn gaitctl_json(&self, args: &[&str]) -> Value {
        let mut all = vec!["--json"];
        all.extend_from_slice(args);
        let output = self.gaitctl(&all);
        assert!(
            output.status.success(),
            "gaitctl {args:?}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        serde_json::from_slice(&output.stdout).unwrap()
    }

    /// Retries a gaitctl command until it succeeds (the daemon may still be starting).
    fn wait_json(&self, args: &[&str], within: Duration) -> Value {
        let deadline = Instant::now() + within;
        loop {
            let mut all = vec!["--json"];
            all.extend_from_slice(args);
            let output = self.gaitctl(&all);
            if output.status.success() {
                return serde_json::from_slice(&output.stdout).unwrap();
            }
            assert!(
                Instant::now() < deadline,
                "gaitctl {args:?} kept failing: {}",
                String::from_utf8_lossy(&output.stderr)
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn signal(&self, signal: nix::sys::signal::Signal) {
        let pid = self.child.as_ref().unwrap().id() as i32;
        nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid), signal).unwrap();
    }

    fn wait_exit(&mut self, within: Duration) -> Option<i32> {
        let child = self.child.as_mut().unwrap();
        let deadline = Instant::now() + within;
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                self.child = None;
                return Some(status.code().unwrap_or(-1));
            }
            if Instant::now() > deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
        common::forget_prefix(&self.dir.path().join("iox"), &self.prefix);
    }
}

#[test]
fn gaitctl_gets_a_gait_and_status_within_seconds() {
    let daemon = Daemon::start("gait", "");
    let gait = daemon.wait_json(&["gait"], Duration::from_secs(20));
    assert_eq!(gait["model_version"], 1);
    assert_eq!(gait["gait"]["legs"], 6);
    assert!(!gait["gait"]["iterative"].as_array().unwrap().is_empty());
    let text = daemon.gaitctl(&["gait", "--format", "text"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("-1\n"));
    let diagram = daemon.gaitctl(&["gait", "--format", "diagram"]);
    assert!(String::from_utf8_lossy(&diagram.stdout).contains("leg 0 R1"));
    let status = daemon.wait_json(&["status"], Duration::from_secs(5));
    assert_eq!(status["model_version"], 1);
    assert_eq!(status["driver"], "null");
}

#[test]
fn disabling_a_leg_makes_a_new_model_version_and_a_gait_for_it() {
    let daemon = Daemon::start("measure", "");
    daemon.wait_json(&["gait"], Duration::from_secs(20));
    let reply = daemon.gaitctl_json(&["measure", "--leg", "0", "--disable"]);
    assert_eq!(reply["accepted"], true, "{reply}");
    assert_eq!(reply["model_version"], 2);
    let capabilities = daemon.gaitctl_json(&["capabilities"]);
    assert_eq!(capabilities["model_version"], 2);
    // Soon a gait learned on the new model is published.
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let gait = daemon.gaitctl_json(&["gait"]);
        if gait["model_version"] == 2 {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "no gait for model version 2: {gait}"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

#[test]
fn bad_measurements_are_rejected_with_codes_and_change_nothing() {
    let daemon = Daemon::start("reject", "");
    daemon.wait_json(&["gait"], Duration::from_secs(20));
    for (args, code) in [
        (vec!["measure", "--leg", "2", "--max-back", "NaN"], 1),
        (vec!["measure", "--leg", "1", "--horizontal-rate", "-3"], 1),
        (vec!["measure", "--leg", "6", "--max-back", "3"], 2),
        (vec!["measure", "--leg", "3", "--max-down", "12"], 4),
    ] {
        let mut all = vec!["--json"];
        all.extend_from_slice(&args);
        let output = daemon.gaitctl(&all);
        assert_eq!(
            output.status.code(),
            Some(4),
            "{args:?}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        let reply: Value = serde_json::from_slice(&output.stdout).unwrap();
        assert_eq!(reply["accepted"], false);
        assert_eq!(reply["code"], code, "{args:?}: {reply}");
        assert_eq!(reply["model_version"], 1);
    }
    let wrong_plan = daemon.dir.path().join("eight.toml");
    std::fs::write(&wrong_plan, "legs = 8\n[leg.7]\nmax_back = 3.0\n").unwrap();
    let output = daemon.gaitctl(&["measure", "--file", wrong_plan.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(4));
    assert_eq!(daemon.gaitctl_json(&["capabilities"])["model_version"], 1);
}

#[test]
fn gaitctl_says_when_the_daemon_is_not_running() {
    let dir = tempfile::tempdir().unwrap();
    let config = Daemon::config(dir.path(), "");
    let prefix = unique_prefix("absent");
    let output = Command::new(GAITCTL)
        .arg("--config")
        .arg(&config)
        .args(["--ipc-prefix", &prefix, "status"])
        .output()
        .unwrap();
    common::forget_prefix(&dir.path().join("iox"), &prefix);
    assert_eq!(output.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&output.stderr).contains("not running"));
}

#[test]
fn a_second_daemon_on_the_same_state_dir_refuses() {
    let daemon = Daemon::start("lock", "");
    daemon.wait_json(&["gait"], Duration::from_secs(20));
    let second = daemon
        .run_command(&unique_prefix("lock2"))
        .output()
        .unwrap();
    assert_eq!(second.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&second.stderr).contains("in use by another gaitd"));
}

#[test]
fn sigterm_stops_within_a_second_and_kill_9_restart_publishes_the_checkpoint_at_once() {
    let mut daemon = Daemon::start("restart", "");
    daemon.wait_json(&["gait"], Duration::from_secs(20));
    // Let a few periodic checkpoints happen, then crash hard.
    std::thread::sleep(Duration::from_millis(1500));
    daemon.signal(nix::sys::signal::Signal::SIGKILL);
    assert!(daemon.wait_exit(Duration::from_secs(5)).is_some());
    let bytes = std::fs::read(daemon.state_dir().join(CHECKPOINT_FILE)).unwrap();
    let checkpoint = Checkpoint::decode(&bytes, BodyPlan::Six).unwrap();
    let checkpointed = checkpoint
        .active_gait
        .expect("the checkpoint has an active gait");

    let log_before = std::fs::read_to_string(daemon.log_path()).unwrap().len();
    daemon.child = Some(daemon.spawn(""));
    daemon.wait_json(&["gait"], Duration::from_secs(10));
    // The first gait the restarted daemon published is the checkpointed one, before any generation.
    let log = std::fs::read_to_string(daemon.log_path()).unwrap();
    let first = log[log_before..]
        .lines()
        .find(|line| line.contains("published gait"))
        .expect("the restarted daemon published a gait");
    assert!(
        first.contains(&format!("generation={} ", checkpointed.generation)),
        "first publication after restart: {first}; checkpointed generation {}",
        checkpointed.generation
    );

    let started = Instant::now();
    daemon.signal(nix::sys::signal::Signal::SIGTERM);
    let code = daemon.wait_exit(Duration::from_secs(3));
    assert_eq!(code, Some(0));
    assert!(
        started.elapsed() < Duration::from_secs(1),
        "took {:?}",
        started.elapsed()
    );
}

#[test]
fn check_config_accepts_the_shipped_config_and_names_bad_keys() {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/gaitd.toml");
    let output = Command::new(GAITD)
        .arg("check-config")
        .arg(&shipped)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[learner]\ncpu_share = 0\n").unwrap();
    let output = Command::new(GAITD)
        .arg("check-config")
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("learner.cpu_share = 0"));
}

#[test]
fn the_python_example_prints_the_daemons_gait() {
    let python = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    if !python.exists() {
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
        return;
    }
    // A slow learner and no solver (whose witness would be published whenever it is certified)
    // keep the gait still while the two clients read it.
    let daemon = Daemon::start(
        "python",
        "max_generations_per_second = 0.2\n[solver]\nenabled = false\n",
    );
    daemon.wait_json(&["gait"], Duration::from_secs(20));
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/python/print_gait.py");
    let gaitctl_text =
        || String::from_utf8(daemon.gaitctl(&["gait", "--format", "text"]).stdout).unwrap();
    let mut last = String::new();
    // The learner may still publish while a client starts (a Python start-up takes seconds on a
    // loaded machine): the Python client's gait must be the one gaitctl reads just before or
    // just after it.
    for _ in 0..5 {
        let before = gaitctl_text();
        let output = Command::new(&python)
            .arg(&script)
            .args(["--ipc-prefix", &daemon.prefix, "--root-path"])
            .arg(daemon.dir.path().join("iox"))
            .output()
            .unwrap();
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let printed = String::from_utf8(output.stdout).unwrap();
        let after = gaitctl_text();
        if printed.contains(&before) || printed.contains(&after) {
            return;
        }
        last = format!(
            "python printed:\n{printed}\ngaitctl printed before:\n{before}\nand after:\n{after}"
        );
    }
    panic!("the Python client and gaitctl disagree: {last}");
}

#[test]
fn sighup_rereads_the_capability_file() {
    let dir_caps = tempfile::tempdir().unwrap();
    let caps = dir_caps.path().join("caps.toml");
    std::fs::write(&caps, "legs = 6\n").unwrap();
    let extra = format!(
        "[robot]\ncapabilities_file = {:?}\n",
        caps.to_str().unwrap()
    );
    let daemon = Daemon::start("sighup", &extra);
    daemon.wait_json(&["gait"], Duration::from_secs(20));
    assert_eq!(daemon.gaitctl_json(&["capabilities"])["model_version"], 1);
    std::fs::write(&caps, "legs = 6\n[leg.2]\nmax_back = 12.5\n").unwrap();
    daemon.signal(nix::sys::signal::Signal::SIGHUP);
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let reply = daemon.gaitctl_json(&["capabilities"]);
        if reply["model_version"] == 2 {
            assert_eq!(
                reply["capabilities"]["leg"]["2"]["max_back"], 12.5,
                "{reply}"
            );
            break;
        }
        assert!(Instant::now() < deadline, "SIGHUP did not reload: {reply}");
        std::thread::sleep(Duration::from_millis(100));
    }
    // A broken file is refused and changes nothing.
    std::fs::write(&caps, "legs = 6\n[leg.2]\nmax_back = -1\n").unwrap();
    daemon.signal(nix::sys::signal::Signal::SIGHUP);
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(daemon.gaitctl_json(&["capabilities"])["model_version"], 2);
}

#[test]
fn a_corrupt_checkpoint_is_moved_aside_and_the_daemon_starts_fresh() {
    let dir = tempfile::tempdir().unwrap();
    let prefix = unique_prefix("corrupt");
    let mut daemon = Daemon {
        child: None,
        dir,
        prefix,
    };
    std::fs::create_dir_all(daemon.state_dir()).unwrap();
    std::fs::write(
        daemon.state_dir().join(CHECKPOINT_FILE),
        b"GAITDCKP\x01\x00\x00\x00garbage",
    )
    .unwrap();
    daemon.child = Some(daemon.spawn(""));
    let gait = daemon.wait_json(&["gait"], Duration::from_secs(20));
    assert_eq!(gait["model_version"], 1);
    let moved: Vec<String> = std::fs::read_dir(daemon.state_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name.starts_with("checkpoint.corrupt-"))
        .collect();
    assert_eq!(moved.len(), 1, "{moved:?}");
    let log = std::fs::read_to_string(daemon.log_path()).unwrap();
    assert!(log.contains("checkpoint unusable"), "{log}");
}

/// Polls `gaitctl status --json` until `ready` says so.
fn wait_status(daemon: &Daemon, within: Duration, ready: impl Fn(&Value) -> bool) -> Value {
    let deadline = Instant::now() + within;
    loop {
        let status = daemon.wait_json(&["status"], within);
        if ready(&status) {
            return status;
        }
        assert!(
            Instant::now() < deadline,
            "status never got there: {status}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The anytime machinery on the paper's model, whose six-legged optimum a debug build solves in
/// about a second; model version 2's takes about 15 s there (docs/anytime.md measures it in release).
const PAPER_MODEL: &str = "[robot]\nmodel = \"paper\"\n";

#[test]
fn the_solver_certifies_the_gait_the_learner_idles_a_damage_is_certified_and_a_repair_at_once() {
    let daemon = Daemon::start("certify", PAPER_MODEL);
    let certified = |version: u64| {
        move |s: &Value| {
            s["model_version"] == version
                && s["optimum"]["model_version"] == version
                && s["optimum"]["certified_optimal"] == true
        }
    };
    let status = wait_status(&daemon, Duration::from_secs(90), certified(1));
    let optimum = &status["optimum"];
    assert_eq!(optimum["state"], "exact", "{status}");
    assert_eq!(optimum["horizon_fitness"], 9.515, "{status}");
    assert_eq!(optimum["long_run_fitness"], 9.5, "{status}");
    assert_eq!(optimum["gap"], 0.0, "{status}");
    assert_eq!(status["active_gait_fitness"], 9.515, "{status}");
    // The CGA's representation cannot hold the 100-move witness: the solver's gait is active.
    assert_eq!(status["active_gait_source"], "solver", "{status}");
    assert_eq!(daemon.gaitctl_json(&["gait"])["source"], "solver");
    let idle = wait_status(&daemon, Duration::from_secs(10), |s| {
        s["optimum"]["learner_idle"] == true
    });
    assert_eq!(idle["optimum"]["certified_optimal"], true);
    let text = String::from_utf8_lossy(&daemon.gaitctl(&["status"]).stdout).to_string();
    assert!(text.contains("9.515000 exact"), "{text}");
    assert!(text.contains("certified optimal; learner idle"), "{text}");

    let reply = daemon.gaitctl_json(&["measure", "--leg", "0", "--disable"]);
    assert_eq!(reply["model_version"], 2, "{reply}");
    let status = wait_status(&daemon, Duration::from_secs(90), certified(2));
    assert_eq!(status["optimum"]["horizon_fitness"], 5.1, "{status}");
    assert_eq!(status["active_gait_fitness"], 5.1, "{status}");
    let log = std::fs::read_to_string(daemon.log_path()).unwrap();
    assert!(
        log.contains("certificate taken by the learner model_version=2"),
        "{log}"
    );
    assert!(!log.contains("from the cache"), "{log}");

    // The leg repaired: version 3 scores as version 1, whose certificate the solver kept.
    let reply = daemon.gaitctl_json(&["measure", "--leg", "0", "--max-down", "0"]);
    assert_eq!(reply["model_version"], 3, "{reply}");
    let status = wait_status(&daemon, Duration::from_secs(90), certified(3));
    assert_eq!(status["optimum"]["horizon_fitness"], 9.515, "{status}");
    let log = std::fs::read_to_string(daemon.log_path()).unwrap();
    assert!(
        log.contains("from the cache (a model certified before) model_version=3 exact=true"),
        "{log}"
    );
}

/// Model version 2 at the six-legged defaults takes about 15 s to certify in a debug build (46,656
/// states): long enough to read the bounds the status carries while the solver works.
#[test]
fn while_solving_the_status_carries_bounds_from_the_layers_so_far() {
    let daemon = Daemon::start("bounds", "");
    let status = wait_status(&daemon, Duration::from_secs(120), |s| {
        s["optimum"]["state"] == "solving" && s["optimum"]["model_version"] == 1
    });
    let optimum = &status["optimum"];
    let (horizon, long_run) = (
        optimum["horizon_fitness"].as_f64().unwrap(),
        optimum["long_run_fitness"].as_f64().unwrap(),
    );
    // docs/optimum.md: the optima are 6.75 and 6.666667; no bound is below them, and none above
    // the largest one-move score.
    assert!((6.75..=10.0).contains(&horizon), "{status}");
    assert!((6.666..=10.0).contains(&long_run), "{status}");
    let active = status["active_gait_fitness"].as_f64().unwrap();
    let gap = optimum["gap"].as_f64().unwrap();
    assert!((gap - (horizon - active)).abs() < 1e-9, "{status}");
    assert_eq!(optimum["certified_optimal"], false, "{status}");
    let text = String::from_utf8_lossy(&daemon.gaitctl(&["status"]).stdout).to_string();
    assert!(text.contains("optimum (100 moves) at most"), "{text}");
    assert!(
        text.contains("solving: a bound from the layers so far"),
        "{text}"
    );
}

/// The learner's pacing sleep used to end at every command: a checkpoint every 0.5 s made any
/// `max_generations_per_second` below 2 into 2 a second (tests/instances.rs failed on it).
#[test]
fn the_generation_cap_holds_while_checkpoints_arrive() {
    let daemon = Daemon::start(
        "cap",
        "max_generations_per_second = 0.5\n[solver]\nenabled = false\n",
    );
    daemon.wait_json(&["gait"], Duration::from_secs(20));
    let generation = |status: &Value| status["generation"].as_u64().expect("a generation");
    let first = generation(&daemon.wait_json(&["status"], Duration::from_secs(5)));
    let window = Duration::from_secs(8);
    std::thread::sleep(window);
    let last = generation(&daemon.wait_json(&["status"], Duration::from_secs(5)));
    // 0.5 a second over 8 s, and one more for the window's edges; 16 checkpoints were taken.
    assert!(
        last - first <= 5,
        "{} generations in {window:?} at 0.5 a second",
        last - first
    );
    let checkpoint = daemon
        .state_dir()
        .join(gaitd::state::checkpoint::CHECKPOINT_FILE);
    assert!(checkpoint.exists(), "no {}", checkpoint.display());
}

#[test]
fn without_the_solver_the_status_says_off_and_the_learner_never_idles() {
    let daemon = Daemon::start("nosolver", "[solver]\nenabled = false\n");
    daemon.wait_json(&["gait"], Duration::from_secs(20));
    std::thread::sleep(Duration::from_secs(2));
    let status = daemon.wait_json(&["status"], Duration::from_secs(5));
    assert_eq!(status["optimum"]["state"], "off", "{status}");
    assert_eq!(status["optimum"]["certified_optimal"], false, "{status}");
    assert_eq!(status["optimum"]["learner_idle"], false, "{status}");
    assert_eq!(status["active_gait_source"], "cga", "{status}");
    let text = String::from_utf8_lossy(&daemon.gaitctl(&["status"]).stdout).to_string();
    assert!(text.contains("not computed (solver off)"), "{text}");
}

#[test]
fn with_idle_never_a_certified_learner_keeps_its_full_budget() {
    let daemon = Daemon::start("busy", &format!("idle = \"never\"\n{PAPER_MODEL}"));
    let status = wait_status(&daemon, Duration::from_secs(90), |s| {
        s["optimum"]["certified_optimal"] == true
    });
    assert_eq!(status["optimum"]["learner_idle"], false, "{status}");
    std::thread::sleep(Duration::from_secs(1));
    let later = daemon.wait_json(&["status"], Duration::from_secs(5));
    assert_eq!(later["optimum"]["learner_idle"], false, "{later}");
}

/// Model versions 3 and 4 have no exact solver: the status says `bound`, and once the learner's gait
/// reaches the bound (two feet on a diagonal through the centre carry the body in every tenth,
/// 10 u per move at the defaults) it is certified optimal all the same and the learner idles.
#[test]
fn on_model_versions_3_and_4_a_gait_at_the_bound_is_certified_and_the_learner_idles() {
    // Version 4 (section 15) has version 3's bound and its knife edges: the same holds.
    for model in ["v3", "v4"] {
        let daemon = Daemon::start(model, &format!("[robot]\nmodel = \"{model}\"\n"));
        let status = wait_status(&daemon, Duration::from_secs(120), |s| {
            s["optimum"]["learner_idle"] == true
        });
        let optimum = &status["optimum"];
        assert_eq!(optimum["state"], "bound", "{model}: {status}");
        assert_eq!(optimum["horizon_fitness"], 10.0, "{model}: {status}");
        assert_eq!(optimum["certified_optimal"], true, "{model}: {status}");
        assert_eq!(optimum["gap"], 0.0, "{model}: {status}");
        assert_eq!(status["active_gait_fitness"], 10.0, "{model}: {status}");
        let text = String::from_utf8_lossy(&daemon.gaitctl(&["status"]).stdout).to_string();
        assert!(
            text.contains("10.000000 upper bound (no exact solution)"),
            "{model}: {text}"
        );
        assert!(text.contains("certified optimal; learner idle"), "{text}");
    }
}

/// Model version 5 (docs/model.md section 16) runs in the daemon like versions 3 and 4: bounded,
/// not solved, its learner publishing better gaits as it goes. (A debug build evaluates version 5
/// tens of times slower than release, so this waits for generations, not for the bound.)
#[test]
fn on_model_version_5_the_daemon_reports_the_bound_and_learns() {
    reports_the_bound_and_learns("v5");
}

/// Model version 6 (docs/model.md section 17) too: its factor never raises a score, so version
/// 5's per-move bound still holds.
#[test]
fn on_model_version_6_the_daemon_reports_the_bound_and_learns() {
    reports_the_bound_and_learns("v6");
}

fn reports_the_bound_and_learns(model: &str) {
    let daemon = Daemon::start(model, &format!("[robot]\nmodel = \"{model}\"\n"));
    let first = wait_status(&daemon, Duration::from_secs(60), |s| {
        s["active_gait_fitness"].as_f64().is_some()
    });
    let status = wait_status(&daemon, Duration::from_secs(120), |s| {
        s["generation"].as_u64().is_some_and(|g| g >= 20)
    });
    let (before, fitness) = (
        first["active_gait_fitness"].as_f64().unwrap(),
        status["active_gait_fitness"].as_f64().unwrap(),
    );
    assert!(fitness >= before && fitness > 0.0, "{first} then {status}");
    let optimum = &status["optimum"];
    assert_eq!(optimum["state"], "bound", "{status}");
    assert_eq!(optimum["horizon_fitness"], 10.0, "{status}");
    let gap = optimum["gap"].as_f64().expect("a gap");
    assert!((gap - (10.0 - fitness)).abs() < 1e-9, "{status}");
}

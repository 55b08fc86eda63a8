//! The MuJoCo robot (physics/, issue 11) on the real link: `gaitd_physics serve` on its own
//! pseudo-terminal, fed by a real `gaitd run --driver serial:PATH`, and a calibrated capability
//! file accepted by `gaitd evaluate --capabilities` and `gaitctl measure --file`. Skips, saying
//! why, when the repository's .venv (made by .ci/python-venv.sh) is missing.

mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const GAITD: &str = env!("CARGO_BIN_EXE_gaitd");
const GAITCTL: &str = env!("CARGO_BIN_EXE_gaitctl");

/// The venv's python when it has gaitd_physics, else None after saying why the test is skipped.
fn physics_python() -> Option<PathBuf> {
    let python = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    let ready = python.exists()
        && Command::new(&python)
            .args(["-c", "import gaitd_physics, mujoco"])
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
    if ready {
        Some(python)
    } else {
        eprintln!(
            "SKIPPED: {} has no gaitd_physics; run `bash .ci/python-venv.sh` (CI always does)",
            python.display()
        );
        None
    }
}

/// Kills a child on drop, so a failed assertion leaves no daemon behind.
struct Reaped(Child);

impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// On drop, after the daemon of this root path and prefix is gone: `common::forget_prefix`.
struct Forget(PathBuf, String);

impl Drop for Forget {
    fn drop(&mut self) {
        common::forget_prefix(&self.0, &self.1);
    }
}

fn wait_for(what: &str, within: Duration, mut ready: impl FnMut() -> bool) {
    let deadline = Instant::now() + within;
    while !ready() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn telemetry(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .filter_map(|line| serde_json::from_str(line).ok())
        .collect()
}

fn frames(lines: &[Value]) -> usize {
    lines
        .iter()
        .filter(|l| l.get("activation").is_some())
        .count()
}

#[test]
fn serve_on_a_pty_fed_by_gaitd_run_decodes_every_frame_and_walks() {
    let Some(python) = physics_python() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("robot");
    let telemetry_path = dir.path().join("telemetry.jsonl");
    let serve = Command::new(&python)
        .args(["-m", "gaitd_physics", "serve", "--pty"])
        .arg(&link)
        .arg("--telemetry")
        .arg(&telemetry_path)
        .args(["--duration", "60"])
        .spawn()
        .expect("serve starts");
    let mut serve = Reaped(serve);
    wait_for("serve's pty", Duration::from_secs(30), || link.exists());

    let config = dir.path().join("gaitd.toml");
    let root = dir.path().join("iox2");
    std::fs::write(
        &config,
        format!(
            "[daemon]\nstatus_interval_ms = 200\n[ipc]\nroot_path = \"{}/\"\n",
            root.display()
        ),
    )
    .unwrap();
    let prefix = format!("tphys{}", std::process::id());
    // Declared before the daemon, so dropped after it: the prefix's iceoryx2 leftovers.
    let _forget = Forget(root.clone(), prefix.clone());
    let log = std::fs::File::create(dir.path().join("gaitd.log")).unwrap();
    let gaitd = Command::new(GAITD)
        .args(["run", "--config"])
        .arg(&config)
        .arg("--state-dir")
        .arg(dir.path().join("state"))
        .args(["--ipc-prefix", &prefix, "--driver"])
        .arg(format!("serial:{}", link.display()))
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .expect("gaitd starts");
    let mut gaitd = Reaped(gaitd);

    // Three seconds of frames from the first one on.
    wait_for("the first frame", Duration::from_secs(30), || {
        frames(&telemetry(&telemetry_path)) > 0
    });
    std::thread::sleep(Duration::from_secs(3));

    // A calibrated capability file of a damaged robot is accepted by the running daemon.
    let caps = dir.path().join("caps.toml");
    let calibrated = Command::new(&python)
        .args([
            "-m",
            "gaitd_physics",
            "calibrate",
            "--damage",
            "leg=4,stroke=0.5",
        ])
        .arg("--out")
        .arg(&caps)
        .output()
        .unwrap();
    assert!(calibrated.status.success(), "{calibrated:?}");
    let summary: Value = serde_json::from_slice(&calibrated.stdout).unwrap();
    assert_eq!(summary["flagged"], serde_json::json!([4]));
    let measured = Command::new(GAITCTL)
        .arg("--config")
        .arg(&config)
        .args(["--ipc-prefix", &prefix, "--json", "measure", "--file"])
        .arg(&caps)
        .output()
        .unwrap();
    assert!(measured.status.success(), "{measured:?}");
    let reply: Value = serde_json::from_slice(&measured.stdout).unwrap();
    assert_eq!(reply["accepted"], Value::Bool(true), "{reply}");
    let evaluated = Command::new(GAITD)
        .args(["evaluate", "--capabilities"])
        .arg(&caps)
        .arg(write_tripod(dir.path()))
        .output()
        .unwrap();
    assert!(evaluated.status.success(), "{evaluated:?}");

    // gaitd stops (its last write is relax-all), then serve, which writes its summary.
    let sigterm = |child: &Child| {
        nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(child.id() as i32),
            nix::sys::signal::Signal::SIGTERM,
        )
        .unwrap()
    };
    sigterm(&gaitd.0);
    assert!(gaitd.0.wait().unwrap().success());
    sigterm(&serve.0);
    assert!(serve.0.wait().unwrap().success());

    let lines = telemetry(&telemetry_path);
    let summary = &lines.last().expect("telemetry")["summary"];
    let received = frames(&lines) as u64;
    assert_eq!(summary["frames"].as_u64(), Some(received), "{summary}");
    assert_eq!(summary["bad_checks"].as_u64(), Some(0), "{summary}");
    assert_eq!(summary["dropped_bytes"].as_u64(), Some(0), "{summary}");
    assert_eq!(summary["bytes"].as_u64(), Some(4 * received), "{summary}");
    assert!(received >= 25, "{received} frames in over 3 s: {summary}");
    let last = lines.iter().rev().find(|l| l.get("activation").is_some());
    assert_eq!(
        last.unwrap()["activation"].as_u64(),
        Some(0),
        "relax-all last"
    );
    let distance = summary["distance_m"].as_f64().unwrap();
    assert!(
        distance > 0.01,
        "the robot walked {distance} m forward: {summary}"
    );
}

fn write_tripod(dir: &Path) -> PathBuf {
    let path = dir.join("tripod.txt");
    std::fs::write(
        &path,
        "-1\n100101101001\n100101101001\n011010010110\n011010010110\n",
    )
    .unwrap();
    path
}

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

/// gaitd's model version 3 (docs/model.md section 14) is the transit-plane rule the physics
/// package measured against MuJoCo (physics/gaitd_physics/contacts.py, `transit_trace`): the same
/// forward travel and turning push on random gaits and capabilities, including lift times that do
/// not divide a move, legs that never ground and feet that reach below the ground line.
#[test]
fn model_v3_is_the_physics_packages_transit_rule() {
    transit_rule_agrees("v3", "inter", 1e-9);
}

/// Model version 4 (docs/model.md section 15) is the physics package's `elastic` reading of the
/// transit plane (contacts.py, `elastic_loads`): within the per-tenth rounding to whole ticks.
#[test]
fn model_v4_is_the_physics_packages_elastic_reading() {
    transit_rule_agrees("v4", "elastic", 1e-8);
}

/// Model version 5 (docs/model.md section 16) is the physics package's `moving` reading: the
/// footprints where the strokes have carried them, for the planes and the shares alike.
#[test]
fn model_v5_is_the_physics_packages_moving_reading() {
    transit_rule_agrees("v5", "moving", 1e-8);
}

/// `gaitd evaluate --model MODEL` against `transit_trace(..., rule=RULE)` on 60 random cases.
fn transit_rule_agrees(model: &str, rule: &str, tolerance: f64) {
    let Some(python) = physics_python() else {
        return;
    };
    let dir = tempfile::tempdir().expect("temporary directory");
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = |bound: u64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state % bound
    };
    let mut cases = Vec::new();
    let mut expected = Vec::new();
    while cases.len() < 60 {
        let legs = if next(2) == 0 { 6 } else { 8 };
        let mut leg_values = Vec::new();
        for _ in 0..legs {
            let values = if next(3) == 0 {
                [10.0, 0.0, 20.0, 10.0, 10.0, 1.0]
            } else {
                let max_up = next(31) as f64 / 2.0;
                let lift = [0.0, 0.25, 1.0, 2.5, next(2500) as f64 / 1000.0][next(5) as usize];
                [
                    max_up,
                    (next(31) as f64 / 2.0 - 5.0).min(max_up),
                    next(41) as f64 / 2.0,
                    (2 + next(23)) as f64 / 2.0,
                    (2 + next(23)) as f64 / 2.0,
                    lift,
                ]
            };
            leg_values.push(values);
        }
        let names = [
            "max_up",
            "max_down",
            "max_back",
            "vertical_rate",
            "horizontal_rate",
            "lift_time",
        ];
        let mut toml = format!("legs = {legs}\n");
        for (leg, values) in leg_values.iter().enumerate() {
            toml += &format!("[leg.{leg}]\n");
            for (name, value) in names.iter().zip(values) {
                toml += &format!("{name} = {value:?}\n");
            }
        }
        let words: Vec<u64> = (0..1 + next(6)).map(|_| next(1 << (2 * legs))).collect();
        let moves = 1 + next(40) as usize;
        let mut gait = "-1\n".to_string();
        for word in &words {
            let bits: Vec<String> = (0..2 * legs).map(|b| (word >> b & 1).to_string()).collect();
            gait += &bits.join(" ");
            gait += "\n";
        }
        let index = cases.len();
        let (caps_path, gait_path) = (
            dir.path().join(format!("caps{index}.toml")),
            dir.path().join(format!("gait{index}.txt")),
        );
        std::fs::write(&caps_path, &toml).expect("writing capabilities");
        std::fs::write(&gait_path, &gait).expect("writing a gait");
        let output = Command::new(GAITD)
            .args(["evaluate", "--model", model, "--json", "--trace", "--moves"])
            .arg(moves.to_string())
            .arg("--capabilities")
            .arg(&caps_path)
            .arg(&gait_path)
            .output()
            .expect("running gaitd evaluate");
        if !output.status.success() {
            // Extents too fine for their rates (more than 15 positions) are refused: not a case.
            assert!(
                String::from_utf8_lossy(&output.stderr).contains("distinct positions"),
                "{}",
                String::from_utf8_lossy(&output.stderr)
            );
            continue;
        }
        let json: Value = serde_json::from_slice(&output.stdout).expect("evaluate JSON");
        let forward: f64 = json["trace"]
            .as_array()
            .expect("a trace")
            .iter()
            .map(|m| m["forward"].as_f64().expect("forward"))
            .sum::<f64>()
            / moves as f64;
        expected.push((forward, json["turn"].as_f64().expect("turn"), toml.clone()));
        let played: Vec<u64> = (0..moves).map(|m| words[m % words.len()]).collect();
        let legs_json: Vec<Value> = leg_values
            .iter()
            .map(|values| {
                Value::Object(
                    names
                        .iter()
                        .zip(values)
                        .map(|(name, value)| (name.to_string(), Value::from(*value)))
                        .collect(),
                )
            })
            .collect();
        cases.push(
            serde_json::json!({ "words": played, "legs": legs_json, "rule": rule }).to_string(),
        );
    }
    let script = [
        "import json, sys",
        "from gaitd_physics.calibrate import LegCapabilities",
        "from gaitd_physics.contacts import transit_trace",
        "for line in sys.stdin:",
        "    case = json.loads(line)",
        "    legs = [LegCapabilities(**leg) for leg in case['legs']]",
        "    walk = transit_trace(case['words'], legs, rule=case['rule'])",
        "    print(json.dumps([walk.forward, walk.turn]))",
    ]
    .join("\n");
    let mut child = Command::new(&python)
        .args(["-c", &script])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("starting the physics package");
    {
        use std::io::Write;
        let mut stdin = child.stdin.take().expect("stdin");
        stdin
            .write_all((cases.join("\n") + "\n").as_bytes())
            .expect("writing the cases");
    }
    let output = child.wait_with_output().expect("physics package output");
    assert!(output.status.success());
    let answers: Vec<(f64, f64)> = String::from_utf8(output.stdout)
        .expect("UTF-8")
        .lines()
        .map(|line| serde_json::from_str(line).expect("a JSON pair"))
        .collect();
    assert_eq!(answers.len(), expected.len());
    let mut moving = 0;
    for ((forward, turn, toml), (physics_forward, physics_turn)) in expected.iter().zip(&answers) {
        assert!(
            (forward - physics_forward).abs() < tolerance && (turn - physics_turn).abs() < 1e-9,
            "gaitd {model} forward {forward} turn {turn}, transit_trace {rule} {physics_forward} \
             {physics_turn}, capabilities:\n{toml}"
        );
        moving += usize::from(forward.abs() > 0.5);
    }
    assert!(moving > 20, "only {moving} of the cases move the body");
}

//! Several robots on one host: two daemons started exactly as systemd starts gaitd@NAME.service —
//! the template's own ExecStart and environment, expanded as systemd expands them — each driving
//! its own pseudo-terminal as its serial IR transmitter. Each must stream its own gait to its own
//! terminal, take its own measurements, and keep its own metrics file; `gaitctl --robot NAME`
//! must find each. `TTYPort::pair()` is not thread-safe, so terminals are opened under a lock.

mod common;

use gaitd::link::frame::FrameDecoder;
use serde_json::Value;
use serialport::{SerialPort, TTYPort};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

const GAITD: &str = env!("CARGO_BIN_EXE_gaitd");
const GAITCTL: &str = env!("CARGO_BIN_EXE_gaitctl");
const TEMPLATE: &str = include_str!("../systemd/gaitd@.service");

static PTY: Mutex<()> = Mutex::new(());

/// The instances' `streamer.period_ms`.
const PERIOD: Duration = Duration::from_millis(20);

/// The template's value of `key` (the first `key=` line of the unit).
fn directive<'a>(unit: &'a str, key: &str) -> Option<&'a str> {
    unit.lines()
        .find_map(|line| line.strip_prefix(key)?.strip_prefix('='))
}

/// What systemd does with `%i` and `${VAR}` in the template's lines, for instance `name`.
fn expand(word: &str, name: &str, environment: &[(String, String)]) -> String {
    let mut text = word.replace("%i", name);
    for (key, value) in environment {
        text = text.replace(&format!("${{{key}}}"), value);
    }
    assert!(
        !text.contains('%') && !text.contains("${"),
        "the template uses a specifier this test does not expand: {word}"
    );
    text
}

/// One robot of the colony: its pseudo-terminal, its filesystem root and its daemon.
struct Instance {
    name: String,
    root: tempfile::TempDir,
    master: TTYPort,
    _slave: TTYPort,
    child: Child,
}

fn config_path(root: &Path, name: &str) -> PathBuf {
    root.join("etc/gaitd").join(format!("{name}.toml"))
}

fn metrics_path(root: &Path, name: &str) -> PathBuf {
    root.join("metrics").join(format!("{name}.prom"))
}

impl Instance {
    fn config_path(&self) -> PathBuf {
        config_path(self.root.path(), &self.name)
    }

    fn metrics_path(&self) -> PathBuf {
        metrics_path(self.root.path(), &self.name)
    }

    /// Starts gaitd@`name` with /etc and /var/lib under a temporary root, on a new terminal.
    fn start(name: &str, legs: u32, seed: u64) -> Instance {
        let (mut master, slave) = {
            let _pair = PTY.lock().unwrap_or_else(|e| e.into_inner());
            TTYPort::pair().expect("a pseudo-terminal pair")
        };
        master.set_timeout(Duration::from_millis(20)).unwrap();
        let device = slave.name().expect("the slave has a /dev/pts name");
        let root = tempfile::tempdir().unwrap();
        let configuration_directory = root.path().join("etc/gaitd");
        let state_root = root.path().join("var/lib");
        std::fs::create_dir_all(&configuration_directory).unwrap();
        std::fs::create_dir_all(root.path().join("metrics")).unwrap();
        std::fs::create_dir_all(root.path().join("iceoryx2")).unwrap();

        // What systemd gives the process: the directories of StateDirectory= and
        // ConfigurationDirectory= (created for it), and every Environment= line.
        let state_directory = state_root.join(expand(
            directive(TEMPLATE, "StateDirectory").expect("the template sets StateDirectory"),
            name,
            &[],
        ));
        std::fs::create_dir_all(&state_directory).unwrap();
        let mut environment = vec![
            (
                "STATE_DIRECTORY".to_string(),
                state_directory.display().to_string(),
            ),
            (
                "CONFIGURATION_DIRECTORY".to_string(),
                configuration_directory.display().to_string(),
            ),
        ];
        assert_eq!(directive(TEMPLATE, "ConfigurationDirectory"), Some("gaitd"));
        for line in TEMPLATE.lines() {
            if let Some(assignment) = line.strip_prefix("Environment=") {
                let (key, value) = assignment.split_once('=').expect("Environment=KEY=VALUE");
                environment.push((key.to_string(), expand(value, name, &environment)));
            }
        }

        // The instance's /etc/gaitd/NAME.toml: its own robot, device, seed and metrics file; a
        // learner that steps once in 20 s and no solver (so the gait holds still for the 2-4 s the
        // test reads the terminal: on model version 2 the CGA improves nearly every generation for
        // the first minutes, and a certified witness would be published whenever it is ready) and
        // a guard that never changes an activation, so the terminal carries exactly the published
        // gait.
        let config = format!(
            "[robot]\nlegs = {legs}\n\
             [daemon]\ncheckpoint_interval_s = 0.5\nstatus_interval_ms = 200\n\
             [learner]\nseed = {seed}\nmax_generations_per_second = 0.05\n\
             [solver]\nenabled = false\n\
             [ipc]\nroot_path = \"{}\"\n\
             [driver]\nkind = \"serial\"\n[driver.serial]\npath = \"{}\"\nwrite_timeout_ms = 10\n\
             [streamer]\nperiod_ms = 20\nrealtime_priority = 0\nspin_us = 0\n\
             [guard]\nmax_contracted_moves = 65535\n\
             [metrics]\ntextfile = \"{}\"\ninterval_s = 1.0\n",
            root.path().join("iceoryx2").display(),
            device,
            metrics_path(root.path(), name).display(),
        );
        std::fs::write(config_path(root.path(), name), config).unwrap();

        let exec_start: Vec<String> = directive(TEMPLATE, "ExecStart")
            .expect("the template has ExecStart")
            .split_whitespace()
            .map(|word| expand(word, name, &environment))
            .collect();
        assert_eq!(exec_start[0], "/usr/bin/gaitd");
        let log = std::fs::File::create(root.path().join("gaitd.log")).unwrap();
        let child = Command::new(GAITD)
            .args(&exec_start[1..])
            .envs(environment.iter().map(|(k, v)| (k, v)))
            .env("RUST_LOG", "gaitd=info")
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .expect("gaitd starts");
        Instance {
            name: name.to_string(),
            root,
            master,
            _slave: slave,
            child,
        }
    }

    fn log(&self) -> String {
        std::fs::read_to_string(self.root.path().join("gaitd.log")).unwrap_or_default()
    }

    /// `gaitctl --robot NAME --json ARGS`, with the instance's config for its root path.
    fn gaitctl(&self, args: &[&str]) -> Result<Value, String> {
        let output = Command::new(GAITCTL)
            .args(["--robot", &self.name, "--config"])
            .arg(self.config_path())
            .arg("--json")
            .args(args)
            .output()
            .expect("gaitctl runs");
        if output.status.success() {
            Ok(serde_json::from_slice(&output.stdout).unwrap())
        } else {
            Err(String::from_utf8_lossy(&output.stderr).into_owned())
        }
    }

    fn wait_gaitctl(&mut self, args: &[&str], within: Duration) -> Value {
        let deadline = Instant::now() + within;
        loop {
            match self.gaitctl(args) {
                Ok(value) => return value,
                Err(e) if Instant::now() > deadline => {
                    panic!(
                        "gaitctl --robot {} {args:?}: {e}\n{}",
                        self.name,
                        self.log()
                    )
                }
                Err(e) => {
                    if let Some(status) = self.child.try_wait().unwrap() {
                        panic!("gaitd@{} exited ({status}): {e}\n{}", self.name, self.log());
                    }
                    std::thread::sleep(Duration::from_millis(100))
                }
            }
        }
    }

    /// Reads and decodes the terminal for `duration` (or until it is quiet, with `Duration::ZERO`).
    fn frames(&mut self, duration: Duration) -> Vec<u16> {
        let mut decoder = FrameDecoder::new();
        let mut frames = Vec::new();
        let mut buffer = [0u8; 512];
        let until = Instant::now() + duration;
        loop {
            match self.master.read(&mut buffer) {
                Ok(n) => decoder.push_all(&buffer[..n], |a| frames.push(a.0)),
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut && duration.is_zero() => break,
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(e) => panic!("reading the terminal of {}: {e}", self.name),
            }
            if !duration.is_zero() && Instant::now() >= until {
                break;
            }
        }
        frames
    }

    /// The metrics file's samples (name with labels -> value), once it has `name`.
    fn metric(&self, name: &str, within: Duration) -> f64 {
        let deadline = Instant::now() + within;
        loop {
            let text = std::fs::read_to_string(self.metrics_path()).unwrap_or_default();
            if let Some(line) = text.lines().find(|l| l.starts_with(name)) {
                return line.rsplit(' ').next().unwrap().parse().unwrap();
            }
            assert!(
                Instant::now() < deadline,
                "{} never had {name}:\n{text}\n{}",
                self.metrics_path().display(),
                self.log()
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        common::forget_prefix(
            &self.root.path().join("iceoryx2"),
            &format!("gaitd-{}", self.name),
        );
    }
}

/// Activations of gaitctl's JSON gait: bit strings, actuator bit 0 first (docs/ipc.md).
fn words(list: &Value) -> Vec<u16> {
    list.as_array()
        .unwrap()
        .iter()
        .map(|w| {
            let msb_first: String = w.as_str().unwrap().chars().rev().collect();
            u16::from_str_radix(&msb_first, 2).unwrap()
        })
        .collect()
}

/// Whether `frames` is a stretch of `cycle` played over and over.
fn is_window_of(frames: &[u16], cycle: &[u16]) -> bool {
    !cycle.is_empty()
        && (0..cycle.len()).any(|offset| {
            frames
                .iter()
                .enumerate()
                .all(|(k, &frame)| frame == cycle[(offset + k) % cycle.len()])
        })
}

/// Reads the terminal while the published gait holds still, and returns the gait's iterative
/// cycle with the frames streamed once it was surely playing.
fn streamed_while_still(instance: &mut Instance) -> (Vec<u16>, Vec<u16>) {
    for _ in 0..10 {
        instance.frames(Duration::ZERO);
        let before = instance.wait_gaitctl(&["gait"], Duration::from_secs(20));
        let start = words(&before["gait"]["start"]);
        let cycle = words(&before["gait"]["iterative"]);
        // The streamer may finish the previous gait's cycle (at most as long as the longest
        // cycle, 2 x 32 here) and then plays the start section before the cycle repeats.
        let settle = 64 + start.len() + 2;
        let wanted = settle + 3 * cycle.len();
        let frames = instance.frames(PERIOD * wanted as u32 + Duration::from_millis(500));
        let after = instance.wait_gaitctl(&["gait"], Duration::from_secs(5));
        if before != after {
            continue;
        }
        assert!(
            frames.len() >= wanted,
            "robot {}: {} frames in {:?}, expected {wanted}",
            instance.name,
            frames.len(),
            PERIOD * wanted as u32
        );
        return (cycle, frames[settle..].to_vec());
    }
    panic!(
        "robot {}: the gait never held still while the test read the terminal\n{}",
        instance.name,
        instance.log()
    );
}

#[test]
fn two_template_instances_stream_their_own_gaits_and_take_their_own_measurements() {
    let pid = std::process::id();
    let mut six = Instance::start(&format!("six{pid}"), 6, 3);
    let mut eight = Instance::start(&format!("eight{pid}"), 8, 5);

    for instance in [&mut six, &mut eight] {
        let status = instance.wait_gaitctl(&["status"], Duration::from_secs(30));
        assert_eq!(status["model_version"], 1, "{status}");
    }
    let gait_six = six.wait_gaitctl(&["gait"], Duration::from_secs(30));
    let gait_eight = eight.wait_gaitctl(&["gait"], Duration::from_secs(30));
    assert_eq!(gait_six["gait"]["legs"], 6);
    assert_eq!(gait_eight["gait"]["legs"], 8);

    // Each terminal carries its own daemon's gait, and not the other's.
    let (cycle_six, frames_six) = streamed_while_still(&mut six);
    let (cycle_eight, frames_eight) = streamed_while_still(&mut eight);
    assert!(
        is_window_of(&frames_six, &cycle_six),
        "six-legged terminal: {frames_six:?} is not the cycle {cycle_six:?}"
    );
    assert!(
        is_window_of(&frames_eight, &cycle_eight),
        "eight-legged terminal: {frames_eight:?} is not the cycle {cycle_eight:?}"
    );
    assert!(!is_window_of(&frames_six, &cycle_eight));
    assert!(!is_window_of(&frames_eight, &cycle_six));

    // A measurement for one robot changes that robot's model only.
    let reply = six
        .gaitctl(&["measure", "--leg", "3", "--disable"])
        .unwrap();
    assert_eq!(reply["accepted"], true, "{reply}");
    assert_eq!(reply["model_version"], 2, "{reply}");
    let caps_six = six.gaitctl(&["capabilities"]).unwrap();
    let caps_eight = eight.gaitctl(&["capabilities"]).unwrap();
    assert_eq!(caps_six["model_version"], 2);
    assert_eq!(caps_eight["model_version"], 1);
    let leg3 = &caps_six["capabilities"]["leg"]["3"];
    assert_eq!(leg3["max_down"], leg3["max_up"], "{caps_six}");
    let leg3 = &caps_eight["capabilities"]["leg"]["3"];
    assert_ne!(leg3["max_down"], leg3["max_up"], "{caps_eight}");

    // Each keeps its own metrics file, labelled with its own IPC prefix.
    let deadline = Instant::now() + Duration::from_secs(10);
    let label_six = format!("gaitd_model_version{{robot=\"gaitd-six{pid}\"}}");
    while six.metric(&label_six, Duration::from_secs(10)) != 2.0 {
        assert!(
            Instant::now() < deadline,
            "robot six's metrics never showed model 2"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    let label_eight = format!("gaitd_model_version{{robot=\"gaitd-eight{pid}\"}}");
    assert_eq!(eight.metric(&label_eight, Duration::from_secs(10)), 1.0);

    // Each holds the lock of its own state directory, the one StateDirectory=gaitd/%i gives it.
    for instance in [&six, &eight] {
        let lock = instance
            .root
            .path()
            .join("var/lib/gaitd")
            .join(&instance.name)
            .join(gaitd::state::LOCK_FILE);
        assert!(lock.exists(), "no {}", lock.display());
    }
}

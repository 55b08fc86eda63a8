//! No accepted config crashes or hangs the daemon: configs generated from the schema (every key of
//! config/gaitd.toml, plus the CGA's size keys and guard leg sections, each at its default, a
//! bound, just past a bound or far outside) go to `gaitd check-config`; every config it accepts
//! must start `gaitd run` (simulated robot, its own state directory and iceoryx2 root path and
//! prefix), publish a gait, and exit 0 promptly after SIGTERM; every config it refuses must make
//! `gaitd run` refuse too, with the config exit status. Seeded, so every run tries the same
//! configs.

mod common;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

const GAITD: &str = env!("CARGO_BIN_EXE_gaitd");
const GAITCTL: &str = env!("CARGO_BIN_EXE_gaitctl");

/// Generated configs; each accepted one costs a daemon start (seconds at the largest CGA sizes in a
/// debug build), so the count stays small for CI.
const CASES: u32 = 32;
/// The first gait of the largest accepted CGA (1024 individuals of 4096 moves) takes about 5 s in
/// a debug build on an idle machine; the margin is for CI load.
const FIRST_GAIT_WITHIN: Duration = Duration::from_secs(90);
/// A shutdown takes well under a second; only a hung daemon takes this long.
const EXIT_WITHIN: Duration = Duration::from_secs(15);
/// The config exit status (docs/operations.md).
const CONFIG_EXIT: i32 = 2;

/// Keys the test holds fixed: its own isolation and the simulated robot.
const FIXED: [&str; 8] = [
    "daemon.state_dir",
    "ipc.root_path",
    "ipc.prefix",
    "ipc.service_prefix",
    "ipc.max_subscribers",
    "ipc.max_clients",
    "driver.kind",
    "daemon.log_level",
];

/// Keys beyond the shipped file: the CGA sizes that decide how long a generation takes.
const EXTRA_INTEGERS: [(&str, i64); 9] = [
    ("cga.population", 64),
    ("cga.moves", 100),
    ("cga.generations", 2000),
    ("cga.iterative_genes", 12),
    ("cga.start_genes", 1),
    ("cga.dfs.iterations", 16),
    ("cga.dfs.max_individuals", 2),
    ("cga.gene_eval.max_individuals", 2),
    ("cga.gene_eval.min_repetitions", 2),
];

fn words(key: &str) -> Option<&'static [&'static str]> {
    Some(match key {
        "learner.adaptation" => &["continue", "restart", "immigrants", "sometimes"],
        "streamer.switch" => &["cycle_end", "immediate", "later"],
        "driver.serial.framing" => &["framed", "raw", "x"],
        "driver.parport.mode" => &["twelve_bit", "two_latch", "sixteen"],
        "driver.parport.latch_low" | "driver.parport.latch_high" => {
            &["STROBE", "AUTOFD", "INIT", "SELECT", "D9"]
        }
        "cga.preset" => &["improved", "paper", "fast"],
        _ => return None,
    })
}

/// One key of the schema and the values it may take in a generated config.
struct Key {
    path: String,
    values: Vec<toml::Value>,
}

fn integer_values(default: i64) -> Vec<toml::Value> {
    let mut values = vec![
        default,
        0,
        1,
        2,
        default / 2,
        default.saturating_mul(2),
        default.saturating_mul(10),
        99,
        100,
        1024,
        1025,
        4096,
        4097,
        65_535,
        65_536,
        1 << 32,
        -1,
    ];
    values.dedup();
    values.into_iter().map(toml::Value::Integer).collect()
}

fn float_values(default: f64) -> Vec<toml::Value> {
    [
        default, 0.0, 1e-300, 0.005, 0.01, 0.5, 0.99, 1.0, 1.5, 1e6, 1e300, -1.0,
    ]
    .into_iter()
    .map(toml::Value::Float)
    .collect()
}

/// Every key of config/gaitd.toml with values of its type, and the extra CGA keys.
fn schema(caps: &CapabilityFiles) -> Vec<Key> {
    let shipped: toml::Table = include_str!("../config/gaitd.toml").parse().unwrap();
    let mut keys = Vec::new();
    fn walk(prefix: &str, table: &toml::Table, caps: &CapabilityFiles, keys: &mut Vec<Key>) {
        for (name, value) in table {
            let path = if prefix.is_empty() {
                name.clone()
            } else {
                format!("{prefix}.{name}")
            };
            if FIXED.contains(&path.as_str()) {
                continue;
            }
            let values = match value {
                toml::Value::Table(inner) => {
                    walk(&path, inner, caps, keys);
                    continue;
                }
                toml::Value::Integer(d) if path == "robot.legs" => {
                    vec![toml::Value::Integer(*d), 8.into(), 7.into()]
                }
                toml::Value::Integer(d) => integer_values(*d),
                toml::Value::Float(d) => float_values(*d),
                toml::Value::Boolean(_) => vec![true.into(), false.into()],
                toml::Value::String(_) if path == "robot.capabilities_file" => caps.values(),
                toml::Value::String(d) => match words(&path) {
                    Some(words) => words.iter().map(|w| (*w).into()).collect(),
                    None => vec![d.clone().into()],
                },
                other => vec![other.clone()],
            };
            keys.push(Key { path, values });
        }
    }
    walk("", &shipped, caps, &mut keys);
    for (path, default) in EXTRA_INTEGERS {
        keys.push(Key {
            path: path.to_string(),
            values: integer_values(default),
        });
    }
    for leg in ["0", "5", "7"] {
        keys.push(Key {
            path: format!("guard.leg.{leg}.lift"),
            values: vec![1.into(), 30.into(), 0.into()],
        });
    }
    keys
}

struct CapabilityFiles {
    dir: tempfile::TempDir,
}

impl CapabilityFiles {
    fn new() -> CapabilityFiles {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(
            dir.path().join("six.toml"),
            "legs = 6\n[all]\nmax_up = 12\n",
        )
        .unwrap();
        std::fs::write(dir.path().join("eight.toml"), "legs = 8\n").unwrap();
        std::fs::write(
            dir.path().join("bad.toml"),
            "legs = 6\n[leg.9]\nmax_up = 1\n",
        )
        .unwrap();
        CapabilityFiles { dir }
    }

    fn values(&self) -> Vec<toml::Value> {
        let file = |name: &str| self.dir.path().join(name).display().to_string().into();
        vec![
            "".into(),
            file("six.toml"),
            file("eight.toml"),
            file("bad.toml"),
            file("missing.toml"),
        ]
    }
}

fn set(table: &mut toml::Table, path: &str, value: toml::Value) {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().unwrap();
    let mut table = table;
    for part in parts {
        table = table
            .entry(part)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .unwrap();
    }
    table.insert(last.to_string(), value);
}

/// Shutdown times of the accepted configs, for docs/reliability.md.
static SHUTDOWNS: Mutex<Vec<Duration>> = Mutex::new(Vec::new());

fn unique(tag: &str) -> String {
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    format!(
        "cp{}{tag}{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    )
}

/// A daemon that is killed and reaped however the test ends.
/// A daemon, killed on drop, and then its prefix's iceoryx2 leftovers removed.
struct Running(std::process::Child, std::path::PathBuf, String);

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
        common::forget_prefix(&self.1, &self.2);
    }
}

fn wait_exit(child: &mut std::process::Child, within: Duration) -> Option<(i32, Duration)> {
    let started = Instant::now();
    while started.elapsed() < within {
        if let Some(status) = child.try_wait().unwrap() {
            return Some((status.code().unwrap_or(-1), started.elapsed()));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    None
}

fn try_config(text: &str) -> Result<(), TestCaseError> {
    let dir = tempfile::tempdir().unwrap();
    let name = unique("x");
    let isolation = format!(
        "[ipc]\nroot_path = {:?}\nprefix = \"{name}_\"\nservice_prefix = \"{name}\"\n",
        dir.path().join("iox").display().to_string()
    );
    // The generated text never has an [ipc] table: the test's own is appended.
    let config = dir.path().join("gaitd.toml");
    std::fs::write(&config, format!("{text}\n{isolation}")).unwrap();
    let check = Command::new(GAITD)
        .arg("check-config")
        .arg(&config)
        .output()
        .unwrap();
    let log = std::fs::File::create(dir.path().join("gaitd.log")).unwrap();
    let mut daemon = Running(
        Command::new(GAITD)
            .args(["run", "--driver", "sim", "--config"])
            .arg(&config)
            .arg("--state-dir")
            .arg(dir.path().join("state"))
            .env("RUST_LOG", "gaitd=warn")
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap(),
        dir.path().join("iox"),
        name.clone(),
    );
    let log = || std::fs::read_to_string(dir.path().join("gaitd.log")).unwrap_or_default();
    if !check.status.success() {
        prop_assert_eq!(
            check.status.code(),
            Some(CONFIG_EXIT),
            "check-config: {:?}",
            check
        );
        let exit = wait_exit(&mut daemon.0, EXIT_WITHIN);
        prop_assert_eq!(
            exit.map(|(code, _)| code),
            Some(CONFIG_EXIT),
            "check-config refused, gaitd run did not: {}\n{}",
            String::from_utf8_lossy(&check.stderr),
            log()
        );
        return Ok(());
    }
    let started = Instant::now();
    let gait = loop {
        let output = Command::new(GAITCTL)
            .arg("--config")
            .arg(&config)
            .args(["--json", "gait"])
            .output()
            .unwrap();
        if output.status.success() {
            break Some(output);
        }
        if started.elapsed() > FIRST_GAIT_WITHIN || daemon.0.try_wait().unwrap().is_some() {
            break None;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    if gait.is_none() {
        return Err(TestCaseError::fail(format!(
            "accepted config published no gait:\n{}",
            log()
        )));
    }
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(daemon.0.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let exit = wait_exit(&mut daemon.0, EXIT_WITHIN);
    let Some((code, took)) = exit else {
        return Err(TestCaseError::fail(format!(
            "no exit within {EXIT_WITHIN:?} of SIGTERM:\n{}",
            log()
        )));
    };
    prop_assert_eq!(code, 0, "exit status after SIGTERM:\n{}", log());
    SHUTDOWNS.lock().unwrap().push(took);
    Ok(())
}

#[test]
fn every_config_check_config_accepts_runs_publishes_and_stops() {
    let caps = CapabilityFiles::new();
    let keys = schema(&caps);
    // One to three keys changed from their defaults: enough for a fair share of configs to be
    // accepted, and for keys to meet (period and spin, population and DFS sizes).
    let choices = prop::collection::vec(
        (any::<prop::sample::Index>(), any::<prop::sample::Index>()),
        1..=3,
    );
    let mut runner = TestRunner::new_with_rng(
        Config {
            cases: CASES,
            failure_persistence: None,
            max_shrink_iters: 32,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]),
    );
    let accepted = AtomicU32::new(0);
    let result = runner.run(&choices, |choices| {
        let mut table = toml::Table::new();
        for (key, value) in &choices {
            let key = key.get(&keys);
            set(&mut table, &key.path, value.get(&key.values).clone());
        }
        let text = toml::to_string(&table).unwrap();
        let before = SHUTDOWNS.lock().unwrap().len();
        try_config(&text).map_err(|e| TestCaseError::fail(format!("{e}\nconfig:\n{text}")))?;
        if SHUTDOWNS.lock().unwrap().len() > before {
            accepted.fetch_add(1, Ordering::Relaxed);
        }
        Ok(())
    });
    let mut times = SHUTDOWNS.lock().unwrap().clone();
    times.sort();
    if let (Some(first), Some(last)) = (times.first(), times.last()) {
        eprintln!(
            "{} accepted configs of {CASES}: shutdown after SIGTERM min {:?}, median {:?}, max {:?}",
            times.len(),
            first,
            times[times.len() / 2],
            last
        );
    }
    if let Err(failure) = result {
        panic!("{failure}");
    }
    assert!(
        accepted.load(Ordering::Relaxed) >= 3,
        "too few accepted configs to show anything"
    );
}

#[test]
fn the_schema_covers_every_documented_key() {
    let caps = CapabilityFiles::new();
    let keys = schema(&caps);
    for key in [
        "learner.cpu_share",
        "streamer.spin_us",
        "driver.serial.baud",
        "guard.max_contracted_moves",
    ] {
        assert!(keys.iter().any(|k| k.path == key), "{key}");
    }
    assert!(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("config/gaitd.toml")
            .exists()
    );
}

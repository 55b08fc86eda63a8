//! Regression tests of issue 8 §1, §2, §3, §7 and the `gaitd run` command line of §8, driving the
//! real binaries; each daemon has its own state directory and IPC prefix. docs/reliability.md
//! lists which fault class each test covers. Short runs of `gaitd bench crash` and `bench soak`
//! are here too, so CI runs them.

mod common;

use gaitd::body::BodyPlan;
use gaitd::capabilities::Capabilities;
use gaitd::state::journal::{
    JOURNAL_FILE, JOURNAL_FORMAT_VERSION, JOURNAL_MAGIC, ModelRecord, encode_record,
};
use serde_json::Value;
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

const GAITD: &str = env!("CARGO_BIN_EXE_gaitd");
const GAITCTL: &str = env!("CARGO_BIN_EXE_gaitctl");
const WITHIN: Duration = Duration::from_secs(20);

fn unique_prefix(test: &str) -> String {
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    format!(
        "r{}{}{}",
        std::process::id(),
        test,
        COUNTER.fetch_add(1, Ordering::Relaxed)
    )
}

struct Daemon {
    child: Option<Child>,
    /// Copies the daemon's stderr into the log file; done once the daemon has exited.
    log_copier: Option<std::thread::JoinHandle<()>>,
    dir: tempfile::TempDir,
    prefix: String,
    /// The iceoryx2 root path of its config (its own, unless it shares another daemon's).
    root: PathBuf,
}

impl Daemon {
    fn new(test: &str) -> Daemon {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("iox");
        let mut daemon = Daemon {
            child: None,
            log_copier: None,
            dir,
            prefix: unique_prefix(test),
            root: root.clone(),
        };
        daemon.write_config(&root);
        daemon
    }

    /// The config, with `root` as the iceoryx2 root path: each daemon has its own, so nodes a
    /// killed daemon leaves behind never slow another test's node creation or shutdown (iceoryx2
    /// lists every node under the root path).
    fn write_config(&mut self, root: &Path) {
        self.root = root.to_path_buf();
        std::fs::write(
            self.dir.path().join("gaitd.toml"),
            format!(
                "[daemon]\ncheckpoint_interval_s = 0.5\nstatus_interval_ms = 200\n[learner]\n\
                 cpu_share = 0.5\n[ipc]\nroot_path = {root:?}\n"
            ),
        )
        .unwrap();
    }

    fn state_dir(&self) -> PathBuf {
        self.dir.path().join("state")
    }

    fn log(&self) -> String {
        std::fs::read_to_string(self.dir.path().join("gaitd.log")).unwrap_or_default()
    }

    fn command(&self) -> Command {
        self.command_with_driver("null")
    }

    fn command_with_driver(&self, driver: &str) -> Command {
        let mut command = Command::new(GAITD);
        command
            .args(["run", "--config"])
            .arg(self.dir.path().join("gaitd.toml"))
            .arg("--state-dir")
            .arg(self.state_dir())
            .args(["--ipc-prefix", &self.prefix, "--driver", driver])
            .env("RUST_LOG", "gaitd=info")
            .env_remove("NOTIFY_SOCKET")
            .stdout(Stdio::null());
        command
    }

    /// The daemon's stderr goes through a pipe that this process copies into the log file, so
    /// a file-size limit on the daemon cannot silence its log.
    fn spawn_with(&mut self, mut command: Command) {
        let mut log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.dir.path().join("gaitd.log"))
            .unwrap();
        let mut child = command.stderr(Stdio::piped()).spawn().unwrap();
        let mut stderr = child.stderr.take().unwrap();
        self.log_copier = Some(std::thread::spawn(move || {
            let _ = std::io::copy(&mut stderr, &mut log);
        }));
        self.child = Some(child);
    }

    fn start(&mut self) {
        let command = self.command();
        self.spawn_with(command);
        self.wait_json(&["gait"]);
    }

    fn pid(&self) -> i32 {
        self.child.as_ref().unwrap().id() as i32
    }

    fn gaitctl(&self, args: &[&str]) -> Output {
        Command::new(GAITCTL)
            .arg("--config")
            .arg(self.dir.path().join("gaitd.toml"))
            .args(["--ipc-prefix", &self.prefix, "--json"])
            .args(args)
            .output()
            .unwrap()
    }

    fn json(&self, args: &[&str]) -> Value {
        let output = self.gaitctl(args);
        assert!(
            output.status.success(),
            "gaitctl {args:?}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        serde_json::from_slice(&output.stdout).unwrap()
    }

    fn wait_json(&self, args: &[&str]) -> Value {
        let deadline = Instant::now() + WITHIN;
        loop {
            let output = self.gaitctl(args);
            if output.status.success() {
                return serde_json::from_slice(&output.stdout).unwrap();
            }
            assert!(
                Instant::now() < deadline,
                "gaitctl {args:?}: {}\n{}",
                String::from_utf8_lossy(&output.stderr),
                self.log()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn kill9(&mut self) {
        if let Some(mut child) = self.child.take() {
            child.kill().unwrap();
            child.wait().unwrap();
        }
    }

    fn signal(&self, signal: nix::sys::signal::Signal) {
        nix::sys::signal::kill(nix::unistd::Pid::from_raw(self.pid()), signal).unwrap();
    }

    fn wait_exit(&mut self) -> i32 {
        let child = self.child.as_mut().unwrap();
        let deadline = Instant::now() + WITHIN;
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                self.child = None;
                if let Some(copier) = self.log_copier.take() {
                    let _ = copier.join();
                }
                return status.code().unwrap_or_else(|| {
                    128 + std::os::unix::process::ExitStatusExt::signal(&status).unwrap_or(0)
                });
            }
            assert!(Instant::now() < deadline, "the daemon did not exit");
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        self.kill9();
        // Only a daemon of its own root path and prefix takes the prefix's segment with it.
        if self.root.starts_with(self.dir.path()) {
            common::forget_prefix(&self.root, &self.prefix);
        }
    }
}

fn write_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Issue 8 §1: killed right after the acknowledgment, the update is still there, with its version.
#[test]
fn an_acknowledged_update_survives_kill_9_right_after_the_reply() {
    let mut daemon = Daemon::new("ack");
    daemon.start();
    for round in 0..5 {
        let max_back = format!("{}", 7 + round);
        let reply = daemon.json(&["measure", "--leg", "2", "--max-back", &max_back]);
        assert_eq!(reply["accepted"], true);
        assert_eq!(reply["changed"], true);
        let version = reply["model_version"].as_u64().unwrap();
        daemon.kill9();
        daemon.start();
        let after = daemon.json(&["capabilities"]);
        assert_eq!(
            after["model_version"].as_u64(),
            Some(version),
            "round {round}"
        );
        assert_eq!(
            after["capabilities"]["leg"]["2"]["max_back"].as_f64(),
            Some(7.0 + round as f64),
            "round {round}"
        );
    }
}

/// Issue 8 §2: a file is one request — validated as a whole, one version, all or nothing — and the
/// daemon accepts exactly what `gaitd evaluate --capabilities` accepts.
#[test]
fn a_capability_file_is_one_update() {
    let mut daemon = Daemon::new("file");
    daemon.start();
    let dir = daemon.dir.path().to_owned();
    let gait = write_file(
        &dir,
        "tripod.json",
        &serde_json::to_string(&gaitd::gait::reference::tripod()).unwrap(),
    );
    let evaluate = |caps: &Path| {
        Command::new(GAITD)
            .arg("evaluate")
            .arg(&gait)
            .arg("--capabilities")
            .arg(caps)
            .output()
            .unwrap()
            .status
            .success()
    };

    let mut text = "legs = 6\n[all]\nmax_down = 11\n".to_string();
    for leg in 0..6 {
        text.push_str(&format!("[leg.{leg}]\nmax_up = 12\n"));
    }
    let valid = write_file(&dir, "valid.toml", &text);
    assert!(evaluate(&valid));
    let before = daemon.json(&["capabilities"])["model_version"]
        .as_u64()
        .unwrap();
    let reply = daemon.json(&["measure", "--file", valid.to_str().unwrap()]);
    assert_eq!(reply["accepted"], true, "{reply}");
    assert_eq!(reply["model_version"].as_u64(), Some(before + 1));
    assert_eq!(
        reply["capabilities"]["leg"]["4"]["max_down"].as_f64(),
        Some(11.0)
    );

    // The same file again changes nothing and makes no version.
    let again = daemon.json(&["measure", "--file", valid.to_str().unwrap()]);
    assert_eq!(again["accepted"], true);
    assert_eq!(again["changed"], false);
    assert_eq!(again["model_version"].as_u64(), Some(before + 1));

    // [all] followed by an invalid leg section: refused, and no leg's rate changed.
    let half = write_file(
        &dir,
        "half.toml",
        "legs = 6\n[all]\nhorizontal_rate = 5\n[leg.3]\nmax_back = -1\n",
    );
    assert!(!evaluate(&half));
    let output = daemon.gaitctl(&["measure", "--file", half.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(4));
    let after = daemon.json(&["capabilities"]);
    assert_eq!(after["model_version"].as_u64(), Some(before + 1));
    assert_eq!(
        after["capabilities"]["leg"]["0"]["horizontal_rate"].as_f64(),
        Some(10.0)
    );

    // A leg named twice is an error everywhere.
    let twice = write_file(
        &dir,
        "twice.toml",
        "legs = 6\n[leg.1]\nmax_back = 4\n[leg.01]\nmax_back = 5\n",
    );
    assert!(!evaluate(&twice));
    let output = daemon.gaitctl(&["measure", "--file", twice.to_str().unwrap()]);
    assert!(!output.status.success());
    let after = daemon.json(&["capabilities"]);
    assert_eq!(after["model_version"].as_u64(), Some(before + 1));
}

/// Issue 8 §3: after a model change, gait and status carry the new version, and every status is
/// of one model version.
#[test]
fn every_model_change_is_published_with_its_version() {
    let mut daemon = Daemon::new("visible");
    daemon.start();
    // A small change: the active gait stays best, so only a re-stamp can show the new version.
    let reply = daemon.json(&["measure", "--leg", "0", "--vertical-rate", "10.5"]);
    let version = reply["model_version"].as_u64().unwrap();
    let deadline = Instant::now() + WITHIN;
    loop {
        let gait = daemon.json(&["gait"]);
        let status = daemon.json(&["status"]);
        let active = status["active_gait_model_version"].as_u64().unwrap();
        let model = status["model_version"].as_u64().unwrap();
        assert!(
            active == 0 || active == model,
            "status mixes versions: {status}"
        );
        if gait["model_version"].as_u64() == Some(version) && model == version {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "no gait of model version {version}: {gait}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Issue 8 §1: an update that cannot be made durable is refused with code 7, nothing changes,
/// status says so, and it clears once writes succeed. A file-size limit stands in for a full disk.
#[test]
fn an_update_that_cannot_be_made_durable_is_refused_with_code_7() {
    let mut daemon = Daemon::new("full");
    daemon.start();
    let before = daemon.json(&["capabilities"]);
    let set_limit = |bytes: u64| {
        let limit = libc::rlimit {
            rlim_cur: bytes,
            rlim_max: libc::RLIM_INFINITY,
        };
        // SAFETY: prlimit reads `limit` and writes nothing (old limit pointer is null).
        let result = unsafe {
            libc::prlimit(
                daemon.pid(),
                libc::RLIMIT_FSIZE,
                &limit,
                std::ptr::null_mut(),
            )
        };
        assert_eq!(result, 0, "prlimit: {}", std::io::Error::last_os_error());
    };
    set_limit(1);
    let output = daemon.gaitctl(&["measure", "--leg", "1", "--max-back", "6"]);
    assert_eq!(
        output.status.code(),
        Some(4),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let reply: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(reply["code"], 7, "{reply}");
    assert_eq!(reply["model_version"], before["model_version"]);
    let status = daemon.wait_json(&["status"]);
    let deadline = Instant::now() + WITHIN;
    let mut status = status;
    while status["storage"]["failing"] != true {
        assert!(
            Instant::now() < deadline,
            "status never showed the failure: {status}"
        );
        std::thread::sleep(Duration::from_millis(50));
        status = daemon.json(&["status"]);
    }
    assert!(daemon.log().contains("storage failing"));
    let unchanged = daemon.json(&["capabilities"]);
    assert_eq!(unchanged["capabilities"], before["capabilities"]);

    set_limit(libc::RLIM_INFINITY);
    let reply = daemon.json(&["measure", "--leg", "1", "--max-back", "6"]);
    assert_eq!(reply["accepted"], true);
    assert!(reply["model_version"].as_u64() > before["model_version"].as_u64());
    // The status is published with the new version's first gait, once the learner has taken
    // the model (a busy machine can delay that): wait for it, then it must say durable again.
    let deadline = Instant::now() + WITHIN;
    let mut status = daemon.json(&["status"]);
    while status["model_version"].as_u64() < reply["model_version"].as_u64() {
        assert!(
            Instant::now() < deadline,
            "status never reached model version {}: {status}",
            reply["model_version"]
        );
        std::thread::sleep(Duration::from_millis(50));
        status = daemon.json(&["status"]);
    }
    assert_eq!(status["storage"]["failing"], false, "{status}");
    // Durable: it is there after a kill -9.
    let version = reply["model_version"].clone();
    daemon.kill9();
    daemon.start();
    assert_eq!(daemon.json(&["capabilities"])["model_version"], version);
}

/// Issue 8 §7: whatever is at the checkpoint path, the daemon starts (moving it aside), never
/// blocks and never loops.
#[test]
fn what_is_not_a_checkpoint_file_is_moved_aside() {
    for kind in ["directory", "fifo", "symlink loop"] {
        let mut daemon = Daemon::new("path");
        let state = daemon.state_dir();
        std::fs::create_dir_all(&state).unwrap();
        let checkpoint = state.join("checkpoint");
        match kind {
            "directory" => std::fs::create_dir(&checkpoint).unwrap(),
            "fifo" => nix::unistd::mkfifo(&checkpoint, nix::sys::stat::Mode::S_IRWXU).unwrap(),
            _ => std::os::unix::fs::symlink(&checkpoint, &checkpoint).unwrap(),
        }
        daemon.start();
        let moved = std::fs::read_dir(&state)
            .unwrap()
            .filter_map(|e| e.ok())
            .any(|e| {
                e.file_name()
                    .to_string_lossy()
                    .starts_with("checkpoint.corrupt-")
            });
        assert!(moved, "{kind}: nothing moved aside\n{}", daemon.log());
        assert!(daemon.log().contains("not a regular file"), "{kind}");
        daemon.signal(nix::sys::signal::Signal::SIGTERM);
        assert_eq!(daemon.wait_exit(), 0, "{kind}");
    }
}

/// Issue 8 §7: a second daemon on a taken IPC prefix is refused (exit 5) before it opens the robot.
#[test]
fn a_taken_ipc_prefix_is_refused_before_the_robot_is_opened() {
    let mut first = Daemon::new("taken");
    first.start();
    let mut second = Daemon::new("taken");
    second.prefix = first.prefix.clone();
    second.write_config(&first.dir.path().join("iox"));
    let command = second.command_with_driver("serial:/nonexistent/gaitd-test-tty");
    second.spawn_with(command);
    assert_eq!(second.wait_exit(), 5, "{}", second.log());
    let log = second.log();
    assert!(
        log.contains("another gaitd serves the same IPC prefix"),
        "{log}"
    );
    assert!(
        !log.contains("robot device"),
        "the driver was opened: {log}"
    );
    assert!(!log.contains("streamer"), "the streamer ran: {log}");
    // The unit does not restart on it.
    let unit = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/systemd/gaitd.service"
    ))
    .unwrap();
    let line = unit
        .lines()
        .find(|l| l.starts_with("RestartPreventExitStatus="))
        .expect("RestartPreventExitStatus in the unit");
    for code in ["2", "3", "4", "5"] {
        assert!(line.split(['=', ' ']).any(|c| c == code), "{line}");
    }
}

/// Issue 8 §7: SIGTERM the moment READY is sent, or during start-up (the first log line comes
/// after the handlers), is a clean stop (exit 0).
#[test]
fn sigterm_at_ready_or_during_start_is_a_clean_stop() {
    let mut daemon = Daemon::new("ready");
    let socket_path = daemon.dir.path().join("notify.sock");
    let socket = UnixDatagram::bind(&socket_path).unwrap();
    socket.set_read_timeout(Some(WITHIN)).unwrap();
    let mut command = daemon.command();
    command.env("NOTIFY_SOCKET", &socket_path);
    daemon.spawn_with(command);
    let mut buffer = [0u8; 4096];
    loop {
        let len = socket.recv(&mut buffer).expect("READY within the limit");
        if String::from_utf8_lossy(&buffer[..len]).contains("READY=1") {
            break;
        }
    }
    daemon.signal(nix::sys::signal::Signal::SIGTERM);
    assert_eq!(daemon.wait_exit(), 0, "{}", daemon.log());

    let mut daemon = Daemon::new("early");
    let command = daemon.command();
    daemon.spawn_with(command);
    let deadline = Instant::now() + WITHIN;
    while !daemon.log().contains("gaitd starting") {
        assert!(Instant::now() < deadline, "no first log line");
        std::thread::sleep(Duration::from_millis(1));
    }
    daemon.signal(nix::sys::signal::Signal::SIGTERM);
    assert_eq!(daemon.wait_exit(), 0, "{}", daemon.log());
}

/// Issue 8 §7: a model version at its maximum is refused further updates (code 8), never wraps.
#[test]
fn a_model_version_at_its_maximum_never_wraps() {
    let mut daemon = Daemon::new("max");
    let state = daemon.state_dir();
    std::fs::create_dir_all(&state).unwrap();
    let mut bytes = JOURNAL_MAGIC.to_vec();
    bytes.extend_from_slice(&JOURNAL_FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&[0, 0]);
    bytes.extend_from_slice(&encode_record(&ModelRecord {
        model_version: u64::MAX,
        capabilities: Capabilities::defaults(BodyPlan::Six),
        written_unix_ns: 1,
    }));
    std::fs::write(state.join(JOURNAL_FILE), bytes).unwrap();
    daemon.start();
    assert_eq!(
        daemon.json(&["capabilities"])["model_version"].as_u64(),
        Some(u64::MAX)
    );
    let output = daemon.gaitctl(&["measure", "--leg", "1", "--max-back", "6"]);
    assert_eq!(output.status.code(), Some(4));
    let reply: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(reply["code"], 8, "{reply}");
    assert_eq!(reply["model_version"].as_u64(), Some(u64::MAX));
}

/// Issue 8 §8: every bad command line exits 2, and its message is printed once.
#[test]
fn bad_command_lines_exit_2_with_one_message() {
    let daemon = Daemon::new("cli");
    let bad_config = write_file(daemon.dir.path(), "bad.toml", "[learner]\ncpu_share = 7\n");
    let cases: [(&[&str], &str); 3] = [
        (&["--driver", "bogus"], "invalid value"),
        (&["--driver", "serial:"], "the path after ':' is empty"),
        (&[], "cpu_share"),
    ];
    for (extra, needle) in cases {
        let config = if extra.is_empty() {
            bad_config.clone()
        } else {
            daemon.dir.path().join("gaitd.toml")
        };
        let output = Command::new(GAITD)
            .arg("run")
            .arg("--config")
            .arg(&config)
            .arg("--state-dir")
            .arg(daemon.state_dir())
            .args(extra)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{extra:?}: {stderr}");
        assert_eq!(stderr.matches(needle).count(), 1, "{extra:?}: {stderr}");
    }
}

fn bench(args: &[&str]) -> Value {
    let output = Command::new(GAITD)
        .arg("bench")
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "gaitd bench {args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).unwrap()
}

/// The short CI run of `gaitd bench crash` (docs/reliability.md has the 1,000-cycle figures).
#[test]
fn bench_crash_loses_no_acknowledged_update() {
    let report = bench(&["crash", "--cycles", "4", "--seed", "3"]);
    assert_eq!(report["restarts"], 4, "{report}");
    assert!(
        report["updates_acknowledged"].as_u64() > Some(0),
        "{report}"
    );
    for zero in [
        "updates_lost",
        "versions_reissued",
        "stale_first_gaits",
        "hangs",
        "panics",
    ] {
        assert_eq!(report[zero], 0, "{zero}: {report}");
    }
}

/// The short CI run of `gaitd bench soak`: the daemon keeps answering and exits cleanly; no
/// thread appears after warm-up.
#[test]
fn bench_soak_runs_and_the_daemon_stops_cleanly() {
    let report = bench(&["soak", "--minutes", "0.1", "--every-s", "1"]);
    // The bench takes at least two samples however slow the machine (growth is measured from the
    // second); how many fit in 6 s depends on the load, so the count is not the test.
    assert!(report["samples"].as_array().unwrap().len() >= 2, "{report}");
    assert_eq!(report["exit_code"], 0, "{report}");
    assert_eq!(report["panics"], 0, "{report}");
    assert_eq!(report["thread_growth"], 0, "{report}");
}

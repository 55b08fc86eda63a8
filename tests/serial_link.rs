//! The serial robot link end to end on real pseudo-terminal pairs: the streamer thread writes
//! frames through the serial driver to a path (a symlink to the pair's slave side, standing in for
//! /dev/ttyUSB0), and the test reads and decodes them on the master side as the robot would.
//! `TTYPort::pair()` is not thread-safe, so these tests run one at a time.

use gaitd::activation::Activation;
use gaitd::body::BodyPlan;
use gaitd::gait::Gait;
use gaitd::guard::GuardLimits;
use gaitd::link::frame::{FrameDecoder, Framing};
use gaitd::link::playback::SwitchPolicy;
use gaitd::link::serial::{SerialDriver, SerialSettings};
use gaitd::link::settings::{ReconnectPolicy, StreamerSettings};
use gaitd::link::{Streamer, StreamerHandle};
use gaitd::published::DriverState;
use serialport::{SerialPort, TTYPort};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

static PTY: Mutex<()> = Mutex::new(());

fn serial_lock() -> std::sync::MutexGuard<'static, ()> {
    PTY.lock().unwrap_or_else(|e| e.into_inner())
}

/// A terminal pair whose slave side is reachable at `link` (a symlink re-pointed on each call).
struct Terminal {
    master: TTYPort,
    _slave: TTYPort,
}

fn open_terminal_at(link: &Path) -> Terminal {
    let (mut master, slave) = TTYPort::pair().expect("a pseudo-terminal pair");
    master.set_timeout(Duration::from_millis(20)).unwrap();
    let target = slave.name().expect("the slave has a /dev/pts name");
    let temporary = link.with_extension("new");
    let _ = std::fs::remove_file(&temporary);
    std::os::unix::fs::symlink(&target, &temporary).unwrap();
    // rename() replaces the old link atomically: the path never dangles to "missing".
    std::fs::rename(&temporary, link).unwrap();
    Terminal {
        master,
        _slave: slave,
    }
}

impl Terminal {
    /// Reads and decodes for `duration`.
    fn collect(&mut self, decoder: &mut FrameDecoder, duration: Duration) -> Vec<u16> {
        let mut frames = Vec::new();
        let mut buffer = [0u8; 256];
        let until = Instant::now() + duration;
        while Instant::now() < until {
            match self.master.read(&mut buffer) {
                Ok(n) => decoder.push_all(&buffer[..n], |a| frames.push(a.0)),
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {}
                Err(e) => panic!("reading the terminal: {e}"),
            }
        }
        frames
    }
}

fn gait(start: &[u16], iterative: &[u16]) -> Gait {
    Gait::new(
        BodyPlan::Six,
        start.iter().map(|&w| Activation(w)).collect(),
        iterative.iter().map(|&w| Activation(w)).collect(),
    )
    .unwrap()
}

fn settings(period_ms: u64) -> StreamerSettings {
    StreamerSettings {
        period: Duration::from_millis(period_ms),
        switch: SwitchPolicy::CycleEnd,
        spin: Duration::ZERO,
        ..StreamerSettings::default()
    }
}

fn spawn_serial(path: PathBuf, period_ms: u64) -> (gaitd::link::GaitSender, StreamerHandle) {
    let (driver, error) = SerialDriver::new(SerialSettings {
        path,
        baud: 115_200,
        framing: Framing::Framed,
        write_timeout: Duration::from_millis(20),
    });
    assert!(error.is_none(), "{error:?}");
    Streamer::spawn(
        &settings(period_ms),
        ReconnectPolicy {
            initial: Duration::from_millis(50),
            max: Duration::from_millis(200),
        },
        GuardLimits::default(),
        driver,
    )
    .unwrap()
}

/// The frames a gait produces from its first activation on.
fn expected_play(g: &Gait, n: usize) -> Vec<u16> {
    g.activations(n).map(|a| a.0).collect()
}

/// Leading relax-all frames (sent before the gait arrived), then the rest.
fn split_relax(frames: &[u16]) -> (usize, &[u16]) {
    let relaxed = frames.iter().take_while(|&&w| w == 0).count();
    (relaxed, &frames[relaxed..])
}

#[test]
fn three_seconds_at_100_ms_is_about_30_frames_start_section_then_cycle_then_relax_last() {
    let _guard = serial_lock();
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("robot");
    let mut terminal = open_terminal_at(&link);
    let (mut sender, handle) = spawn_serial(link, 100);
    let walk = gait(&[0x001, 0x002], &[0x969, 0x696, 0x555]);
    sender.publish(walk.clone()).unwrap();
    let mut decoder = FrameDecoder::new();
    let frames = terminal.collect(&mut decoder, Duration::from_secs(3));
    assert!(
        (28..=32).contains(&frames.len()),
        "{} frames in 3 s: {frames:x?}",
        frames.len()
    );
    let (relaxed, played) = split_relax(&frames);
    assert!((1..=2).contains(&relaxed), "relax-all first: {frames:x?}");
    assert_eq!(played, &expected_play(&walk, played.len())[..]);
    assert!(handle.is_healthy());

    let stats = handle.stop().unwrap();
    let tail = terminal.collect(&mut decoder, Duration::from_millis(300));
    assert_eq!(
        tail.last(),
        Some(&0),
        "relax-all is the last frame: {tail:x?}"
    );
    // Every byte decoded: no frame was cut or garbled.
    assert_eq!(decoder.discarded(), 0);
    assert_eq!(stats.ticks_sent as usize, frames.len() + tail.len());
    assert_eq!(stats.driver_state, DriverState::Stopped);
    assert_eq!((stats.write_errors, stats.missed_ticks), (0, 0));
}

#[test]
fn a_new_gait_takes_over_at_a_cycle_boundary() {
    let _guard = serial_lock();
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("robot");
    let mut terminal = open_terminal_at(&link);
    let (mut sender, handle) = spawn_serial(link, 20);
    let first = gait(&[0x100], &[0x011, 0x022, 0x044, 0x088]);
    let second = gait(&[0x200], &[0x400, 0x800]);
    sender.publish(first.clone()).unwrap();
    let mut decoder = FrameDecoder::new();
    let mut frames = terminal.collect(&mut decoder, Duration::from_millis(190));
    sender.publish(second.clone()).unwrap();
    frames.extend(terminal.collect(&mut decoder, Duration::from_millis(400)));
    handle.stop().unwrap();

    let (_, played) = split_relax(&frames);
    let switch_at = played
        .iter()
        .position(|&w| w == 0x200)
        .expect("the second gait's start section was played");
    // Before the switch: the first gait, ending with a whole pass of its cycle.
    assert_eq!(&played[..switch_at], &expected_play(&first, switch_at)[..]);
    assert_eq!(
        played[switch_at - 1],
        0x088,
        "switched mid-cycle: {played:x?}"
    );
    let after = &played[switch_at..];
    assert_eq!(after, &expected_play(&second, after.len())[..]);
    assert!(after.len() > 5);
}

#[test]
fn closing_the_terminal_and_opening_a_new_one_at_the_same_path_recovers() {
    let _guard = serial_lock();
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("robot");
    let mut terminal = open_terminal_at(&link);
    let (mut sender, handle) = spawn_serial(link.clone(), 20);
    let walk = gait(&[0x003], &[0x969, 0x696]);
    sender.publish(walk.clone()).unwrap();
    let mut decoder = FrameDecoder::new();
    let before = terminal.collect(&mut decoder, Duration::from_millis(200));
    assert!(before.len() >= 5, "{before:x?}");

    // The robot's transmitter goes away: writes now fail and the driver reconnects with backoff.
    drop(terminal);
    let down_until = Instant::now() + Duration::from_secs(3);
    while handle.stats().driver_state != DriverState::Reconnecting {
        assert!(Instant::now() < down_until, "the link never noticed");
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(handle.stats().write_errors >= 1);
    assert!(handle.is_healthy(), "the streamer itself keeps ticking");
    std::thread::sleep(Duration::from_millis(150));

    // A new terminal appears at the same path.
    let mut terminal = open_terminal_at(&link);
    let mut decoder = FrameDecoder::new();
    let after = terminal.collect(&mut decoder, Duration::from_millis(700));
    assert!(handle.reconnects() >= 1);
    assert_eq!(handle.stats().driver_state, DriverState::Connected);
    handle.stop().unwrap();
    assert!(after.len() >= 10, "{after:x?}");
    // Relax-all first after the reconnect, then the gait from its start section.
    let (relaxed, played) = split_relax(&after);
    assert_eq!(relaxed, 1, "{after:x?}");
    assert_eq!(played, &expected_play(&walk, played.len())[..]);
    assert_eq!(decoder.discarded(), 0);
}

/// The driver sets 8N1 without flow control explicitly, even on a port another program left with
/// two stop bits and RTS/CTS (docs/robot-link.md, "Serial line settings").
#[test]
fn the_driver_puts_the_line_in_8n1_without_flow_control() {
    let _guard = serial_lock();
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("robot");
    let mut terminal = open_terminal_at(&link);
    // The pair's own slave handle stands in for the other program. A Linux pseudo-terminal
    // forces CS8 and no parity on itself, so only the stop bits and the flow control can start
    // out wrong here; the data bits and parity are still checked below.
    let other = &mut terminal._slave;
    other.set_stop_bits(serialport::StopBits::Two).unwrap();
    other
        .set_flow_control(serialport::FlowControl::Hardware)
        .unwrap();
    assert_eq!(other.stop_bits().unwrap(), serialport::StopBits::Two);
    assert_eq!(
        other.flow_control().unwrap(),
        serialport::FlowControl::Hardware
    );
    let (driver, error) = SerialDriver::new(SerialSettings {
        path: link.clone(),
        baud: 19_200,
        framing: Framing::Framed,
        write_timeout: Duration::from_millis(20),
    });
    assert!(error.is_none(), "{error:?}");
    // The settings belong to the terminal, so the other handle reads what the driver set.
    let other = &terminal._slave;
    assert_eq!(other.data_bits().unwrap(), serialport::DataBits::Eight);
    assert_eq!(other.parity().unwrap(), serialport::Parity::None);
    assert_eq!(other.stop_bits().unwrap(), serialport::StopBits::One);
    assert_eq!(other.flow_control().unwrap(), serialport::FlowControl::None);
    assert_eq!(other.baud_rate().unwrap(), 19_200);
    drop(driver);
}

/// The defect of issue 8, end to end: relax-all reached the robot up to a period after SIGTERM.
/// The daemon runs the serial driver on a pseudo-terminal with a 10 s period, so a stop that
/// waited for the next deadline would take seconds; the final relax-all frame must come at once.
#[test]
fn the_daemon_relaxes_the_robot_at_once_on_sigterm_not_at_the_next_tick() {
    let _guard = serial_lock();
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("robot");
    let mut terminal = open_terminal_at(&link);
    let root = dir.path().join("iox2");
    let unique = format!("gtsigterm{}", std::process::id());
    let config = dir.path().join("gaitd.toml");
    std::fs::write(
        &config,
        format!(
            "[ipc]\nroot_path = \"{root}/\"\nprefix = \"{unique}_\"\nservice_prefix = \"{unique}\"\n\
             [driver]\nkind = \"serial\"\n[driver.serial]\npath = \"{link}\"\nbaud = 115200\n\
             [streamer]\nperiod_ms = 10000\nrealtime_priority = 0\nspin_us = 0\n",
            root = root.display(),
            link = link.display()
        ),
    )
    .unwrap();
    let mut daemon = std::process::Command::new(env!("CARGO_BIN_EXE_gaitd"))
        .args(["run", "--config"])
        .arg(&config)
        .arg("--state-dir")
        .arg(dir.path().join("state"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("gaitd starts");
    let mut decoder = FrameDecoder::new();
    // The relax-all of the start, then time for the start-up to finish (the first gait frame
    // would only come 10 s after the first).
    let mut first = Vec::new();
    let started = Instant::now();
    while first.is_empty() && started.elapsed() < Duration::from_secs(20) {
        first = terminal.collect(&mut decoder, Duration::from_millis(50));
    }
    assert_eq!(first, vec![0], "relax-all at start");
    std::thread::sleep(Duration::from_millis(1500));
    let asked = Instant::now();
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(daemon.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let mut last = Vec::new();
    while last.is_empty() && asked.elapsed() < Duration::from_secs(15) {
        last = terminal.collect(&mut decoder, Duration::from_millis(5));
    }
    let relaxed_after = asked.elapsed();
    eprintln!("relax-all {relaxed_after:?} after SIGTERM (period 10 s)");
    let status = daemon.wait().unwrap();
    assert_eq!(last, vec![0], "the final frame is relax-all");
    // A stop that waited for the next deadline would take about 8.5 s here.
    assert!(
        relaxed_after < Duration::from_secs(4),
        "relax-all {relaxed_after:?} after SIGTERM"
    );
    assert!(status.success(), "{status:?}");
    // What iceoryx2 leaves behind for the prefix in /dev/shm.
    let settings =
        gaitd::ipc::IpcSettings::new(Some(root.clone()), &format!("{unique}_"), &unique).unwrap();
    // Every node of this unique prefix is gone with the daemon.
    let _ = gaitd::ipc::private::forget_prefix(&settings);
}

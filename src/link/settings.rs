//! The link's settings, typed as they are parsed: the `[driver]`, `[driver.serial]`,
//! `[driver.parport]`, `[streamer]` and `[guard]` sections deserialize straight into the types the
//! drivers and the streamer use, each key with its range and its default on the type. What needs
//! the command line (`--driver`, `DriverSpec`) or two keys at once is checked by
//! `LinkSettings::check`. Every section is checked, in use or not.

use crate::guard::{ACTUATORS, DEFAULT_MAX_CONTRACTED_MOVES, GuardLimits};
use crate::link::parport::{
    ControlLine, LatchMap, OutputLine, ParportMode, ParportSettings, PinMap,
};
use crate::link::playback::SwitchPolicy;
use crate::link::serial::SerialSettings;
use crate::setting::{self, SettingError};
use serde::{Deserialize, Deserializer};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::str::FromStr;
use std::time::Duration;

/// The robot output `[driver] kind` and `--driver` name.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DriverKind {
    /// A simulated robot running the model.
    #[default]
    Sim,
    Null,
    Log,
    Serial,
    Parport,
}

impl std::fmt::Display for DriverKind {
    /// The word of the file and the command line (every variant is one lowercase word).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&format!("{self:?}").to_lowercase())
    }
}

/// `[driver]`.
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DriverSection {
    pub kind: DriverKind,
    #[serde(
        rename = "reconnect_initial_ms",
        deserialize_with = "setting::millis::<_, 1, 60_000>"
    )]
    pub reconnect_initial: Duration,
    #[serde(
        rename = "reconnect_max_ms",
        deserialize_with = "setting::millis::<_, 1, 600_000>"
    )]
    pub reconnect_max: Duration,
    pub serial: SerialSettings,
    pub parport: ParportSection,
}

impl Default for DriverSection {
    fn default() -> Self {
        let reconnect = ReconnectPolicy::default();
        DriverSection {
            kind: DriverKind::Sim,
            reconnect_initial: reconnect.initial,
            reconnect_max: reconnect.max,
            serial: SerialSettings::default(),
            parport: ParportSection::default(),
        }
    }
}

/// `[driver.parport] mode`.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ParportModeName {
    #[default]
    TwelveBit,
    TwoLatch,
}

/// `[driver.parport]`; the path is required only when the parport driver is used.
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ParportSection {
    #[serde(deserialize_with = "setting::optional_path")]
    pub path: Option<PathBuf>,
    pub exclusive: bool,
    pub mode: ParportModeName,
    /// Twelve-bit mode: the line of each activation bit, bit 0 first.
    pub pins: Option<Vec<OutputLine>>,
    pub latch_low: ControlLine,
    pub latch_high: ControlLine,
}

impl Default for ParportSection {
    fn default() -> Self {
        let latches = LatchMap::default();
        ParportSection {
            path: None,
            exclusive: true,
            mode: ParportModeName::TwelveBit,
            pins: None,
            latch_low: latches.low,
            latch_high: latches.high,
        }
    }
}

impl ParportSection {
    fn port_mode(&self) -> Result<ParportMode, SettingError> {
        match self.mode {
            ParportModeName::TwelveBit => Ok(ParportMode::TwelveBit(match &self.pins {
                None => PinMap::default(),
                Some(lines) => PinMap::new(lines).map_err(|e| {
                    let names: Vec<String> = lines.iter().map(|l| l.name()).collect();
                    SettingError::new("driver.parport.pins", format!("{names:?}"), e.to_string())
                })?,
            })),
            ParportModeName::TwoLatch if self.pins.is_some() => Err(SettingError::new(
                "driver.parport.pins",
                "[...]",
                "only the twelve_bit mode has a pin map; two_latch uses latch_low and latch_high",
            )),
            ParportModeName::TwoLatch => Ok(ParportMode::TwoLatch(
                LatchMap::new(self.latch_low, self.latch_high).map_err(|e| {
                    SettingError::new(
                        "driver.parport.latch_high",
                        self.latch_high.name(),
                        e.to_string(),
                    )
                })?,
            )),
        }
    }
}

/// Capped exponential backoff between attempts to reopen a failed device.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct ReconnectPolicy {
    pub initial: Duration,
    pub max: Duration,
}

impl Default for ReconnectPolicy {
    fn default() -> Self {
        ReconnectPolicy {
            initial: Duration::from_millis(100),
            max: Duration::from_millis(5000),
        }
    }
}

/// SCHED_FIFO priority of the streamer by default: low among real-time priorities (kernel threads
/// and audio use 50 and up), but above every normal thread, so a learner saturating the cores
/// cannot delay a tick. The thread sleeps all but microseconds of each period.
pub const DEFAULT_REALTIME_PRIORITY: u8 = 10;

/// Busy-wait margin before each deadline by default: on this project's machines (a kernel with
/// `Dynamic Preempt: none`, shared with compilers) it took the 10-minute p99 lateness from
/// milliseconds to microseconds (docs/performance.md), for 2 % of one core at 100 ms.
pub const DEFAULT_SPIN_US: u64 = 2000;

/// `[streamer]`: timing and switching.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StreamerSettings {
    #[serde(
        rename = "period_ms",
        deserialize_with = "setting::millis::<_, 1, 10_000>"
    )]
    pub period: Duration,
    pub switch: SwitchPolicy,
    /// Below the period (`LinkSettings::check`).
    #[serde(
        rename = "late_threshold_us",
        deserialize_with = "setting::micros::<_, 1, 10_000_000>"
    )]
    pub late_threshold: Duration,
    /// SCHED_FIFO priority for the streamer thread, if any (`0` in the file: none).
    #[serde(deserialize_with = "realtime_priority")]
    pub realtime_priority: Option<u8>,
    /// Busy-wait margin before each deadline (see `clock::MonotonicClock`), at most a quarter of
    /// the period; zero for none.
    #[serde(
        rename = "spin_us",
        deserialize_with = "setting::micros::<_, 0, 2_500_000>"
    )]
    pub spin: Duration,
}

fn realtime_priority<'de, D: Deserializer<'de>>(d: D) -> Result<Option<u8>, D::Error> {
    let priority: u8 = setting::int::<D, u8, 0, 99>(d)?;
    Ok((priority > 0).then_some(priority))
}

impl Default for StreamerSettings {
    fn default() -> Self {
        StreamerSettings {
            period: Duration::from_millis(100),
            switch: SwitchPolicy::CycleEnd,
            late_threshold: Duration::from_millis(1),
            realtime_priority: Some(DEFAULT_REALTIME_PRIORITY),
            spin: Duration::from_micros(DEFAULT_SPIN_US),
        }
    }
}

/// `[guard]`: a limit for every actuator and per-leg overrides (`[guard.leg.3]`).
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GuardSection {
    /// 65535 = unlimited.
    #[serde(deserialize_with = "setting::int::<_, u16, 1, 65_535>")]
    pub max_contracted_moves: u16,
    pub leg: BTreeMap<String, LegGuard>,
}

impl Default for GuardSection {
    fn default() -> Self {
        GuardSection {
            max_contracted_moves: DEFAULT_MAX_CONTRACTED_MOVES,
            leg: BTreeMap::new(),
        }
    }
}

/// `[guard.leg.N]`: the lift and pull actuators' limits of leg N.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegGuard {
    #[serde(default, deserialize_with = "some_moves")]
    pub lift: Option<u16>,
    #[serde(default, deserialize_with = "some_moves")]
    pub pull: Option<u16>,
}

fn some_moves<'de, D: Deserializer<'de>>(d: D) -> Result<Option<u16>, D::Error> {
    setting::int::<D, u16, 1, 65_535>(d).map(Some)
}

impl GuardSection {
    /// The limits for a robot of `legs` legs: a leg section for a leg the robot does not have, or
    /// one leg named twice (`1` and `01`), is an error.
    pub fn limits(&self, legs: usize) -> Result<GuardLimits, SettingError> {
        let mut limits = GuardLimits::uniform(self.max_contracted_moves);
        let mut seen = [false; ACTUATORS / 2];
        for (name, leg) in &self.leg {
            let index = name
                .parse::<usize>()
                .ok()
                .filter(|&n| n < legs)
                .ok_or_else(|| {
                    SettingError::new(
                        format!("guard.leg.{name}"),
                        format!("{name:?}"),
                        format!(
                            "expected a leg number from 0 to {} (robot.legs = {legs})",
                            legs - 1
                        ),
                    )
                })?;
            if std::mem::replace(&mut seen[index], true) {
                return Err(SettingError::new(
                    format!("guard.leg.{name}"),
                    format!("{name:?}"),
                    format!("leg {index} has two sections"),
                ));
            }
            if let Some(lift) = leg.lift {
                limits.0[2 * index] = lift;
            }
            if let Some(pull) = leg.pull {
                limits.0[2 * index + 1] = pull;
            }
        }
        Ok(limits)
    }
}

/// The driver named on the command line: `sim`, `null`, `log`, `serial[:PATH]`, `parport[:PATH]`
/// (without a path, the configured one).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DriverSpec {
    pub kind: DriverKind,
    pub path: Option<PathBuf>,
}

impl FromStr for DriverSpec {
    type Err = SettingError;

    fn from_str(value: &str) -> Result<Self, SettingError> {
        let error = |reason: &str| SettingError::new("--driver", value, reason);
        let (kind, path) = match value.split_once(':') {
            Some((kind, path)) => (kind, Some(path)),
            None => (value, None),
        };
        let kind = setting::parse_word(kind)
            .map_err(|_| error("expected sim, null, log, serial:PATH or parport:PATH"))?;
        match (kind, path) {
            (_, Some("")) => Err(error("the path after ':' is empty")),
            (DriverKind::Sim | DriverKind::Null | DriverKind::Log, Some(_)) => {
                Err(error("this driver takes no path"))
            }
            (kind, path) => Ok(DriverSpec {
                kind,
                path: path.map(PathBuf::from),
            }),
        }
    }
}

/// The driver in use, with everything it needs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DriverSettings {
    Sim,
    Null,
    Log,
    Serial(SerialSettings),
    Parport(ParportSettings),
}

impl DriverSettings {
    pub fn kind(&self) -> DriverKind {
        match self {
            DriverSettings::Sim => DriverKind::Sim,
            DriverSettings::Null => DriverKind::Null,
            DriverSettings::Log => DriverKind::Log,
            DriverSettings::Serial(_) => DriverKind::Serial,
            DriverSettings::Parport(_) => DriverKind::Parport,
        }
    }
}

/// Everything the link needs: the sections after the cross-key checks, with the driver in use
/// resolved against the command line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LinkSettings {
    pub driver: DriverSettings,
    pub reconnect: ReconnectPolicy,
    pub streamer: StreamerSettings,
    pub guard: GuardLimits,
}

impl LinkSettings {
    /// The rules that involve two keys, every driver section whether in use or not, and the
    /// driver of the command line (it replaces `driver.kind` and, when it names one, the path).
    pub fn check(
        driver: DriverSection,
        streamer: StreamerSettings,
        guard: &GuardSection,
        spec: Option<&DriverSpec>,
        legs: usize,
    ) -> Result<LinkSettings, SettingError> {
        let period = streamer.period;
        let reconnect = ReconnectPolicy {
            initial: driver.reconnect_initial,
            max: driver.reconnect_max,
        };
        let mut serial = driver.serial;
        let (us, ms) = (|d: Duration| d.as_micros(), |d: Duration| d.as_millis());
        let (late, spin, timeout) = (streamer.late_threshold, streamer.spin, serial.write_timeout);
        let frame = serial.frame_time();
        let frame_expected = format!(
            "a {} frame takes {} us at this rate: expected a rate whose frame is shorter than the {} ms period",
            serial.framing.name(),
            us(frame),
            ms(period)
        );
        for (holds, key, value, expected) in [
            (
                late < period,
                "streamer.late_threshold_us",
                us(late),
                format!("expected less than the period ({} us)", us(period)),
            ),
            (
                spin * 4 <= period,
                "streamer.spin_us",
                us(spin),
                format!(
                    "expected at most a quarter of the period ({} us)",
                    us(period) / 4
                ),
            ),
            (
                reconnect.initial <= reconnect.max,
                "driver.reconnect_max_ms",
                ms(reconnect.max),
                format!(
                    "expected at least driver.reconnect_initial_ms ({})",
                    ms(reconnect.initial)
                ),
            ),
            (
                timeout < period,
                "driver.serial.write_timeout_ms",
                ms(timeout),
                format!("expected less than streamer.period_ms ({})", ms(period)),
            ),
            (
                frame < period,
                "driver.serial.baud",
                serial.baud.into(),
                frame_expected,
            ),
        ] {
            SettingError::require(holds, key, value, expected)?;
        }
        let parport_mode = driver.parport.port_mode()?;
        let guard = guard.limits(legs)?;
        let kind = spec.map_or(driver.kind, |spec| spec.kind);
        let path = |key: &str, configured: Option<PathBuf>| {
            spec.and_then(|spec| spec.path.clone())
                .or(configured)
                .ok_or_else(|| {
                    SettingError::new(
                        key,
                        "\"\"",
                        format!("expected a device path for the {kind} driver (set it, or pass --driver {kind}:PATH)"),
                    )
                })
        };
        let driver = match kind {
            DriverKind::Sim => DriverSettings::Sim,
            DriverKind::Null => DriverSettings::Null,
            DriverKind::Log => DriverSettings::Log,
            DriverKind::Serial => {
                let configured = Some(serial.path).filter(|p| !p.as_os_str().is_empty());
                serial.path = path("driver.serial.path", configured)?;
                DriverSettings::Serial(serial)
            }
            DriverKind::Parport => DriverSettings::Parport(ParportSettings {
                path: path("driver.parport.path", driver.parport.path)?,
                exclusive: driver.parport.exclusive,
                mode: parport_mode,
            }),
        };
        Ok(LinkSettings {
            driver,
            reconnect,
            streamer,
            guard,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ConfigError, ConfigFile};
    use crate::link::frame::Framing;
    use std::path::Path;

    fn check(
        text: &str,
        spec: Option<&DriverSpec>,
        legs: usize,
    ) -> Result<LinkSettings, SettingError> {
        let file = ConfigFile::parse(text).map_err(|e| match e {
            ConfigError::Setting(e) => e,
            other => panic!("{other}"),
        })?;
        LinkSettings::check(file.driver, file.streamer, &file.guard, spec, legs)
    }

    fn parse(text: &str) -> Result<LinkSettings, SettingError> {
        check(text, None, 8)
    }

    #[test]
    fn empty_config_is_the_documented_defaults() {
        let s = parse("").unwrap();
        assert_eq!(s.driver, DriverSettings::Sim);
        assert_eq!(s.streamer, StreamerSettings::default());
        assert_eq!(s.streamer.period, Duration::from_millis(100));
        assert_eq!(s.guard, GuardLimits::uniform(30));
        assert_eq!(s.reconnect, ReconnectPolicy::default());
    }

    #[test]
    fn full_config_parses_every_section() {
        let s = parse(
            r#"
            [driver]
            kind = "serial"
            reconnect_initial_ms = 50
            reconnect_max_ms = 2000
            [driver.serial]
            path = "/dev/ttyUSB0"
            baud = 115200
            framing = "raw"
            write_timeout_ms = 20
            [driver.parport]
            path = "/dev/parport0"
            pins = ["D0", "D1", "D2", "D3", "D4", "D5", "D6", "D7", "STROBE", "AUTOFD", "INIT", "SELECT"]
            [streamer]
            period_ms = 50
            switch = "immediate"
            late_threshold_us = 500
            realtime_priority = 20
            spin_us = 2000
            [guard]
            max_contracted_moves = 40
            [guard.leg.2]
            lift = 5
            [guard.leg.7]
            pull = 8
            "#,
        )
        .unwrap();
        let DriverSettings::Serial(serial) = &s.driver else {
            panic!("{:?}", s.driver)
        };
        assert_eq!(serial.path, PathBuf::from("/dev/ttyUSB0"));
        assert_eq!((serial.baud, serial.framing), (115200, Framing::Raw));
        assert_eq!(s.streamer.switch, SwitchPolicy::Immediate);
        assert_eq!(s.streamer.realtime_priority, Some(20));
        assert_eq!(s.streamer.spin, Duration::from_millis(2));
        assert_eq!(
            parse("[streamer]\nrealtime_priority = 0")
                .unwrap()
                .streamer
                .realtime_priority,
            None
        );
        assert_eq!(s.reconnect.max, Duration::from_millis(2000));
        assert_eq!(s.guard.0[4], 5);
        assert_eq!(s.guard.0[15], 8);
        assert_eq!(s.guard.0[0], 40);
    }

    #[test]
    fn errors_name_the_key_and_the_value() {
        let cases = [
            ("[streamer]\nperiod_ms = 0", "streamer.period_ms = 0: "),
            (
                "[streamer]\nswitch = \"later\"",
                "streamer.switch = \"later\": ",
            ),
            ("[driver]\nkind = \"usb\"", "driver.kind = \"usb\": "),
            ("[streamer]\nspin_us = 30000", "streamer.spin_us = 30000: "),
            (
                "[streamer]\nlate_threshold_us = 100000",
                "streamer.late_threshold_us = 100000: ",
            ),
            (
                "[guard]\nmax_contracted_moves = 0",
                "guard.max_contracted_moves = 0: ",
            ),
            ("[guard.leg.9]\nlift = 3", "guard.leg.9 = \"9\": "),
            ("[guard.leg.1]\npull = 70000", "guard.leg.1.pull = 70000: "),
            ("[driver.serial]\nbaud = 300", "driver.serial.baud = 300: "),
            ("[driver.serial]\nbaud = 0", "driver.serial.baud = 0: "),
            (
                "[driver.serial]\nframing = \"x\"",
                "driver.serial.framing = \"x\": ",
            ),
            (
                "[driver.parport]\nmode = \"sixteen\"",
                "driver.parport.mode = \"sixteen\": ",
            ),
            (
                "[driver.parport]\npins = [\"D0\"]",
                "driver.parport.pins = [\"D0\"]: ",
            ),
            (
                "[driver.parport]\npins = [\"D9\"]",
                "driver.parport.pins = [\"D9\"]: ",
            ),
            (
                "[driver.parport]\nmode = \"two_latch\"\nlatch_low = \"AUTOFD\"",
                "driver.parport.latch_high = AUTOFD: ",
            ),
            (
                "[driver]\nreconnect_initial_ms = 500\nreconnect_max_ms = 100",
                "driver.reconnect_max_ms = 100: ",
            ),
            ("[driver]\nspeed = 3", "driver.speed = 3: "),
        ];
        for (text, expected) in cases {
            let message = parse(text).unwrap_err().to_string();
            assert!(message.starts_with(expected), "{text:?} gave {message:?}");
        }
        assert_eq!(
            parse("[driver]\nkind = \"serial\"").unwrap_err().key,
            "driver.serial.path"
        );
    }

    #[test]
    fn guard_legs_must_exist_on_the_robot_and_be_named_once() {
        let seven = "[guard.leg.7]\nlift = 3";
        assert!(check(seven, None, 8).is_ok());
        assert_eq!(check(seven, None, 6).unwrap_err().key, "guard.leg.7");
        let twice = "[guard.leg.1]\nlift = 3\n[guard.leg.01]\npull = 4";
        assert!(check(twice, None, 6).is_err());
    }

    #[test]
    fn driver_spec_parses_and_overrides_the_configured_driver() {
        let spec = |text: &str| text.parse::<DriverSpec>();
        let (kind, path) = (DriverKind::Serial, Some("/dev/ttyS1".into()));
        assert_eq!(spec("serial:/dev/ttyS1"), Ok(DriverSpec { kind, path }));
        let parport = DriverSpec {
            kind: DriverKind::Parport,
            path: None,
        };
        assert_eq!(spec("parport"), Ok(parport.clone()));
        assert_eq!(spec("sim").unwrap().kind, DriverKind::Sim);
        for bad in ["usb", "sim:/x", "serial:", "", "Sim"] {
            assert_eq!(spec(bad).unwrap_err().key, "--driver", "{bad}");
        }
        let raw = "[driver]\nkind = \"log\"\n[driver.serial]\nbaud = 19200\n[driver.parport]\npath = \"/dev/parport1\"";
        let s = check(raw, Some(&spec("serial:/dev/pts/7").unwrap()), 6).unwrap();
        let DriverSettings::Serial(serial) = s.driver else {
            panic!()
        };
        assert_eq!(
            (serial.path.to_str(), serial.baud),
            (Some("/dev/pts/7"), 19200)
        );
        let s = check(raw, Some(&parport), 6).unwrap();
        assert!(
            matches!(s.driver, DriverSettings::Parport(p) if p.path == Path::new("/dev/parport1"))
        );
        assert_eq!(check(raw, None, 6).unwrap().driver, DriverSettings::Log);
        assert_eq!(DriverKind::Parport.to_string(), "parport");
    }
}

//! The link's configuration in two stages: raw serde structs for the `[driver]`, `[driver.serial]`,
//! `[driver.parport]`, `[streamer]` and `[guard]` TOML sections (the daemon's config file embeds
//! them), then validation into typed settings, so the drivers and the streamer only ever see valid
//! values. `DriverSpec` is the `--driver sim|null|log|serial:PATH|parport:PATH` override.

use crate::guard::{ACTUATORS, DEFAULT_MAX_CONTRACTED_MOVES, GuardLimits};
use crate::link::frame::Framing;
use crate::link::parport::{
    ControlLine, LatchMap, OutputLine, ParportMode, ParportSettings, PinMap,
};
use crate::link::playback::SwitchPolicy;
use crate::link::serial::SerialSettings;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::str::FromStr;
use std::time::Duration;

/// `[driver]`, as written.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDriver {
    /// `sim` (default), `null`, `log`, `serial`, `parport`.
    pub kind: Option<String>,
    /// First wait before reopening a device that failed, in ms (default 100).
    pub reconnect_initial_ms: Option<u64>,
    /// Longest wait between reopen attempts, in ms (default 5000); the wait doubles up to it.
    pub reconnect_max_ms: Option<u64>,
    #[serde(default)]
    pub serial: RawSerial,
    #[serde(default)]
    pub parport: RawParport,
}

/// `[driver.serial]`, as written.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSerial {
    pub path: Option<PathBuf>,
    /// Default 9600.
    pub baud: Option<u64>,
    /// `framed` (default) or `raw`.
    pub framing: Option<String>,
    /// Default 50.
    pub write_timeout_ms: Option<u64>,
}

/// `[driver.parport]`, as written.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawParport {
    pub path: Option<PathBuf>,
    /// Default true.
    pub exclusive: Option<bool>,
    /// `twelve_bit` (default) or `two_latch`.
    pub mode: Option<String>,
    /// Twelve-bit mode: the line of each activation bit, bit 0 first.
    pub pins: Option<Vec<String>>,
    /// Two-latch mode: control line clocking the latch of bits 0-7 (default STROBE).
    pub latch_low: Option<String>,
    /// Two-latch mode: control line clocking the latch of bits 8-15 (default AUTOFD).
    pub latch_high: Option<String>,
}

/// `[streamer]`, as written.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawStreamer {
    /// Default 100.
    pub period_ms: Option<u64>,
    /// `cycle_end` (default) or `immediate`.
    pub switch: Option<String>,
    /// A tick woken later than this counts as late, in us (default 1000).
    pub late_threshold_us: Option<u64>,
    /// SCHED_FIFO priority 1-99 for the streamer thread (default 10); 0 = normal scheduling.
    /// Without the privilege (root, CAP_SYS_NICE or RLIMIT_RTPRIO) the streamer logs a warning
    /// and runs at normal priority.
    pub realtime_priority: Option<u64>,
    /// Wake this long before each deadline and busy-wait the rest, in us (default 2000); at most a
    /// quarter of the period.
    pub spin_us: Option<u64>,
}

/// `[guard]`, as written.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGuard {
    /// Consecutive contracted moves allowed to every actuator (default 30); 65535 = unlimited.
    pub max_contracted_moves: Option<u64>,
    /// Per-leg overrides: `[guard.leg.3]` with `lift` and/or `pull`.
    #[serde(default)]
    pub leg: BTreeMap<String, RawLegGuard>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLegGuard {
    pub lift: Option<u64>,
    pub pull: Option<u64>,
}

/// All link sections of a config file, as written.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLinkConfig {
    #[serde(default)]
    pub driver: RawDriver,
    #[serde(default)]
    pub streamer: RawStreamer,
    #[serde(default)]
    pub guard: RawGuard,
}

/// A setting with a bad value, or a missing one.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SettingsError {
    #[error("{key} = {value}: {reason}")]
    Invalid {
        key: String,
        value: String,
        reason: String,
    },
    #[error("{key} is required for the {driver} driver (set it, or pass --driver {driver}:PATH)")]
    Missing {
        key: &'static str,
        driver: &'static str,
    },
    #[error("link settings: {0}")]
    Toml(String),
}

fn invalid(
    key: impl Into<String>,
    value: impl ToString,
    reason: impl Into<String>,
) -> SettingsError {
    SettingsError::Invalid {
        key: key.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

/// The driver named on the command line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DriverSpec {
    Sim,
    Null,
    Log,
    /// `serial:PATH`, or `serial` for the configured path.
    Serial(Option<PathBuf>),
    /// `parport:PATH`, or `parport` for the configured path.
    Parport(Option<PathBuf>),
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("driver {value:?}: {reason}")]
pub struct DriverSpecError {
    pub value: String,
    pub reason: &'static str,
}

impl FromStr for DriverSpec {
    type Err = DriverSpecError;

    fn from_str(value: &str) -> Result<Self, Self::Err> {
        let error = |reason| DriverSpecError {
            value: value.to_string(),
            reason,
        };
        let (kind, path) = match value.split_once(':') {
            Some((kind, path)) => (kind, Some(path)),
            None => (value, None),
        };
        let path = match path {
            Some("") => return Err(error("the path after ':' is empty")),
            Some(p) => Some(PathBuf::from(p)),
            None => None,
        };
        match (kind, path) {
            ("sim", None) => Ok(DriverSpec::Sim),
            ("null", None) => Ok(DriverSpec::Null),
            ("log", None) => Ok(DriverSpec::Log),
            ("sim" | "null" | "log", Some(_)) => Err(error("this driver takes no path")),
            ("serial", path) => Ok(DriverSpec::Serial(path)),
            ("parport", path) => Ok(DriverSpec::Parport(path)),
            _ => Err(error(
                "expected sim, null, log, serial:PATH or parport:PATH",
            )),
        }
    }
}

impl DriverSpec {
    fn kind(&self) -> &'static str {
        match self {
            DriverSpec::Sim => "sim",
            DriverSpec::Null => "null",
            DriverSpec::Log => "log",
            DriverSpec::Serial(_) => "serial",
            DriverSpec::Parport(_) => "parport",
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

/// The streamer's timing and switching, validated.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct StreamerSettings {
    pub period: Duration,
    pub switch: SwitchPolicy,
    pub late_threshold: Duration,
    /// SCHED_FIFO priority for the streamer thread, if any.
    pub realtime_priority: Option<u8>,
    /// Busy-wait margin before each deadline (see `clock::MonotonicClock`); zero for none.
    pub spin: Duration,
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

/// The configured driver, validated.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DriverSettings {
    Sim,
    Null,
    Log,
    Serial(SerialSettings),
    Parport(ParportSettings),
}

impl DriverSettings {
    pub fn kind(&self) -> &'static str {
        match self {
            DriverSettings::Sim => "sim",
            DriverSettings::Null => "null",
            DriverSettings::Log => "log",
            DriverSettings::Serial(_) => "serial",
            DriverSettings::Parport(_) => "parport",
        }
    }
}

/// Everything the link needs, validated.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LinkSettings {
    pub driver: DriverSettings,
    pub reconnect: ReconnectPolicy,
    pub streamer: StreamerSettings,
    pub guard: GuardLimits,
}

impl Default for LinkSettings {
    /// The embedded defaults: the simulated robot at 100 ms, switching at cycle ends, guard 30.
    fn default() -> Self {
        RawLinkConfig::default()
            .validate()
            .expect("the defaults are valid")
    }
}

fn ms_in(
    key: &str,
    value: Option<u64>,
    default: u64,
    range: std::ops::RangeInclusive<u64>,
) -> Result<Duration, SettingsError> {
    let v = value.unwrap_or(default);
    if !range.contains(&v) {
        return Err(invalid(
            key,
            v,
            format!("must be between {} and {} ms", range.start(), range.end()),
        ));
    }
    Ok(Duration::from_millis(v))
}

impl RawLinkConfig {
    pub fn from_toml(text: &str) -> Result<Self, SettingsError> {
        toml::from_str(text).map_err(|e| SettingsError::Toml(e.to_string()))
    }

    pub fn validate(&self) -> Result<LinkSettings, SettingsError> {
        self.validate_with(None)
    }

    /// Validates, with the driver from the command line replacing `driver.kind` (and its path,
    /// when it names one); the driver's other settings still come from its section.
    pub fn validate_with(
        &self,
        driver: Option<&DriverSpec>,
    ) -> Result<LinkSettings, SettingsError> {
        let streamer = self.validate_streamer()?;
        let reconnect = self.validate_reconnect()?;
        let driver = self.validate_driver(driver, &streamer)?;
        let guard = self.validate_guard()?;
        Ok(LinkSettings {
            driver,
            reconnect,
            streamer,
            guard,
        })
    }

    fn validate_streamer(&self) -> Result<StreamerSettings, SettingsError> {
        let raw = &self.streamer;
        let period = ms_in("streamer.period_ms", raw.period_ms, 100, 1..=10_000)?;
        let switch = match raw.switch.as_deref().unwrap_or("cycle_end") {
            "cycle_end" => SwitchPolicy::CycleEnd,
            "immediate" => SwitchPolicy::Immediate,
            other => {
                return Err(invalid(
                    "streamer.switch",
                    format!("{other:?}"),
                    "expected \"cycle_end\" or \"immediate\"",
                ));
            }
        };
        let late_us = raw.late_threshold_us.unwrap_or(1000);
        if late_us == 0 || Duration::from_micros(late_us) >= period {
            return Err(invalid(
                "streamer.late_threshold_us",
                late_us,
                format!(
                    "must be at least 1 and less than the period ({} us)",
                    period.as_micros()
                ),
            ));
        }
        let realtime_priority = match raw
            .realtime_priority
            .unwrap_or(DEFAULT_REALTIME_PRIORITY as u64)
        {
            0 => None,
            p @ 1..=99 => Some(p as u8),
            p => {
                return Err(invalid(
                    "streamer.realtime_priority",
                    p,
                    "must be 0 (off) or a SCHED_FIFO priority 1-99",
                ));
            }
        };
        let spin_us = raw
            .spin_us
            .unwrap_or(DEFAULT_SPIN_US.min(period.as_micros() as u64 / 4));
        if Duration::from_micros(spin_us) * 4 > period {
            return Err(invalid(
                "streamer.spin_us",
                spin_us,
                format!(
                    "must be at most a quarter of the period ({} us)",
                    period.as_micros() / 4
                ),
            ));
        }
        Ok(StreamerSettings {
            period,
            switch,
            late_threshold: Duration::from_micros(late_us),
            realtime_priority,
            spin: Duration::from_micros(spin_us),
        })
    }

    fn validate_reconnect(&self) -> Result<ReconnectPolicy, SettingsError> {
        let raw = &self.driver;
        let initial = ms_in(
            "driver.reconnect_initial_ms",
            raw.reconnect_initial_ms,
            100,
            1..=60_000,
        )?;
        let max = ms_in(
            "driver.reconnect_max_ms",
            raw.reconnect_max_ms,
            5000,
            1..=600_000,
        )?;
        if max < initial {
            return Err(invalid(
                "driver.reconnect_max_ms",
                max.as_millis(),
                format!(
                    "must not be below driver.reconnect_initial_ms ({})",
                    initial.as_millis()
                ),
            ));
        }
        Ok(ReconnectPolicy { initial, max })
    }

    fn validate_driver(
        &self,
        spec: Option<&DriverSpec>,
        streamer: &StreamerSettings,
    ) -> Result<DriverSettings, SettingsError> {
        let raw = &self.driver;
        let kind = match spec {
            Some(spec) => spec.kind(),
            None => match raw.kind.as_deref().unwrap_or("sim") {
                k @ ("sim" | "null" | "log" | "serial" | "parport") => k,
                other => {
                    return Err(invalid(
                        "driver.kind",
                        format!("{other:?}"),
                        "expected \"sim\", \"null\", \"log\", \"serial\" or \"parport\"",
                    ));
                }
            },
        };
        let path_override = match spec {
            Some(DriverSpec::Serial(p) | DriverSpec::Parport(p)) => p.clone(),
            _ => None,
        };
        Ok(match kind {
            "sim" => DriverSettings::Sim,
            "null" => DriverSettings::Null,
            "log" => DriverSettings::Log,
            "serial" => {
                DriverSettings::Serial(validate_serial(&raw.serial, path_override, streamer)?)
            }
            _ => DriverSettings::Parport(validate_parport(&raw.parport, path_override)?),
        })
    }

    fn validate_guard(&self) -> Result<GuardLimits, SettingsError> {
        let raw = &self.guard;
        let check = |key: String, v: u64| -> Result<u16, SettingsError> {
            if (1..=u16::MAX as u64).contains(&v) {
                Ok(v as u16)
            } else {
                Err(invalid(
                    key,
                    v,
                    "must be between 1 and 65535 moves (65535 = unlimited)",
                ))
            }
        };
        let global = check(
            "guard.max_contracted_moves".into(),
            raw.max_contracted_moves
                .unwrap_or(DEFAULT_MAX_CONTRACTED_MOVES as u64),
        )?;
        let mut limits = GuardLimits::uniform(global);
        for (leg_key, leg) in &raw.leg {
            let index: usize = leg_key
                .parse()
                .ok()
                .filter(|&n: &usize| 2 * n + 1 < ACTUATORS)
                .ok_or_else(|| {
                    invalid(
                        format!("guard.leg.{leg_key}"),
                        format!("{leg_key:?}"),
                        "the leg must be a number from 0 to 7",
                    )
                })?;
            if let Some(v) = leg.lift {
                limits.0[2 * index] = check(format!("guard.leg.{leg_key}.lift"), v)?;
            }
            if let Some(v) = leg.pull {
                limits.0[2 * index + 1] = check(format!("guard.leg.{leg_key}.pull"), v)?;
            }
        }
        Ok(limits)
    }
}

fn validate_serial(
    raw: &RawSerial,
    path_override: Option<PathBuf>,
    streamer: &StreamerSettings,
) -> Result<SerialSettings, SettingsError> {
    let path = path_override
        .or_else(|| raw.path.clone())
        .ok_or(SettingsError::Missing {
            key: "driver.serial.path",
            driver: "serial",
        })?;
    if path.as_os_str().is_empty() {
        return Err(invalid("driver.serial.path", "\"\"", "must not be empty"));
    }
    let baud = raw.baud.unwrap_or(SerialSettings::DEFAULT_BAUD as u64);
    if !(50..=4_000_000).contains(&baud) {
        return Err(invalid(
            "driver.serial.baud",
            baud,
            "must be between 50 and 4000000",
        ));
    }
    let framing = match raw.framing.as_deref().unwrap_or("framed") {
        "framed" => Framing::Framed,
        "raw" => Framing::Raw,
        other => {
            return Err(invalid(
                "driver.serial.framing",
                format!("{other:?}"),
                "expected \"framed\" or \"raw\"",
            ));
        }
    };
    let timeout_ms = raw.write_timeout_ms.unwrap_or(50);
    if timeout_ms == 0 || Duration::from_millis(timeout_ms) >= streamer.period {
        return Err(invalid(
            "driver.serial.write_timeout_ms",
            timeout_ms,
            format!(
                "must be at least 1 and less than streamer.period_ms ({})",
                streamer.period.as_millis()
            ),
        ));
    }
    let settings = SerialSettings {
        path,
        baud: baud as u32,
        framing,
        write_timeout: Duration::from_millis(timeout_ms),
    };
    if settings.frame_time() >= streamer.period {
        return Err(invalid(
            "driver.serial.baud",
            baud,
            format!(
                "a {framing} frame takes {} us at this rate, not less than the {} ms period",
                settings.frame_time().as_micros(),
                streamer.period.as_millis(),
                framing = framing.name()
            ),
        ));
    }
    Ok(settings)
}

fn parse_control(
    key: &str,
    value: Option<&str>,
    default: ControlLine,
) -> Result<ControlLine, SettingsError> {
    match value {
        None => Ok(default),
        Some(name) => ControlLine::parse(name).ok_or_else(|| {
            invalid(
                key,
                format!("{name:?}"),
                "expected STROBE, AUTOFD, INIT or SELECT",
            )
        }),
    }
}

fn validate_parport(
    raw: &RawParport,
    path_override: Option<PathBuf>,
) -> Result<ParportSettings, SettingsError> {
    let path = path_override
        .or_else(|| raw.path.clone())
        .ok_or(SettingsError::Missing {
            key: "driver.parport.path",
            driver: "parport",
        })?;
    if path.as_os_str().is_empty() {
        return Err(invalid("driver.parport.path", "\"\"", "must not be empty"));
    }
    let mode = match raw.mode.as_deref().unwrap_or("twelve_bit") {
        "twelve_bit" => {
            let map = match &raw.pins {
                None => PinMap::default(),
                Some(names) => {
                    let mut lines = Vec::with_capacity(names.len());
                    for (bit, name) in names.iter().enumerate() {
                        lines.push(OutputLine::parse(name).ok_or_else(|| {
                            invalid(
                                format!("driver.parport.pins[{bit}]"),
                                format!("{name:?}"),
                                "expected D0-D7, STROBE, AUTOFD, INIT or SELECT",
                            )
                        })?);
                    }
                    PinMap::new(&lines).map_err(|e| {
                        invalid("driver.parport.pins", format!("{names:?}"), e.to_string())
                    })?
                }
            };
            ParportMode::TwelveBit(map)
        }
        "two_latch" => {
            if raw.pins.is_some() {
                return Err(invalid(
                    "driver.parport.pins",
                    "[...]",
                    "only the twelve_bit mode has a pin map; two_latch uses latch_low and latch_high",
                ));
            }
            let low = parse_control(
                "driver.parport.latch_low",
                raw.latch_low.as_deref(),
                ControlLine::Strobe,
            )?;
            let high = parse_control(
                "driver.parport.latch_high",
                raw.latch_high.as_deref(),
                ControlLine::AutoFd,
            )?;
            ParportMode::TwoLatch(
                LatchMap::new(low, high).map_err(|e| {
                    invalid("driver.parport.latch_high", high.name(), e.to_string())
                })?,
            )
        }
        other => {
            return Err(invalid(
                "driver.parport.mode",
                format!("{other:?}"),
                "expected \"twelve_bit\" or \"two_latch\"",
            ));
        }
    };
    Ok(ParportSettings {
        path,
        exclusive: raw.exclusive.unwrap_or(true),
        mode,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn parse(text: &str) -> Result<LinkSettings, SettingsError> {
        RawLinkConfig::from_toml(text)?.validate()
    }

    #[test]
    fn empty_config_is_the_documented_defaults() {
        let s = parse("").unwrap();
        assert_eq!(s.driver, DriverSettings::Sim);
        assert_eq!(s.streamer, StreamerSettings::default());
        assert_eq!(s.streamer.period, Duration::from_millis(100));
        assert_eq!(s.guard, GuardLimits::uniform(30));
        assert_eq!(s.reconnect, ReconnectPolicy::default());
        assert_eq!(LinkSettings::default(), s);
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
            ("[streamer]\nperiod_ms = 0", "streamer.period_ms = 0"),
            (
                "[streamer]\nswitch = \"later\"",
                "streamer.switch = \"later\"",
            ),
            ("[driver]\nkind = \"usb\"", "driver.kind = \"usb\""),
            ("[streamer]\nspin_us = 30000", "streamer.spin_us = 30000"),
            (
                "[guard]\nmax_contracted_moves = 0",
                "guard.max_contracted_moves = 0",
            ),
            ("[guard.leg.9]\nlift = 3", "guard.leg.9 = \"9\""),
            ("[guard.leg.1]\npull = 70000", "guard.leg.1.pull = 70000"),
            (
                "[driver]\nkind = \"serial\"\n[driver.serial]\npath = \"/dev/x\"\nbaud = 300",
                "driver.serial.baud = 300",
            ),
            (
                "[driver]\nkind = \"parport\"\n[driver.parport]\npath = \"/dev/parport0\"\nmode = \"sixteen\"",
                "driver.parport.mode = \"sixteen\"",
            ),
            (
                "[driver]\nkind = \"parport\"\n[driver.parport]\npath = \"/dev/parport0\"\npins = [\"D0\"]",
                "driver.parport.pins = [\"D0\"]",
            ),
            (
                "[driver]\nkind = \"parport\"\n[driver.parport]\npath = \"/p\"\nmode = \"two_latch\"\nlatch_low = \"AUTOFD\"",
                "driver.parport.latch_high = AUTOFD",
            ),
            (
                "[driver]\nreconnect_initial_ms = 500\nreconnect_max_ms = 100",
                "driver.reconnect_max_ms = 100",
            ),
        ];
        for (text, expected) in cases {
            let message = parse(text).unwrap_err().to_string();
            assert!(message.starts_with(expected), "{text:?} gave {message:?}");
        }
        assert_eq!(
            parse("[driver]\nkind = \"serial\"").unwrap_err(),
            SettingsError::Missing {
                key: "driver.serial.path",
                driver: "serial"
            }
        );
        assert!(
            matches!(parse("[driver]\nspeed = 3"), Err(SettingsError::Toml(m)) if m.contains("speed"))
        );
    }

    #[test]
    fn driver_spec_parses_and_overrides_the_configured_driver() {
        assert_eq!("sim".parse::<DriverSpec>().unwrap(), DriverSpec::Sim);
        assert_eq!(
            "serial:/dev/ttyS1".parse::<DriverSpec>().unwrap(),
            DriverSpec::Serial(Some("/dev/ttyS1".into()))
        );
        assert_eq!(
            "parport".parse::<DriverSpec>().unwrap(),
            DriverSpec::Parport(None)
        );
        for bad in ["usb", "sim:/x", "serial:", ""] {
            assert!(bad.parse::<DriverSpec>().is_err(), "{bad}");
        }
        let raw = RawLinkConfig::from_toml(
            "[driver]\nkind = \"log\"\n[driver.serial]\nbaud = 19200\n[driver.parport]\npath = \"/dev/parport1\"",
        )
        .unwrap();
        let s = raw
            .validate_with(Some(&"serial:/dev/pts/7".parse().unwrap()))
            .unwrap();
        let DriverSettings::Serial(serial) = s.driver else {
            panic!()
        };
        assert_eq!(
            (serial.path.to_str(), serial.baud),
            (Some("/dev/pts/7"), 19200)
        );
        let s = raw.validate_with(Some(&DriverSpec::Parport(None))).unwrap();
        assert!(
            matches!(s.driver, DriverSettings::Parport(p) if p.path == Path::new("/dev/parport1"))
        );
        assert_eq!(raw.validate().unwrap().driver, DriverSettings::Log);
    }
}

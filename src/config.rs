//! The daemon's configuration in one typed stage: serde parses config/gaitd.toml straight into
//! these sections, each key typed, with its range on its deserializer and its default on its
//! section (`#[serde(default)]`, unknown keys refused). `Settings::check` then applies what needs
//! two keys or the environment: the rules across keys, the command-line overrides, the state
//! directory from the environment, and the capability file, which is read and validated. So
//! `check-config` and `gaitd run` accept exactly the same files. Every key is documented in
//! config/gaitd.toml.

pub use crate::anytime::SolverSettings;
use crate::body::BodyPlan;
use crate::capabilities::Capabilities;
use crate::cga::config::{Preset, Probability};
use crate::cga::{AdaptationPolicy, CgaConfig, CgaSettings};
use crate::float_range;
use crate::ipc::IpcSettings;
use crate::link::settings::{
    DriverSection, DriverSpec, GuardSection, LinkSettings, StreamerSettings,
};
use crate::metrics::MetricsSettings;
use crate::model::ModelVersion;
use crate::setting::{self, SettingError};
use serde::{Deserialize, Deserializer};
use std::path::{Path, PathBuf};
use std::time::Duration;
use toml::de::DeTable;
use tracing::level_filters::LevelFilter;

/// A configuration that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("config key {0}")]
    Setting(SettingError),
    #[error("cannot read config file {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Not `#[from]`: the message already holds the setting's, which a source would repeat.
impl From<SettingError> for ConfigError {
    fn from(error: SettingError) -> Self {
        ConfigError::Setting(error)
    }
}

/// `[robot]`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotSettings {
    #[serde(rename = "legs", deserialize_with = "body_plan")]
    pub plan: BodyPlan,
    /// Read at a fresh start and on reload; `Settings::check` reads it once to validate it.
    #[serde(deserialize_with = "setting::optional_path")]
    pub capabilities_file: Option<PathBuf>,
    /// The walking model gaits are scored by (docs/model.md): version 2 or the paper's.
    pub model: ModelVersion,
}

fn body_plan<'de, D: Deserializer<'de>>(d: D) -> Result<BodyPlan, D::Error> {
    let legs = u64::deserialize(d)?;
    BodyPlan::from_legs(legs)
        .map_err(|_| serde::de::Error::custom(format_args!("expected 6 or 8 legs, not {legs}")))
}

impl Default for RobotSettings {
    fn default() -> Self {
        RobotSettings {
            plan: BodyPlan::Six,
            capabilities_file: None,
            model: ModelVersion::V2,
        }
    }
}

impl RobotSettings {
    /// The capability file's capabilities, if one is configured; it must exist, parse, validate
    /// and be for this robot's number of legs.
    pub fn read_capabilities(&self) -> Result<Option<Capabilities>, SettingError> {
        let Some(path) = &self.capabilities_file else {
            return Ok(None);
        };
        let refused = |why: String| {
            let shown = format!("{:?}", path.display().to_string());
            SettingError::new("robot.capabilities_file", shown, why)
        };
        let text =
            std::fs::read_to_string(path).map_err(|e| refused(format!("cannot be read: {e}")))?;
        let capabilities = Capabilities::from_toml(&text)
            .map_err(|e| refused(format!("is not a valid capability file: {e}")))?;
        if capabilities.plan() != self.plan {
            return Err(refused(format!(
                "is for {} legs: expected capabilities of robot.legs = {}",
                capabilities.plan().legs(),
                self.plan.legs()
            )));
        }
        Ok(Some(capabilities))
    }
}

/// `[daemon]`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DaemonSettings {
    /// Empty in the file: resolved from the environment by `Settings::check`.
    pub state_dir: PathBuf,
    /// tracing's own words (`off`, `error` .. `trace`), parsed by tracing.
    #[serde(deserialize_with = "setting::parsed")]
    pub log_level: LevelFilter,
    #[serde(
        rename = "checkpoint_interval_s",
        deserialize_with = "checkpoint_seconds"
    )]
    pub checkpoint_interval: Duration,
    #[serde(
        rename = "status_interval_ms",
        deserialize_with = "setting::millis::<_, 50, 60_000>"
    )]
    pub status_interval: Duration,
}

fn checkpoint_seconds<'de, D: Deserializer<'de>>(d: D) -> Result<Duration, D::Error> {
    let seconds = f64::deserialize(d)?;
    setting::float_in(seconds, 0.1, 86_400.0, "seconds").map(Duration::from_secs_f64)
}

impl Default for DaemonSettings {
    fn default() -> Self {
        DaemonSettings {
            state_dir: PathBuf::new(),
            log_level: LevelFilter::INFO,
            checkpoint_interval: Duration::from_secs(30),
            status_interval: Duration::from_secs(1),
        }
    }
}

/// `[learner] adaptation`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Adaptation {
    Continue,
    Restart,
    Immigrants,
}

float_range!(
    /// At least 1 %: below it the learner's sleeps stretch past any use (and past `Duration`).
    cpu_share, 0.01, 1.0, "a share of one core");
float_range!(
    /// From 0.1 %: the idle learner sleeps between 20 ms slices of work, up to 20 s.
    idle_cpu_share, 0.001, 1.0, "a share of one core");
float_range!(
    publish_margin,
    0.0,
    1.0,
    "a fitness difference in u per move"
);

/// Some individuals are kept and some replaced, whatever the population size.
fn immigrant_fraction<'de, D: Deserializer<'de>>(d: D) -> Result<Probability, D::Error> {
    let fraction = f64::deserialize(d)?;
    let fraction = setting::float_in(fraction, 0.01, 0.99, "a fraction of the population")?;
    Probability::try_from(fraction).map_err(serde::de::Error::custom)
}

/// `[learner]`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearnerSettings {
    pub seed: u64,
    /// Share of one core the CGA thread may use.
    #[serde(deserialize_with = "cpu_share")]
    pub cpu_share: f64,
    /// Cap on generations per second; `None` (0 in the file) for no cap.
    #[serde(deserialize_with = "generation_cap")]
    pub max_generations_per_second: Option<f64>,
    #[serde(rename = "adaptation")]
    pub adaptation_kind: Adaptation,
    #[serde(deserialize_with = "immigrant_fraction")]
    pub immigrant_fraction: Probability,
    /// The best individual replaces the active gait when it is better by more than this (u/move).
    #[serde(deserialize_with = "publish_margin")]
    pub publish_margin: f64,
    /// Share of one core while the active gait is certified optimal (`idle = "when_certified"`);
    /// at most `cpu_share` (checked by `Settings::check`).
    #[serde(deserialize_with = "idle_cpu_share")]
    pub idle_cpu_share: f64,
    /// Whether the learner drops to `idle_cpu_share` once its gait is certified optimal.
    pub idle: IdlePolicy,
}

/// `[learner] idle`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IdlePolicy {
    /// Drop to `idle_cpu_share` while the active gait is certified optimal on the current model.
    WhenCertified,
    /// Always the full `cpu_share`: the population keeps its diversity moving.
    Never,
}

/// 0 (no cap), or from 0.01 to 1e6 generations per second.
fn generation_cap<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    let cap = f64::deserialize(d)?;
    if cap == 0.0 {
        return Ok(None);
    }
    setting::float_in(cap, 0.01, 1e6, "0 (no cap) or generations per second").map(Some)
}

impl Default for LearnerSettings {
    fn default() -> Self {
        LearnerSettings {
            seed: 1,
            cpu_share: 0.5,
            max_generations_per_second: None,
            adaptation_kind: Adaptation::Immigrants,
            immigrant_fraction: Probability::try_from(0.25).expect("a probability"),
            publish_margin: 0.01,
            idle_cpu_share: 0.015,
            idle: IdlePolicy::WhenCertified,
        }
    }
}

impl LearnerSettings {
    /// What a new model version does to the population.
    pub fn adaptation(&self) -> AdaptationPolicy {
        match self.adaptation_kind {
            Adaptation::Continue => AdaptationPolicy::Continue,
            Adaptation::Restart => AdaptationPolicy::RestartRandom,
            Adaptation::Immigrants => AdaptationPolicy::RandomImmigrants {
                fraction: self.immigrant_fraction,
            },
        }
    }
}

/// The whole file as parsed: every section typed, every key with its default.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConfigFile {
    #[serde(default)]
    pub robot: RobotSettings,
    #[serde(default)]
    pub daemon: DaemonSettings,
    #[serde(default)]
    pub learner: LearnerSettings,
    /// Always present: `ConfigFile::parse` lays the file's `[cga]` over its preset.
    pub cga: CgaConfig,
    #[serde(default)]
    pub ipc: IpcSettings,
    #[serde(default)]
    pub driver: DriverSection,
    #[serde(default)]
    pub streamer: StreamerSettings,
    #[serde(default)]
    pub guard: GuardSection,
    #[serde(default)]
    pub metrics: MetricsSettings,
    #[serde(default)]
    pub solver: SolverSettings,
}

/// Command-line flags that override the file for the common cases.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    pub state_dir: Option<PathBuf>,
    /// `--ipc-prefix`: the iceoryx2 prefix and the service-name prefix together.
    pub ipc_prefix: Option<String>,
    pub legs: Option<u64>,
    pub driver: Option<DriverSpec>,
}

/// Everything the daemon runs with, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub robot: RobotSettings,
    pub daemon: DaemonSettings,
    pub learner: LearnerSettings,
    /// The CGA, scoring gaits with the guard limits of `[guard]`, as the streamer plays them.
    pub cga: CgaSettings,
    pub ipc: IpcSettings,
    pub link: LinkSettings,
    pub metrics: MetricsSettings,
    pub solver: SolverSettings,
}

/// Where state lives when the config does not say: systemd's `$STATE_DIRECTORY`, else
/// `$XDG_STATE_HOME/gaitd`, else `~/.local/state/gaitd`, else `./gaitd-state`. The environment is
/// passed in so that the check stays a pure function of its inputs.
pub fn default_state_dir(env: &dyn Fn(&str) -> Option<String>) -> PathBuf {
    if let Some(dir) = env("STATE_DIRECTORY").filter(|d| !d.is_empty()) {
        // systemd may pass several colon-separated directories; the first is ours.
        return PathBuf::from(dir.split(':').next().unwrap_or(&dir));
    }
    if let Some(dir) = env("XDG_STATE_HOME").filter(|d| !d.is_empty()) {
        return Path::new(&dir).join("gaitd");
    }
    if let Some(home) = env("HOME").filter(|d| !d.is_empty()) {
        return Path::new(&home).join(".local/state/gaitd");
    }
    PathBuf::from("gaitd-state")
}

impl ConfigFile {
    /// One typed deserialization of the whole text, `[cga]` laid over its preset first.
    pub fn parse(text: &str) -> Result<ConfigFile, ConfigError> {
        let error = |e| ConfigError::from(SettingError::from_toml(text, &e));
        let mut root = DeTable::parse(text).map_err(error)?;
        Preset::lay_under_key(root.get_mut(), "cga", None).map_err(error)?;
        ConfigFile::deserialize(toml::de::Deserializer::from(root)).map_err(error)
    }

    pub fn read(path: &Path) -> Result<ConfigFile, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_owned(),
            source,
        })?;
        ConfigFile::parse(&text)
    }
}

impl Settings {
    /// Reads, parses and checks a config file: what `gaitd run` and `gaitd check-config` do.
    pub fn read(
        path: &Path,
        overrides: &Overrides,
        env: &dyn Fn(&str) -> Option<String>,
    ) -> Result<Settings, ConfigError> {
        Settings::check(ConfigFile::read(path)?, overrides, env)
    }

    /// The rules across keys and sections, the overrides and the environment.
    pub fn check(
        file: ConfigFile,
        overrides: &Overrides,
        env: &dyn Fn(&str) -> Option<String>,
    ) -> Result<Settings, ConfigError> {
        let ConfigFile {
            mut robot,
            mut daemon,
            ipc,
            ..
        } = file;
        let learner = &file.learner;
        if learner.idle_cpu_share > learner.cpu_share {
            return Err(SettingError::new(
                "learner.idle_cpu_share",
                learner.idle_cpu_share,
                format!(
                    "at most learner.cpu_share ({}): idling must not use more",
                    learner.cpu_share
                ),
            )
            .into());
        }
        if let Some(legs) = overrides.legs {
            robot.plan = BodyPlan::from_legs(legs)
                .map_err(|_| SettingError::new("--legs", legs, "expected 6 or 8"))?;
        }
        robot.read_capabilities()?;
        if let Some(dir) = overrides.state_dir.clone() {
            daemon.state_dir = dir;
        }
        if daemon.state_dir.as_os_str().is_empty() {
            daemon.state_dir = default_state_dir(env);
        }
        let link = LinkSettings::check(
            file.driver,
            file.streamer,
            &file.guard,
            overrides.driver.as_ref(),
            robot.plan.legs(),
        )?;
        let ipc = match &overrides.ipc_prefix {
            Some(prefix) => ipc.with_instance_name(prefix)?,
            None => ipc.check()?,
        };
        Ok(Settings {
            robot,
            daemon,
            learner: file.learner,
            cga: file.cga.check()?,
            ipc,
            link,
            metrics: file.metrics,
            solver: file.solver,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guard::GuardLimits;

    fn no_env(_: &str) -> Option<String> {
        None
    }

    fn settings(text: &str) -> Result<Settings, ConfigError> {
        Settings::check(ConfigFile::parse(text)?, &Overrides::default(), &no_env)
    }

    #[test]
    fn empty_config_gives_documented_defaults() {
        let settings = settings("").unwrap();
        assert_eq!(settings.robot.plan, BodyPlan::Six);
        assert_eq!(settings.daemon.state_dir, PathBuf::from("gaitd-state"));
        assert_eq!(
            settings.learner.adaptation(),
            AdaptationPolicy::RandomImmigrants {
                fraction: Probability::try_from(0.25).unwrap()
            }
        );
        assert_eq!(settings.learner.cpu_share, 0.5);
        assert_eq!(settings.link.guard, GuardLimits::uniform(30));
        assert_eq!(settings.learner.idle_cpu_share, 0.015);
        assert_eq!(settings.learner.idle, IdlePolicy::WhenCertified);
        assert_eq!(settings.solver, SolverSettings::default());
        assert!(settings.solver.enabled);
    }

    #[test]
    fn the_idle_and_solver_keys_are_range_checked() {
        let refused = |text: &str| settings(text).unwrap_err().to_string();
        assert!(
            refused("[learner]\nidle_cpu_share = 0\n").contains("learner.idle_cpu_share = 0"),
            "{}",
            refused("[learner]\nidle_cpu_share = 0\n")
        );
        let above = refused("[learner]\ncpu_share = 0.1\nidle_cpu_share = 0.2\n");
        assert!(
            above.contains("learner.idle_cpu_share = 0.2: at most learner.cpu_share (0.1)"),
            "{above}"
        );
        assert!(refused("[learner]\nidle = \"sometimes\"\n").contains("learner.idle"));
        assert!(refused("[solver]\nthreads = 0\n").contains("solver.threads"));
        assert!(refused("[solver]\ncpu_share = 2\n").contains("solver.cpu_share"));
        let off = settings("[solver]\nenabled = false\n[learner]\nidle = \"never\"\n").unwrap();
        assert!(!off.solver.enabled);
        assert_eq!(off.learner.idle, IdlePolicy::Never);
    }

    /// config/gaitd.toml documents the defaults: it gives exactly what an empty file gives, and
    /// every key in it has one definition in the code (the file is parsed with unknown keys
    /// refused).
    #[test]
    fn the_shipped_config_is_the_defaults() {
        let shipped = include_str!("../config/gaitd.toml");
        assert_eq!(settings(shipped).unwrap(), settings("").unwrap());
        assert_eq!(
            ConfigFile::parse(shipped).unwrap(),
            ConfigFile::parse("").unwrap()
        );
    }

    #[test]
    fn bad_values_name_key_and_value() {
        let err = settings("[learner]\ncpu_share = 1.5\n")
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "config key learner.cpu_share = 1.5: expected a share of one core from 0.01 to 1 (line 2)"
        );
        for (text, key) in [
            ("[robot]\nlegs = 7\n", "robot.legs"),
            ("[robot]\nlimbs = 6\n", "robot.limbs"),
            (
                "[learner]\nmax_generations_per_second = 1e-300\n",
                "learner.max_generations_per_second",
            ),
            ("[learner]\ncpu_share = 1e-300\n", "learner.cpu_share"),
            ("[learner]\nadaptation = \"later\"\n", "learner.adaptation"),
            ("[daemon]\nlog_level = \"loud\"\n", "daemon.log_level"),
            (
                "[daemon]\ncheckpoint_interval_s = 1e300\n",
                "daemon.checkpoint_interval_s",
            ),
            ("[driver.serial]\nbaud = 0\n", "driver.serial.baud"),
            (
                "[driver.serial]\nframing = \"x\"\n",
                "driver.serial.framing",
            ),
            ("[guard.leg.7]\nlift = 3\n", "guard.leg.7"),
            (
                "[robot]\ncapabilities_file = \"/nonexistent/caps.toml\"\n",
                "robot.capabilities_file",
            ),
        ] {
            match settings(text) {
                Err(ConfigError::Setting(e)) => assert_eq!(e.key, key, "{text:?}: {e}"),
                other => panic!("{text:?} gave {other:?}"),
            }
        }
        let eight = Overrides {
            legs: Some(8),
            ..Overrides::default()
        };
        let file = ConfigFile::parse("[guard.leg.7]\nlift = 3\n").unwrap();
        assert!(Settings::check(file, &eight, &no_env).is_ok());
    }

    #[test]
    fn a_capability_file_must_be_valid_and_for_the_robot() {
        let dir = std::env::temp_dir().join(format!("gaitd-config-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("good.toml");
        std::fs::write(&good, "legs = 6\n[all]\nmax_up = 10\n").unwrap();
        let bad = dir.join("bad.toml");
        std::fs::write(&bad, "legs = 6\n[all]\nmax_up = \"high\"\n").unwrap();
        let text = |path: &Path| {
            format!(
                "[robot]\ncapabilities_file = {:?}\n",
                path.display().to_string()
            )
        };
        assert!(settings(&text(&good)).is_ok());
        assert!(settings(&text(&bad)).is_err());
        assert!(settings(&format!("{}legs = 8\n", text(&good))).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn cga_table_defaults_to_the_improved_preset_and_takes_fields() {
        let improved = CgaConfig::improved().check().unwrap();
        assert_eq!(settings("").unwrap().cga, improved);
        assert_ne!(improved, CgaConfig::default().check().unwrap());
        let s = settings("[cga]\npreset = \"paper\"\npopulation = 32\n").unwrap();
        assert_eq!(s.cga.population, 32);
        assert!(settings("[cga]\npopulaton = 32\n").is_err());
        assert!(settings("[cga]\nguard_limit = 10\n").is_err());
    }

    #[test]
    fn state_dir_follows_systemd_then_xdg() {
        let systemd = |key: &str| (key == "STATE_DIRECTORY").then(|| "/var/lib/gaitd".to_string());
        assert_eq!(default_state_dir(&systemd), PathBuf::from("/var/lib/gaitd"));
        let xdg = |key: &str| (key == "XDG_STATE_HOME").then(|| "/home/u/.state".to_string());
        assert_eq!(
            default_state_dir(&xdg),
            PathBuf::from("/home/u/.state/gaitd")
        );
    }
}

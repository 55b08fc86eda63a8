//! The `[ipc]` configuration: `IpcSettings`, typed as it is parsed (each name checked by its own
//! deserializer, deferring to iceoryx2's `FileName` and `Path`), the rule across its keys (every
//! unix socket iceoryx2 derives from the root path and prefix must fit `sun_path`), and the
//! iceoryx2 `Config` every process of one daemon instance (daemon, gaitctl, Python) must share.

use super::IpcService;
use crate::setting::{self, SettingError};
use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, Path as IoxPath, SemanticString, ServiceName};
use nix::unistd::{AccessFlags, Uid, User, access, geteuid};
use serde::{Deserialize, Deserializer, de::Error as _};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// iceoryx2's own default prefix for the files and shared memory it creates; kept as the default
/// so iceoryx2's tools (`iox2 service list`) see the daemon's services without extra config.
pub const DEFAULT_ICEORYX_PREFIX: &str = "iox2_";
/// Default service-name prefix: services are `gaitd/gait`, `gaitd/status`, ...
pub const DEFAULT_SERVICE_PREFIX: &str = "gaitd";
/// Longest instance name (`--ipc-prefix`), iceoryx2 prefix and service prefix accepted.
pub const MAX_PREFIX_LEN: usize = 64;
/// Longest root path accepted; iceoryx2 appends its own directories and file names to it.
pub const MAX_ROOT_PATH_LEN: usize = 160;
/// Longest path a unix socket may have: `sun_path` less its terminating NUL (107 on Linux).
pub const MAX_SOCKET_PATH_LEN: usize = {
    // SAFETY: sockaddr_un is plain old data; all zeros is a valid value.
    let address: libc::sockaddr_un = unsafe { std::mem::zeroed() };
    address.sun_path.len() - 1
};
/// Every listener of an event service is a unix datagram socket `<root>/<prefix><id><suffix>`,
/// the id a `u128` in decimal (iceoryx2's `event_concept_name`): at most 39 digits.
const MAX_LISTENER_ID_DIGITS: usize = 39;
/// Default `[ipc] max_subscribers`: gait or status subscribers (gaitctl, Python, dashboards) that
/// may be connected at once, per service. Sized for a lab, not for one operator.
pub const DEFAULT_MAX_SUBSCRIBERS: usize = 64;
/// Default `[ipc] max_clients`: capability clients connected at once.
pub const DEFAULT_MAX_CLIENTS: usize = 32;
/// Accepted range of both limits. Each port reserves shared memory in every service segment, so
/// the range is bounded; 1 would leave no room for an operator beside a dashboard.
pub const MIN_PORT_LIMIT: usize = 2;
pub const MAX_PORT_LIMIT: usize = 1024;

/// `[ipc]`. Two daemons on one host stay apart when they differ in root path or iceoryx2 prefix;
/// clients must use the same three values as the daemon they talk to. Private fields: every
/// value went through its check, and `check` (or a constructor) through the rule across keys.
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IpcSettings {
    /// iceoryx2 `global.root-path`: where node and service files live. Absent: a private
    /// directory of the user ([`default_private_root`]).
    #[serde(deserialize_with = "some_root_path")]
    root_path: Option<PathBuf>,
    /// iceoryx2 `global.prefix`: prefix of every file and shared-memory segment.
    #[serde(rename = "prefix", deserialize_with = "iceoryx_prefix")]
    iceoryx_prefix: String,
    /// Prefix of the service names (`<service_prefix>/gait`, ...).
    #[serde(deserialize_with = "service_prefix")]
    service_prefix: String,
    /// Subscribers per publish-subscribe service (and listeners on the event service).
    #[serde(deserialize_with = "port_limit")]
    max_subscribers: usize,
    /// Clients of the capability service.
    #[serde(deserialize_with = "port_limit")]
    max_clients: usize,
}

fn some_root_path<'de, D: Deserializer<'de>>(d: D) -> Result<Option<PathBuf>, D::Error> {
    let path = PathBuf::deserialize(d)?;
    check_root_path(&path).map_err(|e| D::Error::custom(e.expected))?;
    Ok(Some(path))
}

fn iceoryx_prefix<'de, D: Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    let prefix = String::deserialize(d)?;
    check_name("ipc.prefix", &prefix, false).map_err(|e| D::Error::custom(e.expected))?;
    Ok(prefix)
}

fn service_prefix<'de, D: Deserializer<'de>>(d: D) -> Result<String, D::Error> {
    let prefix = String::deserialize(d)?;
    check_name("ipc.service_prefix", &prefix, true).map_err(|e| D::Error::custom(e.expected))?;
    Ok(prefix)
}

fn port_limit<'de, D: Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
    setting::int::<D, usize, { MIN_PORT_LIMIT as u64 }, { MAX_PORT_LIMIT as u64 }>(d)
}

/// How many ports of each kind the daemon's services admit. Fixed when the daemon creates the
/// services: clients opening them inherit the daemon's limits, whatever their own config says.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct PortLimits {
    pub max_subscribers: usize,
    pub max_clients: usize,
}

impl PortLimits {
    pub fn new(max_subscribers: usize, max_clients: usize) -> Result<Self, SettingError> {
        let range =
            |key, value| SettingError::check_range(key, value, MIN_PORT_LIMIT, MAX_PORT_LIMIT);
        range("ipc.max_subscribers", max_subscribers)?;
        range("ipc.max_clients", max_clients)?;
        Ok(PortLimits {
            max_subscribers,
            max_clients,
        })
    }

    /// Listeners on `<prefix>/events`: every subscriber may want one, plus the daemon's tools.
    pub fn max_listeners(&self) -> usize {
        self.max_subscribers + 2
    }

    /// Notifiers on `<prefix>/wake`: one per client process (subscriber or capability client)
    /// and the daemon's own.
    pub fn max_wake_notifiers(&self) -> usize {
        self.max_subscribers + self.max_clients + 2
    }

    /// Processes that may have one service open at once: every client process, the daemon, and
    /// room for tools (`iox2`) and for a crashed client not yet cleaned up.
    pub fn max_nodes(&self) -> usize {
        self.max_subscribers + self.max_clients + 4
    }
}

impl Default for IpcSettings {
    fn default() -> Self {
        IpcSettings {
            root_path: None,
            iceoryx_prefix: DEFAULT_ICEORYX_PREFIX.to_string(),
            service_prefix: DEFAULT_SERVICE_PREFIX.to_string(),
            max_subscribers: DEFAULT_MAX_SUBSCRIBERS,
            max_clients: DEFAULT_MAX_CLIENTS,
        }
    }
}

impl IpcSettings {
    pub fn new(
        root_path: Option<PathBuf>,
        iceoryx_prefix: &str,
        service_prefix: &str,
    ) -> Result<Self, SettingError> {
        if let Some(path) = &root_path {
            check_root_path(path)?;
        }
        check_name("ipc.prefix", iceoryx_prefix, false)?;
        check_name("ipc.service_prefix", service_prefix, true)?;
        IpcSettings {
            root_path,
            iceoryx_prefix: iceoryx_prefix.to_string(),
            service_prefix: service_prefix.to_string(),
            ..IpcSettings::default()
        }
        .check()
    }

    /// The rule across keys: the longest unix socket path iceoryx2 derives from the root path and
    /// the prefix (a listener's `<root>/<prefix><39-digit id>.event`) fits `sun_path`; past it,
    /// creating a listener (the daemon's events, every gaitctl) would fail.
    pub fn check(self) -> Result<Self, SettingError> {
        let suffix = Config::global_config()
            .global
            .service
            .event_connection_suffix
            .len();
        let root = self.effective_root_path();
        let longest = root.trim_end_matches('/').len()
            + 1
            + self.iceoryx_prefix.len()
            + MAX_LISTENER_ID_DIGITS
            + suffix;
        let prefix = &self.iceoryx_prefix;
        let (key, value, other) = match &self.root_path {
            Some(_) => (
                "ipc.root_path",
                format!("{root:?}"),
                format!("prefix {prefix:?}"),
            ),
            None => (
                "ipc.prefix",
                format!("{prefix:?}"),
                format!("root path {root:?}"),
            ),
        };
        let expected = format!(
            "the longest unix socket path iceoryx2 derives from it and {other} \
             (<root>/<prefix><{MAX_LISTENER_ID_DIGITS}-digit id>.event) has {longest} bytes: \
             expected at most {MAX_SOCKET_PATH_LEN}"
        );
        SettingError::require(longest <= MAX_SOCKET_PATH_LEN, key, value, expected)?;
        Ok(self)
    }

    pub fn with_limits(mut self, limits: PortLimits) -> Self {
        self.max_subscribers = limits.max_subscribers;
        self.max_clients = limits.max_clients;
        self
    }

    pub fn limits(&self) -> PortLimits {
        PortLimits {
            max_subscribers: self.max_subscribers,
            max_clients: self.max_clients,
        }
    }

    /// What `--ipc-prefix NAME` means: iceoryx2 prefix `NAME_` and service prefix `NAME`, so one
    /// flag separates both the shared-memory namespace and the service names.
    pub fn with_instance_name(self, name: &str) -> Result<Self, SettingError> {
        check_name("--ipc-prefix", name, false)?;
        let limits = self.limits();
        Ok(IpcSettings::new(self.root_path, &format!("{name}_"), name)?.with_limits(limits))
    }

    /// The instance name the template unit gaitd@ROBOT.service gives its daemon
    /// (`--ipc-prefix gaitd-ROBOT`), which is what `gaitctl --robot ROBOT` looks for.
    pub fn robot_instance_name(robot: &str) -> Result<String, SettingError> {
        check_name("--robot", robot, false)?;
        Ok(format!("gaitd-{robot}"))
    }

    pub fn with_root_path(self, root_path: PathBuf) -> Result<Self, SettingError> {
        let limits = self.limits();
        let settings =
            IpcSettings::new(Some(root_path), &self.iceoryx_prefix, &self.service_prefix)?;
        Ok(settings.with_limits(limits))
    }

    pub fn root_path(&self) -> Option<&Path> {
        self.root_path.as_deref()
    }

    pub fn iceoryx_prefix(&self) -> &str {
        &self.iceoryx_prefix
    }

    pub fn service_prefix(&self) -> &str {
        &self.service_prefix
    }

    /// `<service prefix>/<suffix>`.
    pub fn service_name(&self, service: IpcService) -> String {
        format!("{}/{}", self.service_prefix, service.suffix())
    }

    pub(crate) fn iceoryx_service_name(&self, service: IpcService) -> ServiceName {
        ServiceName::new(self.service_name(service).as_str())
            .expect("validated service prefixes always form valid service names")
    }

    /// The root path iceoryx2 will use: the configured one, else a private directory of this
    /// user ([`default_private_root`]). Never iceoryx2's shared default (/tmp/iceoryx2/), which
    /// any local user could create first.
    pub fn effective_root_path(&self) -> String {
        self.root_dir().display().to_string()
    }

    /// The iceoryx2 root directory as a path (see [`IpcSettings::effective_root_path`]).
    pub fn root_dir(&self) -> PathBuf {
        match &self.root_path {
            Some(path) => path.clone(),
            None => default_private_root(),
        }
    }

    /// Why this process cannot use the iceoryx2 root path, if it cannot. iceoryx2 reports a
    /// root path that belongs to another user only as an internal error of node creation, so
    /// callers look here to turn that into "run as the daemon's user".
    pub fn root_path_access_problem(&self) -> Option<String> {
        let root = PathBuf::from(self.effective_root_path());
        let me = geteuid();
        for dir in [root.clone(), root.join("nodes"), root.join("services")] {
            let metadata = match std::fs::metadata(&dir) {
                Ok(metadata) => metadata,
                Err(error) if error.kind() == std::io::ErrorKind::PermissionDenied => {
                    return Some(format!("{} is not reachable for uid {me}", dir.display()));
                }
                Err(_) => continue,
            };
            if access(
                &dir,
                AccessFlags::R_OK | AccessFlags::W_OK | AccessFlags::X_OK,
            )
            .is_err()
            {
                let uid = metadata.uid();
                let owner = User::from_uid(Uid::from_raw(uid))
                    .ok()
                    .flatten()
                    .map_or_else(|| uid.to_string(), |user| user.name);
                return Some(format!(
                    "{} belongs to user {owner} (uid {uid}) and uid {me} may not write to it",
                    dir.display()
                ));
            }
        }
        None
    }

    /// iceoryx2's configuration (its config file or defaults) with our root path and prefix.
    pub fn iceoryx_config(&self) -> Config {
        let mut config = Config::global_config().clone();
        config.global.prefix = FileName::new(self.iceoryx_prefix.as_bytes())
            .expect("validated prefixes are valid iceoryx2 file names");
        let root = iceoryx_root_path(&self.root_dir()).expect("validated root paths are valid");
        config.global.set_root_path(&root);
        config
    }
}

/// The root path of a daemon without `[ipc] root_path`: `$XDG_RUNTIME_DIR/gaitd` (a directory
/// only its user can enter, removed at logout) when that variable names an absolute path, else
/// `/tmp/gaitd-<user name>` (`/tmp/gaitd-<uid>` for a user without a plain name), which the
/// systemd unit's tmpfiles.d entry creates for the `gaitd` user. The daemon creates it with mode
/// 0700 and refuses one it does not own.
pub fn default_private_root() -> PathBuf {
    let runtime = std::env::var_os("XDG_RUNTIME_DIR")
        .map(PathBuf::from)
        .filter(|dir| dir.is_absolute() && dir.to_str().is_some_and(|t| t.len() < 100));
    if let Some(dir) = runtime {
        return dir.join("gaitd");
    }
    let uid = geteuid();
    let name = User::from_uid(uid)
        .ok()
        .flatten()
        .map(|user| user.name)
        .filter(|name| {
            !name.is_empty()
                && name.len() <= 32
                && name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
                && !name.starts_with('.')
        });
    match name {
        Some(name) => PathBuf::from(format!("/tmp/gaitd-{name}")),
        None => PathBuf::from(format!("/tmp/gaitd-{uid}")),
    }
}

/// A name iceoryx2 and the service names can carry: ASCII letters, digits, `_`, `-`, `.` (and `/`
/// between parts of a service prefix), a usable iceoryx2 `FileName`.
fn check_name(key: &str, value: &str, slashes: bool) -> Result<(), SettingError> {
    let refused = |expected: String| Err(SettingError::new(key, format!("{value:?}"), expected));
    if value.is_empty() || value.len() > MAX_PREFIX_LEN {
        return refused(format!("expected from 1 to {MAX_PREFIX_LEN} bytes"));
    }
    let allowed = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
    if let Some(found) = value
        .chars()
        .find(|&c| !(allowed(c) || (slashes && c == '/')))
    {
        let slash = if slashes {
            " (and '/' between parts)"
        } else {
            ""
        };
        return refused(format!(
            "contains {found:?}; expected ASCII letters, digits, '_', '-' and '.'{slash}"
        ));
    }
    let bad_shape =
        value.starts_with(['.', '-', '/']) || value.ends_with('/') || value.contains("//");
    if bad_shape || (!slashes && FileName::new(value.as_bytes()).is_err()) {
        return refused("expected no '.' or '-' first, nor '/' first, last or twice".into());
    }
    Ok(())
}

fn check_root_path(path: &Path) -> Result<(), SettingError> {
    let refused = |expected: String| {
        let shown = format!("{:?}", path.display().to_string());
        Err(SettingError::new("ipc.root_path", shown, expected))
    };
    if !path.is_absolute() {
        return refused("expected an absolute path".into());
    }
    match path.to_str() {
        Some(text) if text.len() <= MAX_ROOT_PATH_LEN => {}
        _ => {
            return refused(format!(
                "expected UTF-8 of at most {MAX_ROOT_PATH_LEN} bytes"
            ));
        }
    }
    if iceoryx_root_path(path).is_none() {
        return refused("expected a path iceoryx2 accepts".into());
    }
    Ok(())
}

/// iceoryx2 joins file names onto its root path, so give it a trailing separator.
fn iceoryx_root_path(path: &Path) -> Option<IoxPath> {
    let mut text = path.to_str()?.to_string();
    if !text.ends_with('/') {
        text.push('/');
    }
    IoxPath::new(text.as_bytes()).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_instance_name() {
        let settings: IpcSettings = toml::from_str("").unwrap();
        assert_eq!(settings, IpcSettings::default());
        assert_eq!(settings.service_name(IpcService::Gait), "gaitd/gait");
        let robot = settings.with_instance_name("robot-2").unwrap();
        assert_eq!(robot.iceoryx_prefix(), "robot-2_");
        assert_eq!(
            robot.service_name(IpcService::Capabilities),
            "robot-2/capabilities"
        );
    }

    #[test]
    fn config_carries_root_path_and_prefix() {
        let settings =
            IpcSettings::new(Some(PathBuf::from("/tmp/gaitd-ipc")), "rb1_", "robots/rb1").unwrap();
        let config = settings.iceoryx_config();
        assert_eq!(config.global.prefix.to_string(), "rb1_");
        assert_eq!(config.global.root_path().to_string(), "/tmp/gaitd-ipc/");
        assert_eq!(
            settings.service_name(IpcService::Events),
            "robots/rb1/events"
        );
    }

    #[test]
    fn raw_toml_parses_and_bad_values_are_refused() {
        let settings: IpcSettings = toml::from_str(
            "root_path = \"/run/gaitd\"\nprefix = \"gd_\"\nservice_prefix = \"gd\"\n",
        )
        .unwrap();
        assert_eq!(settings.root_path(), Some(Path::new("/run/gaitd")));
        assert!(toml::from_str::<IpcSettings>("prefx = \"x\"").is_err());
        assert!(toml::from_str::<IpcSettings>("prefix = \"a b\"").is_err());

        let err = IpcSettings::new(None, "a b", "gaitd").unwrap_err();
        assert_eq!(
            err.to_string(),
            "ipc.prefix = \"a b\": contains ' '; expected ASCII letters, digits, '_', '-' and '.'"
        );
        for (root, prefix, service, key) in [
            (None, "", "gaitd", "ipc.prefix"),
            (None, "a/b", "gaitd", "ipc.prefix"),
            (None, "x_", "/gaitd", "ipc.service_prefix"),
            (None, "x_", "a//b", "ipc.service_prefix"),
            (Some("relative/dir"), "x_", "gaitd", "ipc.root_path"),
        ] {
            let root = root.map(PathBuf::from);
            let error = IpcSettings::new(root, prefix, service).unwrap_err();
            assert_eq!(error.key, key, "{prefix:?} {service:?}: {error}");
        }
        let error = IpcSettings::default()
            .with_instance_name("a.b/c")
            .unwrap_err();
        assert_eq!(error.key, "--ipc-prefix");
    }

    /// Issue 8: a long root path with a long prefix passed, and then every listener failed.
    #[test]
    fn a_root_path_and_prefix_whose_sockets_do_not_fit_are_refused() {
        let fits = |root_len: usize, prefix: &str| {
            let root = PathBuf::from(format!("/{}", "r".repeat(root_len - 1)));
            IpcSettings::new(Some(root), prefix, "gaitd")
        };
        // 107 = root + '/' + prefix + 39 digits + ".event".
        let longest_root = MAX_SOCKET_PATH_LEN - 1 - "iox2_".len() - 39 - ".event".len();
        assert!(fits(longest_root, "iox2_").is_ok());
        let error = fits(longest_root + 1, "iox2_").unwrap_err();
        assert_eq!(error.key, "ipc.root_path");
        assert!(error.value.contains("rrrr"), "{error}");
        assert!(
            error
                .expected
                .ends_with("has 108 bytes: expected at most 107"),
            "{error}"
        );
        let long_prefix = format!("{}_", "p".repeat(40));
        assert!(fits(20, &long_prefix).is_ok());
        assert!(fits(40, &long_prefix).is_err());
        let text = format!(
            "root_path = \"/{}\"\nprefix = \"{long_prefix}\"\n",
            "r".repeat(39)
        );
        let parsed: IpcSettings = toml::from_str(&text).unwrap();
        assert_eq!(parsed.check().unwrap_err().key, "ipc.root_path");
    }
}

//! Logging set-up: tracing to journald when its socket exists (running under systemd), else plain
//! text on stderr; the level from RUST_LOG when set, else from the config.

use std::io::IsTerminal;
use std::path::Path;
use tracing_subscriber::EnvFilter;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::util::SubscriberInitExt;

const JOURNAL_SOCKET: &str = "/run/systemd/journal/socket";

/// Installs the global subscriber. Returns where logs go, for the first log line.
pub fn init(config_level: &str) -> &'static str {
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        // iceoryx2 is chatty at info about its own housekeeping; keep it at error unless asked.
        EnvFilter::new(format!("{config_level},iceoryx2=error"))
    });
    if Path::new(JOURNAL_SOCKET).exists()
        && std::env::var_os("JOURNAL_STREAM").is_some()
        && let Ok(journald) = tracing_journald::layer()
    {
        tracing_subscriber::registry()
            .with(filter)
            .with(journald)
            .init();
        return "journald";
    }
    tracing_subscriber::registry()
        .with(filter)
        .with(
            tracing_subscriber::fmt::layer()
                .with_writer(std::io::stderr)
                .with_ansi(std::io::stderr().is_terminal())
                .with_target(false),
        )
        .init();
    "stderr"
}

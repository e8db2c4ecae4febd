//! The server's log: to stderr, one line per event, in text (coloured only when
//! stderr is a terminal, so files and pipes get no ANSI codes) or JSON
//! (`--log-format json`). `RUST_LOG`, when set, decides what is logged (its
//! directives, e.g. `info,tower_http=warn`); otherwise `--log-level`.

use std::io::IsTerminal;

use tracing_subscriber::EnvFilter;

use super::settings::LogFormat;

/// Installs the global subscriber.
pub fn init(format: LogFormat, level: tracing::Level) {
    let filter = EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| EnvFilter::new(level.as_str().to_ascii_lowercase()));
    let logs = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    match format {
        LogFormat::Text => logs.with_ansi(std::io::stderr().is_terminal()).init(),
        LogFormat::Json => logs.json().init(),
    }
}

//! Ctrl-C for every command: one cancellation token, and the error a command ends with when
//! it was set.

/// Set by Ctrl-C (SIGINT) or SIGTERM instead of killing the process: a running optimiser stops
/// at its next iteration, and every command closes its recording properly before it exits.
pub fn interrupted() -> &'static dina::cancel::Cancel {
    static INTERRUPTED: std::sync::OnceLock<dina::cancel::Cancel> = std::sync::OnceLock::new();
    INTERRUPTED.get_or_init(dina::cancel::Cancel::new)
}

/// The error a command ends with when interrupted (the binary exits with 130): where it stopped
/// and what it kept.
#[derive(Debug, thiserror::Error)]
#[error("interrupted{}; {what}", .step.map(|s| format!(" at step {s}")).unwrap_or_default())]
pub struct Interrupted {
    pub step: Option<i64>,
    pub what: String,
}

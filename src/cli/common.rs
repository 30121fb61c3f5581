//! Small pieces every command group uses.

use super::exit::usage;
use std::io::Write;

/// The tokio runtime of a command: two workers are plenty, since CPU work runs on the compute
/// pool's own threads, never on the async workers.
pub fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    Ok(tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?)
}

/// `--threads`, or every core.
pub fn threads_or_default(threads: Option<usize>) -> anyhow::Result<usize> {
    match threads {
        Some(0) => Err(usage("--threads must be at least 1")),
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)),
    }
}

/// Writes text to standard output, returning the I/O error (a broken pipe is then success,
/// see [`super::exit`]) where `print!` would panic.
pub fn print(text: impl std::fmt::Display) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    write!(out, "{text}")?;
    out.flush()?;
    Ok(())
}

/// Writes lines to standard output (see [`print`]).
pub fn print_lines<S: std::fmt::Display>(lines: impl IntoIterator<Item = S>) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    for line in lines {
        writeln!(out, "{line}")?;
    }
    out.flush()?;
    Ok(())
}

/// Seconds split into whole days, hours, minutes and seconds (rounded to the second), for the
/// progress bar's ETA and the status table's pace; `None` for a non-finite value.
pub fn duration_parts(secs: f64) -> Option<(u64, u64, u64, u64)> {
    if !secs.is_finite() {
        return None;
    }
    let s = secs.round().max(0.0) as u64;
    Some((s / 86_400, s / 3600 % 24, s / 60 % 60, s % 60))
}

//! Small pieces every command group uses.

use super::exit::usage;
use anyhow::Context;
use std::io::Write;
use std::path::Path;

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
        Some(n) if n > lamarck::evolve::MAX_THREADS => Err(usage(format!(
            "--threads {n} is more than {}, the most a compute pool runs",
            lamarck::evolve::MAX_THREADS
        ))),
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)),
    }
}

/// Refuses an output file that `flag` named if it holds or belongs to a database
/// ([`lamarck::store::is_database_file`]): a usage error naming the flag. A command that
/// computes for long calls it before it starts, and [`write_output`] again before it writes.
pub fn check_output(flag: &str, path: &Path) -> anyhow::Result<()> {
    if lamarck::store::is_database_file(path) {
        return Err(usage(format!(
            "{flag} {}: is an SQLite database (or one's -wal, -shm, -journal or .lock file); lamarck \
             never writes output over one, so give another file name",
            path.display()
        )));
    }
    Ok(())
}

/// Writes an output file that `flag` named, unless [`check_output`] refuses it (the file is
/// then left as it was).
pub fn write_output(flag: &str, path: &Path, text: impl AsRef<[u8]>) -> anyhow::Result<()> {
    check_output(flag, path)?;
    std::fs::write(path, text).with_context(|| format!("cannot write {flag} {}", path.display()))
}

/// Refuses a file given twice to `flag` ([`lamarck::store::same_file`]): its rows would be
/// shown or counted twice.
pub fn refuse_repeated(flag: &str, paths: &[std::path::PathBuf]) -> anyhow::Result<()> {
    for (i, p) in paths.iter().enumerate() {
        if paths[..i].iter().any(|q| lamarck::store::same_file(q, p)) {
            return Err(usage(format!(
                "{flag} {} is given twice; give each file once",
                p.display()
            )));
        }
    }
    Ok(())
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

//! The one place errors become exit codes.
//!
//! Command bodies return `anyhow::Result` and use `?` freely; the exit code is decided here,
//! once, from the *types* in the error's chain (as ripgrep's and fd's mains do), never from
//! which call site remembered a wrapper:
//! - 0 when the chain holds a broken pipe: the reader went away (`lamarck export | head`), which
//!   is how a pipeline says it has seen enough, not a failure;
//! - 2 when the first library error in the chain says it is the user's input (bad flags, a
//!   scenario, body or genome, a database that cannot be used as asked), or it is a [`Usage`];
//! - 1 for everything else: I/O, a full disk, a failed actor. Retry after fixing the cause.

use lamarck::body::BodyError;
use lamarck::brain::GenomeError;
use lamarck::evolve::EvolveError;
use lamarck::learn::driver::LearnError;
use lamarck::report::ReportError;
use lamarck::scenario::ScenarioError;
use lamarck::serve::ServeError;
use lamarck::store::StoreError;
use lamarck::store::merge::MergeError;
use std::error::Error;
use std::fmt;
use std::process::ExitCode;

/// A usage error the CLI itself detects (a flag out of range, a missing file argument).
#[derive(Debug)]
pub struct Usage(pub String);

impl fmt::Display for Usage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl Error for Usage {}

/// Shorthand: `Err(usage(format!(...)))?`.
pub fn usage(message: impl Into<String>) -> anyhow::Error {
    Usage(message.into()).into()
}

/// What an error means for the process.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exit {
    /// The reader of standard output went away: success, print nothing.
    BrokenPipe,
    /// The user's input: exit code 2.
    Usage,
    /// A runtime failure: exit code 1.
    Runtime,
}

/// Classifies an error by the first error in its chain whose type knows its kind.
pub fn classify(e: &anyhow::Error) -> Exit {
    for cause in e.chain() {
        if let Some(io) = cause.downcast_ref::<std::io::Error>()
            && io.kind() == std::io::ErrorKind::BrokenPipe
        {
            return Exit::BrokenPipe;
        }
        let usage = if cause.is::<Usage>()
            || cause.is::<ScenarioError>()
            || cause.is::<BodyError>()
            || cause.is::<GenomeError>()
            || cause.is::<LearnError>()
        {
            Some(true)
        } else if let Some(s) = cause.downcast_ref::<StoreError>() {
            Some(s.is_usage())
        } else if let Some(s) = cause.downcast_ref::<EvolveError>() {
            Some(s.is_usage())
        } else if let Some(s) = cause.downcast_ref::<ReportError>() {
            Some(s.is_usage())
        } else if let Some(s) = cause.downcast_ref::<ServeError>() {
            Some(s.is_usage())
        } else {
            cause.downcast_ref::<MergeError>().map(|m| m.is_refusal())
        };
        match usage {
            Some(true) => return Exit::Usage,
            Some(false) => return Exit::Runtime,
            None => {}
        }
    }
    Exit::Runtime
}

/// Prints the error (unless the pipe is gone) and returns its exit code.
pub fn report(e: anyhow::Error) -> ExitCode {
    let kind = classify(&e);
    if kind != Exit::BrokenPipe {
        eprintln!("error: {e:#}");
    }
    match kind {
        Exit::BrokenPipe => ExitCode::SUCCESS,
        Exit::Usage => ExitCode::from(2),
        Exit::Runtime => ExitCode::from(1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[test]
    fn kinds_come_from_the_types_in_the_chain() {
        let pipe = anyhow::Error::new(std::io::Error::from(std::io::ErrorKind::BrokenPipe))
            .context("writing the CSV");
        assert_eq!(classify(&pipe), Exit::BrokenPipe);
        let other_io = anyhow::Error::new(std::io::Error::from(std::io::ErrorKind::NotFound));
        assert_eq!(classify(&other_io), Exit::Runtime);
        assert_eq!(
            classify(&usage("--threads must be at least 1")),
            Exit::Usage
        );
        let body: anyhow::Result<lamarck::body::Body> =
            lamarck::body::Body::parse("123").context("--body");
        assert_eq!(classify(&body.unwrap_err()), Exit::Usage);
        let missing = StoreError::Missing {
            path: "x.db".into(),
        };
        assert_eq!(classify(&anyhow::Error::new(missing)), Exit::Usage);
        let evolve = EvolveError::Actor("boom".into());
        assert_eq!(classify(&anyhow::Error::new(evolve)), Exit::Runtime);
        assert_eq!(classify(&anyhow::anyhow!("plain")), Exit::Runtime);
    }
}

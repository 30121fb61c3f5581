//! The one place errors become exit codes.
//!
//! Command bodies return `anyhow::Result` and use `?` freely; the exit code is decided here,
//! once, from the *types* in the error's chain (as ripgrep's and fd's mains do), never from
//! which call site remembered a wrapper. Each error type says its own class
//! ([`lamarck::exit::ExitClass`], implemented next to its definition); the first error in the
//! chain whose type is listed in [`classes!`] below decides:
//! - 0 for a broken pipe: the reader went away (`lamarck export | head`), which is how a
//!   pipeline says it has seen enough, not a failure;
//! - 2 for the user's input (bad flags, a scenario, body or genome, a database that cannot be
//!   used as asked), or a [`Usage`];
//! - 130 for a run stopped by Ctrl-C or SIGTERM ([`Interrupted`]): it is resumable;
//! - 1 for everything else: I/O, a full disk, a failed actor. Retry after fixing the cause.

use lamarck::learn::bo::BoError;
use lamarck::learn::ddpg::DdpgError;
use lamarck::learn::gp::GpError;
use lamarck::store::merge::MergeError;
use lamarck::{
    BodyError, EvolveError, Exit, ExitClass, GenomeError, LearnError, ReportError, ScenarioError,
    ServeError, StoreError,
};
use std::error::Error;
use std::fmt;
use std::path::PathBuf;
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

impl ExitClass for Usage {
    fn exit_class(&self) -> Exit {
        Exit::Usage
    }
}

/// A run stopped by Ctrl-C or SIGTERM with every finished robot stored: exit code 130, and
/// the message says how to resume.
#[derive(Debug, thiserror::Error)]
#[error("interrupted: every finished robot is stored. Resume with:\n  lamarck resume --db {}", db.display())]
pub struct Interrupted {
    /// The run's database.
    pub db: PathBuf,
}

impl ExitClass for Interrupted {
    fn exit_class(&self) -> Exit {
        Exit::Interrupted
    }
}

/// Shorthand: `Err(usage(format!(...)))?`.
pub fn usage(message: impl Into<String>) -> anyhow::Error {
    Usage(message.into()).into()
}

/// The class of one error of the chain, when its type is one of these; every type listed must
/// implement [`ExitClass`], and the test below checks that every error type of the crate is.
macro_rules! classes {
    ($($t:ident),* $(,)?) => {
        fn class_of(cause: &(dyn Error + 'static)) -> Option<Exit> {
            $(
                if let Some(e) = cause.downcast_ref::<$t>() {
                    return Some(e.exit_class());
                }
            )*
            None
        }

        #[cfg(test)]
        const CLASSIFIED: &[&str] = &[$(stringify!($t)),*];
    };
}

classes!(
    Usage,
    Interrupted,
    IoError,
    BodyError,
    BoError,
    DdpgError,
    EvolveError,
    GenomeError,
    GpError,
    LearnError,
    MergeError,
    ReportError,
    ScenarioError,
    ServeError,
    StoreError,
);

type IoError = std::io::Error;

/// Classifies an error by the first error in its chain whose type knows its class.
pub fn classify(e: &anyhow::Error) -> Exit {
    e.chain().find_map(class_of).unwrap_or(Exit::Runtime)
}

/// The error and its causes, outermost first, joined by ": ", leaving out a cause whose text
/// the message already ends with.
///
/// Why not anyhow's `{:#}`: the library's errors name their cause in their own text (so that
/// one `to_string()` is a whole message, as `serve` and the Python package show it) *and* give
/// it as `source()`, so the chain printed it twice: "cannot read scenario file s.toml: No such
/// file or directory (os error 2): No such file or directory (os error 2)".
pub fn message(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if text.is_empty() {
            text = part;
        } else if !text.ends_with(&part) {
            text.push_str(": ");
            text.push_str(&part);
        }
    }
    text
}

/// Prints the error (unless the pipe is gone) and returns its exit code.
pub fn report(e: anyhow::Error) -> ExitCode {
    let class = classify(&e);
    match class {
        Exit::BrokenPipe => {}
        // Not a failure: the message says how to go on.
        Exit::Interrupted => eprintln!("{}", message(&e)),
        Exit::Usage | Exit::Runtime => eprintln!("error: {}", message(&e)),
    }
    ExitCode::from(class.code())
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;
    use std::collections::BTreeSet;
    use std::path::Path;

    fn code(e: impl Into<anyhow::Error>) -> u8 {
        classify(&e.into()).code()
    }

    #[test]
    fn every_error_type_has_its_code() {
        let io = std::io::Error::from;
        assert_eq!(code(io(std::io::ErrorKind::BrokenPipe)), 0);
        assert_eq!(code(io(std::io::ErrorKind::NotFound)), 1);
        assert_eq!(code(Usage("--threads must be at least 1".into())), 2);
        assert_eq!(code(Interrupted { db: "x.db".into() }), 130);
        assert_eq!(
            code(BodyError::RowCount {
                text: "1".into(),
                rows: 1,
            }),
            2
        );
        let field = "beta";
        assert_eq!(code(BoError::ZeroDimension), 2);
        let ddpg = DdpgError::Config {
            field,
            message: "must be positive".into(),
        };
        assert_eq!(code(ddpg.clone()), 2);
        assert_eq!(code(EvolveError::Actor("boom".into())), 1);
        assert_eq!(code(EvolveError::Mismatch("another scenario".into())), 2);
        let missing = || StoreError::Missing {
            path: "x.db".into(),
        };
        assert_eq!(code(EvolveError::Store(missing())), 2);
        assert_eq!(
            code(GenomeError::Length {
                found: 1,
                expected: 31,
                inputs: 1,
            }),
            2
        );
        assert_eq!(code(GpError::Empty), 1);
        assert_eq!(code(LearnError::Ddpg(ddpg)), 2);
        assert_eq!(code(MergeError::Refused("no input".into())), 2);
        // A failed merge write is classed as its cause, as `run` classes it.
        let write = |cause| MergeError::Write {
            out: "out.db".into(),
            existed: true,
            cause,
        };
        let full = StoreError::DiskFull {
            path: "out.db".into(),
            what: "copying runs".into(),
        };
        assert_eq!(code(write(full)), 1);
        let locked = StoreError::Locked {
            path: "out.db".into(),
            lock: "out.db.lock".into(),
            holder: "pid 1 on host h".into(),
        };
        assert_eq!(code(write(locked)), 2);
        // Counts that differ after copying are a failure of the merge, not of its input.
        let counts = StoreError::BadValue {
            path: "out.db".into(),
            what: "run 4: 10 trials, but 9 have the derived ids".into(),
        };
        assert_eq!(code(write(counts)), 1);
        assert_eq!(code(ReportError::Usage("--last 0".into())), 2);
        assert_eq!(code(ReportError::Store(missing())), 2);
        assert_eq!(
            code(ScenarioError::Parse {
                path: "s.toml".into(),
                message: "not TOML".into(),
            }),
            2
        );
        assert_eq!(code(ServeError::NoDatabase), 2);
        assert_eq!(code(ServeError::Serve(io(std::io::ErrorKind::Other))), 1);
        assert_eq!(code(missing()), 2);
    }

    #[test]
    fn the_first_classified_error_of_the_chain_decides() {
        let pipe = anyhow::Error::new(std::io::Error::from(std::io::ErrorKind::BrokenPipe))
            .context("writing the CSV");
        assert_eq!(classify(&pipe), Exit::BrokenPipe);
        let body: anyhow::Result<lamarck::body::Body> =
            lamarck::body::Body::parse("123").context("--body");
        assert_eq!(classify(&body.unwrap_err()), Exit::Usage);
        assert_eq!(classify(&anyhow::anyhow!("plain")), Exit::Runtime);
    }

    #[test]
    fn a_cause_is_printed_once_even_when_its_error_names_it_too() {
        let missing = std::path::Path::new("/nonexistent/s.toml");
        let read = lamarck::scenario::Scenario::load(missing).unwrap_err();
        let io = std::fs::read_to_string(missing).unwrap_err().to_string();
        let text = message(&anyhow::Error::new(read));
        assert_eq!(text.matches(&io).count(), 1, "{text}");
        assert!(text.contains("/nonexistent/s.toml"), "{text}");
        // Context that adds something is kept, outermost first.
        let chained = anyhow::anyhow!("inner").context("middle").context("outer");
        assert_eq!(message(&chained), "outer: middle: inner");
        // Only a repeated ending is left out, not a cause that happens to occur earlier.
        let early = anyhow::anyhow!("disk").context("disk full at row 3");
        assert_eq!(message(&early), "disk full at row 3: disk");
    }

    /// Every type the crate defines as an error (derives `thiserror::Error` or implements
    /// `std::error::Error`) implements [`ExitClass`] in its own file and is listed in
    /// [`classes!`], so a new error type cannot silently exit 1.
    #[test]
    fn every_error_type_of_the_crate_is_classified() {
        fn files(dir: &Path, out: &mut Vec<PathBuf>) {
            for entry in std::fs::read_dir(dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    files(&path, out);
                } else if path.extension().is_some_and(|e| e == "rs") {
                    out.push(path);
                }
            }
        }
        let mut sources = Vec::new();
        files(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("src"),
            &mut sources,
        );
        let name_after = |text: &str, keyword: &str| -> Option<String> {
            let rest = text.split_once(keyword)?.1.trim_start();
            let end = rest.find(|c: char| !c.is_alphanumeric() && c != '_')?;
            Some(rest[..end].to_string())
        };
        let mut found = BTreeSet::new();
        for path in &sources {
            let text = std::fs::read_to_string(path).unwrap();
            let lines: Vec<&str> = text.lines().collect();
            let mut defined = Vec::new();
            for (i, line) in lines.iter().enumerate() {
                let derives_error = line.trim_start().starts_with("#[derive(")
                    && line.contains("Error")
                    && (line.contains("Error)") || line.contains("Error,"));
                if derives_error {
                    let def = lines[i + 1..]
                        .iter()
                        .find(|l| !l.trim_start().starts_with("#["))
                        .unwrap();
                    let name = name_after(def, "enum ").or_else(|| name_after(def, "struct "));
                    defined.extend(name);
                }
                if let Some(name) = line
                    .strip_prefix("impl Error for ")
                    .or_else(|| line.strip_prefix("impl std::error::Error for "))
                    .and_then(|rest| name_after(rest, ""))
                {
                    defined.push(name);
                }
            }
            for name in defined {
                assert!(
                    text.contains(&format!("impl ExitClass for {name} ")),
                    "{name} ({}) does not implement ExitClass next to its definition",
                    path.display()
                );
                found.insert(name);
            }
        }
        assert!(found.len() >= 14, "the scan found only {found:?}");
        let listed: BTreeSet<String> = CLASSIFIED.iter().map(|s| s.to_string()).collect();
        let unlisted: Vec<_> = found.difference(&listed).collect();
        assert!(unlisted.is_empty(), "not in classes!: {unlisted:?}");
    }
}

//! What an error means for the process that meets it: each error type says its own class here,
//! next to its definition, so the command line's exit code follows from the error's type and a
//! new error type cannot exit with a code nobody chose (the CLI's classifier lists every type
//! and a test checks that the list holds every error type the library defines).

/// The class of an error, and so the process's exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exit {
    /// The reader of standard output went away (`lamarck export | head`): that is how a
    /// pipeline says it has seen enough, so the process succeeds (0) and prints nothing.
    BrokenPipe,
    /// The user's input (bad flags, a scenario, body or genome, a database that cannot be used
    /// as asked): exit code 2. Fix the input, not the machine.
    Usage,
    /// A runtime failure (I/O, a full disk, a failed actor): exit code 1. Retry after fixing
    /// the cause; a run resumes.
    Runtime,
    /// Stopped by Ctrl-C or SIGTERM with everything finished stored: exit code 130 (128 +
    /// SIGINT, the shell's convention), and the run is resumable.
    Interrupted,
}

impl Exit {
    /// The process exit code of this class.
    pub fn code(self) -> u8 {
        match self {
            Exit::BrokenPipe => 0,
            Exit::Runtime => 1,
            Exit::Usage => 2,
            Exit::Interrupted => 130,
        }
    }
}

/// An error that knows its [`Exit`] class. Implemented next to each error type's definition.
pub trait ExitClass: std::error::Error {
    /// What this error means for the process.
    fn exit_class(&self) -> Exit;

    /// Whether the error is the user's input (exit code 2) rather than a runtime failure.
    fn is_usage(&self) -> bool {
        self.exit_class() == Exit::Usage
    }
}

/// A broken pipe is the reader going away; any other I/O error is a runtime failure.
impl ExitClass for std::io::Error {
    fn exit_class(&self) -> Exit {
        if self.kind() == std::io::ErrorKind::BrokenPipe {
            Exit::BrokenPipe
        } else {
            Exit::Runtime
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_follow_the_shell_conventions() {
        let codes = [
            Exit::BrokenPipe,
            Exit::Runtime,
            Exit::Usage,
            Exit::Interrupted,
        ]
        .map(Exit::code);
        assert_eq!(codes, [0, 1, 2, 130]);
        let pipe = std::io::Error::from(std::io::ErrorKind::BrokenPipe);
        assert_eq!(pipe.exit_class(), Exit::BrokenPipe);
        let missing = std::io::Error::from(std::io::ErrorKind::NotFound);
        assert_eq!(missing.exit_class(), Exit::Runtime);
    }
}

//! The `lamarck` command line (see [`cli`] for the commands).
//!
//! Exit codes ([`cli::exit`]): 0 success (also when the reader of standard output went away);
//! 1 runtime failure (I/O, database, simulation); 2 usage or configuration error (bad flags,
//! scenario, body, genome, a database of another scenario); 130 interrupted by Ctrl-C or
//! SIGTERM (the run is resumable).

mod cli;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    cli::Cli::parse().run().unwrap_or_else(cli::exit::report)
}

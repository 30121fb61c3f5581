//! `lamarck serve`: the read-only web view of lineage databases (`lamarck::serve`).

use super::common::runtime;
use lamarck::shutdown::Shutdown;
use std::path::PathBuf;
use std::process::ExitCode;

/// `lamarck serve`'s arguments.
#[derive(clap::Args)]
pub struct ServeArgs {
    /// SQLite database files (repeat --db, or give several after it).
    #[arg(long, required = true, num_args = 1..)]
    db: Vec<PathBuf>,
    /// HOST:PORT to listen on; another address than loopback makes the data readable by
    /// anyone who can reach it.
    #[arg(long, default_value = lamarck::serve::DEFAULT_BIND)]
    bind: String,
}

pub fn serve(a: ServeArgs) -> anyhow::Result<ExitCode> {
    let cfg = lamarck::serve::ServeConfig {
        dbs: a.db,
        bind: a.bind,
    };
    runtime()?.block_on(async {
        let shutdown = Shutdown::new();
        let _signals = shutdown.on_signals(|| {})?;
        lamarck::serve::serve(cfg, shutdown, |line| eprintln!("{line}")).await?;
        anyhow::Ok(())
    })?;
    Ok(ExitCode::SUCCESS)
}

//! What the study reports (SPEC §7), made from lamarck's own databases, and a way to watch a
//! stored robot move.
//!
//! - [`study`]: `lamarck report`: per environment, the mean population fitness over
//!   generations of every condition (median and interquartile band across repetitions,
//!   smoothed), the same for the before-learning fitness of the Lamarckian conditions, and a
//!   CSV of every plotted number.
//! - [`compare`]: `lamarck compare`: every pair of conditions of an environment at the final
//!   generations, with an exact Mann-Whitney U test and the effect size.
//! - [`fixed`]: `lamarck fixed-robots`: evolved bodies × random genomes evaluated with the
//!   goal at +x and at −x, with and without the direction sensor.
//! - [`audit`]: `lamarck audit`: re-simulates the best trial of the robots `compare`
//!   averages, finds those whose simulation diverged, and compares again without them.
//! - [`replay`]: `lamarck replay`: re-simulates one stored trial (exactly: it must reproduce
//!   the stored fitness) and renders it with [`render`] as a GIF, PNG frames or an animated
//!   SVG.
//!
//! ```text
//! lamarck report --db task-0.db task-1.db ... --out figures/
//! lamarck fixed-robots --db run.db --bodies 10 --genomes 10 --out fixed/
//! lamarck replay --db run.db --robot 268468225 --best --out robot.gif   # or robot.svg
//! lamarck replay --db run.db --robot 268468225 --trial 3 --frames frames/
//! ```
//!
//! Everything is drawn headless with `plotters` (SVG and bitmap backends) and a font compiled
//! into the binary ([`FONT`], DejaVu Sans), so nothing needs a display, a GPU or system font
//! libraries. The statistics are in [`stats`], the chart drawing in [`chart`].

pub mod audit;
pub(crate) mod chart;
pub mod compare;
pub(crate) mod fixed;
pub mod recompute;
pub mod render;
pub mod replay;
pub(crate) mod stats;
pub(crate) mod study;

use crate::exit::{Exit, ExitClass};
use crate::store::StoreError;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use thiserror::Error;

pub use audit::{AuditConfig, AuditReport, audit};
pub use fixed::{FixedConfig, FixedSummary, fixed_robots};
pub use replay::{ReplayConfig, ReplayOutput, ReplaySummary, TrialChoice, replay};
pub use stats::{Smoothing, percentile};
pub use study::{CSV_HEADER, ReportConfig, ReportSummary, SeriesKind, report};

/// DejaVu Sans (Bitstream Vera licence, see `assets/fonts/DejaVuSans-LICENSE.txt`), compiled
/// in so text renders the same on every machine without fontconfig or freetype.
pub static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The font family name the charts and frames ask plotters for.
pub const FONT_FAMILY: &str = "sans-serif";

/// Registers [`FONT`] with plotters' `ab_glyph` text renderer (once per process).
pub fn register_font() -> Result<(), ReportError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, plotters::style::FontStyle::Normal, FONT)
            .is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(ReportError::Draw {
            path: PathBuf::new(),
            message: "the embedded DejaVu Sans font could not be parsed".into(),
        })
    }
}

/// Why a report, analysis or replay failed.
#[derive(Debug, Error)]
pub enum ReportError {
    /// A database could not be opened (missing, not a lamarck store, another schema).
    #[error(transparent)]
    Open(StoreError),
    /// A database read failed.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// Bad input: an option value, or a database that holds nothing to report.
    #[error("{0}")]
    Usage(String),
    /// The stored data cannot be used as asked (a malformed row, a run of an unknown scenario).
    #[error("{0}")]
    Data(String),
    /// A re-simulation did not reproduce the stored fitness bit for bit.
    #[error(
        "{what}: the re-simulation gave fitness {replayed:?}, but {stored:?} is stored; \
         the database was written by another build or on another CPU (see docs on determinism)"
    )]
    Mismatch {
        /// What was replayed.
        what: String,
        /// The stored fitness.
        stored: f64,
        /// The re-simulated fitness.
        replayed: f64,
    },
    /// The trial was simulated by another world version, so re-simulating it here cannot
    /// reproduce it (this is not a mismatch of this world).
    #[error(
        "{what} was simulated by world version {stored}; this build simulates world version \
         {current}, whose trajectories differ, so it cannot be reproduced here: replay it with \
         the build that made it"
    )]
    OtherWorld {
        /// What was asked for.
        what: String,
        /// The database's world version.
        stored: u32,
        /// This build's.
        current: u32,
    },
    /// A file or folder could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Drawing or encoding an image failed.
    #[error("drawing {path}: {message}")]
    Draw {
        /// The image file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

impl ExitClass for ReportError {
    fn exit_class(&self) -> Exit {
        match self {
            ReportError::Open(e) | ReportError::Store(e) => e.exit_class(),
            ReportError::Usage(_) | ReportError::OtherWorld { .. } => Exit::Usage,
            _ => Exit::Runtime,
        }
    }
}

impl ReportError {
    pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
        move |source| ReportError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// Refuses an output folder that is an existing file: the user's slip, not an I/O failure,
/// so a usage error that says so, with the file untouched. Commands call it before their
/// work (a fixed-robot analysis simulates for minutes first), and [`ensure_dir`] again.
pub(crate) fn check_out_dir(dir: &Path) -> Result<(), ReportError> {
    if dir.exists() && !dir.is_dir() {
        return Err(ReportError::Usage(format!(
            "the output folder {} is a file; give a folder (it is created if missing)",
            dir.display()
        )));
    }
    Ok(())
}

/// Creates the output folder (and its parents) if missing (see [`check_out_dir`]).
pub(crate) fn ensure_dir(dir: &Path) -> Result<(), ReportError> {
    check_out_dir(dir)?;
    std::fs::create_dir_all(dir).map_err(ReportError::io(dir))
}

/// Opens every database read-only, in order.
pub(crate) async fn open_all(dbs: &[PathBuf]) -> Result<Vec<crate::store::Store>, ReportError> {
    let mut out = Vec::with_capacity(dbs.len());
    for db in dbs {
        out.push(
            crate::store::Store::open_read_only(db)
                .await
                .map_err(ReportError::Open)?,
        );
    }
    Ok(out)
}

/// Formats a float for CSV: Rust's shortest round-trip form, so nothing is lost.
pub(crate) fn csv_num(x: f64) -> String {
    format!("{x}")
}

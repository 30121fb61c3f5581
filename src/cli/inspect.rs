//! The commands that read scenarios and databases without running anything: `check`, `tasks`,
//! `status`, `lineage`, `export`, and `merge` (which writes only its output database).

use super::common::{print, print_lines, refuse_repeated, runtime, write_output};
use super::tables;
use clap::ValueEnum;
use lamarck::scenario::Scenario;
use lamarck::store::Store;
use std::path::PathBuf;
use std::process::ExitCode;

/// `lamarck check`'s arguments.
#[derive(clap::Args)]
pub struct CheckArgs {
    /// Scenario files.
    #[arg(required = true)]
    scenarios: Vec<PathBuf>,
}

/// `lamarck tasks`'s arguments.
#[derive(clap::Args)]
pub struct TasksArgs {
    /// Scenario files.
    #[arg(required = true)]
    scenarios: Vec<PathBuf>,
}

/// `lamarck status`'s arguments.
#[derive(clap::Args)]
pub struct StatusArgs {
    /// SQLite database files: one, or several (the task databases of a job array, before
    /// `merge`), each shown under its path.
    #[arg(long, required = true, num_args = 1..)]
    db: Vec<PathBuf>,
    /// Also scan the whole file for damage (PRAGMA quick_check; slow on big files), e.g.
    /// before copying a database off a node or archiving it.
    #[arg(long)]
    check: bool,
    /// Print JSON (one object per run, full precision) instead of the table; with several
    /// databases, an array of one such object per database.
    #[arg(long)]
    json: bool,
}

/// `lamarck lineage`'s arguments.
#[derive(clap::Args)]
pub struct LineageArgs {
    /// SQLite database file.
    #[arg(long)]
    db: PathBuf,
    /// Robot id (robots.id).
    #[arg(long)]
    robot: i64,
}

#[derive(Clone, Copy, ValueEnum)]
enum FormatArg {
    Csv,
}

/// `lamarck export`'s arguments.
#[derive(clap::Args)]
pub struct ExportArgs {
    /// SQLite database file.
    #[arg(long)]
    db: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value = "csv")]
    format: FormatArg,
    /// Output file (default: standard output).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// `lamarck merge`'s arguments.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// Output database; created if missing, else the new runs are added in one transaction.
    out: PathBuf,
    /// Input databases (only read).
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
}

pub fn check(a: CheckArgs) -> anyhow::Result<ExitCode> {
    for path in a.scenarios {
        let s = Scenario::load(&path)?;
        print_lines([format!(
            "{}: ok ({} conditions × {} repetitions = {} runs, {} generations of {} robots)",
            path.display(),
            s.conditions.len(),
            s.repetitions,
            s.tasks().len(),
            s.evolution.generations,
            s.evolution.population
        )])?;
        let diffs = s.differences_from_paper();
        if !diffs.is_empty() {
            let profile = match s.profile {
                Some(p) => format!(
                    " (profile {})",
                    toml::Value::try_from(p)
                        .map(|v| v.to_string())
                        .unwrap_or_default()
                ),
                None => String::new(),
            };
            let mut lines = vec![format!("  differs from the paper's text{profile}:")];
            lines.extend(diffs.into_iter().map(|d| format!("    {d}")));
            print_lines(lines)?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

pub fn tasks(a: TasksArgs) -> anyhow::Result<ExitCode> {
    let mut total = 0;
    let mut lines = Vec::new();
    for path in &a.scenarios {
        let s = Scenario::load(path)?;
        let tasks = s.tasks();
        lines.push(format!("# {} ({})", path.display(), s.name));
        for t in &tasks {
            lines.push(format!(
                "{:>4}  {:<36} repetition {:>3}  seed {}",
                t.index,
                t.condition.name(),
                t.repetition,
                t.seed
            ));
        }
        lines.push(format!(
            "# array size {}: sbatch --array=0-{} (one task per run)",
            tasks.len(),
            tasks.len() - 1
        ));
        total += tasks.len();
    }
    if a.scenarios.len() > 1 {
        lines.push(format!("# {total} tasks in all"));
    }
    print_lines(lines)?;
    Ok(ExitCode::SUCCESS)
}

pub fn status(a: StatusArgs) -> anyhow::Result<ExitCode> {
    refuse_repeated("--db", &a.db)?;
    let several = a.db.len() > 1;
    runtime()?.block_on(async {
        let mut json = Vec::new();
        for path in &a.db {
            let store = Store::open_read_only(path).await?;
            if a.json {
                json.push(tables::status_json(&store).await?);
            } else {
                let (table, advice) = tables::status_table(&store).await?;
                if several {
                    print_lines([format!("# {}", path.display())])?;
                }
                print_lines(table)?;
                for line in advice {
                    eprintln!("note: {line}");
                }
            }
            if a.check {
                store.quick_check().await?;
                let ok = format!(
                    "integrity: ok (PRAGMA quick_check scanned the whole file{})",
                    if several {
                        format!(" {}", path.display())
                    } else {
                        String::new()
                    }
                );
                if a.json {
                    // Standard output holds the JSON alone.
                    eprintln!("{ok}");
                } else {
                    print_lines([ok])?;
                }
            }
        }
        if a.json {
            let value = match json.len() {
                1 => json.remove(0),
                _ => serde_json::Value::Array(json),
            };
            print(format!("{value:#}\n"))?;
        }
        Ok(ExitCode::SUCCESS)
    })
}

pub fn lineage(a: LineageArgs) -> anyhow::Result<ExitCode> {
    runtime()?.block_on(async {
        let store = Store::open_read_only(&a.db).await?;
        print_lines(tables::lineage_lines(&store, a.robot).await?)?;
        Ok(ExitCode::SUCCESS)
    })
}

pub fn export(a: ExportArgs) -> anyhow::Result<ExitCode> {
    let FormatArg::Csv = a.format;
    runtime()?.block_on(async {
        let store = Store::open_read_only(&a.db).await?;
        let csv = tables::export_csv(&store).await?;
        match a.out {
            Some(path) => write_output("--out", &path, csv)?,
            None => print(csv)?,
        }
        Ok(ExitCode::SUCCESS)
    })
}

pub fn merge(a: MergeArgs) -> anyhow::Result<ExitCode> {
    let report = runtime()?.block_on(lamarck::store::merge::merge(&a.out, &a.inputs))?;
    print(report)?;
    Ok(ExitCode::SUCCESS)
}

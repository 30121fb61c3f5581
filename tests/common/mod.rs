//! Helpers shared by the integration tests that drive the `lamarck` binary.
#![allow(dead_code)] // each test crate uses its own subset

use lamarck::store::Store;
use std::path::Path;
use std::process::{Command, Output};

/// The smallest scenario that exercises every code path (4 tasks, about 2 s).
pub const TINY: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/tiny.toml");

/// The binary under test.
pub fn lamarck() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lamarck"))
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Standard output and standard error together.
pub fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Runs lamarck to completion.
pub fn run(args: &[&str]) -> Output {
    lamarck().args(args).output().expect("lamarck runs")
}

/// Runs lamarck, which must succeed; returns its output.
pub fn run_ok(args: &[&str]) -> String {
    let out = run(args);
    assert!(
        out.status.success(),
        "lamarck {args:?} failed: {}",
        text(&out)
    );
    text(&out)
}

/// Runs lamarck, which must succeed; returns its standard output alone (for checks that a
/// line is printed as the result, not as a diagnostic).
pub fn stdout_ok(args: &[&str]) -> String {
    let out = run(args);
    assert!(
        out.status.success(),
        "lamarck {args:?} failed: {}",
        text(&out)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Runs `args`, expects exit `code` and every needle in the output; returns the output.
pub fn expect(args: &[&str], code: i32, needles: &[&str]) -> String {
    let out = run(args);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(code), "lamarck {args:?}: {t}");
    for n in needles {
        assert!(t.contains(n), "lamarck {args:?}: expected '{n}' in:\n{t}");
    }
    t
}

/// A runtime for the store's async API.
pub fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap()
}

/// The canonical dump of a database (every row, ids included, timestamps aside).
pub fn dump(db: &Path) -> String {
    rt().block_on(async {
        let store = Store::open_read_only(db).await.unwrap();
        let d = store.dump().await.unwrap();
        store.close().await;
        d
    })
}

/// A one-connection read-only pool on a database, for queries the store's API does not offer.
pub async fn read_only_pool(db: &Path) -> sqlx::SqlitePool {
    sqlx::sqlite::SqlitePoolOptions::new()
        .max_connections(1)
        .connect_with(
            sqlx::sqlite::SqliteConnectOptions::new()
                .filename(db)
                .read_only(true),
        )
        .await
        .unwrap()
}

/// One integer from a read-only query (a count, a pragma).
pub fn one(db: &Path, q: &str) -> i64 {
    rt().block_on(async {
        let pool = read_only_pool(db).await;
        let v: i64 = sqlx::query_scalar(sqlx::AssertSqlSafe(q.to_string()))
            .fetch_one(&pool)
            .await
            .unwrap_or_else(|e| panic!("{q}: {e}"));
        pool.close().await;
        v
    })
}

/// Sends `sig` (`-TERM`, `-STOP`, ...) to process `pid` with `kill`; whether it was delivered
/// (false when the process has already exited).
pub fn signal(pid: u32, sig: &str) -> bool {
    Command::new("kill")
        .args([sig, &pid.to_string()])
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Whether the tests run as root (who ignores directory permissions).
pub fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .map(|s| {
            s.lines()
                .any(|l| l.starts_with("Uid:") && l.split_whitespace().nth(2) == Some("0"))
        })
        .unwrap_or(false)
}

/// Whether this is CI (`CI=true`, which `.ci/run` sets and CI services set themselves).
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

/// A check that needs a privileged setup (root, `mount`) which is not available here. In CI
/// that is a failure: a check that cannot run must not pass silently. Elsewhere the test
/// returns early and says so on the terminal: the line goes to the process's standard error
/// directly, past the test harness's output capture, so `cargo test` shows it.
pub fn cannot_set_up(test: &str, why: &str) {
    assert!(
        !in_ci(),
        "{test}: cannot set up the check in CI (CI=true): {why}"
    );
    use std::io::Write;
    let _ = writeln!(
        std::io::stderr(),
        "SKIPPED {test}: {why} (in CI, CI=true, this fails)"
    );
}

/// A directory or file seen through a read-only bind mount, so that even root cannot write to
/// it (EROFS, as on a write-protected volume); unmounted on drop. Needs root.
pub struct ReadOnlyMount {
    /// The read-only view.
    pub path: std::path::PathBuf,
}

impl ReadOnlyMount {
    /// Bind-mounts `source` (a directory or a file) read-only at `target`, which is created.
    pub fn new(source: &Path, target: &Path) -> Result<ReadOnlyMount, String> {
        if !is_root() {
            return Err("a read-only bind mount needs root".into());
        }
        let made = if source.is_dir() {
            std::fs::create_dir_all(target)
        } else {
            std::fs::File::create(target).map(drop)
        };
        made.map_err(|e| format!("{}: {e}", target.display()))?;
        let mount = |args: &[&str]| -> Result<(), String> {
            let out = Command::new("mount")
                .args(args)
                .output()
                .map_err(|e| format!("cannot run mount: {e}"))?;
            if out.status.success() {
                Ok(())
            } else {
                Err(format!(
                    "mount {}: {}",
                    args.join(" "),
                    String::from_utf8_lossy(&out.stderr).trim()
                ))
            }
        };
        mount(&["--bind", s(source), s(target)])?;
        let view = ReadOnlyMount {
            path: target.to_path_buf(),
        };
        // Older util-linux ignores `-o ro` on the first bind; the remount always applies it.
        mount(&["-o", "remount,bind,ro", s(target)])?;
        let writable = if source.is_dir() {
            std::fs::write(target.join(".probe"), b"x").is_ok()
        } else {
            std::fs::OpenOptions::new()
                .append(true)
                .open(target)
                .is_ok()
        };
        if writable {
            return Err(format!("{} is still writable", target.display()));
        }
        Ok(view)
    }
}

impl Drop for ReadOnlyMount {
    fn drop(&mut self) {
        // Lazily: a connection a failed test left open must not keep the mount (and the
        // temporary directory under it) alive.
        let _ = Command::new("umount").arg("-l").arg(&self.path).status();
    }
}

/// tiny cut down to 2 generations of 2 robots (4 runs of a fraction of a second), written into
/// `dir`.
pub fn micro(dir: &Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(TINY)
        .unwrap()
        .replace("population = 4", "population = 2")
        .replace("generations = 3", "generations = 2")
        .replace("steps = 40", "steps = 20");
    let p = dir.join("micro.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// tiny.toml with `generations` generations, written into `dir`: a run long enough to be
/// interrupted or overlapped.
pub fn longer_tiny(dir: &Path, generations: usize) -> std::path::PathBuf {
    let text = std::fs::read_to_string(TINY)
        .unwrap()
        .replace("generations = 3", &format!("generations = {generations}"));
    let p = dir.join("longer.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// A body on which random genomes sometimes make the simulation diverge: the body of the first
/// blow-up found (issue 12's experiment 2, world version 2: robot 1610858500). In world version
/// 4 about one random genome in 70 diverges on it (tests/fixtures/blowup-genome.hex is one).
pub const BLOWUP_BODY: &str = "33234/42334/43441/44144/44444";

/// A genome (321 values: no sensor) that diverges on [`BLOWUP_BODY`] in world version 4 under
/// `EpisodeSpec::default()` (flat ground, goal +x): found by drawing genomes uniformly from the
/// genome box; little-endian f64s in hex. Its episode passes [`lamarck::world::DIVERGED_SPEED`]
/// after 263 steps. (World 2's blow-up, robot 1610858500's trial 2, no longer diverges.)
pub fn blowup_genome() -> Vec<f64> {
    let hex = include_str!("../fixtures/blowup-genome.hex").trim();
    (0..hex.len() / 16)
        .map(|i| {
            let bytes: Vec<u8> = (0..8)
                .map(|b| u8::from_str_radix(&hex[i * 16 + 2 * b..i * 16 + 2 * b + 2], 16).unwrap())
                .collect();
            f64::from_le_bytes(bytes.try_into().unwrap())
        })
        .collect()
}

/// Runs SQL statements on a database, foreign keys on as the store has them (to make altered
/// copies for tests of damage and refusals).
pub fn sql(db: &Path, statements: &[&str]) {
    run_sql(db, statements, true)
}

/// [`sql`] with foreign keys off: for rows the store's constraints would not let a test
/// remove or move (a robot deleted under its trials, trials moved off their derived ids).
pub fn sql_without_foreign_keys(db: &Path, statements: &[&str]) {
    run_sql(db, statements, false)
}

fn run_sql(db: &Path, statements: &[&str], foreign_keys: bool) {
    use sqlx::sqlite::{SqliteConnectOptions, SqlitePoolOptions};
    rt().block_on(async {
        let pool = SqlitePoolOptions::new()
            .max_connections(1)
            .connect_with(
                SqliteConnectOptions::new()
                    .filename(db)
                    .foreign_keys(foreign_keys),
            )
            .await
            .unwrap();
        for q in statements {
            sqlx::query(sqlx::AssertSqlSafe(q.to_string()))
                .execute(&pool)
                .await
                .unwrap_or_else(|e| panic!("{q}: {e}"));
        }
        pool.close().await;
    })
}

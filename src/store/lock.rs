//! One writer per database: an exclusive OS advisory lock on a file beside it.
//!
//! Why a lock file (`DB.lock`) and not the database itself: SQLite takes POSIX (`fcntl`)
//! locks on the database and its `-shm` file, and on NFS Linux emulates `flock` with the same
//! `fcntl` locks, so a `flock` on the database would collide with SQLite's own. Why `flock`:
//! the kernel drops it when the holding process dies, SIGKILL included, so a crash leaves
//! nothing stale to clean up, and `resume` can start at once. The file itself is left in
//! place (it only holds the last writer's pid and host, for the message a refused writer
//! prints): removing it on exit would race with a writer that has just opened it.
//! Readers never take the lock; SQLite's WAL keeps them consistent beside the writer. They
//! may *probe* it ([`writer_present`]): the lock is the one sign that a run the file calls
//! `running` is being run, since a writer killed with SIGKILL cannot mark its runs, while the
//! kernel drops its lock.

use super::StoreError;
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The held lock; dropping it (or the process ending) releases it.
#[derive(Debug)]
pub(crate) struct WriterLock {
    file: File,
}

impl Drop for WriterLock {
    /// Unlocks explicitly rather than by closing the file: a `flock` belongs to the open file
    /// description, which a child process forked meanwhile (any `Command` of this process, in
    /// the moment between its fork and its exec) shares, so closing only this descriptor could
    /// leave the database locked for a moment after `close`, and a reopen in that moment
    /// would be refused. `LOCK_UN` releases it for every sharer at once.
    fn drop(&mut self) {
        let _ = self.file.unlock();
    }
}

/// The lock file's path for a database: the database path with `.lock` appended.
pub fn lock_path(db: &Path) -> PathBuf {
    super::beside(db, ".lock")
}

impl WriterLock {
    /// Takes the lock for `db`, never waiting for a writer: another process writing it gives
    /// [`StoreError::Locked`] at once, naming it by the pid and host it wrote into the lock
    /// file. (It blocks the calling thread only while readers' probes are in the way.)
    ///
    /// A refusal while only shared locks are held is retried: a reader's [`writer_present`]
    /// probe holds one for the moment of one system call, and a writer starting in that
    /// moment must not be refused for it. Whether the holder is a writer or only probers is
    /// asked of the lock itself (a shared lock is granted beside probers, never beside a
    /// writer), not of a clock, so a prober the machine pauses mid-probe on a loaded node
    /// cannot make a writer fail; [`PROBE_GRACE`] only bounds the wait for a shared holder
    /// that is not a probe. A writer holding the lock is reported at once.
    pub(crate) fn acquire(db: &Path) -> Result<WriterLock, StoreError> {
        let lock = lock_path(db);
        let failed = |cause: std::io::Error| StoreError::LockFailed {
            path: db.to_path_buf(),
            lock: lock.clone(),
            cause,
        };
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock)
            // A file that cannot be created beside the database (a read-only directory or
            // filesystem, `/proc`) means the database could not be written there either.
            .map_err(|e| match e.kind() {
                std::io::ErrorKind::StorageFull => StoreError::DiskFull {
                    path: db.to_path_buf(),
                    what: format!("creating the writer lock file {}", lock.display()),
                },
                _ => StoreError::ReadOnly {
                    path: db.to_path_buf(),
                    detail: format!("creating the writer lock file {}: {e}", lock.display()),
                },
            })?;
        let started = Instant::now();
        let taken = loop {
            match file.try_lock() {
                Err(TryLockError::WouldBlock) if probe_shared(&file).is_ok() => {
                    if started.elapsed() >= PROBE_GRACE {
                        // No writer, but a shared lock held far longer than any probe.
                        break Err(TryLockError::Error(std::io::Error::other(format!(
                            "only shared locks are held on it, one for over {} s, which no \
                             lamarck reader does (its probe lasts one system call); `fuser {}` \
                             names the process",
                            PROBE_GRACE.as_secs(),
                            lock.display()
                        ))));
                    }
                    std::thread::sleep(Duration::from_millis(1));
                }
                other => break other,
            }
        };
        match taken {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = file.read_to_string(&mut text);
                return Err(StoreError::Locked {
                    path: db.to_path_buf(),
                    lock,
                    holder: holder(&text),
                });
            }
            Err(TryLockError::Error(e)) => return Err(failed(e)),
        }
        // Best effort: the lock is held either way, and a full disk is better reported by
        // SQLite's first write (as `DiskFull`) than as a lock failure.
        let who = format!("pid {} host {}\n", std::process::id(), hostname());
        let _ = file
            .set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| file.write_all(who.as_bytes()))
            .and_then(|()| file.flush());
        Ok(WriterLock { file })
    }
}

/// How long a writer waits for shared holders of its lock to go (see [`WriterLock::acquire`]):
/// a probe holds it for one system call, so one still there after this long is not a probe.
const PROBE_GRACE: Duration = Duration::from_secs(10);

/// Takes a shared lock on the lock `file` and drops it at once: a probe. It is granted beside
/// other probes and refused (`WouldBlock`) only while a writer holds the lock, which is how
/// both [`writer_present`] and a starting writer tell a writer from readers probing.
fn probe_shared(file: &File) -> Result<(), TryLockError> {
    file.try_lock_shared()?;
    let _ = file.unlock();
    Ok(())
}

/// Whether a process holds the writer lock of `db` now, i.e. whether a `run`, `resume` or
/// `merge` is writing it. Probed with a shared lock taken and dropped at once (never waiting),
/// so it changes nothing for the writer ([`WriterLock::acquire`] retries across the probe).
/// No lock file (a database that was copied, or never written here), or one this process
/// cannot open, means no writer can be shown to be present: `false`.
pub fn writer_present(db: &Path) -> bool {
    let Ok(file) = File::open(lock_path(db)) else {
        return false;
    };
    matches!(probe_shared(&file), Err(TryLockError::WouldBlock))
}

/// "pid 123 on host node7" from the lock file's "pid 123 host node7" line, or a note that
/// the holder has not written it yet (it takes the lock first, then writes).
fn holder(text: &str) -> String {
    let words: Vec<&str> = text.split_whitespace().collect();
    match words.as_slice() {
        ["pid", pid, "host", host, ..] => format!("pid {pid} on host {host}"),
        _ => "pid and host not yet recorded".to_string(),
    }
}

/// This machine's name, for telling nodes apart on a shared filesystem.
fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exit::ExitClass;

    /// While other threads spawn processes (which share this process's open files between
    /// their fork and their exec), a dropped lock is free at once: reacquiring it right away
    /// never meets a child's copy.
    #[test]
    fn a_dropped_lock_is_free_at_once_while_children_are_spawned() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("x.db");
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let spawners: Vec<_> = (0..2)
            .map(|_| {
                let stop = stop.clone();
                std::thread::spawn(move || {
                    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                        let _ = std::process::Command::new("true").status();
                    }
                })
            })
            .collect();
        let mut refused = 0;
        for _ in 0..3000 {
            match WriterLock::acquire(&db) {
                Ok(lock) => drop(lock),
                Err(_) => refused += 1,
            }
        }
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        for s in spawners {
            s.join().unwrap();
        }
        assert_eq!(
            refused, 0,
            "a released lock was still held by a spawned child"
        );
    }

    #[test]
    fn a_second_lock_on_the_same_database_is_refused_and_names_the_holder() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("x.db");
        let first = WriterLock::acquire(&db).unwrap();
        let err = WriterLock::acquire(&db).unwrap_err();
        assert!(err.is_usage(), "{err}");
        let msg = err.to_string();
        assert!(
            msg.contains(&format!("pid {}", std::process::id())) && msg.contains("x.db"),
            "{msg}"
        );
        drop(first);
        WriterLock::acquire(&db).expect("released when dropped");
    }

    #[test]
    fn a_probe_sees_the_writer_only_while_it_holds_the_lock() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("x.db");
        assert!(!writer_present(&db), "no lock file, no writer");
        let lock = WriterLock::acquire(&db).unwrap();
        assert!(writer_present(&db));
        drop(lock);
        assert!(!writer_present(&db), "the file stays, the lock is gone");
    }

    /// Readers probing all the time never make a writer's start fail.
    #[test]
    fn probes_never_refuse_a_starting_writer() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("x.db");
        drop(WriterLock::acquire(&db).unwrap());
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let probers: Vec<_> = (0..2)
            .map(|_| {
                let (stop, db) = (stop.clone(), db.clone());
                std::thread::spawn(move || {
                    let mut seen = 0u32;
                    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                        seen += u32::from(writer_present(&db));
                    }
                    seen
                })
            })
            .collect();
        for i in 0..300 {
            let lock = WriterLock::acquire(&db)
                .unwrap_or_else(|e| panic!("attempt {i} was refused beside probes: {e}"));
            std::thread::sleep(Duration::from_micros(200));
            drop(lock);
        }
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let seen: u32 = probers.into_iter().map(|p| p.join().unwrap()).sum();
        assert!(
            seen > 0,
            "the probes never saw the writer (the test proves nothing)"
        );
    }

    /// A prober the machine pauses while it holds its shared lock (here for 300 ms, three
    /// times the grace a clock once gave it) delays a starting writer but never refuses it.
    #[test]
    fn a_prober_paused_mid_probe_delays_a_writer_but_is_not_taken_for_one() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("x.db");
        drop(WriterLock::acquire(&db).unwrap());
        let probe = File::open(lock_path(&db)).unwrap();
        probe.try_lock_shared().unwrap();
        let (held, release) = std::sync::mpsc::channel::<()>();
        let prober = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(300));
            held.send(()).unwrap();
            probe.unlock().unwrap();
        });
        let lock = WriterLock::acquire(&db).expect("refused beside a paused prober");
        // The writer got the lock only once the prober had let go of it.
        release
            .try_recv()
            .expect("the lock was taken while the prober held it");
        prober.join().unwrap();
        assert!(writer_present(&db));
        drop(lock);
    }

    /// The probe that tells a writer from readers: refused only beside an exclusive lock.
    #[test]
    fn a_shared_probe_is_granted_beside_probes_and_refused_beside_a_writer() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("x.db");
        let writer = WriterLock::acquire(&db).unwrap();
        let file = File::open(lock_path(&db)).unwrap();
        assert!(matches!(probe_shared(&file), Err(TryLockError::WouldBlock)));
        drop(writer);
        assert!(probe_shared(&file).is_ok(), "no holder");
        let reader = File::open(lock_path(&db)).unwrap();
        reader.try_lock_shared().unwrap();
        assert!(probe_shared(&file).is_ok(), "beside another probe");
        reader.unlock().unwrap();
    }

    #[test]
    fn the_holder_line_is_parsed_or_reported_unknown() {
        assert_eq!(holder("pid 12 host n7\n"), "pid 12 on host n7");
        assert_eq!(holder(""), "pid and host not yet recorded");
    }
}

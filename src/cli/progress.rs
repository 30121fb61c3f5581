//! The progress line of `run` and `resume`: on a terminal, one line rewritten twice a second;
//! otherwise (a SLURM job's log) a plain line every 30 s.

use lamarck::evolve::Progress;
use std::io::IsTerminal;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Shows progress until `cancel` is set (or the task is aborted).
pub async fn show(p: Arc<Progress>, cancel: Arc<AtomicBool>) {
    let tty = std::io::stderr().is_terminal();
    let every = if tty {
        Duration::from_millis(500)
    } else {
        Duration::from_secs(30)
    };
    let t0 = Instant::now();
    loop {
        tokio::time::sleep(every).await;
        if cancel.load(Ordering::Relaxed) {
            return;
        }
        let done = p.robots_done.load(Ordering::Relaxed);
        let skipped = p.robots_skipped.load(Ordering::Relaxed);
        let total = p.robots_total.load(Ordering::Relaxed);
        let trials = p.trials_done.load(Ordering::Relaxed);
        let secs = t0.elapsed().as_secs_f64();
        let left = total.saturating_sub(done + skipped);
        let eta = if done > 0 {
            format!("{:.0} s", secs / done as f64 * left as f64)
        } else {
            "?".into()
        };
        let line = format!(
            "generations done {} | robots {}/{} | {:.1} trials/s | ETA {}",
            p.generations_done.load(Ordering::Relaxed),
            done + skipped,
            total,
            trials as f64 / secs.max(1e-9),
            eta
        );
        if tty {
            eprint!("\r{line}   ");
        } else {
            eprintln!("{line}");
        }
    }
}

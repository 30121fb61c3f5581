//! The progress of `run` and `resume`: on a terminal, an indicatif bar redrawn a few times a
//! second with one line under it per run in progress (the lowest run ids, which the scheduler
//! serves first, up to [`RUN_LINES`]); otherwise (a SLURM job's log) a plain line every 30 s
//! naming the lowest run in progress. Both show the robots done, the runs finished, the trial
//! rate and an ETA in days, hours and minutes.
//!
//! The ETA comes from the *recent* rate (robots finished over the last few minutes), not from
//! the average since start: a resumed run skips stored robots in its first seconds, and a
//! long run's rate changes as its runs finish, so an all-time average misleads. indicatif's
//! own `{eta}` would count skipped robots as throughput, so the ETA is computed here and
//! shown in the bar's message.

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use lamarck::evolve::{Progress, RunProgress};
use lamarck::shutdown::Shutdown;
use std::collections::{BTreeMap, VecDeque};
use std::io::IsTerminal;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// How far back the rate behind the ETA looks.
const RATE_WINDOW: Duration = Duration::from_secs(300);

/// Most per-run lines under the bar: with runs scheduled in order only about 2 × threads + 1
/// runs are in progress, and a taller block would scroll a small terminal.
const RUN_LINES: usize = 8;

/// Shows progress until a shutdown is requested (or the task is aborted).
pub async fn show(p: Arc<Progress>, shutdown: Shutdown) {
    let tty = std::io::stderr().is_terminal();
    let every = if tty {
        Duration::from_millis(500)
    } else {
        Duration::from_secs(30)
    };
    let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
    let mut run_bars: BTreeMap<i64, ProgressBar> = BTreeMap::new();
    let run_style =
        ProgressStyle::with_template("  {msg} [{bar:20.green/white}] {pos}/{len} robots")
            .expect("a valid progress template")
            .progress_chars("=> ");
    let bar = tty.then(|| {
        let bar = multi.add(ProgressBar::new(0));
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{wide_bar:.cyan/blue}] {pos}/{len} robots | {msg}",
            )
            .expect("a valid progress template")
            .progress_chars("=> "),
        );
        bar
    });
    let t0 = Instant::now();
    let mut rate = Rate::default();
    rate.record(t0, 0, 0);
    loop {
        tokio::time::sleep(every).await;
        if shutdown.is_requested() {
            for b in run_bars.values() {
                b.finish_and_clear();
            }
            if let Some(bar) = &bar {
                bar.abandon();
            }
            return;
        }
        let runs = p.runs();
        let done = p.robots_done.load(Ordering::Relaxed);
        let skipped = p.robots_skipped.load(Ordering::Relaxed);
        let total = p.robots_total.load(Ordering::Relaxed);
        let trials = p.trials_done.load(Ordering::Relaxed);
        let now = Instant::now();
        rate.record(now, done, trials);
        let left = total.saturating_sub(done + skipped);
        let eta = rate
            .robots_per_sec()
            .map(|r| format_eta(left as f64 / r))
            .unwrap_or_else(|| "?".into());
        let fields = format!(
            "runs {}/{} finished | {:.1} trials/s | ETA {eta}",
            p.runs_finished.load(Ordering::Relaxed),
            p.runs_total.load(Ordering::Relaxed),
            rate.trials_per_sec().unwrap_or(0.0),
        );
        match &bar {
            Some(bar) => {
                bar.set_length(total);
                bar.set_position(done + skipped);
                bar.set_message(fields);
                let shown = &runs[..runs.len().min(RUN_LINES)];
                run_bars.retain(|id, b| {
                    let keep = shown.iter().any(|r| r.run_id == *id);
                    if !keep {
                        b.finish_and_clear();
                        multi.remove(b);
                    }
                    keep
                });
                for r in shown {
                    let b = run_bars.entry(r.run_id).or_insert_with(|| {
                        multi.add(ProgressBar::new(0).with_style(run_style.clone()))
                    });
                    b.set_length(r.population as u64);
                    b.set_position(r.robots as u64);
                    b.set_message(run_label(r));
                }
            }
            None => eprintln!(
                "[{}] robots {}/{total} | {fields}{}",
                format_eta(t0.elapsed().as_secs_f64()),
                done + skipped,
                lowest_run(&runs)
            ),
        }
    }
}

/// A per-run line's text: `run 3 bo-lamarckian-rugged-c10 #2, generation 6/100`.
fn run_label(r: &RunProgress) -> String {
    format!(
        "run {} {}, generation {}/{}",
        r.run_id,
        r.label,
        r.generation + 1,
        r.generations
    )
}

/// The plain log line's tail: the lowest run in progress, and how many more there are.
fn lowest_run(runs: &[RunProgress]) -> String {
    match runs {
        [] => String::new(),
        [r, more @ ..] => {
            let more = match more.len() {
                0 => String::new(),
                n => format!(" (+{n} more in progress)"),
            };
            format!(
                " | {}: {}/{} robots{more}",
                run_label(r),
                r.robots,
                r.population
            )
        }
    }
}

/// Samples of (time, robots done, trials done) over the last [`RATE_WINDOW`].
#[derive(Default)]
struct Rate {
    samples: VecDeque<(Instant, u64, u64)>,
}

impl Rate {
    fn record(&mut self, at: Instant, robots: u64, trials: u64) {
        self.samples.push_back((at, robots, trials));
        while self.samples.len() > 2 && at.duration_since(self.samples[0].0) > RATE_WINDOW {
            self.samples.pop_front();
        }
    }

    /// Robots per second over the window, once at least one robot finished in it.
    fn robots_per_sec(&self) -> Option<f64> {
        let (first, last) = (self.samples.front()?, self.samples.back()?);
        let secs = last.0.duration_since(first.0).as_secs_f64();
        (last.1 > first.1 && secs > 0.0).then(|| (last.1 - first.1) as f64 / secs)
    }

    fn trials_per_sec(&self) -> Option<f64> {
        let (first, last) = (self.samples.front()?, self.samples.back()?);
        let secs = last.0.duration_since(first.0).as_secs_f64();
        (secs > 0.0).then(|| (last.2 - first.2) as f64 / secs)
    }
}

/// Seconds as "6 d 2 h 13 min", "2 h 05 min", "4 min 10 s" or "12 s".
fn format_eta(secs: f64) -> String {
    let Some((d, h, m, sec)) = super::common::duration_parts(secs) else {
        return "?".into();
    };
    if d > 0 {
        format!("{d} d {h} h {m:02} min")
    } else if h > 0 {
        format!("{h} h {m:02} min")
    } else if m > 0 {
        format!("{m} min {sec:02} s")
    } else {
        format!("{sec} s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_eta_reads_in_days_hours_and_minutes() {
        assert_eq!(format_eta(12.4), "12 s");
        assert_eq!(format_eta(250.0), "4 min 10 s");
        assert_eq!(format_eta(2.0 * 3600.0 + 5.0 * 60.0), "2 h 05 min");
        assert_eq!(format_eta(503_339.0), "5 d 19 h 48 min");
        assert_eq!(format_eta(f64::INFINITY), "?");
    }

    #[test]
    fn run_lines_name_the_run_its_condition_and_its_generation_counted_from_one() {
        let r = |id: i64, generation: usize| RunProgress {
            run_id: id,
            label: "bo-lamarckian-rugged-c10 #2".into(),
            generation,
            generations: 100,
            robots: 37,
            population: 100,
        };
        assert_eq!(
            run_label(&r(3, 5)),
            "run 3 bo-lamarckian-rugged-c10 #2, generation 6/100"
        );
        assert_eq!(lowest_run(&[]), "");
        assert_eq!(
            lowest_run(&[r(3, 5)]),
            " | run 3 bo-lamarckian-rugged-c10 #2, generation 6/100: 37/100 robots"
        );
        assert_eq!(
            lowest_run(&[r(3, 5), r(4, 0), r(5, 0)]),
            " | run 3 bo-lamarckian-rugged-c10 #2, generation 6/100: 37/100 robots (+2 more in progress)"
        );
    }

    #[test]
    fn the_rate_is_that_of_the_recent_window_only() {
        let t0 = Instant::now();
        let mut r = Rate::default();
        assert_eq!(r.robots_per_sec(), None);
        // Fast at first (100 robots in 10 s), then 1 robot/s for 10 minutes.
        r.record(t0, 0, 0);
        r.record(t0 + Duration::from_secs(10), 100, 1000);
        for i in 1..=600 {
            r.record(t0 + Duration::from_secs(10 + i), 100 + i, 1000 + 10 * i);
        }
        let rate = r.robots_per_sec().unwrap();
        assert!((rate - 1.0).abs() < 1e-9, "{rate}");
        assert!((r.trials_per_sec().unwrap() - 10.0).abs() < 1e-9);
    }
}

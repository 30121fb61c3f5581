//! Time of one BO suggestion at the study's size: 50 told trials in 321-D, default
//! [`BoConfig`](crate::learn::bo::BoConfig) (10 000 candidates, L-BFGS-B from the best candidate
//! and 1 random start), one thread. The paper's Python code takes about 0.95 s for this.

use crate::learn::acquisition::{self, Ucb};
use crate::learn::bo::BoConfig;
use crate::learn::gp::Gp;
use crate::seed::{self, Purpose};
use rand::RngExt;
use serde::Serialize;
use std::time::Instant;

/// The genome size of the study's 5×5 robots (SPEC: P = 321).
pub const DIM: usize = 321;
/// Told trials before the timed suggestion.
pub const TOLD: usize = 50;

/// Medians over the repetitions, in milliseconds of wall-clock time (on a shared machine these
/// include time the thread waited for a core; `suggest_cpu_ms` does not).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SuggestTiming {
    /// Whole suggestion: GP fit + candidate scoring + L-BFGS-B.
    pub suggest_ms: f64,
    /// The same in CPU time of the measuring thread (64-bit Linux; `None` elsewhere).
    pub suggest_cpu_ms: Option<f64>,
    /// GP fit (Gram matrix, Cholesky, `L⁻¹`).
    pub fit_ms: f64,
    /// Drawing and scoring the candidates.
    pub scoring_ms: f64,
    /// All L-BFGS-B runs.
    pub local_ms: f64,
    /// Median objective evaluations over the L-BFGS-B runs of one suggestion.
    pub local_evaluations: usize,
    /// Repetitions the medians are over.
    pub repetitions: usize,
}

/// Times `repetitions` (at least 1) suggestions, each on a fresh GP of [`TOLD`] uniform random
/// points in `[-1, 1]^321` with smooth pseudo-fitness, and returns the medians.
pub fn suggest_timing(repetitions: usize) -> SuggestTiming {
    let repetitions = repetitions.max(1);
    let config = BoConfig::default();
    let mut total = Vec::new();
    let mut fit = Vec::new();
    let mut scoring = Vec::new();
    let mut local = Vec::new();
    let mut evals = Vec::new();
    let mut cpu = Vec::new();
    for rep in 0..repetitions as u64 {
        let mut rng = seed::rng(seed::derive(0, 0, rep, Purpose::Analysis));
        let points: Vec<Vec<f64>> = (0..TOLD)
            .map(|_| (0..DIM).map(|_| rng.random_range(-1.0..1.0)).collect())
            .collect();
        let targets: Vec<f64> = points
            .iter()
            .map(|p| p.iter().take(20).map(|v| (3.0 * v).sin()).sum())
            .collect();
        let c = thread_cpu_seconds();
        let t = Instant::now();
        let gp = Gp::fit(&points, &targets, config.length_scale, config.alpha)
            .expect("uniform points and finite targets always fit");
        let fit_s = t.elapsed().as_secs_f64();
        let ucb = Ucb::new(&gp, config.kappa);
        let m = acquisition::maximise(&ucb, config.candidates, config.restarts, &mut rng);
        let all = t.elapsed().as_secs_f64();
        if let (Some(a), Some(b)) = (c, thread_cpu_seconds()) {
            cpu.push((b - a) * 1e3);
        }
        total.push(all * 1e3);
        fit.push(fit_s * 1e3);
        scoring.push(m.profile.scoring.as_secs_f64() * 1e3);
        local.push(m.profile.local.as_secs_f64() * 1e3);
        evals.push(m.profile.local_evaluations as f64);
    }
    SuggestTiming {
        suggest_ms: median(&mut total),
        suggest_cpu_ms: (cpu.len() == repetitions).then(|| median(&mut cpu)),
        fit_ms: median(&mut fit),
        scoring_ms: median(&mut scoring),
        local_ms: median(&mut local),
        local_evaluations: median(&mut evals).round() as usize,
        repetitions,
    }
}

/// Median time of one suggestion in milliseconds (`bo.suggest_ms` of `lamarck bench`).
pub fn suggest_ms() -> f64 {
    suggest_timing(7).suggest_ms
}

/// CPU time consumed by the calling thread, in seconds (`CLOCK_THREAD_CPUTIME_ID`).
#[cfg(all(target_os = "linux", target_pointer_width = "64"))]
pub(crate) fn thread_cpu_seconds() -> Option<f64> {
    #[repr(C)]
    struct Timespec {
        tv_sec: i64,
        tv_nsec: i64,
    }
    unsafe extern "C" {
        fn clock_gettime(clock: i32, ts: *mut Timespec) -> i32;
    }
    const CLOCK_THREAD_CPUTIME_ID: i32 = 3;
    let mut ts = Timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: glibc/musl's clock_gettime with a valid clock id and a valid out-pointer to a
    // timespec (two 64-bit fields on 64-bit Linux).
    let rc = unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

#[cfg(not(all(target_os = "linux", target_pointer_width = "64")))]
pub(crate) fn thread_cpu_seconds() -> Option<f64> {
    None
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_lengths() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
    }

    /// Prints the figures; run with
    /// `cargo test --release --lib bench::bo -- --ignored --nocapture`.
    #[test]
    #[ignore = "a measurement, not a check"]
    fn print_suggest_timing() {
        let t = suggest_timing(9);
        println!("{}", serde_json::to_string(&t).unwrap());
        assert!(t.suggest_ms > 0.0);
    }
}

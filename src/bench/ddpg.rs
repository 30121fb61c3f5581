//! DDPG update speed: one critic step and one actor step at SPEC's sizes (batch 64, 10
//! actuated voxels of 30 inputs: a 310 → 128 → 64 → 1 critic) on a full replay buffer.
//!
//! FLOPs are counted as the comparison figures were: 2 per multiply-add of a forward pass, a
//! backward pass as two forward passes, and the target critic and the next actions as forward
//! passes. A critic step is then 4 critic forwards + 1 actor forward.

use crate::bench::bo::thread_cpu_seconds;
use crate::brain::{HIDDEN, INPUTS, param_count};
use crate::learn::ddpg::{Agent, DdpgConfig, HIDDEN1, HIDDEN2};
use crate::seed;
use rand::RngExt;
use serde::Serialize;
use std::time::Instant;

/// Actuated voxels of the benchmark robot.
pub const N_ACT: usize = 10;
/// Batch size.
pub const BATCH: usize = 64;

/// Measured DDPG figures. Wall times include any time the thread waited for a core on a
/// busy machine; the `_cpu_` figures (thread CPU time, Linux only) do not.
#[derive(Clone, Debug, Serialize)]
pub struct DdpgFigures {
    /// Microseconds per critic step (median over blocks, wall time).
    pub critic_update_us: f64,
    /// Counted GFLOP/s of the critic step, from the wall time.
    pub critic_update_gflops: f64,
    /// Microseconds per actor step (median over blocks, wall time).
    pub actor_update_us: f64,
    /// Thread CPU microseconds per critic step (median over blocks).
    pub critic_update_cpu_us: Option<f64>,
    /// Thread CPU microseconds per actor step (median over blocks).
    pub actor_update_cpu_us: Option<f64>,
}

/// FLOPs of one critic step as counted above.
pub fn critic_update_flops() -> f64 {
    let d = (N_ACT * (INPUTS + 1)) as f64;
    let critic_fwd =
        2.0 * BATCH as f64 * (d * HIDDEN1 as f64 + (HIDDEN1 * HIDDEN2 + HIDDEN2) as f64);
    let actor_fwd = 2.0 * (BATCH * N_ACT) as f64 * (INPUTS * HIDDEN + HIDDEN) as f64;
    4.0 * critic_fwd + actor_fwd
}

/// The figures with 7 blocks of 200 steps each.
pub fn figures() -> DdpgFigures {
    measure(7, 200)
}

/// The figures with `blocks` timed blocks of `steps` steps each (after one untimed block).
pub fn measure(blocks: usize, steps: usize) -> DdpgFigures {
    let mut rng = seed::rng(seed::derive(0, 0, 0, seed::Purpose::Analysis));
    let genome: Vec<f64> = (0..param_count(INPUTS))
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    let config = DdpgConfig::default();
    let mut agent = Agent::new(&config, N_ACT, INPUTS, &genome, 7);
    let d = N_ACT * INPUTS;
    for _ in 0..config.buffer {
        let s: Vec<f32> = (0..d).map(|_| rng.random_range(-1.0..1.0)).collect();
        let s2: Vec<f32> = (0..d).map(|_| rng.random_range(-1.0..1.0)).collect();
        let a: Vec<f32> = (0..N_ACT).map(|_| rng.random_range(0.0..1.0)).collect();
        agent.remember(&s, &a, rng.random_range(-1.0..1.0), &s2);
    }
    // (wall, cpu) microseconds per step: medians over the timed blocks.
    let time = |f: &mut dyn FnMut()| -> (f64, Option<f64>) {
        for _ in 0..steps {
            f();
        }
        let (mut wall, mut cpu) = (Vec::new(), Vec::new());
        for _ in 0..blocks.max(1) {
            let c = thread_cpu_seconds();
            let t = Instant::now();
            for _ in 0..steps {
                f();
            }
            wall.push(t.elapsed().as_secs_f64() * 1e6 / steps as f64);
            if let (Some(a), Some(b)) = (c, thread_cpu_seconds()) {
                cpu.push((b - a) * 1e6 / steps as f64);
            }
        }
        let cpu = (cpu.len() == wall.len()).then(|| median(&mut cpu));
        (median(&mut wall), cpu)
    };
    let mut sink = 0.0f32;
    let (critic_us, critic_cpu) = time(&mut || sink += agent.critic_step());
    let (actor_us, actor_cpu) = time(&mut || sink += agent.actor_step());
    std::hint::black_box(sink);
    DdpgFigures {
        critic_update_us: critic_us,
        critic_update_gflops: critic_update_flops() / (critic_us * 1e3),
        actor_update_us: actor_us,
        critic_update_cpu_us: critic_cpu,
        actor_update_cpu_us: actor_cpu,
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flop_count_follows_the_stated_convention() {
        // 310·128 + 128·64 + 64 = 47 936 MACs per transition and forward pass.
        let fwd = 2.0 * 64.0 * 47_936.0;
        let actor = 2.0 * 640.0 * 310.0;
        assert_eq!(critic_update_flops(), 4.0 * fwd + actor);
    }

    #[test]
    fn the_figures_are_consistent_with_each_other_and_the_flop_count() {
        let f = measure(3, 4);
        assert!(
            f.critic_update_us.is_finite() && f.critic_update_us > 0.0,
            "{f:?}"
        );
        assert!(
            f.actor_update_us.is_finite() && f.actor_update_us > 0.0,
            "{f:?}"
        );
        // GFLOP/s is the counted work over the measured critic time, nothing else.
        assert_eq!(
            f.critic_update_gflops.to_bits(),
            (critic_update_flops() / (f.critic_update_us * 1e3)).to_bits()
        );
        // Thread CPU time is reported on Linux. It is not compared with the wall time: on this
        // shared VM the guest's per-thread CPU clock ran 2 % ahead of the wall clock under load
        // (346 µs of CPU in 340 µs of wall time), so such a bound would only measure the host.
        if cfg!(target_os = "linux") {
            for cpu in [f.critic_update_cpu_us, f.actor_update_cpu_us] {
                let cpu = cpu.expect("thread CPU time on Linux");
                assert!(cpu.is_finite() && cpu > 0.0, "{f:?}");
            }
        }
    }
}

//! DDPG end to end: learning on a fixed robot, determinism, resume, and the speed figures.

use lamarck::bench;

/// Prints the benchmark figures: `cargo test --release --test ddpg_learning
/// print_update_figures -- --ignored --nocapture`. Ignored by default: timing belongs in a
/// report, not in an assertion, and it would compete with the other tests for the cores.
#[test]
#[ignore = "benchmark: run explicitly to print the figures"]
fn print_update_figures() {
    let f = bench::ddpg::figures();
    println!("{}", serde_json::to_string(&f).unwrap());
    assert!(f.critic_update_us > 0.0);
}

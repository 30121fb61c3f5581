// Measurement probe for docs/CALIBRATION.md: copy into examples/ and run with
// `cargo run --release --example NAME -- BODY` (not built by CI).
use lamarck::body::Body;
use lamarck::terrain::Terrain;
use lamarck::world::{World, WorldParams};
use rand::{RngExt, SeedableRng};
fn main() {
    let body = Body::parse(&std::env::args().nth(1).unwrap()).unwrap();
    let n = World::new(&body, &Terrain::Flat, &WorldParams::default()).actuator_count();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut speeds = vec![];
    for _ in 0..10 {
        let ph: Vec<f64> = (0..n)
            .map(|_| rng.random_range(0.0..std::f64::consts::TAU))
            .collect();
        let mut w = World::new(&body, &Terrain::Flat, &WorldParams::default());
        for t in 0..500 {
            if t % 5 == 0 {
                let u: Vec<f32> = ph
                    .iter()
                    .map(|p| {
                        (1.1 + 0.5 * (std::f64::consts::TAU * t as f64 / 25.0 + p).sin()) as f32
                    })
                    .collect();
                w.set_actions(&u);
                for v in w.corner_velocities() {
                    speeds.push(v[0].abs() as f64);
                    speeds.push(v[1].abs() as f64);
                }
            }
            w.step();
        }
    }
    for s in [1.0, 0.3, 0.1, 0.03, 0.01] {
        let mut x: Vec<f64> = speeds.iter().map(|v| (v / s).tanh()).collect();
        x.sort_by(f64::total_cmp);
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        let sat = x.iter().filter(|&&v| v > 0.9).count() as f64 / x.len() as f64;
        println!(
            "scale {s}: median {:.3} mean {:.3} p90 {:.3} share>0.9 {:.3}",
            x[x.len() / 2],
            mean,
            x[x.len() * 9 / 10],
            sat
        );
    }
}

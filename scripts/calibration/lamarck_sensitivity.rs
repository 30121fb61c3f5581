// Measurement probe for docs/CALIBRATION.md: copy into examples/ and run with
// `cargo run --release --example NAME -- BODY` (not built by CI).
// Open-loop gait sensitivity: sd of displacement over 12 phase perturbations of size δ (rad).
use lamarck::body::Body;
use lamarck::terrain::Terrain;
use lamarck::world::{VOXEL, World, WorldParams};
use rand::{RngExt, SeedableRng};
fn run(body: &Body, ph: &[f64]) -> f64 {
    let mut w = World::new(
        body,
        &Terrain::Flat,
        &WorldParams {
            friction: 1.0,
            ..WorldParams::default()
        },
    );
    let x0 = w.mean_x();
    for t in 0..500 {
        if t % 5 == 0 {
            let u: Vec<f32> = ph
                .iter()
                .map(|p| (1.1 + 0.5 * (std::f64::consts::TAU * t as f64 / 25.0 + p).sin()) as f32)
                .collect();
            w.set_actions(&u);
        }
        w.step();
    }
    (w.mean_x() - x0) / VOXEL as f64
}
fn main() {
    let body = Body::parse(&std::env::args().nth(1).unwrap()).unwrap();
    let n = World::new(&body, &Terrain::Flat, &WorldParams::default()).actuator_count();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for &d in &[1e-5, 1e-3, 1e-1] {
        let mut rel = vec![];
        let mut sds = vec![];
        let mut f0s = vec![];
        for _ in 0..10 {
            let ph: Vec<f64> = (0..n)
                .map(|_| rng.random_range(0.0..std::f64::consts::TAU))
                .collect();
            let f0 = run(&body, &ph);
            let fs: Vec<f64> = (0..12)
                .map(|_| {
                    let q: Vec<f64> = ph
                        .iter()
                        .map(|p| p + d * rng.random_range(-1.0..1.0))
                        .collect();
                    run(&body, &q)
                })
                .collect();
            let m = fs.iter().sum::<f64>() / 12.0;
            let sd = (fs.iter().map(|f| (f - m).powi(2)).sum::<f64>() / 11.0).sqrt();
            rel.push(sd / f0.abs().max(0.1));
            sds.push(sd);
            f0s.push(f0.abs());
        }
        for v in [&mut rel, &mut sds, &mut f0s] {
            v.sort_by(f64::total_cmp);
        }
        println!(
            "lamarck δ={d:e}: median sd {:.4}, median |d| {:.3}, median sd/|d| {:.4}",
            sds[5], f0s[5], rel[5]
        );
    }
}

// Measurement probe for docs/CALIBRATION.md: copy into examples/ and run with
// `cargo run --release --example NAME -- BODY` (not built by CI).
// Open-loop sinusoidal gaits: u_i = c + A sin(2π t/P + φ_i), held 5 steps; prints displacement.
use lamarck::body::Body;
use lamarck::terrain::Terrain;
use lamarck::world::{VOXEL, World, WorldParams};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let body = Body::parse(&args[1]).unwrap();
    let period: f64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(25.0);
    let amp: f64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(0.5);
    let n = World::new(
        &body,
        &Terrain::Flat,
        &WorldParams {
            friction: 1.0,
            ..WorldParams::default()
        },
    )
    .actuator_count();
    let mut best = (0.0f64, vec![]);
    let mut all = vec![];
    let mut rng = 12345u64;
    for trial in 0..200 {
        let phases: Vec<f64> = (0..n)
            .map(|_| {
                rng = rng
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((rng >> 33) as f64 / (1u64 << 31) as f64) * std::f64::consts::TAU
            })
            .collect();
        let mut w = World::new(
            &body,
            &Terrain::Flat,
            &WorldParams {
                friction: 1.0,
                ..WorldParams::default()
            },
        );
        let x0 = w.mean_x();
        for t in 0..500 {
            if t % 5 == 0 {
                let u: Vec<f32> = phases
                    .iter()
                    .map(|p| {
                        (1.1 + amp * (std::f64::consts::TAU * t as f64 / period + p).sin()) as f32
                    })
                    .collect();
                w.set_actions(&u);
            }
            w.step();
        }
        let d = (w.mean_x() - x0) / VOXEL as f64;
        all.push(d.abs());
        if d.abs() > best.0.abs() {
            best = (d, phases.clone());
        }
        let _ = trial;
    }
    all.sort_by(f64::total_cmp);
    println!(
        "lamarck |disp| median {:.3} p90 {:.3} max {:.3}",
        all[100], all[180], all[199]
    );
}

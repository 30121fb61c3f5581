//! `lamarck fixed-robots`: SPEC §7's fixed-robot analysis (the paper's
//! fig:bidirectional-fixed): how one unlearned controller does towards +x and towards −x on
//! a fixed body, without and with the direction sensor.
//!
//! - **Bodies**: the best robots of each run's last finished generation, pooled over the
//!   database's runs (or the runs of one `--condition`), ordered by fitness (highest first,
//!   lower robot id among equals), keeping the first robot of each distinct body until there
//!   are `--bodies` of them.
//! - **Genomes**: `--genomes` uniform random genomes in `[-1, 1]^P`, the same set for every
//!   body: genome `j` without the sensor (P = 321) from
//!   `seed::derive(seed, j, 0, Purpose::Analysis)`, with the sensor (P = 331) from
//!   `seed::derive(seed, j, 1, Purpose::Analysis)`.
//! - **Episodes**: flat ground (the bidirectional environment), the episode settings (steps,
//!   control interval, friction) of the scenario stored with the body's run; each (body,
//!   genome) pair once with the goal at +x and once at −x, for both sensor settings.
//!
//! Without the sensor nothing the robot senses depends on the goal, so it moves exactly the
//! same way and fitness(−x) = −fitness(+x) bit for bit; [`FixedSummary::mirrored`] counts the
//! pairs where that holds. With the sensor the input differs and so can the gait.
//!
//! Writes `fixed-robots.svg|png` (two panels like the paper: pairs ranked by decreasing
//! fitness towards −x; green: goal −x, red: goal +x) and `fixed-robots.csv`.

use super::chart::{Chart, ChartLine, Dash, LinePoint, Panel, write_chart};
use super::{ReportError, csv_num, ensure_dir, open_all};
use crate::body::Body;
use crate::episode::{EpisodeSpec, Goal, evaluate_genome};
use crate::evolve::inheritance::random_genome;
use crate::evolve::pool::ComputePool;
use crate::seed::{self, Purpose};
use crate::terrain::Terrain;
use plotters::style::RGBColor;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Options of `lamarck fixed-robots`.
#[derive(Clone, Debug, PartialEq)]
pub struct FixedConfig {
    /// The database the bodies come from.
    pub db: PathBuf,
    /// Distinct bodies (paper: 10).
    pub bodies: usize,
    /// Random genomes per body (paper: 10).
    pub genomes: usize,
    /// Seed of the random genomes.
    pub seed: u64,
    /// Only bodies from runs of this condition (e.g. `rl-lamarckian-bidirectional-sensor`).
    pub condition: Option<String>,
    /// Output folder.
    pub out: PathBuf,
    /// Threads for the episodes.
    pub threads: usize,
}

/// A chosen body.
#[derive(Clone, Debug, PartialEq)]
pub struct FixedBody {
    /// The robot it was taken from.
    pub robot_id: i64,
    /// Its condition.
    pub condition: String,
    /// Its generation.
    pub generation: u32,
    /// The robot's (learned) fitness.
    pub fitness: f64,
    /// Body text form.
    pub body: String,
}

/// One (body, genome, sensor) evaluation in both directions.
#[derive(Clone, Debug, PartialEq)]
pub struct FixedPair {
    /// Index into [`FixedSummary::bodies`].
    pub body: usize,
    /// Genome index.
    pub genome: usize,
    /// With the direction sensor.
    pub sensor: bool,
    /// Fitness with the goal at +x (distance moved right).
    pub right: f64,
    /// Fitness with the goal at −x (distance moved left).
    pub left: f64,
}

/// What `fixed-robots` did.
#[derive(Clone, Debug, PartialEq)]
pub struct FixedSummary {
    /// The bodies, best first.
    pub bodies: Vec<FixedBody>,
    /// Every pair, body-major, then genome, without the sensor before with.
    pub pairs: Vec<FixedPair>,
    /// Steps per episode.
    pub steps: usize,
    /// Files written.
    pub files: Vec<PathBuf>,
}

impl FixedSummary {
    /// The pairs with or without the sensor.
    fn with_sensor(&self, sensor: bool) -> impl Iterator<Item = &FixedPair> {
        self.pairs.iter().filter(move |p| p.sensor == sensor)
    }

    /// Pairs without the sensor where fitness(−x) = −fitness(+x) exactly.
    pub fn mirrored(&self) -> usize {
        self.with_sensor(false)
            .filter(|p| p.left.to_bits() == (-p.right).to_bits())
            .count()
    }

    /// Pearson's correlation, across the pairs with or without the sensor, of fitness towards
    /// +x and towards −x: −1 exactly when every controller's left move mirrors its right one
    /// (a body without the sensor cannot tell the goals apart), higher as the sensor decouples
    /// the two directions (the paper's fig:bidirectional-fixed).
    pub fn correlation(&self, sensor: bool) -> f64 {
        let (right, left): (Vec<f64>, Vec<f64>) =
            self.with_sensor(sensor).map(|p| (p.right, p.left)).unzip();
        super::stats::correlation(&right, &left)
    }

    /// Pairs with or without the sensor that move towards the goal in both directions
    /// (fitness > 0 for +x and for −x), which mirroring controllers never do.
    pub fn towards_both(&self, sensor: bool) -> usize {
        self.with_sensor(sensor)
            .filter(|p| p.right > 0.0 && p.left > 0.0)
            .count()
    }
}

impl std::fmt::Display for FixedSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "bodies (best robots of the last finished generations):")?;
        for (i, b) in self.bodies.iter().enumerate() {
            writeln!(
                f,
                "  {i:>2}  robot {:<16} {:<36} generation {:>4}  fitness {:>9.3}  {}",
                b.robot_id, b.condition, b.generation, b.fitness, b.body
            )?;
        }
        let without = self.with_sensor(false).count();
        writeln!(
            f,
            "{} pairs x 2 goals x 2 sensor settings, {} steps per episode",
            without, self.steps
        )?;
        writeln!(
            f,
            "without sensor: {} of {without} pairs have fitness(goal -x) = -fitness(goal +x) exactly",
            self.mirrored()
        )?;
        for sensor in [false, true] {
            writeln!(
                f,
                "{}: correlation of fitness(goal +x) and fitness(goal -x) {:.2}; {} pairs move towards both goals",
                if sensor {
                    "with sensor"
                } else {
                    "without sensor"
                },
                self.correlation(sensor),
                self.towards_both(sensor)
            )?;
        }
        for p in &self.files {
            writeln!(f, "wrote {}", p.display())?;
        }
        Ok(())
    }
}

/// The analysis's genomes: `n` without the sensor (321 genes) and `n` with it (331).
pub fn genomes(seed: u64, n: usize) -> [Vec<Vec<f64>>; 2] {
    [false, true].map(|sensor| {
        let p = crate::brain::param_count(if sensor {
            crate::brain::INPUTS_WITH_SENSOR
        } else {
            crate::brain::INPUTS
        });
        (0..n)
            .map(|j| {
                random_genome(
                    p,
                    &mut seed::rng(seed::derive(
                        seed,
                        j as u64,
                        sensor as u64,
                        Purpose::Analysis,
                    )),
                )
            })
            .collect()
    })
}

/// Picks the bodies (see the module doc), with the episode settings of each body's run.
pub async fn choose_bodies(
    cfg: &FixedConfig,
) -> Result<Vec<(FixedBody, EpisodeSpec)>, ReportError> {
    let store = open_all(std::slice::from_ref(&cfg.db)).await?.remove(0);
    let mut candidates: Vec<(FixedBody, EpisodeSpec)> = Vec::new();
    let runs = store.decoded_runs().await?;
    let mut conditions = Vec::new();
    for run in &runs {
        conditions.push(run.row.run.condition.clone());
        if cfg
            .condition
            .as_ref()
            .is_some_and(|c| *c != run.row.run.condition)
        {
            continue;
        }
        let Some(g) = store.last_finished_generation(run.id()).await? else {
            continue;
        };
        let spec = run.scenario.episode_spec(&run.condition, Goal::Right);
        for r in store.robots(run.id(), g.generation).await? {
            candidates.push((
                FixedBody {
                    robot_id: r.robot.id,
                    condition: run.row.run.condition.clone(),
                    generation: g.generation,
                    fitness: r.robot.robot.fitness,
                    body: r.robot.robot.body.clone(),
                },
                spec.clone(),
            ));
        }
    }
    if let Some(c) = &cfg.condition
        && !conditions.contains(c)
    {
        conditions.sort();
        conditions.dedup();
        return Err(ReportError::Usage(format!(
            "--condition {c}: {} has no such runs; it has {}",
            cfg.db.display(),
            conditions.join(", ")
        )));
    }
    candidates.sort_by(|a, b| {
        b.0.fitness
            .total_cmp(&a.0.fitness)
            .then(a.0.robot_id.cmp(&b.0.robot_id))
    });
    let mut out: Vec<(FixedBody, EpisodeSpec)> = Vec::new();
    for c in candidates {
        if out.len() == cfg.bodies {
            break;
        }
        if !out.iter().any(|o| o.0.body == c.0.body) {
            out.push(c);
        }
    }
    if out.len() < cfg.bodies {
        return Err(ReportError::Usage(format!(
            "--bodies {}: the last finished generations in {} hold only {} distinct bodies",
            cfg.bodies,
            cfg.db.display(),
            out.len()
        )));
    }
    Ok(out)
}

/// Evaluates every (body, genome, sensor, goal) episode on the compute pool, `threads` at
/// a time (one job per body and genome: its four episodes).
pub async fn evaluate_pairs(
    bodies: &[(FixedBody, EpisodeSpec)],
    genomes: &[Vec<Vec<f64>>; 2],
    threads: usize,
) -> Result<Vec<FixedPair>, ReportError> {
    let parsed: Vec<Body> = bodies
        .iter()
        .map(|(b, _)| {
            Body::parse(&b.body)
                .map_err(|e| ReportError::Data(format!("robot {} has a bad body: {e}", b.robot_id)))
        })
        .collect::<Result<_, _>>()?;
    let n = genomes[0].len();
    let genomes = Arc::new(genomes.clone());
    // One job per body and genome, in (body, genome) order: its four episodes, sensor then
    // goal, in the order of `FixedPair`'s fields.
    let mut jobs = Vec::with_capacity(bodies.len() * n);
    for (body, spec) in parsed.into_iter().zip(bodies.iter().map(|(_, s)| s)) {
        for j in 0..n {
            let (genomes, spec) = (genomes.clone(), spec.clone());
            jobs.push(move || {
                [false, true].map(|sensor| {
                    [Goal::Right, Goal::Left].map(|goal| {
                        let spec = EpisodeSpec {
                            goal,
                            sensor,
                            ..spec.clone()
                        };
                        evaluate_genome(&body, &Terrain::Flat, &spec, &genomes[sensor as usize][j])
                            .expect("random genomes have the brain's size and lie in the box")
                    })
                })
            });
        }
    }
    let fitness: Vec<f64> = ComputePool::new(threads, Default::default())
        .run_all(jobs)
        .await
        .map_err(|e| ReportError::Data(format!("an episode failed: {e}")))?
        .into_iter()
        .flat_map(|four| four.into_iter().flatten())
        .collect();
    Ok(fitness
        .chunks_exact(2)
        .enumerate()
        .map(|(i, f)| FixedPair {
            body: i / (2 * n),
            genome: (i / 2) % n,
            sensor: i % 2 == 1,
            right: f[0],
            left: f[1],
        })
        .collect())
}

/// The figure: one panel per sensor setting, pairs ranked by decreasing fitness towards −x.
pub fn fixed_chart(pairs: &[FixedPair]) -> Chart {
    let panel = |sensor: bool| {
        let mut mine: Vec<&FixedPair> = pairs.iter().filter(|p| p.sensor == sensor).collect();
        mine.sort_by(|a, b| b.left.total_cmp(&a.left));
        let line = |label: &str, colour: RGBColor, f: fn(&FixedPair) -> f64| ChartLine {
            label: label.into(),
            colour,
            dash: Dash::Dotted,
            band: false,
            markers: true,
            points: mine
                .iter()
                .enumerate()
                .map(|(i, p)| LinePoint {
                    x: i as f64,
                    y: f(p),
                    lo: f(p),
                    hi: f(p),
                })
                .collect(),
        };
        Panel {
            title: format!(
                "{} direction sensor: {} body-genome pairs",
                if sensor { "With" } else { "Without" },
                mine.len()
            ),
            lines: vec![
                line("Goal -x (left movement)", RGBColor(0, 150, 0), |p| p.left),
                line("Goal +x (right movement)", RGBColor(215, 0, 0), |p| p.right),
            ],
        }
    };
    Chart {
        notes: vec![
            "Each evolved body with each random genome, evaluated on flat ground once with the goal at +x and once at -x.".into(),
            "Without the sensor the robot moves identically, so fitness(-x) = -fitness(+x).".into(),
            "Fitness: distance travelled towards the goal in voxel lengths (0.1 m).".into(),
        ],
        x_label: "Body-genome pair (sorted by decreasing left movement)".into(),
        y_label: "Fitness (voxel lengths)".into(),
        x_numbers: false,
        panels: vec![panel(false), panel(true)],
        columns: 1,
    }
}

/// The CSV header of `fixed-robots.csv`.
pub const CSV_HEADER: &str =
    "body_index,robot_id,condition,body,genome_index,sensor,fitness_goal_right,fitness_goal_left";

fn write_csv(path: &Path, bodies: &[FixedBody], pairs: &[FixedPair]) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "{CSV_HEADER}")?;
    for p in pairs {
        let b = &bodies[p.body];
        writeln!(
            w,
            "{},{},{},{},{},{},{},{}",
            p.body,
            b.robot_id,
            b.condition,
            b.body,
            p.genome,
            p.sensor,
            csv_num(p.right),
            csv_num(p.left)
        )?;
    }
    w.flush()
}

/// `lamarck fixed-robots`: chooses the bodies, runs every episode, writes figure and CSV.
pub async fn fixed_robots(cfg: &FixedConfig) -> Result<FixedSummary, ReportError> {
    super::check_out_dir(&cfg.out)?;
    if cfg.bodies == 0 || cfg.genomes == 0 {
        return Err(ReportError::Usage(format!(
            "--bodies {} and --genomes {} must both be at least 1",
            cfg.bodies, cfg.genomes
        )));
    }
    let bodies = choose_bodies(cfg).await?;
    let genomes = genomes(cfg.seed, cfg.genomes);
    let pairs = evaluate_pairs(&bodies, &genomes, cfg.threads).await?;
    ensure_dir(&cfg.out)?;
    let mut files = write_chart(&fixed_chart(&pairs), &cfg.out.join("fixed-robots"))?;
    let csv = cfg.out.join("fixed-robots.csv");
    let chosen: Vec<FixedBody> = bodies.iter().map(|(b, _)| b.clone()).collect();
    write_csv(&csv, &chosen, &pairs).map_err(ReportError::io(&csv))?;
    files.push(csv);
    Ok(FixedSummary {
        steps: bodies[0].1.steps,
        bodies: chosen,
        pairs,
        files,
    })
}

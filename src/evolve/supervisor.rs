//! The population supervisor: one per run. It owns the run's population and decides, per
//! generation, the environment, the parents, the offspring's bodies and what they inherit; it
//! spawns one robot actor per missing slot and stores each report as it arrives.
//!
//! Every random draw comes from `seed::derive(run seed, generation, slot, purpose)`, and reports
//! are collected by slot, never by arrival, so the run is the same on any number of threads and
//! after any number of interruptions: a resumed generation reads its finished robots back from
//! the store and re-runs only the missing slots from their seeds.

use super::environment::{Environment, environments};
use super::error::EvolveError;
use super::inheritance::{Heritage, mutate_genome, offspring_seeds, random_genome};
use super::lineage::Lineage;
use super::member::Member;
use super::pool::ComputePool;
use super::progress::{Progress, RunProgress};
use super::robot::{RobotOrder, live};
use super::schedule::PrioritySemaphore;
use super::selection::tournament;
use crate::body::Body;
use crate::learn::Lifetime;
use crate::scenario::{Inheritance, Scenario, Task};
use crate::seed::{self, Purpose};
use crate::shutdown::Shutdown;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use tokio::task::JoinSet;

/// What one run's supervisor works with.
pub struct RunContext {
    /// The scenario.
    pub scenario: Arc<Scenario>,
    /// This run's condition and repetition.
    pub task: Task,
    /// Row id of the run.
    pub run_id: i64,
    /// The store.
    pub lineage: Lineage,
    /// Where CPU work runs.
    pub pool: ComputePool,
    /// Robots in flight across the process; the lowest run ids are served first.
    pub lifetimes: Arc<PrioritySemaphore>,
    /// Runs in progress across the process (one place per run, held to its end): the
    /// lowest run ids first, and just one more than there are lifetime permits (see
    /// [`super::schedule::active_runs`]).
    pub runs: Arc<PrioritySemaphore>,
    /// Set by Ctrl-C / SIGTERM: stop between trials.
    pub shutdown: Shutdown,
}

/// The order of one slot of a generation: its body, genome and seeds, from the parents.
fn order_for(
    ctx: &RunContext,
    sc: &Scenario,
    generation: usize,
    slot: usize,
    env: &Environment,
    parents: &[Member],
) -> (RobotOrder, Option<usize>) {
    let c = &ctx.task.condition;
    let run_seed = ctx.task.seed;
    let derive = |p| seed::derive(run_seed, generation as u64, slot as u64, p);
    // `learn.shared_generation_rng`: one learning stream per generation, and one random first
    // genome for every generation-0 Lamarckian robot (the authors' shared generator).
    let shared = |p, on: bool| seed::derive_shared(run_seed, generation as u64, slot as u64, p, on);
    let share = sc.learn.shared_generation_rng;
    let spec = sc.episode_spec(c, env.goal);
    let p = crate::brain::param_count(spec.inputs());
    let (body, genome, parent) = if generation == 0 {
        let body = Body::random(&mut seed::rng(derive(Purpose::Body)));
        let lamarckian = c.inheritance == Inheritance::Lamarckian;
        let genome = random_genome(
            p,
            &mut seed::rng(shared(Purpose::Genome, share && lamarckian)),
        );
        (body, Some(genome), None)
    } else {
        let fitness: Vec<f64> = parents.iter().map(|m| m.fitness).collect();
        let k = tournament(
            &fitness,
            sc.evolution.tournament,
            &mut seed::rng(derive(Purpose::Selection)),
        );
        let parent = &parents[k];
        let body = parent.body.mutate_with(
            sc.evolution.body_mutation,
            &mut seed::rng(derive(Purpose::Body)),
        );
        let genome = match c.inheritance {
            Inheritance::Darwinian => Some(mutate_genome(
                parent
                    .genome
                    .as_deref()
                    .expect("Darwinian robots always have a genome"),
                sc.evolution.genome_sigma,
                &mut seed::rng(derive(Purpose::Genome)),
            )),
            Inheritance::Lamarckian => None,
        };
        (body, genome, Some(k))
    };
    let parent_trials = parent
        .map(|k| parents[k].heritable.as_slice())
        .unwrap_or(&[]);
    let seeds = offspring_seeds(
        c.inheritance,
        c.learner,
        genome.as_deref(),
        parent_trials,
        sc.evolution.inherited_samples,
    );
    let order = RobotOrder {
        generation,
        slot,
        body,
        genome,
        seeds,
        learner: c.learner,
        seed: shared(Purpose::Learning, share),
        life: Lifetime {
            body,
            terrain: env.terrain.clone(),
            spec,
        },
    };
    (order, parent)
}

/// Runs (or resumes) one run to its last generation, or until cancelled.
///
/// Memory: a run holds one of the active-run places ([`RunContext::runs`]) from its first read
/// to its end, so only a few runs hold a parent generation at any time; a parent keeps only
/// what offspring can inherit ([`Heritage`]); a robot's order (its seeds: up to `samples`
/// genomes) is built only once the robot has a lifetime permit, so orders exist for the robots
/// in flight, not for every waiting slot. docs/MEMORY.md has the measurements.
pub async fn supervise(ctx: Arc<RunContext>, progress: Arc<Progress>) -> Result<bool, EvolveError> {
    let run_id = ctx.run_id;
    let _active = ctx.runs.acquire(run_id).await;
    if ctx.shutdown.is_requested() {
        return Ok(false);
    }
    // The scenario as this run's condition sees it (its overrides applied).
    let sc = Arc::new(ctx.scenario.for_condition(&ctx.task.condition));
    let generations = sc.evolution.generations;
    let population = sc.evolution.population;
    let heritage = Heritage {
        inheritance: ctx.task.condition.inheritance,
        learner: ctx.task.condition.learner,
        samples: sc.evolution.inherited_samples,
    };
    let envs = environments(&sc, &ctx.task, generations - 1);
    let done = ctx.lineage.completed_generations(run_id).await?;
    let mut parents: Arc<Vec<Member>> = Arc::new(if done > 0 {
        ctx.lineage.members(run_id, done - 1, heritage).await?
    } else {
        Vec::new()
    });
    progress
        .robots_skipped
        .fetch_add((done * population) as u64, Ordering::Relaxed);
    for (generation, env) in envs.into_iter().enumerate().skip(done) {
        ctx.lineage
            .begin_generation(run_id, generation, &env, ctx.task.condition.sensor())
            .await?;
        let mut members: Vec<Option<Member>> = vec![None; population];
        let stored = ctx.lineage.members(run_id, generation, heritage).await?;
        progress
            .robots_skipped
            .fetch_add(stored.len() as u64, Ordering::Relaxed);
        progress.generation_started(RunProgress {
            run_id,
            label: format!("{} #{}", ctx.task.condition.name(), ctx.task.repetition),
            generation,
            generations,
            robots: stored.len(),
            population,
        });
        // What this process computes of the generation, and its wall time: for `status`'s
        // pace only (stored apart from the results).
        let computed = population - stored.len();
        for m in stored {
            let slot = m.slot;
            members[slot] = Some(m);
        }
        let env = Arc::new(env);
        let started = std::time::Instant::now();
        let mut actors = JoinSet::new();
        for (slot, m) in members.iter().enumerate() {
            if m.is_some() {
                continue;
            }
            let (ctx, sc, env, parents) = (ctx.clone(), sc.clone(), env.clone(), parents.clone());
            let trials_done = progress.trials_done.clone();
            actors.spawn(async move {
                // Bound the robots in flight so robots finish (and are stored) steadily,
                // which keeps the work lost to an interruption small.
                let _permit = ctx.lifetimes.acquire(run_id).await;
                if ctx.shutdown.is_requested() {
                    return (slot, None);
                }
                let (order, parent) = order_for(&ctx, &sc, generation, slot, &env, &parents);
                // What storing the robot needs of its order; the seeds go to the learner.
                let head = RobotOrder {
                    seeds: Vec::new(),
                    life: order.life.clone(),
                    genome: order.genome.clone(),
                    ..order
                };
                let report = live(
                    order,
                    sc,
                    ctx.pool.clone(),
                    ctx.shutdown.clone(),
                    trials_done,
                )
                .await;
                (slot, report.map(|r| (head, parent, r)))
            });
        }
        let mut cancelled = false;
        while let Some(joined) = actors.join_next().await {
            let (slot, outcome) = joined.map_err(|e| EvolveError::Actor(e.to_string()))?;
            match outcome {
                Some((order, parent, report)) => {
                    let parent = parent.map(|k| &parents[k]);
                    let member = ctx
                        .lineage
                        .store_robot(ctx.run_id, &order, report, parent, heritage)
                        .await?;
                    members[slot] = Some(member);
                    progress.robots_done.fetch_add(1, Ordering::Relaxed);
                    progress.robot_stored(run_id);
                }
                None => cancelled = true,
            }
        }
        if cancelled || ctx.shutdown.is_requested() {
            return Ok(false);
        }
        let members: Vec<Member> = members
            .into_iter()
            .map(|m| m.expect("every slot is filled"))
            .collect();
        let timing = (computed > 0).then(|| (started.elapsed(), computed));
        ctx.lineage
            .finish_generation(run_id, generation, &members, timing)
            .await?;
        progress.generations_done.fetch_add(1, Ordering::Relaxed);
        parents = Arc::new(members);
    }
    Ok(true)
}

//! One robot's learning state (actor, critic, target, Adam moments, replay buffer, random
//! streams) and the episode controller that turns its control steps into transitions and
//! learns from them (the module docs of [`super`] give the algorithm).

use super::{Actor, ActorScratch, BatchDraw, Critic, CriticScratch, DdpgConfig, Optimise, Replay};
use crate::episode::{ControlStep, Controller};
use crate::learn::nn::{Adam, clip_grad_norm};
use crate::seed;
use rand_chacha::ChaCha8Rng;

/// The learning state of one robot: actor, critic and target, their Adam moments, the replay
/// buffer, the random streams and every work buffer, all allocated once.
#[derive(Clone, Debug)]
pub struct Agent {
    n_act: usize,
    inputs: usize,
    gamma: f32,
    tau: f32,
    clip: f32,
    noise: f64,
    batch: usize,
    critic_updates: usize,
    actor_updates: usize,
    batch_draw: BatchDraw,
    /// Minibatches drawn so far (what `batch_draw` changes).
    batches_drawn: u64,
    actor: Actor,
    critic: Critic,
    optimise: Optimise,
    /// The actor's parameters: the genome, in `f32`.
    g: Vec<f32>,
    /// With [`Optimise::Weights`]: the decoded parameters Adam steps on (`g` is re-encoded
    /// from them) and each one's decode scale; empty otherwise.
    w: Vec<f32>,
    w_scale: Vec<f32>,
    /// Adam over `g`, or over `w` with [`Optimise::Weights`].
    g_adam: Adam,
    g_grad: Vec<f32>,
    q: Vec<f32>,
    q_target: Vec<f32>,
    q_adam: Adam,
    q_grad: Vec<f32>,
    replay: Replay,
    sample_rng: ChaCha8Rng,
    noise_rng: ChaCha8Rng,
    idx: Vec<usize>,
    bs: Vec<f32>,
    ba: Vec<f32>,
    br: Vec<f32>,
    bs2: Vec<f32>,
    y: Vec<f32>,
    da: Vec<f32>,
    cw: CriticScratch,
    aw: ActorScratch,
}

impl Agent {
    /// A fresh agent whose actor starts at `genome` (already checked) and whose critic is
    /// initialised from `rng_seed`'s stream.
    pub fn new(
        config: &DdpgConfig,
        n_act: usize,
        inputs: usize,
        genome: &[f64],
        rng_seed: u64,
    ) -> Agent {
        let actor = Actor { inputs };
        let d_obs = n_act * inputs;
        let critic = Critic { d_obs, n_act };
        let q = critic.init(&mut seed::rng(seed::child(rng_seed, 0)));
        let b = config.batch.min(config.buffer);
        let p = actor.param_count();
        let g: Vec<f32> = genome.iter().map(|&x| x as f32).collect();
        let (w, w_scale) = match config.optimise {
            Optimise::Genome => (Vec::new(), Vec::new()),
            Optimise::Weights => {
                let scale = actor.scales();
                (g.iter().zip(&scale).map(|(x, s)| x * s).collect(), scale)
            }
        };
        Agent {
            n_act,
            inputs,
            gamma: config.gamma as f32,
            tau: config.tau as f32,
            clip: config.clip as f32,
            noise: config.noise,
            batch: b,
            critic_updates: config.critic_updates,
            actor_updates: config.actor_updates,
            batch_draw: config.batch_draw,
            batches_drawn: 0,
            actor,
            critic,
            optimise: config.optimise,
            g,
            w,
            w_scale,
            g_adam: Adam::new(p, config.lr as f32),
            g_grad: vec![0.0; p],
            q_target: q.clone(),
            q_adam: Adam::new(q.len(), config.lr as f32),
            q_grad: vec![0.0; q.len()],
            q,
            replay: Replay::new(config.buffer, d_obs, n_act),
            sample_rng: seed::rng(seed::child(rng_seed, 1)),
            noise_rng: seed::rng(seed::child(rng_seed, 2)),
            idx: Vec::with_capacity(b),
            bs: vec![0.0; b * d_obs],
            ba: vec![0.0; b * n_act],
            br: vec![0.0; b],
            bs2: vec![0.0; b * d_obs],
            y: vec![0.0; b],
            da: vec![0.0; b * n_act],
            cw: CriticScratch::new(b),
            aw: ActorScratch::new(actor, b * n_act),
        }
    }

    /// The actor's parameters (the genome) in `f32`.
    pub fn genome(&self) -> &[f32] {
        &self.g
    }

    /// The genome as stored in trials.
    pub fn genome_f64(&self) -> Vec<f64> {
        self.g.iter().map(|&x| x as f64).collect()
    }

    /// The replay buffer.
    pub fn replay(&self) -> &Replay {
        &self.replay
    }

    /// Raw actions `a ∈ [0, 1]` for one control step (with exploration noise if configured).
    pub fn act(&mut self, obs: &[f32], a: &mut [f32]) {
        self.actor.act(&self.g, obs, a);
        if self.noise > 0.0 {
            for x in a.iter_mut() {
                let n = seed::standard_normal(&mut self.noise_rng) * self.noise;
                *x = (*x as f64 + n).clamp(0.0, 1.0) as f32;
            }
        }
    }

    /// Stores a transition without learning from it (benchmarks fill the buffer this way).
    pub fn remember(&mut self, s: &[f32], a: &[f32], r: f32, s2: &[f32]) {
        self.replay.push(s, a, r, s2);
    }

    /// Stores a transition, then runs the configured critic and actor steps, each on a fresh
    /// minibatch or all on one (see [`BatchDraw`]).
    pub fn observe(&mut self, s: &[f32], a: &[f32], r: f32, s2: &[f32]) {
        self.replay.push(s, a, r, s2);
        match self.batch_draw {
            BatchDraw::PerUpdate => {
                for _ in 0..self.critic_updates {
                    self.critic_step();
                }
                for _ in 0..self.actor_updates {
                    self.actor_step();
                }
            }
            BatchDraw::PerTransition => {
                let b = self.draw_batch();
                for _ in 0..self.critic_updates {
                    self.critic_update(b);
                }
                for _ in 0..self.actor_updates {
                    self.actor_update(b);
                }
            }
        }
    }

    /// Minibatches drawn from the replay buffer so far.
    pub fn batches_drawn(&self) -> u64 {
        self.batches_drawn
    }

    fn batch_size(&self) -> usize {
        self.batch.min(self.replay.len())
    }

    /// Samples a minibatch and gathers all of it (s, a, r, s′); returns its size.
    fn draw_batch(&mut self) -> usize {
        let b = self.batch_size();
        self.replay.sample(&mut self.sample_rng, b, &mut self.idx);
        self.batches_drawn += 1;
        self.replay.gather(
            &self.idx,
            &mut self.bs,
            &mut self.ba,
            &mut self.br,
            &mut self.bs2,
        );
        b
    }

    /// One critic step on a fresh batch: TD targets from the target critic and the current
    /// actor, an Adam step on the clipped MSE gradient, a soft target update. Returns the loss.
    pub fn critic_step(&mut self) -> f32 {
        let b = self.draw_batch();
        self.critic_update(b)
    }

    /// The critic step on the batch already gathered (size `b`).
    fn critic_update(&mut self, b: usize) -> f32 {
        let n = self.n_act;
        // Next actions from the current actor, then the target critic's value of them.
        self.actor.forward(&self.g, &self.bs2, b * n, &mut self.aw);
        self.critic
            .forward(&self.q_target, &self.bs2, &self.aw.a, b, &mut self.cw);
        for ((y, &r), &q2) in self.y[..b].iter_mut().zip(&self.br).zip(&self.cw.q) {
            *y = r + self.gamma * q2;
        }
        let loss = self.critic.loss_grad(
            &self.q,
            &self.bs,
            &self.ba,
            &self.y,
            b,
            &mut self.cw,
            &mut self.q_grad,
        );
        clip_grad_norm(&mut self.q_grad, self.clip);
        self.q_adam.step(&mut self.q, &self.q_grad);
        crate::learn::nn::soft_update(&mut self.q_target, &self.q, self.tau);
        loss
    }

    /// The actor loss `−mean Q(s, π(s))` of the batch in `bs` (size `b`) and its gradient in
    /// `g_grad`: with respect to the genome, or to the decoded weights with
    /// [`Optimise::Weights`].
    fn actor_loss_grad(&mut self, b: usize) -> f32 {
        let rows = b * self.n_act;
        self.actor.forward(&self.g, &self.bs, rows, &mut self.aw);
        self.critic
            .forward(&self.q, &self.bs, &self.aw.a, b, &mut self.cw);
        let loss = -self.cw.q[..b].iter().sum::<f32>() / b as f32;
        self.cw.dq[..b].fill(-1.0 / b as f32);
        self.critic
            .backward(&self.q, &self.bs, &self.aw.a, b, &mut self.cw, None);
        self.critic.action_grad(&self.q, b, &self.cw, &mut self.da);
        match self.optimise {
            Optimise::Genome => {
                self.actor
                    .backward(&self.bs, rows, &self.da, &mut self.aw, &mut self.g_grad)
            }
            Optimise::Weights => self.actor.backward_decoded(
                &self.bs,
                rows,
                &self.da,
                &mut self.aw,
                &mut self.g_grad,
            ),
        }
        loss
    }

    /// One actor step on a fresh batch: Adam on the clipped gradient of `−mean Q(s, π(s))`,
    /// then the parameters are clamped to their box. Returns the loss before the step.
    pub fn actor_step(&mut self) -> f32 {
        let b = self.batch_size();
        self.replay.sample(&mut self.sample_rng, b, &mut self.idx);
        self.batches_drawn += 1;
        self.replay.gather_s(&self.idx, &mut self.bs);
        self.actor_update(b)
    }

    /// The actor step on the batch already in `bs`: on the genome, or on the decoded weights
    /// with the genome re-encoded from them (see [`Optimise`]).
    fn actor_update(&mut self, b: usize) -> f32 {
        let loss = self.actor_loss_grad(b);
        match self.optimise {
            Optimise::Genome => {
                clip_grad_norm(&mut self.g_grad, self.clip);
                self.g_adam.step(&mut self.g, &self.g_grad);
                for x in &mut self.g {
                    *x = x.clamp(-1.0, 1.0);
                }
            }
            Optimise::Weights => {
                clip_grad_norm(&mut self.g_grad, self.clip);
                self.g_adam.step(&mut self.w, &self.g_grad);
                for ((w, g), &s) in self.w.iter_mut().zip(&mut self.g).zip(&self.w_scale) {
                    *w = w.clamp(-s, s);
                    *g = (*w / s).clamp(-1.0, 1.0);
                }
            }
        }
        loss
    }
}

/// The episode controller that learns: it turns control steps into transitions.
pub struct LearningController<'a> {
    agent: &'a mut Agent,
    /// `ddpg.transition_steps`: close a transition this many steps after its action.
    transition_steps: Option<usize>,
    s: Vec<f32>,
    a: Vec<f32>,
    progress: f64,
    open: bool,
}

impl<'a> LearningController<'a> {
    /// A controller that learns with `agent` during one episode, closing each transition at
    /// the next control step (`transition_steps = None`) or that many steps after its action.
    pub fn new(agent: &'a mut Agent, transition_steps: Option<usize>) -> LearningController<'a> {
        let (n, i) = (agent.n_act, agent.inputs);
        LearningController {
            agent,
            transition_steps,
            s: vec![0.0; n * i],
            a: vec![0.0; n],
            progress: 0.0,
            open: false,
        }
    }

    /// Closes the open transition with reward `10·Δprogress` and next state `step.obs`, and
    /// learns from it.
    fn close(&mut self, step: &ControlStep<'_>) {
        if self.open {
            let r = (10.0 * (step.progress - self.progress)) as f32;
            self.agent.observe(&self.s, &self.a, r, step.obs);
            self.open = false;
        }
    }
}

impl Controller for LearningController<'_> {
    fn reading_after(&self) -> Option<usize> {
        self.transition_steps
    }

    /// `transition_steps` after an action: the transition closes here; the action is held
    /// until the next control step, where no transition is open any more.
    fn read(&mut self, step: &ControlStep<'_>) {
        self.close(step);
    }

    fn control(&mut self, step: &ControlStep<'_>, actions: &mut [f32]) {
        assert_eq!(
            (step.n_act, step.inputs),
            (self.agent.n_act, self.agent.inputs),
            "the episode's robot does not match the DDPG learner's shape"
        );
        // Still open: the whole control period (or a shorter last one) has passed.
        self.close(step);
        if step.last {
            self.open = false;
            return;
        }
        self.agent.act(step.obs, &mut self.a);
        for (u, &a) in actions.iter_mut().zip(&self.a) {
            *u = Actor::action_of(a);
        }
        self.s.copy_from_slice(step.obs);
        self.progress = step.progress;
        self.open = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brain::{INPUTS, param_count};
    use crate::episode;
    use crate::learn::ddpg::{actor, critic};
    use rand::{RngExt, SeedableRng};

    /// The actor's decoded parameters (genome × each tensor's scale), what a step is
    /// compared in.
    pub(super) fn decoded(a: &Agent) -> Vec<f64> {
        a.g.iter()
            .zip(&a.actor.scales())
            .map(|(&x, &s)| (x * s) as f64)
            .collect()
    }

    fn agent(n_act: usize, config: &DdpgConfig, seed: u64) -> Agent {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let g: Vec<f64> = (0..param_count(INPUTS))
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        Agent::new(config, n_act, INPUTS, &g, seed)
    }

    fn fill(a: &mut Agent, k: usize, seed: u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let d = a.n_act * a.inputs;
        for _ in 0..k {
            let s: Vec<f32> = (0..d).map(|_| rng.random_range(-1.0..1.0)).collect();
            let s2: Vec<f32> = (0..d).map(|_| rng.random_range(-1.0..1.0)).collect();
            let act: Vec<f32> = (0..a.n_act).map(|_| rng.random_range(0.0..1.0)).collect();
            a.replay.push(&s, &act, rng.random_range(-1.0..1.0), &s2);
        }
    }

    #[test]
    fn actor_gradient_through_the_critic_matches_finite_differences() {
        let config = DdpgConfig {
            batch: 5,
            ..DdpgConfig::default()
        };
        let mut a = agent(3, &config, 11);
        // Shrink the genome so the sigmoids are not saturated and the gradient is not tiny.
        for x in &mut a.g {
            *x *= 0.2;
        }
        // Larger critic weights so the ReLUs are mixed.
        for x in &mut a.q {
            *x *= 3.0;
        }
        fill(&mut a, 5, 12);
        let b = 5;
        a.replay.sample(&mut a.sample_rng, b, &mut a.idx);
        a.replay.gather_s(&a.idx, &mut a.bs);
        a.actor_loss_grad(b);
        let grad = a.g_grad.clone();
        let f64s = |x: &[f32]| x.iter().map(|&v| v as f64).collect::<Vec<f64>>();
        let (q64, s64) = (f64s(&a.q), f64s(&a.bs));
        let loss = |g: &[f64]| {
            let acts = actor::reference::act(&a.actor, g, &s64, b * a.n_act);
            let q = critic::reference::q(&a.critic, &q64, &s64, &acts, b);
            -q.iter().sum::<f64>() / b as f64
        };
        let scale = grad.iter().fold(0.0f64, |m, v| m.max(v.abs() as f64));
        assert!(scale > 1e-6, "{scale}");
        let h = 1e-6;
        let g0 = f64s(&a.g);
        for i in 0..grad.len() {
            let mut g = g0.clone();
            g[i] += h;
            let up = loss(&g);
            g[i] -= 2.0 * h;
            let fd = (up - loss(&g)) / (2.0 * h);
            // f32 analytic vs f64 central difference: see critic::tests::close.
            let err = (grad[i] as f64 - fd).abs();
            assert!(
                err <= 1e-3 * fd.abs() + 1e-4 * scale,
                "gene {i}: {} vs {fd}",
                grad[i]
            );
        }
    }

    #[test]
    fn actor_steps_keep_the_genome_in_the_box() {
        // A huge learning rate drives genes against the walls.
        let config = DdpgConfig {
            lr: 0.5,
            ..DdpgConfig::default()
        };
        let mut a = agent(2, &config, 21);
        fill(&mut a, 100, 22);
        let mut at_wall = 0;
        for _ in 0..30 {
            a.actor_step();
            assert!(a.g.iter().all(|x| (-1.0..=1.0).contains(x)));
            at_wall = a.g.iter().filter(|x| x.abs() == 1.0).count();
        }
        assert!(
            at_wall > 0,
            "the test must actually push genes out of the box"
        );
    }

    #[test]
    fn one_adam_step_moves_each_decoded_tensor_by_its_scale_or_by_lr() {
        use crate::brain::HIDDEN;
        let lr = 1e-4;
        // Per tensor (hidden weights, hidden biases, output weights, output bias): the decoded
        // step of Adam's first step, which is ±lr per coordinate in the space it steps on.
        let cases = [
            (Optimise::Genome, [lr, 0.1 * lr, 2.0 * lr, lr]),
            (Optimise::Weights, [lr; 4]),
        ];
        for (optimise, want) in cases {
            let config = DdpgConfig {
                optimise,
                ..DdpgConfig::default()
            };
            let mut rng = ChaCha8Rng::seed_from_u64(61);
            // Away from the walls, so the clamp does not cut a step.
            let g: Vec<f64> = (0..param_count(INPUTS))
                .map(|_| rng.random_range(-0.5..0.5))
                .collect();
            let mut a = Agent::new(&config, 3, INPUTS, &g, 61);
            fill(&mut a, 100, 62);
            let before = decoded(&a);
            a.actor_step();
            let after = decoded(&a);
            let b1 = HIDDEN * INPUTS;
            let tensor = |i: usize| match i {
                i if i < b1 => 0,
                i if i < b1 + HIDDEN => 1,
                i if i < b1 + 2 * HIDDEN => 2,
                _ => 3,
            };
            let mut checked = [0usize; 4];
            for i in 0..g.len() {
                // Coordinates with a real gradient (a dead ReLU unit gives none); above 1e-6 Adam's
                // ε = 1e-8 shortens the step by under 1 %.
                if a.g_grad[i].abs() < 1e-6 {
                    continue;
                }
                let t = tensor(i);
                let step = (after[i] - before[i]).abs();
                assert!(
                    (step - want[t]).abs() < 0.02 * want[t],
                    "{optimise:?}: parameter {i} (tensor {t}) moved {step}, expected {}",
                    want[t]
                );
                checked[t] += 1;
            }
            assert!(checked.iter().all(|&n| n > 0), "{optimise:?}: {checked:?}");
            if optimise == Optimise::Weights {
                // The genome is the re-encoded weights, inside its box.
                for ((&w, &x), &s) in a.w.iter().zip(&a.g).zip(&a.actor.scales()) {
                    assert!((w / s - x).abs() <= 1e-6 && (-1.0..=1.0).contains(&x));
                }
            }
        }
    }

    #[test]
    fn weights_mode_clamps_each_tensor_to_its_decoded_range() {
        let config = DdpgConfig {
            lr: 0.5,
            optimise: Optimise::Weights,
            ..DdpgConfig::default()
        };
        let mut a = agent(2, &config, 21);
        fill(&mut a, 100, 22);
        for _ in 0..30 {
            a.actor_step();
        }
        let scales = a.actor.scales();
        let mut at_wall = 0;
        for ((&w, &x), &s) in a.w.iter().zip(&a.g).zip(&scales) {
            assert!((-s..=s).contains(&w), "{w} outside ±{s}");
            assert!((-1.0..=1.0).contains(&x));
            at_wall += (w.abs() == s) as usize;
        }
        assert!(
            at_wall > 0,
            "the test must push weights against their range"
        );
    }

    #[test]
    fn per_transition_draws_one_batch_per_transition_and_per_update_six() {
        let obs = vec![0.1f32; 2 * INPUTS];
        for (batch_draw, per_transition) in
            [(BatchDraw::PerUpdate, 6), (BatchDraw::PerTransition, 1)]
        {
            let config = DdpgConfig {
                batch_draw,
                ..DdpgConfig::default()
            };
            let mut a = agent(2, &config, 71);
            fill(&mut a, 100, 72);
            for k in 1..=3 {
                a.observe(&obs, &[0.5, 0.5], 0.1, &obs);
                assert_eq!(a.batches_drawn(), k * per_transition, "{batch_draw:?}");
            }
        }
        // With one update per transition there is one batch either way: the same learning,
        // bit for bit, so the field changes nothing but how often a batch is drawn.
        let one = |batch_draw| {
            let config = DdpgConfig {
                batch_draw,
                critic_updates: 1,
                actor_updates: 0,
                ..DdpgConfig::default()
            };
            let mut a = agent(2, &config, 73);
            fill(&mut a, 100, 74);
            for _ in 0..4 {
                a.observe(&obs, &[0.5, 0.5], 0.1, &obs);
            }
            a.q
        };
        assert_eq!(one(BatchDraw::PerUpdate), one(BatchDraw::PerTransition));
        // With the default 5 + 1 updates the two differ.
        let five = |batch_draw| {
            let config = DdpgConfig {
                batch_draw,
                ..DdpgConfig::default()
            };
            let mut a = agent(2, &config, 75);
            fill(&mut a, 100, 76);
            a.observe(&obs, &[0.5, 0.5], 0.1, &obs);
            (a.q, a.g)
        };
        let (fresh, shared) = (five(BatchDraw::PerUpdate), five(BatchDraw::PerTransition));
        assert_ne!(fresh.0, shared.0);
        assert_ne!(fresh.1, shared.1);
    }

    /// The transitions a learning episode stores with `transition_steps`, beside the
    /// progress and observations after every step of the same episode (lr 0: the actor does
    /// not change, so a fixed brain drives the very same motion).
    fn transitions(
        k: Option<usize>,
        steps: usize,
    ) -> (Vec<f32>, Vec<f32>, Vec<f64>, Vec<Vec<f32>>) {
        use crate::body::Body;
        use crate::brain::Brain;
        use crate::episode::EpisodeSpec;
        use crate::terrain::Terrain;
        use crate::world::VOXEL;
        let body = Body::parse("00000/00000/03330/01010/01010").unwrap();
        let spec = EpisodeSpec {
            steps,
            ..EpisodeSpec::default()
        };
        let config = DdpgConfig {
            lr: 0.0,
            transition_steps: k,
            ..DdpgConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(81);
        let g: Vec<f64> = (0..param_count(INPUTS))
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let n = body.actuators().len();
        let mut a = Agent::new(&config, n, INPUTS, &g, 81);
        let mut c = LearningController::new(&mut a, k);
        episode::run(&body, &Terrain::Flat, &spec, &mut c, None);
        let len = a.replay.len();
        let (d, m) = (n * INPUTS, n);
        let (mut s, mut act, mut r, mut s2) = (
            vec![0.0; len * d],
            vec![0.0; len * m],
            vec![0.0; len],
            vec![0.0; len * d],
        );
        let idx: Vec<usize> = (0..len).collect();
        a.replay.gather(&idx, &mut s, &mut act, &mut r, &mut s2);
        // The same episode watched step by step.
        let mut x0 = None;
        let mut progress = Vec::new();
        let mut obs = Vec::new();
        let opts = spec.sense_options();
        let mut watch = |w: &crate::world::World| {
            let x0 = *x0.get_or_insert(w.mean_x());
            progress.push((w.mean_x() - x0) / VOXEL as f64);
            let mut o = vec![0.0; d];
            w.sense(opts, &mut o);
            obs.push(o);
        };
        let mut brain = Brain::decode(&g, INPUTS).unwrap();
        episode::run(&body, &Terrain::Flat, &spec, &mut brain, Some(&mut watch));
        (r, s2, progress, obs)
    }

    #[test]
    fn transition_steps_sets_the_reward_window_and_the_next_state() {
        for (k, window) in [(None, 5), (Some(5), 5), (Some(4), 4), (Some(1), 1)] {
            let (r, s2, progress, obs) = transitions(k, 40);
            // One transition per control step either way.
            assert_eq!(r.len(), 8, "{k:?}");
            let d = obs[0].len();
            for j in 0..8 {
                // progress[t] and obs[t] are after t steps; the action of transition j is
                // set at step 5j.
                let (t0, t1) = (5 * j, 5 * j + window);
                let want = (10.0 * (progress[t1] - progress[t0])) as f32;
                assert!(
                    (r[j] - want).abs() <= 1e-6 * want.abs().max(1e-3),
                    "{k:?} transition {j}: reward {} vs {want}",
                    r[j]
                );
                assert_eq!(
                    &s2[j * d..(j + 1) * d],
                    &obs[t1][..],
                    "{k:?} transition {j}: s'"
                );
            }
        }
        // The default and the full period are the same thing, bit for bit.
        assert_eq!(transitions(None, 40).0, transitions(Some(5), 40).0);
    }

    #[test]
    fn critic_steps_reduce_the_td_error_on_a_fixed_buffer() {
        let config = DdpgConfig {
            lr: 1e-3,
            gamma: 0.0, // targets are the rewards: plain regression
            batch: 32,
            ..DdpgConfig::default()
        };
        let mut a = agent(2, &config, 31);
        fill(&mut a, 32, 32);
        let first = a.critic_step();
        let mut last = first;
        for _ in 0..300 {
            last = a.critic_step();
        }
        assert!(last < 0.2 * first, "{first} → {last}");
    }

    #[test]
    fn the_same_seed_gives_the_same_updates() {
        let config = DdpgConfig::default();
        let mut a = agent(3, &config, 41);
        let mut b = agent(3, &config, 41);
        fill(&mut a, 80, 42);
        fill(&mut b, 80, 42);
        for _ in 0..5 {
            assert_eq!(a.critic_step().to_bits(), b.critic_step().to_bits());
            assert_eq!(a.actor_step().to_bits(), b.actor_step().to_bits());
        }
        assert_eq!(a.g, b.g);
        assert_eq!(a.q, b.q);
        let mut c = agent(3, &config, 43);
        fill(&mut c, 80, 42);
        assert_ne!(a.q_target, c.q_target);
    }

    #[test]
    fn noise_perturbs_actions_within_range_and_zero_noise_does_not() {
        let mut quiet = agent(4, &DdpgConfig::default(), 51);
        let mut noisy = agent(
            4,
            &DdpgConfig {
                noise: 0.3,
                ..DdpgConfig::default()
            },
            51,
        );
        let obs = vec![0.3f32; 4 * INPUTS];
        let (mut a, mut b) = (vec![0.0; 4], vec![0.0; 4]);
        quiet.act(&obs, &mut a);
        let mut plain = vec![0.0; 4];
        quiet.actor.act(&quiet.g, &obs, &mut plain);
        assert_eq!(a, plain);
        noisy.act(&obs, &mut b);
        assert_ne!(a, b);
        assert!(b.iter().all(|x| (0.0..=1.0).contains(x)));
    }
}

/// lamarck's DDPG under the authors'-code profile against the authors' own `DDPG` class
/// (egedebruin/evogym-bayesian-optimization, branch alife2026,
/// `reinforcement_learning/ddpg.py`): the same update, 40 transitions of 5 critic steps and
/// one actor step each, to float rounding. The agent takes its DDPG fields from the profile
/// itself (`optimise = "weights"`, `batch_draw = "per-transition"`; `transition_steps = 4`
/// acts in the controller, not in `observe`, and rests on
/// `transition_steps_sets_the_reward_window_and_the_next_state`).
///
/// Initial genome, critic and transitions are formulas both sides compute (exactly: integer
/// hashing and IEEE basic operations, no `sin`); `tests/data/ddpg/authors_update.json` holds
/// what their class ends at, written by `scripts/calibration/ddpg-audit/reference.py`, whose
/// docstring gives the formulas and how their tensors map to lamarck's flat vectors.
///
/// Sampling: with at most 64 transitions in the buffer every batch is the whole buffer
/// (`batch_size = min(64, len)`, and a full-size `Replay::sample` is a permutation of every
/// slot), as in their `random.sample(buffer, min(64, len(buffer)))`. Only the order within a
/// batch is random on either side, and it enters through float summation order alone (the
/// batch sums of the gradients and the loss): the fixture's `order_spread` measures that on
/// their side, and the test runs lamarck with two sampling seeds.
#[cfg(test)]
mod authors_update {
    use super::tests::decoded;
    use super::*;
    use crate::brain::{HIDDEN, INPUTS};
    use crate::learn::LearnerSpec;
    use crate::scenario::Scenario;
    use serde::Deserialize;

    const FIXTURE: &str = include_str!("../../../tests/data/ddpg/authors_update.json");

    /// Relative difference allowed. Their own result moves by 2-7e-7 of the update with the
    /// batch order alone (`order_spread`), the audit of session 10 measured ~1e-6 between the
    /// two implementations, and a changed field (τ, γ, critic steps, clip, optimise) moves it
    /// by 1e-2 or more (`a_changed_field_shows`).
    const REL: f64 = 1e-4;

    #[derive(Deserialize)]
    struct Fixture {
        n_act: usize,
        inputs: usize,
        transitions: usize,
        lr: f64,
        gamma: f64,
        tau: f64,
        critic_updates: usize,
        critic_stride: usize,
        order_spread: Spread,
        actor: Vec<f64>,
        critic: Net,
        target: Net,
    }

    #[derive(Deserialize)]
    struct Spread {
        critic: f64,
        target: f64,
        actor: f64,
    }

    /// A critic's final parameters: every `critic_stride`-th flat value and the last one
    /// (b3), and each tensor's L2 norm and L2 distance from its initial value.
    #[derive(Deserialize)]
    struct Net {
        values: Vec<f64>,
        norms: Vec<f64>,
        moved: Vec<f64>,
    }

    /// `u(stream, k) ∈ [0, 1)`, exact in f64 (reference.py's `u`; `seed::mix` is its splitmix64).
    fn u(stream: u64, k: usize) -> f64 {
        (crate::seed::mix((stream << 32) + k as u64) >> 11) as f64 * 2f64.powi(-53)
    }

    /// reference.py's `U`: `float32(lo + (hi − lo)·u)`.
    fn uni(stream: u64, k: usize, lo: f64, hi: f64) -> f32 {
        (lo + (hi - lo) * u(stream, k)) as f32
    }

    /// The critic's tensors as flat ranges: W1, b1, W2, b2, w3, b3 (from the critic's own
    /// layout).
    fn tensors(c: &Critic) -> Vec<std::ops::Range<usize>> {
        let o = c.offsets();
        (0..o.len())
            .map(|j| o[j]..o.get(j + 1).copied().unwrap_or(c.param_count()))
            .collect()
    }

    /// The formula critic: weights U(±0.1), biases U(±0.01), stream 2, in flat order.
    fn critic_init(c: &Critic) -> Vec<f32> {
        let mut q = Vec::new();
        for (j, t) in tensors(c).into_iter().enumerate() {
            let r = if j % 2 == 1 { 0.01 } else { 0.1 };
            q.extend(t.map(|k| uni(2, k, -r, r)));
        }
        q
    }

    /// The DDPG configuration an `authors-code` scenario resolves for an RL condition, through
    /// the scenario's own resolver (profile over defaults).
    fn profile_config() -> DdpgConfig {
        let text = "profile = \"authors-code\"\nname = \"authors-update\"\nseed = 1\n\n\
                    [[condition]]\nlearner = \"rl\"\ninheritance = \"darwinian\"\n\
                    environment = \"bidirectional\"\n";
        let scenario = Scenario::parse(text, "authors_update").unwrap();
        let LearnerSpec::Rl(c) = scenario.learner_for(&scenario.conditions[0]) else {
            panic!("an rl condition resolves to DDPG");
        };
        assert_eq!(
            (c.optimise, c.batch_draw, c.transition_steps),
            (Optimise::Weights, BatchDraw::PerTransition, Some(4)),
            "the profile's DDPG fields changed: regenerate or rethink the reference"
        );
        c
    }

    /// Relative differences of one run from the fixture: actor, critic subset, target subset,
    /// and the worst of the critic's and target's tensor norms and distances moved.
    struct Diff {
        actor: f64,
        critic: f64,
        target: f64,
        norms: f64,
    }

    fn run(f: &Fixture, config: &DdpgConfig, rng_seed: u64) -> Diff {
        let (m, i) = (f.n_act, f.inputs);
        let d = m * i;
        let genome: Vec<f64> = (0..crate::brain::param_count(i))
            .map(|k| uni(1, k, -1.0, 1.0) as f64)
            .collect();
        let mut a = Agent::new(config, m, i, &genome, rng_seed);
        let q0 = critic_init(&a.critic);
        assert_eq!(q0.len(), a.critic.param_count());
        a.q.copy_from_slice(&q0);
        a.q_target.copy_from_slice(&q0);
        let actor0 = decoded(&a);
        for t in 0..f.transitions {
            let s: Vec<f32> = (0..d).map(|k| uni(3, d * t + k, -1.0, 1.0)).collect();
            let s2: Vec<f32> = (0..d).map(|k| uni(4, d * t + k, -1.0, 1.0)).collect();
            let act: Vec<f32> = (0..m).map(|k| uni(5, m * t + k, 0.0, 1.0)).collect();
            let amp = if t < 20 { 0.3 } else { 4.0 };
            let r = (amp * (2.0 * u(6, t) - 1.0)) as f32;
            a.observe(&s, &act, r, &s2);
        }
        if config.batch_draw == BatchDraw::PerTransition {
            assert_eq!(a.batches_drawn(), f.transitions as u64);
        }
        // ‖got − want‖ / ‖want − init‖: the difference relative to how far their update moved.
        let rel = |got: &[f64], want: &[f64], init: &[f64]| {
            let d2 = |x: &[f64], y: &[f64]| {
                x.iter()
                    .zip(y)
                    .map(|(p, q)| (p - q).powi(2))
                    .sum::<f64>()
                    .sqrt()
            };
            d2(got, want) / d2(want, init)
        };
        let subset = |q: &[f32]| -> Vec<f64> {
            let mut v: Vec<f64> = q
                .iter()
                .step_by(f.critic_stride)
                .map(|&x| x as f64)
                .collect();
            v.push(*q.last().unwrap() as f64);
            v
        };
        let init = subset(&q0);
        let mut norms = 0.0f64;
        for (q, net) in [(&a.q, &f.critic), (&a.q_target, &f.target)] {
            for (j, t) in tensors(&a.critic).into_iter().enumerate() {
                let norm = q[t.clone()]
                    .iter()
                    .map(|&x| (x as f64).powi(2))
                    .sum::<f64>();
                let moved = q[t.clone()]
                    .iter()
                    .zip(&q0[t])
                    .map(|(&x, &x0)| (x as f64 - x0 as f64).powi(2))
                    .sum::<f64>();
                norms = norms
                    .max((norm.sqrt() - net.norms[j]).abs() / net.norms[j])
                    .max((moved.sqrt() - net.moved[j]).abs() / net.moved[j]);
            }
        }
        assert_eq!(init.len(), f.critic.values.len());
        Diff {
            actor: rel(&decoded(&a), &f.actor, &actor0),
            critic: rel(&subset(&a.q), &f.critic.values, &init),
            target: rel(&subset(&a.q_target), &f.target.values, &init),
            norms,
        }
    }

    fn fixture() -> Fixture {
        let f: Fixture = serde_json::from_str(FIXTURE).unwrap();
        assert_eq!((f.n_act, f.inputs), (2, INPUTS));
        assert_eq!(f.actor.len(), crate::brain::param_count(INPUTS));
        assert_eq!(f.actor.len(), HIDDEN * INPUTS + 2 * HIDDEN + 1);
        assert!(f.transitions <= 64, "every batch must be the whole buffer");
        f
    }

    #[test]
    fn authors_ddpg_update() {
        let f = fixture();
        let config = profile_config();
        assert_eq!(
            (config.lr, config.gamma, config.tau, config.critic_updates),
            (f.lr, f.gamma, f.tau, f.critic_updates)
        );
        assert_eq!(
            (config.batch, config.actor_updates, config.clip),
            (64, 1, 1.0)
        );
        let spread = &f.order_spread;
        eprintln!(
            "authors' own order spread: critic {:.1e} target {:.1e} actor {:.1e}",
            spread.critic, spread.target, spread.actor
        );
        // Two sampling seeds, and a fresh batch for every step: with the whole buffer in every
        // batch these differ in batch order only, so all stay within rounding.
        let per_update = DdpgConfig {
            batch_draw: BatchDraw::PerUpdate,
            ..config.clone()
        };
        for (what, config, rng_seed) in [
            ("seed 1", &config, 1),
            ("seed 2", &config, 2),
            ("seed 1, per-update batches", &per_update, 1),
        ] {
            let d = run(&f, config, rng_seed);
            eprintln!(
                "{what}: critic {:.1e} target {:.1e} actor {:.1e} norms {:.1e}",
                d.critic, d.target, d.actor, d.norms
            );
            for (part, x) in [
                ("critic", d.critic),
                ("target", d.target),
                ("actor", d.actor),
                ("norms", d.norms),
            ] {
                assert!(x < REL, "{what}: {part} differs by {x:e} (bound {REL:e})");
            }
        }
    }

    /// A named change of the profile's DDPG fields.
    type Change = (&'static str, fn(&mut DdpgConfig));

    /// The reference tells a changed update apart: each field the profile or SPEC sets,
    /// changed on its own, moves critic, target or actor by far more than [`REL`].
    #[test]
    fn a_changed_field_shows() {
        let f = fixture();
        let base = profile_config();
        let changes: [Change; 5] = [
            ("tau 0.005", |c| c.tau = 0.005),
            ("gamma 0.99", |c| c.gamma = 0.99),
            ("4 critic steps", |c| c.critic_updates = 4),
            ("no clip", |c| c.clip = 1e9),
            ("optimise genome", |c| c.optimise = Optimise::Genome),
        ];
        for (what, change) in changes {
            let mut c = base.clone();
            change(&mut c);
            let d = run(&f, &c, 1);
            eprintln!(
                "{what}: critic {:.1e} target {:.1e} actor {:.1e} norms {:.1e}",
                d.critic, d.target, d.actor, d.norms
            );
            let worst = d.critic.max(d.target).max(d.actor).max(d.norms);
            assert!(worst > 100.0 * REL, "{what}: only {worst:e}");
        }
    }
}

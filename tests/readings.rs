//! The two readings of the study (issue 11): each reading field changes what it should and
//! nothing else, the `authors-code` profile resolves as documented, and a condition's
//! overrides apply to that condition only.

use lamarck::body::{Body, BodyMutation, MIN_VOXELS};
use lamarck::brain::{HIDDEN, INPUTS, param_count};
use lamarck::episode::{DirectionEncoding, EpisodeSpec, Goal, Sensing};
use lamarck::evolve::{canonical_text, scenario_hash};
use lamarck::learn::acquisition::{LbfgsbStarts, Unconverged};
use lamarck::learn::bo::BoConfig;
use lamarck::learn::ddpg::{BatchDraw, DdpgConfig, Optimise};
use lamarck::learn::driver::{self, LearnerSpec};
use lamarck::learn::{Lifetime, Seed, Trial, TrialKind};
use lamarck::scenario::EpisodeConfig;
use lamarck::scenario::Scenario;
use lamarck::seed;
use lamarck::terrain::{RuggedProfile, Terrain};
use lamarck::world::sense::{AreaMode, SenseOptions};
use lamarck::world::{Placement, World, WorldParams};
use rand::RngExt;

const BASE: &str = r#"
name = "r"
repetitions = 1

[evolution]
population = 4
generations = 2

[[condition]]
learner = "bo"
inheritance = "darwinian"
environment = "rugged"
change = 0.1

[[condition]]
learner = "rl"
inheritance = "lamarckian"
environment = "bidirectional-sensor"
"#;

fn parse(text: &str) -> Scenario {
    Scenario::parse(text, "r.toml").unwrap()
}

#[test]
fn velocity_scale_changes_only_the_velocity_inputs_by_the_tanh_law() {
    let body = Body::parse("00000/00000/03330/04340/11111").unwrap();
    let mut w = World::new(&body, &Terrain::Flat, &WorldParams::default());
    let n = w.actuator_count();
    w.set_actions(&vec![1.6; n]);
    for _ in 0..7 {
        w.step();
    }
    let mut a = vec![0.0f32; n * INPUTS];
    let mut b = vec![0.0f32; n * INPUTS];
    w.sense(EpisodeSpec::default().sense_options(), &mut a);
    w.sense(
        SenseOptions {
            velocity_scale: 0.3,
            ..EpisodeSpec::default().sense_options()
        },
        &mut b,
    );
    let mut moved = 0;
    for (i, (&x, &y)) in a.iter().zip(&b).enumerate() {
        let k = i % INPUTS;
        if (9..27).contains(&k) {
            // tanh(v/1) against tanh(v/0.3): same sign, atanh scales by 1/0.3.
            if x.abs() > 1e-4 && x.abs() < 0.2 {
                moved += 1;
                let ratio = y.atanh() / x.atanh();
                assert!((ratio - 1.0 / 0.3).abs() < 0.02, "input {i}: {x} vs {y}");
            }
        } else {
            assert_eq!(x, y, "input {i} is not a velocity and must not change");
        }
    }
    assert!(moved > 0, "the test body should be moving");
}

#[test]
fn area_mode_edges_changes_only_the_area_inputs_to_top_times_left_edge() {
    let body = Body::parse("00000/00000/03330/04340/11111").unwrap();
    let mut w = World::new(&body, &Terrain::Flat, &WorldParams::default());
    let n = w.actuator_count();
    // Alternating actions shear the voxels.
    for t in 0..20 {
        let u: Vec<f32> = (0..n)
            .map(|i| if (i + t / 5) % 2 == 0 { 1.6 } else { 0.6 })
            .collect();
        w.set_actions(&u);
        w.step();
    }
    let mut a = vec![0.0f32; n * INPUTS];
    let mut b = vec![0.0f32; n * INPUTS];
    w.sense(EpisodeSpec::default().sense_options(), &mut a);
    w.sense(
        SenseOptions {
            area_mode: AreaMode::Edges,
            ..EpisodeSpec::default().sense_options()
        },
        &mut b,
    );
    // The actuator at body cell (2, 1) has every neighbour's quad; the 3×3 neighbourhood is
    // row offset outer, column offset inner, top-left first.
    let quads = w.voxel_quads();
    let cells: Vec<(usize, usize)> = (0..25)
        .filter(|&i| body.cells()[i].is_filled())
        .map(|i| (i / 5, i % 5))
        .collect();
    let quad = |r: usize, c: usize| quads[cells.iter().position(|&x| x == (r, c)).unwrap()].1;
    let l2 = lamarck::world::VOXEL * lamarck::world::VOXEL;
    let mut differ = 0;
    for (k, (r, c)) in [
        (1, 0),
        (1, 1),
        (1, 2),
        (2, 0),
        (2, 1),
        (2, 2),
        (3, 0),
        (3, 1),
        (3, 2),
    ]
    .into_iter()
    .enumerate()
    {
        let (got_a, got_b) = (a[k], b[k]);
        if body.cells()[r * 5 + c].is_filled() {
            let q = quad(r, c);
            assert_eq!(
                got_a,
                lamarck::world::quad_area(&q) / l2,
                "shoelace, input {k}"
            );
            assert_eq!(
                got_b,
                lamarck::world::sense::edge_area(&q) / l2,
                "edges, input {k}"
            );
            if (got_a - got_b).abs() > 1e-4 {
                differ += 1;
            }
        } else {
            assert_eq!((got_a, got_b), (0.0, 0.0), "empty neighbour {k}");
        }
    }
    assert!(differ > 0, "the gait should shear some voxel");
    for (i, (&x, &y)) in a.iter().zip(&b).enumerate() {
        if i % INPUTS >= 9 {
            assert_eq!(x, y, "input {i} is not an area and must not change");
        }
    }
}

#[test]
fn direction_encoding_sets_the_sensor_values() {
    let spec = |goal, direction_encoding| EpisodeSpec {
        goal,
        sensor: true,
        sensing: Sensing {
            direction_encoding,
            ..Sensing::default()
        },
        ..EpisodeSpec::default()
    };
    use DirectionEncoding::*;
    assert_eq!(spec(Goal::Right, PlusMinusOne).direction(), Some(1.0));
    assert_eq!(spec(Goal::Left, PlusMinusOne).direction(), Some(-1.0));
    assert_eq!(spec(Goal::Right, OneZero).direction(), Some(1.0));
    assert_eq!(spec(Goal::Left, OneZero).direction(), Some(0.0));
    let no_sensor = EpisodeSpec {
        sensor: false,
        ..spec(Goal::Left, OneZero)
    };
    assert_eq!(no_sensor.direction(), None);
    // The velocity scale reaches the world with the direction.
    let o = spec(Goal::Left, OneZero).sense_options();
    assert_eq!((o.direction, o.velocity_scale), (Some(0.0), 1.0));
}

#[test]
fn flat_start_keeps_that_many_columns_flat_and_the_default_stream_unchanged() {
    let mut eleven_started_rugged = 0;
    for s in 0..300 {
        let p = RuggedProfile::random_with(11, &mut seed::rng(s));
        assert!(p.steps()[..11].iter().all(|&x| x == 0));
        assert!(p.check().is_ok());
        let q = p.changed_with(11, 0.4, &mut seed::rng(s + 1000));
        assert!(q.steps()[..11].iter().all(|&x| x == 0));
        // Default: the same stream as before the field existed.
        let d = RuggedProfile::random(&mut seed::rng(s));
        assert_eq!(d, RuggedProfile::random_with(10, &mut seed::rng(s)));
        if d.steps()[10] != 0 {
            eleven_started_rugged += 1;
        }
    }
    assert!(eleven_started_rugged > 50, "{eleven_started_rugged}");
}

/// Voxel-count change of each mutation: −3..=3 → index 0..7.
fn size_changes(body: &Body, mode: BodyMutation, n: usize) -> [f64; 7] {
    let mut rng = seed::rng(42);
    let mut h = [0.0; 7];
    for _ in 0..n {
        let m = body.mutate_with(mode, &mut rng);
        assert!(Body::from_cells(*m.cells()).is_ok());
        let d = m.voxel_count() as i64 - body.voxel_count() as i64;
        h[(d + 3) as usize] += 1.0 / n as f64;
    }
    h
}

#[test]
fn retry_each_body_mutation_keeps_operator_and_count_uniform_on_a_fragile_body() {
    // A chain with one actuator at a tip: many single deletions are invalid.
    let fragile = Body::parse("30000/10000/11111/00001/00011").unwrap();
    assert!(fragile.voxel_count() >= MIN_VOXELS + 3);
    let n = 24_000;
    let retry = size_changes(&fragile, BodyMutation::RetryEach, n);
    // Authors: op and k uniform (size bounds are far): P(Δ = ±k) = 1/12, P(0) = 1/2.
    let se = (1.0f64 / 12.0 * (11.0 / 12.0) / n as f64).sqrt();
    for (i, p) in retry.iter().enumerate() {
        let want = if i == 3 { 0.5 } else { 1.0 / 12.0 };
        assert!(
            (p - want).abs() < 5.0 * se.max(0.003),
            "Δ={}: {p}",
            i as i64 - 3
        );
    }
    // Lamarck's default rejects whole multi-voxel deletions from this body more often.
    let redraw = size_changes(&fragile, BodyMutation::Redraw, n);
    assert!(
        redraw[0] < retry[0] - 10.0 * se,
        "Δ=-3: redraw {} retry {}",
        redraw[0],
        retry[0]
    );
    // The default is the historical `mutate`, draw for draw.
    let (mut a, mut b) = (seed::rng(7), seed::rng(7));
    for _ in 0..200 {
        assert_eq!(
            fragile.mutate(&mut a),
            fragile.mutate_with(BodyMutation::Redraw, &mut b)
        );
    }
}

/// A short DDPG lifetime of the two-legged walker on flat ground (40-step episodes).
fn ddpg_lifetime(config: DdpgConfig) -> Vec<Trial> {
    let life = Lifetime {
        body: Body::parse("00000/00000/03330/01010/01010").unwrap(),
        terrain: Terrain::Flat,
        spec: EpisodeSpec {
            steps: 40,
            ..EpisodeSpec::default()
        },
    };
    let mut rng = seed::rng(5);
    let start = Seed {
        genome: (0..param_count(INPUTS))
            .map(|_| rng.random_range(-1.0..=1.0))
            .collect(),
        kind: TrialKind::Initial,
        source: None,
    };
    let config = DdpgConfig {
        episodes: 3,
        ..config
    };
    let mut l = driver::build(&LearnerSpec::Rl(config), &life, vec![start], 9).unwrap();
    driver::live(l.as_mut(), &life)
}

#[test]
fn ddpg_optimise_weights_changes_what_is_learned_not_where_it_starts() {
    let genome = ddpg_lifetime(DdpgConfig::default());
    let weights = ddpg_lifetime(DdpgConfig {
        optimise: Optimise::Weights,
        ..DdpgConfig::default()
    });
    assert_eq!(genome[0].genome, weights[0].genome, "the same start");
    assert_ne!(
        genome[1].genome, weights[1].genome,
        "a different actor after learning"
    );
    // Adam steps each parameter by about its learning rate whatever the gradient's size, so a
    // gene block decoded as weight = scale x gene moves 1 / scale times as far in genes when
    // Adam steps on the weights as when it steps on the genes (measured: 10.006 for the
    // hidden biases, 0.99999 for the hidden weights; all four blocks lie within 1 %).
    let moved = |t: &[Trial], range: std::ops::Range<usize>| -> f64 {
        range
            .map(|i| (t[1].genome[i] - t[0].genome[i]).abs())
            .sum::<f64>()
    };
    let b1 = HIDDEN * INPUTS;
    let w2 = b1 + HIDDEN;
    let b2 = w2 + HIDDEN;
    use lamarck::brain::{
        HIDDEN_BIAS_SCALE, HIDDEN_WEIGHT_SCALE, OUTPUT_BIAS_SCALE, OUTPUT_WEIGHT_SCALE,
    };
    for (block, range, scale) in [
        ("hidden weights", 0..b1, HIDDEN_WEIGHT_SCALE),
        ("hidden biases", b1..w2, HIDDEN_BIAS_SCALE),
        ("output weights", w2..b2, OUTPUT_WEIGHT_SCALE),
        ("output bias", b2..b2 + 1, OUTPUT_BIAS_SCALE),
    ] {
        let ratio = moved(&weights, range.clone()) / moved(&genome, range);
        let want = 1.0 / f64::from(scale);
        assert!(
            (ratio / want - 1.0).abs() < 0.01,
            "{block}: genes moved {ratio}x as far, want {want}x"
        );
    }
}

#[test]
fn ddpg_batch_draw_per_transition_changes_the_learning_not_the_start() {
    // While the buffer holds no more than a batch, every draw is a permutation of the whole
    // buffer, so the two differ only in summation order (here in no bit of the genome); with
    // batches smaller than the buffer they learn differently.
    for (batch, same) in [(64, true), (4, false)] {
        let fresh = ddpg_lifetime(DdpgConfig {
            batch,
            ..DdpgConfig::default()
        });
        let shared = ddpg_lifetime(DdpgConfig {
            batch,
            batch_draw: BatchDraw::PerTransition,
            ..DdpgConfig::default()
        });
        assert_eq!(fresh[0].genome, shared[0].genome);
        assert_eq!(fresh[1].genome == shared[1].genome, same, "batch {batch}");
    }
}

#[test]
fn ddpg_transition_steps_changes_the_learning_and_is_checked_against_the_control_period() {
    let full = ddpg_lifetime(DdpgConfig::default());
    let five = ddpg_lifetime(DdpgConfig {
        transition_steps: Some(5),
        ..DdpgConfig::default()
    });
    let four = ddpg_lifetime(DdpgConfig {
        transition_steps: Some(4),
        ..DdpgConfig::default()
    });
    assert_eq!(full, five, "5 is the whole control period, the default");
    assert_eq!(full[0].genome, four[0].genome);
    assert_ne!(full[1].genome, four[1].genome);
    let e = parse_error(
        &BASE.replacen(
            "[[condition]]",
            "[ddpg]\ntransition_steps = 6\n\n[[condition]]",
            1,
        ),
        "w.toml",
    );
    assert!(
        e.contains("w.toml:10: field `ddpg.transition_steps`: is 6, must be 1 to the control period (episode.control_every = 5)"),
        "{e}"
    );
    // A longer period in the same file makes 6 valid; a condition's own period counts.
    let ok = BASE.replacen(
        "[[condition]]",
        "[episode]\ncontrol_every = 10\n\n[ddpg]\ntransition_steps = 6\n\n[[condition]]",
        1,
    );
    assert_eq!(parse(&ok).ddpg.transition_steps, Some(6));
    let e = parse_error(
        &format!("{BASE}[condition.ddpg]\ntransition_steps = 0\n"),
        "z.toml",
    );
    assert!(
        e.contains("z.toml:20") && e.contains("condition.ddpg.transition_steps"),
        "{e}"
    );
    let d = parse(&format!("profile = \"authors-code\"\n{BASE}")).differences_from_paper();
    assert!(
        d.iter()
            .any(|l| l == "ddpg.transition_steps = 4 (paper text: 5)"),
        "{d:#?}"
    );
}

#[test]
fn the_new_fields_override_per_condition_and_ddpg_ones_only_on_rl() {
    let text = format!(
        "{BASE}label = \"w\"\n[condition.ddpg]\noptimise = \"weights\"\nbatch_draw = \"per-transition\"\ntransition_steps = 4\n[condition.learn]\nshared_generation_rng = true\n"
    );
    let s = parse(&text);
    let (bo, rl) = (&s.conditions[0], &s.conditions[1]);
    let fr = s.for_condition(rl);
    assert_eq!(fr.ddpg.optimise, Optimise::Weights);
    assert_eq!(fr.ddpg.batch_draw, BatchDraw::PerTransition);
    assert_eq!(fr.ddpg.transition_steps, Some(4));
    assert!(fr.learn.shared_generation_rng);
    let fb = s.for_condition(bo);
    assert_eq!(fb.ddpg, DdpgConfig::default());
    assert!(!fb.learn.shared_generation_rng);
    assert_eq!(parse(&canonical_text(&s)).conditions, s.conditions);
    for (section, field) in [
        ("ddpg", "optimise = \"weights\""),
        ("ddpg", "batch_draw = \"per-transition\""),
        ("ddpg", "transition_steps = 4"),
    ] {
        let on_bo = BASE.replace(
            "change = 0.1\n",
            &format!("change = 0.1\n[condition.{section}]\n{field}\n"),
        );
        let e = parse_error(&on_bo, "b.toml");
        assert!(
            e.contains("b.toml:15") && e.contains("RL conditions only"),
            "{e}"
        );
    }
    let on_rl = format!("{BASE}[condition.bo]\nlbfgsb_starts = \"random-only\"\n");
    let e = parse_error(&on_rl, "r.toml");
    assert!(
        e.contains("condition.bo.lbfgsb_starts") && e.contains("BO conditions only"),
        "{e}"
    );
    let bad = format!("{BASE}[condition.ddpg]\noptimise = \"decoded\"\n");
    let e = parse_error(&bad, "d.toml");
    assert!(
        e.contains("condition.ddpg.optimise") && e.contains("weights"),
        "{e}"
    );
}

#[test]
fn the_authors_code_profile_sets_every_field_and_explicit_fields_win() {
    let s = parse(&format!("profile = \"authors-code\"\n{BASE}"));
    assert_eq!(s.bo.length_scale, 20.0);
    assert_eq!(s.bo.lbfgsb_starts, LbfgsbStarts::RandomOnly);
    assert_eq!(s.bo.lbfgsb_unconverged, Unconverged::Drop);
    assert_eq!(s.evolution.genome_sigma, 0.2);
    assert_eq!(s.evolution.body_mutation, BodyMutation::RetryEach);
    assert_eq!(s.sensing.direction_encoding, DirectionEncoding::OneZero);
    assert_eq!(s.sensing.velocity_scale, 0.3);
    assert_eq!(s.sensing.touch_tolerance, 0.0005);
    assert_eq!(s.sensing.area_mode, AreaMode::Edges);
    assert_eq!(s.episode.placement, Placement::Grid);
    assert!(!s.world.merge_diagonal_corners);
    assert_eq!(s.terrain.flat_start, 11);
    assert_eq!(s.ddpg.optimise, Optimise::Weights);
    assert_eq!(s.ddpg.batch_draw, BatchDraw::PerTransition);
    assert_eq!(s.ddpg.transition_steps, Some(4));
    assert!(s.learn.shared_generation_rng);
    // Nothing else moves.
    let plain = parse(BASE);
    assert_eq!(s.evolution.population, plain.evolution.population);
    assert_eq!(
        BoConfig {
            length_scale: plain.bo.length_scale,
            lbfgsb_starts: plain.bo.lbfgsb_starts,
            lbfgsb_unconverged: plain.bo.lbfgsb_unconverged,
            ..s.bo.clone()
        },
        plain.bo
    );
    assert_eq!(
        DdpgConfig {
            optimise: plain.ddpg.optimise,
            batch_draw: plain.ddpg.batch_draw,
            transition_steps: plain.ddpg.transition_steps,
            ..s.ddpg.clone()
        },
        plain.ddpg
    );
    assert_eq!(
        EpisodeConfig {
            placement: plain.episode.placement,
            ..s.episode.clone()
        },
        plain.episode
    );

    let explicit = BASE.replace(
        "generations = 2\n",
        "generations = 2\ngenome_sigma = 0.15\n\n[sensing]\nvelocity_scale = 1.0\n",
    );
    let e = parse(&format!("profile = \"authors-code\"\n{explicit}"));
    assert_eq!(e.evolution.genome_sigma, 0.15);
    assert_eq!(e.sensing.velocity_scale, 1.0);
    assert_eq!(e.sensing.direction_encoding, DirectionEncoding::OneZero);
    assert_eq!(e.bo.length_scale, 20.0);

    // The canonical text holds the resolved values, not the profile: writing them out by
    // hand is the same scenario.
    let by_hand = BASE.replace(
        "generations = 2\n",
        "generations = 2\ngenome_sigma = 0.2\nbody_mutation = \"retry-each\"\n\n[bo]\nlength_scale = 20.0\nlbfgsb_starts = \"random-only\"\nlbfgsb_unconverged = \"drop\"\n\n[sensing]\ndirection_encoding = \"one-zero\"\nvelocity_scale = 0.3\ntouch_tolerance = 0.0005\narea_mode = \"edges\"\n\n[episode]\nplacement = \"grid\"\n\n[terrain]\nflat_start = 11\n\n[ddpg]\noptimise = \"weights\"\nbatch_draw = \"per-transition\"\ntransition_steps = 4\n\n[learn]\nshared_generation_rng = true\n\n[world]\nmerge_diagonal_corners = false\n",
    );
    assert_eq!(canonical_text(&s), canonical_text(&parse(&by_hand)));
    assert!(!canonical_text(&s).contains("profile"));
    let again = parse(&canonical_text(&s));
    assert_eq!(canonical_text(&again), canonical_text(&s));
}

#[test]
fn a_scenario_without_profile_keeps_its_canonical_text() {
    let plain = parse(BASE);
    let paper = parse(&format!("profile = \"paper-text\"\n{BASE}"));
    assert_eq!(scenario_hash(&plain), scenario_hash(&paper));
    let text = canonical_text(&plain);
    for new in [
        "sensing",
        "terrain",
        "body_mutation",
        "label",
        "flat_start",
        "[condition.",
        "optimise",
        "batch_draw",
        "transition_steps",
        "lbfgsb",
        "[learn]",
        "shared_generation_rng",
        "touch_tolerance",
        "area_mode",
        "placement",
        "merge_diagonal_corners",
        "[world]",
    ] {
        assert!(!text.contains(new), "{new} appears in\n{text}");
    }
    assert!(
        plain
            .differences_from_paper()
            .iter()
            .all(|d| d.starts_with("evolution."))
    );
}

#[test]
fn an_override_applies_to_its_condition_only() {
    let text = format!(
        "{BASE}label = \"one-zero\"\n[condition.sensing]\ndirection_encoding = \"one-zero\"\nvelocity_scale = 0.3\n[condition.ddpg]\nepisodes = 7\n\n[[condition]]\nlearner = \"bo\"\ninheritance = \"darwinian\"\nenvironment = \"rugged\"\nchange = 0.1\nlabel = \"flat11\"\n[condition.terrain]\nflat_start = 11\n[condition.evolution]\ngenome_sigma = 0.2\n[condition.bo]\nlength_scale = 20.0\n"
    );
    let s = parse(&text);
    let (bo, rl, bo2) = (&s.conditions[0], &s.conditions[1], &s.conditions[2]);
    assert_eq!(rl.name(), "rl-lamarckian-bidirectional-sensor+one-zero");
    assert_eq!(bo2.name(), "bo-darwinian-rugged-c10+flat11");
    let (fb, fr, fb2) = (
        s.for_condition(bo),
        s.for_condition(rl),
        s.for_condition(bo2),
    );
    assert_eq!(fb, s);
    assert_eq!(fr.ddpg.episodes, 7);
    assert_eq!(fr.sensing.velocity_scale, 0.3);
    assert_eq!(fr.bo, s.bo);
    assert_eq!(fb2.terrain.flat_start, 11);
    assert_eq!(fb2.evolution.genome_sigma, 0.2);
    assert_eq!(fb2.bo.length_scale, 20.0);
    assert_eq!(fb2.sensing, s.sensing);
    assert_eq!(s.bo.length_scale, 10.0);
    assert_eq!(s.episode_spec(rl, Goal::Left).direction(), Some(0.0));
    assert_eq!(s.episode_spec(bo, Goal::Left).sensing, Sensing::default());
    // Paired terrains: the label does not change the environment seed.
    assert_eq!(s.environment_seed(bo, 0), s.environment_seed(bo2, 0));
    assert_ne!(s.run_seed(bo, 0), s.run_seed(bo2, 0));
    // The overrides survive the canonical text.
    let again = parse(&canonical_text(&s));
    assert_eq!(again.conditions, s.conditions);
    let d = s.differences_from_paper();
    assert!(
        d.iter().any(|l| l
            == "condition bo-darwinian-rugged-c10+flat11: bo.length_scale = 20.0 (scenario: 10.0)"),
        "{d:#?}"
    );
}

#[test]
fn a_misplaced_or_misspelt_override_names_file_line_and_field() {
    let ddpg_on_bo = BASE.replace(
        "change = 0.1\n",
        "change = 0.1\n[condition.ddpg]\nepisodes = 3\n",
    );
    let e = parse_error(&ddpg_on_bo, "o.toml");
    assert!(
        e.contains("o.toml:15") && e.contains("condition.ddpg.episodes"),
        "{e}"
    );
    assert!(e.contains("RL conditions only"), "{e}");
    let typo = BASE.replace(
        "change = 0.1\n",
        "change = 0.1\n[condition.bo]\nlength_scal = 3.0\n",
    );
    let e = parse_error(&typo, "t.toml");
    assert!(
        e.contains("t.toml:15") && e.contains("condition.bo.length_scal"),
        "{e}"
    );
    let range = BASE.replace(
        "change = 0.1\n",
        "change = 0.1\n[condition.bo]\nlength_scale = -3.0\n",
    );
    let e = parse_error(&range, "n.toml");
    assert!(
        e.contains("n.toml:15") && e.contains("condition.bo.length_scale"),
        "{e}"
    );
    let terrain_on_flat = format!("{BASE}[condition.terrain]\nflat_start = 11\n");
    let e = parse_error(&terrain_on_flat, "f.toml");
    assert!(
        e.contains("f.toml:20") && e.contains("rugged conditions only"),
        "{e}"
    );
    let e = parse_error(
        &format!("{BASE}[condition.evolution]\npopulation = 3\n"),
        "p.toml",
    );
    assert!(e.contains("condition.evolution.population"), "{e}");
    let e = parse_error(
        &BASE.replacen("change = 0.1", "change = 0.1\nlabel = \"a b\"", 1),
        "l.toml",
    );
    assert!(
        e.contains("l.toml:14") && e.contains("condition.label"),
        "{e}"
    );
    let e = parse_error(&format!("profile = \"paper\"\n{BASE}"), "q.toml");
    assert!(e.contains("q.toml") && e.contains("authors-code"), "{e}");
    let e = parse_error(
        &BASE.replacen(
            "[[condition]]",
            "[sensing]\nvelocity_scale = 0.0\n\n[[condition]]",
            1,
        ),
        "v.toml",
    );
    assert!(e.contains("sensing.velocity_scale"), "{e}");
}

#[test]
fn touch_tolerance_and_area_mode_reach_the_sensor_are_checked_and_stay_out_of_old_canonical_texts()
{
    let with = |value: &str| {
        BASE.replacen(
            "[[condition]]",
            &format!("[sensing]\ntouch_tolerance = {value}\n\n[[condition]]"),
            1,
        )
    };
    let s = parse(&with("0.0005"));
    let c = &s.conditions[0];
    assert_eq!(
        s.episode_spec(c, Goal::Right)
            .sense_options()
            .touch_tolerance,
        0.0005
    );
    // The default is the world's constant, bit for bit.
    let plain = parse(BASE);
    assert_eq!(
        plain
            .episode_spec(c, Goal::Right)
            .sense_options()
            .touch_tolerance,
        lamarck::world::sense::TOUCH_TOLERANCE as f32
    );
    assert!(
        s.differences_from_paper()
            .iter()
            .any(|l| l == "sensing.touch_tolerance = 0.0005 (paper text: 0.002)"),
        "{:#?}",
        s.differences_from_paper()
    );
    for bad in ["-0.001", "nan", "inf"] {
        let e = parse_error(&with(bad), "t.toml");
        assert!(
            e.contains("t.toml:10") && e.contains("sensing.touch_tolerance") && e.contains("≥ 0"),
            "{bad}: {e}"
        );
    }
    // Per condition, on that condition only.
    let o = format!("{BASE}label = \"t\"\n[condition.sensing]\ntouch_tolerance = 0.0005\n");
    let s = parse(&o);
    assert_eq!(
        s.for_condition(&s.conditions[1]).sensing.touch_tolerance,
        0.0005
    );
    assert_eq!(
        s.for_condition(&s.conditions[0]).sensing.touch_tolerance,
        0.002
    );
    let e = parse_error(
        &format!("{BASE}[condition.sensing]\ntouch_tolerance = -1.0\n"),
        "n.toml",
    );
    assert!(
        e.contains("n.toml:20") && e.contains("condition.sensing.touch_tolerance"),
        "{e}"
    );
    // area_mode: reaches the sensor, per condition, and a bad value names what is valid.
    let s = parse(&format!(
        "{BASE}label = \"e\"\n[condition.sensing]\narea_mode = \"edges\"\n"
    ));
    assert_eq!(
        s.episode_spec(&s.conditions[1], Goal::Right)
            .sense_options()
            .area_mode,
        AreaMode::Edges
    );
    assert_eq!(
        s.episode_spec(&s.conditions[0], Goal::Right)
            .sense_options()
            .area_mode,
        AreaMode::Shoelace
    );
    assert!(
        s.differences_from_paper().iter().any(|l| l
            == "condition rl-lamarckian-bidirectional-sensor+e: sensing.area_mode = \"edges\" (scenario: \"shoelace\")"),
        "{:#?}",
        s.differences_from_paper()
    );
    let e = parse_error(
        &BASE.replacen(
            "[[condition]]",
            "[sensing]\narea_mode = \"polygon\"\n\n[[condition]]",
            1,
        ),
        "a.toml",
    );
    assert!(
        e.contains("a.toml")
            && e.contains("area_mode")
            && e.contains("shoelace")
            && e.contains("edges"),
        "{e}"
    );
    // A scenario that sets another [sensing] field keeps its canonical text.
    let v = parse(&BASE.replacen(
        "[[condition]]",
        "[sensing]\nvelocity_scale = 0.3\n\n[[condition]]",
        1,
    ));
    assert!(!canonical_text(&v).contains("touch_tolerance"));
    assert!(!canonical_text(&v).contains("area_mode"));
    assert!(canonical_text(&v).contains("velocity_scale = 0.3"));
}

#[test]
fn placement_reaches_the_world_per_condition_and_a_bad_value_names_the_valid_ones() {
    let s = parse(&format!(
        "{BASE}label = \"g\"\n[condition.episode]\nplacement = \"grid\"\n"
    ));
    let (bo, rl) = (&s.conditions[0], &s.conditions[1]);
    assert_eq!(
        s.episode_spec(rl, Goal::Right).world.placement,
        Placement::Grid
    );
    assert_eq!(
        s.episode_spec(bo, Goal::Right).world.placement,
        Placement::Bbox
    );
    assert!(
        s.differences_from_paper().iter().any(|l| l
            == "condition rl-lamarckian-bidirectional-sensor+g: episode.placement = \"grid\" (scenario: \"bbox\")"),
        "{:#?}",
        s.differences_from_paper()
    );
    // The override survives the canonical text; the top level's default stays out of it.
    let text = canonical_text(&s);
    assert_eq!(parse(&text).conditions, s.conditions);
    let top = parse(&BASE.replacen("[[condition]]", "[episode]\nsteps = 50\n\n[[condition]]", 1));
    assert!(!canonical_text(&top).contains("placement"));
    let e = parse_error(
        &BASE.replacen(
            "[[condition]]",
            "[episode]\nplacement = \"array\"\n\n[[condition]]",
            1,
        ),
        "p.toml",
    );
    assert!(
        e.contains("p.toml") && e.contains("placement") && e.contains("bbox") && e.contains("grid"),
        "{e}"
    );
}

#[test]
fn merge_diagonal_corners_reaches_the_world_per_condition() {
    let s = parse(&format!(
        "{BASE}label = \"m\"\n[condition.world]\nmerge_diagonal_corners = false\n"
    ));
    let (bo, rl) = (&s.conditions[0], &s.conditions[1]);
    assert!(!s.episode_spec(rl, Goal::Right).world.merge_diagonal_corners);
    assert!(s.episode_spec(bo, Goal::Right).world.merge_diagonal_corners);
    assert!(
        s.differences_from_paper().iter().any(|l| l
            == "condition rl-lamarckian-bidirectional-sensor+m: world.merge_diagonal_corners = false (scenario: true)"),
        "{:#?}",
        s.differences_from_paper()
    );
    assert_eq!(parse(&canonical_text(&s)).conditions, s.conditions);
    let top = parse(&BASE.replacen(
        "[[condition]]",
        "[world]\nmerge_diagonal_corners = false\n\n[[condition]]",
        1,
    ));
    assert!(
        top.differences_from_paper()
            .iter()
            .any(|l| l == "world.merge_diagonal_corners = false (paper text: true)")
    );
    assert!(canonical_text(&top).contains("[world]\nmerge_diagonal_corners = false"));
    let e = parse_error(
        &format!("{BASE}[condition.world]\nmerge_diagonal_corners = \"no\"\n"),
        "w.toml",
    );
    assert!(
        e.contains("w.toml:20") && e.contains("condition.world.merge_diagonal_corners"),
        "{e}"
    );
    let e = parse_error(
        &format!("{BASE}[condition.world]\nmerge_corners = false\n"),
        "u.toml",
    );
    assert!(e.contains("condition.world.merge_corners"), "{e}");
}

/// The error message of a scenario text that must not parse.
fn parse_error(text: &str, origin: &str) -> String {
    Scenario::parse(text, origin).unwrap_err().to_string()
}

use crate::common;

/// Runs a scenario text into a fresh database and returns its per-generation export.
fn run_export(dir: &std::path::Path, name: &str, text: &str) -> String {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    let db = dir.join(format!("{name}.db"));
    common::run_ok(&[
        "run",
        common::s(&path),
        "--db",
        common::s(&db),
        "--threads",
        "1",
    ]);
    common::stdout_ok(&["export", "--db", common::s(&db)])
}

const SMALL: &str = r#"
name = "e2e"
seed = 3
repetitions = 1

[evolution]
population = 3
generations = 2

[episode]
steps = 30

[bo]
trials = 4
candidates = 200
"#;

const COND: &str = r#"
[[condition]]
learner = "bo"
inheritance = "darwinian"
environment = "rugged"
change = 0.2
label = "x"
"#;

#[test]
fn an_override_and_a_profile_reach_the_run_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    // A condition override of every reading gives the same run as the same values set at the
    // top level (same condition name, so the same seeds): the override reaches the run.
    let values = "[condition.learn]\nshared_generation_rng = true\n[condition.bo]\nlength_scale = 20.0\nlbfgsb_starts = \"random-only\"\nlbfgsb_unconverged = \"drop\"\n[condition.evolution]\ngenome_sigma = 0.2\nbody_mutation = \"retry-each\"\n[condition.sensing]\nvelocity_scale = 0.3\ntouch_tolerance = 0.0005\narea_mode = \"edges\"\n[condition.episode]\nplacement = \"grid\"\n[condition.world]\nmerge_diagonal_corners = false\n[condition.terrain]\nflat_start = 11\n";
    let overridden = run_export(dir.path(), "over", &format!("{SMALL}{COND}{values}"));
    let top = run_export(
        dir.path(),
        "top",
        &format!("profile = \"authors-code\"\n{SMALL}{COND}"),
    );
    let plain = run_export(dir.path(), "plain", &format!("{SMALL}{COND}"));
    assert_eq!(overridden, top);
    assert_ne!(overridden, plain, "the readings must change the run");
    let check = common::stdout_ok(&["check", common::s(&dir.path().join("over.toml"))]);
    assert!(
        check.contains(
            "condition bo-darwinian-rugged-c20+x: terrain.flat_start = 11 (scenario: 10)"
        ),
        "{check}"
    );
}

/// `(generation, slot, idx, genome)` of a trial.
type TrialRow = (i64, i64, i64, Vec<u8>);

/// Every trial, and `(generation, slot, seed)` of every robot, of a database.
fn trials_and_seeds(db: &std::path::Path) -> (Vec<TrialRow>, Vec<(i64, i64, i64)>) {
    common::rt().block_on(async {
        let pool = common::read_only_pool(db).await;
        let trials = sqlx::query_as(
            "SELECT r.generation, r.slot, t.idx, t.genome FROM trials t JOIN robots r ON r.id = t.robot_id ORDER BY 1, 2, 3",
        )
        .fetch_all(&pool)
        .await
        .unwrap();
        let seeds = sqlx::query_as("SELECT generation, slot, seed FROM robots ORDER BY 1, 2")
            .fetch_all(&pool)
            .await
            .unwrap();
        pool.close().await;
        (trials, seeds)
    })
}

#[test]
fn a_shared_generation_rng_gives_every_robot_of_a_generation_one_stream() {
    let dir = tempfile::tempdir().unwrap();
    let cond = "[[condition]]\nlearner = \"bo\"\ninheritance = \"lamarckian\"\nenvironment = \"rugged\"\nchange = 0.2\n";
    let run = |name: &str, extra: &str| {
        let path = dir.path().join(format!("{name}.toml"));
        std::fs::write(&path, format!("{SMALL}{extra}{cond}")).unwrap();
        let db = dir.path().join(format!("{name}.db"));
        common::run_ok(&[
            "run",
            common::s(&path),
            "--db",
            common::s(&db),
            "--threads",
            "1",
        ]);
        trials_and_seeds(&db)
    };
    let (own_trials, own_seeds) = run("own", "");
    let (shared_trials, shared_seeds) = run("shared", "[learn]\nshared_generation_rng = true\n");
    // One learning seed per generation, different between generations.
    for g in 0..2 {
        let seeds: Vec<i64> = shared_seeds
            .iter()
            .filter(|r| r.0 == g)
            .map(|r| r.2)
            .collect();
        assert!(
            seeds.iter().all(|&x| x == seeds[0]),
            "generation {g}: {seeds:?}"
        );
        let own: Vec<i64> = own_seeds.iter().filter(|r| r.0 == g).map(|r| r.2).collect();
        assert!(own.iter().all(|&x| x != seeds[0]) && own[0] != own[1]);
    }
    assert_ne!(shared_seeds[0].2, shared_seeds[3].2);
    // Generation 0: every Lamarckian robot starts from one random genome, and its first
    // suggestion (a GP of one point: the same UCB shape for every robot) is the same too.
    let genome = |t: &[TrialRow], slot, idx| {
        t.iter()
            .find(|r| r.0 == 0 && r.1 == slot && r.2 == idx)
            .map(|r| r.3.clone())
            .unwrap()
    };
    for idx in 0..2 {
        assert_eq!(
            genome(&shared_trials, 0, idx),
            genome(&shared_trials, 1, idx),
            "trial {idx}"
        );
        assert_eq!(
            genome(&shared_trials, 0, idx),
            genome(&shared_trials, 2, idx),
            "trial {idx}"
        );
        assert_ne!(
            genome(&own_trials, 0, idx),
            genome(&own_trials, 1, idx),
            "trial {idx}"
        );
    }
}

/// The lifetimes of seeds 0-19 of one learner on `life`, on two threads: seed `s` starts from
/// a uniform random genome of its own stream (`inclusive`: drawn from [-1, 1] rather than
/// [-1, 1), as each measurement below was first made) with learner seed `100 + s`.
fn lifetimes_of_20_seeds(spec: &LearnerSpec, life: &Lifetime, inclusive: bool) -> Vec<Vec<Trial>> {
    std::thread::scope(|sc| {
        let hs: Vec<_> = (0..2u64)
            .map(|half| {
                sc.spawn(move || {
                    (0..10u64)
                        .map(|i| {
                            let s = 2 * i + half;
                            let mut rng = seed::rng(seed::derive(s, 0, 0, seed::Purpose::Genome));
                            let genome = (0..param_count(INPUTS))
                                .map(|_| {
                                    if inclusive {
                                        rng.random_range(-1.0..=1.0)
                                    } else {
                                        rng.random_range(-1.0..1.0)
                                    }
                                })
                                .collect();
                            let start = Seed {
                                genome,
                                kind: TrialKind::Initial,
                                source: None,
                            };
                            let mut l = driver::build(spec, life, vec![start], 100 + s).unwrap();
                            driver::live(l.as_mut(), life)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    })
}

/// The median of an even-length sample.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2 - 1] + v[v.len() / 2]) / 2.0
}

/// The median over lifetimes of the best fitness among the first `n` trials.
fn median_best_after(lifetimes: &[Vec<Trial>], n: usize) -> f64 {
    median(
        lifetimes
            .iter()
            .map(|t| {
                t[..n]
                    .iter()
                    .map(|x| x.fitness.unwrap())
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .collect(),
    )
}

/// Median over 20 seeds of one body's DDPG lifetime (best fitness so far after episodes 1, 10,
/// 25, 49 and the final re-run) for each reading of the optimiser: the figures in
/// docs/FIDELITY.md. `cargo test --release --test integration readings::ddpg_curves -- --ignored
/// --nocapture` (about 2 min of CPU on 2 threads).
#[test]
#[ignore = "measurement: run explicitly to print the figures"]
fn ddpg_curves_by_reading() {
    let life = Lifetime {
        body: Body::parse("00000/00000/03330/01010/01010").unwrap(),
        terrain: Terrain::Flat,
        spec: EpisodeSpec {
            steps: 250,
            ..EpisodeSpec::default()
        },
    };
    let readings = [
        ("genome (paper)", DdpgConfig::default()),
        (
            "weights",
            DdpgConfig {
                optimise: Optimise::Weights,
                ..DdpgConfig::default()
            },
        ),
        (
            "authors (weights, per-transition, 4 steps)",
            DdpgConfig {
                optimise: Optimise::Weights,
                batch_draw: BatchDraw::PerTransition,
                transition_steps: Some(4),
                ..DdpgConfig::default()
            },
        ),
    ];
    for (name, config) in readings {
        let lifetimes = lifetimes_of_20_seeds(&LearnerSpec::Rl(config), &life, true);
        let best_after = |n| median_best_after(&lifetimes, n);
        let rerun = median(lifetimes.iter().map(|t| t[49].fitness.unwrap()).collect());
        let first = median(lifetimes.iter().map(|t| t[0].fitness.unwrap()).collect());
        println!(
            "{name}: median first episode {first:.3}; best after 10 {:.3}, 25 {:.3}, 49 {:.3}; final re-run {rerun:.3}",
            best_after(10),
            best_after(25),
            best_after(49)
        );
    }
}

/// Median over 20 seeds of one body's BO lifetime (best fitness after 10 and 50 trials) with
/// the paper's and the authors' length scale and acquisition maximiser: the figures in
/// docs/FIDELITY.md. `cargo test --release --test integration readings::bo_curves -- --ignored --nocapture`.
#[test]
#[ignore = "measurement: run explicitly to print the figures"]
fn bo_curves_by_reading() {
    let life = Lifetime {
        body: Body::parse("00000/00000/03330/01010/01010").unwrap(),
        terrain: Terrain::Flat,
        spec: EpisodeSpec::default(),
    };
    let readings = [
        ("l 10, best-and-random, keep (paper)", BoConfig::default()),
        (
            "l 20",
            BoConfig {
                length_scale: 20.0,
                ..BoConfig::default()
            },
        ),
        (
            "l 10, random-only, drop",
            BoConfig {
                lbfgsb_starts: LbfgsbStarts::RandomOnly,
                lbfgsb_unconverged: Unconverged::Drop,
                ..BoConfig::default()
            },
        ),
        (
            "l 20, random-only, drop (authors)",
            BoConfig {
                length_scale: 20.0,
                lbfgsb_starts: LbfgsbStarts::RandomOnly,
                lbfgsb_unconverged: Unconverged::Drop,
                ..BoConfig::default()
            },
        ),
    ];
    for (name, config) in readings {
        let lifetimes = lifetimes_of_20_seeds(&LearnerSpec::Bo(config), &life, false);
        let best_after = |n| median_best_after(&lifetimes, n);
        println!(
            "{name}: median best after 10 trials {:.3}, after 50 {:.3}",
            best_after(10),
            best_after(50)
        );
    }
}

//! Restricted communication (SPEC §8): separate maps out of range and their exact merge when a
//! link comes up, relay along chains or one hop per step, losses, the link stream's
//! determinism, the episode's independence of the communication setting, teammates absent from
//! the vector, observations from the UAV's own map, and the `[comm]` config.

use firefront_sim::belief::BeliefMap;
use firefront_sim::evaluation::run_episode;
use firefront_sim::observation::Renderer;
use firefront_sim::policy::{Heuristic, Policy, Still};
use firefront_sim::{CommConfig, Env, EnvConfig, Observations, Pose, UavKind};

fn env(kind: UavKind, agents: usize, range: f64, loss: f64, relay: bool) -> Env {
    let mut cfg = EnvConfig::paper(kind, agents);
    cfg.comm = CommConfig { range, loss, relay };
    Env::new(cfg).unwrap()
}

fn at(x: f64, y: f64) -> Pose {
    Pose { x, y, psi: 0.0, phi: 0.0 }
}

/// Whether two maps hold the same belief and coverage age in every cell.
fn same(a: &BeliefMap, b: &BeliefMap) -> bool {
    a.belief() == b.belief() && (0..a.len()).all(|c| a.age(c) == b.age(c))
}

/// Whether `map` has measured cell `(i, j)` (of a 100-wide grid).
fn knows(map: &BeliefMap, i: usize, j: usize) -> bool {
    map.age(i * 100 + j) < 255
}

/// Multi-copter steps that move every UAV north by one cell after being placed one cell south
/// of `targets`, so that the step measures from exactly there.
fn step_at(env: &mut Env, targets: &[Pose]) {
    let south: Vec<Pose> = targets.iter().map(|p| at(p.x - 1.0, p.y)).collect();
    env.set_poses(&south).unwrap();
    env.step(&vec![0; targets.len()]).unwrap();
    assert_eq!(env.poses(), targets);
}

#[test]
fn out_of_range_maps_stay_apart_and_merge_exactly_when_a_link_comes_up() {
    let mut e = env(UavKind::MultiCopter, 2, 15.0, 0.0, true);
    e.reset(3);
    let (far0, far1) = (at(20.5, 20.5), at(80.5, 80.5));
    step_at(&mut e, &[far0, far1]);
    assert!(!e.linked(0, 1) && !e.reaches(0, 1));
    // Each map holds its own footprint only; the team knowledge holds both.
    assert!(knows(e.map_of(0), 20, 20) && !knows(e.map_of(0), 80, 80));
    assert!(knows(e.map_of(1), 80, 80) && !knows(e.map_of(1), 20, 20));
    assert!(knows(e.belief_map(), 20, 20) && knows(e.belief_map(), 80, 80));
    step_at(&mut e, &[at(21.5, 20.5), far1]);
    assert!(!same(e.map_of(0), e.map_of(1)));
    // Within range: both maps become the merge of everything measured, the team knowledge.
    step_at(&mut e, &[at(50.5, 40.5), at(50.5, 50.5)]);
    assert!(e.linked(0, 1) && e.reaches(1, 0));
    assert!(same(e.map_of(0), e.belief_map()) && same(e.map_of(1), e.belief_map()));
    // The merge keeps each cell's most recent measurement: UAV 1's cell (80, 80) is 2 steps old.
    assert_eq!(e.map_of(0).age(80 * 100 + 80), 1);
}

#[test]
fn relay_merges_a_chain_in_one_step_and_direct_links_one_hop_per_step() {
    // 0 — 1 — 2, 10 cells apart with a range of 12: 0 and 2 are not in range of each other.
    let chain = [at(20.5, 50.5), at(30.5, 50.5), at(40.5, 50.5)];
    let mut relay = env(UavKind::MultiCopter, 3, 12.0, 0.0, true);
    relay.reset(5);
    step_at(&mut relay, &chain);
    assert!(relay.linked(0, 1) && relay.linked(1, 2) && !relay.linked(0, 2));
    assert!(relay.reaches(0, 2));
    for a in 0..3 {
        assert!(same(relay.map_of(a), relay.belief_map()), "UAV {a}");
    }

    let mut direct = env(UavKind::MultiCopter, 3, 12.0, 0.0, false);
    direct.reset(5);
    step_at(&mut direct, &chain);
    assert!(!direct.reaches(0, 2) && direct.reaches(0, 1));
    // Cell (49, 50) is seen by UAV 2 alone, cell (11, 50) by UAV 0 alone.
    let (m0, m1, m2) = (direct.map_of(0), direct.map_of(1), direct.map_of(2));
    assert!(!knows(m0, 49, 50) && knows(m1, 49, 50) && knows(m2, 49, 50));
    assert!(knows(m0, 11, 50) && knows(m1, 11, 50) && !knows(m2, 11, 50));
    assert!(same(m1, direct.belief_map()));
    // One step later UAV 0 has UAV 2's measurement through UAV 1's map.
    step_at(&mut direct, &[at(21.5, 50.5), at(31.5, 50.5), at(41.5, 50.5)]);
    assert!(knows(direct.map_of(0), 49, 50));
    assert_eq!(direct.map_of(0).age(49 * 100 + 50), 1);
}

#[test]
fn a_loss_of_almost_one_almost_never_merges() {
    // Fixed-wing UAVs never share a position, so with range 0 there is no link at all.
    let run = |range: f64, loss: f64| {
        let mut e = env(UavKind::FixedWing, 3, range, loss, true);
        let mut obs = Observations::new(e.observation_shape(), 3);
        let mut links = 0;
        e.reset(11);
        let mut policy = Heuristic::default();
        let mut actions = [0; 3];
        while !e.is_over() {
            policy.act(&e, None, &mut actions);
            e.step(&actions).unwrap();
            links += (0..3).flat_map(|a| (a + 1..3).map(move |b| (a, b))).filter(|&(a, b)| e.linked(a, b)).count();
        }
        e.observe(&mut obs).unwrap();
        (links, e.own_score(), obs.images, (0..3).map(|a| e.map_of(a).clone()).collect::<Vec<_>>())
    };
    let (links, own, images, maps) = run(f64::INFINITY, 1.0 - 1e-9);
    let (none, own_none, images_none, maps_none) = run(0.0, 0.0);
    assert_eq!((links, none), (0, 0));
    assert_eq!(own, own_none);
    assert_eq!(images, images_none);
    assert!(maps.iter().zip(&maps_none).all(|(a, b)| same(a, b)));
    // A loss of one half does merge.
    let (half, own_half, _, _) = run(f64::INFINITY, 0.5);
    assert!(half > 100, "{half} links up in 320 steps × 3 pairs");
    assert!(own_half < own, "merging helps the own maps: {own_half} vs {own}");
}

/// The links of every step of an episode of `seed` with the still policy.
fn link_history(e: &mut Env, seed: u64) -> Vec<bool> {
    e.reset(seed);
    let mut out = Vec::new();
    let n = e.agents();
    while !e.is_over() {
        e.step(&vec![0; n]).unwrap();
        out.extend((0..n).flat_map(|a| (0..n).map(move |b| (a, b))).map(|(a, b)| a != b && e.linked(a, b)));
    }
    out
}

#[test]
fn the_seed_fixes_the_link_draws() {
    let mut e = env(UavKind::FixedWing, 4, f64::INFINITY, 0.5, true);
    let first = link_history(&mut e, 21);
    let mut other = env(UavKind::FixedWing, 4, f64::INFINITY, 0.5, true);
    link_history(&mut other, 99);
    assert_eq!(first, link_history(&mut other, 21));
    assert_ne!(first, link_history(&mut other, 22));
    let up = first.iter().filter(|&&l| l).count() as f64 / first.len() as f64;
    // 12 of every 16 entries are links (the diagonal is not): half of them up.
    assert!((up - 0.375).abs() < 0.03, "{up}");
}

#[test]
fn the_episode_of_a_seed_is_the_same_for_every_comm_setting() {
    let settings = [
        CommConfig::default(),
        CommConfig { range: 20.0, loss: 0.0, relay: true },
        CommConfig { range: 5.0, loss: 0.3, relay: false },
    ];
    for kind in [UavKind::FixedWing, UavKind::MultiCopter] {
        let mut runs = Vec::new();
        for comm in &settings {
            let mut cfg = EnvConfig::paper(kind, 3);
            cfg.comm = comm.clone();
            let mut e = Env::new(cfg).unwrap();
            e.reset(1_000_000_007);
            let start = (e.poses().to_vec(), e.cell_states().to_vec());
            // A policy that ignores the maps: the UAVs fly the same paths, so the team knowledge,
            // the reward and the score must be the same whatever reaches whom.
            let mut obs = Observations::new(e.observation_shape(), 3);
            let r = run_episode(&mut e, &mut Still, 1_000_000_007, false, &mut obs).unwrap();
            runs.push((start, e.cell_states().to_vec(), r.score, r.team_return, r.missed, e.own_score()));
        }
        let full = &runs[0];
        assert_eq!(full.2, full.5, "own-map score is the score with perfect communication");
        for r in &runs[1..] {
            assert_eq!((&r.0, &r.1, r.2, r.3, &r.4), (&full.0, &full.1, full.2, full.3, &full.4), "{kind}");
            assert!(r.5 >= r.2, "own-map score {} below the team's {}", r.5, r.2);
        }
    }
}

#[test]
fn unreachable_teammates_are_absent_from_the_vector() {
    for kind in [UavKind::FixedWing, UavKind::MultiCopter] {
        let mut full = env(kind, 3, f64::INFINITY, 0.0, true);
        let mut cut = env(kind, 3, 15.0, 0.0, true);
        let poses = [at(30.5, 30.5), at(40.5, 30.5), at(90.5, 90.5)];
        let (mut of, mut oc) =
            (Observations::new(full.observation_shape(), 3), Observations::new(cut.observation_shape(), 3));
        for e in [&mut full, &mut cut] {
            e.reset(4);
            e.set_poses(&poses).unwrap();
            e.step(&[1, 1, 1]).unwrap();
        }
        full.observe(&mut of).unwrap();
        cut.observe(&mut oc).unwrap();
        assert_eq!(of.reachable(), None);
        // UAV 0 reaches 1, not 2; UAV 1 reaches 0, not 2; UAV 2 reaches nobody.
        assert_eq!(oc.reachable(), Some(&[true, false, true, false, false, false][..]));
        assert_eq!(cut.reachable(), oc.reachable());
        let vl = full.observation_shape().vector_len;
        let own = vl - 8;
        for a in 0..3 {
            let (f, c) = (&of.vectors[a * vl..(a + 1) * vl], &oc.vectors[a * vl..(a + 1) * vl]);
            assert_eq!(f[..own], c[..own]);
            for (k, present) in oc.reachable().unwrap()[2 * a..2 * a + 2].iter().enumerate() {
                let (fb, cb) = (&f[own + 4 * k..own + 4 * k + 4], &c[own + 4 * k..own + 4 * k + 4]);
                if *present {
                    assert_eq!(fb, cb);
                } else {
                    assert_eq!(cb, [0.0; 4]);
                    assert_ne!(fb, [0.0; 4]);
                }
            }
        }
        // The same through observe_agent.
        let (mut img, mut vec) = (vec![0.0; cut.observation_shape().image_len()], vec![0.0; vl]);
        cut.observe_agent(2, &mut img, &mut vec).unwrap();
        assert_eq!(vec, oc.vectors[2 * vl..]);
        assert_eq!(img, oc.images[2 * img.len()..]);
    }
}

#[test]
fn images_are_rendered_from_the_uavs_own_map() {
    let mut e = env(UavKind::FixedWing, 3, 10.0, 0.2, false);
    let mut obs = Observations::new(e.observation_shape(), 3);
    let mut policy = Heuristic::default();
    let mut actions = [0; 3];
    e.reset(8);
    for _ in 0..60 {
        policy.act(&e, None, &mut actions);
        e.step(&actions).unwrap();
    }
    e.observe(&mut obs).unwrap();
    let il = e.observation_shape().image_len();
    let mut r = Renderer::new(&e.config().observation, 100, 100);
    let mut img = vec![0.0; il];
    for a in 0..3 {
        r.prepare(e.map_of(a));
        r.render(e.kind(), &e.poses()[a], &mut img);
        assert_eq!(img, obs.images[a * il..(a + 1) * il], "UAV {a}");
    }
    assert!((0..3).any(|a| !same(e.map_of(a), e.belief_map())), "some UAV knows less than the team");
}

#[test]
fn own_map_fire_miss_is_at_least_the_team_fire_miss() {
    let mut e = env(UavKind::MultiCopter, 3, 20.0, 0.1, true);
    let mut policy = Heuristic::default();
    let mut actions = [0; 3];
    e.reset(2);
    let mut own_sum = 0.0;
    while !e.is_over() {
        policy.act(&e, None, &mut actions);
        let info = e.step(&actions).unwrap();
        assert!(info.own_fire_miss >= info.fire_miss, "step {}", info.t);
        own_sum += info.own_fire_miss;
    }
    assert!((own_sum - e.own_score()).abs() < 1e-12);
    let mut full = env(UavKind::MultiCopter, 3, f64::INFINITY, 0.0, true);
    full.reset(2);
    let info = full.step(&[0, 1, 2]).unwrap();
    assert_eq!(info.own_fire_miss, info.fire_miss);
    assert!(!full.is_restricted() && e.is_restricted());
}

#[test]
fn comm_config_round_trips_and_rejects_bad_values() {
    let parse = |text: &str| toml::from_str::<EnvConfig>(text);
    assert_eq!(parse("").unwrap().comm, CommConfig::default());
    for text in ["[comm]\nrange = inf\n", "[comm]\nrange = \"inf\"\n"] {
        assert_eq!(parse(text).unwrap().comm.range, f64::INFINITY, "{text}");
    }
    // Perfect communication is written without a section; anything else round-trips.
    assert!(!toml::to_string(&EnvConfig::default()).unwrap().contains("comm"));
    let mut cfg =
        EnvConfig { comm: CommConfig { range: f64::INFINITY, loss: 0.25, relay: false }, ..Default::default() };
    let text = toml::to_string(&cfg).unwrap();
    assert!(text.contains("range = \"inf\""), "{text}");
    assert_eq!(parse(&text).unwrap(), cfg);
    cfg.comm.range = 12.5;
    assert_eq!(parse(&toml::to_string(&cfg).unwrap()).unwrap(), cfg);
    for (text, key) in [
        ("[comm]\nloss = 1.0\n", "comm.loss"),
        ("[comm]\nloss = -0.1\n", "comm.loss"),
        ("[comm]\nrange = -1\n", "comm.range"),
        ("[comm]\nrange = nan\n", "comm.range"),
    ] {
        let err = Env::new(parse(text).unwrap()).unwrap_err().to_string();
        assert!(err.contains(key), "{text}: {err}");
    }
    assert!(parse("[comm]\nrange = \"far\"\n").unwrap_err().to_string().contains("inf"));
    assert!(parse("[comm]\nrelay = 1\n").is_err());
}

#[test]
fn a_batch_renders_and_flags_as_its_environments() {
    let mut cfg = EnvConfig::paper(UavKind::MultiCopter, 3);
    cfg.comm = CommConfig { range: 25.0, loss: 0.3, relay: true };
    let mut batch = firefront_sim::EnvBatch::new(cfg.clone(), 2, 2).unwrap();
    let mut single: Vec<Env> = (0..2).map(|_| Env::new(cfg.clone()).unwrap()).collect();
    batch.reset(&[5, 6]).unwrap();
    for (e, s) in single.iter_mut().zip([5, 6]) {
        e.reset(s);
    }
    let mut obs = batch.observation_buffers();
    let mut one = Observations::new(single[0].observation_shape(), 3);
    let mut infos = Vec::new();
    for t in 0..30 {
        let actions: Vec<usize> = (0..6).map(|k| (k + t) % 4).collect();
        batch.step(&actions, Some(&mut obs), &mut infos).unwrap();
        let mut flags = Vec::new();
        for (e, env) in single.iter_mut().enumerate() {
            assert_eq!(env.step(&actions[3 * e..3 * e + 3]).unwrap(), infos[e]);
            env.observe(&mut one).unwrap();
            let (il, vl) = (one.images.len(), one.vectors.len());
            assert_eq!(one.images, obs.images[e * il..(e + 1) * il]);
            assert_eq!(one.vectors, obs.vectors[e * vl..(e + 1) * vl]);
            flags.extend_from_slice(one.reachable().unwrap());
        }
        assert_eq!(obs.reachable(), Some(&flags[..]));
    }
}

#[test]
fn with_relay_the_uavs_that_reach_each_other_hold_one_map() {
    // What lets the heuristic find the front once per connected component: after every step,
    // the maps of UAVs in one component are identical (without relay they need not be).
    let mut differ_without_relay = 0;
    for relay in [true, false] {
        let mut e = env(UavKind::MultiCopter, 5, 15.0, 0.2, relay);
        let mut h = Heuristic::default();
        let mut actions = vec![0; 5];
        e.reset(1_000_000_007);
        while !e.is_over() {
            h.act(&e, None, &mut actions);
            e.step(&actions).unwrap();
            for a in 0..5 {
                for b in (a + 1..5).filter(|&b| e.reaches(a, b)) {
                    let one = same(e.map_of(a), e.map_of(b));
                    assert!(one || !relay, "UAVs {a} and {b} reach each other at t = {} with other maps", e.t());
                    differ_without_relay += !one as usize;
                }
            }
        }
    }
    assert!(differ_without_relay > 0, "without relay, neighbours' maps differ at some step");
}

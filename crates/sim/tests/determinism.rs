//! Determinism: the same seed and config give the same episode, bit for bit, on every run and
//! whatever the number of threads.

use firefront_sim::evaluation::evaluate;
use firefront_sim::policy::{self, Policy};
use firefront_sim::{Env, EnvBatch, EnvConfig, Observations, StepInfo, UavKind, seeds};
use rand::RngExt;

/// A fingerprint of a whole episode: every step's info and a hash of every observation.
fn episode(kind: UavKind, seed: u64) -> (Vec<StepInfo>, Vec<u64>) {
    let mut env = Env::new(EnvConfig::paper(kind, 3)).unwrap();
    env.reset(seed);
    let mut obs = Observations::new(env.observation_shape(), 3);
    let mut rng = seeds::stream(seed, 42);
    let (mut infos, mut hashes) = (Vec::new(), Vec::new());
    while !env.is_over() {
        env.observe(&mut obs).unwrap();
        hashes.push(
            obs.images
                .iter()
                .chain(&obs.vectors)
                .fold(0xcbf29ce484222325u64, |h, v| (h ^ v.to_bits() as u64).wrapping_mul(0x100000001b3)),
        );
        let a: Vec<usize> = (0..3).map(|_| rng.random_range(0..kind.n_actions())).collect();
        infos.push(env.step(&a).unwrap());
    }
    (infos, hashes)
}

#[test]
fn same_seed_same_episode() {
    for kind in [UavKind::FixedWing, UavKind::MultiCopter] {
        let a = episode(kind, 11);
        let b = episode(kind, 11);
        assert_eq!(a.0, b.0);
        assert_eq!(a.1, b.1);
        let c = episode(kind, 12);
        assert_ne!(a.1, c.1, "different seeds should give different episodes");
    }
}

#[test]
fn reset_replays_the_episode() {
    let mut env = Env::new(EnvConfig::paper(UavKind::FixedWing, 2)).unwrap();
    let run = |env: &mut Env| {
        env.reset(5);
        (0..320).map(|t| env.step(&[t % 2, (t / 3) % 2]).unwrap()).collect::<Vec<_>>()
    };
    let first = run(&mut env);
    env.reset(6);
    env.step(&[0, 0]).unwrap();
    assert_eq!(run(&mut env), first);
}

#[test]
fn fire_does_not_depend_on_the_uavs() {
    let mut a = Env::new(EnvConfig::paper(UavKind::FixedWing, 1)).unwrap();
    let mut b = Env::new(EnvConfig::paper(UavKind::MultiCopter, 5)).unwrap();
    a.reset(77);
    b.reset(77);
    for _ in 0..320 {
        let ia = a.step(&[0]).unwrap();
        let ib = b.step(&[1, 2, 3, 0, 1]).unwrap();
        assert_eq!(ia.burning, ib.burning);
        assert_eq!(a.cell_states(), b.cell_states());
    }
}

#[test]
fn batch_is_the_same_for_any_thread_count() {
    let cfg = EnvConfig::paper(UavKind::FixedWing, 3);
    let run = |threads: usize| {
        let mut batch = EnvBatch::new(cfg.clone(), 4, threads).unwrap();
        batch.reset(&[1, 2, 3, 4]).unwrap();
        let mut obs = batch.observation_buffers();
        let mut infos = Vec::new();
        let mut all = Vec::new();
        let mut rng = seeds::stream(9, 9);
        for _ in 0..60 {
            let actions: Vec<usize> = (0..12).map(|_| rng.random_range(0..2)).collect();
            batch.step(&actions, Some(&mut obs), &mut infos).unwrap();
            all.extend(infos.iter().copied());
        }
        (all, obs.images.clone())
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one.0, two.0);
    assert!(one.1 == two.1);
    // A batch environment behaves like a lone one.
    let mut env = Env::new(cfg.clone()).unwrap();
    env.reset(3);
    let mut rng = seeds::stream(9, 9);
    for step in 0..60 {
        let actions: Vec<usize> = (0..12).map(|_| rng.random_range(0..2)).collect();
        assert_eq!(env.step(&actions[6..9]).unwrap(), one.0[step * 4 + 2]);
    }
}

#[test]
fn evaluation_is_the_same_for_any_thread_count() {
    let mut cfg = EnvConfig::paper(UavKind::MultiCopter, 2);
    cfg.episode.length = 100;
    let seeds: Vec<u64> = (100..112).collect();
    for name in policy::BUILTIN {
        let make = || -> Box<dyn Policy> { policy::builtin(name).unwrap() };
        let one = evaluate(&cfg, &make, &seeds, 1, false, &|| {}).unwrap();
        let three = evaluate(&cfg, &make, &seeds, 3, true, &|| {}).unwrap();
        assert_eq!(one.scores, three.scores, "{name}");
        assert_eq!(one.burning_mean, three.burning_mean);
    }
}

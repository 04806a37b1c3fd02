//! Criterion benchmarks of the simulator's hot paths: a fire step, the fire of a whole episode
//! (also with the fire shifts of SPEC §10),
//! an environment step without and with observations for 3 UAVs of each type, and a batch of
//! environments stepped on 2 threads. `cargo bench -p firefront-sim`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use firefront_sim::fire::Fire;
use firefront_sim::timeline::FireTimeline;
use firefront_sim::{Env, EnvBatch, EnvConfig, Observations, UavKind, seeds};
use rand::RngExt;
use std::hint::black_box;

fn fire(c: &mut Criterion) {
    let cfg = EnvConfig::default();
    // A fire 40 steps in: a wide burning ring, as late in an episode.
    let mut rng = seeds::stream(1, seeds::FIRE_STREAM);
    let mut f = Fire::new(&cfg.fire, &mut rng);
    for _ in 0..40 {
        f.step(&mut rng);
    }
    let mut g = c.benchmark_group("fire");
    g.bench_function("step_at_40_burning_ring", |b| {
        b.iter_batched_ref(
            || (f.clone(), rng.clone()),
            |(f, r)| black_box(f.step(r).0.len()),
            criterion::BatchSize::SmallInput,
        )
    });
    g.bench_function("episode_timeline_76_steps", |b| {
        b.iter(|| black_box(FireTimeline::simulate(&cfg.fire, black_box(3), FireTimeline::steps_for(&cfg)).steps()))
    });
    // The fire shifts of SPEC §10 at the `terrain` and `wind-shift` scenarios' strengths: the
    // layout's draws at reset and the κ-per-cell path of the fire step.
    let shifted = firefront_sim::FireConfig {
        wind_change: 0.05,
        ignitions: 2,
        breaks: 3,
        kappa_variation: 0.5,
        ..cfg.fire.clone()
    };
    g.bench_function("episode_timeline_76_steps_shifted", |b| {
        b.iter(|| black_box(FireTimeline::simulate(&shifted, black_box(3), FireTimeline::steps_for(&cfg)).steps()))
    });
    g.finish();
}

fn env_steps(c: &mut Criterion) {
    let mut g = c.benchmark_group("env_step");
    g.throughput(Throughput::Elements(1));
    for kind in [UavKind::FixedWing, UavKind::MultiCopter] {
        for observe in [false, true] {
            let mut env = Env::new(EnvConfig::paper(kind, 3)).unwrap();
            let mut obs = Observations::new(env.observation_shape(), 3);
            let mut rng = seeds::stream(0, seeds::POLICY_STREAM);
            let mut seed = 0;
            let name = format!("{}_3uav_{}", kind, if observe { "observe" } else { "no_obs" });
            // Steps only: resets (which simulate the episode's fire) are not timed here; they
            // are in `fire/episode_timeline` and `episode/`.
            g.bench_function(&name, |b| {
                b.iter_custom(|iters| {
                    let mut total = std::time::Duration::ZERO;
                    for _ in 0..iters {
                        if env.is_over() {
                            seed += 1;
                            env.reset(seed);
                        }
                        let a = [
                            rng.random_range(0..kind.n_actions()),
                            rng.random_range(0..kind.n_actions()),
                            rng.random_range(0..kind.n_actions()),
                        ];
                        let start = std::time::Instant::now();
                        black_box(env.step(&a).unwrap());
                        if observe {
                            env.observe(&mut obs).unwrap();
                        }
                        total += start.elapsed();
                    }
                    total
                })
            });
        }
    }
    g.finish();
    let mut g = c.benchmark_group("episode");
    g.throughput(Throughput::Elements(320));
    g.sample_size(20);
    let mut env = Env::new(EnvConfig::paper(UavKind::FixedWing, 3)).unwrap();
    let mut rng = seeds::stream(0, seeds::POLICY_STREAM);
    let mut seed = 0;
    g.bench_function("fixed-wing_3uav_no_obs_with_reset", |b| {
        b.iter(|| {
            seed += 1;
            env.reset(seed);
            while !env.is_over() {
                let a = [rng.random_range(0..2), rng.random_range(0..2), rng.random_range(0..2)];
                black_box(env.step(&a).unwrap());
            }
        })
    });
    g.finish();
}

fn batch(c: &mut Criterion) {
    let mut g = c.benchmark_group("batch");
    let n = 8;
    g.throughput(Throughput::Elements(n as u64));
    let mut batch = EnvBatch::new(EnvConfig::paper(UavKind::FixedWing, 3), n, 2).unwrap();
    let mut obs = batch.observation_buffers();
    let mut infos = Vec::new();
    let mut rng = seeds::stream(0, seeds::POLICY_STREAM);
    let mut actions = vec![0usize; n * 3];
    let mut round = 0u64;
    g.bench_function("fixed-wing_3uav_x8_observe_2_threads", |b| {
        b.iter(|| {
            if batch.envs()[0].is_over() {
                round += 1;
                let s: Vec<u64> = (0..n as u64).map(|e| round * 100 + e).collect();
                batch.reset(&s).unwrap();
            }
            for a in actions.iter_mut() {
                *a = rng.random_range(0..2);
            }
            batch.step(&actions, Some(&mut obs), &mut infos).unwrap();
            black_box(infos.len())
        })
    });
    g.finish();
}

criterion_group!(benches, fire, env_steps, batch);
criterion_main!(benches);

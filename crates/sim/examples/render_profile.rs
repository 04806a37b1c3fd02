//! Rendering speed and a fingerprint of its output: `cargo run --release -p firefront-sim
//! --example render_profile [EPISODES]` plays EPISODES (default 12) random-policy episodes of
//! 3 UAVs for each UAV type and observation config below, renders every UAV's image at every
//! step twice, from the belief map (as the environment does) with the AVX2 sampling where the
//! CPU has it, and from [`SeenCells`] (as the replay memory does) with the scalar loop, and prints
//! the time per image of each (the per-step `prepare` included) and an FNV-1a hash of every
//! image's bits. An optimisation of the renderer that changes no maths keeps the hashes.

use firefront_sim::belief::SeenCells;
use firefront_sim::observation::Renderer;
use firefront_sim::{Env, EnvConfig, ObservationConfig, UavKind, seeds};
use rand::RngExt;
use std::time::{Duration, Instant};

fn fnv(h: &mut u64, v: &[f32]) {
    for x in v {
        for b in x.to_bits().to_le_bytes() {
            *h = (*h ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
    }
}

fn main() {
    let episodes: u64 = std::env::args().nth(1).map(|a| a.parse().expect("EPISODES: a number")).unwrap_or(12);
    let configs = [(16, vec![2, 8]), (16, vec![1]), (25, vec![1, 4]), (100, vec![1]), (15, vec![3, 7])];
    for kind in [UavKind::FixedWing, UavKind::MultiCopter] {
        for (size, scales) in &configs {
            let (mut t_grid, mut t_seen, mut images) = (Duration::ZERO, Duration::ZERO, 0u64);
            let mut cfg = EnvConfig::paper(kind, 3);
            cfg.observation = ObservationConfig { size: *size, scales: scales.clone() };
            let mut env = Env::new(cfg.clone()).unwrap();
            let (h, w) = (cfg.fire.height, cfg.fire.width);
            let mut renderer = Renderer::new(&cfg.observation, h, w);
            let mut scalar = Renderer::new(&cfg.observation, h, w).with_simd(false);
            let mut img = vec![0.0f32; cfg.observation.image_len()];
            let mut rng = seeds::stream(0, seeds::POLICY_STREAM);
            let (mut hash, mut seen) = (0xcbf2_9ce4_8422_2325u64, vec![0i32; h * w]);
            for ep in 0..episodes {
                env.reset(ep);
                while !env.is_over() {
                    let a: Vec<usize> = (0..3).map(|_| rng.random_range(0..kind.n_actions())).collect();
                    env.step(&a).unwrap();
                    let map = env.belief_map();
                    let now = env.t() as i32;
                    for (c, s) in seen.iter_mut().enumerate() {
                        *s = now - map.age(c) as i32;
                    }
                    let start = Instant::now();
                    renderer.prepare(map);
                    t_grid += start.elapsed();
                    for pose in env.poses() {
                        let start = Instant::now();
                        renderer.render(kind, pose, &mut img);
                        t_grid += start.elapsed();
                        fnv(&mut hash, &img);
                    }
                    let start = Instant::now();
                    scalar.prepare_from(&SeenCells::new(map.belief(), &seen, now));
                    t_seen += start.elapsed();
                    for pose in env.poses() {
                        let start = Instant::now();
                        scalar.render(kind, pose, &mut img);
                        t_seen += start.elapsed();
                        fnv(&mut hash, &img);
                    }
                    images += env.poses().len() as u64;
                }
            }
            let per = |t: Duration| t.as_secs_f64() * 1e6 / images as f64;
            println!(
                "{kind:<12} size {size:>3} scales {:<7}: hash {hash:016x}; µs per image: {:7.2} (AVX2 where the CPU has it), {:7.2} (scalar), prepare included",
                format!("{scales:?}"),
                per(t_grid),
                per(t_seen)
            );
        }
    }
}

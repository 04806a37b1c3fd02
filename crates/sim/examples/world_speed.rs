//! Whole-episode speed of the paper's world against a scenario's (SPEC §10): episodes of random
//! actions without observations, reset (which simulates the episode's fire) included, the two
//! worlds interleaved in rounds so that a shared machine's noise falls on both alike.
//!
//! `cargo run --release -p firefront-sim --example world_speed -- [SCENARIO] [EPISODES] [ROUNDS]`
//! (default scenarios/field.toml, 40 episodes, 5 rounds; one thread). Prints each world's
//! steps/s per round and the median ratio.

use std::time::Instant;

use firefront_sim::policy::{Policy, RandomPolicy};
use firefront_sim::scenario::Scenario;
use firefront_sim::{Env, EnvConfig};

fn steps_per_sec(cfg: &EnvConfig, episodes: u64) -> f64 {
    let mut env = Env::new(cfg.clone()).expect("a valid config");
    let mut policy = RandomPolicy::default();
    let mut actions = vec![0; cfg.uav.agents];
    let start = Instant::now();
    let mut steps = 0u64;
    for seed in 0..episodes {
        env.reset(seed);
        policy.reset(&env).expect("random acts anywhere");
        while !env.is_over() {
            policy.act(&env, None, &mut actions);
            std::hint::black_box(env.step(&actions).expect("valid actions"));
            steps += 1;
        }
    }
    steps as f64 / start.elapsed().as_secs_f64()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args.first().map_or("scenarios/field.toml", String::as_str);
    let episodes = args.get(1).map_or(40, |s| s.parse().expect("EPISODES: a whole number"));
    let rounds = args.get(2).map_or(5, |s| s.parse().expect("ROUNDS: a whole number"));
    let paper = EnvConfig::default();
    let world = Scenario::load(std::path::Path::new(path)).and_then(|s| s.apply(&paper)).unwrap_or_else(|e| {
        eprintln!("world_speed: {e}");
        std::process::exit(2)
    });
    let mut ratios = Vec::new();
    for r in 0..rounds {
        let a = steps_per_sec(&paper, episodes);
        let b = steps_per_sec(&world, episodes);
        println!("round {r}: paper {a:.0} steps/s, {path} {b:.0} steps/s, ratio {:.3}", b / a);
        ratios.push(b / a);
    }
    ratios.sort_by(f64::total_cmp);
    println!("median ratio {:.3} over {rounds} rounds of {episodes} episodes", ratios[ratios.len() / 2]);
}

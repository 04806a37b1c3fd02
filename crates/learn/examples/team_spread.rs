//! How often the copies of a deployed model share a spot: a diagnostic for MSTA teams.
//!
//! `cargo run --release -p firefront-learn --example team_spread -- MODEL_DIR AGENTS EPISODES
//! [FIRST_SEED]` plays greedy episodes (validation seeds by default) and prints, per episode, the
//! fraction of steps at which two UAVs are within one cell of each other, and the score. Copies
//! of one deterministic network that meet on the same cell see the same observation and stay
//! together from then on, which the multi-copter's grid moves make likely.

use std::path::PathBuf;
use std::sync::Arc;

use firefront_learn::{NativeModel, NativePolicy};
use firefront_sim::policy::Policy;
use firefront_sim::seeds::VALIDATION_SEEDS;
use firefront_sim::{Env, Observations};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(args.len() >= 4, "usage: team_spread MODEL_DIR AGENTS EPISODES [FIRST_SEED]");
    let model = Arc::new(NativeModel::load(&PathBuf::from(&args[1]))?);
    let mut cfg = model.config().env.clone();
    let mut policy = NativePolicy::new(model);
    cfg.uav.agents = args[2].parse()?;
    let episodes: u64 = args[3].parse()?;
    let first = args.get(4).map(|s| s.parse()).transpose()?.unwrap_or(VALIDATION_SEEDS.start);
    let mut env = Env::new(cfg)?;
    let mut obs = Observations::new(env.observation_shape(), env.agents());
    let mut actions = vec![0; env.agents()];
    let (mut close_sum, mut score_sum) = (0.0, 0.0);
    for k in 0..episodes {
        env.reset(first + k);
        policy.reset(&env)?;
        let (mut close, mut steps) = (0u32, 0u32);
        while !env.is_over() {
            env.observe(&mut obs)?;
            policy.act(&env, Some(&obs), &mut actions);
            env.step(&actions)?;
            let p = env.poses();
            let near = (0..p.len()).any(|a| (a + 1..p.len()).any(|b| (p[a].x - p[b].x).hypot(p[a].y - p[b].y) <= 1.0));
            close += near as u32;
            steps += 1;
        }
        let frac = close as f64 / steps as f64;
        println!("seed {}: UAVs within one cell {:.0} % of steps, score {:.3}", first + k, 100.0 * frac, env.score());
        close_sum += frac;
        score_sum += env.score();
    }
    println!(
        "mean: within one cell {:.0} % of steps, score {:.3}",
        100.0 * close_sum / episodes as f64,
        score_sum / episodes as f64
    );
    Ok(())
}

//! A deployed model on a training run's own validation: the yardstick a run's `val_all` column
//! uses, for a model that run did not train (a teacher, an ensemble, another run's network).
//!
//! `cargo run --release -p firefront-learn --example validate_model -- CONFIG MODEL_DIR...`
//! plays, for each model and each of the run's validation team sizes (`train.eval_sizes`), its
//! first `train.eval_episodes` validation seeds, each in the world of `train.scenarios` that the
//! seed draws, and again in the config's own world (`env`), as training's validation does, and
//! prints the mean All of each and the mean over both and the sizes (the log's `val_all`). One
//! thread; the same numbers as the run's validation of the same network.

use std::path::PathBuf;
use std::sync::Arc;

use firefront_learn::TrainConfig;
use firefront_learn::train::play_seeds;
use firefront_learn::train::worlds::Worlds;
use firefront_learn::{NativeModel, NativePolicy};

/// Mean All of the first `episodes` validation seeds with `agents` UAVs in `worlds`, as
/// training's validation plays them ([`play_seeds`]).
fn mean_all(worlds: &Worlds, policy: &mut NativePolicy, episodes: u64, agents: usize) -> anyhow::Result<f64> {
    for world in &worlds.envs {
        let mut env = world.clone();
        env.uav.agents = agents;
        policy.model().check_env(&env)?;
    }
    let scores =
        play_seeds(worlds, 0..episodes as usize, agents, |env, obs, a| policy.act_recording(env, obs, a, None))?;
    Ok(scores.iter().sum::<f64>() / episodes as f64)
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(args.len() >= 3, "usage: validate_model CONFIG MODEL_DIR...");
    let cfg = TrainConfig::load(&PathBuf::from(&args[1]))?;
    let scratch = tempfile::tempdir()?;
    let mixture = Worlds::of_run(&cfg, scratch.path(), false)?;
    let own = Worlds::single(&cfg.env);
    let episodes = cfg.train.eval_episodes as u64;
    for dir in &args[2..] {
        let mut policy = NativePolicy::new(Arc::new(NativeModel::load(&PathBuf::from(dir))?));
        let mut total = 0.0;
        let sizes = cfg.eval_sizes();
        for &agents in &sizes {
            let m = if mixture.is_mixture() { mean_all(&mixture, &mut policy, episodes, agents)? } else { f64::NAN };
            let e = mean_all(&own, &mut policy, episodes, agents)?;
            let both = if m.is_nan() { e } else { (m + e) / 2.0 };
            println!("{dir}: {agents} UAVs: mixture All {m:.4}, env All {e:.4}, both {both:.4}");
            total += both;
        }
        println!("{dir}: validation All {:.4}", total / sizes.len() as f64);
    }
    Ok(())
}

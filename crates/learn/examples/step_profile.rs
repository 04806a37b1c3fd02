//! Where a training step's time goes: `cargo run --release -p firefront-learn --example
//! step_profile -- CONFIG [STEPS]` times, on one libtorch thread, the parts of the work that one
//! gradient step of CONFIG brings with it (at its replay ratio): the environment frames, their
//! rendering and greedy forward passes (the acting), the replay sampling (rebuilding and
//! rendering the batch's observations), and the network's part (forwards, backward, Adam) as the
//! rest of `Learner::train_step`. The replay is first filled with 4 random episodes. Times are
//! the thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), so another process on the same core does
//! not inflate them; libtorch runs on this one thread.

use std::path::PathBuf;

use firefront_learn::config::TrainConfig;
use firefront_learn::controller::greedy_team;
use firefront_learn::dqn::Learner;
use firefront_learn::replay::Batch;
use firefront_sim::{Env, Observations};
use tch::Device;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(args.len() >= 2, "usage: step_profile CONFIG [STEPS]");
    let steps: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(200);
    let mut cfg = TrainConfig::load(&PathBuf::from(&args[1]))?;
    cfg.dqn.learning_starts = u64::MAX;
    cfg.replay.capacity = cfg.replay.capacity.min(20_000);
    tch::set_num_threads(1);
    let mut learner = Learner::new(&cfg, Device::Cpu)?;
    let mut env = Env::new(cfg.env.clone())?;
    let mut obs = Observations::new(env.observation_shape(), env.agents());
    for e in 0..4 {
        learner.play_episode(&mut env, e, &mut obs)?;
    }
    let frames_per_step = (1.0 / cfg.dqn.replay_ratio).round().max(1.0) as usize;
    let (bsz, n_step, gamma) = (cfg.dqn.batch_size, cfg.dqn.n_step, cfg.dqn.gamma);
    let (mut t_env, mut t_act, mut t_sample, mut t_step) = (0.0, 0.0, 0.0, 0.0);
    let mut actions = vec![0usize; env.agents()];
    let mut batch = Batch::default();
    let mut rng = learner.units[0].rng.clone();
    env.reset(99);
    let secs = |t0: f64| cpu_now() - t0;
    for _ in 0..steps {
        for _ in 0..frames_per_step {
            if env.is_over() {
                env.reset(99);
            }
            let t = cpu_now();
            env.observe(&mut obs)?;
            greedy_team(cfg.method, &learner.nets(), &learner.input, &env, &obs, &mut actions);
            t_act += secs(t);
            let t = cpu_now();
            env.step(&actions)?;
            t_env += secs(t);
        }
        let t = cpu_now();
        for u in &mut learner.units {
            u.replay.sample(bsz, n_step, gamma, &mut rng, &mut batch);
        }
        t_sample += secs(t);
        let t = cpu_now();
        learner.train_step().expect("the replay holds 4 episodes");
        t_step += secs(t);
    }
    // train_step samples too: its network part is its time less one sampling.
    let t_net = t_step - t_sample;
    let total = t_env + t_act + t_step;
    let ms = |t: f64| 1000.0 * t / steps as f64;
    println!(
        "{} with {} UAV(s), batch {bsz}, {frames_per_step} frames per gradient step; per gradient step, {steps} steps:",
        cfg.method.name(),
        cfg.env.uav.agents
    );
    for (name, t) in [
        ("environment frames", t_env),
        ("acting: render + greedy forward", t_act),
        ("replay sampling (rebuild + render)", t_sample),
        ("network: forwards, backward, Adam", t_net),
    ] {
        println!("  {name:<36} {:>7.2} ms  {:>5.1} %", ms(t), 100.0 * t / total);
    }
    println!("  {:<36} {:>7.2} ms  ({:.1} gradient steps/s)", "total", ms(total), steps as f64 / total);
    println!(
        "  replay: {:.0} bytes per team transition ({} memor{}), {} parameters",
        learner.replay_bytes_per_transition(),
        learner.units.len(),
        if learner.units.len() == 1 { "y" } else { "ies" },
        learner.parameter_count()
    );
    Ok(())
}

/// CPU time of the calling thread, in seconds.
fn cpu_now() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec into the valid pointer given.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

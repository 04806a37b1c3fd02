//! Where a training step's time goes: `cargo run --release -p firefront-learn --example
//! step_profile -- CONFIG [STEPS] [BACKEND]` times, on one thread, the parts of the work that
//! one gradient step of CONFIG brings with it (at its replay ratio): the environment frames,
//! their rendering and greedy forward passes (the acting), the replay sampling (rebuilding and
//! rendering the batch's observations), and the network's part (forwards, backward, Adam) as the
//! rest of `Learner::train_step`. BACKEND is `tch`, `native` or `both` (default: the config's
//! `dqn.backend`); `both` alternates the two learners step by step in one run and prints the
//! ratio. The replay is first filled with 4 random episodes. Times are the process's CPU time
//! (`CLOCK_PROCESS_CPUTIME_ID`: this thread's and the native learner's pool thread's), so
//! another process on the same core does not inflate them; libtorch runs on one thread. The replay's render cache is off: the profile stores no
//! frames of its own, so every sampling would copy; `scripts/bench-step.sh` times training with it.
//!
//! `step_profile CONFIG STEPS BACKEND THREADS` (THREADS a list such as `1,2`) profiles one
//! learner per thread count (`train.threads`), step by step in turn, on the wall-clock (the
//! threads' work is not on the calling thread's CPU clock), and prints each part's speed-up
//! over the first count, the serial fraction `f` that the whole step's speed-up `S` at `n`
//! threads gives (Amdahl: `S = 1 / (f + (1 − f) / n)`) and the speed-ups it predicts for 8 and
//! 16 cores. On a shared machine the wall-clock counts the other processes too: compare only
//! the figures of one run.

use std::path::PathBuf;

use firefront_learn::config::{Backend, TrainConfig};
use firefront_learn::dqn::Learner;
use firefront_learn::replay::Batch;
use firefront_sim::{Env, Observations};
use rand_chacha::ChaCha8Rng;
use tch::Device;

/// One learner being profiled and its accumulated times (seconds).
struct Profile {
    cfg: TrainConfig,
    learner: Learner,
    env: Env,
    obs: Observations,
    actions: Vec<usize>,
    batch: Batch,
    rng: ChaCha8Rng,
    /// Environment, acting, sampling, the whole train_step.
    times: [f64; 4],
    /// The clock: the process's CPU time, or the wall-clock (with several threads).
    now: fn() -> f64,
}

impl Profile {
    fn new(cfg: &TrainConfig, backend: Backend, threads: usize, now: fn() -> f64) -> anyhow::Result<Self> {
        let mut cfg = cfg.clone();
        cfg.dqn.backend = backend;
        cfg.train.threads = threads;
        cfg.validate()?;
        let mut learner = Learner::new(&cfg, Device::Cpu)?;
        let mut env = Env::new(cfg.env.clone())?;
        let mut obs = Observations::new(env.observation_shape(), env.agents());
        for e in 0..4 {
            learner.play_episode(&mut env, e, &mut obs)?;
        }
        env.reset(99);
        let rng = learner.units[0].rng.clone();
        let actions = vec![0usize; env.agents()];
        Ok(Self { cfg, learner, env, obs, actions, batch: Batch::default(), rng, times: [0.0; 4], now })
    }

    fn step(&mut self) -> anyhow::Result<()> {
        let cfg = &self.cfg;
        let frames_per_step = (1.0 / cfg.dqn.replay_ratio).round().max(1.0) as usize;
        let cpu_now = self.now;
        let secs = |t0: f64| cpu_now() - t0;
        for _ in 0..frames_per_step {
            if self.env.is_over() {
                self.env.reset(99);
            }
            let t = cpu_now();
            self.env.observe(&mut self.obs)?;
            self.learner.greedy(&self.env, &self.obs, &mut self.actions);
            self.times[1] += secs(t);
            let t = cpu_now();
            self.env.step(&self.actions)?;
            self.times[0] += secs(t);
        }
        let t = cpu_now();
        let pool = self.learner.pool();
        for u in &mut self.learner.units {
            let (size, n_step, gamma) = (cfg.dqn.batch_size, cfg.dqn.n_step, cfg.dqn.gamma);
            u.replays[0].sample_on(pool.as_deref(), size, n_step, gamma, &mut self.rng, &mut self.batch);
        }
        self.times[2] += secs(t);
        let t = cpu_now();
        self.learner.train_step().expect("the replay holds 4 episodes");
        self.times[3] += secs(t);
        Ok(())
    }

    /// Prints the parts per gradient step; returns (network ms, total ms).
    fn report(&self, steps: usize) -> (f64, f64) {
        let [t_env, t_act, t_sample, t_step] = self.times;
        // train_step samples too: its network part is its time less one sampling.
        let t_net = t_step - t_sample;
        let total = t_env + t_act + t_step;
        let ms = |t: f64| 1000.0 * t / steps as f64;
        let cfg = &self.cfg;
        println!(
            "{} with {} UAV(s), batch {}, backend {:?}, {} thread(s); per gradient step, {steps} steps:",
            cfg.method.name(),
            cfg.env.uav.agents,
            cfg.dqn.batch_size,
            cfg.dqn.backend,
            cfg.train.threads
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
            self.learner.replay_bytes_per_transition(),
            self.learner.units.len(),
            if self.learner.units.len() == 1 { "y" } else { "ies" },
            self.learner.parameter_count()
        );
        (ms(t_net), ms(total))
    }

    /// The parts' times: environment, acting, sampling, network, total.
    fn parts(&self) -> [f64; 5] {
        let [t_env, t_act, t_sample, t_step] = self.times;
        [t_env, t_act, t_sample, t_step - t_sample, t_env + t_act + t_step]
    }
}

/// Each part's speed-up at each thread count over the first profile's, and Amdahl's serial
/// fraction and predictions from the whole step's.
fn report_threads(profiles: &[Profile]) {
    let base = profiles[0].parts();
    println!(
        "speed-up over {} thread(s): environment, acting, sampling, network, whole step",
        profiles[0].cfg.train.threads
    );
    for p in &profiles[1..] {
        let parts = p.parts();
        let s: Vec<String> = base.iter().zip(parts).map(|(b, t)| format!("{:.2}x", b / t)).collect();
        let (n, whole) = (p.cfg.train.threads as f64 / profiles[0].cfg.train.threads as f64, base[4] / parts[4]);
        // S = 1 / (f + (1 − f) / n)  ⇒  f = (n / S − 1) / (n − 1).
        let f = ((n / whole - 1.0) / (n - 1.0)).clamp(0.0, 1.0);
        let amdahl = |cores: f64| 1.0 / (f + (1.0 - f) / cores);
        println!(
            "  {} threads: {}; serial fraction {:.3}, predicting {:.1}x on 8 cores and {:.1}x on 16",
            p.cfg.train.threads,
            s.join(" "),
            f,
            amdahl(8.0),
            amdahl(16.0)
        );
    }
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    anyhow::ensure!(args.len() >= 2, "usage: step_profile CONFIG [STEPS] [tch|native|both] [THREADS,...]");
    let steps: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(200);
    let mut cfg = TrainConfig::load(&PathBuf::from(&args[1]))?;
    cfg.dqn.learning_starts = u64::MAX;
    cfg.replay.capacity = cfg.replay.capacity.min(20_000);
    cfg.replay.cache_mib = 0;
    tch::set_num_threads(1);
    let backends = match args.get(3).map(String::as_str) {
        None => vec![cfg.backend_on(Device::Cpu)?],
        Some("tch") => vec![Backend::Tch],
        Some("native") => vec![Backend::Native],
        Some("both") => vec![Backend::Tch, Backend::Native],
        Some(other) => anyhow::bail!("backend `{other}`: expected tch, native or both"),
    };
    let threads: Vec<usize> = match args.get(4) {
        Some(list) => list.split(',').map(str::parse).collect::<Result<_, _>>()?,
        None => vec![1],
    };
    anyhow::ensure!(!threads.is_empty() && threads.iter().all(|&t| t >= 1), "THREADS: counts of at least 1");
    let now: fn() -> f64 = if args.get(4).is_some() { wall_now } else { cpu_now };
    let mut profiles = Vec::new();
    for &b in &backends {
        for &t in &threads {
            profiles.push(Profile::new(&cfg, b, t, now)?);
        }
    }
    for _ in 0..steps {
        for p in &mut profiles {
            p.step()?;
        }
    }
    let figures: Vec<(f64, f64)> = profiles.iter().map(|p| p.report(steps)).collect();
    if threads.len() > 1 {
        for per_backend in profiles.chunks(threads.len()) {
            report_threads(per_backend);
        }
        return Ok(());
    }
    if let [(net_t, total_t), (net_n, total_n)] = figures[..] {
        let arch = cfg.arch()?;
        // Network rows per gradient step: transitions × UAV rows, over every learner.
        let p = &profiles[1];
        let rows = p.batch.size * p.batch.agents * p.learner.units.len();
        // Each row's teammate blocks (the trained team's), where the network embeds them.
        let teammates = if arch.team.is_some() { cfg.env.uav.agents.saturating_sub(1) } else { 0 };
        let gflop = 5.0 * 2.0 * arch.macs_per_row(teammates) as f64 * rows as f64 / 1e9;
        println!("native vs tch: network {:.2}x faster, whole step {:.2}x faster", net_t / net_n, total_t / total_n);
        println!(
            "network maths {gflop:.3} GFLOP per step (5 passes' worth, as torch_cpu_step.py counts): tch {:.1} GFLOP/s, native {:.1} GFLOP/s",
            gflop / net_t * 1e3,
            gflop / net_n * 1e3
        );
    }
    Ok(())
}

/// Wall-clock seconds (monotonic).
fn wall_now() -> f64 {
    static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    START.get_or_init(std::time::Instant::now).elapsed().as_secs_f64()
}

/// CPU time of the process, in seconds: the calling thread's and the learner's pool thread's
/// (which runs the native network's passes even at one thread), both of the profile alone.
fn cpu_now() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec into the valid pointer given.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

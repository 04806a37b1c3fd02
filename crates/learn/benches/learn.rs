//! Learner benchmarks: replay sampling, gradient steps and greedy inference, per preset, and the
//! gradient step of every team method with 3 UAVs; each gradient step also on the native CPU
//! network (`dqn.backend = "native"`, `*_native`) where that backend applies.
//!
//! `cargo bench -p firefront-learn` runs the CPU preset; `FIREFRONT_BENCH_PAPER=1` adds the
//! paper preset (about 1–2 s per gradient step on this class of CPU). Threads: libtorch uses
//! `FIREFRONT_BENCH_THREADS` (default 1). The replay memories' bytes per (team) transition are
//! printed, also under restricted communication (SPEC §8), whose memory keeps the per-UAV
//! maps' link history and keyframes. The replays' render cache is off: a memory of a few fixed episodes sampled over and
//! over would always copy (`scripts/bench-step.sh` times training, where it does not).
//!
//! Last, side by side in the same run: the CPU preset's native gradient step (batch 64, one
//! thread, sampling included) and the PyTorch eager step of the same network,
//! `../shared/bench/torch_cpu_step.py 1 64` with the project's `.venv` (skipped, with a line
//! saying why, where either is missing).

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use firefront_learn::Method;
use firefront_learn::config::{Backend, TrainConfig};
use firefront_learn::dqn::Learner;
use firefront_learn::replay::Batch;
use firefront_learn::{NativeModel, NativePolicy, presets};
use firefront_sim::policy::Policy;
use firefront_sim::{CommConfig, Env, Observations, UavKind};
use tch::Device;

fn presets_to_run() -> Vec<(&'static str, TrainConfig)> {
    let mut v = vec![("cpu", cpu_config())];
    if std::env::var_os("FIREFRONT_BENCH_PAPER").is_some() {
        v.push(("paper", presets::paper(UavKind::FixedWing)));
    }
    v
}

fn cpu_config() -> TrainConfig {
    // Same as configs/msta-fixed-wing-cpu.toml where it matters for speed.
    TrainConfig::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/msta-fixed-wing-cpu.toml"
    )))
    .unwrap_or_else(|_| presets::cpu(UavKind::FixedWing))
}

/// A learner whose replay holds `episodes` random episodes (no training yet).
fn filled(cfg: &TrainConfig, episodes: u64) -> Learner {
    let mut cfg = cfg.clone();
    cfg.dqn.learning_starts = u64::MAX;
    cfg.replay.capacity = cfg.replay.capacity.min(50_000);
    cfg.replay.cache_mib = 0;
    let mut l = Learner::new(&cfg, Device::Cpu).unwrap();
    let mut env = Env::new(cfg.env.clone()).unwrap();
    let mut obs = Observations::new(env.observation_shape(), env.agents());
    for e in 0..episodes {
        l.play_episode(&mut env, e, &mut obs).unwrap();
    }
    l
}

fn bench(c: &mut Criterion) {
    let threads: i32 = std::env::var("FIREFRONT_BENCH_THREADS").ok().and_then(|t| t.parse().ok()).unwrap_or(1);
    tch::set_num_threads(threads);
    for (name, mut cfg) in presets_to_run() {
        cfg.dqn.backend = Backend::Tch;
        let mut learner = filled(&cfg, 4);
        let full = firefront_learn::replay::ReplayMemory::new(&cfg.env, cfg.replay.capacity, cfg.replay.keyframe_every);
        eprintln!(
            "[{name}] replay: {:.0} bytes per transition, {:.1} MiB for {} transitions; network {} parameters; batch {}",
            full.bytes_per_transition(),
            full.bytes() as f64 / (1 << 20) as f64,
            cfg.replay.capacity,
            learner.parameter_count(),
            cfg.dqn.batch_size
        );
        drop(full);
        let bsz = cfg.dqn.batch_size;
        let mut g = c.benchmark_group(format!("learn/{name}"));
        g.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(3));
        let mut batch = Batch::default();
        let mut rng = learner.units[0].rng.clone();
        let (n_step, gamma) = (learner.cfg.dqn.n_step, learner.cfg.dqn.gamma);
        g.bench_function(format!("replay_sample_{bsz}"), |b| {
            b.iter(|| learner.units[0].replays[0].sample(bsz, n_step, gamma, &mut rng, &mut batch))
        });
        g.bench_function(format!("gradient_step_{bsz}_{threads}threads"), |b| b.iter(|| learner.train_step().unwrap()));
        // The same step on the native CPU network (dqn.backend = "native"), where it applies.
        let mut native_cfg = cfg.clone();
        native_cfg.dqn.backend = Backend::Native;
        if native_cfg.validate().is_ok() {
            let mut native = filled(&native_cfg, 4);
            g.bench_function(format!("gradient_step_{bsz}_native"), |b| b.iter(|| native.train_step().unwrap()));
        }
        // One UAV's decision: render + one forward pass, as when deployed (the learner's network
        // as a model directory, on the native network).
        let mut env = Env::new(cfg.env.clone()).unwrap();
        env.reset(7);
        let mut obs = Observations::new(env.observation_shape(), 1);
        let mut act = [0usize];
        let dir = tempfile::tempdir().unwrap();
        firefront_learn::model::save(dir.path(), &cfg, &learner.model_variables()).unwrap();
        let mut policy = NativePolicy::new(std::sync::Arc::new(NativeModel::load(dir.path()).unwrap()));
        policy.reset(&env).unwrap();
        g.bench_function("inference_one_uav_decision", |b| {
            b.iter(|| {
                env.observe(&mut obs).unwrap();
                policy.act(&env, Some(&obs), &mut act);
            })
        });
        g.bench_function("env_step_with_render", |b| {
            b.iter(|| {
                if env.is_over() {
                    env.reset(8);
                }
                env.observe(&mut obs).unwrap();
                env.step(&[0]).unwrap();
            })
        });
        g.finish();
    }
    // The team methods, 3 UAVs, CPU preset: one gradient step (every learner's, for INDI).
    let mut g = c.benchmark_group("learn/team3");
    g.sample_size(10).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(3));
    for method in [Method::Vdn, Method::Qmix, Method::Indi, Method::Joint] {
        let mut cfg = cpu_config();
        cfg.method = method;
        cfg.env.uav.agents = 3;
        cfg.train.eval_agents = 3;
        cfg.dqn.backend = Backend::Tch;
        let mut learner = filled(&cfg, 2);
        eprintln!(
            "[team3 {}] replay: {:.0} bytes per team transition (all memories); {} parameters",
            method.name(),
            learner.replay_bytes_per_transition(),
            learner.parameter_count()
        );
        g.bench_function(format!("{}_gradient_step_{}", method.name(), cfg.dqn.batch_size), |b| {
            b.iter(|| learner.train_step().unwrap())
        });
        cfg.dqn.backend = Backend::Native;
        if cfg.validate().is_ok() {
            let mut native = filled(&cfg, 2);
            g.bench_function(format!("{}_gradient_step_{}_native", method.name(), cfg.dqn.batch_size), |b| {
                b.iter(|| native.train_step().unwrap())
            });
        }
    }
    // Restricted communication (SPEC §8, range 20 cells, loss 0.1): the memory also keeps the
    // link history and each UAV's keyframes, and sampling rebuilds every UAV's own map.
    for comm in [CommConfig::default(), CommConfig { range: 20.0, loss: 0.1, relay: true }] {
        let mut cfg = cpu_config();
        (cfg.method, cfg.env.uav.agents, cfg.train.eval_agents) = (Method::Vdn, 3, 3);
        cfg.dqn.backend = Backend::Native;
        cfg.env.comm = comm;
        if cfg.validate().is_err() {
            continue;
        }
        let name = if cfg.env.comm.is_full() { "full_comm" } else { "comm_range20_loss01" };
        let mut learner = filled(&cfg, 2);
        let full = firefront_learn::replay::ReplayMemory::new(&cfg.env, cfg.replay.capacity, cfg.replay.keyframe_every);
        eprintln!("[team3 vdn {name}] replay: {:.0} bytes per team transition", full.bytes_per_transition());
        drop(full);
        let (bsz, n_step, gamma) = (cfg.dqn.batch_size, cfg.dqn.n_step, cfg.dqn.gamma);
        let (mut batch, mut rng) = (Batch::default(), learner.units[0].rng.clone());
        g.bench_function(format!("vdn_{name}_replay_sample_{bsz}"), |b| {
            b.iter(|| learner.units[0].replays[0].sample(bsz, n_step, gamma, &mut rng, &mut batch))
        });
        g.bench_function(format!("vdn_{name}_gradient_step_{bsz}_native"), |b| {
            b.iter(|| learner.train_step().unwrap())
        });
    }
    g.finish();
    side_by_side();
}

/// The native gradient step beside PyTorch eager's, one after the other on this thread.
fn side_by_side() {
    let mut cfg = cpu_config();
    cfg.dqn.backend = Backend::Native;
    if let Err(e) = cfg.validate() {
        return eprintln!("[side by side] skipped: {e}");
    }
    let root = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    let (python, script) = (root.join(".venv/bin/python"), root.join("../shared/bench/torch_cpu_step.py"));
    if !python.exists() || !script.exists() {
        return eprintln!("[side by side] skipped: needs {} and {}", python.display(), script.display());
    }
    let mut native = filled(&cfg, 4);
    let steps = 100;
    native.train_step().unwrap();
    let t = std::time::Instant::now();
    for _ in 0..steps {
        native.train_step().unwrap();
    }
    let ours = t.elapsed().as_secs_f64() * 1e3 / steps as f64;
    let out = std::process::Command::new(&python).arg(&script).args(["1", &cfg.dqn.batch_size.to_string()]).output();
    let torch = out.ok().and_then(|o| {
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        // "pytorch eager grad step (batch 64, 1 thread): 20.25 ms = 19.3 GFLOP/s"
        let line = text.lines().find(|l| l.starts_with("pytorch eager"))?.to_string();
        line.rsplit(": ").next()?.split_whitespace().next()?.parse::<f64>().ok()
    });
    println!("side by side, CPU preset, batch {}, one thread:", cfg.dqn.batch_size);
    println!("  firefront native gradient step (sampling 64 transitions included) {ours:8.2} ms");
    match torch {
        Some(t) => {
            println!("  PyTorch eager step (torch_cpu_step.py 1 {}, network only) {t:>15.2} ms", cfg.dqn.batch_size);
            println!("  ratio PyTorch / firefront: {:.2}x", t / ours);
        }
        None => println!("  PyTorch eager step: torch_cpu_step.py gave no figure"),
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

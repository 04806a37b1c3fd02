//! Shared helpers of the learner's integration tests: the tiny training setup, the lock that
//! serialises tests (libtorch's generator and thread count are process-global), and a probe of
//! a network's Q-values on a fixed input.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::Mutex;

pub mod torch_policy;

use firefront_learn::config::TrainConfig;
use firefront_learn::{NativeModel, NativePolicy, NoProgress, TrainOptions, presets};
use firefront_sim::{EnvConfig, Policy, UavKind};
use tch::{Device, Kind, Tensor};
use torch_policy::load_model;

static LOCK: Mutex<()> = Mutex::new(());

pub fn lock() -> std::sync::MutexGuard<'static, ()> {
    let g = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    tch::set_num_threads(1);
    g
}

/// The model directory at `path` as deployed (the native network), and the environment config
/// it was trained in.
pub fn deployed(path: &Path) -> (Box<dyn Policy>, EnvConfig) {
    let model = std::sync::Arc::new(NativeModel::load(path).unwrap());
    let env = model.config().env.clone();
    (Box::new(NativePolicy::new(model)), env)
}

/// The index of `train.csv`'s column `name` (the log's schema, `train::log::COLUMNS`).
pub fn col(name: &str) -> usize {
    firefront_learn::train::log::column(name).unwrap_or_else(|| panic!("train.csv has no column `{name}`"))
}

pub fn tiny(kind: UavKind) -> TrainConfig {
    let mut c = presets::tiny(kind);
    c.seed = 3;
    c.validate().unwrap();
    c
}

pub fn write_config(dir: &Path, cfg: &TrainConfig) -> PathBuf {
    let p = dir.join("config-in.toml");
    std::fs::write(&p, cfg.to_toml()).unwrap();
    p
}

pub fn args(config: PathBuf, out: PathBuf) -> TrainOptions {
    TrainOptions {
        config,
        out,
        resume: false,
        device: "cpu".into(),
        threads: Some(1),
        episodes: None,
        comm: Default::default(),
        scenario: None,
    }
}

/// Q-values of `net`-holding learners on a fixed input.
pub fn probe_q(net: &firefront_learn::net::torch::QNetwork) -> Vec<f32> {
    let s = net.shape();
    let img = Tensor::linspace(0.0, 1.0, (4 * s.channels * s.size * s.size) as i64, (Kind::Float, Device::Cpu)).view([
        4,
        s.channels as i64,
        s.size as i64,
        s.size as i64,
    ]);
    let vec = Tensor::linspace(-1.0, 1.0, (4 * s.vector_len) as i64, (Kind::Float, Device::Cpu))
        .view([4, s.vector_len as i64]);
    let q = tch::no_grad(|| net.forward(&img, &vec, false));
    Vec::try_from(q.flatten(0, -1)).unwrap()
}

/// The tiny setup for a team method with `agents` UAVs (validation with the same team).
pub fn tiny_team(kind: UavKind, method: firefront_learn::Method, agents: usize) -> TrainConfig {
    let mut c = tiny(kind);
    c.method = method;
    c.env.uav.agents = agents;
    c.train.eval_agents = agents;
    c.mixer.embed = 4;
    c.mixer.hyper_hidden = 8;
    c.mixer.state_pool = 10;
    c.validate().unwrap();
    c
}

/// Trains `cfg` for its 6 episodes uninterrupted, and again interrupted after the checkpoint
/// at episode 4 (a row of an uncheckpointed episode 5 left in the log) and resumed; asserts
/// that both end with the same networks and the same log apart from timings. Returns the
/// interrupted run's directory.
pub fn assert_resume_exact(cfg: &TrainConfig, dir: &Path) -> PathBuf {
    let config = write_config(dir, cfg);
    // Uninterrupted: 6 episodes.
    let full = dir.join("full");
    firefront_learn::train(&args(config.clone(), full.clone()), &mut NoProgress).unwrap();
    // Interrupted after the checkpoint at episode 4 (as if killed during episode 5), resumed.
    let part = dir.join("part");
    let mut a = args(config.clone(), part.clone());
    a.episodes = Some(4);
    firefront_learn::train(&a, &mut NoProgress).unwrap();
    // Simulate the kill: rows for an episode after the checkpoint that was never checkpointed.
    let csv = part.join("train.csv");
    let mut text = std::fs::read_to_string(&csv).unwrap();
    text.push_str("5,0,0,0,0,0,0,0,,,0,0,,,,,0,0\n");
    std::fs::write(&csv, text).unwrap();
    let mut r = args(config, part.clone());
    r.resume = true;
    firefront_learn::train(&r, &mut NoProgress).unwrap();

    let (_, net_full) = load_model(&full.join("model"), Device::Cpu).unwrap();
    let (_, net_part) = load_model(&part.join("model"), Device::Cpu).unwrap();
    assert_eq!(net_full.len(), net_part.len());
    for (a, b) in net_full.iter().zip(&net_part) {
        assert_eq!(probe_q(a), probe_q(b));
    }
    let strip = |p: &Path| -> Vec<String> {
        // Everything but the wall-clock and throughput columns.
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .map(|l| {
                let timing = ["wall_s", "env_steps_per_s", "grad_steps_per_s"].map(col);
                let f: Vec<&str> =
                    l.split(',').enumerate().filter(|(i, _)| !timing.contains(i)).map(|(_, v)| v).collect();
                f.join(",")
            })
            .collect()
    };
    assert_eq!(strip(&full.join("train.csv")), strip(&part.join("train.csv")));
    part
}

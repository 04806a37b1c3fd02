//! End-to-end tests of the learner on a tiny setup (8-pixel observation, tiny network, short
//! episodes): a training run through `train`, checkpoint round trips, exact resumption,
//! corrupt checkpoints, deployment of a trained model as N copies, and the shipped configs.
//!
//! libtorch's generator and thread count are process-global, so the tests take one lock.

mod common;

use std::path::Path;

use common::torch_policy::{greedy_actions, load_model, load_policy};
use common::{args, assert_resume_exact, deployed, lock, probe_q, tiny, write_config};

use firefront_learn::config::TrainConfig;
use firefront_learn::dqn::Learner;
use firefront_learn::model::save as save_model;
use firefront_learn::train::checkpoint;
use firefront_learn::{NoProgress, presets};
use firefront_sim::{Env, Observations, Policy, UavKind};
use tch::Device;

#[test]
fn tiny_training_run_end_to_end() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(UavKind::FixedWing);
    let out = dir.path().join("run");
    firefront_learn::train(&args(write_config(dir.path(), &cfg), out.clone()), &mut NoProgress).unwrap();
    let csv = std::fs::read_to_string(out.join("train.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 1 + 6, "{csv}");
    assert!(rows[0].starts_with("episode,seed,frames"));
    let last: Vec<&str> = rows[6].split(',').collect();
    assert_eq!(last[2], "240"); // frames
    assert!(last[3].parse::<u64>().unwrap() > 50, "gradient steps taken: {}", last[3]);
    assert!(!last[12].is_empty(), "validation at the last episode");
    assert!(
        std::fs::read_dir(&out).unwrap().any(|e| e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with("events.out.tfevents."))
    );
    for d in ["model", "best-model", "checkpoint"] {
        assert!(out.join(d).is_dir(), "{d}");
    }
    // A second run into the same directory without --resume is refused.
    let e = firefront_learn::train(&args(write_config(dir.path(), &cfg), out.clone()), &mut NoProgress).unwrap_err();
    assert!(e.to_string().contains("--resume"), "{e}");

    // Deploy N = 3 copies: one batched forward pass per step over the 3 UAVs.
    let (mut policy, mut env_cfg) = load_policy(&out.join("model"), Device::Cpu).unwrap();
    assert_eq!(env_cfg.uav.agents, 1);
    env_cfg.uav.agents = 3;
    let report = firefront_sim::evaluation::evaluate(
        &env_cfg,
        &|| deployed(&out.join("model")).0,
        &[1_000_000_000, 1_000_000_001],
        1,
        false,
        &|| {},
    )
    .unwrap();
    assert_eq!(report.scores.len(), 2);
    assert!(report.summary.all >= 0.0 && report.summary.all <= 1.0);
    // The policy's actions are the per-UAV argmax of the network.
    let mut env = Env::new(env_cfg).unwrap();
    env.reset(5);
    policy.reset(&env).unwrap();
    let mut obs = Observations::new(env.observation_shape(), 3);
    env.observe(&mut obs).unwrap();
    let mut a = [9usize; 3];
    policy.act(&env, Some(&obs), &mut a);
    // The argmax of each UAV's row of Q-values, from the same network run natively.
    let native = std::sync::Arc::new(firefront_learn::NativeModel::load(&out.join("model")).unwrap());
    let mut passes = Vec::new();
    let mut b = [9usize; 3];
    firefront_learn::NativePolicy::new(native).act_recording(&env, &obs, &mut b, Some(&mut passes));
    let q = &passes[0].q;
    let n = q.len() / 3;
    let argmax: Vec<usize> = q
        .chunks_exact(n)
        .map(|row| (0..n).max_by(|&i, &j| row[i].total_cmp(&row[j]).then(j.cmp(&i))).unwrap())
        .collect();
    assert_eq!(a.to_vec(), argmax, "libtorch's policy takes each UAV's argmax");
    assert_eq!(b.to_vec(), argmax);
}

#[test]
fn checkpoint_and_model_round_trip_give_identical_q_values() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(UavKind::MultiCopter);
    let mut learner = Learner::new(&cfg, Device::Cpu).unwrap();
    let mut env = Env::new(cfg.env.clone()).unwrap();
    let mut obs = Observations::new(env.observation_shape(), 1);
    for e in 0..3 {
        learner.play_episode(&mut env, e, &mut obs).unwrap();
    }
    assert!(learner.grad_steps > 0);
    checkpoint::save(dir.path(), &learner, 3, Some(0.5), 1.0).unwrap();
    let mut restored = Learner::new(&cfg, Device::Cpu).unwrap();
    assert_ne!(
        probe_q(&restored.network_of(0, false)),
        probe_q(&learner.network_of(0, false)),
        "a fresh learner differs after training"
    );
    let state = checkpoint::load(dir.path(), &mut restored).unwrap();
    assert_eq!(state.episode, 3);
    assert_eq!(probe_q(&restored.network_of(0, false)), probe_q(&learner.network_of(0, false)));
    assert_eq!(probe_q(&restored.network_of(0, true)), probe_q(&learner.network_of(0, true)));
    assert_eq!(
        (restored.frames, restored.grad_steps, restored.states()[0].adam_step),
        (learner.frames, learner.grad_steps, learner.states()[0].adam_step)
    );
    // Model directory round trip, and greedy actions through the policy path.
    save_model(&dir.path().join("m"), &cfg, &learner.model_variables()).unwrap();
    let (cfg2, net2) = load_model(&dir.path().join("m"), Device::Cpu).unwrap();
    assert_eq!(cfg2, cfg);
    assert_eq!(probe_q(&net2[0]), probe_q(&learner.network_of(0, false)));
    env.reset(9);
    env.observe(&mut obs).unwrap();
    let (mut a1, mut a2) = ([0usize], [0usize]);
    greedy_actions(&learner.network_of(0, false), &learner.input, &env, &obs, &mut a1);
    greedy_actions(&net2[0], &firefront_learn::net::features::VectorInput::new(&cfg2), &env, &obs, &mut a2);
    assert_eq!(a1, a2);
}

#[test]
fn resumed_run_continues_exactly_like_an_uninterrupted_one() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    // With the options of the shipped n-step configs, so that their paths run end to end too.
    let mut cfg = tiny(UavKind::FixedWing);
    cfg.dqn.n_step = 3;
    cfg.network.centre_input = true;
    let part = assert_resume_exact(&cfg, dir.path());
    // Resuming with a different learning config is refused, naming the section.
    let mut other = cfg.clone();
    other.dqn.gamma = 0.5;
    let mut r = args(write_config(dir.path(), &other), part.clone());
    r.resume = true;
    let e = firefront_learn::train(&r, &mut NoProgress).unwrap_err();
    assert!(e.to_string().contains("`dqn`"), "{e}");
}

#[test]
fn a_run_whose_full_checkpoint_is_lost_resumes_from_the_light_one() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(UavKind::FixedWing);
    let config = write_config(dir.path(), &cfg);
    let full = dir.path().join("full");
    firefront_learn::train(&args(config.clone(), full.clone()), &mut NoProgress).unwrap();
    // Interrupted after the checkpoint at episode 4; then its full checkpoint is lost.
    let part = dir.path().join("part");
    let mut a = args(config.clone(), part.clone());
    a.episodes = Some(4);
    firefront_learn::train(&a, &mut NoProgress).unwrap();
    let light = part.join("checkpoint-light");
    let (_, at4) = checkpoint::read_state_of(&part, checkpoint::Kind::Light).unwrap();
    // Each episode stores 41 frames (its reset and 40 steps).
    assert_eq!(at4.replay_lens, [4 * 41], "4 episodes stored");
    let (_, full4) = checkpoint::read_state(&part).unwrap();
    assert_eq!((at4.frames, at4.grad_steps, at4.adam_step), (full4.frames, full4.grad_steps, full4.adam_step));
    // Networks, optimiser and state only: no replay memory, far smaller than the full checkpoint.
    let size = |d: &Path| -> u64 { std::fs::read_dir(d).unwrap().map(|e| e.unwrap().metadata().unwrap().len()).sum() };
    assert!(!light.join("replay.bin").exists());
    assert!(size(&light) * 2 < size(&part.join("checkpoint")), "{} {}", size(&light), size(&part.join("checkpoint")));
    std::fs::remove_dir_all(part.join("checkpoint")).unwrap();
    // A fresh run into the directory is still refused; --resume takes the light checkpoint.
    let e = firefront_learn::train(&args(config.clone(), part.clone()), &mut NoProgress).unwrap_err();
    assert!(e.to_string().contains("--resume"), "{e}");
    let mut r = args(config, part.clone());
    r.resume = true;
    firefront_learn::train(&r, &mut NoProgress).unwrap();

    let rows = |p: &Path| -> Vec<Vec<String>> {
        let text = std::fs::read_to_string(p.join("train.csv")).unwrap();
        text.lines().skip(1).map(|l| l.split(',').map(String::from).collect()).collect()
    };
    let (f, p) = (rows(&full), rows(&part));
    assert_eq!(p.len(), 6);
    // Columns: episode, seed, frames, grad_steps, epsilon (4: wall) and refill_frames (last).
    let col = |r: &[String], i: usize| r[i].clone();
    for (e, (rf, rp)) in f.iter().zip(&p).enumerate() {
        // The counters and the schedule go on where they were: the same frames, gradient steps
        // and ε as the uninterrupted run, episode by episode.
        for i in [0, 1, 2, 3, 5] {
            assert_eq!(col(rf, i), col(rp, i), "episode {} column {i}", e + 1);
        }
        // The refill: before episode 5 only, 4 episodes' 160 steps for the 164 frames held.
        let refill: u64 = rp.last().unwrap().parse().unwrap();
        assert_eq!(refill, if e == 4 { 4 * 40 } else { 0 }, "episode {}", e + 1);
        assert_eq!(rf.last().unwrap(), "0");
    }
    // The memory was refilled and grown by episodes 5 and 6 (capacity 1000).
    let (_, end) = checkpoint::read_state_of(&part, checkpoint::Kind::Light).unwrap();
    assert_eq!((end.episode, end.replay_lens.as_slice()), (6, &[6 * 41][..]));
    // Not bit-exact: the refilled memory differs, so the networks trained on it do.
    let (_, net_full) = load_model(&full.join("model"), Device::Cpu).unwrap();
    let (_, net_part) = load_model(&part.join("model"), Device::Cpu).unwrap();
    assert_ne!(probe_q(&net_full[0]), probe_q(&net_part[0]));
}

/// The tiny config's VDN team of three multi-copters.
fn tiny_team_of_three() -> TrainConfig {
    let mut cfg = tiny(UavKind::MultiCopter);
    cfg.method = firefront_learn::Method::Vdn;
    cfg.env.uav.agents = 3;
    cfg.train.eval_agents = 3;
    cfg
}

/// The score of the heuristic's episode of `seed` in `cfg`'s environment.
fn heuristic_score(cfg: &TrainConfig, seed: u64) -> f64 {
    let mut env = Env::new(cfg.env.clone()).unwrap();
    let mut h = firefront_sim::policy::Heuristic::default();
    let mut a = vec![0usize; env.agents()];
    env.reset(seed);
    while !env.is_over() {
        h.act(&env, None, &mut a);
        env.step(&a).unwrap();
    }
    env.score()
}

#[test]
fn heuristic_guided_exploration_plays_the_heuristic_and_resumes_exactly() {
    let _g = lock();
    // ε = 1 throughout and every exploring step guided: the training episode is the heuristic's.
    let mut cfg = tiny_team_of_three();
    cfg.exploration.hold_frames = 1_000;
    cfg.exploration.mid_frames = 1_000;
    cfg.exploration.end_frames = 1_000;
    cfg.exploration.heuristic = 1.0;
    cfg.validate().unwrap();
    let mut learner = Learner::new(&cfg, Device::Cpu).unwrap();
    let mut env = Env::new(cfg.env.clone()).unwrap();
    let mut obs = Observations::new(env.observation_shape(), 3);
    for seed in [3, 4] {
        let guided = learner.play_episode(&mut env, seed, &mut obs).unwrap();
        assert_eq!(guided.score, heuristic_score(&cfg, seed), "seed {seed}");
    }
    // Unguided (the default), the same episode explores at random and scores otherwise.
    cfg.exploration.heuristic = 0.0;
    let random = Learner::new(&cfg, Device::Cpu).unwrap().play_episode(&mut env, 4, &mut obs).unwrap();
    assert_ne!(random.score, heuristic_score(&cfg, 4));

    // Half the exploring steps guided, with the tiny schedule: a resumed run is exact.
    let mut cfg = tiny(UavKind::MultiCopter);
    cfg.exploration.heuristic = 0.5;
    let dir = tempfile::tempdir().unwrap();
    assert_resume_exact(&cfg, dir.path());
}

#[test]
fn demonstrations_play_the_heuristic_are_marked_and_resume_exactly() {
    let _g = lock();
    // Every episode a demonstration: it is the heuristic's, and every stored transition is marked.
    let mut cfg = tiny_team_of_three();
    cfg.demo.share = 1.0;
    cfg.validate().unwrap();
    let mut learner = Learner::new(&cfg, Device::Cpu).unwrap();
    let mut env = Env::new(cfg.env.clone()).unwrap();
    let mut obs = Observations::new(env.observation_shape(), 3);
    let demo = learner.play_episode(&mut env, 5, &mut obs).unwrap();
    assert!(demo.demonstration);
    assert_eq!(demo.score, heuristic_score(&cfg, 5));
    assert!(demo.grad_steps > 0, "the tiny config learns during its first episode");
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let mut batch = firefront_learn::replay::Batch::default();
    assert!(learner.units[0].replays[0].sample(32, 1, 0.9, &mut rng, &mut batch));
    assert!(batch.demo.iter().all(|&d| d == 1.0), "{:?}", batch.demo);
    // Without demonstrations the same episode is the learner's own, and nothing is marked.
    cfg.demo.share = 0.0;
    let mut own = Learner::new(&cfg, Device::Cpu).unwrap();
    let played = own.play_episode(&mut env, 5, &mut obs).unwrap();
    assert!(!played.demonstration);
    assert_ne!(played.score, heuristic_score(&cfg, 5));
    assert!(own.units[0].replays[0].sample(32, 1, 0.9, &mut rng, &mut batch));
    assert!(batch.demo.iter().all(|&d| d == 0.0));

    // Half the episodes demonstrations: a resumed run (its replay's flags in the checkpoint) is exact.
    let mut cfg = tiny(UavKind::MultiCopter);
    cfg.demo.share = 0.5;
    let kinds: Vec<bool> = (0..cfg.train.episodes)
        .map(|e| cfg.demo.is_demonstration(1, firefront_learn::train::train_seed(cfg.seed, e)))
        .collect();
    assert!(kinds.contains(&true) && kinds.contains(&false), "both kinds of episode: {kinds:?}");
    let dir = tempfile::tempdir().unwrap();
    let part = assert_resume_exact(&cfg, dir.path());
    // The log marks them (its column `demonstration`, the last but one), through the resume too.
    let csv = std::fs::read_to_string(part.join("train.csv")).unwrap();
    let marked: Vec<bool> = csv.lines().skip(1).map(|l| l.rsplit(',').nth(1) == Some("1")).collect();
    assert_eq!(marked, kinds, "{csv}");
}

#[test]
fn corrupt_or_truncated_checkpoints_give_clear_errors() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(UavKind::FixedWing);
    let mut learner = Learner::new(&cfg, Device::Cpu).unwrap();
    let mut env = Env::new(cfg.env.clone()).unwrap();
    let mut obs = Observations::new(env.observation_shape(), 1);
    learner.play_episode(&mut env, 0, &mut obs).unwrap();
    checkpoint::save(dir.path(), &learner, 1, None, 0.0).unwrap();
    let ck = dir.path().join("checkpoint");

    // Truncated replay memory.
    let replay = ck.join("replay.bin");
    let bytes = std::fs::read(&replay).unwrap();
    std::fs::write(&replay, &bytes[..bytes.len() / 2]).unwrap();
    let e = checkpoint::load(dir.path(), &mut Learner::new(&cfg, Device::Cpu).unwrap()).unwrap_err().to_string();
    assert!(e.contains("replay.bin") && e.contains("CRC"), "{e}");
    std::fs::write(&replay, &bytes).unwrap();

    // One flipped byte in the weights.
    let w = ck.join("online.safetensors");
    let mut wb = std::fs::read(&w).unwrap();
    let k = wb.len() - 5;
    wb[k] ^= 0xff;
    std::fs::write(&w, &wb).unwrap();
    let e = checkpoint::load(dir.path(), &mut Learner::new(&cfg, Device::Cpu).unwrap()).unwrap_err().to_string();
    assert!(e.contains("online.safetensors") && e.contains("truncated or altered"), "{e}");

    // Missing state.
    std::fs::remove_file(ck.join("state.json")).unwrap();
    let e = checkpoint::load(dir.path(), &mut Learner::new(&cfg, Device::Cpu).unwrap()).unwrap_err().to_string();
    assert!(e.contains("no checkpoint"), "{e}");

    // A truncated model file.
    let m = dir.path().join("model");
    save_model(&m, &cfg, &learner.model_variables()).unwrap();
    let mb = std::fs::read(m.join("model.safetensors")).unwrap();
    std::fs::write(m.join("model.safetensors"), &mb[..mb.len() - 100]).unwrap();
    let e = firefront_learn::NativeModel::load(&m).expect_err("truncated model is refused").to_string();
    assert!(e.contains("model.safetensors"), "{e}");
    // A model directory without its config.
    std::fs::remove_file(m.join("config.toml")).unwrap();
    let e = firefront_learn::NativeModel::load(&m).expect_err("config is required").to_string();
    assert!(e.contains("config.toml"), "{e}");
}

#[test]
fn shipped_configs_parse_and_paper_configs_are_the_paper_preset() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let mut n = 0;
    for entry in std::fs::read_dir(&root).unwrap() {
        let p = entry.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with("sweep-") {
            continue; // a sweep's grid (python -m firefront.sweep), not a training config
        }
        if p.extension().is_some_and(|e| e == "toml") && !name.starts_with("msta-") {
            // The team methods' configs: 3 UAVs, the curriculum's MSTA model shipped.
            let cfg = TrainConfig::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            assert!(name.starts_with(&format!("{}-", cfg.method.name())), "{name}");
            assert_eq!((cfg.env.uav.agents, cfg.train.eval_agents), (3, 3), "{name}");
            if let Some(from) = &cfg.train.init_from {
                assert!(root.join("..").join(from).join("model.safetensors").is_file(), "{name}: {}", from.display());
            }
            continue;
        }
        if p.extension().is_some_and(|e| e == "toml") && name.starts_with("msta-") {
            let cfg = TrainConfig::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            let kind = if name.contains("multi-copter") { UavKind::MultiCopter } else { UavKind::FixedWing };
            assert_eq!(cfg.env.uav.kind, kind, "{name}");
            if name.ends_with("-paper.toml") {
                let mut want = presets::paper(kind);
                want.train = cfg.train.clone();
                assert_eq!(cfg, want, "{name} must be the paper preset");
                assert_eq!(cfg.train.episodes * cfg.env.episode.length as u64, cfg.exploration.end_frames);
            }
            if name.ends_with("-cpu.toml") {
                assert_eq!(cfg.env.observation, presets::cpu_observation(), "{name}");
                assert_eq!(cfg.network, presets::cpu_network(), "{name}");
            }
            n += 1;
        }
    }
    assert!(n >= 4, "expected the MSTA configs for both UAV types and presets, found {n}");
}

#[test]
fn a_warm_up_scales_the_first_steps_down() {
    let _g = lock();
    // Two learners from the same seed, one warming up over far more steps than it takes: its
    // first gradient steps move the network by a small fraction of the other's.
    let cfg = tiny(UavKind::FixedWing);
    let mut slow = cfg.clone();
    slow.dqn.warmup_steps = 1_000_000;
    slow.validate().unwrap();
    let moved = |cfg: &TrainConfig| -> f64 {
        let mut learner = Learner::new(cfg, Device::Cpu).unwrap();
        let before = learner.model_variables();
        let mut env = Env::new(cfg.env.clone()).unwrap();
        let mut obs = Observations::new(env.observation_shape(), 1);
        let stats = learner.play_episode(&mut env, 11, &mut obs).unwrap();
        assert!(stats.grad_steps > 0);
        let after = learner.model_variables();
        // The trained parameters only: batch norm's running statistics follow the data.
        let trained =
            |b: &&firefront_learn::backend::Buffer| !b.name.contains("running") && !b.name.contains("num_batches");
        (before.iter().filter(trained).zip(after.iter().filter(trained)))
            .flat_map(|(a, b)| a.data.iter().zip(&b.data))
            .map(|(x, y)| (x - y).abs() as f64)
            .sum()
    };
    let (full, warm) = (moved(&cfg), moved(&slow));
    assert!(full > 0.0 && warm > 0.0, "both learn: {full} {warm}");
    assert!(warm < full / 100.0, "warm-up moved {warm}, no warm-up {full}");
}

//! End-to-end tests of the team methods (VDN, QMIX, INDI, JOINT) on the tiny setup: each
//! trains through `train` and deploys; a resumed VDN run is exact; checkpoints of several
//! networks, replays and a mixer round-trip; INDI's learners share nothing; the curriculum
//! starts from an MSTA model's Q-values; JOINT and INDI models refuse other team sizes.

mod common;

use common::torch_policy::{load_model, load_policy};
use common::{args, assert_resume_exact, col, deployed, lock, probe_q, tiny, tiny_team, write_config};
use firefront_learn::config::Teammates;
use firefront_learn::dqn::Learner;
use firefront_learn::model::save as save_model;
use firefront_learn::net::features::VectorInput;
use firefront_learn::train::checkpoint;
use firefront_learn::{Method, NoProgress, model_serves};
use firefront_sim::{Env, Observations, UavKind};
use tch::{Device, Kind, Tensor};

fn play(learner: &mut Learner, episodes: u64) {
    let mut env = Env::new(learner.cfg.env.clone()).unwrap();
    let mut obs = Observations::new(env.observation_shape(), env.agents());
    for e in 0..episodes {
        learner.play_episode(&mut env, e, &mut obs).unwrap();
    }
}

#[test]
fn every_team_method_trains_and_deploys() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    for (method, kind) in [
        (Method::Vdn, UavKind::MultiCopter),
        (Method::Qmix, UavKind::FixedWing),
        (Method::Indi, UavKind::MultiCopter),
        (Method::Joint, UavKind::FixedWing),
    ] {
        let cfg = tiny_team(kind, method, 3);
        let out = dir.path().join(method.name());
        firefront_learn::train(&args(write_config(dir.path(), &cfg), out.clone()), &mut NoProgress).unwrap();
        let csv = std::fs::read_to_string(out.join("train.csv")).unwrap();
        let last: Vec<&str> = csv.lines().last().unwrap().split(',').collect();
        assert_eq!(last[col("frames")], "240", "{method:?}: frames");
        let steps = last[col("grad_steps")];
        assert!(steps.parse::<u64>().unwrap() > 50, "{method:?}: gradient steps {steps}");
        let loss: f64 = last[col("loss")].parse().unwrap();
        assert!(loss.is_finite(), "{method:?}: loss {loss}");
        let val: f64 = last[col("val_all")].parse().unwrap();
        assert!((0.0..=1.0).contains(&val), "{method:?}: validation {val}");
        // The model records its method and team; it is evaluated with its team size.
        let model = out.join("best-model");
        let (mcfg, nets) = load_model(&model, Device::Cpu).unwrap();
        assert_eq!((mcfg.method, mcfg.env.uav.agents), (method, 3));
        assert_eq!(nets.len(), if method == Method::Indi { 3 } else { 1 });
        let (_, env_cfg) = deployed(&model);
        let report = firefront_sim::evaluation::evaluate(
            &env_cfg,
            &|| deployed(&model).0,
            &[1_000_000_000, 1_000_000_001],
            1,
            false,
            &|| {},
        )
        .unwrap();
        assert!(report.summary.all >= 0.0 && report.summary.all <= 1.0);
        // Other team sizes: VDN and QMIX serve any; INDI and JOINT refuse with a clear error.
        match method {
            Method::Vdn | Method::Qmix => {
                model_serves(&model, 5).unwrap();
                let mut five = env_cfg.clone();
                five.uav.agents = 5;
                let r =
                    firefront_sim::evaluation::evaluate(&five, &|| deployed(&model).0, &[7], 1, false, &|| {}).unwrap();
                assert!((0.0..=1.0).contains(&r.summary.all));
            }
            _ => {
                let e = model_serves(&model, 2).unwrap_err().to_string();
                assert!(e.contains("team of 3") && e.contains("not 2"), "{e}");
            }
        }
    }
}

#[test]
fn resumed_vdn_run_continues_exactly_like_an_uninterrupted_one() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = tiny_team(UavKind::FixedWing, Method::Vdn, 2);
    cfg.dqn.n_step = 3;
    cfg.network.centre_input = true;
    assert_resume_exact(&cfg, dir.path());
}

#[test]
fn a_run_under_restricted_communication_trains_and_resumes_exactly() {
    // SPEC §8: the replay rebuilds each UAV's own map and its reachable teammates; QMIX's
    // global state stays the team knowledge. Deep-sets, so absent teammates matter.
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = tiny_team(UavKind::MultiCopter, Method::Qmix, 3);
    cfg.env.comm = firefront_sim::CommConfig { range: 15.0, loss: 0.2, relay: false };
    cfg.network.teammates = firefront_learn::config::Teammates::DeepSets;
    cfg.network.team_layers = vec![4];
    cfg.mixer.per_agent = true;
    cfg.validate().unwrap();
    let part = assert_resume_exact(&cfg, dir.path());
    let saved: firefront_learn::config::TrainConfig =
        firefront_learn::config::TrainConfig::load(&part.join("config.toml")).unwrap();
    assert_eq!(saved.env.comm, cfg.env.comm, "the run's config keeps its restriction");
}

#[test]
fn checkpoints_of_qmix_and_indi_round_trip() {
    let _g = lock();
    for method in [Method::Qmix, Method::Indi] {
        let dir = tempfile::tempdir().unwrap();
        let cfg = tiny_team(UavKind::MultiCopter, method, 2);
        let mut learner = Learner::new(&cfg, Device::Cpu).unwrap();
        play(&mut learner, 3);
        assert!(learner.grad_steps > 0);
        checkpoint::save(dir.path(), &learner, 3, None, 1.0).unwrap();
        let mut restored = Learner::new(&cfg, Device::Cpu).unwrap();
        checkpoint::load(dir.path(), &mut restored).unwrap();
        assert_eq!(restored.states(), learner.states(), "{method:?}");
        if method == Method::Qmix {
            assert!(learner.states()[0].online.iter().any(|b| b.name.starts_with("mixer.")));
        }
        // The samplers continue identically: the next gradient steps agree.
        for _ in 0..2 {
            assert_eq!(restored.train_step(), learner.train_step(), "{method:?}");
        }
    }
}

#[test]
fn indi_learners_share_no_parameter_and_no_replay() {
    let _g = lock();
    let cfg = tiny_team(UavKind::FixedWing, Method::Indi, 3);
    let mut learner = Learner::new(&cfg, Device::Cpu).unwrap();
    assert_eq!(learner.units.len(), 3);
    // Each learner's variables are its own, under its own prefix in files.
    let prefixes: Vec<&str> = learner.units.iter().map(|u| u.prefix.as_str()).collect();
    assert_eq!(prefixes, ["agent0.", "agent1.", "agent2."]);
    play(&mut learner, 2);
    // Each memory holds the team's steps but samples only its own UAV, with its own generator.
    for (k, u) in learner.units.iter().enumerate() {
        assert_eq!(u.replays[0].sampled_agents(), 1);
        for v in &learner.units[k + 1..] {
            assert!(!std::ptr::eq(&u.replays[0], &v.replays[0]));
            assert_ne!(u.rng, v.rng);
        }
    }
    // One gradient step trains every learner, each on its own batch.
    let before: Vec<Vec<f32>> = (0..3).map(|k| probe_q(&learner.network_of(k, false))).collect();
    learner.train_step().unwrap();
    let after: Vec<Vec<f32>> = (0..3).map(|k| probe_q(&learner.network_of(k, false))).collect();
    for k in 0..3 {
        assert_ne!(before[k], after[k], "learner {k} trained");
    }
    // Networks started differently and were trained on their own UAVs: all differ.
    assert_ne!(after[0], after[1]);
    assert_ne!(after[1], after[2]);
}

#[test]
fn curriculum_starts_team_networks_from_the_msta_model() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    // A briefly trained MSTA model (so that its batch-norm statistics are not the identity).
    let msta_cfg = tiny(UavKind::FixedWing);
    let mut msta = Learner::new(&msta_cfg, Device::Cpu).unwrap();
    play(&mut msta, 2);
    let model = dir.path().join("msta");
    save_model(&model, &msta_cfg, &msta.model_variables()).unwrap();
    let msta_net = &msta.network_of(0, false);

    // The nearest teammates' blocks in the vector branch, and the teammate embedding (DeepSets).
    for (method, teammates) in
        [(Method::Vdn, Teammates::Nearest), (Method::Indi, Teammates::Nearest), (Method::Vdn, Teammates::DeepSets)]
    {
        let mut cfg = tiny_team(UavKind::FixedWing, method, 3);
        cfg.network.teammates = teammates;
        cfg.train.init_from = Some(model.clone());
        let mut team = Learner::new(&cfg, Device::Cpu).unwrap();
        firefront_learn::train::curriculum::init_from(&mut team, &model).unwrap();
        let (msta_in, team_in) = (VectorInput::new(&msta_cfg), VectorInput::new(&cfg));
        // A row of the team network: its fixed part, then (DeepSets) one block per teammate.
        let width = team_in.len() + 2 * team_in.team_block();
        assert!(width > msta_in.len());
        // Inputs whose first entries are the MSTA network's, and anything in the team part.
        let s = msta_net.shape();
        let img = Tensor::rand([5, s.channels as i64, s.size as i64, s.size as i64], (Kind::Float, Device::Cpu));
        let v_msta = Tensor::randn([5, msta_in.len() as i64], (Kind::Float, Device::Cpu));
        let extra = Tensor::randn([5, (width - msta_in.len()) as i64], (Kind::Float, Device::Cpu)) * 30.0;
        let v_team = Tensor::cat(&[&v_msta, &extra], 1);
        let want: Vec<f32> =
            Vec::try_from(tch::no_grad(|| msta_net.forward(&img, &v_msta, false)).flatten(0, -1)).unwrap();
        for k in 0..team.units.len() {
            for net in [&team.network_of(k, false), &team.network_of(k, true)] {
                let got: Vec<f32> =
                    Vec::try_from(tch::no_grad(|| net.forward(&img, &v_team, false)).flatten(0, -1)).unwrap();
                for (g, w) in got.iter().zip(&want) {
                    assert!((g - w).abs() <= 1e-5 * (1.0 + w.abs()), "{method:?}: {got:?} vs {want:?}");
                }
            }
        }
        // Training moves on from there (the new inputs' weights start at zero, not frozen).
        play(&mut team, 2);
        assert!(team.grad_steps > 0);
    }
    // Fine-tuning: a QMIX run from a QMIX model of the same network (a deep-sets one) starts with
    // its agent network exactly, and so does a VDN run; an INDI run may not start from it.
    let mut qcfg = tiny_team(UavKind::FixedWing, Method::Qmix, 3);
    qcfg.network.teammates = Teammates::DeepSets;
    qcfg.network.team_layers = vec![4];
    qcfg.validate().unwrap();
    let mut trained = Learner::new(&qcfg, Device::Cpu).unwrap();
    play(&mut trained, 2);
    let qmodel = dir.path().join("qmix");
    save_model(&qmodel, &qcfg, &trained.model_variables()).unwrap();
    let mut tuned_cfg = qcfg.clone();
    tuned_cfg.env.comm = firefront_sim::CommConfig { range: 20.0, loss: 0.0, relay: true };
    tuned_cfg.seed += 1;
    tuned_cfg.train.init_from = Some(qmodel.clone());
    let mut tuned = Learner::new(&tuned_cfg, Device::Cpu).unwrap();
    // Rows with two teammate blocks, so that the embedding counts.
    let q_in = VectorInput::new(&qcfg);
    let s = trained.network_of(0, false).shape();
    let img = Tensor::rand([5, s.channels as i64, s.size as i64, s.size as i64], (Kind::Float, Device::Cpu));
    let (vl, tb) = (q_in.len(), q_in.team_block());
    let mut rows: Vec<f32> =
        Vec::try_from(Tensor::rand([5 * (vl + 2 * tb) as i64], (Kind::Float, Device::Cpu))).unwrap();
    for row in rows.chunks_exact_mut(vl + 2 * tb) {
        row[vl + tb - 1] = 1.0; // presence flags, as the observation writes them
        row[vl + 2 * tb - 1] = 1.0;
    }
    let vec = Tensor::from_slice(&rows).view([5, (vl + 2 * tb) as i64]);
    let q = |net: &firefront_learn::net::torch::QNetwork| -> Vec<f32> {
        Vec::try_from(tch::no_grad(|| net.forward(&img, &vec, false)).flatten(0, -1)).unwrap()
    };
    let want = q(&trained.network_of(0, false));
    assert_ne!(q(&tuned.network_of(0, false)), want);
    firefront_learn::train::curriculum::init_from(&mut tuned, &qmodel).unwrap();
    for target in [false, true] {
        assert_eq!(q(&tuned.network_of(0, target)), want, "target {target}");
    }
    let mut vdn_cfg = qcfg.clone();
    vdn_cfg.method = Method::Vdn;
    let mut vdn = Learner::new(&vdn_cfg, Device::Cpu).unwrap();
    firefront_learn::train::curriculum::init_from(&mut vdn, &qmodel).unwrap();
    assert_eq!(q(&vdn.network_of(0, false)), want);
    // A deep-sets model into the attention network: its query layer starts at zero, where the
    // attention pool is the mean, so the first Q-values are the model's (to float rounding).
    let mut att_cfg = qcfg.clone();
    att_cfg.network.teammates = Teammates::Attention;
    let mut att = Learner::new(&att_cfg, Device::Cpu).unwrap();
    firefront_learn::train::curriculum::init_from(&mut att, &qmodel).unwrap();
    for target in [false, true] {
        for (g, w) in q(&att.network_of(0, target)).iter().zip(&want) {
            assert!((g - w).abs() <= 1e-5 * (1.0 + w.abs()), "attention from deep-sets: {g} vs {w}");
        }
    }
    // A deep-sets model into a network that also reads the reached-teammate count: the count,
    // the last own feature, starts with zero weights, so whatever it holds the first Q-values
    // are the model's (to float rounding: the vector layer's sums are one term longer).
    let mut count_cfg = qcfg.clone();
    count_cfg.network.link_count_input = true;
    let mut counted = Learner::new(&count_cfg, Device::Cpu).unwrap();
    firefront_learn::train::curriculum::init_from(&mut counted, &qmodel).unwrap();
    let c_in = VectorInput::new(&count_cfg);
    assert_eq!(c_in.len(), vl + 1);
    let mut c_rows = Vec::new();
    for (r, row) in rows.chunks_exact(vl + 2 * tb).enumerate() {
        c_rows.extend_from_slice(&row[..vl]);
        c_rows.push(r as f32 * 0.25);
        c_rows.extend_from_slice(&row[vl..]);
    }
    let c_vec = Tensor::from_slice(&c_rows).view([5, (vl + 1 + 2 * tb) as i64]);
    for target in [false, true] {
        let got: Vec<f32> =
            Vec::try_from(tch::no_grad(|| counted.network_of(0, target).forward(&img, &c_vec, false)).flatten(0, -1))
                .unwrap();
        for (g, w) in got.iter().zip(&want) {
            assert!((g - w).abs() <= 1e-5 * (1.0 + w.abs()), "count from no count: {g} vs {w}");
        }
    }
    // Not where the teammates' blocks follow the own features in the vector branch (the
    // nearest layout): the count would not be the last column there.
    let mut near_cfg = tiny_team(UavKind::FixedWing, Method::Vdn, 3);
    let near_model = dir.path().join("nearest");
    save_model(&near_model, &near_cfg, &Learner::new(&near_cfg, Device::Cpu).unwrap().model_variables()).unwrap();
    near_cfg.network.link_count_input = true;
    let mut near = Learner::new(&near_cfg, Device::Cpu).unwrap();
    let e = firefront_learn::train::curriculum::init_from(&mut near, &near_model).unwrap_err().to_string();
    assert!(e.contains("train.init_from") && e.contains("[network]"), "{e}");
    // Not the other way: a deep-sets network has no place for the attention's query.
    let att_model = dir.path().join("attention");
    save_model(&att_model, &att_cfg, &att.model_variables()).unwrap();
    let e = firefront_learn::train::curriculum::init_from(&mut tuned, &att_model).unwrap_err().to_string();
    assert!(e.contains("[network]"), "{e}");
    let mut indi_cfg = qcfg.clone();
    indi_cfg.method = Method::Indi;
    let mut indi = Learner::new(&indi_cfg, Device::Cpu).unwrap();
    let e = firefront_learn::train::curriculum::init_from(&mut indi, &qmodel).unwrap_err().to_string();
    assert!(e.contains("fine-tunes") && e.contains("qmix model"), "{e}");
    // `init_scale` multiplies every first Q-value by the factor, on the online and target nets.
    let mut cfg = tiny_team(UavKind::FixedWing, Method::Vdn, 3);
    cfg.train.init_from = Some(model.clone());
    cfg.train.init_scale = 0.5;
    let mut team = Learner::new(&cfg, Device::Cpu).unwrap();
    firefront_learn::train::curriculum::init_from(&mut team, &model).unwrap();
    let s = msta_net.shape();
    let img = Tensor::rand([4, s.channels as i64, s.size as i64, s.size as i64], (Kind::Float, Device::Cpu));
    let v_msta = Tensor::randn([4, VectorInput::new(&msta_cfg).len() as i64], (Kind::Float, Device::Cpu));
    let v_team = Tensor::cat(
        &[
            &v_msta,
            &Tensor::zeros(
                [4, (VectorInput::new(&cfg).len() - VectorInput::new(&msta_cfg).len()) as i64],
                (Kind::Float, Device::Cpu),
            ),
        ],
        1,
    );
    let want: Vec<f32> = Vec::try_from(tch::no_grad(|| msta_net.forward(&img, &v_msta, false)).flatten(0, -1)).unwrap();
    for net in [&team.network_of(0, false), &team.network_of(0, true)] {
        let got: Vec<f32> = Vec::try_from(tch::no_grad(|| net.forward(&img, &v_team, false)).flatten(0, -1)).unwrap();
        for (g, w) in got.iter().zip(&want) {
            assert!((g - 0.5 * w).abs() <= 1e-5 * (1.0 + w.abs()), "init_scale 0.5: {got:?} vs {want:?}");
        }
    }
    // A scale without a model to scale is refused.
    let mut bad = tiny_team(UavKind::FixedWing, Method::Vdn, 3);
    bad.train.init_scale = 0.5;
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("train.init_scale"), "{e}");
    // A model of another network config is refused, naming the key.
    let mut cfg = tiny_team(UavKind::FixedWing, Method::Vdn, 3);
    cfg.network.head_layers = vec![8];
    let mut team = Learner::new(&cfg, Device::Cpu).unwrap();
    let e = firefront_learn::train::curriculum::init_from(&mut team, &model).unwrap_err().to_string();
    assert!(e.contains("train.init_from") && e.contains("[network]"), "{e}");
}

#[test]
fn frozen_batch_norm_keeps_the_running_statistics() {
    let _g = lock();
    let running = |l: &Learner| -> Vec<Vec<f32>> {
        l.states()[0].online.iter().filter(|b| b.name.contains("running")).map(|b| b.data.clone()).collect()
    };
    for freeze in [false, true] {
        let mut cfg = tiny(UavKind::FixedWing);
        cfg.train.freeze_batch_norm = freeze;
        let mut l = Learner::new(&cfg, Device::Cpu).unwrap();
        let (stats, q) = (running(&l), probe_q(&l.network_of(0, false)));
        assert!(!stats.is_empty(), "the tiny network has batch norm");
        play(&mut l, 2);
        assert!(l.grad_steps > 0);
        // The weights learn either way; the running statistics move only when not frozen.
        assert_ne!(probe_q(&l.network_of(0, false)), q);
        assert_eq!(running(&l) == stats, freeze, "freeze_batch_norm = {freeze}");
    }
}

/// A tiny VDN run whose network embeds the teammates, trained with teams of 2 and 3.
fn team_size_curriculum() -> firefront_learn::config::TrainConfig {
    let mut cfg = tiny_team(UavKind::MultiCopter, Method::Vdn, 2);
    cfg.network.teammates = Teammates::DeepSets;
    cfg.network.team_layers = vec![6];
    cfg.train.team_sizes = vec![3];
    cfg.train.eval_sizes = vec![1, 3];
    cfg.validate().unwrap();
    cfg
}

#[test]
fn a_team_size_curriculum_mixes_team_sizes_and_resumes_exactly() {
    let _g = lock();
    let cfg = team_size_curriculum();
    assert_eq!(cfg.team_sizes(), vec![2, 3]);
    // The episodes' sizes: drawn per episode from its seed, both sizes among the first few.
    let drawn: Vec<usize> =
        (0..6).map(|e| firefront_learn::train::team_size(2, firefront_learn::train::train_seed(cfg.seed, e))).collect();
    assert!(drawn.contains(&0) && drawn.contains(&1), "{drawn:?}");
    // One memory per size, each holding its own team's transitions; steps sample both.
    let mut learner = Learner::new(&cfg, Device::Cpu).unwrap();
    for (e, &k) in drawn.iter().enumerate() {
        let mut env_cfg = cfg.env.clone();
        env_cfg.uav.agents = cfg.team_sizes()[k];
        let mut env = Env::new(env_cfg).unwrap();
        let mut obs = Observations::new(env.observation_shape(), env.agents());
        learner.play_episode(&mut env, firefront_learn::train::train_seed(cfg.seed, e as u64), &mut obs).unwrap();
    }
    let u = &learner.units[0];
    for (k, n) in [(0, 2), (1, 3)] {
        let want = drawn.iter().filter(|&&d| d == k).count() * (cfg.env.episode.length + 1);
        assert_eq!((u.replays[k].len(), u.replays[k].sampled_agents()), (want, n));
    }
    assert!(learner.grad_steps > 10);
    // A size outside the run's is refused.
    let mut env_cfg = cfg.env.clone();
    env_cfg.uav.agents = 4;
    let mut env = Env::new(env_cfg).unwrap();
    let mut obs = Observations::new(env.observation_shape(), env.agents());
    let e = learner.play_episode(&mut env, 1, &mut obs).unwrap_err().to_string();
    assert!(e.contains("train.team_sizes"), "{e}");

    // The whole run, killed after a checkpoint and resumed: the same model, log and memories.
    let dir = tempfile::tempdir().unwrap();
    let part = assert_resume_exact(&cfg, dir.path());
    let full = dir.path().join("full");
    for f in ["model/model.safetensors", "checkpoint/replay.bin", "checkpoint/replay.0.size1.bin"] {
        assert_eq!(std::fs::read(full.join(f)).unwrap(), std::fs::read(part.join(f)).unwrap(), "{f}");
    }
    // Its full checkpoint lost, the run goes on from the light one for 2 more episodes: both
    // team sizes' memories are refilled to what they held, the first 6 rows stay as they were.
    let (_, at6) = checkpoint::read_state_of(&part, checkpoint::Kind::Light).unwrap();
    assert!(at6.replay_lens.len() == 2 && at6.replay_lens.iter().all(|&n| n > 0), "{:?}", at6.replay_lens);
    let before = std::fs::read_to_string(part.join("train.csv")).unwrap();
    std::fs::remove_dir_all(part.join("checkpoint")).unwrap();
    let mut r = args(write_config(dir.path(), &cfg), part.clone());
    (r.resume, r.episodes) = (true, Some(8));
    firefront_learn::train(&r, &mut NoProgress).unwrap();
    let after = std::fs::read_to_string(part.join("train.csv")).unwrap();
    assert!(after.starts_with(&before), "{before}\n{after}");
    let refill: Vec<u64> =
        after.lines().skip(1).map(|l| l.split(',').nth(col("refill_frames")).unwrap().parse().unwrap()).collect();
    // Whole refill episodes of the smallest memory's 6 episodes at least.
    let episode = cfg.env.episode.length as u64;
    assert_eq!(refill.len(), 8);
    assert!(refill[6] >= 6 * episode && refill[6].is_multiple_of(episode) && refill[7] == 0, "{refill:?}");
    let (_, at8) = checkpoint::read_state_of(&part, checkpoint::Kind::Light).unwrap();
    assert_eq!(at8.episode, 8);
    assert!(at8.replay_lens.iter().zip(&at6.replay_lens).all(|(now, then)| now >= then), "{at8:?}");

    // The model serves every team size, 1 to 16, through the deployed policy.
    let model = full.join("model");
    for n in [1, 2, 3, 9, 16] {
        model_serves(&model, n).unwrap();
        let (_, mut env_cfg) = deployed(&model);
        env_cfg.uav.agents = n;
        let r =
            firefront_sim::evaluation::evaluate(&env_cfg, &|| deployed(&model).0, &[1_000_000_000], 1, false, &|| {})
                .unwrap();
        assert!((0.0..=1.0).contains(&r.summary.all), "{n} UAVs: {}", r.summary.all);
    }
    // Validation with 1 and 3 UAVs: the log's validation columns are their means.
    let log = std::fs::read_to_string(full.join("train.csv")).unwrap();
    let row: Vec<&str> = log.lines().nth(2).unwrap().split(',').collect();
    assert!(row[col("val_all")].parse::<f64>().unwrap() > 0.0, "{row:?}");
}

#[test]
fn a_team_size_curriculum_needs_a_network_for_every_size() {
    let mut cfg = team_size_curriculum();
    cfg.network.teammates = Teammates::Nearest;
    let e = cfg.validate().unwrap_err().to_string();
    assert!(e.contains("train.team_sizes") && e.contains("deep-sets"), "{e}");
    let mut cfg = team_size_curriculum();
    cfg.method = Method::Qmix;
    assert!(cfg.validate().unwrap_err().to_string().contains("train.team_sizes"));
    // QMIX with per-agent mixing weights serves every size: it trains on both memories (with
    // the attention pool too).
    cfg.mixer.per_agent = true;
    cfg.network.teammates = Teammates::Attention;
    cfg.validate().unwrap();
    {
        let _g = lock();
        let mut learner = Learner::new(&cfg, Device::Cpu).unwrap();
        for (e, n) in [2, 3, 2, 3].into_iter().enumerate() {
            let mut env_cfg = cfg.env.clone();
            env_cfg.uav.agents = n;
            let mut env = Env::new(env_cfg).unwrap();
            let mut obs = Observations::new(env.observation_shape(), env.agents());
            let s = learner.play_episode(&mut env, 100 + e as u64, &mut obs).unwrap();
            assert!(s.loss.is_finite() || e == 0, "episode {e}: {s:?}");
        }
        assert_eq!(learner.units[0].replays[1].sampled_agents(), 3);
    }
    let mut cfg = team_size_curriculum();
    cfg.train.team_sizes = vec![17];
    assert!(cfg.validate().unwrap_err().to_string().contains("train.team_sizes"));
    // It may not change on --resume: the checkpoint's memories are the old sizes'.
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = team_size_curriculum();
    cfg.train.episodes = 2;
    let config = write_config(dir.path(), &cfg);
    firefront_learn::train(&args(config, dir.path().join("run")), &mut NoProgress).unwrap();
    cfg.train.team_sizes = vec![4];
    let mut a = args(write_config(dir.path(), &cfg), dir.path().join("run"));
    a.resume = true;
    let e = firefront_learn::train(&a, &mut NoProgress).unwrap_err().to_string();
    assert!(e.contains("train.team_sizes"), "{e}");
}

#[test]
fn spreading_parts_uavs_that_a_shared_network_would_move_as_one() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = tiny_team(UavKind::MultiCopter, Method::Vdn, 3);
    cfg.network.teammates = Teammates::DeepSets;
    cfg.network.team_layers = vec![4];
    // Cells of the UAVs after each of 20 steps from one shared start cell, under `policy`.
    let cells_of = |policy: &mut dyn firefront_sim::Policy, env_cfg: &firefront_sim::EnvConfig| {
        let mut env = Env::new(env_cfg.clone()).unwrap();
        let mut obs = Observations::new(env.observation_shape(), env.agents());
        env.reset(7);
        let start = firefront_sim::Pose { x: 50.5, y: 50.5, psi: 0.0, phi: 0.0 };
        env.set_poses(&[start; 3]).unwrap();
        policy.reset(&env).unwrap();
        let mut a = [0usize; 3];
        (0..20)
            .map(|_| {
                env.observe(&mut obs).unwrap();
                policy.act(&env, Some(&obs), &mut a);
                env.step(&a).unwrap();
                env.poses().iter().map(|p| (p.x as i64, p.y as i64)).collect::<Vec<_>>()
            })
            .collect::<Vec<_>>()
    };
    let learner = Learner::new(&cfg, Device::Cpu).unwrap();
    let argmax = dir.path().join("argmax");
    save_model(&argmax, &cfg, &learner.model_variables()).unwrap();
    cfg.act.spread = Some(1);
    let spread = dir.path().join("spread");
    save_model(&spread, &cfg, &learner.model_variables()).unwrap();

    // Argmax: the same observation, the same action, one cell for the whole episode.
    let (mut policy, env_cfg) = load_policy(&argmax, Device::Cpu).unwrap();
    for cells in cells_of(policy.as_mut(), &env_cfg) {
        assert!(cells.iter().all(|&c| c == cells[0]), "{cells:?}");
    }
    // Spreading (the model's config keeps it): three cells from the first step on, on both
    // backends alike.
    let (mut policy, env_cfg) = load_policy(&spread, Device::Cpu).unwrap();
    let torch = cells_of(policy.as_mut(), &env_cfg);
    let model = std::sync::Arc::new(firefront_learn::native_policy::NativeModel::load(&spread).unwrap());
    let native = cells_of(&mut firefront_learn::native_policy::NativePolicy::new(model), &env_cfg);
    assert_eq!(torch, native);
    for cells in &torch {
        assert!(cells[0] != cells[1] && cells[1] != cells[2] && cells[0] != cells[2], "{cells:?}");
    }
}

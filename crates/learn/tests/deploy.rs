//! The deployed network without libtorch ([`firefront_learn::native_policy`],
//! [`firefront_learn::safetensors`], [`firefront_learn::model`]) against libtorch: the
//! safetensors reader gives every shipped model's variables as libtorch's reader does, and its
//! writer libtorch's bytes; the native policy's Q-values on the observations of real episodes
//! equal `QNetwork`'s to fp32 tolerance; the deployment environment follows the model; and the
//! ONNX export is a well-formed file whose initializers hold the model's weights.

use std::path::{Path, PathBuf};
use std::sync::Arc;

mod common;

use common::torch_policy::load_model;
use firefront_learn::native_policy::{NativeModel, NativePolicy};
use firefront_learn::{Device, model};
use firefront_sim::belief::BeliefRule;
use firefront_sim::{Env, EnvConfig, Observations, UavKind};

fn models() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    let mut v: Vec<PathBuf> = std::fs::read_dir(root).unwrap().map(|e| e.unwrap().path()).collect();
    v.retain(|p| p.join(model::MODEL_FILE).is_file());
    v.sort();
    v
}

#[test]
fn safetensors_reader_equals_libtorchs() {
    let all = models();
    assert!(all.len() >= 10, "the shipped models are found");
    for m in all {
        let file = m.join(model::MODEL_FILE);
        let ours = firefront_learn::safetensors::read(&file).unwrap();
        let mut theirs: Vec<firefront_learn::backend::Buffer> = tch::Tensor::read_safetensors(&file)
            .unwrap()
            .into_iter()
            .map(|(name, t)| {
                let shape: Vec<usize> = t.size().iter().map(|&d| d as usize).collect();
                let n = t.numel();
                let mut data = vec![0.0f32; n];
                t.copy_data(&mut data, n);
                firefront_learn::backend::Buffer { name, shape, data }
            })
            .collect();
        theirs.sort_by(|a, b| a.name.cmp(&b.name));
        assert_eq!(ours, theirs, "{}", m.display());
    }
}

#[test]
fn safetensors_writer_writes_libtorchs_bytes() {
    // Every shipped model, and a checkpoint's Adam moments (names `m.` and `v.`), written by
    // libtorch's writer (tch) and by ours.
    let dir = tempfile::tempdir().unwrap();
    for m in models() {
        let vars = firefront_learn::safetensors::read(&m.join(model::MODEL_FILE)).unwrap();
        let moments: Vec<_> = (vars.iter().take(3))
            .flat_map(|b| {
                ["m.", "v."].map(|p| firefront_learn::backend::Buffer { name: format!("{p}{}", b.name), ..b.clone() })
            })
            .collect();
        for set in [vars, moments] {
            let tensors: Vec<(String, tch::Tensor)> = (set.iter().rev())
                .map(|b| {
                    let dims: Vec<i64> = b.shape.iter().map(|&d| d as i64).collect();
                    (b.name.clone(), tch::Tensor::from_slice(&b.data).view(dims.as_slice()))
                })
                .collect();
            let theirs = dir.path().join("theirs.safetensors");
            tch::Tensor::write_safetensors(&tensors, &theirs).unwrap();
            let ours = dir.path().join("ours.safetensors");
            firefront_learn::safetensors::write(&ours, &set).unwrap();
            assert!(std::fs::read(&theirs).unwrap() == std::fs::read(&ours).unwrap(), "{}", m.display());
        }
    }
}

#[test]
fn native_policy_q_values_equal_libtorchs_on_episodes() {
    // One of each controller: shared (QMIX), per UAV (INDI), joint (JOINT), MSTA with 4 UAVs.
    for (name, agents) in [
        ("qmix-fixed-wing-cpu", 3),
        ("indi-multi-copter-cpu", 3),
        ("joint-fixed-wing-cpu", 3),
        ("msta-fixed-wing-cpu", 4),
    ] {
        let path = models().into_iter().find(|p| p.ends_with(name)).unwrap();
        let m = Arc::new(NativeModel::load(&path).unwrap());
        let (_, nets) = load_model(&path, Device::Cpu).unwrap();
        let cfg = model::deployment_env(m.config(), EnvConfig::default(), false, true).map(|mut c| {
            c.uav.agents = agents;
            c
        });
        let mut env = Env::new(cfg.unwrap()).unwrap();
        let mut policy = NativePolicy::new(m.clone());
        let mut obs = Observations::new(env.observation_shape(), env.agents());
        let (mut actions, mut passes) = (vec![0; agents], Vec::new());
        env.reset(1_000_000_000);
        for _ in 0..40 {
            env.observe(&mut obs).unwrap();
            passes.clear();
            policy.act_recording(&env, &obs, &mut actions, Some(&mut passes));
            for p in &passes {
                let want = nets[p.net].q_values(&p.images, &p.vectors, p.rows);
                assert_eq!(want.len(), p.q.len());
                for (a, b) in p.q.iter().zip(&want) {
                    assert!((a - b).abs() <= 1e-4 * b.abs().max(1.0), "{name}: {a} vs {b}");
                }
            }
            env.step(&actions).unwrap();
        }
    }
}

/// The model's deployment world for `scenario`'s team (nothing but the belief rule differs).
fn cfg_with_agents(m: &NativeModel, scenario: &EnvConfig) -> EnvConfig {
    model::deployment_env(m.config(), scenario.clone(), false, true).unwrap()
}

#[test]
fn deployment_env_follows_the_model() {
    let path = models().into_iter().find(|p| p.ends_with("vdn-multi-copter-cpu")).unwrap();
    let m = NativeModel::load(&path).unwrap();
    let mut scenario = EnvConfig::default();
    scenario.uav.agents = 5;
    let cfg = model::deployment_env(m.config(), scenario.clone(), false, false).unwrap();
    assert_eq!((cfg.uav.kind, cfg.uav.agents), (UavKind::MultiCopter, 3), "a team model's own team by default");
    assert_eq!(cfg.observation, m.config().env.observation);
    assert_eq!(model::deployment_env(m.config(), scenario.clone(), false, true).unwrap().uav.agents, 5);
    // The team's belief rule (act.belief) replaces the world's; unset, the world's stays.
    assert_eq!(cfg.sensor.belief, BeliefRule::Last);
    let mut bayes_world = scenario.clone();
    bayes_world.sensor.belief = BeliefRule::Bayes;
    assert_eq!(
        model::deployment_env(m.config(), bayes_world.clone(), false, true).unwrap().sensor.belief,
        BeliefRule::Bayes
    );
    let last = NativeModel::load(&path).unwrap().with_belief(Some(BeliefRule::Last));
    assert_eq!(model::deployment_env(last.config(), bayes_world, false, true).unwrap().sensor.belief, BeliefRule::Last);
    let bayes = NativeModel::load(&path).unwrap().with_belief(Some(BeliefRule::Bayes));
    let deployed = model::deployment_env(bayes.config(), scenario.clone(), false, true).unwrap();
    assert_eq!(deployed.sensor.belief, BeliefRule::Bayes);
    assert_eq!(EnvConfig { sensor: scenario.sensor.clone(), ..deployed }, cfg_with_agents(&m, &scenario));
    let e = model::deployment_env(m.config(), scenario, true, true).unwrap_err().to_string();
    assert!(e.contains("trained for multi-copter UAVs, not fixed-wing"), "{e}");
    let indi = NativeModel::load(&models().into_iter().find(|p| p.ends_with("indi-fixed-wing-cpu")).unwrap()).unwrap();
    let mut two = EnvConfig::default();
    two.uav.agents = 2;
    let e = model::deployment_env(indi.config(), two.clone(), false, true).unwrap_err().to_string();
    assert!(e.contains("serves only that team size, not 2"), "{e}");
    two.observation.size = 32;
    assert!(indi.check_env(&two).unwrap_err().to_string().contains("trained on observations"));
    // A model that reads its position over the grid refuses another grid, where it would be
    // off (the CPU models' pose and centre features); the paper preset's would not read it.
    let mut small = m.config().env.clone();
    (small.fire.height, small.fire.width) = (60, 60);
    let e = m.check_env(&small).unwrap_err().to_string();
    assert!(e.contains("100×100 grid") && e.contains("not a 60×60"), "{e}");
    let e = model::deployment_env(m.config(), small.clone(), false, false).unwrap_err().to_string();
    assert!(e.contains("fire.height") && e.contains("60×60"), "{e}");
    // Deployed regardless, the policy refuses the environment with an error, not a panic.
    let indi = Arc::new(indi);
    let make = || Box::new(NativePolicy::new(indi.clone())) as Box<dyn firefront_sim::Policy>;
    let e = firefront_sim::evaluation::evaluate(&two, &make, &[1], 1, false, &|| {}).unwrap_err().to_string();
    assert!(e.starts_with("policy `indi:indi-fixed-wing-cpu`") && e.contains("trained on observations"), "{e}");
    let mut plain = m.config().clone();
    (plain.network.pose_input, plain.network.centre_input) = (false, false);
    assert!(model::deployment_env(&plain, small, false, false).is_ok());
}

#[test]
fn onnx_export_holds_the_weights() {
    let path = models().into_iter().find(|p| p.ends_with("indi-fixed-wing-cpu")).unwrap();
    let m = NativeModel::load(&path).unwrap();
    let bytes = firefront_learn::onnx::export(&m, 2).unwrap();
    // Agent network 2's layers appear as raw little-endian initializers (the batch norms are
    // folded, so not theirs).
    let w = &m.weights()[2];
    for var in m.arch().vars.iter().filter(|v| v.trainable && !v.name.contains("_bn.")) {
        let raw: Vec<u8> = w.params[var.offset..var.offset + var.len()].iter().flat_map(|v| v.to_le_bytes()).collect();
        assert!(bytes.windows(raw.len()).any(|x| x == raw.as_slice()), "{}", var.name);
    }
    for needle in ["image", "vector", "q_values", "firefront.observation", "Conv", "MaxPool", "Gemm"] {
        assert!(bytes.windows(needle.len()).any(|x| x == needle.as_bytes()), "{needle}");
    }
    let e = firefront_learn::onnx::export(&m, 3).unwrap_err().to_string();
    assert!(e.contains("agent must be below 3"), "{e}");
}

/// A shipped model directory by name.
fn shipped(name: &str) -> PathBuf {
    models().into_iter().find(|p| p.ends_with(name)).unwrap()
}

#[test]
fn an_average_is_one_network_of_the_members_mean_weights() {
    let base = "vdn-multi-copter-cpu-sets-spread-msta-demo";
    let (one, two) = (shipped(base), shipped(&format!("{base}-seed2")));
    let dir = tempfile::tempdir().unwrap();
    let read = |p: &Path| firefront_learn::safetensors::read(&p.join(model::MODEL_FILE)).unwrap();
    // A model averaged with itself is the model, bit for bit; it deploys as one network.
    let (cfg, twice) = model::average(&[one.clone(), one.clone(), one.clone()]).unwrap();
    assert_eq!(twice, read(&one));
    let (_, pair) = model::average(&[one.clone(), two.clone()]).unwrap();
    let (a, b) = (read(&one), read(&two));
    assert_eq!(pair.len(), a.len());
    let mut differ = 0;
    for (p, (a, b)) in pair.iter().zip(a.iter().zip(&b)) {
        assert_eq!((&p.name, &p.shape), (&a.name, &a.shape));
        for (p, (a, b)) in p.data.iter().zip(a.data.iter().zip(&b.data)) {
            assert_eq!(*p, ((f64::from(*a) + f64::from(*b)) / 2.0) as f32);
            differ += usize::from(p != a);
        }
    }
    assert!(differ > 1000, "the members differ, so does their mean from the first ({differ} values)");
    // A member flying another rule ([act]) joins: the average flies with the first's.
    let (mut other, _) = model::open(&two).unwrap();
    assert!(other.act.spread.is_some());
    other.act.spread = None;
    model::save(&dir.path().join("argmax"), &other, &b).unwrap();
    let (acfg, avars) = model::average(&[one.clone(), dir.path().join("argmax")]).unwrap();
    assert_eq!((acfg, avars), (cfg.clone(), pair.clone()));
    let out = dir.path().join("pair");
    model::save(&out, &cfg, &pair).unwrap();
    let m = NativeModel::load(&out).unwrap();
    assert_eq!(m.members(), 1, "an average is a single network");
    firefront_learn::onnx::export(&m, 0).unwrap();
    // What it refuses: one member, an ensemble, members of other configs, and other variables
    // (a member whose output layer has been reshaped by hand).
    let (ecfg, evars) = model::ensemble(&[one.clone(), two.clone()]).unwrap();
    model::save(&dir.path().join("ens"), &ecfg, &evars).unwrap();
    let mut odd = read(&two);
    let out_w = odd.iter_mut().find(|b| b.name == "out.weight").unwrap();
    out_w.shape = vec![out_w.shape[1], out_w.shape[0]];
    model::save(&dir.path().join("odd"), &cfg, &odd).unwrap();
    let refusals = [
        (model::average(std::slice::from_ref(&one)).unwrap_err().to_string(), "two or more"),
        (model::average(&[one.clone(), dir.path().join("ens")]).unwrap_err().to_string(), "an ensemble already"),
        (
            model::average(&[one.clone(), shipped("msta-fixed-wing-cpu")]).unwrap_err().to_string(),
            "beyond how it was trained",
        ),
        (model::average(&[one.clone(), dir.path().join("odd")]).unwrap_err().to_string(), "`out.weight` of shape"),
    ];
    for (e, needle) in refusals {
        assert!(e.contains(needle), "{needle}: {e}");
    }
}

#[test]
fn an_ensemble_acts_on_the_mean_of_its_members_q_values() {
    let base = "vdn-multi-copter-cpu-sets-spread-msta-demo";
    let (one, two) = (shipped(base), shipped(&format!("{base}-seed2")));
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, members: &[PathBuf]| {
        let (cfg, vars) = model::ensemble(members).unwrap();
        let out = dir.path().join(name);
        model::save(&out, &cfg, &vars).unwrap();
        Arc::new(NativeModel::load(&out).unwrap())
    };
    let twice = write("twice", &[one.clone(), one.clone()]);
    let pair = write("pair", &[one.clone(), two.clone()]);
    assert_eq!((twice.members(), pair.members()), (2, 2));
    let (m1, m2) = (Arc::new(NativeModel::load(&one).unwrap()), Arc::new(NativeModel::load(&two).unwrap()));
    assert_eq!(m1.members(), 1);
    let mut cfg = model::deployment_env(m1.config(), EnvConfig::default(), false, true).unwrap();
    cfg.uav.agents = 5;
    let mut env = Env::new(cfg.clone()).unwrap();
    let mut obs = Observations::new(env.observation_shape(), env.agents());
    let mut policies: Vec<NativePolicy> = [&twice, &pair, &m1, &m2].map(|m| NativePolicy::new(m.clone())).into();
    let mut actions = vec![0; 5];
    env.reset(1_000_000_000);
    for _ in 0..30 {
        env.observe(&mut obs).unwrap();
        let q: Vec<Vec<f32>> = (policies.iter_mut())
            .map(|p| {
                let mut passes = Vec::new();
                p.act_recording(&env, &obs, &mut actions, Some(&mut passes));
                assert_eq!(passes.len(), 1, "a shared network: one pass per step");
                passes.remove(0).q
            })
            .collect();
        // The mean of two equal values is the value: the doubled model is the model, exactly.
        assert_eq!(q[0], q[2]);
        for (p, (a, b)) in q[1].iter().zip(q[2].iter().zip(&q[3])) {
            assert!((p - (a + b) / 2.0).abs() <= 1e-6 * (1.0 + p.abs()), "{p} against ({a} + {b}) / 2");
        }
        env.step(&actions).unwrap(); // the pair's actions, the last recorded
    }
    // The doubled model plays the model's episodes (short ones), bit for bit.
    cfg.episode.length = 30;
    let score = |m: &Arc<NativeModel>| {
        let make = || Box::new(NativePolicy::new(m.clone())) as Box<dyn firefront_sim::Policy>;
        firefront_sim::evaluation::evaluate(&cfg, &make, &[5, 6], 1, false, &|| {}).unwrap().scores
    };
    assert_eq!(score(&twice), score(&m1));
    assert_ne!(score(&pair), score(&m1), "the second member changes the team");

    // What an ensemble refuses: one member, members of other configs, an ensemble as a member,
    // libtorch (the parity tests' loader) and the ONNX export; training's `train.init_from`
    // refuses one too.
    let init_from = |path: &Path| {
        let mut cfg = m1.config().clone();
        cfg.replay.capacity = cfg.dqn.batch_size;
        let mut learner = firefront_learn::dqn::Learner::new(&cfg, Device::Cpu).unwrap();
        firefront_learn::train::curriculum::init_from(&mut learner, path).unwrap_err().to_string()
    };
    let refusals = [
        (model::ensemble(std::slice::from_ref(&one)).unwrap_err().to_string(), "two or more"),
        (
            model::ensemble(&[one.clone(), shipped("msta-fixed-wing-cpu")]).unwrap_err().to_string(),
            "beyond how it was trained",
        ),
        (model::ensemble(&[one.clone(), dir.path().join("pair")]).unwrap_err().to_string(), "an ensemble already"),
        (load_model(&dir.path().join("pair"), Device::Cpu).err().unwrap().to_string(), "native network only"),
        (firefront_learn::onnx::export(&pair, 0).unwrap_err().to_string(), "export one member"),
        (init_from(&dir.path().join("pair")), "start from one of its members"),
    ];
    for (e, needle) in refusals {
        assert!(e.contains(needle), "{needle}: {e}");
    }
    // Members trained differently (their [dqn], [exploration], [demo] and worlds) but of one
    // environment, observation, network, method and [act] join; one that acts otherwise (no
    // spreading) does not.
    // The shipped generalist flies with the Bayes rule (`[act] belief`), its members' do not:
    // refused; the same network on the world's rule joins.
    let shipped_general = shipped("vdn-multi-copter-cpu-general");
    let e = model::ensemble(&[shipped_general.clone(), one.clone()]).unwrap_err().to_string();
    assert!(e.contains("beyond how it was trained"), "{e}");
    let general = dir.path().join("general");
    std::fs::create_dir_all(&general).unwrap();
    std::fs::copy(shipped_general.join(model::MODEL_FILE), general.join(model::MODEL_FILE)).unwrap();
    let cfg = std::fs::read_to_string(shipped_general.join("config.toml")).unwrap();
    assert!(cfg.contains("belief = \"bayes\"\n"));
    std::fs::write(general.join("config.toml"), cfg.replace("belief = \"bayes\"\n", "")).unwrap();
    let (_, vars) = model::ensemble(&[general.clone(), one.clone()]).unwrap();
    assert!(vars.iter().any(|b| b.name.starts_with("member1.")));
    let e = model::ensemble(&[general, shipped("vdn-multi-copter-cpu-sets")]).unwrap_err().to_string();
    assert!(e.contains("beyond how it was trained"), "{e}");
}

//! The deployed network without libtorch ([`firefront_learn::native_policy`],
//! [`firefront_learn::safetensors`], [`firefront_learn::model`]) against the libtorch path it
//! replaces for deployment: the safetensors reader gives every shipped model's variables as
//! libtorch's reader does; the native policy's Q-values on the observations of real episodes
//! equal `QNetwork`'s to fp32 tolerance; the deployment environment follows the model; and the
//! ONNX export is a well-formed file whose initializers hold the model's weights.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use firefront_learn::native_policy::{NativeModel, NativePolicy};
use firefront_learn::policy::load_model;
use firefront_learn::{Device, model};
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
        let mut theirs = firefront_learn::train::checkpoint::read_buffers(&file).unwrap();
        theirs.sort_by(|a, b| a.name.cmp(&b.name));
        assert_eq!(ours, theirs, "{}", m.display());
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

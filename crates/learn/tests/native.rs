//! The native CPU network against libtorch: on random weights and inputs, the Q-values (training
//! and evaluation mode), the running statistics after a training-mode pass and every
//! parameter's gradient equal those of `QNetwork` and autograd to fp32 tolerance, for the CPU
//! preset and other members of the family; unsupported networks are an error.

mod common;

use firefront_learn::config::NetworkConfig;
use firefront_learn::native::{Arch, Cache, Mode, Weights};
use firefront_learn::network::{NetShape, QNetwork};
use firefront_learn::presets;
use tch::{Device, Kind, Tensor};

/// A network of `cfg` with every variable randomised (running statistics too, so that
/// evaluation mode is not the identity).
fn random_net(cfg: &NetworkConfig, shape: NetShape, seed: i64) -> QNetwork {
    tch::manual_seed(seed);
    let net = QNetwork::new(cfg, shape, Device::Cpu);
    tch::no_grad(|| {
        for (name, mut t) in net.named_variables() {
            let r = t.randn_like();
            let v = if name.ends_with("running_var") {
                t.rand_like() + 0.5
            } else if name.ends_with("running_mean") || name.ends_with("bias") {
                r * 0.2
            } else if name.contains("_bn.") {
                r * 0.2 + 1.0
            } else {
                let fan_in: i64 = t.size()[1..].iter().product();
                r / (fan_in as f64).sqrt()
            };
            t.copy_(&v);
        }
    });
    net
}

fn to_vec(t: &Tensor) -> Vec<f32> {
    Vec::try_from(t.flatten(0, -1).to_kind(Kind::Float)).unwrap()
}

/// `max |a − b| ≤ tol · max(max |b|, 10⁻³)`.
fn assert_close(what: &str, a: &[f32], b: &[f32], tol: f32) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let scale = b.iter().fold(1e-3f32, |m, x| m.max(x.abs()));
    let err = a.iter().zip(b).fold(0.0f32, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        err <= tol * scale,
        "{what}: max error {err} against scale {scale}\nnative {:?}\ntorch  {:?}",
        &a[..a.len().min(8)],
        &b[..b.len().min(8)]
    );
}

/// Checks outputs, running statistics and gradients of `cfg` on `rows` random inputs.
fn check(cfg: &NetworkConfig, shape: NetShape, rows: usize, seed: i64) {
    let _g = common::lock();
    let net = random_net(cfg, shape, seed);
    let arch = Arch::new(cfg, shape).unwrap();
    let mut w = Weights::load(&arch, &net).unwrap();
    let (c, s, r) = (shape.channels as i64, shape.size as i64, rows as i64);
    let img = Tensor::rand([r, c, s, s], (Kind::Float, Device::Cpu)) * 2.0 - 0.5;
    let vec = Tensor::randn([r, shape.vector_len as i64], (Kind::Float, Device::Cpu)) * 1.5 + 0.3;
    let (img_v, vec_v) = (to_vec(&img), to_vec(&vec));
    let mut cache = Cache::default();

    // Evaluation mode.
    let q_eval = tch::no_grad(|| net.forward(&img, &vec, false));
    let q = arch.forward(&w.params, Mode::Running(&w.stats), &img_v, &vec_v, rows, &mut cache).unwrap();
    assert_close("eval Q", q, &to_vec(&q_eval), 1e-4);

    // Training mode: outputs, running statistics, gradients of Σ dq ⊙ Q.
    let q_train = net.forward(&img, &vec, true);
    let dq = Tensor::randn([r, shape.n_actions as i64], (Kind::Float, Device::Cpu));
    (&q_train * &dq).sum(Kind::Float).backward();
    let q = arch.forward(&w.params, Mode::Batch(&mut w.stats), &img_v, &vec_v, rows, &mut cache).unwrap().to_vec();
    assert_close("train Q", &q, &to_vec(&q_train), 1e-4);
    let mut grads = vec![0.0; arch.n_params];
    arch.backward(&w.params, &mut cache, &to_vec(&dq), &mut grads).unwrap();
    let after = Weights::load(&arch, &net).unwrap();
    assert_close("running statistics", &w.stats, &after.stats, 1e-5);
    for (var, (name, t)) in arch.vars.iter().filter(|v| v.trainable).zip(net.named_parameters()) {
        assert_eq!(var.name, name);
        let g = &grads[var.offset..var.offset + var.len()];
        assert_close(&format!("gradient of {name}"), g, &to_vec(&t.grad()), 1e-4);
    }

    // A cache that keeps its repacked weights: the same Q-values; after the weights change (the
    // gradient step's), the new network's, not the old one's.
    let mut keep = Cache::reusing_weights();
    let before = tch::no_grad(|| net.forward(&img, &vec, false));
    let mut w0 = Weights::load(&arch, &net).unwrap();
    for _ in 0..2 {
        let q = arch.forward(&w0.params, Mode::Running(&w0.stats), &img_v, &vec_v, rows, &mut keep).unwrap();
        assert_close("eval Q, weights kept", q, &to_vec(&before), 1e-4);
    }
    let (conv0, k0) = (
        arch.vars.iter().find(|v| v.name == "conv0.weight").unwrap().offset,
        arch.vars.iter().find(|v| v.name == "img_bn.weight").map(|v| v.offset),
    );
    w0.params[conv0] += 0.5;
    if let Some(g) = k0 {
        w0.params[g] *= 1.5;
    }
    let mut fresh = Cache::default();
    let want = arch.forward(&w0.params, Mode::Running(&w0.stats), &img_v, &vec_v, rows, &mut fresh).unwrap().to_vec();
    let q = arch.forward(&w0.params, Mode::Running(&w0.stats), &img_v, &vec_v, rows, &mut keep).unwrap();
    assert_eq!(q, &want[..], "a kept cache after a weight change");

    // Storing back into a fresh network gives the same Q-values.
    let other = QNetwork::new(cfg, shape, Device::Cpu);
    w.store(&arch, &other).unwrap();
    let a = tch::no_grad(|| other.forward(&img, &vec, false));
    let q = arch.forward(&w.params, Mode::Running(&w.stats), &img_v, &vec_v, rows, &mut cache).unwrap();
    assert_close("stored network", q, &to_vec(&a), 1e-4);
}

fn cpu_shape() -> NetShape {
    NetShape { channels: 4, size: 16, vector_len: 8, n_actions: 2 }
}

#[test]
fn cpu_preset_matches_libtorch() {
    check(&presets::cpu_network(), cpu_shape(), 64, 1);
    // Multi-copter outputs, a team's rows.
    check(&presets::cpu_network(), NetShape { n_actions: 4, ..cpu_shape() }, 24, 2);
    // As few rows as acting and validation pass (the dense layers' dot-product path).
    check(&presets::cpu_network(), cpu_shape(), 3, 8);
    check(&presets::cpu_network(), cpu_shape(), 2, 9);
}

#[test]
fn without_batch_norm_matches_libtorch() {
    let cfg = NetworkConfig { batch_norm: false, ..presets::cpu_network() };
    check(&cfg, cpu_shape(), 16, 3);
}

#[test]
fn other_members_of_the_family_match_libtorch() {
    // 5 × 5 kernels, 3 × 3 pooling on an image that does not divide (10 → 3 → 1), no vector
    // layers, two head layers.
    let cfg = NetworkConfig {
        kernel: 5,
        pool: 3,
        conv_channels: vec![6, 5],
        vector_layers: vec![],
        head_layers: vec![12, 7],
        ..presets::cpu_network()
    };
    check(&cfg, NetShape { channels: 3, size: 10, vector_len: 5, n_actions: 3 }, 7, 4);
    // No pooling, 1 × 1 kernels, no head layer; and the tiny test network.
    let cfg =
        NetworkConfig { kernel: 1, pool: 1, conv_channels: vec![3], head_layers: vec![], ..presets::cpu_network() };
    check(&cfg, NetShape { channels: 2, size: 5, vector_len: 3, n_actions: 4 }, 5, 5);
    check(&presets::tiny_network(), NetShape { channels: 2, size: 8, vector_len: 5, n_actions: 2 }, 16, 6);
    // Two blocks on the direct kernels (the second with its input gradient), one on im2col.
    let cfg = NetworkConfig { conv_channels: vec![8, 16, 32], ..presets::cpu_network() };
    check(&cfg, NetShape { channels: 2, size: 12, vector_len: 3, n_actions: 3 }, 9, 7);
}

#[test]
fn unsupported_networks_are_errors() {
    let even = NetworkConfig { kernel: 4, ..presets::cpu_network() };
    let e = Arch::new(&even, cpu_shape()).unwrap_err();
    assert!(e.to_string().contains("kernel 4"), "{e}");
    let shrunk = NetworkConfig { conv_channels: vec![8; 5], ..presets::cpu_network() };
    assert!(Arch::new(&shrunk, cpu_shape()).is_err());
    // Weights of another network of the family do not load.
    let _g = common::lock();
    let arch = Arch::new(&presets::cpu_network(), cpu_shape()).unwrap();
    let other = QNetwork::new(&presets::tiny_network(), NetShape { size: 8, ..cpu_shape() }, Device::Cpu);
    assert!(Weights::load(&arch, &other).is_err());
    let no_bn = QNetwork::new(&NetworkConfig { batch_norm: false, ..presets::cpu_network() }, cpu_shape(), Device::Cpu);
    assert!(Weights::load(&arch, &no_bn).is_err());
    // Inputs of the wrong length.
    let w = Weights::zeros(&arch);
    let mut cache = Cache::default();
    assert!(arch.forward(&w.params, Mode::Running(&w.stats), &[0.0; 10], &[0.0; 8], 1, &mut cache).is_err());
    let mut dq = vec![0.0; 3];
    assert!(arch.backward(&w.params, &mut cache, &dq, &mut dq.clone()).is_err());
    dq.clear();
}

// ---- The native gradient step (dqn.backend = "native") against libtorch's. ----

use firefront_learn::config::{Backend, TrainConfig};
use firefront_learn::dqn::Learner;
use firefront_learn::{Method, NoProgress};
use firefront_sim::{Env, Observations, UavKind};

/// Two learners of `cfg` (libtorch, native) from the same seed and replay, after `steps`
/// gradient steps each on the same sampled batches.
type Pair = (Learner, Learner, Vec<(f64, f64)>, Vec<(f64, f64)>);

fn stepped_pair(cfg: &TrainConfig, steps: usize) -> Pair {
    let mut cfg = cfg.clone();
    cfg.dqn.learning_starts = u64::MAX;
    cfg.dqn.target_update_every = 2;
    let mut learners = Vec::new();
    for backend in [Backend::Tch, Backend::Native] {
        cfg.dqn.backend = backend;
        cfg.validate().unwrap();
        let mut l = Learner::new(&cfg, Device::Cpu).unwrap();
        let mut env = Env::new(cfg.env.clone()).unwrap();
        let mut obs = Observations::new(env.observation_shape(), env.agents());
        for e in 0..2 {
            l.play_episode(&mut env, e, &mut obs).unwrap();
        }
        let out: Vec<(f64, f64)> = (0..steps).map(|_| l.train_step().unwrap()).collect();
        learners.push((l, out));
    }
    let (native, out_n) = learners.pop().unwrap();
    let (tch_l, out_t) = learners.pop().unwrap();
    (tch_l, native, out_t, out_n)
}

fn assert_same_learners(a: &Learner, b: &Learner, tol: f32) {
    let flat = |vars: Vec<(String, Tensor)>| -> Vec<(String, Vec<f32>)> {
        vars.into_iter().map(|(n, t)| (n, to_vec(&t))).collect()
    };
    for (which, va, vb) in [
        ("online", flat(a.online_variables()), flat(b.online_variables())),
        ("target", flat(a.target_variables()), flat(b.target_variables())),
        (
            "adam",
            flat(a.units.iter().flat_map(|u| u.adam_state()).collect()),
            flat(b.units.iter().flat_map(|u| u.adam_state()).collect()),
        ),
    ] {
        assert_eq!(va.len(), vb.len());
        for ((na, xa), (nb, xb)) in va.iter().zip(&vb) {
            assert_eq!(na, nb);
            assert_close(&format!("{which} {na}"), xb, xa, tol);
        }
    }
    let steps = |l: &Learner| l.units.iter().map(|u| u.adam.step).collect::<Vec<_>>();
    assert_eq!(steps(a), steps(b));
}

fn check_step(cfg: &TrainConfig) {
    let _g = common::lock();
    // One step: the same loss, Q and updated weights, moments, running statistics.
    let (t, n, out_t, out_n) = stepped_pair(cfg, 1);
    let ((lt, qt), (ln, qn)) = (out_t[0], out_n[0]);
    assert!(
        (lt - ln).abs() <= 1e-5 * lt.abs().max(1.0) && (qt - qn).abs() <= 1e-5 * qt.abs().max(1.0),
        "{out_t:?} vs {out_n:?}"
    );
    assert_same_learners(&t, &n, 1e-4);
    // A few more, with target copies: still together (fp32 rounding grows a little).
    let (t, n, out_t, out_n) = stepped_pair(cfg, 5);
    for ((lt, _), (ln, _)) in out_t.iter().zip(&out_n) {
        assert!((lt - ln).abs() <= 1e-3 * lt.abs().max(1.0), "{out_t:?} vs {out_n:?}");
    }
    assert_same_learners(&t, &n, 1e-3);
}

#[test]
fn native_step_equals_the_libtorch_step() {
    let mut cfg = common::tiny(UavKind::FixedWing);
    cfg.dqn.grad_clip_norm = 0.05; // clipping active
    check_step(&cfg);
    let mut cfg = common::tiny(UavKind::MultiCopter);
    cfg.network.batch_norm = false;
    check_step(&cfg);
}

#[test]
fn native_team_steps_equal_the_libtorch_steps() {
    // VDN's sum over 3 UAVs (one network, rows UAV-minor) and INDI's per-UAV learners.
    check_step(&common::tiny_team(UavKind::FixedWing, Method::Vdn, 3));
    check_step(&common::tiny_team(UavKind::MultiCopter, Method::Indi, 2));
}

#[test]
fn native_training_resumes_exactly() {
    let _g = common::lock();
    let mut cfg = common::tiny(UavKind::FixedWing);
    cfg.dqn.backend = Backend::Native;
    let dir = tempfile::tempdir().unwrap();
    common::assert_resume_exact(&cfg, dir.path());
    // Deterministic: the same run twice gives the same model.
    let again = tempfile::tempdir().unwrap();
    firefront_learn::train(
        &common::args(common::write_config(again.path(), &cfg), again.path().join("full")),
        &mut NoProgress,
    )
    .unwrap();
    let (_, a) = firefront_learn::policy::load_model(&dir.path().join("full/model"), Device::Cpu).unwrap();
    let (_, b) = firefront_learn::policy::load_model(&again.path().join("full/model"), Device::Cpu).unwrap();
    assert_eq!(common::probe_q(&a[0]), common::probe_q(&b[0]));
}

#[test]
fn native_backend_is_refused_where_it_cannot_train() {
    for m in [Method::Qmix, Method::Joint] {
        let mut cfg = common::tiny_team(UavKind::FixedWing, m, 2);
        cfg.dqn.backend = Backend::Native;
        let e = cfg.validate().unwrap_err().to_string();
        assert!(e.contains("dqn.backend") && e.contains(m.name()), "{e}");
    }
    let mut cfg = common::tiny(UavKind::FixedWing);
    cfg.dqn.backend = Backend::Native;
    let e = Learner::new(&cfg, Device::Cuda(0)).unwrap_err().to_string();
    assert!(e.contains("dqn.backend") && e.contains("CPU"), "{e}");
    // The key parses, and the default stays libtorch.
    let c = TrainConfig::from_toml_str("[dqn]\nbackend = \"native\"\n", std::path::Path::new("x.toml")).unwrap();
    assert_eq!(c.dqn.backend, Backend::Native);
    assert_eq!(TrainConfig::default().dqn.backend, Backend::Tch);
    assert!(TrainConfig::from_toml_str("[dqn]\nbackend = \"jax\"\n", std::path::Path::new("x.toml")).is_err());
}

#[test]
fn native_acting_equals_libtorch_acting() {
    let _g = common::lock();
    for cfg in [
        common::tiny(UavKind::FixedWing),
        common::tiny_team(UavKind::FixedWing, Method::Vdn, 3),
        common::tiny_team(UavKind::MultiCopter, Method::Indi, 2),
    ] {
        // A trained native learner, whose libtorch networks hold the same weights.
        let (_, mut n, _, _) = stepped_pair(&cfg, 3);
        // The trained team; and for MSTA a team of 3 copies too, as its validation runs.
        let teams = if n.cfg.method == Method::Msta { vec![1, 3] } else { vec![n.cfg.env.uav.agents] };
        for agents in teams {
            let mut env_cfg = n.cfg.env.clone();
            env_cfg.uav.agents = agents;
            let mut env = Env::new(env_cfg).unwrap();
            let mut obs = Observations::new(env.observation_shape(), env.agents());
            let (mut a, mut b) = (vec![0; env.agents()], vec![0; env.agents()]);
            env.reset(11);
            let mut differ = 0;
            for _ in 0..30 {
                env.observe(&mut obs).unwrap();
                n.greedy(&env, &obs, &mut a);
                firefront_learn::controller::greedy_team(n.cfg.method, &n.nets(), &n.input, &env, &obs, &mut b);
                differ += usize::from(a != b);
                env.step(&a).unwrap();
            }
            assert_eq!(
                differ,
                0,
                "{} with {agents} UAVs: native and libtorch greedy actions differ",
                n.cfg.method.name()
            );
        }
    }
}

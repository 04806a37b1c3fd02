//! The native CPU network against libtorch: on random weights and inputs, the Q-values (training
//! and evaluation mode), the running statistics after a training-mode pass and every
//! parameter's gradient equal those of `QNetwork` and autograd to fp32 tolerance, for the CPU
//! preset and other members of the family; unsupported networks are an error. Then the whole
//! gradient step of every method (QMIX's mixer and JOINT's head included) on both backends, a
//! step against the scalar reference of `backend::td`, checkpoints across backends, and acting.

mod common;

use firefront_learn::backend::torch::{load_network, network_buffers};
use firefront_learn::config::{NetworkConfig, Teammates};
use firefront_learn::net::arch::Arch;
use firefront_learn::net::native::{Cache, Mode, Weights};
use firefront_learn::net::torch::{NetShape, QNetwork};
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
    check_with_teammates(cfg, shape, rows, seed, 0);
}

/// Vector rows of `shape` with `m` teammate blocks each: random features, and every third
/// block (by row and slot) absent, with features that the embedding must ignore.
fn team_vectors(shape: NetShape, rows: usize, m: usize) -> Tensor {
    let (vl, tb) = (shape.vector_len, shape.team_block);
    let v = Tensor::randn([rows as i64, (vl + m * tb) as i64], (Kind::Float, Device::Cpu)) * 1.5 + 0.3;
    let mut data = to_vec(&v);
    for r in 0..rows {
        for j in 0..m {
            data[r * (vl + m * tb) + vl + j * tb + tb - 1] = if (r + j) % 3 == 0 { 0.0 } else { 1.0 };
        }
    }
    Tensor::from_slice(&data).view([rows as i64, (vl + m * tb) as i64])
}

/// [`check`] with `m` teammate blocks per row (a network with a teammate embedding).
fn check_with_teammates(cfg: &NetworkConfig, shape: NetShape, rows: usize, seed: i64, m: usize) {
    let _g = common::lock();
    let net = random_net(cfg, shape, seed);
    let arch = Arch::new(cfg, shape).unwrap();
    let mut w = Weights::from_buffers(&arch, &network_buffers(&net)).unwrap();
    let (c, s, r) = (shape.channels as i64, shape.size as i64, rows as i64);
    let img = Tensor::rand([r, c, s, s], (Kind::Float, Device::Cpu)) * 2.0 - 0.5;
    let vec = team_vectors(shape, rows, m);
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
    let stats_before = w.stats.clone();
    let q = arch.forward(&w.params, Mode::Batch(&mut w.stats), &img_v, &vec_v, rows, &mut cache).unwrap().to_vec();
    assert_close("train Q", &q, &to_vec(&q_train), 1e-4);
    let mut grads = vec![0.0; arch.n_params];
    arch.backward(&w.params, &mut cache, &to_vec(&dq), &mut grads).unwrap();
    // The batch statistics computed beforehand (`batch_moments`, then `Mode::Given`, as the
    // learner runs its passes side by side): the same Q-values, running statistics and
    // gradients, bit for bit.
    let (mut stats, mut moments, mut given) = (stats_before, Vec::new(), Cache::default());
    arch.batch_moments(&mut stats, &img_v, &vec_v, rows, &mut moments).unwrap();
    let qg = arch.forward(&w.params, Mode::Given(&moments), &img_v, &vec_v, rows, &mut given).unwrap().to_vec();
    let mut grads_g = vec![0.0; arch.n_params];
    arch.backward(&w.params, &mut given, &to_vec(&dq), &mut grads_g).unwrap();
    assert!(qg == q && stats == w.stats && grads_g == grads, "Mode::Given against Mode::Batch");
    let after = Weights::from_buffers(&arch, &network_buffers(&net)).unwrap();
    assert_close("running statistics", &w.stats, &after.stats, 1e-5);
    for (var, (name, t)) in arch.vars.iter().filter(|v| v.trainable).zip(net.named_parameters()) {
        assert_eq!(var.name, name);
        let g = &grads[var.offset..var.offset + var.len()];
        // Unused (a teammate embedding without teammates): libtorch leaves no gradient.
        let want = if t.grad().defined() { to_vec(&t.grad()) } else { vec![0.0; g.len()] };
        assert_close(&format!("gradient of {name}"), g, &want, 1e-4);
    }

    // A cache that keeps its repacked weights: the same Q-values; after the weights change (the
    // gradient step's), the new network's, not the old one's.
    let mut keep = Cache::reusing_weights();
    let before = tch::no_grad(|| net.forward(&img, &vec, false));
    let mut w0 = Weights::from_buffers(&arch, &network_buffers(&net)).unwrap();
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
    load_network(&other, &w.to_buffers(&arch)).unwrap();
    let a = tch::no_grad(|| other.forward(&img, &vec, false));
    let q = arch.forward(&w.params, Mode::Running(&w.stats), &img_v, &vec_v, rows, &mut cache).unwrap();
    assert_close("stored network", q, &to_vec(&a), 1e-4);
}

fn cpu_shape() -> NetShape {
    NetShape { channels: 4, size: 16, vector_len: 8, n_actions: 2, team_block: 0 }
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
    check(&cfg, NetShape { channels: 3, size: 10, vector_len: 5, n_actions: 3, team_block: 0 }, 7, 4);
    // No pooling, 1 × 1 kernels, no head layer; and the tiny test network.
    let cfg =
        NetworkConfig { kernel: 1, pool: 1, conv_channels: vec![3], head_layers: vec![], ..presets::cpu_network() };
    check(&cfg, NetShape { channels: 2, size: 5, vector_len: 3, n_actions: 4, team_block: 0 }, 5, 5);
    check(
        &presets::tiny_network(),
        NetShape { channels: 2, size: 8, vector_len: 5, n_actions: 2, team_block: 0 },
        16,
        6,
    );
    // Two blocks on the direct kernels (the second with its input gradient), one on im2col.
    let cfg = NetworkConfig { conv_channels: vec![8, 16, 32], ..presets::cpu_network() };
    check(&cfg, NetShape { channels: 2, size: 12, vector_len: 3, n_actions: 3, team_block: 0 }, 9, 7);
}

fn deep_sets() -> NetworkConfig {
    NetworkConfig { teammates: Teammates::DeepSets, team_layers: vec![6, 5], ..presets::cpu_network() }
}

/// [`deep_sets`] with the attention pool (its query layer random in [`random_net`]).
fn attention() -> NetworkConfig {
    NetworkConfig { teammates: Teammates::Attention, ..deep_sets() }
}

#[test]
fn teammate_embedding_matches_libtorch() {
    let shape = NetShape { team_block: 7, ..cpu_shape() };
    for sets in [deep_sets(), attention()] {
        check_with_teammates(&sets, shape, 12, 10, 3);
        check_with_teammates(&sets, NetShape { n_actions: 4, team_block: 8, ..cpu_shape() }, 9, 11, 8);
        // No teammate (a team of one): the pooled features are zeros, the embedding's gradient too.
        check_with_teammates(&sets, shape, 4, 12, 0);
        let cfg = NetworkConfig { team_layers: vec![4], batch_norm: false, ..sets };
        check_with_teammates(&cfg, shape, 5, 13, 2);
    }
}

#[test]
fn a_fresh_attention_pool_is_the_mean() {
    // The query layer starts at zero: every teammate present weighs the same, so the network
    // is the deep-sets one with the same other weights.
    let _g = common::lock();
    let shape = NetShape { team_block: 7, ..cpu_shape() };
    let sets = random_net(&deep_sets(), shape, 15);
    tch::manual_seed(16);
    let att = QNetwork::new(&attention(), shape, Device::Cpu);
    let q_layer: Vec<_> = network_buffers(&att).into_iter().filter(|b| b.name.starts_with("team_query")).collect();
    assert_eq!(q_layer.len(), 2, "weight and bias");
    assert!(q_layer.iter().all(|b| b.data.iter().all(|&x| x == 0.0)), "a fresh query layer is zero");
    let mut with_query = network_buffers(&sets);
    with_query.extend(q_layer);
    load_network(&att, &with_query).unwrap();
    let (rows, m) = (6, 4);
    let img = Tensor::rand([rows as i64, 4, 16, 16], (Kind::Float, Device::Cpu));
    let vec = team_vectors(shape, rows, m);
    let want = to_vec(&tch::no_grad(|| sets.forward(&img, &vec, false)));
    assert_close("libtorch", &to_vec(&tch::no_grad(|| att.forward(&img, &vec, false))), &want, 1e-6);
    let arch = Arch::new(&attention(), shape).unwrap();
    let w = Weights::from_buffers(&arch, &network_buffers(&att)).unwrap();
    let mut cache = Cache::default();
    let q = arch.forward(&w.params, Mode::Running(&w.stats), &to_vec(&img), &to_vec(&vec), rows, &mut cache).unwrap();
    assert_close("native", q, &want, 1e-5);
}

#[test]
fn teammate_embedding_ignores_order_and_serves_every_team_size() {
    for sets in [deep_sets(), attention()] {
        ignores_order_and_serves_every_team_size(&sets);
    }
}

fn ignores_order_and_serves_every_team_size(cfg: &NetworkConfig) {
    let _g = common::lock();
    let shape = NetShape { team_block: 7, ..cpu_shape() };
    let net = random_net(cfg, shape, 14);
    let arch = Arch::new(cfg, shape).unwrap();
    let w = Weights::from_buffers(&arch, &network_buffers(&net)).unwrap();
    let (vl, tb) = (shape.vector_len, shape.team_block);
    for m in [0, 1, 2, 8, 15] {
        let rows = 3;
        let img = to_vec(&Tensor::rand([rows as i64, 4, 16, 16], (Kind::Float, Device::Cpu)));
        let vec = to_vec(&team_vectors(shape, rows, m));
        let mut cache = Cache::default();
        let q = arch.forward(&w.params, Mode::Running(&w.stats), &img, &vec, rows, &mut cache).unwrap().to_vec();
        assert_eq!(q.len(), rows * 2, "{m} teammates");
        // The blocks reversed in each row; and an absent slot appended (one more slot, empty).
        let mut rev = vec.clone();
        let mut padded = Vec::new();
        for (r, row) in vec.chunks_exact(vl + m * tb).enumerate() {
            let blocks: Vec<&[f32]> = row[vl..].chunks_exact(tb).collect();
            let out = &mut rev[r * (vl + m * tb) + vl..(r + 1) * (vl + m * tb)];
            for (o, b) in out.chunks_exact_mut(tb).zip(blocks.iter().rev()) {
                o.copy_from_slice(b);
            }
            padded.extend_from_slice(row);
            padded.extend_from_slice(&[9.0, -9.0, 9.0, 9.0, 9.0, 9.0, 0.0]);
        }
        for (what, v, width) in [("reversed", &rev, m), ("padded", &padded, m + 1)] {
            let got = arch.forward(&w.params, Mode::Running(&w.stats), &img, v, rows, &mut cache).unwrap();
            assert_close(&format!("{m} teammates {what}"), got, &q, 1e-5);
            let t = Tensor::from_slice(v).view([rows as i64, (vl + width * tb) as i64]);
            let i = Tensor::from_slice(&img).view([rows as i64, 4, 16, 16]);
            let lt = to_vec(&tch::no_grad(|| net.forward(&i, &t, false)));
            assert_close(&format!("libtorch, {m} teammates {what}"), &lt, &q, 1e-4);
        }
    }
}

#[test]
fn unsupported_networks_are_errors() {
    let even = NetworkConfig { kernel: 4, ..presets::cpu_network() };
    let e = Arch::new(&even, cpu_shape()).unwrap_err();
    assert!(e.to_string().contains("network.kernel") && e.to_string().contains("odd"), "{e}");
    let shrunk = NetworkConfig { conv_channels: vec![8; 5], ..presets::cpu_network() };
    assert!(Arch::new(&shrunk, cpu_shape()).is_err());
    // Weights of another network of the family do not load.
    let _g = common::lock();
    let arch = Arch::new(&presets::cpu_network(), cpu_shape()).unwrap();
    let other = QNetwork::new(&presets::tiny_network(), NetShape { size: 8, ..cpu_shape() }, Device::Cpu);
    assert!(Weights::from_buffers(&arch, &network_buffers(&other)).is_err());
    let no_bn = QNetwork::new(&NetworkConfig { batch_norm: false, ..presets::cpu_network() }, cpu_shape(), Device::Cpu);
    assert!(Weights::from_buffers(&arch, &network_buffers(&no_bn)).is_err());
    // Inputs of the wrong length.
    let w = Weights::zeros(&arch);
    let mut cache = Cache::default();
    assert!(arch.forward(&w.params, Mode::Running(&w.stats), &[0.0; 10], &[0.0; 8], 1, &mut cache).is_err());
    let dq = vec![0.0; 3];
    assert!(arch.backward(&w.params, &mut cache, &dq, &mut dq.clone()).is_err());
}

// ---- The native gradient step (dqn.backend = "native") against libtorch's. ----

use firefront_learn::config::{ActConfig, Backend, TrainConfig};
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
    let (sa, sb) = (a.states(), b.states());
    assert_eq!(sa.len(), sb.len());
    for (ua, ub) in sa.iter().zip(&sb) {
        for (which, va, vb) in
            [("online", &ua.online, &ub.online), ("target", &ua.target, &ub.target), ("adam", &ua.moments, &ub.moments)]
        {
            assert_eq!(va.len(), vb.len(), "{which}");
            for (xa, xb) in va.iter().zip(vb) {
                assert_eq!((&xa.name, &xa.shape), (&xb.name, &xb.shape));
                assert_close(&format!("{which} {}", xa.name), &xb.data, &xa.data, tol);
            }
        }
        assert_eq!(ua.adam_step, ub.adam_step);
    }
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
    // The teammate embedding (SPEC §9) under VDN, QMIX and INDI.
    for (kind, m, n) in [(UavKind::FixedWing, Method::Vdn, 3), (UavKind::MultiCopter, Method::Qmix, 3)] {
        check_step(&deep_sets_team(kind, m, n));
    }
    check_step(&deep_sets_team(UavKind::MultiCopter, Method::Indi, 2));
    // Every transition a demonstration of the heuristic, with DQfD's margin loss.
    let mut cfg = deep_sets_team(UavKind::MultiCopter, Method::Vdn, 3);
    cfg.demo.share = 1.0;
    check_step(&cfg);
    // QMIX with per-agent mixing weights (any team size), from random and from the sum.
    let mut cfg = deep_sets_team(UavKind::FixedWing, Method::Qmix, 3);
    cfg.mixer.per_agent = true;
    check_step(&cfg);
    cfg.mixer.start_as_sum = true;
    check_step(&cfg);
    // The attention pool (from its zero query layer, which the first step moves) under VDN and
    // the per-agent QMIX.
    for (kind, m) in [(UavKind::MultiCopter, Method::Vdn), (UavKind::FixedWing, Method::Qmix)] {
        let mut cfg = deep_sets_team(kind, m, 3);
        cfg.network.teammates = Teammates::Attention;
        cfg.mixer.per_agent = m == Method::Qmix;
        check_step(&cfg);
    }
}

#[test]
fn team_steps_with_uavs_coming_and_going_equal_the_libtorch_steps() {
    // SPEC §10's launches and losses: absent UAVs' values left out of VDN's sum and QMIX's mix,
    // at the state and at the next state, on both backends alike.
    for m in [Method::Vdn, Method::Qmix] {
        let mut cfg = deep_sets_team(UavKind::MultiCopter, m, 3);
        cfg.mixer.per_agent = m == Method::Qmix;
        cfg.env.start.mode = firefront_sim::roster::StartMode::Base;
        cfg.env.start.launch_interval = 15;
        cfg.env.uav.loss_rate = 0.02;
        cfg.validate().unwrap();
        // The batches hold absent UAVs: the masks are exercised (under the lock that
        // check_step takes too: libtorch's generator is process-global).
        {
            let _g = common::lock();
            let (t, _, _, _) = stepped_pair(&cfg, 1);
            let b = t.units[0].last_batch();
            assert!(b.present.contains(&0.0) && b.present.contains(&1.0), "{:?}", b.present);
        }
        check_step(&cfg);
    }
}

#[test]
fn per_agent_mixer_matches_libtorch_at_every_team_size() {
    use firefront_learn::config::MixerConfig;
    use firefront_learn::net::native::mixer::MixerCache;
    use firefront_learn::net::torch::mixer::TeamMixer;
    let _g = common::lock();
    tch::manual_seed(21);
    let cfg = MixerConfig { embed: 5, hyper_hidden: 7, per_agent: true, ..MixerConfig::default() };
    let maps = 8;
    let net = TeamMixer::new(firefront_learn::method::Mixer::Qmix, &cfg, 3, maps + 15, Device::Cpu);
    let arch = firefront_learn::net::native::MixerArch::new(&cfg, 3, maps + 15);
    let vars: Vec<(String, Tensor)> = net.named_variables();
    let mut params = vec![0.0f32; arch.n_params];
    for v in &arch.vars {
        let (_, t) = vars.iter().find(|(n, _)| *n == v.name).expect("same names");
        params[v.offset..v.offset + v.len()].copy_from_slice(&to_vec(t));
    }
    for n in [1usize, 3, 9] {
        let t = 6;
        let q = (Tensor::randn([t as i64, n as i64], (Kind::Float, Device::Cpu)) * 2.0).set_requires_grad(true);
        let s = Tensor::randn([t as i64, (maps + 5 * n) as i64], (Kind::Float, Device::Cpu));
        let y = net.mix(&q, Some(&s));
        let dy = Tensor::randn([t as i64], (Kind::Float, Device::Cpu));
        (&y * &dy).sum(Kind::Float).backward();
        let mut c = MixerCache::default();
        let (qv, sv) = (to_vec(&q), to_vec(&s));
        let got = arch.forward(&params, &qv, &sv, t, &mut c).to_vec();
        assert_close(&format!("mixed values, {n} UAVs"), &got, &to_vec(&y), 1e-4);
        let (mut grads, mut dq) = (vec![0.0f32; arch.n_params], vec![0.0f32; t * n]);
        arch.backward(&params, &mut c, &sv, &to_vec(&dy), &mut grads, &mut dq);
        assert_close(&format!("dq, {n} UAVs"), &dq, &to_vec(&q.grad()), 1e-4);
        for v in &arch.vars {
            let (_, p) = vars.iter().find(|(m, _)| *m == v.name).unwrap();
            assert_close(
                &format!("{} {n} UAVs", v.name),
                &grads[v.offset..v.offset + v.len()],
                &to_vec(&p.grad()),
                1e-4,
            );
        }
        net.named_variables().iter().for_each(|(_, p)| {
            let _ = p.grad().zero_();
        });
    }
}

/// A tiny team run whose network embeds the teammates (DeepSets).
fn deep_sets_team(kind: UavKind, method: Method, agents: usize) -> TrainConfig {
    let mut cfg = common::tiny_team(kind, method, agents);
    cfg.network.teammates = Teammates::DeepSets;
    cfg.network.team_layers = vec![5];
    cfg
}

#[test]
fn native_qmix_and_joint_steps_equal_the_libtorch_steps() {
    // QMIX: the mixer's forward and backward (hypernetworks, |·|, ELU) and its target copy,
    // from a random mixer and from one that starts as the sum; clipping active.
    let mut cfg = common::tiny_team(UavKind::FixedWing, Method::Qmix, 3);
    cfg.dqn.grad_clip_norm = 0.5;
    check_step(&cfg);
    cfg.mixer.start_as_sum = true;
    check_step(&cfg);
    check_step(&common::tiny_team(UavKind::MultiCopter, Method::Qmix, 2));
    // JOINT: one row per transition of the stacked team, |A|^N outputs.
    check_step(&common::tiny_team(UavKind::FixedWing, Method::Joint, 3));
    check_step(&common::tiny_team(UavKind::MultiCopter, Method::Joint, 2));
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
    let (_, a) = common::torch_policy::load_model(&dir.path().join("full/model"), Device::Cpu).unwrap();
    let (_, b) = common::torch_policy::load_model(&again.path().join("full/model"), Device::Cpu).unwrap();
    assert_eq!(common::probe_q(&a[0]), common::probe_q(&b[0]));
}

#[test]
fn backends_are_chosen_once_and_refused_where_they_cannot_run() {
    let mut cfg = common::tiny(UavKind::FixedWing);
    cfg.dqn.backend = Backend::Native;
    let e = Learner::new(&cfg, Device::Cuda(0)).unwrap_err().to_string();
    assert!(e.contains("dqn.backend") && e.contains("CPU"), "{e}");
    cfg.train.freeze_batch_norm = true;
    let e = cfg.validate().unwrap_err().to_string();
    assert!(e.contains("dqn.backend") && e.contains("freeze_batch_norm"), "{e}");
    // "auto", the default: native on the CPU (libtorch where native cannot train), libtorch on CUDA.
    assert_eq!(TrainConfig::default().dqn.backend, Backend::Auto);
    cfg.dqn.backend = Backend::Auto;
    assert_eq!(cfg.backend_on(Device::Cpu).unwrap(), Backend::Tch);
    cfg.train.freeze_batch_norm = false;
    assert_eq!(cfg.backend_on(Device::Cpu).unwrap(), Backend::Native);
    assert_eq!(cfg.backend_on(Device::Cuda(0)).unwrap(), Backend::Tch);
    let c = TrainConfig::from_toml_str("[dqn]\nbackend = \"native\"\n", std::path::Path::new("x.toml")).unwrap();
    assert_eq!(c.dqn.backend, Backend::Native);
    assert!(TrainConfig::from_toml_str("[dqn]\nbackend = \"jax\"\n", std::path::Path::new("x.toml")).is_err());
}

#[test]
fn every_network_has_the_parameters_its_description_counts() {
    let _g = common::lock();
    for kind in [UavKind::FixedWing, UavKind::MultiCopter] {
        let mut cfgs = vec![presets::cpu(kind), common::tiny(kind)];
        for m in [Method::Indi, Method::Joint, Method::Vdn, Method::Qmix] {
            cfgs.push(common::tiny_team(kind, m, 2));
        }
        cfgs.push(deep_sets_team(kind, Method::Vdn, 3));
        for mut cfg in cfgs {
            cfg.dqn.backend = Backend::Tch;
            cfg.replay.capacity = cfg.dqn.batch_size;
            let l = Learner::new(&cfg, Device::Cpu).unwrap();
            assert_eq!(cfg.parameter_count().unwrap(), l.parameter_count() as u128, "{} {kind}", cfg.method.name());
            cfg.dqn.backend = Backend::Native;
            assert_eq!(Learner::new(&cfg, Device::Cpu).unwrap().parameter_count(), l.parameter_count());
        }
    }
}

/// A learner whose state is `from`'s (any backend): checkpoints cross backends.
#[test]
fn checkpoints_written_by_one_backend_resume_on_the_other() {
    let _g = common::lock();
    for (cfg, steps) in [
        (common::tiny(UavKind::FixedWing), 3),
        (common::tiny_team(UavKind::FixedWing, Method::Qmix, 2), 3),
        (common::tiny_team(UavKind::MultiCopter, Method::Indi, 2), 2),
    ] {
        let (t, n, _, _) = stepped_pair(&cfg, steps);
        for (from, to) in [(&t, Backend::Native), (&n, Backend::Tch)] {
            let dir = tempfile::tempdir().unwrap();
            firefront_learn::train::checkpoint::save(dir.path(), from, 2, None, 0.0).unwrap();
            let mut c = from.cfg.clone();
            c.dqn.backend = to;
            let mut other = Learner::new(&c, Device::Cpu).unwrap();
            firefront_learn::train::checkpoint::load(dir.path(), &mut other).unwrap();
            assert_eq!(other.states(), from.states(), "{} into {to:?}", cfg.method.name());
            assert_eq!((other.frames, other.grad_steps), (from.frames, from.grad_steps));
        }
    }
}

/// One gradient step against the scalar reference of `backend::td` on a hand-made batch: no
/// batch norm (so the training pass is the evaluation pass the reference reads), VDN's sum of
/// 2 UAVs, target = online at the start; without demonstrations, with two of the four
/// transitions demonstrations under DQfD's margin loss, and with UAVs absent at some states and
/// next states (SPEC §10: their values left out of the sums, their rows without margin loss).
#[test]
fn each_backends_step_equals_the_scalar_reference() {
    use firefront_learn::backend::{StepBatch, StepConfig, td};
    let _g = common::lock();
    let mut cfg = common::tiny_team(UavKind::FixedWing, Method::Vdn, 2);
    cfg.network.batch_norm = false;
    cfg.dqn.huber_delta = 0.3;
    cfg.demo.margin = 0.5;
    cfg.demo.weight = 0.7;
    let shape = cfg.arch().unwrap().shape;
    let (t, n) = (4usize, 2usize);
    let rows = t * n;
    let il = shape.channels * shape.size * shape.size;
    let wave = |len: usize, k: f32| -> Vec<f32> { (0..len).map(|i| ((i as f32) * k).sin()).collect() };
    let (images, next_images) = (wave(rows * il, 0.37), wave(rows * il, 0.11));
    let (vectors, next_vectors) = (wave(rows * shape.vector_len, 0.7), wave(rows * shape.vector_len, 1.3));
    let actions: Vec<i64> = (0..rows as i64).map(|r| r % 2).collect();
    let (rewards, terminal, discounts) =
        (vec![1.0, -2.0, 0.5, 3.0], vec![0.0, 1.0, 0.0, 0.0], vec![0.9, 0.9, 0.81, 0.9]);
    let step = StepConfig::of(&cfg);
    let (present, next_present) =
        (vec![1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0, 1.0], vec![1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0]);
    for (demo, present, next_present) in [
        (vec![], vec![], vec![]),
        (vec![1.0, 0.0, 1.0, 0.0], vec![], vec![]),
        (vec![1.0, 1.0, 0.0, 1.0], present, next_present),
    ] {
        let here = |p: &[f32], r: usize| if p.is_empty() { 1.0 } else { p[r] };
        let batch = StepBatch {
            per_transition: n,
            images: &images,
            vectors: &vectors,
            next_images: &next_images,
            next_vectors: &next_vectors,
            actions: &actions,
            rewards: &rewards,
            terminal: &terminal,
            discounts: &discounts,
            states: &[],
            next_states: &[],
            demo: &demo,
            present: &present,
            next_present: &next_present,
            teacher: &[],
            taught: &[],
        };
        let mut after = Vec::new();
        for backend in [Backend::Tch, Backend::Native] {
            cfg.dqn.backend = backend;
            let mut l = Learner::new(&cfg, Device::Cpu).unwrap();
            let q = &mut l.units[0].q;
            let na = shape.n_actions;
            let (qs, qn) = (q.q_values(&images, &vectors, rows), q.q_values(&next_images, &next_vectors, rows));
            let (mut loss, mut q_mean, mut margin) = (0.0f64, 0.0f64, 0.0f64);
            for k in 0..t {
                let rws = k * n..(k + 1) * n;
                let q_sa: f32 = rws.clone().map(|r| qs[r * na + actions[r] as usize] * here(&present, r)).sum();
                let next: f32 = rws
                    .clone()
                    .map(|r| qn[r * na + td::first_argmax(&qn[r * na..(r + 1) * na])] * here(&next_present, r))
                    .sum();
                let y = td::target(rewards[k], terminal[k], discounts[k], next);
                loss += td::huber(q_sa - y, step.huber_delta as f32) as f64 / t as f64;
                q_mean += q_sa as f64 / t as f64;
                if demo.get(k) == Some(&1.0) {
                    for r in rws.filter(|&r| here(&present, r) > 0.0) {
                        let (m, _) =
                            td::margin_loss(&qs[r * na..(r + 1) * na], actions[r] as usize, step.demo_margin as f32);
                        margin += m as f64;
                    }
                }
            }
            loss += step.demo_weight * margin / rows as f64;
            let got = q.step(&batch, &step);
            assert!(
                (got.loss - loss).abs() <= 1e-5 * loss.max(1.0),
                "{backend:?}: loss {} vs reference {loss}",
                got.loss
            );
            assert!(
                (got.q_mean - q_mean).abs() <= 1e-5 * q_mean.abs().max(1.0),
                "{backend:?}: Q {} vs {q_mean}",
                got.q_mean
            );
            assert!(loss > 0.01, "a batch with something to learn");
            assert_eq!(demo.is_empty(), margin == 0.0, "the demonstrations have a margin to gain");
            after.push(q.export());
        }
        // The same update on both backends (the margin's gradient included).
        for (a, b) in after[0].online.iter().zip(&after[1].online) {
            assert_close(&format!("demo {demo:?}, present {present:?}: {}", a.name), &b.data, &a.data, 1e-4);
        }
    }
}

#[test]
fn native_acting_equals_libtorch_acting() {
    let _g = common::lock();
    for cfg in [
        common::tiny(UavKind::FixedWing),
        common::tiny_team(UavKind::FixedWing, Method::Vdn, 3),
        common::tiny_team(UavKind::MultiCopter, Method::Indi, 2),
        common::tiny_team(UavKind::FixedWing, Method::Qmix, 2),
        common::tiny_team(UavKind::MultiCopter, Method::Joint, 2),
        deep_sets_team(UavKind::MultiCopter, Method::Vdn, 3),
        // Spreading: the greedy actions from both backends' Q-values through one rule.
        TrainConfig {
            act: ActConfig { spread: Some(2), belief: None },
            ..deep_sets_team(UavKind::MultiCopter, Method::Vdn, 3)
        },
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
                let nets = n.networks();
                firefront_learn::method::controller::greedy_team(
                    n.cfg.method,
                    n.cfg.act.spread,
                    &n.input,
                    &env,
                    &obs,
                    &mut b,
                    |k, i, v, r| nets[k].q_values(i, v, r),
                );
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

/// The files of a run directory that a run's results are, by relative path: every file but the
/// lock and the TensorBoard events (which hold wall-clock times), with `train.csv`'s wall-clock
/// and throughput columns (`wall_s`, `env_steps_per_s`, `grad_steps_per_s`) emptied, the
/// checkpoints' `wall_seconds` zeroed and the configs' `train.threads` line dropped.
fn run_files(out: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut files = Vec::new();
    let mut dirs = vec![out.to_path_buf()];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let name = p.strip_prefix(out).unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                dirs.push(p);
            } else if name == "train.csv" {
                let text = std::fs::read_to_string(&p).unwrap();
                let rows: Vec<String> = text
                    .lines()
                    .map(|l| {
                        let mut f: Vec<&str> = l.split(',').collect();
                        for name in ["wall_s", "env_steps_per_s", "grad_steps_per_s"] {
                            f[common::col(name)] = "";
                        }
                        f.join(",")
                    })
                    .collect();
                files.push((name, rows.join("\n").into_bytes()));
            } else if name.ends_with("state.json") {
                let mut state: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
                state["wall_seconds"] = 0.into();
                state["config"] = without_threads(state["config"].as_str().unwrap()).into();
                files.push((name, state.to_string().into_bytes()));
            } else if name.ends_with("config.toml") {
                files.push((name, without_threads(&std::fs::read_to_string(&p).unwrap()).into_bytes()));
            } else if !name.starts_with("events.out.tfevents") && name != ".lock" {
                files.push((name, std::fs::read(&p).unwrap()));
            }
        }
    }
    files.sort();
    files
}

/// A config's text without its `threads = …` line.
fn without_threads(toml: &str) -> String {
    toml.lines().filter(|l| !l.starts_with("threads = ")).collect::<Vec<_>>().join("\n")
}

/// Trains `cfg` at 1, 2 and 3 threads (`--threads`) and checks that every file of the runs
/// (models, checkpoints with their replay memories, the log without its timings) is the same.
fn assert_same_bits_at_one_two_and_three_threads(cfg: &TrainConfig) {
    let dir = tempfile::tempdir().unwrap();
    let config = common::write_config(dir.path(), cfg);
    let run = |threads: usize| {
        let out = dir.path().join(format!("threads{threads}"));
        let mut a = common::args(config.clone(), out.clone());
        a.threads = Some(threads);
        firefront_learn::train(&a, &mut NoProgress).unwrap();
        run_files(&out)
    };
    let one = run(1);
    let names: Vec<&str> = one.iter().map(|(n, _)| n.as_str()).collect();
    for want in ["train.csv", "model/model.safetensors", "checkpoint/online.safetensors", "checkpoint/replay.bin"] {
        assert!(names.contains(&want), "{want} in {names:?}");
    }
    for threads in [2, 3] {
        let other = run(threads);
        assert_eq!(other.len(), one.len(), "{threads} threads: the same files");
        for ((n1, b1), (n2, b2)) in one.iter().zip(&other) {
            assert_eq!(n1, n2);
            assert!(b1 == b2, "{n1} differs between 1 and {threads} threads");
        }
    }
}

#[test]
fn native_training_gives_the_same_bits_at_one_two_and_three_threads() {
    let _g = common::lock();
    // A team of three with a batch of 16 transitions (48 rows, several chunks of images per
    // pass), two direct-kernel blocks and an im2col block, so that every threaded part runs;
    // the replay sampled in tasks, through its render cache; five validation episodes, in
    // three tasks on copies of the networks at two and three threads.
    let mut cfg = common::tiny_team(UavKind::MultiCopter, Method::Vdn, 3);
    cfg.train.eval_episodes = 5;
    cfg.network.conv_channels = vec![8, 16, 16];
    cfg.network.batch_norm = true;
    cfg.dqn.backend = Backend::Native;
    cfg.validate().unwrap();
    assert_same_bits_at_one_two_and_three_threads(&cfg);
}

#[test]
fn native_qmix_under_restriction_and_losses_gives_the_same_bits_at_one_two_and_three_threads() {
    let _g = common::lock();
    // The replay paths that sampling in tasks adds scratch for: QMIX's global states, each
    // UAV's own map under restricted communication, UAVs lost (presence flags); with the
    // render cache and without.
    let mut cfg = common::tiny_team(UavKind::FixedWing, Method::Qmix, 3);
    cfg.env.comm = firefront_sim::CommConfig { range: 25.0, loss: 0.1, relay: true };
    cfg.env.uav.loss_rate = 0.01;
    cfg.dqn.backend = Backend::Native;
    cfg.dqn.n_step = 3;
    for cache_mib in [0, 64] {
        cfg.replay.cache_mib = cache_mib;
        cfg.validate().unwrap();
        assert_same_bits_at_one_two_and_three_threads(&cfg);
    }
}

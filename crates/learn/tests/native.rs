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

/// `max |a − b| ≤ tol · max(max |b|, 1)`.
fn assert_close(what: &str, a: &[f32], b: &[f32], tol: f32) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let scale = b.iter().fold(1.0f32, |m, x| m.max(x.abs()));
    let err = a.iter().zip(b).fold(0.0f32, |m, (x, y)| m.max((x - y).abs()));
    assert!(err <= tol * scale, "{what}: max error {err} against scale {scale}\nnative {:?}\ntorch  {:?}", &a[..a.len().min(8)], &b[..b.len().min(8)]);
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
    let cfg = NetworkConfig { kernel: 5, pool: 3, conv_channels: vec![6, 5], vector_layers: vec![], head_layers: vec![12, 7], ..presets::cpu_network() };
    check(&cfg, NetShape { channels: 3, size: 10, vector_len: 5, n_actions: 3 }, 7, 4);
    // No pooling, 1 × 1 kernels, no head layer; and the tiny test network.
    let cfg = NetworkConfig { kernel: 1, pool: 1, conv_channels: vec![3], head_layers: vec![], ..presets::cpu_network() };
    check(&cfg, NetShape { channels: 2, size: 5, vector_len: 3, n_actions: 4 }, 5, 5);
    check(&presets::tiny_network(), NetShape { channels: 2, size: 8, vector_len: 5, n_actions: 2 }, 16, 6);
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

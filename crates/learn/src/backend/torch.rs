//! The libtorch backend of [`QLearner`]: a [`QNetwork`] and its target copy, the run's
//! [`TeamMixer`] and its target copy, and [`Adam`] over the network's and the mixer's
//! parameters, as tch tensors on the CPU or a CUDA device. The gradient step is the
//! double-DQN update of [`crate::dqn`] in tensor form: autograd computes the gradient of the
//! mean Huber loss (and of DQfD's margin loss on demonstrations), clipped by [`td::clip_scale`].

use tch::{Device, Kind, Reduction, Tensor};

use super::{Buffer, QLearner, StepBatch, StepConfig, StepStats, UnitState, td};
use crate::backend::adam::Adam;
use crate::config::TrainConfig;
use crate::method::state::StateShape;
use crate::net::features::VectorInput;
use crate::net::torch::mixer::TeamMixer;
use crate::net::torch::{NetShape, QNetwork};

/// Double-DQN targets `y = r + γ^k (1 − terminal) · mix(Q_target(s'_i, argmax_a Q_online(s'_i, a)))`
/// for `B` transitions of `n` Q-values each (UAVs, or 1 for one UAV or a joint action): the Q
/// tables are `[B · n, A]` (UAV-minor), rewards, discounts `γ^k` and terminal flags `[B]`, the
/// result `[B]`. Each UAV's next action is its own argmax under the online network (double
/// Q-learning); `mixer` (the target copy) combines the UAVs' values, with the next global state
/// for QMIX. [`td::target`] per transition, in tensor form.
#[allow(clippy::too_many_arguments)]
pub fn double_dqn_targets(
    mixer: &TeamMixer,
    q_next_online: &Tensor,
    q_next_target: &Tensor,
    next_state: Option<&Tensor>,
    next_present: Option<&Tensor>,
    rewards: &Tensor,
    terminal: &Tensor,
    discounts: &Tensor,
    n: i64,
) -> Tensor {
    let a_star = q_next_online.argmax(1, true);
    let chosen = q_next_target.gather(1, &a_star, false).view([-1, n]);
    let chosen = match next_present {
        Some(p) => chosen * p,
        None => chosen,
    };
    let q_next = mixer.mix(&chosen, next_state);
    rewards + (1.0 - terminal) * q_next * discounts
}

/// One learner unit on libtorch.
#[derive(Debug)]
pub struct TorchLearner {
    device: Device,
    /// The online network (acting and trained).
    online: QNetwork,
    target: QNetwork,
    /// The online mixer (QMIX's network, VDN's sum, or none) and its target copy.
    mixer: TeamMixer,
    target_mixer: TeamMixer,
    adam: Adam,
    /// Handles of the trainable tensors, in Adam's order: the network's sorted by name, then the
    /// mixer's.
    params: Vec<(String, Tensor)>,
}

impl TorchLearner {
    /// The units of a run of `cfg` (one, or one per UAV for INDI; the mixer belongs to the
    /// first), freshly initialised from the run seed in a fixed order: the mixer and its target,
    /// then each unit's online and target network (targets then copied from the online ones).
    pub fn build_all(cfg: &TrainConfig, device: Device) -> Vec<Self> {
        tch::manual_seed(cfg.seed as i64);
        let env = &cfg.env;
        let parts = cfg.method.parts();
        let agents = env.uav.agents;
        let shape = NetShape::of_run(cfg, &VectorInput::new(cfg));
        let state = StateShape::of_run(cfg);
        let mut mixers = Some((
            TeamMixer::new(parts.mixer, &cfg.mixer, agents, state.len(), device),
            TeamMixer::new(parts.mixer, &cfg.mixer, agents, state.len(), device),
        ));
        (0..cfg.method.networks(agents))
            .map(|_| {
                let (mixer, mut target_mixer) = mixers.take().unwrap_or((TeamMixer::None, TeamMixer::None));
                target_mixer.copy_from(&mixer).expect("online and target mixers share one config");
                let online = QNetwork::new(&cfg.network, shape, device);
                let mut target = QNetwork::new(&cfg.network, shape, device);
                target.copy_from(&online).expect("online and target share one config");
                let params = trainable(&online, &mixer);
                let d = &cfg.dqn;
                let adam = Adam::new(&params, d.learning_rate, d.adam_beta1, d.adam_beta2, d.adam_eps);
                Self { device, online, target, mixer, target_mixer, adam, params }
            })
            .collect()
    }

    /// The online network.
    pub fn network(&self) -> &QNetwork {
        &self.online
    }

    /// DQfD's margin loss ([`td::margin_loss`]) of each UAV row of a demonstration, averaged over
    /// all `q`'s rows and weighted by `λ`; `None` without demonstrations in the batch.
    fn margin_loss(
        &self,
        q: &Tensor,
        actions: &Tensor,
        demo: &[f32],
        present: &[f32],
        n: usize,
        cfg: &StepConfig,
    ) -> Option<Tensor> {
        if cfg.demo_weight <= 0.0 || !demo.iter().any(|&d| d > 0.0) {
            return None;
        }
        let rows = demo.len() * n;
        let demo_rows: Vec<f32> =
            (0..rows).map(|r| demo[r / n] * if present.is_empty() { 1.0 } else { present[r] }).collect();
        let own = Tensor::zeros_like(q).scatter_value(1, actions, 1.0);
        let lifted: Tensor = q + own.neg().g_add_scalar(1.0) * cfg.demo_margin;
        let (best, _) = lifted.max_dim(1, false);
        let margin = (best - q.gather(1, actions, false).view([rows as i64])) * self.tensor(&demo_rows, &[rows as i64]);
        Some(margin.sum(Kind::Float) * (cfg.demo_weight / rows as f64))
    }

    fn tensor(&self, v: &[f32], dims: &[i64]) -> Tensor {
        Tensor::from_slice(v).view(dims).to_device(self.device)
    }
}

/// The trainable tensors of a network and its mixer, in Adam's order.
fn trainable(net: &QNetwork, mixer: &TeamMixer) -> Vec<(String, Tensor)> {
    let mut params = net.named_parameters();
    params.extend(mixer.named_variables().into_iter().filter(|(_, t)| t.requires_grad()));
    params
}

/// The values of named tensors as buffers.
fn buffers(vars: Vec<(String, Tensor)>) -> Vec<Buffer> {
    vars.into_iter()
        .map(|(name, t)| {
            let t = t.to_device(Device::Cpu).contiguous();
            let shape: Vec<usize> = t.size().iter().map(|&d| d as usize).collect();
            let n = shape.iter().product();
            let mut data = vec![0.0f32; n];
            t.copy_data(&mut data, n);
            Buffer { name, shape, data }
        })
        .collect()
}

/// The buffer named `name` of `from`, checked against the shape of `like`.
fn find<'a>(from: &'a [Buffer], name: &str, like: &Tensor) -> Result<&'a Buffer, String> {
    let shape: Vec<usize> = like.size().iter().map(|&d| d as usize).collect();
    Buffer::find(from, name, &shape)
}

/// Copies the buffers of `from` into the tensors `dst` (in place, so every handle stays valid).
fn load(dst: Vec<(String, Tensor)>, from: &[Buffer]) -> Result<(), String> {
    for (name, mut t) in dst {
        let b = find(from, &name, &t)?;
        let dims: Vec<i64> = b.shape.iter().map(|&d| d as i64).collect();
        let src = Tensor::from_slice(&b.data).view(dims.as_slice()).to_device(t.device());
        tch::no_grad(|| t.copy_(&src));
    }
    Ok(())
}

/// A libtorch network's variables as buffers.
pub fn network_buffers(net: &QNetwork) -> Vec<Buffer> {
    buffers(net.named_variables())
}

/// Loads a network's variables from `vars` by name (extra buffers are ignored); `Err` names the
/// first variable that is missing or misshapen.
pub fn load_network(net: &QNetwork, vars: &[Buffer]) -> Result<(), String> {
    load(net.named_variables(), vars)
}

fn all_variables(net: &QNetwork, mixer: &TeamMixer) -> Vec<(String, Tensor)> {
    let mut v = net.named_variables();
    v.extend(mixer.named_variables());
    v
}

impl QLearner for TorchLearner {
    fn q_values(&mut self, images: &[f32], vectors: &[f32], rows: usize) -> Vec<f32> {
        self.online.q_values(images, vectors, rows)
    }

    fn step(&mut self, b: &StepBatch<'_>, cfg: &StepConfig) -> StepStats {
        assert!(
            b.teacher.is_empty() || cfg.distill_weight == 0.0,
            "distillation runs on the native backend only (the learner refuses it on libtorch)"
        );
        let (t, n) = (b.rewards.len(), b.per_transition.max(1));
        let rows = t * n;
        let (x, v) = self.online.input_tensors(b.images, b.vectors, rows);
        let (x_next, v_next) = self.online.input_tensors(b.next_images, b.next_vectors, rows);
        let actions = Tensor::from_slice(&b.actions[..rows]).view([rows as i64, 1]).to_device(self.device);
        let rewards = self.tensor(b.rewards, &[t as i64]);
        let terminal = self.tensor(b.terminal, &[t as i64]);
        let discounts = self.tensor(b.discounts, &[t as i64]);
        let state_of = |s: &[f32]| (!s.is_empty()).then(|| self.tensor(s, &[t as i64, (s.len() / t) as i64]));
        let (state, next_state) = (state_of(b.states), state_of(b.next_states));

        // Q(s, a) of each row's own action, mixed into the value being learnt: [T]. Batch norm
        // in training mode (batch statistics, running ones updated) unless frozen.
        let q = self.online.forward(&x, &v, !cfg.freeze_batch_norm);
        let q_chosen = q.gather(1, &actions, false).view([t as i64, n as i64]);
        // An absent UAV's value is 0 in the mix (SPEC §10; `StepBatch::present`).
        let presence = |p: &[f32]| (!p.is_empty()).then(|| self.tensor(p, &[t as i64, n as i64]));
        let (present, next_present) = (presence(b.present), presence(b.next_present));
        let q_chosen = match &present {
            Some(p) => q_chosen * p,
            None => q_chosen,
        };
        let q_sa = self.mixer.mix(&q_chosen, state.as_ref());
        let y = tch::no_grad(|| {
            let q_next_online = self.online.forward(&x_next, &v_next, false);
            let q_next_target = self.target.forward(&x_next, &v_next, false);
            let nt = &next_state;
            double_dqn_targets(
                &self.target_mixer,
                &q_next_online,
                &q_next_target,
                nt.as_ref(),
                next_present.as_ref(),
                &rewards,
                &terminal,
                &discounts,
                n as i64,
            )
        });
        let huber = q_sa.huber_loss(&y, Reduction::Mean, cfg.huber_delta);
        let loss = match self.margin_loss(&q, &actions, b.demo, b.present, n, cfg) {
            Some(margin) => huber + margin,
            None => huber,
        };
        let q_mean = q_sa.detach().mean(Kind::Float).double_value(&[]);
        Adam::zero_grad(&mut self.params);
        loss.backward();
        let scale = td::clip_scale(Adam::grad_norm(&self.params), cfg.grad_clip_norm);
        self.adam.lr = cfg.lr;
        self.adam.update(&self.params, scale);
        StepStats { loss: loss.double_value(&[]), q_mean }
    }

    fn sync_target(&mut self) {
        self.target.copy_from(&self.online).expect("online and target share one config");
        self.target_mixer.copy_from(&self.mixer).expect("online and target mixers share one config");
    }

    fn export(&self) -> UnitState {
        UnitState {
            online: buffers(all_variables(&self.online, &self.mixer)),
            target: buffers(all_variables(&self.target, &self.target_mixer)),
            moments: buffers(self.adam.state()),
            adam_step: self.adam.step,
        }
    }

    fn import(&mut self, s: &UnitState) -> Result<(), String> {
        load(all_variables(&self.online, &self.mixer), &s.online)?;
        load(all_variables(&self.target, &self.target_mixer), &s.target)?;
        let moments: Vec<(String, Tensor)> = self
            .adam
            .state()
            .into_iter()
            .map(|(name, like)| {
                let b = find(&s.moments, &name, &like)?;
                let dims: Vec<i64> = b.shape.iter().map(|&d| d as i64).collect();
                Ok((name, Tensor::from_slice(&b.data).view(dims.as_slice())))
            })
            .collect::<Result<_, String>>()?;
        self.adam.load_state(&moments, s.adam_step)
    }

    fn parameter_count(&self) -> usize {
        self.params.iter().map(|(_, t)| t.numel()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn double_dqn_target_by_hand() {
        // Two transitions, three actions.
        let q_online = Tensor::from_slice(&[1.0f32, 5.0, 2.0, 0.5, 0.1, 0.9]).view([2, 3]);
        let q_target = Tensor::from_slice(&[10.0f32, 20.0, 30.0, 40.0, 50.0, 60.0]).view([2, 3]);
        let rewards = Tensor::from_slice(&[1.0f32, 2.0]);
        let terminal = Tensor::from_slice(&[0.0f32, 1.0]);
        let discounts = Tensor::from_slice(&[0.9f32, 0.9]);
        let y =
            double_dqn_targets(&TeamMixer::None, &q_online, &q_target, None, None, &rewards, &terminal, &discounts, 1);
        let y: Vec<f32> = Vec::try_from(y).unwrap();
        // Row 0: online argmax = action 1 → target 20 → 1 + 0.9 · 20 = 19.
        // Row 1: terminal → 2. (A truncated step has terminal = 0 and bootstraps like row 0.)
        assert_eq!(y, [td::target(1.0, 0.0, 0.9, 20.0), td::target(2.0, 1.0, 0.9, 60.0)]);
        assert!((y[0] - 19.0).abs() < 1e-5 && (y[1] - 2.0).abs() < 1e-6, "{y:?}");
        // Not the vanilla max over the target (which would be 30 → 28).
        assert!((y[0] - 28.0).abs() > 1.0);
    }

    #[test]
    fn vdn_target_is_the_sum_of_per_uav_double_q_targets() {
        // Two transitions of three UAVs, two actions; rows are UAV-minor.
        #[rustfmt::skip]
        let online = [1.0f32, 2.0,   3.0, 0.0,   0.5, 0.6,     // transition 0: argmax 1, 0, 1
                      9.0, 1.0,   0.0, 4.0,   2.0, 2.5]; // transition 1: argmax 0, 1, 1
        #[rustfmt::skip]
        let target = [10.0f32, 20.0,   30.0, 40.0,   50.0, 60.0,
                      1.0, 2.0,   3.0, 4.0,   5.0, 6.0];
        let q_online = Tensor::from_slice(&online).view([6, 2]);
        let q_target = Tensor::from_slice(&target).view([6, 2]);
        let rewards = Tensor::from_slice(&[1.0f32, -1.0]);
        let terminal = Tensor::from_slice(&[0.0f32, 0.0]);
        let discounts = Tensor::from_slice(&[0.5f32, 0.25]);
        let y =
            double_dqn_targets(&TeamMixer::Sum, &q_online, &q_target, None, None, &rewards, &terminal, &discounts, 3);
        let y: Vec<f32> = Vec::try_from(y).unwrap();
        // Per UAV: online argmax, its target value; summed over the UAVs, then discounted.
        let want0 = 1.0 + 0.5 * (20.0 + 30.0 + 60.0);
        let want1 = -1.0 + 0.25 * (1.0 + 4.0 + 6.0);
        assert!((y[0] - want0).abs() < 1e-4 && (y[1] - want1).abs() < 1e-4, "{y:?}");
        // Not the sum of per-UAV maxima of the target (vanilla DQN): 20 + 40 + 60.
        assert!((y[0] - (1.0 + 0.5 * 120.0)).abs() > 1.0);
    }
}

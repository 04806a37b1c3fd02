//! The one interface between the double-DQN algorithm ([`crate::dqn`]) and the code that
//! computes it: a [`QLearner`] is one learner unit's online and target Q-networks, its mixer
//! (QMIX's network and its target copy, or nothing) and its optimiser state, on one backend.
//! The algorithm prepares batches of network inputs and calls it; it never sees a tensor.
//!
//! | file | backend | what |
//! |---|---|---|
//! | [`torch`] | libtorch (tch) | [`crate::net::torch::QNetwork`], [`crate::net::torch::mixer`] and [`crate::backend::adam`]: CPU or CUDA, the paper preset |
//! | [`crate::net::native`] | native Rust | flat `f32` buffers, [`crate::backend::native::NativeLearner`]: CPU, no tch type |
//! | [`td`] | both | the DQN target, Huber loss and gradient-clip scale as scalar functions, the reference both backends are tested against |
//! | [`buffer`] | both | the named `f32` [`Buffer`] their states are exchanged in (a leaf module) |
//!
//! The backend is chosen once, when the learner is built ([`build`]); the two exchange their
//! whole state as named `f32` [`Buffer`]s ([`UnitState`]), which is what checkpoints and model
//! directories hold, so a checkpoint written by one resumes on the other.

#[cfg(feature = "torch")]
pub mod adam;
pub mod buffer;
pub mod native;
pub mod td;
#[cfg(feature = "torch")]
pub mod torch;

#[cfg(feature = "torch")]
use crate::config::Backend;
use crate::config::TrainConfig;
#[cfg(feature = "torch")]
use crate::error::{LearnError, Result};

pub use buffer::Buffer;

/// Everything a learner unit holds between gradient steps.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitState {
    /// The online network's variables (sorted by name), then the online mixer's (`mixer.…`).
    pub online: Vec<Buffer>,
    /// The target copies, named like `online`.
    pub target: Vec<Buffer>,
    /// Adam's moments, `m.<param>` and `v.<param>` for each trainable variable of `online` in
    /// its order.
    pub moments: Vec<Buffer>,
    /// Adam updates taken.
    pub adam_step: i64,
}

impl UnitState {
    /// The buffers of the unit whose names start with `prefix` (INDI's `agent<i>.`; empty: all),
    /// the prefix taken off (after the `m.` / `v.` of the moments), as a unit imports them from
    /// a checkpoint. A name too short or not split at a character boundary there is not the
    /// unit's (found by the `checkpoint` target of `cargo fuzz`, fuzz/: a moment's name with a
    /// multi-byte character at byte 1 panicked in the slicing, as did one shorter than the `m.`).
    pub fn of_prefix(&self, prefix: &str) -> UnitState {
        let strip = |bufs: &[Buffer], at: usize| -> Vec<Buffer> {
            bufs.iter()
                .filter(|b| b.name.get(at..).is_some_and(|rest| rest.starts_with(prefix)))
                .map(|b| {
                    let mut b = b.clone();
                    b.name.replace_range(at..at + prefix.len(), "");
                    b
                })
                .collect()
        };
        UnitState {
            online: strip(&self.online, 0),
            target: strip(&self.target, 0),
            moments: strip(&self.moments, 2),
            adam_step: self.adam_step,
        }
    }
}

/// One learner unit's batch as network inputs: `rows = transitions · per_transition` rows.
#[derive(Debug, Clone, Copy)]
pub struct StepBatch<'a> {
    /// Q-values mixed per transition: the UAVs, or 1 (one UAV, INDI's view, a joint action).
    pub per_transition: usize,
    /// State images `[rows, C, S, S]`.
    pub images: &'a [f32],
    /// State vectors `[rows, V]` (the network's vector input, [`crate::net::features`]).
    pub vectors: &'a [f32],
    /// Next-state images.
    pub next_images: &'a [f32],
    /// Next-state vectors.
    pub next_vectors: &'a [f32],
    /// Each row's action as the network's output index `[rows]` (JOINT: the joint action).
    pub actions: &'a [i64],
    /// Rewards `[transitions]`.
    pub rewards: &'a [f32],
    /// Terminal flags `[transitions]`.
    pub terminal: &'a [f32],
    /// Discounts `γ^k` `[transitions]` (`k` steps to the next state).
    pub discounts: &'a [f32],
    /// QMIX's global states `[transitions, S]` ([`crate::method::state`]); empty for the other mixers.
    pub states: &'a [f32],
    /// Next global states.
    pub next_states: &'a [f32],
    /// 1 where a transition is a demonstration (the heuristic's actions, `demo`) `[transitions]`;
    /// empty: none is.
    pub demo: &'a [f32],
    /// Where UAVs come and go (SPEC §10), 1 for each row whose UAV is present at the state
    /// `[rows]`: an absent UAV's Q-value is left out of the mix (taken as 0 by the sum and by
    /// QMIX's first layer, which is a weighted sum), its row gets no gradient and no margin
    /// loss. Empty: every UAV is present.
    pub present: &'a [f32],
    /// The same at the next state: the target mixes the present UAVs' values only.
    pub next_present: &'a [f32],
    /// The teacher's Q-values on the states `[rows, outputs]` (`[distill]`,
    /// [`crate::distill::Teacher`]); empty: no distillation loss.
    pub teacher: &'a [f32],
    /// 1 for each row the teacher teaches `[rows]` (`distill.linked_only`: the rows whose UAV
    /// sees every teammate), of the present ones; empty: every present row.
    pub taught: &'a [f32],
}

/// What a gradient step uses besides the batch (from `[dqn]` and `[train]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepConfig {
    /// Adam's learning rate.
    pub lr: f64,
    /// Adam's β₁.
    pub beta1: f64,
    /// Adam's β₂.
    pub beta2: f64,
    /// Adam's ε.
    pub eps: f64,
    /// Huber δ.
    pub huber_delta: f64,
    /// Global gradient-norm clip (0: none).
    pub grad_clip_norm: f64,
    /// Batch norm in evaluation mode while training (libtorch only).
    pub freeze_batch_norm: bool,
    /// DQfD's margin `l` on demonstrations (`demo.margin`).
    pub demo_margin: f64,
    /// The margin loss's weight `λ` (`demo.weight`; 0: no margin loss).
    pub demo_weight: f64,
    /// The distillation loss's weight `λ` at this step (`distill.weight`, decayed over
    /// `distill.decay_steps`; 0: none), applied where the batch has the teacher's Q-values.
    pub distill_weight: f64,
}

impl StepConfig {
    /// The step settings of `cfg`.
    pub fn of(cfg: &TrainConfig) -> Self {
        let d = &cfg.dqn;
        Self {
            lr: d.learning_rate,
            beta1: d.adam_beta1,
            beta2: d.adam_beta2,
            eps: d.adam_eps,
            huber_delta: d.huber_delta,
            grad_clip_norm: d.grad_clip_norm,
            freeze_batch_norm: cfg.train.freeze_batch_norm,
            demo_margin: cfg.demo.margin,
            demo_weight: cfg.demo.weight,
            distill_weight: cfg.distill.weight_at(0),
        }
    }
}

/// What one gradient step measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepStats {
    /// The mean Huber loss of the batch, plus `λ` times the mean margin loss of its UAV rows
    /// (demonstrations only: [`td::margin_loss`]), plus distillation's `λ` times its mean Huber
    /// loss against the teacher (with one).
    pub loss: f64,
    /// The mean mixed Q(s, a) of the batch.
    pub q_mean: f64,
}

/// One learner unit's networks, mixer and optimiser on one backend.
pub trait QLearner: std::fmt::Debug {
    /// Each row's Q-values under the online network, batch norms in evaluation mode:
    /// `[rows, outputs]` from images `[rows, C, S, S]` and vectors `[rows, V]`.
    fn q_values(&mut self, images: &[f32], vectors: &[f32], rows: usize) -> Vec<f32>;

    /// One gradient step on `batch`: double-DQN targets from the target copies, the mean Huber
    /// loss of the mixed Q(s, a) (plus `λ` times the mean margin loss of the demonstrations' UAV
    /// rows, [`td::margin_loss`], and distillation's loss where the batch has the teacher's
    /// Q-values: native backend only), its gradient clipped by global norm, one Adam update.
    fn step(&mut self, batch: &StepBatch<'_>, cfg: &StepConfig) -> StepStats;

    /// The target network and mixer become copies of the online ones.
    fn sync_target(&mut self);

    /// The whole state, names without a unit prefix.
    fn export(&self) -> UnitState;

    /// Replaces the whole state by `state` (as [`Self::export`] gives it: every buffer present,
    /// each of its shape); `Err` names the first that is missing or misshapen.
    fn import(&mut self, state: &UnitState) -> std::result::Result<(), String>;

    /// Trainable scalars of the network and the mixer.
    fn parameter_count(&self) -> usize;

    /// A copy of the online network's weights on the native network, which gives
    /// [`Self::q_values`]' Q-values bit for bit ([`crate::native_policy::NativePolicy`]);
    /// `None` where the backend is not native (libtorch).
    fn native_online(&self) -> Option<crate::net::native::Weights> {
        None
    }
}

/// The learner units of a run of `cfg` (one, or one per UAV for INDI), on the backend that
/// `dqn.backend` gives for `device` ([`TrainConfig::backend_on`]). Every unit starts from
/// libtorch's default initialisation drawn from the run seed (mixers first, then each unit's
/// online and target network), so both backends start from the same weights. Native units run
/// their passes on `pool`, the run's threads (`None`: one, the calling thread).
#[cfg(feature = "torch")]
pub fn build(
    cfg: &TrainConfig,
    device: tch::Device,
    pool: Option<&std::sync::Arc<rayon::ThreadPool>>,
) -> Result<Vec<Box<dyn QLearner>>> {
    let backend = cfg.backend_on(device)?;
    let torch = torch::TorchLearner::build_all(cfg, device);
    if backend == Backend::Tch {
        return Ok(torch.into_iter().map(|u| Box::new(u) as Box<dyn QLearner>).collect());
    }
    torch
        .into_iter()
        .map(|u| {
            let mut n = crate::backend::native::NativeLearner::for_run(cfg, pool.cloned())?;
            n.import(&u.export()).map_err(|e| LearnError::config("dqn.backend", e))?;
            Ok(Box::new(n) as Box<dyn QLearner>)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn of_prefix_takes_the_units_buffers_and_refuses_odd_names() {
        let buf = |name: &str| Buffer { name: name.into(), shape: vec![1], data: vec![0.0] };
        let s = UnitState {
            online: vec![buf("agent0.conv0.weight"), buf("agent1.conv0.weight")],
            target: vec![buf("agent0.conv0.weight")],
            // A name with a two-byte character at byte 1, and one shorter than the `m.`.
            moments: vec![buf("m.agent0.conv0.weight"), buf("m\u{357}agent0."), buf("m")],
            adam_step: 3,
        };
        let mine = s.of_prefix("agent0.");
        let names = |b: &[Buffer]| b.iter().map(|b| b.name.clone()).collect::<Vec<_>>();
        assert_eq!(names(&mine.online), ["conv0.weight"]);
        assert_eq!(names(&mine.target), ["conv0.weight"]);
        assert_eq!(names(&mine.moments), ["m.conv0.weight"]);
        assert_eq!(mine.adam_step, 3);
        // Without a prefix (one unit) too: the old slicing panicked on the short `m`.
        assert_eq!(names(&s.of_prefix("").moments), ["m.agent0.conv0.weight"]);
    }
}

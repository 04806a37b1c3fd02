//! The double-DQN gradient step of [`crate::dqn::Learner::train_step`] on the native network,
//! for learners whose UAVs' values are taken as they are or summed (mixer none or VDN's sum):
//! a training-mode pass on the states (which also moves the batch-norm running statistics, as
//! libtorch's does, before the target passes read them), each next-state row's argmax under
//! the online network in evaluation mode, the target network's value of it, the targets
//! `y = r + γ^k (1 − terminal) Σ_i Q_target(s'_i, a*_i)`, the mean Huber loss of
//! `Σ_i Q(s_i, a_i) − y`, its backward pass, global gradient-norm clipping and Adam.
//!
//! A [`NativeLearner`] owns the online and target weights and Adam's moments between steps and
//! acts during training ([`NativeLearner::greedy`]); the learner writes the online weights into
//! its `QNetwork` after every step (validation, deployment and files keep using libtorch) and reloads everything from libtorch after
//! weights or moments were replaced there (checkpoint resume, `train.init_from`).

use tch::Tensor;

use super::adam::{self, Hyper};
use super::arch::{Arch, Unsupported};
use super::batchnorm::Mode;
use super::net::{BadInput, Cache};
use super::weights::Weights;
use crate::network::QNetwork;

/// One learner's batch as network inputs: `rows = transitions · per_transition` rows.
#[derive(Debug, Clone, Copy)]
pub struct StepBatch<'a> {
    /// Q-values summed per transition (UAVs; 1 without a mixer).
    pub per_transition: usize,
    /// State images `[rows, C, S, S]` and vectors `[rows, V]` (the network's vector input).
    pub images: &'a [f32],
    /// State vectors.
    pub vectors: &'a [f32],
    /// Next-state images.
    pub next_images: &'a [f32],
    /// Next-state vectors.
    pub next_vectors: &'a [f32],
    /// Each row's action `[rows]`.
    pub actions: &'a [i64],
    /// Rewards `[transitions]`.
    pub rewards: &'a [f32],
    /// Terminal flags `[transitions]`.
    pub terminal: &'a [f32],
    /// Discounts `γ^k` `[transitions]`.
    pub discounts: &'a [f32],
}

/// What a step uses besides the batch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepConfig {
    /// Adam.
    pub adam: Hyper,
    /// Huber δ.
    pub huber_delta: f64,
    /// Global gradient-norm clip (0: none).
    pub grad_clip_norm: f64,
}

/// A learner's networks and optimiser state on the native network.
#[derive(Debug)]
pub struct NativeLearner {
    /// The architecture.
    pub arch: Arch,
    /// Online weights (trained).
    pub online: Weights,
    /// Target weights.
    pub target: Weights,
    /// Adam's first moments, laid out as the parameters.
    pub m: Vec<f32>,
    /// Adam's second moments.
    pub v: Vec<f32>,
    grads: Vec<f32>,
    train: Cache,
    eval: Cache,
    /// Acting's forward passes: many between two steps, with the same weights.
    act: Cache,
    q: Vec<f32>,
    best: Vec<usize>,
    dq: Vec<f32>,
}

impl NativeLearner {
    /// A learner on `arch` with zero weights and moments (load them with [`Self::reload`]).
    pub fn new(arch: Arch) -> Self {
        let (online, target) = (Weights::zeros(&arch), Weights::zeros(&arch));
        let (m, v, grads) = (vec![0.0; arch.n_params], vec![0.0; arch.n_params], vec![0.0; arch.n_params]);
        Self {
            arch,
            online,
            target,
            m,
            v,
            grads,
            train: Cache::default(),
            eval: Cache::default(),
            act: Cache::reusing_weights(),
            q: Vec::new(),
            best: Vec::new(),
            dq: Vec::new(),
        }
    }

    /// Reads the online and target weights from libtorch, and Adam's moments from `moments`
    /// (named `m.<prefix><variable>`, `v.<prefix><variable>`, as [`crate::adam::Adam::state`]).
    pub fn reload(
        &mut self,
        online: &QNetwork,
        target: &QNetwork,
        moments: &[(String, Tensor)],
        prefix: &str,
    ) -> Result<(), Unsupported> {
        self.online.load_from(&self.arch, online)?;
        self.target.load_from(&self.arch, target)?;
        for var in self.arch.vars.iter().filter(|v| v.trainable) {
            for (kind, dst) in [("m", &mut self.m), ("v", &mut self.v)] {
                let key = format!("{kind}.{prefix}{}", var.name);
                let t = moments
                    .iter()
                    .find(|(n, _)| *n == key)
                    .map(|(_, t)| t.to_device(tch::Device::Cpu).contiguous())
                    .ok_or_else(|| Unsupported(format!("optimiser state lacks `{key}`")))?;
                if t.numel() != var.len() || t.kind() != tch::Kind::Float {
                    return Err(Unsupported(format!("optimiser state `{key}` does not fit `{}`", var.name)));
                }
                t.copy_data(&mut dst[var.offset..var.offset + var.len()], var.len());
            }
        }
        Ok(())
    }

    /// Adam's moments as named tensors (`m.<prefix><variable>`, `v.<prefix><variable>`), in
    /// the order of [`crate::adam::Adam::state`].
    pub fn moments(&self, prefix: &str) -> Vec<(String, Tensor)> {
        let mut out = Vec::new();
        for var in self.arch.vars.iter().filter(|v| v.trainable) {
            let shape: Vec<i64> = var.shape.iter().map(|&d| d as i64).collect();
            for (kind, src) in [("m", &self.m), ("v", &self.v)] {
                let t = Tensor::from_slice(&src[var.offset..var.offset + var.len()]).view(shape.as_slice());
                out.push((format!("{kind}.{prefix}{}", var.name), t));
            }
        }
        out
    }

    /// The target network becomes a copy of the online one.
    pub fn update_target(&mut self) {
        self.target.clone_from(&self.online);
    }

    /// Each row's greedy action under the online network in evaluation mode (acting).
    pub fn greedy(&mut self, images: &[f32], vectors: &[f32], rows: usize, out: &mut [usize]) -> Result<(), BadInput> {
        let na = self.arch.shape.n_actions;
        let q = self.arch.forward(
            &self.online.params,
            Mode::Running(&self.online.stats),
            images,
            vectors,
            rows,
            &mut self.act,
        )?;
        for (o, row) in out.iter_mut().zip(q.chunks_exact(na)) {
            *o = first_argmax(row);
        }
        Ok(())
    }

    /// One gradient step on `b` as Adam's `adam_step`-th update; returns the Huber loss and
    /// the mean of the (summed) Q(s, a).
    pub fn step(&mut self, b: &StepBatch<'_>, cfg: &StepConfig, adam_step: i64) -> Result<(f64, f64), BadInput> {
        let n = b.per_transition.max(1);
        let transitions = b.rewards.len();
        let rows = transitions * n;
        let na = self.arch.shape.n_actions;
        if b.actions.len() != rows || b.terminal.len() != transitions || b.discounts.len() != transitions {
            return Err(BadInput(format!(
                "a batch of {transitions} transitions of {n} rows needs {rows} actions and {transitions} flags and discounts"
            )));
        }
        if let Some(&a) = b.actions.iter().find(|&&a| a < 0 || a as usize >= na) {
            return Err(BadInput(format!("action {a} is not one of the network's {na}")));
        }
        let arch = &self.arch;
        // Q(s, ·) in training mode (moves the online running statistics first).
        let q = arch.forward(
            &self.online.params,
            Mode::Batch(&mut self.online.stats),
            b.images,
            b.vectors,
            rows,
            &mut self.train,
        )?;
        self.q.clear();
        self.q.extend_from_slice(q);
        // a*: each next-state row's first argmax under the online network.
        let q_next = arch.forward(
            &self.online.params,
            Mode::Running(&self.online.stats),
            b.next_images,
            b.next_vectors,
            rows,
            &mut self.eval,
        )?;
        self.best.clear();
        self.best.extend(q_next.chunks_exact(na).map(first_argmax));
        let q_target = arch.forward(
            &self.target.params,
            Mode::Running(&self.target.stats),
            b.next_images,
            b.next_vectors,
            rows,
            &mut self.eval,
        )?;
        // Targets, loss and its gradient on the chosen Q-values.
        let delta = cfg.huber_delta as f32;
        self.dq.clear();
        self.dq.resize(rows * na, 0.0);
        let (mut loss, mut q_sum) = (0.0f64, 0.0f64);
        for t in 0..transitions {
            let rws = t * n..(t + 1) * n;
            let next: f32 = rws.clone().map(|r| q_target[r * na + self.best[r]]).sum();
            let y = b.rewards[t] + (1.0 - b.terminal[t]) * next * b.discounts[t];
            let q_sa: f32 = rws.clone().map(|r| self.q[r * na + b.actions[r] as usize]).sum();
            let d = q_sa - y;
            loss += if d.abs() < delta { 0.5 * d * d } else { delta * (d.abs() - 0.5 * delta) } as f64;
            q_sum += q_sa as f64;
            let g = d.clamp(-delta, delta) / transitions as f32;
            for r in rws {
                self.dq[r * na + b.actions[r] as usize] += g;
            }
        }
        arch.backward(&self.online.params, &mut self.train, &self.dq, &mut self.grads)?;
        let clip = cfg.grad_clip_norm;
        let scale = if clip > 0.0 {
            let norm = adam::grad_norm(arch, &self.grads);
            if norm > clip { clip / norm } else { 1.0 }
        } else {
            1.0
        };
        adam::update(&cfg.adam, adam_step, &mut self.online.params, &self.grads, &mut self.m, &mut self.v, scale);
        let mean = |s: f64| (s / transitions as f64) as f32 as f64;
        Ok((mean(loss), mean(q_sum)))
    }
}

/// The index of the first maximum of `row` (libtorch's `argmax`).
fn first_argmax(row: &[f32]) -> usize {
    (1..row.len()).fold(0, |k, j| if row[j] > row[k] { j } else { k })
}

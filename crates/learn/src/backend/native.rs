//! The native backend of [`crate::backend::QLearner`]: one learner unit's networks, QMIX's
//! mixer (if any) and Adam's moments as flat `f32` buffers, and the double-DQN gradient step of
//! [`crate::dqn`] on them: a training-mode pass on the states (which also moves the batch-norm
//! running statistics, as libtorch's does, before the target passes read them), each next-state
//! row's argmax under the online network in evaluation mode, the target network's value of it,
//! the mixed targets `y = r + γ^k (1 − terminal) · mix_target(Q_target(s'_i, a*_i))`
//! ([`td::target`]), the mean Huber loss of `mix(Q(s_i, a_i)) − y` (and DQfD's margin loss on
//! demonstrations, [`td::margin_loss`]), its backward pass through
//! the mixer ([`crate::net::native::mixer`]: none, VDN's sum, QMIX) and the network, global gradient-norm
//! clipping and Adam. It needs no tch type: it exchanges its state as
//! [`crate::backend::Buffer`]s. On several threads the target network's pass runs beside the
//! two online passes (it reads nothing they write), so each fills the other's serial parts.
//! [`crate::net::native::net`] says why no bit depends on the threads.

use crate::backend::{Buffer, QLearner, StepBatch, StepConfig, StepStats, UnitState, td};
use crate::config::TrainConfig;
use crate::error::Result;
use crate::method::Mixer;
use crate::net::arch::{Arch, Var};
use crate::net::native::adam::{self, Hyper};
use crate::net::native::batchnorm::Mode;
use crate::net::native::mixer::{MixerArch, MixerCache};
use crate::net::native::net::Cache;
use crate::net::native::tasks::both;
use crate::net::native::weights::{Weights, buffers};

/// QMIX's mixer on flat buffers: online and target parameters, Adam's moments, gradients.
#[derive(Debug)]
struct NativeMixer {
    arch: MixerArch,
    online: Vec<f32>,
    target: Vec<f32>,
    m: Vec<f32>,
    v: Vec<f32>,
    grads: Vec<f32>,
    train: MixerCache,
    eval: MixerCache,
}

/// A learner unit's networks, mixer and optimiser state on the native network.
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
    mixer: Option<NativeMixer>,
    adam_step: i64,
    grads: Vec<f32>,
    train: Cache,
    eval: Cache,
    /// The target network's pass (beside the online passes on several threads).
    target_eval: Cache,
    /// Acting's forward passes: many between two steps, with the same weights.
    act: Cache,
    q: Vec<f32>,
    best: Vec<usize>,
    dq: Vec<f32>,
    /// The training pass's batch statistics (`Mode::Given`), computed before the three passes.
    moments: Vec<(f32, f32)>,
    /// The threads the passes' tasks run on (`train.threads`; the results do not depend on
    /// them); `None`: one, the calling thread.
    pool: Option<std::sync::Arc<rayon::ThreadPool>>,
}

impl NativeLearner {
    /// A learner on `arch` (and QMIX's `mixer`) with zero weights and moments (load them with
    /// [`QLearner::import`]).
    pub fn new(arch: Arch, mixer: Option<MixerArch>) -> Self {
        let (online, target) = (Weights::zeros(&arch), Weights::zeros(&arch));
        let (m, v, grads) = (vec![0.0; arch.n_params], vec![0.0; arch.n_params], vec![0.0; arch.n_params]);
        let mixer = mixer.map(|arch| {
            let z = vec![0.0; arch.n_params];
            NativeMixer {
                online: z.clone(),
                target: z.clone(),
                m: z.clone(),
                v: z.clone(),
                grads: z,
                arch,
                train: MixerCache::default(),
                eval: MixerCache::default(),
            }
        });
        Self {
            arch,
            online,
            target,
            m,
            v,
            mixer,
            adam_step: 0,
            grads,
            train: Cache::default(),
            eval: Cache::default(),
            target_eval: Cache::default(),
            act: Cache::reusing_weights(),
            q: Vec::new(),
            best: Vec::new(),
            dq: Vec::new(),
            moments: Vec::new(),
            pool: None,
        }
    }

    /// The learner with its passes on `threads` threads (more than one: a pool of them; one:
    /// the calling thread).
    pub fn on_threads(self, threads: usize) -> Self {
        self.with_pool((threads > 1).then(|| thread_pool(threads)))
    }

    /// The learner with its passes on `pool` (`None`: the calling thread).
    pub fn with_pool(mut self, pool: Option<std::sync::Arc<rayon::ThreadPool>>) -> Self {
        self.pool = pool;
        self
    }

    /// Runs `f` on the learner's threads.
    fn on_pool<R: Send>(&mut self, f: impl FnOnce(&mut Self) -> R + Send) -> R {
        match self.pool.clone() {
            Some(pool) => pool.install(|| f(self)),
            None => crate::net::native::tasks::serially(|| f(self)),
        }
    }

    /// A learner unit of a run of `cfg` on the run's `pool` (`None`: one thread, the calling
    /// one), or why the native backend cannot train it.
    pub fn for_run(cfg: &TrainConfig, pool: Option<std::sync::Arc<rayon::ThreadPool>>) -> Result<Self> {
        let mixer = (cfg.method.parts().mixer == Mixer::Qmix).then(|| {
            MixerArch::new(&cfg.mixer, cfg.env.uav.agents, crate::method::state::StateShape::of_run(cfg).len())
        });
        Ok(Self::new(cfg.arch()?, mixer).with_pool(pool))
    }
}

/// A pool of `threads` threads (at least one) for a learner's parallel parts.
///
/// # Panics
/// When the operating system refuses the threads.
pub fn thread_pool(threads: usize) -> std::sync::Arc<rayon::ThreadPool> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build();
    std::sync::Arc::new(pool.expect("the learner's threads start"))
}

impl NativeLearner {
    /// [`QLearner::step`] on the calling thread's pool.
    fn step_here(&mut self, b: &StepBatch<'_>, cfg: &StepConfig) -> StepStats {
        let n = b.per_transition.max(1);
        let transitions = b.rewards.len();
        let rows = transitions * n;
        let na = self.arch.shape.n_actions;
        assert!(
            b.actions.len() == rows && b.terminal.len() == transitions && b.discounts.len() == transitions,
            "a batch of {transitions} transitions of {n} rows needs {rows} actions and {transitions} flags and discounts"
        );
        assert!(b.actions.iter().all(|&a| (0..na as i64).contains(&a)), "actions are outputs of the network");
        assert!(!cfg.freeze_batch_norm, "the native backend trains batch norm in training mode (config validation)");
        let arch = &self.arch;
        let fits = "the sampled batch fits the network of its own config";
        let (online, train, eval, q_sa_rows, best) =
            (&mut self.online, &mut self.train, &mut self.eval, &mut self.q, &mut self.best);
        // The training pass's batch statistics first, and the running statistics moved as that
        // pass moves them: then the three passes read nothing another writes, and on several
        // threads they run side by side (`both`), each filling the others' waits for its
        // serial parts (the dense layers after the image blocks).
        arch.batch_moments(&mut online.stats, b.images, b.vectors, rows, &mut self.moments).expect(fits);
        let (online, moments) = (&*online, &self.moments[..]);
        let ((), ((), q_target)) = both(
            || {
                // Q(s, ·) in training mode.
                let q = arch.forward(&online.params, Mode::Given(moments), b.images, b.vectors, rows, train);
                q_sa_rows.clear();
                q_sa_rows.extend_from_slice(q.expect(fits));
            },
            || {
                both(
                    || {
                        // a*: each next-state row's first argmax under the online network.
                        let stats = Mode::Running(&online.stats);
                        let q_next = arch.forward(&online.params, stats, b.next_images, b.next_vectors, rows, eval);
                        best.clear();
                        best.extend(q_next.expect(fits).chunks_exact(na).map(td::first_argmax));
                    },
                    || {
                        let stats = Mode::Running(&self.target.stats);
                        let q = arch.forward(
                            &self.target.params,
                            stats,
                            b.next_images,
                            b.next_vectors,
                            rows,
                            &mut self.target_eval,
                        );
                        q.expect(fits)
                    },
                )
            },
        );
        // The mixed values of the chosen actions and of the next greedy actions, per transition.
        // An absent UAV's value is 0 in the mix (SPEC §10; `StepBatch::present`).
        let here = |p: &[f32], r: usize| if p.is_empty() { 1.0 } else { p[r] };
        let chosen = |r: usize| self.q[r * na + b.actions[r] as usize] * here(b.present, r);
        let next_value = |r: usize| q_target[r * na + self.best[r]] * here(b.next_present, r);
        let (q_sa, next): (Vec<f32>, Vec<f32>) = match &mut self.mixer {
            None => (0..transitions)
                .map(|t| {
                    let rws = t * n..(t + 1) * n;
                    (rws.clone().map(chosen).sum::<f32>(), rws.map(next_value).sum::<f32>())
                })
                .unzip(),
            Some(mx) => {
                let (qc, qn): (Vec<f32>, Vec<f32>) = (0..rows).map(|r| (chosen(r), next_value(r))).unzip();
                let next = mx.arch.forward(&mx.target, &qn, b.next_states, transitions, &mut mx.eval).to_vec();
                (mx.arch.forward(&mx.online, &qc, b.states, transitions, &mut mx.train).to_vec(), next)
            }
        };
        // Targets, loss and its gradient on the mixed values.
        let delta = cfg.huber_delta as f32;
        let (mut loss, mut q_sum) = (0.0f64, 0.0f64);
        let mut dy = vec![0.0f32; transitions];
        for t in 0..transitions {
            let y = td::target(b.rewards[t], b.terminal[t], b.discounts[t], next[t]);
            let d = q_sa[t] - y;
            loss += td::huber(d, delta) as f64;
            q_sum += q_sa[t] as f64;
            dy[t] = td::huber_grad(d, delta) / transitions as f32;
        }
        // The gradient on each row's chosen Q-value: the transition's, or QMIX's ∂y/∂q_i times it.
        self.dq.clear();
        self.dq.resize(rows * na, 0.0);
        match &mut self.mixer {
            None => {
                for r in 0..rows {
                    self.dq[r * na + b.actions[r] as usize] += dy[r / n] * here(b.present, r);
                }
            }
            Some(mx) => {
                let mut dq = vec![0.0f32; rows];
                mx.arch.backward(&mx.online, &mut mx.train, b.states, &dy, &mut mx.grads, &mut dq);
                for (r, g) in dq.into_iter().enumerate() {
                    self.dq[r * na + b.actions[r] as usize] += g * here(b.present, r);
                }
            }
        }
        // DQfD's margin loss on each UAV row of a demonstration, averaged over all the rows.
        let (margin, weight) = (cfg.demo_margin as f32, cfg.demo_weight as f32);
        let mut margin_sum = 0.0f64;
        if weight > 0.0 && !b.demo.is_empty() {
            let g = weight / rows as f32;
            for r in (0..rows).filter(|&r| b.demo[r / n] > 0.0 && here(b.present, r) > 0.0) {
                let a_e = b.actions[r] as usize;
                let (l, best) = td::margin_loss(&self.q[r * na..(r + 1) * na], a_e, margin);
                margin_sum += l as f64;
                self.dq[r * na + best] += g;
                self.dq[r * na + a_e] -= g;
            }
        }
        // Distillation (`[distill]`): each present (and taught) UAV row's every Q-value pulled
        // towards the teacher's, a Huber loss averaged over those rows and the actions.
        let lambda = cfg.distill_weight as f32;
        let mut distill = 0.0f64;
        if lambda > 0.0 && !b.teacher.is_empty() {
            assert_eq!(b.teacher.len(), rows * na, "the teacher's Q-values are the batch's rows' outputs");
            let taught = || (0..rows).filter(|&r| here(b.present, r) > 0.0 && here(b.taught, r) > 0.0);
            let per = (taught().count() * na).max(1) as f32;
            let mut sum = 0.0f64;
            for r in taught() {
                for a in r * na..(r + 1) * na {
                    let d = self.q[a] - b.teacher[a];
                    sum += td::huber(d, delta) as f64;
                    self.dq[a] += lambda * td::huber_grad(d, delta) / per;
                }
            }
            distill = (lambda as f64 * sum / per as f64) as f32 as f64;
        }
        arch.backward(&self.online.params, &mut self.train, &self.dq, &mut self.grads).expect(fits);
        // Global norm over the network's gradients, then the mixer's (libtorch's order; the two
        // sums side by side on several threads, added in that order).
        let (mut sum_sq, mixer_sq) = both(
            || adam::sum_squares(&arch.vars, &self.grads),
            || self.mixer.as_ref().map(|mx| adam::sum_squares(&mx.arch.vars, &mx.grads)),
        );
        if let Some(s) = mixer_sq {
            sum_sq += s;
        }
        let scale = td::clip_scale(sum_sq.sqrt(), cfg.grad_clip_norm);
        let h = Hyper { lr: cfg.lr, beta1: cfg.beta1, beta2: cfg.beta2, eps: cfg.eps };
        self.adam_step += 1;
        let step = self.adam_step;
        let (online, grads, m, v) = (&mut self.online.params, &self.grads, &mut self.m, &mut self.v);
        both(
            || adam::update(&h, step, online, grads, m, v, scale),
            || {
                if let Some(mx) = &mut self.mixer {
                    adam::update(&h, step, &mut mx.online, &mx.grads, &mut mx.m, &mut mx.v, scale);
                }
            },
        );
        let mean = |s: f64| (s / transitions as f64) as f32 as f64;
        let margin_mean = (weight as f64 * margin_sum / rows as f64) as f32 as f64;
        StepStats { loss: mean(loss) + margin_mean + distill, q_mean: mean(q_sum) }
    }
}

/// Adam's moments of the trainable `vars`, `m.<name>` and `v.<name>` in turn.
fn export_moments(vars: &[Var], m: &[f32], v: &[f32], out: &mut Vec<Buffer>) {
    for var in vars.iter().filter(|v| v.trainable) {
        for (kind, src) in [("m", m), ("v", v)] {
            let data = src[var.offset..var.offset + var.len()].to_vec();
            out.push(Buffer { name: format!("{kind}.{}", var.name), shape: var.shape.clone(), data });
        }
    }
}

/// Copies the buffer `name` of `from` into `dst`, checking its shape.
fn import_one(from: &[Buffer], name: &str, var: &Var, dst: &mut [f32]) -> std::result::Result<(), String> {
    let b = Buffer::find(from, name, &var.shape)?;
    dst[var.offset..var.offset + var.len()].copy_from_slice(&b.data);
    Ok(())
}

fn import_vars(
    vars: &[Var],
    from: &[Buffer],
    params: &mut [f32],
    stats: &mut [f32],
) -> std::result::Result<(), String> {
    for var in vars {
        import_one(from, &var.name, var, if var.trainable { &mut *params } else { &mut *stats })?;
    }
    Ok(())
}

fn import_moments(vars: &[Var], from: &[Buffer], m: &mut [f32], v: &mut [f32]) -> std::result::Result<(), String> {
    for var in vars.iter().filter(|v| v.trainable) {
        import_one(from, &format!("m.{}", var.name), var, m)?;
        import_one(from, &format!("v.{}", var.name), var, v)?;
    }
    Ok(())
}

impl QLearner for NativeLearner {
    fn q_values(&mut self, images: &[f32], vectors: &[f32], rows: usize) -> Vec<f32> {
        // Acting's passes are of a few rows: on the calling thread, without a hand-over.
        crate::net::native::tasks::serially(|| {
            let stats = Mode::Running(&self.online.stats);
            let q = self.arch.forward(&self.online.params, stats, images, vectors, rows, &mut self.act);
            q.expect("observations fit the network of their own config").to_vec()
        })
    }

    fn native_online(&self) -> Option<Weights> {
        Some(self.online.clone())
    }

    fn step(&mut self, b: &StepBatch<'_>, cfg: &StepConfig) -> StepStats {
        self.on_pool(|me| me.step_here(b, cfg))
    }

    fn sync_target(&mut self) {
        self.target.clone_from(&self.online);
        if let Some(mx) = &mut self.mixer {
            mx.target.clone_from(&mx.online);
        }
    }

    fn export(&self) -> UnitState {
        let (mut online, mut target, mut moments) = (Vec::new(), Vec::new(), Vec::new());
        online.extend(self.online.to_buffers(&self.arch));
        target.extend(self.target.to_buffers(&self.arch));
        export_moments(&self.arch.vars, &self.m, &self.v, &mut moments);
        if let Some(mx) = &self.mixer {
            online.extend(buffers(&mx.arch.vars, &mx.online, &[]));
            target.extend(buffers(&mx.arch.vars, &mx.target, &[]));
            export_moments(&mx.arch.vars, &mx.m, &mx.v, &mut moments);
        }
        UnitState { online, target, moments, adam_step: self.adam_step }
    }

    fn import(&mut self, s: &UnitState) -> std::result::Result<(), String> {
        let vars = &self.arch.vars;
        import_vars(vars, &s.online, &mut self.online.params, &mut self.online.stats)?;
        import_vars(vars, &s.target, &mut self.target.params, &mut self.target.stats)?;
        import_moments(vars, &s.moments, &mut self.m, &mut self.v)?;
        if let Some(mx) = &mut self.mixer {
            import_vars(&mx.arch.vars, &s.online, &mut mx.online, &mut [])?;
            import_vars(&mx.arch.vars, &s.target, &mut mx.target, &mut [])?;
            import_moments(&mx.arch.vars, &s.moments, &mut mx.m, &mut mx.v)?;
        }
        self.adam_step = s.adam_step;
        Ok(())
    }

    fn parameter_count(&self) -> usize {
        self.arch.n_params + self.mixer.as_ref().map_or(0, |m| m.arch.n_params)
    }
}

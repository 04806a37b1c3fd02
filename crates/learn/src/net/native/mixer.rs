//! QMIX's mixing network on flat buffers ([`crate::net::torch::mixer::QmixNet`]'s maths, variables and
//! names): for chosen Q-values `q [T, N]` and global states `s [T, S]`,
//!
//! ```text
//! W₁ = |hyper_w1(s)| [N, E]   b₁ = hyper_b1(s) [E]   w₂ = |hyper_w2(s)| [E]   V = value(s)
//! y  = ELU(q · W₁ + b₁) · w₂ + V
//! ```
//!
//! with `hyper_w1`, `hyper_w2` two-layer ReLU networks (hidden `mixer.hyper_hidden`), `hyper_b1`
//! one layer and `value` two layers of width `E = mixer.embed`. The backward pass gives the
//! gradient of every mixer parameter and of `q` (which flows into the agent network); the state
//! is data. With per-agent weights (`mixer.per_agent`) `hyper_w1` reads each UAV's row
//! `[pᵢ, g]` (its pose block and the pooled global part `g = [maps, mean_j p_j]`) and gives that
//! UAV's `W₁ⁱ [E]`, the other hypernetworks read `g`, and `N` is each call's. [`MixerArch`] lays the variables out in one flat buffer in sorted-name order, as
//! [`crate::net::torch::mixer::TeamMixer::named_variables`] lists them (`mixer.hyper_b1.bias`, …).
//!
//! The four hypernetworks read the state alone and own their variables, so on several threads
//! their passes run side by side ([`super::tasks::both`]), each computing what it computes alone.

use super::dense;
use super::tasks::both;
use crate::config::MixerConfig;
use crate::method::state::POSE_LEN;
use crate::net::arch::{Dense, Var};
use crate::net::mixer::{MixerLayer, MixerShape};

/// The layout of a QMIX mixer for `agents` UAVs and states of `state_len` floats: the layers of
/// its [`MixerShape`] in one flat buffer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MixerArch {
    /// UAVs mixed (`N`).
    pub agents: usize,
    /// Width of the ELU layer (`E`).
    pub embed: usize,
    /// State length (`S`; with per-agent weights, that of `agents` UAVs).
    pub state_len: usize,
    /// With per-agent weights: floats of the state's maps, before the pose blocks.
    pub per_agent: Option<usize>,
    /// `hyper_w1`'s two layers (`S → H → N·E`).
    pub w1: [Dense; 2],
    /// `hyper_b1` (`S → E`).
    pub b1: Dense,
    /// `hyper_w2`'s two layers (`S → H → E`).
    pub w2: [Dense; 2],
    /// `value`'s two layers (`S → E → 1`).
    pub value: [Dense; 2],
    /// Every variable, named `mixer.…`, sorted by name.
    pub vars: Vec<Var>,
    /// Scalars (all trainable).
    pub n_params: usize,
    /// The parameter ranges of `hyper_b1`, `hyper_w1`, `hyper_w2` and `value`, in that order:
    /// each hypernetwork's variables lie together (sorted names), apart from the others'.
    branches: [std::ops::Range<usize>; 4],
}

impl MixerArch {
    /// The layout of `QmixNet::new(cfg, agents, state_len, _)`.
    pub fn new(cfg: &MixerConfig, agents: usize, state_len: usize) -> Self {
        let shape = MixerShape::new(cfg, agents, state_len);
        let layers = shape.layers;
        let mut specs: Vec<(String, Vec<usize>)> = Vec::new();
        for MixerLayer { name, n_in, n_out, .. } in layers {
            specs.push((format!("mixer.{name}.weight"), vec![n_out, n_in]));
            specs.push((format!("mixer.{name}.bias"), vec![n_out]));
        }
        specs.sort();
        let mut n_params = 0;
        let vars: Vec<Var> = specs
            .into_iter()
            .map(|(name, shape)| {
                let offset = n_params;
                n_params += shape.iter().product::<usize>();
                Var { name, shape, offset, trainable: true }
            })
            .collect();
        let at = |name: String| vars.iter().find(|v| v.name == name).map(|v| v.offset).expect("listed above");
        let dense = |k: usize| {
            let MixerLayer { name, n_in, n_out, relu } = layers[k];
            Dense {
                n_in,
                n_out,
                weight: at(format!("mixer.{name}.weight")),
                bias: at(format!("mixer.{name}.bias")),
                relu,
            }
        };
        let (b1, w1, w2, value) = (dense(0), [dense(1), dense(2)], [dense(3), dense(4)], [dense(5), dense(6)]);
        let span = |ls: &[Dense]| {
            let lo = ls.iter().map(|d| d.weight.min(d.bias)).min().expect("a layer");
            let hi = ls.iter().map(|d| (d.weight + d.n_out * d.n_in).max(d.bias + d.n_out)).max().expect("a layer");
            lo..hi
        };
        let branches = [span(&[b1]), span(&w1), span(&w2), span(&value)];
        assert!(
            branches.windows(2).all(|w| w[0].end <= w[1].start) && branches[3].end <= n_params,
            "the mixer's hypernetworks lie apart in name order"
        );
        Self {
            agents,
            embed: shape.embed,
            state_len,
            per_agent: shape.per_agent,
            b1,
            w1,
            w2,
            value,
            vars,
            n_params,
            branches,
        }
    }

    /// UAVs mixed when the chosen Q-values of `t` transitions are `q_len` floats.
    fn agents_of(&self, q_len: usize, t: usize) -> usize {
        if self.per_agent.is_some() { q_len / t.max(1) } else { self.agents }
    }

    /// With per-agent weights: the pooled global part `g [T, maps + 5]` and the per-UAV rows
    /// `[T · N, maps + 10]` of states `s [T, maps + 5 N]` into `c`.
    fn pool_states(&self, maps: usize, s: &[f32], t: usize, n: usize, c: &mut MixerCache) {
        let width = maps + POSE_LEN * n;
        c.g.clear();
        c.x.clear();
        for st in s[..t * width].chunks_exact(width) {
            let start = c.g.len();
            c.g.extend_from_slice(&st[..maps]);
            for k in 0..POSE_LEN {
                let sum: f32 = (0..n).map(|i| st[maps + i * POSE_LEN + k]).sum();
                c.g.push(sum / n as f32);
            }
            for i in 0..n {
                c.x.extend_from_slice(&st[maps + i * POSE_LEN..maps + (i + 1) * POSE_LEN]);
                c.x.extend_from_slice(&c.g[start..start + maps + POSE_LEN]);
            }
        }
    }

    /// `y [T]` of `q [T, N]` in states `s [T, S]` under `params`; `c` keeps what
    /// [`Self::backward`] needs.
    pub fn forward<'c>(&self, params: &[f32], q: &[f32], s: &[f32], t: usize, c: &'c mut MixerCache) -> &'c [f32] {
        let e = self.embed;
        let n = self.agents_of(q.len(), t);
        c.t = t;
        c.q.clear();
        c.q.extend_from_slice(&q[..t * n]);
        let layer = |d: &Dense, x: &[f32], rows: usize, y: &mut Vec<f32>| {
            y.resize(rows * d.n_out, 0.0);
            dense::forward(d, params, x, rows, y);
        };
        if let Some(maps) = self.per_agent {
            self.pool_states(maps, s, t, n, c);
        }
        let (xw, xg, w_rows) = match self.per_agent {
            Some(_) => (&c.x[..], &c.g[..], t * n),
            None => (&s[..t * self.state_len], &s[..t * self.state_len], t),
        };
        // The four hypernetworks read the state alone: on several threads, side by side.
        let (h1, w1, b1, h2, w2, hv, v) = (&mut c.h1, &mut c.w1, &mut c.b1, &mut c.h2, &mut c.w2, &mut c.hv, &mut c.v);
        let w1_pass = || {
            layer(&self.w1[0], xw, w_rows, h1);
            layer(&self.w1[1], h1, w_rows, w1);
        };
        let w2_pass = || {
            layer(&self.w2[0], xg, t, h2);
            layer(&self.w2[1], h2, t, w2);
        };
        let value_pass = || {
            layer(&self.value[0], xg, t, hv);
            layer(&self.value[1], hv, t, v);
        };
        both(|| both(w1_pass, || layer(&self.b1, xg, t, b1)), || both(w2_pass, value_pass));
        c.pre.resize(t * e, 0.0);
        c.hidden.resize(t * e, 0.0);
        c.y.resize(t, 0.0);
        for b in 0..t {
            let (w1, qb) = (&c.w1[b * n * e..(b + 1) * n * e], &q[b * n..(b + 1) * n]);
            let mut y = 0.0f32;
            for k in 0..e {
                let mut pre = 0.0f32;
                for i in 0..n {
                    pre += qb[i] * w1[i * e + k].abs();
                }
                pre += c.b1[b * e + k];
                let h = if pre > 0.0 { pre } else { pre.exp_m1() };
                c.pre[b * e + k] = pre;
                c.hidden[b * e + k] = h;
                y += h * c.w2[b * e + k].abs();
            }
            c.y[b] = y + c.v[b];
        }
        &c.y[..t]
    }

    /// Every mixer parameter's gradient (into `grads`, overwritten) and the gradient of the
    /// chosen Q-values (into `dq [T, N]`) for the gradient `dy [T]` on the output of the last
    /// forward pass, whose states `s` are given again.
    #[allow(clippy::too_many_arguments)] // the mixer, its forward values and states, gradients in and out
    pub fn backward(
        &self,
        params: &[f32],
        c: &mut MixerCache,
        s: &[f32],
        dy: &[f32],
        grads: &mut [f32],
        dq: &mut [f32],
    ) {
        let (t, e) = (c.t, self.embed);
        let n = self.agents_of(c.q.len(), t);
        let sign = |x: f32| {
            if x > 0.0 {
                1.0
            } else if x < 0.0 {
                -1.0
            } else {
                0.0
            }
        };
        let (mut dw1, mut dw2, mut db1) = (vec![0.0f32; t * n * e], vec![0.0f32; t * e], vec![0.0f32; t * e]);
        for b in 0..t {
            let g = dy[b];
            for k in 0..e {
                let j = b * e + k;
                dw2[j] = g * c.hidden[j] * sign(c.w2[j]);
                let dpre = g * c.w2[j].abs() * if c.pre[j] > 0.0 { 1.0 } else { c.pre[j].exp() };
                db1[j] = dpre;
                for i in 0..n {
                    let w = c.w1[(b * n + i) * e + k];
                    dw1[(b * n + i) * e + k] = c.q[b * n + i] * dpre * sign(w);
                }
            }
            for i in 0..n {
                let w1 = &c.w1[(b * n + i) * e..(b * n + i + 1) * e];
                dq[b * n + i] = (0..e).map(|k| w1[k].abs() * db1[b * e + k]).sum();
            }
        }
        let mut dv: Vec<f32> = dy[..t].to_vec();
        let (xw, xg, w_rows) = match self.per_agent {
            Some(_) => (&c.x[..], &c.g[..], t * n),
            None => (&s[..t * self.state_len], &s[..t * self.state_len], t),
        };
        // Each hypernetwork's gradients are its own variables': on several threads, side by
        // side, each on its part of the parameters and gradients (offsets rebased).
        let [gb1, gw1, gw2, gv] = self.parts(params, grads);
        let two = |l: &[Dense; 2], x: &[f32], rows: usize, h: &[f32], out: &[f32], d_out: &mut [f32], g: Part| {
            let (l1, l0) = (g.rebase(&l[1]), g.rebase(&l[0]));
            let mut dh = vec![0.0f32; rows * l0.n_out];
            dense::backward(&l1, g.params, h, out, d_out, rows, g.grads, Some(&mut dh));
            dense::backward(&l0, g.params, x, h, &mut dh, rows, g.grads, None);
        };
        let (cw1, ch1, ch2, cw2, chv, cv, cb1) = (&c.w1, &c.h1, &c.h2, &c.w2, &c.hv, &c.v, &c.b1);
        let b1_pass = || dense::backward(&gb1.rebase(&self.b1), gb1.params, xg, cb1, &mut db1, t, gb1.grads, None);
        both(
            || {
                both(
                    || two(&self.w1, xw, w_rows, ch1, cw1, &mut dw1, gw1),
                    || two(&self.w2, xg, t, ch2, cw2, &mut dw2, gw2),
                )
            },
            || both(|| two(&self.value, xg, t, chv, cv, &mut dv, gv), b1_pass),
        );
    }

    /// The parts of the parameters and gradients of `hyper_b1`, `hyper_w1`, `hyper_w2` and
    /// `value`, in that order (`Self::branches`).
    fn parts<'a>(&self, params: &'a [f32], grads: &'a mut [f32]) -> [Part<'a>; 4] {
        let (mut rest, mut at) = (grads, 0);
        self.branches.clone().map(|r| {
            let (_, tail) = std::mem::take(&mut rest).split_at_mut(r.start - at);
            let (mine, tail) = tail.split_at_mut(r.len());
            (rest, at) = (tail, r.end);
            Part { offset: r.start, params: &params[r.clone()], grads: mine }
        })
    }
}

/// One hypernetwork's part of the mixer's parameters and gradients, from `offset` on.
struct Part<'a> {
    offset: usize,
    params: &'a [f32],
    grads: &'a mut [f32],
}

impl Part<'_> {
    /// Layer `d` with its offsets into this part.
    fn rebase(&self, d: &Dense) -> Dense {
        Dense { weight: d.weight - self.offset, bias: d.bias - self.offset, ..*d }
    }
}

/// The buffers of a mixer's passes.
#[derive(Debug, Default)]
pub struct MixerCache {
    t: usize,
    q: Vec<f32>,
    h1: Vec<f32>,
    w1: Vec<f32>,
    b1: Vec<f32>,
    h2: Vec<f32>,
    w2: Vec<f32>,
    hv: Vec<f32>,
    v: Vec<f32>,
    pre: Vec<f32>,
    hidden: Vec<f32>,
    y: Vec<f32>,
    /// With per-agent weights: the pooled global parts and the per-UAV rows.
    g: Vec<f32>,
    x: Vec<f32>,
}

//! The agent controller (PyMARL's term): how a method's network(s) turn a team's observations
//! into Q-values and greedy actions (paper Table 3, "Q evaluated as" and "greedy action").
//!
//! - **shared** (MSTA, VDN, QMIX): one network, applied to each UAV's own image and vector in
//!   one batched forward pass (one row per UAV); greedy actions per row;
//! - **per UAV** (INDI): network `i` for UAV `i`; in training each learner sees only its UAV;
//! - **joint** (JOINT): the N images stacked as channels and the N vector inputs concatenated
//!   into one row, `|A|^N` outputs; the greedy joint action is decoded
//!   ([`crate::method::joint`]).
//!
//! Acting and training feed the networks the same inputs, whatever computes them: the vector
//! inputs of [`crate::net::features::VectorInput::fill`] per UAV, which for JOINT, like the
//! images, are the per-UAV layout read with N times wider rows.

use firefront_sim::{Env, Observations};

use crate::backend::td;
use crate::method::spread::spread_actions;
use crate::method::{Agents, Method, joint};
use crate::net::features::VectorInput;

/// Greedy actions of every UAV of `env` from their rendered observations `obs`, for `method`
/// with its networks: `q_values(k, images, vectors, rows)` gives the Q-values (`[rows, outputs]`)
/// of `rows` input rows under network `k` (one, or one per UAV for INDI), batch norms in
/// inference mode. Each UAV takes its argmax, or with `spread` the rule of
/// [`crate::method::spread`]; JOINT decodes its joint argmax.
pub fn greedy_team(
    method: Method,
    spread: Option<u32>,
    input: &VectorInput,
    env: &Env,
    obs: &Observations,
    out: &mut [usize],
    mut q_values: impl FnMut(usize, &[f32], &[f32], usize) -> Vec<f32>,
) {
    let agents = env.agents();
    let shape = env.observation_shape();
    let (il, vl) = (shape.image_len(), shape.vector_len);
    let mut v = Vec::with_capacity(agents * input.len());
    input.fill(&obs.vectors[..agents * vl], vl, &env.believed_poses()[..agents], obs.reachable(), &mut v);
    let images = &obs.images[..agents * il];
    let q = match method.parts().agents {
        Agents::Shared => q_values(0, images, &v, agents),
        Agents::PerUav => {
            let w = v.len() / agents;
            (0..agents).flat_map(|a| q_values(a, &images[a * il..(a + 1) * il], &v[a * w..(a + 1) * w], 1)).collect()
        }
        Agents::Joint => {
            let q = q_values(0, images, &v, 1);
            joint::decode(td::first_argmax(&q), env.n_actions(), &mut out[..agents]);
            return;
        }
    };
    let n_actions = q.len() / agents;
    match spread {
        Some(radius) => spread_actions(&q, n_actions, env, radius, &mut out[..agents]),
        None => {
            for (o, row) in out[..agents].iter_mut().zip(q.chunks_exact(n_actions)) {
                *o = td::first_argmax(row);
            }
        }
    }
}

/// The actions of `batch` transitions of `agents` UAVs (`[batch · agents]`, UAV-minor) as the
/// network's output indices, appended to `out`: per UAV, or one joint action per transition.
pub fn output_actions(joint: bool, actions: &[i64], batch: usize, agents: usize, n_actions: usize, out: &mut Vec<i64>) {
    let actions = &actions[..batch * agents];
    if !joint {
        out.extend_from_slice(actions);
        return;
    }
    out.extend(actions.chunks_exact(agents).map(|a| {
        let a: Vec<usize> = a.iter().map(|&x| x as usize).collect();
        joint::encode(&a, n_actions) as i64
    }));
}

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

use crate::method::{Agents, Method, joint};
use crate::net::features::VectorInput;

/// Greedy actions of every UAV of `env` from their rendered observations `obs`, for `method`
/// with its networks: `greedy(k, images, vectors, rows, out)` writes the greedy output of each
/// of `rows` input rows under network `k` (one, or one per UAV for INDI), batch norms in
/// inference mode.
pub fn greedy_team(
    method: Method,
    input: &VectorInput,
    env: &Env,
    obs: &Observations,
    out: &mut [usize],
    mut greedy: impl FnMut(usize, &[f32], &[f32], usize, &mut [usize]),
) {
    let agents = env.agents();
    let shape = env.observation_shape();
    let (il, vl) = (shape.image_len(), shape.vector_len);
    let mut v = Vec::with_capacity(agents * input.len());
    input.fill(&obs.vectors[..agents * vl], vl, &env.poses()[..agents], obs.reachable(), &mut v);
    let images = &obs.images[..agents * il];
    match method.parts().agents {
        Agents::Shared => greedy(0, images, &v, agents, &mut out[..agents]),
        Agents::PerUav => {
            let w = v.len() / agents;
            for (a, o) in out.iter_mut().enumerate().take(agents) {
                let mut best = [0usize];
                greedy(a, &images[a * il..(a + 1) * il], &v[a * w..(a + 1) * w], 1, &mut best);
                *o = best[0];
            }
        }
        Agents::Joint => {
            let mut best = [0usize];
            greedy(0, images, &v, 1, &mut best);
            joint::decode(best[0], env.n_actions(), &mut out[..agents]);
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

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
//! [`NetInputs`] builds the network input of a batch of team observations for either layout, so
//! acting and training feed the network the same way.

use firefront_sim::{Env, Observations, Pose};
use tch::{Device, Tensor};

use crate::features::VectorInput;
use crate::method::{Agents, Method, joint};
use crate::network::QNetwork;

/// Network inputs for `rows` decisions: images `[rows, C', S, S]`, vectors `[rows, V']`.
pub struct NetInputs {
    /// Images.
    pub images: Tensor,
    /// Vectors.
    pub vectors: Tensor,
}

impl NetInputs {
    /// Inputs from `batch` observations of `agents` UAVs each: `images` holds
    /// `batch · agents` images of `image_len` floats, `env_vectors` as many environment vectors of
    /// `env_len` floats, `poses` as many poses. With `joint` the UAVs of one observation become one
    /// row; otherwise each UAV is a row.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        input: &VectorInput,
        joint: bool,
        batch: usize,
        agents: usize,
        images: &[f32],
        env_vectors: &[f32],
        env_len: usize,
        poses: &[Pose],
        net: &QNetwork,
    ) -> Self {
        let ns = net.shape();
        let rows = if joint { batch } else { batch * agents } as i64;
        let mut v = Vec::with_capacity(batch * agents * input.len());
        input.fill(&env_vectors[..batch * agents * env_len], env_len, &poses[..batch * agents], &mut v);
        // The stacked layout is the per-UAV layout read with N times wider rows.
        let images = Tensor::from_slice(&images[..rows as usize * ns.channels * ns.size * ns.size])
            .view([rows, ns.channels as i64, ns.size as i64, ns.size as i64])
            .to_device(net.device());
        let vectors = Tensor::from_slice(&v).view([rows, ns.vector_len as i64]).to_device(net.device());
        Self { images, vectors }
    }
}

/// Greedy actions of every UAV of `env` from their rendered observations `obs`, for `method`
/// with its networks `nets` (one, or one per UAV for INDI); batch norms in inference mode.
pub fn greedy_team(
    method: Method,
    nets: &[&QNetwork],
    input: &VectorInput,
    env: &Env,
    obs: &Observations,
    out: &mut [usize],
) {
    let agents = env.agents();
    let shape = env.observation_shape();
    let (il, vl) = (shape.image_len(), shape.vector_len);
    match method.parts().agents {
        Agents::Shared => {
            let x = NetInputs::new(input, false, 1, agents, &obs.images, &obs.vectors, vl, env.poses(), nets[0]);
            let best = argmax_rows(nets[0], &x);
            for (o, b) in out.iter_mut().zip(best) {
                *o = b as usize;
            }
        }
        Agents::PerUav => {
            for (a, o) in out.iter_mut().enumerate().take(agents) {
                let x = NetInputs::new(
                    input,
                    false,
                    1,
                    1,
                    &obs.images[a * il..(a + 1) * il],
                    &obs.vectors[a * vl..(a + 1) * vl],
                    vl,
                    &env.poses()[a..a + 1],
                    nets[a],
                );
                *o = argmax_rows(nets[a], &x)[0] as usize;
            }
        }
        Agents::Joint => {
            let x = NetInputs::new(input, true, 1, agents, &obs.images, &obs.vectors, vl, env.poses(), nets[0]);
            let best = argmax_rows(nets[0], &x)[0] as usize;
            joint::decode(best, env.n_actions(), &mut out[..agents]);
        }
    }
}

/// The argmax of each row's Q-values.
fn argmax_rows(net: &QNetwork, x: &NetInputs) -> Vec<i64> {
    let q = tch::no_grad(|| net.forward(&x.images, &x.vectors, false));
    Vec::try_from(q.argmax(1, false).to_device(Device::Cpu)).expect("argmax is a 1-d int64 tensor")
}

/// The actions of `batch` transitions of `agents` UAVs (`[batch · agents]`, UAV-minor) as the
/// network's output indices `[rows, 1]`: per UAV, or one joint action per transition.
pub fn action_indices(
    joint: bool,
    actions: &[i64],
    batch: usize,
    agents: usize,
    n_actions: usize,
    device: Device,
) -> Tensor {
    let idx: Vec<i64> = if joint {
        actions[..batch * agents]
            .chunks_exact(agents)
            .map(|a| {
                let a: Vec<usize> = a.iter().map(|&x| x as usize).collect();
                joint::encode(&a, n_actions) as i64
            })
            .collect()
    } else {
        actions[..batch * agents].to_vec()
    };
    let rows = idx.len() as i64;
    Tensor::from_slice(&idx).view([rows, 1]).to_device(device)
}

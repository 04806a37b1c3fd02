//! What the Q-network's vector input holds, built from the environment's vector observation.
//!
//! MSTA's network was trained alone, so it sees only the UAV's **own** part of the vector
//! observation (SPEC §5: `[φ]` for the fixed-wing, `[x, y]` for the multi-copter), whatever the
//! team size it is deployed in. With [`crate::config::NetworkConfig::pose_input`] (ours, off in
//! the paper preset) four pose features follow: `x / H − ½`, `y / W − ½`, `cos ψ`, `sin ψ`. The
//! paper's fixed-wing vector holds no position, and an off-map pixel looks like an unexplored
//! one, so without them the network cannot tell where the forest and its centre (where every
//! fire starts) lie until it has found the fire.

use firefront_sim::Pose;

use crate::config::TrainConfig;

/// Number of pose features appended with `pose_input`.
pub const POSE_FEATURES: usize = 4;

/// The layout of the network's vector input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VectorInput {
    /// Leading entries of the environment's per-UAV vector that the network sees.
    pub own_len: usize,
    /// Whether the pose features follow.
    pub pose_input: bool,
    height: f64,
    width: f64,
}

impl VectorInput {
    /// The layout of a run's network.
    pub fn new(cfg: &TrainConfig) -> Self {
        Self {
            own_len: cfg.method.network_vector_len(cfg.env.uav.kind),
            pose_input: cfg.network.pose_input,
            height: cfg.env.fire.height as f64,
            width: cfg.env.fire.width as f64,
        }
    }

    /// Length of the network's vector input.
    pub fn len(&self) -> usize {
        self.own_len + if self.pose_input { POSE_FEATURES } else { 0 }
    }

    /// Always false: the own part is never empty.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Appends the network inputs of every UAV to `out`: `env_vectors` holds one environment
    /// vector of `env_len` floats per UAV, `poses` their poses.
    pub fn fill(&self, env_vectors: &[f32], env_len: usize, poses: &[Pose], out: &mut Vec<f32>) {
        for (v, p) in env_vectors.chunks_exact(env_len).zip(poses) {
            out.extend_from_slice(&v[..self.own_len]);
            if self.pose_input {
                let (s, c) = p.psi.sin_cos();
                out.extend_from_slice(&[(p.x / self.height - 0.5) as f32, (p.y / self.width - 0.5) as f32, c as f32, s as f32]);
            }
        }
    }
}

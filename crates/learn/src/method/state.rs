//! The global state that QMIX's hypernetworks see ([`crate::method::qmix`]): what a central
//! trainer knows of a step and no single UAV's egocentric image shows.
//!
//! `[belief | coverage | poses]`: the team's belief map max-pooled and its coverage layer
//! (age / 255, 1 = never seen, as in the images) mean-pooled over `pool × pool` cells, north up
//! (`⌈H/pool⌉ × ⌈W/pool⌉` each; 2 × 25 × 25 for the paper's 100 × 100 forest and `pool = 4`),
//! then per UAV `x/H − ½, y/W − ½, cos ψ, sin ψ, φ` (heading north for the multi-copter, whose
//! drawn ψ steers nothing). It is computed from the same belief and ages the replay memory
//! rebuilds for rendering, so the state of a sampled transition is the state at that step.

use firefront_sim::belief::MAX_AGE;
use firefront_sim::{Env, Pose, UavKind};

/// Floats per UAV at the end of the state.
pub const POSE_LEN: usize = 5;

/// The shape of the global state of a forest and team.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateShape {
    /// Grid rows.
    pub height: usize,
    /// Grid columns.
    pub width: usize,
    /// Cells per side of a pooled state pixel.
    pub pool: usize,
    /// UAVs.
    pub agents: usize,
    /// UAV kind (what "heading" means).
    pub kind: UavKind,
}

impl StateShape {
    /// The global state of a run of `cfg`: its forest, `mixer.state_pool` and trained team.
    pub fn of_run(cfg: &crate::config::TrainConfig) -> Self {
        let env = &cfg.env;
        Self {
            height: env.fire.height,
            width: env.fire.width,
            pool: cfg.mixer.state_pool,
            agents: env.uav.agents,
            kind: env.uav.kind,
        }
    }

    /// Pooled rows and columns.
    pub fn side(&self) -> (usize, usize) {
        (self.height.div_ceil(self.pool), self.width.div_ceil(self.pool))
    }

    /// Floats in one state.
    pub fn len(&self) -> usize {
        let (r, c) = self.side();
        2 * r * c + POSE_LEN * self.agents
    }

    /// Always false.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Writes the state of `belief` (0/1 per cell), `age` (steps since measured, capped at
    /// [`MAX_AGE`]) and `poses` into `out` (`self.len()` floats).
    pub fn write(&self, belief: &[u8], age: &[u8], poses: &[Pose], out: &mut [f32]) {
        let (rows, cols) = self.side();
        let (h, w, p) = (self.height, self.width, self.pool);
        let plane = rows * cols;
        out[..2 * plane].fill(0.0);
        for i in 0..h {
            let r = i / p;
            for j in 0..w {
                let k = r * cols + j / p;
                let c = i * w + j;
                if belief[c] != 0 {
                    out[k] = 1.0;
                }
                out[plane + k] += age[c] as f32 / MAX_AGE as f32;
            }
        }
        // Cells per pooled pixel: p × p, fewer in the last row and column of pixels.
        for (k, v) in out[plane..2 * plane].iter_mut().enumerate() {
            let (r, c) = (k / cols, k % cols);
            let n = (p.min(h - r * p) * p.min(w - c * p)) as f32;
            *v /= n;
        }
        for (a, pose) in poses.iter().enumerate().take(self.agents) {
            let heading = match self.kind {
                UavKind::FixedWing => pose.psi,
                UavKind::MultiCopter => 0.0,
            };
            let (s, c) = heading.sin_cos();
            let o = 2 * plane + a * POSE_LEN;
            out[o..o + POSE_LEN].copy_from_slice(&[
                (pose.x / h as f64 - 0.5) as f32,
                (pose.y / w as f64 - 0.5) as f32,
                c as f32,
                s as f32,
                pose.phi as f32,
            ]);
        }
    }

    /// The state of `env` now (for tests and tools; training takes it from the replay memory).
    pub fn of_env(&self, env: &Env, out: &mut [f32]) {
        let map = env.belief_map();
        let mut age = vec![0u8; map.len()];
        map.ages_into(&mut age);
        self.write(map.belief(), &age, env.poses(), out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pooling_by_hand() {
        // A 3 × 4 forest pooled by 2: 2 × 2 state pixels, the last row of pixels half-filled.
        let shape = StateShape { height: 3, width: 4, pool: 2, agents: 1, kind: UavKind::MultiCopter };
        assert_eq!(shape.len(), 2 * 4 + 5);
        #[rustfmt::skip]
        let belief = [0, 0, 0, 1,
                      0, 0, 0, 0,
                      1, 0, 0, 0];
        #[rustfmt::skip]
        let age = [255, 255, 0, 0,
                   255, 255, 0, 255,
                   51, 255, 255, 255];
        let mut out = vec![9.0; shape.len()];
        shape.write(&belief, &age, &[Pose { x: 1.5, y: 1.0, psi: 1.0, phi: 0.0 }], &mut out);
        assert_eq!(&out[..4], &[0.0, 1.0, 1.0, 0.0]);
        let cov = [1.0, 0.25, 0.6, 1.0];
        for (o, w) in out[4..8].iter().zip(cov) {
            assert!((o - w).abs() < 1e-6, "{out:?}");
        }
        assert_eq!(&out[8..], &[0.0, -0.25, 1.0, 0.0, 0.0]);
    }
}

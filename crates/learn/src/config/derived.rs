//! Facts derived from a training config rather than written in it: the agent network's
//! architecture ([`crate::net::arch::Arch`], from the network section, the observation and the
//! method) and the run's parameter count, which validation bounds ([`MAX_PARAMETERS`]).

use super::TrainConfig;
use crate::error::Result;

/// Most parameters a network may have (2²⁷, 512 MiB of f32 per copy; the paper's has 0.34 M).
pub const MAX_PARAMETERS: u128 = 1 << 27;

impl TrainConfig {
    /// The layer description of this run's agent network ([`crate::net::arch::Arch`]: layers,
    /// shapes, parameter offsets and counts), or why the network cannot be built.
    pub fn arch(&self) -> Result<crate::net::arch::Arch> {
        let shape = crate::net::arch::NetShape::of_run(self, &crate::net::features::VectorInput::new(self));
        crate::net::arch::Arch::new(&self.network, shape)
    }

    /// The exact number of trainable scalars of this run: every agent network (INDI: one per
    /// UAV) and QMIX's mixer.
    pub fn parameter_count(&self) -> Result<u128> {
        let nets = self.method.networks(self.env.uav.agents) as u128;
        let mixer = match self.method.parts().mixer {
            crate::method::Mixer::Qmix => {
                let state = crate::method::state::StateShape::of_run(self).len();
                crate::net::native::MixerArch::new(&self.mixer, self.env.uav.agents, state).n_params as u128
            }
            _ => 0,
        };
        Ok(nets * self.arch()?.n_params as u128 + mixer)
    }
}

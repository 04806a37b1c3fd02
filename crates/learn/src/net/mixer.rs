//! QMIX's mixing network described once (as [`super::arch::Arch`] describes the agent network):
//! the widths of its hypernetworks for a config, a team and a state length, which libtorch's
//! `QmixNet` (`net/torch/mixer.rs`) and the native [`super::native::MixerArch`] both build.
//!
//! The hypernetworks read the global state `s [S]`; with per-agent weights (`mixer.per_agent`,
//! SPEC §9) `hyper_w1` reads each UAV's row `[pᵢ, g]` (its pose block and the pooled global part
//! `g = [maps, mean_j p_j]`) and gives that UAV's `W₁ⁱ [E]`, and the others read `g`.
//!
//! | layer | inputs | outputs | ReLU after |
//! |---|---|---|---|
//! | `hyper_b1` | `G` | `E` | no |
//! | `hyper_w1.0` | `W` | `H` | yes |
//! | `hyper_w1.1` | `H` | `N·E` (per-agent: `E`) | no |
//! | `hyper_w2.0` | `G` | `H` | yes |
//! | `hyper_w2.1` | `H` | `E` | no |
//! | `value.0` | `G` | `E` | yes |
//! | `value.1` | `E` | `1` | no |
//!
//! with `G = W = S` (per-agent: `G` = maps + one pose, `W` = maps + two poses).

use crate::config::MixerConfig;
use crate::method::state::POSE_LEN;

/// One layer of a hypernetwork: its name under `mixer.`, inputs, outputs, ReLU after it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MixerLayer {
    /// Name, e.g. `hyper_w1.0` (variables `mixer.hyper_w1.0.weight`, `.bias`).
    pub name: &'static str,
    /// Inputs.
    pub n_in: usize,
    /// Outputs.
    pub n_out: usize,
    /// Whether a ReLU follows.
    pub relu: bool,
}

/// The shape of a QMIX mixer for `agents` UAVs and states of `state_len` floats.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MixerShape {
    /// UAVs mixed (`N`; with per-agent weights the team the shape was made for, any team runs).
    pub agents: usize,
    /// Width of the ELU layer (`E`).
    pub embed: usize,
    /// State length (`S`).
    pub state_len: usize,
    /// With per-agent weights: floats of the state's maps, before the pose blocks.
    pub per_agent: Option<usize>,
    /// Inputs of `hyper_b1`, `hyper_w2` and `value` (`G`).
    pub global_in: usize,
    /// The layers, in the order of the table above.
    pub layers: [MixerLayer; 7],
}

impl MixerShape {
    /// The mixer of `cfg` for `agents` UAVs and states of `state_len` floats.
    pub fn new(cfg: &MixerConfig, agents: usize, state_len: usize) -> Self {
        let (h, e) = (cfg.hyper_hidden, cfg.embed);
        let per_agent = cfg.per_agent.then(|| state_len - POSE_LEN * agents);
        let (g, w1_in, w1_out) = match per_agent {
            Some(maps) => (maps + POSE_LEN, maps + 2 * POSE_LEN, e),
            None => (state_len, state_len, agents * e),
        };
        let l = |name, n_in, n_out, relu| MixerLayer { name, n_in, n_out, relu };
        Self {
            agents,
            embed: e,
            state_len,
            per_agent,
            global_in: g,
            layers: [
                l("hyper_b1", g, e, false),
                l("hyper_w1.0", w1_in, h, true),
                l("hyper_w1.1", h, w1_out, false),
                l("hyper_w2.0", g, h, true),
                l("hyper_w2.1", h, e, false),
                l("value.0", g, e, true),
                l("value.1", e, 1, false),
            ],
        }
    }

    /// The layer named `name`.
    pub fn layer(&self, name: &str) -> MixerLayer {
        *self.layers.iter().find(|l| l.name == name).expect("a layer of the mixer")
    }
}

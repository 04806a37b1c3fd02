//! The multi-agent methods of paper Table 3, and the only places where they differ.
//!
//! All four share one learner ([`crate::dqn`]): the same Q-network, replay memory, double-DQN
//! target and optimiser. Table 3 distinguishes them by
//!
//! | | MSTA | INDI | JOINT | VDN |
//! |---|---|---|---|---|
//! | UAVs while training | 1 | N | N | N |
//! | experience tuple | own obs, own action, reward | per UAV, own replay | joint obs, joint action | all UAVs' obs and actions, team reward |
//! | Q evaluated as | `Q(o, a)` | `Q_i(o_i, a_i)` | `Q(o_1..o_N, a_1..a_N)`, \|A\|^N outputs | `Σ_i Q(o_i, a_i)` |
//! | greedy action | per UAV, own net copy | per UAV, own net | argmax over joint actions | per UAV |
//!
//! Only **MSTA** is implemented. The others are accepted as names so that configs can say
//! them, and are refused by [`Method::check_implemented`] with a clear error rather than being
//! approximated.

use firefront_sim::EnvConfig;
use serde::{Deserialize, Serialize};
use tch::Tensor;

use crate::error::{LearnError, Result};

/// A multi-agent training method (paper Table 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Multiple Single-Trained Agents: train one UAV alone, deploy N copies of its network.
    Msta,
    /// Independent learners (not implemented yet).
    Indi,
    /// One network over the joint observation and joint action (not implemented yet).
    Joint,
    /// Value decomposition, `Q_tot = Σ_i Q_i` (not implemented yet).
    Vdn,
}

impl Method {
    /// The name used in configs.
    pub fn name(self) -> &'static str {
        match self {
            Method::Msta => "msta",
            Method::Indi => "indi",
            Method::Joint => "joint",
            Method::Vdn => "vdn",
        }
    }

    /// Refuses the methods that are not implemented yet.
    pub fn check_implemented(self) -> Result<()> {
        match self {
            Method::Msta => Ok(()),
            other => Err(LearnError::NotImplemented(other.name())),
        }
    }

    /// Checks that the training environment fits the method (MSTA trains one UAV alone).
    pub fn check_env(self, env: &EnvConfig) -> Result<()> {
        match self {
            Method::Msta if env.uav.agents != 1 => Err(LearnError::config(
                "env.uav.agents",
                format!("MSTA trains one UAV alone: must be 1, got {} (set train.eval_agents to deploy N copies)", env.uav.agents),
            )),
            _ => Ok(()),
        }
    }

    /// Length of the vector input of the network for a UAV of `kind` whose environment has
    /// `agents` UAVs. MSTA's network was trained alone, so it sees only the UAV's own part of
    /// the vector (`[φ]` for the fixed-wing, `[x, y]` for the multi-copter) whatever the team.
    pub fn network_vector_len(self, kind: firefront_sim::UavKind) -> usize {
        firefront_sim::observation::vector_len(kind, 1)
    }

    /// Combines the Q-values of the chosen actions, `[batch, agents]`, into the value the TD
    /// target is computed for, `[batch]`. MSTA has one agent: its own Q. (VDN will be
    /// `q_chosen.sum_dim_intlist(1, false, Kind::Float)`: the mixer is a sum.)
    pub fn mix(self, q_chosen: &Tensor) -> Tensor {
        match self {
            Method::Msta => q_chosen.select(1, 0),
            other => unreachable!("{} is refused by check_implemented before training starts", other.name()),
        }
    }
}

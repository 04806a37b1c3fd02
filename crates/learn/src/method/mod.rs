//! The multi-agent methods of paper Table 3 (and QMIX, the paper's §VIII next step), each a
//! pairing of small pieces on the one learner of [`crate::dqn`].
//!
//! | | MSTA | INDI | JOINT | VDN | QMIX |
//! |---|---|---|---|---|---|
//! | UAVs while training | 1 | N | N | N | N |
//! | agent controller ([`Agents`]) | one network | one network per UAV | one joint network | one shared network | one shared network |
//! | experience tuple ([`Replays`]) | own obs, own action, reward | per UAV, own replay | joint obs, joint action, team reward | all UAVs' obs and actions, team reward | as VDN, plus the global state |
//! | Q evaluated as ([`Mixer`]) | `Q(o, a)` | `Q_i(o_i, a_i)` | `Q(o_1..o_N, a_1..a_N)`, \|A\|^N outputs | `Σ_i Q(o_i, a_i)` | `mix_s(Q(o_1, a_1), …, Q(o_N, a_N))`, monotonic |
//! | greedy action | per UAV, own copy | per UAV, own network | argmax over joint actions, decoded | per UAV | per UAV |
//!
//! One file per method ([`msta`], [`indi`], [`joint`], [`vdn`], [`qmix`]) states its row as a
//! [`Parts`] value; [`controller`] is how the agent networks see a team and act ([`spread`],
//! ours: greedy actions that keep UAVs apart), [`state`] the global state QMIX's mixer sees;
//! everything else (network, double-DQN target, Adam, n-step replay, checkpoints) is shared.
//! PyMARL's split is the model: a method is an agent controller plus a
//! mixer plus the replay layout they need.

pub mod controller;
pub mod indi;
pub mod joint;
pub mod msta;
pub mod qmix;
pub mod spread;
pub mod state;
pub mod vdn;

use firefront_sim::{EnvConfig, UavKind};
use serde::{Deserialize, Serialize};

use crate::error::{LearnError, Result};

/// A multi-agent training method (paper Table 3; QMIX from its §VIII).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Multiple Single-Trained Agents: train one UAV alone, deploy N copies of its network.
    Msta,
    /// Independent learners: one network, target, optimiser and replay per UAV, team reward.
    Indi,
    /// One network over the joint observation with one output per joint action.
    Joint,
    /// Value decomposition: `Q_tot = Σ_i Q_i`, one shared network, trained on the team reward.
    Vdn,
    /// QMIX: VDN's sum replaced by a monotonic mixing network conditioned on the global state.
    Qmix,
}

/// Who computes the Q-values of a team (PyMARL's "agent controller").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Agents {
    /// One network applied to every UAV's own observation (MSTA, VDN, QMIX).
    Shared,
    /// One network per UAV, each trained by its own learner (INDI).
    PerUav,
    /// One network over the joint observation, `|A|^N` outputs (JOINT).
    Joint,
}

/// How the chosen Q-values of the UAVs become the value the TD target is computed for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mixer {
    /// A single value (one UAV, or one joint action): taken as it is.
    None,
    /// VDN: the sum over the UAVs.
    Sum,
    /// QMIX: a monotonic mixing network whose weights come from hypernetworks of the state.
    Qmix,
}

/// What each replay memory of a run holds and renders.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Replays {
    /// One memory of the team's steps, all UAVs' observations rendered on sampling.
    Team,
    /// One memory per UAV (no sharing), each rendering only its own UAV's observation.
    PerUav,
    /// One memory of the team's steps, rendering the observations and the global state.
    TeamWithState,
}

/// A method as its pieces: one row of Table 3.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Parts {
    /// Whether the training environment has one UAV (MSTA) or the whole team.
    pub trains_alone: bool,
    /// The agent controller.
    pub agents: Agents,
    /// The mixer.
    pub mixer: Mixer,
    /// The replay layout.
    pub replays: Replays,
    /// Whether a trained model serves any team size (one shared per-UAV network) or only the
    /// team it was trained with.
    pub any_team_size: bool,
}

impl Method {
    /// Every method, in the paper's order plus QMIX.
    pub const ALL: [Method; 5] = [Method::Msta, Method::Indi, Method::Joint, Method::Vdn, Method::Qmix];

    /// The name used in configs.
    pub fn name(self) -> &'static str {
        match self {
            Method::Msta => "msta",
            Method::Indi => "indi",
            Method::Joint => "joint",
            Method::Vdn => "vdn",
            Method::Qmix => "qmix",
        }
    }

    /// The method's row of Table 3.
    pub fn parts(self) -> Parts {
        match self {
            Method::Msta => msta::PARTS,
            Method::Indi => indi::PARTS,
            Method::Joint => joint::PARTS,
            Method::Vdn => vdn::PARTS,
            Method::Qmix => qmix::PARTS,
        }
    }

    /// Checks that the training environment fits the method: MSTA trains one UAV alone, the
    /// team methods at least two, JOINT's joint action space within [`joint::MAX_JOINT_ACTIONS`].
    pub fn check_env(self, env: &EnvConfig) -> Result<()> {
        let n = env.uav.agents;
        if self.parts().trains_alone {
            if n != 1 {
                return Err(LearnError::config(
                    "env.uav.agents",
                    format!("MSTA trains one UAV alone: must be 1, got {n} (set train.eval_agents to deploy N copies)"),
                ));
            }
            return Ok(());
        }
        if n < 2 {
            return Err(LearnError::config(
                "env.uav.agents",
                format!(
                    "{} trains the team together: needs at least 2 UAVs, got {n} (use msta for one UAV)",
                    self.name()
                ),
            ));
        }
        if self == Method::Joint {
            joint::check_team(env.uav.kind, n)?;
            joint::check_fixed_team(env)?;
        }
        Ok(())
    }

    /// Agent networks of a model trained with `agents` UAVs: one per UAV for INDI, else one.
    pub fn networks(self, agents: usize) -> usize {
        if self.parts().agents == Agents::PerUav { agents } else { 1 }
    }

    /// Other UAVs whose part of the vector observation the network sees: none for MSTA (it was
    /// trained alone), the rest of the trained team for the team methods.
    pub fn other_uavs_seen(self, agents: usize) -> usize {
        if self.parts().trains_alone { 0 } else { agents - 1 }
    }

    /// Whether a model trained with `trained` UAVs serves a team of `agents`; `Err` says why not.
    pub fn check_serves(self, trained: usize, agents: usize) -> Result<()> {
        if self.parts().any_team_size || trained == agents {
            return Ok(());
        }
        Err(LearnError::config(
            "agents",
            format!(
                "a {} model was trained for a team of {trained} UAVs and serves only that team size, not {agents} \
                 ({} has {})",
                self.name(),
                if self == Method::Indi { "INDI" } else { "JOINT" },
                if self == Method::Indi {
                    "one network per UAV"
                } else {
                    "one output per joint action of the trained team"
                },
            ),
        ))
    }

    /// The image channels and vector length of one network input and the network's outputs,
    /// given one UAV's image channels, network vector length and its UAV kind.
    pub fn network_io(self, kind: UavKind, agents: usize, channels: usize, vector_len: usize) -> (usize, usize, usize) {
        match self.parts().agents {
            Agents::Joint => (channels * agents, vector_len * agents, joint::joint_actions(kind.n_actions(), agents)),
            Agents::Shared | Agents::PerUav => (channels, vector_len, kind.n_actions()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_of_table_3() {
        // The methods differ only in these pieces.
        assert!(Method::Msta.parts().trains_alone);
        assert!(Method::ALL.iter().filter(|m| m.parts().trains_alone).count() == 1);
        assert_eq!(Method::Vdn.parts().mixer, Mixer::Sum);
        assert_eq!(Method::Qmix.parts().mixer, Mixer::Qmix);
        assert_eq!(Method::Indi.parts().replays, Replays::PerUav);
        assert_eq!(Method::Joint.parts().agents, Agents::Joint);
        let any: Vec<_> = Method::ALL.iter().filter(|m| m.parts().any_team_size).map(|m| m.name()).collect();
        assert_eq!(any, ["msta", "vdn", "qmix"]);
    }

    #[test]
    fn team_size_checks() {
        let mut env = EnvConfig::paper(UavKind::FixedWing, 3);
        Method::Vdn.check_env(&env).unwrap();
        assert!(Method::Msta.check_env(&env).unwrap_err().to_string().contains("env.uav.agents"));
        env.uav.agents = 1;
        assert!(Method::Vdn.check_env(&env).unwrap_err().to_string().contains("at least 2"));
        Method::Indi.check_serves(3, 3).unwrap();
        let e = Method::Indi.check_serves(3, 5).unwrap_err().to_string();
        assert!(e.contains("team of 3") && e.contains("not 5"), "{e}");
        Method::Vdn.check_serves(3, 7).unwrap();
    }
}

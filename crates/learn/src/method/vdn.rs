//! VDN, value decomposition networks (paper Table 3, SPEC §6): one network shared by all UAVs,
//! trained centrally on the team reward with `Q_tot(s, a) = Σ_i Q(o_i, a_i)`. The double-DQN
//! target is taken per UAV (each UAV's argmax under the online network, its value under the
//! target network) and summed: `y = r + γ^k Σ_i Q_target(o'_i, argmax_a Q_online(o'_i, a))`.
//! Acting is greedy per UAV. The network sees the team part of the vector observation (the
//! other UAVs, nearest first: [`crate::net::features`]), which is what lets two UAVs on one cell
//! tell themselves apart; with the nearest-first order the shared network serves any team size.

use super::{Agents, Mixer, Parts, Replays};

/// VDN's pieces.
pub const PARTS: Parts = Parts {
    trains_alone: false,
    agents: Agents::Shared,
    mixer: Mixer::Sum,
    replays: Replays::Team,
    any_team_size: true,
};

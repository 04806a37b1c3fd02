//! MSTA, Multiple Single-Trained Agents (paper Table 3, first column): one UAV is trained alone
//! on its own observation, action and reward; the team is N copies of its network, each acting
//! greedily on its own observation. Its network sees only the UAV's own part of the vector
//! observation (there was nobody else in training), so one model serves any team size.

use super::{Agents, Mixer, Parts, Replays};

/// MSTA's pieces.
pub const PARTS: Parts = Parts {
    trains_alone: true,
    agents: Agents::Shared,
    mixer: Mixer::None,
    replays: Replays::Team,
    any_team_size: true,
};

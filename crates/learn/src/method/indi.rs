//! INDI, independent learners (paper Table 3): N learners, one per UAV, each with its own
//! network, target network, optimiser and replay memory, sharing nothing but the environment
//! and the team reward. Learner `i` stores the team's steps in its own memory (its observation
//! is rendered from the team's shared belief) and samples only UAV `i`'s observations and
//! actions: from its point of view the other UAVs are part of a non-stationary environment,
//! which is the weakness the paper found. A model holds one network per UAV and serves only the
//! team size it was trained with.

use super::{Agents, Mixer, Parts, Replays};

/// INDI's pieces.
pub const PARTS: Parts = Parts {
    trains_alone: false,
    agents: Agents::PerUav,
    mixer: Mixer::None,
    replays: Replays::PerUav,
    any_team_size: false,
};

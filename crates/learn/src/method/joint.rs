//! JOINT (paper Table 3): one network over the joint observation — the N UAVs' images stacked
//! as channels, their vector inputs concatenated — with one output per joint action, `|A|^N`.
//! The greedy joint action is the argmax over all of them, decoded into per-UAV actions; the
//! target is the ordinary double-DQN target over joint actions. Joint action `j` encodes UAV
//! `i`'s action as the base-`|A|` digit `i` (UAV 0 least significant). The output layer grows
//! as `|A|^N`: teams beyond [`MAX_JOINT_ACTIONS`] joint actions are refused. A model serves only
//! the team size it was trained with.

use firefront_sim::{EnvConfig, UavKind};

use super::{Agents, Mixer, Parts, Replays};
use crate::error::{LearnError, Result};

/// JOINT's pieces.
pub const PARTS: Parts = Parts {
    trains_alone: false,
    agents: Agents::Joint,
    mixer: Mixer::None,
    replays: Replays::Team,
    any_team_size: false,
};

/// Largest joint action space JOINT accepts: 4096 outputs (12 fixed-wings with 2 actions each,
/// 6 multi-copters with 4). Beyond it the output layer outgrows the rest of the network and
/// almost every joint action is never tried.
pub const MAX_JOINT_ACTIONS: usize = 4096;

/// `n_actions^agents`, saturating.
pub fn joint_actions(n_actions: usize, agents: usize) -> usize {
    (0..agents).fold(1usize, |acc, _| acc.saturating_mul(n_actions))
}

/// Refuses a team whose joint action space exceeds [`MAX_JOINT_ACTIONS`], saying how large it
/// would be.
pub fn check_team(kind: UavKind, agents: usize) -> Result<()> {
    let a = kind.n_actions();
    let n = joint_actions(a, agents);
    if n > MAX_JOINT_ACTIONS {
        let shown = if n == usize::MAX { format!("{a}^{agents}") } else { format!("{a}^{agents} = {n}") };
        return Err(LearnError::config(
            "env.uav.agents",
            format!(
                "JOINT with {agents} {kind} UAVs would need {shown} joint actions (network outputs); the limit is {MAX_JOINT_ACTIONS}"
            ),
        ));
    }
    Ok(())
}

/// The joint action of per-UAV `actions` (each `< n_actions`).
pub fn encode(actions: &[usize], n_actions: usize) -> usize {
    actions.iter().rev().fold(0, |j, &a| j * n_actions + a)
}

/// Writes the per-UAV actions of joint action `joint` into `out`.
pub fn decode(mut joint: usize, n_actions: usize, out: &mut [usize]) {
    for a in out.iter_mut() {
        *a = joint % n_actions;
        joint /= n_actions;
    }
}

/// JOINT's one head chooses every UAV's action at once: it needs the whole team present at
/// every step, so it refuses a world with launches or losses (SPEC §10).
pub fn check_fixed_team(env: &EnvConfig) -> Result<()> {
    if let Some(key) = firefront_sim::roster::Roster::changing_key(&env.start, env.uav.loss_rate, env.uav.agents) {
        return Err(LearnError::config(
            format!("env.{key}"),
            "JOINT chooses the whole team's action with one head and needs every UAV present at every step: \
             it cannot act in a world with launches or losses (use VDN, QMIX, INDI or MSTA)",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoding_round_trips_for_every_joint_action() {
        for (a, n) in [(2usize, 3usize), (4, 3), (2, 12), (4, 1)] {
            let total = joint_actions(a, n);
            let mut seen = vec![false; total];
            let mut acts = vec![0usize; n];
            for (j, seen_j) in seen.iter_mut().enumerate() {
                decode(j, a, &mut acts);
                assert!(acts.iter().all(|&x| x < a));
                assert_eq!(encode(&acts, a), j);
                assert!(!*seen_j);
                *seen_j = true;
            }
        }
        // UAV 0 is the least significant digit.
        assert_eq!(encode(&[1, 0, 0], 4), 1);
        assert_eq!(encode(&[0, 0, 1], 4), 16);
    }

    #[test]
    fn too_large_teams_are_refused_with_their_size() {
        check_team(UavKind::MultiCopter, 6).unwrap();
        let e = check_team(UavKind::MultiCopter, 7).unwrap_err().to_string();
        assert!(e.contains("4^7 = 16384") && e.contains("4096"), "{e}");
        check_team(UavKind::FixedWing, 12).unwrap();
        let e = check_team(UavKind::FixedWing, 64).unwrap_err().to_string();
        assert!(e.contains("2^64"), "{e}");
    }
}

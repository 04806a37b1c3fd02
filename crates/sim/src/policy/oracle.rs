//! The `oracle` reference (SPEC §10, issue 32): the heuristic's rule ([`super::front`]) acting on
//! the truth instead of on maps and reports — what knowledge alone buys.
//!
//! Where the [`super::Heuristic`] takes the believed front of its own map, its believed pose and
//! the teammates it reaches, the oracle takes:
//!
//! - **the true front**: every cell truly burning now ([`Env::cell_states`]) with an 8-neighbour
//!   that is not (unburnt or burnt out), whatever was reported, so sensing errors and false
//!   flags do not exist for it;
//! - **true poses** ([`Env::poses`]): position error does not exist for it;
//! - **every present teammate**: targets are picked and crowd each other across the whole team,
//!   whatever the links (SPEC §8); absent UAVs ([`Env::present`]: not yet launched, lost) neither
//!   pick targets that count nor crowd anyone.
//!
//! **Age.** The rule weighs a front cell by its age, the steps since it was last covered. The
//! oracle's age is the *true* coverage age: the steps since the true footprint of a present UAV
//! last covered the cell, kept by the oracle itself from the true poses it sees every step
//! (cells never covered are 255 steps old, as on a map). That is what perfect knowledge of
//! recency buys. In the paper's world (and under any sensing or communication setting) it equals
//! the team map's coverage age ([`Env::belief_map`]); under position error the team map's ages
//! sit where the UAVs believed they were, the oracle's where they were.
//!
//! The oracle still flies: its UAVs have the same dynamics, action noise and wind drift as
//! everyone's, and its score is computed like every policy's, on the team's map (a policy
//! cannot change what the sensors report). It is a reference for the share of the score that
//! is lost to not knowing, not a bound on the best possible score: the rule itself is greedy.

use super::Policy;
use super::front::{FrontCell, find_front, pick_target, sight_and_centre, steer};
use crate::belief::MAX_AGE;
use crate::env::{Env, Observations};
use crate::error::EnvError;
use crate::sensing::for_each_span;
use crate::timeline::CellState;

/// Never covered: a step far enough in the past that every age computed from it is capped.
const NEVER: i64 = i64::MIN / 2;

/// The heuristic's rule on the truth. The fields are the heuristic's tuning (same defaults).
#[derive(Debug, Clone)]
pub struct Oracle {
    /// Factor by which a front cell near another UAV's target loses value.
    pub crowding_factor: f64,
    /// Heading error (radians) at which the fixed-wing asks for full bank.
    pub full_bank_error: f64,
    front: Vec<FrontCell>,
    targets: Vec<(f64, f64)>,
    /// Per cell, the UAV step in which a present UAV's true footprint last covered it.
    covered_at: Vec<i64>,
    /// The last UAV step whose footprints are in `covered_at` (−1 before the first).
    now: i64,
}

impl Default for Oracle {
    fn default() -> Self {
        let h = super::Heuristic::default();
        Self {
            crowding_factor: h.crowding_factor,
            full_bank_error: h.full_bank_error,
            front: Vec::new(),
            targets: Vec::new(),
            covered_at: Vec::new(),
            now: -1,
        }
    }
}

impl Oracle {
    /// Adds the true footprints of step `env.t() − 1` (the poses the UAVs measured from).
    fn cover(&mut self, env: &Env) {
        let cfg = env.config();
        let (h, w, r) = (cfg.fire.height, cfg.fire.width, cfg.sensor.d_sight);
        if self.covered_at.len() != h * w {
            self.covered_at = vec![NEVER; h * w];
        }
        let t = env.t() as i64 - 1;
        if t < 0 || t == self.now {
            return;
        }
        self.now = t;
        for (a, pose) in env.poses().iter().enumerate() {
            if !env.present(a) {
                continue;
            }
            for_each_span(pose.x, pose.y, r, h, w, |i, j0, j1| self.covered_at[i * w + j0..=i * w + j1].fill(t));
        }
    }

    /// The true coverage age of cell `c`, capped at [`MAX_AGE`].
    fn age(&self, c: usize) -> u32 {
        (self.now - self.covered_at[c]).clamp(0, MAX_AGE as i64) as u32
    }
}

impl Policy for Oracle {
    fn name(&self) -> String {
        "oracle".into()
    }

    fn reset(&mut self, env: &Env) -> Result<(), EnvError> {
        let cfg = &env.config().fire;
        self.covered_at.clear();
        self.covered_at.resize(cfg.height * cfg.width, NEVER);
        self.now = -1;
        Ok(())
    }

    fn act(&mut self, env: &Env, _obs: Option<&Observations>, actions: &mut [usize]) {
        self.cover(env);
        let (d_sight, centre) = sight_and_centre(env);
        let cfg = &env.config().fire;
        let state = env.cell_states();
        let mut front = std::mem::take(&mut self.front);
        find_front(cfg.height, cfg.width, |c| state[c] == CellState::Burning as u8, |c| self.age(c), &mut front);
        self.front = front;
        self.targets.clear();
        for (a, pose) in env.poses().iter().enumerate() {
            let present = env.present(a);
            let target = pick_target(&self.front, pose, d_sight, self.crowding_factor, centre, &self.targets, |b| {
                present && env.present(b)
            });
            self.targets.push(target);
        }
        for ((a, pose), target) in actions.iter_mut().zip(env.poses()).zip(&self.targets) {
            *a = steer(env, pose, *target, self.full_bank_error);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::EnvConfig;
    use crate::uav::UavKind;

    /// With exact localisation the oracle's true coverage age is the team map's, cell for cell
    /// and step for step, also when communication is restricted (team knowledge is the merge).
    #[test]
    fn true_coverage_age_is_the_team_maps_with_exact_localisation() {
        for (kind, range) in [(UavKind::FixedWing, f64::INFINITY), (UavKind::MultiCopter, 10.0)] {
            let mut cfg = EnvConfig::default();
            cfg.uav.kind = kind;
            cfg.uav.agents = 3;
            cfg.comm.range = range;
            let mut env = Env::new(cfg).unwrap();
            let mut oracle = Oracle::default();
            env.reset(7);
            oracle.reset(&env).unwrap();
            let mut actions = vec![0; 3];
            let mut covered = 0;
            while !env.is_over() {
                oracle.act(&env, None, &mut actions);
                let map = env.belief_map();
                for c in 0..map.len() {
                    assert_eq!(oracle.age(c), map.age(c), "{kind} cell {c} at step {}", env.t());
                    covered += (map.age(c) < MAX_AGE) as usize;
                }
                env.step(&actions).unwrap();
            }
            assert!(covered > 0, "the UAVs covered something");
        }
    }
}

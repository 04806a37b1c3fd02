//! The `heuristic` baseline: fly to the believed fire front and follow it.
//!
//! It uses only what the team knows, the shared belief and coverage map and the UAV poses, never
//! the true fire. Under restricted communication (SPEC §8) each UAV acts on its own map and
//! knows only the targets of the UAVs it reaches. Each step:
//!
//! 1. **Front.** The believed front is every cell flagged burning whose 8-neighbourhood holds a
//!    cell not flagged burning: where the fire can spread to next; a cell's age is its coverage
//!    age on the map. With an empty belief (before the fire is found) the only target is the
//!    grid centre, where every episode's fire starts.
//! 2. **Targets.** UAVs pick targets in index order, from their believed poses. A front cell
//!    `c` is worth `(age(c) + 1) / (dist(uav, c) + d_sight)`: stale front cells promise new
//!    burning cells, near ones are cheap to reach, the ratio is new information per step of
//!    flight. A cell within `2 · d_sight` of a target already taken by another UAV it reaches is
//!    worth a third, which spreads the team along the front instead of stacking it on one spot.
//! 3. **Steering.** Multi-copter: one cell along the axis with the larger offset to the target.
//!    Fixed-wing: a bank angle proportional to the heading error (full bank at 0.6 rad),
//!    approached 5° per step.
//!
//! The rule is written once, in [`super::front`], and shared with the [`super::Oracle`], which
//! applies it to the truth.

use super::Policy;
use super::front::{FrontCell, find_front, pick_target, sight_and_centre, steer};
use crate::env::{Env, Observations};

/// Front-following heuristic. The fields are its tuning; `Default` is what the README reports.
#[derive(Debug, Clone)]
pub struct Heuristic {
    /// Factor by which a front cell near another UAV's target loses value.
    pub crowding_factor: f64,
    /// Heading error (radians) at which the fixed-wing asks for full bank.
    pub full_bank_error: f64,
    front: Vec<FrontCell>,
    targets: Vec<(f64, f64)>,
}

impl Default for Heuristic {
    fn default() -> Self {
        Self { crowding_factor: 1.0 / 3.0, full_bank_error: 0.6, front: Vec::new(), targets: Vec::new() }
    }
}

impl Heuristic {
    /// The believed front on the map UAV `agent` acts on.
    fn find_front(&mut self, env: &Env, agent: usize) {
        let cfg = &env.config().fire;
        let map = env.map_of(agent);
        let b = map.belief();
        find_front(cfg.height, cfg.width, |c| b[c] != 0, |c| map.age(c), &mut self.front);
    }
}

impl Policy for Heuristic {
    fn name(&self) -> String {
        "heuristic".into()
    }

    fn act(&mut self, env: &Env, _obs: Option<&Observations>, actions: &mut [usize]) {
        let (d_sight, centre) = sight_and_centre(env);
        self.targets.clear();
        // The UAV whose map `front` was found on. With one shared map every UAV sees the same
        // front; with relay, so do the UAVs of one connected component (their maps merged alike).
        let mut found_on = 0;
        let relay = env.config().comm.relay;
        for (a, pose) in env.believed_poses().iter().enumerate() {
            if a == 0 || (env.is_restricted() && !(relay && env.reaches(a, found_on))) {
                self.find_front(env, a);
                found_on = a;
            }
            let target = pick_target(&self.front, pose, d_sight, self.crowding_factor, centre, &self.targets, |b| {
                env.reaches(a, b)
            });
            self.targets.push(target);
        }
        for ((a, pose), target) in actions.iter_mut().zip(env.believed_poses()).zip(&self.targets) {
            *a = steer(env, pose, *target, self.full_bank_error);
        }
    }
}

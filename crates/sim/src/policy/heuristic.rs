//! The `heuristic` baseline: fly to the believed fire front and follow it.
//!
//! It uses only what the team knows, the shared belief and coverage map and the UAV poses, never
//! the true fire. Under restricted communication (SPEC §8) each UAV acts on its own map and
//! knows only the targets of the UAVs it reaches. Each step:
//!
//! 1. **Front.** The believed front is every cell flagged burning whose 8-neighbourhood holds a
//!    cell not flagged burning: where the fire can spread to next. With an empty belief (before
//!    the fire is found) the only target is the grid centre, where every episode's fire starts.
//! 2. **Targets.** UAVs pick targets in index order. A front cell `c` is worth
//!    `(age(c) + 1) / (dist(uav, c) + d_sight)`: stale front cells promise new burning cells,
//!    near ones are cheap to reach, the ratio is new information per step of flight. A cell
//!    within `2 · d_sight` of a target already taken by another UAV is worth a third, which
//!    spreads the team along the front instead of stacking it on one spot.
//! 3. **Steering.** Multi-copter: one cell along the axis with the larger offset to the target.
//!    Fixed-wing: a bank angle proportional to the heading error (full bank at 0.6 rad),
//!    approached 5° per step.

use std::f64::consts::PI;

use super::Policy;
use crate::env::{Env, Observations};
use crate::uav::{UavKind, wrap_angle};

/// Front-following heuristic. The fields are its tuning; `Default` is what the README reports.
#[derive(Debug, Clone)]
pub struct Heuristic {
    /// Factor by which a front cell near another UAV's target loses value.
    pub crowding_factor: f64,
    /// Heading error (radians) at which the fixed-wing asks for full bank.
    pub full_bank_error: f64,
    front: Vec<(usize, usize, u32)>,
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
        self.front.clear();
        let cfg = &env.config().fire;
        let (h, w) = (cfg.height, cfg.width);
        let map = env.map_of(agent);
        let b = map.belief();
        for i in 0..h {
            for j in 0..w {
                let c = i * w + j;
                if b[c] == 0 {
                    continue;
                }
                let edge = (i.saturating_sub(1)..=(i + 1).min(h - 1))
                    .any(|n| (j.saturating_sub(1)..=(j + 1).min(w - 1)).any(|m| b[n * w + m] == 0));
                if edge {
                    self.front.push((i, j, map.age(c)));
                }
            }
        }
    }
}

impl Policy for Heuristic {
    fn name(&self) -> String {
        "heuristic".into()
    }

    fn act(&mut self, env: &Env, _obs: Option<&Observations>, actions: &mut [usize]) {
        let cfg = env.config();
        let d_sight = cfg.sensor.d_sight.max(1.0);
        let centre = (cfg.fire.height as f64 / 2.0, cfg.fire.width as f64 / 2.0);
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
            let mut best = (f64::NEG_INFINITY, centre);
            for &(i, j, age) in &self.front {
                let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
                let dist = (x - pose.x).hypot(y - pose.y);
                let mut value = (age as f64 + 1.0) / (dist + d_sight);
                let taken =
                    |(b, t): (usize, &(f64, f64))| env.reaches(a, b) && (t.0 - x).hypot(t.1 - y) < 2.0 * d_sight;
                if self.targets.iter().enumerate().any(taken) {
                    value *= self.crowding_factor;
                }
                if value > best.0 {
                    best = (value, (x, y));
                }
            }
            self.targets.push(best.1);
        }
        let bank_max = env.dynamics().bank_max();
        for ((a, pose), target) in actions.iter_mut().zip(env.believed_poses()).zip(&self.targets) {
            let (dx, dy) = (target.0 - pose.x, target.1 - pose.y);
            *a = match env.kind() {
                UavKind::MultiCopter => {
                    if dx.abs() >= dy.abs() {
                        if dx >= 0.0 { 0 } else { 2 }
                    } else if dy >= 0.0 {
                        1
                    } else {
                        3
                    }
                }
                UavKind::FixedWing => {
                    let error = wrap_angle(dy.atan2(dx) - pose.psi);
                    let wanted = (error / self.full_bank_error).clamp(-1.0, 1.0) * bank_max;
                    // Within half a bank step of the wanted angle, alternate to hold it.
                    if (wanted - pose.phi).abs() < 2.5 * PI / 180.0 {
                        env.t() % 2
                    } else if wanted > pose.phi {
                        1
                    } else {
                        0
                    }
                }
            };
        }
    }
}

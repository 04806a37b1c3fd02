//! The `still` baseline: each UAV holds where it is as well as its model allows.

use super::Policy;
use crate::env::{Env, Observations};
use crate::uav::UavKind;

/// Multi-copter: alternates north and south, so it stays on (or next to) its start cell.
/// Fixed-wing: steers its bank angle back to 0, alternating the side when level, so it flies
/// (nearly) straight.
#[derive(Debug, Clone, Copy, Default)]
pub struct Still;

impl Policy for Still {
    fn name(&self) -> String {
        "still".into()
    }

    fn act(&mut self, env: &Env, _obs: Option<&Observations>, actions: &mut [usize]) {
        let parity = env.t() % 2;
        for (a, pose) in actions.iter_mut().zip(env.poses()) {
            *a = match env.kind() {
                UavKind::MultiCopter => 2 * parity,
                UavKind::FixedWing if pose.phi > 1e-9 => 0,
                UavKind::FixedWing if pose.phi < -1e-9 => 1,
                UavKind::FixedWing => parity,
            };
        }
    }
}

//! Policies: what decides each UAV's action. One trait for the non-learned baselines here and
//! the learned Q-network policies of the learner crate.
//!
//! - [`Still`]: hold position (multi-copter oscillates north/south around its start cell;
//!   fixed-wing keeps its wings level and flies straight on).
//! - [`RandomPolicy`]: uniform random actions, from the episode's policy stream.
//! - [`Heuristic`]: fly to the believed fire front and follow it (see its docs).
//! - [`Oracle`]: the heuristic's rule on the truth (true front, true poses, every teammate): a
//!   perfect-information reference (SPEC §10). The rule both realise is written once, in `front`.

mod front;
mod heuristic;
mod oracle;
mod random;
mod still;

pub use heuristic::Heuristic;
pub use oracle::Oracle;
pub use random::RandomPolicy;
pub use still::Still;

use crate::env::{Env, Observations};
use crate::error::EnvError;

/// Chooses a joint action from what the team knows.
pub trait Policy: Send {
    /// A short name for reports.
    fn name(&self) -> String;

    /// Whether [`Policy::act`] needs the rendered observations (learned policies do).
    fn needs_observations(&self) -> bool {
        false
    }

    /// Called after every `reset` of the environment; `Err`
    /// ([`EnvError::PolicyMismatch`]) where the policy cannot act in it.
    fn reset(&mut self, _env: &Env) -> Result<(), EnvError> {
        Ok(())
    }

    /// Writes one action per UAV into `actions`. `obs` holds every UAV's observation of the
    /// current state when [`Policy::needs_observations`] is true (or the caller renders anyway).
    fn act(&mut self, env: &Env, obs: Option<&Observations>, actions: &mut [usize]);
}

/// The names `firefront eval --policy` accepts for the built-in policies.
pub const BUILTIN: [&str; 4] = ["still", "random", "heuristic", "oracle"];

/// A built-in policy by name, or `None` for an unknown name.
pub fn builtin(name: &str) -> Option<Box<dyn Policy>> {
    match name {
        "still" => Some(Box::new(Still)),
        "random" => Some(Box::new(RandomPolicy::default())),
        "heuristic" => Some(Box::new(Heuristic::default())),
        "oracle" => Some(Box::new(Oracle::default())),
        _ => None,
    }
}

//! The `random` baseline: uniform random actions.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::Policy;
use crate::env::{Env, Observations};
use crate::error::EnvError;
use crate::seeds;

/// Uniform random actions, drawn from the episode seed's policy stream so that an episode
/// replays exactly.
#[derive(Debug, Clone)]
pub struct RandomPolicy {
    rng: ChaCha8Rng,
}

impl Default for RandomPolicy {
    fn default() -> Self {
        Self { rng: seeds::stream(0, seeds::POLICY_STREAM) }
    }
}

impl Policy for RandomPolicy {
    fn name(&self) -> String {
        "random".into()
    }

    fn reset(&mut self, env: &Env) -> Result<(), EnvError> {
        self.rng = seeds::stream(env.seed(), seeds::POLICY_STREAM);
        Ok(())
    }

    fn act(&mut self, env: &Env, _obs: Option<&Observations>, actions: &mut [usize]) {
        let n = env.n_actions();
        for a in actions.iter_mut() {
            *a = self.rng.random_range(0..n);
        }
    }
}

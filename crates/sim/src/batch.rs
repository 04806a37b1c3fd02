//! A batch of independent environments stepped in parallel with rayon.
//!
//! Each environment owns its state and random streams, so the results are the same, bit for
//! bit, whatever the number of threads. Actions and observations are flat, environment-major
//! buffers owned by the caller: `actions[e * agents + a]`, and images/vectors as in
//! [`Observations`] with one block per environment.

use rayon::prelude::*;

use crate::config::EnvConfig;
use crate::env::{Env, Observations, StepInfo};
use crate::error::EnvError;
use crate::observation::ObservationShape;

/// `n` environments of one config.
pub struct EnvBatch {
    envs: Vec<Env>,
    pool: rayon::ThreadPool,
}

impl EnvBatch {
    /// `n ≥ 1` environments on a pool of `threads` threads (0: one per core).
    pub fn new(cfg: EnvConfig, n: usize, threads: usize) -> Result<Self, EnvError> {
        if n == 0 {
            return Err(EnvError::Config(crate::ConfigError::Invalid {
                key: "batch.envs".into(),
                why: "a batch needs at least one environment".into(),
            }));
        }
        let env = Env::new(cfg)?;
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| {
            EnvError::Config(crate::ConfigError::Invalid { key: "batch.threads".into(), why: e.to_string() })
        })?;
        Ok(Self { envs: vec![env; n], pool })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Always false: a batch has at least one environment.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The environments.
    pub fn envs(&self) -> &[Env] {
        &self.envs
    }

    /// Mutable access to one environment.
    pub fn env_mut(&mut self, e: usize) -> &mut Env {
        &mut self.envs[e]
    }

    /// Shapes of one UAV's observation.
    pub fn observation_shape(&self) -> ObservationShape {
        self.envs[0].observation_shape()
    }

    /// Team size.
    pub fn agents(&self) -> usize {
        self.envs[0].agents()
    }

    /// Buffers for the observations of every UAV of every environment.
    pub fn observation_buffers(&self) -> Observations {
        Observations::new(self.observation_shape(), self.agents() * self.len())
    }

    /// Resets environment `e` with seed `seeds[e]`.
    pub fn reset(&mut self, seeds: &[u64]) -> Result<(), EnvError> {
        if seeds.len() != self.envs.len() {
            return Err(EnvError::ActionCount { expected: self.envs.len(), got: seeds.len() });
        }
        let envs = &mut self.envs;
        self.pool.install(|| envs.par_iter_mut().zip(seeds).for_each(|(env, &s)| env.reset(s)));
        Ok(())
    }

    /// Steps every environment with its block of `actions`; renders observations into `obs`
    /// when given, with the presence flags of the teammate blocks of every environment in order
    /// ([`Observations::reachable`]). Checks every input before stepping any environment.
    pub fn step(
        &mut self,
        actions: &[usize],
        obs: Option<&mut Observations>,
        infos: &mut Vec<StepInfo>,
    ) -> Result<(), EnvError> {
        match obs {
            Some(o) => {
                self.step_slices(actions, Some((&mut o.images[..], &mut o.vectors[..])), infos)?;
                o.set_reachable(self.envs.iter().map(Env::reachable));
                Ok(())
            }
            None => self.step_slices(actions, None, infos),
        }
    }

    /// [`Self::step`] rendering into any `(images, vectors)` buffers laid out as
    /// [`Observations`] (e.g. memory owned by NumPy arrays, so that the Python package renders
    /// without a copy).
    pub fn step_slices(
        &mut self,
        actions: &[usize],
        obs: Option<(&mut [f32], &mut [f32])>,
        infos: &mut Vec<StepInfo>,
    ) -> Result<(), EnvError> {
        let a = self.agents();
        if actions.len() != a * self.envs.len() {
            return Err(EnvError::ActionCount { expected: a * self.envs.len(), got: actions.len() });
        }
        for (env, act) in self.envs.iter().zip(actions.chunks(a)) {
            env.check_actions(act)?;
        }
        let shape = self.observation_shape();
        let (il, vl) = (a * shape.image_len(), a * shape.vector_len);
        if let Some((images, vectors)) = &obs {
            let n = self.envs.len();
            if images.len() != n * il {
                return Err(EnvError::BufferSize { name: "images", expected: n * il, got: images.len() });
            }
            if vectors.len() != n * vl {
                return Err(EnvError::BufferSize { name: "vectors", expected: n * vl, got: vectors.len() });
            }
        }
        infos.clear();
        infos.resize(
            self.envs.len(),
            StepInfo {
                t: 0,
                reward: 0,
                burning: 0,
                missed: 0,
                fire_miss: 0.0,
                own_fire_miss: 0.0,
                false_flags: 0.0,
                truncated: false,
            },
        );
        let envs = &mut self.envs;
        self.pool.install(|| match obs {
            Some((images, vectors)) => envs
                .par_iter_mut()
                .zip(actions.par_chunks(a))
                .zip(images.par_chunks_mut(il).zip(vectors.par_chunks_mut(vl)))
                .zip(infos.par_iter_mut())
                .for_each(|(((env, act), (img, vec)), info)| {
                    *info = env.step(act).expect("actions checked above");
                    env.observe_into(img, vec);
                }),
            None => envs.par_iter_mut().zip(actions.par_chunks(a)).zip(infos.par_iter_mut()).for_each(
                |((env, act), info)| {
                    *info = env.step(act).expect("actions checked above");
                },
            ),
        });
        Ok(())
    }
}

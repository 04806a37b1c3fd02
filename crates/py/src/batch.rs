//! [`Batch`]: many environments of one config stepped in parallel in Rust
//! (`firefront_sim::EnvBatch`, rayon), the engine of the Gymnasium vector environment.
//!
//! Arrays are environment-major: actions `num_envs · agents` (environment `e`, UAV `a` at
//! `e · agents + a`), images `num_envs × agents × channels × size × size`, vectors
//! `num_envs × agents × vector_len`. Observations are rendered straight into NumPy arrays with
//! the GIL released, recycling arrays Python has dropped (see [`crate::pool`]).

use firefront_sim::{EnvBatch, EnvError, StepInfo};
use numpy::ndarray::{Ix3, Ix5};
use numpy::{PyArray1, PyArray2, PyArray3, PyArray5, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::pool::ObsPool;
use crate::simulator::actions_from;
use crate::{config, value_error};

/// Batch observations: `(images, vectors)`.
pub type BatchObs<'py> = (Bound<'py, PyArray5<f32>>, Bound<'py, PyArray3<f32>>);

/// What `Batch.step` returns: images, vectors, and the step's [`BatchStats`].
pub type BatchStepOut<'py> = (Bound<'py, PyArray5<f32>>, Bound<'py, PyArray3<f32>>, BatchStats<'py>);

/// Per environment the team reward, fire miss `M_t`, `burning_t`, `missed_t`, truncated and
/// the score so far, then the step index `t` (the same in every environment: they run in
/// lockstep), then per environment the own-map fire miss and own-map score so far (SPEC §8),
/// the step's false flags and their mean so far (SPEC §10).
pub type BatchStats<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<u32>>,
    Bound<'py, PyArray1<u32>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<f64>>,
    usize,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

/// `num_envs` environments of one config on a pool of `threads` threads (0: one per core).
#[pyclass(module = "firefront._firefront")]
pub struct Batch {
    batch: EnvBatch,
    obs: ObsPool<Ix5, Ix3>,
}

impl Batch {
    /// Batch observation arrays fresh to Python, filled by `fill(batch, images, vectors)`
    /// without the GIL.
    fn observe_fresh<'py>(
        &mut self,
        py: Python<'py>,
        fill: impl Send + FnOnce(&mut EnvBatch, &mut [f32], &mut [f32]) -> Result<(), EnvError>,
    ) -> PyResult<BatchObs<'py>> {
        let batch = &mut self.batch;
        let (images, vectors, out) = self.obs.fill(py, |is, vs| fill(batch, is, vs));
        out.map_err(value_error)?;
        Ok((images, vectors))
    }
}

#[pymethods]
impl Batch {
    /// Builds `num_envs ≥ 1` environments of `config_json` (overrides of the paper preset).
    #[new]
    fn new(config_json: &str, num_envs: usize, threads: usize) -> PyResult<Self> {
        let batch = EnvBatch::new(config::parse(config_json)?, num_envs, threads).map_err(value_error)?;
        let (s, n) = (batch.observation_shape(), batch.agents());
        let obs = ObsPool::new([num_envs, n, s.channels, s.size, s.size], [num_envs, n, s.vector_len]);
        Ok(Self { batch, obs })
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.batch.len()
    }

    /// Team size of each environment.
    #[getter]
    fn agents(&self) -> usize {
        self.batch.agents()
    }

    /// Actions per UAV.
    #[getter]
    fn n_actions(&self) -> usize {
        self.batch.envs()[0].n_actions()
    }

    /// `(channels, size, vector_len)` of one UAV's observation.
    #[getter]
    fn observation_shape(&self) -> (usize, usize, usize) {
        let s = self.batch.observation_shape();
        (s.channels, s.size, s.vector_len)
    }

    /// The full config in use, as JSON `{section: {field: value}}`.
    fn config_json(&self) -> String {
        config::to_json(self.batch.envs()[0].config())
    }

    /// Resets environment `e` with `seeds[e]`; returns the first observations.
    fn reset<'py>(&mut self, py: Python<'py>, seeds: Vec<u64>) -> PyResult<BatchObs<'py>> {
        self.observe_fresh(py, |batch, is, vs| {
            batch.reset(&seeds)?;
            let n = batch.len();
            for (e, (img, vec)) in is.chunks_mut(is.len() / n).zip(vs.chunks_mut(vs.len() / n)).enumerate() {
                batch.env_mut(e).observe_slices(img, vec)?;
            }
            Ok(())
        })
    }

    /// One UAV step in every environment; `actions` as in the module docs.
    fn step<'py>(&mut self, py: Python<'py>, actions: PyReadonlyArray1<'py, i64>) -> PyResult<BatchStepOut<'py>> {
        let a = self.batch.agents();
        let kind = self.batch.envs()[0].kind();
        let flat: Vec<i64> = actions.as_array().iter().copied().collect();
        let actions = actions_from(&flat, kind, |i| format!("UAV {} of environment {}", i % a, i / a))?;
        let mut infos = Vec::with_capacity(self.batch.len());
        let (images, vectors) =
            self.observe_fresh(py, |batch, is, vs| batch.step_slices(&actions, Some((is, vs)), &mut infos))?;
        let column = |f: fn(&StepInfo) -> f64| PyArray1::from_iter(py, infos.iter().map(f));
        let scores = PyArray1::from_iter(py, self.batch.envs().iter().map(|e| e.score()));
        let envs = self.batch.envs();
        Ok((
            images,
            vectors,
            (
                column(|i| i.reward as f64),
                column(|i| i.fire_miss),
                PyArray1::from_iter(py, infos.iter().map(|i| i.burning)),
                PyArray1::from_iter(py, infos.iter().map(|i| i.missed)),
                PyArray1::from_iter(py, infos.iter().map(|i| i.truncated)),
                scores,
                infos[0].t,
                column(|i| i.own_fire_miss),
                PyArray1::from_iter(py, envs.iter().map(|e| e.own_score())),
                column(|i| i.false_flags),
                PyArray1::from_iter(py, envs.iter().map(|e| e.false_flags())),
            ),
        ))
    }

    /// `num_envs × agents` flags: which UAVs are present now (SPEC §10: launched and not lost),
    /// i.e. act in the next step; `None` in a world where no UAV can be absent.
    fn presence<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<bool>>> {
        let envs = self.batch.envs();
        if !envs.iter().any(|e| e.team_changes()) {
            return None;
        }
        let n = self.batch.agents();
        let flat: Vec<bool> = envs.iter().flat_map(|e| (0..n).map(|a| e.present(a))).collect();
        Some(PyArray1::from_vec(py, flat).reshape([envs.len(), n]).expect("num_envs × agents flags"))
    }

    /// Under restricted communication, `num_envs × agents × (agents − 1)` flags: whether each
    /// UAV reaches each other UAV (as `Simulator.reachable`); `None` with perfect communication.
    fn reachable<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray3<bool>>> {
        let (e, n) = (self.batch.len(), self.batch.agents());
        let envs = self.batch.envs();
        envs[0].reachable()?;
        let flat: Vec<bool> = envs.iter().flat_map(|env| env.reachable().unwrap_or_default().iter().copied()).collect();
        Some(PyArray1::from_vec(py, flat).reshape([e, n, n - 1]).expect("num_envs × agents × (agents − 1) flags"))
    }
}

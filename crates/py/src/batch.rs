//! [`Batch`]: many environments of one config stepped in parallel in Rust
//! (`firefront_sim::EnvBatch`, rayon), the engine of the Gymnasium vector environment.
//!
//! Arrays are environment-major: actions `num_envs · agents` (environment `e`, UAV `a` at
//! `e · agents + a`), images `num_envs × agents × channels × size × size`, vectors
//! `num_envs × agents × vector_len`. Observations are rendered straight into fresh NumPy arrays
//! with the GIL released.

use firefront_sim::{EnvBatch, StepInfo};
use numpy::{PyArray1, PyArray3, PyArray5, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::simulator::actions_from;
use crate::{config, value_error};

/// Batch observations: `(images, vectors)`.
pub type BatchObs<'py> = (Bound<'py, PyArray5<f32>>, Bound<'py, PyArray3<f32>>);

/// What `Batch.step` returns: images, vectors, then per environment the team reward,
/// fire miss `M_t`, `burning_t`, `missed_t`, truncated and the score so far, and the step
/// index `t` (the same in every environment: they run in lockstep).
pub type BatchStepOut<'py> = (
    Bound<'py, PyArray5<f32>>,
    Bound<'py, PyArray3<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<u32>>,
    Bound<'py, PyArray1<u32>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<f64>>,
    usize,
);

/// `num_envs` environments of one config on a pool of `threads` threads (0: one per core).
#[pyclass(module = "firefront._firefront")]
pub struct Batch {
    batch: EnvBatch,
    infos: Vec<StepInfo>,
}

impl Batch {
    fn obs_arrays<'py>(&self, py: Python<'py>) -> BatchObs<'py> {
        let s = self.batch.observation_shape();
        let (e, n) = (self.batch.len(), self.batch.agents());
        (PyArray5::zeros(py, [e, n, s.channels, s.size, s.size], false), PyArray3::zeros(py, [e, n, s.vector_len], false))
    }
}

#[pymethods]
impl Batch {
    /// Builds `num_envs ≥ 1` environments of `config_json` (overrides of the paper preset).
    #[new]
    fn new(config_json: &str, num_envs: usize, threads: usize) -> PyResult<Self> {
        let cfg = config::parse(config_json)?;
        Ok(Self { batch: EnvBatch::new(cfg, num_envs, threads).map_err(value_error)?, infos: Vec::new() })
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

    /// The full config in use, as JSON `{section: {field: value}}`.
    fn config_json(&self) -> String {
        serde_json::to_string(self.batch.envs()[0].config()).expect("a config serialises")
    }

    /// Resets environment `e` with `seeds[e]`; returns the first observations.
    fn reset<'py>(&mut self, py: Python<'py>, seeds: Vec<u64>) -> PyResult<BatchObs<'py>> {
        let (images, vectors) = self.obs_arrays(py);
        {
            let (mut iw, mut vw) = (images.readwrite(), vectors.readwrite());
            let (is, vs) = (iw.as_slice_mut().map_err(value_error)?, vw.as_slice_mut().map_err(value_error)?);
            let batch = &mut self.batch;
            py.detach(|| {
                batch.reset(&seeds)?;
                let n = batch.len();
                for (e, (img, vec)) in is.chunks_mut(is.len() / n).zip(vs.chunks_mut(vs.len() / n)).enumerate() {
                    batch.env_mut(e).observe_slices(img, vec)?;
                }
                Ok::<_, firefront_sim::EnvError>(())
            })
            .map_err(value_error)?;
        }
        Ok((images, vectors))
    }

    /// One UAV step in every environment; `actions` as in the module docs.
    fn step<'py>(&mut self, py: Python<'py>, actions: PyReadonlyArray1<'py, i64>) -> PyResult<BatchStepOut<'py>> {
        let a = self.batch.agents();
        let kind = self.batch.envs()[0].kind();
        let actions = actions_from(actions.as_slice().map_err(value_error)?, kind, |i| format!("UAV {} of environment {}", i % a, i / a))?;
        let (images, vectors) = self.obs_arrays(py);
        {
            let (mut iw, mut vw) = (images.readwrite(), vectors.readwrite());
            let (is, vs) = (iw.as_slice_mut().map_err(value_error)?, vw.as_slice_mut().map_err(value_error)?);
            let (batch, infos) = (&mut self.batch, &mut self.infos);
            py.detach(|| batch.step_slices(&actions, Some((is, vs)), infos)).map_err(value_error)?;
        }
        let column = |f: fn(&StepInfo) -> f64| PyArray1::from_iter(py, self.infos.iter().map(f));
        let scores = PyArray1::from_iter(py, self.batch.envs().iter().map(|e| e.score()));
        Ok((
            images,
            vectors,
            column(|i| i.reward as f64),
            column(|i| i.fire_miss),
            PyArray1::from_iter(py, self.infos.iter().map(|i| i.burning)),
            PyArray1::from_iter(py, self.infos.iter().map(|i| i.missed)),
            PyArray1::from_iter(py, self.infos.iter().map(|i| i.truncated)),
            scores,
            self.infos[0].t,
        ))
    }
}

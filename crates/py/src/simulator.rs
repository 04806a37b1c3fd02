//! [`Simulator`]: one wildfire-monitoring environment as a Python object.
//!
//! `reset` and `step` return the team's observations as NumPy arrays, `images`
//! (`agents × channels × size × size`) and `vectors` (`agents × vector_len`), into which the
//! simulator renders directly with the GIL released: no copy, and no allocation once the
//! arrays of earlier steps have been dropped (see [`crate::pool`]). An array Python still holds
//! is never overwritten.

use firefront_sim::picture::{Canvas, Trails, episode_title};
use firefront_sim::{Env, UavKind};
use numpy::ndarray::{Ix2, Ix4};
use numpy::{PyArray1, PyArray2, PyArray3, PyArray4, PyArrayMethods};
use pyo3::prelude::*;

use crate::pool::{Filled, ObsPool};
use crate::{config, frame, value_error};

/// Team observations: `(images, vectors)`.
pub type Obs<'py> = (Bound<'py, PyArray4<f32>>, Bound<'py, PyArray2<f32>>);

/// What `Simulator.step` returns: images, vectors, and the step's [`StepStats`].
pub type StepOut<'py> = (Bound<'py, PyArray4<f32>>, Bound<'py, PyArray2<f32>>, StepStats);

/// `t`, team reward, `burning_t`, `missed_t`, fire miss `M_t`, truncated, the score so far, the
/// own-map fire miss and the own-map score so far (SPEC §8; the fire miss and the score with
/// perfect communication), the step's false flags and their mean so far (SPEC §10; 0 when
/// reports are the truth).
pub type StepStats = (usize, u32, u32, u32, f64, bool, f64, f64, f64, f64, f64);

/// Converts Python action integers to indices, rejecting those out of range with the
/// simulator's wording; `what(i)` names the UAV of entry `i`.
pub fn actions_from(raw: &[i64], kind: UavKind, what: impl Fn(usize) -> String) -> PyResult<Vec<usize>> {
    let n = kind.n_actions();
    raw.iter()
        .enumerate()
        .map(|(i, &a)| match usize::try_from(a) {
            Ok(a) if a < n => Ok(a),
            _ => {
                Err(value_error(format!("action {a} of {} is out of range: a {kind} UAV has actions 0..{n}", what(i))))
            }
        })
        .collect()
}

/// One environment (`firefront_sim::Env`) built from JSON config overrides.
#[pyclass(module = "firefront._firefront")]
pub struct Simulator {
    env: Env,
    obs: ObsPool<Ix4, Ix2>,
    /// What `render()` draws besides the state: the UAVs' last positions and the last step's
    /// fire miss.
    trails: Trails,
    last_miss: Option<f64>,
}

impl Simulator {
    /// The environment (for policies acting on it, `crate::policy`).
    pub(crate) fn env(&self) -> &Env {
        &self.env
    }

    /// Team observation arrays fresh to Python, filled by `fill(env, images, vectors)` without
    /// the GIL.
    fn observe_fresh<'py, R: Send>(
        &mut self,
        py: Python<'py>,
        fill: impl Send + FnOnce(&mut Env, &mut [f32], &mut [f32]) -> Result<R, firefront_sim::EnvError>,
    ) -> PyResult<Filled<'py, Ix4, Ix2, R>> {
        let env = &mut self.env;
        let (images, vectors, out) = self.obs.fill(py, |is, vs| fill(env, is, vs));
        Ok((images, vectors, out.map_err(value_error)?))
    }
}

#[pymethods]
impl Simulator {
    /// Builds the environment of `config_json` (overrides of the paper preset, see
    /// `default_config`); raises `ValueError` naming the offending key.
    #[new]
    fn new(config_json: &str) -> PyResult<Self> {
        let env = Env::new(config::parse(config_json)?).map_err(value_error)?;
        let (s, n) = (env.observation_shape(), env.agents());
        let obs = ObsPool::new([n, s.channels, s.size, s.size], [n, s.vector_len]);
        Ok(Self { env, obs, trails: Trails::default(), last_miss: None })
    }

    /// The full config in use, as JSON `{section: {field: value}}`.
    fn config_json(&self) -> String {
        config::to_json(self.env.config())
    }

    /// Team size.
    #[getter]
    fn agents(&self) -> usize {
        self.env.agents()
    }

    /// Actions per UAV.
    #[getter]
    fn n_actions(&self) -> usize {
        self.env.n_actions()
    }

    /// `(channels, size, vector_len)` of one UAV's observation.
    #[getter]
    fn observation_shape(&self) -> (usize, usize, usize) {
        let s = self.env.observation_shape();
        (s.channels, s.size, s.vector_len)
    }

    /// Steps taken in this episode.
    #[getter]
    fn t(&self) -> usize {
        self.env.t()
    }

    /// Seed of the current episode.
    #[getter]
    fn seed(&self) -> u64 {
        self.env.seed()
    }

    /// The score so far (eq. 5 once the episode is over).
    #[getter]
    fn score(&self) -> f64 {
        self.env.score()
    }

    /// Starts the episode of `seed`; returns the first observations.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Obs<'py>> {
        let (images, vectors, ()) = self.observe_fresh(py, |env, is, vs| {
            env.reset(seed);
            env.observe_slices(is, vs)
        })?;
        (self.trails, self.last_miss) = (Trails::new(self.env.poses()), None);
        Ok((images, vectors))
    }

    /// One UAV step with one action per UAV, in UAV order.
    fn step<'py>(&mut self, py: Python<'py>, actions: Vec<i64>) -> PyResult<StepOut<'py>> {
        let actions = actions_from(&actions, self.env.kind(), |i| format!("UAV {i}"))?;
        let (images, vectors, info) = self.observe_fresh(py, |env, is, vs| {
            let info = env.step(&actions)?;
            env.observe_slices(is, vs)?;
            Ok(info)
        })?;
        self.trails.push(self.env.poses());
        self.last_miss = Some(info.fire_miss);
        let env = &self.env;
        Ok((
            images,
            vectors,
            (
                info.t,
                info.reward,
                info.burning,
                info.missed,
                info.fire_miss,
                info.truncated,
                env.score(),
                info.own_fire_miss,
                env.own_score(),
                info.false_flags,
                env.false_flags(),
            ),
        ))
    }

    /// Which UAVs are present now (SPEC §10: launched and not lost), i.e. act in the next
    /// step; `None` in a world where no UAV can be absent.
    fn presence(&self) -> Option<Vec<bool>> {
        self.env.presence().map(<[bool]>::to_vec)
    }

    /// The false flags so far (SPEC §10): the mean over the steps taken of the share of
    /// flagged cells that have never burnt; 0 when reports are the truth.
    #[getter]
    fn false_flags(&self) -> f64 {
        self.env.false_flags()
    }

    /// Under restricted communication, `agents × (agents − 1)` flags: whether each UAV reaches
    /// each other UAV (in index order, itself left out), i.e. which teammate blocks of its
    /// vector are present; `None` with perfect communication.
    fn reachable<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<bool>>> {
        let n = self.env.agents();
        let flags = self.env.reachable()?;
        Some(PyArray1::from_slice(py, flags).reshape([n, n - 1]).expect("agents × (agents − 1) flags"))
    }

    /// The own-map score so far (SPEC §8; the score with perfect communication).
    #[getter]
    fn own_score(&self) -> f64 {
        self.env.own_score()
    }

    /// The observations of the current state, freshly rendered.
    fn observe<'py>(&mut self, py: Python<'py>) -> PyResult<Obs<'py>> {
        let (images, vectors, ()) = self.observe_fresh(py, |env, is, vs| env.observe_slices(is, vs))?;
        Ok((images, vectors))
    }

    /// The global state for centralised training: belief, coverage and poses (see
    /// `frame::state`).
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_vec(py, frame::state(&self.env))
    }

    /// UAV poses, one row `[x, y, psi, phi]` per UAV (cells, radians).
    fn poses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let flat: Vec<f64> = self.env.poses().iter().flat_map(|p| [p.x, p.y, p.psi, p.phi]).collect();
        PyArray1::from_vec(py, flat).reshape([self.env.agents(), 4]).expect("agents × 4 values")
    }

    /// The picture of the episode that `firefront render` draws (`firefront_sim::picture`:
    /// truth and team belief side by side, UAVs with their trails and sensor range, a title
    /// bar and a legend), `scale` pixels per cell, as `height × width × 3` RGB bytes.
    fn render<'py>(&self, py: Python<'py>, scale: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
        if !(1..=16).contains(&scale) {
            return Err(value_error(format!("render scale must be in 1..=16 pixels per cell, got {scale}")));
        }
        let (env, cfg) = (&self.env, self.env.config());
        let mut canvas = Canvas::for_episode(cfg, env.seed(), None, scale);
        let title = episode_title(cfg, env.seed(), None, env.t(), self.last_miss, env.score(), env.own_score());
        canvas.draw_episode(env, &self.trails, &title, firefront_sim::picture::MapView::Team);
        PyArray1::from_vec(py, canvas.rgb()).reshape([canvas.h, canvas.w, 3]).map_err(value_error)
    }
}

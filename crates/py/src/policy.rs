//! [`RustPolicy`]: a policy that acts in Rust — a trained model on the native network
//! (`firefront_learn::native_policy`, no libtorch) or a built-in baseline (`heuristic`,
//! `random`, `still`) — and [`evaluate`], the paper's Table 5 protocol over test seeds
//! (`firefront_sim::evaluation`, what `firefront eval` runs), returning the report as JSON
//! with the 95 % bootstrap interval of All (`firefront report`'s). `python/firefront/policy.py`
//! wraps both.
//!
//! A policy acts on the team of a `Simulator` from observations Python passes in (any layout,
//! decoded to the simulator's arrays by the wrapper); a trained model also reads the UAVs'
//! poses from the simulator (its pose and forest-centre inputs), the heuristic its belief map.
//! The policy is reset (the random policy reseeded from the episode seed, as `firefront eval`
//! does) whenever it acts at step 0 or in another episode than last time.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use firefront_learn::method::Agents;
use firefront_learn::model;
use firefront_learn::native_policy::{NativeModel, NativePolicy, Pass};
use firefront_sim::belief::BeliefRule;
use firefront_sim::evaluation::{EpisodeResult, EvalReport, report};
use firefront_sim::policy::{self, Policy};
use firefront_sim::stats::{BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, bootstrap_mean_interval};
use firefront_sim::{EnvConfig, Observations};
use numpy::{PyArray1, PyReadonlyArray2, PyReadonlyArray4, PyUntypedArrayMethods};
use pyo3::prelude::*;
use serde_json::Value;

use crate::simulator::Simulator;
use crate::{config, value_error};

/// What a [`RustPolicy`] runs.
#[derive(Clone)]
enum Source {
    Model(Arc<NativeModel>),
    Builtin(String),
}

impl Source {
    fn make(&self) -> Box<dyn Policy> {
        match self {
            Source::Model(m) => Box::new(NativePolicy::new(m.clone())),
            Source::Builtin(name) => policy::builtin(name).expect("checked to be a built-in"),
        }
    }
}

/// The policy acting from Python and the episode it last acted in (seed, step).
struct Live {
    policy: Box<dyn Policy>,
    last: Option<(u64, usize)>,
}

/// A trained model or a built-in baseline, acting in Rust.
#[pyclass(module = "firefront._firefront")]
pub struct RustPolicy {
    source: Source,
    live: Mutex<Live>,
}

impl RustPolicy {
    fn of(source: Source) -> Self {
        let live = Mutex::new(Live { policy: source.make(), last: None });
        Self { source, live }
    }

    fn model(&self) -> Option<&NativeModel> {
        match &self.source {
            Source::Model(m) => Some(m),
            Source::Builtin(_) => None,
        }
    }

    fn model_or_err(&self, what: &str) -> PyResult<&NativeModel> {
        self.model().ok_or_else(|| {
            value_error(format!("the built-in policy `{}` has no {what}: it is not a Q-network", self.name()))
        })
    }

    /// The config to run this policy in (see `deployment_config`), a scenario's ranges kept.
    fn deployment(&self, overrides_json: &str) -> PyResult<EnvConfig> {
        let scenario = config::parse(overrides_json)?;
        match self.model() {
            None => Ok(scenario),
            Some(m) => {
                let o: Value = serde_json::from_str(overrides_json).map_err(value_error)?;
                let given = |field: &str| o.get("uav").and_then(|u| u.get(field)).is_some();
                model::deployment_env(m.config(), scenario, given("kind"), given("agents"))
                    .map_err(|e| value_error(format!("policy `{}`: {e}", m.name())))
            }
        }
    }

    fn check_fits(&self, cfg: &EnvConfig) -> PyResult<()> {
        self.model().map_or(Ok(()), |m| m.check_env(cfg).map_err(value_error))
    }

    /// The simulator's observations from Python's arrays, checked against its shape.
    fn observations(
        sim: &Simulator,
        images: &PyReadonlyArray4<'_, f32>,
        vectors: &PyReadonlyArray2<'_, f32>,
    ) -> PyResult<Observations> {
        let env = sim.env();
        let (s, n) = (env.observation_shape(), env.agents());
        let want_i = [n, s.channels, s.size, s.size];
        let want_v = [n, s.vector_len];
        if images.shape() != want_i || vectors.shape() != want_v {
            return Err(value_error(format!(
                "observations of {n} UAVs need images {want_i:?} and vectors {want_v:?} (the environment's), got {:?} and {:?}",
                images.shape(),
                vectors.shape()
            )));
        }
        Ok(Observations::of_env(
            env,
            images.as_array().iter().copied().collect(),
            vectors.as_array().iter().copied().collect(),
        ))
    }

    /// Runs `f` on the live policy, reset first at step 0 or in a new episode.
    fn with_live<R>(&self, sim: &Simulator, f: impl FnOnce(&mut dyn Policy) -> R) -> PyResult<R> {
        let env = sim.env();
        self.check_fits(env.config())?;
        let mut live = self.live.lock().map_err(|_| value_error("the policy was poisoned by an earlier panic"))?;
        let now = (env.seed(), env.t());
        let fresh = live.last.is_none_or(|(seed, t)| seed != now.0 || now.1 == 0 || now.1 < t);
        if fresh {
            live.policy.reset(env).map_err(value_error)?;
        }
        live.last = Some(now);
        Ok(f(live.policy.as_mut()))
    }

    /// Every forward pass of the model on the current observations (no state advances).
    fn passes(&self, sim: &Simulator, obs: &Observations) -> PyResult<Vec<Pass>> {
        let m = self.model_or_err("network")?;
        let env = sim.env();
        m.check_env(env.config()).map_err(value_error)?;
        let Source::Model(arc) = &self.source else { unreachable!("model_or_err checked the source") };
        let mut p = NativePolicy::new(arc.clone());
        let (mut actions, mut passes) = (vec![0; env.agents()], Vec::new());
        p.act_recording(env, obs, &mut actions, Some(&mut passes));
        Ok(passes)
    }
}

/// The JSON of a report as Python's `evaluate` returns it: `firefront eval --json`'s fields
/// plus `interval`, the 95 % bootstrap interval of All.
fn report_json(r: &EvalReport) -> String {
    let mut v = serde_json::to_value(r).expect("a report serialises");
    let (lo, hi) = bootstrap_mean_interval(&r.scores, BOOTSTRAP_RESAMPLES, 0.95, BOOTSTRAP_SEED);
    v["interval"] = serde_json::json!([lo, hi]);
    v.to_string()
}

#[pymethods]
impl RustPolicy {
    /// The model directory at `path` (or its `model.safetensors`) on the native network; with
    /// `override_spread`, deployed with spreading `spread` (`None`: argmax) instead of its
    /// config's; with `belief` (`"last"`, `"bayes"`, or `"world"` for the world's rule), with
    /// that belief rule instead of its config's `act.belief`. `ValueError` says what is
    /// missing, invalid or not runnable natively.
    #[staticmethod]
    #[pyo3(signature = (path, override_spread = false, spread = None, belief = None))]
    fn load(path: PathBuf, override_spread: bool, spread: Option<u32>, belief: Option<&str>) -> PyResult<Self> {
        let mut m = NativeModel::load(&path)
            .map_err(|e| value_error(format!("cannot load the model {}: {e}", path.display())))?;
        if override_spread {
            m = m.with_spread(spread).map_err(|e| value_error(format!("spread: {e}")))?;
        }
        if let Some(rule) = belief {
            let rule = match rule {
                "world" => None,
                name => Some(name.parse::<BeliefRule>().map_err(|e| {
                    value_error(format!("belief must be \"model\", \"world\", \"last\" or \"bayes\": {e}"))
                })?),
            };
            m = m.with_belief(rule);
        }
        Ok(Self::of(Source::Model(Arc::new(m))))
    }

    /// A built-in baseline by name (`still`, `random`, `heuristic`).
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        if policy::builtin(name).is_none() {
            return Err(value_error(format!(
                "unknown built-in policy `{name}`: one of {}",
                policy::BUILTIN.join(", ")
            )));
        }
        Ok(Self::of(Source::Builtin(name.to_string())))
    }

    /// The report name (`heuristic`, `msta:msta-fixed-wing-cpu`, …).
    #[getter]
    fn name(&self) -> String {
        match &self.source {
            Source::Model(m) => m.name().to_string(),
            Source::Builtin(n) => n.clone(),
        }
    }

    /// The training config as TOML (`None` for a built-in).
    #[getter]
    fn config_toml(&self) -> Option<String> {
        self.model().map(|m| m.config().to_toml())
    }

    /// The training config as JSON (`None` for a built-in).
    #[getter]
    fn config_json(&self) -> Option<String> {
        self.model().map(|m| serde_json::to_string(m.config()).expect("a config serialises"))
    }

    /// Whether a model serves any team size (MSTA, VDN, QMIX) or only its trained team.
    #[getter]
    fn any_team_size(&self) -> bool {
        self.model().is_none_or(|m| m.config().method.parts().any_team_size)
    }

    /// Agent networks (1; INDI: one per UAV; 0 for a built-in).
    #[getter]
    fn networks(&self) -> usize {
        self.model().map_or(0, |m| m.weights().len())
    }

    /// Ensemble members whose Q-values the team averages (1 for a single model, 0 for a built-in).
    #[getter]
    fn members(&self) -> usize {
        self.model().map_or(0, |m| m.members())
    }

    /// Whether the network scores joint actions (JOINT: `|A|^N` outputs, one row per team).
    #[getter]
    fn joint(&self) -> bool {
        self.model().is_some_and(|m| m.config().method.parts().agents == Agents::Joint)
    }

    /// The full environment config (JSON) to run this policy in: the paper preset with the
    /// `overrides_json` (`{section: {field: value}}`, and a scenario, see `config::parse`) and a
    /// model's UAV type, observation and default team (`firefront_learn::model::deployment_env`);
    /// `ValueError` if it does not fit. A scenario's per-episode ranges are not in the JSON:
    /// `evaluate` takes the overrides themselves.
    fn deployment_config(&self, overrides_json: &str) -> PyResult<String> {
        Ok(serde_json::to_string(&self.deployment(overrides_json)?).expect("a config serialises"))
    }

    /// The trained environment config of a model as JSON (its training team; `None` for a
    /// built-in).
    #[getter]
    fn trained_env_json(&self) -> Option<String> {
        self.model().map(|m| serde_json::to_string(&m.config().env).expect("a config serialises"))
    }

    /// `ValueError` naming the mismatch if the simulator's environment does not fit the model.
    fn check(&self, sim: PyRef<'_, Simulator>) -> PyResult<()> {
        self.check_fits(sim.env().config())
    }

    /// The greedy joint action for the simulator's current state from the team's observations
    /// `images` `[N, C, S, S]` and `vectors` `[N, V]`.
    fn act(
        &self,
        sim: PyRef<'_, Simulator>,
        images: PyReadonlyArray4<'_, f32>,
        vectors: PyReadonlyArray2<'_, f32>,
    ) -> PyResult<Vec<usize>> {
        let obs = Self::observations(&sim, &images, &vectors)?;
        let mut actions = vec![0; sim.env().agents()];
        self.with_live(&sim, |p| p.act(sim.env(), Some(&obs), &mut actions))?;
        Ok(actions)
    }

    /// The model's forward passes on these observations: `(network, rows, images, vectors,
    /// q)` per pass, flat `f32` arrays (one pass over the team for a shared network, one per
    /// UAV for INDI, one joint row for JOINT).
    #[allow(clippy::type_complexity)] // the pass's fields as Python receives them
    fn forward_passes<'py>(
        &self,
        py: Python<'py>,
        sim: PyRef<'_, Simulator>,
        images: PyReadonlyArray4<'_, f32>,
        vectors: PyReadonlyArray2<'_, f32>,
    ) -> PyResult<Vec<(usize, usize, Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>)>>
    {
        let obs = Self::observations(&sim, &images, &vectors)?;
        let passes = self.passes(&sim, &obs)?;
        Ok(passes
            .into_iter()
            .map(|p| {
                (
                    p.net,
                    p.rows,
                    PyArray1::from_vec(py, p.images),
                    PyArray1::from_vec(py, p.vectors),
                    PyArray1::from_vec(py, p.q),
                )
            })
            .collect())
    }

    /// `(image shape, vector length, outputs)` of one network input row.
    #[getter]
    fn network_shape(&self) -> PyResult<((usize, usize, usize), usize, usize)> {
        let a = &self.model_or_err("network")?.arch().shape;
        Ok(((a.channels, a.size, a.size), a.vector_len, a.n_actions))
    }

    /// Writes agent network `agent` as an ONNX file at `path` (`firefront_learn::onnx`).
    fn export_onnx(&self, path: PathBuf, agent: usize) -> PyResult<()> {
        let m = self.model_or_err("network to export")?;
        firefront_learn::onnx::write(m, agent, &path).map_err(value_error)
    }
}

/// Runs `policy` on the environment of `config_json` (overrides as for
/// `RustPolicy.deployment_config`, a scenario included, deployed as that method does) for one
/// episode per seed on `threads` threads, as `firefront eval` does; returns the report as JSON
/// (`report_json`).
#[pyfunction]
pub fn evaluate(
    py: Python<'_>,
    policy: PyRef<'_, RustPolicy>,
    config_json: &str,
    seeds: Vec<u64>,
    threads: usize,
) -> PyResult<String> {
    if seeds.is_empty() {
        return Err(value_error("evaluate needs at least one episode"));
    }
    let cfg = policy.deployment(config_json)?;
    policy.check_fits(&cfg)?;
    let source = policy.source.clone();
    let factory = move || source.make();
    let r = py
        .detach(|| firefront_sim::evaluation::evaluate(&cfg, &factory, &seeds, threads.max(1), false, &|| {}))
        .map_err(value_error)?;
    Ok(report_json(&r))
}

/// The report of episodes run from Python (a Python policy's): per episode its seed, score,
/// team return, per-step `burning_t` and `missed_t`, own-map score (SPEC §8; the score under
/// perfect communication) and false flags (SPEC §10: the mean over its steps), in seed order;
/// JSON as [`evaluate`].
#[pyfunction]
#[allow(clippy::too_many_arguments)] // one list per field of an episode
pub fn episodes_report(
    name: String,
    seeds: Vec<u64>,
    scores: Vec<f64>,
    returns: Vec<u64>,
    burning: Vec<Vec<u32>>,
    missed: Vec<Vec<u32>>,
    own_scores: Vec<f64>,
    false_flags: Vec<f64>,
    seconds: f64,
) -> PyResult<String> {
    let k = seeds.len();
    let lens = [scores.len(), returns.len(), burning.len(), missed.len(), own_scores.len(), false_flags.len()];
    if k == 0 || lens.iter().any(|&l| l != k) {
        return Err(value_error(
            "episodes_report needs one seed, score, return, own score, false flags and step list per episode \
             (at least one)",
        ));
    }
    let len = burning[0].len();
    if burning.iter().chain(&missed).any(|s| s.len() != len) {
        return Err(value_error("every episode needs the same number of steps"));
    }
    let results: Vec<EpisodeResult> = (0..k)
        .map(|e| EpisodeResult {
            seed: seeds[e],
            score: scores[e],
            team_return: returns[e],
            burning: burning[e].clone(),
            missed: missed[e].clone(),
            own_score: own_scores[e],
            false_flags: false_flags[e],
        })
        .collect();
    Ok(report_json(&report(name, &results, len, seconds)))
}

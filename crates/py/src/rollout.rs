//! Episodes and benchmarks run entirely in Rust, with no Python in the loop: the references
//! the Python tests compare the wrappers against (same seed and actions must give the same
//! rewards, fire misses and score, bit for bit), and the baseline of `python/bench.py`.
//!
//! A rollout returns a dict: `rewards`, `fire_miss`, `own_fire_miss`, `false_flags`, `burning`,
//! `missed` (one entry per step), `score`, `own_score`, and `images` / `vectors`, the
//! observations after the last step; a policy rollout also the `actions` the policy chose
//! (`steps × agents`).

use std::time::Instant;

use firefront_sim::{Env, EnvBatch, EnvError, Observations, StepInfo, policy};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::simulator::actions_from;
use crate::{config, value_error};

/// One episode's per-step results.
#[derive(Default)]
struct Trace {
    infos: Vec<StepInfo>,
    actions: Vec<usize>,
}

/// The environment of `config_json` and a joint-action table `steps × agents` as indices.
fn env_and_actions(config_json: &str, actions: &PyReadonlyArray2<'_, i64>) -> PyResult<(Env, Vec<usize>)> {
    let env = Env::new(config::parse(config_json)?).map_err(value_error)?;
    let cols = actions.shape()[1];
    if cols != env.agents() {
        return Err(value_error(format!("actions must have one column per UAV ({}), got {cols}", env.agents())));
    }
    let flat: Vec<i64> = actions.as_array().iter().copied().collect();
    let a = env.agents();
    let actions = actions_from(&flat, env.kind(), |i| format!("UAV {} at step {}", i % a, i / a))?;
    Ok((env, actions))
}

/// The result dict of a finished rollout.
fn result_dict<'py>(py: Python<'py>, env: &mut Env, trace: Trace) -> PyResult<Bound<'py, PyDict>> {
    let mut obs = Observations::new(env.observation_shape(), env.agents());
    env.observe(&mut obs).map_err(value_error)?;
    let s = env.observation_shape();
    let n = env.agents();
    let d = PyDict::new(py);
    d.set_item("rewards", PyArray1::from_iter(py, trace.infos.iter().map(|i| i.reward as f64)))?;
    d.set_item("fire_miss", PyArray1::from_iter(py, trace.infos.iter().map(|i| i.fire_miss)))?;
    d.set_item("burning", PyArray1::from_iter(py, trace.infos.iter().map(|i| i.burning)))?;
    d.set_item("missed", PyArray1::from_iter(py, trace.infos.iter().map(|i| i.missed)))?;
    d.set_item("score", env.score())?;
    d.set_item("own_fire_miss", PyArray1::from_iter(py, trace.infos.iter().map(|i| i.own_fire_miss)))?;
    d.set_item("own_score", env.own_score())?;
    d.set_item("false_flags", PyArray1::from_iter(py, trace.infos.iter().map(|i| i.false_flags)))?;
    d.set_item("images", PyArray1::from_vec(py, obs.images).reshape([n, s.channels, s.size, s.size])?)?;
    d.set_item("vectors", PyArray1::from_vec(py, obs.vectors).reshape([n, s.vector_len])?)?;
    if !trace.actions.is_empty() {
        let steps = trace.infos.len();
        d.set_item("actions", PyArray1::from_iter(py, trace.actions.iter().map(|&a| a as i64)).reshape([steps, n])?)?;
    }
    Ok(d)
}

/// Runs the episode of `seed` with the given joint actions, one row per step (at most the
/// episode length), in the pure Rust environment.
#[pyfunction]
pub fn rollout<'py>(
    py: Python<'py>,
    config_json: &str,
    seed: u64,
    actions: PyReadonlyArray2<'py, i64>,
) -> PyResult<Bound<'py, PyDict>> {
    let (mut env, actions) = env_and_actions(config_json, &actions)?;
    let a = env.agents();
    let mut trace = Trace::default();
    py.detach(|| {
        env.reset(seed);
        for row in actions.chunks(a) {
            trace.infos.push(env.step(row)?);
        }
        Ok::<_, EnvError>(())
    })
    .map_err(value_error)?;
    result_dict(py, &mut env, trace)
}

/// Runs the whole episode of `seed` with a built-in policy (`still`, `random`, `heuristic`),
/// exactly as `firefront eval` does; the result includes the actions it chose.
#[pyfunction]
pub fn policy_rollout<'py>(
    py: Python<'py>,
    config_json: &str,
    seed: u64,
    policy: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let mut env = Env::new(config::parse(config_json)?).map_err(value_error)?;
    let mut pol = policy::builtin(policy).ok_or_else(|| {
        value_error(format!("unknown policy `{policy}`: expected one of {}", policy::BUILTIN.join(", ")))
    })?;
    let mut trace = Trace::default();
    py.detach(|| {
        let render = pol.needs_observations();
        let mut obs = Observations::new(env.observation_shape(), env.agents());
        let mut joint = vec![0; env.agents()];
        env.reset(seed);
        pol.reset(&env)?;
        loop {
            if render {
                env.observe(&mut obs)?;
            }
            pol.act(&env, render.then_some(&obs), &mut joint);
            trace.actions.extend_from_slice(&joint);
            let info = env.step(&joint)?;
            trace.infos.push(info);
            if info.truncated {
                return Ok::<_, EnvError>(());
            }
        }
    })
    .map_err(value_error)?;
    result_dict(py, &mut env, trace)
}

/// Seconds the Rust core alone takes for what a Python loop over `parallel_env` does: reset to
/// `seed` and observe, then per row of `actions` one step and its observations, resetting (seed
/// + 1, + 2, …) and observing whenever the episode ends.
#[pyfunction]
pub fn bench_env(py: Python<'_>, config_json: &str, seed: u64, actions: PyReadonlyArray2<'_, i64>) -> PyResult<f64> {
    let (mut env, actions) = env_and_actions(config_json, &actions)?;
    let a = env.agents();
    py.detach(|| {
        let mut obs = Observations::new(env.observation_shape(), a);
        let start = Instant::now();
        let mut episode = seed;
        env.reset(episode);
        env.observe(&mut obs)?;
        for row in actions.chunks(a) {
            let info = env.step(row)?;
            env.observe(&mut obs)?;
            if info.truncated {
                episode += 1;
                env.reset(episode);
                env.observe(&mut obs)?;
            }
        }
        Ok::<_, EnvError>(start.elapsed().as_secs_f64())
    })
    .map_err(value_error)
}

/// Seconds an `EnvBatch` of `num_envs` environments on `threads` threads takes for `actions`
/// (one row of `num_envs · agents` joint actions per batch step), observations rendered every
/// step, all environments reset (seeds `seed + k · num_envs + e`) whenever their episodes end.
#[pyfunction]
pub fn bench_batch(
    py: Python<'_>,
    config_json: &str,
    num_envs: usize,
    threads: usize,
    seed: u64,
    actions: PyReadonlyArray2<'_, i64>,
) -> PyResult<f64> {
    let cfg = config::parse(config_json)?;
    let mut batch = EnvBatch::new(cfg, num_envs, threads).map_err(value_error)?;
    let width = num_envs * batch.agents();
    if actions.shape()[1] != width {
        return Err(value_error(format!(
            "actions must have num_envs · agents = {width} columns, got {}",
            actions.shape()[1]
        )));
    }
    let a = batch.agents();
    let kind = batch.envs()[0].kind();
    let flat: Vec<i64> = actions.as_array().iter().copied().collect();
    let actions = actions_from(&flat, kind, |i| format!("UAV {} of environment {}", i % a, (i / a) % num_envs))?;
    py.detach(|| {
        let mut obs = batch.observation_buffers();
        let mut infos = Vec::new();
        let seeds_of = |k: u64| (0..num_envs as u64).map(|e| seed + k * num_envs as u64 + e).collect::<Vec<_>>();
        let observe_all = |batch: &mut EnvBatch, obs: &mut Observations| {
            let n = batch.len();
            let (il, vl) = (obs.images.len() / n, obs.vectors.len() / n);
            for e in 0..n {
                batch
                    .env_mut(e)
                    .observe_slices(&mut obs.images[e * il..(e + 1) * il], &mut obs.vectors[e * vl..(e + 1) * vl])?;
            }
            Ok::<_, EnvError>(())
        };
        let start = Instant::now();
        let mut episode = 0;
        batch.reset(&seeds_of(episode))?;
        observe_all(&mut batch, &mut obs)?;
        for row in actions.chunks(width) {
            batch.step(row, Some(&mut obs), &mut infos)?;
            if infos[0].truncated {
                episode += 1;
                batch.reset(&seeds_of(episode))?;
                observe_all(&mut batch, &mut obs)?;
            }
        }
        Ok::<_, EnvError>(start.elapsed().as_secs_f64())
    })
    .map_err(value_error)
}

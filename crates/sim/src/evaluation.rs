//! Evaluation on fixed seeds: episodes run with a policy, scores summarised as in paper
//! Table 5, and the mean fire-miss curve (paper Fig. 6); beside the score, the own-map score
//! of restricted communication (SPEC §8), equal to the score with perfect communication, and
//! the false flags of noisy sensing (SPEC §10), 0 when reports are the truth.
//!
//! Table 5 reports, over the test episodes sorted by score (lower is better): **All**, the mean;
//! **Best**, the mean of the best 10 %; **Worst**, the mean of the worst 10 %; **Intermediate**,
//! the mean of the 80 % in between. With `K` episodes the tails hold `⌊K / 10⌋` each (at least
//! one once `K ≥ 3`); with fewer than 3 episodes all four are the mean.
//!
//! Episodes run on worker threads, each with its own environment and policy; an episode depends
//! only on its seed, so the report is the same for any thread count.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::config::EnvConfig;
use crate::env::{Env, Observations};
use crate::error::EnvError;
use crate::policy::Policy;
use crate::stats::mean;

/// Paper Table 5 row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Mean over all episodes.
    pub all: f64,
    /// Mean of the best (lowest) 10 %.
    pub best: f64,
    /// Mean of the middle 80 %.
    pub intermediate: f64,
    /// Mean of the worst (highest) 10 %.
    pub worst: f64,
}

/// Summarises episode scores as a Table 5 row.
pub fn summarize(scores: &[f64]) -> Summary {
    let mut s = scores.to_vec();
    s.sort_by(f64::total_cmp);
    let all = mean(&s);
    let k = s.len();
    let tail = if k >= 3 { (k / 10).max(1) } else { 0 };
    if tail == 0 {
        return Summary { all, best: all, intermediate: all, worst: all };
    }
    Summary { all, best: mean(&s[..tail]), intermediate: mean(&s[tail..k - tail]), worst: mean(&s[k - tail..]) }
}

/// One evaluated episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeResult {
    /// Episode seed.
    pub seed: u64,
    /// Score (eq. 5).
    pub score: f64,
    /// Own-map score (SPEC §8): the mean over UAVs of the score on each UAV's own map; the
    /// score with perfect communication.
    pub own_score: f64,
    /// False flags (SPEC §10): the mean over steps of the share of flagged cells that never
    /// burnt; 0 when reports are the truth.
    pub false_flags: f64,
    /// Team return: sum of rewards.
    pub team_return: u64,
    /// `burning_t` per step.
    pub burning: Vec<u32>,
    /// `missed_t` per step.
    pub missed: Vec<u32>,
}

/// Runs one episode of `seed` to its time limit. Renders observations every step when
/// `observe` is set or the policy needs them.
pub fn run_episode(
    env: &mut Env,
    policy: &mut dyn Policy,
    seed: u64,
    observe: bool,
    obs: &mut Observations,
) -> Result<EpisodeResult, EnvError> {
    let render = observe || policy.needs_observations();
    env.reset(seed);
    policy.reset(env)?;
    let len = env.config().episode.length;
    let mut actions = vec![0usize; env.agents()];
    let (mut burning, mut missed) = (Vec::with_capacity(len), Vec::with_capacity(len));
    let mut team_return = 0u64;
    loop {
        if render {
            env.observe(obs)?;
        }
        policy.act(env, render.then_some(&*obs), &mut actions);
        let info = env.step(&actions)?;
        burning.push(info.burning);
        missed.push(info.missed);
        team_return += info.reward as u64;
        if info.truncated {
            break;
        }
    }
    Ok(EpisodeResult {
        seed,
        score: env.score(),
        own_score: env.own_score(),
        false_flags: env.false_flags(),
        team_return,
        burning,
        missed,
    })
}

/// Results of an evaluation.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvalReport {
    /// Policy name.
    pub policy: String,
    /// Episode seeds, in order.
    pub seeds: Vec<u64>,
    /// Score per episode, in seed order.
    pub scores: Vec<f64>,
    /// Team return per episode.
    pub returns: Vec<u64>,
    /// Table 5 row.
    pub summary: Summary,
    /// Own-map score per episode (SPEC §8: the own-map fire miss summed over the episode).
    pub own_scores: Vec<f64>,
    /// Table 5 row of the own-map scores.
    pub own_summary: Summary,
    /// False flags per episode (SPEC §10), in seed order.
    pub false_flags: Vec<f64>,
    /// Mean false flags over the episodes.
    pub false_flags_mean: f64,
    /// Mean `burning_t` per step over the episodes.
    pub burning_mean: Vec<f64>,
    /// Mean `missed_t` per step over the episodes.
    pub missed_mean: Vec<f64>,
    /// Mean fire miss `M_t` per step over the episodes (paper Fig. 6).
    pub fire_miss_mean: Vec<f64>,
    /// Sample standard deviation of `M_t` per step over the episodes (0 with one episode).
    pub fire_miss_sd: Vec<f64>,
    /// UAV-team steps per second of wall-clock time, over all threads.
    pub env_steps_per_sec: f64,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// Runs one episode per seed on `threads` worker threads (≥ 1), each with an environment of
/// `cfg` and a policy from `make_policy`. `progress` is called after each finished episode.
pub fn evaluate(
    cfg: &EnvConfig,
    make_policy: &(dyn Fn() -> Box<dyn Policy> + Sync),
    seeds: &[u64],
    threads: usize,
    observe: bool,
    progress: &(dyn Fn() + Sync),
) -> Result<EvalReport, EnvError> {
    let template = Env::new(cfg.clone())?;
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<EpisodeResult>>> = Mutex::new(vec![None; seeds.len()]);
    let failure: Mutex<Option<EnvError>> = Mutex::new(None);
    let name = make_policy().name();
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..threads.max(1).min(seeds.len().max(1)) {
            s.spawn(|| {
                let mut env = template.clone();
                let mut policy = make_policy();
                let mut obs = Observations::new(env.observation_shape(), env.agents());
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    if k >= seeds.len() || failure.lock().map(|f| f.is_some()).unwrap_or(true) {
                        break;
                    }
                    match run_episode(&mut env, policy.as_mut(), seeds[k], observe, &mut obs) {
                        Ok(r) => results.lock().expect("no worker panics while holding the lock")[k] = Some(r),
                        Err(e) => {
                            *failure.lock().expect("no worker panics while holding the lock") = Some(e);
                            break;
                        }
                    }
                    progress();
                }
            });
        }
    });
    if let Some(e) = failure.into_inner().expect("workers have ended") {
        return Err(e);
    }
    let seconds = start.elapsed().as_secs_f64();
    let results: Vec<EpisodeResult> = results.into_inner().expect("workers have ended").into_iter().flatten().collect();
    Ok(report(name, &results, cfg.episode.length, seconds))
}

/// The report of the episodes `results` (in seed order, each of `len` steps) of the policy
/// `name`, run in `seconds`: what [`evaluate`] returns, for episodes run elsewhere too (a
/// Python policy's, stepped from Python).
pub fn report(name: String, results: &[EpisodeResult], len: usize, seconds: f64) -> EvalReport {
    let n = results.len().max(1) as f64;
    let mut burning_mean = vec![0.0; len];
    let mut missed_mean = vec![0.0; len];
    let mut fire_miss_mean = vec![0.0; len];
    let mut fire_miss_sq = vec![0.0; len];
    for r in results {
        let total: u64 = r.burning.iter().map(|&b| b as u64).sum();
        for t in 0..len {
            burning_mean[t] += r.burning[t] as f64 / n;
            missed_mean[t] += r.missed[t] as f64 / n;
            if total > 0 {
                let m = r.missed[t] as f64 / total as f64;
                fire_miss_mean[t] += m / n;
                fire_miss_sq[t] += m * m;
            }
        }
    }
    let fire_miss_sd: Vec<f64> = (0..len)
        .map(|t| {
            if results.len() < 2 {
                0.0
            } else {
                ((fire_miss_sq[t] - n * fire_miss_mean[t] * fire_miss_mean[t]) / (n - 1.0)).max(0.0).sqrt()
            }
        })
        .collect();
    let scores: Vec<f64> = results.iter().map(|r| r.score).collect();
    let own_scores: Vec<f64> = results.iter().map(|r| r.own_score).collect();
    let false_flags: Vec<f64> = results.iter().map(|r| r.false_flags).collect();
    EvalReport {
        false_flags_mean: mean(&false_flags),
        false_flags,
        policy: name,
        seeds: results.iter().map(|r| r.seed).collect(),
        summary: summarize(&scores),
        own_summary: summarize(&own_scores),
        own_scores,
        returns: results.iter().map(|r| r.team_return).collect(),
        scores,
        burning_mean,
        missed_mean,
        fire_miss_mean,
        fire_miss_sd,
        env_steps_per_sec: (results.len() * len) as f64 / seconds.max(1e-9),
        seconds,
    }
}

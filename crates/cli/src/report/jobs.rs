//! The evaluations of `firefront report`: which (UAV type, policy, team size) the page needs,
//! each run once on the test seeds with the bootstrap interval of its All, and the
//! `firefront eval` command line that reproduces it.

use std::collections::BTreeMap;

use anyhow::{Result, bail};
use firefront_sim::UavKind;
use firefront_sim::evaluation::{EvalReport, Summary, evaluate};
use firefront_sim::stats::{BOOTSTRAP_SEED, bootstrap_mean_interval};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::discovery::{Model, serves_any_size};
use super::{ReportArgs, kind_rank};
use crate::common::{Resolved, ScenarioArgs, resolve_policy};
use crate::paper;

/// What one evaluation runs.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Who {
    Heuristic,
    /// A built-in baseline of Table 5 only: `random` or `still`.
    Baseline(&'static str),
    Model(usize),
}

/// The built-in baselines below the heuristic in Table 5.
pub const BASELINES: [&str; 2] = ["random", "still"];

/// One evaluation; ordered as the page lists them (UAV type, who, team size).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Job {
    pub kind_rank: usize,
    pub who: Who,
    pub agents: usize,
}

/// What the page reads of one evaluation.
pub struct Outcome {
    pub summary: Summary,
    pub interval: (f64, f64),
    pub fire_miss_mean: Vec<f64>,
    pub fire_miss_sd: Vec<f64>,
    pub episodes: usize,
}

/// Every evaluation the page needs, once each, in [`Job`]'s order.
pub fn plan(kinds: &[UavKind], sizes: &[usize], models: &[Model], reps: &[usize]) -> Vec<Job> {
    let mut jobs = std::collections::BTreeSet::new();
    for &kind in kinds {
        let kr = kind_rank(kind);
        jobs.insert(Job { kind_rank: kr, who: Who::Heuristic, agents: paper::TABLE5_AGENTS });
        for b in BASELINES {
            jobs.insert(Job { kind_rank: kr, who: Who::Baseline(b), agents: paper::TABLE5_AGENTS });
        }
        for &n in sizes {
            jobs.insert(Job { kind_rank: kr, who: Who::Heuristic, agents: n });
        }
        for (i, m) in models.iter().enumerate().filter(|(_, m)| m.kind == kind) {
            if m.serves(paper::TABLE5_AGENTS) {
                jobs.insert(Job { kind_rank: kr, who: Who::Model(i), agents: paper::TABLE5_AGENTS });
            }
            if reps.contains(&i) && serves_any_size(&m.method) {
                for &n in sizes {
                    jobs.insert(Job { kind_rank: kr, who: Who::Model(i), agents: n });
                }
            }
        }
    }
    jobs.into_iter().collect()
}

/// Runs `jobs` on the test seeds of `args`, with a progress bar: the outcome and the command
/// line of each job that ran; a job that failed is added to `problems` instead.
pub fn run_all(
    jobs: &[Job],
    kinds: &[UavKind],
    models: &[Model],
    args: &ReportArgs,
    threads: usize,
    problems: &mut Vec<String>,
) -> (BTreeMap<Job, Outcome>, Vec<String>) {
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some((jobs.len() * args.seeds) as u64), ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} report [{bar:30}] {pos}/{len} episodes, eta {eta} {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let seeds: Vec<u64> = (0..args.seeds as u64).map(|k| args.first_seed + k).collect();
    let mut results: BTreeMap<Job, Outcome> = BTreeMap::new();
    let mut commands: Vec<String> = Vec::new();
    for job in jobs {
        let kind = kinds.iter().copied().find(|k| kind_rank(*k) == job.kind_rank).expect("a listed kind");
        let (policy, label) = match &job.who {
            Who::Heuristic => ("heuristic".to_string(), "heuristic".to_string()),
            Who::Baseline(b) => (b.to_string(), b.to_string()),
            Who::Model(i) => (models[*i].path.display().to_string(), models[*i].name.clone()),
        };
        bar.set_message(format!("{label}, {} {kind}", job.agents));
        let command = eval_command(&policy, kind, job.agents, args, !matches!(job.who, Who::Model(_)));
        match evaluate_job(&policy, kind, job.agents, &seeds, threads, &bar) {
            Ok(report) => {
                let interval = bootstrap_mean_interval(&report.scores, args.resamples, 0.95, BOOTSTRAP_SEED);
                results.insert(
                    job.clone(),
                    Outcome {
                        summary: report.summary,
                        interval,
                        fire_miss_mean: report.fire_miss_mean,
                        fire_miss_sd: report.fire_miss_sd,
                        episodes: report.scores.len(),
                    },
                );
                commands.push(command);
            }
            Err(e) => {
                bar.inc(args.seeds as u64);
                problems.push(format!("`{policy}` with {} {kind} UAVs: {e:#}", job.agents));
            }
        }
    }
    bar.finish_and_clear();
    (results, commands)
}

/// The command line of one evaluation, as `firefront eval` runs it.
fn eval_command(policy: &str, kind: UavKind, agents: usize, args: &ReportArgs, with_uav: bool) -> String {
    let uav = if with_uav { format!(" --uav {kind}") } else { String::new() };
    format!(
        "firefront eval --policy {policy}{uav} --agents {agents} --episodes {} --first-seed {}",
        args.seeds, args.first_seed
    )
}

/// Runs one evaluation; a model that fails to load, refuses the team size or panics gives an
/// error instead of a result.
fn evaluate_job(
    policy: &str,
    kind: UavKind,
    agents: usize,
    seeds: &[u64],
    threads: usize,
    bar: &ProgressBar,
) -> Result<EvalReport> {
    let scenario = ScenarioArgs { uav: Some(kind), agents: Some(agents), env_config: None, comm: Default::default() };
    let run = || -> Result<EvalReport> {
        let Resolved { config, factory } = resolve_policy(policy, &scenario)?;
        Ok(evaluate(&config, factory.as_ref(), seeds, threads, false, &|| bar.inc(1))?)
    };
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(run)) {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            bail!("the evaluation panicked: {msg}")
        }
    }
}

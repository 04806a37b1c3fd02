//! The evaluations of `firefront report`: which (UAV type, policy, team size, communication) the page needs,
//! each run once on the test seeds with the bootstrap interval of its All, and the
//! `firefront eval` command line that reproduces it.

use std::collections::BTreeMap;

use anyhow::{Result, bail};
use firefront_sim::UavKind;
use firefront_sim::evaluation::{EvalReport, Summary, evaluate};
use firefront_sim::stats::{BOOTSTRAP_SEED, bootstrap_mean_interval};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::cache::EvalCache;
use super::discovery::{Model, comm_models, serves_any_size};
use super::{ReportArgs, kind_rank};
use crate::common::{ActArgs, CommArgs, Resolved, ScenarioArgs, resolve_policy};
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

/// A communication setting (SPEC §8) of an evaluation: the link range in cells (`None`: no
/// limit) and the link loss in thousandths; the default is the paper's perfect communication.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct CommPoint {
    pub range: Option<u32>,
    pub loss_permille: u32,
}

impl CommPoint {
    pub fn is_full(&self) -> bool {
        self.range.is_none() && self.loss_permille == 0
    }

    pub fn loss(&self) -> f64 {
        self.loss_permille as f64 / 1000.0
    }

    /// The range as the command line writes it (`inf` for no limit).
    pub fn range_text(&self) -> String {
        self.range.map_or_else(|| "inf".into(), |r| r.to_string())
    }

    /// `firefront eval`'s flags for this setting (a model deploys under the scenario's
    /// communication, never its training config's: `firefront_learn::model::deployment_env`).
    fn flags(&self) -> CommArgs {
        let range = self.range.map_or(f64::INFINITY, f64::from);
        CommArgs { comm_range: Some(range), comm_loss: Some(self.loss()), no_relay: false }
    }
}

/// One evaluation; ordered as the page lists them (UAV type, who, team size, communication).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Job {
    pub kind_rank: usize,
    pub who: Who,
    pub agents: usize,
    pub comm: CommPoint,
}

/// What the page reads of one evaluation.
pub struct Outcome {
    pub summary: Summary,
    pub interval: (f64, f64),
    /// All on each UAV's own map (SPEC §8; equal to `summary` under perfect communication).
    pub own_summary: Summary,
    /// The 95 % interval of the own-map All.
    pub own_interval: (f64, f64),
    pub fire_miss_mean: Vec<f64>,
    pub fire_miss_sd: Vec<f64>,
    pub episodes: usize,
}

/// Every evaluation the page needs, once each, in [`Job`]'s order: Table 5 and Figs. 6–7 under
/// perfect communication, and the restricted-communication figure at every point of `comms`.
pub fn plan(kinds: &[UavKind], sizes: &[usize], comms: &[CommPoint], models: &[Model], reps: &[usize]) -> Vec<Job> {
    let mut jobs = std::collections::BTreeSet::new();
    let full = CommPoint::default();
    let table5 = paper::TABLE5_AGENTS;
    for &kind in kinds {
        let kr = kind_rank(kind);
        let mut add = |who: Who, agents: usize, comm: CommPoint| jobs.insert(Job { kind_rank: kr, who, agents, comm });
        add(Who::Heuristic, table5, full);
        for b in BASELINES {
            add(Who::Baseline(b), table5, full);
        }
        for &n in sizes {
            add(Who::Heuristic, n, full);
        }
        for (i, m) in models.iter().enumerate().filter(|(_, m)| m.kind == kind) {
            if m.serves(table5) {
                add(Who::Model(i), table5, full);
            }
            if reps.contains(&i) && serves_any_size(&m.method) && !m.restricted {
                for &n in sizes {
                    add(Who::Model(i), n, full);
                }
            }
        }
        let comm_whos = comm_models(models, reps, kind).into_iter().map(Who::Model);
        for who in std::iter::once(Who::Heuristic).chain(comm_whos) {
            for &c in comms {
                add(who.clone(), table5, c);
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
    cache: Option<&EvalCache>,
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
        let with_uav = !matches!(job.who, Who::Model(_));
        let command = eval_command(&policy, kind, job.agents, job.comm, args, with_uav);
        let world = ScenarioArgs {
            uav: Some(kind),
            agents: Some(job.agents),
            env_config: None,
            scenario: None,
            comm: job.comm.flags(),
        };
        match evaluate_policy(&policy, &world, &seeds, threads, cache, &bar) {
            Ok(report) => {
                let interval = bootstrap_mean_interval(&report.scores, args.resamples, 0.95, BOOTSTRAP_SEED);
                let own_interval = bootstrap_mean_interval(&report.own_scores, args.resamples, 0.95, BOOTSTRAP_SEED);
                results.insert(
                    job.clone(),
                    Outcome {
                        summary: report.summary,
                        interval,
                        own_summary: report.own_summary,
                        own_interval,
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

/// The command line of one evaluation, as `firefront eval` runs it (the communication flags
/// where the setting is restricted).
fn eval_command(
    policy: &str,
    kind: UavKind,
    agents: usize,
    comm: CommPoint,
    args: &ReportArgs,
    with_uav: bool,
) -> String {
    let uav = if with_uav { format!(" --uav {kind}") } else { String::new() };
    let comm = if comm.is_full() {
        String::new()
    } else {
        format!(" --comm-range {} --comm-loss {}", comm.range_text(), comm.loss())
    };
    format!(
        "firefront eval --policy {policy}{uav} --agents {agents}{comm} --episodes {} --first-seed {}",
        args.seeds, args.first_seed
    )
}

/// Runs `policy` (a built-in name or a model path, as `eval --policy`) in `scenario` on `seeds`,
/// one tick of `bar` per episode: the evaluation of `firefront report` and `firefront suite`.
/// A model that fails to load, refuses the world or panics gives an error instead of a result.
/// With `cache`, an evaluation kept there is read instead of run (its episodes ticked at once),
/// and one that runs is kept.
pub fn evaluate_policy(
    policy: &str,
    scenario: &ScenarioArgs,
    seeds: &[u64],
    threads: usize,
    cache: Option<&EvalCache>,
    bar: &ProgressBar,
) -> Result<EvalReport> {
    let run = || -> Result<EvalReport> {
        let Resolved { config, factory, spread } = resolve_policy(policy, scenario, &ActArgs::default())?;
        let key = cache.map(|c| c.key(policy, spread, &config, seeds)).transpose()?;
        if let (Some(cache), Some(key)) = (cache, &key)
            && let Some(report) = cache.get(key)
        {
            bar.inc(seeds.len() as u64);
            return Ok(report);
        }
        let report = evaluate(&config, factory.as_ref(), seeds, threads, false, &|| bar.inc(1))?;
        // A cache that cannot be written costs the next run this evaluation, never this result.
        if let (Some(cache), Some(key)) = (cache, &key)
            && let Err(e) = cache.put(key, &report)
        {
            bar.suspend(|| eprintln!("warning: the evaluation cache: {e:#}"));
        }
        Ok(report)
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

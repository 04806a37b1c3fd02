//! `firefront eval`: run a policy on fixed seeds and report the paper's Table 5 row.

use anyhow::{Result, bail};
use clap::Args;
use firefront_sim::evaluation::{EvalReport, evaluate};
use firefront_sim::seeds::TEST_SEEDS;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use crate::common::{Resolved, ScenarioArgs, resolve_policy};

/// Runs K episodes with seeds S … S+K−1 and prints All (mean), Best (mean of the best 10 %),
/// Intermediate (middle 80 %) and Worst (worst 10 %) of the score (fire miss, lower is better).
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// `still`, `random`, `heuristic`, or the path of a trained model.
    #[arg(long, default_value = "heuristic")]
    pub policy: String,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Number of episodes K.
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Seed of the first episode; the default is the first test seed, never used in training.
    #[arg(long, default_value_t = TEST_SEEDS.start)]
    pub first_seed: u64,
    /// Render every UAV's observation at every step, as training does (for timing).
    #[arg(long)]
    pub observe: bool,
    /// Worker threads [default: one per core].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct JsonReport<'a> {
    uav: String,
    agents: usize,
    episodes: usize,
    first_seed: u64,
    observe: bool,
    threads: usize,
    #[serde(flatten)]
    report: &'a EvalReport,
}

pub fn run(args: &EvalArgs) -> Result<()> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let Some(_) = args.first_seed.checked_add(args.episodes as u64) else {
        bail!("--first-seed {} + --episodes {} overflows", args.first_seed, args.episodes);
    };
    let Resolved { config: cfg, factory } = resolve_policy(&args.policy, &args.scenario)?;
    let threads = match args.threads {
        Some(0) => bail!("--threads must be at least 1"),
        Some(t) => t,
        None => std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    };
    let seeds: Vec<u64> = (0..args.episodes as u64).map(|k| args.first_seed + k).collect();
    let bar = ProgressBar::new(args.episodes as u64).with_style(
        ProgressStyle::with_template("{spinner} eval [{bar:30}] {pos}/{len} episodes {per_sec} eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let report = evaluate(&cfg, factory.as_ref(), &seeds, threads, args.observe, &|| bar.inc(1))?;
    bar.finish_and_clear();
    if args.json {
        let out = JsonReport {
            uav: cfg.uav.kind.to_string(),
            agents: cfg.uav.agents,
            episodes: args.episodes,
            first_seed: args.first_seed,
            observe: args.observe,
            threads,
            report: &report,
        };
        println!("{}", serde_json::to_string(&out)?);
        return Ok(());
    }
    let s = report.summary;
    println!(
        "policy {}, {} {} UAV(s), {} episode(s) from seed {}",
        report.policy, cfg.uav.agents, cfg.uav.kind, args.episodes, args.first_seed
    );
    println!("{:>10} {:>8} {:>8} {:>8} {:>8}", "", "All", "Best", "Interm.", "Worst");
    println!("{:>10} {:>8.3} {:>8.3} {:>8.3} {:>8.3}", "score", s.all, s.best, s.intermediate, s.worst);
    println!(
        "{:.0} UAV-team steps/s on {} thread(s){}",
        report.env_steps_per_sec,
        threads,
        if args.observe { ", observations rendered" } else { "" }
    );
    Ok(())
}

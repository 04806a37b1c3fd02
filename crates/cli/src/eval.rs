//! `firefront eval`: run a policy on fixed seeds and report the paper's Table 5 row, and beside
//! it the own-map score of restricted communication (SPEC §8; the score itself with perfect
//! communication).

use anyhow::{Result, bail};
use clap::Args;
use firefront_sim::evaluation::{EvalReport, Summary, evaluate};
use firefront_sim::seeds::TEST_SEEDS;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use crate::common::{ActArgs, Resolved, ScenarioArgs, resolve_policy};
use crate::paper;

/// Runs K episodes with seeds S … S+K−1 and prints All (mean), Best (mean of the best 10 %),
/// Intermediate (middle 80 %) and Worst (worst 10 %) of the score (fire miss, lower is better).
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// `still`, `random`, `heuristic`, `oracle` (the heuristic's rule on the truth: a
    /// perfect-information reference), or the path of a trained model.
    #[arg(long, default_value = "heuristic")]
    pub policy: String,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub act: ActArgs,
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
    /// Also run the heuristic and the oracle (the heuristic's rule on the truth) on the same
    /// seeds and print their rows, and, for 3 UAVs, the paper's Table 5 rows of this UAV type.
    #[arg(long)]
    pub compare: bool,
}

#[derive(Serialize)]
struct JsonReport<'a> {
    uav: String,
    agents: usize,
    episodes: usize,
    first_seed: u64,
    observe: bool,
    threads: usize,
    /// The communication setting (SPEC §8).
    comm: &'a firefront_sim::CommConfig,
    /// The scenario file's name (SPEC §10), when one was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    scenario: Option<String>,
    /// A trained model's spreading separation as deployed (absent: argmax, or a built-in policy).
    #[serde(skip_serializing_if = "Option::is_none")]
    spread: Option<u32>,
    #[serde(flatten)]
    report: &'a EvalReport,
    /// The heuristic's Table 5 row on the same seeds (with --compare).
    #[serde(skip_serializing_if = "Option::is_none")]
    heuristic_summary: Option<Summary>,
    /// The oracle's Table 5 row on the same seeds (with --compare).
    #[serde(skip_serializing_if = "Option::is_none")]
    oracle_summary: Option<Summary>,
}

pub fn run(args: &EvalArgs) -> Result<()> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let Some(_) = args.first_seed.checked_add(args.episodes as u64) else {
        bail!("--first-seed {} + --episodes {} overflows", args.first_seed, args.episodes);
    };
    let Resolved { config: cfg, spread, factory } = resolve_policy(&args.policy, &args.scenario, &args.act)?;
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
    // The references on the same seeds and scenario, each as `--policy NAME` would run it.
    let reference = |name: &str| -> Result<Summary> {
        let scenario = ScenarioArgs {
            uav: Some(cfg.uav.kind),
            agents: Some(cfg.uav.agents),
            env_config: args.scenario.env_config.clone(),
            scenario: args.scenario.scenario.clone(),
            comm: args.scenario.comm.clone(),
        };
        let Resolved { config, factory, .. } = resolve_policy(name, &scenario, &ActArgs::default())?;
        bar.set_position(0);
        Ok(evaluate(&config, factory.as_ref(), &seeds, threads, false, &|| bar.inc(1))?.summary)
    };
    let (heuristic, oracle) =
        if args.compare { (Some(reference("heuristic")?), Some(reference("oracle")?)) } else { (None, None) };
    bar.finish_and_clear();
    if args.json {
        let out = JsonReport {
            uav: cfg.uav.kind.to_string(),
            agents: cfg.uav.agents,
            episodes: args.episodes,
            first_seed: args.first_seed,
            observe: args.observe,
            threads,
            comm: &cfg.comm,
            scenario: scenario_name(&args.scenario),
            spread,
            report: &report,
            heuristic_summary: heuristic,
            oracle_summary: oracle,
        };
        println!("{}", serde_json::to_string(&out)?);
        return Ok(());
    }
    let s = report.summary;
    println!(
        "policy {}{}, {} {} UAV(s), {} episode(s) from seed {}{}",
        report.policy,
        spread.map(|r| format!(" (spreading {r})")).unwrap_or_default(),
        cfg.uav.agents,
        cfg.uav.kind,
        args.episodes,
        args.first_seed,
        comm_label(&cfg.comm)
    );
    if let Some(name) = scenario_name(&args.scenario) {
        println!("scenario {name}");
    }
    let row = |label: &str, r: [f64; 4], digits: usize| {
        println!("{label:>16} {:>8.digits$} {:>8.digits$} {:>8.digits$} {:>8.digits$}", r[0], r[1], r[2], r[3])
    };
    println!("{:>16} {:>8} {:>8} {:>8} {:>8}", "", "All", "Best", "Interm.", "Worst");
    row("score", [s.all, s.best, s.intermediate, s.worst], 3);
    let o = report.own_summary;
    row("own-map", [o.all, o.best, o.intermediate, o.worst], 3);
    if report.false_flags.iter().any(|&f| f > 0.0) {
        let f = firefront_sim::evaluation::summarize(&report.false_flags);
        row("false flags", [f.all, f.best, f.intermediate, f.worst], 3);
    }
    if let (Some(h), Some(o)) = (heuristic, oracle) {
        row("heuristic", [h.all, h.best, h.intermediate, h.worst], 3);
        row("oracle", [o.all, o.best, o.intermediate, o.worst], 3);
        if cfg.uav.agents == paper::TABLE5_AGENTS {
            for (method, kind, r) in paper::TABLE5 {
                if kind == cfg.uav.kind {
                    row(&format!("paper {method}"), r, 2);
                }
            }
        } else {
            println!("(the paper's Table 5 is for {} UAVs)", paper::TABLE5_AGENTS);
        }
    }
    println!(
        "{:.0} UAV-team steps/s on {} thread(s){}",
        report.env_steps_per_sec,
        threads,
        if args.observe { ", observations rendered" } else { "" }
    );
    Ok(())
}

/// The name of `--scenario`'s file (its stem), if given.
fn scenario_name(s: &ScenarioArgs) -> Option<String> {
    s.scenario.as_ref().map(|p| p.file_stem().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into()))
}

/// The communication setting for the table's header: empty for perfect communication.
fn comm_label(c: &firefront_sim::CommConfig) -> String {
    if c.is_full() {
        return String::new();
    }
    format!(", comm range {} loss {}{}", c.range, c.loss, if c.relay { "" } else { " no relay" })
}

//! `firefront report`: evaluates every shipped model and the heuristic on the test seeds and
//! writes the results page (docs/results.md) with its figures — paper Table 5, Fig. 5
//! (learning curves), Fig. 6 (fire miss over time) and Fig. 7 (scalability) — and ours, Fig. 8
//! (score and own-map fire miss against the communication range, SPEC §8), and the
//! "Robustness" section: [`crate::suite`] on the scenarios of `--scenarios` (SPEC §10) for every
//! model, at each team size of `--suite-agents` the model serves, with one heat map per UAV type
//! and team size.
//!
//! Models are the directories under `--models` holding `config.toml` and `model.safetensors`;
//! their `config.toml` names the method (`method = "msta"`, `"vdn"`, …), the UAV type and the
//! team they were trained with. MSTA, VDN and QMIX serve any team size; INDI and JOINT (and a
//! method this command does not know) only the size they were trained with. A model that cannot
//! be loaded or evaluated gets no row or point and is listed under "Not evaluated". The
//! built-in `random` and `still` policies appear in Table 5 as lower baselines.
//!
//! One model per method and UAV type represents the method in Figs. 6 and 7: the one whose
//! shipped network has the lowest validation All in its `train.csv` (validation seeds, never the
//! test seeds).
//! Training wall-clock comes from `train.csv` (`wall_s`) at the shipped network's episode —
//! the best-validation row, unless the model directory's optional `shipped.toml` says
//! `episode = E` — and at the run's last row.
//!
//! The page is deterministic: evaluations depend only on their seeds, the bootstrap intervals
//! use a fixed resampling seed, rows are sorted, and nothing about the report run itself (time,
//! speed, paths outside the arguments) is written.
//!
//! | file | what |
//! |---|---|
//! | [`cache`] | the evaluations kept on disk (`--cache`), so that an interrupted report goes on where it stopped |
//! | [`discovery`] | the model directories under `--models`, and the model that represents each method |
//! | [`jobs`] | the evaluations the page needs, each run once, and the `firefront eval` command of each |
//! | [`page`] | the Markdown page and its figures |

pub mod cache;
pub mod discovery;
pub mod jobs;
mod page;

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use firefront_sim::UavKind;
use firefront_sim::seeds::TEST_SEEDS;
use firefront_sim::stats::BOOTSTRAP_RESAMPLES;

use self::cache::EvalCache;
use self::discovery::{discover, representatives};
use self::page::Page;
use crate::common::parse_kind;

/// `--uav`'s default; the page's command line leaves out a `--uav` equal to it.
const DEFAULT_UAV: &str = "fixed-wing,multi-copter";

/// `--team-sizes`' default; the page's command line leaves out `--team-sizes` equal to it.
const DEFAULT_TEAM_SIZES: &str = "1,2,3,5,7,9";

/// `--comm-ranges`' default (issue 19); the page's command line leaves it out when equal.
const DEFAULT_COMM_RANGES: &str = "inf,40,20,10,5";

/// `--comm-losses`' default; the page's command line leaves it out when equal.
const DEFAULT_COMM_LOSSES: &str = "0,0.5";

/// `--scenarios`' default (the public suite, SPEC §10); the page's command line leaves it out.
const DEFAULT_SCENARIOS: &str = "scenarios";

/// `--suite-agents`' default (issue 32: 3 UAVs, and 9 for the models that serve 9).
const DEFAULT_SUITE_AGENTS: &str = "3,9";

/// Writes the results page: Table 5 with bootstrap intervals and the paper's figures, the
/// learning curves, the fire miss over time and the scalability figure, and the commands that
/// reproduce each number.
#[derive(Args, Debug)]
pub struct ReportArgs {
    /// Directory of model directories (each with config.toml and model.safetensors).
    #[arg(long, value_name = "DIR", default_value = "models")]
    pub models: PathBuf,
    /// Test episodes per evaluation (seeds --first-seed … --first-seed + N − 1).
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub seeds: usize,
    /// Seed of the first episode; the default is the first test seed, never used in training.
    #[arg(long, default_value_t = TEST_SEEDS.start)]
    pub first_seed: u64,
    /// The Markdown page to write.
    #[arg(long, value_name = "FILE", default_value = "docs/results.md")]
    pub out: PathBuf,
    /// Directory of the figures [default: --out without its extension, e.g. docs/results/].
    #[arg(long, value_name = "DIR")]
    pub figures: Option<PathBuf>,
    /// UAV types to report, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = DEFAULT_UAV, value_parser = parse_kind)]
    pub uav: Vec<UavKind>,
    /// Team sizes of the scalability figure (Fig. 7), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = DEFAULT_TEAM_SIZES)]
    pub team_sizes: Vec<usize>,
    /// Link ranges in cells of the restricted-communication figure (Fig. 8, SPEC §8),
    /// comma-separated whole numbers or `inf` (no limit); 3 UAVs.
    #[arg(long, value_delimiter = ',', default_value = DEFAULT_COMM_RANGES, value_parser = parse_comm_range)]
    pub comm_ranges: Vec<Option<u32>>,
    /// Link losses of Fig. 8, comma-separated, each in [0, 1) with at most three decimals.
    #[arg(long, value_delimiter = ',', default_value = DEFAULT_COMM_LOSSES, value_parser = parse_comm_loss)]
    pub comm_losses: Vec<u32>,
    /// Scenario files or directories of the Robustness section (`firefront suite --scenarios`),
    /// comma-separated.
    #[arg(long, value_name = "DIR_OR_FILES", value_delimiter = ',', default_value = DEFAULT_SCENARIOS)]
    pub scenarios: Vec<PathBuf>,
    /// Team sizes of the Robustness section, comma-separated: one suite per UAV type and size,
    /// each with the models that serve it.
    #[arg(long, value_name = "N,…", value_delimiter = ',', default_value = DEFAULT_SUITE_AGENTS)]
    pub suite_agents: Vec<usize>,
    /// Bootstrap resamples of the 95 % interval of All.
    #[arg(long, default_value_t = BOOTSTRAP_RESAMPLES)]
    pub resamples: usize,
    /// Worker threads [default: one per core].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Directory where each evaluation is kept as it finishes, keyed by this binary, the
    /// policy's files, the world and the seeds: a report interrupted, or run again after a
    /// model was added, evaluates only what is not there yet.
    #[arg(long, value_name = "DIR", default_value = "runs/report-cache")]
    pub cache: PathBuf,
    /// Evaluate everything afresh, reading and writing no cache.
    #[arg(long)]
    pub no_cache: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The order of the UAV types in the jobs and on the page.
fn kind_rank(kind: UavKind) -> usize {
    match kind {
        UavKind::FixedWing => 0,
        UavKind::MultiCopter => 1,
    }
}

/// A range of `--comm-ranges`: `inf` or a whole number of cells.
fn parse_comm_range(s: &str) -> std::result::Result<Option<u32>, String> {
    match s.trim() {
        "inf" => Ok(None),
        t => t.parse().map(Some).map_err(|_| format!("`{t}` is not `inf` or a whole number of cells")),
    }
}

/// A loss of `--comm-losses`, in thousandths.
fn parse_comm_loss(s: &str) -> std::result::Result<u32, String> {
    let p: f64 = s.trim().parse().map_err(|_| format!("`{s}` is not a number"))?;
    let permille = (p * 1000.0).round();
    if !(0.0..1.0).contains(&p) || (permille - p * 1000.0).abs() > 1e-9 {
        return Err(format!("`{s}` is not a probability in [0, 1) with at most three decimals"));
    }
    Ok(permille as u32)
}

/// The points of Fig. 8: every range with every loss, ranges from unlimited down, each once.
fn comm_points(ranges: &[Option<u32>], losses: &[u32]) -> Vec<jobs::CommPoint> {
    let mut ranges = ranges.to_vec();
    ranges.sort_by_key(|r| std::cmp::Reverse(r.unwrap_or(u32::MAX)));
    ranges.dedup();
    let mut losses = losses.to_vec();
    losses.sort();
    losses.dedup();
    losses.iter().flat_map(|&l| ranges.iter().map(move |&r| jobs::CommPoint { range: r, loss_permille: l })).collect()
}

/// The Robustness section: the suite of every model on `--scenarios` at `--suite-agents`, its
/// heat maps written into `figures`.
fn robustness(
    args: &ReportArgs,
    kinds: &[UavKind],
    threads: usize,
    cache: Option<&EvalCache>,
    figures: &std::path::Path,
) -> Result<String> {
    let suite = crate::suite::SuiteArgs {
        episodes: args.seeds,
        first_seed: args.first_seed,
        agents: args.suite_agents.clone(),
        uav: kinds.to_vec(),
        scenarios: args.scenarios.clone(),
        policies: Vec::new(),
        models: args.models.clone(),
        resamples: args.resamples,
        threads: Some(threads),
        cache: None,
        json: false,
        out: Some(figures.to_path_buf()),
        markdown: None,
        quiet: args.quiet,
    };
    let report = crate::suite::build_with(&suite, cache).context("the Robustness section")?;
    crate::suite::write_figures(&report, figures)?;
    let page_dir = args.out.parent().unwrap_or(std::path::Path::new(""));
    let mut md = String::new();
    crate::suite::markdown(&mut md, &report, figures, page_dir, &crate::suite::command_line(&suite), "##")?;
    Ok(md)
}

/// Runs `firefront report`.
pub fn run(args: &ReportArgs) -> Result<()> {
    if args.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    if args.first_seed.checked_add(args.seeds as u64).is_none() {
        bail!("--first-seed {} + --seeds {} overflows", args.first_seed, args.seeds);
    }
    if args.team_sizes.contains(&0) {
        bail!("--team-sizes must be at least 1");
    }
    let threads = match args.threads {
        Some(0) => bail!("--threads must be at least 1"),
        Some(t) => t,
        None => std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    };
    let mut kinds = args.uav.clone();
    kinds.sort_by_key(|k| kind_rank(*k));
    kinds.dedup();
    let mut sizes = args.team_sizes.clone();
    sizes.sort();
    sizes.dedup();
    let figures = args.figures.clone().unwrap_or_else(|| args.out.with_extension(""));
    let mut problems = Vec::new();
    let models = discover(&args.models, &mut problems)?;
    let reps = representatives(&models);

    let comms = comm_points(&args.comm_ranges, &args.comm_losses);
    let jobs = jobs::plan(&kinds, &sizes, &comms, &models, &reps);
    let cache = if args.no_cache {
        None
    } else {
        Some(EvalCache::open(&args.cache).context("--cache (--no-cache runs without one)")?)
    };
    let (results, commands) = jobs::run_all(&jobs, &kinds, &models, args, threads, cache.as_ref(), &mut problems);
    let robustness = robustness(args, &kinds, threads, cache.as_ref(), &figures)?;

    std::fs::create_dir_all(&figures).with_context(|| format!("cannot create {}", figures.display()))?;
    let page = Page {
        args,
        kinds: &kinds,
        sizes: &sizes,
        comms: &comms,
        models: &models,
        reps: &reps,
        results: &results,
        figures: &figures,
        robustness: &robustness,
    };
    let mut md = String::new();
    page.write(&mut md, &commands, &problems)?;
    if let Some(parent) = args.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
    }
    std::fs::write(&args.out, md).with_context(|| format!("cannot write {}", args.out.display()))?;
    eprintln!("wrote {} and its figures in {}", args.out.display(), figures.display());
    Ok(())
}

//! `firefront suite`: policies × scenarios on the test seeds (SPEC §10, issue 32). For each UAV
//! type and team size asked for, every policy runs every scenario on the same seeds as the
//! heuristic, and each cell reports:
//!
//! - **All** (the mean score, lower is better) with its 95 % bootstrap interval, beside the
//!   heuristic's on the same seeds and scenario;
//! - the **ratio to the heuristic**, `mean(P) / mean(H)`, with its *paired* bootstrap interval:
//!   a resample draws episodes (seeds) with replacement and takes the ratio of the two means at
//!   the same episodes, so the interval reflects the difference between the policies, not the
//!   spread of the fires;
//! - the share of the **heuristic-to-oracle gap** the policy closes, `(H − P) / (H − O)`, where
//!   the oracle is the heuristic's rule acting on the truth ([`firefront_sim::policy::Oracle`]);
//!   defined only where the oracle beats the heuristic (`O < H`), else left empty.
//!
//! Per policy, the suite's summary is the **geometric mean of the ratios** over the scenarios,
//! with a bootstrap interval that resamples the episodes of every scenario jointly in each
//! resample, and the **worst scenario's ratio**. The oracle is always there as a reference row.
//! All intervals use [`BOOTSTRAP_SEED`], so the output is the same on every run.
//!
//! Output: a table on stdout (or one JSON object with `--json`), an SVG heat map of the ratios
//! per suite under `--out DIR` (`robustness-UAV-N.svg`), and with `--markdown FILE` the tables
//! as a Markdown section (what `firefront report` puts in its "Robustness" section). Models
//! come from `--policies` or, by default, every model under `--models` that serves the UAV type
//! and team size; one that does not is skipped with a note, or refused when named explicitly.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use firefront_sim::UavKind;
use firefront_sim::evaluation::EvalReport;
use firefront_sim::policy;
use firefront_sim::scenario::Scenario;
use firefront_sim::seeds::TEST_SEEDS;
use firefront_sim::stats::{BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, bootstrap_mean_interval, bootstrap_paired_interval};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;

use crate::common::{CommArgs, ScenarioArgs, parse_kind};
use crate::figure::{self, Heatmap};
use crate::report::cache::EvalCache;
use crate::report::discovery::{Model, discover, read_model};
use crate::report::jobs::evaluate_policy;

/// Runs policies × scenarios on the test seeds and compares each with the heuristic on the same
/// seeds: All with its 95 % interval, the ratio to the heuristic with its paired interval, the
/// share of the heuristic-to-oracle gap closed, and per policy the geometric mean and worst
/// ratio over the scenarios.
#[derive(Args, Debug, Clone)]
pub struct SuiteArgs {
    /// Test episodes per policy and scenario (seeds --first-seed … --first-seed + N − 1).
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub episodes: usize,
    /// Seed of the first episode; the default is the first test seed, never used in training.
    #[arg(long, default_value_t = TEST_SEEDS.start)]
    pub first_seed: u64,
    /// Team sizes, comma-separated: one suite per UAV type and team size.
    #[arg(long, value_name = "N,…", value_delimiter = ',', default_value = "3")]
    pub agents: Vec<usize>,
    /// UAV types, comma-separated (`fixed-wing`, `multi-copter`).
    #[arg(long, value_name = "KIND,…", value_delimiter = ',', default_value = "fixed-wing", value_parser = parse_kind)]
    pub uav: Vec<UavKind>,
    /// Scenario files, or directories whose `*.toml` files are scenarios (by name),
    /// comma-separated; the public suite is scenarios/.
    #[arg(long, value_name = "DIR_OR_FILES", value_delimiter = ',', default_value = "scenarios")]
    pub scenarios: Vec<PathBuf>,
    /// Policies, comma-separated: built-in names (`heuristic`, `oracle`, `random`, `still`) or
    /// model directories [default: every model under --models that serves the UAV type and team
    /// size]. A named model that serves none of the suites is an error.
    #[arg(long, value_name = "POLICY,…", value_delimiter = ',')]
    pub policies: Vec<String>,
    /// Directory of model directories, for the default --policies.
    #[arg(long, value_name = "DIR", default_value = "models")]
    pub models: PathBuf,
    /// Bootstrap resamples of every interval.
    #[arg(long, default_value_t = BOOTSTRAP_RESAMPLES)]
    pub resamples: usize,
    /// Worker threads [default: one per core].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Keep each evaluation in DIR as it finishes and read it from there when run again (the
    /// cache of `firefront report`: keyed by this binary, the policy's files, the world and the
    /// seeds) [default: no cache].
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Print one JSON object instead of the tables.
    #[arg(long)]
    pub json: bool,
    /// Directory of the heat maps of the ratio to the heuristic, one per suite
    /// (`robustness-UAV-N.svg`) [default: no figure].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Also write the tables as a Markdown section to FILE, linking the heat maps of --out
    /// (required with it).
    #[arg(long, value_name = "FILE", requires = "out")]
    pub markdown: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// A scenario of the suite.
#[derive(Debug, Clone, Serialize)]
pub struct ScenarioInfo {
    /// The file's stem (`nominal`, `gnss`, …).
    pub name: String,
    /// The file as given.
    pub file: PathBuf,
    /// The file's `description`, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
}

/// One policy in one scenario.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    /// The scenario's name.
    pub scenario: String,
    /// Mean score.
    pub all: f64,
    /// Its 95 % bootstrap interval.
    pub all_interval: [f64; 2],
    /// The heuristic's mean score on the same seeds.
    pub heuristic_all: f64,
    /// `all / heuristic_all`.
    pub ratio: f64,
    /// Paired bootstrap interval of the ratio (same resampled episodes for both).
    pub ratio_interval: [f64; 2],
    /// `(H − P) / (H − O)`; `None` where the oracle does not beat the heuristic.
    pub gap_closed: Option<f64>,
    /// Mean false flags (SPEC §10).
    pub false_flags: f64,
}

/// The summary of a policy over the scenarios it ran.
#[derive(Debug, Clone, Serialize)]
pub struct Overall {
    /// Geometric mean of the ratios to the heuristic.
    pub geomean_ratio: f64,
    /// Its bootstrap interval (the episodes of every scenario resampled jointly).
    pub geomean_interval: [f64; 2],
    /// The scenario of the highest ratio.
    pub worst_scenario: String,
    /// That ratio.
    pub worst_ratio: f64,
    /// Its paired interval.
    pub worst_interval: [f64; 2],
    /// Scenarios in the summary (fewer than the suite's where an evaluation failed).
    pub scenarios: usize,
}

/// A policy's row.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Short name: the built-in's or the model directory's.
    pub name: String,
    /// What `eval --policy` takes.
    pub policy: String,
    /// The oracle's reference row.
    pub reference: bool,
    /// One per scenario; `None` where the evaluation failed (see the notes).
    pub cells: Vec<Option<Cell>>,
    /// `None` when no scenario ran.
    pub overall: Option<Overall>,
}

/// One suite: a UAV type and team size across the scenarios.
#[derive(Debug, Clone, Serialize)]
pub struct Suite {
    /// UAV type.
    pub uav: String,
    /// Team size.
    pub agents: usize,
    /// The heuristic's mean score and interval per scenario.
    pub heuristic: Vec<Option<(f64, [f64; 2])>>,
    /// The policies, then the oracle.
    pub rows: Vec<Row>,
    /// Models skipped and evaluations that failed.
    pub notes: Vec<String>,
}

/// Everything a suite run produced.
#[derive(Debug, Clone, Serialize)]
pub struct SuiteReport {
    /// Episodes per cell.
    pub episodes: usize,
    /// First seed.
    pub first_seed: u64,
    /// Bootstrap resamples.
    pub resamples: usize,
    /// The scenarios, in column order.
    pub scenarios: Vec<ScenarioInfo>,
    /// One per UAV type and team size.
    pub suites: Vec<Suite>,
}

/// A policy to run: what `eval --policy` takes and its short name.
#[derive(Debug, Clone)]
struct Candidate {
    name: String,
    policy: String,
    /// The model, for the serving check; `None` for a built-in.
    model: Option<Model>,
    /// Named on the command line (an error where it serves no suite, not a note).
    explicit: bool,
}

/// Runs `firefront suite`.
pub fn run(args: &SuiteArgs) -> Result<()> {
    let report = build(args)?;
    if let Some(dir) = &args.out {
        write_figures(&report, dir)?;
    }
    if let Some(file) = &args.markdown {
        let dir = args.out.as_deref().unwrap_or(Path::new("."));
        let mut md = String::new();
        markdown(&mut md, &report, dir, file.parent().unwrap_or(Path::new("")), &command_line(args), "#")?;
        std::fs::write(file, md).with_context(|| format!("cannot write {}", file.display()))?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", text(&report));
    }
    Ok(())
}

/// Checks the arguments, runs every suite and computes its statistics.
pub fn build(args: &SuiteArgs) -> Result<SuiteReport> {
    let cache = args.cache.as_deref().map(EvalCache::open).transpose()?;
    build_with(args, cache.as_ref())
}

/// [`build`] with the evaluation cache `cache` (`--cache` is not read).
pub fn build_with(args: &SuiteArgs, cache: Option<&EvalCache>) -> Result<SuiteReport> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    if args.first_seed.checked_add(args.episodes as u64).is_none() {
        bail!("--first-seed {} + --episodes {} overflows", args.first_seed, args.episodes);
    }
    if args.agents.is_empty() || args.agents.contains(&0) {
        bail!("--agents must be at least 1");
    }
    if args.resamples == 0 {
        bail!("--resamples must be at least 1");
    }
    let threads = match args.threads {
        Some(0) => bail!("--threads must be at least 1"),
        Some(t) => t,
        None => std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    };
    let scenarios = scenario_files(&args.scenarios)?;
    let (candidates, unreadable) = candidates(args)?;
    let mut kinds = args.uav.clone();
    kinds.dedup();
    let mut sizes = args.agents.clone();
    sizes.dedup();
    // Which candidates each suite runs, and the notes of those it skips.
    let mut plan = Vec::new();
    for &kind in &kinds {
        for &agents in &sizes {
            let mut notes = unreadable.clone();
            let mut runs = Vec::new();
            for c in &candidates {
                match &c.model {
                    Some(m) if m.kind != kind => {
                        if c.explicit {
                            notes.push(format!("`{}` skipped: a {} model", c.name, m.kind));
                        }
                    }
                    Some(m) if !m.serves(agents) => {
                        notes.push(format!("`{}` skipped: serves only {} UAVs", c.name, m.trained_agents));
                    }
                    _ => runs.push(c.clone()),
                }
            }
            plan.push((kind, agents, runs, notes));
        }
    }
    for c in candidates.iter().filter(|c| c.explicit && c.model.is_some()) {
        if !plan.iter().any(|(_, _, runs, _)| runs.iter().any(|r| r.policy == c.policy)) {
            let m = c.model.as_ref().expect("a model");
            bail!(
                "the model `{}` ({} UAVs, trained with {}) cannot serve any suite asked for (--uav {}, --agents {})",
                c.policy,
                m.kind,
                m.trained_agents,
                kinds.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(","),
                sizes.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(",")
            );
        }
    }
    let evaluations: usize = plan
        .iter()
        .map(|(_, _, runs, _)| runs.iter().filter(|r| r.policy != "heuristic" && r.policy != "oracle").count() + 2)
        .sum();
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let total = (evaluations * scenarios.len() * args.episodes) as u64;
        ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} suite [{bar:30}] {pos}/{len} episodes, eta {eta} {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let seeds: Vec<u64> = (0..args.episodes as u64).map(|k| args.first_seed + k).collect();
    let mut suites = Vec::new();
    for (kind, agents, runs, mut notes) in plan {
        let eval = |policy: &str, name: &str, notes: &mut Vec<String>| -> Vec<Option<EvalReport>> {
            scenarios
                .iter()
                .map(|s| {
                    bar.set_message(format!("{name}, {} · {agents} {kind}", s.name));
                    let world = ScenarioArgs {
                        uav: Some(kind),
                        agents: Some(agents),
                        env_config: None,
                        scenario: Some(s.file.clone()),
                        comm: CommArgs::default(),
                    };
                    match evaluate_policy(policy, &world, &seeds, threads, cache, &bar) {
                        Ok(r) => Some(r),
                        Err(e) => {
                            bar.inc(seeds.len() as u64);
                            notes.push(format!("`{name}` in `{}` with {agents} {kind} UAVs: {e:#}", s.name));
                            None
                        }
                    }
                })
                .collect()
        };
        let heuristic = eval("heuristic", "heuristic", &mut notes);
        let oracle = eval("oracle", "oracle", &mut notes);
        let mut rows = Vec::new();
        for c in &runs {
            let reports = match c.policy.as_str() {
                "heuristic" => heuristic.clone(),
                "oracle" => continue,
                _ => eval(&c.policy, &c.name, &mut notes),
            };
            rows.push(row(&c.name, &c.policy, false, &reports, &heuristic, &oracle, &scenarios, args.resamples));
        }
        rows.push(row("oracle", "oracle", true, &oracle, &heuristic, &oracle, &scenarios, args.resamples));
        let heuristic = heuristic
            .iter()
            .map(|r| {
                r.as_ref().map(|r| {
                    let (lo, hi) = bootstrap_mean_interval(&r.scores, args.resamples, 0.95, BOOTSTRAP_SEED);
                    (r.summary.all, [lo, hi])
                })
            })
            .collect();
        suites.push(Suite { uav: kind.to_string(), agents, heuristic, rows, notes });
    }
    bar.finish_and_clear();
    Ok(SuiteReport {
        episodes: args.episodes,
        first_seed: args.first_seed,
        resamples: args.resamples,
        scenarios,
        suites,
    })
}

/// The scenario files of `--scenarios`: files as given, directories as their `*.toml` files by
/// name; each must load as a scenario, and names must differ.
fn scenario_files(paths: &[PathBuf]) -> Result<Vec<ScenarioInfo>> {
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("cannot read the scenario directory {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && f.extension().is_some_and(|x| x == "toml"))
                .collect();
            found.sort();
            if found.is_empty() {
                bail!("no scenario files (*.toml) in {}", p.display());
            }
            files.extend(found);
        } else if p.is_file() {
            files.push(p.clone());
        } else {
            bail!("no scenario file or directory {}", p.display());
        }
    }
    let mut out: Vec<ScenarioInfo> = Vec::new();
    for file in files {
        let s = Scenario::load(&file).with_context(|| format!("invalid scenario file {}", file.display()))?;
        let name = file.file_stem().map_or_else(|| file.display().to_string(), |n| n.to_string_lossy().into());
        if out.iter().any(|o| o.name == name) {
            bail!("two scenarios named `{name}`: {}", file.display());
        }
        out.push(ScenarioInfo { name, file, description: s.description });
    }
    Ok(out)
}

/// The policies of `--policies`, or every model under `--models` with a note for each model
/// directory that cannot be read.
fn candidates(args: &SuiteArgs) -> Result<(Vec<Candidate>, Vec<String>)> {
    let mut out: Vec<Candidate> = Vec::new();
    if args.policies.is_empty() {
        let mut problems = Vec::new();
        for m in discover(&args.models, &mut problems)? {
            let policy = m.path.display().to_string();
            out.push(Candidate { name: m.name.clone(), policy, model: Some(m), explicit: false });
        }
        let notes = problems.into_iter().map(|p| format!("skipped, cannot be read: {p}")).collect();
        return Ok((out, notes));
    }
    for p in &args.policies {
        let p = p.trim();
        if out.iter().any(|c| c.policy == p) {
            continue;
        }
        if policy::builtin(p).is_some() {
            out.push(Candidate { name: p.into(), policy: p.into(), model: None, explicit: true });
            continue;
        }
        let path = Path::new(p);
        let dir = if path.is_file() { path.parent().unwrap_or(Path::new(".")) } else { path };
        if !dir.join("config.toml").is_file() {
            bail!(
                "unknown policy `{p}`: expected one of {} or a model directory (with config.toml)",
                policy::BUILTIN.join(", ")
            );
        }
        let name = dir.file_name().map_or_else(|| p.to_string(), |n| n.to_string_lossy().into());
        let model = read_model(&name, dir).with_context(|| format!("cannot read the model {p}"))?;
        out.push(Candidate { name, policy: p.into(), model: Some(model), explicit: true });
    }
    Ok((out, Vec::new()))
}

/// A policy's row from its evaluations, against the heuristic's and the oracle's.
#[allow(clippy::too_many_arguments)]
fn row(
    name: &str,
    policy: &str,
    reference: bool,
    reports: &[Option<EvalReport>],
    heuristic: &[Option<EvalReport>],
    oracle: &[Option<EvalReport>],
    scenarios: &[ScenarioInfo],
    resamples: usize,
) -> Row {
    let ratio = |m: &[Vec<f64>]| m[0][0] / m[0][1];
    let mut cells = Vec::new();
    // The paired samples of every scenario that ran, for the geometric mean.
    let mut groups: Vec<Vec<&[f64]>> = Vec::new();
    for (k, s) in scenarios.iter().enumerate() {
        let (Some(p), Some(h)) = (&reports[k], &heuristic[k]) else {
            cells.push(None);
            continue;
        };
        let (lo, hi) = bootstrap_mean_interval(&p.scores, resamples, 0.95, BOOTSTRAP_SEED);
        let pair = vec![&p.scores[..], &h.scores[..]];
        let (rlo, rhi) = bootstrap_paired_interval(std::slice::from_ref(&pair), resamples, 0.95, BOOTSTRAP_SEED, ratio);
        let (pa, ha) = (p.summary.all, h.summary.all);
        let gap_closed =
            oracle[k].as_ref().map(|o| o.summary.all).filter(|&oa| oa < ha).map(|oa| (ha - pa) / (ha - oa));
        groups.push(pair);
        cells.push(Some(Cell {
            scenario: s.name.clone(),
            all: pa,
            all_interval: [lo, hi],
            heuristic_all: ha,
            ratio: pa / ha,
            ratio_interval: [rlo, rhi],
            gap_closed,
            false_flags: p.false_flags_mean,
        }));
    }
    let ran: Vec<&Cell> = cells.iter().flatten().collect();
    let overall = (!ran.is_empty()).then(|| {
        let geomean = |m: &[Vec<f64>]| (m.iter().map(|g| (g[0] / g[1]).ln()).sum::<f64>() / m.len() as f64).exp();
        let point = (ran.iter().map(|c| c.ratio.ln()).sum::<f64>() / ran.len() as f64).exp();
        let (lo, hi) = bootstrap_paired_interval(&groups, resamples, 0.95, BOOTSTRAP_SEED, geomean);
        let worst = ran.iter().max_by(|a, b| a.ratio.total_cmp(&b.ratio)).expect("not empty");
        Overall {
            geomean_ratio: point,
            geomean_interval: [lo, hi],
            worst_scenario: worst.scenario.clone(),
            worst_ratio: worst.ratio,
            worst_interval: worst.ratio_interval,
            scenarios: ran.len(),
        }
    });
    Row { name: name.into(), policy: policy.into(), reference, cells, overall }
}

/// The heat map's file name for a suite.
pub fn figure_name(suite: &Suite) -> String {
    format!("robustness-{}-{}.svg", suite.uav, suite.agents)
}

/// Writes one heat map per suite into `dir`.
pub fn write_figures(report: &SuiteReport, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for suite in &report.suites {
        let mut columns: Vec<String> = report.scenarios.iter().map(|s| s.name.clone()).collect();
        columns.push("geo. mean".into());
        let rows = suite.rows.iter().map(|r| if r.reference { "oracle (reference)".into() } else { r.name.clone() });
        let values = suite
            .rows
            .iter()
            .map(|r| {
                let mut v: Vec<Option<f64>> = r.cells.iter().map(|c| c.as_ref().map(|c| c.ratio)).collect();
                v.push(r.overall.as_ref().map(|o| o.geomean_ratio));
                v
            })
            .collect();
        let map = Heatmap {
            title: format!(
                "Score ratio to the heuristic, {} {} UAVs, {} episodes (below 1: better)",
                suite.agents, suite.uav, report.episodes
            ),
            rows: rows.collect(),
            columns,
            values,
        };
        let path = dir.join(figure_name(suite));
        std::fs::write(&path, figure::heatmap_svg(&map)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// `x` with three decimals, `–` for NaN.
fn f3(x: f64) -> String {
    if x.is_finite() { format!("{x:.3}") } else { "–".into() }
}

/// `x [lo, hi]`.
fn with_interval(x: f64, i: [f64; 2]) -> String {
    format!("{} [{}, {}]", f3(x), f3(i[0]), f3(i[1]))
}

/// The three tables of a suite as rows of cells: All, ratio to the heuristic, gap closed.
fn tables(report: &SuiteReport, suite: &Suite) -> [Vec<Vec<String>>; 3] {
    let names: Vec<String> = report.scenarios.iter().map(|s| s.name.clone()).collect();
    let label = |r: &Row| if r.reference { "oracle (reference)".to_string() } else { r.name.clone() };
    let header = |extra: &[&str]| {
        let mut h = vec!["policy".to_string()];
        h.extend(names.iter().cloned());
        h.extend(extra.iter().map(|s| s.to_string()));
        h
    };
    let mut all = vec![header(&[])];
    let mut h = vec!["heuristic (denominator)".to_string()];
    h.extend(suite.heuristic.iter().map(|c| c.map_or("–".into(), |(a, i)| with_interval(a, i))));
    all.push(h);
    let mut ratio = vec![header(&["geo. mean", "worst"])];
    let mut gap = vec![header(&[])];
    for r in &suite.rows {
        let cell = |f: &dyn Fn(&Cell) -> String| -> Vec<String> {
            let mut v = vec![label(r)];
            v.extend(r.cells.iter().map(|c| c.as_ref().map_or("–".into(), f)));
            v
        };
        all.push(cell(&|c| with_interval(c.all, c.all_interval)));
        let mut q = cell(&|c| with_interval(c.ratio, c.ratio_interval));
        match &r.overall {
            Some(o) => {
                let partial =
                    if o.scenarios < names.len() { format!(" ({}/{})", o.scenarios, names.len()) } else { "".into() };
                q.push(format!("{}{partial}", with_interval(o.geomean_ratio, o.geomean_interval)));
                q.push(format!("{} ({})", with_interval(o.worst_ratio, o.worst_interval), o.worst_scenario));
            }
            None => q.extend(["–".to_string(), "–".to_string()]),
        }
        ratio.push(q);
        gap.push(cell(&|c| c.gap_closed.map_or("–".into(), f3)));
    }
    [all, ratio, gap]
}

const TITLES: [&str; 3] = [
    "All (mean score, lower is better) [95 % bootstrap interval]",
    "Ratio to the heuristic on the same seeds [paired 95 % interval]; geometric mean over the scenarios and the worst scenario",
    "Share of the heuristic-to-oracle gap closed, (H − P) / (H − O) (– where the oracle does not beat the heuristic)",
];

/// The tables as aligned plain text, one block per suite.
pub fn text(report: &SuiteReport) -> String {
    let mut out = String::new();
    for suite in &report.suites {
        let _ = writeln!(
            out,
            "suite: {} {} UAV(s), {} episode(s) from seed {}, {} scenario(s)",
            suite.agents,
            suite.uav,
            report.episodes,
            report.first_seed,
            report.scenarios.len()
        );
        for (title, table) in TITLES.iter().zip(tables(report, suite)) {
            let _ = writeln!(out, "\n{title}");
            let widths: Vec<usize> =
                (0..table[0].len()).map(|j| table.iter().map(|r| r[j].chars().count()).max().unwrap_or(0)).collect();
            for r in &table {
                let cells: Vec<String> = r.iter().zip(&widths).map(|(c, w)| format!("{c:<w$}")).collect();
                let _ = writeln!(out, "{}", cells.join("  ").trim_end());
            }
        }
        for n in &suite.notes {
            let _ = writeln!(out, "note: {n}");
        }
        let _ = writeln!(out);
    }
    out
}

/// The suite's command line, for the Markdown page.
pub fn command_line(args: &SuiteArgs) -> String {
    let join = |v: Vec<String>| v.join(",");
    let mut c = format!(
        "firefront suite --uav {} --agents {} --episodes {} --scenarios {}",
        join(args.uav.iter().map(|k| k.to_string()).collect()),
        join(args.agents.iter().map(|n| n.to_string()).collect()),
        args.episodes,
        join(args.scenarios.iter().map(|p| p.display().to_string()).collect()),
    );
    if args.first_seed != TEST_SEEDS.start {
        let _ = write!(c, " --first-seed {}", args.first_seed);
    }
    if !args.policies.is_empty() {
        let _ = write!(c, " --policies {}", args.policies.join(","));
    } else if args.models != Path::new("models") {
        let _ = write!(c, " --models {}", args.models.display());
    }
    if args.resamples != BOOTSTRAP_RESAMPLES {
        let _ = write!(c, " --resamples {}", args.resamples);
    }
    c
}

/// Writes the Markdown section of `report` into `md`: headings at level `level` (`##`), the
/// heat maps of `figures` linked relative to `page_dir`, the tables, which policy to fly in
/// which conditions, and the command that reproduces it.
pub fn markdown(
    md: &mut String,
    report: &SuiteReport,
    figures: &Path,
    page_dir: &Path,
    command: &str,
    level: &str,
) -> Result<()> {
    writeln!(md, "{level} Robustness (SPEC §10): the scenario suite\n")?;
    writeln!(
        md,
        "Every policy on the scenarios {} ({} test episodes each, seeds {} … {}), beside the \
         heuristic on the same seeds. The ratio is `All(policy) / All(heuristic)` with a paired \
         bootstrap interval (episodes resampled, ratio of means; {} resamples); below 1 is better \
         than the heuristic. The summary is the geometric mean of the ratios over the scenarios \
         (episodes of every scenario resampled jointly) and the worst scenario's ratio. The oracle \
         is the heuristic's rule on the truth (true front, true poses, every teammate), a \
         reference of what knowledge alone buys; the last table is the share of the \
         heuristic-to-oracle gap a policy closes.\n",
        report.scenarios.iter().map(|s| format!("`{}`", s.name)).collect::<Vec<_>>().join(", "),
        report.episodes,
        report.first_seed,
        report.first_seed + report.episodes as u64 - 1,
        report.resamples,
    )?;
    let rel = relative(figures, page_dir);
    for suite in &report.suites {
        writeln!(md, "{level}# {} {} UAVs\n", suite.agents, suite.uav)?;
        writeln!(md, "![ratio to the heuristic]({})\n", rel.join(figure_name(suite)).display())?;
        advice(md, report, suite)?;
        for (title, table) in TITLES.iter().zip(tables(report, suite)) {
            writeln!(md, "{title}:\n")?;
            for (k, r) in table.iter().enumerate() {
                writeln!(md, "| {} |", r.join(" | "))?;
                if k == 0 {
                    writeln!(md, "|{}", "---|".repeat(r.len()))?;
                }
            }
            writeln!(md)?;
        }
        for n in &suite.notes {
            writeln!(md, "- note: {n}")?;
        }
        if !suite.notes.is_empty() {
            writeln!(md)?;
        }
    }
    writeln!(md, "Reproduce: `{command}`\n")?;
    Ok(())
}

/// Which policy to fly: the lowest geometric mean, and per scenario the lowest All; where the
/// heuristic beats every policy.
fn advice(md: &mut String, report: &SuiteReport, suite: &Suite) -> Result<()> {
    let learned: Vec<&Row> = suite.rows.iter().filter(|r| !r.reference && r.policy != "heuristic").collect();
    let Some(best) = learned
        .iter()
        .filter_map(|r| r.overall.as_ref().filter(|o| o.scenarios == report.scenarios.len()).map(|o| (r, o)))
        .min_by(|a, b| a.1.geomean_ratio.total_cmp(&b.1.geomean_ratio))
    else {
        return Ok(());
    };
    writeln!(
        md,
        "- Across the suite: `{}` (geometric mean ratio {}, worst {} in `{}`).",
        best.0.name,
        with_interval(best.1.geomean_ratio, best.1.geomean_interval),
        f3(best.1.worst_ratio),
        best.1.worst_scenario
    )?;
    for (k, s) in report.scenarios.iter().enumerate() {
        let cell = |r: &&Row| r.cells[k].as_ref().map(|c| (r.name.clone(), c.all, c.ratio));
        let Some((name, all, ratio)) = learned.iter().filter_map(cell).min_by(|a, b| a.1.total_cmp(&b.1)) else {
            continue;
        };
        let beaten = if ratio > 1.0 { " — the heuristic beats every policy here" } else { "" };
        writeln!(md, "- `{}`: `{name}` (All {}, ratio {}){beaten}.", s.name, f3(all), f3(ratio))?;
    }
    writeln!(md)?;
    Ok(())
}

/// `path` relative to `base` when `path` lies under it, else `path` itself.
fn relative(path: &Path, base: &Path) -> PathBuf {
    path.strip_prefix(base).map(Path::to_path_buf).unwrap_or_else(|_| path.to_path_buf())
}

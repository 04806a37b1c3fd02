//! `firefront report`: evaluates every shipped model and the heuristic on the test seeds and
//! writes the results page (docs/results.md) with its figures — paper Table 5, Fig. 5
//! (learning curves), Fig. 6 (fire miss over time) and Fig. 7 (scalability).
//!
//! Models are the directories under `--models` holding `config.toml` and `model.safetensors`;
//! their `config.toml` names the method (`method = "msta"`, `"vdn"`, …), the UAV type and the
//! team they were trained with. MSTA, VDN and QMIX serve any team size; INDI and JOINT (and a
//! method this command does not know) only the size they were trained with. A model that cannot
//! be loaded or evaluated gets no row or point and is listed under "Not evaluated". The
//! built-in `random` and `still` policies appear in Table 5 as lower baselines.
//!
//! One model per method and UAV type represents the method in Figs. 6 and 7: the one with the
//! lowest best-validation All in its `train.csv` (validation seeds, never the test seeds).
//! Training wall-clock comes from `train.csv` (`wall_s`) at the shipped network's episode —
//! the best-validation row, unless the model directory's optional `shipped.toml` says
//! `episode = E` — and at the run's last row.
//!
//! The page is deterministic: evaluations depend only on their seeds, the bootstrap intervals
//! use a fixed resampling seed, rows are sorted, and nothing about the report run itself (time,
//! speed, paths outside the arguments) is written.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use firefront_sim::UavKind;
use firefront_sim::evaluation::{EvalReport, Summary, evaluate};
use firefront_sim::seeds::TEST_SEEDS;
use firefront_sim::stats::{BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, bootstrap_mean_interval, mean, std_dev};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::common::{Resolved, ScenarioArgs, resolve_policy};
use crate::figure::{self, Band, Corner, Line, LineStyle, Panel};
use crate::paper;
use crate::train_log::TrainLog;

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
    #[arg(long, value_delimiter = ',', default_value = "fixed-wing,multi-copter", value_parser = parse_kind)]
    pub uav: Vec<UavKind>,
    /// Team sizes of the scalability figure (Fig. 7), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3,5,7,9")]
    pub team_sizes: Vec<usize>,
    /// Bootstrap resamples of the 95 % interval of All.
    #[arg(long, default_value_t = BOOTSTRAP_RESAMPLES)]
    pub resamples: usize,
    /// Worker threads [default: one per core].
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

fn parse_kind(s: &str) -> Result<UavKind, String> {
    s.parse()
}

/// Methods in the order of the tables; unknown methods come after them, by name.
const METHOD_ORDER: [&str; 5] = ["msta", "vdn", "qmix", "indi", "joint"];

/// Whether a method's network serves any team size (one network per UAV, shared or copied).
fn serves_any_size(method: &str) -> bool {
    matches!(method, "msta" | "vdn" | "qmix")
}

fn method_rank(method: &str) -> usize {
    METHOD_ORDER.iter().position(|m| *m == method).unwrap_or(METHOD_ORDER.len())
}

fn method_label(method: &str) -> String {
    method.to_uppercase()
}

/// A model directory as found under `--models`.
#[derive(Debug, Clone)]
struct Model {
    name: String,
    /// The path as given to `eval --policy`.
    path: PathBuf,
    method: String,
    kind: UavKind,
    trained_agents: usize,
    eval_agents: usize,
    /// The config without its seed and run length: models with equal keys differ only in the
    /// training seed.
    group_key: String,
    seed: Option<i64>,
    log: Option<TrainLog>,
    /// Episode of the shipped network and where that comes from.
    shipped_episode: Option<(f64, &'static str)>,
}

impl Model {
    fn serves(&self, agents: usize) -> bool {
        serves_any_size(&self.method) || agents == self.trained_agents
    }

    fn best_validation_all(&self) -> f64 {
        self.log.as_ref().and_then(|l| l.best_validation()).map(|v| v.2[0]).unwrap_or(f64::INFINITY)
    }

    /// `(wall seconds, episode)` at the shipped network and at the run's end.
    fn wall_clock(&self) -> Option<((f64, f64), (f64, f64))> {
        let log = self.log.as_ref()?;
        let end = (*log.wall_s.last()?, *log.episode.last()?);
        let (e, _) = self.shipped_episode?;
        let k = log.episode.iter().position(|&x| x == e)?;
        Some(((log.wall_s[k], e), end))
    }
}

fn discover(dir: &Path, problems: &mut Vec<String>) -> Result<Vec<Model>> {
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("cannot read the models directory {}", dir.display()))?;
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut models = Vec::new();
    for name in names {
        let path = dir.join(&name);
        if !path.join("config.toml").is_file() || !path.join("model.safetensors").is_file() {
            continue;
        }
        match read_model(&name, &path) {
            Ok(m) => models.push(m),
            Err(e) => problems.push(format!("`{}`: {e:#}", path.display())),
        }
    }
    Ok(models)
}

fn read_model(name: &str, path: &Path) -> Result<Model> {
    let text = std::fs::read_to_string(path.join("config.toml"))?;
    let mut v: toml::Table = toml::from_str(&text).context("config.toml is not TOML")?;
    let get = |v: &toml::Table, keys: &[&str]| -> Option<toml::Value> {
        let mut cur = v.get(keys[0])?.clone();
        for k in &keys[1..] {
            cur = cur.get(k)?.clone();
        }
        Some(cur)
    };
    let method = get(&v, &["method"]).and_then(|m| m.as_str().map(str::to_lowercase)).unwrap_or_else(|| "msta".into());
    let kind: UavKind = match get(&v, &["env", "uav", "kind"]) {
        Some(k) => k.as_str().context("env.uav.kind is not a string")?.parse().map_err(anyhow::Error::msg)?,
        None => UavKind::FixedWing,
    };
    let trained_agents = get(&v, &["env", "uav", "agents"]).and_then(|a| a.as_integer()).unwrap_or(1) as usize;
    let eval_agents =
        get(&v, &["train", "eval_agents"]).and_then(|a| a.as_integer()).unwrap_or(trained_agents as i64) as usize;
    let seed = v.remove("seed").and_then(|s| s.as_integer());
    // Grouped by the effective config (every default filled in, so a key added to the config
    // since a model was trained does not split a group), less the seed, the run's length (a
    // training-seed run may be shorter than the shipped one: each network is its own run's best
    // on validation seeds) and how the step is computed (dqn.backend, train.threads: the same
    // algorithm, other fp32 rounding and speed).
    let mut key = match firefront_learn::config::TrainConfig::from_toml_str(&text, &path.join("config.toml")) {
        Ok(cfg) => toml::from_str::<toml::Table>(&cfg.to_toml()).unwrap_or_else(|_| v.clone()),
        Err(_) => v.clone(),
    };
    key.remove("seed");
    if let Some(train) = key.get_mut("train").and_then(|t| t.as_table_mut()) {
        train.remove("episodes");
        train.remove("threads");
    }
    if let Some(dqn) = key.get_mut("dqn").and_then(|t| t.as_table_mut()) {
        dqn.remove("backend");
    }
    let group_key = toml::to_string(&key).unwrap_or_default();
    let log = if path.join("train.csv").is_file() { Some(TrainLog::read(&path.join("train.csv"))?) } else { None };
    let shipped_episode = match std::fs::read_to_string(path.join("shipped.toml")) {
        Ok(t) => {
            let s: toml::Table = toml::from_str(&t).context("shipped.toml is not TOML")?;
            Some((
                s.get("episode").and_then(|e| e.as_integer()).context("shipped.toml needs `episode = E`")? as f64,
                "shipped.toml",
            ))
        }
        Err(_) => log.as_ref().and_then(|l| l.best_validation()).map(|b| (b.0, "best validation")),
    };
    Ok(Model {
        name: name.to_string(),
        path: path.to_path_buf(),
        method,
        kind,
        trained_agents,
        eval_agents,
        group_key,
        seed,
        log,
        shipped_episode,
    })
}

/// What one evaluation runs.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
enum Who {
    Heuristic,
    /// A built-in baseline of Table 5 only: `random` or `still`.
    Baseline(&'static str),
    Model(usize),
}

/// The built-in baselines below the heuristic in Table 5.
const BASELINES: [&str; 2] = ["random", "still"];

#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
struct Job {
    kind_rank: usize,
    who: Who,
    agents: usize,
}

struct Outcome {
    summary: Summary,
    interval: (f64, f64),
    fire_miss_mean: Vec<f64>,
    fire_miss_sd: Vec<f64>,
    episodes: usize,
}

fn kind_rank(kind: UavKind) -> usize {
    match kind {
        UavKind::FixedWing => 0,
        UavKind::MultiCopter => 1,
    }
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

    // Every evaluation the page needs, once each.
    let mut jobs = std::collections::BTreeSet::new();
    for &kind in &kinds {
        let kr = kind_rank(kind);
        jobs.insert(Job { kind_rank: kr, who: Who::Heuristic, agents: paper::TABLE5_AGENTS });
        for b in BASELINES {
            jobs.insert(Job { kind_rank: kr, who: Who::Baseline(b), agents: paper::TABLE5_AGENTS });
        }
        for &n in &sizes {
            jobs.insert(Job { kind_rank: kr, who: Who::Heuristic, agents: n });
        }
        for (i, m) in models.iter().enumerate().filter(|(_, m)| m.kind == kind) {
            if m.serves(paper::TABLE5_AGENTS) {
                jobs.insert(Job { kind_rank: kr, who: Who::Model(i), agents: paper::TABLE5_AGENTS });
            }
            if reps.contains(&i) && serves_any_size(&m.method) {
                for &n in &sizes {
                    jobs.insert(Job { kind_rank: kr, who: Who::Model(i), agents: n });
                }
            }
        }
    }
    let jobs: Vec<Job> = jobs.into_iter().collect();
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
    for job in &jobs {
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

    std::fs::create_dir_all(&figures).with_context(|| format!("cannot create {}", figures.display()))?;
    let page =
        Page { args, kinds: &kinds, sizes: &sizes, models: &models, reps: &reps, results: &results, figures: &figures };
    let mut md = String::new();
    page.write(&mut md, &commands, &problems)?;
    if let Some(parent) = args.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
    }
    std::fs::write(&args.out, md).with_context(|| format!("cannot write {}", args.out.display()))?;
    eprintln!("wrote {} and its figures in {}", args.out.display(), figures.display());
    Ok(())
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
    let scenario = ScenarioArgs { uav: Some(kind), agents: Some(agents), env_config: None };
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

/// Per method and UAV type, the model with the lowest best-validation All (then by name).
fn representatives(models: &[Model]) -> Vec<usize> {
    let mut best: BTreeMap<(String, usize), usize> = BTreeMap::new();
    for (i, m) in models.iter().enumerate() {
        let key = (m.method.clone(), kind_rank(m.kind));
        match best.get(&key) {
            Some(&j) if models[j].best_validation_all() <= m.best_validation_all() => {}
            _ => {
                best.insert(key, i);
            }
        }
    }
    best.into_values().collect()
}

struct Page<'a> {
    args: &'a ReportArgs,
    kinds: &'a [UavKind],
    sizes: &'a [usize],
    models: &'a [Model],
    reps: &'a [usize],
    results: &'a BTreeMap<Job, Outcome>,
    figures: &'a Path,
}

fn f3(x: f64) -> String {
    format!("{x:.3}")
}

fn row4(s: &Summary) -> [String; 4] {
    [f3(s.all), f3(s.best), f3(s.intermediate), f3(s.worst)]
}

fn minutes(s: f64) -> String {
    if s < 120.0 * 60.0 { format!("{:.0} min", s / 60.0) } else { format!("{:.1} h", s / 3600.0) }
}

impl Page<'_> {
    fn get(&self, kind: UavKind, who: Who, agents: usize) -> Option<&Outcome> {
        self.results.get(&Job { kind_rank: kind_rank(kind), who, agents })
    }

    /// Models of a kind in table order: method, then name.
    fn models_of(&self, kind: UavKind) -> Vec<usize> {
        let mut v: Vec<usize> = (0..self.models.len()).filter(|&i| self.models[i].kind == kind).collect();
        v.sort_by_key(|&i| {
            (method_rank(&self.models[i].method), self.models[i].method.clone(), self.models[i].name.clone())
        });
        v
    }

    fn reps_of(&self, kind: UavKind) -> Vec<usize> {
        let mut v: Vec<usize> = self.models_of(kind).into_iter().filter(|i| self.reps.contains(i)).collect();
        v.dedup();
        v
    }

    fn figure_link(&self, file: &str) -> String {
        let path = self.figures.join(file);
        let base = self.args.out.parent().unwrap_or(Path::new(""));
        path.strip_prefix(base).unwrap_or(&path).display().to_string()
    }

    /// Writes figure `fig{number}-{kind}.svg` and its subsection: heading, image, then the
    /// `rows` of a table under `header`, `table = (header, rows)`.
    fn figure_section(
        &self,
        md: &mut String,
        number: u8,
        kind: UavKind,
        panels: &[Panel],
        panel_size: (u32, u32),
        table: (&[String], &[String]),
    ) -> Result<()> {
        let (header, rows) = table;
        let file = format!("fig{number}-{kind}.svg");
        std::fs::write(self.figures.join(&file), figure::svg(panels, panel_size)?)
            .with_context(|| format!("cannot write {}", self.figures.join(&file).display()))?;
        writeln!(md, "### {kind}")?;
        writeln!(md)?;
        writeln!(md, "![Figure {number}, {kind}]({})", self.figure_link(&file))?;
        writeln!(md)?;
        writeln!(md, "| {} |", header.join(" | "))?;
        writeln!(md, "|{}", "---|".repeat(header.len()))?;
        for r in rows {
            writeln!(md, "{r}")?;
        }
        writeln!(md)?;
        Ok(())
    }

    fn model_path(&self, m: &Model) -> String {
        m.path.display().to_string()
    }

    fn write(&self, md: &mut String, commands: &[String], problems: &[String]) -> Result<()> {
        let a = self.args;
        let report_cmd = self.report_command();
        writeln!(md, "# Results")?;
        writeln!(md)?;
        writeln!(
            md,
            "Generated by `{report_cmd}`: every shipped model under `{}` and the front-following heuristic, \
             {} test episode(s) per row (seeds {} … {}, never used in training or validation), greedy policies. \
             Score = fire miss (paper eq. 5), lower is better. The page is deterministic: the same models and \
             options give the same bytes.",
            a.models.display(),
            a.seeds,
            a.first_seed,
            a.first_seed + a.seeds as u64 - 1
        )?;
        writeln!(md)?;
        self.table5(md)?;
        self.figure5(md)?;
        self.figure6(md)?;
        self.figure7(md)?;
        writeln!(md, "## Commands")?;
        writeln!(md)?;
        writeln!(
            md,
            "The whole page: `{report_cmd}`. Each Table 5 row and each point of Figs. 6 and 7 is one of these evaluations (`firefront eval` prints the same All / Best / Interm. / Worst; `--json` adds the scores and the fire-miss curve):"
        )?;
        writeln!(md)?;
        writeln!(md, "```sh")?;
        for c in commands {
            writeln!(md, "{c}")?;
        }
        writeln!(md, "```")?;
        writeln!(md)?;
        writeln!(
            md,
            "Intervals: 95 % percentile bootstrap of the mean over the test episodes, {} resamples, resampling seed {} \
             (`firefront_sim::stats::bootstrap_mean_interval`). Figure 5 is read from each model's `train.csv` \
             (columns `episode`, `wall_s`, `val_all`); one run alone: `firefront plot --log models/NAME/train.csv --out curve.svg`.",
            a.resamples, BOOTSTRAP_SEED
        )?;
        writeln!(md)?;
        if !problems.is_empty() {
            writeln!(md, "## Not evaluated")?;
            writeln!(md)?;
            for p in problems {
                writeln!(md, "- {}", p.replace('\n', " "))?;
            }
            writeln!(md)?;
        }
        Ok(())
    }

    fn report_command(&self) -> String {
        let a = self.args;
        let mut c = format!("firefront report --models {} --seeds {}", a.models.display(), a.seeds);
        if a.first_seed != TEST_SEEDS.start {
            let _ = write!(c, " --first-seed {}", a.first_seed);
        }
        let _ = write!(c, " --out {}", a.out.display());
        if let Some(f) = &a.figures {
            let _ = write!(c, " --figures {}", f.display());
        }
        let kinds: Vec<String> = self.kinds.iter().map(|k| k.to_string()).collect();
        if kinds != ["fixed-wing", "multi-copter"] {
            let _ = write!(c, " --uav {}", kinds.join(","));
        }
        let sizes: Vec<String> = self.sizes.iter().map(|n| n.to_string()).collect();
        if sizes != ["1", "2", "3", "5", "7", "9"] {
            let _ = write!(c, " --team-sizes {}", sizes.join(","));
        }
        if a.resamples != BOOTSTRAP_RESAMPLES {
            let _ = write!(c, " --resamples {}", a.resamples);
        }
        c
    }

    fn table5(&self, md: &mut String) -> Result<()> {
        let n = paper::TABLE5_AGENTS;
        writeln!(md, "## Table 5: {n} UAVs")?;
        writeln!(md)?;
        writeln!(
            md,
            "All / Best (mean of the best 10 %) / Interm. (middle 80 %) / Worst (worst 10 %) of the score, with the 95 % \
             bootstrap interval of All, the paper's Table 5 row of the method, and the training wall-clock to the shipped \
             network and of the whole run, read from the model's `train.csv` (the paper: {} for MSTA, {} for the team methods).",
            paper::training_time("msta"),
            paper::training_time("vdn")
        )?;
        writeln!(md)?;
        for &kind in self.kinds {
            writeln!(md, "### {kind}")?;
            writeln!(md)?;
            writeln!(
                md,
                "| method | policy | All | 95 % interval | Best | Interm. | Worst | paper All / Best / Interm. / Worst | training: shipped network / whole run |"
            )?;
            writeln!(md, "|---|---|---|---|---|---|---|---|---|")?;
            let mut methods_shown = Vec::new();
            for i in self.models_of(kind) {
                let m = &self.models[i];
                let Some(o) = self.get(kind, Who::Model(i), n) else { continue };
                methods_shown.push(m.method.clone());
                let p = paper::table5(&m.method, kind)
                    .map(|r| r.map(|x| format!("{x:.2}")).join(" / "))
                    .unwrap_or_else(|| "—".into());
                let wall = match m.wall_clock() {
                    Some(((w, e), (we, ee))) => format!(
                        "{} (episode {e}, {}) / {} ({ee} episodes)",
                        minutes(w),
                        m.shipped_episode.map(|s| s.1).unwrap_or(""),
                        minutes(we)
                    ),
                    None => "—".into(),
                };
                let [al, b, im, w] = row4(&o.summary);
                let trained = if m.trained_agents == n || m.method == "msta" {
                    String::new()
                } else {
                    format!(", trained with {}", m.trained_agents)
                };
                writeln!(
                    md,
                    "| {} | `{}`{trained} | {al} | [{}, {}] | {b} | {im} | {w} | {p} | {wall} |",
                    method_label(&m.method),
                    self.model_path(m),
                    f3(o.interval.0),
                    f3(o.interval.1)
                )?;
            }
            self.seed_rows(md, kind)?;
            if let Some(o) = self.get(kind, Who::Heuristic, n) {
                let [al, b, im, w] = row4(&o.summary);
                writeln!(
                    md,
                    "| heuristic | `heuristic` | {al} | [{}, {}] | {b} | {im} | {w} | — | none (no learning) |",
                    f3(o.interval.0),
                    f3(o.interval.1)
                )?;
            }
            for name in BASELINES {
                if let Some(o) = self.get(kind, Who::Baseline(name), n) {
                    let [al, b, im, w] = row4(&o.summary);
                    writeln!(
                        md,
                        "| baseline | `{name}` | {al} | [{}, {}] | {b} | {im} | {w} | — | none |",
                        f3(o.interval.0),
                        f3(o.interval.1)
                    )?;
                }
            }
            for (method, k, r) in paper::TABLE5.iter() {
                if *k == kind && !methods_shown.iter().any(|m| m.eq_ignore_ascii_case(method)) {
                    writeln!(
                        md,
                        "| {method} | no model yet | — | — | — | — | — | {} | — |",
                        r.map(|x| format!("{x:.2}")).join(" / ")
                    )?;
                }
            }
            writeln!(md)?;
        }
        Ok(())
    }

    /// "Mean ± spread across training seeds" rows for models that differ only in their seed.
    fn seed_rows(&self, md: &mut String, kind: UavKind) -> Result<()> {
        let n = paper::TABLE5_AGENTS;
        let mut groups: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
        for i in self.models_of(kind) {
            if self.get(kind, Who::Model(i), n).is_some() {
                groups.entry(self.models[i].group_key.as_str()).or_default().push(i);
            }
        }
        for members in groups.values().filter(|g| g.len() >= 2) {
            let col = |f: fn(&Summary) -> f64| {
                let v: Vec<f64> =
                    members.iter().map(|&i| f(&self.get(kind, Who::Model(i), n).expect("filtered").summary)).collect();
                format!("{} ± {}", f3(mean(&v)), f3(std_dev(&v)))
            };
            let names: Vec<String> = members
                .iter()
                .map(|&i| {
                    format!(
                        "`{}` (seed {})",
                        self.models[i].name,
                        self.models[i].seed.map(|s| s.to_string()).unwrap_or("?".into())
                    )
                })
                .collect();
            // Every run trains on one libtorch thread: the runs' wall-clock summed is their cost
            // in core-hours (an upper bound on a shared machine).
            let runs: Vec<(f64, f64)> =
                members.iter().filter_map(|&i| self.models[i].wall_clock().map(|w| w.1)).collect();
            let cost = if runs.len() == members.len() {
                let hours = runs.iter().map(|r| r.0).sum::<f64>() / 3600.0;
                let eps: Vec<String> = runs.iter().map(|r| r.1.to_string()).collect();
                format!("all {} runs: {hours:.1} core-hours ({} episodes)", runs.len(), eps.join(" / "))
            } else {
                "—".into()
            };
            writeln!(
                md,
                "| {} | mean ± s.d. over {} training seeds: {} | {} | — | {} | {} | {} | — | {cost} |",
                method_label(&self.models[members[0]].method),
                members.len(),
                names.join(", "),
                col(|s| s.all),
                col(|s| s.best),
                col(|s| s.intermediate),
                col(|s| s.worst)
            )?;
        }
        Ok(())
    }

    fn figure5(&self, md: &mut String) -> Result<()> {
        writeln!(md, "## Figure 5: learning curves")?;
        writeln!(md)?;
        writeln!(
            md,
            "Validation All of every shipped model during training (greedy, on validation seeds, with the model's \
             `train.eval_agents` UAVs), against training episodes and against training wall-clock; dashed: the heuristic \
             with {} UAVs on the test seeds and the paper's Table 5 All.",
            paper::TABLE5_AGENTS
        )?;
        writeln!(md)?;
        for &kind in self.kinds {
            let ids: Vec<usize> = self
                .models_of(kind)
                .into_iter()
                .filter(|&i| self.models[i].log.as_ref().is_some_and(|l| !l.validation.is_empty()))
                .collect();
            if ids.is_empty() {
                continue;
            }
            let mut by_episode =
                Panel::new(format!("{kind}: validation All"), "training episode", "validation All (lower is better)");
            let mut by_time = Panel::new(
                format!("{kind}: validation All"),
                "training wall-clock (hours)",
                "validation All (lower is better)",
            );
            for (c, &i) in ids.iter().enumerate() {
                let m = &self.models[i];
                let log = m.log.as_ref().expect("filtered");
                let label = format!("{} {} ({} UAVs)", method_label(&m.method), m.name, m.eval_agents);
                by_episode.lines.push(Line {
                    label: Some(label.clone()),
                    points: log.validation.iter().map(|v| (v.0, v.2[0])).collect(),
                    style: LineStyle::Markers,
                    colour: c,
                });
                by_time.lines.push(Line {
                    label: Some(label),
                    points: log.validation.iter().map(|v| (v.1 / 3600.0, v.2[0])).collect(),
                    style: LineStyle::Markers,
                    colour: c,
                });
            }
            let refs = self.references(kind);
            by_episode.references = refs.clone();
            by_time.references = refs;
            let header =
                ["model", "validation runs", "best validation All (episode, wall-clock)", "last validation All"]
                    .map(String::from);
            let rows: Vec<String> = ids
                .iter()
                .map(|&i| {
                    let m = &self.models[i];
                    let log = m.log.as_ref().expect("filtered");
                    let best = log.best_validation().expect("has validation rows");
                    let last = log.validation.last().expect("has validation rows");
                    format!(
                        "| `{}` | {} | {} (episode {}, {}) | {} (episode {}) |",
                        m.name,
                        log.validation.len(),
                        f3(best.2[0]),
                        best.0,
                        minutes(best.1),
                        f3(last.2[0]),
                        last.0
                    )
                })
                .collect();
            self.figure_section(md, 5, kind, &[by_episode, by_time], (640, 460), (&header, &rows))?;
        }
        Ok(())
    }

    /// Heuristic (test seeds, 3 UAVs) and paper Table 5 All as reference lines.
    fn references(&self, kind: UavKind) -> Vec<(String, f64)> {
        let mut refs = Vec::new();
        if let Some(o) = self.get(kind, Who::Heuristic, paper::TABLE5_AGENTS) {
            refs.push(("heuristic".to_string(), (o.summary.all * 1000.0).round() / 1000.0));
        }
        for (method, k, r) in paper::TABLE5.iter() {
            if *k == kind && matches!(*method, "MSTA" | "VDN") {
                refs.push((format!("paper {method}"), r[0]));
            }
        }
        refs
    }

    fn figure6(&self, md: &mut String) -> Result<()> {
        let n = paper::TABLE5_AGENTS;
        writeln!(md, "## Figure 6: fire miss over time, {n} UAVs")?;
        writeln!(md)?;
        writeln!(
            md,
            "Mean fire miss M_t (paper eq. 4) at each of the episode's steps over the test episodes, with a band of ± 1.96 \
             standard errors; one model per method (its lowest best-validation All), and the heuristic. The score is the sum of M_t."
        )?;
        writeln!(md)?;
        for &kind in self.kinds {
            let mut panel =
                Panel::new(format!("{kind}: fire miss over time, {n} UAVs"), "UAV step t", "mean fire miss M_t");
            panel.legend = Corner::UpperLeft;
            let mut whos: Vec<(Who, String)> = self
                .reps_of(kind)
                .into_iter()
                .map(|i| (Who::Model(i), format!("{} {}", method_label(&self.models[i].method), self.models[i].name)))
                .collect();
            whos.push((Who::Heuristic, "heuristic".into()));
            let mut rows = Vec::new();
            for (c, (who, label)) in whos.into_iter().enumerate() {
                let Some(o) = self.get(kind, who, n) else { continue };
                let se = 1.96 / (o.episodes as f64).sqrt();
                let pts = |sign: f64| -> Vec<(f64, f64)> {
                    o.fire_miss_mean
                        .iter()
                        .zip(&o.fire_miss_sd)
                        .enumerate()
                        .map(|(t, (m, s))| (t as f64, (m + sign * se * s).max(0.0)))
                        .collect()
                };
                panel.bands.push(Band { lower: pts(-1.0), upper: pts(1.0), colour: c });
                panel.lines.push(Line {
                    label: Some(label.clone()),
                    points: pts(0.0),
                    style: LineStyle::Solid,
                    colour: c,
                });
                let (t_min, m_min) = o
                    .fire_miss_mean
                    .iter()
                    .copied()
                    .enumerate()
                    .take(o.fire_miss_mean.len() / 2)
                    .fold((0, f64::INFINITY), |a, (t, m)| if m < a.1 { (t, m) } else { a });
                let last = o.fire_miss_mean.last().copied().unwrap_or(f64::NAN);
                rows.push(format!("| {label} | {} | {m_min:.5} (t = {t_min}) | {last:.5} |", f3(o.summary.all)));
            }
            if panel.lines.is_empty() {
                continue;
            }
            let header =
                ["policy", "score (Σ M_t)", "lowest M_t in the first half", "M_t at the last step"].map(String::from);
            self.figure_section(md, 6, kind, &[panel], (820, 480), (&header, &rows))?;
        }
        Ok(())
    }

    fn figure7(&self, md: &mut String) -> Result<()> {
        writeln!(md, "## Figure 7: scalability")?;
        writeln!(md)?;
        writeln!(
            md,
            "All against the team size for each method whose network serves any team size (MSTA, VDN, QMIX; one model per \
             method, its lowest best-validation All) and the heuristic; the band is the 95 % bootstrap interval of All."
        )?;
        writeln!(md)?;
        for &kind in self.kinds {
            let mut whos: Vec<(Who, String)> = self
                .reps_of(kind)
                .into_iter()
                .filter(|&i| serves_any_size(&self.models[i].method))
                .map(|i| (Who::Model(i), format!("{} `{}`", method_label(&self.models[i].method), self.models[i].name)))
                .collect();
            whos.push((Who::Heuristic, "`heuristic`".into()));
            let mut panel =
                Panel::new(format!("{kind}: score against team size"), "UAVs", "All (mean score, lower is better)");
            let mut table: Vec<Vec<String>> = self.sizes.iter().map(|n| vec![n.to_string()]).collect();
            let mut header = vec!["UAVs".to_string()];
            for (c, (who, label)) in whos.iter().enumerate() {
                let pts: Vec<(usize, &Outcome)> =
                    self.sizes.iter().filter_map(|&n| self.get(kind, who.clone(), n).map(|o| (n, o))).collect();
                if pts.is_empty() {
                    continue;
                }
                header.push(format!("{label} All / Best / Interm. / Worst"));
                for (row, &n) in table.iter_mut().zip(self.sizes) {
                    row.push(
                        self.get(kind, who.clone(), n)
                            .map(|o| row4(&o.summary).join(" / "))
                            .unwrap_or_else(|| "—".into()),
                    );
                }
                panel.bands.push(Band {
                    lower: pts.iter().map(|(n, o)| (*n as f64, o.interval.0)).collect(),
                    upper: pts.iter().map(|(n, o)| (*n as f64, o.interval.1)).collect(),
                    colour: c,
                });
                panel.lines.push(Line {
                    label: Some(label.replace('`', "")),
                    points: pts.iter().map(|(n, o)| (*n as f64, o.summary.all)).collect(),
                    style: LineStyle::Markers,
                    colour: c,
                });
            }
            if panel.lines.is_empty() {
                continue;
            }
            let rows: Vec<String> = table.into_iter().map(|row| format!("| {} |", row.join(" | "))).collect();
            self.figure_section(md, 7, kind, &[panel], (820, 480), (&header, &rows))?;
        }
        Ok(())
    }
}

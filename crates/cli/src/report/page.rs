//! The results page of `firefront report` as Markdown: Table 5 (with the training-seed rows),
//! Figs. 5–8 (each an SVG drawn by [`crate::figure`] and a table beside it), the Robustness
//! section ([`crate::suite`]), the commands that reproduce every number, and what could not be
//! evaluated.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use firefront_learn::Method;
use firefront_sim::UavKind;
use firefront_sim::evaluation::Summary;
use firefront_sim::seeds::TEST_SEEDS;
use firefront_sim::stats::{BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED, mean, std_dev};

use super::discovery::{Model, comm_models, known_method, serves_any_size};
use super::jobs::{BASELINES, CommPoint, Job, Outcome, Who};
use super::{
    DEFAULT_COMM_LOSSES, DEFAULT_COMM_RANGES, DEFAULT_SCENARIOS, DEFAULT_SUITE_AGENTS, DEFAULT_TEAM_SIZES, DEFAULT_UAV,
    ReportArgs, kind_rank,
};
use crate::figure::{self, Band, Legend, Line, LineStyle, Panel};
use crate::paper;

/// Methods in the order of the tables; unknown methods come after them, by name. Not
/// [`Method::ALL`]'s order (Table 3's, then QMIX) on purpose: MSTA, then the team methods
/// whose network serves any team size (those of Fig. 7), then those bound to their trained
/// team. Kept as data so that the page keeps its row order; the names come from the table.
const METHOD_ORDER: [Method; 5] = [Method::Msta, Method::Vdn, Method::Qmix, Method::Indi, Method::Joint];

fn method_rank(method: &str) -> usize {
    METHOD_ORDER.iter().position(|m| m.name() == method).unwrap_or(METHOD_ORDER.len())
}

fn method_label(method: &str) -> String {
    method.to_uppercase()
}

/// What the page is written from: the report's arguments, the UAV types and team sizes it
/// covers, the models and their representatives, and the outcome of every evaluation.
pub struct Page<'a> {
    pub args: &'a ReportArgs,
    pub kinds: &'a [UavKind],
    pub sizes: &'a [usize],
    /// The communication settings of Fig. 8, by loss, then range from unlimited down.
    pub comms: &'a [CommPoint],
    pub models: &'a [Model],
    pub reps: &'a [usize],
    pub results: &'a BTreeMap<Job, Outcome>,
    pub figures: &'a Path,
    /// The Robustness section (`firefront suite` on every model), rendered.
    pub robustness: &'a str,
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
    /// The outcome of an evaluation under perfect communication.
    fn get(&self, kind: UavKind, who: Who, agents: usize) -> Option<&Outcome> {
        self.get_at(kind, who, agents, CommPoint::default())
    }

    fn get_at(&self, kind: UavKind, who: Who, agents: usize, comm: CommPoint) -> Option<&Outcome> {
        self.results.get(&Job { kind_rank: kind_rank(kind), who, agents, comm })
    }

    /// Models of a kind in table order: method, then name.
    fn models_of(&self, kind: UavKind) -> Vec<usize> {
        let mut v: Vec<usize> = (0..self.models.len()).filter(|&i| self.models[i].kind == kind).collect();
        v.sort_by_key(|&i| {
            (method_rank(&self.models[i].method), self.models[i].method.clone(), self.models[i].name.clone())
        });
        v
    }

    /// The representatives of a kind trained under perfect communication (those of Figs. 6 and
    /// 7; the restricted ones are Fig. 8's).
    fn reps_of(&self, kind: UavKind) -> Vec<usize> {
        let rep = |i: &usize| self.reps.contains(i) && !self.models[*i].restricted;
        let mut v: Vec<usize> = self.models_of(kind).into_iter().filter(rep).collect();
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

    pub fn write(&self, md: &mut String, commands: &[String], problems: &[String]) -> Result<()> {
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
        self.figure8(md)?;
        md.push_str(self.robustness);
        // The section's reading, written by hand beside the page (docs/robustness.md), if any.
        let reading = self.args.out.with_file_name("robustness.md");
        if reading.is_file() {
            writeln!(
                md,
                "What these tables say, which team to fly in which conditions: [robustness.md](robustness.md).\n"
            )?;
        }
        writeln!(md, "## Commands")?;
        writeln!(md)?;
        writeln!(
            md,
            "The whole page: `{report_cmd}`. Each Table 5 row and each point of Figs. 6, 7 and 8 is one of these evaluations (`firefront eval` prints the same All / Best / Interm. / Worst; `--json` adds the scores and the fire-miss curve):"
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
        if kinds.join(",") != DEFAULT_UAV {
            let _ = write!(c, " --uav {}", kinds.join(","));
        }
        let sizes: Vec<String> = self.sizes.iter().map(|n| n.to_string()).collect();
        if sizes.join(",") != DEFAULT_TEAM_SIZES {
            let _ = write!(c, " --team-sizes {}", sizes.join(","));
        }
        let ranges: Vec<String> =
            a.comm_ranges.iter().map(|r| r.map_or_else(|| "inf".to_string(), |r| r.to_string())).collect();
        if ranges.join(",") != DEFAULT_COMM_RANGES {
            let _ = write!(c, " --comm-ranges {}", ranges.join(","));
        }
        let losses: Vec<String> = a.comm_losses.iter().map(|&l| (l as f64 / 1000.0).to_string()).collect();
        if losses.join(",") != DEFAULT_COMM_LOSSES {
            let _ = write!(c, " --comm-losses {}", losses.join(","));
        }
        let scenarios: Vec<String> = a.scenarios.iter().map(|p| p.display().to_string()).collect();
        if scenarios.join(",") != DEFAULT_SCENARIOS {
            let _ = write!(c, " --scenarios {}", scenarios.join(","));
        }
        let suite: Vec<String> = a.suite_agents.iter().map(|n| n.to_string()).collect();
        if suite.join(",") != DEFAULT_SUITE_AGENTS {
            let _ = write!(c, " --suite-agents {}", suite.join(","));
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
            paper::training_time(Method::Msta.name()),
            paper::training_time(Method::Vdn.name())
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
                    None if m.members > 1 => "its members' runs (their rows)".into(),
                    None if m.averaged > 0 => "its members' runs (its README)".into(),
                    None => "—".into(),
                };
                let [al, b, im, w] = row4(&o.summary);
                // A method that trains one UAV alone deploys N copies of it: no "trained with" note.
                let alone = known_method(&m.method).is_some_and(|k| k.parts().trains_alone);
                let trained = if m.trained_agents == n || alone {
                    String::new()
                } else {
                    format!(", trained with {}", m.trained_agents)
                };
                // Its row is at perfect communication, where it was never trained: say so.
                let comm = if m.restricted {
                    ", trained under restricted communication (Fig. 8), here under perfect communication".to_string()
                } else if m.members > 1 {
                    format!(", an ensemble of {} training seeds acting on their mean Q-values", m.members)
                } else if m.averaged > 0 {
                    format!(", one network averaging the weights of {} fine-tuned networks", m.averaged)
                } else {
                    String::new()
                };
                writeln!(
                    md,
                    "| {} | `{}`{trained}{comm} | {al} | [{}, {}] | {b} | {im} | {w} | {p} | {wall} |",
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
             validation team sizes: their mean where there are several), against training episodes, one panel per \
             method; models that differ only in their training seed are drawn as their mean with a band from the \
             lowest to the highest seed; a spreading model that deploys another's network (the same \
             `train.csv`) is that model's curve. Dashed: the heuristic with {} UAVs on the test seeds and the \
             paper's Table 5 All. The table gives each model's best validation and the training wall-clock to it.",
            paper::TABLE5_AGENTS
        )?;
        writeln!(md)?;
        for &kind in self.kinds {
            let mut ids: Vec<usize> = self
                .models_of(kind)
                .into_iter()
                .filter(|&i| self.models[i].log.as_ref().is_some_and(|l| !l.validation.is_empty()))
                .collect();
            // A spreading model that deploys another's network carries that run's log, validated
            // by argmax: the run is drawn and listed once, as the other's.
            let validation = |i: usize| &self.models[i].log.as_ref().expect("filtered").validation;
            let all = ids.clone();
            ids.retain(|&i| !self.models[i].spreads || all.iter().all(|&j| j == i || validation(j) != validation(i)));
            if ids.is_empty() {
                continue;
            }
            // Per method, the models grouped by their config less the seed, in table order.
            let mut methods: Vec<(&str, Vec<Vec<usize>>)> = Vec::new();
            for &i in &ids {
                let m = &self.models[i];
                if methods.last().is_none_or(|(name, _)| *name != m.method) {
                    methods.push((&m.method, Vec::new()));
                }
                let groups = &mut methods.last_mut().expect("pushed").1;
                match groups.iter_mut().find(|g| self.models[g[0]].group_key == m.group_key) {
                    Some(g) => g.push(i),
                    None => groups.push(vec![i]),
                }
            }
            let refs = self.references(kind);
            let panels: Vec<Panel> = methods
                .iter()
                .map(|(method, groups)| {
                    let mut panel = Panel::new(
                        format!("{kind}: {}", method_label(method)),
                        "training episode",
                        "validation All (lower is better)",
                    );
                    for (c, g) in groups.iter().enumerate() {
                        self.curve_of(g, c, &mut panel);
                    }
                    panel.references = refs.clone();
                    // A method's runs and their long names would cover the curves in a corner.
                    panel.legend = Legend::Below;
                    panel
                })
                .collect();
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
            self.figure_section(md, 5, kind, &panels, (480, 400), (&header, &rows))?;
        }
        Ok(())
    }

    /// Fig. 5's curve of one group of models (one model, or the training seeds of one config):
    /// its validation All with markers, or the seeds' mean over the episodes they all validated
    /// at, with a band from their lowest to their highest value.
    fn curve_of(&self, group: &[usize], colour: usize, panel: &mut Panel) {
        let first = &self.models[group[0]];
        let log_of = |i: usize| self.models[i].log.as_ref().expect("filtered");
        let agents = first.eval_agents;
        if group.len() == 1 {
            panel.lines.push(Line {
                label: Some(format!("{} ({agents} UAVs)", first.name)),
                points: log_of(group[0]).validation.iter().map(|v| (v.0, v.2[0])).collect(),
                style: LineStyle::Markers,
                colour,
            });
            return;
        }
        let episodes: Vec<f64> = (log_of(group[0]).validation.iter().map(|v| v.0))
            .filter(|e| group.iter().all(|&i| log_of(i).validation.iter().any(|v| v.0 == *e)))
            .collect();
        let at = |i: usize, e: f64| log_of(i).validation.iter().find(|v| v.0 == e).expect("filtered").2[0];
        let (mut lo, mut hi, mut mid) = (Vec::new(), Vec::new(), Vec::new());
        for &e in &episodes {
            let v: Vec<f64> = group.iter().map(|&i| at(i, e)).collect();
            lo.push((e, v.iter().copied().fold(f64::INFINITY, f64::min)));
            hi.push((e, v.iter().copied().fold(f64::NEG_INFINITY, f64::max)));
            mid.push((e, mean(&v)));
        }
        let names: Vec<&str> = group.iter().map(|&i| self.models[i].name.as_str()).collect();
        panel.bands.push(Band { lower: lo, upper: hi, colour });
        panel.lines.push(Line {
            label: Some(format!("{}: mean of {} seeds ({agents} UAVs)", names.join(", "), group.len())),
            points: mid,
            style: LineStyle::Solid,
            colour,
        });
    }

    /// Heuristic (test seeds, 3 UAVs) and paper Table 5 All as reference lines.
    fn references(&self, kind: UavKind) -> Vec<(String, f64)> {
        let mut refs = Vec::new();
        if let Some(o) = self.get(kind, Who::Heuristic, paper::TABLE5_AGENTS) {
            refs.push(("heuristic".to_string(), (o.summary.all * 1000.0).round() / 1000.0));
        }
        for (method, k, r) in paper::TABLE5.iter() {
            if *k == kind && [Method::Msta, Method::Vdn].iter().any(|m| method.eq_ignore_ascii_case(m.name())) {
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
             standard errors; one model per method (the lowest validation All of its shipped network), and the heuristic. The score is the sum of M_t."
        )?;
        writeln!(md)?;
        for &kind in self.kinds {
            let mut panel =
                Panel::new(format!("{kind}: fire miss over time, {n} UAVs"), "UAV step t", "mean fire miss M_t");
            panel.legend = Legend::UpperLeft;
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
             method, the lowest validation All of its shipped network) and the heuristic; the band is the 95 % bootstrap interval of All."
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

    /// Fig. 8 (ours, SPEC §8): All and the own-map fire miss of 3 UAVs against the link range,
    /// one line per policy and loss, for the heuristic and the models of
    /// [`super::discovery::comm_models`].
    fn figure8(&self, md: &mut String) -> Result<()> {
        if self.comms.is_empty() {
            return Ok(());
        }
        let n = paper::TABLE5_AGENTS;
        let mut ranges: Vec<Option<u32>> = Vec::new();
        let mut losses: Vec<u32> = Vec::new();
        for c in self.comms {
            if !ranges.contains(&c.range) {
                ranges.push(c.range);
            }
            if !losses.contains(&c.loss_permille) {
                losses.push(c.loss_permille);
            }
        }
        writeln!(md, "## Figure 8 (ours): restricted communication, {n} UAVs")?;
        writeln!(md)?;
        writeln!(
            md,
            "All (team knowledge) and the own-map fire miss (each UAV's own map, SPEC §8) against the link range, for \
             the heuristic, MSTA, the best full-communication team (lowest validation All of its shipped network) and every model \
             trained under restriction; solid: no link loss, dashed: with loss; the band is the 95 % bootstrap \
             interval at no loss. With relay. Under perfect communication (range ∞, loss 0) both are the Table 5 All."
        )?;
        writeln!(md)?;
        let x_ticks: Vec<(f64, String)> = ranges
            .iter()
            .enumerate()
            .map(|(k, r)| (k as f64, r.map_or_else(|| "∞".to_string(), |r| r.to_string())))
            .collect();
        for &kind in self.kinds {
            let mut whos: Vec<(Who, String)> = vec![(Who::Heuristic, "heuristic".into())];
            for i in comm_models(self.models, self.reps, kind) {
                let m = &self.models[i];
                whos.push((Who::Model(i), format!("{} {}", method_label(&m.method), m.name)));
            }
            let mut all = Panel::new(format!("{kind}: score against link range"), "link range (cells)", "All");
            let mut own = Panel::new(format!("{kind}: own-map fire miss"), "link range (cells)", "own-map fire miss");
            for p in [&mut all, &mut own] {
                p.x_ticks = x_ticks.clone();
                p.legend = Legend::UpperLeft;
            }
            let mut header = vec!["range".to_string(), "loss".to_string()];
            header.extend(whos.iter().map(|(_, l)| format!("`{l}` All [95 % CI] / own-map")));
            let mut rows = Vec::new();
            for (li, &loss) in losses.iter().enumerate() {
                for (k, &range) in ranges.iter().enumerate() {
                    let comm = CommPoint { range, loss_permille: loss };
                    let mut row = vec![x_ticks[k].1.clone(), format!("{}", comm.loss())];
                    for (who, _) in &whos {
                        row.push(self.get_at(kind, who.clone(), n, comm).map_or_else(
                            || "—".into(),
                            |o| {
                                format!(
                                    "{} [{}, {}] / {}",
                                    f3(o.summary.all),
                                    f3(o.interval.0),
                                    f3(o.interval.1),
                                    f3(o.own_summary.all)
                                )
                            },
                        ));
                    }
                    rows.push(format!("| {} |", row.join(" | ")));
                }
                for (c, (who, label)) in whos.iter().enumerate() {
                    let pts: Vec<(f64, &Outcome)> = (ranges.iter().enumerate())
                        .filter_map(|(k, &range)| {
                            let comm = CommPoint { range, loss_permille: loss };
                            self.get_at(kind, who.clone(), n, comm).map(|o| (k as f64, o))
                        })
                        .collect();
                    if pts.is_empty() {
                        continue;
                    }
                    let style = if li == 0 { LineStyle::Markers } else { LineStyle::Dashed };
                    let label = Some(format!("{label}, loss {}", loss as f64 / 1000.0));
                    for (panel, measure) in [(&mut all, Measure::Score), (&mut own, Measure::OwnMap)] {
                        if li == 0 {
                            panel.bands.push(Band {
                                lower: pts.iter().map(|(x, o)| (*x, measure.interval(o).0)).collect(),
                                upper: pts.iter().map(|(x, o)| (*x, measure.interval(o).1)).collect(),
                                colour: c,
                            });
                        }
                        panel.lines.push(Line {
                            label: label.clone(),
                            points: pts.iter().map(|(x, o)| (*x, measure.value(o))).collect(),
                            style,
                            colour: c,
                        });
                    }
                }
            }
            if all.lines.is_empty() {
                continue;
            }
            self.figure_section(md, 8, kind, &[all, own], (620, 480), (&header, &rows))?;
        }
        Ok(())
    }
}

/// What a panel of Fig. 8 plots of an outcome: the score (team knowledge) or the own-map fire miss.
#[derive(Clone, Copy)]
enum Measure {
    Score,
    OwnMap,
}

impl Measure {
    fn value(self, o: &Outcome) -> f64 {
        match self {
            Measure::Score => o.summary.all,
            Measure::OwnMap => o.own_summary.all,
        }
    }

    fn interval(self, o: &Outcome) -> (f64, f64) {
        match self {
            Measure::Score => o.interval,
            Measure::OwnMap => o.own_interval,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_order_ranks_every_method_once() {
        let mut ranks: Vec<usize> = Method::ALL.iter().map(|m| method_rank(m.name())).collect();
        ranks.sort();
        assert_eq!(ranks, (0..Method::ALL.len()).collect::<Vec<_>>());
    }
}

//! `firefront plot`: a run's learning curve (its `train.csv`) as an SVG figure — the training
//! score, its moving average, validation All and reference lines, drawn by [`crate::figure`].

use std::path::PathBuf;

use anyhow::Context;

use crate::figure::{Line, LineStyle, Panel, svg};
use crate::train_log::TrainLog;

/// Arguments of `firefront plot`.
#[derive(clap::Args, Debug, Clone)]
pub struct PlotArgs {
    /// The run's train.csv.
    #[arg(long)]
    pub log: PathBuf,
    /// Output SVG file.
    #[arg(long)]
    pub out: PathBuf,
    /// Episodes in the moving average of the training score.
    #[arg(long, default_value_t = 50)]
    pub window: usize,
    /// Horizontal reference lines `LABEL=VALUE`, e.g. `--reference heuristic=0.35 --reference paper=0.23`.
    #[arg(long)]
    pub reference: Vec<String>,
    /// Figure title.
    #[arg(long, default_value = "Learning curve")]
    pub title: String,
}

/// Moving average over the last `w` values (fewer at the start).
pub fn moving_average(v: &[f64], w: usize) -> Vec<f64> {
    let w = w.max(1);
    let mut out = Vec::with_capacity(v.len());
    let mut sum = 0.0;
    for i in 0..v.len() {
        sum += v[i];
        if i >= w {
            sum -= v[i - w];
        }
        out.push(sum / (i + 1).min(w) as f64);
    }
    out
}

/// Parses `--reference LABEL=VALUE` options.
pub fn parse_references(refs: &[String]) -> anyhow::Result<Vec<(String, f64)>> {
    refs.iter()
        .map(|r| {
            let (label, value) =
                r.split_once('=').with_context(|| format!("--reference `{r}`: expected LABEL=VALUE"))?;
            Ok((label.to_string(), value.parse::<f64>().with_context(|| format!("--reference `{r}`: bad value"))?))
        })
        .collect()
}

/// Renders the SVG of `firefront plot`: training score (faint; the learner's episodes, not the
/// heuristic's demonstrations), its moving average, validation All (dots), and the reference
/// lines.
pub fn render_svg(args: &PlotArgs) -> anyhow::Result<String> {
    let log = TrainLog::read(&args.log)?;
    let mut panel = Panel::new(args.title.clone(), "training episode", "score (fire miss, lower is better)");
    panel.references = parse_references(&args.reference)?;
    // The learner's own episodes: the heuristic played the demonstrations.
    let (episodes, scores): (Vec<f64>, Vec<f64>) =
        (0..log.episode.len()).filter(|&i| !log.demonstration[i]).map(|i| (log.episode[i], log.score[i])).unzip();
    let zip = |ys: &[f64]| episodes.iter().copied().zip(ys.iter().copied()).collect::<Vec<_>>();
    panel.lines.push(Line {
        label: Some("training score (ε-greedy)".into()),
        points: zip(&scores),
        style: LineStyle::Faint,
        colour: 0,
    });
    let avg = moving_average(&scores, args.window);
    panel.lines.push(Line {
        label: Some(format!("moving average over {} episodes", args.window.max(1))),
        points: zip(&avg),
        style: LineStyle::Solid,
        colour: 0,
    });
    if !log.validation.is_empty() {
        let pts = log.validation.iter().map(|v| (v.0, v.2[0])).collect();
        panel.lines.push(Line {
            label: Some("validation All (greedy)".into()),
            points: pts,
            style: LineStyle::Markers,
            colour: 1,
        });
    }
    svg(&[panel], (820, 500))
}

/// Runs `firefront plot`.
pub fn run(args: &PlotArgs) -> anyhow::Result<()> {
    let svg = render_svg(args)?;
    std::fs::write(&args.out, svg).with_context(|| format!("writing {}", args.out.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moving_average_is_over_fewer_values_at_the_start() {
        assert_eq!(moving_average(&[1.0, 3.0, 5.0], 2), vec![1.0, 2.0, 4.0]);
    }
}

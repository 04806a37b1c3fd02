//! `firefront plot`: the learning curve of a run (paper Fig. 5) as a self-contained SVG.
//!
//! Reads `train.csv` and draws the training score per episode (faint), its moving average, and
//! the validation score "All" (points joined by a line). SVG text is drawn by the viewer, so no
//! font or font library is needed to produce the figure.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, bail};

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

struct Series {
    episode: Vec<f64>,
    score: Vec<f64>,
    val: Vec<(f64, f64)>,
}

fn read(args: &PlotArgs) -> anyhow::Result<Series> {
    let text = std::fs::read_to_string(&args.log).with_context(|| format!("reading {}", args.log.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().context("empty log")?.split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).with_context(|| format!("log has no `{name}` column"));
    let (ce, cs, cv) = (col("episode")?, col("score")?, col("val_all")?);
    let mut s = Series { episode: vec![], score: vec![], val: vec![] };
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let get = |c: usize| f.get(c).and_then(|v| v.parse::<f64>().ok());
        if let (Some(e), Some(sc)) = (get(ce), get(cs)) {
            s.episode.push(e);
            s.score.push(sc);
            if let Some(v) = get(cv) {
                s.val.push((e, v));
            }
        }
    }
    if s.episode.is_empty() {
        bail!("{} has no episodes", args.log.display());
    }
    Ok(s)
}

fn moving_average(v: &[f64], w: usize) -> Vec<f64> {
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

fn nice_step(range: f64, ticks: f64) -> f64 {
    let raw = range / ticks;
    let mag = 10f64.powf(raw.log10().floor());
    let n = raw / mag;
    mag * if n < 1.5 { 1.0 } else if n < 3.5 { 2.0 } else if n < 7.5 { 5.0 } else { 10.0 }
}

/// Renders the SVG of a log.
pub fn render_svg(args: &PlotArgs) -> anyhow::Result<String> {
    let s = read(args)?;
    let mut refs = Vec::new();
    for r in &args.reference {
        let (label, value) = r.split_once('=').with_context(|| format!("--reference `{r}`: expected LABEL=VALUE"))?;
        refs.push((label.to_string(), value.parse::<f64>().with_context(|| format!("--reference `{r}`: bad value"))?));
    }
    let (w, h) = (800.0, 480.0);
    let (l, r, t, b) = (70.0, 20.0, 40.0, 60.0);
    let x_max = s.episode.iter().cloned().fold(1.0, f64::max);
    let y_max = s.score.iter().chain(refs.iter().map(|x| &x.1)).cloned().fold(0.0, f64::max).clamp(0.1, 1.0);
    let px = |x: f64| l + (w - l - r) * x / x_max;
    let py = |y: f64| h - b - (h - t - b) * (y / y_max).clamp(0.0, 1.0);
    let mut svg = String::new();
    let _ = writeln!(svg, r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="13">"#);
    let _ = writeln!(svg, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(svg, r#"<text x="{}" y="24" text-anchor="middle" font-size="16">{}</text>"#, w / 2.0, xml(&args.title));
    // Grid and ticks.
    let ys = nice_step(y_max, 5.0);
    let mut y = 0.0;
    while y <= y_max + 1e-9 {
        let _ = writeln!(svg, r##"<line x1="{l}" x2="{0}" y1="{1}" y2="{1}" stroke="#ddd"/><text x="{2}" y="{3}" text-anchor="end">{y:.2}</text>"##, w - r, py(y), l - 6.0, py(y) + 4.0);
        y += ys;
    }
    let xs = nice_step(x_max, 8.0);
    let mut x = 0.0;
    while x <= x_max + 1e-9 {
        let _ = writeln!(svg, r##"<line x1="{0}" x2="{0}" y1="{t}" y2="{1}" stroke="#eee"/><text x="{0}" y="{2}" text-anchor="middle">{x}</text>"##, px(x), h - b, h - b + 18.0);
        x += xs;
    }
    let _ = writeln!(svg, r#"<rect x="{l}" y="{t}" width="{}" height="{}" fill="none" stroke="black"/>"#, w - l - r, h - t - b);
    let _ = writeln!(svg, r#"<text x="{}" y="{}" text-anchor="middle">training episode</text>"#, (l + w - r) / 2.0, h - 18.0);
    let _ = writeln!(svg, r#"<text transform="translate(18 {}) rotate(-90)" text-anchor="middle">score (fire miss, lower is better)</text>"#, (t + h - b) / 2.0);
    let path = |pts: &mut dyn Iterator<Item = (f64, f64)>| {
        let mut d = String::new();
        for (i, (x, y)) in pts.enumerate() {
            let _ = write!(d, "{}{:.1},{:.1} ", if i == 0 { "M" } else { "L" }, px(x), py(y));
        }
        d
    };
    let raw = path(&mut s.episode.iter().cloned().zip(s.score.iter().cloned()));
    let _ = writeln!(svg, r##"<path d="{raw}" fill="none" stroke="#9ecae1" stroke-width="0.7"/>"##);
    let avg = moving_average(&s.score, args.window);
    let ma = path(&mut s.episode.iter().cloned().zip(avg));
    let _ = writeln!(svg, r##"<path d="{ma}" fill="none" stroke="#08519c" stroke-width="2"/>"##);
    if !s.val.is_empty() {
        let vp = path(&mut s.val.iter().cloned());
        let _ = writeln!(svg, r##"<path d="{vp}" fill="none" stroke="#e6550d" stroke-width="1.5"/>"##);
        for &(x, y) in &s.val {
            let _ = writeln!(svg, r##"<circle cx="{:.1}" cy="{:.1}" r="2.5" fill="#e6550d"/>"##, px(x), py(y));
        }
    }
    let colors = ["#31a354", "#756bb1", "#636363", "#de2d26"];
    for (k, (label, v)) in refs.iter().enumerate() {
        let c = colors[k % colors.len()];
        // Labels alternate between the right and the left end so that close lines stay legible.
        let (tx, anchor) = if k % 2 == 0 { (w - r - 4.0, "end") } else { (l + 4.0, "start") };
        let _ = writeln!(svg, r#"<line x1="{l}" x2="{0}" y1="{1}" y2="{1}" stroke="{c}" stroke-dasharray="6 4"/><text x="{2}" y="{3}" fill="{c}" text-anchor="{anchor}">{4} {v}</text>"#, w - r, py(*v), tx, py(*v) - 4.0, xml(label));
    }
    // Legend, top right: the curves start high on the left (ε = 1) and end low, and a good
    // run's validation points lie near the bottom.
    let (lx, ly) = (w - r - 290.0, t + 22.0);
    let _ = writeln!(svg, r##"<rect x="{}" y="{}" width="290" height="62" fill="white" fill-opacity="0.85" stroke="#ccc"/>"##, lx - 6.0, ly - 12.0);
    let legend = [
        ("#9ecae1", "training score (1 UAV, ε-greedy)".to_string()),
        ("#08519c", format!("moving average over {} episodes", args.window.max(1))),
        ("#e6550d", "validation All (greedy)".to_string()),
    ];
    for (k, (c, label)) in legend.iter().enumerate() {
        let yy = ly + 18.0 * k as f64;
        let _ = writeln!(svg, r#"<line x1="{lx}" x2="{}" y1="{yy}" y2="{yy}" stroke="{c}" stroke-width="3"/><text x="{}" y="{}">{}</text>"#, lx + 24.0, lx + 30.0, yy + 4.0, xml(label));
    }
    svg.push_str("</svg>\n");
    Ok(svg)
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Runs `firefront plot`.
pub fn plot(args: &PlotArgs) -> anyhow::Result<()> {
    let svg = render_svg(args)?;
    std::fs::write(&args.out, svg).with_context(|| format!("writing {}", args.out.display()))?;
    Ok(())
}

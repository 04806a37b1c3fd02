//! Figures as SVG with plotters: the charts of `firefront plot` (a run's learning curve, paper
//! Fig. 5, [`crate::plot`]) and of `firefront report` (learning curves, fire miss over time,
//! scalability), and the heat map of `firefront suite` ([`heatmap_svg`]: ratio to the
//! heuristic, policies × scenarios, the numbers in the cells).
//!
//! [`Panel`] describes one chart — lines, shaded bands, dashed horizontal reference lines, axis
//! labels — and [`svg`] lays one or more panels side by side into a self-contained SVG. A
//! panel's legend sits in a corner of its plot area or, for panels of many or long-named series
//! ([`Legend::Below`]), under the chart: one entry a row, its text wrapped to the panel's width,
//! the figure made taller by what the longest such legend needs. Only
//! plotters' SVG backend is used: SVG text is laid out by the viewer, so no font file or font
//! library is needed (the machine has no fontconfig). The SVG carries a `<desc>` listing its
//! series, one per line, which the tests read. Output depends only on the data: the same
//! inputs give the same bytes.

use anyhow::{anyhow, bail};
use plotters::element::DashedPathElement;
use plotters::prelude::*;

/// How a line is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineStyle {
    /// A solid line, 2 px.
    Solid,
    /// A thin, pale line (raw per-episode values under their average).
    Faint,
    /// A solid line with a dot at each point.
    Markers,
    /// A dashed line (Fig. 8: with link loss).
    Dashed,
}

/// One line of a chart.
#[derive(Debug, Clone)]
pub struct Line {
    /// Legend entry; `None` keeps it out of the legend (it still counts as a series).
    pub label: Option<String>,
    /// Points in drawing order.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: LineStyle,
    /// Index into the palette.
    pub colour: usize,
}

/// A shaded band between two curves over the same x values (e.g. a confidence band).
#[derive(Debug, Clone)]
pub struct Band {
    /// Lower edge `(x, y)`.
    pub lower: Vec<(f64, f64)>,
    /// Upper edge, same x values.
    pub upper: Vec<(f64, f64)>,
    /// Index into the palette (drawn pale).
    pub colour: usize,
}

/// Where the legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Legend {
    /// Top left, over the plot area.
    UpperLeft,
    /// Top right, over the plot area.
    UpperRight,
    /// Under the chart, outside the plot area, each entry's text wrapped to the panel's width:
    /// it covers no curve and no name runs into the next panel.
    Below,
}

/// One chart.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Caption above the chart.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// Lines, drawn in order over the bands.
    pub lines: Vec<Line>,
    /// Bands, drawn first.
    pub bands: Vec<Band>,
    /// Dashed horizontal lines `(label, y)` across the chart, in the legend as "label y".
    pub references: Vec<(String, f64)>,
    /// Legend position.
    pub legend: Legend,
    /// Labels of the x axis at these positions instead of numbers (a categorical axis); empty:
    /// numbers.
    pub x_ticks: Vec<(f64, String)>,
}

impl Panel {
    /// An empty chart with a caption and axis labels, legend top right.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            lines: vec![],
            bands: vec![],
            references: vec![],
            legend: Legend::UpperRight,
            x_ticks: vec![],
        }
    }

    /// The series drawn (lines and references), as listed in the SVG's `<desc>`.
    pub fn series_names(&self) -> Vec<String> {
        let lines =
            self.lines.iter().enumerate().map(|(k, l)| l.label.clone().unwrap_or_else(|| format!("(unlabelled {k})")));
        lines.chain(self.references.iter().map(|(l, v)| format!("{l} {v}"))).collect()
    }

    /// The legend's entries, in drawing order: each labelled line, then each reference.
    fn legend_entries(&self) -> Vec<(String, Sample)> {
        let lines =
            self.lines.iter().filter_map(|l| l.label.clone().map(|label| (label, Sample::Line(l.style, l.colour))));
        let references = (self.references.iter().enumerate())
            .map(|(k, (l, v))| (format!("{l} {v}"), Sample::Reference(reference_colour(k))));
        lines.chain(references).collect()
    }
}

/// What a legend entry shows before its text: a short piece of the line as drawn.
#[derive(Debug, Clone, Copy)]
enum Sample {
    /// A line of the chart: its style and palette index.
    Line(LineStyle, usize),
    /// A dashed reference line: its colour.
    Reference(RGBColor),
}

/// The colour of the `k`-th reference line: references take the palette from its end.
fn reference_colour(k: usize) -> RGBColor {
    colour(PALETTE.len() - 1 - (k % PALETTE.len()))
}

/// Layout of a legend under the chart ([`Legend::Below`]), in pixels.
mod below {
    /// The legend's text size.
    pub const FONT: u32 = 12;
    /// Height of one text row.
    pub const ROW: u32 = 16;
    /// Gap between the chart and the first row, and under the last.
    pub const PAD: u32 = 6;
    /// Left edge of the samples, from the panel's left edge (the chart's margin and y labels).
    pub const SAMPLE_X: u32 = 12;
    /// Length of a sample.
    pub const SAMPLE_LEN: u32 = 22;
    /// Left edge of the text, from the panel's left edge.
    pub const TEXT_X: u32 = SAMPLE_X + SAMPLE_LEN + 6;
    /// Kept free at the panel's right edge.
    pub const RIGHT: u32 = 12;
    /// The width a character is assumed to take at [`FONT`] (the viewer lays out SVG text):
    /// more than sans-serif's average at 12 px, so that a row fits whatever the font.
    pub const CHAR: u32 = 7;
}

/// `label` in rows of at most `width` pixels (at [`below::CHAR`] a character): broken at
/// spaces, and a word longer than a row after its hyphens and commas, or anywhere.
fn wrap(label: &str, width: u32) -> Vec<String> {
    let max = (width / below::CHAR).max(1) as usize;
    // Pieces to lay out: words, a word too long for a row split after '-' and ','.
    let mut pieces: Vec<(String, bool)> = Vec::new(); // (text, a space before it)
    for word in label.split(' ').filter(|w| !w.is_empty()) {
        let mut first = true;
        let mut rest = word;
        while rest.chars().count() > max {
            let cut = rest
                .char_indices()
                .take_while(|(i, _)| rest[..*i].chars().count() < max)
                .filter(|(_, c)| *c == '-' || *c == ',')
                .map(|(i, c)| i + c.len_utf8())
                .last()
                .unwrap_or_else(|| rest.char_indices().nth(max).map_or(rest.len(), |(i, _)| i));
            pieces.push((rest[..cut].to_string(), first));
            rest = &rest[cut..];
            first = false;
        }
        pieces.push((rest.to_string(), first));
    }
    let mut rows: Vec<String> = Vec::new();
    for (piece, spaced) in pieces {
        match rows.last_mut() {
            Some(row) if row.chars().count() + usize::from(spaced) + piece.chars().count() <= max => {
                if spaced {
                    row.push(' ');
                }
                row.push_str(&piece);
            }
            _ => rows.push(piece),
        }
    }
    rows
}

/// Each legend entry's text rows under a panel `width` pixels wide.
fn rows_below(panel: &Panel, width: u32) -> Vec<(Sample, Vec<String>)> {
    let text_width = width.saturating_sub(below::TEXT_X + below::RIGHT);
    panel.legend_entries().into_iter().map(|(label, sample)| (sample, wrap(&label, text_width))).collect()
}

/// The height a legend under the chart needs (0 for a legend in a corner).
fn height_below(panel: &Panel, width: u32) -> u32 {
    if panel.legend != Legend::Below {
        return 0;
    }
    let rows: usize = rows_below(panel, width).iter().map(|(_, r)| r.len()).sum();
    2 * below::PAD + below::ROW * rows as u32
}

/// Tableau-10 colours; references use the palette from its end.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn colour(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

fn err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing the figure: {e}")
}

/// Lays `panels` side by side, each `panel_size` pixels (its chart; a legend under it adds
/// the height the tallest such legend needs), into one SVG document.
pub fn svg(panels: &[Panel], panel_size: (u32, u32)) -> anyhow::Result<String> {
    if panels.is_empty() {
        bail!("a figure needs at least one panel");
    }
    let extra = panels.iter().map(|p| height_below(p, panel_size.0)).max().unwrap_or(0);
    let mut out = String::new();
    {
        let size = (panel_size.0 * panels.len() as u32, panel_size.1 + extra);
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        for (area, panel) in root.split_evenly((1, panels.len())).iter().zip(panels) {
            if extra == 0 {
                draw_panel(area, panel)?;
            } else {
                let (chart, legend) = area.split_vertically(panel_size.1);
                draw_panel(&chart, panel)?;
                if panel.legend == Legend::Below {
                    draw_below(&legend, &rows_below(panel, panel_size.0))?;
                }
            }
        }
        root.present().map_err(err)?;
    }
    // A machine-readable list of the series, right after the opening tag.
    let desc: Vec<String> = panels.iter().flat_map(|p| p.series_names()).map(|s| xml(&s)).collect();
    let at = out.find('>').map(|i| i + 1).unwrap_or(0);
    out.insert_str(at, &format!("\n<desc>series:\n{}\n</desc>", desc.join("\n")));
    if !out.ends_with('\n') {
        out.push('\n');
    }
    Ok(out)
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, plotters::coord::Shift>, panel: &Panel) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let xs = panel
        .lines
        .iter()
        .flat_map(|l| l.points.iter())
        .chain(panel.bands.iter().flat_map(|b| b.lower.iter()))
        .map(|p| p.0);
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let (x0, x1) = if x0.is_finite() { (x0, if x1 > x0 { x1 } else { x0 + 1.0 }) } else { (0.0, 1.0) };
    let ys = panel.lines.iter().flat_map(|l| l.points.iter().map(|p| p.1));
    let ys = ys
        .chain(panel.bands.iter().flat_map(|b| b.upper.iter().map(|p| p.1)))
        .chain(panel.references.iter().map(|r| r.1));
    let y_max = ys.filter(|y| y.is_finite()).fold(0.0f64, f64::max);
    let y_max = if y_max > 0.0 { y_max * 1.08 } else { 1.0 };
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 17))
        .margin(12)
        .x_label_area_size(42)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, 0.0..y_max)
        .map_err(err)?;
    let (dx, dy) = (decimals(x1 - x0), decimals(y_max));
    let x_label = |x: &f64| match panel.x_ticks.iter().find(|(t, _)| (t - x).abs() < 1e-9) {
        Some((_, label)) => label.clone(),
        None if panel.x_ticks.is_empty() => tick(*x, dx),
        None => String::new(),
    };
    let mut mesh = chart.configure_mesh();
    if !panel.x_ticks.is_empty() {
        mesh.x_labels(panel.x_ticks.len());
    }
    mesh.x_label_formatter(&x_label)
        .y_label_formatter(&|y| tick(*y, dy))
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .light_line_style(RGBColor(240, 240, 240).stroke_width(1))
        .bold_line_style(RGBColor(215, 215, 215).stroke_width(1))
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .draw()
        .map_err(err)?;
    for b in &panel.bands {
        let mut pts = b.lower.clone();
        pts.extend(b.upper.iter().rev());
        chart.draw_series(std::iter::once(Polygon::new(pts, colour(b.colour).mix(0.18).filled()))).map_err(err)?;
    }
    for l in &panel.lines {
        let c = colour(l.colour);
        let style = match l.style {
            LineStyle::Faint => c.mix(0.35).stroke_width(1),
            _ => c.stroke_width(2),
        };
        let ann = match l.style {
            LineStyle::Dashed => {
                chart.draw_series(DashedLineSeries::new(l.points.iter().copied(), 6, 4, style)).map_err(err)?
            }
            LineStyle::Markers => {
                chart.draw_series(LineSeries::new(l.points.iter().copied(), style).point_size(3)).map_err(err)?
            }
            _ => chart.draw_series(LineSeries::new(l.points.iter().copied(), style)).map_err(err)?,
        };
        if let Some(label) = &l.label {
            let legend_style =
                if l.style == LineStyle::Faint { c.mix(0.35).stroke_width(3) } else { c.stroke_width(3) };
            ann.label(label.as_str()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], legend_style));
        }
    }
    for (k, (label, v)) in panel.references.iter().enumerate() {
        let c = reference_colour(k);
        let style = c.stroke_width(2);
        chart
            .draw_series(DashedLineSeries::new([(x0, *v), (x1, *v)], 7, 5, style))
            .map_err(err)?
            .label(format!("{label} {v}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(2)));
    }
    let position = match panel.legend {
        Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
        Legend::UpperRight => SeriesLabelPosition::UpperRight,
        Legend::Below => return Ok(()), // drawn by `draw_below`, outside the chart
    };
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85).filled())
        .border_style(RGBColor(200, 200, 200).stroke_width(1))
        .label_font(("sans-serif", 12))
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Draws a legend under the chart into `area`: each entry's sample, then its text `rows`.
fn draw_below<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[(Sample, Vec<String>)],
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let font = ("sans-serif", below::FONT).into_font();
    let mut y = below::PAD as i32;
    for (sample, rows) in entries {
        let (x0, x1, mid) = (below::SAMPLE_X as i32, (below::SAMPLE_X + below::SAMPLE_LEN) as i32, y + 7);
        match *sample {
            Sample::Line(style, k) => {
                let c = colour(k);
                let stroke = if style == LineStyle::Faint { c.mix(0.35).stroke_width(3) } else { c.stroke_width(3) };
                match style {
                    LineStyle::Dashed => area.draw(&DashedPathElement::new([(x0, mid), (x1, mid)], 6, 4, stroke)),
                    _ => area.draw(&PathElement::new([(x0, mid), (x1, mid)], stroke)),
                }
                .map_err(err)?;
                if style == LineStyle::Markers {
                    area.draw(&Circle::new(((x0 + x1) / 2, mid), 3, c.filled())).map_err(err)?;
                }
            }
            Sample::Reference(c) => {
                area.draw(&DashedPathElement::new([(x0, mid), (x1, mid)], 7, 5, c.stroke_width(2))).map_err(err)?;
            }
        }
        for row in rows {
            area.draw(&Text::new(row.as_str(), (below::TEXT_X as i32, y), font.clone())).map_err(err)?;
            y += below::ROW as i32;
        }
    }
    Ok(())
}

/// Decimals that tell apart the ticks of an axis spanning `range`: plotters steps its ticks by
/// 1, 2 or 5 × 10^k with about ten of them, so one decimal beyond the tenth of the range.
fn decimals(range: f64) -> usize {
    if !(range.is_finite() && range > 0.0) {
        return 3;
    }
    ((-(range / 10.0).log10()).ceil() + 1.0).clamp(0.0, 12.0) as usize
}

/// An axis tick label with up to `decimals` decimals, trailing zeros dropped (integers without
/// a decimal point).
fn tick(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.') } else { &s };
    if s == "-0" { "0".into() } else { s.to_string() }
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// A heat map of values around 1 (ratios): rows × columns, each cell coloured on a diverging
/// scale in `log2` (green below 1, red above, white at 1, saturated at ½ and 2) with its value
/// written in it; `None` is a grey cell marked "–".
#[derive(Debug, Clone)]
pub struct Heatmap {
    /// Caption above the map.
    pub title: String,
    /// Row labels, top to bottom.
    pub rows: Vec<String>,
    /// Column labels, left to right.
    pub columns: Vec<String>,
    /// `values[row][column]`.
    pub values: Vec<Vec<Option<f64>>>,
}

/// The colour of a ratio on the heat map's scale.
fn ratio_colour(v: f64) -> RGBColor {
    let t = (v.log2()).clamp(-1.0, 1.0);
    let (to, s) = if t < 0.0 { ((44.0, 160.0, 44.0), -t) } else { ((214.0, 39.0, 40.0), t) };
    let mix = |a: f64| (255.0 + (a - 255.0) * s * 0.8).round() as u8;
    RGBColor(mix(to.0), mix(to.1), mix(to.2))
}

/// Draws `map` as a self-contained SVG. Its `<desc>` lists every cell as `row | column |
/// value` (two decimals, `–` for none), which the tests read; the same map gives the same bytes.
pub fn heatmap_svg(map: &Heatmap) -> anyhow::Result<String> {
    if map.rows.is_empty() || map.columns.is_empty() {
        bail!("a heat map needs at least one row and one column");
    }
    if map.values.len() != map.rows.len() || map.values.iter().any(|r| r.len() != map.columns.len()) {
        bail!("a heat map needs one value per row and column");
    }
    let (cell_w, cell_h) = (84i32, 26i32);
    let label_w = 12 + 7 * map.rows.iter().map(|r| r.chars().count()).max().unwrap_or(0) as i32;
    let (top, bottom) = (64i32, 16i32);
    let width = (label_w + cell_w * map.columns.len() as i32 + 16).max(24 + 8 * map.title.chars().count() as i32);
    let height = top + cell_h * map.rows.len() as i32 + bottom;
    let label = |v: Option<f64>| v.filter(|v| v.is_finite()).map_or_else(|| "–".to_string(), |v| format!("{v:.2}"));
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width as u32, height as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let centred = |size: u32| {
            TextStyle::from(("sans-serif", size).into_font()).pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            ))
        };
        root.draw(&Text::new(map.title.clone(), (width / 2, 16), centred(15))).map_err(err)?;
        for (j, c) in map.columns.iter().enumerate() {
            let x = label_w + cell_w * j as i32 + cell_w / 2;
            root.draw(&Text::new(c.clone(), (x, top - 14), centred(12))).map_err(err)?;
        }
        let left = TextStyle::from(("sans-serif", 12).into_font()).pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Right,
            plotters::style::text_anchor::VPos::Center,
        ));
        for (i, (r, values)) in map.rows.iter().zip(&map.values).enumerate() {
            let y0 = top + cell_h * i as i32;
            root.draw(&Text::new(r.clone(), (label_w - 8, y0 + cell_h / 2), left.clone())).map_err(err)?;
            for (j, v) in values.iter().enumerate() {
                let x0 = label_w + cell_w * j as i32;
                let fill = v.filter(|v| v.is_finite() && *v > 0.0).map_or(RGBColor(225, 225, 225), ratio_colour);
                root.draw(&Rectangle::new([(x0, y0), (x0 + cell_w, y0 + cell_h)], fill.filled())).map_err(err)?;
                root.draw(&Rectangle::new([(x0, y0), (x0 + cell_w, y0 + cell_h)], WHITE.stroke_width(1)))
                    .map_err(err)?;
                root.draw(&Text::new(label(*v), (x0 + cell_w / 2, y0 + cell_h / 2), centred(12))).map_err(err)?;
            }
        }
        root.present().map_err(err)?;
    }
    let cells: Vec<String> = map
        .rows
        .iter()
        .zip(&map.values)
        .flat_map(|(r, vs)| map.columns.iter().zip(vs).map(move |(c, v)| xml(&format!("{r} | {c} | {}", label(*v)))))
        .collect();
    let at = out.find('>').map(|i| i + 1).unwrap_or(0);
    out.insert_str(at, &format!("\n<desc>cells:\n{}\n</desc>", cells.join("\n")));
    if !out.ends_with('\n') {
        out.push('\n');
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_distinct_on_every_axis() {
        // Ranges from a fire-miss curve (0.0035, Fig. 6 once repeated "0.003, 0.003, 0.002")
        // to episode counts, with plotters' 1, 2, 5 × 10^k steps.
        for range in [0.0035, 0.012, 0.3, 1.08, 7.0, 320.0, 12_000.0] {
            let d = decimals(range);
            for step in [1.0, 2.0, 5.0].iter().flat_map(|m| (-6..6).map(move |k| m * 10f64.powi(k))) {
                let n = range / step;
                if !(4.0..=25.0).contains(&n) {
                    continue;
                }
                let labels: Vec<String> = (0..=n as usize).map(|i| tick(i as f64 * step, d)).collect();
                let mut unique = labels.clone();
                unique.dedup();
                assert_eq!(unique, labels, "range {range}, step {step}");
            }
        }
        assert_eq!(
            (tick(0.0025, 4), tick(320.0, 0), tick(0.5, 2), tick(-0.0, 2)),
            ("0.0025".into(), "320".into(), "0.5".into(), "0".into())
        );
    }

    #[test]
    fn svg_lists_its_series_and_is_deterministic() {
        let mut p = Panel::new("t", "x", "y");
        p.lines.push(Line {
            label: Some("a & b".into()),
            points: vec![(0.0, 0.5), (1.0, 0.25)],
            style: LineStyle::Markers,
            colour: 0,
        });
        p.lines.push(Line { label: None, points: vec![(0.0, 0.1), (1.0, 0.2)], style: LineStyle::Dashed, colour: 1 });
        p.bands.push(Band { lower: vec![(0.0, 0.1), (1.0, 0.1)], upper: vec![(0.0, 0.3), (1.0, 0.3)], colour: 0 });
        p.references.push(("paper".into(), 0.23));
        let a = svg(&[p.clone(), p.clone()], (300, 200)).unwrap();
        assert!(a.starts_with("<svg") && a.trim_end().ends_with("</svg>"));
        assert!(a.contains("<desc>series:\na &amp; b\n(unlabelled 1)\npaper 0.23\na &amp; b\n"), "{}", &a[..300]);
        assert_eq!(a, svg(&[p.clone(), p], (300, 200)).unwrap());
    }

    /// The `<text>` elements of an SVG written by plotters: `(x, y, text)`.
    fn texts(svg: &str) -> Vec<(f64, f64, String)> {
        let attr = |tag: &str, name: &str| -> f64 {
            let at = tag.find(&format!(" {name}=\"")).expect("attribute") + name.len() + 3;
            tag[at..].split('"').next().expect("value").parse().expect("a number")
        };
        svg.split("<text")
            .skip(1)
            .map(|t| {
                let (tag, rest) = t.split_once('>').expect("tag");
                (attr(tag, "x"), attr(tag, "y"), rest.split("</text>").next().expect("text").trim().to_string())
            })
            .collect()
    }

    #[test]
    fn a_legend_below_sits_under_the_chart_within_its_panel() {
        // Fig. 5's multi-copter VDN panel: names that ran into the next panel, over the curves.
        let labels = [
            "vdn-multi-copter-cpu (3 UAVs)",
            "vdn-multi-copter-cpu-sets (3 UAVs)",
            "vdn-multi-copter-cpu-sets-comm10 (3 UAVs)",
            "vdn-multi-copter-cpu-sets-spread-msta-demo, vdn-multi-copter-cpu-sets-spread-msta-demo-seed2: \
             mean of 2 seeds (3 UAVs)",
        ];
        let mut p = Panel::new("multi-copter: VDN", "training episode", "validation All (lower is better)");
        for (k, label) in labels.iter().enumerate() {
            let points = (1..=30).map(|e| (50.0 * e as f64, 0.3 - 0.005 * e as f64 + 0.01 * k as f64)).collect();
            p.lines.push(Line { label: Some(label.to_string()), points, style: LineStyle::Markers, colour: k });
        }
        p.references = vec![("heuristic".into(), 0.212), ("paper VDN".into(), 0.27), ("paper MSTA".into(), 0.27)];
        p.legend = Legend::Below;
        let mut corner = p.clone();
        corner.legend = Legend::UpperRight;
        let (w, h) = (480, 400);
        let out = svg(&[p.clone(), corner, p], (w, h)).unwrap();
        let entries: Vec<String> = labels
            .iter()
            .map(|l| l.to_string())
            .chain(["heuristic 0.212", "paper VDN 0.27", "paper MSTA 0.27"].map(String::from))
            .collect();
        let height: u32 = out.split("height=\"").nth(1).unwrap().split('"').next().unwrap().parse().unwrap();
        let texts = texts(&out);
        // The figure grows by the legend's rows and padding; the long name takes three rows.
        let rows = texts.iter().filter(|(x, y, _)| *y >= h as f64 && *x < w as f64).count() as u32;
        assert_eq!((height, rows), (h + 2 * below::PAD + rows * below::ROW, entries.len() as u32 + 2));
        for panel in [0, 2] {
            let (left, right) = ((panel * w) as f64, ((panel + 1) * w - below::RIGHT) as f64);
            let rows: Vec<&(f64, f64, String)> =
                texts.iter().filter(|(x, y, _)| *y >= h as f64 && (left..right).contains(x)).collect();
            // Under the chart, in order, each row within the panel at a generous character width.
            let spelt: String = rows.iter().map(|r| r.2.replace(' ', "")).collect();
            assert_eq!(spelt, entries.concat().replace(' ', ""));
            assert!(rows.windows(2).all(|r| r[0].1 < r[1].1));
            for (x, _, s) in &rows {
                assert!(x + (s.chars().count() as u32 * below::CHAR) as f64 <= right, "{s:?} runs out of its panel");
            }
            // Nothing of it over the chart.
            let over: Vec<_> = texts
                .iter()
                .filter(|(x, y, s)| *y < h as f64 && (left..right).contains(x) && entries.contains(s))
                .collect();
            assert!(over.is_empty(), "{over:?}");
        }
        // The corner legend of the middle panel stays over its chart.
        let middle = |x: &f64| (w as f64..(2 * w) as f64).contains(x);
        assert!(entries.iter().all(|e| texts.iter().any(|(x, y, s)| middle(x) && *y < h as f64 && s == e)));
    }

    #[test]
    fn wrap_breaks_at_spaces_then_after_hyphens() {
        let width = 20 * below::CHAR;
        assert_eq!(wrap("a bb ccc", width), ["a bb ccc"]);
        assert_eq!(
            wrap("vdn-multi-copter-cpu-sets-spread, x: mean", width),
            ["vdn-multi-copter-", "cpu-sets-spread, x:", "mean"]
        );
        assert_eq!(wrap("abcdefghijklmnopqrstuvwxyz", width), ["abcdefghijklmnopqrst", "uvwxyz"]);
        assert_eq!(wrap("", width), Vec::<String>::new());
    }
}

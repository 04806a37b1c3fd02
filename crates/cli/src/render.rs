//! `firefront render`: an animated GIF of one episode, like the paper's Figure 1.
//!
//! Left panel, the truth: cells with fuel in shades of green (darker = more fuel), burning cells
//! red, burnt-out cells black; each UAV a white dot with a heading tick, its sensor footprint
//! outlined in yellow and its last 20 positions as a light-blue trail. Right panel, what the
//! team knows: coverage age as grey (black = measured last step, white = never or ≥ 255 steps
//! ago, as in the paper's Fig. 3b), cells believed burning in orange. A title bar gives the
//! policy, the seed, the step, the last step's fire miss M_t and the score so far; a legend
//! under the panels names the colours (text in a built-in bitmap font, [`crate::font`]).
//! Under restricted communication (SPEC §8) a magenta line joins every two UAVs whose direct
//! link works this step (with relay, UAVs joined by a chain of lines reach each other), the
//! title adds the own-map score, and `--map uav:K` shows UAV K's own map in the right panel
//! instead of the team knowledge.
//! `--fire-only` draws the fire alone, one frame per fire step from ignition on; with
//! `--no-wind` the wind speed is 0 (the left picture of Fig. 1). Frames are deterministic.

use std::collections::VecDeque;
use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use firefront_sim::env::{Env, Observations};
use firefront_sim::seeds::TEST_SEEDS;
use firefront_sim::timeline::{CellState, FireTimeline};
use firefront_sim::{EnvConfig, Pose};

use crate::common::{Resolved, ScenarioArgs, resolve_policy};
use crate::font;

/// Writes an animated GIF of one episode.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// `still`, `random`, `heuristic`, or the path of a trained model.
    #[arg(long, default_value = "heuristic")]
    pub policy: String,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Episode seed.
    #[arg(long, default_value_t = TEST_SEEDS.start)]
    pub seed: u64,
    /// Output GIF file.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Draw the fire alone (no UAVs), one frame per fire step.
    #[arg(long)]
    pub fire_only: bool,
    /// Set the wind speed to 0.
    #[arg(long)]
    pub no_wind: bool,
    /// Pixels per cell (text grows with it).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u16).range(1..=16))]
    pub scale: u16,
    /// Draw every K-th UAV step, and the last; larger K, smaller GIF (--fire-only draws every fire step).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u16).range(1..))]
    pub every: u16,
    /// Delay between frames in hundredths of a second.
    #[arg(long, default_value_t = 5)]
    pub delay: u16,
    /// The map of the right panel: `team` (the team knowledge, every UAV's map merged) or
    /// `uav:K` (UAV K's own map, counted from 0; under restricted communication).
    #[arg(long, default_value = "team", value_parser = parse_map)]
    pub map: MapView,
}

/// Which map the right panel shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MapView {
    /// The team knowledge.
    Team,
    /// One UAV's own map.
    Uav(usize),
}

/// Parses `--map`: `team` or `uav:K`.
fn parse_map(s: &str) -> Result<MapView, String> {
    if s == "team" {
        return Ok(MapView::Team);
    }
    s.strip_prefix("uav:")
        .and_then(|k| k.parse().ok())
        .map(MapView::Uav)
        .ok_or_else(|| format!("expected `team` or `uav:K` with K a UAV index from 0, got `{s}`"))
}

/// Positions kept in a UAV's trail.
const TRAIL: usize = 20;

// Palette: 16 greys, 8 greens, then single colours.
const GREYS: u8 = 0;
const GREENS: u8 = 16;
const RED: u8 = 24;
const BLACK: u8 = 25;
const WHITE: u8 = 26;
const YELLOW: u8 = 27;
const ORANGE: u8 = 28;
const FRAME: u8 = 29;
const TRAIL_COLOUR: u8 = 30;
const BAR: u8 = 31;
const LINK: u8 = 32;

fn palette() -> Vec<u8> {
    let mut p = Vec::new();
    for k in 0..16u32 {
        let v = (k * 255 / 15) as u8;
        p.extend([v, v, v]);
    }
    for k in 0..8u32 {
        p.extend([(20 + k * 8) as u8, (170 - k * 12) as u8, (40 + k * 3) as u8]);
    }
    p.extend([220, 30, 20, 0, 0, 0, 255, 255, 255, 250, 220, 40, 255, 140, 0, 60, 60, 70, 120, 200, 255, 28, 28, 34]);
    p.extend([230, 60, 230]);
    p
}

/// Splits `text` at spaces into lines of at most `max_px` pixels at `zoom`.
fn wrap(text: &str, max_px: usize, zoom: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split(' ') {
        let last = lines.last_mut().expect("one line at least");
        let candidate = if last.is_empty() { word.to_string() } else { format!("{last} {word}") };
        if font::width(&candidate, zoom) <= max_px || last.is_empty() {
            *last = candidate;
        } else {
            lines.push(word.to_string());
        }
    }
    lines
}

/// One indexed image being drawn: a title bar, a caption row, the panels and a legend.
struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
    scale: usize,
    /// Text size: font pixels are `zoom × zoom`.
    zoom: usize,
    /// Lines in the title bar.
    title_lines: usize,
    /// First pixel row of the panels.
    top: usize,
    /// Rows of the panels.
    cells_h: usize,
    cells_w: usize,
    /// Legend, laid out once: `(x, y, colour, label)`.
    legend: Vec<(usize, usize, u8, String)>,
}

impl Canvas {
    /// A canvas whose title bar holds `sample_title` (the longest title of the episode), wrapped.
    fn new(
        cells_h: usize,
        cells_w: usize,
        panels: usize,
        scale: usize,
        sample_title: &[String],
        legend: &[(u8, &str)],
    ) -> Self {
        let zoom = scale.div_ceil(3).clamp(1, 4);
        let line = (font::HEIGHT + 3) * zoom;
        let w = (cells_w * panels + panels - 1) * scale;
        let title_lines = sample_title.iter().map(|t| wrap(t, w.saturating_sub(4 * zoom), zoom).len()).sum::<usize>();
        let top = 2 * zoom + line * (title_lines + 1);
        // Legend entries flow left to right, wrapping at the image width.
        let (mut x, mut y, mut items) = (2 * zoom, top + cells_h * scale + 3 * zoom, Vec::new());
        for (colour, label) in legend {
            let need = (font::HEIGHT + 3) * zoom + font::width(label, zoom) + 2 * font::ADVANCE * zoom;
            if x + need > w && x > 2 * zoom {
                x = 2 * zoom;
                y += line;
            }
            items.push((x, y, *colour, label.to_string()));
            x += need;
        }
        let h = if items.is_empty() { top + cells_h * scale } else { y + line };
        Self { w, h, px: vec![FRAME; w * h], scale, zoom, title_lines, top, cells_h, cells_w, legend: items }
    }

    fn line_height(&self) -> usize {
        (font::HEIGHT + 3) * self.zoom
    }

    fn fill_rect(&mut self, x0: usize, y0: usize, w: usize, h: usize, colour: u8) {
        for y in y0..(y0 + h).min(self.h) {
            let row = y * self.w;
            self.px[row + x0.min(self.w)..row + (x0 + w).min(self.w)].fill(colour);
        }
    }

    /// The title bar (`lines`, wrapped to the width), panel captions and the legend.
    fn decorate(&mut self, title: &[String], captions: &[&str]) {
        let cells_w = self.cells_w;
        let (z, lh) = (self.zoom, self.line_height());
        self.fill_rect(0, 0, self.w, self.top - lh, BAR);
        let mut lines: Vec<String> = title.iter().flat_map(|t| wrap(t, self.w.saturating_sub(4 * z), z)).collect();
        lines.truncate(self.title_lines);
        for (k, l) in lines.iter().enumerate() {
            font::draw(&mut self.px, self.w, 2 * z, 2 * z + k * lh, l, z, WHITE);
        }
        let caption_y = self.top - lh;
        self.fill_rect(0, caption_y, self.w, lh, FRAME);
        for (p, c) in captions.iter().enumerate() {
            font::draw(&mut self.px, self.w, p * (cells_w + 1) * self.scale + 2 * z, caption_y + 2 * z, c, z, WHITE);
        }
        let legend_top = self.top + self.cells_h * self.scale;
        self.fill_rect(0, legend_top, self.w, self.h - legend_top, FRAME);
        let sw = font::HEIGHT * z;
        for (x, y, colour, label) in self.legend.clone() {
            self.fill_rect(x, y, sw, sw, colour);
            font::draw(&mut self.px, self.w, x + sw + 2 * z, y, &label, z, WHITE);
        }
    }

    /// Fills cell (i, j) of panel `p`; north (+i) is up.
    fn cell(&mut self, panel: usize, i: usize, j: usize, colour: u8) {
        let (cells_w, cells_h) = (self.cells_w, self.cells_h);
        let s = self.scale;
        let x0 = (panel * (cells_w + 1) + j) * s;
        let y0 = self.top + (cells_h - 1 - i) * s;
        for y in y0..y0 + s {
            self.px[y * self.w + x0..y * self.w + x0 + s].fill(colour);
        }
    }

    /// Sets the pixels within `r` pixels (a square) of world point (x, y) of panel `p`, those
    /// inside the panel.
    fn dot(&mut self, panel: usize, x: f64, y: f64, r: usize, colour: u8) {
        let (cells_w, cells_h) = (self.cells_w, self.cells_h);
        let s = self.scale as f64;
        let (px, py) = (y * s, (cells_h as f64 - x) * s);
        if px < 0.0 || py < 0.0 || px >= cells_w as f64 * s || py >= cells_h as f64 * s {
            return;
        }
        let (cx, cy) = (px as usize, py as usize);
        let (x_end, y_end) = (cells_w * self.scale, cells_h * self.scale);
        let x0 = panel * (cells_w + 1) * self.scale;
        for yy in cy.saturating_sub(r)..(cy + r + 1).min(y_end) {
            for xx in cx.saturating_sub(r)..(cx + r + 1).min(x_end) {
                self.px[(self.top + yy) * self.w + x0 + xx] = colour;
            }
        }
    }

    /// Sets the pixel at world point (x, y) of panel `p`, if inside it.
    fn point(&mut self, panel: usize, x: f64, y: f64, colour: u8) {
        self.dot(panel, x, y, 0, colour);
    }
}

fn fuel_colour(fuel: u8, lo: u8, hi: u8) -> u8 {
    let span = (hi - lo).max(1) as usize;
    GREENS + ((fuel.saturating_sub(lo) as usize * 7) / span) as u8
}

fn draw_truth(c: &mut Canvas, cfg: &EnvConfig, states: &[u8], fuel: &[u8]) {
    let (h, w) = (cfg.fire.height, cfg.fire.width);
    for i in 0..h {
        for j in 0..w {
            let k = i * w + j;
            let colour = match states[k] {
                s if s == CellState::Burning as u8 => RED,
                s if s == CellState::BurntOut as u8 => BLACK,
                _ => fuel_colour(fuel[k], cfg.fire.fuel_min, cfg.fire.fuel_max),
            };
            c.cell(0, i, j, colour);
        }
    }
}

fn draw_uavs(c: &mut Canvas, cfg: &EnvConfig, poses: &[Pose], trails: &[VecDeque<(f64, f64)>]) {
    let r = cfg.sensor.d_sight;
    let trail_r = c.scale / 4;
    for trail in trails {
        for panel in 0..2 {
            for (a, b) in trail.iter().zip(trail.iter().skip(1)) {
                for k in 0..4 {
                    let f = k as f64 / 4.0;
                    c.dot(panel, a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1), trail_r, TRAIL_COLOUR);
                }
            }
        }
    }
    for p in poses {
        for panel in 0..2 {
            for k in 0..96 {
                let a = k as f64 * std::f64::consts::TAU / 96.0;
                c.point(panel, p.x + r * a.cos(), p.y + r * a.sin(), YELLOW);
            }
            c.dot(panel, p.x, p.y, c.scale / 2, WHITE);
            // Heading tick.
            for k in 1..=4 {
                let d = k as f64 * 0.5;
                c.point(panel, p.x + d * p.psi.cos(), p.y + d * p.psi.sin(), WHITE);
            }
        }
    }
}

/// A line in both panels between every two UAVs whose link works this step (restricted
/// communication only: with perfect communication every UAV reaches every other).
fn draw_links(c: &mut Canvas, env: &Env) {
    if !env.is_restricted() {
        return;
    }
    let poses = env.poses();
    for a in 0..poses.len() {
        for b in (a + 1..poses.len()).filter(|&b| env.linked(a, b)) {
            let (p, q) = (poses[a], poses[b]);
            let steps = ((p.x - q.x).hypot(p.y - q.y) * c.scale as f64).ceil().max(1.0) as usize;
            for panel in 0..2 {
                for k in 0..=steps {
                    let f = k as f64 / steps as f64;
                    c.point(panel, p.x + f * (q.x - p.x), p.y + f * (q.y - p.y), LINK);
                }
            }
        }
    }
}

fn draw_belief(c: &mut Canvas, env: &Env, view: MapView) {
    let cfg = env.config();
    let (h, w) = (cfg.fire.height, cfg.fire.width);
    let map = match view {
        MapView::Team => env.belief_map(),
        MapView::Uav(k) => env.map_of(k),
    };
    for i in 0..h {
        for j in 0..w {
            let k = i * w + j;
            let colour = if map.belief()[k] == 1 { ORANGE } else { GREYS + (map.age(k) * 15 / 255) as u8 };
            c.cell(1, i, j, colour);
        }
    }
}

fn legend(fire_only: bool, restricted: bool) -> Vec<(u8, &'static str)> {
    let mut v = vec![(GREENS + 6, "fuel (darker = more)"), (RED, "burning"), (BLACK, "burnt out")];
    if !fire_only && restricted {
        v.push((LINK, "working link"));
    }
    if !fire_only {
        v.extend([
            (WHITE, "UAV, heading tick"),
            (TRAIL_COLOUR, "last 20 positions"),
            (YELLOW, "sensor range"),
            (ORANGE, "believed burning"),
            (GREYS + 5, "coverage age: black = just seen, white = never"),
        ]);
    }
    v
}

pub fn run(args: &RenderArgs) -> Result<()> {
    let Resolved { config: mut cfg, factory } =
        resolve_policy(if args.fire_only { "still" } else { &args.policy }, &args.scenario)?;
    if args.no_wind {
        cfg.fire.wind_speed = Some(0.0);
    }
    if let MapView::Uav(k) = args.map {
        if k >= cfg.uav.agents {
            bail!("--map uav:{k}: the team has UAVs 0..{}", cfg.uav.agents);
        }
        if cfg.comm.is_full() {
            bail!(
                "--map uav:{k}: with perfect communication every UAV holds the team's map; restrict it with --comm-range or --comm-loss (or [comm] in --env-config)"
            );
        }
    }
    let restricted = !cfg.comm.is_full();
    let scale = args.scale as usize;
    let panels = if args.fire_only { 1 } else { 2 };
    let (h, w) = (cfg.fire.height, cfg.fire.width);
    let len = cfg.episode.length;
    let fire_steps = FireTimeline::steps_for(&cfg);
    let wind = match cfg.fire.wind_speed {
        Some(v) => format!("wind speed {v}"),
        None => "wind drawn per seed".to_string(),
    };
    let fire_title = |k: usize, burning: usize| {
        [
            format!("fire alone, seed {}, {wind}", args.seed),
            format!("fire step {k}/{fire_steps}, {burning} cells burning"),
        ]
    };
    let comm = &cfg.comm;
    let comm_text = if restricted {
        format!(", comm range {} loss {}{}", comm.range, comm.loss, if comm.relay { "" } else { " no relay" })
    } else {
        String::new()
    };
    let episode_title = |agents: usize, policy: &str, t: usize, miss: &str, score: f64, own: f64| {
        let own = if restricted { format!(", own-map {own:.3}") } else { String::new() };
        [
            format!("{agents} {} UAV(s), policy {policy}, seed {}{comm_text}", cfg.uav.kind, args.seed),
            format!("step {t}/{len}, M_t {miss}, score so far {score:.3}{own} (lower is better)"),
        ]
    };
    let sample = if args.fire_only {
        fire_title(fire_steps, h * w)
    } else {
        episode_title(cfg.uav.agents, &factory().name(), len, "0.00000", 0.0, 0.0)
    };
    let caption = match args.map {
        MapView::Team if restricted => "team knowledge".to_string(),
        MapView::Team => "team belief".to_string(),
        MapView::Uav(k) => format!("UAV {k}'s own map"),
    };
    let mut canvas = Canvas::new(h, w, panels, scale, &sample, &legend(args.fire_only, restricted));
    if canvas.w > u16::MAX as usize || canvas.h > u16::MAX as usize {
        bail!("the image would be {} × {} pixels; lower --scale", canvas.w, canvas.h);
    }
    let file = File::create(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut enc = gif::Encoder::new(BufWriter::new(file), canvas.w as u16, canvas.h as u16, &palette())?;
    enc.set_repeat(gif::Repeat::Infinite)?;
    let mut frames = 0usize;
    let mut emit = |enc: &mut gif::Encoder<BufWriter<File>>, canvas: &Canvas| -> Result<()> {
        let mut f = gif::Frame::from_indexed_pixels(canvas.w as u16, canvas.h as u16, canvas.px.clone(), None);
        f.delay = args.delay;
        enc.write_frame(&f)?;
        frames += 1;
        Ok(())
    };
    let every = args.every as usize;
    if args.fire_only {
        let steps = fire_steps;
        let tl = FireTimeline::simulate(&cfg.fire, args.seed, steps);
        let mut states = vec![0u8; h * w];
        tl.state_at(0, &mut states);
        for k in 0..=steps {
            if k > 0 {
                tl.apply(k, &mut states);
            }
            let burning = states.iter().filter(|&&s| s == CellState::Burning as u8).count();
            canvas.decorate(&fire_title(k, burning), &["truth"]);
            draw_truth(&mut canvas, &cfg, &states, tl.initial_fuel());
            emit(&mut enc, &canvas)?;
        }
    } else {
        let mut policy = factory();
        let mut env = Env::new(cfg.clone())?;
        env.reset(args.seed);
        policy.reset(&env);
        let mut obs = Observations::new(env.observation_shape(), env.agents());
        let mut actions = vec![0; env.agents()];
        let mut trails: Vec<VecDeque<(f64, f64)>> = env.poses().iter().map(|p| VecDeque::from([(p.x, p.y)])).collect();
        let mut last_miss: Option<f64> = None;
        loop {
            if env.t() % every == 0 || env.is_over() {
                let miss = last_miss.map(|m| format!("{m:.5}")).unwrap_or_else(|| "-".into());
                let title = episode_title(env.agents(), &policy.name(), env.t(), &miss, env.score(), env.own_score());
                canvas.decorate(&title, &["truth", &caption]);
                draw_truth(&mut canvas, &cfg, env.cell_states(), env.timeline().initial_fuel());
                draw_belief(&mut canvas, &env, args.map);
                draw_links(&mut canvas, &env);
                draw_uavs(&mut canvas, &cfg, env.poses(), &trails);
                emit(&mut enc, &canvas)?;
            }
            if env.is_over() {
                break;
            }
            let needs = policy.needs_observations();
            if needs {
                env.observe(&mut obs)?;
            }
            policy.act(&env, needs.then_some(&obs), &mut actions);
            last_miss = Some(env.step(&actions)?.fire_miss);
            for (trail, p) in trails.iter_mut().zip(env.poses()) {
                if trail.len() == TRAIL {
                    trail.pop_front();
                }
                trail.push_back((p.x, p.y));
            }
        }
        if restricted {
            println!(
                "score {:.4}, own-map {:.4} (seed {}, policy {})",
                env.score(),
                env.own_score(),
                args.seed,
                policy.name()
            );
        } else {
            println!("score {:.4} (seed {}, policy {})", env.score(), args.seed, policy.name());
        }
    }
    drop(enc);
    println!("wrote {} ({frames} frames)", args.out.display());
    Ok(())
}

//! The picture of an episode, as `firefront render` draws it and `render()` of the Python
//! environments returns it, like the paper's Figure 1: an indexed image ([`palette`]) with a
//! title bar, two panels and a legend.
//!
//! Left panel, the truth: cells with fuel in shades of green (darker = more fuel), burning cells
//! red, burnt-out cells black; each UAV a white dot with a heading tick, its sensor footprint
//! outlined in yellow and its last [`TRAIL`] positions as a light-blue trail. Right panel, what
//! the team knows: coverage age as grey (black = measured last step, white = never or ≥ 255
//! steps ago, as in the paper's Fig. 3b), cells believed burning in orange. The title bar gives
//! the team, the policy (when known), the seed, the step, the last step's fire miss M_t and the
//! score so far; the legend under the panels names the colours (text in the built-in bitmap
//! font of [`crate::font`]). North is up. Pictures are deterministic.
//!
//! The fire's layout of SPEC §10: fire breaks are drawn sand-coloured on the truth panel
//! ([`draw_breaks`], in the episode's picture too); the κ field can fill a panel of its own
//! ([`draw_kappa`], for the fire-only picture).

use std::collections::VecDeque;

use crate::config::EnvConfig;
use crate::env::Env;
use crate::timeline::{CellState, FireTimeline};
use crate::uav::Pose;

/// Positions kept in a UAV's trail.
pub const TRAIL: usize = 20;

// Palette: 16 greys, 8 greens, then single colours.
pub const GREYS: u8 = 0;
pub const GREENS: u8 = 16;
pub const RED: u8 = 24;
pub const BLACK: u8 = 25;
pub const WHITE: u8 = 26;
pub const YELLOW: u8 = 27;
pub const ORANGE: u8 = 28;
pub const FRAME: u8 = 29;
pub const TRAIL_COLOUR: u8 = 30;
pub const BAR: u8 = 31;
/// A working link under restricted communication (SPEC §8).
pub const LINK: u8 = 32;
/// A fire-break cell (SPEC §10).
pub const BREAK: u8 = 33;
/// Where a UAV believes it is, under position error (SPEC §10).
pub const BELIEVED: u8 = 34;

/// The 256-entry-or-fewer RGB palette of the indexed pixels.
pub fn palette() -> Vec<u8> {
    let mut p = Vec::new();
    for k in 0..16u32 {
        let v = (k * 255 / 15) as u8;
        p.extend([v, v, v]);
    }
    for k in 0..8u32 {
        p.extend([(20 + k * 8) as u8, (170 - k * 12) as u8, (40 + k * 3) as u8]);
    }
    p.extend([220, 30, 20, 0, 0, 0, 255, 255, 255, 250, 220, 40, 255, 140, 0, 60, 60, 70, 120, 200, 255, 28, 28, 34]);
    p.extend([230, 60, 230, 205, 175, 110, 0, 235, 235]);
    p
}

/// Which map the belief panel shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MapView {
    /// The team knowledge (every UAV's map merged; the shared belief under perfect communication).
    #[default]
    Team,
    /// One UAV's own map (restricted communication).
    Uav(usize),
}

impl MapView {
    /// The belief panel's caption.
    pub fn caption(self, restricted: bool) -> String {
        match self {
            MapView::Team if restricted => "team knowledge".into(),
            MapView::Team => "team belief".into(),
            MapView::Uav(k) => format!("UAV {k}'s own map"),
        }
    }
}

/// Splits `text` at spaces into lines of at most `max_px` pixels at `zoom`.
fn wrap(text: &str, max_px: usize, zoom: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split(' ') {
        let last = lines.last_mut().expect("one line at least");
        let candidate = if last.is_empty() { word.to_string() } else { format!("{last} {word}") };
        if crate::font::width(&candidate, zoom) <= max_px || last.is_empty() {
            *last = candidate;
        } else {
            lines.push(word.to_string());
        }
    }
    lines
}

/// One indexed image being drawn: a title bar, a caption row, the panels and a legend.
pub struct Canvas {
    /// Width in pixels.
    pub w: usize,
    /// Height in pixels.
    pub h: usize,
    /// Palette indices, row-major.
    pub px: Vec<u8>,
    /// Pixels per cell.
    pub scale: usize,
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
    pub fn new(
        cells_h: usize,
        cells_w: usize,
        panels: usize,
        scale: usize,
        sample_title: &[String],
        legend: &[(u8, &str)],
    ) -> Self {
        let zoom = scale.div_ceil(3).clamp(1, 4);
        let line = (crate::font::HEIGHT + 3) * zoom;
        let w = (cells_w * panels + panels - 1) * scale;
        let title_lines = sample_title.iter().map(|t| wrap(t, w.saturating_sub(4 * zoom), zoom).len()).sum::<usize>();
        let top = 2 * zoom + line * (title_lines + 1);
        // Legend entries flow left to right, wrapping at the image width.
        let (mut x, mut y, mut items) = (2 * zoom, top + cells_h * scale + 3 * zoom, Vec::new());
        for (colour, label) in legend {
            let need =
                (crate::font::HEIGHT + 3) * zoom + crate::font::width(label, zoom) + 2 * crate::font::ADVANCE * zoom;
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
        (crate::font::HEIGHT + 3) * self.zoom
    }

    fn fill_rect(&mut self, x0: usize, y0: usize, w: usize, h: usize, colour: u8) {
        for y in y0..(y0 + h).min(self.h) {
            let row = y * self.w;
            self.px[row + x0.min(self.w)..row + (x0 + w).min(self.w)].fill(colour);
        }
    }

    /// The title bar (`lines`, wrapped to the width), panel captions and the legend.
    pub fn decorate(&mut self, title: &[String], captions: &[&str]) {
        let cells_w = self.cells_w;
        let (z, lh) = (self.zoom, self.line_height());
        self.fill_rect(0, 0, self.w, self.top - lh, BAR);
        let mut lines: Vec<String> = title.iter().flat_map(|t| wrap(t, self.w.saturating_sub(4 * z), z)).collect();
        lines.truncate(self.title_lines);
        for (k, l) in lines.iter().enumerate() {
            crate::font::draw(&mut self.px, self.w, 2 * z, 2 * z + k * lh, l, z, WHITE);
        }
        let caption_y = self.top - lh;
        self.fill_rect(0, caption_y, self.w, lh, FRAME);
        for (p, c) in captions.iter().enumerate() {
            crate::font::draw(
                &mut self.px,
                self.w,
                p * (cells_w + 1) * self.scale + 2 * z,
                caption_y + 2 * z,
                c,
                z,
                WHITE,
            );
        }
        let legend_top = self.top + self.cells_h * self.scale;
        self.fill_rect(0, legend_top, self.w, self.h - legend_top, FRAME);
        let sw = crate::font::HEIGHT * z;
        for (x, y, colour, label) in self.legend.clone() {
            self.fill_rect(x, y, sw, sw, colour);
            crate::font::draw(&mut self.px, self.w, x + sw + 2 * z, y, &label, z, WHITE);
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

/// The truth panel (0): fuel, burning and burnt-out cells.
pub fn draw_truth(c: &mut Canvas, cfg: &EnvConfig, states: &[u8], fuel: &[u8]) {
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

/// The fire-break cells (`breaks`, row-major, e.g. [`crate::timeline::FireTimeline::breaks`])
/// in [`BREAK`] on the truth panel (0), over [`draw_truth`]'s colours. A break cell has no fuel,
/// so it never burns: nothing of the fire is hidden.
pub fn draw_breaks(c: &mut Canvas, breaks: &[bool]) {
    let w = c.cells_w;
    for (k, _) in breaks.iter().enumerate().filter(|(_, b)| **b) {
        c.cell(0, k / w, k % w, BREAK);
    }
}

/// The κ field (`field`, row-major, e.g. [`crate::timeline::FireTimeline::kappa_field`]) on
/// `panel` in 16 greys, black at `κ_cell / κ ≤ e^−2.5` (low κ, slow fire) to white at `≥ e^2.5`,
/// linear in `log(κ_cell / κ)`; `kappa` is the config's κ.
pub fn draw_kappa(c: &mut Canvas, panel: usize, field: &[f64], kappa: f64) {
    let w = c.cells_w;
    for (k, &kc) in field.iter().enumerate() {
        let x = ((kc / kappa).ln() + 2.5) / 5.0;
        let grey = if x.is_finite() { (x.clamp(0.0, 1.0) * 15.0).round() as u8 } else { 0 };
        c.cell(panel, k / w, k % w, GREYS + grey);
    }
}

/// The legend entries the fire's layout adds: the fire breaks when there are any.
pub fn layout_legend(cfg: &EnvConfig) -> Vec<(u8, &'static str)> {
    if cfg.fire.breaks > 0 { vec![(BREAK, "fire break")] } else { Vec::new() }
}

/// The caption of the κ panel of [`draw_kappa`].
pub const KAPPA_CAPTION: &str = "kappa: dark = low, light = high";

/// Panels of the fire-only picture (`firefront render --fire-only`): the truth, and the κ field
/// when κ varies (`fire.kappa_variation` > 0).
pub fn fire_panels(cfg: &EnvConfig) -> usize {
    1 + (cfg.fire.kappa_variation > 0.0) as usize
}

/// The captions of the fire-only picture's [`fire_panels`], for [`Canvas::decorate`].
pub fn fire_captions(cfg: &EnvConfig) -> Vec<&'static str> {
    let mut c = vec!["truth"];
    if fire_panels(cfg) > 1 {
        c.push(KAPPA_CAPTION);
    }
    c
}

/// The fire-only picture's legend: [`legend`]`(true, false)` and the layout's entries.
pub fn fire_legend(cfg: &EnvConfig) -> Vec<(u8, &'static str)> {
    let mut v = legend(true, false);
    v.extend(layout_legend(cfg));
    v
}

/// One frame of the fire-only picture on a canvas of [`fire_panels`] panels: the truth in
/// `states` (the fire of `timeline` after some steps) with the fire breaks, and the κ field on
/// panel 1 when it varies.
pub fn draw_fire(c: &mut Canvas, cfg: &EnvConfig, timeline: &FireTimeline, states: &[u8]) {
    draw_truth(c, cfg, states, timeline.initial_fuel());
    if let Some(breaks) = timeline.breaks() {
        draw_breaks(c, breaks);
    }
    if let Some(field) = timeline.kappa_field() {
        draw_kappa(c, 1, field, cfg.fire.kappa);
    }
}

/// Every UAV on both panels: trail, sensor range, position and heading tick.
pub fn draw_uavs(c: &mut Canvas, cfg: &EnvConfig, poses: &[Pose], trails: &[VecDeque<(f64, f64)>]) {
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
pub fn draw_links(c: &mut Canvas, env: &Env) {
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

/// The belief panel (1): cells believed burning, coverage age, of the map `view` names.
pub fn draw_belief(c: &mut Canvas, env: &Env, view: MapView) {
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

/// The legend entries (`fire_only`: the truth panel's alone; `restricted`: with the links).
pub fn legend(fire_only: bool, restricted: bool) -> Vec<(u8, &'static str)> {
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

/// The last [`TRAIL`] positions of each UAV, oldest first.
#[derive(Debug, Clone, Default)]
pub struct Trails(Vec<VecDeque<(f64, f64)>>);

impl Trails {
    /// Trails that start at `poses` (the episode's start).
    pub fn new(poses: &[Pose]) -> Self {
        Self(poses.iter().map(|p| VecDeque::from([(p.x, p.y)])).collect())
    }

    /// Appends the positions of `poses` (after a step), dropping the oldest beyond [`TRAIL`].
    pub fn push(&mut self, poses: &[Pose]) {
        for (trail, p) in self.0.iter_mut().zip(poses) {
            if trail.len() == TRAIL {
                trail.pop_front();
            }
            trail.push_back((p.x, p.y));
        }
    }

    /// Each UAV's trail.
    pub fn as_slice(&self) -> &[VecDeque<(f64, f64)>] {
        &self.0
    }
}

/// The two title lines of an episode's picture at step `t`: the team, `policy` (if known), the
/// seed and (restricted) the communication; the step, the last step's fire miss (`None` before
/// the first step), the score and (restricted) the own-map score `own`.
pub fn episode_title(
    cfg: &EnvConfig,
    seed: u64,
    policy: Option<&str>,
    t: usize,
    miss: Option<f64>,
    score: f64,
    own: f64,
) -> [String; 2] {
    let policy = policy.map(|p| format!(", policy {p}")).unwrap_or_default();
    let miss = miss.map(|m| format!("{m:.5}")).unwrap_or_else(|| "-".into());
    let comm = &cfg.comm;
    let (comm_text, own) = if comm.is_full() {
        (String::new(), String::new())
    } else {
        (
            format!(", comm range {} loss {}{}", comm.range, comm.loss, if comm.relay { "" } else { " no relay" }),
            format!(", own-map {own:.3}"),
        )
    };
    [
        format!("{} {} UAV(s){policy}, seed {seed}{comm_text}", cfg.uav.agents, cfg.uav.kind),
        format!("step {t}/{}, M_t {miss}, score so far {score:.3}{own} (lower is better)", cfg.episode.length),
    ]
}

impl Canvas {
    /// A canvas for the episode `seed` of `cfg` (`policy` named in the title, if known),
    /// `scale` pixels per cell, laid out for the episode's longest title.
    pub fn for_episode(cfg: &EnvConfig, seed: u64, policy: Option<&str>, scale: usize) -> Self {
        let sample = episode_title(cfg, seed, policy, cfg.episode.length, Some(0.0), 0.0, 0.0);
        let mut legend = legend(false, !cfg.comm.is_full());
        if !cfg.localisation.is_exact() {
            legend.push((BELIEVED, "believed position"));
        }
        legend.extend(layout_legend(cfg));
        Self::new(cfg.fire.height, cfg.fire.width, 2, scale, &sample, &legend)
    }

    /// Draws the picture of `env`'s current state: `title` ([`episode_title`]), the truth and
    /// the map `view` names, the working links (restricted communication), the UAVs and their
    /// `trails`.
    pub fn draw_episode(&mut self, env: &Env, trails: &Trails, title: &[String], view: MapView) {
        let cfg = env.config();
        self.decorate(title, &["truth", &view.caption(env.is_restricted())]);
        draw_truth(self, cfg, env.cell_states(), env.timeline().initial_fuel());
        if let Some(breaks) = env.timeline().breaks() {
            draw_breaks(self, breaks);
        }
        draw_belief(self, env, view);
        draw_links(self, env);
        // Absent UAVs (not launched yet, or lost; SPEC §10) are not drawn.
        let present: Vec<usize> = (0..env.agents()).filter(|&a| env.present(a)).collect();
        let poses: Vec<Pose> = present.iter().map(|&a| env.poses()[a]).collect();
        // A caller may keep no trails at all (an empty `Trails`).
        let trails: Vec<VecDeque<(f64, f64)>> =
            present.iter().filter_map(|&a| trails.as_slice().get(a).cloned()).collect();
        draw_uavs(self, cfg, &poses, &trails);
        if !cfg.localisation.is_exact() {
            for &a in &present {
                let b = env.believed_poses()[a];
                for panel in 0..2 {
                    self.dot(panel, b.x, b.y, self.scale / 3, BELIEVED);
                }
            }
        }
    }

    /// The picture as RGB, `h × w × 3`.
    pub fn rgb(&self) -> Vec<u8> {
        let p = palette();
        self.px.iter().flat_map(|&i| [p[3 * i as usize], p[3 * i as usize + 1], p[3 * i as usize + 2]]).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::uav::UavKind;

    #[test]
    fn trails_keep_the_last_positions() {
        let mut p = vec![Pose::default(); 2];
        let mut t = Trails::new(&p);
        for k in 1..=30 {
            p[1].x = k as f64;
            t.push(&p);
        }
        assert_eq!(t.as_slice()[1].len(), TRAIL);
        assert_eq!(t.as_slice()[1].front(), Some(&(11.0, 0.0)));
        assert_eq!(t.as_slice()[1].back(), Some(&(30.0, 0.0)));
    }

    #[test]
    fn an_episode_picture_is_deterministic_and_sized() {
        let cfg = EnvConfig::paper(UavKind::FixedWing, 3);
        let draw = |steps: usize| {
            let mut env = Env::new(cfg.clone()).unwrap();
            env.reset(5);
            let mut trails = Trails::new(env.poses());
            for _ in 0..steps {
                env.step(&[0, 1, 0]).unwrap();
                trails.push(env.poses());
            }
            let mut c = Canvas::for_episode(&cfg, 5, None, 2);
            c.draw_episode(
                &env,
                &trails,
                &episode_title(&cfg, 5, None, env.t(), None, env.score(), 0.0),
                MapView::Team,
            );
            (c.w, c.h, c.rgb())
        };
        let (w, h, a) = draw(10);
        assert_eq!(w, (2 * cfg.fire.width + 1) * 2);
        assert!(h > cfg.fire.height * 2 && a.len() == w * h * 3);
        assert_eq!(draw(10).2, a);
        assert_ne!(draw(11).2, a);
    }

    #[test]
    fn every_character_of_the_titles_captions_and_legend_has_a_glyph() {
        let mut texts: Vec<String> = Vec::new();
        // The shipped models' names as the title names a policy: `method:directory`, the method
        // in lower-case letters as `ensemble` is.
        let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
        let mut policies = vec!["heuristic".to_string(), "random".into(), "still".into()];
        for e in std::fs::read_dir(&models).unwrap() {
            let e = e.unwrap();
            if e.path().is_dir() {
                policies.push(format!("ensemble:{}", e.file_name().to_string_lossy()));
            }
        }
        assert!(policies.len() > 20, "the models directory was read: {policies:?}");
        for kind in [UavKind::FixedWing, UavKind::MultiCopter] {
            let mut cfg = EnvConfig::paper(kind, 3);
            for comm in [(f64::INFINITY, 0.0, true), (20.0, 0.1, true), (10.0, 0.5, false)] {
                (cfg.comm.range, cfg.comm.loss, cfg.comm.relay) = comm;
                for p in &policies {
                    texts.extend(episode_title(&cfg, 1_000_000_003, Some(p), 7, Some(0.01234), 0.5, 0.25));
                }
                texts.extend(episode_title(&cfg, 5, None, 0, None, 0.0, 0.0));
            }
        }
        for restricted in [false, true] {
            texts.push(MapView::Team.caption(restricted));
            texts.extend((0..16).map(|k| MapView::Uav(k).caption(restricted)));
        }
        texts.push("truth".into());
        for (fire_only, restricted) in [(false, false), (false, true), (true, false)] {
            texts.extend(legend(fire_only, restricted).into_iter().map(|(_, label)| label.to_string()));
        }
        assert!(texts.contains(&"UAV 0's own map".to_string()));
        for text in &texts {
            assert_eq!(crate::font::missing(text), Vec::<char>::new(), "drawn with a '?' in {text:?}");
        }
    }
}

//! `firefront render`: an animated GIF of one episode, like the paper's Figure 1.
//!
//! Left panel, the truth: cells with fuel in shades of green (darker = more fuel), burning cells
//! red, burnt-out cells black; each UAV a white dot with its sensor footprint outlined in yellow.
//! Right panel, what the team knows: coverage age as grey (black = measured last step, white =
//! never or ≥ 255 steps ago, as in the paper's Fig. 3b), cells believed burning in orange.
//! `--fire-only` draws the fire alone, one frame per fire step from ignition on; with
//! `--no-wind` the wind speed is 0 (the left picture of Fig. 1).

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
    /// Pixels per cell.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u16).range(1..=16))]
    pub scale: u16,
    /// Draw every K-th UAV step.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u16).range(1..))]
    pub every: u16,
    /// Delay between frames in hundredths of a second.
    #[arg(long, default_value_t = 5)]
    pub delay: u16,
}

// Palette: 16 greys, 8 greens, then single colours.
const GREYS: u8 = 0;
const GREENS: u8 = 16;
const RED: u8 = 24;
const BLACK: u8 = 25;
const WHITE: u8 = 26;
const YELLOW: u8 = 27;
const ORANGE: u8 = 28;
const FRAME: u8 = 29;

fn palette() -> Vec<u8> {
    let mut p = Vec::new();
    for k in 0..16u32 {
        let v = (k * 255 / 15) as u8;
        p.extend([v, v, v]);
    }
    for k in 0..8u32 {
        p.extend([(20 + k * 8) as u8, (170 - k * 12) as u8, (40 + k * 3) as u8]);
    }
    p.extend([220, 30, 20, 0, 0, 0, 255, 255, 255, 250, 220, 40, 255, 140, 0, 60, 60, 70]);
    p
}

/// One indexed image being drawn.
struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
    scale: usize,
}

impl Canvas {
    fn new(cells_h: usize, cells_w: usize, panels: usize, scale: usize) -> Self {
        let (w, h) = ((cells_w * panels + panels - 1) * scale, cells_h * scale);
        Self { w, h, px: vec![FRAME; w * h], scale }
    }

    /// Fills cell (i, j) of panel `p`; north (+i) is up.
    fn cell(&mut self, panel: usize, cells_w: usize, cells_h: usize, i: usize, j: usize, colour: u8) {
        let s = self.scale;
        let x0 = (panel * (cells_w + 1) + j) * s;
        let y0 = (cells_h - 1 - i) * s;
        for y in y0..y0 + s {
            self.px[y * self.w + x0..y * self.w + x0 + s].fill(colour);
        }
    }

    /// Sets the pixel at world point (x, y) of panel `p`, if inside it.
    fn point(&mut self, panel: usize, cells_w: usize, cells_h: usize, x: f64, y: f64, colour: u8) {
        let s = self.scale as f64;
        let (px, py) = (y * s, (cells_h as f64 - x) * s);
        if px < 0.0 || py < 0.0 || px >= cells_w as f64 * s || py >= self.h as f64 {
            return;
        }
        let px = px as usize + panel * (cells_w + 1) * self.scale;
        self.px[py as usize * self.w + px] = colour;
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
            c.cell(0, w, h, i, j, colour);
        }
    }
}

fn draw_uavs(c: &mut Canvas, cfg: &EnvConfig, poses: &[Pose]) {
    let (h, w, r) = (cfg.fire.height, cfg.fire.width, cfg.sensor.d_sight);
    for p in poses {
        for panel in 0..2 {
            for k in 0..96 {
                let a = k as f64 * std::f64::consts::TAU / 96.0;
                c.point(panel, w, h, p.x + r * a.cos(), p.y + r * a.sin(), YELLOW);
            }
            for (dx, dy) in [(0.0, 0.0), (0.4, 0.0), (-0.4, 0.0), (0.0, 0.4), (0.0, -0.4)] {
                c.point(panel, w, h, p.x + dx, p.y + dy, WHITE);
            }
            // Heading tick.
            for k in 1..=4 {
                let d = k as f64 * 0.5;
                c.point(panel, w, h, p.x + d * p.psi.cos(), p.y + d * p.psi.sin(), WHITE);
            }
        }
    }
}

fn draw_belief(c: &mut Canvas, env: &Env) {
    let cfg = env.config();
    let (h, w) = (cfg.fire.height, cfg.fire.width);
    let map = env.belief_map();
    for i in 0..h {
        for j in 0..w {
            let k = i * w + j;
            let colour = if map.belief()[k] == 1 { ORANGE } else { GREYS + (map.age(k) * 15 / 255) as u8 };
            c.cell(1, w, h, i, j, colour);
        }
    }
}

pub fn run(args: &RenderArgs) -> Result<()> {
    let Resolved { config: mut cfg, factory } = resolve_policy(if args.fire_only { "still" } else { &args.policy }, &args.scenario)?;
    if args.no_wind {
        cfg.fire.wind_speed = Some(0.0);
    }
    let scale = args.scale as usize;
    let panels = if args.fire_only { 1 } else { 2 };
    let mut canvas = Canvas::new(cfg.fire.height, cfg.fire.width, panels, scale);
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
    if args.fire_only {
        let steps = FireTimeline::steps_for(&cfg);
        let tl = FireTimeline::simulate(&cfg.fire, args.seed, steps);
        let mut states = vec![0u8; cfg.fire.height * cfg.fire.width];
        tl.state_at(0, &mut states);
        for k in 0..=steps {
            if k > 0 {
                tl.apply(k, &mut states);
            }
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
        loop {
            if env.t() % args.every as usize == 0 {
                draw_truth(&mut canvas, &cfg, env.cell_states(), env.timeline().initial_fuel());
                draw_belief(&mut canvas, &env);
                draw_uavs(&mut canvas, &cfg, env.poses());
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
            env.step(&actions)?;
        }
        println!("score {:.4} (seed {}, policy {})", env.score(), args.seed, policy.name());
    }
    drop(enc);
    println!("wrote {} ({frames} frames)", args.out.display());
    Ok(())
}

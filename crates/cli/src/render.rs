//! `firefront render`: an animated GIF of one episode, like the paper's Figure 1: the picture
//! of [`firefront_sim::picture`] (truth, team belief, UAVs, title bar, legend) every `--every`
//! steps. Under restricted communication (SPEC §8) a magenta line joins every two UAVs whose
//! direct link works this step (with relay, UAVs joined by a chain of lines reach each other),
//! the title adds the own-map score, and `--map uav:K` shows UAV K's own map in the right panel
//! instead of the team knowledge. `--fire-only` draws the fire alone, one frame per fire step
//! from ignition on; with `--no-wind` the wind speed is 0 (the left picture of Fig. 1). Frames
//! are deterministic.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use firefront_sim::env::{Env, Observations};
use firefront_sim::picture::{
    Canvas, MapView, Trails, draw_fire, episode_title, fire_captions, fire_legend, fire_panels, palette,
};
use firefront_sim::seeds::TEST_SEEDS;
use firefront_sim::timeline::{CellState, FireTimeline};

use crate::common::{ActArgs, Resolved, ScenarioArgs, resolve_policy};

/// Writes an animated GIF of one episode.
#[derive(Args, Debug)]
pub struct RenderArgs {
    /// `still`, `random`, `heuristic`, or the path of a trained model.
    #[arg(long, default_value = "heuristic")]
    pub policy: String,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub act: ActArgs,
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

pub fn run(args: &RenderArgs) -> Result<()> {
    if args.fire_only && args.act.spread_override().is_some() {
        bail!("--fire-only draws no UAVs: --spread and --no-spread do not apply");
    }
    let Resolved { config: mut cfg, factory, .. } =
        resolve_policy(if args.fire_only { "still" } else { &args.policy }, &args.scenario, &args.act)?;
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
    let scale = args.scale as usize;
    let (h, w) = (cfg.fire.height, cfg.fire.width);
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
    if args.fire_only && !cfg.draws.is_empty() {
        // A scenario's ranges, drawn for this seed as an episode would.
        cfg = firefront_sim::scenario::draw(&cfg, args.seed);
    }
    let mut canvas = if args.fire_only {
        Canvas::new(h, w, fire_panels(&cfg), scale, &fire_title(fire_steps, h * w), &fire_legend(&cfg))
    } else {
        Canvas::for_episode(&cfg, args.seed, Some(&factory().name()), scale)
    };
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
            canvas.decorate(&fire_title(k, burning), &fire_captions(&cfg));
            draw_fire(&mut canvas, &cfg, &tl, &states);
            emit(&mut enc, &canvas)?;
        }
    } else {
        let mut policy = factory();
        let mut env = Env::new(cfg.clone())?;
        env.reset(args.seed);
        policy.reset(&env)?;
        let mut obs = Observations::new(env.observation_shape(), env.agents());
        let mut actions = vec![0; env.agents()];
        let mut trails = Trails::new(env.poses());
        let mut last_miss: Option<f64> = None;
        loop {
            if env.t() % every == 0 || env.is_over() {
                let (score, own) = (env.score(), env.own_score());
                let title = episode_title(&cfg, args.seed, Some(&policy.name()), env.t(), last_miss, score, own);
                canvas.draw_episode(&env, &trails, &title, args.map);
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
            trails.push(env.poses());
        }
        if env.is_restricted() {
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

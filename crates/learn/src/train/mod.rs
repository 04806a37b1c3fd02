//! `firefront train`: a whole training run from a TOML config, with logs, validation,
//! checkpoints and `--resume`.
//!
//! Output directory `OUT/`:
//!
//! | path | what |
//! |---|---|
//! | `config.toml` | the effective config |
//! | `.lock` | the single-writer lock, held while a run writes here ([`crate::train::lock`]) |
//! | `worlds/` | with `train.scenarios`, the scenario files the run trains in, which `--resume` reads ([`crate::train::worlds`]) |
//! | `train.csv` | one row per episode ([`log::COLUMNS`]): score, return, loss, ε, throughput; validation columns every `train.eval_every` episodes; `demonstration` 1 for an episode the heuristic played (`[demo]`); `refill_frames` the frames played to refill the replay memory before the episode (after a resume from the light checkpoint, else 0) |
//! | `events.out.tfevents.*` | the same scalars for TensorBoard (`tensorboard --logdir OUT`) |
//! | `checkpoint/` | the latest checkpoint ([`crate::train::checkpoint`]), every `train.checkpoint_every` episodes |
//! | `checkpoint-light/` | the same without the replay memories (a few MB), for `--resume` when `checkpoint/` is lost |
//! | `model/` | the latest online network as a model directory ([`crate::model`]) |
//! | `best-model/` | the network with the best validation score so far |
//!
//! `--resume` restores the checkpoint (networks, optimiser, replay memory, generator, counters)
//! and continues with the next episode; rows of `train.csv` written after the checkpoint are
//! dropped, so the log reads as if the run had never stopped. A resumed run produces the same
//! networks as an uninterrupted one (same seed and config; on libtorch also the same thread
//! count, the native backend gives the same bits at any). TensorBoard gets a new event file per
//! session; the steps after the checkpoint appear twice there.
//!
//! Where `checkpoint/` is missing (lost with its disk, say) but `checkpoint-light/` is there,
//! `--resume` takes the light one and says so: networks, optimiser, counters (so ε and the
//! other schedules) and generators continue where they were; the replay memory, which the light
//! checkpoint lacks, is refilled to the frames it held by episodes of the resumed policy (its ε,
//! no gradient step, no frame counted; seeds apart from the training episodes'), and the first
//! episode after it has their number in `refill_frames`. Training then goes on as usual, but not
//! bit for bit as the uninterrupted run: the full checkpoint stays the exact path.
//!
//! Training episode `e` uses seed `train_seed(seed, e)` from the simulator's training range;
//! validation uses the first `train.eval_episodes` validation seeds, greedy (on the native
//! copies of the networks with `dqn.backend = "native"`, as the acting), with
//! `train.eval_agents` UAVs. Test seeds are never touched. A fresh run of a team method with
//! `train.init_from` starts from that MSTA model ([`crate::train::curriculum`]).

//!
//! | file | what |
//! |---|---|
//! | [`checkpoint`] | atomic, verified checkpoints for `--resume` |
//! | [`lock`] | the run directory's single-writer lock |
//! | [`mod@log`] | `train.csv` (its columns named once) and the TensorBoard scalars |
//! | [`schedule`] | the ε schedule |
//! | [`curriculum`] | `train.init_from`: a team method started from an MSTA model |
//! | [`tfevents`] | TensorBoard event files |
//! | [`worlds`] | the worlds a run trains in: one, or a mixture of scenarios (`train.scenarios`) |

pub mod checkpoint;
pub mod curriculum;
pub mod lock;
pub mod log;
pub mod schedule;
pub mod tfevents;
pub mod worlds;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use firefront_sim::evaluation::{Summary, summarize};
use firefront_sim::seeds::{TRAIN_SEEDS, VALIDATION_SEEDS};
use firefront_sim::{Env, Observations};
use tch::Device;

use crate::config::TrainConfig;
use crate::dqn::Learner;
use crate::error::LearnError;
use crate::model::save as save_model;
use crate::native_policy::NativePolicy;
use crate::train::checkpoint::Kind;

/// What a training run reads, where it writes and what it runs on (`firefront train`'s options
/// less those of the command line itself).
#[derive(Debug, Clone)]
pub struct TrainOptions {
    /// Training config (TOML); every key is documented in [`crate::config`].
    pub config: PathBuf,
    /// Output directory, created if missing; the module documentation lists what it holds.
    pub out: PathBuf,
    /// Continue the run in `out` from its last checkpoint (the full one, or where it is
    /// missing the light one; see the module docs).
    pub resume: bool,
    /// Device name: `cpu`, `cuda`, `cuda:N` or `auto` (cuda when available), as [`parse_device`] reads it.
    pub device: String,
    /// Learner threads (`train.threads`: the replay sampling's renders, the native network's
    /// passes, libtorch's intra-op threads); `None` keeps the config's.
    pub threads: Option<usize>,
    /// Replaces `train.episodes` of the config (e.g. to extend a resumed run).
    pub episodes: Option<u64>,
    /// Replaces keys of `env.comm` of the config (SPEC §8).
    pub comm: firefront_sim::config::CommOverride,
    /// A scenario file (SPEC §10) applied over `env` of the config, its ranges drawn per
    /// episode; kept in the run directory as `scenario.toml`, which a resumed run reads.
    pub scenario: Option<PathBuf>,
}

/// How a run tells its caller how far it is: `firefront train` draws a progress bar with it.
/// Log lines go through `tracing` as well, whatever the implementation.
pub trait Progress {
    /// The run begins with `done` of its `total` episodes behind it (more than 0 when resumed).
    fn start(&mut self, done: u64, total: u64);
    /// Episode `done` of `total` has ended; `status` sums it up on one line (ε, score and its
    /// recent average, the latest validation All, throughput).
    fn episode(&mut self, done: u64, total: u64, status: &str);
    /// All episodes are done (not called when the run fails).
    fn finish(&mut self);
}

/// Reports nothing: runs from tests and programs that only want the output directory.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn start(&mut self, _done: u64, _total: u64) {}
    fn episode(&mut self, _done: u64, _total: u64, _status: &str) {}
    fn finish(&mut self) {}
}

/// Parses `cpu`, `cuda`, `cuda:N` or `auto`.
pub fn parse_device(name: &str) -> crate::error::Result<Device> {
    match name {
        "cpu" => Ok(Device::Cpu),
        "auto" => Ok(Device::cuda_if_available()),
        "cuda" | "gpu" if tch::Cuda::is_available() => Ok(Device::Cuda(0)),
        n if n.starts_with("cuda:") && tch::Cuda::is_available() => {
            let k: usize = n[5..].parse().map_err(|_| crate::error::LearnError::NoDevice(n.into()))?;
            if (k as i64) < tch::Cuda::device_count() {
                Ok(Device::Cuda(k))
            } else {
                Err(crate::error::LearnError::NoDevice(n.into()))
            }
        }
        n => Err(crate::error::LearnError::NoDevice(n.into())),
    }
}

/// Sets libtorch's intra-op thread count (≥ 1).
pub fn set_threads(n: usize) {
    tch::set_num_threads(n.max(1) as i32);
}

/// Seed of training episode `episode` of a run with `seed`: a mix of both, in the training range.
pub fn train_seed(seed: u64, episode: u64) -> u64 {
    let mut z = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ episode.wrapping_add(0x632b_e59b_d9b4_e019);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    TRAIN_SEEDS.start + z % (TRAIN_SEEDS.end - TRAIN_SEEDS.start)
}

/// Stream of an episode's team-size draw ([`team_size`]): one the simulator does not use.
const TEAM_SIZE_STREAM: u64 = 0x7ea3;

/// Which of a run's `sizes` team sizes ([`TrainConfig::team_sizes`]) the training episode of
/// `seed` plays: uniform, from the episode seed's own stream; the first with one size.
pub fn team_size(sizes: usize, seed: u64) -> usize {
    use rand::RngExt;
    if sizes <= 1 {
        return 0;
    }
    firefront_sim::seeds::stream(seed, TEAM_SIZE_STREAM).random_range(0..sizes)
}

/// The mean of validation summaries, field by field (of one summary: itself, exactly).
fn mean_summary(all: &[Summary]) -> Summary {
    let n = all.len() as f64;
    let mean = |f: fn(&Summary) -> f64| all.iter().map(f).sum::<f64>() / n;
    Summary {
        all: mean(|s| s.all),
        best: mean(|s| s.best),
        intermediate: mean(|s| s.intermediate),
        worst: mean(|s| s.worst),
    }
}

/// Validation episodes per task of [`validate_in_tasks`]: fixed, never the thread count.
const VALIDATION_TASK: usize = 2;

/// The scores of the first `episodes` validation seeds ([`play_seeds`]) with the episodes in tasks of [`VALIDATION_TASK`] consecutive seeds
/// on `pool`, each task in environments of its own, greedy by a [`NativePolicy`] of `model` (the
/// learner's networks, copied: [`Learner::greedy_copies`]). An episode is a function of its seed
/// and world and the copies act as the learner does, so the scores are those of one thread, bit for
/// bit, in seed order.
fn validate_in_tasks(
    pool: &rayon::ThreadPool,
    model: &std::sync::Arc<crate::native_policy::NativeModel>,
    worlds: &worlds::Worlds,
    episodes: usize,
    agents: usize,
) -> crate::error::Result<Vec<f64>> {
    use rayon::prelude::*;
    let tasks: Vec<std::ops::Range<usize>> =
        (0..episodes).step_by(VALIDATION_TASK).map(|k| k..(k + VALIDATION_TASK).min(episodes)).collect();
    let parts: Vec<crate::error::Result<Vec<f64>>> = pool.install(|| {
        tasks
            .into_par_iter()
            .map(|seeds| {
                let mut policy = NativePolicy::new(model.clone());
                play_seeds(worlds, seeds, agents, |env, obs, a| policy.act_recording(env, obs, a, None))
            })
            .collect()
    });
    let mut scores = Vec::with_capacity(episodes);
    for part in parts {
        scores.extend(part?);
    }
    Ok(scores)
}

/// The scores of validation seeds `VALIDATION_SEEDS.start + k`, `k` in `seeds`, with `agents`
/// UAVs, greedy by `act` (the training loop's: [`Learner::greedy`]), each seed in the world of
/// `worlds` that it draws ([`worlds::Worlds::pick`]; the one world without a mixture); a world's
/// environment is made when a seed first needs it.
pub fn play_seeds(
    worlds: &worlds::Worlds,
    seeds: std::ops::Range<usize>,
    agents: usize,
    mut act: impl FnMut(&Env, &Observations, &mut [usize]),
) -> crate::error::Result<Vec<f64>> {
    let mut envs: Vec<Option<Env>> = (0..worlds.envs.len()).map(|_| None).collect();
    let mut obs: Option<Observations> = None;
    let mut actions = vec![0usize; agents];
    let mut scores = Vec::with_capacity(seeds.len());
    for k in seeds {
        let seed = VALIDATION_SEEDS.start + k as u64;
        let w = worlds.pick(seed);
        let env = match &mut envs[w] {
            Some(env) => env,
            slot => slot.insert(worlds.env(w, agents)?),
        };
        // Every world of a run has the config's observation shape.
        let obs = obs.get_or_insert_with(|| Observations::new(env.observation_shape(), agents));
        env.reset(seed);
        while !env.is_over() {
            env.observe(obs)?;
            act(env, obs, &mut actions);
            env.step(&actions)?;
        }
        scores.push(env.score());
    }
    Ok(scores)
}

/// Stream of the seeds of the episodes that refill a run's replay memories after it resumed
/// from a light checkpoint ([`refill`]): training seeds that the run's own episodes do not take.
const REFILL_SEED_MIX: u64 = 0x5eed_0f11;

/// Refills the replay memories of `learner`, resumed from a light checkpoint after `episode`
/// episodes, to the frames `lens` they held then ([`crate::dqn::Learner::replay_lens`]): episodes
/// of the resumed policy ([`crate::dqn::Learner::refill_episode`]: its ε, no gradient step, no
/// frame counted) of seeds `train_seed(seed ^ REFILL_SEED_MIX, episode · 2^20 + k)`, each with
/// the team size and world its seed draws, until every memory holds what it held. Returns the
/// frames played.
fn refill(
    learner: &mut Learner,
    cfg: &TrainConfig,
    worlds: &worlds::Worlds,
    episode: u64,
    lens: &[u64],
    envs: &mut [Vec<(Env, Observations)>],
) -> anyhow::Result<u64> {
    let t0 = Instant::now();
    let mut played = 0u64;
    for k in 0u64.. {
        let short = learner.replay_lens().iter().zip(lens).any(|(now, then)| now < then);
        if !short {
            break;
        }
        let seed = train_seed(cfg.seed ^ REFILL_SEED_MIX, (episode << 20).wrapping_add(k));
        // The worlds of the resumed episode's point of the widening schedule, if any.
        let (env, obs) = &mut envs[team_size(envs.len(), seed)][worlds.pick_at(seed, episode)];
        learner.refill_episode(env, seed, obs)?;
        played += cfg.env.episode.length as u64;
    }
    tracing::info!(
        "replay memory refilled by the resumed policy: {played} frames ({} stored) in {:.0} s",
        lens.iter().sum::<u64>(),
        t0.elapsed().as_secs_f64()
    );
    Ok(played)
}

/// Checks that a resumed run uses the checkpoint's config (only the `[train]` table may change).
fn check_same_run(old: &TrainConfig, new: &TrainConfig) -> anyhow::Result<()> {
    let sections: [(&str, bool); 13] = [
        ("method", old.method == new.method),
        ("seed", old.seed == new.seed),
        // A scenario's draws are not in the checkpoint's config: they come from the run's own
        // scenario.toml (see `run_scenario`).
        ("env", old.env == firefront_sim::EnvConfig { draws: Default::default(), ..new.env.clone() }),
        ("network", old.network == new.network),
        ("mixer", old.mixer == new.mixer),
        // The backend may change: both compute the same algorithm and read the same checkpoint.
        ("dqn", crate::config::DqnConfig { backend: new.dqn.backend, ..old.dqn.clone() } == new.dqn),
        ("exploration", old.exploration == new.exploration),
        ("replay", old.replay == new.replay),
        ("act", old.act == new.act),
        ("demo", old.demo == new.demo),
        // One replay memory per team size: the checkpoint's memories are the old sizes'.
        ("train.team_sizes", old.team_sizes() == new.team_sizes()),
        // The worlds' frames are in the memories, their draws in the episodes still to come.
        ("train.scenarios", old.train.scenarios == new.train.scenarios),
        // The schedule's worlds are drawn by the episodes still to come.
        ("train.widen_episodes", old.train.widen_episodes == new.train.widen_episodes),
    ];
    for (name, same) in sections {
        if !same {
            bail!(
                "--resume: `{name}` in the config differs from the checkpoint's; only [train] may change when resuming"
            );
        }
    }
    Ok(())
}

/// The scenario of a run: `--scenario` for a new run (its text kept as `OUT/scenario.toml`);
/// on `--resume` the run's own, and a different `--scenario` is an error.
/// Returns the scenario and, for a new run, the text to keep (written once the config is valid).
type RunScenario = Option<(firefront_sim::scenario::Scenario, Option<String>)>;

fn run_scenario(args: &TrainOptions) -> anyhow::Result<RunScenario> {
    use firefront_sim::scenario::Scenario;
    let kept = args.out.join("scenario.toml");
    let read = |p: &Path| std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()));
    let name = |p: &Path| p.file_stem().map_or_else(|| "scenario".to_string(), |s| s.to_string_lossy().into_owned());
    if args.resume && kept.exists() {
        let text = read(&kept)?;
        if let Some(given) = &args.scenario
            && read(given)? != text
        {
            bail!("--resume: --scenario {} differs from the run's own {}", given.display(), kept.display());
        }
        return Ok(Some((Scenario::parse(&name(&kept), &text).map_err(LearnError::from_env)?, None)));
    }
    let Some(path) = &args.scenario else { return Ok(None) };
    if args.resume {
        bail!("--resume: the run in {} was trained without a scenario; --scenario cannot be added", args.out.display());
    }
    let text = read(path)?;
    let scenario = Scenario::parse(&name(path), &text).map_err(LearnError::from_env)?;
    Ok(Some((scenario, Some(text))))
}

/// Runs a whole training run, reporting each episode to `progress`.
pub fn train(args: &TrainOptions, progress: &mut dyn Progress) -> anyhow::Result<()> {
    let mut cfg = TrainConfig::load(&args.config)?;
    if let Some(e) = args.episodes {
        cfg.train.episodes = e;
    }
    if let Some(t) = args.threads {
        cfg.train.threads = t;
    }
    args.comm.apply(&mut cfg.env.comm);
    let out = &args.out;
    let scenario = run_scenario(args)?;
    if let Some((scenario, _)) = &scenario {
        cfg.env = scenario.apply(&cfg.env).map_err(LearnError::from_env)?;
    }
    cfg.validate()?;
    if scenario.is_some() && !cfg.train.scenarios.is_empty() {
        bail!(
            "--scenario: the config trains over train.scenarios already; name the scenario there (with a weight) instead"
        );
    }
    let worlds = if scenario.is_some() {
        worlds::Worlds::single(&cfg.env)
    } else {
        worlds::Worlds::of_run(&cfg, out, args.resume)?
    };
    if let Some((_, Some(text))) = &scenario {
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        if !checkpoint::exists(out) {
            let kept = out.join("scenario.toml");
            std::fs::write(&kept, text).with_context(|| format!("writing {}", kept.display()))?;
        }
    }
    let device = parse_device(&args.device)?;
    set_threads(cfg.train.threads);
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    // One writer per run directory, for the whole run (released when the process ends).
    let _lock = crate::train::lock::RunLock::acquire(out)?;
    let mut learner = Learner::new(&cfg, device)?;
    worlds.prepare(&mut learner);
    let (mut episode, mut best, mut wall_before) = (0u64, None, 0.0);
    // With a light checkpoint: the frames each replay memory held, to refill.
    let mut refill_to = None;
    if args.resume {
        let light = !checkpoint::exists(out) && checkpoint::exists_of(out, Kind::Light);
        let kind = if light { Kind::Light } else { Kind::Full };
        let (_, state) = checkpoint::read_state_of(out, kind).context("--resume")?;
        check_same_run(&checkpoint::config_of(&state)?, &cfg)?;
        let state =
            if light { checkpoint::load_light(out, &mut learner)? } else { checkpoint::load(out, &mut learner)? };
        if light {
            tracing::warn!(
                "{} has no full checkpoint: resuming from {}/ (networks, optimiser, counters and generators, no replay memory); the replay memory is refilled by the resumed policy, so the run does not continue bit for bit as it would have",
                out.display(),
                Kind::Light.dir_name()
            );
            refill_to = Some(state.replay_lens.clone());
        }
        episode = state.episode;
        best = state.best_validation;
        wall_before = state.wall_seconds;
        log::truncate(&out.join("train.csv"), episode)?;
        tracing::info!(
            "resumed {} at episode {episode} ({} frames, {} gradient steps)",
            out.display(),
            learner.frames,
            learner.grad_steps
        );
    } else if checkpoint::exists(out) || checkpoint::exists_of(out, Kind::Light) {
        bail!("{} already holds a training run: pass --resume to continue it, or choose another --out", out.display());
    } else if let Some(from) = &cfg.train.init_from {
        crate::train::curriculum::init_from(&mut learner, from)
            .with_context(|| format!("train.init_from = {}", from.display()))?;
        tracing::info!("agent network(s) start from the model {} (train.init_from)", from.display());
    }
    if !args.resume {
        worlds::Worlds::keep(&cfg, out)?;
    }
    if worlds.is_mixture() {
        tracing::info!("training over {} worlds: {}", worlds.names.len(), worlds.names.join(", "));
    }
    if let Some(teacher) = learner.teacher() {
        let d = &cfg.distill;
        let decay = match d.decay_steps {
            0 => "constant".to_string(),
            n => format!("falling to 0 over {n} gradient steps"),
        };
        tracing::info!("distilling the teacher {teacher}: distill.weight {} ({decay})", d.weight);
    }
    crate::atomic::write_atomic(&out.join("config.toml"), cfg.to_toml().as_bytes())?;
    let mut logs = log::Log::open(out, args.resume)?;

    tracing::info!(
        "training {} with {} UAVs on {:?} ({:?} backend): {} episodes, {} parameters, replay {} team transitions ({:.0} B each, {:.0} MiB; render cache {})",
        cfg.method.name(),
        cfg.env.uav.agents,
        device,
        cfg.backend_on(device)?,
        cfg.train.episodes,
        learner.parameter_count(),
        cfg.replay.capacity,
        learner.replay_bytes_per_transition(),
        learner.replay_bytes() as f64 / (1 << 20) as f64,
        match learner.replay_cache_bytes() {
            0 => "off".to_string(),
            b => format!("up to {:.0} MiB", b as f64 / (1 << 20) as f64),
        }
    );
    progress.start(episode, cfg.train.episodes);

    // One environment per team size and world of the run; episode `e` plays that of its
    // seed's team size and world.
    let sizes = cfg.team_sizes();
    let mut envs = Vec::with_capacity(sizes.len());
    for &n in &sizes {
        let mut per_world = Vec::with_capacity(worlds.envs.len());
        for k in 0..worlds.envs.len() {
            let env = worlds.env(k, n)?;
            let obs = Observations::new(env.observation_shape(), env.agents());
            per_world.push((env, obs));
        }
        envs.push(per_world);
    }
    // Validation: the run's worlds, and with a mixture the config's own world beside them.
    let nominal = worlds::Worlds::single(&cfg.env);
    let val_worlds: Vec<&worlds::Worlds> = if worlds.is_mixture() { vec![&worlds, &nominal] } else { vec![&worlds] };
    // Resumed from a light checkpoint: episodes of the resumed policy refill the replay.
    let mut refill_frames = match &refill_to {
        Some(lens) => refill(&mut learner, &cfg, &worlds, episode, lens, &mut envs)?,
        None => 0,
    };
    let start = Instant::now();
    let mut recent: std::collections::VecDeque<f64> = std::collections::VecDeque::new();
    let mut last_val = f64::NAN;
    while episode < cfg.train.episodes {
        let seed = train_seed(cfg.seed, episode);
        let t0 = Instant::now();
        let (env, obs) = &mut envs[team_size(sizes.len(), seed)][worlds.pick_at(seed, episode)];
        let stats = learner.play_episode(env, seed, obs)?;
        let dt = t0.elapsed().as_secs_f64().max(1e-9);
        episode += 1;
        let steps = cfg.env.episode.length as f64;
        let (sps, gps) = (steps / dt, stats.grad_steps as f64 / dt);
        // The learner's own episodes: a demonstration scores the heuristic's.
        if !stats.demonstration {
            recent.push_back(stats.score);
        }
        if recent.len() > 50 {
            recent.pop_front();
        }
        let recent_mean = recent.iter().sum::<f64>() / recent.len() as f64;

        let (mut val, mut val_sizes) = (None, Vec::new());
        if cfg.train.eval_every > 0 && (episode % cfg.train.eval_every == 0 || episode == cfg.train.episodes) {
            // Each validation team size's summary (with a mixture the mean of the mixture's
            // and the config's own world's), and their mean.
            let mut per_size = Vec::new();
            // With several threads and native networks, the episodes in parallel on copies of
            // the networks (the same scores).
            let copies = learner.greedy_copies();
            for n in cfg.eval_sizes() {
                let mut per_world = Vec::with_capacity(val_worlds.len());
                for w in &val_worlds {
                    let episodes = cfg.train.eval_episodes;
                    let scores = match &copies {
                        Some((pool, model)) => validate_in_tasks(pool, model, w, episodes, n)?,
                        None => play_seeds(w, 0..episodes, n, |env, obs, a| learner.greedy(env, obs, a))?,
                    };
                    per_world.push(summarize(&scores));
                }
                if worlds.is_mixture() {
                    tracing::info!(
                        "episode {episode}: validation with {n} UAVs: mixture All {:.4}, env All {:.4}",
                        per_world[0].all,
                        per_world[1].all
                    );
                }
                per_size.push((n, mean_summary(&per_world)));
            }
            let summaries: Vec<Summary> = per_size.iter().map(|(_, s)| *s).collect();
            let s = mean_summary(&summaries);
            val_sizes = per_size.iter().map(|(n, s)| (*n, s.all)).collect();
            last_val = s.all;
            if best.is_none_or(|b| s.all < b) {
                best = Some(s.all);
                save_model(&out.join("best-model"), &cfg, &learner.model_variables())?;
            }
            let sizes_text: Vec<String> = per_size.iter().map(|(n, s)| format!("{n} UAVs {:.4}", s.all)).collect();
            tracing::info!(
                "episode {episode}: validation All {:.4} (best {:.4}) with {}; recent training score {recent_mean:.4}, ε {:.3}, {:.0} frames, {} gradient steps",
                s.all,
                best.unwrap_or(f64::NAN),
                sizes_text.join(", "),
                stats.epsilon,
                learner.frames as f64,
                learner.grad_steps
            );
            val = Some(s);
        }
        let wall = wall_before + start.elapsed().as_secs_f64();
        let row = log::Row {
            episode,
            seed,
            frames: learner.frames,
            grad_steps: learner.grad_steps,
            wall_s: wall,
            epsilon: stats.epsilon,
            score: stats.score,
            team_return: stats.team_return,
            loss: stats.loss,
            q_mean: stats.q_mean,
            env_steps_per_s: sps,
            grad_steps_per_s: gps,
            validation: val,
            demonstration: stats.demonstration,
            refill_frames: std::mem::take(&mut refill_frames),
        };
        logs.write(&row, &val_sizes)?;
        progress.episode(
            episode,
            cfg.train.episodes,
            &format!(
                "ε {:.3} score {:.3} (avg50 {recent_mean:.3}) val {:.3} | {sps:.0} steps/s {gps:.1} grad/s",
                stats.epsilon, stats.score, last_val
            ),
        );
        if episode % cfg.train.checkpoint_every == 0 || episode == cfg.train.episodes {
            logs.flush()?;
            save_model(&out.join("model"), &cfg, &learner.model_variables())?;
            checkpoint::save(out, &learner, episode, best, wall)?;
            tracing::debug!("checkpoint at episode {episode}");
        }
    }
    progress.finish();
    logs.flush()?;
    tracing::info!(
        "done: {episode} episodes, {} frames, {} gradient steps in {:.0} s; best validation {:.4}; model in {}",
        learner.frames,
        learner.grad_steps,
        wall_before + start.elapsed().as_secs_f64(),
        best.unwrap_or(f64::NAN),
        out.join("model").display()
    );
    Ok(())
}

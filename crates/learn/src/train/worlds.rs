//! The worlds a run trains in: one (the config's `env`, or it with `--scenario`), or a weighted
//! mixture of scenario files (`train.scenarios`, SPEC §10, ours), one drawn per episode.
//!
//! Each scenario applies over the config's `env` ([`Scenario::apply`]), so every world keeps the
//! run's UAV type, grid, observation and episode: one network and one replay memory per team
//! size serve all of them. An episode's world is drawn from the episode seed's own stream
//! ([`WORLD_STREAM`]) by the weights (early in a run with `train.widen_episodes`, by the
//! widening schedule's: [`Worlds::pick_at`]), then its ranges from the same seed as the
//! environment draws them at reset; so a resumed run plays the same worlds, and a validation
//! seed always the same world. The files are kept in the run directory (`OUT/worlds/`), which `--resume`
//! reads: a changed file is an error, as a changed `train.scenarios` is.
//!
//! Where some worlds restrict communication (SPEC §8) and others do not, the replay memories
//! keep per-UAV maps for all and render each frame as its world did
//! ([`Worlds::prepare`], [`crate::replay::ReplayMemory::keep_own_maps`]); where some have position error, they keep
//! the believed poses ([`crate::replay::ReplayMemory::keep_believed_poses`]); where some launch
//! or lose UAVs, who is present at each frame ([`crate::replay::ReplayMemory::keep_presence`]).

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use firefront_sim::EnvConfig;
use firefront_sim::scenario::Scenario;

use crate::config::TrainConfig;
use crate::error::LearnError;

/// Stream of an episode's world draw: one the simulator and the team-size draw do not use.
pub const WORLD_STREAM: u64 = 0x3e1d;

/// The worlds of a run and their weights. See the module docs.
#[derive(Debug, Clone)]
pub struct Worlds {
    /// Each world's name (its scenario file's stem; `env` for the config's own world).
    pub names: Vec<String>,
    /// Each world's environment config, its ranges as [`firefront_sim::config::Draws`].
    pub envs: Vec<EnvConfig>,
    /// Cumulative normalised weights, the last exactly 1.
    cumulative: Vec<f64>,
    /// The weights as given (`train.scenarios`), for the widening schedule.
    weights: Vec<f64>,
    /// `train.widen_episodes`: the training episodes over which the worlds after the first
    /// reach their weights (0: none, every world at its weight from the start).
    widen: u64,
}

impl Worlds {
    /// The one world `env`.
    pub fn single(env: &EnvConfig) -> Self {
        Self { names: vec!["env".into()], envs: vec![env.clone()], cumulative: vec![1.0], weights: vec![1.0], widen: 0 }
    }

    /// Whether the run has several worlds (`train.scenarios`).
    pub fn is_mixture(&self) -> bool {
        self.envs.len() > 1
    }

    /// Which world the episode of `seed` plays: by the weights, from the seed's own stream; the
    /// only one without a mixture (no draw).
    pub fn pick(&self, seed: u64) -> usize {
        self.pick_by(seed, &self.cumulative)
    }

    /// Which world the training episode of `seed`, the run's episode `episode` (from 0), plays:
    /// [`Worlds::pick`] by the weights of the widening schedule (`train.widen_episodes`, the
    /// config's doc): the same draw from the same stream, the worlds after the first weighted by
    /// `min(1, episode / widen)`; exactly [`Worlds::pick`] without a schedule or once it is over.
    pub fn pick_at(&self, seed: u64, episode: u64) -> usize {
        if self.widen == 0 || episode >= self.widen {
            return self.pick(seed);
        }
        let s = episode as f64 / self.widen as f64;
        let widened: Vec<f64> = self.weights.iter().enumerate().map(|(k, &w)| if k == 0 { w } else { w * s }).collect();
        self.pick_by(seed, &cumulative(&widened))
    }

    /// The world whose interval of `cumulative` holds the seed's uniform draw.
    fn pick_by(&self, seed: u64, cumulative: &[f64]) -> usize {
        use rand::RngExt;
        if self.envs.len() <= 1 {
            return 0;
        }
        let u: f64 = firefront_sim::seeds::stream(seed, WORLD_STREAM).random();
        cumulative.iter().position(|&c| u < c).unwrap_or(self.envs.len() - 1)
    }

    /// Whether any world restricts communication in some episodes (SPEC §8), drawn or not.
    pub fn restricts_any(&self) -> bool {
        self.envs.iter().any(|e| !e.comm.is_full() || e.draws.0.iter().any(|d| d.key.starts_with("comm.")))
    }

    /// Whether any world has position error in some episodes (SPEC §10), drawn or not.
    pub fn localises_any(&self) -> bool {
        self.envs
            .iter()
            .any(|e| !e.localisation.is_exact() || e.draws.0.iter().any(|d| d.key.starts_with("localisation.")))
    }

    /// Whether UAVs come and go in any world in some episodes (SPEC §10: launches, losses),
    /// drawn or not.
    pub fn changes_any(&self) -> bool {
        self.envs.iter().any(|e| {
            firefront_sim::roster::Roster::changes(&e.start, e.uav.loss_rate, e.uav.agents)
                || e.draws.0.iter().any(|d| d.key.starts_with("start.") || d.key == "uav.loss_rate")
        })
    }

    /// Makes every replay memory of `learner` keep what any world needs (per-UAV maps, believed
    /// poses, presence); before the first episode.
    pub fn prepare(&self, learner: &mut crate::dqn::Learner) {
        for replay in learner.units.iter_mut().flat_map(|u| &mut u.replays) {
            if self.restricts_any() {
                replay.keep_own_maps();
            }
            if self.localises_any() {
                replay.keep_believed_poses();
            }
            if self.changes_any() {
                replay.keep_presence();
            }
        }
    }

    /// World `k`'s environment with `agents` UAVs.
    pub fn env(&self, k: usize, agents: usize) -> crate::error::Result<firefront_sim::Env> {
        let mut cfg = self.envs[k].clone();
        cfg.uav.agents = agents;
        Ok(firefront_sim::Env::new(cfg)?)
    }

    /// The worlds of `cfg.train.scenarios` for the run in `out`: the files named there on a new
    /// run (kept in `OUT/worlds/`), the kept ones on `--resume` (a named file that now differs
    /// is an error). Each checked as a training config of its own (`cfg` with its `env`).
    pub fn of_run(cfg: &TrainConfig, out: &Path, resume: bool) -> anyhow::Result<Self> {
        let shares = &cfg.train.scenarios;
        if shares.is_empty() {
            return Ok(Self::single(&cfg.env));
        }
        let dir = out.join("worlds");
        let (mut names, mut envs, mut weights) = (Vec::new(), Vec::new(), Vec::new());
        for (k, share) in shares.iter().enumerate() {
            let name = share.file.file_stem().map_or_else(|| format!("world{k}"), |s| s.to_string_lossy().into_owned());
            let kept = dir.join(kept_name(k, &share.file));
            let text = if resume && kept.is_file() {
                let text = read(&kept)?;
                if share.file.is_file() && read(&share.file)? != text {
                    bail!(
                        "--resume: train.scenarios file {} differs from the one the run trained on ({}); a run's worlds cannot change",
                        share.file.display(),
                        kept.display()
                    );
                }
                text
            } else {
                read(&share.file).with_context(|| format!("train.scenarios[{k}]"))?
            };
            let scenario = Scenario::parse(&name, &text).map_err(LearnError::from_env)?;
            let env = scenario.apply(&cfg.env).map_err(LearnError::from_env)?;
            check_same_shapes(&cfg.env, &env).map_err(|key| {
                LearnError::config(
                    "train.scenarios",
                    format!(
                        "{}: sets env.{key}, which every world of a run shares (one network, one replay memory)",
                        share.file.display()
                    ),
                )
            })?;
            TrainConfig { env: env.clone(), ..cfg.clone() }
                .validate()
                .with_context(|| format!("train.scenarios: the world of {}", share.file.display()))?;
            names.push(name);
            envs.push(env);
            weights.push(share.weight);
        }
        Ok(Self { names, envs, cumulative: cumulative(&weights), weights, widen: cfg.train.widen_episodes })
    }

    /// Keeps the text of every file of `cfg.train.scenarios` in `out/worlds/` (a new run only;
    /// a resumed run has them).
    pub fn keep(cfg: &TrainConfig, out: &Path) -> anyhow::Result<()> {
        if cfg.train.scenarios.is_empty() {
            return Ok(());
        }
        let dir = out.join("worlds");
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        for (k, share) in cfg.train.scenarios.iter().enumerate() {
            let kept = dir.join(kept_name(k, &share.file));
            let text = read(&share.file)?;
            crate::atomic::write_atomic(&kept, text.as_bytes())?;
        }
        Ok(())
    }
}

/// The cumulative normalised `weights` (positive), the last exactly 1.
fn cumulative(weights: &[f64]) -> Vec<f64> {
    let total: f64 = weights.iter().sum();
    let mut acc = 0.0;
    let mut out: Vec<f64> = weights
        .iter()
        .map(|w| {
            acc += w / total;
            acc
        })
        .collect();
    if let Some(last) = out.last_mut() {
        *last = 1.0;
    }
    out
}

/// The name of world `k`'s kept file: its index and its file's name (two worlds may share a stem).
fn kept_name(k: usize, file: &Path) -> PathBuf {
    let name = file.file_name().map_or_else(|| "scenario.toml".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from(format!("{k:02}-{name}"))
}

fn read(p: &Path) -> anyhow::Result<String> {
    std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))
}

/// The first key that fixes a shape the run's worlds share (grid, UAV type and team, sensor
/// footprint, observation, episode) on which `world` differs from `base`.
fn check_same_shapes(base: &EnvConfig, world: &EnvConfig) -> Result<(), &'static str> {
    let same = [
        ("fire.height", base.fire.height == world.fire.height),
        ("fire.width", base.fire.width == world.fire.width),
        ("uav.kind", base.uav.kind == world.uav.kind),
        ("uav.agents", base.uav.agents == world.uav.agents),
        ("sensor.d_sight", base.sensor.d_sight == world.sensor.d_sight),
        ("observation", base.observation == world.observation),
        ("episode", base.episode == world.episode),
    ];
    match same.iter().find(|(_, s)| !s) {
        Some((key, _)) => Err(key),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mixture(weights: &[f64]) -> Worlds {
        Worlds {
            names: (0..weights.len()).map(|k| format!("w{k}")).collect(),
            envs: vec![EnvConfig::default(); weights.len()],
            cumulative: cumulative(weights),
            weights: weights.to_vec(),
            widen: 0,
        }
    }

    #[test]
    fn a_widening_schedule_starts_in_the_first_world_and_ends_in_the_mixture() {
        let w = Worlds { widen: 100, ..mixture(&[1.0, 1.0, 2.0]) };
        // Episode 0: the first world alone; from episode 100 on: the mixture's own draw.
        assert!((0..500u64).all(|s| w.pick_at(s, 0) == 0));
        assert!((0..500u64).all(|s| w.pick_at(s, 100) == w.pick(s) && w.pick_at(s, 7000) == w.pick(s)));
        assert!((0..500u64).any(|s| w.pick(s) != 0));
        // Halfway: weights 1, 0.5, 1, so the first world gets 1 / 2.5 = 40 % of the episodes.
        let first = (0..5000u64).filter(|&s| w.pick_at(s, 50) == 0).count();
        assert!((1850..2150).contains(&first), "{first} of 5000 at 40 %");
        // At episode 30: weights 1, 0.3, 0.6, so the first world gets 1 / 1.9 ≈ 53 %.
        let first = (0..5000u64).filter(|&s| w.pick_at(s, 30) == 0).count();
        assert!((2480..2780).contains(&first), "{first} of 5000 at 53 %");
        // No schedule: the mixture's draw.
        assert!((0..500u64).all(|s| mixture(&[1.0, 1.0, 2.0]).pick_at(s, 3) == w.pick(s)));
    }

    #[test]
    fn worlds_are_drawn_by_weight_from_the_seed_alone() {
        let w = mixture(&[1.0, 3.0]);
        let ones = (0..4000u64).filter(|&s| w.pick(s) == 1).count();
        assert!((2800..3200).contains(&ones), "{ones} of 4000 at weight 3/4");
        assert!((0..100).all(|s| w.pick(s) == w.pick(s)));
        // Independent of the team-size draw's stream: not the same sequence.
        let sizes: Vec<usize> = (0..64).map(|s| crate::train::team_size(2, s)).collect();
        let worlds: Vec<usize> = (0..64).map(|s| mixture(&[1.0, 1.0]).pick(s)).collect();
        assert_ne!(sizes, worlds);
        assert_eq!(Worlds::single(&EnvConfig::default()).pick(7), 0);
    }
}

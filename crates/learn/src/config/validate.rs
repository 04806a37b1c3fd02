//! Cross-field validation of a training config: every value in range, the sections consistent
//! with each other and with the method (SPEC §6–§10), each error naming the key. The parser
//! ([`super::TrainConfig::from_toml_str`]) calls [`TrainConfig::validate`], so a loaded config
//! is a valid one.

use super::*;
use crate::error::{LearnError, Result};
use crate::method::Method;

fn check(ok: bool, key: &str, why: impl Into<String>) -> Result<()> {
    if ok { Ok(()) } else { Err(LearnError::config(key, why)) }
}

fn unit(v: f64, key: &str) -> Result<()> {
    check(v.is_finite() && (0.0..=1.0).contains(&v), key, format!("must be in [0, 1], got {v}"))
}

/// `v` in `[lo, hi]` (a count or a size).
fn within(v: usize, lo: usize, hi: usize, key: &str) -> Result<()> {
    check((lo..=hi).contains(&v), key, format!("must be in [{lo}, {hi}], got {v}"))
}

/// `v` in `[0, 1)` (a discount, an Adam β).
fn below_one(v: f64, key: &str) -> Result<()> {
    check(v.is_finite() && (0.0..1.0).contains(&v), key, format!("must be in [0, 1), got {v}"))
}

/// `v` finite and at least 0 (a margin, a weight).
fn non_negative(v: f64, key: &str) -> Result<()> {
    check(v.is_finite() && v >= 0.0, key, format!("must be ≥ 0, got {v}"))
}

/// `v` finite and above 0 (a step size, a scale).
fn positive(v: f64, key: &str) -> Result<()> {
    check(v.is_finite() && v > 0.0, key, format!("must be > 0, got {v}"))
}

impl TrainConfig {
    /// Checks every value; the error names the offending key.
    pub fn validate(&self) -> Result<()> {
        self.env.validate().map_err(|e| match e {
            firefront_sim::ConfigError::Invalid { key, why } => LearnError::config(format!("env.{key}"), why),
            firefront_sim::ConfigError::Scenario { file, why } => {
                LearnError::config("env", format!("scenario {file}: {why}"))
            }
        })?;
        self.method.check_env(&self.env)?;
        check_learnable_world(&self.env, self.method)?;

        let n = &self.network;
        check(n.conv_channels.iter().all(|&c| c <= 1024), "network.conv_channels", "each at most 1024")?;
        check(n.vector_layers.iter().all(|&c| c <= 4096), "network.vector_layers", "each at most 4096")?;
        check(n.head_layers.iter().all(|&c| c <= 8192), "network.head_layers", "each at most 8192")?;
        check(n.kernel <= 15, "network.kernel", format!("at most 15, got {}", n.kernel))?;
        check(n.pool <= 8, "network.pool", format!("at most 8, got {}", n.pool))?;
        check(n.team_layers.iter().all(|&c| c <= 1024), "network.team_layers", "each at most 1024")?;
        if n.teammates.embeds() {
            let parts = self.method.parts();
            check(
                !parts.trains_alone && parts.agents != crate::method::Agents::Joint,
                "network.teammates",
                format!(
                    "\"{}\" embeds each teammate in a per-UAV network (VDN, QMIX, INDI); {} has none \
                     (MSTA trains alone, JOINT reads the joint observation)",
                    n.teammates.name(),
                    self.method.name()
                ),
            )?;
        }
        // Before the parameter count, which lays out QMIX's mixer (found by the fuzzer: an
        // unchecked mixer.embed overflowed it).
        let m = &self.mixer;
        within(m.embed, 1, 1024, "mixer.embed")?;
        within(m.hyper_hidden, 1, 4096, "mixer.hyper_hidden")?;
        within(m.state_pool, 1, 64, "mixer.state_pool")?;
        // Found by tests/fuzz_loaders.rs: a model's config.toml asking for a network of 10¹³
        // parameters made libtorch's allocation fail inside QNetwork::new, a panic. The
        // structural checks (odd kernel, blocks that leave a feature map, …) are the
        // description's ([`crate::net::arch::Arch::new`]).
        let params = self.parameter_count()?;
        check(
            params <= MAX_PARAMETERS,
            "network",
            format!(
                "the network would have {params} parameters, more than {MAX_PARAMETERS}: use fewer or narrower layers, more pooling or a smaller env.observation.size"
            ),
        )?;

        let d = &self.dqn;
        below_one(d.gamma, "dqn.gamma")?;
        within(d.n_step, 1, 320, "dqn.n_step")?;
        check(
            d.learning_rate.is_finite() && d.learning_rate > 0.0 && d.learning_rate < 1.0,
            "dqn.learning_rate",
            format!("must be in (0, 1), got {}", d.learning_rate),
        )?;
        below_one(d.adam_beta1, "dqn.adam_beta1")?;
        below_one(d.adam_beta2, "dqn.adam_beta2")?;
        positive(d.adam_eps, "dqn.adam_eps")?;
        within(d.batch_size, 2, 65_536, "dqn.batch_size")?;
        check(d.target_update_every >= 1, "dqn.target_update_every", "must be ≥ 1")?;
        check(
            d.replay_ratio.is_finite() && d.replay_ratio > 0.0 && d.replay_ratio <= 64.0,
            "dqn.replay_ratio",
            format!("must be in (0, 64], got {}", d.replay_ratio),
        )?;
        check(d.warmup_steps <= 100_000_000, "dqn.warmup_steps", "at most 100 000 000")?;
        positive(d.huber_delta, "dqn.huber_delta")?;
        positive(d.reward_scale, "dqn.reward_scale")?;
        check(
            d.grad_clip_norm.is_finite() && d.grad_clip_norm >= 0.0,
            "dqn.grad_clip_norm",
            "must be ≥ 0 (0 disables)",
        )?;

        let x = &self.exploration;
        unit(x.start, "exploration.start")?;
        unit(x.mid, "exploration.mid")?;
        unit(x.end, "exploration.end")?;
        unit(x.heuristic, "exploration.heuristic")?;
        check(x.hold_frames <= x.mid_frames, "exploration.hold_frames", "must be ≤ exploration.mid_frames")?;
        check(x.mid_frames <= x.end_frames, "exploration.mid_frames", "must be ≤ exploration.end_frames")?;

        if let Some(r) = self.act.spread {
            check(self.method != Method::Joint, "act.spread", "JOINT's joint argmax is one decision: leave it unset")?;
            check(r <= 1000, "act.spread", format!("at most 1000 cells, got {r}"))?;
        }

        let demo = &self.demo;
        unit(demo.share, "demo.share")?;
        non_negative(demo.margin, "demo.margin")?;
        non_negative(demo.weight, "demo.weight")?;
        let sizes = self.team_sizes();
        check(
            demo.sizes.iter().all(|n| sizes.contains(n)),
            "demo.sizes",
            format!("each must be one of the run's team sizes {sizes:?}, got {:?}", demo.sizes),
        )?;

        let ds = &self.distill;
        non_negative(ds.weight, "distill.weight")?;
        check(ds.decay_steps <= 1_000_000_000, "distill.decay_steps", "at most 1 000 000 000")?;
        // Without a teacher there is no pull to restrict: say so rather than train as if it held.
        check(
            ds.teacher.is_some() || !ds.linked_only,
            "distill.linked_only",
            "restricts the teacher's pull: set distill.teacher, or leave it unset",
        )?;
        if ds.teacher.is_some() {
            check(
                matches!(self.method, Method::Msta | Method::Vdn | Method::Qmix),
                "distill.teacher",
                format!(
                    "distillation needs one network shared by the UAVs (MSTA, VDN, QMIX), not {}",
                    self.method.name()
                ),
            )?;
        }

        let r = &self.replay;
        check(
            r.capacity >= d.batch_size,
            "replay.capacity",
            format!("must hold at least one batch ({})", d.batch_size),
        )?;
        check(r.capacity <= 100_000_000, "replay.capacity", "at most 100 000 000")?;
        within(r.keyframe_every, 1, 1024, "replay.keyframe_every")?;

        let t = &self.train;
        check(t.episodes >= 1, "train.episodes", "at least one episode")?;
        check(
            t.eval_every == 0 || t.eval_episodes >= 1,
            "train.eval_episodes",
            "at least one episode when validating",
        )?;
        within(t.eval_agents, 1, 64, "train.eval_agents")?;
        check(
            t.eval_sizes.iter().all(|n| (1..=64).contains(n)),
            "train.eval_sizes",
            format!("each must be in [1, 64], got {:?}", t.eval_sizes),
        )?;
        check(
            t.team_sizes.iter().all(|n| (1..=16).contains(n)),
            "train.team_sizes",
            format!("each must be in [1, 16], got {:?}", t.team_sizes),
        )?;
        if !t.team_sizes.is_empty() {
            check(
                (self.method == Method::Vdn || (self.method == Method::Qmix && self.mixer.per_agent))
                    && self.network.teammates.embeds(),
                "train.team_sizes",
                format!(
                    "a team-size curriculum needs one network and one mixer for every team size: method = \"vdn\" \
                     (or \"qmix\" with mixer.per_agent) with network.teammates = \"deep-sets\" or \"attention\" (got {} with \"{}\")",
                    self.method.name(),
                    self.network.teammates.name()
                ),
            )?;
        }
        check(t.scenarios.len() <= 64, "train.scenarios", format!("at most 64 worlds, got {}", t.scenarios.len()))?;
        for (k, share) in t.scenarios.iter().enumerate() {
            check(
                share.weight.is_finite() && share.weight > 0.0 && share.weight <= 1e6,
                "train.scenarios",
                format!("[{k}] ({}): weight must be in (0, 1e6], got {}", share.file.display(), share.weight),
            )?;
        }
        check(
            t.widen_episodes == 0 || t.scenarios.len() >= 2,
            "train.widen_episodes",
            format!(
                "widens train.scenarios from its first world to the others, so it needs at least two worlds (got {})",
                t.scenarios.len()
            ),
        )?;
        check(t.checkpoint_every >= 1, "train.checkpoint_every", "must be ≥ 1")?;
        check(t.threads <= 256, "train.threads", "at most 256")?;
        if !self.method.parts().any_team_size {
            check(
                t.eval_sizes.iter().all(|&n| n == self.env.uav.agents),
                "train.eval_sizes",
                format!(
                    "a {} model serves only the team it is trained with: each must equal env.uav.agents = {}",
                    self.method.name(),
                    self.env.uav.agents
                ),
            )?;
            check(
                t.eval_agents == self.env.uav.agents,
                "train.eval_agents",
                format!(
                    "a {} model serves only the team it is trained with: must equal env.uav.agents = {}, got {}",
                    self.method.name(),
                    self.env.uav.agents,
                    t.eval_agents
                ),
            )?;
        }
        if t.init_from.is_some() {
            check(
                !self.method.parts().trains_alone && self.method != Method::Joint,
                "train.init_from",
                format!(
                    "starts the per-UAV network(s) of vdn, qmix or indi from an MSTA model; {} has {}",
                    self.method.name(),
                    if self.method == Method::Joint {
                        "one network over the joint observation"
                    } else {
                        "nothing to start from"
                    }
                ),
            )?;
        }
        check(
            t.init_scale.is_finite() && t.init_scale > 0.0 && t.init_scale <= 1e3,
            "train.init_scale",
            format!("must be in (0, 1000], got {}", t.init_scale),
        )?;
        check(
            t.init_scale == 1.0 || t.init_from.is_some(),
            "train.init_scale",
            "scales the network loaded by train.init_from; set train.init_from too (or leave init_scale out)",
        )?;
        check(
            !(d.backend == Backend::Native && t.freeze_batch_norm),
            "dqn.backend",
            "\"native\" trains batch norm in training mode only; train.freeze_batch_norm needs backend = \"tch\"",
        )?;
        Ok(())
    }
    /// The backend that computes this run's networks on `device`: `dqn.backend`, with `"auto"`
    /// resolved (native on the CPU unless `train.freeze_batch_norm` asks for libtorch, libtorch
    /// on CUDA); `Err` for `"native"` on a CUDA device.
    #[cfg(feature = "torch")]
    pub fn backend_on(&self, device: tch::Device) -> Result<Backend> {
        let cpu = device == tch::Device::Cpu;
        match self.dqn.backend {
            Backend::Native if !cpu => Err(LearnError::config(
                "dqn.backend",
                format!(
                    "\"native\" computes on the CPU; training on {device:?} needs backend = \"tch\" (or --device cpu)"
                ),
            )),
            Backend::Auto if cpu && !self.train.freeze_batch_norm => Ok(Backend::Native),
            Backend::Auto => Ok(Backend::Tch),
            b => Ok(b),
        }
    }
}

/// The sources of SPEC §10 that training cannot use yet: the replay memory stores belief bits,
/// not the `bayes` rule's log-odds; and where UAVs come and go (launches, losses) only the
/// methods that mix a team's values can leave the absent ones out (VDN, QMIX), not a UAV
/// trained alone (MSTA) nor INDI's per-UAV learners (JOINT refuses such a world anyway).
/// Training in such a world is refused naming the key; deployment and evaluation there work.
fn check_learnable_world(env: &firefront_sim::EnvConfig, method: Method) -> Result<()> {
    let refuse = |key: &str, why: &str| {
        Err(LearnError::config(format!("env.{key}"), format!("training here is not supported yet: {why}")))
    };
    if !env.sensor.belief.is_last() {
        return refuse("sensor.belief", "the replay memory stores belief bits, not the bayes rule's log-odds");
    }
    // A scenario's range counts by its high end: some of its episodes lose or launch UAVs.
    let drawn = |key: &str| env.draws.0.iter().any(|d| d.key == key && d.hi > 0.0);
    let changing =
        firefront_sim::roster::Roster::changing_key(&env.start, env.uav.loss_rate, env.uav.agents).or_else(|| {
            if drawn("uav.loss_rate") {
                Some("uav.loss_rate")
            } else if drawn("start.launch_interval") && env.uav.agents > 1 {
                Some("start.launch_interval")
            } else {
                None
            }
        });
    if let Some(key) = changing
        && !matches!(method, Method::Vdn | Method::Qmix)
    {
        return refuse(
            key,
            &format!(
                "UAVs come and go here, which only VDN and QMIX can train with (their mix leaves the absent out); not {}",
                method.name()
            ),
        );
    }
    Ok(())
}

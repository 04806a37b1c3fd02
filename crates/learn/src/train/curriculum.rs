//! Curriculum (paper §VIII, ours): a team method's agent network(s) start from a trained MSTA
//! model instead of a random initialisation (`train.init_from`), single UAV → team.
//!
//! The team network's vector input is the MSTA network's followed by the other UAVs' part
//! ([`crate::net::features`]), so every variable is either the same shape and copied, or longer in
//! its input dimension: the vector batch-norm's statistics and affine parameters are copied for
//! the MSTA inputs and keep their identity initialisation for the new ones, and the first layer
//! that reads the vector gets the MSTA columns and **zero** columns for the new inputs. A
//! teammate embedding ([`crate::config::Teammates::DeepSets`]) keeps its random initialisation,
//! and the head's columns that read its pooled features are zero in the same way. Its
//! first Q-values, on any observation, are therefore the MSTA network's; training then learns
//! what the new inputs are worth. `train.init_scale` then multiplies the output layer, so every
//! Q-value, by one positive factor (the greedy actions stay the MSTA network's): an MSTA value
//! is one UAV's return, and VDN's sum of N of them starts far above the team's. Each of INDI's
//! networks starts from the same model; the target networks start as copies; the optimiser
//! starts fresh.
//!
//! **Fine-tuning** (ours, issues 18 and 19): a VDN or QMIX run may instead start from a VDN or
//! QMIX model with the same network config, e.g. a team trained under perfect communication that
//! now trains under restriction (SPEC §8), or a VDN team trained on with QMIX's mixer. Every
//! agent variable is then copied as it is (a teammate embedding too), so its first Q-values are
//! the model's; QMIX's mixer, which a model directory does not hold, starts from its
//! initialisation (`mixer.start_as_sum`: VDN's sum, so a VDN model's first team values are its own).
//! A deep-sets model also fine-tunes into the same network with `network.teammates =
//! "attention"`: the attention's query layer starts at zero, where the attention pool is the
//! mean, so the first Q-values are the model's (to float rounding). A model without
//! `network.link_count_input` fine-tunes into a network with it (teammates embedded) the same
//! way as the curriculum widens: the vector batch norm's new entry starts at its identity and the
//! first vector layer's new column at zero, so the first Q-values are the model's.

use std::path::Path;

use crate::backend::buffer::Buffer;
use crate::config::Teammates;
use crate::dqn::Learner;
use crate::error::{LearnError, Result};
use crate::method::Method;
use crate::native_policy::NativeModel;
use crate::net::arch::QUERY;

/// Starts `learner`'s agent network(s) from the MSTA model directory at `path`, or (fine-tuning)
/// from a VDN or QMIX model with the run's network.
pub fn init_from(learner: &mut Learner, path: &Path) -> Result<()> {
    let model = NativeModel::load(path)?;
    if model.members() > 1 {
        return Err(LearnError::config(
            "train.init_from",
            format!(
                "{} is an ensemble of {} models, which runs on the native network only (firefront eval, \
                 firefront.load_policy); start from one of its members instead",
                path.display(),
                model.members()
            ),
        ));
    }
    let mcfg = model.config();
    let cfg = &learner.cfg;
    let mismatch = |what: &str| {
        LearnError::config(
            "train.init_from",
            format!(
                "{} was trained with another {what} than this run's; the curriculum needs the same",
                path.display()
            ),
        )
    };
    let mixed = |m: Method| matches!(m, Method::Vdn | Method::Qmix);
    let fine_tune = mixed(mcfg.method) && mixed(cfg.method);
    if mcfg.method != Method::Msta && !fine_tune {
        return Err(LearnError::config(
            "train.init_from",
            format!(
                "{} is a {} model; the curriculum starts from an MSTA model, or a VDN or QMIX run fine-tunes a \
                 VDN or QMIX model",
                path.display(),
                mcfg.method.name()
            ),
        ));
    }
    if mcfg.env.uav.kind != cfg.env.uav.kind {
        return Err(mismatch("UAV kind"));
    }
    if mcfg.env.observation != cfg.env.observation {
        return Err(mismatch("observation (env.observation)"));
    }
    // The team network's teammate embedding is new to it: the rest of the network must match.
    let team_less = |n: &crate::config::NetworkConfig| crate::config::NetworkConfig {
        teammates: Default::default(),
        team_layers: Vec::new(),
        ..n.clone()
    };
    // Fine-tuning copies every variable, and a deep-sets model's into an attention network too
    // (whose query layer, the one variable it lacks, starts at zero: the mean).
    let pooled_as =
        |n: &crate::config::NetworkConfig, teammates| crate::config::NetworkConfig { teammates, ..n.clone() };
    // A model without the reached-teammate count fine-tunes into a network with it: with the
    // teammates embedded, the count is the vector branch's last input, a column that starts at
    // zero (`widen_into`).
    let counted = |n: &crate::config::NetworkConfig| {
        let adds = !n.link_count_input && cfg.network.link_count_input && cfg.network.teammates.embeds();
        crate::config::NetworkConfig { link_count_input: n.link_count_input || adds, ..n.clone() }
    };
    let tunes_into = counted(&mcfg.network) == cfg.network
        || (mcfg.network.teammates == Teammates::DeepSets
            && pooled_as(&counted(&mcfg.network), Teammates::Attention) == cfg.network);
    if team_less(&counted(&mcfg.network)) != team_less(&cfg.network) || (fine_tune && !tunes_into) {
        return Err(mismatch("network config ([network])"));
    }
    let src = model.weights()[0].to_buffers(model.arch());
    let scale = cfg.train.init_scale;
    for u in &mut learner.units {
        let mut state = u.q.export();
        let n_online = state.online.len();
        // The mixer keeps its initialisation, and from MSTA the teammate embedding too: the
        // head reads it with zero columns.
        let copied = |b: &&mut Buffer| {
            !b.name.starts_with("mixer.")
                && (fine_tune || !b.name.starts_with("team"))
                && (!b.name.starts_with(QUERY) || src.iter().any(|s| s.name == b.name))
        };
        for dst in state.online.iter_mut().filter(copied) {
            widen_into(&src, dst, path)?;
            if scale != 1.0 && dst.name.starts_with("out.") {
                // As libtorch's in-place multiplication by a scalar: in f32.
                dst.data.iter_mut().for_each(|x| *x *= scale as f32);
            }
        }
        // The targets start as copies; the mixer keeps its initialisation.
        for k in 0..n_online {
            state.target[k] = state.online[k].clone();
        }
        u.q.import(&state).map_err(|e| LearnError::config("train.init_from", e))?;
    }
    Ok(())
}

/// Copies the variable of `src` named as `dst` into `dst`, whose shape is the same or longer in
/// its last dimension.
fn widen_into(src: &[Buffer], dst: &mut Buffer, path: &Path) -> Result<()> {
    let name = &dst.name;
    let s = src
        .iter()
        .find(|b| b.name == *name)
        .ok_or_else(|| LearnError::corrupt(path, format!("variable `{name}` missing")))?;
    let (ss, ds) = (&s.shape, &dst.shape);
    if ss == ds {
        dst.data.copy_from_slice(&s.data);
        return Ok(());
    }
    let k = ss.len();
    let widened = k == ds.len() && k >= 1 && ss[..k - 1] == ds[..k - 1] && ss[k - 1] < ds[k - 1];
    if !widened {
        return Err(LearnError::corrupt(
            path,
            format!("variable `{name}` has shape {ss:?}, which does not widen into {ds:?}"),
        ));
    }
    // A weight matrix reads the new inputs with zeros; a vector (batch norm) keeps its initial
    // values for them.
    let (src_w, dst_w) = (ss[k - 1], ds[k - 1]);
    for (d, s) in dst.data.chunks_exact_mut(dst_w).zip(s.data.chunks_exact(src_w)) {
        if k == 2 {
            d.fill(0.0);
        }
        d[..src_w].copy_from_slice(s);
    }
    Ok(())
}

//! Curriculum (paper §VIII, ours): a team method's agent network(s) start from a trained MSTA
//! model instead of a random initialisation (`train.init_from`), single UAV → team.
//!
//! The team network's vector input is the MSTA network's followed by the other UAVs' part
//! ([`crate::features`]), so every variable is either the same shape and copied, or longer in
//! its input dimension: the vector batch-norm's statistics and affine parameters are copied for
//! the MSTA inputs and keep their identity initialisation for the new ones, and the first layer
//! that reads the vector gets the MSTA columns and **zero** columns for the new inputs. Its
//! first Q-values, on any observation, are therefore the MSTA network's; training then learns
//! what the new inputs are worth. `train.init_scale` then multiplies the output layer, so every
//! Q-value, by one positive factor (the greedy actions stay the MSTA network's): an MSTA value
//! is one UAV's return, and VDN's sum of N of them starts far above the team's. Each of INDI's
//! networks starts from the same model; the target networks start as copies; the optimiser
//! starts fresh.

use std::path::Path;

use crate::dqn::Learner;
use crate::error::{LearnError, Result};
use crate::method::Method;
use crate::network::QNetwork;
use crate::policy::load_model;

/// Starts `learner`'s agent network(s) from the MSTA model directory at `path`.
pub fn init_from(learner: &mut Learner, path: &Path) -> Result<()> {
    let (mcfg, nets) = load_model(path, learner.device())?;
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
    if mcfg.method != Method::Msta {
        return Err(LearnError::config(
            "train.init_from",
            format!("{} is a {} model; the curriculum starts from an MSTA model", path.display(), mcfg.method.name()),
        ));
    }
    if mcfg.env.uav.kind != cfg.env.uav.kind {
        return Err(mismatch("UAV kind"));
    }
    if mcfg.env.observation != cfg.env.observation {
        return Err(mismatch("observation (env.observation)"));
    }
    if mcfg.network != cfg.network {
        return Err(mismatch("network config ([network])"));
    }
    let src = &nets[0];
    let scale = cfg.train.init_scale;
    for u in &mut learner.units {
        copy_widening(src, &mut u.online, path)?;
        if scale != 1.0 {
            for (name, mut t) in u.online.named_variables() {
                if name.starts_with("out.") {
                    tch::no_grad(|| {
                        let _ = t.g_mul_scalar_(scale);
                    });
                }
            }
        }
        u.target.copy_from(&u.online)?;
    }
    learner.refresh_params()
}

/// Copies `src` into `dst`, whose variables are the same or longer in their last dimension.
fn copy_widening(src: &QNetwork, dst: &mut QNetwork, path: &Path) -> Result<()> {
    let from = src.named_variables();
    for (name, mut d) in dst.named_variables() {
        let s = from
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| t)
            .ok_or_else(|| LearnError::corrupt(path, format!("variable `{name}` missing")))?;
        let (ss, ds) = (s.size(), d.size());
        let s = s.to_device(d.device());
        if ss == ds {
            tch::no_grad(|| d.copy_(&s));
            continue;
        }
        let k = ss.len();
        let widened = k == ds.len() && k >= 1 && ss[..k - 1] == ds[..k - 1] && ss[k - 1] < ds[k - 1];
        if !widened {
            return Err(LearnError::corrupt(
                path,
                format!("variable `{name}` has shape {ss:?}, which does not widen into {ds:?}"),
            ));
        }
        tch::no_grad(|| {
            // A weight matrix reads the new inputs with zeros; a vector (batch norm) keeps its
            // initial values for them.
            if k == 2 {
                let _ = d.zero_();
            }
            d.narrow((k - 1) as i64, 0, ss[k - 1]).copy_(&s);
        });
    }
    Ok(())
}

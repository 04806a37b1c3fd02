//! Distillation's teacher (ours, issue 34; `[distill]`, [`crate::config::DistillConfig`]): a
//! trained team on the native network, deployed as it acts ([`NativeModel`]: an ensemble gives
//! its members' mean), whose Q-values on each gradient step's sampled states the online network
//! is pulled towards beside the TD loss ([`crate::backend::StepBatch::teacher`]).
//!
//! The teacher sees exactly the inputs the student does, so it must have been trained on the
//! run's observation, vector input and UAV type; [`Teacher::load`] refuses any other, naming
//! `distill.teacher`. One difference is bridged: a teacher without the reached-teammate count
//! (`network.link_count_input`) teaches a run with it, its rows the student's with that column
//! left out (it carries nothing the teacher was trained to read). The teacher reads no random
//! number and changes nothing the run draws: a run with a teacher samples, acts and validates
//! as one without, only its gradient differs.

use std::sync::Arc;

use crate::config::TrainConfig;
use crate::error::{LearnError, Result};
use crate::native_policy::NativeModel;
use crate::net::features::VectorInput;
use crate::net::native::Cache;

/// A loaded teacher and its pass buffers.
#[derive(Debug)]
pub struct Teacher {
    model: NativeModel,
    caches: Vec<Vec<Cache>>,
    /// Where the teacher lacks the run's reached-teammate count: the column of each student row
    /// left out of the teacher's, and the buffer of the teacher's rows.
    uncounted: Option<(usize, Vec<f32>)>,
}

impl Teacher {
    /// The teacher of the run `cfg` (`distill.teacher`), or `None` without one; `Err` where it
    /// does not load or does not fit the run.
    pub fn load(cfg: &TrainConfig) -> Result<Option<Self>> {
        let Some(path) = &cfg.distill.teacher else { return Ok(None) };
        let model = NativeModel::load(path).map_err(|e| LearnError::config("distill.teacher", e.to_string()))?;
        let taught = model.config();
        let misfit = |what: &str| {
            Err(LearnError::config(
                "distill.teacher",
                format!("the teacher `{}` {what}: it must see the inputs the run's network sees", model.name()),
            ))
        };
        if taught.env.uav.kind != cfg.env.uav.kind {
            return misfit(&format!("flies {} UAVs, the run {}", taught.env.uav.kind, cfg.env.uav.kind));
        }
        if taught.env.observation != cfg.env.observation {
            return misfit("was trained on another observation ([env.observation])");
        }
        let input = VectorInput::new(cfg);
        let uncounted = input.without_link_count();
        let uncounted = if *model.input() == input {
            None
        } else if *model.input() == uncounted {
            input.link_count_column().map(|col| (col, Vec::new()))
        } else {
            return misfit("has another vector input ([network] pose, centre, link count and teammate inputs)");
        };
        if model.weights().len() != 1 {
            return misfit("has one network per UAV (INDI)");
        }
        if model.arch().shape.n_actions != cfg.env.uav.kind.n_actions() {
            return misfit("has another action set (JOINT's joint actions)");
        }
        let caches = model.caches();
        Ok(Some(Self { model, caches, uncounted }))
    }

    /// The teacher's name in reports (`method:directory`).
    pub fn name(&self) -> &str {
        self.model.name()
    }

    /// The teacher's Q-values `[rows, outputs]` on the input rows, on `pool`'s threads where
    /// one is given (the same numbers either way: the passes split only rows).
    pub fn q_values(
        &mut self,
        pool: Option<&Arc<rayon::ThreadPool>>,
        images: &[f32],
        vectors: &[f32],
        rows: usize,
    ) -> Vec<f32> {
        let (model, caches) = (&self.model, &mut self.caches);
        let vectors = match &mut self.uncounted {
            Some((col, rows_out)) => {
                rows_out.clear();
                // No rows, no columns to leave out.
                let len = vectors.len().checked_div(rows).unwrap_or(0).max(1);
                for row in vectors.chunks_exact(len) {
                    rows_out.extend_from_slice(&row[..*col]);
                    rows_out.extend_from_slice(&row[*col + 1..]);
                }
                &rows_out[..]
            }
            None => vectors,
        };
        let pass = || model.q_values(0, images, vectors, rows, caches);
        match pool {
            Some(pool) => pool.install(pass),
            None => crate::net::native::tasks::serially(pass),
        }
    }
}

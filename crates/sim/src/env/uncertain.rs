//! The environment's step in a world other than the paper's (SPEC §10), out of the default
//! path so that the paper's step keeps its code and its cost.
//!
//! ```text
//! step t   0. launches due by t (present UAVs act; an absent one's action is ignored)
//!          1. each present UAV's action: replaced by a uniform one with P = uav.action_noise;
//!             the move; wind drift (fixed-wing: wind_drift · w cells; multi-copter: a
//!             one-cell push downwind with P = wind_drift · |w|)
//!          2. the position errors advance; believed pose = true pose + e
//!          3. each present UAV reports every cell of its true footprint (a report "burning"
//!             with P = detection · edge factor on a burning cell, P = false_alarm elsewhere;
//!             off the grid nothing burns) at the cell shifted by round(e), into the team map
//!             and, under §8, its own map; the maps merge as in §8
//!          4. losses: each present UAV lost with P = uav.loss_rate
//!          5. missed_t and the false flags counted on the team map
//!          6. the fire steps as in the paper's world
//! ```
//!
//! Every source draws from its own stream (the ids in [`crate::seeds`]) a number of values that
//! does not depend on what the UAVs do, so switching one source on changes nothing the others
//! draw. The reward is the number of truly burning cells that the step's reports flag in the
//! team map for the first time in the episode. With truthful reports this is the paper's reward
//! (a burning cell, once flagged, stays flagged until it is seen burnt out, and no cell burns
//! twice); under noise, the paper's rule read literally ("flagged now, not flagged before")
//! pays again for every missed detection corrected, and a team learns to stare at the fire
//! (docs/model.md §10).

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::reports::{Draws, Row, gap, report_row};
use super::{Env, StepInfo};
use crate::belief::BeliefMap;
use crate::config::EnvConfig;
use crate::error::EnvError;
use crate::fire::Cardinal;
use crate::localisation::PositionError;
use crate::roster::{Roster, StartMode, base_pose};
use crate::seeds;
use crate::sensing::for_each_span;
use crate::timeline::CellState;
use crate::uav::{Pose, UavKind};

/// The state of SPEC §10's sources during an episode.
#[derive(Debug, Clone)]
pub(super) struct Uncertain {
    sensor_rng: ChaCha8Rng,
    action_rng: ChaCha8Rng,
    drift_rng: ChaCha8Rng,
    pub(super) error: Option<PositionError>,
    pub(super) roster: Option<Roster>,
    /// The poses the UAVs believe they have.
    pub(super) believed: Vec<Pose>,
    /// Per UAV, the teammate blocks it sees: reached (§8) and present.
    pub(super) blocks: Vec<bool>,
    /// Scratch: the poses links are drawn from (absent UAVs at NaN: no link).
    link_poses: Vec<Pose>,
    /// Cells that do not burn still to be reported before the next false alarm: the gaps
    /// between false alarms are drawn (geometric), not one uniform per cell.
    alarm_gap: u64,
    /// The step at which each cell earned its reward (`i32::MIN`: not yet this episode).
    rewarded_at: Vec<i32>,
    /// Cells flagged burning in the team map, and those of them that have never burnt.
    flagged: u32,
    flagged_unburnt: u32,
    /// `Σ_t` of the share of flagged cells that have never burnt.
    pub(super) false_flag_sum: f64,
    /// Whether each UAV's reports of a step are kept (noisy sensing under §8: the UAVs' own
    /// maps then differ in more than the merges, which a replay memory must know).
    pub(super) keeps_reports: bool,
    /// Per UAV, its reports of the last step (0 or 1, its footprint in
    /// [`for_each_span`] order); empty at reset, for an absent UAV, or when not kept.
    pub(super) reports: Vec<Vec<u8>>,
    /// Scratch: one footprint row's reports.
    row: Vec<u8>,
}

impl Uncertain {
    /// The sources of `cfg`, or `None` for the paper's world.
    pub(super) fn of(cfg: &EnvConfig) -> Option<Box<Self>> {
        let (u, n) = (&cfg.uav, cfg.uav.agents);
        let changes = Roster::changes(&cfg.start, u.loss_rate, n);
        let needed = cfg.sensor.is_noisy()
            || !cfg.sensor.belief.is_last()
            || !cfg.localisation.is_exact()
            || u.action_noise > 0.0
            || u.wind_drift > 0.0
            || changes
            || cfg.start.mode != StartMode::Uniform;
        needed.then(|| {
            Box::new(Self {
                sensor_rng: seeds::stream(0, seeds::SENSOR_STREAM),
                action_rng: seeds::stream(0, seeds::ACTION_NOISE_STREAM),
                drift_rng: seeds::stream(0, seeds::DRIFT_STREAM),
                error: (!cfg.localisation.is_exact()).then(|| PositionError::new(&cfg.localisation, n)),
                roster: changes.then(|| Roster::new(&cfg.start, u.loss_rate, n)),
                believed: vec![Pose::default(); n],
                blocks: vec![true; n * n.saturating_sub(1)],
                link_poses: vec![Pose::default(); n],
                alarm_gap: 0,
                rewarded_at: vec![i32::MIN; cfg.fire.height * cfg.fire.width],
                flagged: 0,
                flagged_unburnt: 0,
                false_flag_sum: 0.0,
                keeps_reports: cfg.sensor.is_noisy() && !cfg.comm.is_full(),
                reports: vec![Vec::new(); n],
                row: Vec::new(),
            })
        })
    }

    /// Whether UAV `a` is present now.
    pub(super) fn present(&self, a: usize) -> bool {
        self.roster.as_ref().is_none_or(|r| r.present(a))
    }

    /// The poses links are drawn from: `poses`, absent UAVs at NaN (no link, no relay).
    fn set_link_poses(&mut self, poses: &[Pose]) {
        for (a, (lp, p)) in self.link_poses.iter_mut().zip(poses).enumerate() {
            let present = self.roster.as_ref().is_none_or(|r| r.present(a));
            *lp = if present { *p } else { Pose { x: f64::NAN, ..*p } };
        }
    }

    /// The cells igniting at a fire step: a flagged one is detected now, no longer a false flag.
    pub(super) fn ignite(&mut self, ign: &[u32], belief: &[u8], detected: &mut u32) {
        for &c in ign {
            let f = belief[c as usize] as u32;
            *detected += f;
            self.flagged_unburnt -= f;
        }
    }
}

impl Env {
    /// The reset of SPEC §10's sources, after the paper's (start poses drawn, maps empty).
    pub(super) fn reset_uncertain(&mut self) {
        let Some(u) = self.uncertain.as_mut() else { return };
        let seed = self.seed;
        u.sensor_rng = seeds::stream(seed, seeds::SENSOR_STREAM);
        u.action_rng = seeds::stream(seed, seeds::ACTION_NOISE_STREAM);
        u.drift_rng = seeds::stream(seed, seeds::DRIFT_STREAM);
        u.rewarded_at.fill(i32::MIN);
        u.alarm_gap = gap(&mut u.sensor_rng, self.cfg.sensor.false_alarm);
        (u.flagged, u.flagged_unburnt, u.false_flag_sum) = (0, 0, 0.0);
        u.reports.iter_mut().for_each(Vec::clear);
        let f = &self.cfg.fire;
        if self.cfg.start.mode == StartMode::Base {
            let p = base_pose(self.cfg.start.base, f.height, f.width);
            self.poses.fill(p);
        }
        if let Some(e) = &mut u.error {
            e.reset(seed);
        }
        if let Some(r) = &mut u.roster {
            r.reset(seed);
        }
        self.refresh_views();
        if self.comm.is_some() {
            // The start links without the absent UAVs.
            self.draw_start_links();
        }
    }

    /// Believed poses and the teammate blocks from the current poses, errors, presence and
    /// links.
    fn refresh_views(&mut self) {
        let Some(u) = self.uncertain.as_mut() else { return };
        match &u.error {
            Some(e) => e.believe(&self.poses, &mut u.believed),
            None => u.believed.copy_from_slice(&self.poses),
        }
        let reach = self.comm.as_ref().map(|c| c.reachable());
        for (k, b) in u.blocks.iter_mut().enumerate() {
            let present = u.roster.as_ref().is_none_or(|r| r.blocks()[k]);
            *b = present && reach.is_none_or(|r| r[k]);
        }
    }

    fn draw_start_links(&mut self) {
        let (Some(u), Some(comm)) = (self.uncertain.as_mut(), self.comm.as_mut()) else { return };
        u.set_link_poses(&self.poses);
        comm.reset(self.seed, &u.link_poses);
        self.refresh_views();
    }

    /// [`Env::step`] in a world with SPEC §10's sources.
    #[inline(never)]
    pub(super) fn step_uncertain(&mut self, actions: &[usize]) -> Result<StepInfo, EnvError> {
        self.check_actions(actions)?;
        let t = self.t;
        let u = self.uncertain.as_mut().expect("an uncertain world");
        if let Some(r) = &mut u.roster {
            r.update(t);
        }
        // 1. act and move
        let (noise, drift) = (self.cfg.uav.action_noise, self.cfg.uav.wind_drift);
        let n_actions = self.cfg.uav.kind.n_actions();
        // The wind now: it may have changed during the episode (`fire.wind_change`).
        let wind = self.timeline.wind_at(self.fire_index);
        for (a, (pose, &chosen)) in self.poses.iter_mut().zip(actions).enumerate() {
            let (swap, pick): (f64, f64) = (u.action_rng.random(), u.action_rng.random());
            let push: f64 = u.drift_rng.random();
            if !u.present(a) {
                continue;
            }
            let action = if swap < noise { ((pick * n_actions as f64) as usize).min(n_actions - 1) } else { chosen };
            self.dynamics.apply(pose, action);
            self.last_actions[a] = action as i32;
            if drift > 0.0 {
                let (wx, wy) = wind.vector();
                match self.cfg.uav.kind {
                    UavKind::FixedWing => {
                        pose.x += drift * wx;
                        pose.y += drift * wy;
                    }
                    UavKind::MultiCopter => {
                        if push < drift * wind.speed {
                            let action = Cardinal::ALL.iter().position(|&c| c == wind.direction).expect("a cardinal");
                            self.dynamics.apply(pose, action);
                        }
                    }
                }
            }
        }
        // 2. position errors
        if let Some(e) = &mut u.error {
            e.advance();
        }
        // 3. reports
        self.map.begin_step(t as i32);
        if let Some(comm) = &mut self.comm {
            comm.begin_step(t as i32);
        }
        self.grid_stale = true;
        let s = &self.cfg.sensor;
        let (h, w, r) = (self.cfg.fire.height, self.cfg.fire.width, s.d_sight);
        let burning = CellState::Burning as u8;
        let unburnt = CellState::Unburnt as u8;
        let mut reward = 0u32;
        u.reports.iter_mut().for_each(Vec::clear);
        for a in 0..self.poses.len() {
            if !u.present(a) {
                continue;
            }
            let shift = u.error.as_ref().map_or((0, 0), |e| e.shift(a));
            let centre = (self.poses[a].x + shift.0 as f64, self.poses[a].y + shift.1 as f64);
            let (state, map) = (&self.state, &mut self.map);
            let mut own = self.comm.as_mut().map(|c| c.own(a));
            let (rng, rewarded, skip) = (&mut u.sensor_rng, &mut u.rewarded_at, &mut u.alarm_gap);
            let mut kept = u.keeps_reports.then(|| &mut u.reports[a]);
            let row = &mut u.row;
            let (flagged, flagged_unburnt, detected) = (&mut u.flagged, &mut u.flagged_unburnt, &mut self.detected_now);
            for_each_span(centre.0, centre.1, r, h, w, |i, j0, j1| {
                let (first, last) = (i * w + j0, i * w + j1);
                row.resize(j1 + 1 - j0, 0);
                let span = Row { i, j0, j1, centre, shift };
                report_row(s, state, (h, w), &span, Draws { rng: &mut *rng, gap: &mut *skip }, row);
                if let Some(k) = kept.as_deref_mut() {
                    k.extend_from_slice(row);
                }
                map.report_run(first, row, |c, up| {
                    if up {
                        *flagged += 1;
                    } else {
                        *flagged -= 1;
                    }
                    if state[c] == unburnt {
                        if up {
                            *flagged_unburnt += 1;
                        } else {
                            *flagged_unburnt -= 1;
                        }
                    } else if state[c] == burning {
                        if up {
                            *detected += 1;
                            if rewarded[c] == i32::MIN {
                                rewarded[c] = t as i32;
                                reward += 1;
                            }
                        } else {
                            *detected -= 1;
                        }
                    }
                });
                if let Some(o) = own.as_mut() {
                    o.wrote(first, last);
                    o.map().report_run(first, row, |_, _| {});
                }
            });
        }
        let own_missed = self.comm.is_some().then(|| {
            u.set_link_poses(&self.poses);
            let comm = self.comm.as_mut().expect("restricted");
            comm.exchange(&u.link_poses);
            comm.missed()
        });
        // 4. losses
        if let Some(r) = &mut u.roster {
            r.draw_losses();
            // Presence for the next step's observations (launches due then included).
            r.update(t + 1);
        }
        // 5. count
        let share = if u.flagged == 0 { 0.0 } else { u.flagged_unburnt as f64 / u.flagged as f64 };
        u.false_flag_sum += share;
        self.refresh_views();
        // 6. fire step
        Ok(self.finish_step(t, reward, own_missed, share))
    }

    /// The map the team's reports go into under the config's belief rule.
    pub(super) fn team_map(cfg: &EnvConfig) -> BeliefMap {
        let s = &cfg.sensor;
        BeliefMap::with_rule(cfg.fire.height * cfg.fire.width, s.belief, s.detection, s.false_alarm)
    }
}

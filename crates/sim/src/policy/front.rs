//! The front-following rule, written once: the [`super::Heuristic`] realises it on what the
//! team knows (believed front, believed poses, the teammates it reaches) and the
//! [`super::Oracle`] on the truth (true front, true poses, every present teammate). Each step:
//!
//! 1. **Front** ([`find_front`]): every burning cell whose 8-neighbourhood holds a cell that is
//!    not burning, with an age, the steps since the cell was last covered.
//! 2. **Targets** ([`pick_target`]): UAVs pick in index order. A front cell `c` is worth
//!    `(age(c) + 1) / (dist(uav, c) + d_sight)`; a cell within `2 · d_sight` of a target already
//!    taken by a teammate the UAV knows of is worth `crowding_factor` of that. No front: the grid
//!    centre, where every episode's first fire starts.
//! 3. **Steering** ([`steer`]): multi-copter, one cell along the axis with the larger offset to
//!    the target; fixed-wing, a bank angle proportional to the heading error (full bank at
//!    `full_bank_error` rad), approached one bank step per step.

use std::f64::consts::PI;

use crate::env::Env;
use crate::uav::{Pose, UavKind, wrap_angle};

/// A front cell: row, column and age (steps since it was last covered).
pub(crate) type FrontCell = (usize, usize, u32);

/// Replaces `front` with the front of an `h × w` grid: the cells `c` with `burning(c)` that have
/// an 8-neighbour without, in row-major order, each with `age(c)`.
#[inline]
pub(crate) fn find_front(
    h: usize,
    w: usize,
    burning: impl Fn(usize) -> bool,
    age: impl Fn(usize) -> u32,
    front: &mut Vec<FrontCell>,
) {
    front.clear();
    for i in 0..h {
        for j in 0..w {
            let c = i * w + j;
            if !burning(c) {
                continue;
            }
            let edge = (i.saturating_sub(1)..=(i + 1).min(h - 1))
                .any(|n| (j.saturating_sub(1)..=(j + 1).min(w - 1)).any(|m| !burning(n * w + m)));
            if edge {
                front.push((i, j, age(c)));
            }
        }
    }
}

/// The target of a UAV at `pose`: the front cell of highest value (the first of equals), or
/// `centre` with an empty front. `taken` holds the targets of the UAVs that picked before it;
/// `crowds(b)` says whether the target of UAV `b` counts against a cell near it.
#[inline]
pub(crate) fn pick_target(
    front: &[FrontCell],
    pose: &Pose,
    d_sight: f64,
    crowding_factor: f64,
    centre: (f64, f64),
    taken: &[(f64, f64)],
    crowds: impl Fn(usize) -> bool,
) -> (f64, f64) {
    let mut best = (f64::NEG_INFINITY, centre);
    for &(i, j, age) in front {
        let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
        let dist = (x - pose.x).hypot(y - pose.y);
        let mut value = (age as f64 + 1.0) / (dist + d_sight);
        let near = |(b, t): (usize, &(f64, f64))| crowds(b) && (t.0 - x).hypot(t.1 - y) < 2.0 * d_sight;
        if taken.iter().enumerate().any(near) {
            value *= crowding_factor;
        }
        if value > best.0 {
            best = (value, (x, y));
        }
    }
    best.1
}

/// The action that steers a UAV at `pose` towards `target` in `env` (its type and dynamics).
#[inline]
pub(crate) fn steer(env: &Env, pose: &Pose, target: (f64, f64), full_bank_error: f64) -> usize {
    let (dx, dy) = (target.0 - pose.x, target.1 - pose.y);
    match env.kind() {
        UavKind::MultiCopter => {
            if dx.abs() >= dy.abs() {
                if dx >= 0.0 { 0 } else { 2 }
            } else if dy >= 0.0 {
                1
            } else {
                3
            }
        }
        UavKind::FixedWing => {
            let bank_max = env.dynamics().bank_max();
            let error = wrap_angle(dy.atan2(dx) - pose.psi);
            let wanted = (error / full_bank_error).clamp(-1.0, 1.0) * bank_max;
            // Within half a bank step of the wanted angle, alternate to hold it.
            if (wanted - pose.phi).abs() < 2.5 * PI / 180.0 {
                env.t() % 2
            } else if wanted > pose.phi {
                1
            } else {
                0
            }
        }
    }
}

/// `d_sight` as the rule uses it (at least 1) and the grid centre of `env`.
pub(crate) fn sight_and_centre(env: &Env) -> (f64, (f64, f64)) {
    let cfg = env.config();
    (cfg.sensor.d_sight.max(1.0), (cfg.fire.height as f64 / 2.0, cfg.fire.width as f64 / 2.0))
}

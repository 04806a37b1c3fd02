//! Spreading (ours, issue 18, `act.spread`): the team's greedy actions chosen in UAV index
//! order so that UAVs do not end a step in one cell.
//!
//! A shared network (MSTA, VDN, QMIX) gives two multi-copters in one cell the same
//! observation, the same own features and the same set of teammates, so it moves them alike
//! for the rest of the episode: the team merges, and a larger team covers little more than a
//! smaller one. The rule: UAV `i` takes its best action (highest Q) whose next cell is more than
//! `R` cells (Chebyshev) from every next cell an earlier UAV that it reaches has chosen; failing
//! that, its best action into a cell no such UAV has chosen; failing that, its argmax. With no
//! conflict it is the argmax, ties to the lowest action as [`td::first_argmax`] breaks them.
//! Each UAV needs the earlier UAVs' chosen cells: intentions passed on in index order, as the
//! heuristic's targets are (`firefront_sim::policy::Heuristic`).

use firefront_sim::Env;

use crate::backend::td;

/// Writes each UAV's action into `out` from the team's Q-values `q` (`[N, n_actions]`, UAV
/// order) under the rule above with separation `radius`.
pub fn spread_actions(q: &[f32], n_actions: usize, env: &Env, radius: u32, out: &mut [usize]) {
    let dynamics = env.dynamics();
    let r = i64::from(radius);
    // Buffers for the whole team: the chosen next cells, those an earlier UAV reaches, and the
    // next cell of each of one UAV's actions, each computed once.
    let mut chosen: Vec<(i64, i64)> = Vec::with_capacity(out.len());
    let mut claimed: Vec<(i64, i64)> = Vec::with_capacity(out.len());
    let mut next: Vec<(i64, i64)> = Vec::with_capacity(n_actions);
    let mut order: Vec<usize> = Vec::with_capacity(n_actions);
    for (i, (pose, row)) in env.believed_poses().iter().zip(q.chunks_exact(n_actions)).enumerate() {
        next.clear();
        next.extend((0..n_actions).map(|a| {
            let mut p = *pose;
            dynamics.apply(&mut p, a);
            (p.x.floor() as i64, p.y.floor() as i64)
        }));
        claimed.clear();
        claimed.extend(chosen.iter().enumerate().filter(|&(j, _)| env.reaches(i, j)).map(|(_, &c)| c));
        let pick = if claimed.is_empty() {
            td::first_argmax(row)
        } else {
            order.clear();
            order.extend(0..n_actions);
            // Best first; among equal Q-values the lower action first, as first_argmax.
            order.sort_by(|&a, &b| row[b].total_cmp(&row[a]).then(a.cmp(&b)));
            let far = |c: (i64, i64)| claimed.iter().all(|d| (c.0 - d.0).abs().max((c.1 - d.1).abs()) > r);
            (order.iter().copied().find(|&a| far(next[a])))
                .or_else(|| order.iter().copied().find(|&a| !claimed.contains(&next[a])))
                .unwrap_or_else(|| td::first_argmax(row))
        };
        out[i] = pick;
        chosen.push(next[pick]);
    }
}

#[cfg(test)]
mod tests {
    use firefront_sim::{EnvConfig, Pose, UavKind};

    use super::*;

    /// A multi-copter env (100 × 100 cells) with the UAVs at the centres of `cells`.
    fn env_at(cells: &[(f64, f64)]) -> Env {
        let mut env = Env::new(EnvConfig::paper(UavKind::MultiCopter, cells.len())).unwrap();
        env.reset(1);
        let poses: Vec<Pose> =
            cells.iter().map(|&(x, y)| Pose { x: x + 0.5, y: y + 0.5, psi: 0.0, phi: 0.0 }).collect();
        env.set_poses(&poses).unwrap();
        env
    }

    fn act(env: &Env, q: &[f32], radius: u32) -> Vec<usize> {
        let mut out = vec![9; env.agents()];
        spread_actions(q, 4, env, radius, &mut out);
        out
    }

    #[test]
    fn far_apart_uavs_take_their_argmax() {
        let env = env_at(&[(10.0, 10.0), (50.0, 50.0), (90.0, 10.0)]);
        let q = [0.0, 3.0, 1.0, 3.0, 5.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        // Ties to the lowest action (1 of 1 and 3; 0 of four zeros), as first_argmax.
        assert_eq!(act(&env, &q, 5), [1, 0, 0]);
    }

    #[test]
    fn uavs_in_one_cell_part_with_the_same_q_values() {
        // Two UAVs in one cell, every Q row the same (as a shared network gives them): the second
        // takes its best action whose next cell is far enough from the first's.
        let env = env_at(&[(40.0, 40.0), (40.0, 40.0)]);
        let row = [4.0, 3.0, 2.0, 1.0]; // +x, +y, −x, −y
        let q: Vec<f32> = row.iter().chain(&row).copied().collect();
        // First: +x to (41, 40). Separation 0: +y to (40, 41), another cell.
        assert_eq!(act(&env, &q, 0), [0, 1]);
        // Separation 1: (40, 41) is 1 cell (Chebyshev) from (41, 40); −x to (39, 40) is 2.
        assert_eq!(act(&env, &q, 1), [0, 2]);
        // Separation 5: no action gets that far: the best into another cell.
        assert_eq!(act(&env, &q, 5), [0, 1]);
    }

    #[test]
    fn every_cell_claimed_leaves_the_argmax() {
        // UAVs 0-2 choose (1, 0), (0, 1) and (0, 0); UAV 3 in the corner (0, 0) reaches only those
        // (−x and −y would leave the grid: it stays), so it takes its argmax.
        let env = env_at(&[(2.0, 0.0), (0.0, 2.0), (1.0, 0.0), (0.0, 0.0)]);
        let q = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 2.0, 1.0];
        assert_eq!(act(&env, &q, 0), [2, 3, 2, 2]);
        // With (0, 0) not chosen (UAV 2 goes +y to (1, 1)), UAV 3 stays in it, by −x.
        let q = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 3.0, 0.0, 2.0, 1.0];
        assert_eq!(act(&env, &q, 0), [2, 3, 1, 2]);
    }
}

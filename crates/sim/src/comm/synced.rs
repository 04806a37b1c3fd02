//! Which own maps are equal but for the cells written since (SPEC §8's merge, incremental).
//!
//! After a component's merge its maps are equal; until the next, each UAV writes only its
//! footprint's cells, each with the step now, more recent than any cell of the merged map. So
//! when the same UAVs merge again, the merge of every other cell is the merged map itself, and
//! only the cells some member wrote need reading and copying: a few hundred per UAV instead of
//! the whole grid. UAVs of one *class* had equal maps when the class was made (a merge of
//! their component, or the reset); a component whose UAVs are not all of one class, or whose
//! writes were not all recorded, is merged over the whole grid as before.

use crate::belief::BeliefMap;

/// The share of the grid a UAV may write before its next merge falls back to the whole grid
/// (a UAV cut off for long): reading and copying its cells would then cost about as much.
const MAX_SHARE: usize = 8;

/// The classes of the own maps and the cells each UAV wrote since its class was made.
#[derive(Debug, Clone)]
pub(super) struct Synced {
    class: Vec<u32>,
    next_class: u32,
    /// Per UAV, the inclusive cell ranges written since; `None`: not all recorded.
    written: Vec<Option<Vec<(u32, u32)>>>,
    /// Per UAV, the cells of its ranges (repeats counted).
    cells: Vec<usize>,
    /// The most cells a UAV's ranges may hold.
    limit: usize,
}

/// Empties a UAV's record: recorded again, nothing written.
fn clear(w: &mut Option<Vec<(u32, u32)>>) {
    match w {
        Some(v) => v.clear(),
        None => *w = Some(Vec::new()),
    }
}

impl Synced {
    /// The record of `agents` UAVs' maps of `cells` cells.
    pub(super) fn new(agents: usize, cells: usize) -> Self {
        Self {
            class: vec![0; agents],
            next_class: 1,
            written: vec![Some(Vec::new()); agents],
            cells: vec![0; agents],
            limit: cells / MAX_SHARE,
        }
    }

    /// Every map equal (the reset's empty maps): one class, nothing written.
    pub(super) fn reset(&mut self) {
        self.class.fill(0);
        self.next_class = 1;
        self.written.iter_mut().for_each(clear);
        self.cells.fill(0);
    }

    /// UAV `a` wrote the cells `first..=last`.
    #[inline]
    pub(super) fn wrote(&mut self, a: usize, first: usize, last: usize) {
        if let Some(w) = &mut self.written[a] {
            self.cells[a] += last + 1 - first;
            if self.cells[a] <= self.limit {
                w.push((first as u32, last as u32));
            } else {
                self.written[a] = None;
            }
        }
    }

    /// UAV `a`'s map may have changed anywhere (written to outside the recorded path).
    pub(super) fn untracked(&mut self, a: usize) {
        self.written[a] = None;
    }

    /// Whether the UAVs flagged in `members` (a bit each) can merge over their written cells.
    pub(super) fn incremental(&self, members: u64) -> bool {
        let mut it = (0..self.class.len()).filter(|&a| members >> a & 1 == 1);
        let Some(first) = it.next() else { return true };
        self.written[first].is_some() && it.all(|a| self.class[a] == self.class[first] && self.written[a].is_some())
    }

    /// The merge of the component `members` (its first UAV `head`) over the cells its UAVs
    /// wrote: [`incremental`](Self::incremental) must hold. Every member's map ends equal to
    /// the whole-grid merge.
    pub(super) fn merge(&self, maps: &mut [BeliefMap], head: usize, members: u64) {
        let n = maps.len();
        let others = || (head + 1..n).filter(move |&b| members >> b & 1 == 1);
        let written = |b: usize| self.written[b].as_deref().expect("incremental").iter();
        let (h, tail) = maps.split_at_mut(head + 1);
        for b in others() {
            for &(f, l) in written(b) {
                h[head].merge_range(&tail[b - head - 1], f as usize, l as usize);
            }
        }
        for b in others() {
            for x in std::iter::once(head).chain(others()) {
                for &(f, l) in written(x) {
                    tail[b - head - 1].copy_range(&h[head], f as usize, l as usize);
                }
            }
        }
    }

    /// The UAVs flagged in `members` now have equal maps: a new class, nothing written.
    pub(super) fn joined(&mut self, members: u64) {
        let class = self.next_class;
        self.next_class += 1;
        for a in (0..self.class.len()).filter(|&a| members >> a & 1 == 1) {
            self.class[a] = class;
            clear(&mut self.written[a]);
            self.cells[a] = 0;
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::RngExt;

    use super::super::{Comm, merge_reached};
    use crate::belief::{BeliefMap, BeliefRule};
    use crate::config::CommConfig;
    use crate::seeds;
    use crate::uav::Pose;

    fn same(a: &BeliefMap, b: &BeliefMap) -> bool {
        a.belief() == b.belief() && a.log_odds() == b.log_odds() && (0..a.len()).all(|c| a.age(c) == b.age(c))
    }

    /// Random writes, links and fire: every step, each own map and the own-map miss are those of
    /// the whole-grid merge of the same writes (both rules, with and without relay; a small
    /// grid, so that UAVs cut off for long fall back to the whole grid too).
    #[test]
    fn the_incremental_merge_is_the_whole_grid_merge() {
        let (n, side) = (5, 20);
        let cells = side * side;
        for (seed, relay, rule) in [
            (1, true, BeliefRule::Last),
            (2, false, BeliefRule::Last),
            (3, true, BeliefRule::Bayes),
            (4, false, BeliefRule::Bayes),
        ] {
            let cfg = CommConfig { range: 8.0, loss: 0.2, relay };
            let proto = BeliefMap::with_rule(cells, rule, 0.9, 0.05);
            let mut comm = Comm::new(&cfg, n, cells);
            comm.configure(&cfg, &proto);
            let mut rng = seeds::stream(seed, 99);
            let pose = |rng: &mut rand_chacha::ChaCha8Rng| Pose {
                x: rng.random::<f64>() * side as f64,
                y: rng.random::<f64>() * side as f64,
                ..Pose::default()
            };
            let mut poses: Vec<Pose> = (0..n).map(|_| pose(&mut rng)).collect();
            comm.reset(seed, &poses);
            let mut reference = comm.maps.clone();
            let mut scratch = comm.maps.clone();
            let mut state = vec![0u8; cells];
            for t in 0..300 {
                comm.begin_step(t);
                reference.iter_mut().for_each(|m| m.begin_step(t));
                for a in 0..n {
                    if rng.random::<f64>() < 0.3 {
                        poses[a] = pose(&mut rng);
                    }
                    for _ in 0..rng.random_range(0..4) {
                        let first = rng.random_range(0..cells);
                        let last = (first + rng.random_range(0..12)).min(cells - 1);
                        let mut own = comm.own(a);
                        own.wrote(first, last);
                        for c in first..=last {
                            let b = rng.random_range(0..2u8);
                            own.map().report(c, b);
                            reference[a].report(c, b);
                        }
                    }
                }
                comm.exchange(&poses);
                merge_reached(&mut reference, &mut scratch, &comm.reach);
                let burning = crate::timeline::CellState::Burning as u8;
                state.iter_mut().for_each(|s| *s = if rng.random::<f64>() < 0.2 { burning } else { 0 });
                comm.fire_reset(&state);
                let missed: u64 = reference.iter().map(|m| m.missed(&state) as u64).sum();
                assert_eq!(comm.missed(), missed, "seed {seed}, step {t}");
                for (a, (m, r)) in comm.maps.iter().zip(&reference).enumerate() {
                    assert!(same(m, r), "seed {seed}, step {t}, UAV {a}");
                }
            }
        }
    }
}

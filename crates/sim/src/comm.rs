//! Restricted communication (SPEC §8, ours; the paper's §VIII future work): links with a range
//! and losses, a belief and coverage map per UAV, and their merging.
//!
//! [`Comm`] exists only when [`CommConfig::is_full`] is false; with the paper's perfect
//! communication the environment keeps its one shared map and draws no links. Under
//! restriction, inside UAV step `t` (after every UAV has measured into its own map):
//!
//! ```text
//! links      pair (i, j), i < j, in index order: u ~ U[0, 1) from the episode's COMM_STREAM;
//!            the link works iff ‖p_i − p_j‖ ≤ range and u ≥ loss (one draw per pair, in range
//!            or not, so the draws depend on the seed alone)
//! reach      relay: i reaches j iff they share a connected component of the working links;
//!            no relay: iff i = j or the link (i, j) works
//! merge      each UAV's new map = the merge (most recent measurement wins) of the maps, as they
//!            were after the measurements, of the UAVs it reaches
//! ```
//!
//! Links are drawn at reset too, from the start poses, so that the first observation knows
//! whom each UAV reaches. The team's merged knowledge is the environment's shared map, kept as
//! without restriction (every measurement lands in it), so reward and score do not change.

mod synced;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::belief::BeliefMap;
use crate::config::CommConfig;
use crate::seeds;
use crate::uav::Pose;
use synced::Synced;

/// The per-UAV maps and the links of the current step.
#[derive(Debug, Clone)]
pub struct Comm {
    range: f64,
    loss: f64,
    relay: bool,
    rng: ChaCha8Rng,
    /// Each UAV's own map.
    maps: Vec<BeliefMap>,
    /// Scratch maps of the merge (the new maps before they replace the old).
    merged: Vec<BeliefMap>,
    /// Working links of this step, `agents × agents`, symmetric, false on the diagonal.
    links: Vec<bool>,
    /// Whom each UAV reaches this step, `agents × agents`, true on the diagonal.
    reach: Vec<bool>,
    /// [`Self::reach`] without the diagonal: per UAV, one flag per teammate block of its
    /// vector observation (the other UAVs in index order).
    blocks: Vec<bool>,
    /// Connected-component label per UAV (relay).
    label: Vec<usize>,
    /// The cells burning now, in no particular order: the own maps' fire misses are counted
    /// over them, not over the whole grid (kept by [`Self::fire_reset`], [`Self::fire_stepped`]).
    burning: Vec<u32>,
    /// What the maps have in common since their last merges, so that a component that merges
    /// again merges only the cells written since.
    synced: Synced,
    /// Per UAV, a UAV whose map equals its own (the first of its merged component) from this
    /// step's merge until the next step's measurements; else itself.
    same: Vec<usize>,
}

/// UAV `a`'s own map, to measure one step's cells into: the cells written are recorded for
/// the next merge ([`Comm::own`]).
pub struct OwnMap<'a> {
    map: &'a mut BeliefMap,
    synced: &'a mut Synced,
    a: usize,
}

impl OwnMap<'_> {
    /// The cells `first..=last` are about to be written.
    #[inline]
    pub fn wrote(&mut self, first: usize, last: usize) {
        self.synced.wrote(self.a, first, last);
    }

    /// The map, to measure or report the cells announced with [`Self::wrote`] into.
    #[inline]
    pub fn map(&mut self) -> &mut BeliefMap {
        self.map
    }
}

impl Comm {
    /// The maps of `agents` UAVs over `cells` cells under `cfg`.
    pub fn new(cfg: &CommConfig, agents: usize, cells: usize) -> Self {
        Self {
            range: cfg.range,
            loss: cfg.loss,
            relay: cfg.relay,
            rng: seeds::stream(0, seeds::COMM_STREAM),
            maps: vec![BeliefMap::new(cells); agents],
            merged: vec![BeliefMap::new(cells); agents],
            links: vec![false; agents * agents],
            reach: vec![false; agents * agents],
            blocks: vec![false; agents * agents.saturating_sub(1)],
            label: vec![0; agents],
            burning: Vec::new(),
            synced: Synced::new(agents, cells),
            same: (0..agents).collect(),
        }
    }

    /// Replaces every UAV's map by an empty one of `proto`'s rule (SPEC §10's `bayes`) and the
    /// link parameters by `cfg`'s (a scenario's per-episode world).
    pub fn configure(&mut self, cfg: &CommConfig, proto: &BeliefMap) {
        (self.range, self.loss, self.relay) = (cfg.range, cfg.loss, cfg.relay);
        for m in self.maps.iter_mut().chain(self.merged.iter_mut()) {
            m.clone_from(proto);
            m.clear();
        }
        self.synced.reset();
    }

    /// Starts the episode of `seed`: empty maps, the link stream restarted, the links of the
    /// start poses drawn.
    pub fn reset(&mut self, seed: u64, poses: &[Pose]) {
        for m in &mut self.maps {
            m.clear();
        }
        self.synced.reset();
        self.forget_same();
        self.rng = seeds::stream(seed, seeds::COMM_STREAM);
        self.draw_links(poses);
    }

    /// The fire of a new episode: `state` ([`crate::timeline::CellState`] per cell).
    pub fn fire_reset(&mut self, state: &[u8]) {
        let burning = crate::timeline::CellState::Burning as u8;
        self.burning.clear();
        self.burning.extend((0..state.len() as u32).filter(|&c| state[c as usize] == burning));
    }

    /// The fire has stepped to `state`, the cells `ignited` having caught fire.
    pub fn fire_stepped(&mut self, state: &[u8], ignited: &[u32]) {
        let burning = crate::timeline::CellState::Burning as u8;
        self.burning.retain(|&c| state[c as usize] == burning);
        self.burning.extend_from_slice(ignited);
    }

    /// Marks the start of UAV step `t`'s measurements in every map.
    pub fn begin_step(&mut self, t: i32) {
        for m in &mut self.maps {
            m.begin_step(t);
        }
        self.forget_same();
    }

    /// The maps are about to change: none is known equal to another.
    fn forget_same(&mut self) {
        for (a, s) in self.same.iter_mut().enumerate() {
            *s = a;
        }
    }

    /// UAV `a`'s own map, to change in any way (the next merge of its component then reads
    /// every cell); [`Self::own`] is the measurements' way.
    pub fn map_mut(&mut self, a: usize) -> &mut BeliefMap {
        self.synced.untracked(a);
        self.forget_same();
        &mut self.maps[a]
    }

    /// UAV `a`'s own map, to measure this step's cells into.
    pub fn own(&mut self, a: usize) -> OwnMap<'_> {
        OwnMap { map: &mut self.maps[a], synced: &mut self.synced, a }
    }

    /// After the measurements: draws this step's links and merges the maps of the UAVs that
    /// reach each other.
    pub fn exchange(&mut self, poses: &[Pose]) {
        self.draw_links(poses);
        let n = self.maps.len();
        let reach = &self.reach;
        let members =
            |a: usize| row_of(reach, n, a).iter().enumerate().filter(|&(_, &r)| r).fold(0u64, |m, (b, _)| m | 1 << b);
        // Components whose UAVs merged together last (nothing else written since) merge over
        // the cells written since alone; the others over the whole grid.
        let mut done = 0u64;
        for a in (0..n).filter(|&a| merges(reach, n, a) && is_component(reach, n, a) && first_of(reach, n, a) == a) {
            let m = members(a);
            if self.synced.incremental(m) {
                self.synced.merge(&mut self.maps, a, m);
                done |= m;
            }
        }
        merge_reached_but(&mut self.maps, &mut self.merged, reach, done);
        for a in (0..n).filter(|&a| merges(reach, n, a)) {
            if is_component(reach, n, a) {
                let first = first_of(reach, n, a);
                self.same[a] = first;
                if first == a {
                    self.synced.joined(members(a));
                }
            } else {
                self.synced.joined(1 << a);
            }
        }
    }

    fn draw_links(&mut self, poses: &[Pose]) {
        let n = poses.len();
        for i in 0..n {
            self.links[i * n + i] = false;
            for j in i + 1..n {
                let u: f64 = self.rng.random();
                let d = (poses[i].x - poses[j].x).hypot(poses[i].y - poses[j].y);
                let up = d <= self.range && u >= self.loss;
                self.links[i * n + j] = up;
                self.links[j * n + i] = up;
            }
        }
        if self.relay {
            // Components by repeated relabelling to the smallest label of a neighbour (n ≤ 64).
            for (a, l) in self.label.iter_mut().enumerate() {
                *l = a;
            }
            let mut moved = true;
            while moved {
                moved = false;
                for i in 0..n {
                    for j in 0..n {
                        if self.links[i * n + j] && self.label[j] < self.label[i] {
                            self.label[i] = self.label[j];
                            moved = true;
                        }
                    }
                }
            }
            for i in 0..n {
                for j in 0..n {
                    self.reach[i * n + j] = self.label[i] == self.label[j];
                }
            }
        } else {
            for i in 0..n {
                for j in 0..n {
                    self.reach[i * n + j] = i == j || self.links[i * n + j];
                }
            }
        }
        let mut k = 0;
        for i in 0..n {
            for j in (0..n).filter(|&j| j != i) {
                self.blocks[k] = self.reach[i * n + j];
                k += 1;
            }
        }
    }

    /// UAV `a`'s own map.
    pub fn map(&self, a: usize) -> &BeliefMap {
        &self.maps[a]
    }

    /// Whether the direct link between UAVs `a` and `b` works this step (false for `a = b`).
    pub fn linked(&self, a: usize, b: usize) -> bool {
        self.links[a * self.maps.len() + b]
    }

    /// Whether UAV `a` reaches UAV `b` this step (directly, or with relay along a chain).
    pub fn reaches(&self, a: usize, b: usize) -> bool {
        self.reach[a * self.maps.len() + b]
    }

    /// Per UAV, in order, one flag per teammate block of its vector observation (the other UAVs
    /// in index order): whether it reaches that teammate. `agents × (agents − 1)` flags.
    pub fn reachable(&self) -> &[bool] {
        &self.blocks
    }

    /// `Σ_a missed_t^a`: cells burning now and not flagged burning, summed over the UAVs' own
    /// maps (the same count as [`BeliefMap::missed`] over the grid's state, over the burning
    /// cells only).
    pub fn missed(&self) -> u64 {
        let missed = |m: &BeliefMap| self.burning.iter().filter(|&&c| m.belief()[c as usize] == 0).count() as u64;
        // A component's merged maps are equal: counted once (n ≤ 64).
        let mut counts = [0u64; 64];
        for (a, &s) in self.same.iter().enumerate() {
            counts[a] = if s == a { missed(&self.maps[a]) } else { counts[s] };
        }
        counts[..self.maps.len()].iter().sum()
    }
}

/// The merge step of SPEC §8: each of the `n` maps becomes the merge (most recent measurement
/// wins) of the maps, as they are on entry, of the UAVs its row of `reach` (`n × n`, true on
/// the diagonal) flags. `merged` is scratch of `n` maps of the same size. The environment's
/// [`Comm::exchange`] and the replay memory's rebuild of per-UAV maps both merge through here.
pub fn merge_reached(maps: &mut [BeliefMap], merged: &mut [BeliefMap], reach: &[bool]) {
    merge_reached_but(maps, merged, reach, 0);
}

/// The row of UAV `a` in `reach` (`n × n`).
fn row_of(reach: &[bool], n: usize, a: usize) -> &[bool] {
    &reach[a * n..(a + 1) * n]
}

/// Whether UAV `a` reaches another, and so merges.
fn merges(reach: &[bool], n: usize, a: usize) -> bool {
    row_of(reach, n, a).iter().filter(|&&r| r).count() >= 2
}

/// The first UAV that `a` reaches (itself or one before it).
fn first_of(reach: &[bool], n: usize, a: usize) -> usize {
    row_of(reach, n, a).iter().position(|&r| r).expect("a UAV reaches itself")
}

/// Whether UAV `a`'s row is a component: every UAV of the row reaches exactly the row (always
/// with relay). Reach is symmetric, so no UAV outside a component reads its maps.
fn is_component(reach: &[bool], n: usize, a: usize) -> bool {
    let row = |a: usize| row_of(reach, n, a);
    row(a).iter().enumerate().all(|(b, &r)| !r || row(b) == row(a))
}

/// [`merge_reached`] but for the UAVs flagged in `skip` (whole components, merged already).
fn merge_reached_but(maps: &mut [BeliefMap], merged: &mut [BeliefMap], reach: &[bool], skip: u64) {
    let n = maps.len();
    debug_assert!(merged.len() == n && reach.len() == n * n);
    // Every merge reads the maps as they were on entry; they are replaced only once all
    // merges are done. A UAV that reaches no other keeps its map (no copy, no allocation:
    // this runs every step and every replayed frame under restriction).
    let row = |a: usize| row_of(reach, n, a);
    // A component's first UAV merges the others into its own map in place, and the others copy
    // the result (one copy fewer, no swaps).
    // The UAVs whose merge went to the scratch maps (n ≤ 64: a bit each, no allocation).
    let mut swapped = 0u64;
    for a in (0..n).filter(|&a| skip >> a & 1 == 0 && merges(reach, n, a)) {
        let first = first_of(reach, n, a);
        if is_component(reach, n, a) {
            if first == a {
                let (head, tail) = maps.split_at_mut(a + 1);
                for (b, _) in row(a).iter().enumerate().filter(|&(b, &r)| r && b > a) {
                    head[a].merge_in(&tail[b - a - 1]);
                }
            } else {
                let (done, rest) = maps.split_at_mut(a);
                rest[0].clone_from(&done[first]);
            }
            continue;
        }
        // Reach sets that overlap (no relay): merge into the scratch maps from the maps as on
        // entry. UAVs that reach the same set merge the same maps: the first one's result serves all.
        if first < a && row(first) == row(a) {
            let (done, rest) = merged.split_at_mut(a);
            rest[0].clone_from(&done[first]);
        } else {
            let out = &mut merged[a];
            out.clone_from(&maps[a]);
            for (b, _) in row(a).iter().enumerate().filter(|&(b, &r)| r && b != a) {
                out.merge_in(&maps[b]);
            }
        }
        swapped |= 1 << a;
    }
    for a in (0..n).filter(|&a| swapped >> a & 1 == 1) {
        std::mem::swap(&mut maps[a], &mut merged[a]);
    }
}

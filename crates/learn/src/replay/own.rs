//! Per-UAV maps under restricted communication (SPEC §8): what the memory stores besides the
//! team's frames so that a sampled transition renders each UAV's observation from its **own**
//! map, exactly as the environment did, and how those maps are rebuilt.
//!
//! The link history is stored, not the maps' deltas: per frame, who reached whom that step
//! (`agents × agents` bits), and at every keyframe each UAV's whole map (belief bits and
//! coverage ages, as the team keyframe). A frame's own maps are rebuilt from its keyframe by
//! replaying, frame by frame, what the environment did in that step: every UAV measures its
//! footprint (the team frame's measured bits: all UAVs of a step see the same fire), then the
//! maps of the UAVs that reach each other are merged ([`firefront_sim::comm::merge_reached`],
//! the environment's own merge). The teammate blocks of a sampled vector are those the UAV
//! reached ([`Batch::reach`](super::Batch::reach)); the team map, and with it QMIX's global
//! state, is rebuilt as without restriction (the team knowledge: centralised training).
//!
//! The memory (`store.rs`) holds an [`Own`], the rings, and calls it at each stored frame
//! ([`Own::write`]); each sampling task's scratch (`scratch.rs`) holds an [`OwnMaps`], the maps
//! being rebuilt, loaded from a keyframe ([`OwnMaps::load`]) and asked for each rendered
//! vector's flags ([`OwnMaps::flags`]), reading the rings only, so that tasks rebuild side by
//! side. Neither knows anything of the memory around it.
//!
//! With perfect communication none of this exists (`ReplayMemory::own` is `None`), and the
//! memory is byte for byte what it was. A run over several worlds (`train.scenarios`) whose
//! worlds restrict communication only in some episodes keeps these rings for all
//! ([`ReplayMemory::keep_own_maps`]) and flags each frame restricted or not: a frame of an
//! unrestricted episode is rebuilt and rendered from the team map alone, every teammate reached,
//! as a memory without per-UAV maps renders it.

use firefront_sim::Env;
use firefront_sim::belief::BeliefMap;
use firefront_sim::comm::merge_reached;
use firefront_sim::observation::hide_unreachable;

/// The per-UAV part of a memory under restricted communication. See the module docs.
#[derive(Debug, Clone)]
pub(super) struct Own {
    /// UAVs of the team.
    agents: usize,
    /// Cells of the grid.
    cells: usize,
    /// Bytes of one frame's reach bits (`agents × agents`, row-major).
    pub(super) reach_bytes: usize,
    /// Per frame (ring of `cap`): who reached whom in the step that led to it.
    pub(super) reach: Vec<u8>,
    /// Per keyframe (ring of `kf_cap`), per UAV: its map's belief bits.
    pub(super) kf_belief: Vec<u8>,
    /// Per keyframe, per UAV: its map's coverage ages.
    pub(super) kf_age: Vec<u8>,
    /// Per frame (ring of `cap`): 1 where communication was restricted in its episode (its own
    /// maps and links are stored), 0 where it was not (the team map serves every UAV).
    pub(super) restricted: Vec<u8>,
}

/// A sampling task's per-UAV maps of the frame it rebuilds (part of its `Scratch`), read
/// from the memory's [`Own`].
#[derive(Debug, Clone)]
pub(super) struct OwnMaps {
    /// Whether the frame in the scratch buffers is a restricted one (its own maps rebuilt).
    pub(super) active: bool,
    /// Each UAV's map of the frame being rebuilt, and the merge's second set.
    maps: Vec<BeliefMap>,
    merged: Vec<BeliefMap>,
    /// The reach matrix of one frame, unpacked.
    matrix: Vec<bool>,
}

impl Own {
    /// The per-UAV rings of a memory of `cap` frames and `kf_cap` keyframes of `agents` UAVs over
    /// `cells` cells.
    pub(super) fn new(agents: usize, cells: usize, cap: usize, kf_cap: usize) -> Self {
        let reach_bytes = (agents * agents).div_ceil(8);
        Self {
            agents,
            cells,
            reach_bytes,
            reach: vec![0; cap * reach_bytes],
            restricted: vec![1; cap],
            kf_belief: vec![0; kf_cap * agents * cells.div_ceil(8)],
            kf_age: vec![0; kf_cap * agents * cells],
        }
    }

    /// Bytes the rings take (the scratch maps not counted, as the team scratch is not).
    pub(super) fn bytes(&self) -> usize {
        self.reach.len() + self.restricted.len() + self.kf_belief.len() + self.kf_age.len()
    }

    /// Whether ring slot `slot` holds a frame of a restricted episode.
    pub(super) fn restricted_at(&self, slot: usize) -> bool {
        self.restricted[slot] == 1
    }
}

impl OwnMaps {
    /// The scratch maps of a team of `agents` UAVs over `cells` cells.
    pub(super) fn new(agents: usize, cells: usize) -> Self {
        Self {
            active: false,
            maps: vec![BeliefMap::new(cells); agents],
            merged: vec![BeliefMap::new(cells); agents],
            matrix: vec![false; agents * agents],
        }
    }

    /// UAV `a`'s own map of the frame being rebuilt.
    pub(super) fn map(&self, a: usize) -> &BeliefMap {
        &self.maps[a]
    }

    /// UAV `a`'s scratch map, its step begun at `now`: the rebuild of a frame measures into it
    /// (`rebuild.rs`, with the team map, from one decode of the measured bits).
    pub(super) fn map_at_step(&mut self, a: usize, now: i32) -> &mut BeliefMap {
        let map = &mut self.maps[a];
        map.begin_step(now);
        map
    }

    /// Ends the replay of the step that led to the frame in ring slot `slot` of `own`, every
    /// UAV having measured: the maps of the UAVs that reached each other merge, as in the
    /// environment.
    pub(super) fn merge_step(&mut self, own: &Own, slot: usize) {
        self.unpack(own, slot);
        merge_reached(&mut self.maps, &mut self.merged, &self.matrix);
    }

    /// Unpacks the reach bits of ring slot `slot` of `own` into `self.matrix`.
    fn unpack(&mut self, own: &Own, slot: usize) {
        let bits = &own.reach[slot * own.reach_bytes..(slot + 1) * own.reach_bytes];
        for (i, r) in self.matrix.iter_mut().enumerate() {
            *r = (bits[i / 8] >> (i % 8)) & 1 == 1;
        }
    }
}

impl Own {
    /// Stores, for the frame in ring slot `slot`, who reaches whom in `env` now, and, when the
    /// frame is keyframe `k`, every UAV's own map.
    pub(super) fn write(&mut self, env: &Env, slot: usize, keyframe: Option<usize>) {
        let (n, cells, bb) = (self.agents, self.cells, self.cells.div_ceil(8));
        let own = self;
        own.restricted[slot] = u8::from(env.is_restricted());
        let bits = &mut own.reach[slot * own.reach_bytes..(slot + 1) * own.reach_bytes];
        bits.fill(0);
        if !env.is_restricted() {
            // Nothing of its own to keep: the team map serves every UAV (rebuild and render).
            return;
        }
        // The step's merges, whoever is present now (a UAV lost in the step took part).
        for i in 0..n * n {
            bits[i / 8] |= (env.exchanged(i / n, i % n) as u8) << (i % 8);
        }
        let Some(k) = keyframe else { return };
        for a in 0..n {
            let map = env.map_of(a);
            let out = &mut own.kf_belief[(k * n + a) * bb..(k * n + a + 1) * bb];
            out.fill(0);
            for (c, &b) in map.belief().iter().enumerate() {
                out[c / 8] |= (b & 1) << (c % 8);
            }
            map.ages_into(&mut own.kf_age[(k * n + a) * cells..(k * n + a + 1) * cells]);
        }
    }
}

impl OwnMaps {
    /// Loads keyframe `k` of `own` (of a frame at step `tk`, in ring slot `slot`) into these
    /// maps, where that frame's episode restricted communication; marks whether it did.
    pub(super) fn load(&mut self, own: &Own, slot: usize, k: usize, tk: i32) {
        let (n, cells, bb) = (own.agents, own.cells, own.cells.div_ceil(8));
        self.active = own.restricted_at(slot);
        if !self.active {
            return;
        }
        for (a, map) in self.maps.iter_mut().enumerate() {
            let bits = &own.kf_belief[(k * n + a) * bb..(k * n + a + 1) * bb];
            let ages = &own.kf_age[(k * n + a) * cells..(k * n + a + 1) * cells];
            map.clear();
            map.begin_step(tk - 1);
            for (c, &age) in ages.iter().enumerate() {
                map.set(c, (bits[c / 8] >> (c % 8)) & 1, age as u32);
            }
        }
    }

    /// Writes the teammate flags of each `rendered` UAV (of `kind`) at the frame in ring slot
    /// `slot` of `own` into `reach` (`agents − 1` each, the other UAVs in index order: as
    /// `Observations::reachable`), and zeroes the blocks of its vector (`vl` floats each in
    /// `vectors`) it did not reach. A teammate block is present where the UAV reached that
    /// teammate (every teammate, in an unrestricted frame) and the teammate is present at the
    /// frame (`present`: the memory's presence ring, empty where every UAV always is; SPEC §10).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn flags(
        &mut self,
        own: &Own,
        slot: usize,
        kind: firefront_sim::UavKind,
        rendered: std::ops::Range<usize>,
        present: &[u8],
        vectors: &mut [f32],
        vl: usize,
        reach: &mut [bool],
    ) {
        let n = own.agents;
        // No allocation here: this runs for every sampled frame.
        let here = |b: usize| present.is_empty() || present[slot * n + b] == 1;
        let rl = n - 1;
        let restricted = own.restricted_at(slot);
        if restricted {
            self.unpack(own, slot);
        }
        for (k, a) in rendered.enumerate() {
            let (out, vector) = (&mut reach[k * rl..(k + 1) * rl], &mut vectors[k * vl..(k + 1) * vl]);
            for (o, b) in out.iter_mut().zip((0..n).filter(|&b| b != a)) {
                *o = (!restricted || self.matrix[a * n + b]) && here(b);
            }
            hide_unreachable(kind, out, vector);
        }
    }
}

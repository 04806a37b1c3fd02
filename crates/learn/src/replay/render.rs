//! What a frame renders, and the rendering: every UAV's observation or, with a view, one UAV's
//! (an INDI learner's), and the global state (QMIX's), drawn from the maps that `rebuild.rs`
//! left in a task's scratch buffers the way the environment draws them, so bit for bit the same;
//! under restricted communication each UAV's image from its own map (`own.rs`); and the render
//! cache's size, which what a frame renders sets (`cache.rs`).

use firefront_sim::belief::SeenCells;
use firefront_sim::observation::write_vector;

use super::cache::RenderCache;
use super::scratch::Scratch;
use super::store::{ReplayMemory, view_poses};
use crate::method::state::StateShape;

impl ReplayMemory {
    /// This memory renders only UAV `agent`'s observation, action and pose (an INDI learner's).
    pub fn with_view(mut self, agent: usize) -> Self {
        assert!(agent < self.agents, "view of UAV {agent} in a team of {}", self.agents);
        self.view = Some(agent);
        self.size_cache();
        self
    }

    /// Sampling also writes the global state of `shape` (QMIX).
    pub fn with_state(mut self, shape: StateShape) -> Self {
        self.state = Some(shape);
        self.size_cache();
        self
    }

    /// The UAVs whose observations are rendered: all, or the viewed one.
    pub(super) fn rendered(&self) -> std::ops::Range<usize> {
        match self.view {
            Some(a) => a..a + 1,
            None => 0..self.agents,
        }
    }

    /// UAVs per sampled transition: the team, or 1 with a view.
    pub fn sampled_agents(&self) -> usize {
        self.rendered().len()
    }

    /// Length of a sampled global state (0 without one).
    pub fn state_len(&self) -> usize {
        self.state.map_or(0, |s| s.len())
    }

    /// Flags per sampled UAV in [`super::Batch::reach`]: `agents − 1` under restricted
    /// communication, else 0 (every teammate block present).
    pub fn reach_len(&self) -> usize {
        if self.own.is_some() { self.agents - 1 } else { 0 }
    }

    /// Writes the vector observation of every rendered UAV of logical frame `l`, and under
    /// restricted communication the flags of the teammates each reached into `reach`
    /// ([`Self::reach_len`] per UAV), their blocks zeroed as the environment zeroes them.
    pub(super) fn write_vectors(&self, s: &mut Scratch, l: u64, vectors: &mut [f32], reach: &mut [bool]) {
        let (vl, rendered) = (self.shape.vector_len, self.rendered());
        let slot = (l % self.cap as u64) as usize;
        let poses = self.view_poses(slot);
        let last = &mut s.last_actions;
        last.clear();
        last.extend(self.last_actions[slot * self.agents..(slot + 1) * self.agents].iter().map(|&a| a as i32));
        for (k, a) in rendered.clone().enumerate() {
            write_vector(self.kind, poses, last, a, &mut vectors[k * vl..(k + 1) * vl]);
        }
        // Nothing with perfect communication (no per-UAV part).
        if let (Some(own), Some(maps)) = (self.own.as_ref(), s.own.as_mut()) {
            maps.flags(own, slot, self.kind, rendered, &self.present, vectors, vl, reach);
        }
    }

    /// Renders the observation of every rendered UAV of logical frame `l` (whose maps are in
    /// the scratch buffers `s`) into `images`, `vectors` and `reach`, and its global state into
    /// `state`.
    pub(super) fn render(
        &self,
        s: &mut Scratch,
        l: u64,
        images: &mut [f32],
        vectors: &mut [f32],
        reach: &mut [bool],
        state: Option<&mut [f32]>,
    ) {
        self.write_vectors(s, l, vectors, reach);
        let slot = (l % self.cap as u64) as usize;
        let now = self.t[slot] as i32 - 1;
        let cells = SeenCells::new(&s.belief, &s.seen, now);
        // Images from where each UAV believed it was; the global state from the true poses.
        let seen_from = view_poses(&self.poses, &self.believed, slot, self.agents);
        let poses = &self.poses[slot * self.agents..(slot + 1) * self.agents];
        let il = self.shape.image_len();
        let renderer = &mut s.renderer;
        match s.own.as_ref().filter(|own| own.active) {
            // Each UAV's image from its own map (SPEC §8).
            Some(own) => {
                for (k, a) in self.rendered().enumerate() {
                    renderer.prepare(own.map(a));
                    renderer.render(self.kind, &seen_from[a], &mut images[k * il..(k + 1) * il]);
                }
            }
            None => {
                renderer.prepare_from(&cells);
                for (k, a) in self.rendered().enumerate() {
                    renderer.render(self.kind, &seen_from[a], &mut images[k * il..(k + 1) * il]);
                }
            }
        }
        if let (Some(shape), Some(out)) = (self.state, state) {
            for (c, age) in s.age.iter_mut().enumerate() {
                *age = cells.age(c) as u8;
            }
            shape.write(&s.belief, &s.age, poses, out);
        }
    }

    /// Renders the observations of logical frame `l` (any stored frame whose keyframe is still
    /// held) into buffers of `agents × image_len` and `agents × vector_len` floats (one UAV's
    /// with a view).
    pub fn observation(&mut self, l: u64, images: &mut [f32], vectors: &mut [f32]) -> bool {
        if l < self.oldest() || l >= self.total {
            return false;
        }
        let slot = (l % self.cap as u64) as usize;
        let k = self.key[slot];
        if k < self.kf_total.saturating_sub(self.kf_cap as u64)
            || self.kf_frame[(k % self.kf_cap as u64) as usize] < self.oldest()
        {
            return false;
        }
        let mut scratch = std::mem::take(&mut self.scratch);
        self.rebuild(&mut scratch[0], l);
        let mut reach = vec![false; self.sampled_agents() * self.reach_len()];
        self.render(&mut scratch[0], l, images, vectors, &mut reach, None);
        self.scratch = scratch;
        true
    }
}

impl ReplayMemory {
    /// Keeps the render of every sampled frame if all `capacity` of them fit in `budget` bytes
    /// (see the module docs), in any order with [`Self::with_view`] and [`Self::with_state`].
    pub fn with_cache(mut self, budget: usize) -> Self {
        self.cache_budget = budget;
        self.size_cache();
        self
    }

    /// (Re)allocates the render cache for the budget and what a render now holds.
    pub(super) fn size_cache(&mut self) {
        self.cache = RenderCache::sized(self.cap, self.entry_len(), self.cache_budget);
    }

    /// Whether sampled renders are kept.
    pub fn caches(&self) -> bool {
        self.cache.is_on()
    }

    /// Bytes the render cache takes when every frame has been sampled (0 without one).
    pub fn cache_bytes(&self) -> usize {
        self.cache.bytes()
    }

    /// Floats of one frame's render: the rendered UAVs' images, then the global state.
    fn entry_len(&self) -> usize {
        self.rendered().len() * self.shape.image_len() + self.state_len()
    }
}

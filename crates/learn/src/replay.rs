//! The replay memory, stored compactly and rendered on sampling.
//!
//! A naive store of the paper's observation (2 × 100 × 100 f32 for the state and again for the
//! next state) needs 160 kB per transition, 128 GB for 800 000. Instead the memory stores, per
//! environment step (a **frame**), only what is needed to *re-render* the observation:
//!
//! - the UAV poses and last actions (the vector observation and the image's centre/rotation),
//! - the bits its sensors just measured: the belief of the cells in each UAV's footprint,
//!   in [`for_each_span`] order (≤ 56 bytes per UAV at d_sight = 10),
//! - every `keyframe_every` steps of an episode (and at its start) a **keyframe**: the whole
//!   team belief, bit-packed, and the coverage age as u8.
//!
//! A frame's belief and coverage are rebuilt from its keyframe by replaying the measurements of
//! the frames in between: a measured cell takes the measured bit and age 0, every other cell ages
//! by one (capped at 255), which is exactly how [`firefront_sim::belief::BeliefMap`] evolves.
//! The footprint is recomputed from the stored pose, so the measured set needs no storage. The
//! image is then rendered from the rebuilt cells ([`Renderer::prepare_from`], the environment's
//! conversion), so a sampled observation equals, bit for bit, the one the environment rendered at
//! that step.
//!
//! With the paper preset and keyframes every 32 steps this is about 460 bytes per transition
//! (≈ 370 MB for 800 000 transitions); see [`ReplayMemory::bytes_per_transition`]. A transition
//! is a frame and its successor in the same episode; the last frame of an episode (step 320)
//! is stored as the successor of step 319, so the time-limit transition bootstraps from it. The
//! environment has no terminal states, so every sampled transition has `terminal = 0`.
//!
//! With n-step returns ([`crate::config::DqnConfig::n_step`]) a sampled transition runs from
//! frame `l` to frame `l + k`, `k = n` or fewer where the episode's last frame comes first; its
//! reward is the discounted sum of the `k` rewards and its next state's value is discounted by
//! `γ^k`. The frames in between are stored anyway, so this costs no memory.
//!
//! A frame is a **team** step: every UAV's pose, last action, measured bits and action, and the
//! team reward, so sampling renders all N observations of a transition (VDN, QMIX, JOINT).
//! INDI gives each UAV's learner a memory of its own with a **view** ([`ReplayMemory::with_view`])
//! that renders only that UAV's observation. QMIX's memory also writes the **global state**
//! ([`ReplayMemory::with_state`], [`crate::state`]) of both ends of each sampled transition,
//! from the same rebuilt belief and ages.
//!
//! Where memory allows ([`ReplayMemory::with_cache`], [`crate::config::ReplayConfig::cache_mib`])
//! a frame's render (its images, and its global state) is kept the first time the frame is
//! sampled, so that later samplings of it copy instead of rebuilding and rendering: the same
//! bits, since a frame always renders the same way.

use std::io::{Read, Write};
use std::path::Path;

use firefront_sim::belief::MAX_AGE;
use firefront_sim::observation::{Renderer, SeenCells, write_vector};
use firefront_sim::sensing::for_each_span;
use firefront_sim::{Env, EnvConfig, ObservationShape, Pose, UavKind};
use rand::RngExt;

use crate::error::{LearnError, Result};
use crate::state::StateShape;

const NEVER: i32 = i32::MIN / 2;
const MAGIC: &[u8; 8] = b"FFRPLY01";

/// Sampled transitions, as flat buffers ready to become tensors.
#[derive(Debug, Clone, Default)]
pub struct Batch {
    /// Transitions in the batch.
    pub size: usize,
    /// UAVs per transition.
    pub agents: usize,
    /// State images, `[size, agents, channels, S, S]` flattened.
    pub images: Vec<f32>,
    /// State vectors, `[size, agents, vector_len]` flattened.
    pub vectors: Vec<f32>,
    /// Next-state images.
    pub next_images: Vec<f32>,
    /// Next-state vectors.
    pub next_vectors: Vec<f32>,
    /// UAV poses of the state, `[size, agents]`.
    pub poses: Vec<Pose>,
    /// UAV poses of the next state.
    pub next_poses: Vec<Pose>,
    /// Actions taken, `[size, agents]`.
    pub actions: Vec<i64>,
    /// Team rewards, `[size]`: with n-step returns the discounted sum
    /// `r_l + γ r_{l+1} + … + γ^{k−1} r_{l+k−1}` over the `k` steps to the next state.
    pub rewards: Vec<f32>,
    /// Discount of each next state's value, `γ^k`, `[size]`.
    pub discounts: Vec<f32>,
    /// Steps `k` from each state to its next state (`n_step`, fewer where the episode ends
    /// first), `[size]`.
    pub steps: Vec<u32>,
    /// 1 where the next state is terminal (never in this environment: the episode end is a
    /// time limit, whose target bootstraps), `[size]`.
    pub terminal: Vec<f32>,
    /// Logical frame index of each transition's state (for tests and debugging).
    pub frames: Vec<u64>,
    /// Global states `[size, state_len]` (QMIX's memory only, else empty).
    pub states: Vec<f32>,
    /// Global states of the next states.
    pub next_states: Vec<f32>,
}

/// Belief and coverage of one frame, being rebuilt.
#[derive(Debug, Clone)]
struct Scratch {
    belief: Vec<u8>,
    seen: Vec<i32>,
    /// Coverage ages, for the global state only.
    age: Vec<u8>,
    last_actions: Vec<i32>,
}

/// The compact replay memory. See the module docs.
#[derive(Debug, Clone)]
pub struct ReplayMemory {
    cap: usize,
    key_every: usize,
    agents: usize,
    kind: UavKind,
    height: usize,
    width: usize,
    d_sight: f64,
    shape: ObservationShape,
    meas_bytes: usize,
    belief_bytes: usize,
    // per frame, ring of `cap`
    t: Vec<u16>,
    key: Vec<u64>,
    poses: Vec<Pose>,
    last_actions: Vec<i8>,
    meas: Vec<u8>,
    actions: Vec<u8>,
    rewards: Vec<f32>,
    has_next: Vec<u8>,
    // keyframes, ring of `kf_cap`
    kf_cap: usize,
    kf_frame: Vec<u64>,
    kf_belief: Vec<u8>,
    kf_age: Vec<u8>,
    total: u64,
    kf_total: u64,
    renderer: Renderer,
    scratch: Scratch,
    /// The logical frame whose belief and coverage the scratch buffers hold.
    scratch_frame: Option<u64>,
    view: Option<usize>,
    state: Option<StateShape>,
    /// Bytes the render cache may take ([`Self::with_cache`]; 0: none).
    cache_budget: usize,
    /// Renders kept by slot, [`Self::entry_len`] floats each (empty: no cache).
    cache: Vec<f32>,
    /// The logical frame whose render each slot of `cache` holds (`u64::MAX`: none).
    cache_frame: Vec<u64>,
}

/// Upper bound of the cells a disk of radius `r` covers on the grid.
fn footprint_bound(r: f64) -> usize {
    let side = (2.0 * r).floor() as usize + 2;
    side * side
}

impl ReplayMemory {
    /// An empty memory of `capacity` frames for environments of `env_cfg`, with a keyframe
    /// every `keyframe_every` steps.
    pub fn new(env_cfg: &EnvConfig, capacity: usize, keyframe_every: usize) -> Self {
        let cells = env_cfg.fire.height * env_cfg.fire.width;
        let agents = env_cfg.uav.agents;
        let kind = env_cfg.uav.kind;
        let key_every = keyframe_every.max(1);
        let frames_per_episode = env_cfg.episode.length + 1;
        let kf_cap = capacity.div_ceil(key_every) + capacity.div_ceil(frames_per_episode) + 2;
        let meas_bytes = footprint_bound(env_cfg.sensor.d_sight).div_ceil(8);
        let belief_bytes = cells.div_ceil(8);
        let shape = ObservationShape::of(env_cfg);
        Self {
            cap: capacity,
            key_every,
            agents,
            kind,
            height: env_cfg.fire.height,
            width: env_cfg.fire.width,
            d_sight: env_cfg.sensor.d_sight,
            shape,
            meas_bytes,
            belief_bytes,
            t: vec![0; capacity],
            key: vec![0; capacity],
            poses: vec![Pose::default(); capacity * agents],
            last_actions: vec![0; capacity * agents],
            meas: vec![0; capacity * agents * meas_bytes],
            actions: vec![0; capacity * agents],
            rewards: vec![0.0; capacity],
            has_next: vec![0; capacity],
            kf_cap,
            kf_frame: vec![0; kf_cap],
            kf_belief: vec![0; kf_cap * belief_bytes],
            kf_age: vec![0; kf_cap * cells],
            total: 0,
            kf_total: 0,
            renderer: Renderer::new(&env_cfg.observation, env_cfg.fire.height, env_cfg.fire.width),
            scratch: Scratch {
                belief: vec![0; cells],
                seen: vec![NEVER; cells],
                age: vec![0; cells],
                last_actions: Vec::new(),
            },
            scratch_frame: None,
            view: None,
            state: None,
            cache_budget: 0,
            cache: Vec::new(),
            cache_frame: Vec::new(),
        }
    }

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

    /// Keeps the render of every sampled frame if all `capacity` of them fit in `budget` bytes
    /// (see the module docs), in any order with [`Self::with_view`] and [`Self::with_state`].
    pub fn with_cache(mut self, budget: usize) -> Self {
        self.cache_budget = budget;
        self.size_cache();
        self
    }

    /// (Re)allocates the render cache for the budget and what a render now holds.
    fn size_cache(&mut self) {
        let floats = self.cap.checked_mul(self.entry_len());
        match floats.and_then(|f| f.checked_mul(4)) {
            Some(bytes) if bytes <= self.cache_budget && bytes > 0 => {
                // Zeroed pages are only taken when first written.
                self.cache = vec![0.0; floats.expect("checked")];
                self.cache_frame = vec![u64::MAX; self.cap];
            }
            _ => (self.cache, self.cache_frame) = (Vec::new(), Vec::new()),
        }
    }

    /// Whether sampled renders are kept.
    pub fn caches(&self) -> bool {
        !self.cache.is_empty()
    }

    /// Bytes the render cache takes when every frame has been sampled (0 without one).
    pub fn cache_bytes(&self) -> usize {
        self.cache.len() * 4 + self.cache_frame.len() * 8
    }

    /// Floats of one frame's render: the rendered UAVs' images, then the global state.
    fn entry_len(&self) -> usize {
        self.rendered().len() * self.shape.image_len() + self.state_len()
    }

    /// The UAVs whose observations are rendered: all, or the viewed one.
    fn rendered(&self) -> std::ops::Range<usize> {
        match self.view {
            Some(a) => a..a + 1,
            None => 0..self.agents,
        }
    }

    /// Frames that can be stored.
    pub fn capacity(&self) -> usize {
        self.cap
    }

    /// Frames stored so far (capped at the capacity).
    pub fn len(&self) -> usize {
        self.total.min(self.cap as u64) as usize
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// Frames ever pushed.
    pub fn total_frames(&self) -> u64 {
        self.total
    }

    /// Shape of one UAV's observation as sampled.
    pub fn observation_shape(&self) -> ObservationShape {
        self.shape
    }

    /// Bytes the memory holds when full (all of it is allocated up front).
    pub fn bytes(&self) -> usize {
        self.t.len() * 2
            + self.key.len() * 8
            + self.poses.len() * std::mem::size_of::<Pose>()
            + self.last_actions.len()
            + self.meas.len()
            + self.actions.len()
            + self.rewards.len() * 4
            + self.has_next.len()
            + self.kf_frame.len() * 8
            + self.kf_belief.len()
            + self.kf_age.len()
    }

    /// [`Self::bytes`] per stored transition.
    pub fn bytes_per_transition(&self) -> f64 {
        self.bytes() as f64 / self.cap as f64
    }

    fn oldest(&self) -> u64 {
        self.total.saturating_sub(self.cap as u64)
    }

    /// Stores the first frame of an episode (right after `env.reset`).
    pub fn push_reset(&mut self, env: &Env) {
        debug_assert_eq!(env.t(), 0);
        self.write_frame(env);
    }

    /// Stores the step just taken: `actions` and `reward` complete the previous frame's
    /// transition, and the environment's new state becomes the next frame.
    pub fn push_step(&mut self, env: &Env, actions: &[usize], reward: f32) {
        assert!(self.total > 0, "push_step before push_reset");
        let prev = ((self.total - 1) % self.cap as u64) as usize;
        for (a, &act) in actions.iter().enumerate() {
            self.actions[prev * self.agents + a] = act as u8;
        }
        self.rewards[prev] = reward;
        self.has_next[prev] = 1;
        self.write_frame(env);
    }

    fn write_frame(&mut self, env: &Env) {
        let slot = (self.total % self.cap as u64) as usize;
        let t = env.t();
        let map = env.belief_map();
        let belief = map.belief();
        if t.is_multiple_of(self.key_every) {
            let k = (self.kf_total % self.kf_cap as u64) as usize;
            self.kf_frame[k] = self.total;
            let bits = &mut self.kf_belief[k * self.belief_bytes..(k + 1) * self.belief_bytes];
            bits.fill(0);
            for (c, &b) in belief.iter().enumerate() {
                bits[c / 8] |= (b & 1) << (c % 8);
            }
            let cells = belief.len();
            map.ages_into(&mut self.kf_age[k * cells..(k + 1) * cells]);
            self.kf_total += 1;
        }
        self.key[slot] = self.kf_total - 1;
        self.t[slot] = t as u16;
        self.has_next[slot] = 0;
        self.rewards[slot] = 0.0;
        let (h, w, r) = (self.height, self.width, self.d_sight);
        for (a, (pose, &last)) in env.poses().iter().zip(env.last_actions()).enumerate() {
            self.poses[slot * self.agents + a] = *pose;
            self.last_actions[slot * self.agents + a] = last as i8;
            self.actions[slot * self.agents + a] = 0;
            let off = (slot * self.agents + a) * self.meas_bytes;
            let bits = &mut self.meas[off..off + self.meas_bytes];
            bits.fill(0);
            let mut n = 0usize;
            for_each_span(pose.x, pose.y, r, h, w, |i, j0, j1| {
                for &b in &belief[i * w + j0..=i * w + j1] {
                    bits[n / 8] |= (b & 1) << (n % 8);
                    n += 1;
                }
            });
            debug_assert!(n <= self.meas_bytes * 8);
        }
        self.total += 1;
    }

    /// Whether the transition starting at logical frame `l` can be sampled.
    fn valid(&self, l: u64) -> bool {
        if l < self.oldest() || l + 1 >= self.total {
            return false;
        }
        let slot = (l % self.cap as u64) as usize;
        if self.has_next[slot] == 0 {
            return false;
        }
        let k = self.key[slot];
        k >= self.kf_total.saturating_sub(self.kf_cap as u64)
            && self.kf_frame[(k % self.kf_cap as u64) as usize] >= self.oldest()
    }

    /// Transitions that can be sampled now (O(capacity); for tests and reports).
    pub fn transitions(&self) -> usize {
        (self.oldest()..self.total).filter(|&l| self.valid(l)).count()
    }

    /// Rebuilds the belief and coverage of logical frame `l` into the scratch buffers.
    fn rebuild(&mut self, l: u64) {
        let slot = (l % self.cap as u64) as usize;
        let k = (self.key[slot] % self.kf_cap as u64) as usize;
        let kf = self.kf_frame[k];
        let tk = self.t[(kf % self.cap as u64) as usize] as i32;
        let cells = self.scratch.belief.len();
        let bits = &self.kf_belief[k * self.belief_bytes..(k + 1) * self.belief_bytes];
        let ages = &self.kf_age[k * cells..(k + 1) * cells];
        // Eight cells per packed byte, then the ages in a loop the compiler vectorises.
        let (whole, rest) = self.scratch.belief.as_chunks_mut::<8>();
        for (out, &byte) in whole.iter_mut().zip(bits) {
            *out = std::array::from_fn(|i| (byte >> i) & 1);
        }
        let tail = whole.len() * 8;
        for (i, out) in rest.iter_mut().enumerate() {
            *out = (bits[(tail + i) / 8] >> ((tail + i) % 8)) & 1;
        }
        for (seen, &a) in self.scratch.seen.iter_mut().zip(ages) {
            *seen = if a as u32 >= MAX_AGE { NEVER } else { tk - 1 - a as i32 };
        }
        for f in kf + 1..=l {
            self.apply_delta(f);
        }
        self.scratch_frame = Some(l);
    }

    /// Applies the measurements of logical frame `f` to the scratch belief.
    fn apply_delta(&mut self, f: u64) {
        let slot = (f % self.cap as u64) as usize;
        let now = self.t[slot] as i32 - 1;
        let (h, w, r) = (self.height, self.width, self.d_sight);
        for a in 0..self.agents {
            let pose = self.poses[slot * self.agents + a];
            let off = (slot * self.agents + a) * self.meas_bytes;
            let bits = &self.meas[off..off + self.meas_bytes];
            let (belief, seen) = (&mut self.scratch.belief, &mut self.scratch.seen);
            let mut n = 0usize;
            for_each_span(pose.x, pose.y, r, h, w, |i, j0, j1| {
                let cells = i * w + j0..i * w + j1 + 1;
                seen[cells.clone()].fill(now);
                for b in &mut belief[cells] {
                    *b = (bits[n / 8] >> (n % 8)) & 1;
                    n += 1;
                }
            });
        }
    }

    /// Writes the vector observation of every rendered UAV of logical frame `l`.
    fn write_vectors(&mut self, l: u64, vectors: &mut [f32]) {
        let (vl, rendered) = (self.shape.vector_len, self.rendered());
        let slot = (l % self.cap as u64) as usize;
        let poses = &self.poses[slot * self.agents..(slot + 1) * self.agents];
        let last = &mut self.scratch.last_actions;
        last.clear();
        last.extend(self.last_actions[slot * self.agents..(slot + 1) * self.agents].iter().map(|&a| a as i32));
        for (k, a) in rendered.enumerate() {
            write_vector(self.kind, poses, last, a, &mut vectors[k * vl..(k + 1) * vl]);
        }
    }

    /// Renders the observation of every rendered UAV of logical frame `l` (whose belief is in
    /// the scratch buffers) into `images` and `vectors`, and its global state into `state`.
    fn render(&mut self, l: u64, images: &mut [f32], vectors: &mut [f32], state: Option<&mut [f32]>) {
        self.write_vectors(l, vectors);
        let slot = (l % self.cap as u64) as usize;
        let now = self.t[slot] as i32 - 1;
        let cells = SeenCells::new(&self.scratch.belief, &self.scratch.seen, now);
        let poses = &self.poses[slot * self.agents..(slot + 1) * self.agents];
        let il = self.shape.image_len();
        self.renderer.prepare_from(&cells);
        for (k, a) in self.rendered().enumerate() {
            self.renderer.render(self.kind, &poses[a], &mut images[k * il..(k + 1) * il]);
        }
        if let (Some(shape), Some(out)) = (self.state, state) {
            for (c, age) in self.scratch.age.iter_mut().enumerate() {
                *age = cells.age(c) as u8;
            }
            shape.write(&self.scratch.belief, &self.scratch.age, poses, out);
        }
    }

    /// Writes logical frame `f`'s observations and global state into the slices: copied from
    /// the cache when it holds them, else rebuilt (walking on from frame `from` of the same
    /// episode when the scratch buffers hold it), rendered and kept in the cache.
    fn frame_into(&mut self, f: u64, from: Option<u64>, images: &mut [f32], vectors: &mut [f32], state: &mut [f32]) {
        let slot = (f % self.cap as u64) as usize;
        let (el, il) = (self.entry_len(), images.len());
        if self.cache_frame.get(slot) == Some(&f) {
            let entry = &self.cache[slot * el..(slot + 1) * el];
            images.copy_from_slice(&entry[..il]);
            state.copy_from_slice(&entry[il..]);
            self.write_vectors(f, vectors);
            return;
        }
        match from {
            Some(l) if self.scratch_frame == Some(l) => {
                for g in l + 1..=f {
                    self.apply_delta(g);
                }
                self.scratch_frame = Some(f);
            }
            _ => self.rebuild(f),
        }
        self.render(f, images, vectors, Some(state));
        if self.caches() {
            let entry = &mut self.cache[slot * el..(slot + 1) * el];
            entry[..il].copy_from_slice(images);
            entry[il..].copy_from_slice(state);
            self.cache_frame[slot] = f;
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
        self.rebuild(l);
        self.render(l, images, vectors, None);
        true
    }

    /// UAVs per sampled transition: the team, or 1 with a view.
    pub fn sampled_agents(&self) -> usize {
        self.rendered().len()
    }

    /// Length of a sampled global state (0 without one).
    pub fn state_len(&self) -> usize {
        self.state.map_or(0, |s| s.len())
    }

    /// Samples `size` transitions uniformly (with replacement) into `batch`, each spanning up
    /// to `n_step` steps discounted by `gamma` (1: the one-step transitions of the paper).
    /// Returns `false` (and samples nothing) when no transition is stored yet.
    pub fn sample(
        &mut self,
        size: usize,
        n_step: usize,
        gamma: f64,
        rng: &mut impl rand::Rng,
        batch: &mut Batch,
    ) -> bool {
        let lo = self.oldest();
        if self.total < 2 || !(lo..self.total).any(|l| self.valid(l)) {
            return false;
        }
        let (il, vl, n) = (self.shape.image_len(), self.shape.vector_len, self.sampled_agents());
        let (team, first) = (self.agents, self.rendered().start);
        let sl = self.state_len();
        batch.states.resize(size * sl, 0.0);
        batch.next_states.resize(size * sl, 0.0);
        batch.size = size;
        batch.agents = n;
        batch.images.resize(size * n * il, 0.0);
        batch.next_images.resize(size * n * il, 0.0);
        batch.vectors.resize(size * n * vl, 0.0);
        batch.next_vectors.resize(size * n * vl, 0.0);
        batch.actions.resize(size * n, 0);
        batch.poses.resize(size * n, Pose::default());
        batch.next_poses.resize(size * n, Pose::default());
        batch.rewards.resize(size, 0.0);
        batch.discounts.resize(size, 0.0);
        batch.steps.resize(size, 0);
        batch.terminal.clear();
        batch.terminal.resize(size, 0.0);
        batch.frames.resize(size, 0);
        let mut images = std::mem::take(&mut batch.images);
        let mut next_images = std::mem::take(&mut batch.next_images);
        let mut vectors = std::mem::take(&mut batch.vectors);
        let mut next_vectors = std::mem::take(&mut batch.next_vectors);
        let mut states = std::mem::take(&mut batch.states);
        let mut next_states = std::mem::take(&mut batch.next_states);
        for b in 0..size {
            let l = loop {
                let l = rng.random_range(lo..self.total);
                if self.valid(l) {
                    break l;
                }
            };
            let slot = (l % self.cap as u64) as usize;
            // The next state: k steps on, fewer if the episode ends first.
            let (mut k, mut ret, mut disc) = (0u64, 0.0f64, 1.0f64);
            loop {
                let s = ((l + k) % self.cap as u64) as usize;
                if k >= n_step.max(1) as u64 || self.has_next[s] == 0 {
                    break;
                }
                ret += disc * self.rewards[s] as f64;
                disc *= gamma;
                k += 1;
            }
            let (img, vec, st) = (b * n * il..(b + 1) * n * il, b * n * vl..(b + 1) * n * vl, b * sl..(b + 1) * sl);
            self.frame_into(l, None, &mut images[img.clone()], &mut vectors[vec.clone()], &mut states[st.clone()]);
            self.frame_into(l + k, Some(l), &mut next_images[img], &mut next_vectors[vec], &mut next_states[st]);
            let next = ((l + k) % self.cap as u64) as usize;
            for a in 0..n {
                batch.actions[b * n + a] = self.actions[slot * team + first + a] as i64;
                batch.poses[b * n + a] = self.poses[slot * team + first + a];
                batch.next_poses[b * n + a] = self.poses[next * team + first + a];
            }
            batch.rewards[b] = ret as f32;
            batch.discounts[b] = disc as f32;
            batch.steps[b] = k as u32;
            batch.frames[b] = l;
        }
        batch.images = images;
        batch.next_images = next_images;
        batch.vectors = vectors;
        batch.next_vectors = next_vectors;
        batch.states = states;
        batch.next_states = next_states;
        true
    }

    /// Writes the whole memory to `path` (part of a checkpoint, so that a resumed run samples
    /// exactly what an uninterrupted one would).
    pub fn save(&self, path: &Path) -> Result<()> {
        let file = std::fs::File::create(path).map_err(LearnError::io(path))?;
        let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
        let mut put = |bytes: &[u8]| w.write_all(bytes).map_err(LearnError::io(path));
        put(MAGIC)?;
        for v in [
            self.cap as u64,
            self.key_every as u64,
            self.agents as u64,
            self.scratch.belief.len() as u64,
            self.kf_cap as u64,
            self.meas_bytes as u64,
            self.total,
            self.kf_total,
        ] {
            put(&v.to_le_bytes())?;
        }
        let mut buf = Vec::with_capacity(self.cap * 8);
        buf.extend(self.t.iter().flat_map(|v| v.to_le_bytes()));
        buf.extend(self.key.iter().flat_map(|v| v.to_le_bytes()));
        put(&buf)?;
        buf.clear();
        buf.extend(self.poses.iter().flat_map(|p| [p.x, p.y, p.psi, p.phi]).flat_map(|v| v.to_le_bytes()));
        put(&buf)?;
        buf.clear();
        buf.extend(self.last_actions.iter().map(|&v| v as u8));
        put(&buf)?;
        put(&self.meas)?;
        put(&self.actions)?;
        buf.clear();
        buf.extend(self.rewards.iter().flat_map(|v| v.to_le_bytes()));
        put(&buf)?;
        put(&self.has_next)?;
        buf.clear();
        buf.extend(self.kf_frame.iter().flat_map(|v| v.to_le_bytes()));
        put(&buf)?;
        put(&self.kf_belief)?;
        put(&self.kf_age)?;
        w.flush().map_err(LearnError::io(path))?;
        w.into_inner()
            .map_err(|e| LearnError::Io { path: path.into(), source: e.into_error() })?
            .sync_all()
            .map_err(LearnError::io(path))
    }

    /// Reads a memory written by [`Self::save`] into this one, which must have been created
    /// with the same config; a truncated or mismatched file is a [`LearnError::Corrupt`].
    pub fn load(&mut self, path: &Path) -> Result<()> {
        let file = std::fs::File::open(path).map_err(LearnError::io(path))?;
        let mut r = std::io::BufReader::with_capacity(1 << 20, file);
        let corrupt = |why: String| LearnError::corrupt(path, why);
        let mut get = |n: usize| -> Result<Vec<u8>> {
            let mut b = vec![0u8; n];
            r.read_exact(&mut b).map_err(|e| LearnError::corrupt(path, format!("replay file truncated ({e})")))?;
            Ok(b)
        };
        if get(8)? != MAGIC {
            return Err(corrupt("not a Firefront replay file (bad magic)".into()));
        }
        let mut header = [0u64; 8];
        for h in header.iter_mut() {
            *h = u64::from_le_bytes(get(8)?.try_into().expect("8 bytes"));
        }
        let expect = [
            self.cap as u64,
            self.key_every as u64,
            self.agents as u64,
            self.scratch.belief.len() as u64,
            self.kf_cap as u64,
            self.meas_bytes as u64,
        ];
        if header[..6] != expect {
            return Err(corrupt(format!("replay layout {:?} does not match the config's {:?}", &header[..6], expect)));
        }
        let (total, kf_total) = (header[6], header[7]);
        // Found by the loaders' fuzzer: counters near u64::MAX overflowed at the next push.
        if total > 1 << 53 || kf_total > total {
            return Err(corrupt(format!("replay counters {total} frames / {kf_total} keyframes are impossible")));
        }
        let t = get(self.cap * 2)?;
        let key = get(self.cap * 8)?;
        let poses = get(self.poses.len() * 32)?;
        let last = get(self.last_actions.len())?;
        let meas = get(self.meas.len())?;
        let actions = get(self.actions.len())?;
        let rewards = get(self.rewards.len() * 4)?;
        let has_next = get(self.has_next.len())?;
        let kf_frame = get(self.kf_cap * 8)?;
        let kf_belief = get(self.kf_belief.len())?;
        let kf_age = get(self.kf_age.len())?;
        let mut extra = [0u8; 1];
        if get_more(&mut r, &mut extra) {
            return Err(corrupt("replay file has trailing bytes".into()));
        }
        self.t = t.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect();
        self.key = key.chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().expect("8"))).collect();
        let f: Vec<f64> = poses.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8"))).collect();
        self.poses = f.chunks_exact(4).map(|p| Pose { x: p[0], y: p[1], psi: p[2], phi: p[3] }).collect();
        self.last_actions = last.into_iter().map(|v| v as i8).collect();
        self.meas = meas;
        self.actions = actions;
        self.rewards = rewards.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4"))).collect();
        self.has_next = has_next;
        self.kf_frame = kf_frame.chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().expect("8"))).collect();
        self.kf_belief = kf_belief;
        self.kf_age = kf_age;
        self.total = total;
        self.kf_total = kf_total;
        self.scratch_frame = None;
        self.cache_frame.fill(u64::MAX);
        Ok(())
    }
}

fn get_more(r: &mut impl Read, buf: &mut [u8]) -> bool {
    matches!(r.read(buf), Ok(n) if n > 0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use firefront_sim::{ObservationConfig, Observations};
    use rand::SeedableRng;

    fn cfg(kind: UavKind, agents: usize, obs: ObservationConfig) -> EnvConfig {
        let mut c = EnvConfig::paper(kind, agents);
        c.observation = obs;
        c
    }

    /// Plays `episodes` random episodes, storing frames, and checks that every stored frame
    /// renders exactly like the environment did.
    fn round_trip(env_cfg: EnvConfig, cap: usize, key_every: usize, episodes: usize) {
        let mut env = Env::new(env_cfg.clone()).unwrap();
        let mut mem = ReplayMemory::new(&env_cfg, cap, key_every);
        let shape = env.observation_shape();
        let n = env.agents();
        let mut obs = Observations::new(shape, n);
        let mut rendered: Vec<(u64, Vec<f32>, Vec<f32>)> = Vec::new();
        // Reward of the transition leaving each frame; None for an episode's last frame.
        let mut rewards: Vec<(u64, Option<f32>)> = Vec::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut actions = vec![0usize; n];
        for ep in 0..episodes {
            env.reset(100 + ep as u64);
            mem.push_reset(&env);
            env.observe(&mut obs).unwrap();
            rendered.push((mem.total_frames() - 1, obs.images.clone(), obs.vectors.clone()));
            while !env.is_over() {
                for a in actions.iter_mut() {
                    *a = rng.random_range(0..env.n_actions());
                }
                let info = env.step(&actions).unwrap();
                rewards.push((mem.total_frames() - 1, Some(info.reward as f32)));
                mem.push_step(&env, &actions, info.reward as f32);
                env.observe(&mut obs).unwrap();
                rendered.push((mem.total_frames() - 1, obs.images.clone(), obs.vectors.clone()));
            }
            rewards.push((mem.total_frames() - 1, None));
        }
        let mut img = vec![0.0; n * shape.image_len()];
        let mut vec = vec![0.0; n * shape.vector_len];
        let mut checked = 0;
        for (l, want_img, want_vec) in &rendered {
            if mem.observation(*l, &mut img, &mut vec) {
                assert_eq!(&img, want_img, "image of frame {l}");
                assert_eq!(&vec, want_vec, "vector of frame {l}");
                checked += 1;
            }
        }
        assert!(checked >= cap.min(rendered.len()) / 2, "checked only {checked}");
        // Sampled transitions: state and next state are the environment's renders, rewards
        // and discounts the n-step sums over the recorded rewards, cut at the episode's end.
        let (il, vl) = (shape.image_len(), shape.vector_len);
        let gamma = 0.9f64;
        for n_step in [1usize, 5, 400] {
            let mut batch = Batch::default();
            assert!(mem.sample(64, n_step, gamma, &mut rng, &mut batch));
            for b in 0..batch.size {
                let l = batch.frames[b];
                let (mut k, mut ret, mut disc) = (0u64, 0.0f64, 1.0f64);
                while k < n_step as u64 {
                    match rewards.iter().find(|r| r.0 == l + k).unwrap().1 {
                        Some(r) => ret += disc * r as f64,
                        None => break,
                    }
                    disc *= gamma;
                    k += 1;
                }
                assert!(k >= 1);
                assert_eq!(batch.steps[b] as u64, k, "frame {l}, n_step {n_step}");
                assert!((batch.rewards[b] as f64 - ret).abs() < 1e-4 * (1.0 + ret), "frame {l}");
                assert!((batch.discounts[b] as f64 - disc).abs() < 1e-6, "frame {l}");
                let s = rendered.iter().find(|r| r.0 == l).unwrap();
                let s2 = rendered.iter().find(|r| r.0 == l + k).unwrap();
                assert_eq!(&batch.images[b * n * il..(b + 1) * n * il], &s.1[..]);
                assert_eq!(&batch.vectors[b * n * vl..(b + 1) * n * vl], &s.2[..]);
                assert_eq!(&batch.next_images[b * n * il..(b + 1) * n * il], &s2.1[..]);
                assert_eq!(&batch.next_vectors[b * n * vl..(b + 1) * n * vl], &s2.2[..]);
                assert_eq!(batch.terminal[b], 0.0);
            }
        }
    }

    #[test]
    fn round_trip_fixed_wing_paper_observation() {
        round_trip(cfg(UavKind::FixedWing, 1, ObservationConfig::default()), 500, 32, 2);
    }

    #[test]
    fn round_trip_multi_copter_team_multiscale_wrapping() {
        // Capacity smaller than an episode: the ring wraps and frames lose their keyframe.
        round_trip(cfg(UavKind::MultiCopter, 3, ObservationConfig { size: 16, scales: vec![1, 4] }), 700, 7, 3);
    }

    #[test]
    fn views_and_global_states_are_the_envs() {
        // An INDI learner's view samples one UAV of the team; QMIX's memory the state too.
        let c = cfg(UavKind::FixedWing, 3, ObservationConfig { size: 8, scales: vec![2] });
        let state = StateShape { height: 100, width: 100, pool: 4, agents: 3, kind: UavKind::FixedWing };
        let mut env = Env::new(c.clone()).unwrap();
        let mut view = ReplayMemory::new(&c, 200, 8).with_view(1);
        let mut team = ReplayMemory::new(&c, 200, 8).with_state(state);
        let shape = env.observation_shape();
        let mut obs = Observations::new(shape, 3);
        let mut seen: Vec<(Vec<f32>, Vec<f32>, Vec<f32>)> = Vec::new();
        let mut s = vec![0.0; state.len()];
        env.reset(11);
        view.push_reset(&env);
        team.push_reset(&env);
        for k in 0..60usize {
            env.observe(&mut obs).unwrap();
            state.of_env(&env, &mut s);
            seen.push((obs.images.clone(), obs.vectors.clone(), s.clone()));
            let a = [k % 2, (k / 3) % 2, 1];
            let info = env.step(&a).unwrap();
            view.push_step(&env, &a, info.reward as f32);
            team.push_step(&env, &a, info.reward as f32);
        }
        let (il, vl) = (shape.image_len(), shape.vector_len);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let (mut bv, mut bt) = (Batch::default(), Batch::default());
        assert!(view.sample(16, 1, 0.9, &mut rng, &mut bv));
        assert!(team.sample(16, 1, 0.9, &mut rng, &mut bt));
        assert_eq!((bv.agents, bt.agents, bv.states.len()), (1, 3, 0));
        for b in 0..16 {
            let l = bv.frames[b] as usize;
            assert_eq!(&bv.images[b * il..(b + 1) * il], &seen[l].0[il..2 * il], "UAV 1's image");
            assert_eq!(&bv.vectors[b * vl..(b + 1) * vl], &seen[l].1[vl..2 * vl], "UAV 1's vector");
            let l = bt.frames[b] as usize;
            assert_eq!(&bt.images[b * 3 * il..(b + 1) * 3 * il], &seen[l].0[..]);
            let sl = state.len();
            assert_eq!(&bt.states[b * sl..(b + 1) * sl], &seen[l].2[..], "state of frame {l}");
            if l + 1 < seen.len() {
                assert_eq!(&bt.next_states[b * sl..(b + 1) * sl], &seen[l + 1].2[..], "next state of frame {l}");
            }
        }
    }

    #[test]
    fn cached_renders_sample_the_same_bits() {
        // A team with the global state, a view, n-step walks across keyframes, a wrapped ring
        // and a checkpoint reload (which empties the cache): every batch equals the uncached
        // memory's, and the cache is used.
        let c = cfg(UavKind::MultiCopter, 3, ObservationConfig { size: 8, scales: vec![1, 4] });
        let state = StateShape { height: 100, width: 100, pool: 4, agents: 3, kind: UavKind::MultiCopter };
        let mut env = Env::new(c.clone()).unwrap();
        let plain = [ReplayMemory::new(&c, 500, 7).with_state(state), ReplayMemory::new(&c, 500, 7).with_view(2)];
        let mut mems: Vec<[ReplayMemory; 2]> =
            plain.iter().map(|m| [m.clone(), m.clone().with_cache(1 << 30)]).collect();
        assert!(mems.iter().all(|[a, b]| !a.caches() && b.caches()));
        assert!(!plain[0].clone().with_cache(100 * 1024).caches(), "500 frames × 3 × 256 floats do not fit in 100 KiB");
        // The budget holds whatever a render becomes: a view set after the cache shrinks it.
        let late_view = ReplayMemory::new(&c, 500, 7).with_cache(1 << 30).with_view(2);
        assert_eq!(late_view.cache_bytes(), mems[1][1].cache_bytes());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let dir = tempfile::tempdir().unwrap();
        for ep in 0..3u64 {
            env.reset(40 + ep);
            mems.iter_mut().flatten().for_each(|m| m.push_reset(&env));
            while !env.is_over() {
                let a: Vec<usize> = (0..3).map(|_| rng.random_range(0..env.n_actions())).collect();
                let info = env.step(&a).unwrap();
                mems.iter_mut().flatten().for_each(|m| m.push_step(&env, &a, info.reward as f32));
                if env.t().is_multiple_of(40) {
                    for [a, b] in &mut mems {
                        if ep == 1 && env.t() == 160 {
                            let p = dir.path().join("r.bin");
                            b.save(&p).unwrap();
                            b.load(&p).unwrap();
                        }
                        let (mut ra, mut rb) = (rng.clone(), rng.clone());
                        let (mut ba, mut bb) = (Batch::default(), Batch::default());
                        for n_step in [1, 5, 20] {
                            assert!(a.sample(48, n_step, 0.9, &mut ra, &mut ba));
                            assert!(b.sample(48, n_step, 0.9, &mut rb, &mut bb));
                            assert_eq!(ba.frames, bb.frames);
                            for (x, y) in [
                                (&ba.images, &bb.images),
                                (&ba.next_images, &bb.next_images),
                                (&ba.vectors, &bb.vectors),
                            ]
                            .into_iter()
                            .chain([
                                (&ba.next_vectors, &bb.next_vectors),
                                (&ba.states, &bb.states),
                                (&ba.next_states, &bb.next_states),
                            ]) {
                                assert!(
                                    x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()),
                                    "frames {:?}",
                                    ba.frames
                                );
                            }
                            assert_eq!(
                                (&ba.rewards, &ba.discounts, &ba.actions),
                                (&bb.rewards, &bb.discounts, &bb.actions)
                            );
                        }
                    }
                }
            }
        }
        for [_, b] in &mems {
            let kept = b.cache_frame.iter().filter(|&&f| f != u64::MAX).count();
            assert!(kept > 100, "{kept} renders kept");
        }
    }

    #[test]
    fn paper_memory_fits_in_4_gib() {
        let mem = ReplayMemory::new(&cfg(UavKind::FixedWing, 1, ObservationConfig::default()), 800_000, 32);
        let gib = mem.bytes() as f64 / (1u64 << 30) as f64;
        assert!(gib <= 4.0, "{gib} GiB");
        assert!(mem.bytes_per_transition() < 600.0, "{} B", mem.bytes_per_transition());
    }

    #[test]
    fn save_load_and_truncation() {
        let c = cfg(UavKind::FixedWing, 1, ObservationConfig { size: 8, scales: vec![4] });
        let mut env = Env::new(c.clone()).unwrap();
        let mut mem = ReplayMemory::new(&c, 400, 16);
        env.reset(3);
        mem.push_reset(&env);
        for k in 0..100 {
            let info = env.step(&[k % 2]).unwrap();
            mem.push_step(&env, &[k % 2], info.reward as f32);
        }
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("replay.bin");
        mem.save(&p).unwrap();
        let mut back = ReplayMemory::new(&c, 400, 16);
        back.load(&p).unwrap();
        let mut r1 = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut r2 = r1.clone();
        let (mut b1, mut b2) = (Batch::default(), Batch::default());
        assert!(mem.sample(16, 3, 0.9, &mut r1, &mut b1));
        assert!(back.sample(16, 3, 0.9, &mut r2, &mut b2));
        assert_eq!(b1.images, b2.images);
        assert_eq!(b1.rewards, b2.rewards);
        let bytes = std::fs::read(&p).unwrap();
        std::fs::write(&p, &bytes[..bytes.len() - 10]).unwrap();
        let e = ReplayMemory::new(&c, 400, 16).load(&p).unwrap_err();
        assert!(e.to_string().contains("truncated"), "{e}");
    }
}

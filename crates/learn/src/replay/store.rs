//! The ring of compact team steps: the [`ReplayMemory`] itself, the frames and keyframes that
//! [`ReplayMemory::push_reset`] and [`ReplayMemory::push_step`] write into its rings, and which
//! of the stored transitions are still whole (their keyframe not yet overwritten) and can be
//! sampled. The struct also holds the other files' buffers (the sampling tasks' scratch of
//! `scratch.rs`, the view of `render.rs`, the cache of `cache.rs`) so that every file of
//! [`super`] is an `impl` block of the one memory.

use firefront_sim::observation::Renderer;
use firefront_sim::sensing::for_each_span;
use firefront_sim::{Env, EnvConfig, ObservationShape, Pose, UavKind};

use super::cache::RenderCache;
use super::own::{Own, OwnMaps};
use super::scratch::Scratch;
use crate::method::state::StateShape;

/// The compact replay memory. See the module docs.
#[derive(Debug, Clone)]
pub struct ReplayMemory {
    pub(super) cap: usize,
    pub(super) key_every: usize,
    pub(super) agents: usize,
    pub(super) kind: UavKind,
    pub(super) height: usize,
    pub(super) width: usize,
    pub(super) d_sight: f64,
    pub(super) shape: ObservationShape,
    pub(super) meas_bytes: usize,
    pub(super) belief_bytes: usize,
    // per frame, ring of `cap`
    pub(super) t: Vec<u16>,
    pub(super) key: Vec<u64>,
    /// The pose each UAV's footprint of reports was measured from: its true pose, shifted by
    /// its rounded position error under SPEC §10's localisation (`Env::report_shift`).
    pub(super) poses: Vec<Pose>,
    /// Under position error (SPEC §10), the poses each UAV believed it had: what its
    /// observation and the network's pose input were drawn from. Empty when localisation is
    /// exact in every world of the run (the poses above serve both).
    pub(super) believed: Vec<Pose>,
    /// In worlds where UAVs come and go (SPEC §10: launches, losses), 1 where the UAV is
    /// present at the frame (it acts from it and is in the observations drawn at it). Empty
    /// where every UAV is always present.
    pub(super) present: Vec<u8>,
    pub(super) last_actions: Vec<i8>,
    pub(super) meas: Vec<u8>,
    pub(super) actions: Vec<u8>,
    pub(super) rewards: Vec<f32>,
    pub(super) has_next: Vec<u8>,
    /// 1 where the frame's actions were a demonstration's (the heuristic's, `demo`).
    pub(super) demo: Vec<u8>,
    // keyframes, ring of `kf_cap`
    pub(super) kf_cap: usize,
    pub(super) kf_frame: Vec<u64>,
    pub(super) kf_belief: Vec<u8>,
    pub(super) kf_age: Vec<u8>,
    pub(super) total: u64,
    pub(super) kf_total: u64,
    /// One sampling task's buffers each (`scratch.rs`, `tasks.rs`); never empty, the first
    /// serving serial work.
    pub(super) scratch: Vec<Scratch>,
    /// The sampled transitions of the last batch, its first frame and steps each (`sample.rs`).
    pub(super) spans: Vec<(u64, u64)>,
    /// Per transition of the last batch sampled in parallel, whether its state and its next
    /// state were rendered rather than copied from the cache (`tasks.rs`).
    pub(super) fresh: Vec<[bool; 2]>,
    pub(super) view: Option<usize>,
    pub(super) state: Option<StateShape>,
    /// Bytes the render cache may take ([`Self::with_cache`]; 0: none).
    pub(super) cache_budget: usize,
    /// Renders kept by slot (`cache.rs`).
    pub(super) cache: RenderCache,
    /// Under restricted communication, the per-UAV maps' link history and keyframes (`own.rs`).
    pub(super) own: Option<Own>,
}

/// [`ReplayMemory::view_poses`] from the two rings, for callers that hold another field of
/// the memory mutably.
pub(super) fn view_poses<'a>(poses: &'a [Pose], believed: &'a [Pose], slot: usize, agents: usize) -> &'a [Pose] {
    let poses = if believed.is_empty() { poses } else { believed };
    &poses[slot * agents..(slot + 1) * agents]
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
        let changes = firefront_sim::roster::Roster::changes(&env_cfg.start, env_cfg.uav.loss_rate, agents);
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
            believed: if env_cfg.localisation.is_exact() {
                Vec::new()
            } else {
                vec![Pose::default(); capacity * agents]
            },
            present: if changes { vec![1; capacity * agents] } else { Vec::new() },
            last_actions: vec![0; capacity * agents],
            meas: vec![0; capacity * agents * meas_bytes],
            actions: vec![0; capacity * agents],
            rewards: vec![0.0; capacity],
            has_next: vec![0; capacity],
            demo: vec![0; capacity],
            kf_cap,
            kf_frame: vec![0; kf_cap],
            kf_belief: vec![0; kf_cap * belief_bytes],
            kf_age: vec![0; kf_cap * cells],
            total: 0,
            kf_total: 0,
            scratch: vec![Scratch::new(
                cells,
                Renderer::new(&env_cfg.observation, env_cfg.fire.height, env_cfg.fire.width),
            )],
            spans: Vec::new(),
            fresh: Vec::new(),
            view: None,
            state: None,
            cache_budget: 0,
            cache: RenderCache::default(),
            own: None,
        }
        .with_own_maps_if(!env_cfg.comm.is_full() || changes)
    }

    /// The memory with per-UAV rings and maps (`own.rs`) where `keep`: under restricted
    /// communication, and with team changes, which need the per-frame teammate flags.
    fn with_own_maps_if(mut self, keep: bool) -> Self {
        if keep {
            self.keep_own_maps();
        }
        self
    }

    /// Keeps per-UAV maps (`own.rs`) whatever `env_cfg` of [`Self::new`] said: for a run over
    /// several worlds (`train.scenarios`) of which some restrict communication (SPEC §8). Each
    /// frame then renders as its episode's world did: from the own maps where communication was
    /// restricted, from the team map where it was not.
    /// Call before the first push (a memory's frames are all of one kind until then).
    pub fn keep_own_maps(&mut self) {
        let (cells, agents) = (self.height * self.width, self.agents);
        if self.own.is_none() {
            self.own = Some(Own::new(self.agents, cells, self.cap, self.kf_cap));
        }
        for s in &mut self.scratch {
            s.own.get_or_insert_with(|| OwnMaps::new(agents, cells));
        }
    }

    /// Keeps each UAV's believed pose per frame whatever `env_cfg` of [`Self::new`] said: for a
    /// run over several worlds of which some have position error (SPEC §10). Before the first
    /// push.
    pub fn keep_believed_poses(&mut self) {
        if self.believed.is_empty() {
            self.believed = vec![Pose::default(); self.cap * self.agents];
        }
    }

    /// Keeps who is present at each frame whatever `env_cfg` of [`Self::new`] said (and the
    /// per-UAV rings, whose teammate flags it needs): for a run over several worlds of which
    /// some launch or lose UAVs (SPEC §10). Before the first push.
    pub fn keep_presence(&mut self) {
        self.keep_own_maps();
        if self.present.is_empty() {
            self.present = vec![1; self.cap * self.agents];
        }
    }

    /// Whether UAV `a` is present at ring slot `slot` (always, where the memory keeps no presence).
    pub(super) fn present_at(&self, slot: usize, a: usize) -> bool {
        self.present.is_empty() || self.present[slot * self.agents + a] == 1
    }

    /// The poses frame slot `slot`'s observations are drawn from: the believed ones where the
    /// memory keeps them, else the true ones.
    pub(super) fn view_poses(&self, slot: usize) -> &[Pose] {
        view_poses(&self.poses, &self.believed, slot, self.agents)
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
            + (self.poses.len() + self.believed.len()) * std::mem::size_of::<Pose>()
            + self.present.len()
            + self.last_actions.len()
            + self.meas.len()
            + self.actions.len()
            + self.rewards.len() * 4
            + self.has_next.len()
            + self.demo.len()
            + self.kf_frame.len() * 8
            + self.kf_belief.len()
            + self.kf_age.len()
            + self.own.as_ref().map_or(0, Own::bytes)
    }

    /// [`Self::bytes`] per stored transition.
    pub fn bytes_per_transition(&self) -> f64 {
        self.bytes() as f64 / self.cap as f64
    }

    pub(super) fn oldest(&self) -> u64 {
        self.total.saturating_sub(self.cap as u64)
    }

    /// Stores the first frame of an episode (right after `env.reset`).
    pub fn push_reset(&mut self, env: &Env) {
        debug_assert_eq!(env.t(), 0);
        self.write_frame(env);
    }

    /// Stores the step just taken: `actions` and `reward` complete the previous frame's
    /// transition (`demo`: the heuristic's actions of a demonstration episode), and the
    /// environment's new state becomes the next frame.
    pub fn push_step(&mut self, env: &Env, actions: &[usize], reward: f32, demo: bool) {
        assert!(self.total > 0, "push_step before push_reset");
        let prev = ((self.total - 1) % self.cap as u64) as usize;
        for (a, &act) in actions.iter().enumerate() {
            self.actions[prev * self.agents + a] = act as u8;
        }
        self.rewards[prev] = reward;
        self.has_next[prev] = 1;
        self.demo[prev] = demo as u8;
        self.write_frame(env);
    }

    fn write_frame(&mut self, env: &Env) {
        let slot = (self.total % self.cap as u64) as usize;
        let t = env.t();
        let map = env.belief_map();
        let belief = map.belief();
        let mut keyframe = None;
        if t.is_multiple_of(self.key_every) {
            let k = (self.kf_total % self.kf_cap as u64) as usize;
            keyframe = Some(k);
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
        self.demo[slot] = 0;
        self.rewards[slot] = 0.0;
        let (h, w, r) = (self.height, self.width, self.d_sight);
        for (a, (pose, &last)) in env.poses().iter().zip(env.last_actions()).enumerate() {
            let (sx, sy) = env.report_shift(a);
            let pose = &Pose { x: pose.x + sx as f64, y: pose.y + sy as f64, ..*pose };
            self.poses[slot * self.agents + a] = *pose;
            if !self.believed.is_empty() {
                self.believed[slot * self.agents + a] = env.believed_poses()[a];
            }
            if !self.present.is_empty() {
                self.present[slot * self.agents + a] = u8::from(env.present(a));
            }
            self.last_actions[slot * self.agents + a] = last as i8;
            self.actions[slot * self.agents + a] = 0;
            let off = (slot * self.agents + a) * self.meas_bytes;
            let bits = &mut self.meas[off..off + self.meas_bytes];
            bits.fill(0);
            // The UAV's own reports where they may differ from the team map's cells (noisy
            // sensing under §8): replayed in UAV order they also rebuild the team map, whose
            // cell is the last report.
            let reports = env.reports_of(a).filter(|r| !r.is_empty());
            let mut n = 0usize;
            for_each_span(pose.x, pose.y, r, h, w, |i, j0, j1| {
                for &b in &belief[i * w + j0..=i * w + j1] {
                    let b = reports.map_or(b, |rep| rep[n]);
                    bits[n / 8] |= (b & 1) << (n % 8);
                    n += 1;
                }
            });
            debug_assert!(n <= self.meas_bytes * 8);
        }
        if let Some(own) = self.own.as_mut() {
            own.write(env, slot, keyframe);
        }
        self.total += 1;
    }

    /// Whether the transition starting at logical frame `l` can be sampled.
    pub(super) fn valid(&self, l: u64) -> bool {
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
}

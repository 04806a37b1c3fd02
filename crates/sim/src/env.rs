//! The multi-agent wildfire-monitoring environment: one episode of SPEC §1–5.
//!
//! ```text
//! reset(seed)        fire simulated and pre-burnt, UAVs at random start poses, belief empty
//! step(actions)      one UAV step t, in SPEC §4's order:
//!                      1. every UAV acts and moves
//!                      2. every UAV measures the cells within d_sight
//!                      3. reward = distinct measured burning cells whose belief was 0
//!                      4. belief and coverage updated
//!                      5. burning_t and missed_t counted, M_t = missed_t / Σ_t burning_t
//!                      6. the fire steps if (t + 1) % n_fire_update == 0
//!                    truncated after step l − 1 (a time limit: learners still bootstrap)
//! observe(..)        every UAV's image and vector into caller-provided buffers
//! ```
//!
//! Under restricted communication (SPEC §8, `[comm]` other than perfect; see [`crate::comm`])
//! every UAV also measures into its own map in step 2, links are drawn and the maps of UAVs
//! that reach each other merged after step 4, and the own-map fire miss is counted in step 5.
//! Reward, fire miss and score stay on the team knowledge, the shared map, which is every
//! measurement merged; each UAV's observation is rendered from its own map, and the teammate
//! blocks of its vector of UAVs it does not reach are zeros ([`Observations::reachable`] says
//! which). With perfect communication none of this exists: no per-UAV maps, no link draws.
//!
//! In a world with SPEC §10's sources (noisy sensing, position error, disturbances, a base,
//! launches and losses; see [`uncertain`](self) for the step's order) the environment takes a
//! separate step, so the paper's keeps its code and cost. Reports, not truth, go into maps;
//! observations come from believed poses; absent UAVs take no action and are in nobody's
//! observation. [`Env::false_flags`] is the second metric beside the score. A config with a
//! scenario's per-episode ranges ([`crate::scenario`]) draws its world at every reset.
//!
//! The score (eq. 5) is `Σ_t M_t` over the episode, in `[0, 1]`, lower is better; it is
//! [`Env::score`] once the episode is over. Bad calls return an [`EnvError`]; nothing panics on
//! user input. The same seed and config give the same episode, bit for bit.

mod reports;
mod uncertain;

use crate::belief::BeliefMap;
use crate::comm::Comm;
use crate::config::EnvConfig;
use crate::error::EnvError;
use crate::observation::{ObservationShape, Renderer, hide_unreachable, write_vector};
use crate::seeds;
use crate::sensing::for_each_span;
use crate::timeline::{CellState, FireTimeline};
use crate::uav::{Dynamics, Pose, UavKind};

/// What one UAV step produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// Index of the step, `0 ≤ t < l`.
    pub t: usize,
    /// Team reward: distinct cells newly measured as burning.
    pub reward: u32,
    /// `burning_t`: cells burning after this step's measurements.
    pub burning: u32,
    /// `missed_t`: burning cells not flagged burning in the belief.
    pub missed: u32,
    /// Fire miss `M_t` (eq. 4).
    pub fire_miss: f64,
    /// Own-map fire miss (SPEC §8): the mean over UAVs of `M_t` computed on each UAV's own
    /// map; equal to `fire_miss` with perfect communication.
    pub own_fire_miss: f64,
    /// False flags (SPEC §10): the share of the cells flagged burning in the team knowledge
    /// that have never burnt; 0 when reports are the truth or nothing is flagged.
    pub false_flags: f64,
    /// The time limit was reached: this was the last step.
    pub truncated: bool,
}

/// Caller-owned observation buffers for a whole team, reused across steps.
#[derive(Debug, Clone, Default)]
pub struct Observations {
    /// Images, UAV-major: `agents × channels × size × size`.
    pub images: Vec<f32>,
    /// Vectors, UAV-major: `agents × vector_len`.
    pub vectors: Vec<f32>,
    /// Under restricted communication, per UAV the presence flag of each teammate block of its
    /// vector; `None` with perfect communication (every block present).
    reach: Option<Vec<bool>>,
}

impl Observations {
    /// Zeroed buffers of the right size for `shape` and `agents` UAVs.
    pub fn new(shape: ObservationShape, agents: usize) -> Self {
        Self {
            images: vec![0.0; agents * shape.image_len()],
            vectors: vec![0.0; agents * shape.vector_len],
            reach: None,
        }
    }

    /// Which teammate blocks of the vectors are present (SPEC §8): `None` with perfect
    /// communication (all of them); otherwise, UAV by UAV (as the vectors), `agents − 1` flags
    /// in block order (the other UAVs in index order), false for a teammate the UAV does not
    /// reach, whose block is zeros.
    pub fn reachable(&self) -> Option<&[bool]> {
        self.reach.as_deref()
    }

    /// Observations made elsewhere (a Python caller's) of `env`'s current step: `images` and
    /// `vectors` as [`Env::observe`] lays them out, with `env`'s presence flags.
    pub fn of_env(env: &Env, images: Vec<f32>, vectors: Vec<f32>) -> Self {
        Self { images, vectors, reach: env.reachable().map(<[bool]>::to_vec) }
    }

    /// Sets the presence flags from those of the environments, in order, that rendered into
    /// these buffers (`None` when they communicate perfectly).
    pub(crate) fn set_reachable<'a>(&mut self, flags: impl Iterator<Item = Option<&'a [bool]>>) {
        let mut flags = flags.peekable();
        if flags.peek().is_none_or(|f| f.is_none()) {
            self.reach = None;
            return;
        }
        let out = self.reach.get_or_insert_with(Vec::new);
        out.clear();
        for f in flags {
            out.extend_from_slice(f.unwrap_or_default());
        }
    }
}

/// One wildfire-monitoring episode with a team of UAVs.
#[derive(Debug, Clone)]
pub struct Env {
    cfg: EnvConfig,
    dynamics: Dynamics,
    shape: ObservationShape,
    timeline: FireTimeline,
    /// [`CellState`] per cell, row-major.
    state: Vec<u8>,
    fire_index: usize,
    map: BeliefMap,
    /// The per-UAV maps and links under restricted communication; `None` with perfect
    /// communication.
    comm: Option<Comm>,
    renderer: Renderer,
    /// The renderer's float grid predates a change of the belief map.
    grid_stale: bool,
    poses: Vec<Pose>,
    last_actions: Vec<i32>,
    t: usize,
    burning_now: u32,
    /// Cells burning now and flagged burning in the belief.
    detected_now: u32,
    /// `Σ_t burning_t` over the whole episode: the denominator of eq. (4).
    total_burning: u64,
    missed_sum: u64,
    /// `Σ_t Σ_a missed_t^a` on the UAVs' own maps (restricted communication only).
    own_missed_sum: u64,
    seed: u64,
    /// The config with a scenario's per-episode ranges; `None` for a fixed world.
    template: Option<Box<EnvConfig>>,
    /// SPEC §10's sources; `None` in the paper's world.
    uncertain: Option<Box<uncertain::Uncertain>>,
}

impl Env {
    /// A new environment, reset with seed 0. Fails on an invalid config.
    pub fn new(cfg: EnvConfig) -> Result<Self, EnvError> {
        cfg.validate()?;
        let cells = cfg.fire.height * cfg.fire.width;
        let shape = ObservationShape::of(&cfg);
        let mut env = Self {
            dynamics: Dynamics::new(&cfg.uav, &cfg.fire),
            shape,
            timeline: FireTimeline::simulate(&cfg.fire, 0, 0),
            state: vec![0; cells],
            fire_index: 0,
            map: Self::team_map(&cfg),
            comm: None,
            renderer: Renderer::new(&cfg.observation, cfg.fire.height, cfg.fire.width),
            grid_stale: true,
            poses: vec![Pose::default(); cfg.uav.agents],
            last_actions: vec![-1; cfg.uav.agents],
            t: 0,
            burning_now: 0,
            detected_now: 0,
            total_burning: 0,
            missed_sum: 0,
            own_missed_sum: 0,
            seed: 0,
            template: (!cfg.draws.is_empty()).then(|| Box::new(cfg.clone())),
            uncertain: None,
            cfg,
        };
        env.configure();
        env.reset(0);
        Ok(env)
    }

    /// Builds what follows from the config's values (not its shapes): the motion model, the
    /// maps' rule, the links, SPEC §10's sources. At construction, and at every reset of a
    /// drawn world.
    fn configure(&mut self) {
        let cfg = &self.cfg;
        self.dynamics = Dynamics::new(&cfg.uav, &cfg.fire);
        self.map = Self::team_map(cfg);
        if cfg.comm.is_full() {
            self.comm = None;
        } else {
            let comm =
                self.comm.get_or_insert_with(|| Comm::new(&cfg.comm, cfg.uav.agents, cfg.fire.height * cfg.fire.width));
            comm.configure(&cfg.comm, &self.map);
        }
        self.uncertain = uncertain::Uncertain::of(cfg);
    }

    /// Starts the episode of `seed`: draws and pre-burns the fire, places the UAVs.
    pub fn reset(&mut self, seed: u64) {
        if let Some(template) = &self.template {
            self.cfg = crate::scenario::draw(template, seed);
            self.configure();
        }
        let ep = &self.cfg.episode;
        self.seed = seed;
        self.timeline = FireTimeline::simulate(&self.cfg.fire, seed, FireTimeline::steps_for(&self.cfg));
        self.fire_index = ep.pre_burn_steps;
        self.timeline.state_at(self.fire_index, &mut self.state);
        self.total_burning = (0..ep.length)
            .map(|t| self.timeline.burning_count(ep.pre_burn_steps + t / ep.fire_update_every) as u64)
            .sum();
        self.map.clear();
        self.grid_stale = true;
        let mut rng = seeds::stream(seed, seeds::START_STREAM);
        for p in self.poses.iter_mut() {
            *p = self.dynamics.random_start(&mut rng);
        }
        self.last_actions.fill(-1);
        if let Some(comm) = &mut self.comm {
            comm.reset(seed, &self.poses);
            comm.fire_reset(&self.state);
        }
        self.t = 0;
        self.burning_now = self.timeline.burning_count(self.fire_index);
        self.detected_now = 0;
        self.missed_sum = 0;
        self.own_missed_sum = 0;
        self.reset_uncertain();
    }

    /// Checks a joint action without changing anything.
    pub fn check_actions(&self, actions: &[usize]) -> Result<(), EnvError> {
        if self.t >= self.cfg.episode.length {
            return Err(EnvError::EpisodeOver { length: self.cfg.episode.length });
        }
        if actions.len() != self.poses.len() {
            return Err(EnvError::ActionCount { expected: self.poses.len(), got: actions.len() });
        }
        let kind = self.cfg.uav.kind;
        if let Some((agent, &action)) = actions.iter().enumerate().find(|&(_, &a)| a >= kind.n_actions()) {
            return Err(EnvError::ActionOutOfRange { agent, action, n_actions: kind.n_actions(), kind: kind.name() });
        }
        Ok(())
    }

    /// One UAV step with one action per UAV.
    pub fn step(&mut self, actions: &[usize]) -> Result<StepInfo, EnvError> {
        if self.uncertain.is_some() {
            return self.step_uncertain(actions);
        }
        self.check_actions(actions)?;
        let t = self.t;
        // 1. act and move
        for ((pose, &a), last) in self.poses.iter_mut().zip(actions).zip(self.last_actions.iter_mut()) {
            self.dynamics.apply(pose, a);
            *last = a as i32;
        }
        // 2.–4. measure; a cell seen by several UAVs is rewarded once because the first
        // measurement already flags it, and every UAV measures the same true state.
        self.map.begin_step(t as i32);
        self.grid_stale = true;
        let (h, w, r) = (self.cfg.fire.height, self.cfg.fire.width, self.cfg.sensor.d_sight);
        let mut reward = 0u32;
        for pose in &self.poses {
            let (state, map) = (&self.state, &mut self.map);
            for_each_span(pose.x, pose.y, r, h, w, |i, j0, j1| {
                let first = i * w + j0;
                for (c, &s) in (first..).zip(&state[first..=i * w + j1]) {
                    let burning = (s == CellState::Burning as u8) as u8;
                    let before = map.measure(c, burning);
                    reward += (burning == 1 && before == 0) as u32;
                }
            });
        }
        self.detected_now += reward;
        let own_missed = if self.comm.is_some() { self.exchange(t) } else { None };
        Ok(self.finish_step(t, reward, own_missed, 0.0))
    }

    /// Steps 5 and 6 of both worlds' steps: `missed_t` and the fire misses counted against
    /// the fire as it is during step `t` (`own_missed`: `Σ_a missed_t^a` under §8), then the
    /// fire step if one is due.
    #[inline]
    fn finish_step(&mut self, t: usize, reward: u32, own_missed: Option<u64>, false_flags: f64) -> StepInfo {
        let missed = self.burning_now - self.detected_now;
        self.missed_sum += missed as u64;
        let fire_miss = self.fraction(missed as u64);
        let own_fire_miss = match own_missed {
            Some(m) => {
                self.own_missed_sum += m;
                self.mean_fraction(m)
            }
            None => fire_miss,
        };
        let burning = self.burning_now;
        self.t += 1;
        let truncated = self.t >= self.cfg.episode.length;
        // A fire step due after the last UAV step would be observed by nobody.
        if self.t.is_multiple_of(self.cfg.episode.fire_update_every) && !truncated {
            self.advance_fire();
        }
        StepInfo { t, reward, burning, missed, fire_miss, own_fire_miss, false_flags, truncated }
    }

    /// Restricted communication in step `t`: every UAV measures into its own map, links are
    /// drawn and maps merged; returns `Σ_a missed_t^a` on the own maps (`None` with perfect
    /// communication, where there is nothing to do). Out of line, as the restricted observation:
    /// the default path's code stays as it was.
    #[inline(never)]
    fn exchange(&mut self, t: usize) -> Option<u64> {
        let comm = self.comm.as_mut()?;
        comm.begin_step(t as i32);
        let (h, w, r) = (self.cfg.fire.height, self.cfg.fire.width, self.cfg.sensor.d_sight);
        for (a, pose) in self.poses.iter().enumerate() {
            let (state, mut own) = (&self.state, comm.own(a));
            for_each_span(pose.x, pose.y, r, h, w, |i, j0, j1| {
                let (first, last) = (i * w + j0, i * w + j1);
                own.wrote(first, last);
                let map = own.map();
                for (c, &s) in (first..).zip(&state[first..=last]) {
                    map.measure(c, (s == CellState::Burning as u8) as u8);
                }
            });
        }
        comm.exchange(&self.poses);
        Some(comm.missed())
    }

    fn advance_fire(&mut self) {
        self.fire_index += 1;
        let (ign, ext) = self.timeline.events(self.fire_index);
        let belief = self.map.belief();
        // An igniting cell has never burnt, so in the paper's world its belief is 0: it is
        // missed until seen. Where reports can be wrong (SPEC §10) a false alarm may have
        // flagged it already: then it is detected, and no longer a false flag.
        if let Some(u) = self.uncertain.as_mut() {
            u.ignite(ign, belief, &mut self.detected_now);
        }
        for &c in ext {
            self.detected_now -= belief[c as usize] as u32;
        }
        self.burning_now = self.burning_now + ign.len() as u32 - ext.len() as u32;
        self.timeline.apply(self.fire_index, &mut self.state);
        if let Some(comm) = &mut self.comm {
            comm.fire_stepped(&self.state, ign);
        }
    }

    fn fraction(&self, missed: u64) -> f64 {
        if self.total_burning == 0 { 0.0 } else { missed as f64 / self.total_burning as f64 }
    }

    /// [`Self::fraction`] of `missed / agents` (a sum over the UAVs' own maps), rounded once, so
    /// that UAVs that all miss `m` cells give exactly `fraction(m)`.
    fn mean_fraction(&self, missed: u64) -> f64 {
        let n = self.poses.len() as u64;
        if self.total_burning == 0 { 0.0 } else { missed as f64 / (self.total_burning * n) as f64 }
    }

    /// Writes every UAV's observation for the current state into `obs`.
    pub fn observe(&mut self, obs: &mut Observations) -> Result<(), EnvError> {
        self.observe_slices(&mut obs.images, &mut obs.vectors)?;
        obs.set_reachable(std::iter::once(self.reachable()));
        Ok(())
    }

    /// [`Self::observe`] into any buffers laid out as [`Observations`] (e.g. memory owned by
    /// NumPy arrays, so that the Python package renders without a copy); the presence flags of
    /// the teammate blocks are [`Self::reachable`].
    pub fn observe_slices(&mut self, images: &mut [f32], vectors: &mut [f32]) -> Result<(), EnvError> {
        let n = self.poses.len();
        check_len("images", n * self.shape.image_len(), images.len())?;
        check_len("vectors", n * self.shape.vector_len, vectors.len())?;
        self.observe_into(images, vectors);
        Ok(())
    }

    /// [`Self::observe`] on raw slices whose lengths the caller has checked.
    pub(crate) fn observe_into(&mut self, images: &mut [f32], vectors: &mut [f32]) {
        if self.uncertain.is_some() {
            let (il, vl) = (self.shape.image_len(), self.shape.vector_len);
            for a in 0..self.poses.len() {
                self.observe_uncertain(a, &mut images[a * il..(a + 1) * il], &mut vectors[a * vl..(a + 1) * vl]);
            }
            return;
        }
        if self.comm.is_some() {
            return self.observe_restricted(images, vectors);
        }
        self.prepare_grid();
        let kind = self.cfg.uav.kind;
        let (il, vl) = (self.shape.image_len(), self.shape.vector_len);
        for (a, pose) in self.poses.iter().enumerate() {
            self.renderer.render(kind, pose, &mut images[a * il..(a + 1) * il]);
            write_vector(kind, &self.poses, &self.last_actions, a, &mut vectors[a * vl..(a + 1) * vl]);
        }
    }

    /// [`Self::observe_into`] under restricted communication.
    #[inline(never)]
    fn observe_restricted(&mut self, images: &mut [f32], vectors: &mut [f32]) {
        let (il, vl) = (self.shape.image_len(), self.shape.vector_len);
        for a in 0..self.poses.len() {
            self.observe_own(a, &mut images[a * il..(a + 1) * il], &mut vectors[a * vl..(a + 1) * vl]);
        }
    }

    /// UAV `a`'s observation under restricted communication: the image from its own map, the
    /// vector without the teammates it does not reach.
    #[inline(never)]
    fn observe_own(&mut self, a: usize, image: &mut [f32], vector: &mut [f32]) {
        let comm = self.comm.as_ref().expect("restricted communication");
        // The renderer's planes now hold this UAV's map, not the team's.
        self.renderer.prepare(comm.map(a));
        self.grid_stale = true;
        let kind = self.cfg.uav.kind;
        self.renderer.render(kind, &self.poses[a], image);
        write_vector(kind, &self.poses, &self.last_actions, a, vector);
        let others = self.poses.len() - 1;
        hide_unreachable(kind, &comm.reachable()[a * others..(a + 1) * others], vector);
    }

    /// UAV `a`'s observation in a world with SPEC §10's sources: from its own map under §8
    /// (else the team's), centred on its believed pose, the believed poses of the teammates it
    /// reaches and that are present.
    #[inline(never)]
    fn observe_uncertain(&mut self, a: usize, image: &mut [f32], vector: &mut [f32]) {
        let u = self.uncertain.as_ref().expect("an uncertain world");
        match &self.comm {
            Some(comm) => {
                self.renderer.prepare(comm.map(a));
                self.grid_stale = true;
            }
            None if self.grid_stale => {
                self.renderer.prepare(&self.map);
                self.grid_stale = false;
            }
            None => {}
        }
        let kind = self.cfg.uav.kind;
        self.renderer.render(kind, &u.believed[a], image);
        write_vector(kind, &u.believed, &self.last_actions, a, vector);
        let others = self.poses.len() - 1;
        hide_unreachable(kind, &u.blocks[a * others..(a + 1) * others], vector);
    }

    /// Converts the belief and coverage for rendering, once per change of the map.
    fn prepare_grid(&mut self) {
        if self.grid_stale {
            self.renderer.prepare(&self.map);
            self.grid_stale = false;
        }
    }

    /// Writes one UAV's image and vector.
    pub fn observe_agent(&mut self, agent: usize, image: &mut [f32], vector: &mut [f32]) -> Result<(), EnvError> {
        if agent >= self.poses.len() {
            return Err(EnvError::AgentOutOfRange { agent, agents: self.poses.len() });
        }
        check_len("image", self.shape.image_len(), image.len())?;
        check_len("vector", self.shape.vector_len, vector.len())?;
        if self.uncertain.is_some() {
            self.observe_uncertain(agent, image, vector);
            return Ok(());
        }
        if self.comm.is_some() {
            self.observe_own(agent, image, vector);
            return Ok(());
        }
        self.prepare_grid();
        self.renderer.render(self.cfg.uav.kind, &self.poses[agent], image);
        write_vector(self.cfg.uav.kind, &self.poses, &self.last_actions, agent, vector);
        Ok(())
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }

    /// Shapes of one UAV's observation.
    pub fn observation_shape(&self) -> ObservationShape {
        self.shape
    }

    /// Actions per UAV.
    pub fn n_actions(&self) -> usize {
        self.cfg.uav.kind.n_actions()
    }

    /// Team size.
    pub fn agents(&self) -> usize {
        self.poses.len()
    }

    /// UAV model.
    pub fn kind(&self) -> UavKind {
        self.cfg.uav.kind
    }

    /// Seed of the current episode.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Steps taken in this episode.
    pub fn t(&self) -> usize {
        self.t
    }

    /// Whether the time limit has been reached.
    pub fn is_over(&self) -> bool {
        self.t >= self.cfg.episode.length
    }

    /// UAV poses.
    pub fn poses(&self) -> &[Pose] {
        &self.poses
    }

    /// Each UAV's last action (−1 before the first step).
    pub fn last_actions(&self) -> &[i32] {
        &self.last_actions
    }

    /// The motion model.
    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
    }

    /// The team's belief and coverage: under restricted communication the team knowledge,
    /// every UAV's map merged (SPEC §8).
    pub fn belief_map(&self) -> &BeliefMap {
        &self.map
    }

    /// Whether communication is restricted (SPEC §8): each UAV then has its own map.
    pub fn is_restricted(&self) -> bool {
        self.comm.is_some()
    }

    /// The map UAV `agent` acts on: its own under restricted communication, else the team's.
    /// Panics if `agent` is out of range.
    pub fn map_of(&self, agent: usize) -> &BeliefMap {
        assert!(agent < self.poses.len(), "map_of: UAV {agent} of a team of {}", self.poses.len());
        self.comm.as_ref().map_or(&self.map, |c| c.map(agent))
    }

    /// Whether UAVs `a` and `b` merged their maps in the last step (directly or by relay, SPEC
    /// §8), whoever is present now: a UAV lost in that step took part in its exchange. Always
    /// true with perfect communication.
    pub fn exchanged(&self, a: usize, b: usize) -> bool {
        self.comm.as_ref().is_none_or(|c| c.reaches(a, b))
    }

    /// Whether UAV `a` reaches UAV `b` this step (directly or by relay); always true with
    /// perfect communication.
    pub fn reaches(&self, a: usize, b: usize) -> bool {
        self.comm.as_ref().is_none_or(|c| c.reaches(a, b)) && self.present(a) && self.present(b)
    }

    /// UAV `agent`'s reports of the last step (0 or 1 per cell of its footprint, in
    /// [`crate::sensing::for_each_span`] order), where they can differ from what the team map
    /// holds there: with noisy sensing under restricted communication (SPEC §8, §10), where
    /// two UAVs seeing one cell may report it differently and each keeps its own. `None` in
    /// every other world (the team map's cells of the footprint are the reports); empty after a
    /// reset and for an absent UAV.
    pub fn reports_of(&self, agent: usize) -> Option<&[u8]> {
        let u = self.uncertain.as_ref().filter(|u| u.keeps_reports)?;
        u.reports.get(agent).map(Vec::as_slice)
    }

    /// Whether UAV `a` is present now (SPEC §10: launched and not lost); always true without
    /// launches and losses.
    pub fn present(&self, a: usize) -> bool {
        self.uncertain.as_ref().is_none_or(|u| u.present(a))
    }

    /// Every UAV's presence now; `None` when no UAV can be absent in this world.
    pub fn presence(&self) -> Option<&[bool]> {
        self.uncertain.as_ref()?.roster.as_ref().map(|r| r.all())
    }

    /// Whether UAVs can be absent in this world (launches or losses, SPEC §10).
    pub fn team_changes(&self) -> bool {
        self.uncertain.as_ref().is_some_and(|u| u.roster.is_some())
    }

    /// The poses the UAVs believe they have (SPEC §10): the true poses plus the position
    /// error; [`Self::poses`] when localisation is exact.
    pub fn believed_poses(&self) -> &[Pose] {
        match &self.uncertain {
            Some(u) => &u.believed,
            None => &self.poses,
        }
    }

    /// UAV `a`'s position error `(e_x, e_y)` in cells (0 when localisation is exact).
    pub fn position_error(&self, a: usize) -> (f64, f64) {
        self.uncertain.as_ref().and_then(|u| u.error.as_ref()).map_or((0.0, 0.0), |e| e.error(a))
    }

    /// The whole cells `(s_x, s_y)` by which UAV `a`'s reports of the last step were shifted:
    /// its position error rounded (SPEC §10); `(0, 0)` when localisation is exact. Its reports
    /// cover the footprint of its true position shifted by them.
    pub fn report_shift(&self, a: usize) -> (i64, i64) {
        self.uncertain.as_ref().and_then(|u| u.error.as_ref()).map_or((0, 0), |e| e.shift(a))
    }

    /// Whether this is a world with any of SPEC §10's sources acting during the episode.
    pub fn is_uncertain(&self) -> bool {
        self.uncertain.is_some()
    }

    /// The false flags so far (SPEC §10): the mean over the steps taken of the share of flagged
    /// cells that have never burnt; 0 when reports are the truth.
    pub fn false_flags(&self) -> f64 {
        match &self.uncertain {
            Some(u) if self.t > 0 => u.false_flag_sum / self.t as f64,
            _ => 0.0,
        }
    }

    /// Whether the direct link between UAVs `a ≠ b` works this step; always true with perfect
    /// communication.
    pub fn linked(&self, a: usize, b: usize) -> bool {
        self.comm.as_ref().is_none_or(|c| c.linked(a, b))
    }

    /// The presence flags of every UAV's teammate blocks now, as [`Observations::reachable`]:
    /// `None` with perfect communication.
    pub fn reachable(&self) -> Option<&[bool]> {
        match &self.uncertain {
            Some(u) if self.comm.is_some() || u.roster.is_some() => Some(&u.blocks),
            _ => self.comm.as_ref().map(Comm::reachable),
        }
    }

    /// Mutable belief map, for hand-built scenarios and tests.
    pub fn belief_map_mut(&mut self) -> &mut BeliefMap {
        self.grid_stale = true;
        &mut self.map
    }

    /// Sets the UAV poses, for hand-built scenarios and tests.
    pub fn set_poses(&mut self, poses: &[Pose]) -> Result<(), EnvError> {
        if poses.len() != self.poses.len() {
            return Err(EnvError::ActionCount { expected: self.poses.len(), got: poses.len() });
        }
        self.poses.copy_from_slice(poses);
        Ok(())
    }

    /// [`CellState`] of every cell, row-major.
    pub fn cell_states(&self) -> &[u8] {
        &self.state
    }

    /// The episode's fire history.
    pub fn timeline(&self) -> &FireTimeline {
        &self.timeline
    }

    /// Burning cells now.
    pub fn burning_now(&self) -> u32 {
        self.burning_now
    }

    /// `Σ_t burning_t` over the whole episode (the denominator of eq. 4).
    pub fn total_burning(&self) -> u64 {
        self.total_burning
    }

    /// The score so far, `Σ M_t` over the steps taken: the paper's score (eq. 5) once the
    /// episode is over.
    pub fn score(&self) -> f64 {
        self.fraction(self.missed_sum)
    }

    /// The own-map score so far (SPEC §8): `Σ_t` of the own-map fire miss, the mean over UAVs
    /// of the score on each UAV's own map; [`Self::score`] with perfect communication.
    pub fn own_score(&self) -> f64 {
        match self.comm {
            Some(_) => self.mean_fraction(self.own_missed_sum),
            None => self.score(),
        }
    }
}

fn check_len(name: &'static str, expected: usize, got: usize) -> Result<(), EnvError> {
    if expected == got { Ok(()) } else { Err(EnvError::BufferSize { name, expected, got }) }
}

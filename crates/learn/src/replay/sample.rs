//! n-step sampling into a [`Batch`]: transitions drawn uniformly from those stored, in order
//! from the sampler's generator, their discounted rewards summed over up to `n_step` steps of
//! the episode, and both ends rendered through `cache.rs`, in tasks side by side (`tasks.rs`)
//! where a pool is given.

use firefront_sim::Pose;
use rand::RngExt;

use super::store::ReplayMemory;
use super::tasks::Ends;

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
    /// Under restricted communication, per UAV of the state the presence flag of each teammate
    /// block of its vector (as `firefront_sim::Observations::reachable`), `[size, agents,
    /// team − 1]`; empty with perfect communication (every block present).
    pub reach: Vec<bool>,
    /// The flags of the next state.
    pub next_reach: Vec<bool>,
    /// UAV poses of the state, `[size, agents]`: the believed ones under position error (SPEC
    /// §10), as the network's pose input took them.
    pub poses: Vec<Pose>,
    /// UAV poses of the next state.
    pub next_poses: Vec<Pose>,
    /// In worlds where UAVs come and go (SPEC §10), 1 where the UAV is present at the state
    /// (it acts from it), `[size, agents]`; empty where every UAV always is.
    pub present: Vec<f32>,
    /// The same at the next state.
    pub next_present: Vec<f32>,
    /// Actions taken, `[size, agents]`.
    pub actions: Vec<i64>,
    /// Team rewards, `[size]`: with n-step returns the discounted sum
    /// `r_l + γ r_{l+1} + … + γ^{k−1} r_{l+k−1}` over the `k` steps to the next state.
    pub rewards: Vec<f32>,
    /// Discount of each next state's value, `γ^k`, `k` the steps to it (`n_step`, fewer where
    /// the episode ends first), `[size]`.
    pub discounts: Vec<f32>,
    /// 1 where the next state is terminal (never in this environment: the episode end is a
    /// time limit, whose target bootstraps), `[size]`.
    pub terminal: Vec<f32>,
    /// 1 where the transition's actions are a demonstration's (the heuristic's), `[size]`.
    pub demo: Vec<f32>,
    /// Global states `[size, state_len]` (QMIX's memory only, else empty).
    pub states: Vec<f32>,
    /// Global states of the next states.
    pub next_states: Vec<f32>,
}

impl ReplayMemory {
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
        self.sample_spans_on(None, size, n_step, gamma, rng, batch, |_, _| {})
    }

    /// [`Self::sample`] with the batch's frames rebuilt and rendered in tasks on `pool` (`None`:
    /// on the calling thread, in order). The transitions are drawn as without a pool and the
    /// tasks depend on `size` only, so the batch is the same, bit for bit, at any thread count.
    pub fn sample_on(
        &mut self,
        pool: Option<&rayon::ThreadPool>,
        size: usize,
        n_step: usize,
        gamma: f64,
        rng: &mut impl rand::Rng,
        batch: &mut Batch,
    ) -> bool {
        self.sample_spans_on(pool, size, n_step, gamma, rng, batch, |_, _| {})
    }

    /// [`Self::sample`], telling `span` the first frame `l` and the steps `k` of each sampled
    /// transition in batch order, which a batch does not carry: the tests check them against
    /// the environment's record, training needs only the rewards and discounts.
    #[cfg(test)]
    pub(super) fn sample_spans(
        &mut self,
        size: usize,
        n_step: usize,
        gamma: f64,
        rng: &mut impl rand::Rng,
        batch: &mut Batch,
        span: impl FnMut(u64, u64),
    ) -> bool {
        self.sample_spans_on(None, size, n_step, gamma, rng, batch, span)
    }

    /// [`Self::sample_spans`] on `pool` ([`Self::sample_on`]).
    #[allow(clippy::too_many_arguments)]
    fn sample_spans_on(
        &mut self,
        pool: Option<&rayon::ThreadPool>,
        size: usize,
        n_step: usize,
        gamma: f64,
        rng: &mut impl rand::Rng,
        batch: &mut Batch,
        mut span: impl FnMut(u64, u64),
    ) -> bool {
        let lo = self.oldest();
        if self.total < 2 || !(lo..self.total).any(|l| self.valid(l)) {
            return false;
        }
        let (il, vl, n) = (self.shape.image_len(), self.shape.vector_len, self.sampled_agents());
        let (team, first) = (self.agents, self.rendered().start);
        let (sl, rl) = (self.state_len(), self.reach_len());
        batch.reach.resize(size * n * rl, false);
        batch.next_reach.resize(size * n * rl, false);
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
        batch.terminal.clear();
        batch.terminal.resize(size, 0.0);
        batch.demo.resize(size, 0.0);
        let presence = if self.present.is_empty() { 0 } else { size * n };
        batch.present.resize(presence, 1.0);
        batch.next_present.resize(presence, 1.0);
        // The draws, in batch order from the one generator; the frames are rendered after.
        let mut spans = std::mem::take(&mut self.spans);
        spans.clear();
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
            let next = ((l + k) % self.cap as u64) as usize;
            for a in 0..n {
                batch.actions[b * n + a] = self.actions[slot * team + first + a] as i64;
                if presence > 0 {
                    batch.present[b * n + a] = f32::from(u8::from(self.present_at(slot, first + a)));
                    batch.next_present[b * n + a] = f32::from(u8::from(self.present_at(next, first + a)));
                }
                batch.poses[b * n + a] = self.view_poses(slot)[first + a];
                batch.next_poses[b * n + a] = self.view_poses(next)[first + a];
            }
            batch.rewards[b] = ret as f32;
            batch.discounts[b] = disc as f32;
            batch.demo[b] = self.demo[slot] as f32;
            span(l, k);
            spans.push((l, k));
        }
        let ends = Ends {
            images: &mut batch.images,
            next_images: &mut batch.next_images,
            vectors: &mut batch.vectors,
            next_vectors: &mut batch.next_vectors,
            reach: &mut batch.reach,
            next_reach: &mut batch.next_reach,
            states: &mut batch.states,
            next_states: &mut batch.next_states,
        };
        match pool {
            None => self.render_serially(&spans, ends),
            Some(pool) => self.render_in_tasks(pool, &spans, ends),
        }
        self.spans = spans;
        true
    }
}

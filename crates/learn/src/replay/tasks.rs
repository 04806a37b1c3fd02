//! The frames of a sampled batch rebuilt and rendered in tasks: the batch's transitions in
//! [`TASKS`] runs of consecutive batch positions, fixed by the batch size and never by the
//! thread count, each run rebuilt and rendered by one task in its own scratch buffers
//! (`scratch.rs`, one per task index, kept in the memory) while every task only reads the
//! memory's rings and render cache. A transition's state and next state stay in one task, so
//! the next state walks on from the state's maps as in a serial sampling. A frame's render
//! depends on the stored frames only (`tests.rs`), so the batch is the same, bit for bit, at any
//! thread count and the same as a serial sampling's. What the tasks rendered is kept in the
//! cache afterwards, in batch order: a frame sampled twice in one batch is rendered twice, to
//! the same bits, where the serial sampling copies it the second time. Without a pool the whole batch is
//! one run on the calling thread, in order, keeping each render at once: the serial sampling.
//! Every frame comes through `frame_into`: from the cache, or rebuilt and rendered.

use rayon::prelude::*;

use super::cache::RenderCache;
use super::scratch::Scratch;
use super::store::ReplayMemory;

/// A batch's transitions are split into at most this many tasks of consecutive batch positions
/// (a batch of 64: 16 of 4), whatever the threads.
const TASKS: usize = 16;

/// The batch buffers that rendering writes, from some first transition on (`sample.rs`).
pub(super) struct Ends<'a> {
    pub(super) images: &'a mut [f32],
    pub(super) next_images: &'a mut [f32],
    pub(super) vectors: &'a mut [f32],
    pub(super) next_vectors: &'a mut [f32],
    pub(super) reach: &'a mut [bool],
    pub(super) next_reach: &'a mut [bool],
    pub(super) states: &'a mut [f32],
    pub(super) next_states: &'a mut [f32],
}

/// Lengths per transition of the buffers of [`Ends`]: image floats, vector floats, teammate
/// flags, state floats (each for all sampled UAVs).
#[derive(Clone, Copy)]
struct Lens {
    image: usize,
    vector: usize,
    reach: usize,
    state: usize,
}

/// `s` split after `at` items (all of it where shorter).
fn split<T>(s: &mut [T], at: usize) -> (&mut [T], &mut [T]) {
    s.split_at_mut(at.min(s.len()))
}

impl<'a> Ends<'a> {
    /// The buffers of the first `t` transitions, and those of the rest.
    fn split(self, t: usize, n: Lens) -> (Ends<'a>, Ends<'a>) {
        let (images, images2) = split(self.images, t * n.image);
        let (next_images, next_images2) = split(self.next_images, t * n.image);
        let (vectors, vectors2) = split(self.vectors, t * n.vector);
        let (next_vectors, next_vectors2) = split(self.next_vectors, t * n.vector);
        let (reach, reach2) = split(self.reach, t * n.reach);
        let (next_reach, next_reach2) = split(self.next_reach, t * n.reach);
        let (states, states2) = split(self.states, t * n.state);
        let (next_states, next_states2) = split(self.next_states, t * n.state);
        (
            Ends { images, next_images, vectors, next_vectors, reach, next_reach, states, next_states },
            Ends {
                images: images2,
                next_images: next_images2,
                vectors: vectors2,
                next_vectors: next_vectors2,
                reach: reach2,
                next_reach: next_reach2,
                states: states2,
                next_states: next_states2,
            },
        )
    }
}

impl ReplayMemory {
    /// The buffer lengths of one sampled transition.
    fn lens(&self) -> Lens {
        let n = self.sampled_agents();
        Lens {
            image: n * self.shape.image_len(),
            vector: n * self.shape.vector_len,
            reach: n * self.reach_len(),
            state: self.state_len(),
        }
    }

    /// Renders the state and the next state of the transitions `spans` (first frame, steps) into
    /// `ends`, one after the other in `s`, and into `fresh` per transition whether each end was
    /// rendered rather than copied from `cache`.
    fn render_run(
        &self,
        s: &mut Scratch,
        cache: &RenderCache,
        spans: &[(u64, u64)],
        ends: Ends<'_>,
        fresh: &mut [[bool; 2]],
    ) {
        let n = self.lens();
        let mut rest = ends;
        for (&(l, k), fresh) in spans.iter().zip(fresh) {
            let (e, tail) = rest.split(1, n);
            rest = tail;
            fresh[0] = self.frame_into(s, cache, l, None, e.images, e.vectors, e.reach, e.states);
            fresh[1] =
                self.frame_into(s, cache, l + k, Some(l), e.next_images, e.next_vectors, e.next_reach, e.next_states);
        }
    }

    /// The batch's frames on the calling thread, in order, each render kept at once.
    pub(super) fn render_serially(&mut self, spans: &[(u64, u64)], ends: Ends<'_>) {
        let (mut scratch, mut cache) = (std::mem::take(&mut self.scratch), std::mem::take(&mut self.cache));
        let (n, cap, s) = (self.lens(), self.cap as u64, &mut scratch[0]);
        let mut rest = ends;
        for &(l, k) in spans {
            let (e, tail) = rest.split(1, n);
            rest = tail;
            if self.frame_into(s, &cache, l, None, e.images, e.vectors, e.reach, e.states) {
                cache.keep((l % cap) as usize, l, e.images, e.states);
            }
            let f = l + k;
            if self.frame_into(s, &cache, f, Some(l), e.next_images, e.next_vectors, e.next_reach, e.next_states) {
                cache.keep((f % cap) as usize, f, e.next_images, e.next_states);
            }
        }
        (self.scratch, self.cache) = (scratch, cache);
    }

    /// The batch's frames in [`TASKS`] tasks on `pool`, then what they rendered kept in the
    /// cache in batch order.
    pub(super) fn render_in_tasks(&mut self, pool: &rayon::ThreadPool, spans: &[(u64, u64)], ends: Ends<'_>) {
        let per = spans.len().div_ceil(TASKS).max(1);
        let tasks = spans.len().div_ceil(per);
        // One scratch per task index, made once (a copy holds what the first holds, its frame
        // with it).
        while self.scratch.len() < tasks {
            let s = self.scratch[0].clone();
            self.scratch.push(s);
        }
        let mut fresh = std::mem::take(&mut self.fresh);
        fresh.clear();
        fresh.resize(spans.len(), [false; 2]);
        let (mut scratch, mut cache) = (std::mem::take(&mut self.scratch), std::mem::take(&mut self.cache));
        let n = self.lens();
        let Ends { images, next_images, vectors, next_vectors, reach, next_reach, states, next_states } = ends;
        let mut rest = Ends {
            images: &mut *images,
            next_images: &mut *next_images,
            vectors,
            next_vectors,
            reach,
            next_reach,
            states: &mut *states,
            next_states: &mut *next_states,
        };
        let mut jobs = Vec::with_capacity(tasks);
        for ((s, run), fresh) in scratch.iter_mut().zip(spans.chunks(per)).zip(fresh.chunks_mut(per)) {
            let (e, tail) = rest.split(run.len(), n);
            rest = tail;
            jobs.push((s, run, e, fresh));
        }
        let (me, shared) = (&*self, &cache);
        pool.install(|| jobs.into_par_iter().for_each(|(s, run, e, fresh)| me.render_run(s, shared, run, e, fresh)));
        let cap = self.cap as u64;
        for (b, (&(l, k), fresh)) in spans.iter().zip(&fresh).enumerate() {
            let (im, st) = (b * n.image..(b + 1) * n.image, b * n.state..(b + 1) * n.state);
            if fresh[0] {
                cache.keep((l % cap) as usize, l, &images[im.clone()], &states[st.clone()]);
            }
            if fresh[1] {
                cache.keep(((l + k) % cap) as usize, l + k, &next_images[im], &next_states[st]);
            }
        }
        (self.scratch, self.cache, self.fresh) = (scratch, cache, fresh);
    }

    /// Writes logical frame `f`'s observations (and teammate flags) and global state into the
    /// slices: copied from `cache` when it holds them, else rebuilt in `s` (walking on from
    /// frame `from` of the same episode when `s` holds it) and rendered. Returns whether it
    /// rendered, so that the caller keeps the render ([`RenderCache::keep`]).
    #[allow(clippy::too_many_arguments)]
    fn frame_into(
        &self,
        s: &mut Scratch,
        cache: &RenderCache,
        f: u64,
        from: Option<u64>,
        images: &mut [f32],
        vectors: &mut [f32],
        reach: &mut [bool],
        state: &mut [f32],
    ) -> bool {
        let slot = (f % self.cap as u64) as usize;
        if let Some(entry) = cache.get(slot, f) {
            let il = images.len();
            images.copy_from_slice(&entry[..il]);
            state.copy_from_slice(&entry[il..]);
            self.write_vectors(s, f, vectors, reach);
            return false;
        }
        match from {
            Some(l) if s.frame == Some(l) => {
                for g in l + 1..=f {
                    self.apply_delta(s, g);
                }
                s.frame = Some(f);
            }
            _ => self.rebuild(s, f),
        }
        self.render(s, f, images, vectors, reach, Some(state));
        true
    }
}

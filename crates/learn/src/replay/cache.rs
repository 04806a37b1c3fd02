//! The render cache: a frame's images and global state, kept the first time the frame is
//! sampled when all frames fit in the budget, so that later samplings copy them instead of
//! rebuilding and rendering (the same bits: a frame always renders the same way); and
//! `frame_into`, the one way sampling gets a frame, from the cache or rebuilt and rendered.
//! Sampling tasks read the cache side by side; what they render is kept afterwards, in batch
//! order (`tasks.rs`).

use super::scratch::Scratch;
use super::store::ReplayMemory;

/// Renders kept by ring slot. See the module docs.
#[derive(Debug, Clone, Default)]
pub(super) struct RenderCache {
    /// Floats of one entry: the rendered UAVs' images, then the global state.
    entry_len: usize,
    /// Renders kept by slot, `entry_len` floats each (empty: no cache).
    entries: Vec<f32>,
    /// The logical frame whose render each slot holds (`u64::MAX`: none).
    pub(super) frames: Vec<u64>,
}

impl RenderCache {
    /// The render of logical frame `f` (in ring slot `slot`), if kept.
    fn get(&self, slot: usize, f: u64) -> Option<&[f32]> {
        (self.frames.get(slot) == Some(&f)).then(|| &self.entries[slot * self.entry_len..(slot + 1) * self.entry_len])
    }

    /// Keeps `images` and `state` as the render of logical frame `f` in ring slot `slot`
    /// (nothing without a cache).
    pub(super) fn keep(&mut self, slot: usize, f: u64, images: &[f32], state: &[f32]) {
        if self.entries.is_empty() {
            return;
        }
        let il = images.len();
        let entry = &mut self.entries[slot * self.entry_len..(slot + 1) * self.entry_len];
        entry[..il].copy_from_slice(images);
        entry[il..].copy_from_slice(state);
        self.frames[slot] = f;
    }

    /// Forgets every render (a memory just loaded).
    pub(super) fn clear(&mut self) {
        self.frames.fill(u64::MAX);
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
        let entry_len = self.entry_len();
        let floats = self.cap.checked_mul(entry_len);
        self.cache = match floats.and_then(|f| f.checked_mul(4)) {
            // Zeroed pages are only taken when first written.
            Some(bytes) if bytes <= self.cache_budget && bytes > 0 => RenderCache {
                entry_len,
                entries: vec![0.0; floats.expect("checked")],
                frames: vec![u64::MAX; self.cap],
            },
            _ => RenderCache::default(),
        };
    }

    /// Whether sampled renders are kept.
    pub fn caches(&self) -> bool {
        !self.cache.entries.is_empty()
    }

    /// Bytes the render cache takes when every frame has been sampled (0 without one).
    pub fn cache_bytes(&self) -> usize {
        self.cache.entries.len() * 4 + self.cache.frames.len() * 8
    }

    /// Floats of one frame's render: the rendered UAVs' images, then the global state.
    fn entry_len(&self) -> usize {
        self.rendered().len() * self.shape.image_len() + self.state_len()
    }

    /// Writes logical frame `f`'s observations (and teammate flags) and global state into the
    /// slices: copied from `cache` when it holds them, else rebuilt in `s` (walking on from
    /// frame `from` of the same episode when `s` holds it) and rendered. Returns whether it
    /// rendered, so that the caller keeps the render ([`RenderCache::keep`]).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn frame_into(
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

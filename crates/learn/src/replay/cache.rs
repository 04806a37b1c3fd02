//! The render cache: a frame's images and global state, kept the first time the frame is
//! sampled when all frames fit in the budget, so that later samplings copy them instead of
//! rebuilding and rendering (the same bits: a frame always renders the same way); and
//! `frame_into`, the one way sampling gets a frame, from the cache or rebuilt and rendered.

use super::store::ReplayMemory;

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

    /// Writes logical frame `f`'s observations (and teammate flags) and global state into the slices: copied from
    /// the cache when it holds them, else rebuilt (walking on from frame `from` of the same
    /// episode when the scratch buffers hold it), rendered and kept in the cache.
    pub(super) fn frame_into(
        &mut self,
        f: u64,
        from: Option<u64>,
        images: &mut [f32],
        vectors: &mut [f32],
        reach: &mut [bool],
        state: &mut [f32],
    ) {
        let slot = (f % self.cap as u64) as usize;
        let (el, il) = (self.entry_len(), images.len());
        if self.cache_frame.get(slot) == Some(&f) {
            let entry = &self.cache[slot * el..(slot + 1) * el];
            images.copy_from_slice(&entry[..il]);
            state.copy_from_slice(&entry[il..]);
            self.write_vectors(f, vectors, reach);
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
        self.render(f, images, vectors, reach, Some(state));
        if self.caches() {
            let entry = &mut self.cache[slot * el..(slot + 1) * el];
            entry[..il].copy_from_slice(images);
            entry[il..].copy_from_slice(state);
            self.cache_frame[slot] = f;
        }
    }
}

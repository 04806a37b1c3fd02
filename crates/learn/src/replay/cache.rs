//! The render cache: a frame's images and global state, kept the first time the frame is
//! sampled when all frames fit in the budget (sized by `render.rs`), so that later samplings
//! copy them instead of rebuilding and rendering (the same bits: a frame always renders the
//! same way). Sampling tasks read the cache side by side; what they render is kept afterwards,
//! in batch order (`tasks.rs`).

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
    /// A cache of `slots` renders of `entry_len` floats if they fit in `budget` bytes, else none.
    pub(super) fn sized(slots: usize, entry_len: usize, budget: usize) -> Self {
        let floats = slots.checked_mul(entry_len);
        match floats.and_then(|f| f.checked_mul(4)) {
            // Zeroed pages are only taken when first written.
            Some(bytes) if bytes <= budget && bytes > 0 => {
                Self { entry_len, entries: vec![0.0; floats.expect("checked")], frames: vec![u64::MAX; slots] }
            }
            _ => Self::default(),
        }
    }

    /// Whether renders are kept.
    pub(super) fn is_on(&self) -> bool {
        !self.entries.is_empty()
    }

    /// Bytes the cache takes when every slot holds a render (0 without one).
    pub(super) fn bytes(&self) -> usize {
        self.entries.len() * 4 + self.frames.len() * 8
    }

    /// The render of logical frame `f` (in ring slot `slot`), if kept.
    pub(super) fn get(&self, slot: usize, f: u64) -> Option<&[f32]> {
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

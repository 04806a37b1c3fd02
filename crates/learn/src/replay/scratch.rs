//! A sampling task's working buffers: the belief and coverage of the frame it rebuilds
//! (`rebuild.rs`), each UAV's own map under restricted communication (`own.rs`) and the
//! renderer (`render.rs`). The memory keeps one per task of a batch (`tasks.rs`), so that tasks
//! rebuild and render side by side, reading the memory's rings only; the first also serves a
//! serial sampling and [`super::ReplayMemory::observation`].

use firefront_sim::observation::Renderer;

use super::own::OwnMaps;

/// `seen` of a cell never measured: far enough in the past that its age saturates.
pub(super) const NEVER: i32 = i32::MIN / 2;

/// Belief and coverage of one frame being rebuilt, and what renders it.
#[derive(Debug, Clone)]
pub(super) struct Scratch {
    pub(super) belief: Vec<u8>,
    pub(super) seen: Vec<i32>,
    /// Coverage ages, for the global state only.
    pub(super) age: Vec<u8>,
    pub(super) last_actions: Vec<i32>,
    pub(super) renderer: Renderer,
    /// The logical frame whose belief and coverage the buffers hold.
    pub(super) frame: Option<u64>,
    /// Under restricted communication (the memory has an `Own`), each UAV's map of that frame.
    pub(super) own: Option<OwnMaps>,
}

impl Scratch {
    /// Buffers for a grid of `cells` cells, drawn by `renderer`.
    pub(super) fn new(cells: usize, renderer: Renderer) -> Self {
        Self {
            belief: vec![0; cells],
            seen: vec![NEVER; cells],
            age: vec![0; cells],
            last_actions: Vec::new(),
            renderer,
            frame: None,
            own: None,
        }
    }
}

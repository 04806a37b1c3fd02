//! The replay memory, stored compactly and rendered on sampling.
//!
//! A naive store of the paper's observation (2 × 100 × 100 f32 for the state and again for the
//! next state) needs 160 kB per transition, 128 GB for 800 000. Instead the memory stores, per
//! environment step (a **frame**), only what is needed to *re-render* the observation:
//!
//! - the UAV poses and last actions (the vector observation and the image's centre/rotation),
//! - the bits its sensors just measured: the belief of the cells in each UAV's footprint,
//!   in [`for_each_span`](firefront_sim::sensing::for_each_span) order (≤ 56 bytes per UAV at d_sight = 10),
//! - every `keyframe_every` steps of an episode (and at its start) a **keyframe**: the whole
//!   team belief, bit-packed, and the coverage age as u8.
//!
//! A frame's belief and coverage are rebuilt from its keyframe by replaying the measurements of
//! the frames in between: a measured cell takes the measured bit and age 0, every other cell ages
//! by one (capped at 255), which is exactly how [`firefront_sim::belief::BeliefMap`] evolves.
//! The footprint is recomputed from the stored pose, so the measured set needs no storage. The
//! image is then rendered from the rebuilt cells ([`Renderer::prepare_from`](firefront_sim::observation::Renderer::prepare_from), the environment's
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
//! ([`ReplayMemory::with_state`], [`crate::method::state`]) of both ends of each sampled transition,
//! from the same rebuilt belief and ages.
//!
//! Under restricted communication (SPEC §8) each UAV observes its own map: the memory also stores
//! who reached whom at every frame and each UAV's map at every keyframe, rebuilds the own maps
//! with the environment's merge, and renders each UAV's observation from its own (`own.rs`).
//!
//! In the worlds of SPEC §10 the memory also stores, where they apply: each UAV's own reports
//! under noisy sensing with restriction; the believed poses under position error (observations
//! are drawn from them, reports from the true pose shifted by the rounded error); who is present
//! at each frame where UAVs come and go (an absent UAV measures nothing and is in no teammate's
//! observation, [`Batch::present`]). A run over several worlds keeps what any of them needs
//! ([`ReplayMemory::keep_own_maps`], [`ReplayMemory::keep_believed_poses`],
//! [`ReplayMemory::keep_presence`]).
//!
//! Where memory allows ([`ReplayMemory::with_cache`], [`crate::config::ReplayConfig::cache_mib`])
//! a frame's render (its images, and its global state) is kept the first time the frame is
//! sampled, so that later samplings of it copy instead of rebuilding and rendering: the same
//! bits, since a frame always renders the same way.
//!
//! [`ReplayMemory::sample_on`] renders a batch's frames in tasks on a rayon pool (the run's
//! `train.threads`): the transitions are drawn first, in order from the one generator, then
//! rebuilt and rendered in tasks of consecutive batch positions fixed by the batch size, each in
//! scratch buffers of its own, so a batch is the same, bit for bit, at any thread count and the
//! same as a serial sampling's ([`ReplayMemory::sample`]).
//!
//! | file | what |
//! |---|---|
//! | `store.rs` | the [`ReplayMemory`]: its rings of frames and keyframes, written step by step, and which transitions can be sampled |
//! | `rebuild.rs` | keyframe and measurements since → a frame's belief and coverage |
//! | `own.rs` | restricted communication: the link history and per-UAV keyframes, the own maps rebuilt |
//! | `render.rs` | what a frame renders (the team, a view, the global state), the rendering, and the render cache's size |
//! | `cache.rs` | the render cache |
//! | `sample.rs` | n-step sampling into a [`Batch`] |
//! | `scratch.rs` | a sampling task's buffers: the maps being rebuilt, the renderer |
//! | `tasks.rs` | a batch's frames (each from the cache or rebuilt and rendered) in tasks side by side, the same bits at any thread count |
//! | `file.rs` | the on-disk format ([`ReplayMemory::save`], [`ReplayMemory::load`]) |
//! | `tests.rs` | every stored frame and sampled transition renders as the environment did |
//!
//! The files are `impl` blocks of the one [`ReplayMemory`] (defined in `store.rs`), so each
//! reads the fields it needs (`own.rs`, `scratch.rs` and `cache.rs` define the parts it holds,
//! which know nothing of it); the file format depends on the store's layout, not the other
//! way round.

mod cache;
mod file;
mod own;
mod rebuild;
mod render;
mod sample;
mod scratch;
mod store;
mod tasks;
#[cfg(test)]
mod tests;

pub use sample::Batch;
pub use store::ReplayMemory;

//! Keyframes and deltas → a frame's maps: the belief and coverage of a stored frame, rebuilt in
//! a task's scratch buffers (`scratch.rs`; the memory's rings are only read) from its keyframe by replaying the measurements of the frames in between,
//! as [`firefront_sim::belief::BeliefMap`] evolved them (an absent UAV measures nothing), and under restricted communication each
//! UAV's own map with them (`own.rs`); `render.rs` then draws the observations from the rebuilt maps.

use firefront_sim::belief::MAX_AGE;
use firefront_sim::sensing::for_each_span;

use super::scratch::{NEVER, Scratch};
use super::store::ReplayMemory;

impl ReplayMemory {
    /// Rebuilds the belief and coverage of logical frame `l` into the scratch buffers `s`.
    pub(super) fn rebuild(&self, s: &mut Scratch, l: u64) {
        let slot = (l % self.cap as u64) as usize;
        let k = (self.key[slot] % self.kf_cap as u64) as usize;
        let kf = self.kf_frame[k];
        let tk = self.t[(kf % self.cap as u64) as usize] as i32;
        let cells = s.belief.len();
        let bits = &self.kf_belief[k * self.belief_bytes..(k + 1) * self.belief_bytes];
        let ages = &self.kf_age[k * cells..(k + 1) * cells];
        // Eight cells per packed byte, then the ages in a loop the compiler vectorises.
        let (whole, rest) = s.belief.as_chunks_mut::<8>();
        for (out, &byte) in whole.iter_mut().zip(bits) {
            *out = std::array::from_fn(|i| (byte >> i) & 1);
        }
        let tail = whole.len() * 8;
        for (i, out) in rest.iter_mut().enumerate() {
            *out = (bits[(tail + i) / 8] >> ((tail + i) % 8)) & 1;
        }
        for (seen, &a) in s.seen.iter_mut().zip(ages) {
            *seen = if a as u32 >= MAX_AGE { NEVER } else { tk - 1 - a as i32 };
        }
        if let (Some(own), Some(maps)) = (self.own.as_ref(), s.own.as_mut()) {
            maps.load(own, slot, k, tk);
        }
        for f in kf + 1..=l {
            self.apply_delta(s, f);
        }
        s.frame = Some(l);
    }

    /// Applies the measurements of logical frame `f` to the scratch belief of `s` and, under
    /// restricted communication, to each UAV's own map (one decode of the bits for both), then
    /// merges those.
    pub(super) fn apply_delta(&self, s: &mut Scratch, f: u64) {
        let slot = (f % self.cap as u64) as usize;
        let now = self.t[slot] as i32 - 1;
        let (h, w, r) = (self.height, self.width, self.d_sight);
        // The UAVs that reported in the step to frame f: those present at the frame before.
        let before = ((f - 1) % self.cap as u64) as usize;
        for a in 0..self.agents {
            // Every own map's step begins (its ages go on); an absent UAV's measures nothing.
            let mut own = s.own.as_mut().filter(|own| own.active).map(|own| own.map_at_step(a, now));
            if !self.present_at(before, a) {
                continue;
            }
            let pose = self.poses[slot * self.agents + a];
            let off = (slot * self.agents + a) * self.meas_bytes;
            let bits = &self.meas[off..off + self.meas_bytes];
            let (belief, seen) = (&mut s.belief, &mut s.seen);
            let mut n = 0usize;
            for_each_span(pose.x, pose.y, r, h, w, |i, j0, j1| {
                let cells = i * w + j0..i * w + j1 + 1;
                seen[cells.clone()].fill(now);
                for (c, b) in cells.clone().zip(&mut belief[cells]) {
                    *b = (bits[n / 8] >> (n % 8)) & 1;
                    if let Some(map) = own.as_mut() {
                        map.measure(c, *b);
                    }
                    n += 1;
                }
            });
        }
        if let (Some(own), Some(maps)) = (self.own.as_ref(), s.own.as_mut().filter(|own| own.active)) {
            maps.merge_step(own, slot);
        }
    }
}

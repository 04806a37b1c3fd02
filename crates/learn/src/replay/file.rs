//! The on-disk format of a replay memory (a checkpoint's `replay.bin`): a magic, the layout and
//! the counters, then the rings of `store.rs` as little-endian arrays. The scratch maps and the
//! render cache are not saved: they are rebuilt from the rings. Under restricted communication a
//! tagged section with the per-UAV rings (`own.rs`) follows, then where some frames were not
//! restricted (a run over several worlds, `train.scenarios`) a tagged section with each frame's
//! flag (absent: every frame restricted, as in every file written before); under position error
//! (SPEC §10) a tagged section with the believed poses (after the presence flags, where UAVs
//! come and go); and where the memory holds
//! demonstrations (`demo`) a tagged section with their flags (absent: none, as in every file
//! written before demonstrations). Checkpoints already written must keep loading, so the order
//! and widths here change only with a new magic (now `FFRPLY01`).

use std::io::{Read, Write};
use std::path::Path;

use firefront_sim::Pose;

use super::store::ReplayMemory;
use crate::error::{LearnError, Result};

const MAGIC: &[u8; 8] = b"FFRPLY01";
/// Starts the per-UAV section (`own.rs`) that follows the rings under restricted communication.
const OWN: &[u8; 8] = b"FFOWN001";
/// Starts the per-frame restricted flags (`own.rs`), written only when some frame was not.
const MIXED: &[u8; 8] = b"FFMIXD01";
/// Starts the presence flags, written when the memory keeps them (team changes, SPEC §10).
const PRESENT: &[u8; 8] = b"FFPRES01";
/// Starts the believed poses, written when the memory keeps them (position error, SPEC §10).
const BELIEVED: &[u8; 8] = b"FFBELV01";
/// Starts the demonstration flags, the last section, written only when a flag is set.
const DEMO: &[u8; 8] = b"FFDEMO01";

impl ReplayMemory {
    /// Writes the whole memory to `path` (part of a checkpoint, so that a resumed run samples
    /// exactly what an uninterrupted one would).
    pub fn save(&self, path: &Path) -> Result<()> {
        let file = std::fs::File::create(path).map_err(LearnError::io(path))?;
        let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
        let mut put = |bytes: &[u8]| w.write_all(bytes).map_err(LearnError::io(path));
        put(MAGIC)?;
        for v in [
            self.cap as u64,
            self.key_every as u64,
            self.agents as u64,
            (self.height * self.width) as u64,
            self.kf_cap as u64,
            self.meas_bytes as u64,
            self.total,
            self.kf_total,
        ] {
            put(&v.to_le_bytes())?;
        }
        let mut buf = Vec::with_capacity(self.cap * 8);
        buf.extend(self.t.iter().flat_map(|v| v.to_le_bytes()));
        buf.extend(self.key.iter().flat_map(|v| v.to_le_bytes()));
        put(&buf)?;
        buf.clear();
        put(&pose_bytes(&self.poses))?;
        buf.clear();
        buf.extend(self.last_actions.iter().map(|&v| v as u8));
        put(&buf)?;
        put(&self.meas)?;
        put(&self.actions)?;
        buf.clear();
        buf.extend(self.rewards.iter().flat_map(|v| v.to_le_bytes()));
        put(&buf)?;
        put(&self.has_next)?;
        buf.clear();
        buf.extend(self.kf_frame.iter().flat_map(|v| v.to_le_bytes()));
        put(&buf)?;
        put(&self.kf_belief)?;
        put(&self.kf_age)?;
        if let Some(own) = &self.own {
            put(OWN)?;
            put(&own.reach)?;
            put(&own.kf_belief)?;
            put(&own.kf_age)?;
            if own.restricted.iter().any(|&r| r != 1) {
                put(MIXED)?;
                put(&own.restricted)?;
            }
        }
        if !self.present.is_empty() {
            put(PRESENT)?;
            put(&self.present)?;
        }
        if !self.believed.is_empty() {
            put(BELIEVED)?;
            put(&pose_bytes(&self.believed))?;
        }
        if self.demo.iter().any(|&d| d != 0) {
            put(DEMO)?;
            put(&self.demo)?;
        }
        w.flush().map_err(LearnError::io(path))?;
        w.into_inner()
            .map_err(|e| LearnError::Io { path: path.into(), source: e.into_error() })?
            .sync_all()
            .map_err(LearnError::io(path))
    }

    /// Reads a memory written by [`Self::save`] into this one, which must have been created
    /// with the same config; a truncated or mismatched file is a [`LearnError::Corrupt`].
    pub fn load(&mut self, path: &Path) -> Result<()> {
        let file = std::fs::File::open(path).map_err(LearnError::io(path))?;
        let mut r = std::io::BufReader::with_capacity(1 << 20, file);
        let corrupt = |why: String| LearnError::corrupt(path, why);
        let mut get = |n: usize| -> Result<Vec<u8>> {
            let mut b = vec![0u8; n];
            r.read_exact(&mut b).map_err(|e| LearnError::corrupt(path, format!("replay file truncated ({e})")))?;
            Ok(b)
        };
        if get(8)? != MAGIC {
            return Err(corrupt("not a Firefront replay file (bad magic)".into()));
        }
        let mut header = [0u64; 8];
        for h in header.iter_mut() {
            *h = u64::from_le_bytes(get(8)?.try_into().expect("8 bytes"));
        }
        let expect = [
            self.cap as u64,
            self.key_every as u64,
            self.agents as u64,
            (self.height * self.width) as u64,
            self.kf_cap as u64,
            self.meas_bytes as u64,
        ];
        if header[..6] != expect {
            return Err(corrupt(format!("replay layout {:?} does not match the config's {:?}", &header[..6], expect)));
        }
        let (total, kf_total) = (header[6], header[7]);
        // Found by the loaders' fuzzer: counters near u64::MAX overflowed at the next push.
        if total > 1 << 53 || kf_total > total {
            return Err(corrupt(format!("replay counters {total} frames / {kf_total} keyframes are impossible")));
        }
        let t = get(self.cap * 2)?;
        let key = get(self.cap * 8)?;
        let poses = get(self.poses.len() * 32)?;
        let last = get(self.last_actions.len())?;
        let meas = get(self.meas.len())?;
        let actions = get(self.actions.len())?;
        let rewards = get(self.rewards.len() * 4)?;
        let has_next = get(self.has_next.len())?;
        let kf_frame = get(self.kf_cap * 8)?;
        let kf_belief = get(self.kf_belief.len())?;
        let kf_age = get(self.kf_age.len())?;
        let own = match &self.own {
            Some(o) => {
                // A file of a memory under perfect communication ends here.
                if get(8).ok().as_deref() != Some(OWN.as_slice()) {
                    return Err(corrupt(
                        "replay file holds no per-UAV maps, which restricted communication needs".into(),
                    ));
                }
                Some((get(o.reach.len())?, get(o.kf_belief.len())?, get(o.kf_age.len())?))
            }
            None => None,
        };
        // What follows the rings: the restricted flags (with per-UAV rings), the demonstration
        // flags, both or nothing.
        let mut rest = Vec::new();
        r.read_to_end(&mut rest).map_err(|e| corrupt(format!("replay file unreadable ({e})")))?;
        let mut restricted = self.own.as_ref().map(|o| vec![1u8; o.restricted.len()]);
        if let (Some(flags), Some(tail)) = (restricted.as_mut(), rest.strip_prefix(MIXED.as_slice())) {
            if tail.len() < flags.len() {
                return Err(corrupt("replay file truncated (restricted flags)".into()));
            }
            if tail[..flags.len()].iter().any(|&f| f > 1) {
                return Err(corrupt("replay file has a restricted flag other than 0 or 1".into()));
            }
            let n = flags.len();
            flags.copy_from_slice(&tail[..n]);
            rest.drain(..MIXED.len() + n);
        }
        let present = if self.present.is_empty() {
            Vec::new()
        } else {
            let n = self.present.len();
            match rest.strip_prefix(PRESENT.as_slice()) {
                Some(tail) if tail.len() >= n && tail[..n].iter().all(|&p| p <= 1) => {
                    let flags = tail[..n].to_vec();
                    rest.drain(..PRESENT.len() + n);
                    flags
                }
                Some(_) => return Err(corrupt("replay file truncated or corrupt (presence flags)".into())),
                None => return Err(corrupt("replay file holds no presence flags, which team changes need".into())),
            }
        };
        let believed = if self.believed.is_empty() {
            Vec::new()
        } else {
            let n = self.believed.len() * 32;
            match rest.strip_prefix(BELIEVED.as_slice()) {
                Some(tail) if tail.len() >= n => {
                    let poses = poses_of(&tail[..n]);
                    rest.drain(..BELIEVED.len() + n);
                    poses
                }
                Some(_) => return Err(corrupt("replay file truncated (believed poses)".into())),
                None => {
                    return Err(corrupt("replay file holds no believed poses, which position error needs".into()));
                }
            }
        };
        let demo = match rest.strip_prefix(DEMO.as_slice()) {
            None if rest.is_empty() => vec![0; self.demo.len()],
            Some(flags) if flags.len() == self.demo.len() => flags.to_vec(),
            Some(flags) if flags.len() < self.demo.len() => {
                return Err(corrupt("replay file truncated (demonstration flags)".into()));
            }
            _ => return Err(corrupt("replay file has trailing bytes".into())),
        };
        self.t = t.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect();
        self.key = key.chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().expect("8"))).collect();
        self.poses = poses_of(&poses);
        self.believed = believed;
        self.present = present;
        self.last_actions = last.into_iter().map(|v| v as i8).collect();
        self.meas = meas;
        self.actions = actions;
        self.rewards = rewards.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4"))).collect();
        self.has_next = has_next;
        self.demo = demo;
        self.kf_frame = kf_frame.chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().expect("8"))).collect();
        self.kf_belief = kf_belief;
        self.kf_age = kf_age;
        if let (Some(o), Some((reach, kf_belief, kf_age)), Some(flags)) = (self.own.as_mut(), own, restricted) {
            (o.reach, o.kf_belief, o.kf_age, o.restricted) = (reach, kf_belief, kf_age, flags);
        }
        self.total = total;
        self.kf_total = kf_total;
        for s in &mut self.scratch {
            s.frame = None;
        }
        self.cache.clear();
        if let Err(why) = self.check_frames() {
            // Leave no memory that sampling could trip over: an empty one.
            (self.total, self.kf_total) = (0, 0);
            return Err(corrupt(why));
        }
        Ok(())
    }

    /// Checks what sampling relies on in the frames just loaded, so that a corrupt file is an
    /// error here rather than a panic, a hang or a wrong render later (found by the `replay`
    /// target of `cargo fuzz`, fuzz/: a frame's keyframe index pointing at a keyframe of frame
    /// `u64::MAX` overflowed in the rebuild's loop over the frames since it). For every stored
    /// frame: its keyframe has been written; where that keyframe is still in its ring, it lies at
    /// most `keyframe_every − 1` frames before the frame; a frame continued by the next (`has_next`
    /// 1, the only other value 0) has the next one on the same keyframe or the one after;
    /// poses (stored and believed) are finite; actions are below the UAV type's action count.
    fn check_frames(&self) -> std::result::Result<(), String> {
        let n_actions = self.kind.n_actions();
        let (cap, kf_cap) = (self.cap as u64, self.kf_cap as u64);
        let in_ring = self.kf_total.saturating_sub(kf_cap);
        for l in self.oldest()..self.total {
            let slot = (l % cap) as usize;
            let k = self.key[slot];
            if k >= self.kf_total {
                return Err(format!("replay frame {l} refers to keyframe {k} of {}", self.kf_total));
            }
            let kf = self.kf_frame[(k % kf_cap) as usize];
            if k >= in_ring && !(kf <= l && l - kf < self.key_every as u64) {
                return Err(format!("replay frame {l}'s keyframe {k} is at frame {kf}"));
            }
            match self.has_next[slot] {
                0 => {}
                1 if l + 1 < self.total => {
                    let next = self.key[((l + 1) % cap) as usize];
                    if next != k && next != k + 1 {
                        return Err(format!("replay frame {l} (keyframe {k}) is continued on keyframe {next}"));
                    }
                }
                1 => {}
                f => return Err(format!("replay frame {l} has a next-frame flag of {f}")),
            }
            let poses = slot * self.agents..(slot + 1) * self.agents;
            let believed = self.believed.get(poses.clone()).unwrap_or_default();
            if let Some(p) = self.poses[poses.clone()]
                .iter()
                .chain(believed)
                .find(|p| ![p.x, p.y, p.psi, p.phi].iter().all(|v| v.is_finite()))
            {
                return Err(format!("replay frame {l} has a pose that is not finite: {p:?}"));
            }
            let actions = &self.actions[poses];
            if let Some(a) = actions.iter().find(|&&a| a as usize >= n_actions) {
                return Err(format!("replay frame {l} has action {a} of {n_actions}"));
            }
        }
        Ok(())
    }
}

/// Poses as little-endian `x, y, ψ, φ` f64s.
fn pose_bytes(poses: &[Pose]) -> Vec<u8> {
    poses.iter().flat_map(|p| [p.x, p.y, p.psi, p.phi]).flat_map(|v| v.to_le_bytes()).collect()
}

/// The poses of [`pose_bytes`]'s bytes (a multiple of 32 long).
fn poses_of(bytes: &[u8]) -> Vec<Pose> {
    let f: Vec<f64> = bytes.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8"))).collect();
    f.chunks_exact(4).map(|p| Pose { x: p[0], y: p[1], psi: p[2], phi: p[3] }).collect()
}

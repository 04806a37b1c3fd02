//! What the Q-network's vector input holds, built from the environment's vector observation.
//!
//! MSTA's network was trained alone, so it sees only the UAV's **own** part of the vector
//! observation (SPEC §5: `[φ]` for the fixed-wing, `[x, y]` for the multi-copter), whatever the
//! team size it is deployed in. With [`crate::config::NetworkConfig::pose_input`] (ours, off in
//! the paper preset) four pose features follow: `x / H − ½`, `y / W − ½`, `cos ψ`, `sin ψ`. The
//! paper's fixed-wing vector holds no position, and an off-map pixel looks like an unexplored
//! one, so without them the network cannot tell where the forest and its centre (where every
//! fire starts) lie until it has found the fire.
//!
//! With [`crate::config::NetworkConfig::centre_input`] (ours too) three features of the forest
//! centre in the UAV's own frame follow: its distance over the longer grid side, and `cos Δβ`,
//! `sin Δβ` of its bearing relative to the heading. The
//! pose features say the same thing in world coordinates, but turning them into "bank left or
//! right to reach the centre" is a non-linear function the network must first learn; in the
//! UAV's frame it is the sign of `sin Δβ`. It is the knowledge the heuristic steers by before
//! the fire is found (SPEC §1: every fire starts at the centre).
//!
//! "Heading" here is the image's up direction: the fixed-wing's ψ, and north for the
//! multi-copter, whose drawn ψ steers nothing (SPEC §3) and is ignored.
//!
//! With [`crate::config::NetworkConfig::link_count_input`] (ours, issue 34) one feature follows:
//! the number of teammates the UAV reaches now (reached under SPEC §8 and present under §10;
//! every other UAV with perfect communication) over [`LINK_COUNT_SCALE`]. The deep-sets pools
//! are a mean and a maximum, which hide how many teammates there are.
//!
//! The **team part** comes last: the networks of the team methods (VDN, QMIX, INDI, JOINT) see
//! the other UAVs' four-number blocks of the vector observation (SPEC §5), `others` of them
//! (the trained team size minus one), **nearest first**, zero-padded when the team is smaller.
//! The paper orders them by UAV index, which for a network shared by every UAV carries no
//! meaning; nearest first keeps the same numbers and lets one shared network serve any team
//! size. Under restricted communication (SPEC §8) a teammate the UAV does not reach is absent:
//! its block is skipped, so the nearest reachable ones come first and the absent ones become
//! the zero padding. Putting the team part after MSTA's inputs makes an MSTA network's input a prefix of
//! the team network's, which the curriculum ([`crate::train::curriculum`]) relies on.
//!
//! With [`Teammates::DeepSets`] or [`Teammates::Attention`] (SPEC §9) the team part is instead **every** teammate's block, in
//! the order of the vector observation, each rewritten as [`team_block_len`] floats that a
//! shared embedding reads ([`crate::net::arch::TeamEncoder`]), the last of them a presence flag
//! (1: a teammate; 0: an empty slot, which pooling ignores):
//!
//! - fixed-wing `[d / D, cos Δβ, sin Δβ, cos Δψ, sin Δψ, φ_j, 1]`: the angles as cosine and sine,
//!   continuous where the wrapped angle jumps from π to −π;
//! - multi-copter `[Δx / H, Δy / W, d / D, one-hot(a_{t−1}^j) (4), 1]` (all four zero before the
//!   first step): an action is a category, not a number;
//!
//! with `D = max(H, W)`. The network reads the leading [`VectorInput::own_features`] floats
//! through its vector branch and the rest as `M` blocks, `M` from the row length, so one network
//! takes a team of any size; the pooled embedding enters the head after the vector branch.

use firefront_sim::uav::wrap_angle;
use firefront_sim::{Pose, UavKind};

use crate::config::{Teammates, TrainConfig};

/// Number of pose features appended with `pose_input`.
pub const POSE_FEATURES: usize = 4;

/// Number of forest-centre features appended with `centre_input`.
pub const CENTRE_FEATURES: usize = 3;

/// What the reached-teammate count is divided by (`link_count_input`): the teammates of a
/// 9-UAV team, the largest the shipped teams train with.
pub const LINK_COUNT_SCALE: f32 = 8.0;

/// Floats per other UAV in the vector observation.
pub const OTHER_LEN: usize = 4;

/// Floats per teammate block of the deep-sets layout for `kind`: the features, then the
/// presence flag.
pub fn team_block_len(kind: UavKind) -> usize {
    match kind {
        UavKind::FixedWing => 7,
        UavKind::MultiCopter => 8,
    }
}

/// The layout of the network's vector input (for one UAV).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VectorInput {
    /// Leading entries of the environment's per-UAV vector that the network sees (the UAV's
    /// own part).
    pub own_len: usize,
    /// Other UAVs whose blocks follow, nearest first (0 for MSTA).
    pub others: usize,
    /// Whether the pose features follow.
    pub pose_input: bool,
    /// Whether the forest-centre features follow (after the pose features, if any).
    pub centre_input: bool,
    /// Whether the reached-teammate count follows (after the centre features, if any).
    pub link_count_input: bool,
    /// How the team part is laid out: `others` nearest blocks, or every teammate's block for
    /// the shared embedding.
    pub teammates: Teammates,
    kind: UavKind,
    height: f64,
    width: f64,
}

impl VectorInput {
    /// The layout of a run's network.
    pub fn new(cfg: &TrainConfig) -> Self {
        Self {
            own_len: firefront_sim::observation::vector_len(cfg.env.uav.kind, 1),
            others: cfg.method.other_uavs_seen(cfg.env.uav.agents),
            pose_input: cfg.network.pose_input,
            centre_input: cfg.network.centre_input,
            link_count_input: cfg.network.link_count_input,
            teammates: cfg.network.teammates,
            kind: cfg.env.uav.kind,
            height: cfg.env.fire.height as f64,
            width: cfg.env.fire.width as f64,
        }
    }

    /// The same layout without the reached-teammate count.
    pub fn without_link_count(&self) -> Self {
        Self { link_count_input: false, ..*self }
    }

    /// Where the reached-teammate count sits in a row: the last of the UAV's own features
    /// (`None` without it).
    pub fn link_count_column(&self) -> Option<usize> {
        self.link_count_input.then(|| self.own_features() - 1)
    }

    /// Floats of the UAV's own part of the input (what the vector branch reads with the
    /// deep-sets team part).
    pub fn own_features(&self) -> usize {
        self.own_len
            + if self.pose_input { POSE_FEATURES } else { 0 }
            + if self.centre_input { CENTRE_FEATURES } else { 0 }
            + usize::from(self.link_count_input)
    }

    /// Length of the network's vector input: with the deep-sets team part, its fixed part (the
    /// blocks that follow are as many as the team has teammates).
    pub fn len(&self) -> usize {
        match self.teammates {
            Teammates::Nearest => self.own_features() + OTHER_LEN * self.others,
            Teammates::DeepSets | Teammates::Attention => self.own_features(),
        }
    }

    /// Floats per teammate block of the deep-sets team part (0 for the nearest layout).
    pub fn team_block(&self) -> usize {
        match self.teammates {
            Teammates::Nearest => 0,
            Teammates::DeepSets | Teammates::Attention => team_block_len(self.kind),
        }
    }

    /// Always false: the own part is never empty.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Appends the network inputs of every UAV to `out`: `env_vectors` holds one environment
    /// vector of `env_len` floats per UAV, `poses` their poses, and `reach` (as
    /// `firefront_sim::Observations::reachable`) the presence flag of each teammate block of
    /// each vector, `None` when all are present.
    pub fn fill(
        &self,
        env_vectors: &[f32],
        env_len: usize,
        poses: &[Pose],
        reach: Option<&[bool]>,
        out: &mut Vec<f32>,
    ) {
        let blocks = (env_len - self.own_len) / OTHER_LEN;
        for (a, (v, p)) in env_vectors.chunks_exact(env_len).zip(poses).enumerate() {
            out.extend_from_slice(&v[..self.own_len]);
            let heading = match self.kind {
                UavKind::FixedWing => p.psi,
                UavKind::MultiCopter => 0.0,
            };
            if self.pose_input {
                let (s, c) = heading.sin_cos();
                out.extend_from_slice(&[
                    (p.x / self.height - 0.5) as f32,
                    (p.y / self.width - 0.5) as f32,
                    c as f32,
                    s as f32,
                ]);
            }
            if self.centre_input {
                let (dx, dy) = (self.height / 2.0 - p.x, self.width / 2.0 - p.y);
                let d = dx.hypot(dy) / self.height.max(self.width);
                let (s, c) = if d > 0.0 { wrap_angle(dy.atan2(dx) - heading).sin_cos() } else { (0.0, 1.0) };
                out.extend_from_slice(&[d as f32, c as f32, s as f32]);
            }
            let present = reach.map(|r| &r[a * blocks..(a + 1) * blocks]);
            if self.link_count_input {
                let reached = present.map_or(blocks, |p| p.iter().filter(|&&r| r).count());
                out.push(reached as f32 / LINK_COUNT_SCALE);
            }
            match self.teammates {
                Teammates::Nearest if self.others > 0 => self.fill_others(&v[self.own_len..], present, out),
                Teammates::Nearest => {}
                Teammates::DeepSets | Teammates::Attention => self.fill_team(&v[self.own_len..], present, out),
            }
        }
    }

    /// Appends every block of `blocks` in the deep-sets layout; an absent one (not `present`)
    /// as zeros, its presence flag 0.
    fn fill_team(&self, blocks: &[f32], present: Option<&[bool]>, out: &mut Vec<f32>) {
        let d = self.height.max(self.width) as f32;
        for (k, b) in blocks.chunks_exact(OTHER_LEN).enumerate() {
            if !present.is_none_or(|p| p[k]) {
                out.extend(std::iter::repeat_n(0.0, team_block_len(self.kind)));
                continue;
            }
            match self.kind {
                UavKind::FixedWing => {
                    let (sb, cb) = b[1].sin_cos();
                    let (sp, cp) = b[2].sin_cos();
                    out.extend_from_slice(&[b[0] / d, cb, sb, cp, sp, b[3], 1.0]);
                }
                UavKind::MultiCopter => {
                    out.extend_from_slice(&[b[0] / self.height as f32, b[1] / self.width as f32, b[2] / d]);
                    let a = b[3];
                    out.extend((0..4).map(|k| if a == k as f32 { 1.0 } else { 0.0 }));
                    out.push(1.0);
                }
            }
        }
    }

    /// Appends the `others` nearest present blocks of `blocks` (the other UAVs' part of one
    /// vector observation; all present without `present`), zero-padded; ties keep the index order.
    fn fill_others(&self, blocks: &[f32], present: Option<&[bool]>, out: &mut Vec<f32>) {
        // Which entry of a block is the distance d (SPEC §5).
        let d = match self.kind {
            UavKind::FixedWing => 0,
            UavKind::MultiCopter => 2,
        };
        let mut order: Vec<&[f32]> = (blocks.chunks_exact(OTHER_LEN).enumerate())
            .filter(|(k, _)| present.is_none_or(|p| p[*k]))
            .map(|(_, b)| b)
            .collect();
        order.sort_by(|a, b| a[d].total_cmp(&b[d]));
        for k in 0..self.others {
            match order.get(k) {
                Some(b) => out.extend_from_slice(b),
                None => out.extend_from_slice(&[0.0; OTHER_LEN]),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn own_part_then_pose_features() {
        let mut cfg = crate::presets::cpu(firefront_sim::UavKind::FixedWing);
        let input = VectorInput::new(&cfg);
        assert_eq!(input.len(), 1 + POSE_FEATURES);
        assert_eq!(input.others, 0, "MSTA sees no other UAV");
        // Two UAVs of a 3-UAV team (env vectors of 1 + 4·2 = 9 floats): only [φ] is kept.
        let env_vec: Vec<f32> = (0..18).map(|v| v as f32).collect();
        let poses = [
            Pose { x: 50.0, y: 25.0, psi: 0.0, phi: 0.1 },
            Pose { x: 0.0, y: 100.0, psi: std::f64::consts::FRAC_PI_2, phi: 0.0 },
        ];
        let mut out = Vec::new();
        input.fill(&env_vec, 9, &poses, None, &mut out);
        let want = [0.0, 0.0, -0.25, 1.0, 0.0, 9.0, -0.5, 0.5, 0.0, 1.0];
        assert_eq!(out.len(), want.len());
        for (o, w) in out.iter().zip(want) {
            assert!((o - w).abs() < 1e-6, "{out:?}");
        }
        cfg.network.pose_input = false;
        let input = VectorInput::new(&cfg);
        out.clear();
        input.fill(&env_vec, 9, &poses, None, &mut out);
        assert_eq!(out, vec![0.0, 9.0]);
    }

    /// A 3-UAV fixed-wing VDN team of the CPU preset without pose features, its teammates read
    /// as `teammates`.
    fn team_of_three(teammates: Teammates) -> TrainConfig {
        let mut cfg = crate::presets::cpu(UavKind::FixedWing);
        cfg.method = crate::Method::Vdn;
        cfg.env.uav.agents = 3;
        cfg.network.pose_input = false;
        cfg.network.teammates = teammates;
        cfg
    }

    #[test]
    fn team_part_nearest_first_and_padded() {
        let cfg = team_of_three(Teammates::Nearest);
        let input = VectorInput::new(&cfg);
        assert_eq!((input.others, input.len()), (2, 1 + 8));
        // Own φ = 0.5, then two others at d = 30 and d = 10: the nearer comes first.
        let v = [0.5, 30.0, 0.1, 0.2, 0.3, 10.0, 1.1, 1.2, 1.3];
        let pose = [Pose::default()];
        let mut out = Vec::new();
        input.fill(&v, 9, &pose, None, &mut out);
        assert_eq!(out, vec![0.5, 10.0, 1.1, 1.2, 1.3, 30.0, 0.1, 0.2, 0.3]);
        // Deployed alone: zero-padded. With four others: the two nearest.
        out.clear();
        input.fill(&[0.5], 1, &pose, None, &mut out);
        assert_eq!(out, vec![0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        out.clear();
        let v = [0.5, 9.0, 0.0, 0.0, 0.0, 7.0, 1.0, 1.0, 1.0, 8.0, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0, 3.0];
        input.fill(&v, 17, &pose, None, &mut out);
        assert_eq!(out, vec![0.5, 3.0, 3.0, 3.0, 3.0, 7.0, 1.0, 1.0, 1.0]);
        // The multi-copter's distance is the third entry of a block.
        let mut cfg = crate::presets::cpu(UavKind::MultiCopter);
        cfg.method = crate::Method::Qmix;
        cfg.env.uav.agents = 3;
        cfg.network.pose_input = false;
        let input = VectorInput::new(&cfg);
        out.clear();
        input.fill(&[1.0, 2.0, 5.0, 5.0, 9.0, 1.0, -1.0, 0.0, 1.0, 2.0], 10, &pose, None, &mut out);
        assert_eq!(out, vec![1.0, 2.0, -1.0, 0.0, 1.0, 2.0, 5.0, 5.0, 9.0, 1.0]);
        // An absent teammate (restricted communication) is skipped: the nearer one is absent
        // here, so the farther one comes first and the zero padding follows.
        out.clear();
        input.fill(&[1.0, 2.0, 5.0, 5.0, 9.0, 1.0, 0.0, 0.0, 0.0, 0.0], 10, &pose, Some(&[true, false]), &mut out);
        assert_eq!(out, vec![1.0, 2.0, 5.0, 5.0, 9.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        out.clear();
        let two = [Pose::default(), Pose::default()];
        let v = [1.0, 2.0, 5.0, 5.0, 9.0, 1.0, -1.0, 0.0, 1.0, 2.0];
        let vv: Vec<f32> = v.iter().chain(&v).copied().collect();
        input.fill(&vv, 10, &two, Some(&[true, true, false, true]), &mut out);
        assert_eq!(out[..10], [1.0, 2.0, -1.0, 0.0, 1.0, 2.0, 5.0, 5.0, 9.0, 1.0]);
        // The second UAV reaches only its second teammate (block [-1, 0, 1, 2]).
        assert_eq!(out[10..], [1.0, 2.0, -1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn deep_sets_team_part_has_every_teammate_rewritten() {
        let mut cfg = team_of_three(Teammates::DeepSets);
        let input = VectorInput::new(&cfg);
        assert_eq!((input.len(), input.team_block()), (1, 7));
        // Own φ, then [d, Δβ, Δψ, φ_j] for two teammates, in the observation's order; a
        // 100 × 100 forest (D = 100).
        let (h, q) = (std::f32::consts::PI, std::f32::consts::FRAC_PI_2);
        let v = [0.5, 30.0, h, 0.0, 0.1, 10.0, q, -q, 0.2];
        let mut out = Vec::new();
        input.fill(&v, 9, &[Pose::default()], None, &mut out);
        let want = [0.5, 0.3, -1.0, 0.0, 1.0, 0.0, 0.1, 1.0, 0.1, 0.0, 1.0, 0.0, -1.0, 0.2, 1.0];
        assert_eq!(out.len(), want.len());
        for (o, w) in out.iter().zip(want) {
            assert!((o - w).abs() < 1e-6, "{out:?}");
        }
        // An unreachable teammate (restricted communication): zeros, presence 0.
        out.clear();
        input.fill(&v, 9, &[Pose::default()], Some(&[true, false]), &mut out);
        assert_eq!(&out[8..], &[0.0; 7]);
        for (o, w) in out[..8].iter().zip(&want[..8]) {
            assert!((o - w).abs() < 1e-6, "{out:?}");
        }
        // Alone: no block at all (the network pools over none).
        out.clear();
        input.fill(&[0.5], 1, &[Pose::default()], None, &mut out);
        assert_eq!(out, vec![0.5]);
        // The multi-copter's last action one-hot (none before the first step, −1).
        cfg.env.uav.kind = UavKind::MultiCopter;
        let input = VectorInput::new(&cfg);
        assert_eq!(input.team_block(), 8);
        out.clear();
        input.fill(&[1.0, 2.0, 50.0, -25.0, 60.0, 2.0, 1.0, 1.0, 1.4, -1.0], 10, &[Pose::default()], None, &mut out);
        let want = [1.0, 2.0, 0.5, -0.25, 0.6, 0.0, 0.0, 1.0, 0.0, 1.0, 0.01, 0.01, 0.014, 0.0, 0.0, 0.0, 0.0, 1.0];
        assert_eq!(out.len(), want.len());
        for (o, w) in out.iter().zip(want) {
            assert!((o - w).abs() < 1e-6, "{out:?}");
        }
    }

    #[test]
    fn link_count_follows_the_own_features() {
        let mut cfg = team_of_three(Teammates::DeepSets);
        cfg.network.link_count_input = true;
        let input = VectorInput::new(&cfg);
        assert_eq!((input.len(), input.own_features(), input.link_count_column()), (2, 2, Some(1)));
        assert_eq!(input.without_link_count().link_count_column(), None);
        assert_eq!(input.without_link_count().len(), 1);
        let v = [0.5, 30.0, 0.0, 0.0, 0.1, 10.0, 0.0, 0.0, 0.2];
        let mut out = Vec::new();
        // Perfect communication: both teammates; then one of them reached; then none.
        for (reach, count) in [(None, 2.0), (Some([false, true]), 1.0), (Some([false, false]), 0.0)] {
            out.clear();
            input.fill(&v, 9, &[Pose::default()], reach.as_ref().map(|r| &r[..]), &mut out);
            assert_eq!(out.len(), 2 + 2 * 7);
            assert_eq!(out[..2], [0.5, count / LINK_COUNT_SCALE], "{reach:?}");
            // The teammate blocks are as without the count.
            let mut plain = Vec::new();
            input.without_link_count().fill(&v, 9, &[Pose::default()], reach.as_ref().map(|r| &r[..]), &mut plain);
            assert_eq!(out[2..], plain[1..]);
        }
    }

    #[test]
    fn centre_features_in_the_uav_frame() {
        let mut cfg = crate::presets::cpu(UavKind::FixedWing);
        cfg.network.pose_input = false;
        cfg.network.centre_input = true;
        let input = VectorInput::new(&cfg);
        assert_eq!(input.len(), 1 + CENTRE_FEATURES);
        let poses = [
            // South of the centre, heading north: the centre is straight ahead, 30 cells away.
            Pose { x: 20.0, y: 50.0, psi: 0.0, phi: 0.0 },
            // West of the centre, heading north: the centre is to the right (east), Δβ = +π/2.
            Pose { x: 50.0, y: 10.0, psi: 0.0, phi: 0.0 },
            // Same place heading south: the centre is to the left, Δβ = −π/2.
            Pose { x: 50.0, y: 10.0, psi: -std::f64::consts::PI, phi: 0.0 },
        ];
        let mut out = Vec::new();
        input.fill(&[0.5, 0.5, 0.5], 1, &poses, None, &mut out);
        let want = [0.5, 0.3, 1.0, 0.0, 0.5, 0.4, 0.0, 1.0, 0.5, 0.4, 0.0, -1.0];
        assert_eq!(out.len(), want.len());
        for (o, w) in out.iter().zip(want) {
            assert!((o - w).abs() < 1e-6, "{out:?}");
        }
        // The multi-copter's image is north up whatever its drawn ψ: so are its features.
        let mut cfg = crate::presets::cpu(UavKind::MultiCopter);
        cfg.network.centre_input = true;
        let input = VectorInput::new(&cfg);
        let poses = [Pose { x: 50.0, y: 10.0, psi: 2.0, phi: 0.0 }];
        out.clear();
        input.fill(&[0.5, 0.1], 2, &poses, None, &mut out);
        let want = [0.5, 0.1, 0.0, -0.4, 1.0, 0.0, 0.4, 0.0, 1.0];
        assert_eq!(out.len(), want.len());
        for (o, w) in out.iter().zip(want) {
            assert!((o - w).abs() < 1e-6, "{out:?}");
        }
    }
}

//! The ε-greedy exploration schedule of SPEC §6: piecewise linear in the frame count.
//!
//! ε = `start` for the first `hold_frames` frames, then linear to `mid` at `mid_frames`, linear
//! to `end` at `end_frames`, and `end` afterwards. With the paper's values: 1 until 80 000,
//! 0.1 at 800 000, 0 at 3 200 000.

use crate::config::ExplorationConfig;

/// ε after `frame` frames (environment steps of the training environment).
pub fn epsilon(cfg: &ExplorationConfig, frame: u64) -> f64 {
    let lerp = |a: f64, b: f64, f0: u64, f1: u64| {
        if f1 <= f0 { b } else { a + (b - a) * (frame - f0) as f64 / (f1 - f0) as f64 }
    };
    if frame < cfg.hold_frames {
        cfg.start
    } else if frame < cfg.mid_frames {
        lerp(cfg.start, cfg.mid, cfg.hold_frames, cfg.mid_frames)
    } else if frame < cfg.end_frames {
        lerp(cfg.mid, cfg.end, cfg.mid_frames, cfg.end_frames)
    } else {
        cfg.end
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_schedule() {
        let c = ExplorationConfig::default();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert_eq!(epsilon(&c, 0), 1.0);
        assert_eq!(epsilon(&c, 79_999), 1.0);
        assert!(close(epsilon(&c, 80_000), 1.0));
        assert!(close(epsilon(&c, 440_000), 0.55));
        assert!(close(epsilon(&c, 800_000), 0.1));
        assert!(close(epsilon(&c, 2_000_000), 0.05));
        assert!(close(epsilon(&c, 3_200_000), 0.0));
        assert_eq!(epsilon(&c, 10_000_000), 0.0);
        // monotone
        let mut last = 1.0;
        for f in (0..3_300_000).step_by(10_000) {
            let e = epsilon(&c, f);
            assert!(e <= last + 1e-12);
            last = e;
        }
    }

    #[test]
    fn degenerate_segments() {
        let c = ExplorationConfig {
            start: 1.0,
            hold_frames: 10,
            mid: 0.5,
            mid_frames: 10,
            end: 0.2,
            end_frames: 10,
            heuristic: 0.0,
        };
        assert_eq!(epsilon(&c, 9), 1.0);
        assert_eq!(epsilon(&c, 10), 0.2);
    }
}

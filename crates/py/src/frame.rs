//! What an environment looks like from outside: the RGB frame of `render()` and the global
//! state vector of `state()` (for centralised training such as QMIX or VDN mixers).
//!
//! **Frame**, north up (axis 0 runs bottom to top, axis 1 left to right), `scale × scale`
//! pixels per cell:
//!
//! | cell | colour |
//! |---|---|
//! | unburnt | green, brighter the more recently the team measured it |
//! | burning, flagged burning in the belief | orange |
//! | burning, not flagged (missed, eq. 4) | red |
//! | burnt out | near black |
//! | UAV | white 3 × 3-cell square; a fixed-wing also shows its heading as a yellow line |
//!
//! **State**, `2 · cells + 4 · agents` floats: belief (0/1, row-major), coverage age / 255
//! (0 = measured last step, 1 = never or ≥ 255 steps ago), then `[x, y, ψ, φ]` of each UAV
//! (cells, radians).

use firefront_sim::belief::MAX_AGE;
use firefront_sim::timeline::CellState;
use firefront_sim::{Env, UavKind};

const ORANGE: [u8; 3] = [255, 165, 0];
const RED: [u8; 3] = [220, 20, 20];
const BURNT: [u8; 3] = [35, 35, 35];
const WHITE: [u8; 3] = [255, 255, 255];
const YELLOW: [u8; 3] = [255, 240, 60];

/// The global state vector (see the module docs).
pub fn state(env: &Env) -> Vec<f32> {
    let map = env.belief_map();
    let inv = 1.0 / MAX_AGE as f32;
    let mut out = Vec::with_capacity(2 * map.len() + 4 * env.agents());
    out.extend(map.belief().iter().map(|&b| b as f32));
    out.extend((0..map.len()).map(|c| map.age(c) as f32 * inv));
    out.extend(env.poses().iter().flat_map(|p| [p.x as f32, p.y as f32, p.psi as f32, p.phi as f32]));
    out
}

/// The RGB frame, `(height · scale) × (width · scale) × 3` bytes, row-major (see the module
/// docs).
pub fn rgb(env: &Env, scale: usize) -> Vec<u8> {
    let (h, w) = (env.config().fire.height, env.config().fire.width);
    let map = env.belief_map();
    let mut cells: Vec<[u8; 3]> = env
        .cell_states()
        .iter()
        .enumerate()
        .map(|(c, &s)| match s {
            s if s == CellState::Burning as u8 && map.belief()[c] == 1 => ORANGE,
            s if s == CellState::Burning as u8 => RED,
            s if s == CellState::BurntOut as u8 => BURNT,
            _ => {
                let fresh = 1.0 - map.age(c) as f32 / MAX_AGE as f32;
                [20 + (40.0 * fresh) as u8, 90 + (110.0 * fresh) as u8, 20 + (40.0 * fresh) as u8]
            }
        })
        .collect();
    let mut paint = |x: f64, y: f64, colour: [u8; 3]| {
        let (i, j) = (x.floor(), y.floor());
        if i >= 0.0 && j >= 0.0 && (i as usize) < h && (j as usize) < w {
            cells[i as usize * w + j as usize] = colour;
        }
    };
    for p in env.poses() {
        if env.kind() == UavKind::FixedWing {
            let (s, c) = p.psi.sin_cos();
            for k in 2..=4 {
                paint(p.x + k as f64 * c, p.y + k as f64 * s, YELLOW);
            }
        }
        for (di, dj) in (-1..=1).flat_map(|di| (-1..=1).map(move |dj| (di, dj))) {
            paint(p.x + di as f64, p.y + dj as f64, WHITE);
        }
    }
    let (rows, cols) = (h * scale, w * scale);
    let mut out = vec![0u8; rows * cols * 3];
    for (r, row) in out.chunks_exact_mut(cols * 3).enumerate() {
        let i = h - 1 - r / scale;
        for (c, px) in row.chunks_exact_mut(3).enumerate() {
            px.copy_from_slice(&cells[i * w + c / scale]);
        }
    }
    out
}

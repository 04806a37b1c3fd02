//! The global state vector of `state()` (for centralised training such as QMIX or VDN
//! mixers): `2 · cells + 4 · agents` floats: belief (0/1, row-major), coverage age / 255
//! (0 = measured last step, 1 = never or ≥ 255 steps ago), then `[x, y, ψ, φ]` of each UAV
//! (cells, radians). (`render()`'s picture is `firefront_sim::picture`'s.)

use firefront_sim::Env;
use firefront_sim::belief::MAX_AGE;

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

//! One footprint row's reports in a world with SPEC §10's sources (step 3 of
//! [`uncertain`](super::uncertain)), a row at a time: most rows see no fire, and their reports
//! are then the false alarms alone, placed by the geometric gaps without a look at each cell.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use crate::config::SensorConfig;
use crate::timeline::CellState;

/// A UAV's report row: the grid row `i`, its cells `j0..=j1`, the footprint's centre `(cx, cy)`
/// (where the UAV believes it measured) and the shift `(sx, sy)` of the reported cells from the
/// true ones.
pub(super) struct Row {
    pub i: usize,
    pub j0: usize,
    pub j1: usize,
    pub centre: (f64, f64),
    pub shift: (i64, i64),
}

/// The sensor's draws: its stream and the non-burning cells left before the next false alarm.
pub(super) struct Draws<'a> {
    pub rng: &'a mut ChaCha8Rng,
    pub gap: &'a mut u64,
}

/// Writes the reports (0 or 1) of `row`'s cells into `out` (one per cell, in order) under
/// sensor `s` over the true `state` (`h × w`, [`CellState`] per cell; off the grid nothing
/// burns): per cell the draws of the cell-by-cell rule, in the same order.
pub(super) fn report_row(s: &SensorConfig, state: &[u8], (h, w): (usize, usize), row: &Row, d: Draws, out: &mut [u8]) {
    let burning = CellState::Burning as u8;
    let (sx, sy) = row.shift;
    let ti = row.i as i64 - sx;
    // The reported cells whose true cell is on the grid: j in lo..=hi, the true cell j − sy.
    let (lo, hi) = (sy.max(row.j0 as i64), (w as i64 - 1 + sy).min(row.j1 as i64));
    let truth: &[u8] = if ti >= 0 && (ti as usize) < h && lo <= hi {
        let base = ti as usize * w;
        &state[base + (lo - sy) as usize..=base + (hi - sy) as usize]
    } else {
        &[]
    };
    // `truth[k]` is the true cell of the reported cell `j = lo + k` (lo ≥ j0).
    let off = if truth.is_empty() { 0 } else { (lo - row.j0 as i64) as usize };
    out.fill(0);
    if !s.is_noisy() {
        for (o, &t) in out[off..].iter_mut().zip(truth) {
            *o = (t == burning) as u8;
        }
        return;
    }
    let (pd, pfa, edge, r) = (s.detection, s.false_alarm, s.detection_edge, s.d_sight);
    if !truth.contains(&burning) {
        // No fire: every cell takes the next step of the gaps, `gap` cells quiet, then an alarm.
        let n = out.len() as u64;
        let mut pos = 0u64;
        while *d.gap < n - pos {
            pos += *d.gap;
            *d.gap = gap(d.rng, pfa);
            out[pos as usize] = (pfa > 0.0) as u8;
            pos += 1;
        }
        *d.gap -= n - pos;
        return;
    }
    let (cx, cy) = row.centre;
    for (k, o) in out.iter_mut().enumerate() {
        let j = row.j0 + k;
        let t = k.checked_sub(off).and_then(|k| truth.get(k));
        let report = if t == Some(&burning) {
            let (di, dj) = (row.i as f64 + 0.5 - cx, j as f64 + 0.5 - cy);
            let share = if r > 0.0 { (di.hypot(dj) / r).min(1.0) } else { 0.0 };
            d.rng.random::<f64>() < pd * (1.0 - (1.0 - edge) * share)
        } else if *d.gap > 0 {
            *d.gap -= 1;
            false
        } else {
            // A false alarm; the gap to the next one, over the cells that do not burn.
            *d.gap = gap(d.rng, pfa);
            pfa > 0.0
        };
        *o = report as u8;
    }
}

/// The number of failures before the first success of Bernoulli(`p`) trials, drawn by
/// inversion from one uniform (`u64::MAX` for `p = 0`: never).
pub(super) fn gap(rng: &mut ChaCha8Rng, p: f64) -> u64 {
    if p <= 0.0 {
        return u64::MAX;
    }
    if p >= 1.0 {
        return 0;
    }
    // 1 − u in (0, 1]: the logarithm is finite.
    let u = 1.0 - rng.random::<f64>();
    let k = (u.ln() / (1.0 - p).ln()).floor();
    if k >= u64::MAX as f64 { u64::MAX } else { k as u64 }
}

#[cfg(test)]
mod tests {
    use rand::RngExt;

    use super::*;
    use crate::seeds;

    /// The cell-by-cell rule that [`report_row`] implements.
    fn reference(s: &SensorConfig, state: &[u8], (h, w): (usize, usize), row: &Row, d: Draws, out: &mut Vec<u8>) {
        let burning = CellState::Burning as u8;
        let ((cx, cy), (sx, sy), r) = (row.centre, row.shift, s.d_sight);
        let ti = row.i as i64 - sx;
        for j in row.j0..=row.j1 {
            let tj = j as i64 - sy;
            let on_grid = ti >= 0 && tj >= 0 && (ti as usize) < h && (tj as usize) < w;
            let truth = on_grid && state[ti as usize * w + tj as usize] == burning;
            let report = if !s.is_noisy() {
                truth
            } else if truth {
                let (di, dj) = (row.i as f64 + 0.5 - cx, j as f64 + 0.5 - cy);
                let share = if r > 0.0 { (di.hypot(dj) / r).min(1.0) } else { 0.0 };
                d.rng.random::<f64>() < s.detection * (1.0 - (1.0 - s.detection_edge) * share)
            } else if *d.gap > 0 {
                *d.gap -= 1;
                false
            } else {
                *d.gap = gap(d.rng, s.false_alarm);
                s.false_alarm > 0.0
            };
            out.push(report as u8);
        }
    }

    /// Random rows, shifts (off the grid too), fires and sensors: the same reports, the same
    /// draws and the same gap as the cell-by-cell rule.
    #[test]
    fn a_row_reports_as_its_cells_one_by_one() {
        let (h, w) = (12, 15);
        let mut pick = seeds::stream(5, 98);
        let sensors = [
            SensorConfig::default(),
            SensorConfig { detection: 0.9, false_alarm: 0.2, detection_edge: 0.8, ..SensorConfig::default() },
            SensorConfig { detection: 1.0, false_alarm: 1.0, ..SensorConfig::default() },
            SensorConfig { detection: 0.7, false_alarm: 0.0, ..SensorConfig::default() },
        ];
        for s in &sensors {
            let (mut rng_a, mut rng_b) = (seeds::stream(1, 97), seeds::stream(1, 97));
            let (mut gap_a, mut gap_b) = (3u64, 3u64);
            for _ in 0..2000 {
                let fire = pick.random::<f64>() * 0.3;
                let state: Vec<u8> =
                    (0..h * w)
                        .map(|_| {
                            if pick.random::<f64>() < fire {
                                CellState::Burning as u8
                            } else {
                                CellState::Unburnt as u8
                            }
                        })
                        .collect();
                let (i, j0) = (pick.random_range(0..h), pick.random_range(0..w));
                let j1 = pick.random_range(j0..w);
                let shift = (pick.random_range(-4..5), pick.random_range(-4..5));
                let row = Row {
                    i,
                    j0,
                    j1,
                    centre: (pick.random::<f64>() * h as f64, pick.random::<f64>() * w as f64),
                    shift,
                };
                let mut out = vec![0; j1 + 1 - j0];
                report_row(s, &state, (h, w), &row, Draws { rng: &mut rng_a, gap: &mut gap_a }, &mut out);
                let mut expected = Vec::new();
                reference(s, &state, (h, w), &row, Draws { rng: &mut rng_b, gap: &mut gap_b }, &mut expected);
                assert_eq!(out, expected);
                assert_eq!(gap_a, gap_b);
                assert_eq!(rng_a.random::<u64>(), rng_b.random::<u64>());
            }
        }
    }
}

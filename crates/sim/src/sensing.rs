//! The downward-looking sensor of SPEC §4: which cells a UAV measures.
//!
//! A UAV at `(x, y)` measures every cell whose centre `(i + 0.5, j + 0.5)` lies within Euclidean
//! distance `d_sight` of it. The footprint is a disk, walked as one contiguous run of columns per
//! grid row, so no cell outside it is visited and no per-cell square root is taken. A UAV outside
//! the forest (a fixed-wing may fly out) measures only the part of the disk that is on the grid.

/// Calls `span(i, j0, j1)` for each grid row `i` that the disk of radius `r` around `(x, y)`
/// touches, with the inclusive column range `j0..=j1` of the cells it measures there.
#[inline]
pub fn for_each_span(x: f64, y: f64, r: f64, height: usize, width: usize, mut span: impl FnMut(usize, usize, usize)) {
    let r2 = r * r;
    // Rows whose centre is within r: x − 0.5 − r ≤ i ≤ x − 0.5 + r.
    let i_lo = (x - 0.5 - r).ceil().max(0.0);
    let i_hi = (x - 0.5 + r).floor().min(height as f64 - 1.0);
    // Also false for NaN positions, which measure nothing.
    if i_lo.partial_cmp(&i_hi).is_none_or(|o| o.is_gt()) {
        return;
    }
    for i in i_lo as usize..=i_hi as usize {
        let dx = i as f64 + 0.5 - x;
        let h2 = r2 - dx * dx;
        if h2 < 0.0 {
            continue;
        }
        let h = h2.sqrt();
        let j_lo = (y - 0.5 - h).ceil().max(0.0);
        let j_hi = (y - 0.5 + h).floor().min(width as f64 - 1.0);
        if j_lo <= j_hi {
            span(i, j_lo as usize, j_hi as usize);
        }
    }
}

/// Whether the cell `(i, j)` is in the footprint of a UAV at `(x, y)` (the reference definition
/// that [`for_each_span`] implements).
pub fn sees(x: f64, y: f64, r: f64, i: usize, j: usize) -> bool {
    let (dx, dy) = (i as f64 + 0.5 - x, j as f64 + 0.5 - y);
    dx * dx + dy * dy <= r * r
}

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
    // NaN positions measure nothing: `max` and `min` drop a NaN, so the bounds alone would span
    // the whole grid (found by the `replay` target of `cargo fuzz`, fuzz/, on a replay file's
    // stored pose).
    if x.is_nan() || y.is_nan() || i_lo.partial_cmp(&i_hi).is_none_or(|o| o.is_gt()) {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A NaN coordinate measures nothing, whichever it is; an infinite one is off the grid.
    #[test]
    fn nan_and_infinite_positions_measure_nothing() {
        for (x, y) in
            [(f64::NAN, 5.0), (5.0, f64::NAN), (f64::NAN, f64::NAN), (5.0, f64::INFINITY), (5.0, -f64::INFINITY)]
        {
            let mut cells = 0;
            for_each_span(x, y, 3.0, 10, 10, |_, j0, j1| cells += j1 + 1 - j0);
            assert_eq!(cells, 0, "({x}, {y})");
        }
        let mut cells = 0;
        for_each_span(5.0, 5.0, 3.0, 10, 10, |_, j0, j1| cells += j1 + 1 - j0);
        assert!(cells > 0);
    }
}

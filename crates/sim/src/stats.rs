//! Small statistics for reporting evaluations: the mean, the sample standard deviation and a
//! percentile bootstrap interval of the mean with a fixed resampling seed.
//!
//! `firefront report` puts a 95 % bootstrap interval beside each Table 5 "All" (the mean score
//! over the test episodes). The interval is reproducible: the resampling draws come from a
//! ChaCha8 stream seeded with [`BOOTSTRAP_SEED`], so a report is the same on every run.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Resampling seed of the report's intervals.
pub const BOOTSTRAP_SEED: u64 = 20_210_131;

/// Resamples of the report's intervals.
pub const BOOTSTRAP_RESAMPLES: usize = 10_000;

/// Mean of a sample (NaN when empty).
pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
}

/// Sample standard deviation (divisor `n − 1`; 0 for fewer than two values).
pub fn std_dev(v: &[f64]) -> f64 {
    if v.len() < 2 {
        return 0.0;
    }
    let m = mean(v);
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// Percentile bootstrap interval of the mean of `sample` at confidence `level` (e.g. 0.95).
///
/// Draws `resamples` samples of `sample.len()` values with replacement (resample `b` takes
/// its `n` indices in order from one ChaCha8 stream seeded with `seed`, each uniform in
/// `0..n`), sorts their means, and returns the means at sorted positions `⌊α·B⌋` and
/// `B − 1 − ⌊α·B⌋` with `α = (1 − level) / 2` and `B = resamples`. An empty sample gives
/// (NaN, NaN); a sample of one value gives that value twice.
pub fn bootstrap_mean_interval(sample: &[f64], resamples: usize, level: f64, seed: u64) -> (f64, f64) {
    let n = sample.len();
    if n == 0 || resamples == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut means: Vec<f64> =
        (0..resamples).map(|_| (0..n).map(|_| sample[rng.random_range(0..n)]).sum::<f64>() / n as f64).collect();
    means.sort_by(f64::total_cmp);
    let alpha = ((1.0 - level) / 2.0).clamp(0.0, 0.5);
    let lo = ((alpha * resamples as f64).floor() as usize).min(resamples - 1);
    (means[lo], means[resamples - 1 - lo])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_std() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(mean(&v), 2.5);
        assert!((std_dev(&v) - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(std_dev(&[3.0]), 0.0);
        assert!(mean(&[]).is_nan());
    }

    #[test]
    fn bootstrap_matches_an_independent_computation() {
        // A known sample: 40 scores.
        let sample: Vec<f64> = (0..40).map(|k| ((k * 37 % 41) as f64) / 41.0).collect();
        let (b, level, seed) = (2_000, 0.95, 7);
        // Independently: draw all indices first, then average resample by resample.
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let idx: Vec<usize> = (0..b * sample.len()).map(|_| rng.random_range(0..sample.len())).collect();
        let mut means: Vec<f64> =
            idx.chunks(sample.len()).map(|c| c.iter().map(|&i| sample[i]).sum::<f64>() / c.len() as f64).collect();
        means.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let expected = (means[50], means[1949]); // ⌊0.025 · 2000⌋ = 50, 2000 − 1 − 50
        assert_eq!(bootstrap_mean_interval(&sample, b, level, seed), expected);
        // And it brackets the mean, about ±1.96 standard errors wide.
        let (lo, hi) = expected;
        let m = mean(&sample);
        let se = std_dev(&sample) / (sample.len() as f64).sqrt();
        assert!(lo < m && m < hi);
        assert!(((hi - lo) / (2.0 * 1.96 * se) - 1.0).abs() < 0.15, "width {} vs {}", hi - lo, 2.0 * 1.96 * se);
        // Deterministic for a seed.
        assert_eq!(bootstrap_mean_interval(&sample, b, level, seed), bootstrap_mean_interval(&sample, b, level, seed));
    }

    #[test]
    fn degenerate_samples() {
        assert!(bootstrap_mean_interval(&[], 100, 0.95, 1).0.is_nan());
        assert_eq!(bootstrap_mean_interval(&[0.3], 100, 0.95, 1), (0.3, 0.3));
    }
}

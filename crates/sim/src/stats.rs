//! Small statistics for reporting evaluations: the mean, the sample standard deviation and a
//! percentile bootstrap interval of the mean with a fixed resampling seed.
//!
//! `firefront report` puts a 95 % bootstrap interval beside each Table 5 "All" (the mean score
//! over the test episodes). The interval is reproducible: the resampling draws come from a
//! ChaCha8 stream seeded with [`BOOTSTRAP_SEED`], so a report is the same on every run.
//! `firefront suite` compares policies on the same seeds: [`bootstrap_paired_interval`]
//! resamples episodes jointly across the series measured on them (a policy's and the
//! heuristic's scores) and across several such groups (scenarios) at once.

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
    let means: Vec<f64> =
        (0..resamples).map(|_| (0..n).map(|_| sample[rng.random_range(0..n)]).sum::<f64>() / n as f64).collect();
    percentile_interval(means, level)
}

/// The values at sorted positions `⌊α·B⌋` and `B − 1 − ⌊α·B⌋` of `values` (`B` of them, not
/// empty), `α = (1 − level) / 2`; NaN sorts last.
fn percentile_interval(mut values: Vec<f64>, level: f64) -> (f64, f64) {
    values.sort_by(f64::total_cmp);
    let b = values.len();
    let alpha = ((1.0 - level) / 2.0).clamp(0.0, 0.5);
    let lo = ((alpha * b as f64).floor() as usize).min(b - 1);
    (values[lo], values[b - 1 - lo])
}

/// Percentile bootstrap interval of a statistic of paired samples, grouped.
///
/// `groups[g]` holds series of equal length `n_g` measured on the same units (e.g. a policy's
/// and the heuristic's scores on the same seeds, series 0 and 1). Each of `resamples` resamples
/// draws, per group in order, `n_g` indices uniform in `0..n_g` from one ChaCha8 stream seeded
/// with `seed`, and takes the mean of every series of the group at those indices (the same
/// indices for each series: pairs stay pairs); `stat` maps these means (`means[g][series]`) to
/// the statistic. The interval is at sorted positions `⌊α·B⌋` and `B − 1 − ⌊α·B⌋` as in
/// [`bootstrap_mean_interval`]; resamples where `stat` is NaN sort last (`total_cmp`). No
/// resamples, no group or an empty group give (NaN, NaN).
pub fn bootstrap_paired_interval(
    groups: &[Vec<&[f64]>],
    resamples: usize,
    level: f64,
    seed: u64,
    stat: impl Fn(&[Vec<f64>]) -> f64,
) -> (f64, f64) {
    if resamples == 0 || groups.is_empty() || groups.iter().any(|g| g.is_empty() || g[0].is_empty()) {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut means: Vec<Vec<f64>> = groups.iter().map(|g| vec![0.0; g.len()]).collect();
    let mut stats = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        for (g, m) in groups.iter().zip(means.iter_mut()) {
            let n = g[0].len();
            m.fill(0.0);
            for _ in 0..n {
                let k = rng.random_range(0..n);
                for (sum, series) in m.iter_mut().zip(g) {
                    *sum += series[k];
                }
            }
            for sum in m.iter_mut() {
                *sum /= n as f64;
            }
        }
        stats.push(stat(&means));
    }
    percentile_interval(stats, level)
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
    fn paired_bootstrap_resamples_pairs_together() {
        let a: Vec<f64> = (0..30).map(|k| 0.1 + ((k * 17 % 31) as f64) / 100.0).collect();
        let b: Vec<f64> = a.iter().map(|x| 2.0 * x).collect();
        // A series against itself, or a fixed multiple of it: the ratio never varies.
        let ratio = |m: &[Vec<f64>]| m[0][0] / m[0][1];
        assert_eq!(bootstrap_paired_interval(&[vec![&a, &a]], 500, 0.95, 3, ratio), (1.0, 1.0));
        let (lo, hi) = bootstrap_paired_interval(&[vec![&b, &a]], 500, 0.95, 3, ratio);
        assert!((lo - 2.0).abs() < 1e-12 && (hi - 2.0).abs() < 1e-12, "{lo} {hi}");
        // One series, one group: the mean's interval of `bootstrap_mean_interval`.
        let mean0 = |m: &[Vec<f64>]| m[0][0];
        assert_eq!(
            bootstrap_paired_interval(&[vec![&a]], 700, 0.95, 9, mean0),
            bootstrap_mean_interval(&a, 700, 0.95, 9)
        );
        // Two groups: a statistic of both brackets its point value.
        let c: Vec<f64> = a.iter().rev().copied().collect();
        let both = |m: &[Vec<f64>]| m[0][0] + m[1][0];
        let (lo, hi) = bootstrap_paired_interval(&[vec![&a], vec![&c]], 700, 0.95, 9, both);
        assert!(lo < mean(&a) + mean(&c) && mean(&a) + mean(&c) < hi);
        assert!(bootstrap_paired_interval(&[], 10, 0.95, 1, both).0.is_nan());
    }

    #[test]
    fn degenerate_samples() {
        assert!(bootstrap_mean_interval(&[], 100, 0.95, 1).0.is_nan());
        assert_eq!(bootstrap_mean_interval(&[0.3], 100, 0.95, 1), (0.3, 0.3));
    }
}

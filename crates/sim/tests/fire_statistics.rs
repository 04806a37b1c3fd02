//! Statistical tests of the fire against references derived from SPEC §1 alone.
//!
//! 1. The first fire step from the 5 × 5 block without wind: the expected number of ignitions
//!    is `Σ_c P(c)` over the candidate cells, with `P` written out from eq. (1)–(2) here.
//! 2. A naive, independent implementation of SPEC §1 (every cell near the fire, every neighbour,
//!    the formula as written, its own random numbers) is run over many seeds beside the
//!    simulator's; the mean and spread of the burning and burnt-out cell counts must agree within
//!    sampling error.

use firefront_sim::fire::Fire;
use firefront_sim::{FireConfig, seeds};
use rand::RngExt;

const KAPPA: f64 = 0.05;
const D_MAX: f64 = 2.5;

/// Ignition probability of a candidate from eq. (1)–(2), with `burning(k, l)` the old state.
fn ignition_probability(n: i64, m: i64, wind: (f64, f64), d_max: f64, burning: &dyn Fn(i64, i64) -> bool) -> f64 {
    let mut none = 1.0;
    let reach = d_max.ceil() as i64;
    for k in n - reach..=n + reach {
        for l in m - reach..=m + reach {
            // Most neighbours do not burn: ask that first (the test's run time is this loop).
            if !burning(k, l) {
                continue;
            }
            let d = ((n - k) as f64, (m - l) as f64);
            let norm = d.0.hypot(d.1);
            if norm == 0.0 || norm >= d_max {
                continue;
            }
            let p0 = KAPPA / (norm * norm);
            let pw = KAPPA * (wind.0 * d.0 + wind.1 * d.1) / (norm * norm);
            none *= 1.0 - (p0 + pw).clamp(0.0, 1.0);
        }
    }
    1.0 - none
}

/// Also with a longer reach (d_max = 5, which takes the simulator's general path) and wind.
#[test]
fn first_step_ignitions_match_the_formula() {
    for (d_max, speed) in [(D_MAX, 0.0), (5.0, 0.7)] {
        first_step_case(d_max, speed);
    }
}

fn first_step_case(d_max: f64, speed: f64) {
    let cfg = FireConfig {
        wind_speed: Some(speed),
        wind_direction: Some(firefront_sim::fire::Cardinal::East),
        d_max,
        ..FireConfig::default()
    };
    let block = |k: i64, l: i64| (48..=52).contains(&k) && (48..=52).contains(&l);
    let (mut mean, mut var) = (0.0, 0.0);
    for n in 40..60 {
        for m in 40..60 {
            if !block(n, m) {
                let p = ignition_probability(n, m, (0.0, speed), d_max, &block);
                mean += p;
                var += p * (1.0 - p);
            }
        }
    }
    let runs = 4000;
    let mut total = 0usize;
    for seed in 0..runs {
        let mut rng = seeds::stream(seed, seeds::FIRE_STREAM);
        let mut fire = Fire::new(&cfg, &mut rng);
        total += fire.step(&mut rng).0.len();
    }
    let observed = total as f64 / runs as f64;
    let sigma = (var / runs as f64).sqrt();
    assert!((observed - mean).abs() < 4.0 * sigma, "d_max {d_max}: observed {observed}, expected {mean} ± {sigma}");
}

/// SPEC §1 written out naively on an `s × s` grid; returns (burning, burnt-out) counts after each
/// of `steps` fire steps.
fn reference_fire(s: usize, steps: usize, rng: &mut impl rand::Rng) -> Vec<(usize, usize)> {
    let mut fuel: Vec<i32> = (0..s * s).map(|_| rng.random_range(15..=20)).collect();
    let speed: f64 = rng.random::<f64>();
    let wind = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)][rng.random_range(0..4usize)];
    let wind = (wind.0 * speed, wind.1 * speed);
    let mut burning = vec![false; s * s];
    let mut out = vec![false; s * s];
    let lo = s / 2 - 2;
    for i in lo..lo + 5 {
        for j in lo..lo + 5 {
            burning[i * s + j] = true;
        }
    }
    let mut counts = Vec::new();
    for _ in 0..steps {
        let old = burning.clone();
        let at = |k: i64, l: i64| {
            k >= 0 && l >= 0 && (k as usize) < s && (l as usize) < s && old[k as usize * s + l as usize]
        };
        // Outside the burning cells' bounding box grown by d_max no cell can ignite (P = 0, and
        // no random number is drawn for P = 0), so the formula is asked only inside it.
        let (mut lo_n, mut hi_n, mut lo_m, mut hi_m) = (s, 0, s, 0);
        for (c, _) in old.iter().enumerate().filter(|&(_, &b)| b) {
            (lo_n, hi_n, lo_m, hi_m) = (lo_n.min(c / s), hi_n.max(c / s), lo_m.min(c % s), hi_m.max(c % s));
        }
        let reach = D_MAX.ceil() as usize;
        let near =
            |n: usize, m: usize| n + reach >= lo_n && n <= hi_n + reach && m + reach >= lo_m && m <= hi_m + reach;
        for n in 0..s {
            for m in 0..s {
                let c = n * s + m;
                if old[c] {
                    if fuel[c] > 0 {
                        fuel[c] -= 1;
                    } else {
                        burning[c] = false;
                        out[c] = true;
                    }
                } else if fuel[c] > 0 && near(n, m) {
                    let p = ignition_probability(n as i64, m as i64, wind, D_MAX, &at);
                    if p > 0.0 && rng.random::<f64>() < p {
                        burning[c] = true;
                    }
                }
            }
        }
        counts.push((burning.iter().filter(|&&b| b).count(), out.iter().filter(|&&b| b).count()));
    }
    counts
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (m, (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt())
}

#[test]
fn burning_and_burnt_out_counts_match_a_naive_reference() {
    let (s, steps, runs) = (64usize, 36usize, 300u64);
    let cfg = FireConfig { height: s, width: s, ..FireConfig::default() };
    let mut ours = vec![Vec::new(); steps];
    let mut theirs = vec![Vec::new(); steps];
    for seed in 0..runs {
        let mut rng = seeds::stream(seed, seeds::FIRE_STREAM);
        let mut fire = Fire::new(&cfg, &mut rng);
        let mut out = 0usize;
        for counts in ours.iter_mut() {
            out += fire.step(&mut rng).1.len();
            counts.push((fire.burning_count(), out));
        }
        let mut rng = seeds::stream(seed + 1_000_000, 7);
        for (k, c) in reference_fire(s, steps, &mut rng).into_iter().enumerate() {
            theirs[k].push(c);
        }
    }
    for k in [5, 11, 17, 23, 35] {
        for (what, pick) in [("burning", 0usize), ("burnt-out", 1)] {
            let get = |v: &Vec<(usize, usize)>| {
                v.iter().map(|c| if pick == 0 { c.0 as f64 } else { c.1 as f64 }).collect::<Vec<_>>()
            };
            let (ma, sa) = mean_sd(&get(&ours[k]));
            let (mb, sb) = mean_sd(&get(&theirs[k]));
            let se = ((sa * sa + sb * sb) / runs as f64).sqrt();
            assert!(
                (ma - mb).abs() < 4.0 * se.max(1e-9),
                "step {}: {what} mean {ma:.1} vs reference {mb:.1} (se {se:.2})",
                k + 1
            );
            if sb > 1.0 {
                let ratio = sa / sb;
                assert!((0.8..1.25).contains(&ratio), "step {}: {what} spread {sa:.1} vs reference {sb:.1}", k + 1);
            }
        }
    }
}

//! The fire shifts of SPEC §10, measured: wind changes at their probability's rate (and the
//! kernel follows the new wind), several ignitions a block apart, fire breaks without fuel
//! (jumped when 1 cell wide, never when 3), the κ field standardised and smooth; each source's
//! draws untouched by switching another on; with every key at its default the fire bit for bit
//! as before the shifts existed; the keys' validation and serialisation; breaks and κ in the
//! picture.

use firefront_sim::fire::{Cardinal, Fire, Wind};
use firefront_sim::layout::{KAPPA_CORRELATION, Layout};
use firefront_sim::picture::{self, Canvas};
use firefront_sim::timeline::{CellState, FireTimeline};
use firefront_sim::{ConfigError, Env, EnvConfig, FireConfig, UavKind, seeds};

/// FNV-1a over a timeline: initial fuel and burning cells, the wind, every step's events.
fn fingerprint(tl: &FireTimeline) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for &f in tl.initial_fuel() {
        eat(f as u64);
    }
    for (c, &s) in initial_state(tl).iter().enumerate() {
        if s != 0 {
            eat(c as u64);
        }
    }
    eat(tl.wind().speed.to_bits());
    eat(tl.wind().direction as u64);
    for k in 1..=tl.steps() {
        let (ign, ext) = tl.events(k);
        eat(k as u64);
        ign.iter().for_each(|&c| eat(c as u64));
        eat(u64::MAX);
        ext.iter().for_each(|&c| eat(c as u64));
    }
    h
}

fn initial_state(tl: &FireTimeline) -> Vec<u8> {
    let mut state = vec![0u8; tl.height() * tl.width()];
    tl.state_at(0, &mut state);
    state
}

/// The configs of the regression fixture: the paper preset, a small grid with a fixed wind, a
/// long reach (the general path of the fire step) and a wide fuel range.
fn fixture_configs() -> Vec<FireConfig> {
    let d = FireConfig::default();
    vec![
        d.clone(),
        FireConfig { height: 40, width: 60, wind_speed: Some(0.6), wind_direction: Some(Cardinal::West), ..d.clone() },
        FireConfig { d_max: 5.0, kappa: 0.02, ..d.clone() },
        FireConfig { fuel_min: 0, fuel_max: 9, initial_fire_size: 3, kappa: 0.2, ..d },
    ]
}

const PAPER_STEPS: usize = 12 + 319 / 5;

/// Regression fixture, not a reference: the fingerprints of 4 configs × 6 seeds as the code
/// before the fire shifts (commit fac3dd2) computed them.
const FINGERPRINTS_BEFORE_SHIFTS: [u64; 24] = [
    0xe6aa6524a7a108a5,
    0xf85731ff12995f21,
    0x25de71fac525b779,
    0x99b85ba38937bd3d,
    0xa3960d4c3c44a170,
    0x09d60a992892281e,
    0x2996ceac7e5957e3,
    0xaa8bd51a9ec051fc,
    0x2de54f9dd8951d81,
    0xd63f3f5df5365841,
    0xf75e1c132ceece3f,
    0xb2c836b7f36bf12c,
    0xe24597404205494a,
    0x455d1dd7c3b786f8,
    0x3f288a5e82dca6ec,
    0x50c51fc42a814871,
    0x98e3e63caadca9f2,
    0xdd4dd1aae0d2da47,
    0x49b675b80106d24a,
    0x9a5f74242df821fb,
    0x96a94e99f67579f7,
    0xad0149c2806d885e,
    0xf3d4f50c4c530559,
    0xf5d1390d3372b9c6,
];

#[test]
fn with_every_key_at_its_default_the_fire_is_as_before() {
    assert_eq!(PAPER_STEPS, FireTimeline::steps_for(&EnvConfig::default()));
    let now: Vec<u64> = fixture_configs()
        .iter()
        .flat_map(|cfg| {
            (0..6u64).map(move |seed| fingerprint(&FireTimeline::simulate(cfg, seed * 7919 + 3, PAPER_STEPS)))
        })
        .collect();
    assert_eq!(now, FINGERPRINTS_BEFORE_SHIFTS);
    // And the layout keys at their defaults draw nothing: the paper's layout.
    let cfg = FireConfig::default();
    assert_eq!(Layout::draw(&cfg, 5), Layout::paper(&cfg));
    let tl = FireTimeline::simulate(&cfg, 5, PAPER_STEPS);
    assert!(tl.breaks().is_none() && tl.kappa_field().is_none());
    assert!((0..=PAPER_STEPS).all(|k| tl.wind_at(k) == tl.wind()));
}

/// The events of `steps` steps of `fire`, with the wind set to `turn` before step `turn_at`.
fn run(mut fire: Fire, seed: u64, steps: usize, turn_at: usize, turn: Wind) -> Vec<(Vec<u32>, Vec<u32>)> {
    let mut rng = seeds::stream(seed, 77);
    (1..=steps)
        .map(|k| {
            if k == turn_at {
                fire.set_wind(turn);
            }
            let (i, e) = fire.step(&mut rng);
            (i.to_vec(), e.to_vec())
        })
        .collect()
}

/// The field path's factors equal the uniform path's up to rounding, so the two take the same
/// ignitions unless a draw falls within a few ulps of a probability: on these seeds, never.
#[test]
fn a_field_equal_to_kappa_everywhere_burns_as_the_uniform_path() {
    // d_max 2.5 (one pattern per candidate on the uniform path) and 5 (its row loop).
    for d_max in [2.5, 5.0] {
        let cfg = FireConfig { d_max, kappa: 0.08, ..FireConfig::default() };
        for seed in 0..3 {
            let mut layout = Layout::paper(&cfg);
            layout.kappa = Some(vec![cfg.kappa; cfg.height * cfg.width]);
            let turn = Wind { speed: 0.8, direction: Cardinal::South };
            let uniform = Fire::new(&cfg, &mut seeds::stream(seed, 0));
            let field = Fire::with_layout(&cfg, &layout, &mut seeds::stream(seed, 0));
            assert!(uniform.kappa_field().is_none() && field.kappa_field().is_some());
            let (a, b) = (run(uniform, seed, 40, 20, turn), run(field, seed, 40, 20, turn));
            assert!(a.iter().map(|s| s.0.len()).sum::<usize>() > 100, "the fire spread");
            assert_eq!(a, b, "d_max {d_max} seed {seed}");
        }
    }
}

#[test]
fn a_new_wind_rebuilds_the_kernel() {
    let east = FireConfig { wind_speed: Some(0.7), wind_direction: Some(Cardinal::East), ..FireConfig::default() };
    let north = FireConfig { wind_direction: Some(Cardinal::North), ..east.clone() };
    let to_north = Wind { speed: 0.7, direction: Cardinal::North };
    for seed in 0..3 {
        let turned = Fire::new(&east, &mut seeds::stream(seed, 0));
        let mut check = turned.clone();
        check.set_wind(to_north);
        assert_eq!(check.kernel(), firefront_sim::fire::kernel(0.05, 2.5, (0.7, 0.0)));
        // Turned before the first step, the east fire burns as the north one.
        let a = run(turned, seed, 30, 1, to_north);
        let b = run(Fire::new(&north, &mut seeds::stream(seed, 0)), seed, 30, 0, to_north);
        assert_eq!(a, b);
    }
}

/// Fire steps of `seeds` timelines of `cfg` in which the wind changed, out of all steps.
fn wind_changes(cfg: &FireConfig, seeds: std::ops::Range<u64>, steps: usize) -> (usize, usize) {
    let (mut changes, mut total) = (0, 0);
    for seed in seeds {
        let tl = FireTimeline::simulate(cfg, seed, steps);
        for k in 1..=steps {
            let (before, after) = (tl.wind_at(k - 1), tl.wind_at(k));
            assert!((0.0..=cfg.wind_max).contains(&after.speed));
            // A redrawn speed is continuous: it equals the old one with probability 0.
            changes += (before != after) as usize;
        }
        total += steps;
    }
    (changes, total)
}

#[test]
fn the_wind_changes_at_its_probability() {
    let cfg = |p: f64| FireConfig { height: 20, width: 20, wind_change: p, ..FireConfig::default() };
    for p in [0.05, 0.3, 1.0] {
        let (changes, n) = wind_changes(&cfg(p), 0..200, PAPER_STEPS);
        // 99.9 % binomial interval (normal approximation, 3.29 standard deviations).
        let (mean, sd) = (n as f64 * p, (n as f64 * p * (1.0 - p)).sqrt());
        assert!((changes as f64 - mean).abs() <= 3.29 * sd + 0.5, "p {p}: {changes} changes in {n} steps");
    }
    // A fixed direction stays fixed, and only the speed changes.
    let fixed = FireConfig { wind_direction: Some(Cardinal::West), ..cfg(0.5) };
    let tl = FireTimeline::simulate(&fixed, 1, PAPER_STEPS);
    assert!((0..=PAPER_STEPS).all(|k| tl.wind_at(k).direction == Cardinal::West));
    assert!((1..=PAPER_STEPS).any(|k| tl.wind_at(k) != tl.wind()));
}

#[test]
fn several_ignitions_burn_a_block_apart() {
    let s = 5;
    for n in [2, 4, 16] {
        let cfg = FireConfig { ignitions: n, ..FireConfig::default() };
        let env = EnvConfig { fire: cfg.clone(), ..Default::default() };
        env.validate().unwrap();
        for seed in 0..10 {
            let tl = FireTimeline::simulate(&cfg, seed, 0);
            let blocks = tl.initial_blocks();
            assert_eq!(blocks.len(), n);
            assert_eq!(blocks[0], (48, 48));
            for (a, p) in blocks.iter().enumerate() {
                assert!(p.0 + s <= 100 && p.1 + s <= 100);
                for q in &blocks[a + 1..] {
                    assert!(p.0.abs_diff(q.0).max(p.1.abs_diff(q.1)) >= 2 * s, "{p:?} {q:?}");
                }
            }
            let state = initial_state(&tl);
            let burning: Vec<usize> = (0..state.len()).filter(|&c| state[c] == CellState::Burning as u8).collect();
            assert_eq!(burning.len(), n * s * s);
            let inside =
                |c: usize, &(i, j): &(usize, usize)| (i..i + s).contains(&(c / 100)) && (j..j + s).contains(&(c % 100));
            assert!(burning.iter().all(|&c| blocks.iter().any(|b| inside(c, b))));
        }
    }
    // Uniform placement: over many seeds the second block's centre averages near the grid's
    // centre (49.5 for corners uniform in 0..=95, the exclusion zone being symmetric about it).
    let cfg = FireConfig { ignitions: 2, ..FireConfig::default() };
    let corners: Vec<(usize, usize)> = (0..400).map(|seed| Layout::draw(&cfg, seed).blocks[1]).collect();
    let mean_i = corners.iter().map(|c| c.0 as f64).sum::<f64>() / 400.0;
    assert!((mean_i - 47.5).abs() < 4.0, "mean corner row {mean_i}");
}

#[test]
fn fire_breaks_hold_no_fuel() {
    let base = FireConfig::default();
    for (breaks, width) in [(1, 1), (3, 2), (5, 4)] {
        let cfg = FireConfig { breaks, break_width: width, ..base.clone() };
        for seed in 0..5 {
            let (plain, tl) =
                (FireTimeline::simulate(&base, seed, PAPER_STEPS), FireTimeline::simulate(&cfg, seed, PAPER_STEPS));
            let mask = tl.breaks().unwrap();
            let cells = mask.iter().filter(|&&b| b).count();
            // A line across a 100-cell grid, `width` wide: at least 20 cells long.
            assert!(cells >= width * 20, "{breaks} breaks of width {width}: {cells} cells");
            for ((&broken, &fuel), &without) in mask.iter().zip(tl.initial_fuel()).zip(plain.initial_fuel()) {
                assert_eq!(fuel, if broken { 0 } else { without });
            }
            // The initial fire and wind are the paper's; a break cell never burns.
            assert_eq!(initial_state(&tl), initial_state(&plain));
            assert_eq!(tl.wind(), plain.wind());
            let mut state = initial_state(&tl);
            for k in 1..=PAPER_STEPS {
                tl.apply(k, &mut state);
                assert!((0..mask.len()).all(|c| !mask[c] || state[c] == CellState::Unburnt as u8));
            }
        }
    }
    // One break of width 3: in every row and column away from the initial block its cells are
    // one run, at least 3 long unless cut by the grid's edge, and exactly 3 where the line is
    // close to parallel (the run across the line is 3 / |cos| of its angle to the row).
    let cfg = FireConfig { breaks: 1, break_width: 3, ..base };
    let mut shortest = usize::MAX;
    for seed in 0..100 {
        let tl = FireTimeline::simulate(&cfg, seed, 0);
        let m = tl.breaks().unwrap();
        for line in (0..100).filter(|k| !(48..=52).contains(k)) {
            for cells in
                [(0..100).map(|j| m[line * 100 + j]).collect::<Vec<_>>(), (0..100).map(|i| m[i * 100 + line]).collect()]
            {
                let on: Vec<usize> = (0..100).filter(|&k| cells[k]).collect();
                let (Some(&a), Some(&b)) = (on.first(), on.last()) else { continue };
                assert_eq!(b - a + 1, on.len(), "seed {seed}: one run");
                if a > 0 && b < 99 {
                    shortest = shortest.min(on.len());
                }
            }
        }
    }
    assert_eq!(shortest, 3);
}

/// The cells 4-connected to the initial fire without crossing a break: the fire's side of it.
fn fire_side(tl: &FireTimeline, breaks: &[bool]) -> Vec<bool> {
    let (h, w) = (tl.height(), tl.width());
    let mut side = vec![false; h * w];
    let mut stack: Vec<usize> =
        initial_state(tl).iter().enumerate().filter(|(_, s)| **s != 0).map(|(c, _)| c).collect();
    while let Some(c) = stack.pop() {
        if side[c] || breaks[c] {
            continue;
        }
        side[c] = true;
        let (i, j) = (c / w, c % w);
        stack.extend(
            [(i > 0).then(|| c - w), (i + 1 < h).then(|| c + w), (j > 0).then(|| c - 1), (j + 1 < w).then(|| c + 1)]
                .into_iter()
                .flatten(),
        );
    }
    side
}

#[test]
fn the_fire_jumps_a_narrow_break_and_not_a_wide_one() {
    // d_max 2.5: the longest offset is 2.24 across a line, so a 1-cell break can be jumped and a
    // 3-cell one never. A fast fire over 200 steps reaches the break in most seeds.
    let (mut crossed, mut reached) = (0, 0);
    for (width, seeds) in [(1, 0..30u64), (3, 0..30)] {
        let cfg = FireConfig { breaks: 1, break_width: width, kappa: 0.12, ..FireConfig::default() };
        for seed in seeds {
            let tl = FireTimeline::simulate(&cfg, seed, 200);
            let breaks = tl.breaks().unwrap();
            let side = fire_side(&tl, breaks);
            let burnt: Vec<usize> = (1..=200).flat_map(|k| tl.events(k).0.to_vec()).map(|c| c as usize).collect();
            let beyond = burnt.iter().filter(|&&c| !side[c]).count();
            if width == 3 {
                assert_eq!(beyond, 0, "seed {seed}: the fire crossed a 3-cell break");
            } else {
                // The fire reached the break if it burnt a cell next to it.
                let near = |c: usize| {
                    [c.wrapping_sub(1), c + 1, c.wrapping_sub(100), c + 100]
                        .iter()
                        .any(|&n| n < breaks.len() && breaks[n])
                };
                reached += burnt.iter().any(|&c| near(c)) as usize;
                crossed += (beyond > 0) as usize;
            }
        }
    }
    assert!(reached >= 10 && crossed * 2 >= reached, "1-cell breaks: reached in {reached} seeds, crossed in {crossed}");
}

#[test]
fn the_kappa_field_is_standardised_and_smooth() {
    let v = 0.5;
    let cfg = FireConfig { kappa_variation: v, ..FireConfig::default() };
    let (mut lag1, mut lag10, mut pairs1, mut pairs10) = (0.0, 0.0, 0.0, 0.0);
    for seed in 0..40 {
        let tl = FireTimeline::simulate(&cfg, seed, 0);
        let z: Vec<f64> = tl.kappa_field().unwrap().iter().map(|k| (k / cfg.kappa).ln() / v).collect();
        let n = z.len() as f64;
        let mean = z.iter().sum::<f64>() / n;
        let var = z.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        assert!(mean.abs() < 1e-9 && (var - 1.0).abs() < 1e-9, "seed {seed}: mean {mean}, variance {var}");
        for i in 0..100 {
            for j in 0..100 {
                if j + 1 < 100 {
                    lag1 += z[i * 100 + j] * z[i * 100 + j + 1];
                    pairs1 += 1.0;
                }
                if i + 10 < 100 {
                    lag10 += z[i * 100 + j] * z[(i + 10) * 100 + j];
                    pairs10 += 1.0;
                }
            }
        }
    }
    // Correlation exp(−r² / L²): 0.99 at one cell, 1/e at L = 10 cells.
    assert_eq!(KAPPA_CORRELATION, 10.0);
    let (c1, c10) = (lag1 / pairs1, lag10 / pairs10);
    assert!(c1 > 0.95, "lag-1 correlation {c1}");
    assert!((c10 - (-1f64).exp()).abs() < 0.1, "lag-10 correlation {c10}");
    // A varying κ changes the fire, from the same fuel and wind.
    let plain = FireTimeline::simulate(&FireConfig::default(), 3, PAPER_STEPS);
    let varied = FireTimeline::simulate(&cfg, 3, PAPER_STEPS);
    assert_eq!(plain.initial_fuel(), varied.initial_fuel());
    assert_eq!(initial_state(&plain), initial_state(&varied));
    assert_ne!(fingerprint(&plain), fingerprint(&varied));
}

#[test]
fn switching_one_source_on_leaves_the_others_draws() {
    let base = FireConfig::default();
    let all =
        FireConfig { wind_change: 0.1, ignitions: 3, breaks: 2, break_width: 2, kappa_variation: 0.7, ..base.clone() };
    let only = |f: fn(&mut FireConfig, &FireConfig)| {
        let mut c = base.clone();
        f(&mut c, &all);
        c
    };
    let wind = only(|c, a| c.wind_change = a.wind_change);
    let ignitions = only(|c, a| c.ignitions = a.ignitions);
    let breaks = only(|c, a| c.breaks = a.breaks);
    let breaks = FireConfig { break_width: all.break_width, ..breaks };
    let kappa = only(|c, a| c.kappa_variation = a.kappa_variation);
    for seed in 0..6 {
        let sim = |c: &FireConfig| FireTimeline::simulate(c, seed, PAPER_STEPS);
        let (p, tw, ti, tb, tk, ta) = (sim(&base), sim(&wind), sim(&ignitions), sim(&breaks), sim(&kappa), sim(&all));
        // Wind changes: the fuel, the start and the first wind as without; the events too until
        // the first change.
        assert_eq!((tw.initial_fuel(), initial_state(&tw), tw.wind()), (p.initial_fuel(), initial_state(&p), p.wind()));
        let first = (1..=PAPER_STEPS).find(|&k| tw.wind_at(k) != tw.wind()).unwrap_or(PAPER_STEPS);
        assert!((1..=first).all(|k| tw.events(k) == p.events(k)));
        // Ignitions, κ: the fuel and wind as without.
        for t in [&ti, &tk] {
            assert_eq!((t.initial_fuel(), t.wind()), (p.initial_fuel(), p.wind()));
        }
        // All at once: each source draws what it draws alone.
        assert!((0..=PAPER_STEPS).all(|k| ta.wind_at(k) == tw.wind_at(k)));
        assert_eq!(ta.initial_blocks(), ti.initial_blocks());
        assert_eq!(ta.kappa_field(), tk.kappa_field());
        let (ma, mb) = (ta.breaks().unwrap(), tb.breaks().unwrap());
        let s = all.initial_fire_size;
        let in_block = |c: usize| {
            ti.initial_blocks().iter().any(|&(i, j)| (i..i + s).contains(&(c / 100)) && (j..j + s).contains(&(c % 100)))
        };
        // The same lines; only the extra blocks are spared.
        assert!((0..ma.len()).all(|c| ma[c] == (mb[c] && !in_block(c))));
        assert!((0..ma.len()).all(|c| ma[c] || ta.initial_fuel()[c] == p.initial_fuel()[c]));
    }
}

#[test]
fn bad_shift_keys_are_errors_naming_the_key() {
    let bad: Vec<(FireConfig, &str)> = vec![
        (FireConfig { wind_change: 1.5, ..Default::default() }, "fire.wind_change"),
        (FireConfig { wind_change: -0.1, ..Default::default() }, "fire.wind_change"),
        (FireConfig { wind_change: f64::NAN, ..Default::default() }, "fire.wind_change"),
        (FireConfig { ignitions: 0, ..Default::default() }, "fire.ignitions"),
        (FireConfig { ignitions: 17, ..Default::default() }, "fire.ignitions"),
        (FireConfig { ignitions: 4, height: 20, width: 20, ..Default::default() }, "fire.ignitions"),
        (FireConfig { breaks: 33, ..Default::default() }, "fire.breaks"),
        (FireConfig { break_width: 0, ..Default::default() }, "fire.break_width"),
        (FireConfig { break_width: 101, ..Default::default() }, "fire.break_width"),
        (FireConfig { kappa_variation: -0.5, ..Default::default() }, "fire.kappa_variation"),
        (FireConfig { kappa_variation: 3.5, ..Default::default() }, "fire.kappa_variation"),
        (FireConfig { kappa_variation: f64::INFINITY, ..Default::default() }, "fire.kappa_variation"),
        (FireConfig { kappa_variation: f64::NAN, ..Default::default() }, "fire.kappa_variation"),
    ];
    for (fire, key) in bad {
        match (EnvConfig { fire: fire.clone(), ..Default::default() }).validate() {
            Err(ConfigError::Invalid { key: k, .. }) => assert_eq!(k, key, "{fire:?}"),
            other => panic!("{key}: expected an error, got {other:?}"),
        }
    }
    let edge = FireConfig {
        wind_change: 1.0,
        ignitions: 16,
        breaks: 32,
        break_width: 100,
        kappa_variation: 3.0,
        ..Default::default()
    };
    EnvConfig { fire: edge.clone(), ..Default::default() }.validate().unwrap();
    // The extremes simulate without trouble.
    let tl = FireTimeline::simulate(&edge, 9, 3);
    assert_eq!(tl.initial_blocks().len(), 16);
}

#[test]
fn shift_keys_are_written_only_when_set() {
    let text = toml::to_string(&EnvConfig::default()).unwrap();
    for key in ["wind_change", "ignitions", "breaks", "break_width", "kappa_variation"] {
        assert!(!text.contains(key), "{key} in\n{text}");
    }
    let cfg = EnvConfig {
        fire: FireConfig {
            wind_change: 0.05,
            ignitions: 2,
            breaks: 3,
            break_width: 2,
            kappa_variation: 0.5,
            ..Default::default()
        },
        ..Default::default()
    };
    let text = toml::to_string(&cfg).unwrap();
    assert!(text.contains("kappa_variation = 0.5"), "{text}");
    assert_eq!(toml::from_str::<EnvConfig>(&text).unwrap(), cfg);
    let parsed: EnvConfig = toml::from_str("[fire]\nbreaks = 2\n").unwrap();
    assert_eq!((parsed.fire.breaks, parsed.fire.break_width, parsed.fire.ignitions), (2, 1, 1));
}

#[test]
fn the_picture_shows_breaks_and_kappa() {
    let count = |px: &[u8], colour: u8| px.iter().filter(|&&p| p == colour).count();
    let mut cfg = EnvConfig::paper(UavKind::MultiCopter, 2);
    let draw = |cfg: &EnvConfig| {
        let mut env = Env::new(cfg.clone()).unwrap();
        env.reset(4);
        let mut c = Canvas::for_episode(cfg, 4, None, 1);
        c.draw_episode(&env, &picture::Trails::new(env.poses()), &["a".into(), "b".into()], picture::MapView::Team);
        (count(&c.px, picture::BREAK), env.timeline().breaks().map(|m| m.iter().filter(|&&b| b).count()))
    };
    assert_eq!(draw(&cfg), (0, None));
    cfg.fire.breaks = 2;
    let (pixels, cells) = draw(&cfg);
    // One pixel a cell, less the few under the UAVs' drawings, plus the legend's swatch.
    assert!(cells.is_some_and(|n| pixels <= n + 64 && pixels + 200 >= n), "{pixels} pixels, {cells:?} cells");
    // The fire-only picture: the truth with the breaks, and the κ field on a second panel in
    // greys, black to white.
    cfg.fire.kappa_variation = 1.0;
    assert_eq!((picture::fire_panels(&cfg), picture::fire_captions(&cfg).len()), (2, 2));
    let tl = FireTimeline::simulate(&cfg.fire, 4, 0);
    let mut c = Canvas::new(100, 100, picture::fire_panels(&cfg), 1, &["t".into()], &picture::fire_legend(&cfg));
    c.decorate(&["t".into()], &picture::fire_captions(&cfg));
    picture::draw_fire(&mut c, &cfg, &tl, &initial_state(&tl));
    let greys: usize = (0..16).map(|g| count(&c.px, picture::GREYS + g)).sum();
    assert!(greys >= 100 * 100);
    assert!(count(&c.px, picture::GREYS) > 0 && count(&c.px, picture::GREYS + 15) < 100 * 100);
    let swatch = firefront_sim::font::HEIGHT.pow(2);
    assert_eq!(count(&c.px, picture::BREAK), cells.unwrap() + swatch, "the breaks and the legend's swatch");
}

//! Property tests of the simulator's invariants (SPEC §1–4): fuel, burnt-out cells, the score's
//! range, the reward's definition, the wind's upwind rule, the grid bounds of the multi-copter
//! and the fixed-wing turn radius.

use firefront_sim::fire::{Cardinal, Fire, kernel};
use firefront_sim::sensing::{for_each_span, sees};
use firefront_sim::timeline::CellState;
use firefront_sim::{Env, EnvConfig, FireConfig, Pose, UavKind, seeds};
use proptest::prelude::*;
use rand::RngExt;

fn small_fire(size: usize) -> FireConfig {
    FireConfig { height: size, width: size, ..FireConfig::default() }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Fuel only ever drops by one per step while burning, never wraps below zero, and a cell
    /// that went out never burns again.
    #[test]
    fn fuel_and_burnt_out_cells(seed in any::<u64>(), size in 8usize..40, kappa in 0.0f64..0.6) {
        let cfg = FireConfig { kappa, fuel_min: 0, fuel_max: 6, ..small_fire(size) };
        let mut rng = seeds::stream(seed, seeds::FIRE_STREAM);
        let mut fire = Fire::new(&cfg, &mut rng);
        let mut went_out = vec![false; size * size];
        for _ in 0..30 {
            let (fuel0, burning0) = (fire.fuel().to_vec(), fire.burning().to_vec());
            fire.step(&mut rng);
            for c in 0..size * size {
                let (f0, f1, b0, b1) = (fuel0[c], fire.fuel()[c], burning0[c], fire.burning()[c]);
                if b0 == 1 && f0 > 0 {
                    prop_assert_eq!(f1, f0 - 1);
                    prop_assert_eq!(b1, 1);
                } else {
                    prop_assert_eq!(f1, f0);
                }
                if b0 == 1 && b1 == 0 {
                    prop_assert_eq!(f0, 0);
                    went_out[c] = true;
                }
                if went_out[c] {
                    prop_assert_eq!(b1, 0, "cell {} burns again after going out", c);
                }
            }
        }
    }

    /// 0 ≤ score ≤ 1, and the fire-miss terms add up to the score.
    #[test]
    fn score_in_unit_interval(seed in any::<u64>(), agents in 1usize..5, copter in any::<bool>(), d_sight in 0.0f64..30.0) {
        let kind = if copter { UavKind::MultiCopter } else { UavKind::FixedWing };
        let mut cfg = EnvConfig::paper(kind, agents);
        cfg.sensor.d_sight = d_sight;
        cfg.episode.length = 60;
        let mut env = Env::new(cfg).unwrap();
        env.reset(seed);
        let mut rng = seeds::stream(seed, 99);
        let mut sum = 0.0;
        loop {
            let actions: Vec<usize> = (0..agents).map(|_| rng.random_range(0..kind.n_actions())).collect();
            let info = env.step(&actions).unwrap();
            prop_assert!(info.missed <= info.burning);
            sum += info.fire_miss;
            if info.truncated { break; }
        }
        let s = env.score();
        prop_assert!((0.0..=1.0).contains(&s), "score {}", s);
        prop_assert!((s - sum).abs() < 1e-9);
    }

    /// The reward is the number of distinct cells measured burning at this step whose belief was
    /// 0 before it, computed here by brute force over the whole grid.
    #[test]
    fn reward_counts_each_new_burning_cell_once(seed in any::<u64>(), agents in 1usize..5, copter in any::<bool>()) {
        let kind = if copter { UavKind::MultiCopter } else { UavKind::FixedWing };
        let mut cfg = EnvConfig::paper(kind, agents);
        cfg.fire.height = 40;
        cfg.fire.width = 40;
        cfg.sensor.d_sight = 12.0;
        cfg.episode.length = 80;
        let mut env = Env::new(cfg).unwrap();
        env.reset(seed);
        let mut rng = seeds::stream(seed, 99);
        // Start every UAV near the fire so that rewards happen.
        let poses: Vec<Pose> = (0..agents).map(|a| Pose { x: 14.5 + 4.0 * a as f64, y: 20.5, psi: 0.3 * a as f64, phi: 0.0 }).collect();
        env.set_poses(&poses).unwrap();
        let mut total = 0u32;
        for _ in 0..80 {
            let before = env.belief_map().belief().to_vec();
            let states = env.cell_states().to_vec();
            let actions: Vec<usize> = (0..agents).map(|_| rng.random_range(0..kind.n_actions())).collect();
            let info = env.step(&actions).unwrap();
            let mut expected = 0;
            for i in 0..40 {
                for j in 0..40 {
                    let c = i * 40 + j;
                    let seen = env.poses().iter().any(|p| sees(p.x, p.y, 12.0, i, j));
                    if seen && states[c] == CellState::Burning as u8 && before[c] == 0 {
                        expected += 1;
                    }
                }
            }
            prop_assert_eq!(info.reward, expected);
            total += info.reward;
        }
        prop_assert!(total > 0, "the test should exercise rewards");
    }

    /// The row-span walk of the sensor visits exactly the cells of the disk.
    #[test]
    fn footprint_is_the_disk(x in -15.0f64..45.0, y in -15.0f64..45.0, r in 0.0f64..14.0) {
        let (h, w) = (30usize, 25usize);
        let mut hit = vec![false; h * w];
        for_each_span(x, y, r, h, w, |i, j0, j1| for j in j0..=j1 { hit[i * w + j] = true; });
        for i in 0..h {
            for j in 0..w {
                prop_assert_eq!(hit[i * w + j], sees(x, y, r, i, j), "cell ({}, {})", i, j);
            }
        }
    }

    /// A multi-copter never leaves the grid, whatever it does.
    #[test]
    fn multicopter_stays_on_grid(seed in any::<u64>(), size in 1usize..12) {
        let mut cfg = EnvConfig::paper(UavKind::MultiCopter, 2);
        cfg.fire.height = size;
        cfg.fire.width = size + 3;
        cfg.fire.initial_fire_size = 1;
        cfg.episode.length = 200;
        let mut env = Env::new(cfg).unwrap();
        env.reset(seed);
        let mut rng = seeds::stream(seed, 5);
        while !env.is_over() {
            env.step(&[rng.random_range(0..4), rng.random_range(0..4)]).unwrap();
            for p in env.poses() {
                prop_assert!(p.x >= 0.0 && p.x < size as f64 && p.y >= 0.0 && p.y < (size + 3) as f64, "{:?}", p);
            }
        }
    }
}

/// With wind speed 1, the neighbour at distance 1 directly upwind of a burning cell has ignition
/// probability 0, for every direction; downwind it is 2κ.
#[test]
fn upwind_neighbour_never_ignites_directly() {
    for dir in Cardinal::ALL {
        let (wi, wj) = dir.unit();
        let k = kernel(0.05, 2.5, (wi, wj));
        assert_eq!(k.len(), 20);
        let up = k.iter().find(|e| e.di as f64 == -wi && e.dj as f64 == -wj).unwrap();
        assert_eq!(up.survive, 1.0, "{dir:?}");
        let down = k.iter().find(|e| e.di as f64 == wi && e.dj as f64 == wj).unwrap();
        assert!((1.0 - down.survive - 0.1).abs() < 1e-12);

        // And in the simulation: a lone burning cell, 2000 seeds, never ignites that neighbour.
        let cfg = FireConfig {
            initial_fire_size: 1,
            height: 9,
            width: 9,
            wind_speed: Some(1.0),
            wind_direction: Some(dir),
            ..FireConfig::default()
        };
        let (ci, cj) = (4i32, 4i32);
        let up_cell = ((ci - wi as i32) * 9 + (cj - wj as i32)) as usize;
        let down_cell = ((ci + wi as i32) * 9 + (cj + wj as i32)) as usize;
        let mut downwind_ignitions = 0;
        for seed in 0..2000 {
            let mut rng = seeds::stream(seed, seeds::FIRE_STREAM);
            let mut fire = Fire::new(&cfg, &mut rng);
            fire.step(&mut rng);
            assert_eq!(fire.burning()[up_cell], 0);
            downwind_ignitions += fire.burning()[down_cell] as usize;
        }
        // P = 0.1 downwind: 200 expected, σ ≈ 13.4.
        assert!((140..=260).contains(&downwind_ignitions), "{downwind_ignitions}");
    }
}

/// In a steady 50° turn the fixed-wing flies a circle of radius v² / (g tan 50°), within 1 %.
#[test]
fn fixed_wing_turn_radius() {
    let mut cfg = EnvConfig::paper(UavKind::FixedWing, 1);
    cfg.episode.length = 400;
    cfg.fire.height = 400;
    cfg.fire.width = 400;
    let mut env = Env::new(cfg.clone()).unwrap();
    env.set_poses(&[Pose { x: 200.0, y: 200.0, psi: 0.0, phi: 0.0 }]).unwrap();
    for _ in 0..12 {
        env.step(&[1]).unwrap();
    }
    assert!((env.poses()[0].phi - 50f64.to_radians()).abs() < 1e-12);
    // Least-squares circle fit (Kåsa) through 200 positions of the steady turn.
    let mut pts = Vec::new();
    for _ in 0..200 {
        env.step(&[1]).unwrap();
        pts.push((env.poses()[0].x, env.poses()[0].y));
    }
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let (mut suu, mut svv, mut suv, mut suuu, mut svvv, mut suvv, mut svuu) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for &(x, y) in &pts {
        let (u, v) = (x - mx, y - my);
        suu += u * u;
        svv += v * v;
        suv += u * v;
        suuu += u * u * u;
        svvv += v * v * v;
        suvv += u * v * v;
        svuu += v * u * u;
    }
    let (b1, b2) = (0.5 * (suuu + suvv), 0.5 * (svvv + svuu));
    let det = suu * svv - suv * suv;
    let (uc, vc) = ((b1 * svv - b2 * suv) / det, (suu * b2 - suv * b1) / det);
    let radius = (uc * uc + vc * vc + (suu + svv) / n).sqrt();
    let (v, g) = (cfg.uav.speed, cfg.uav.gravity);
    let expected = v * v / (g * 50f64.to_radians().tan()) / cfg.uav.cell_size;
    assert!((radius - expected).abs() / expected < 0.01, "radius {radius} cells, expected {expected}");
}

/// Invalid input is an error, never a panic.
#[test]
fn bad_input_is_an_error() {
    let mut cfg = EnvConfig::paper(UavKind::FixedWing, 0);
    assert!(Env::new(cfg.clone()).unwrap_err().to_string().contains("uav.agents"));
    cfg.uav.agents = 2;
    cfg.fire.kappa = -0.1;
    assert!(Env::new(cfg.clone()).unwrap_err().to_string().contains("fire.kappa"));
    cfg.fire.kappa = 0.05;
    cfg.fire.height = 4;
    assert!(Env::new(cfg.clone()).unwrap_err().to_string().contains("fire.initial_fire_size"));
    cfg.fire.height = 100;
    cfg.observation.scales = vec![0];
    assert!(Env::new(cfg.clone()).unwrap_err().to_string().contains("observation.scales"));
    cfg.observation.scales = vec![1];
    let mut env = Env::new(cfg).unwrap();
    assert!(env.step(&[0]).unwrap_err().to_string().contains("expected 2 actions"));
    assert!(env.step(&[0, 2]).unwrap_err().to_string().contains("out of range"));
    let mut bad = firefront_sim::Observations::default();
    bad.images = vec![0.0; 3];
    assert!(env.observe(&mut bad).is_err());
    for _ in 0..320 {
        env.step(&[0, 1]).unwrap();
    }
    assert!(env.step(&[0, 1]).unwrap_err().to_string().contains("episode is over"));
    let unknown = toml::from_str::<EnvConfig>("[fire]\nkapa = 0.1\n").unwrap_err().to_string();
    assert!(unknown.contains("kapa"), "{unknown}");
}

//! Golden tests of the observation (SPEC §5): hand-built belief and coverage maps and poses give
//! the image pixels worked out by hand, for both UAV types and for off-map pixels; the vector
//! observation; and the agreement of the renderer's fast and general paths.

use firefront_sim::{Env, EnvConfig, Observations, Pose, UavKind};
use std::f64::consts::{FRAC_PI_2, PI};

/// A 4 × 4 grid seen through a 4 × 4 image (h = 2). Belief 1 at (0,0) (age 0) and (3,1)
/// (age 51 → 0.2); cell (2,2) not burning, age 102 (→ 0.4); all else never measured.
fn env(kind: UavKind) -> Env {
    let mut cfg = EnvConfig::paper(kind, 1);
    cfg.fire.height = 4;
    cfg.fire.width = 4;
    cfg.fire.initial_fire_size = 1;
    cfg.observation.size = 4;
    let mut env = Env::new(cfg).unwrap();
    let map = env.belief_map_mut();
    map.set(0, 1, 0);
    map.set(3 * 4 + 1, 1, 51);
    map.set(2 * 4 + 2, 0, 102);
    env
}

fn image(env: &mut Env, pose: Pose) -> (Vec<f32>, Vec<f32>) {
    env.set_poses(&[pose]).unwrap();
    let mut obs = Observations::new(env.observation_shape(), 1);
    env.observe(&mut obs).unwrap();
    (obs.images[..16].to_vec(), obs.images[16..].to_vec())
}

#[test]
fn multicopter_is_north_up_and_centred() {
    // UAV on cell (1, 1): pixel (r, c) shows cell (3 − r, c − 1); column 0 is off the map.
    let mut e = env(UavKind::MultiCopter);
    let (b, c) = image(&mut e, Pose { x: 1.5, y: 1.5, psi: 0.7, phi: 0.0 });
    #[rustfmt::skip]
    let belief = [
        0., 0., 1., 0.,
        0., 0., 0., 0.,
        0., 0., 0., 0.,
        0., 1., 0., 0.,
    ];
    #[rustfmt::skip]
    let cover = [
        1., 1., 0.2, 1.,
        1., 1., 1., 0.4,
        1., 1., 1., 1.,
        1., 0., 1., 1.,
    ];
    assert_eq!(b, belief);
    assert_eq!(c, cover);
}

#[test]
fn fixed_wing_heading_east_points_up() {
    // ψ = 90°: forward is east, right is south; pixel (r, c) shows cell (3 − c, 3 − r).
    let mut e = env(UavKind::FixedWing);
    let (b, c) = image(&mut e, Pose { x: 1.5, y: 1.5, psi: FRAC_PI_2, phi: 0.0 });
    #[rustfmt::skip]
    let belief = [
        0., 0., 0., 0.,
        0., 0., 0., 0.,
        1., 0., 0., 0.,
        0., 0., 0., 1.,
    ];
    #[rustfmt::skip]
    let cover = [
        1., 1., 1., 1.,
        1., 0.4, 1., 1.,
        0.2, 1., 1., 1.,
        1., 1., 1., 0.,
    ];
    assert_eq!(b, belief);
    assert_eq!(c, cover);
}

#[test]
fn fixed_wing_heading_south_with_off_map_pixels() {
    // ψ = −π (south) from cell (0, 0): pixel (r, c) shows cell (r − 2, 2 − c); rows 0–1 and
    // column 3 lie off the map (belief 0, coverage 1).
    let mut e = env(UavKind::FixedWing);
    let (b, c) = image(&mut e, Pose { x: 0.5, y: 0.5, psi: -PI, phi: 0.0 });
    #[rustfmt::skip]
    let belief = [
        0., 0., 0., 0.,
        0., 0., 0., 0.,
        0., 0., 1., 0.,
        0., 0., 0., 0.,
    ];
    #[rustfmt::skip]
    let cover = [
        1., 1., 1., 1.,
        1., 1., 1., 1.,
        1., 1., 0., 1.,
        1., 1., 1., 1.,
    ];
    assert_eq!(b, belief);
    assert_eq!(c, cover);
}

#[test]
fn a_uav_far_off_the_map_sees_only_off_map_pixels() {
    let mut e = env(UavKind::FixedWing);
    let (b, c) = image(&mut e, Pose { x: -40.0, y: 300.0, psi: 1.0, phi: 0.0 });
    assert!(b.iter().all(|&v| v == 0.0));
    assert!(c.iter().all(|&v| v == 1.0));
}

#[test]
fn vector_observations() {
    let mut cfg = EnvConfig::paper(UavKind::FixedWing, 2);
    cfg.observation.size = 4;
    let mut e = Env::new(cfg).unwrap();
    e.set_poses(&[Pose { x: 10.0, y: 10.0, psi: 0.0, phi: 0.1 }, Pose { x: 10.0, y: 11.0, psi: FRAC_PI_2, phi: -0.2 }])
        .unwrap();
    let mut obs = Observations::new(e.observation_shape(), 2);
    e.observe(&mut obs).unwrap();
    let f = |v: f64| v as f32;
    // UAV 0: own bank, then [d, Δβ, Δψ, φ_1]: UAV 1 is 1 cell to the right, heading east.
    assert_eq!(&obs.vectors[..5], &[f(0.1), 1.0, f(FRAC_PI_2), f(FRAC_PI_2), f(-0.2)]);
    // UAV 1 sees UAV 0 behind-left... bearing west (−90°) minus own heading east (+90°) = −180°.
    assert_eq!(&obs.vectors[5..], &[f(-0.2), 1.0, f(-PI), f(-FRAC_PI_2), f(0.1)]);

    let mut cfg = EnvConfig::paper(UavKind::MultiCopter, 2);
    cfg.observation.size = 4;
    let mut e = Env::new(cfg).unwrap();
    e.set_poses(&[Pose { x: 1.5, y: 1.5, psi: 0.0, phi: 0.0 }, Pose { x: 3.5, y: 0.5, psi: 0.0, phi: 0.0 }]).unwrap();
    let mut obs = Observations::new(e.observation_shape(), 2);
    e.observe(&mut obs).unwrap();
    // Before the first step the last action is −1.
    assert_eq!(&obs.vectors[..6], &[1.5, 1.5, 2.0, -1.0, f(5f64.sqrt()), -1.0]);
    e.step(&[1, 2]).unwrap();
    e.observe(&mut obs).unwrap();
    // UAV 0 moved east to (1.5, 2.5), UAV 1 south to (2.5, 0.5) and its last action was 2.
    assert_eq!(&obs.vectors[..6], &[1.5, 2.5, 1.0, -2.0, f(5f64.sqrt()), 2.0]);
}

/// A fixed-wing heading north renders exactly like a multi-copter (general vs fast path), at
/// full resolution and pooled, anywhere on or off the map.
#[test]
fn rotated_path_agrees_with_axis_aligned_path() {
    for (scales, size) in [(vec![1], 100), (vec![1, 4], 32), (vec![3], 20)] {
        let mk = |kind| {
            let mut cfg = EnvConfig::paper(kind, 1);
            cfg.observation.scales = scales.clone();
            cfg.observation.size = size;
            let mut e = Env::new(cfg).unwrap();
            e.reset(3);
            // A belief with structure: measure along a walk.
            e.set_poses(&[Pose { x: 45.5, y: 40.5, psi: 0.0, phi: 0.0 }]).unwrap();
            e
        };
        let (mut mc, mut fw) = (mk(UavKind::MultiCopter), mk(UavKind::FixedWing));
        for t in 0..30 {
            mc.step(&[t % 4]).unwrap();
        }
        // The copter's map, cell by cell, into the fixed-wing env: both render the same map.
        for (k, &c) in mc.belief_map().belief().iter().enumerate() {
            let age = mc.belief_map().age(k);
            fw.belief_map_mut().set(k, c, age);
        }
        let mut a = Observations::new(mc.observation_shape(), 1);
        let mut b = Observations::new(fw.observation_shape(), 1);
        for pose in [
            Pose { x: 47.5, y: 41.5, psi: 0.0, phi: 0.0 },
            Pose { x: 3.5, y: 97.5, psi: 0.0, phi: 0.0 },
            Pose { x: -20.5, y: 120.5, psi: 0.0, phi: 0.0 },
        ] {
            mc.set_poses(&[pose]).unwrap();
            fw.set_poses(&[pose]).unwrap();
            mc.observe(&mut a).unwrap();
            fw.observe(&mut b).unwrap();
            assert!(a.images == b.images, "scales {scales:?} pose {pose:?}");
        }
    }
}

/// A pooled view (scale k) is the k × k pooling of the k-times-larger full-resolution view:
/// max for the belief, mean for the coverage.
#[test]
fn pooled_view_is_pooling_of_full_resolution() {
    let (k, n) = (4usize, 8usize);
    let mk = |size, scales: Vec<usize>| {
        let mut cfg = EnvConfig::paper(UavKind::FixedWing, 1);
        cfg.observation.size = size;
        cfg.observation.scales = scales;
        let mut e = Env::new(cfg).unwrap();
        e.reset(8);
        e.set_poses(&[Pose { x: 50.3, y: 49.1, psi: 0.4, phi: 0.0 }]).unwrap();
        for t in 0..40 {
            e.step(&[(t / 7) % 2]).unwrap();
        }
        e.set_poses(&[Pose { x: 52.0, y: 47.7, psi: 2.2, phi: 0.0 }]).unwrap();
        e
    };
    let (mut coarse, mut fine) = (mk(n, vec![k]), mk(n * k, vec![1]));
    let mut a = Observations::new(coarse.observation_shape(), 1);
    let mut b = Observations::new(fine.observation_shape(), 1);
    coarse.observe(&mut a).unwrap();
    fine.observe(&mut b).unwrap();
    let big = n * k;
    for r in 0..n {
        for c in 0..n {
            let (mut bmax, mut csum) = (0.0f32, 0.0f32);
            for dr in 0..k {
                for dc in 0..k {
                    let p = (r * k + dr) * big + c * k + dc;
                    bmax = bmax.max(b.images[p]);
                    csum += b.images[big * big + p];
                }
            }
            assert_eq!(a.images[r * n + c], bmax);
            assert!((a.images[n * n + r * n + c] - csum / (k * k) as f32).abs() < 1e-6);
        }
    }
    assert!(b.images[..big * big].contains(&1.0), "the test should see some fire");
}

/// Each observation reflects the latest step: the UAV's own cell reads "never measured" before
/// the first step and "measured last step" after it, also when observing twice per step.
#[test]
fn observations_follow_the_steps() {
    let mut e = Env::new(EnvConfig::paper(UavKind::MultiCopter, 1)).unwrap();
    e.reset(4);
    let mut obs = Observations::new(e.observation_shape(), 1);
    let centre = 100 * 100 + 50 * 100 + 50; // coverage layer, pixel (50, 50)
    e.observe(&mut obs).unwrap();
    assert_eq!(obs.images[centre], 1.0);
    e.step(&[0]).unwrap();
    e.observe(&mut obs).unwrap();
    assert_eq!(obs.images[centre], 0.0);
    let before = obs.images.clone();
    e.observe(&mut obs).unwrap();
    assert!(before == obs.images);
    e.step(&[0]).unwrap();
    e.observe(&mut obs).unwrap();
    assert_eq!(obs.images[centre], 0.0);
    // Both steps moved north (seed 4 starts far from the edges). Pixel (61, 50) shows the cell
    // 11 rows south of the UAV: 10 rows from where it was after step 0, so measured then, and out
    // of sight now: age 1.
    let far = 100 * 100 + (50 + 11) * 100 + 50;
    assert_eq!(obs.images[far], 1.0 / 255.0);
}

/// The AVX2 sampling of the pooled views reads the same cells in the same order as the scalar
/// loop, so the images are equal bit for bit (on a CPU without AVX2 both are the scalar loop).
#[test]
fn avx2_and_scalar_sampling_agree_bit_for_bit() {
    use firefront_sim::ObservationConfig;
    use firefront_sim::belief::BeliefMap;
    use firefront_sim::observation::Renderer;
    use rand::{RngExt, SeedableRng};
    let (h, w) = (37, 53); // not a multiple of anything the kernel steps by
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut map = BeliefMap::new(h * w);
    map.begin_step(300);
    for c in 0..h * w {
        map.set(c, rng.random_range(0..2), rng.random_range(0..300));
    }
    for (size, scales) in [(16, vec![2, 8]), (15, vec![3, 7]), (25, vec![1, 4]), (9, vec![4]), (17, vec![5, 6])] {
        let cfg = ObservationConfig { size, scales };
        let mut fast = Renderer::new(&cfg, h, w).with_simd(true);
        let mut slow = Renderer::new(&cfg, h, w).with_simd(false);
        fast.prepare(&map);
        slow.prepare(&map);
        let (mut a, mut b) = (vec![0.0f32; cfg.image_len()], vec![0.0f32; cfg.image_len()]);
        for kind in [UavKind::FixedWing, UavKind::MultiCopter] {
            for _ in 0..200 {
                // Inside, on the edge of and far off the map, any heading.
                let pose = Pose {
                    x: rng.random_range(-40.0..80.0),
                    y: rng.random_range(-40.0..90.0),
                    psi: rng.random_range(-PI..PI),
                    phi: 0.0,
                };
                fast.render(kind, &pose, &mut a);
                slow.render(kind, &pose, &mut b);
                let (a_bits, b_bits): (Vec<u32>, Vec<u32>) =
                    (a.iter().map(|v| v.to_bits()).collect(), b.iter().map(|v| v.to_bits()).collect());
                assert_eq!(a_bits, b_bits, "{kind} size {size} scales {:?} at {pose:?}", cfg.scales);
            }
        }
    }
}

//! Tests of the replay memory ([`super`]): every stored frame and sampled transition renders,
//! bit for bit, as the environment rendered it, with views, global states, n-step spans, the
//! render cache and the file round trip; a batch sampled in tasks on 1, 2 or 3 threads is the
//! serial one, bit for bit; and the paper's memory fits its budget.

use firefront_sim::{Env, EnvConfig, ObservationConfig, Observations, UavKind};
use rand::{RngExt, SeedableRng};

use super::{Batch, ReplayMemory};
use crate::method::state::StateShape;

fn cfg(kind: UavKind, agents: usize, obs: ObservationConfig) -> EnvConfig {
    let mut c = EnvConfig::paper(kind, agents);
    c.observation = obs;
    c
}

/// A frame as the environment rendered it: frame, images, vectors, teammate flags (empty with
/// perfect communication).
type Rendered = (u64, Vec<f32>, Vec<f32>, Vec<bool>);

/// Checks that `a` and `b` are the same batch, bit for bit.
fn assert_same_batch(a: &Batch, b: &Batch, what: &str) {
    let bits = |x: &[f32]| x.iter().map(|v| v.to_bits()).collect::<Vec<u32>>();
    assert_eq!((a.size, a.agents), (b.size, b.agents), "{what}: shape");
    for (name, x, y) in [
        ("images", &a.images, &b.images),
        ("next images", &a.next_images, &b.next_images),
        ("vectors", &a.vectors, &b.vectors),
        ("next vectors", &a.next_vectors, &b.next_vectors),
        ("states", &a.states, &b.states),
        ("next states", &a.next_states, &b.next_states),
        ("present", &a.present, &b.present),
        ("next present", &a.next_present, &b.next_present),
        ("rewards", &a.rewards, &b.rewards),
        ("discounts", &a.discounts, &b.discounts),
        ("terminal", &a.terminal, &b.terminal),
        ("demo", &a.demo, &b.demo),
    ] {
        assert!(bits(x) == bits(y), "{what}: {name}");
    }
    assert_eq!((&a.reach, &a.next_reach), (&b.reach, &b.next_reach), "{what}: teammate flags");
    assert_eq!((&a.poses, &a.next_poses), (&b.poses, &b.next_poses), "{what}: poses");
    assert_eq!(a.actions, b.actions, "{what}: actions");
}

/// Samples copies of `mem`, from generators of `seed`, three batches each of 64, 37 and 5
/// transitions of up to `n_step` steps: on the calling thread, and in tasks on pools of 1, 2
/// and 3 threads; every batch is the serial one, bit for bit (through the render cache too,
/// where `mem` has one, and the tasks' scratch reused from batch to batch).
fn tasks_sample_the_same_bits(mem: &ReplayMemory, n_step: usize, seed: u64) {
    let sample = |pool: Option<&rayon::ThreadPool>| {
        let (mut m, mut rng) = (mem.clone(), rand_chacha::ChaCha8Rng::seed_from_u64(seed));
        let mut batches = Vec::new();
        for size in [64, 37, 5, 64, 37, 5, 64, 37, 5] {
            let mut b = Batch::default();
            assert!(m.sample_on(pool, size, n_step, 0.9, &mut rng, &mut b));
            batches.push(b);
        }
        batches
    };
    let serial = sample(None);
    for threads in 1..=3 {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        for (k, (a, b)) in serial.iter().zip(sample(Some(&pool))).enumerate() {
            assert_same_batch(a, &b, &format!("batch {k} on {threads} thread(s)"));
        }
    }
}

/// Plays `episodes` random episodes, storing frames, and checks that every stored frame
/// renders exactly like the environment did.
fn round_trip(env_cfg: EnvConfig, cap: usize, key_every: usize, episodes: usize) {
    round_trip_worlds(&[env_cfg], cap, key_every, episodes);
}

/// [`round_trip`] with episode `e` in world `e mod worlds.len()` (a run over several worlds,
/// `train.scenarios`): one memory, per-UAV maps kept where any world restricts communication.
fn round_trip_worlds(worlds: &[EnvConfig], cap: usize, key_every: usize, episodes: usize) {
    let mut envs: Vec<Env> = worlds.iter().map(|w| Env::new(w.clone()).unwrap()).collect();
    let memory = || {
        let mut mem = ReplayMemory::new(&worlds[0], cap, key_every);
        if worlds.iter().any(|w| !w.comm.is_full()) {
            mem.keep_own_maps();
        }
        if worlds.iter().any(|w| !w.localisation.is_exact()) {
            mem.keep_believed_poses();
        }
        if worlds.iter().any(|w| firefront_sim::roster::Roster::changes(&w.start, w.uav.loss_rate, w.uav.agents)) {
            mem.keep_presence();
        }
        mem
    };
    let mut mem = memory();
    let shape = envs[0].observation_shape();
    let n = envs[0].agents();
    let mut obs = Observations::new(shape, n);
    let mut rendered: Vec<Rendered> = Vec::new();
    // The poses the network's pose input takes at each rendered frame (the believed ones).
    let mut believed: Vec<Vec<firefront_sim::Pose>> = Vec::new();
    // Who was present at each rendered frame.
    let mut presence: Vec<Vec<bool>> = Vec::new();
    let flags = |obs: &Observations| obs.reachable().map(<[bool]>::to_vec).unwrap_or_default();
    // Reward of the transition leaving each frame; None for an episode's last frame.
    let mut rewards: Vec<(u64, Option<f32>)> = Vec::new();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut actions = vec![0usize; n];
    for ep in 0..episodes {
        let env = &mut envs[ep % worlds.len()];
        env.reset(100 + ep as u64);
        mem.push_reset(env);
        env.observe(&mut obs).unwrap();
        rendered.push((mem.total_frames() - 1, obs.images.clone(), obs.vectors.clone(), flags(&obs)));
        believed.push(env.believed_poses().to_vec());
        presence.push((0..n).map(|a| env.present(a)).collect());
        while !env.is_over() {
            for a in actions.iter_mut() {
                *a = rng.random_range(0..env.n_actions());
            }
            let info = env.step(&actions).unwrap();
            rewards.push((mem.total_frames() - 1, Some(info.reward as f32)));
            mem.push_step(env, &actions, info.reward as f32, false);
            env.observe(&mut obs).unwrap();
            rendered.push((mem.total_frames() - 1, obs.images.clone(), obs.vectors.clone(), flags(&obs)));
            believed.push(env.believed_poses().to_vec());
            presence.push((0..n).map(|a| env.present(a)).collect());
        }
        rewards.push((mem.total_frames() - 1, None));
    }
    let mut img = vec![0.0; n * shape.image_len()];
    let mut vec = vec![0.0; n * shape.vector_len];
    let mut checked = 0;
    for (l, want_img, want_vec, _) in &rendered {
        if mem.observation(*l, &mut img, &mut vec) {
            assert_eq!(&img, want_img, "image of frame {l}");
            assert_eq!(&vec, want_vec, "vector of frame {l}");
            checked += 1;
        }
    }
    assert!(checked >= cap.min(rendered.len()) / 2, "checked only {checked}");
    // Sampled transitions: state and next state are the environment's renders, rewards
    // and discounts the n-step sums over the recorded rewards, cut at the episode's end.
    let (il, vl) = (shape.image_len(), shape.vector_len);
    let gamma = 0.9f64;
    for n_step in [1usize, 5, 400] {
        let (mut batch, mut spans) = (Batch::default(), Vec::new());
        assert!(mem.sample_spans(64, n_step, gamma, &mut rng, &mut batch, |l, k| spans.push((l, k))));
        assert_eq!(spans.len(), batch.size);
        for (b, &(l, steps)) in spans.iter().enumerate() {
            let (mut k, mut ret, mut disc) = (0u64, 0.0f64, 1.0f64);
            while k < n_step as u64 {
                match rewards.iter().find(|r| r.0 == l + k).unwrap().1 {
                    Some(r) => ret += disc * r as f64,
                    None => break,
                }
                disc *= gamma;
                k += 1;
            }
            assert!(k >= 1);
            assert_eq!(steps, k, "frame {l}, n_step {n_step}");
            assert!((batch.rewards[b] as f64 - ret).abs() < 1e-4 * (1.0 + ret), "frame {l}");
            assert!((batch.discounts[b] as f64 - disc).abs() < 1e-6, "frame {l}");
            let at = |f: u64| rendered.iter().position(|r| r.0 == f).unwrap();
            let (s, s2) = (&rendered[at(l)], &rendered[at(l + k)]);
            assert_eq!(&batch.poses[b * n..(b + 1) * n], &believed[at(l)][..], "poses of frame {l}");
            assert_eq!(&batch.next_poses[b * n..(b + 1) * n], &believed[at(l + k)][..]);
            let flags = |p: &[bool]| p.iter().map(|&x| f32::from(u8::from(x))).collect::<Vec<f32>>();
            if batch.present.is_empty() {
                assert!(presence[at(l)].iter().chain(&presence[at(l + k)]).all(|&p| p), "frame {l}");
            } else {
                assert_eq!(&batch.present[b * n..(b + 1) * n], &flags(&presence[at(l)])[..], "presence of frame {l}");
                assert_eq!(&batch.next_present[b * n..(b + 1) * n], &flags(&presence[at(l + k)])[..]);
            }
            assert_eq!(&batch.images[b * n * il..(b + 1) * n * il], &s.1[..]);
            assert_eq!(&batch.vectors[b * n * vl..(b + 1) * n * vl], &s.2[..]);
            assert_eq!(&batch.next_images[b * n * il..(b + 1) * n * il], &s2.1[..]);
            assert_eq!(&batch.next_vectors[b * n * vl..(b + 1) * n * vl], &s2.2[..]);
            let rl = mem.reach_len();
            // An unrestricted frame (no flags from the environment) in a memory of several
            // worlds: every teammate reached.
            let want = |f: &[bool]| if f.is_empty() { vec![true; rl * n] } else { f.to_vec() };
            assert_eq!(rl * n, want(&s.3).len(), "flags per transition");
            assert_eq!(&batch.reach[b * n * rl..(b + 1) * n * rl], &want(&s.3)[..], "teammate flags of frame {l}");
            assert_eq!(&batch.next_reach[b * n * rl..(b + 1) * n * rl], &want(&s2.3)[..]);
            assert_eq!(batch.terminal[b], 0.0);
        }
    }
    // In tasks on several threads, with the render cache and without: the same bits.
    tasks_sample_the_same_bits(&mem, 5, 21);
    tasks_sample_the_same_bits(&mem.clone().with_cache(1 << 30), 5, 22);
    // The file round trip samples the same transitions.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("replay.bin");
    mem.save(&path).unwrap();
    let mut back = memory();
    back.load(&path).unwrap();
    let (mut b1, mut b2) = (Batch::default(), Batch::default());
    let (mut r1, mut r2) = (rand_chacha::ChaCha8Rng::seed_from_u64(9), rand_chacha::ChaCha8Rng::seed_from_u64(9));
    assert!(mem.sample(32, 3, gamma, &mut r1, &mut b1) && back.sample(32, 3, gamma, &mut r2, &mut b2));
    assert_eq!((&b1.images, &b1.vectors, &b1.reach, &b1.poses), (&b2.images, &b2.vectors, &b2.reach, &b2.poses));
    assert_eq!((&b1.next_images, &b1.next_poses, &b1.rewards), (&b2.next_images, &b2.next_poses, &b2.rewards));
}

#[test]
fn round_trip_fixed_wing_paper_observation() {
    round_trip(cfg(UavKind::FixedWing, 1, ObservationConfig::default()), 500, 32, 2);
}

#[test]
fn round_trip_multi_copter_team_multiscale_wrapping() {
    // Capacity smaller than an episode: the ring wraps and frames lose their keyframe.
    round_trip(cfg(UavKind::MultiCopter, 3, ObservationConfig { size: 16, scales: vec![1, 4] }), 700, 7, 3);
}

/// `c` under restricted communication: links of `range` cells, lost with probability `loss`.
fn restricted(mut c: EnvConfig, range: f64, loss: f64, relay: bool) -> EnvConfig {
    c.comm = firefront_sim::CommConfig { range, loss, relay };
    c
}

#[test]
fn round_trip_restricted_own_maps() {
    // Each UAV's image from its own map and only the teammates it reaches (SPEC §8): the
    // sampled transitions render the environment's N own-map observations, bit for bit, with
    // relay and without, across keyframes and a wrapped ring.
    let obs = || ObservationConfig { size: 16, scales: vec![1, 4] };
    round_trip(restricted(cfg(UavKind::MultiCopter, 3, obs()), 20.0, 0.2, true), 900, 8, 3);
    round_trip(restricted(cfg(UavKind::FixedWing, 4, obs()), 30.0, 0.3, false), 500, 16, 2);
}

#[test]
fn round_trip_worlds_with_and_without_restriction() {
    // A run over several worlds (train.scenarios): episodes with perfect communication and
    // under restriction in one memory, each frame rendered as its own world rendered it, across
    // keyframes and a wrapped ring; and the §10 sources the replay stores as bits (noisy
    // sensing with the last rule, gusts, fire shifts).
    let obs = || ObservationConfig { size: 16, scales: vec![1, 4] };
    let full = cfg(UavKind::MultiCopter, 3, obs());
    let mut noisy = restricted(full.clone(), 15.0, 0.1, true);
    noisy.sensor.detection = 0.9;
    noisy.sensor.false_alarm = 0.01;
    noisy.uav.action_noise = 0.1;
    noisy.fire.ignitions = 2;
    round_trip_worlds(&[full.clone(), noisy, restricted(full.clone(), 25.0, 0.0, false)], 1100, 8, 4);
    let fw = cfg(UavKind::FixedWing, 2, obs());
    round_trip_worlds(&[restricted(fw.clone(), 20.0, 0.2, true), fw], 500, 16, 3);
}

#[test]
fn round_trip_position_error() {
    // SPEC §10's position error: reports at the footprint shifted by the rounded error, images
    // and vectors from the believed poses; alone, with noisy sensing under restriction, and in
    // a memory beside exact worlds.
    let obs = || ObservationConfig { size: 16, scales: vec![1, 4] };
    let mut gnss = cfg(UavKind::FixedWing, 3, obs());
    gnss.localisation.sigma = 1.5;
    gnss.localisation.correlation = 30.0;
    round_trip(gnss.clone(), 700, 16, 3);
    let mut all = restricted(gnss.clone(), 20.0, 0.1, true);
    all.sensor.detection = 0.9;
    all.sensor.false_alarm = 0.01;
    let mut mc = cfg(UavKind::MultiCopter, 3, obs());
    mc.localisation = gnss.localisation.clone();
    round_trip_worlds(&[cfg(UavKind::FixedWing, 3, obs()), all, gnss], 1100, 8, 4);
    round_trip(mc, 500, 8, 2);
}

#[test]
fn round_trip_team_changes() {
    // SPEC §10's launches and losses: an absent UAV measures nothing and is in no teammate's
    // observation, a UAV lost in a step still took part in its exchange; with restriction,
    // noise and position error, and beside a world where every UAV is always present. The
    // sampled presence flags are the environment's.
    let obs = || ObservationConfig { size: 16, scales: vec![1, 4] };
    let mut base = cfg(UavKind::MultiCopter, 4, obs());
    base.start.mode = firefront_sim::roster::StartMode::Base;
    base.start.launch_interval = 7;
    base.uav.loss_rate = 0.01;
    round_trip(base.clone(), 800, 8, 3);
    let mut all = restricted(base.clone(), 20.0, 0.1, true);
    all.sensor.detection = 0.9;
    all.localisation.sigma = 1.0;
    let mut fw = cfg(UavKind::FixedWing, 3, obs());
    fw.uav.loss_rate = 0.02;
    round_trip_worlds(&[cfg(UavKind::MultiCopter, 4, obs()), all, base], 1100, 8, 4);
    round_trip(fw, 700, 16, 2);
}

#[test]
fn mixed_memory_saves_its_restricted_flags() {
    let c = restricted(cfg(UavKind::FixedWing, 2, ObservationConfig { size: 8, scales: vec![4] }), 15.0, 0.1, true);
    let mut full = c.clone();
    full.comm = firefront_sim::CommConfig::default();
    let mut mem = ReplayMemory::new(&full, 400, 16);
    mem.keep_own_maps();
    for (seed, world) in [(3, &c), (4, &full)] {
        let mut env = Env::new(world.clone()).unwrap();
        env.reset(seed);
        mem.push_reset(&env);
        for k in 0..150 {
            let a = [k % 2, (k / 4) % 2];
            let info = env.step(&a).unwrap();
            mem.push_step(&env, &a, info.reward as f32, false);
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("replay.bin");
    mem.save(&p).unwrap();
    let mut back = ReplayMemory::new(&full, 400, 16);
    back.keep_own_maps();
    back.load(&p).unwrap();
    let (mut r1, mut b1, mut b2) = (rand_chacha::ChaCha8Rng::seed_from_u64(2), Batch::default(), Batch::default());
    let mut r2 = r1.clone();
    assert!(mem.sample(64, 3, 0.9, &mut r1, &mut b1));
    assert!(back.sample(64, 3, 0.9, &mut r2, &mut b2));
    assert_eq!((&b1.images, &b1.vectors, &b1.reach), (&b2.images, &b2.vectors, &b2.reach));
    // Both kinds of frame were sampled: some UAV missed a teammate, and some frames reached all.
    assert!(b1.reach.iter().any(|&r| !r) && b1.reach.chunks(2).any(|f| f.iter().all(|&r| r)));
    // Without its flags the file reads as all restricted: a different memory, so the flags
    // are what was saved (the section is there).
    let bytes = std::fs::read(&p).unwrap();
    assert!(bytes.windows(8).any(|w| w == b"FFMIXD01"));
}

#[test]
fn restricted_maps_differ_from_the_team_map() {
    // The restricted test above checks something: the UAVs' own-map images are not the team map's.
    let c = restricted(cfg(UavKind::MultiCopter, 3, ObservationConfig { size: 16, scales: vec![4] }), 10.0, 0.0, true);
    let mut full = c.clone();
    full.comm = firefront_sim::CommConfig::default();
    let (mut env, mut team) = (Env::new(c.clone()).unwrap(), Env::new(full).unwrap());
    let (mut o, mut p) =
        (Observations::new(env.observation_shape(), 3), Observations::new(team.observation_shape(), 3));
    env.reset(7);
    team.reset(7);
    let mut differ = 0;
    for k in 0..80usize {
        let a = [k % 4, (k / 2) % 4, (k / 7) % 4];
        env.step(&a).unwrap();
        team.step(&a).unwrap();
        env.observe(&mut o).unwrap();
        team.observe(&mut p).unwrap();
        differ += (o.images != p.images) as usize;
    }
    assert!(differ > 10, "own maps differed from the team's in {differ} of 80 steps");
}

#[test]
fn restricted_memory_saves_and_refuses_a_full_file() {
    let c = restricted(cfg(UavKind::FixedWing, 2, ObservationConfig { size: 8, scales: vec![4] }), 15.0, 0.1, true);
    let mut env = Env::new(c.clone()).unwrap();
    let mut mem = ReplayMemory::new(&c, 300, 16);
    env.reset(3);
    mem.push_reset(&env);
    for k in 0..120 {
        let a = [k % 2, (k / 4) % 2];
        let info = env.step(&a).unwrap();
        mem.push_step(&env, &a, info.reward as f32, false);
    }
    let mut full = c.clone();
    full.comm = firefront_sim::CommConfig::default();
    assert!(mem.bytes() > ReplayMemory::new(&full, 300, 16).bytes(), "the per-UAV rings take room");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("replay.bin");
    mem.save(&p).unwrap();
    let mut back = ReplayMemory::new(&c, 300, 16);
    back.load(&p).unwrap();
    let (mut r1, mut b1, mut b2) = (rand_chacha::ChaCha8Rng::seed_from_u64(1), Batch::default(), Batch::default());
    let mut r2 = r1.clone();
    assert!(mem.sample(16, 3, 0.9, &mut r1, &mut b1));
    assert!(back.sample(16, 3, 0.9, &mut r2, &mut b2));
    assert_eq!((&b1.images, &b1.vectors, &b1.reach), (&b2.images, &b2.vectors, &b2.reach));
    // A memory under perfect communication does not read it, nor a restricted one a full file.
    let e = ReplayMemory::new(&full, 300, 16).load(&p).unwrap_err();
    assert!(e.to_string().contains("trailing"), "{e}");
    let q = dir.path().join("full.bin");
    ReplayMemory::new(&full, 300, 16).save(&q).unwrap();
    let e = ReplayMemory::new(&c, 300, 16).load(&q).unwrap_err();
    assert!(e.to_string().contains("per-UAV"), "{e}");
}

#[test]
fn views_and_global_states_are_the_envs() {
    // An INDI learner's view samples one UAV of the team; QMIX's memory the state too.
    let c = cfg(UavKind::FixedWing, 3, ObservationConfig { size: 8, scales: vec![2] });
    let state = StateShape { height: 100, width: 100, pool: 4, agents: 3, kind: UavKind::FixedWing };
    let mut env = Env::new(c.clone()).unwrap();
    let mut view = ReplayMemory::new(&c, 200, 8).with_view(1);
    let mut team = ReplayMemory::new(&c, 200, 8).with_state(state);
    let shape = env.observation_shape();
    let mut obs = Observations::new(shape, 3);
    let mut seen: Vec<(Vec<f32>, Vec<f32>, Vec<f32>)> = Vec::new();
    let mut s = vec![0.0; state.len()];
    env.reset(11);
    view.push_reset(&env);
    team.push_reset(&env);
    for k in 0..60usize {
        env.observe(&mut obs).unwrap();
        state.of_env(&env, &mut s);
        seen.push((obs.images.clone(), obs.vectors.clone(), s.clone()));
        let a = [k % 2, (k / 3) % 2, 1];
        let info = env.step(&a).unwrap();
        view.push_step(&env, &a, info.reward as f32, false);
        team.push_step(&env, &a, info.reward as f32, false);
    }
    let (il, vl) = (shape.image_len(), shape.vector_len);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let (mut bv, mut bt) = (Batch::default(), Batch::default());
    let (mut fv, mut ft) = (Vec::new(), Vec::new());
    assert!(view.sample_spans(16, 1, 0.9, &mut rng, &mut bv, |l, _| fv.push(l as usize)));
    assert!(team.sample_spans(16, 1, 0.9, &mut rng, &mut bt, |l, _| ft.push(l as usize)));
    assert_eq!((bv.agents, bt.agents, bv.states.len()), (1, 3, 0));
    for b in 0..16 {
        let l = fv[b];
        assert_eq!(&bv.images[b * il..(b + 1) * il], &seen[l].0[il..2 * il], "UAV 1's image");
        assert_eq!(&bv.vectors[b * vl..(b + 1) * vl], &seen[l].1[vl..2 * vl], "UAV 1's vector");
        let l = ft[b];
        assert_eq!(&bt.images[b * 3 * il..(b + 1) * 3 * il], &seen[l].0[..]);
        let sl = state.len();
        assert_eq!(&bt.states[b * sl..(b + 1) * sl], &seen[l].2[..], "state of frame {l}");
        if l + 1 < seen.len() {
            assert_eq!(&bt.next_states[b * sl..(b + 1) * sl], &seen[l + 1].2[..], "next state of frame {l}");
        }
    }
}

#[test]
fn cached_renders_sample_the_same_bits() {
    // A team with the global state, a view, n-step walks across keyframes, a wrapped ring
    // and a checkpoint reload (which empties the cache): every batch equals the uncached
    // memory's, and the cache is used.
    let c = cfg(UavKind::MultiCopter, 3, ObservationConfig { size: 8, scales: vec![1, 4] });
    let state = StateShape { height: 100, width: 100, pool: 4, agents: 3, kind: UavKind::MultiCopter };
    let mut env = Env::new(c.clone()).unwrap();
    let plain = [ReplayMemory::new(&c, 500, 7).with_state(state), ReplayMemory::new(&c, 500, 7).with_view(2)];
    let mut mems: Vec<[ReplayMemory; 2]> = plain.iter().map(|m| [m.clone(), m.clone().with_cache(1 << 30)]).collect();
    assert!(mems.iter().all(|[a, b]| !a.caches() && b.caches()));
    assert!(!plain[0].clone().with_cache(100 * 1024).caches(), "500 frames × 3 × 256 floats do not fit in 100 KiB");
    // The budget holds whatever a render becomes: a view set after the cache shrinks it.
    let late_view = ReplayMemory::new(&c, 500, 7).with_cache(1 << 30).with_view(2);
    assert_eq!(late_view.cache_bytes(), mems[1][1].cache_bytes());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let dir = tempfile::tempdir().unwrap();
    for ep in 0..3u64 {
        env.reset(40 + ep);
        mems.iter_mut().flatten().for_each(|m| m.push_reset(&env));
        while !env.is_over() {
            let a: Vec<usize> = (0..3).map(|_| rng.random_range(0..env.n_actions())).collect();
            let info = env.step(&a).unwrap();
            mems.iter_mut().flatten().for_each(|m| m.push_step(&env, &a, info.reward as f32, false));
            if env.t().is_multiple_of(40) {
                for [a, b] in &mut mems {
                    if ep == 1 && env.t() == 160 {
                        let p = dir.path().join("r.bin");
                        b.save(&p).unwrap();
                        b.load(&p).unwrap();
                    }
                    let (mut ra, mut rb) = (rng.clone(), rng.clone());
                    let (mut ba, mut bb) = (Batch::default(), Batch::default());
                    for n_step in [1, 5, 20] {
                        let (mut sa, mut sb) = (Vec::new(), Vec::new());
                        assert!(a.sample_spans(48, n_step, 0.9, &mut ra, &mut ba, |l, k| sa.push((l, k))));
                        assert!(b.sample_spans(48, n_step, 0.9, &mut rb, &mut bb, |l, k| sb.push((l, k))));
                        assert_eq!(sa, sb);
                        for (x, y) in
                            [(&ba.images, &bb.images), (&ba.next_images, &bb.next_images), (&ba.vectors, &bb.vectors)]
                                .into_iter()
                                .chain([
                                    (&ba.next_vectors, &bb.next_vectors),
                                    (&ba.states, &bb.states),
                                    (&ba.next_states, &bb.next_states),
                                ])
                        {
                            assert!(x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()), "spans {sa:?}");
                        }
                        assert_eq!(
                            (&ba.rewards, &ba.discounts, &ba.actions),
                            (&bb.rewards, &bb.discounts, &bb.actions)
                        );
                    }
                }
            }
        }
    }
    for [a, b] in &mems {
        let kept = b.cache.frames.iter().filter(|&&f| f != u64::MAX).count();
        assert!(kept > 100, "{kept} renders kept");
        // In tasks, the global state and a view, with a cache already full and without one.
        tasks_sample_the_same_bits(a, 5, 23);
        tasks_sample_the_same_bits(b, 5, 23);
    }
}

#[test]
fn paper_memory_fits_in_4_gib() {
    let mem = ReplayMemory::new(&cfg(UavKind::FixedWing, 1, ObservationConfig::default()), 800_000, 32);
    let gib = mem.bytes() as f64 / (1u64 << 30) as f64;
    assert!(gib <= 4.0, "{gib} GiB");
    assert!(mem.bytes_per_transition() < 600.0, "{} B", mem.bytes_per_transition());
}

/// A memory of 400 frames holding one 100-step fixed-wing episode of seed 3 (actions alternating),
/// step `k` pushed as a demonstration where `demo(k)`.
fn one_episode(c: &EnvConfig, demo: impl Fn(usize) -> bool) -> ReplayMemory {
    let mut env = Env::new(c.clone()).unwrap();
    let mut mem = ReplayMemory::new(c, 400, 16);
    env.reset(3);
    mem.push_reset(&env);
    for k in 0..100 {
        let info = env.step(&[k % 2]).unwrap();
        mem.push_step(&env, &[k % 2], info.reward as f32, demo(k));
    }
    mem
}

#[test]
fn save_load_and_truncation() {
    let c = cfg(UavKind::FixedWing, 1, ObservationConfig { size: 8, scales: vec![4] });
    let mut mem = one_episode(&c, |k| k % 3 == 0);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("replay.bin");
    mem.save(&p).unwrap();
    let mut back = ReplayMemory::new(&c, 400, 16);
    back.load(&p).unwrap();
    let mut r1 = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut r2 = r1.clone();
    let (mut b1, mut b2) = (Batch::default(), Batch::default());
    assert!(mem.sample(16, 3, 0.9, &mut r1, &mut b1));
    assert!(back.sample(16, 3, 0.9, &mut r2, &mut b2));
    assert_eq!(b1.images, b2.images);
    assert_eq!(b1.rewards, b2.rewards);
    assert_eq!(b1.demo, b2.demo);
    // Each sampled transition is a demonstration exactly where its first step was pushed as one
    // (one episode from frame 0: frame l's step is step l).
    let mut firsts = Vec::new();
    assert!(back.sample_spans(64, 3, 0.9, &mut r2, &mut b2, |l, _| firsts.push(l)));
    let want: Vec<f32> = firsts.iter().map(|l| (l % 3 == 0) as u8 as f32).collect();
    assert_eq!(b2.demo, want);
    assert!(want.contains(&1.0) && want.contains(&0.0));
    // A memory without demonstrations writes no flags: the file of every earlier version.
    let plain = dir.path().join("plain.bin");
    let none = one_episode(&c, |_| false);
    none.save(&plain).unwrap();
    let (with, without) = (std::fs::metadata(&p).unwrap().len(), std::fs::metadata(&plain).unwrap().len());
    assert_eq!(with, without + 8 + 400);
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() - 10]).unwrap();
    let e = ReplayMemory::new(&c, 400, 16).load(&p).unwrap_err();
    assert!(e.to_string().contains("truncated"), "{e}");
}

/// Corrupt frames that a file's layout does not show are refused on loading, each with an
/// error naming the frame, and leave the memory empty: found by the `replay` target of
/// `cargo fuzz` (fuzz/), where a keyframe of frame `u64::MAX` overflowed in the rebuild.
#[test]
fn load_refuses_inconsistent_frames() {
    let c = cfg(UavKind::FixedWing, 1, ObservationConfig { size: 8, scales: vec![4] });
    let mem = one_episode(&c, |_| false);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("replay.bin");
    type Corrupt = fn(&mut ReplayMemory);
    let cases: [(Corrupt, &str); 8] = [
        (|m| m.kf_frame[0] = u64::MAX, "replay frame 0's keyframe 0 is at frame 18446744073709551615"),
        (|m| m.key[5] = 99, "replay frame 4 (keyframe 0) is continued on keyframe 99"),
        (|m| (m.key[100], m.has_next[99]) = (99, 0), "replay frame 100 refers to keyframe 99 of 7"),
        (|m| m.key[17] = 3, "replay frame 16 (keyframe 1) is continued on keyframe 3"),
        (|m| m.kf_frame[6] = 80, "replay frame 96's keyframe 6 is at frame 80"),
        (|m| m.has_next[3] = 2, "replay frame 3 has a next-frame flag of 2"),
        (|m| m.actions[10] = 7, "replay frame 10 has action 7 of 2"),
        (|m| m.poses[12].y = f64::NAN, "replay frame 12 has a pose that is not finite"),
    ];
    for (corrupt, why) in cases {
        let mut bad = mem.clone();
        corrupt(&mut bad);
        bad.save(&p).unwrap();
        let mut back = ReplayMemory::new(&c, 400, 16);
        let e = back.load(&p).unwrap_err().to_string();
        assert!(e.contains(why), "{e}");
        assert!(back.is_empty());
    }
    mem.save(&p).unwrap();
    ReplayMemory::new(&c, 400, 16).load(&p).unwrap();
}

//! The uncertain world of SPEC §10, measured: report rates against detection, false alarms and
//! the edge fall-off; the position error's spread and correlation; action-noise, drift, loss
//! and launch rates; each source leaving the others' draws alone; the `bayes` rule by hand and
//! equal to the paper's map when reports are the truth; false flags; the config's errors.

use firefront_sim::belief::{BeliefMap, BeliefRule, LOG_ODDS_MAX};
use firefront_sim::evaluation::run_episode;
use firefront_sim::policy::{Heuristic, Policy, RandomPolicy};
use firefront_sim::roster::StartMode;
use firefront_sim::sensing::sees;
use firefront_sim::timeline::CellState;
use firefront_sim::{ConfigError, Env, EnvConfig, Observations, Pose, UavKind};

fn cfg(kind: UavKind, agents: usize) -> EnvConfig {
    EnvConfig::paper(kind, agents)
}

/// `observed` successes of Bernoulli trials with probabilities summing to `mean` and variances
/// summing to `var` lie within 4.5 standard deviations (a test that fails by chance once in
/// 150 000 runs).
fn within(observed: f64, mean: f64, var: f64, what: &str) {
    let sd = var.sqrt().max(1e-9);
    assert!((observed - mean).abs() <= 4.5 * sd, "{what}: observed {observed}, expected {mean} ± {sd}");
}

/// Runs `episodes` episodes of a random policy and calls `f(env, step info)` after every step.
fn each_step(cfg: &EnvConfig, episodes: u64, mut f: impl FnMut(&Env, &firefront_sim::StepInfo)) {
    let mut env = Env::new(cfg.clone()).unwrap();
    let mut policy = RandomPolicy::default();
    let mut actions = vec![0; cfg.uav.agents];
    for seed in 0..episodes {
        env.reset(seed);
        policy.reset(&env).unwrap();
        while !env.is_over() {
            policy.act(&env, None, &mut actions);
            let info = env.step(&actions).unwrap();
            f(&env, &info);
        }
    }
}

#[test]
fn reports_match_detection_false_alarm_and_edge_fall_off() {
    let (pd, pfa, edge) = (0.8, 0.02, 0.5);
    let mut c = cfg(UavKind::MultiCopter, 1);
    c.sensor.detection = pd;
    c.sensor.false_alarm = pfa;
    c.sensor.detection_edge = edge;
    c.episode.length = 60;
    let r = c.sensor.d_sight;
    let mut env = Env::new(c).unwrap();
    // Per distance band (centre half, outer half): reported burning, expected, variance; and the
    // same for cells that do not burn.
    let mut bands = [(0.0, 0.0, 0.0); 2];
    let mut quiet = (0.0, 0.0, 0.0);
    for seed in 0..6 {
        env.reset(seed);
        for t in 0..60 {
            // Hover over the fire's centre, one cell off each step, so every cell is reported
            // at this step (last rule: the flag is this step's report).
            let p = Pose { x: 50.5 + (t % 3) as f64, y: 50.5, psi: 0.0, phi: 0.0 };
            env.set_poses(&[Pose { x: p.x - 1.0, ..p }]).unwrap();
            let before: Vec<u8> = env.cell_states().to_vec();
            env.step(&[0]).unwrap();
            let map = env.belief_map();
            for i in 35..66 {
                for j in 35..66 {
                    if !sees(p.x, p.y, r, i, j) {
                        continue;
                    }
                    let c = i * 100 + j;
                    let flag = map.belief()[c] as f64;
                    if before[c] == CellState::Burning as u8 {
                        let d = (i as f64 + 0.5 - p.x).hypot(j as f64 + 0.5 - p.y) / r;
                        let q = pd * (1.0 - (1.0 - edge) * d.min(1.0));
                        let b = &mut bands[(d > 0.5) as usize];
                        *b = (b.0 + flag, b.1 + q, b.2 + q * (1.0 - q));
                    } else {
                        quiet = (quiet.0 + flag, quiet.1 + pfa, quiet.2 + pfa * (1.0 - pfa));
                    }
                }
            }
        }
    }
    assert!(bands.iter().all(|b| b.1 > 500.0), "enough burning cells in each band: {bands:?}");
    within(bands[0].0, bands[0].1, bands[0].2, "detection near the centre");
    within(bands[1].0, bands[1].1, bands[1].2, "detection near the edge");
    within(quiet.0, quiet.1, quiet.2, "false alarms");
    // The fall-off is there: the outer band detects clearly less than the centre.
    assert!(bands[1].0 / bands[1].1 > 0.9 && bands[1].1 / bands[1].2 < bands[0].1 / bands[0].2);
}

#[test]
fn position_error_has_its_spread_and_correlation() {
    let (sigma, tau) = (1.5, 5.0);
    let mut c = cfg(UavKind::FixedWing, 9);
    c.localisation.sigma = sigma;
    c.localisation.correlation = tau;
    let (mut sum2, mut lag, mut n) = (0.0, 0.0, 0.0);
    let mut last = [(0.0, 0.0); 9];
    let mut first = true;
    each_step(&c, 4, |env, info| {
        for (a, l) in last.iter_mut().enumerate() {
            let e = env.position_error(a);
            sum2 += e.0 * e.0 + e.1 * e.1;
            if !(first || info.t == 0) {
                lag += e.0 * l.0 + e.1 * l.1;
            }
            *l = e;
            n += 2.0;
        }
        first = false;
    });
    let sd = (sum2 / n).sqrt();
    let rho = lag / sum2;
    assert!((sd - sigma).abs() < 0.1 * sigma, "sd {sd} against σ {sigma}");
    assert!(
        (rho - (-1.0f64 / tau).exp()).abs() < 0.03,
        "lag-1 autocorrelation {rho} against {}",
        (-1.0f64 / tau).exp()
    );
}

#[test]
fn believed_poses_are_true_plus_error_and_drive_the_observation() {
    let mut c = cfg(UavKind::MultiCopter, 2);
    c.localisation.sigma = 3.0;
    let mut env = Env::new(c.clone()).unwrap();
    env.reset(4);
    env.step(&[0, 1]).unwrap();
    let (p, b, e) = (env.poses()[0], env.believed_poses()[0], env.position_error(0));
    assert!(e.0 != 0.0 && (b.x - (p.x + e.0)).abs() < 1e-12 && (b.y - (p.y + e.1)).abs() < 1e-12);
    let mut obs = Observations::new(env.observation_shape(), 2);
    env.observe(&mut obs).unwrap();
    let vl = env.observation_shape().vector_len;
    assert_eq!(obs.vectors[0], b.x as f32, "own position in the vector is the believed one");
    assert_eq!(obs.vectors[vl + 2], (b.x - env.believed_poses()[1].x) as f32, "teammates' Δx from believed poses");
}

#[test]
fn action_noise_drift_and_loss_rates() {
    // Action noise: the executed action differs from the chosen one with P = p (n − 1) / n.
    let p = 0.3;
    let mut c = cfg(UavKind::MultiCopter, 3);
    c.uav.action_noise = p;
    let (mut changed, mut total) = (0.0, 0.0);
    let mut env = Env::new(c).unwrap();
    for seed in 0..5 {
        env.reset(seed);
        while !env.is_over() {
            env.step(&[0, 1, 2]).unwrap();
            for (a, &last) in env.last_actions().iter().enumerate() {
                changed += (last != a as i32) as u8 as f64;
                total += 1.0;
            }
        }
    }
    let q = p * 3.0 / 4.0;
    within(changed, total * q, total * q * (1.0 - q), "action noise");

    // Fixed-wing drift: exactly wind_drift · w cells per step against the same flight without it.
    let mut c = cfg(UavKind::FixedWing, 1);
    c.fire.wind_speed = Some(0.8);
    let mut d = c.clone();
    d.uav.wind_drift = 0.25;
    let (mut still, mut drifted) = (Env::new(c).unwrap(), Env::new(d).unwrap());
    still.reset(2);
    drifted.reset(2);
    let start = still.poses()[0];
    drifted.set_poses(&[start]).unwrap();
    still.step(&[1]).unwrap();
    drifted.step(&[1]).unwrap();
    let (wx, wy) = still.timeline().wind().vector();
    let (a, b) = (still.poses()[0], drifted.poses()[0]);
    assert!((b.x - a.x - 0.25 * wx).abs() < 1e-12 && (b.y - a.y - 0.25 * wy).abs() < 1e-12);

    // Multi-copter drift: a one-cell push downwind with P = wind_drift · speed.
    let mut c = cfg(UavKind::MultiCopter, 1);
    c.fire.wind_speed = Some(0.5);
    c.uav.wind_drift = 0.6;
    let mut env = Env::new(c).unwrap();
    let (mut pushes, mut steps) = (0.0, 0.0);
    for seed in 0..4 {
        env.reset(seed);
        let (wi, wj) = env.timeline().wind().direction.unit();
        while !env.is_over() {
            let here = Pose { x: 50.5, y: 50.5, psi: 0.0, phi: 0.0 };
            env.set_poses(&[here]).unwrap();
            env.step(&[0]).unwrap();
            let p = env.poses()[0];
            let pushed = (p.x - 51.5 - wi).abs() < 1e-9 && (p.y - 50.5 - wj).abs() < 1e-9;
            assert!(pushed || (p.x == 51.5 && p.y == 50.5), "a push is one cell downwind");
            pushes += pushed as u8 as f64;
            steps += 1.0;
        }
    }
    within(pushes, steps * 0.3, steps * 0.3 * 0.7, "multi-copter drift");

    // Losses: each present UAV is lost with P = loss_rate per step.
    let mut c = cfg(UavKind::FixedWing, 8);
    c.uav.loss_rate = 0.004;
    let (mut lost, mut exposed) = (0.0, 0.0);
    let mut before = [true; 8];
    each_step(&c, 10, |env, info| {
        if info.t == 0 {
            before.fill(true);
        }
        let now = env.presence().unwrap();
        for (b, &n) in before.iter_mut().zip(now) {
            if *b {
                exposed += 1.0;
                lost += (!n) as u8 as f64;
            }
            assert!(*b || !n, "a lost UAV never comes back");
            *b = n;
        }
    });
    within(lost, exposed * 0.004, exposed * 0.004 * 0.996, "losses");
}

#[test]
fn launches_happen_at_their_steps_from_the_base() {
    let mut c = cfg(UavKind::MultiCopter, 3);
    c.start.mode = StartMode::Base;
    c.start.base = [5, 7];
    c.start.launch_interval = 10;
    let mut env = Env::new(c).unwrap();
    env.reset(1);
    assert_eq!(env.presence().unwrap(), &[true, false, false]);
    assert!(env.poses().iter().all(|p| p.x == 5.5 && p.y == 7.5));
    let mut obs = Observations::new(env.observation_shape(), 3);
    env.observe(&mut obs).unwrap();
    assert_eq!(obs.reachable().unwrap()[..2], [false, false], "UAV 0 sees no teammate before their launch");
    for t in 0..25 {
        env.step(&[1, 1, 1]).unwrap();
        let expect = [true, t + 1 >= 10, t + 1 >= 20];
        assert_eq!(env.presence().unwrap(), &expect, "after step {t}");
    }
    // An absent UAV did not move: UAV 2 launched at step 20 and has made 5 moves east.
    assert_eq!(env.poses()[2].y, 7.5 + 5.0);
    assert_eq!(env.poses()[1].y, 7.5 + 15.0);
}

#[test]
fn each_source_leaves_the_others_draws_alone() {
    let base = cfg(UavKind::FixedWing, 3);
    let run = |c: &EnvConfig| {
        let mut env = Env::new(c.clone()).unwrap();
        env.reset(9);
        let start = env.poses().to_vec();
        let fuel = env.timeline().initial_fuel().to_vec();
        let mut executed = Vec::new();
        let mut errors = Vec::new();
        for t in 0..100 {
            env.step(&[t % 2, 1, 0]).unwrap();
            executed.extend_from_slice(env.last_actions());
            errors.push(env.position_error(0));
        }
        (start, fuel, executed, errors)
    };
    let mut noise = base.clone();
    noise.uav.action_noise = 0.2;
    let mut both = noise.clone();
    both.localisation.sigma = 1.0;
    both.sensor.detection = 0.7;
    both.comm.range = 30.0;
    let mut err = base.clone();
    err.localisation.sigma = 1.0;
    let (a, b, c, d) = (run(&base), run(&noise), run(&both), run(&err));
    assert!(a.0 == b.0 && b.0 == c.0 && a.1 == c.1, "start poses and fire are the same");
    assert_eq!(b.2, c.2, "the action noise draws the same with other sources on");
    assert_ne!(a.2, b.2);
    assert_eq!(c.3, d.3, "the position error draws the same with other sources on");
}

#[test]
fn bayes_by_hand_and_equal_to_the_paper_when_reports_are_true() {
    let mut m = BeliefMap::with_rule(4, BeliefRule::Bayes, 0.9, 0.1);
    let l9 = 9f64.ln() as f32;
    m.begin_step(0);
    for (r, want_l, want_flag) in [(1, l9, 1), (1, 2.0 * l9, 1), (0, l9, 1), (0, 0.0, 0), (0, -l9, 0)] {
        m.report(2, r);
        assert!((m.log_odds().unwrap()[2] - want_l).abs() < 1e-5 && m.belief()[2] == want_flag);
    }
    for _ in 0..5 {
        m.report(1, 1);
    }
    assert_eq!(m.log_odds().unwrap()[1], LOG_ODDS_MAX, "clamped at log 99");

    // Pd = 1, Pfa = 0: the bayes map and its observations are the paper's, bit for bit (also
    // through the uncertain world's step and under restricted communication).
    for restricted in [false, true] {
        let mut paper = cfg(UavKind::FixedWing, 3);
        if restricted {
            paper.comm.range = 20.0;
        }
        let mut bayes = paper.clone();
        bayes.sensor.belief = BeliefRule::Bayes;
        let (mut e1, mut e2) = (Env::new(paper).unwrap(), Env::new(bayes).unwrap());
        assert!(e2.is_uncertain());
        let mut h1 = Heuristic::default();
        let mut o1 = Observations::new(e1.observation_shape(), 3);
        let mut o2 = o1.clone();
        let mut a = vec![0; 3];
        e1.reset(11);
        e2.reset(11);
        while !e1.is_over() {
            e1.observe(&mut o1).unwrap();
            e2.observe(&mut o2).unwrap();
            assert!(o1.images == o2.images && o1.vectors == o2.vectors && o1.reachable() == o2.reachable());
            h1.act(&e1, None, &mut a);
            let i1 = e1.step(&a).unwrap();
            let i2 = e2.step(&a).unwrap();
            assert_eq!(i1, i2);
        }
        assert_eq!(e1.score().to_bits(), e2.score().to_bits());
    }
}

#[test]
fn false_flags_count_cells_that_never_burnt() {
    let mut c = cfg(UavKind::FixedWing, 3);
    let mut env = Env::new(c.clone()).unwrap();
    let mut obs = Observations::new(env.observation_shape(), 3);
    let paper = run_episode(&mut env, &mut Heuristic::default(), 3, false, &mut obs).unwrap();
    assert_eq!(env.false_flags(), 0.0, "reports that are the truth flag no cell that never burnt");
    c.sensor.false_alarm = 0.02;
    let mut env = Env::new(c).unwrap();
    let mut h = Heuristic::default();
    let mut a = vec![0; 3];
    env.reset(3);
    let mut shares = Vec::new();
    while !env.is_over() {
        h.act(&env, None, &mut a);
        shares.push(env.step(&a).unwrap().false_flags);
    }
    let mean = shares.iter().sum::<f64>() / shares.len() as f64;
    assert!(mean > 0.0 && (env.false_flags() - mean).abs() < 1e-12);
    // Flagged cells that never burnt, counted directly at the end.
    let (flags, states) = (env.belief_map().belief(), env.cell_states());
    let flagged = flags.iter().filter(|&&f| f == 1).count();
    let never = flags.iter().zip(states).filter(|&(&f, &s)| f == 1 && s == CellState::Unburnt as u8).count();
    assert!((shares.last().unwrap() - never as f64 / flagged as f64).abs() < 1e-12);
    assert!(paper.score > 0.0);
}

#[test]
fn bad_values_name_their_key() {
    let key = |c: EnvConfig| match c.validate() {
        Err(ConfigError::Invalid { key, .. }) => key,
        other => panic!("expected an error, got {other:?}"),
    };
    let mut c = cfg(UavKind::FixedWing, 3);
    c.sensor.detection = 1.5;
    assert_eq!(key(c), "sensor.detection");
    let mut c = cfg(UavKind::FixedWing, 3);
    c.sensor.false_alarm = -0.1;
    assert_eq!(key(c), "sensor.false_alarm");
    let mut c = cfg(UavKind::FixedWing, 3);
    c.localisation.sigma = -1.0;
    assert_eq!(key(c), "localisation.sigma");
    let mut c = cfg(UavKind::FixedWing, 3);
    c.start.mode = StartMode::Base;
    c.start.base = [100, 3];
    assert_eq!(key(c), "start.base");
    let mut c = cfg(UavKind::FixedWing, 3);
    c.uav.loss_rate = 1.0;
    assert_eq!(key(c), "uav.loss_rate");
    let mut c = cfg(UavKind::FixedWing, 3);
    c.sensor.belief = BeliefRule::Bayes;
    c.sensor.detection = 0.1;
    c.sensor.false_alarm = 0.2;
    assert_eq!(key(c), "sensor.detection");
}

#[test]
fn pictures_of_an_uncertain_world_draw_present_uavs_and_believed_positions() {
    use firefront_sim::picture::{BELIEVED, Canvas, MapView, Trails, episode_title};
    let mut c = cfg(UavKind::MultiCopter, 3);
    c.start.mode = StartMode::Base;
    c.start.launch_interval = 4;
    c.localisation.sigma = 2.0;
    let mut env = Env::new(c.clone()).unwrap();
    env.reset(2);
    for _ in 0..6 {
        env.step(&[1, 1, 1]).unwrap();
    }
    let title = episode_title(&c, 2, None, env.t(), None, env.score(), env.own_score());
    // With the trails kept and without any (the Python simulator keeps none until asked).
    for trails in [Trails::new(env.poses()), Trails::default()] {
        let mut canvas = Canvas::for_episode(&c, 2, None, 2);
        canvas.draw_episode(&env, &trails, &title, MapView::Team);
        assert!(canvas.px.contains(&BELIEVED), "the believed positions are drawn");
    }
}

#[test]
fn a_burning_cell_earns_reward_once_per_episode() {
    // Under noisy sensing a missed detection unflags a burning cell and the next report flags
    // it again; that pays nothing (docs/model.md §10), so an episode's reward is at most the
    // cells that ever burnt in it.
    let mut noisy = cfg(UavKind::MultiCopter, 3);
    noisy.sensor.detection = 0.6;
    let mut env = Env::new(noisy).unwrap();
    let mut h = Heuristic::default();
    let mut a = vec![0; 3];
    for seed in 0..3 {
        env.reset(seed);
        let mut burnt = std::collections::HashSet::new();
        let (mut reward, mut unflagged) = (0u64, 0u64);
        while !env.is_over() {
            h.act(&env, None, &mut a);
            let before: Vec<u8> = env.belief_map().belief().to_vec();
            reward += env.step(&a).unwrap().reward as u64;
            let burning = CellState::Burning as u8;
            let states = env.cell_states();
            unflagged += (0..states.len())
                .filter(|&c| before[c] == 1 && env.belief_map().belief()[c] == 0 && states[c] == burning)
                .count() as u64;
            burnt.extend((0..states.len()).filter(|&c| states[c] == burning));
        }
        assert!(unflagged > 50, "seed {seed}: the test needs missed detections of burning cells ({unflagged})");
        assert!(
            reward > 0 && reward <= burnt.len() as u64,
            "seed {seed}: reward {reward}, cells burnt {}",
            burnt.len()
        );
    }
    // With truthful reports on the uncertain world's step, the paper's reward step by step.
    let paper = cfg(UavKind::FixedWing, 3);
    let mut truthful = paper.clone();
    truthful.uav.action_noise = 1e-300;
    let (mut p, mut t) = (Env::new(paper).unwrap(), Env::new(truthful).unwrap());
    assert!(t.is_uncertain() && !p.is_uncertain());
    for seed in 0..3 {
        p.reset(seed);
        t.reset(seed);
        while !p.is_over() {
            h.act(&p, None, &mut a);
            assert_eq!(p.step(&a).unwrap().reward, t.step(&a).unwrap().reward, "seed {seed}");
        }
    }
}

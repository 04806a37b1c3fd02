//! Distillation (`[distill]`, issue 34): the loss against a teacher's Q-values in the gradient
//! step, a run that trains with a teacher, and the teachers and settings refused.

mod common;

use firefront_learn::config::{Backend, TrainConfig};
use firefront_learn::dqn::Learner;
use firefront_learn::native_policy::NativeModel;
use firefront_learn::net::features::VectorInput;
use firefront_learn::{Method, NoProgress};
use firefront_sim::{Env, Observations, UavKind};
use tch::Device;

/// A tiny VDN team without batch norm on the native backend.
fn student() -> TrainConfig {
    let mut cfg = common::tiny_team(UavKind::FixedWing, Method::Vdn, 2);
    cfg.network.batch_norm = false;
    cfg.dqn.backend = Backend::Native;
    cfg.dqn.learning_starts = 1;
    cfg.dqn.replay_ratio = 1.0;
    cfg
}

/// A model directory of `cfg`'s freshly initialised networks.
fn teacher_of(cfg: &TrainConfig, dir: &std::path::Path) -> std::path::PathBuf {
    let l = Learner::new(cfg, Device::Cpu).unwrap();
    let path = dir.join("teacher");
    firefront_learn::model::save(&path, cfg, &l.model_variables()).unwrap();
    path
}

/// The student (seed 3) with a teacher of its own inputs (a fresh network of seed 4) in `dir`.
fn taught_student(dir: &std::path::Path) -> TrainConfig {
    let mut cfg = student();
    cfg.seed = 4;
    let teacher = teacher_of(&cfg, dir);
    cfg.seed = 3;
    cfg.distill.teacher = Some(teacher);
    cfg
}

/// A fresh learner of `cfg` after one training episode (seed 7) that took gradient steps.
fn played(cfg: &TrainConfig) -> Learner {
    let mut l = Learner::new(cfg, Device::Cpu).unwrap();
    let mut env = Env::new(cfg.env.clone()).unwrap();
    let mut obs = Observations::new(env.observation_shape(), env.agents());
    let stats = l.play_episode(&mut env, 7, &mut obs).unwrap();
    assert!(stats.grad_steps > 0 && stats.loss.is_finite(), "{stats:?}");
    l
}

/// The step with a teacher adds `λ` times the mean Huber loss of every present row's Q-values
/// against the teacher's (computed here by hand) to the loss of the same step without one, and
/// its update moves the Q-values towards the teacher's; with `λ = 0` the update is the one
/// without a teacher, bit for bit.
#[test]
fn the_distillation_loss_is_the_reference_and_pulls_towards_the_teacher() {
    use firefront_learn::backend::{StepBatch, StepConfig, td};
    let _g = common::lock();
    let cfg = student();
    let shape = cfg.arch().unwrap().shape;
    let (t, n, na) = (3usize, 2usize, shape.n_actions);
    let rows = t * n;
    let il = shape.channels * shape.size * shape.size;
    let wave = |len: usize, k: f32| -> Vec<f32> { (0..len).map(|i| ((i as f32) * k).cos()).collect() };
    let (images, next_images) = (wave(rows * il, 0.29), wave(rows * il, 0.17));
    let (vectors, next_vectors) = (wave(rows * shape.vector_len, 0.5), wave(rows * shape.vector_len, 0.9));
    let actions: Vec<i64> = (0..rows as i64).map(|r| (r + 1) % na as i64).collect();
    let present = vec![1.0, 1.0, 0.0, 1.0, 1.0, 1.0];
    let mut step = StepConfig::of(&cfg);
    let fresh = || Learner::new(&cfg, Device::Cpu).unwrap();
    let q0 = fresh().units[0].q.q_values(&images, &vectors, rows);
    // The teacher's values: the student's moved by up to ±0.9, on both sides of Huber's δ = 0.3.
    let teacher: Vec<f32> = q0.iter().enumerate().map(|(i, q)| q + 0.9 * ((i as f32) * 1.7).sin()).collect();
    let (rewards, terminal, discounts) = (vec![0.5, -1.0, 2.0], vec![0.0, 0.0, 1.0], vec![0.9, 0.81, 0.9]);
    let base = StepBatch {
        per_transition: n,
        images: &images,
        vectors: &vectors,
        next_images: &next_images,
        next_vectors: &next_vectors,
        actions: &actions,
        rewards: &rewards,
        terminal: &terminal,
        discounts: &discounts,
        states: &[],
        next_states: &[],
        demo: &[],
        present: &present,
        next_present: &[],
        teacher: &[],
        taught: &[],
    };
    let taught = StepBatch { teacher: &teacher, ..base };
    let (mut plain, mut zero, mut pulled) = (fresh(), fresh(), fresh());
    step.huber_delta = 0.3;
    let without = plain.units[0].q.step(&base, &step);
    step.distill_weight = 0.0;
    zero.units[0].q.step(&taught, &step);
    assert_eq!(zero.states(), plain.states(), "λ = 0 leaves the step as it is");
    step.distill_weight = 4.0;
    let with = pulled.units[0].q.step(&taught, &step);
    let kept: Vec<usize> = (0..rows).filter(|&r| present[r] > 0.0).collect();
    let sum: f64 =
        kept.iter().flat_map(|&r| r * na..(r + 1) * na).map(|a| td::huber(q0[a] - teacher[a], 0.3) as f64).sum();
    let expected = without.loss + 4.0 * sum / (kept.len() * na) as f64;
    assert!((with.loss - expected).abs() <= 1e-5 * expected, "loss {} vs reference {expected}", with.loss);
    assert!(sum > 0.1, "a teacher with something to teach");
    // Closer to the teacher on the present rows than the step without one; the absent row's
    // values are not the teacher's business.
    let gap = |l: &mut Learner| {
        let q = l.units[0].q.q_values(&images, &vectors, rows);
        kept.iter().flat_map(|&r| r * na..(r + 1) * na).map(|a| (q[a] - teacher[a]).abs() as f64).sum::<f64>()
    };
    let (g_plain, g_pulled) = (gap(&mut plain), gap(&mut pulled));
    assert!(g_pulled < g_plain, "distance to the teacher {g_pulled} with it, {g_plain} without");
    // Rows left untaught (`distill.linked_only`) drop out of the mean, the absent row stays out;
    // every row taught is the step without a mask, bit for bit.
    let mask = vec![1.0, 0.0, 1.0, 1.0, 0.0, 1.0];
    let masked = StepBatch { teacher: &teacher, taught: &mask, ..base };
    let with_mask = fresh().units[0].q.step(&masked, &step);
    let kept: Vec<usize> = (0..rows).filter(|&r| present[r] > 0.0 && mask[r] > 0.0).collect();
    let sum: f64 =
        kept.iter().flat_map(|&r| r * na..(r + 1) * na).map(|a| td::huber(q0[a] - teacher[a], 0.3) as f64).sum();
    let expected = without.loss + 4.0 * sum / (kept.len() * na) as f64;
    assert!((with_mask.loss - expected).abs() <= 1e-5 * expected, "loss {} vs reference {expected}", with_mask.loss);
    let all = vec![1.0; rows];
    let (mut a, mut b) = (fresh(), fresh());
    a.units[0].q.step(&StepBatch { teacher: &teacher, taught: &all, ..base }, &step);
    b.units[0].q.step(&taught, &step);
    assert_eq!(a.states(), b.states(), "a mask of ones is no mask");
}

/// `distill.linked_only` teaches the rows whose UAV reached every teammate: under links that
/// are down half the time, the run differs from the one teaching every row; with perfect links it
/// is that run, bit for bit.
#[test]
fn linked_only_teaches_the_rows_that_see_every_teammate() {
    let _g = common::lock();
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = taught_student(dir.path());
    cfg.distill.weight = 8.0;
    let play = |cfg: &TrainConfig| {
        let l = played(cfg);
        (l.states(), l.units[0].last_batch().reach.clone())
    };
    let linked = |c: &TrainConfig| {
        let mut c = c.clone();
        c.distill.linked_only = true;
        c
    };
    let (all, reach) = play(&cfg);
    assert!(reach.is_empty(), "perfect links: no teammate flags");
    assert_eq!(play(&linked(&cfg)).0, all, "perfect links: every row is taught");
    let mut short = cfg.clone();
    short.env.comm.loss = 0.5;
    short.validate().unwrap();
    let (all, reach) = play(&short);
    assert!(reach.iter().any(|&f| f) && reach.iter().any(|&f| !f), "links that reach some teammates: {reach:?}");
    assert_ne!(play(&linked(&short)).0, all, "the cut rows are not taught");
}

/// A run with a teacher trains (the teacher a model of the run's own inputs, here a fresh
/// network; two threads give the one-thread run's bits), `λ` falls over `decay_steps`, and a
/// teacher or setting that cannot work is refused naming its key.
#[test]
fn a_run_with_a_teacher_trains_and_misfits_are_refused() {
    let _g = common::lock();
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = taught_student(dir.path());
    cfg.distill.weight = 2.0;
    cfg.distill.decay_steps = 10;
    cfg.validate().unwrap();
    assert_eq!(cfg.distill.weight_at(0), 2.0);
    assert_eq!(cfg.distill.weight_at(5), 1.0);
    assert_eq!(cfg.distill.weight_at(25), 0.0);
    let mut logs = Vec::new();
    for threads in [1, 2] {
        let mut a = common::args(common::write_config(dir.path(), &cfg), dir.path().join(format!("run{threads}")));
        a.threads = Some(threads);
        a.episodes = Some(2);
        firefront_learn::train(&a, &mut NoProgress).unwrap();
        let model = std::fs::read(dir.path().join(format!("run{threads}/model/model.safetensors"))).unwrap();
        logs.push(model);
    }
    assert_eq!(logs[0], logs[1], "the same model at one and two threads");
    // It learnt with the teacher: a learner stepped with it differs from one stepped without.
    let mut plain = cfg.clone();
    plain.distill = Default::default();
    assert_ne!(played(&cfg).states(), played(&plain).states(), "the teacher changes the update");

    let refused = |c: &TrainConfig, why: &str| {
        let e = c
            .validate()
            .err()
            .map(|e| e.to_string())
            .or_else(|| Learner::new(c, Device::Cpu).err().map(|e| e.to_string()));
        let e = e.unwrap_or_else(|| panic!("{why}: accepted"));
        assert!(e.contains("distill."), "{why}: {e}");
    };
    let with = |f: &dyn Fn(&mut TrainConfig)| {
        let mut c = cfg.clone();
        f(&mut c);
        c
    };
    refused(&with(&|c| c.distill.weight = -1.0), "a negative weight");
    refused(&with(&|c| c.distill.weight = f64::NAN), "a weight that is not a number");
    refused(&with(&|c| c.distill.teacher = Some(dir.path().join("nowhere"))), "a missing teacher");
    refused(&with(&|c| c.dqn.backend = Backend::Tch), "libtorch");
    refused(&with(&|c| c.method = Method::Indi), "INDI");
    refused(
        &with(&|c| {
            c.distill = Default::default();
            c.distill.linked_only = true;
        }),
        "linked_only without a teacher",
    );
    // A teacher of the other UAV type, and one of another observation.
    let mut mc = common::tiny_team(UavKind::MultiCopter, Method::Vdn, 2);
    mc.network.batch_norm = false;
    let mc_teacher = teacher_of(&mc, &dir.path().join("mc"));
    refused(&with(&|c| c.distill.teacher = Some(mc_teacher.clone())), "another UAV type");
    let mut wide = student();
    wide.env.observation.size += 2;
    let wide_teacher = teacher_of(&wide, &dir.path().join("wide"));
    refused(&with(&|c| c.distill.teacher = Some(wide_teacher.clone())), "another observation");
}

/// A teacher without the reached-teammate count teaches a run with it: its Q-values on the
/// run's rows are its own on those rows with the count left out; a teacher with it does not
/// teach a run without it.
#[test]
fn a_teacher_without_the_link_count_reads_the_rows_without_it() {
    let _g = common::lock();
    let dir = tempfile::tempdir().unwrap();
    let mut plain = student();
    plain.network.teammates = firefront_learn::config::Teammates::DeepSets;
    plain.seed = 4;
    let teacher = teacher_of(&plain, dir.path());
    let mut cfg = plain.clone();
    cfg.seed = 3;
    cfg.network.link_count_input = true;
    cfg.distill.teacher = Some(teacher.clone());
    cfg.validate().unwrap();
    let mut t = firefront_learn::distill::Teacher::load(&cfg).unwrap().unwrap();
    let (with, without) = (VectorInput::new(&cfg), VectorInput::new(&plain));
    assert_eq!(with.own_features(), without.own_features() + 1);
    // Two rows of one teammate block each: the count (here one teammate) after the own features.
    let model = NativeModel::load(&teacher).unwrap();
    let s = model.arch().shape;
    let rows = 2;
    let images: Vec<f32> = (0..rows * s.channels * s.size * s.size).map(|k| (k % 7) as f32 / 7.0).collect();
    let (own, block) = (without.own_features(), without.team_block());
    let bare: Vec<f32> = (0..rows * (own + block)).map(|k| (k % 5) as f32 / 5.0).collect();
    let mut counted = Vec::new();
    for row in bare.chunks_exact(own + block) {
        counted.extend_from_slice(&row[..own]);
        counted.push(1.0 / firefront_learn::net::features::LINK_COUNT_SCALE);
        counted.extend_from_slice(&row[own..]);
    }
    let want = model.q_values(0, &images, &bare, rows, &mut model.caches());
    assert_eq!(t.q_values(None, &images, &counted, rows), want);
    // The other way round is refused, naming the key.
    let counted_teacher = teacher_of(&cfg, &dir.path().join("counted"));
    let mut back = plain.clone();
    back.distill.teacher = Some(counted_teacher);
    let e = firefront_learn::distill::Teacher::load(&back).unwrap_err().to_string();
    assert!(e.contains("distill.teacher") && e.contains("vector input"), "{e}");
}

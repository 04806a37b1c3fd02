//! Training over a mixture of worlds (`train.scenarios`, [`firefront_learn::train::worlds`]):
//! episodes in several worlds, some restricting communication (SPEC §8) and some not, one
//! replay memory per team size; the run resumes exactly; its worlds are kept and cannot change;
//! bad mixtures are refused naming the key.

mod common;

use std::path::{Path, PathBuf};

use common::{args, assert_resume_exact, lock, tiny_team, write_config};

use firefront_learn::NoProgress;
use firefront_learn::config::{ScenarioShare, TrainConfig};
use firefront_learn::train::train_seed;
use firefront_learn::train::worlds::Worlds;
use firefront_sim::UavKind;

/// Writes the scenario `name.toml` with `text` into `dir`.
fn scenario(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// A VDN team of three multi-copters trained in four worlds: the config's own, short links
/// (§8) with noisy sensing, gusts with fire shifts drawn per episode, and UAVs launched from a
/// base and lost, with position error (SPEC §10).
fn mixture(dir: &Path) -> TrainConfig {
    let mut cfg = tiny_team(UavKind::MultiCopter, firefront_learn::Method::Vdn, 3);
    let nominal = scenario(dir, "nominal", "");
    let links = scenario(
        dir,
        "links",
        "[env.comm]\nrange = [4.0, 12.0]\nloss = 0.1\n[env.sensor]\ndetection = 0.9\nfalse_alarm = 0.01\n",
    );
    let gusts = scenario(dir, "gusts", "[env.uav]\naction_noise = [0.0, 0.2]\n[env.fire]\nignitions = [1, 2]\n");
    let field = scenario(
        dir,
        "field",
        "[env.start]\nmode = \"base\"\nlaunch_interval = [2, 6]\n[env.uav]\nloss_rate = 0.02\n[env.localisation]\nsigma = 1.0\n",
    );
    let share = |file: PathBuf, weight| ScenarioShare { file, weight };
    cfg.train.scenarios = vec![share(nominal, 1.0), share(links, 2.0), share(gusts, 1.0), share(field, 2.0)];
    cfg.validate().unwrap();
    cfg
}

#[test]
fn a_run_over_several_worlds_plays_them_all_and_resumes_exactly() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let cfg = mixture(dir.path());
    // The tiny run's six episodes play more than one world, restricted and not.
    let worlds = Worlds::of_run(&cfg, &dir.path().join("unused"), false).unwrap();
    assert_eq!(worlds.names, ["nominal", "links", "gusts", "field"]);
    assert!(worlds.restricts_any() && worlds.localises_any() && worlds.changes_any());
    let picked: Vec<usize> = (0..cfg.train.episodes).map(|e| worlds.pick(train_seed(cfg.seed, e))).collect();
    assert!(
        picked.contains(&1) && picked.contains(&3) && picked.iter().any(|&w| w != 1 && w != 3),
        "worlds of the six episodes: {picked:?}"
    );
    // Exact through a resume: the replay memory's frames of both kinds, the worlds' draws.
    let part = assert_resume_exact(&cfg, dir.path());
    let kept: Vec<String> = std::fs::read_dir(part.join("worlds"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(kept.len(), 4, "{kept:?}");
    assert!(kept.contains(&"01-links.toml".to_string()), "{kept:?}");

    // A world's file changed since: --resume refuses, naming it.
    std::fs::write(&cfg.train.scenarios[1].file, "[env.comm]\nrange = 30.0\n").unwrap();
    let mut r = args(write_config(dir.path(), &cfg), part.clone());
    r.resume = true;
    r.episodes = Some(7);
    let e = format!("{:#}", firefront_learn::train(&r, &mut NoProgress).unwrap_err());
    assert!(e.contains("links.toml") && e.contains("differs"), "{e}");
    // A changed list of worlds too.
    let mut fewer = cfg.clone();
    fewer.train.scenarios.pop();
    let mut r = args(write_config(dir.path(), &fewer), part);
    r.resume = true;
    let e = format!("{:#}", firefront_learn::train(&r, &mut NoProgress).unwrap_err());
    assert!(e.contains("train.scenarios"), "{e}");
}

#[test]
fn bad_mixtures_are_refused_naming_the_key() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let cfg = mixture(dir.path());
    let run = |cfg: &TrainConfig, scenario: Option<PathBuf>| -> String {
        let mut a = args(write_config(dir.path(), cfg), dir.path().join("run"));
        a.scenario = scenario;
        format!("{:#}", firefront_learn::train(&a, &mut NoProgress).unwrap_err())
    };
    let with = |file: PathBuf, weight: f64| {
        let mut c = cfg.clone();
        c.train.scenarios.push(ScenarioShare { file, weight });
        c
    };
    // A weight that is not positive.
    let e = run(&with(cfg.train.scenarios[0].file.clone(), 0.0), None);
    assert!(e.contains("train.scenarios") && e.contains("weight"), "{e}");
    // A missing file.
    let e = run(&with(dir.path().join("nowhere.toml"), 1.0), None);
    assert!(e.contains("nowhere.toml"), "{e}");
    // A world that changes what every world shares.
    let bigger = scenario(dir.path(), "bigger", "[env.uav]\nagents = 5\n");
    let e = run(&with(bigger, 1.0), None);
    assert!(e.contains("env.uav.agents"), "{e}");
    // A world the replay memory cannot store yet.
    let bayes = scenario(dir.path(), "bayes", "[env.sensor]\nbelief = \"bayes\"\n");
    let e = run(&with(bayes, 1.0), None);
    assert!(e.contains("sensor.belief"), "{e}");
    // UAVs coming and going, for a method that cannot leave the absent out of its mix.
    let mut msta = cfg.clone();
    msta.method = firefront_learn::Method::Msta;
    msta.env.uav.agents = 1;
    msta.train.eval_agents = 1;
    msta.train.scenarios.retain(|s| s.file.ends_with("nominal.toml"));
    let losses = scenario(dir.path(), "losses", "[env.uav]\nloss_rate = 0.01\n");
    msta.train.scenarios.push(ScenarioShare { file: losses, weight: 1.0 });
    let e = run(&msta, None);
    assert!(e.contains("uav.loss_rate") && e.contains("VDN and QMIX"), "{e}");
    // --scenario beside a mixture.
    let e = run(&cfg, Some(cfg.train.scenarios[1].file.clone()));
    assert!(e.contains("--scenario") && e.contains("train.scenarios"), "{e}");
    assert!(!dir.path().join("run").join("worlds").exists(), "nothing kept of a refused run");
}

#[test]
fn a_widening_schedule_starts_in_the_first_world_resumes_exactly_and_cannot_change() {
    let _g = lock();
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = mixture(dir.path());
    cfg.train.widen_episodes = 6;
    cfg.validate().unwrap();
    // Episode 0 plays the first world; the worlds of the episodes from 6 on are the mixture's.
    let worlds = Worlds::of_run(&cfg, &dir.path().join("unused"), false).unwrap();
    let seed = |e| train_seed(cfg.seed, e);
    assert_eq!(worlds.pick_at(seed(0), 0), 0);
    assert!((6..64).all(|e| worlds.pick_at(seed(e), e) == worlds.pick(seed(e))));
    // Exact through a resume inside the schedule (the tiny run's six episodes, resumed at four).
    let part = assert_resume_exact(&cfg, dir.path());
    // Another schedule on --resume: refused, naming the key.
    let mut other = cfg.clone();
    other.train.widen_episodes = 5;
    let mut r = args(write_config(dir.path(), &other), part);
    r.resume = true;
    r.episodes = Some(7);
    let e = format!("{:#}", firefront_learn::train(&r, &mut NoProgress).unwrap_err());
    assert!(e.contains("train.widen_episodes"), "{e}");
    // A schedule needs a mixture to widen.
    let mut single = cfg.clone();
    single.train.scenarios.truncate(1);
    let e = format!("{:#}", single.validate().unwrap_err());
    assert!(e.contains("train.widen_episodes") && e.contains("two worlds"), "{e}");
}

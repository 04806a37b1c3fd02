//! `--scenario` end to end (SPEC §10): eval in a scenario of the public suite and in one with
//! ranges, its false flags and name in the JSON, a scenario changing nothing when it overrides
//! nothing, errors naming the key, render in an uncertain world, and training refused where the
//! replay memory cannot rebuild frames yet.

use std::process::Command;

fn firefront(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_firefront")).args(args).output().expect("the binary runs")
}

fn repo(path: &str) -> String {
    format!("{}/../../{path}", env!("CARGO_MANIFEST_DIR"))
}

fn eval_json(extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["eval", "--policy", "heuristic", "--episodes", "3", "--threads", "1", "--json"];
    args.extend_from_slice(extra);
    let out = firefront(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn eval_in_scenarios_reports_false_flags_and_the_scenario() {
    let paper = eval_json(&[]);
    let nominal = eval_json(&["--scenario", &repo("scenarios/nominal.toml")]);
    assert_eq!(paper["scores"], nominal["scores"], "the nominal scenario is the paper's world");
    assert_eq!(nominal["scenario"], "nominal");
    assert!(paper.get("scenario").is_none());
    assert!(paper["false_flags"].as_array().unwrap().iter().all(|f| f.as_f64() == Some(0.0)));
    let sensing = eval_json(&["--scenario", &repo("scenarios/sensing.toml")]);
    assert!(sensing["false_flags_mean"].as_f64().unwrap() > 0.0, "false alarms flag cells that never burnt");
    assert_ne!(paper["scores"], sensing["scores"]);
}

/// Every scenario file the repository ships (the public suite, `train/`, `stress/`) loads, is
/// named by its file, and changes the world: only `nominal` plays the paper's episodes, so a
/// file whose keys were all misspelt into defaults would not pass unnoticed.
#[test]
fn every_shipped_scenario_loads_and_changes_the_world() {
    let paper = eval_json(&[]);
    let mut seen = 0;
    for dir in ["scenarios", "scenarios/train", "scenarios/stress"] {
        let mut files: Vec<_> = std::fs::read_dir(repo(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        assert!(!files.is_empty(), "no scenarios in {dir}");
        for file in files {
            let name = file.file_stem().unwrap().to_str().unwrap().to_string();
            let run = eval_json(&["--scenario", file.to_str().unwrap()]);
            assert_eq!(run["scenario"], name.as_str(), "{}", file.display());
            let same = run["scores"] == paper["scores"];
            assert_eq!(
                same,
                dir == "scenarios" && name == "nominal",
                "{}: the paper's episodes or not",
                file.display()
            );
            seen += 1;
        }
    }
    assert!(seen >= 30, "{seen} scenario files");
}

#[test]
fn ranges_are_drawn_per_episode_and_errors_name_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let ranged = dir.path().join("ranged.toml");
    std::fs::write(&ranged, "[env.uav]\naction_noise = [0.0, 0.5]\n[env.fire]\nignitions = [1, 3]\n").unwrap();
    let a = eval_json(&["--scenario", ranged.to_str().unwrap()]);
    let b = eval_json(&["--scenario", ranged.to_str().unwrap()]);
    assert_eq!(a["scores"], b["scores"], "a seed fixes its episode's draws");
    for (text, key) in [
        ("[env.sensor]\ndetection = [1.0, 0.5]\n", "sensor.detection"),
        ("[env.uav]\nagents = [2, 4]\n", "uav.agents"),
        ("[env.sensor]\nfalse_alarm = 1.5\n", "sensor.false_alarm"),
        ("[env.start]\nmode = \"base\"\nbase = [100, 0]\n", "start.base"),
        ("[env.sensor]\nnot_a_key = 1\n", "not_a_key"),
    ] {
        let bad = dir.path().join("bad.toml");
        std::fs::write(&bad, text).unwrap();
        let out = firefront(&["eval", "--episodes", "1", "--scenario", bad.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(key) && !err.contains("panicked"), "{text}: {err}");
    }
    let out = firefront(&["eval", "--episodes", "1", "--scenario", "/no/such/scenario.toml"]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("cannot read"));
}

#[test]
fn render_draws_an_uncertain_world_and_joint_refuses_losses() {
    let dir = tempfile::tempdir().unwrap();
    let gif = dir.path().join("field.gif");
    let out = firefront(&[
        "render",
        "--policy",
        "heuristic",
        "--scenario",
        &repo("scenarios/field.toml"),
        "--every",
        "80",
        "--out",
        gif.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(std::fs::metadata(&gif).unwrap().len() > 1000);
    let out = firefront(&[
        "eval",
        "--policy",
        &repo("models/joint-fixed-wing-cpu"),
        "--episodes",
        "1",
        "--scenario",
        &repo("scenarios/attrition.toml"),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("JOINT") && err.contains("uav.loss_rate"), "{err}");
}

#[test]
fn training_refuses_worlds_it_cannot_learn_in() {
    // The bayes rule (the replay memory stores belief bits, not log-odds), and UAVs that come
    // and go for a method that cannot leave the absent out of its mix (MSTA).
    let dir = tempfile::tempdir().unwrap();
    let bayes = dir.path().join("bayes.toml");
    std::fs::write(&bayes, "[env.sensor]\ndetection = 0.9\nbelief = \"bayes\"\n").unwrap();
    for (config, scenario, key) in [
        ("configs/qmix-fixed-wing-cpu.toml", bayes.to_str().unwrap().to_string(), "sensor.belief"),
        ("configs/msta-fixed-wing-cpu.toml", repo("scenarios/attrition.toml"), "uav.loss_rate"),
    ] {
        let out = firefront(&[
            "train",
            "--config",
            &repo(config),
            "--out",
            dir.path().join("run").to_str().unwrap(),
            "--quiet",
            "--scenario",
            &scenario,
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(key) && err.contains("not supported yet"), "{scenario}: {err}");
    }
}

/// `--belief` deploys a model with the team's belief rule (`act.belief`) whatever the world's
/// `sensor.belief`: under noisy sensing "bayes" and "last" give other episodes, and a model's own
/// `[act] belief` is its default; a built-in policy refuses it, naming where its rule is set.
#[test]
fn belief_deploys_a_model_with_the_teams_rule() {
    let dir = tempfile::tempdir().unwrap();
    let noisy = "[env.episode]\nlength = 60\n[env.sensor]\ndetection = 0.8\nfalse_alarm = 0.02\n";
    let last = dir.path().join("last.toml");
    let bayes = dir.path().join("bayes.toml");
    std::fs::write(&last, noisy).unwrap();
    std::fs::write(&bayes, format!("{noisy}belief = \"bayes\"\n")).unwrap();
    let model = repo("models/qmix-fixed-wing-cpu-general");
    let run = |scenario: &std::path::Path, extra: &[&str]| {
        let mut args = vec!["eval", "--policy", &model, "--episodes", "2", "--threads", "1", "--json", "--scenario"];
        args.push(scenario.to_str().unwrap());
        args.extend_from_slice(extra);
        let out = firefront(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()["scores"].clone()
    };
    let flown = run(&last, &["--belief", "bayes"]);
    assert_eq!(flown, run(&bayes, &["--belief", "bayes"]));
    // The shipped generalist's own rule is the Bayes rule ([act] belief).
    assert_eq!(flown, run(&last, &[]));
    let paper = run(&last, &["--belief", "last"]);
    assert_ne!(flown, paper);
    assert_eq!(run(&bayes, &["--belief", "last"]), paper);
    let out = firefront(&["eval", "--policy", "heuristic", "--episodes", "1", "--belief", "bayes"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("sensor.belief"), "{err}");
    let out = firefront(&["eval", "--policy", &model, "--episodes", "1", "--belief", "kalman"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("`last` or `bayes`"), "{err}");
}

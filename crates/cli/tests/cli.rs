//! End-to-end tests of the `firefront` binary: eval's table and JSON, render's GIFs, the
//! results page of `report` on a tiny config, and clear errors on bad input.

use std::path::{Path, PathBuf};
use std::process::Command;

fn firefront(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_firefront")).args(args).output().expect("the binary runs")
}

#[test]
fn a_closed_stdout_ends_eval_without_a_panic() {
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_firefront"))
        .args(["eval", "--policy", "still", "--episodes", "2", "--json", "--threads", "1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away before anything is printed, like `| head`
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn eval_json_has_the_documented_fields() {
    let out = firefront(&[
        "eval",
        "--policy",
        "heuristic",
        "--uav",
        "multi-copter",
        "--agents",
        "2",
        "--episodes",
        "4",
        "--first-seed",
        "5",
        "--json",
        "--threads",
        "2",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let scores = v["scores"].as_array().unwrap();
    assert_eq!(scores.len(), 4);
    assert!(scores.iter().all(|s| (0.0..=1.0).contains(&s.as_f64().unwrap())));
    for key in ["all", "best", "intermediate", "worst"] {
        assert!(v["summary"][key].is_number(), "summary.{key}");
    }
    assert_eq!(v["burning_mean"].as_array().unwrap().len(), 320);
    assert_eq!(v["missed_mean"].as_array().unwrap().len(), 320);
    assert!(v["env_steps_per_sec"].as_f64().unwrap() > 0.0);
    assert_eq!(v["seeds"][0], 5);
    // Mean of the scores is "all".
    let mean = scores.iter().map(|s| s.as_f64().unwrap()).sum::<f64>() / 4.0;
    assert!((mean - v["summary"]["all"].as_f64().unwrap()).abs() < 1e-12);
}

#[test]
fn eval_table() {
    let out = firefront(&["eval", "--policy", "random", "--episodes", "2", "--observe"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("All") && text.contains("Worst") && text.contains("score"), "{text}");
}

#[test]
fn bad_input_gives_clear_errors() {
    for (args, needle) in [
        (&["eval", "--policy", "nope"][..], "unknown policy `nope`"),
        (&["eval", "--agents", "0"][..], "uav.agents"),
        (&["eval", "--episodes", "0"][..], "--episodes"),
        (&["eval", "--uav", "helicopter"][..], "unknown UAV type"),
        (&["eval", "--env-config", "/nonexistent.toml"][..], "cannot read"),
    ] {
        let out = firefront(args);
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn render_writes_gifs() {
    let dir = std::env::temp_dir().join(format!("firefront-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let episode = dir.join("episode.gif");
    let fire = dir.join("fire.gif");
    let out =
        firefront(&["render", "--seed", "3", "--every", "40", "--scale", "1", "--out", episode.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = firefront(&["render", "--fire-only", "--no-wind", "--scale", "1", "--out", fire.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in [&episode, &fire] {
        let bytes = std::fs::read(f).unwrap();
        assert!(bytes.starts_with(b"GIF89a"), "{}", f.display());
        // A title bar above and a legend below the 100-cell panels.
        let (w, h) = (u16::from_le_bytes([bytes[6], bytes[7]]), u16::from_le_bytes([bytes[8], bytes[9]]));
        assert!(h > 120 && w >= 100, "{w} × {h}");
    }
    // Deterministic frames; --every keeps fewer of them.
    let again = dir.join("again.gif");
    let out = firefront(&["render", "--seed", "3", "--every", "40", "--scale", "1", "--out", again.to_str().unwrap()]);
    assert!(out.status.success());
    assert_eq!(std::fs::read(&episode).unwrap(), std::fs::read(&again).unwrap());
    assert!(String::from_utf8_lossy(&out.stdout).contains("(9 frames)"), "{}", String::from_utf8_lossy(&out.stdout));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn eval_compare_prints_the_heuristic_the_oracle_and_the_paper() {
    let out = firefront(&["eval", "--policy", "random", "--episodes", "2", "--compare"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("heuristic") && text.contains("paper MSTA") && text.contains("paper JOINT"), "{text}");
    assert!(text.lines().any(|l| l.trim_start().starts_with("oracle ")), "{text}");
}

#[test]
fn spreading_is_a_deployment_choice_on_the_command_line() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    // Two shipped models with one network: `-spread`'s config adds `[act] spread = 10`.
    let (argmax, spreading) =
        (models.join("vdn-multi-copter-cpu-sets"), models.join("vdn-multi-copter-cpu-sets-spread"));
    let eval = |model: &Path, extra: &[&str]| {
        let mut args = vec!["eval", "--policy", model.to_str().unwrap(), "--agents", "5", "--episodes", "1"];
        args.extend_from_slice(&["--first-seed", "7", "--threads", "1", "--json"]);
        args.extend_from_slice(extra);
        let out = firefront(&args);
        assert!(out.status.success(), "{extra:?}: {}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        (v["scores"].clone(), v["spread"].clone())
    };
    let (plain, none) = eval(&argmax, &[]);
    let (spread, ten) = eval(&spreading, &[]);
    assert_ne!(plain, spread, "spreading changes the episodes");
    assert_eq!((none, ten), (serde_json::Value::Null, serde_json::json!(10)));
    assert_eq!(eval(&argmax, &["--spread", "10"]), (spread, serde_json::json!(10)));
    assert_eq!(eval(&spreading, &["--no-spread"]), (plain, serde_json::Value::Null));
    for (args, needle) in [
        (&["eval", "--policy", "heuristic", "--spread", "3"][..], "apply to a trained model"),
        (&["eval", "--policy", spreading.to_str().unwrap(), "--spread", "2000"][..], "act.spread"),
        (&["eval", "--policy", spreading.to_str().unwrap(), "--spread", "3", "--no-spread"][..], "cannot be used with"),
        (&["render", "--fire-only", "--spread", "3", "--out", "/tmp/x.gif"][..], "--fire-only draws no UAVs"),
    ] {
        let out = firefront(args);
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

fn shipped_model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/msta-fixed-wing-cpu-nstep5")
}

/// The series listed in a figure's `<desc>`.
fn series(svg: &str) -> Vec<String> {
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "not an SVG document");
    let desc = svg.split("<desc>series:\n").nth(1).expect("a <desc>").split("</desc>").next().unwrap();
    desc.lines().map(str::to_string).collect()
}

#[test]
fn report_on_a_tiny_config() {
    let dir = std::env::temp_dir().join(format!("firefront-report-test-{}", std::process::id()));
    let models = dir.join("models");
    std::fs::create_dir_all(models.join("msta-a")).unwrap();
    for f in ["config.toml", "model.safetensors", "train.csv"] {
        std::fs::copy(shipped_model().join(f), models.join("msta-a").join(f)).unwrap();
    }
    // The same network as if trained with another seed in a shorter run on the native backend
    // and two threads, its config written by a later version (a section of defaults added): a
    // training-seed row all the same.
    std::fs::create_dir_all(models.join("msta-b")).unwrap();
    let cfg = std::fs::read_to_string(shipped_model().join("config.toml")).unwrap();
    std::fs::write(
        models.join("msta-b/config.toml"),
        cfg.replace("seed = 1\n", "seed = 7\n")
            .replace("episodes = 2400", "episodes = 1200")
            .replace("threads = 1\n", "threads = 2\n")
            .replace("backend = \"tch\"", "backend = \"native\"")
            + "\n[mixer]\nembed = 32\n",
    )
    .unwrap();
    for f in ["model.safetensors", "train.csv"] {
        std::fs::copy(shipped_model().join(f), models.join("msta-b").join(f)).unwrap();
    }
    // A model that cannot be loaded gets no row, and the report goes on.
    std::fs::create_dir_all(models.join("indi-broken")).unwrap();
    std::fs::write(
        models.join("indi-broken/config.toml"),
        "method = \"indi\"\n[env.uav]\nkind = \"fixed-wing\"\nagents = 3\n",
    )
    .unwrap();
    std::fs::write(models.join("indi-broken/model.safetensors"), b"not a network").unwrap();
    // The same network as if trained under restricted communication (SPEC §8): Fig. 8's, not
    // Figs. 6 and 7's, and evaluated under perfect communication in Table 5 all the same.
    std::fs::create_dir_all(models.join("msta-r")).unwrap();
    std::fs::write(models.join("msta-r/config.toml"), format!("{cfg}\n[env.comm]\nrange = 10\n")).unwrap();
    for f in ["model.safetensors", "train.csv"] {
        std::fs::copy(shipped_model().join(f), models.join("msta-r").join(f)).unwrap();
    }
    // The same network deployed with spreading (act.spread): its own row and Fig. 7 point, but
    // its log is msta-a's run, drawn once in Fig. 5.
    std::fs::create_dir_all(models.join("msta-s")).unwrap();
    std::fs::write(models.join("msta-s/config.toml"), format!("{cfg}\n[act]\nspread = 10\n")).unwrap();
    for f in ["model.safetensors", "train.csv"] {
        std::fs::copy(shipped_model().join(f), models.join("msta-s").join(f)).unwrap();
    }
    let out_md = dir.join("out/results.md");
    let args = [
        "report",
        "--models",
        models.to_str().unwrap(),
        "--seeds",
        "2",
        "--out",
        out_md.to_str().unwrap(),
        "--uav",
        "fixed-wing",
        "--team-sizes",
        "1,3",
        "--resamples",
        "200",
        "--comm-ranges",
        "inf,10",
        "--comm-losses",
        "0,0.5",
        "--quiet",
    ];
    let out = firefront(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let md = std::fs::read_to_string(&out_md).unwrap();
    for needle in [
        "## Table 5: 3 UAVs",
        "### fixed-wing",
        "| MSTA | `",
        "| heuristic | `heuristic` |",
        "0.23 / 0.15 / 0.23 / 0.32",
        "| JOINT | no model yet |",
        "## Figure 5",
        "## Figure 6",
        "## Figure 7",
        "## Commands",
        "firefront eval --policy heuristic --uav fixed-wing --agents 3 --episodes 2 --first-seed 1000000000",
        "## Not evaluated",
        "indi-broken",
        "results/fig7-fixed-wing.svg",
        "mean ± s.d. over 2 training seeds: `msta-a` (seed 1), `msta-b` (seed 7)",
        "core-hours (2400 / 2400 episodes)",
        "## Figure 8 (ours): restricted communication, 3 UAVs",
        "results/fig8-fixed-wing.svg",
        "| 10 | 0.5 | ",
        "firefront eval --policy heuristic --uav fixed-wing --agents 3 --comm-range 10 --comm-loss 0.5 --episodes 2",
        "msta-r --agents 3 --episodes 2",
        "msta-r`, trained under restricted communication (Fig. 8), here under perfect communication |",
        "msta-r --agents 3 --comm-range 10 --comm-loss 0 --episodes 2",
        "--comm-ranges inf,10 --resamples 200`",
    ] {
        assert!(md.contains(needle), "missing `{needle}` in:\n{md}");
    }
    let figures = dir.join("out/results");
    let fig = |name: &str| std::fs::read_to_string(figures.join(name)).unwrap();
    // Fig. 5: one panel per method; the two seeds of one config as one mean curve (with its
    // band), the restricted-trained one on its own, then the three reference lines.
    let fig5 = series(&fig("fig5-fixed-wing.svg"));
    assert_eq!(fig5.len(), 5, "{fig5:?}");
    assert!(fig5[0].starts_with("msta-a, msta-b: mean of 2 seeds"), "{fig5:?}");
    assert_eq!(fig5[1], "msta-r (3 UAVs)");
    assert!(!fig5.iter().any(|s| s.contains("msta-s")) && !md.contains("| `msta-s` |"), "{fig5:?}");
    assert_eq!(series(&fig("fig6-fixed-wing.svg")), vec!["MSTA msta-a", "MSTA msta-s", "heuristic"]);
    assert_eq!(series(&fig("fig7-fixed-wing.svg")), vec!["MSTA msta-a", "MSTA msta-s", "heuristic"]);
    // Fig. 8: the heuristic, MSTA and the restricted-trained model, each at both losses, in
    // both panels (All, own-map fire miss).
    let lines: Vec<String> = ["heuristic", "MSTA msta-a", "MSTA msta-r"]
        .iter()
        .flat_map(|w| [format!("{w}, loss 0")])
        .chain(["heuristic", "MSTA msta-a", "MSTA msta-r"].iter().map(|w| format!("{w}, loss 0.5")))
        .collect();
    assert_eq!(series(&fig("fig8-fixed-wing.svg")), [lines.clone(), lines].concat());
    // Twice: the same bytes.
    let first: Vec<Vec<u8>> =
        ["results.md", "results/fig5-fixed-wing.svg", "results/fig6-fixed-wing.svg", "results/fig8-fixed-wing.svg"]
            .iter()
            .map(|f| std::fs::read(dir.join("out").join(f)).unwrap())
            .collect();
    let out = firefront(&args);
    assert!(out.status.success());
    for (k, f) in
        ["results.md", "results/fig5-fixed-wing.svg", "results/fig6-fixed-wing.svg", "results/fig8-fixed-wing.svg"]
            .iter()
            .enumerate()
    {
        assert_eq!(first[k], std::fs::read(dir.join("out").join(f)).unwrap(), "{f} differs between two runs");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn plot_draws_the_learning_curve() {
    let dir = std::env::temp_dir().join(format!("firefront-plot-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("curve.svg");
    let log = shipped_model().join("train.csv");
    let out = firefront(&[
        "plot",
        "--log",
        log.to_str().unwrap(),
        "--out",
        svg.to_str().unwrap(),
        "--reference",
        "heuristic=0.215",
        "--title",
        "t",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = series(&std::fs::read_to_string(&svg).unwrap());
    assert_eq!(s.len(), 4, "{s:?}"); // training score, moving average, validation, one reference
    std::fs::remove_dir_all(&dir).ok();
}

/// Palette indices of every frame of a GIF.
fn gif_frames(path: &Path) -> Vec<Vec<u8>> {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut dec = opts.read_info(std::fs::File::open(path).unwrap()).unwrap();
    let mut frames = Vec::new();
    while let Some(f) = dec.read_next_frame().unwrap() {
        frames.push(f.buffer.to_vec());
    }
    frames
}

#[test]
fn restricted_communication_on_the_command_line() {
    let json = |extra: &[&str]| {
        let mut args = vec!["eval", "--policy", "heuristic", "--episodes", "3", "--json", "--threads", "2"];
        args.extend_from_slice(extra);
        let out = firefront(&args);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    // Perfect communication: the own-map score is the score.
    let full = json(&[]);
    assert_eq!(full["own_scores"], full["scores"]);
    assert_eq!(full["comm"]["range"], "inf");
    let cut = json(&["--comm-range", "15", "--comm-loss", "0.2", "--no-relay"]);
    assert_eq!((cut["comm"]["range"].as_f64(), cut["comm"]["relay"].as_bool()), (Some(15.0), Some(false)));
    let (own, team) = (cut["own_summary"]["all"].as_f64().unwrap(), cut["summary"]["all"].as_f64().unwrap());
    assert!(own > team, "own-map {own} vs team {team}");
    let table = firefront(&["eval", "--episodes", "2", "--comm-range", "15"]);
    let text = String::from_utf8(table.stdout).unwrap();
    assert!(text.contains("own-map") && text.contains("comm range 15"), "{text}");

    // Render: the links in their own colour, and one UAV's map.
    let dir = std::env::temp_dir().join(format!("firefront-cli-comm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (linked, plain) = (dir.join("linked.gif"), dir.join("plain.gif"));
    let args = ["render", "--seed", "3", "--every", "40", "--scale", "1", "--uav", "multi-copter"];
    let out =
        firefront(&[&args[..], &["--comm-range", "40", "--map", "uav:1", "--out", linked.to_str().unwrap()]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("own-map"));
    let out = firefront(&[&args[..], &["--out", plain.to_str().unwrap()]].concat());
    assert!(out.status.success());
    const LINK: u8 = 32;
    assert!(gif_frames(&linked).iter().any(|f| f.contains(&LINK)), "no link drawn");
    assert!(gif_frames(&plain).iter().all(|f| !f.contains(&LINK)));
    std::fs::remove_dir_all(&dir).ok();

    let out_dir = std::env::temp_dir().join(format!("firefront-cli-comm-train-{}", std::process::id()));
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/msta-fixed-wing-cpu.toml");
    for (args, needle) in [
        (&["eval", "--comm-loss", "1"][..], "comm.loss"),
        (&["eval", "--comm-range=-3"][..], "comm.range"),
        (&["render", "--map", "uav:x", "--out", "/tmp/x.gif"][..], "uav:K"),
        (&["render", "--map", "uav:1", "--out", "/tmp/x.gif"][..], "perfect communication"),
        (&["render", "--map", "uav:3", "--comm-range", "5", "--out", "/tmp/x.gif"][..], "UAVs 0..3"),
        (
            &["train", "--config", config.to_str().unwrap(), "--out", out_dir.to_str().unwrap(), "--comm-loss", "1"][..],
            "comm.loss",
        ),
    ] {
        let out = firefront(args);
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    assert!(!out_dir.exists(), "a refused run writes nothing");
}

#[test]
fn ensemble_writes_a_model_that_eval_runs() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    let (one, two) = (
        models.join("vdn-multi-copter-cpu-sets-spread-msta-demo"),
        models.join("vdn-multi-copter-cpu-sets-spread-msta-demo-seed2"),
    );
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("both");
    let (o, a, b) = (out.to_str().unwrap(), one.to_str().unwrap(), two.to_str().unwrap());
    let run = firefront(&["ensemble", "--out", o, a, b]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let eval = firefront(&["eval", "--policy", o, "--agents", "2", "--episodes", "1", "--threads", "1", "--json"]);
    assert!(eval.status.success(), "{}", String::from_utf8_lossy(&eval.stderr));
    let v: serde_json::Value = serde_json::from_slice(&eval.stdout).unwrap();
    assert_eq!(v["policy"], "vdn:both");
    for (args, needle) in [
        (&["ensemble", "--out", o, a, b][..], "exists"),
        (&["ensemble", "--out", "/tmp/firefront-never", a][..], "2 values required"),
        (&["export", "--onnx", "/tmp/firefront-never.onnx", "--policy", o][..], "export one member"),
    ] {
        let out = firefront(args);
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

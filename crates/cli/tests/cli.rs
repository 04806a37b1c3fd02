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
    assert!(v.get("heuristic_summary").is_none() && v.get("oracle_summary").is_none(), "only with --compare");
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
    // A network whose config has a key this binary does not know (a later binary's): skipped
    // once with the key named, not a row of failed cells.
    std::fs::create_dir_all(models.join("msta-later")).unwrap();
    std::fs::write(models.join("msta-later/config.toml"), format!("later_key = 1\n{cfg}")).unwrap();
    std::fs::copy(shipped_model().join("model.safetensors"), models.join("msta-later/model.safetensors")).unwrap();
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
    // The Robustness section on two tiny scenarios (short episodes) at 3 UAVs.
    std::fs::create_dir_all(dir.join("scenarios")).unwrap();
    std::fs::write(dir.join("scenarios/calm.toml"), "[env.episode]\nlength = 60\n").unwrap();
    std::fs::write(dir.join("scenarios/noisy.toml"), "[env.episode]\nlength = 60\n[env.sensor]\ndetection = 0.9\n")
        .unwrap();
    let scenarios = dir.join("scenarios");
    let cache = dir.join("cache");
    let args = [
        "report",
        "--cache",
        cache.to_str().unwrap(),
        "--scenarios",
        scenarios.to_str().unwrap(),
        "--suite-agents",
        "3",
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
        "--comm-ranges inf,10 --scenarios ",
        "--suite-agents 3 --resamples 200`",
        "## Robustness (SPEC §10): the scenario suite",
        "### 3 fixed-wing UAVs",
        "![ratio to the heuristic](results/robustness-fixed-wing-3.svg)",
        "| msta-a | ",
        "| msta-r | ",
        "| oracle (reference) | ",
        "| heuristic (denominator) | ",
        "- Across the suite: `",
        "- `calm`: `",
        "- note: skipped, cannot be read: ",
        "msta-later",
        "later_key",
        "Reproduce: `firefront suite --uav fixed-wing --agents 3 --episodes 2 --scenarios ",
    ] {
        assert!(md.contains(needle), "missing `{needle}` in:\n{md}");
    }
    let figures = dir.join("out/results");
    let fig = |name: &str| std::fs::read_to_string(figures.join(name)).unwrap();
    // The Robustness heat map: every model of the type (the unreadable one skipped), then the
    // oracle, over both scenarios and the geometric mean.
    let heat = fig("robustness-fixed-wing-3.svg");
    let cells = heat.split("<desc>cells:\n").nth(1).unwrap().split("</desc>").next().unwrap();
    let rows: Vec<&str> = cells.lines().map(|l| l.split(" | ").next().unwrap()).step_by(3).collect();
    assert_eq!(rows, ["msta-a", "msta-b", "msta-r", "msta-s", "oracle (reference)"], "{cells}");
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
    let files = [
        "results.md",
        "results/fig5-fixed-wing.svg",
        "results/fig6-fixed-wing.svg",
        "results/fig8-fixed-wing.svg",
        "results/robustness-fixed-wing-3.svg",
    ];
    let first: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(dir.join("out").join(f)).unwrap()).collect();
    // Every evaluation was kept in the cache; the second run reads them all (no entry is written
    // again) and the third, with --no-cache, evaluates afresh: the same bytes each time.
    let entries = || {
        let mut e: Vec<_> = std::fs::read_dir(&cache)
            .unwrap()
            .map(|e| e.unwrap())
            .map(|e| (e.file_name(), e.metadata().unwrap().modified().unwrap()))
            .collect();
        e.sort();
        e
    };
    let kept = entries();
    assert!(kept.len() > 20, "{} cache entries", kept.len());
    let no_cache: Vec<&str> =
        args.iter().copied().filter(|a| *a != "--cache" && *a != cache.to_str().unwrap()).collect();
    for run in [args.to_vec(), [no_cache, vec!["--no-cache"]].concat()] {
        let out = firefront(&run);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        for (k, f) in files.iter().enumerate() {
            assert_eq!(first[k], std::fs::read(dir.join("out").join(f)).unwrap(), "{f} differs between two runs");
        }
        assert_eq!(entries(), kept, "the cache changed");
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
    // --average: one network, which exports as any other.
    let soup = dir.path().join("soup");
    let s = soup.to_str().unwrap();
    let run = firefront(&["ensemble", "--average", "--out", s, a, b]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(String::from_utf8_lossy(&run.stderr).contains("one network, the mean of 2 members"));
    let named = firefront_learn::model::average_members(&soup).unwrap().unwrap();
    let canonical = |p: &Path| std::fs::canonicalize(p).unwrap();
    let found: Vec<PathBuf> = named.iter().map(|m| canonical(&soup.join(m))).collect();
    assert_eq!(
        found,
        [canonical(&one), canonical(&two)],
        "average.toml names the members from its directory: {named:?}"
    );
    assert!(named.iter().all(|m| m.starts_with("../")), "{named:?}");
    let staged = std::fs::read_dir(dir.path())
        .unwrap()
        .filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().contains("staging"));
    assert_eq!(staged.count(), 0, "the staging directory took --out's name");
    let onnx = dir.path().join("soup.onnx");
    let export = firefront(&["export", "--onnx", onnx.to_str().unwrap(), "--policy", s]);
    assert!(export.status.success(), "{}", String::from_utf8_lossy(&export.stderr));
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

/// Two tiny scenario files (short episodes) in a fresh directory: `a` (the paper's world) and
/// `b` (noisy sensing).
fn tiny_scenarios(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("firefront-suite-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("scenarios")).unwrap();
    let short = "[env.episode]\nlength = 60\n";
    std::fs::write(dir.join("scenarios/a.toml"), short).unwrap();
    std::fs::write(
        dir.join("scenarios/b.toml"),
        format!("description = \"noisy\"\n{short}[env.sensor]\ndetection = 0.9\n"),
    )
    .unwrap();
    dir
}

#[test]
fn suite_writes_the_table_the_json_and_the_heat_map() {
    let dir = tiny_scenarios("run");
    let (scenarios, out_dir, md) = (dir.join("scenarios"), dir.join("figures"), dir.join("robustness.md"));
    let common = [
        "suite",
        "--policies",
        "heuristic,random",
        "--scenarios",
        scenarios.to_str().unwrap(),
        "--episodes",
        "4",
        "--resamples",
        "300",
        "--threads",
        "2",
        "--quiet",
    ];
    let out = firefront(&[&common[..], &["--json"]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = v["scenarios"].as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["a", "b"]);
    let suite = &v["suites"][0];
    assert_eq!((suite["uav"].as_str(), suite["agents"].as_u64()), (Some("fixed-wing"), Some(3)));
    let rows = suite["rows"].as_array().unwrap();
    let row_names: Vec<&str> = rows.iter().map(|r| r["name"].as_str().unwrap()).collect();
    assert_eq!(row_names, ["heuristic", "random", "oracle"]);
    assert_eq!(rows.iter().map(|r| r["reference"].as_bool().unwrap()).collect::<Vec<_>>(), [false, false, true]);
    // The heuristic against itself: exactly 1, interval [1, 1], in every scenario and overall.
    for c in rows[0]["cells"].as_array().unwrap() {
        assert_eq!(c["ratio"].as_f64(), Some(1.0), "{c}");
        assert_eq!(c["ratio_interval"], serde_json::json!([1.0, 1.0]), "{c}");
    }
    assert_eq!(rows[0]["overall"]["geomean_ratio"].as_f64(), Some(1.0));
    assert_eq!(rows[0]["overall"]["geomean_interval"], serde_json::json!([1.0, 1.0]));
    // Every cell is consistent: ratio = All / the heuristic's All on the same seeds, inside its
    // interval; the heuristic's All is the suite's; the gap closed is (H − P) / (H − O) (to the
    // last bits: serde_json's parser may round a decimal differently from the exact value).
    for (r, row) in rows.iter().enumerate() {
        for (k, c) in row["cells"].as_array().unwrap().iter().enumerate() {
            let f = |key: &str| c[key].as_f64().unwrap();
            assert!((f("ratio") - f("all") / f("heuristic_all")).abs() < 1e-12, "{c}");
            assert_eq!(f("heuristic_all"), suite["heuristic"][k][0].as_f64().unwrap());
            let (lo, hi) = (c["ratio_interval"][0].as_f64().unwrap(), c["ratio_interval"][1].as_f64().unwrap());
            assert!(lo <= f("ratio") && f("ratio") <= hi, "row {r}: {c}");
            let o = rows[2]["cells"][k]["all"].as_f64().unwrap();
            match c["gap_closed"].as_f64() {
                Some(g) => assert!((g - (f("heuristic_all") - f("all")) / (f("heuristic_all") - o)).abs() < 1e-12),
                None => assert!(o >= f("heuristic_all"), "the gap is left empty only where the oracle does not win"),
            }
        }
        let o = &row["overall"];
        let worst = row["cells"].as_array().unwrap().iter().map(|c| c["ratio"].as_f64().unwrap()).fold(0.0, f64::max);
        assert_eq!(o["worst_ratio"].as_f64(), Some(worst));
        let (lo, hi) = (o["geomean_interval"][0].as_f64().unwrap(), o["geomean_interval"][1].as_f64().unwrap());
        assert!(lo <= o["geomean_ratio"].as_f64().unwrap() && o["geomean_ratio"].as_f64().unwrap() <= hi, "{o}");
    }
    // The table and the figure, and the Markdown section linking it.
    let args = [&common[..], &["--out", out_dir.to_str().unwrap(), "--markdown", md.to_str().unwrap()]].concat();
    let out = firefront(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in ["suite: 3 fixed-wing UAV(s), 4 episode(s)", "All (mean score", "Ratio to the heuristic", "geo. mean"]
    {
        assert!(text.contains(needle), "missing `{needle}` in:\n{text}");
    }
    assert!(text.lines().any(|l| l.starts_with("heuristic ") && l.contains("1.000 [1.000, 1.000]")), "{text}");
    assert!(text.lines().any(|l| l.starts_with("oracle (reference)")), "{text}");
    let svg = std::fs::read_to_string(out_dir.join("robustness-fixed-wing-3.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    let cells = svg.split("<desc>cells:\n").nth(1).unwrap().split("</desc>").next().unwrap();
    let cells: Vec<&str> = cells.lines().collect();
    assert_eq!(cells.len(), 3 * 3, "3 rows × (2 scenarios + the geometric mean): {cells:?}");
    assert_eq!(&cells[..3], ["heuristic | a | 1.00", "heuristic | b | 1.00", "heuristic | geo. mean | 1.00"]);
    assert!(cells[6].starts_with("oracle (reference) | a | "), "{cells:?}");
    let page = std::fs::read_to_string(&md).unwrap();
    assert!(page.contains("![ratio to the heuristic](figures/robustness-fixed-wing-3.svg)"), "{page}");
    assert!(page.contains("| heuristic | 1.000 [1.000, 1.000] | 1.000 [1.000, 1.000] |"), "{page}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn suite_skips_a_model_that_cannot_serve_and_refuses_one_named() {
    let dir = tiny_scenarios("skip");
    let models = dir.join("models");
    let joint = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/joint-fixed-wing-cpu");
    std::fs::create_dir_all(models.join("joint")).unwrap();
    for f in ["config.toml", "model.safetensors"] {
        std::fs::copy(joint.join(f), models.join("joint").join(f)).unwrap();
    }
    let scenarios = dir.join("scenarios/a.toml");
    let base = ["suite", "--scenarios", scenarios.to_str().unwrap(), "--episodes", "2", "--resamples", "50", "--quiet"];
    // By default: skipped with a note at 2 UAVs (JOINT serves only the team it was trained with).
    let out = firefront(&[&base[..], &["--models", models.to_str().unwrap(), "--agents", "2", "--json"]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let notes = v["suites"][0]["notes"].to_string();
    assert!(notes.contains("`joint` skipped: serves only 3 UAVs"), "{notes}");
    assert_eq!(v["suites"][0]["rows"].as_array().unwrap().len(), 1, "the oracle's row only");
    // Named explicitly: an error.
    let named = models.join("joint");
    let out = firefront(&[&base[..], &["--policies", named.to_str().unwrap(), "--agents", "2"]].concat());
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot serve any suite asked for"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn suite_bad_input_gives_clear_errors() {
    let dir = tiny_scenarios("bad");
    std::fs::write(dir.join("scenarios/typo.toml"), "[env.sensor]\ndetektion = 0.9\n").unwrap();
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    // A model whose config has a key this binary does not know (a later binary's, or a typo).
    std::fs::create_dir_all(dir.join("later")).unwrap();
    std::fs::write(dir.join("later/config.toml"), "[train]\nwiden_faster = 3\n").unwrap();
    let path = |p: &str| dir.join(p).to_str().unwrap().to_string();
    let cases = [
        (vec!["--scenarios".to_string(), path("missing.toml")], "no scenario file or directory".to_string()),
        (vec!["--scenarios".into(), path("empty")], "no scenario files (*.toml)".into()),
        (vec!["--scenarios".into(), path("scenarios/typo.toml")], "invalid scenario file".into()),
        (
            vec!["--scenarios".into(), path("scenarios/a.toml"), "--policies".into(), "nope".into()],
            "unknown policy `nope`".into(),
        ),
        (
            vec!["--scenarios".into(), path("scenarios/a.toml"), "--policies".into(), path("later")],
            "widen_faster".into(),
        ),
        (vec!["--scenarios".into(), path("scenarios/a.toml"), "--episodes".into(), "0".into()], "--episodes".into()),
        (vec!["--scenarios".into(), path("scenarios/a.toml"), "--agents".into(), "0".into()], "--agents".into()),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["suite".to_string(), "--quiet".into(), "--policies".into(), "heuristic".into()];
        args.extend(extra.iter().cloned());
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = firefront(&args);
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&needle) && !err.contains("panicked"), "{args:?}: {err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_oracle_beats_the_heuristic_at_nominal_with_multi_copters() {
    // Measured (2026-12-22, 50 test seeds, 3 UAVs): multi-copter oracle 0.153 against the
    // heuristic's 0.205; fixed-wing 0.216 against 0.214 (no better: a fixed-wing cannot hover
    // over the front it knows). This test checks the multi-copter's on 12 seeds.
    let nominal = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/nominal.toml");
    let out = firefront(&[
        "eval",
        "--policy",
        "oracle",
        "--uav",
        "multi-copter",
        "--scenario",
        nominal.to_str().unwrap(),
        "--episodes",
        "12",
        "--compare",
        "--json",
        "--threads",
        "2",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let (oracle, heuristic) = (v["summary"]["all"].as_f64().unwrap(), v["heuristic_summary"]["all"].as_f64().unwrap());
    assert_eq!(v["oracle_summary"], v["summary"], "--compare's oracle row is `--policy oracle`");
    assert!(oracle <= heuristic, "oracle {oracle} against the heuristic's {heuristic}");
}

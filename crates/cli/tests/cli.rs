//! End-to-end tests of the `firefront` binary: eval's table and JSON, render's GIFs, and clear
//! errors on bad input.

use std::process::Command;

fn firefront(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_firefront")).args(args).output().expect("the binary runs")
}

#[test]
fn eval_json_has_the_documented_fields() {
    let out = firefront(&["eval", "--policy", "heuristic", "--uav", "multi-copter", "--agents", "2", "--episodes", "4", "--first-seed", "5", "--json", "--threads", "2"]);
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
    let out = firefront(&["render", "--seed", "3", "--every", "40", "--scale", "1", "--out", episode.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = firefront(&["render", "--fire-only", "--no-wind", "--scale", "1", "--out", fire.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in [&episode, &fire] {
        let bytes = std::fs::read(f).unwrap();
        assert!(bytes.starts_with(b"GIF89a"), "{}", f.display());
    }
    std::fs::remove_dir_all(&dir).ok();
}

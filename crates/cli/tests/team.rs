//! The `firefront` binary with a team model: `train` a tiny JOINT team, then `eval` it with its
//! own team size (the default for a team model) and refuse another one with a clear error.

use std::process::Command;

fn firefront(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_firefront")).args(args).output().expect("the binary runs")
}

const TINY_JOINT: &str = r#"
method = "joint"
seed = 2
[env.uav]
kind = "fixed-wing"
agents = 3
[env.episode]
length = 30
[env.observation]
size = 8
scales = [4]
[network]
conv_channels = [4, 4]
head_layers = [16]
vector_layers = [8]
[dqn]
batch_size = 8
learning_starts = 20
replay_ratio = 0.5
target_update_every = 10
[exploration]
hold_frames = 10
mid_frames = 40
end_frames = 60
[replay]
capacity = 500
keyframe_every = 8
[train]
episodes = 3
eval_every = 3
eval_episodes = 1
eval_agents = 3
checkpoint_every = 3
threads = 1
"#;

#[test]
fn a_joint_model_serves_only_its_team_size() {
    let dir = std::env::temp_dir().join(format!("firefront-cli-team-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("joint.toml");
    std::fs::write(&config, TINY_JOINT).unwrap();
    let run = dir.join("run");
    let out = firefront(&["train", "--config", config.to_str().unwrap(), "--out", run.to_str().unwrap(), "--quiet"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let model = run.join("model");
    let model = model.to_str().unwrap();
    let out = firefront(&["eval", "--policy", model, "--episodes", "2", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["agents"], 3, "a team model is evaluated with its own team by default");
    let out = firefront(&["eval", "--policy", model, "--agents", "2", "--episodes", "2"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("team of 3") && err.contains("not 2"), "{err}");
    // JOINT's joint argmax is one decision: no spreading to deploy.
    let out = firefront(&["eval", "--policy", model, "--spread", "5", "--episodes", "2"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("act.spread") && err.contains("JOINT"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

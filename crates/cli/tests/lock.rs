//! End-to-end tests of the run directory's single-writer lock (crates/learn/src/train/lock.rs) through
//! the `firefront` binary: two `firefront train` started together on one `--out` (one proceeds,
//! the other is refused naming the lock and its holder), and a run killed with SIGKILL whose
//! stale `.lock` does not block `--resume`.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use firefront_learn::presets;
use firefront_sim::UavKind;

/// The tiny preset with `episodes` episodes, no validation, checkpointed after every episode.
fn tiny_config(dir: &Path, episodes: u64) -> PathBuf {
    let mut c = presets::tiny(UavKind::FixedWing);
    c.train.episodes = episodes;
    c.train.eval_every = 0;
    c.train.checkpoint_every = 1;
    c.train.threads = 1;
    c.validate().unwrap();
    let p = dir.join("tiny.toml");
    std::fs::write(&p, c.to_toml()).unwrap();
    p
}

fn train(config: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_firefront"));
    cmd.args(["train", "--quiet", "--threads", "1", "--config"]).arg(config).arg("--out").arg(out).args(extra);
    cmd.stdout(Stdio::null()).stderr(Stdio::piped());
    cmd
}

fn wait_until(what: &str, limit: Duration, mut done: impl FnMut() -> bool) {
    let start = Instant::now();
    while !done() {
        assert!(start.elapsed() < limit, "timed out after {limit:?} waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn stderr_of(child: Child) -> (std::process::ExitStatus, String) {
    let Output { status, stderr, .. } = child.wait_with_output().unwrap();
    (status, String::from_utf8_lossy(&stderr).into_owned())
}

#[test]
fn second_writer_is_refused_and_a_killed_runs_lock_does_not_block_resume() {
    let dir = tempfile::tempdir().unwrap();
    let config = tiny_config(dir.path(), 100_000);
    let out = dir.path().join("run");

    // Two trainings started at the same moment on one fresh --out.
    let mut a = train(&config, &out, &[]).spawn().unwrap();
    let mut b = train(&config, &out, &[]).spawn().unwrap();
    let mut refused = None;
    wait_until("one of the two trainings to be refused", Duration::from_secs(120), || {
        if a.try_wait().unwrap().is_some() {
            refused = Some(0);
        } else if b.try_wait().unwrap().is_some() {
            refused = Some(1);
        }
        refused.is_some()
    });
    let (loser, mut winner) = if refused == Some(0) { (a, b) } else { (b, a) };
    let (status, err) = stderr_of(loser);
    assert!(!status.success(), "the second writer must fail: {err}");
    let lock = out.join(".lock");
    assert!(
        err.contains(&lock.display().to_string()) && err.contains("is locked by another `firefront train`"),
        "the error names the lock: {err}"
    );
    assert!(err.contains(&format!("pid {}", winner.id())), "the error names the holder (pid {}): {err}", winner.id());
    assert!(winner.try_wait().unwrap().is_none(), "the first writer proceeds");

    // Kill the writer with SIGKILL once it has checkpointed; its lock file stays behind.
    wait_until("the first checkpoint", Duration::from_secs(300), || firefront_learn::train::checkpoint::exists(&out));
    winner.kill().unwrap();
    let (status, _) = stderr_of(winner);
    assert!(!status.success());
    assert!(lock.is_file(), "a killed run leaves its lock file");
    assert!(std::fs::read_to_string(&lock).unwrap().starts_with("pid "));

    // The stale lock does not block --resume; the resumed run holds the lock in turn.
    let (_, done) = firefront_learn::train::checkpoint::read_state(&out).unwrap();
    let episodes = (done.episode + 1).to_string();
    let resumed = train(&config, &out, &["--resume", "--episodes", &episodes]).spawn().unwrap();
    let pid = resumed.id();
    let (status, err) = stderr_of(resumed);
    assert!(status.success(), "--resume after a SIGKILL: {err}");
    assert!(err.contains("resumed"), "{err}");
    assert!(std::fs::read_to_string(&lock).unwrap().starts_with(&format!("pid {pid}")));
}

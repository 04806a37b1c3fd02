//! `firefront train`: the command line of a training run, and its progress bar on stderr.
//!
//! The run itself — config, output directory, checkpoints, logs, `--resume` — is
//! [`firefront_learn::train()`], whose module documents what it writes; this file only turns
//! the command line into its [`TrainOptions`] and draws its [`Progress`] with indicatif.

use std::path::PathBuf;

use firefront_learn::{Progress, TrainOptions};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Arguments of `firefront train`.
#[derive(clap::Args, Debug, Clone)]
pub struct TrainArgs {
    /// Training config (TOML); every key is documented in crates/learn/src/config.rs, examples in configs/.
    #[arg(long)]
    pub config: PathBuf,
    /// Output directory (created): train.csv, TensorBoard event file, checkpoint/, checkpoint-light/, model/, best-model/.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the run in OUT from its last checkpoint (checkpoint/, or, where it is lost,
    /// checkpoint-light/: then the replay memory is refilled by the resumed policy, not bit-exact).
    #[arg(long)]
    pub resume: bool,
    /// Device: cpu, cuda (fails when libtorch sees no GPU) or auto (cuda when available).
    #[arg(long, default_value = "cpu")]
    pub device: String,
    /// Learner threads: the replay sampling's renders and the native network's passes (the
    /// same results at any count) and libtorch's intra-op threads [default: train.threads of
    /// the config].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Override train.episodes of the config (e.g. to extend a resumed run).
    #[arg(long)]
    pub episodes: Option<u64>,
    /// No progress bar (log lines only).
    #[arg(long)]
    pub quiet: bool,
    /// Over the config's `[env.comm]` (training under restricted communication is refused until
    /// the replay memory holds per-UAV maps).
    #[command(flatten)]
    pub comm: crate::common::CommArgs,
    /// Scenario file (SPEC §10) over the config's `[env]`, its `[lo, hi]` ranges drawn per
    /// episode; kept in OUT as scenario.toml, which --resume reads. Sources the replay memory
    /// cannot rebuild yet (the bayes belief, position error, launches and losses) are refused.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
}

/// Episodes done of the run's total, with the latest episode's status line. The bar is made
/// when the run starts, not before: only then is its length known (config and checkpoint
/// read), and its clock should not count the loading.
struct Bar {
    quiet: bool,
    bar: ProgressBar,
}

impl Progress for Bar {
    fn start(&mut self, done: u64, total: u64) {
        if !self.quiet {
            self.bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr_with_hz(2));
            self.bar.set_style(
                ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} episodes (eta {eta}) {msg}")
                    .expect("valid template")
                    .progress_chars("=> "),
            );
        }
        self.bar.set_position(done);
    }

    fn episode(&mut self, done: u64, _total: u64, status: &str) {
        self.bar.set_position(done);
        self.bar.set_message(status.to_string());
    }

    fn finish(&mut self) {
        self.bar.finish();
    }
}

/// Runs `firefront train`.
pub fn run(args: &TrainArgs) -> anyhow::Result<()> {
    let options = TrainOptions {
        config: args.config.clone(),
        out: args.out.clone(),
        resume: args.resume,
        device: args.device.clone(),
        threads: args.threads,
        episodes: args.episodes,
        comm: args.comm.overrides(),
        scenario: args.scenario.clone(),
    };
    firefront_learn::train(&options, &mut Bar { quiet: args.quiet, bar: ProgressBar::hidden() })
}

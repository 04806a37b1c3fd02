//! `firefront ensemble`: several models of one config as one team. By default an ensemble
//! (`firefront_learn::model::ensemble`): the team acts on the mean of the members' Q-values, on
//! the native network (`firefront eval`, `firefront.load_policy`); deploying it costs one forward
//! pass per member. With `--average`, one network whose weights are the members' mean
//! (`firefront_learn::model::average`, a model soup): a plain model directory, one pass, with
//! `average.toml` naming its members.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;

/// Writes an ensemble model directory: the first member's `config.toml` and every member's
/// network(s), whose Q-values the deployed team averages; or, with `--average`, one network,
/// the mean of the members' weights.
#[derive(Args, Debug)]
pub struct EnsembleArgs {
    /// The model directory to write (it must not exist yet).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Average the members' weights into one network (a uniform model soup) instead of their
    /// Q-values: for networks fine-tuned from one start, whose weights stay near each other;
    /// members trained apart (different training seeds from scratch) average to a network that
    /// plays badly. Every member must have the same variables of the same shapes; their
    /// `[act]` may differ (the average flies with the first member's).
    #[arg(long)]
    pub average: bool,
    /// The members: two or more model directories that differ only in how they were trained
    /// (seed, `[train]`, `[dqn]`, `[exploration]`, `[replay]`, `[demo]`, `[distill]`), e.g. the
    /// training seeds of `scripts/train-seeds.sh`.
    #[arg(required = true, num_args = 2.., value_name = "MODEL")]
    pub members: Vec<PathBuf>,
}

pub fn run(args: &EnsembleArgs) -> Result<()> {
    if args.out.exists() {
        bail!("{} exists: write an ensemble into a new directory", args.out.display());
    }
    let (cfg, vars) = if args.average {
        firefront_learn::model::average(&args.members).context("cannot average the members")?
    } else {
        firefront_learn::model::ensemble(&args.members).context("cannot build the ensemble")?
    };
    // Written whole: a failure leaves no model directory that lacks a file.
    firefront_learn::atomic::new_dir(&args.out, |dir| {
        firefront_learn::model::save(dir, &cfg, &vars)?;
        // Member paths from the staging directory are those from `--out`: it sits beside it.
        if args.average { firefront_learn::model::save_average_members(dir, &args.members) } else { Ok(()) }
    })
    .with_context(|| format!("cannot write {}", args.out.display()))?;
    let what = if args.average { "one network, the mean of" } else { "an ensemble of" };
    eprintln!("wrote {} ({what} {} members)", args.out.display(), args.members.len());
    Ok(())
}

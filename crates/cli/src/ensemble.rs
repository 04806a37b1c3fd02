//! `firefront ensemble`: several training seeds of one config as one team
//! (`firefront_learn::model::ensemble`). The team acts on the mean of the members' Q-values, on
//! the native network (`firefront eval`, `firefront.load_policy`); deploying it costs one forward
//! pass per member.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;

/// Writes an ensemble model directory: the first member's `config.toml` and every member's
/// network(s), whose Q-values the deployed team averages.
#[derive(Args, Debug)]
pub struct EnsembleArgs {
    /// The model directory to write (it must not exist yet).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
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
    let (cfg, vars) = firefront_learn::model::ensemble(&args.members).context("cannot build the ensemble")?;
    firefront_learn::model::save(&args.out, &cfg, &vars)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    eprintln!("wrote {} ({} members)", args.out.display(), args.members.len());
    Ok(())
}

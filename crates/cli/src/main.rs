//! `firefront`: the command-line tool of the Firefront project.
//!
//! Every subcommand lives in its own module; this file only parses the command line, sets up
//! logging and dispatches. `firefront <command> --help` documents each command.

mod common;
mod ensemble;
mod eval;
mod export;
mod figure;
mod info;
mod paper;
mod plot;
mod render;
mod report;
mod suite;
mod train;
mod train_log;

use clap::{Parser, Subcommand};

/// Train and evaluate teams of UAVs that monitor a wildfire front (Viseras et al., IEEE Access 2021).
#[derive(Parser)]
#[command(name = "firefront", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run episodes on fixed seeds and print the paper's Table 5 row (All, Best, Intermediate, Worst).
    Eval(eval::EvalArgs),
    /// Write a trained model's Q-network as an ONNX file (batch norm folded, config in the metadata).
    Export(export::ExportArgs),
    /// Join models of one config into one team: the mean of their Q-values, or (--average) of their weights.
    Ensemble(ensemble::EnsembleArgs),
    /// Write an animated GIF of one episode (fire, belief, UAVs and their sensor footprint).
    Render(render::RenderArgs),
    /// Train a method (msta, vdn, qmix, indi, joint) from a TOML config; checkpoints, logs and --resume.
    Train(train::TrainArgs),
    /// Draw a run's learning curve (train.csv) as an SVG figure.
    Plot(plot::PlotArgs),
    /// Evaluate every shipped model and the heuristic; write the results page (Table 5, Figs. 5–7).
    Report(report::ReportArgs),
    /// Run policies × scenarios (SPEC §10) on the test seeds; ratios to the heuristic, a table, JSON and a heat map.
    Suite(suite::SuiteArgs),
    // No doc comment here: clap would let it replace the doc of `InfoArgs`, which holds the long help.
    Info(info::InfoArgs),
}

fn main() -> std::process::ExitCode {
    // Rust ignores SIGPIPE, so a closed stdout (`firefront eval --json | head -c 100`) would make
    // the next print panic; end quietly instead, as other command-line tools do.
    #[cfg(unix)]
    // SAFETY: restoring a signal's default disposition before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()))
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Eval(args) => eval::run(&args),
        Command::Export(args) => export::run(&args),
        Command::Ensemble(args) => ensemble::run(&args),
        Command::Render(args) => render::run(&args),
        Command::Train(args) => train::run(&args),
        Command::Plot(args) => plot::run(&args),
        Command::Report(args) => report::run(&args),
        Command::Suite(args) => suite::run(&args),
        Command::Info(args) => info::run(&args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

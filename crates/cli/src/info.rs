//! `firefront info`: the facts of this build that tools driving it need, printed from their Rust
//! home rather than restated elsewhere: the training methods and how each fields its team, the
//! UAV types, and the episode seed ranges. `python -m firefront.sweep` reads `--json`.

use std::ops::Range;

use anyhow::Result;
use clap::Args;
use firefront_learn::Method;
use firefront_sim::UavKind;
use firefront_sim::seeds::{TEST_SEEDS, TRAIN_SEEDS, VALIDATION_SEEDS};
use serde::Serialize;

/// List the methods, UAV types and episode seed ranges of this build (--json for scripts).
///
/// For each training method: whether it trains one UAV alone and deploys copies of it, and
/// whether its models serve any team size or only the one trained. For each UAV type: its
/// number of actions. The episode seed ranges (half-open, `start..end`) keep training,
/// validation and test episodes apart.
///
/// With --json, one object: `methods` (`name`, `trains_alone`, `any_team_size`), `uav_kinds`
/// (`name`, `actions`) and `seeds` (`train`, `validation`, `test`, each `[start, end]`).
#[derive(Args, Debug)]
pub struct InfoArgs {
    /// Print one JSON object instead of the text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Info {
    methods: Vec<MethodInfo>,
    uav_kinds: Vec<UavInfo>,
    seeds: Seeds,
}

#[derive(Serialize)]
struct MethodInfo {
    name: &'static str,
    trains_alone: bool,
    any_team_size: bool,
}

#[derive(Serialize)]
struct UavInfo {
    name: &'static str,
    actions: usize,
}

#[derive(Serialize)]
struct Seeds {
    train: [u64; 2],
    validation: [u64; 2],
    test: [u64; 2],
}

fn bounds(r: Range<u64>) -> [u64; 2] {
    [r.start, r.end]
}

pub fn run(args: &InfoArgs) -> Result<()> {
    let info = Info {
        methods: Method::ALL
            .iter()
            .map(|m| MethodInfo {
                name: m.name(),
                trains_alone: m.parts().trains_alone,
                any_team_size: m.parts().any_team_size,
            })
            .collect(),
        uav_kinds: UavKind::ALL.iter().map(|k| UavInfo { name: k.name(), actions: k.n_actions() }).collect(),
        seeds: Seeds { train: bounds(TRAIN_SEEDS), validation: bounds(VALIDATION_SEEDS), test: bounds(TEST_SEEDS) },
    };
    if args.json {
        println!("{}", serde_json::to_string(&info)?);
        return Ok(());
    }
    println!("methods:");
    for m in &info.methods {
        println!(
            "  {:<6} {}, {}",
            m.name,
            if m.trains_alone { "trains one UAV alone and deploys copies" } else { "trains the team together" },
            if m.any_team_size { "serves any team size" } else { "serves only the trained team size" }
        );
    }
    println!("UAV types:");
    for k in &info.uav_kinds {
        println!("  {:<12} {} actions", k.name, k.actions);
    }
    println!("episode seeds:");
    for (name, [start, end]) in
        [("train", info.seeds.train), ("validation", info.seeds.validation), ("test", info.seeds.test)]
    {
        println!("  {name:<10} {start}..{end}");
    }
    Ok(())
}

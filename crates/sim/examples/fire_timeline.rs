//! Simulates the fire of many episodes (for instruction counts under valgrind / perf):
//! `cargo run --release -p firefront-sim --example fire_timeline -- 50`.
use firefront_sim::EnvConfig;
use firefront_sim::timeline::FireTimeline;

fn main() {
    let n: u64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(50);
    let cfg = EnvConfig::default();
    let mut burning = 0u64;
    for seed in 0..n {
        let tl = FireTimeline::simulate(&cfg.fire, seed, FireTimeline::steps_for(&cfg));
        burning += (0..=tl.steps()).map(|k| tl.burning_count(k) as u64).sum::<u64>();
    }
    println!("{n} episodes, Σ burning {burning}");
}

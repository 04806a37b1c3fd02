//! Scenario files (`scenarios/*.toml`, SPEC §10: `Scenario::parse`, applied over the paper
//! preset): any input is a scenario or an error; an applied scenario's world is built and a few
//! steps of two short episodes are played and observed (at two seeds, so that ranged keys are
//! drawn twice).
#![no_main]

use firefront_sim::scenario::Scenario;
use firefront_sim::{Env, EnvConfig, Observations};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(scenario) = Scenario::parse("fuzz", text) else { return };
    let Ok(mut cfg) = scenario.apply(&EnvConfig::default()) else { return };
    // Keep an episode cheap: the fuzzer looks for panics, not for long fires or big grids.
    cfg.episode.length = cfg.episode.length.min(6);
    cfg.episode.pre_burn_steps = cfg.episode.pre_burn_steps.min(10);
    if cfg.fire.width.saturating_mul(cfg.fire.height) > 1 << 16 || cfg.observation.size > 64 || cfg.uav.agents > 8 {
        return;
    }
    let Ok(mut env) = Env::new(cfg) else { return };
    let mut obs = Observations::new(env.observation_shape(), env.agents());
    for seed in 0..2 {
        env.reset(seed);
        while !env.is_over() {
            if env.observe(&mut obs).is_err() {
                return;
            }
            if env.step(&vec![0; env.agents()]).is_err() {
                return;
            }
        }
    }
});

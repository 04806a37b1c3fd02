"""Every config value of SPEC (fire, wind, UAV, sensor, episode, observation, and SPEC §8's and
§10's) is reachable as a keyword argument, the paper preset is the default, and the values take
effect."""

from __future__ import annotations

import numpy as np

import firefront

# One non-default, valid value for every keyword argument.
OVERRIDES = {
    "height": 60,
    "width": 80,
    "fuel_min": 10,
    "fuel_max": 12,
    "initial_fire_size": 3,
    "wind_max": 0.5,
    "kappa": 0.1,
    "d_max": 3.0,
    "wind_speed": 0.3,
    "wind_direction": "east",
    "uav": "multi-copter",
    "agents": 2,
    "speed": 25.0,
    "cell_size": 12.0,
    "step_duration": 0.4,
    "substeps": 4,
    "bank_step_deg": 4.0,
    "bank_max_deg": 40.0,
    "gravity": 9.8,
    "d_sight": 8.0,
    "length": 50,
    "fire_update_every": 4,
    "pre_burn_steps": 6,
    "size": 32,
    "scales": [1, 4],
    "comm_range": 30.0,
    "comm_loss": 0.1,
    "comm_relay": False,
    # SPEC §10
    "detection": 0.9,
    "false_alarm": 0.01,
    "detection_edge": 0.8,
    "belief": "bayes",
    "localisation_sigma": 1.5,
    "localisation_correlation": 30.0,
    "action_noise": 0.1,
    "wind_drift": 0.2,
    "loss_rate": 0.001,
    "wind_change": 0.05,
    "ignitions": 2,
    "breaks": 3,
    "break_width": 2,
    "kappa_variation": 0.5,
    "start_mode": "base",
    "start_base": [10, 20],
    "start_launch_interval": 10,
}


def test_every_key_is_covered():
    assert set(OVERRIDES) == set(firefront.CONFIG_KEYS)


def test_paper_preset_is_default():
    env = firefront.parallel_env()
    assert env.config == firefront.PAPER_PRESET
    preset = firefront.PAPER_PRESET
    assert preset["fire"]["kappa"] == 0.05 and preset["fire"]["wind_max"] == 1.0
    assert preset["sensor"]["d_sight"] == 10.0 and preset["episode"]["length"] == 320
    assert preset["fire"]["wind_speed"] is None and preset["fire"]["wind_direction"] is None  # drawn
    assert preset["observation"] == {"size": 100, "scales": [1]}


def test_every_key_reaches_the_simulator():
    env = firefront.parallel_env(**OVERRIDES)
    for key, value in OVERRIDES.items():
        section, field = firefront.CONFIG_KEYS[key]
        assert env.config[section][field] == value, key
    space = env.observation_space("uav_0")
    assert space["image"].shape == (4, 32, 32) and space["vector"].shape == (2 + 4,)
    assert env.state().shape == (2 * 60 * 80 + 4 * 2,)
    env.reset(seed=0)
    while env.agents:
        *_, infos = env.step(dict.fromkeys(env.agents, 1))
    assert next(iter(infos.values()))["t"] == 49


def test_numpy_values_and_max_cycles():
    env = firefront.parallel_env(kappa=np.float64(0.07), scales=np.array([1, 2]), max_cycles=np.int64(9))
    assert env.config["fire"]["kappa"] == 0.07 and env.config["observation"]["scales"] == [1, 2]
    assert env.config["episode"]["length"] == 9


def test_values_take_effect():
    blind = firefront.parallel_env(d_sight=0.0, length=20)
    blind.reset(seed=1)
    rewards = [blind.step(dict.fromkeys(blind.agents, 0))[1]["uav_0"] for _ in range(20)]
    assert sum(rewards) == 0.0  # a UAV that sees no cell centre measures nothing
    calm = firefront.parallel_env(kappa=0.0, length=20)
    calm.reset(seed=1)
    burning = [calm.step(dict.fromkeys(calm.agents, 0))[4]["uav_0"]["burning"] for _ in range(20)]
    assert len(set(burning)) == 1  # no spread: the initial block only (fuel 15–20 outlasts it)

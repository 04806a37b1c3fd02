"""How many UAVs of a team share a grid cell with another, step by step (issue 18).

    .venv/bin/python scripts/merged-uavs.py MODEL_OR_heuristic AGENTS [EPISODES] [FIRST_SEED]

Plays EPISODES episodes (default 6) from FIRST_SEED (default 2 000 000 100, validation seeds)
with AGENTS UAVs in the model's environment (the heuristic: in the paper preset's), and prints
the mean over episodes of (AGENTS − distinct occupied cells) at steps 0, 10, 20, 40, 80, 160 and
320, its mean over all steps, and the mean score (All). Two multi-copters in one cell see the
same observation, so copies of one network move them alike from then on: without
`act.spread` the count only grows.
"""

import sys

import firefront
import numpy as np

STEPS = (0, 10, 20, 40, 80, 160, 320)


def merged(env, agents):
    return agents - len({(int(x), int(y)) for x, y, *_ in np.asarray(env.poses())})


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    name, agents = sys.argv[1], int(sys.argv[2])
    episodes = int(sys.argv[3]) if len(sys.argv) > 3 else 6
    first = int(sys.argv[4]) if len(sys.argv) > 4 else 2_000_000_100
    policy = firefront.heuristic_policy() if name == "heuristic" else firefront.load_policy(name)
    per_step, scores = np.zeros(321), []
    for seed in range(first, first + episodes):
        env = (
            policy.env(agents=agents)
            if name != "heuristic"
            else firefront.parallel_env(uav="multi-copter", agents=agents)
        )
        obs, infos = env.reset(seed=seed)
        t = 0
        per_step[0] += merged(env, agents)
        while env.agents:
            obs, _, _, _, infos = env.step(policy.act(obs, env))
            t += 1
            per_step[t] += merged(env, agents)
        scores.append(infos[env.possible_agents[0]]["score"])
    per_step /= episodes
    print(f"{name}, {agents} UAVs, {episodes} episodes from seed {first}: All {np.mean(scores):.4f}")
    print("UAVs sharing a cell at steps", ", ".join(f"{s}: {per_step[s]:.2f}" for s in STEPS))
    print(f"mean over the episode: {per_step[1:].mean():.2f}")


if __name__ == "__main__":
    main()

"""The cost of LayerNorm in the critic (``AgentConfig.critic_layer_norm``): TD3's update with and without it.

Both versions run from the same seed on the same pre-sampled batch (``--env``'s sizes; batch 256, 256 x 256,
policy delay 2), one update call of ``--steps`` gradient steps each, alternating for ``--rounds`` rounds in one
process, so both see the same machine.

    python benchmarks/critic_layer_norm.py --out benchmarks/results/critic-layer-norm.json
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from acganirl.config import AgentConfig
from acganirl.rl.ddpg import DDPG
from throughput import alternating_rates, random_batch, report  # noqa: E402  (benchmarks/, run as a script)

SIZES = {"Hopper-v5": (11, 3), "Walker2d-v5": (17, 6), "Ant-v5": (105, 8)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="Ant-v5", choices=sorted(SIZES))
    p.add_argument("--steps", type=int, default=1000, help="gradient steps per update call")
    p.add_argument("--rounds", type=int, default=8)
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args()
    obs_dim, act_dim = SIZES[args.env]
    box = dict(obs_dim=obs_dim, low=-np.ones(act_dim), high=np.ones(act_dim))
    agents = {"plain critic": DDPG(AgentConfig(td3=True), **box),
              "LayerNorm critic": DDPG(AgentConfig(td3=True, critic_layer_norm=True), **box)}
    batch = random_batch(agents["plain critic"], args.steps, obs_dim, act_dim, np.random.default_rng(0))
    first_call, rates = alternating_rates(agents, batch, args.steps, obs_dim, args.rounds)
    results = {"setting": {"env": args.env, "td3": True, "batch": 256, "hidden": [256, 256], "obs_dim": obs_dim,
                           "act_dim": act_dim, "steps_per_call": args.steps, "rounds": args.rounds},
               "load_average_at_start": os.getloadavg()[0], "first_call_metrics": first_call, "rates": rates,
               "cost_best": rates["plain critic"]["best_steps_per_s"] / rates["LayerNorm critic"]["best_steps_per_s"],
               "cost_median": (rates["plain critic"]["median_steps_per_s"]
                               / rates["LayerNorm critic"]["median_steps_per_s"])}
    report(results, args.out)


if __name__ == "__main__":
    main()

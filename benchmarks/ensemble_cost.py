"""The cost of ``maxent.ensemble``: TD3's update on the frozen reward of one r_phi network against K of them.

Each policy gradient step relabels its batch with r_phi; with K networks it scores the batch K times. Both
updates run the same losses on the same pre-sampled batch (Walker2d-v5's sizes: 17 observations, 6 actions;
batch 256, 256 x 256, policy delay 2), ``--steps`` gradient steps per call, alternating for ``--rounds`` rounds
in one process, so both see the same machine.

    python benchmarks/ensemble_cost.py --heads 5 --out benchmarks/results/ensemble-cost.json
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import jax
import numpy as np

from acganirl.config import AgentConfig, MaxEntConfig
from acganirl.irl.reward import MaxEntReward
from acganirl.pairs import PairScaler
from acganirl.rl.ddpg import DDPG
from throughput import random_batch, report  # noqa: E402  (benchmarks/, run as a script)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--heads", type=int, default=5)
    p.add_argument("--steps", type=int, default=1000, help="gradient steps per update call")
    p.add_argument("--rounds", type=int, default=6)
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args()
    obs_dim, act_dim = 17, 6
    rng = np.random.default_rng(0)
    expert = {"obs": rng.normal(size=(1000, obs_dim)).astype(np.float32),
              "actions": rng.uniform(-1, 1, (1000, act_dim)).astype(np.float32)}
    scaler = PairScaler.from_data(expert["obs"], -np.ones(act_dim), np.ones(act_dim))
    cfg = AgentConfig(td3=True)
    agents, params = {}, {}
    for heads in (1, args.heads):
        reward = MaxEntReward(MaxEntConfig(ensemble=heads), expert, scaler, seed=0)
        agents[heads] = DDPG(cfg, obs_dim=obs_dim, low=-np.ones(act_dim), high=np.ones(act_dim), reward_fn=reward.reward_fn)
        params[heads] = reward.params
    batch = random_batch(agents[1], args.steps, obs_dim, act_dim, np.random.default_rng(0))
    stats = (np.zeros(obs_dim, np.float32), np.ones(obs_dim, np.float32))
    states = {h: a.update(a.init(jax.random.key(0)), batch, stats, params[h])[0] for h, a in agents.items()}  # compiles
    seconds = {h: [] for h in agents}
    for _ in range(args.rounds):
        for h, agent in agents.items():
            start = time.perf_counter()
            states[h], metrics = agent.update(states[h], batch, stats, params[h])
            jax.block_until_ready(metrics)
            seconds[h].append(time.perf_counter() - start)
    rates = {f"{h} network(s)": {"best_steps_per_s": args.steps / min(s), "median_steps_per_s": args.steps / float(np.median(s))}
             for h, s in seconds.items()}
    results = {"setting": {"td3": True, "batch": cfg.batch_size, "hidden": list(cfg.hidden), "obs_dim": obs_dim,
                           "act_dim": act_dim, "steps_per_call": args.steps, "rounds": args.rounds, "heads": args.heads},
               "load_average_at_start": os.getloadavg()[0], "rates": rates,
               "slowdown_median": float(np.median(seconds[args.heads]) / np.median(seconds[1]))}
    report(results, args.out)


if __name__ == "__main__":
    main()

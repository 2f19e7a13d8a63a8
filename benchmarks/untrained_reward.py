"""A control for retrains: a copy of an IRL run folder whose r_phi is untrained.

The copy keeps the run's ``config.json`` and ``summary.json`` (its demonstrations and expert return) and holds a
reward file of the same network, pair scaling and env as the run's, freshly initialised from ``--seed``: no
demonstration has shaped it. ``acganirl retrain COPY ...`` then measures what the learner finds without a learned
reward, beside the same retrain on the run's own (with ``--demo-share``: whether the demonstrations in the batch,
not r_phi, are what a retrain follows).

    python benchmarks/untrained_reward.py RUN OUT --seed 0
    acganirl retrain OUT --steps 100000 --seed 1 --learner expert --demo-share 0.5
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import jax
from flax import serialization

from acganirl.demos import atomic_write_bytes
from acganirl.irl.reward import RewardNet, init_reward_params
from acganirl.reward_export import find_reward, load_reward
from acganirl.run_files import CONFIG, REWARD, SUMMARY


def untrained_copy(run: Path, out: Path, seed: int) -> Path:
    path = find_reward(run)
    load_reward(path)  # a corrupt or foreign file is a one-line error here
    payload = serialization.msgpack_restore(path.read_bytes())
    network = payload["network"]
    net = RewardNet(tuple(network["hidden"]), network["output"], bool(network["state_only"]))
    obs_dim, act_dim = len(payload["scaler"]["obs_mean"]), len(payload["scaler"]["action_center"])
    payload["params"] = jax.device_get(init_reward_params(net, jax.random.key(seed), obs_dim, act_dim,
                                                          int(network.get("ensemble", 1))))
    out.mkdir(parents=True, exist_ok=False)
    for name in (CONFIG, SUMMARY):
        shutil.copy2(run / name, out / name)
    atomic_write_bytes(out / REWARD, serialization.msgpack_serialize(payload))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a finished IRL run folder")
    parser.add_argument("out", type=Path, help="the copy to write (must not exist)")
    parser.add_argument("--seed", type=int, default=0, help="seeds the untrained r_phi's initialisation")
    args = parser.parse_args()
    print(untrained_copy(args.run, args.out, args.seed))


if __name__ == "__main__":
    main()

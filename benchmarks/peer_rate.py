"""A peer library's DDPG or TD3 at the setting of throughput.py; run with the benchmark-only venv's python.

Libraries: Stable-Baselines3 (torch) and sbx (its JAX port), both from ``requirements-sb3.txt``;
never dependencies of acganirl. The setting is the learner's: batch 256, two layers of 256,
Gaussian exploration 0.1, ``--learning-starts`` random steps first. The layout is
``--train-freq`` env steps, then ``--gradient-steps`` gradient steps (1 and 1: one update per
step; 1000 and 1000: acganirl's default layout, one call of 1000 steps after 1000 env steps).

Prints one JSON line: env steps per second after the random-action phase.
"""

import argparse
import json
import time

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise


class StepClock(BaseCallback):
    def __init__(self, start_at: int):
        super().__init__()
        self.start_at, self.t0 = start_at, None

    def _on_step(self) -> bool:
        if self.num_timesteps == self.start_at + 1:
            self.t0 = time.perf_counter()
        return True


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--library", choices=("sb3", "sbx"), default="sb3")
    p.add_argument("--algo", choices=("ddpg", "td3"), default="ddpg")
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--total", type=int, default=11_000)
    p.add_argument("--learning-starts", type=int, default=1_000)
    p.add_argument("--train-freq", type=int, default=1)
    p.add_argument("--gradient-steps", type=int, default=1)
    args = p.parse_args()
    if args.library == "sb3":
        import torch
        from stable_baselines3 import DDPG, TD3

        version, extra = f"torch {torch.__version__}", {"device": "cpu"}
        threads = torch.get_num_threads()
    else:
        import jax
        import sbx
        from sbx import DDPG, TD3

        version, extra, threads = f"sbx {sbx.__version__}, jax {jax.__version__}", {}, None
    env = gym.make(args.env)
    n = env.action_space.shape[0]
    algo = DDPG if args.algo == "ddpg" else TD3
    model = algo("MlpPolicy", env, batch_size=256, learning_starts=args.learning_starts, train_freq=args.train_freq,
                 gradient_steps=args.gradient_steps, policy_kwargs=dict(net_arch=[256, 256]),
                 action_noise=NormalActionNoise(np.zeros(n), 0.1 * np.ones(n)), verbose=0, seed=0, **extra)
    clock = StepClock(args.learning_starts)
    model.learn(total_timesteps=args.total, callback=clock)
    elapsed = time.perf_counter() - clock.t0
    steps = args.total - args.learning_starts - 1
    print(json.dumps({"library": args.library, "algo": args.algo, "train_freq": args.train_freq,
                      "gradient_steps": args.gradient_steps, "steps_per_s": steps / elapsed, "steps": steps,
                      "versions": version, "torch_threads": threads}))


if __name__ == "__main__":
    main()

"""Stable-Baselines3 DDPG at the setting of throughput.py; run with a benchmark-only venv's python.

Prints one JSON line: env steps per second after the random-action phase.
"""

import argparse
import json
import time

import gymnasium as gym
import torch
from stable_baselines3 import DDPG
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
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--total", type=int, default=11_000)
    p.add_argument("--learning-starts", type=int, default=1_000)
    args = p.parse_args()
    env = gym.make(args.env)
    n = env.action_space.shape[0]
    model = DDPG("MlpPolicy", env, batch_size=256, learning_starts=args.learning_starts, train_freq=1, gradient_steps=1,
                 policy_kwargs=dict(net_arch=[256, 256]), action_noise=NormalActionNoise(0 * torch.zeros(n).numpy(),
                 0.1 * torch.ones(n).numpy()), device="cpu", verbose=0, seed=0)
    clock = StepClock(args.learning_starts)
    model.learn(total_timesteps=args.total, callback=clock)
    elapsed = time.perf_counter() - clock.t0
    steps = args.total - args.learning_starts - 1
    print(json.dumps({"steps_per_s": steps / elapsed, "steps": steps, "torch": torch.__version__,
                      "torch_threads": torch.get_num_threads()}))


if __name__ == "__main__":
    main()

"""A peer library's TD3 learning curve on the true reward, evaluated as acganirl evaluates; run with the
benchmark-only venv's python (``requirements-sb3.txt``).

The setting is the expert recipe's for Walker2d-v5 and Ant-v5 (:mod:`acganirl.experts`): two layers of 256,
batch 256, Gaussian exploration 0.1, ``--learning-starts`` uniform-random steps, ``--lr`` for actor and
critic, one gradient step per env step. Every ``--eval-every`` steps the deterministic policy runs
``--eval-episodes`` episodes from ``reset(seed=1_000_000 + seed + i)`` on a separate env (acganirl's
evaluation seeds); nothing of the evaluation is counted.

    .venv-sb3/bin/python benchmarks/peer_curve.py --env Walker2d-v5 --total 200000 --out curve.csv

Writes a CSV (interactions, eval_return_mean, eval_return_std, wall_time_s) and prints each row.
"""

import argparse
import time

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise

from peer_eval import evaluation_row, write_rows



class Evaluation(BaseCallback):
    def __init__(self, env_id: str, every: int, episodes: int, seed: int, out: str):
        super().__init__()
        self.env, self.every, self.episodes, self.seed = gym.make(env_id), every, episodes, seed
        self.out, self.t0, self.rows = out, time.perf_counter(), []

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            row = evaluation_row(self.model, self.env, self.episodes, self.seed, self.num_timesteps, self.t0)
            self.rows.append(row)
            print(row, flush=True)
            write_rows(self.out, self.rows)
        return True


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--env", default="Walker2d-v5")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--total", type=int, default=200_000)
    p.add_argument("--learning-starts", type=int, default=10_000)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--eval-every", type=int, default=5_000)
    p.add_argument("--eval-episodes", type=int, default=5)
    p.add_argument("--out", required=True)
    args = p.parse_args()
    from stable_baselines3 import TD3

    env = gym.make(args.env)
    n = env.action_space.shape[0]
    model = TD3("MlpPolicy", env, learning_rate=args.lr, batch_size=256, learning_starts=args.learning_starts,
                train_freq=1, gradient_steps=1, policy_kwargs=dict(net_arch=[256, 256]),
                action_noise=NormalActionNoise(np.zeros(n), 0.1 * np.ones(n)), verbose=0, seed=args.seed,
                device="cpu")
    model.learn(total_timesteps=args.total,
                callback=Evaluation(args.env, args.eval_every, args.eval_episodes, args.seed, args.out))


if __name__ == "__main__":
    main()

"""Your own Gymnasium env and your own demonstrations, end to end.

A 2-D point mass must reach the origin; a hand-written controller provides the
demonstrations; the DDPG learner trains on the env's reward; the demonstrations'
mean return is the expert level of metric 1.

    python examples/own_env.py [--steps 20000]
"""

import argparse

import gymnasium as gym
import numpy as np

from acganirl import AgentConfig, Learner, TrainConfig, load_demos
from acganirl.experts import record_demos


class PointMass(gym.Env):
    """s = (x, y, vx, vy); a = force in [-1, 1]^2; r = -|position|; 100 steps."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (4,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.s = np.concatenate([self.np_random.uniform(-1, 1, 2), np.zeros(2)]).astype(np.float32)
        self.t = 0
        return self.s.copy(), {}

    def step(self, action):
        self.s[2:] = 0.9 * self.s[2:] + 0.1 * np.clip(action, -1, 1)
        self.s[:2] += 0.1 * self.s[2:]
        self.t += 1
        return self.s.copy(), -float(np.linalg.norm(self.s[:2])), False, self.t >= 100, {}


def controller(obs):
    return np.clip(-2.0 * obs[:2] - 3.0 * obs[2:], -1, 1).astype(np.float32)


def main(steps: int = 20_000, out: str = "runs/point-mass-demos.npz", run_dir: str | None = None):
    gym.register("PointMass-v0", entry_point=PointMass, max_episode_steps=100)
    env = gym.make("PointMass-v0")
    demos = record_demos(controller, "PointMass-v0", n_episodes=40, seed=0)  # or from_episodes(env_id, your_episodes)
    demos.save(out)
    demos = load_demos(out, env=env)                       # validated: env, shapes, dtypes, finite values
    train, heldout, split = demos.split(n_heldout=8, seed=0)
    config = TrainConfig(env_id="PointMass-v0", total_steps=steps, learning_starts=2_000, eval_every=2_000,
                         expert_return=float(train.returns.mean()), expert_fraction=1.0,
                         agent=AgentConfig(hidden=(64, 64)), progress=False)
    result = Learner(config, env=lambda: gym.make("PointMass-v0"), run_dir=run_dir).run()
    print(f"demonstrations: {train.returns.mean():.1f} (train), {heldout.returns.mean():.1f} (held out); "
          f"learner: final {result.final_eval_return:.1f}, reached the demos at {result.interactions_to_expert} "
          f"of {result.interactions} interactions")
    return train, result


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=20_000)
    main(p.parse_args().steps)

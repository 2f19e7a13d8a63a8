"""TD3's update with its twin critics applied as one vmapped pair against member by member (``nets.critic_members``).

Both versions run the same losses from the same state on the same pre-sampled batch (Hopper-v5's sizes: 11
observations, 3 actions; batch 256, 256 x 256, policy delay 2), one update call of ``--steps`` gradient steps
each, alternating for ``--rounds`` rounds in one process, so both see the same machine. The vmapped version is
the losses as they were before ``critic_members``: ``CriticEnsemble.apply`` for both critics, and the actor's
loss computing both critics to read the first.

    python benchmarks/critic_members.py --out benchmarks/results/critic-members.json
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from acganirl.config import AgentConfig
from acganirl.rl.ddpg import DDPG, td_target
from acganirl.rl.normalizer import normalize
from throughput import alternating_rates, random_batch, report  # noqa: E402  (benchmarks/, run as a script)


class VmappedPair(DDPG):
    """The losses with ``self.critic.apply``: both members as one vmapped pair, in the critic's and the actor's loss."""

    def critic_loss(self, critic_params, state, batch, key, obs_stats):
        cfg = self.config
        obs, next_obs = normalize(batch["obs"], obs_stats), normalize(batch["next_obs"], obs_stats)
        next_action = self.actor.apply(state.actor_target, next_obs)
        half = jnp.asarray(self.half_range)
        noise = jnp.clip(jax.random.normal(key, next_action.shape) * cfg.target_noise * half,
                         -cfg.target_noise_clip * half, cfg.target_noise_clip * half)
        next_action = jnp.clip(next_action + noise, self.low, self.high)
        next_q = self.critic.apply(state.critic_target, next_obs, next_action).min(axis=0)
        y = jax.lax.stop_gradient(td_target(batch["rewards"], batch["terminated"], next_q, cfg.gamma))
        q = self.critic.apply(critic_params, obs, batch["actions"])
        per_critic = ((y[None] - q) ** 2).mean(axis=1)
        return per_critic.sum(), {"critic_loss": per_critic.mean(), "q_mean": q.mean()}

    def actor_loss(self, actor_params, critic_params, batch, obs_stats):
        obs = normalize(batch["obs"], obs_stats)
        return -self.critic.apply(critic_params, obs, self.actor.apply(actor_params, obs))[0].mean()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=1000, help="gradient steps per update call")
    p.add_argument("--rounds", type=int, default=8)
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args()
    obs_dim, act_dim = 11, 3
    cfg = AgentConfig(td3=True)
    box = dict(obs_dim=obs_dim, low=-np.ones(act_dim), high=np.ones(act_dim))
    agents = {"vmapped pair": VmappedPair(cfg, **box), "member by member": DDPG(cfg, **box)}
    batch = random_batch(agents["member by member"], args.steps, obs_dim, act_dim, np.random.default_rng(0))
    first_call, rates = alternating_rates(agents, batch, args.steps, obs_dim, args.rounds)
    results = {"setting": {"td3": True, "batch": cfg.batch_size, "hidden": list(cfg.hidden), "obs_dim": obs_dim,
                           "act_dim": act_dim, "steps_per_call": args.steps, "rounds": args.rounds},
               "load_average_at_start": os.getloadavg()[0], "first_call_metrics": first_call, "rates": rates,
               "speed_up_best": rates["member by member"]["best_steps_per_s"] / rates["vmapped pair"]["best_steps_per_s"],
               "speed_up_median": (rates["member by member"]["median_steps_per_s"]
                                   / rates["vmapped pair"]["median_steps_per_s"])}
    report(results, args.out)


if __name__ == "__main__":
    main()

"""A peer library's GAIL learning curve on the true reward, evaluated as acganirl evaluates; run with the
benchmark-only venv's python (``requirements-imitation.txt``). It does not import acganirl.

GAIL is ``imitation`` 1.0.1's (:class:`imitation.algorithms.adversarial.gail.GAIL`) with a Stable-Baselines3
PPO generator, set up as imitation's own benchmark does (``python -m imitation.scripts.train_adversarial gail
with gail_seals_<env>``). The settings below are copied from imitation's tuned configurations,
``src/imitation/scripts/config/tuned_hps/gail_seals_{hopper,walker,half_cheetah,ant}_best_hp_eval.json``
(commit e5ef188 of HumanCompatibleAI/imitation, the files referred to by ``benchmarking/README.md``), and from
the script ingredients those configurations complete:

* discriminator: ``BasicRewardNet(obs_space, act_space, normalize_input_layer=RunningNorm)`` (state and action
  inputs, two hidden layers of 32), wrapped in ``NormalizedRewardNet(..., RunningNorm)`` as
  ``scripts/ingredients/reward.py`` does (GAIL feeds the generator ``-log sigmoid(-logit)`` of the unnormalised
  logits, so that output wrapper does not change the reward); Adam at torch's default rate (imitation's default);
* environments: 8 in a VecEnv (``scripts/ingredients/environment.py``: ``num_vec = 8``), built by
  ``imitation.util.util.make_vec_env``; ``--subproc`` runs them in subprocesses as imitation's script does
  (``parallel = True``), the default keeps them in-process (same numbers, less overhead on a small machine);
* PPO: ``n_steps = rl.batch_size // 8``, i.e. one generator round is ``rl.batch_size`` interactions, the policy
  has a ``NormalizeFeaturesExtractor(RunningNorm)`` feature extractor, and per task:

  ===========  ==========  ====  ====  =====  ======  =====  ====  =======  =====  ========  =====  ====  ========
  task         policy      roll  mini  epoch  lr      gamma  gae   clip     ent    vf        grad   demo  buffer,
                           out   batch                                                       norm   batch disc/rnd
  ===========  ==========  ====  ====  =====  ======  =====  ====  =======  =====  ========  =====  ====  ========
  Hopper       MLP 64x64   4096  512   20     4.40e-5 0.995  0.98  0.1      1.26e-3 0.203    0.9    128   4096, 8
               ReLU
  Walker2d     MLP 64x64   16384 128   20     1.94e-5 0.98   0.92  0.4      7.57e-4 0.617    0.6    512   16384, 16
               ReLU
  HalfCheetah  FF32 (tanh) 4096  64    5      2.63e-4 0.95   0.95  0.1      3.99e-6 0.115    0.8    8192  512, 8
  Ant          FF32 (tanh) 16384 16    10     2.43e-5 0.995  0.8   0.3      8.87e-3 0.435    0.9    32    16384, 8
  ===========  ==========  ====  ====  =====  ======  =====  ====  =======  =====  ========  =====  ====  ========

  (FF32 is ``imitation.policies.base.FeedForward32Policy``; "buffer, disc/rnd" are ``gen_replay_buffer_capacity``
  and ``n_disc_updates_per_round``; the full-precision values are in ``TUNED`` below.)

Two departures from imitation's benchmark, both forced by the comparison: the tasks are Gymnasium's MuJoCo tasks
with their early termination (imitation tunes on the fixed-horizon ``seals/*-v1`` variants), so the trainer is
built with ``allow_variable_horizon=True``; and the expert data are acganirl's demonstrations: the first
``--episodes`` indices of the training split that ``manifest.json`` records for the set (``sets[NAME]["split"]
["train"]``), turned into :class:`imitation.data.types.Transitions` (``dones`` true at each episode's last step,
as imitation's ``flatten_trajectories`` sets them).

imitation 1.0.1 pins gymnasium ~= 0.29, which has the -v4 MuJoCo tasks but no -v5: a demo file for ``X-v5`` runs
on ``X-v4`` unless ``--env`` says otherwise (said on the first line printed). The observation and action sizes
are checked against the demonstrations.

Every ``--eval-every`` generator interactions the deterministic policy runs ``--eval-episodes`` episodes on a
separate env, episode i from ``reset(seed=1_000_000 + seed + i)`` (acganirl's evaluation seeds), on the true
reward; nothing of the evaluation is counted. Training runs whole generator rounds until ``--total`` interactions
and stops at the row for ``--total``.

    .venv-imitation/bin/python benchmarks/gail_peer.py --demos src/acganirl/data/demos/Hopper-v5-strong.npz \\
        --episodes 4 --total 1000000 --eval-every 20000 --out gail.csv

Writes a CSV (interactions, eval_return_mean, eval_return_std, wall_time_s: seconds since the start of
training, evaluations included) and prints each row.
"""

import argparse
import hashlib
import json
import math
import os
import tempfile
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.utils import set_random_seed

from imitation.algorithms.adversarial.gail import GAIL
from imitation.data import types
from imitation.policies.base import FeedForward32Policy, NormalizeFeaturesExtractor
from imitation.rewards.reward_nets import BasicRewardNet, NormalizedRewardNet
from imitation.util import logger as imit_logger
from imitation.util.networks import RunningNorm, training
from imitation.util.util import make_vec_env
from peer_eval import evaluation_row, write_rows

N_ENVS = 8  # imitation's scripts/ingredients/environment.py: num_vec = 8

# imitation's tuned_hps/gail_seals_*_best_hp_eval.json: "rl.batch_size" (interactions per round),
# "rl.rl_kwargs" (PPO), "algorithm_kwargs" (GAIL) and the policy.
TUNED = {
    "Hopper": dict(
        policy="mlp64relu", rollout=4096,
        ppo=dict(batch_size=512, clip_range=0.1, ent_coef=0.001255299425412744, gae_lambda=0.98, gamma=0.995,
                 learning_rate=4.3984856156897565e-05, max_grad_norm=0.9, n_epochs=20, vf_coef=0.20315938606555833),
        gail=dict(demo_batch_size=128, gen_replay_buffer_capacity=4096, n_disc_updates_per_round=8)),
    "Walker2d": dict(
        policy="mlp64relu", rollout=16384,
        ppo=dict(batch_size=128, clip_range=0.4, ent_coef=0.0007566389899529574, gae_lambda=0.92, gamma=0.98,
                 learning_rate=1.943992487657563e-05, max_grad_norm=0.6, n_epochs=20, vf_coef=0.6167177795726859),
        gail=dict(demo_batch_size=512, gen_replay_buffer_capacity=16384, n_disc_updates_per_round=16)),
    "HalfCheetah": dict(
        policy="ff32", rollout=4096,
        ppo=dict(batch_size=64, clip_range=0.1, ent_coef=3.992371122209408e-06, gae_lambda=0.95, gamma=0.95,
                 learning_rate=0.00026250519057717037, max_grad_norm=0.8, n_epochs=5, vf_coef=0.11483689492120866),
        gail=dict(demo_batch_size=8192, gen_replay_buffer_capacity=512, n_disc_updates_per_round=8)),
    # imitation has no tuned configuration for InvertedPendulum: Stable-Baselines3 PPO's defaults (2,048-step
    # rollouts, minibatch 64, 10 epochs, lr 3e-4, 64x64 tanh MLP) and Hopper's discriminator settings.
    "InvertedPendulum": dict(
        policy="mlp64tanh", rollout=2048,
        ppo=dict(batch_size=64, clip_range=0.2, ent_coef=0.0, gae_lambda=0.95, gamma=0.99, learning_rate=3e-4,
                 max_grad_norm=0.5, n_epochs=10, vf_coef=0.5),
        gail=dict(demo_batch_size=128, gen_replay_buffer_capacity=2048, n_disc_updates_per_round=8)),
    "Ant": dict(
        policy="ff32", rollout=16384,
        ppo=dict(batch_size=16, clip_range=0.3, ent_coef=0.008871887607426377, gae_lambda=0.8, gamma=0.995,
                 learning_rate=2.428297806883194e-05, max_grad_norm=0.9, n_epochs=10, vf_coef=0.4351450387648799),
        gail=dict(demo_batch_size=32, gen_replay_buffer_capacity=16384, n_disc_updates_per_round=8)),
}


def load_demos(path: Path, manifest: Path | None, set_name: str | None, episodes: int):
    """(env_id, Transitions, set name, chosen episode indices) from an acganirl demonstration file."""
    data = np.load(path)
    env_id = str(data["env_id"])
    starts = data["episode_starts"].astype(np.int64)
    manifest = manifest or path.parent / "manifest.json"
    if not manifest.exists():
        raise SystemExit(f"no manifest at {manifest}: pass --manifest PATH --set NAME")
    sets = json.loads(manifest.read_text())["sets"]
    if set_name is None:
        names = [n for n, s in sets.items() if s.get("demos") == path.name]
        if len(names) != 1:
            raise SystemExit(f"{manifest} names {len(names)} sets for {path.name}: pass --set NAME")
        set_name = names[0]
    if set_name not in sets:
        raise SystemExit(f"{manifest} has no set {set_name!r} (it has {sorted(sets)})")
    entry = sets[set_name]
    digest = entry.get("demos_sha256")
    if digest and hashlib.sha256(path.read_bytes()).hexdigest() != digest:
        raise SystemExit(f"{path} is not the file that set {set_name!r} of {manifest} records (sha256 differs)")
    train = [int(e) for e in entry["split"]["train"]]
    if not 1 <= episodes <= len(train):
        raise SystemExit(f"--episodes must lie in 1..{len(train)} (the training split of {set_name})")
    chosen = train[:episodes]
    rows = np.concatenate([np.arange(starts[e], starts[e + 1]) for e in chosen])
    dones = np.zeros(int(starts[-1]), dtype=bool)
    dones[starts[1:] - 1] = True  # the last step of every episode, as imitation's flatten_trajectories sets it
    transitions = types.Transitions(
        obs=data["obs"][rows].astype(np.float32), acts=data["actions"][rows].astype(np.float32),
        infos=np.array([{}] * len(rows)), next_obs=data["next_obs"][rows].astype(np.float32), dones=dones[rows])
    return env_id, transitions, set_name, chosen


def resolve_env(requested: str | None, demo_env: str) -> tuple[str, str]:
    """(env id, note): the demo's env unless overridden; a missing -v5 falls back to -v4."""
    if requested:
        return requested, f"env {requested} (from --env; demonstrations are {demo_env})"
    if demo_env in gym.registry:
        return demo_env, f"env {demo_env} (the demonstrations')"
    name, _, version = demo_env.rpartition("-v")
    fallback = f"{name}-v4"
    if version == "5" and fallback in gym.registry:
        return fallback, (f"env {fallback}: gymnasium {gym.__version__} has no {demo_env}, the demonstrations' env "
                          "(same observation and action sizes; pass --env to choose another)")
    raise SystemExit(f"gymnasium {gym.__version__} has no {demo_env}: pass --env")


class Evaluation(BaseCallback):
    """Evaluates the generator's deterministic policy each ``every`` interactions; stops training at ``total``."""

    def __init__(self, env_id: str, every: int, total: int, episodes: int, seed: int, out: str, t0: float):
        super().__init__()
        self.env, self.every, self.total, self.episodes, self.seed = gym.make(env_id), every, total, episodes, seed
        self.out, self.t0, self.rows, self.next, self.finished = out, t0, [], every, False

    def _on_step(self) -> bool:
        if self.num_timesteps < min(self.next, self.total):
            return True
        row = evaluation_row(self.model, self.env, self.episodes, self.seed, self.num_timesteps, self.t0)
        self.rows.append(row)
        print(row, flush=True)
        write_rows(self.out, self.rows)
        while self.next <= self.num_timesteps:
            self.next += self.every
        self.finished = self.num_timesteps >= self.total
        return not self.finished


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--demos", type=Path, required=True, help="an acganirl demonstration file (.npz)")
    p.add_argument("--manifest", type=Path, help="default: manifest.json beside the demonstrations")
    p.add_argument("--set", dest="set_name", help="the manifest's set (default: the one naming the demo file)")
    p.add_argument("--episodes", type=int, default=4, help="the first N episodes of the set's training split")
    p.add_argument("--env", help="Gymnasium id (default: the demonstrations', or its -v4 where -v5 is missing)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--total", type=int, default=1_000_000, help="generator interactions")
    p.add_argument("--eval-every", type=int, default=20_000, help="interactions between evaluations")
    p.add_argument("--eval-episodes", type=int, default=5)
    p.add_argument("--subproc", action="store_true", help="run the 8 envs in subprocesses (imitation's default)")
    p.add_argument("--threads", type=int, default=len(os.sched_getaffinity(0)), help="torch threads")
    p.add_argument("--log-dir", help="keep imitation's own logs (log.txt, progress.csv) here")
    p.add_argument("--out", required=True, help="CSV to write")
    args = p.parse_args()

    torch.set_num_threads(args.threads)
    set_random_seed(args.seed)
    demo_env, transitions, set_name, chosen = load_demos(args.demos, args.manifest, args.set_name, args.episodes)
    env_id, note = resolve_env(args.env, demo_env)
    family = env_id.split("/")[-1].split("-v")[0]
    if family not in TUNED:
        raise SystemExit(f"imitation has no tuned GAIL settings for {family}: one of {sorted(TUNED)}")
    hp = TUNED[family]
    probe = gym.make(env_id)
    obs_dim, act_dim = probe.observation_space.shape[0], probe.action_space.shape[0]
    probe.close()
    if transitions.obs.shape[1] != obs_dim or transitions.acts.shape[1] != act_dim:
        raise SystemExit(f"demonstrations have obs/action widths {transitions.obs.shape[1]}/{transitions.acts.shape[1]}"
                         f", {env_id} has {obs_dim}/{act_dim}")
    print(f"# {note}; set {set_name}, episodes {chosen} ({len(transitions)} transitions); "
          f"GAIL settings for {family} (see TUNED): {json.dumps(hp)}", flush=True)

    venv = make_vec_env(env_id, rng=np.random.default_rng(args.seed), n_envs=N_ENVS, parallel=args.subproc)
    if hp["policy"] == "mlp64relu":
        policy, net = "MlpPolicy", dict(activation_fn=torch.nn.ReLU, net_arch=dict(pi=[64, 64], vf=[64, 64]))
    elif hp["policy"] == "mlp64tanh":
        policy, net = "MlpPolicy", {}  # SB3's default: 64x64, tanh
    else:
        policy, net = FeedForward32Policy, {}
    policy_kwargs = dict(net, features_extractor_class=NormalizeFeaturesExtractor,
                         features_extractor_kwargs=dict(normalize_class=RunningNorm))
    generator = PPO(policy, venv, n_steps=hp["rollout"] // N_ENVS, policy_kwargs=policy_kwargs, seed=args.seed,
                    device="cpu", verbose=0, **hp["ppo"])
    reward_net = NormalizedRewardNet(
        BasicRewardNet(venv.observation_space, venv.action_space, normalize_input_layer=RunningNorm), RunningNorm)

    with tempfile.TemporaryDirectory() as tmp:
        log_dir = args.log_dir or tmp
        trainer = GAIL(demonstrations=transitions, venv=venv, gen_algo=generator, reward_net=reward_net,
                       allow_variable_horizon=True, log_dir=log_dir,
                       custom_logger=imit_logger.configure(log_dir, ["log", "csv"] if args.log_dir else []),
                       **hp["gail"])
        t0 = time.perf_counter()
        evaluation = Evaluation(env_id, args.eval_every, args.total, args.eval_episodes, args.seed, args.out, t0)
        trainer.gen_callback = CallbackList([c for c in (trainer.gen_callback, evaluation) if c is not None])
        # GAIL.train runs total // round whole rounds; this loop is its body, run until --total is reached.
        for _ in range(math.ceil(args.total / trainer.gen_train_timesteps)):
            trainer.train_gen(trainer.gen_train_timesteps)
            if evaluation.finished:
                break
            for _ in range(trainer.n_disc_updates_per_round):
                with training(trainer.reward_train):  # as GAIL.train: normalisation layers in training mode
                    trainer.train_disc()
            trainer.logger.dump(trainer._global_step)
    venv.close()


if __name__ == "__main__":
    main()

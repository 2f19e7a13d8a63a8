"""The names of the files in a run folder, spelled once.

A learner's folder (:class:`~acganirl.rundir.RunDir`: ``acganirl rl``, and each learner
phase of a pipeline run)::

    config.json  provenance.json  metrics.csv  episodes.csv  losses.csv  tb/  checkpoint.pkl  result.json
    profile.json (where the wall time went, :mod:`acganirl.rl.profile`)
    reward_check.json (a retrain's folder: what r_phi pays its latest transitions and the demonstrations)
    reward_from.json  (a retrain's folder: the SHA-256 of the reward file it trains on)

A pipeline run's folder (:mod:`acganirl.pipeline`) adds::

    split.json          the training and held-out demonstration episodes
    summary.json        metric 1 and metric 2 (:class:`~acganirl.summary.RunSummary`), written last
    metrics.csv         every true-reward evaluation of every phase
    learning_curve.png  the evaluations, drawn
    reward.msgpack      r_phi (:mod:`acganirl.reward_export`)
    policy.msgpack      pi_k's final actor, for ``acganirl evaluate``
    virtual_demos.npz   D_vir: arrays obs and actions
    virtual.json        D_vir's interactions and wall time (ac-gan-irl: its episodes' returns and lengths)
    sample_quality.json what the bench report measured of D_vir (:mod:`acganirl.sample_quality.record`)
    irl_start.json      the run's counter when the IRL phase started
    extensions.json     every raise of the run's budget
    generator_from.json the run whose generator phase and D_vir this run started from (bench)
    generator/, irl/    the learner phases' own folders (named after the phases)
    irl_probe/          the probe's learner folder (``probe_share``; its state is in irl/'s checkpoint)

and ``acganirl bench`` adds ``bench.json`` (every attempt) and ``error.json`` (the last
attempt's error, while it failed).
"""

from __future__ import annotations

from acganirl.algorithms import GENERATOR, IRL_PHASE

# --- a learner's folder ------------------------------------------------------------------------
CONFIG = "config.json"
PROVENANCE = "provenance.json"
METRICS = "metrics.csv"
EPISODES = "episodes.csv"
LOSSES = "losses.csv"
TENSORBOARD = "tb"
CHECKPOINT = "checkpoint.pkl"
RESULT = "result.json"
PROFILE = "profile.json"
REWARD_CHECK = "reward_check.json"
REWARD_FROM = "reward_from.json"

# --- a pipeline run's folder -------------------------------------------------------------------
SPLIT = "split.json"
SUMMARY = "summary.json"
LEARNING_CURVE = "learning_curve.png"
REWARD = "reward.msgpack"
POLICY = "policy.msgpack"
VIRTUAL_DEMOS = "virtual_demos.npz"
VIRTUAL_META = "virtual.json"
SAMPLE_QUALITY = "sample_quality.json"
IRL_START = "irl_start.json"
EXTENSIONS = "extensions.json"
GENERATOR_FROM = "generator_from.json"
"""A run that started from another run's generator phase (:mod:`acganirl.bench.generator_reuse`): that run."""
GENERATOR_DIR = GENERATOR
IRL_DIR = IRL_PHASE
PROBE_DIR = "irl_probe"

# --- a retrain's folder (acganirl retrain), inside its run's folder ----------------------------
RETRAIN_LEARNERS = ("policy", "generator", "expert")
"""Whose settings a retrain takes: pi_k's (the IRL phase's learner), the AC generator's, or the env's expert recipe."""


def retrain_folder_name(seed: int, learner: str = "policy", demo_share: float = 0.0) -> str:
    """``retrain-sSEED`` with pi_k's settings, else ``retrain-LEARNER-sSEED``; ``-demosSHARE`` before the seed
    where a share of every batch comes from the demonstrations (``retrain-expert-demos0.5-s1``)."""
    parts = ["retrain"] + ([learner] if learner != "policy" else []) + ([f"demos{demo_share:g}"] if demo_share else [])
    return "-".join(parts + [f"s{seed}"])


# --- an expert run's folder (acganirl expert) adds --------------------------------------------
EXPERT_LEVELS = "expert_levels.json"
"""The levels the run shipped, [[set name, target], ...]: a resumed run never ships them again."""

# --- written by acganirl bench -----------------------------------------------------------------
BENCH_RECORD = "bench.json"
BENCH_ERROR = "error.json"

"""Prediction: sample the learned policy's plans, decode them, and reduce them to K trajectories by clustering.

For each scene: the reward model gives the path and goal maps; ``n_samples`` plans are
drawn from the soft-optimal policy (:func:`~.planning.sample_plans`); their end cells are
the goal hypotheses; each plan is decoded into a continuous trajectory
(:mod:`.decoder`); K-means (Lloyd's algorithm, ``KMEANS_ITERATIONS`` iterations, started
at K farthest-point seeds from the sample nearest the mean, so it is deterministic)
groups the decoded trajectories, and the K cluster means, ordered by cluster size, are
the prediction.

K = 1, the best single guess, is one of :data:`SINGLE_GUESSES`:

* ``largest-cluster`` (the default): the mean of the largest of the ``MODE_CLUSTERS`` = 5
  K-means clusters, i.e. the first of the K = 5 trajectories: the mode with the most
  probability mass under the model, its share of the samples estimating that mass;
* ``likeliest-plan``: the decoded trajectory of the sampled plan with the highest
  log-probability under the soft-optimal policy (:func:`~.planning.sample_plans`);
* ``sample-mean``: the mean of all decoded samples, which averages distinct goals into
  a path that none of them takes.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import jax
import jax.numpy as jnp
import numpy as np

from acganirl.errors import UserError
from acganirl.forecast.decoder import TrajectoryDecoder, history_features, plan_polyline
from acganirl.forecast.features import constant_velocity
from acganirl.forecast.model import SceneReward
from acganirl.forecast.planning import sample_plans

KMEANS_ITERATIONS = 10
MODE_CLUSTERS = 5
SINGLE_GUESSES = ("largest-cluster", "likeliest-plan", "sample-mean")
SINGLE_GUESS = "largest-cluster"


def kmeans(points, k: int, iterations: int = KMEANS_ITERATIONS):
    """Cluster points [n, D] into k; returns (means [k, D] ordered by size, sizes [k]) (jnp; vmap over scenes)."""
    first = jnp.argmin(jnp.sum((points - points.mean(0)) ** 2, -1))

    def add_seed(carry, _):
        chosen, nearest = carry
        nxt = jnp.argmax(nearest)
        return (chosen, jnp.minimum(nearest, jnp.sum((points - points[nxt]) ** 2, -1))), nxt

    start = jnp.sum((points - points[first]) ** 2, -1)
    _, rest = jax.lax.scan(add_seed, (first, start), None, length=k - 1)
    means = points[jnp.concatenate([first[None], rest])]

    def lloyd(means, _):
        assign = jnp.argmin(jnp.sum((points[:, None] - means[None]) ** 2, -1), -1)
        one_hot = jax.nn.one_hot(assign, k)
        sizes = one_hot.sum(0)
        new = (one_hot.T @ points) / jnp.maximum(sizes, 1.0)[:, None]
        return jnp.where(sizes[:, None] > 0, new, means), None

    means, _ = jax.lax.scan(lloyd, means, None, length=iterations)
    assign = jnp.argmin(jnp.sum((points[:, None] - means[None]) ** 2, -1), -1)
    sizes = jax.nn.one_hot(assign, k).sum(0)
    order = jnp.argsort(-sizes)
    return means[order], sizes[order]


def single_guesses(decoded, log_probs, largest_cluster):
    """{name: [F, 2]} each of :data:`SINGLE_GUESSES` from decoded samples [n, F, 2], their plans'
    log-probabilities [n] and the largest cluster's mean [F, 2] (module docstring)."""
    return {"largest-cluster": largest_cluster, "likeliest-plan": decoded[jnp.argmax(log_probs)],
            "sample-mean": decoded.mean(0)}


@dataclass(frozen=True)
class Forecast:
    """Predictions for N scenes: ``by_k`` {K: [N, K, F, 2]} (K = 1 is the chosen single guess), ``single``
    {name: [N, F, 2]} every single guess, ``goals`` [N, n_samples] the sampled plans' end cells, and the
    reward maps ``path_maps``, ``goal_maps`` [N, G, G]."""

    by_k: dict
    single: dict
    goals: np.ndarray
    path_maps: np.ndarray
    goal_maps: np.ndarray


def make_predictor(reward_net: SceneReward, decoder_net: TrajectoryDecoder, grid, horizon: int, n_samples: int,
                   ks: tuple[int, ...], single_guess: str = SINGLE_GUESS):
    """One scene's prediction, (reward params, decoder params, key, inputs [G, G, C], history [D], cv [F, 2]) ->
    ({K: trajectories [K, F, 2]}, {single guess: [F, 2]}, goal cells [n_samples], path map [G, G],
    goal map [G, G]); vmap over scenes."""
    check_single_guess(single_guess)
    centres = jnp.asarray(grid.centres().reshape(-1, 2), jnp.float32)
    start = grid.start_cell
    n_future = decoder_net.n_future
    cluster_counts = sorted(set(ks) - {1} | {MODE_CLUSTERS})

    def one(reward_params, decoder_params, key, inputs, history, cv):
        path, goal = reward_net.apply(reward_params, inputs)
        cells, lengths, log_probs = sample_plans(key, path, goal, start, horizon, n_samples)
        polylines = jax.vmap(plan_polyline, in_axes=(None, 0, 0))(centres, cells, lengths)
        decoded = decoder_net.apply(decoder_params, polylines, jnp.broadcast_to(history, (n_samples, *history.shape)),
                                    jnp.broadcast_to(cv, (n_samples, *cv.shape)))
        flat = decoded.reshape(n_samples, -1)
        clustered = {k: kmeans(flat, k)[0].reshape(k, n_future, 2) for k in cluster_counts}
        single = single_guesses(decoded, log_probs, clustered[MODE_CLUSTERS][0])
        out = {k: single[single_guess][None] if k == 1 else clustered[k] for k in ks}
        return out, single, cells[jnp.arange(n_samples), lengths], path, goal

    return one


@lru_cache(maxsize=8)
def compiled_predictor(reward_config, decoder_config, n_future: int, grid, horizon: int, n_samples: int,
                       ks: tuple[int, ...], single_guess: str):
    """The jitted, scene-vmapped predictor of these settings, made once per process: parameters are its
    arguments, not constants, so another run's parameters (or a second call) reuse the compiled program."""
    one = make_predictor(SceneReward.from_config(reward_config),
                         TrajectoryDecoder(n_future, decoder_config.hidden), grid, horizon, n_samples, ks, single_guess)
    return jax.jit(jax.vmap(one, in_axes=(None, None, 0, 0, 0, 0)))


def check_single_guess(name: str) -> str:
    if name not in SINGLE_GUESSES:
        raise UserError(f"unknown single guess {name!r}: use {', '.join(SINGLE_GUESSES)}")
    return name


def predict(scenes, inputs, reward_config, reward_params, decoder_config, decoder_params, grid, horizon: int,
            n_samples: int = 200, ks: tuple[int, ...] = (1, 5, 10), seed: int = 0, batch: int = 32,
            single_guess: str = SINGLE_GUESS) -> Forecast:
    """K trajectories per scene for each K in ``ks``, every single guess, the sampled goal cells and the maps.

    Scenes go ``batch`` at a time (the last batch padded with copies of its first scene, whose predictions
    are dropped), so one compiled program serves every batch."""
    n_future = scenes.n_future
    batched = compiled_predictor(reward_config, decoder_config, n_future, grid, horizon, n_samples, tuple(ks),
                                 check_single_guess(single_guess))
    history = history_features(scenes.past, scenes.dt)
    cv = constant_velocity(scenes.past, scenes.dt, n_future).astype(np.float32)
    keys = jax.random.split(jax.random.PRNGKey(seed), len(scenes))
    inputs = np.asarray(inputs, np.float32)
    parts = []
    for i in range(0, len(scenes), batch):
        index = np.arange(i, i + batch)
        index = np.where(index < len(scenes), index, i)
        chunk = jax.device_get(batched(reward_params, decoder_params, keys[index], inputs[index], history[index],
                                       cv[index]))
        parts.append(jax.tree.map(lambda x: x[: min(batch, len(scenes) - i)], chunk))
    out, single, goals, paths, goal_maps = (jax.tree.map(lambda *xs: np.concatenate(xs), *field)
                                            for field in zip(*parts))
    return Forecast(out, single, goals, paths, goal_maps)

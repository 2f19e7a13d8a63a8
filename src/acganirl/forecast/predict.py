"""Prediction: sample the learned policy's plans, decode them, and reduce them to K trajectories by clustering.

For each scene: the reward model gives the path and goal maps; ``n_samples`` plans are
drawn from the soft-optimal policy (:func:`~.planning.sample_plans`); their end cells are
the goal hypotheses; each plan is decoded into a continuous trajectory
(:mod:`.decoder`); K-means (Lloyd's algorithm, ``KMEANS_ITERATIONS`` iterations, started
at K farthest-point seeds from the sample nearest the mean, so it is deterministic)
groups the decoded trajectories, and the K cluster means, ordered by cluster size, are
the prediction. K = 1 is the mean of all decoded samples.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from acganirl.forecast.decoder import TrajectoryDecoder, history_features, plan_polyline
from acganirl.forecast.features import constant_velocity
from acganirl.forecast.model import SceneReward
from acganirl.forecast.planning import sample_plans

KMEANS_ITERATIONS = 10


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


def make_predictor(reward_net: SceneReward, reward_params, decoder_net: TrajectoryDecoder, decoder_params, grid,
                   horizon: int, n_samples: int, ks: tuple[int, ...]):
    """One scene's prediction, (key, inputs [G, G, C], history [D], cv [F, 2]) ->
    ({K: trajectories [K, F, 2]}, goal cells [n_samples], path map [G, G], goal map [G, G]); vmap over scenes."""
    centres = jnp.asarray(grid.centres().reshape(-1, 2), jnp.float32)
    start = grid.start_cell
    n_future = decoder_net.n_future

    def one(key, inputs, history, cv):
        path, goal = reward_net.apply(reward_params, inputs)
        cells, lengths = sample_plans(key, path, goal, start, horizon, n_samples)
        polylines = jax.vmap(plan_polyline, in_axes=(None, 0, 0))(centres, cells, lengths)
        decoded = decoder_net.apply(decoder_params, polylines, jnp.broadcast_to(history, (n_samples, *history.shape)),
                                    jnp.broadcast_to(cv, (n_samples, *cv.shape)))
        flat = decoded.reshape(n_samples, -1)
        out = {k: kmeans(flat, k)[0].reshape(k, n_future, 2) for k in ks}
        return out, cells[jnp.arange(n_samples), lengths], path, goal

    return one


def predict(scenes, inputs, reward_config, reward_params, decoder_config, decoder_params, grid, horizon: int,
            n_samples: int = 200, ks: tuple[int, ...] = (1, 5, 10), seed: int = 0, batch: int = 32):
    """K trajectories per scene for each K in ``ks``: {K: [N, K, F, 2]}, plus goal cells [N, n_samples] and maps."""
    n_future = scenes.n_future
    one = make_predictor(SceneReward(reward_config.widths, reward_config.kernel), reward_params,
                         TrajectoryDecoder(n_future, decoder_config.hidden), decoder_params, grid, horizon,
                         n_samples, ks)
    batched = jax.jit(jax.vmap(one))
    history = history_features(scenes.past, scenes.dt)
    cv = constant_velocity(scenes.past, scenes.dt, n_future).astype(np.float32)
    keys = jax.random.split(jax.random.PRNGKey(seed), len(scenes))
    results = {k: [] for k in ks}
    goals, paths, goal_maps = [], [], []
    for i in range(0, len(scenes), batch):
        s = slice(i, i + batch)
        out, g, p, gm = batched(keys[s], jnp.asarray(inputs[s]), jnp.asarray(history[s]), jnp.asarray(cv[s]))
        for k in ks:
            results[k].append(np.asarray(out[k]))
        goals.append(np.asarray(g))
        paths.append(np.asarray(p))
        goal_maps.append(np.asarray(gm))
    return ({k: np.concatenate(v) for k, v in results.items()}, np.concatenate(goals), np.concatenate(paths),
            np.concatenate(goal_maps))

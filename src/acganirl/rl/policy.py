"""The deterministic actor mu_theta on the host, in numpy.

Acting one observation at a time through ``jax.jit`` costs 110 to 140 us of
dispatch per call on the development CPU; the same forward pass in numpy costs
about 9 us (``benchmarks/throughput.py``).
The host loop (collection, evaluation, demonstration recording) therefore acts
with a numpy copy of the actor's parameters, refreshed after each update call;
the jitted update uses the Flax module. Both compute
a = center + half_range * tanh(MLP(normalize(s))) (see :class:`acganirl.nets.Actor`).
"""

from __future__ import annotations

import numpy as np

from acganirl.rl.normalizer import normalize


class HostActor:
    """Numpy forward pass of :class:`acganirl.nets.Actor` parameters."""

    def __init__(self, actor_params, low, high, obs_stats=None):
        dense = actor_params["params"]["MLP_0"]
        names = sorted(dense, key=lambda name: int(name.split("_")[1]))
        self.layers = [(np.asarray(dense[n]["kernel"], np.float32), np.asarray(dense[n]["bias"], np.float32)) for n in names]
        low, high = np.asarray(low, np.float32), np.asarray(high, np.float32)
        self.center, self.half_range = (high + low) / 2, (high - low) / 2
        self.obs_stats = obs_stats

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, np.float32)
        if self.obs_stats is not None:
            x = normalize(x, self.obs_stats)
        for kernel, bias in self.layers[:-1]:
            x = np.maximum(x @ kernel + bias, 0.0)
        kernel, bias = self.layers[-1]
        return self.center + self.half_range * np.tanh(x @ kernel + bias)

"""Two-sample statistics between sets of feature rows: MMD, a classifier test, nearest-neighbour distance.

The rows here are (s, a) pairs, x = [s, a], standardised by one reference set's
per-dimension mean and std (:class:`Standardiser`), so that no dimension
dominates a distance through its units.

Every test treats rows as independent draws. Pairs from one episode are not:
between two sets of whole episodes of one expert, the permutation p-value comes
out smaller and the classifier's accuracy larger than independent draws would
give. Comparing two sets of expert episodes with the same statistics measures
that floor.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np
import optax

from acganirl.nets import MLP
from acganirl.optim import apply_gradients
from acganirl.pairs import MIN_STD

DEFAULT_MAX_SIZE = 2_000
"""Rows drawn from each set (without replacement) when it holds more: keeps an N x N kernel small."""


@dataclass(frozen=True)
class Standardiser:
    """x -> (x - mean) / max(std, MIN_STD), with the statistics of a reference set."""

    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def fit(cls, reference: np.ndarray) -> "Standardiser":
        reference = np.asarray(reference, np.float64)
        return cls(reference.mean(0), np.maximum(reference.std(0), MIN_STD))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x, np.float64) - self.mean) / self.std


def subsample(x: np.ndarray, max_size: int, rng: np.random.Generator) -> np.ndarray:
    """``max_size`` rows of ``x`` drawn without replacement, or ``x`` itself when it is no larger."""
    return x if len(x) <= max_size else x[rng.choice(len(x), max_size, replace=False)]


def squared_distances(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """D[i, j] = ||x_i - y_j||^2, clipped at 0 against rounding."""
    d = (x * x).sum(1)[:, None] + (y * y).sum(1)[None, :] - 2.0 * x @ y.T
    return np.maximum(d, 0.0)


def median_distance(x: np.ndarray) -> float:
    """The median of ||x_i - x_j|| over the pairs i < j: the RBF bandwidth of the median heuristic."""
    d = squared_distances(x, x)[np.triu_indices(len(x), k=1)]
    return float(np.sqrt(np.median(d)))


# --- maximum mean discrepancy --------------------------------------------------------------------
@dataclass(frozen=True)
class MMDResult:
    mmd2: float
    """The unbiased estimate MMD^2_u (near zero, and sometimes below it, for one distribution)."""
    p_value: float
    bandwidth: float
    permutations: int


def mmd_test(x: np.ndarray, y: np.ndarray, bandwidth: float | None = None, permutations: int = 200, seed: int = 0,
             max_size: int = DEFAULT_MAX_SIZE, chunk: int = 50) -> MMDResult:
    """Maximum mean discrepancy between the rows of ``x`` (n) and ``y`` (m) with a permutation p-value.

    With k(u, v) = exp(-||u - v||^2 / (2 sigma^2)) (sigma: ``bandwidth``, default the median
    distance of the pooled rows), the unbiased estimate (Gretton et al. 2012, eq. 3) is

        MMD^2_u = sum_{i != j} k(x_i, x_j) / (n (n - 1)) + sum_{i != j} k(y_i, y_j) / (m (m - 1))
                  - 2 sum_{i, j} k(x_i, y_j) / (n m),

    and p = (1 + #{permutations with MMD^2_u >= the observed one}) / (1 + permutations), each
    permutation relabelling the pooled rows into sets of sizes n and m. For a labelling
    a in {0, 1}^N (n ones) of the pooled kernel matrix K, with r = K 1 and T = 1' K 1 (k(u, u) = 1):
    the three sums are a'Ka - n, T - 2 a'r + a'Ka - m and a'r - a'Ka, so each permutation
    costs one row of one matrix product.
    """
    rng = np.random.default_rng(seed)
    x = subsample(np.asarray(x, np.float64), max_size, rng)
    y = subsample(np.asarray(y, np.float64), max_size, rng)
    n, m = len(x), len(y)
    if n < 2 or m < 2:
        raise ValueError(f"MMD needs at least 2 rows in each set, got {n} and {m}")
    z = np.concatenate([x, y])
    sigma = median_distance(z) if bandwidth is None else float(bandwidth)
    kernel = np.exp(-squared_distances(z, z) / (2.0 * max(sigma, 1e-12) ** 2))
    row_sums = kernel.sum(1)
    total = row_sums.sum()

    def statistic(labels: np.ndarray) -> np.ndarray:  # labels: (P, N) in {0, 1}, n ones per row
        aka = ((labels @ kernel) * labels).sum(1)
        ar = labels @ row_sums
        xx, yy, xy = aka - n, total - 2 * ar + aka - m, ar - aka
        return xx / (n * (n - 1)) + yy / (m * (m - 1)) - 2 * xy / (n * m)

    observed = float(statistic(np.concatenate([np.ones(n), np.zeros(m)])[None])[0])
    exceed = 0
    for start in range(0, permutations, chunk):
        size = min(chunk, permutations - start)
        labels = np.zeros((size, n + m))
        picks = np.argsort(rng.random((size, n + m)), axis=1)[:, :n]  # a uniform n-subset per row
        np.put_along_axis(labels, picks, 1.0, axis=1)
        exceed += int((statistic(labels) >= observed).sum())
    return MMDResult(observed, (1 + exceed) / (1 + permutations), sigma, permutations)


# --- classifier two-sample test --------------------------------------------------------------------
def classifier_accuracy(x: np.ndarray, y: np.ndarray, seed: int = 0, max_size: int = DEFAULT_MAX_SIZE,
                        test_share: float = 0.3, hidden: tuple[int, ...] = (64, 64), steps: int = 1_500,
                        batch_size: int = 256, learning_rate: float = 1e-3) -> float:
    """Held-out accuracy of a fresh MLP trained to tell the rows of ``x`` from those of ``y``.

    Both sets are cut to the same size (balanced classes, at most ``max_size`` each), shuffled
    together and split; the MLP (ReLU layers ``hidden``, one logit) minimises binary cross-entropy
    with Adam for ``steps`` minibatches of the training part, and is scored on the other part
    (label x when logit > 0). 0.5 means the classifier finds nothing that tells the sets apart.
    """
    rng = np.random.default_rng(seed)
    size = min(len(x), len(y), max_size)
    rows = np.concatenate([subsample(np.asarray(x, np.float32), size, rng),
                           subsample(np.asarray(y, np.float32), size, rng)])
    labels = np.concatenate([np.ones(size), np.zeros(size)]).astype(np.float32)
    order = rng.permutation(2 * size)
    n_test = max(2, int(round(test_share * 2 * size)))
    test, train = order[:n_test], order[n_test:]
    batches = rng.integers(0, len(train), size=(steps, min(batch_size, len(train))))
    train_and_score = _classifier_trainer(tuple(hidden), learning_rate)
    logits = train_and_score(jnp.asarray(rows[train]), jnp.asarray(labels[train]), jnp.asarray(batches),
                             jnp.asarray(rows[test]), jax.random.key(seed))
    return float(np.mean((np.asarray(logits) > 0) == (labels[test] > 0.5)))


@functools.lru_cache(maxsize=8)
def _classifier_trainer(hidden: tuple[int, ...], learning_rate: float):
    """A jitted (rows, labels, batches, test_rows, key) -> test logits, after one Adam step per row of
    ``batches`` (indices into ``rows``); cached so that repeated tests of one shape compile once."""
    net, optimizer = MLP(hidden, 1), optax.adam(learning_rate)

    def loss(params, rows, labels):
        return optax.sigmoid_binary_cross_entropy(net.apply(params, rows)[:, 0], labels).mean()

    @jax.jit
    def train_and_score(rows, labels, batches, test_rows, key):
        params = net.init(key, rows[:1])

        def step(carry, idx):
            params, opt_state = carry
            grads = jax.grad(loss)(params, rows[idx], labels[idx])
            return apply_gradients(optimizer, params, opt_state, grads), None

        (params, _), _ = jax.lax.scan(step, (params, optimizer.init(params)), batches)
        return net.apply(params, test_rows)[:, 0]

    return train_and_score


# --- nearest neighbours ---------------------------------------------------------------------------
def mean_nearest_distance(x: np.ndarray, reference: np.ndarray, chunk: int = 1_024) -> float:
    """(1 / n) sum_i min_j ||x_i - reference_j||: how far the rows of ``x`` lie, on average, from the reference set."""
    x, reference = np.asarray(x, np.float64), np.asarray(reference, np.float64)
    nearest = [np.sqrt(squared_distances(x[i:i + chunk], reference).min(1)) for i in range(0, len(x), chunk)]
    return float(np.concatenate(nearest).mean())

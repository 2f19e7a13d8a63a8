"""The reward model: a small CNN scene encoder, a path and a goal reward per cell, trained through the planner.

:class:`SceneReward` maps a scene's [G, G, C] inputs (:mod:`.features`) to two [G, G]
maps: ``path`` (paid by each move out of a cell) and ``goal`` (paid by ending there;
:mod:`.planning`). ReLU convolutions (``kernel`` x ``kernel``, :class:`PatchConv`: parameters laid out
as Dense layers on the patches around each cell, as :class:`acganirl.grid.reward_models.ConvReward`'s)
give per-cell features; a 1 x 1 head gives the two rewards. No pretrained backbone.

Training (deep MaxEnt IRL): minimise the negative log-likelihood of the expert plans
under the soft-optimal planner of the predicted maps (:func:`~.planning.plan_log_likelihood`),
whose gradient in the maps is the visitation difference. A scene may hold several plans
(``cells`` [N, P, T + 1]) with weights [N, P]: the real plan, and optionally the AC
generator's virtual plan in the same scene (:mod:`.virtual`), weighted ``virtual_weight``.
The scene's encoder and planner then run once for all its plans, so virtual plans cost
almost nothing per step. The loss is sum(weights * NLL) / sum(weights) over a batch.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax

from acganirl.errors import NonFiniteLoss, UserError
from acganirl.forecast.planning import plan_log_likelihood
from acganirl.optim import apply_gradients
from acganirl.rundir import CsvLog

HISTORY_FIELDS = ("step", "epoch", "train_nll", "val_nll", "scenes_per_s", "wall_s")


class PatchConv(nn.Module):
    """A ``kernel`` x ``kernel`` 'SAME' convolution of a [G, G, C] map, its parameters laid out as a Dense layer
    on each cell's patches (kernel [k * k * C, features]: patch offsets row-major, channels inner), so that
    ``nn.Dense(features)(patches(x, k))`` and this layer share parameters (and gave the same outputs, bit for
    bit, on the committed highway-env model). Computed as a convolution: on the 2-core CPU (loaded), for 64
    scenes of 25 x 25 cells and 32 channels, the reward maps took 96-103 ms against 350-383 ms with the
    patches' matmul, and a training step (loss and gradient, planner included) 1,029-1,086 ms against
    1,206-1,220 ms."""

    features: int
    kernel: int = 3

    @nn.compact
    def __call__(self, x):
        channels = x.shape[-1]
        weights = self.param("kernel", nn.initializers.lecun_normal(),
                             (self.kernel * self.kernel * channels, self.features))
        bias = self.param("bias", nn.initializers.zeros_init(), (self.features,))
        filters = weights.reshape(self.kernel, self.kernel, channels, self.features)
        pad = (self.kernel // 2, self.kernel - 1 - self.kernel // 2)
        out = jax.lax.conv_general_dilated(x[None], filters, (1, 1), (pad, pad),
                                           dimension_numbers=("NHWC", "HWIO", "NHWC"))[0]
        return out + bias


class SceneReward(nn.Module):
    """[G, G, C] scene inputs -> (path [G, G], goal [G, G]).

    The last ``pointwise_layers`` of ``widths`` are per-cell (a Dense layer on each cell's features, a 1 x 1
    convolution) instead of ``kernel`` x ``kernel``."""

    widths: Sequence[int] = (32, 32, 32, 32)
    kernel: int = 3
    pointwise_layers: int = 0

    @classmethod
    def from_config(cls, config: "RewardTrainConfig") -> "SceneReward":
        return cls(config.widths, config.kernel, config.pointwise_layers)

    @nn.compact
    def __call__(self, inputs):
        x = inputs
        spatial = len(self.widths) - self.pointwise_layers
        for i, width in enumerate(self.widths):
            name = f"Dense_{i}"
            layer = PatchConv(width, self.kernel, name=name) if i < spatial else nn.Dense(width, name=name)
            x = nn.relu(layer(x))
        out = nn.Dense(2, name=f"Dense_{len(self.widths)}")(x)
        return out[..., 0], out[..., 1]


@dataclass(frozen=True)
class RewardTrainConfig:
    """Reward training: up to 100 epochs at learning rate 1e-3, loss logged every 100 steps; the parameters kept
    are those of the epoch with the lowest validation NLL, and training stops after ``patience`` epochs without
    a new lowest."""

    epochs: int = 100
    learning_rate: float = 1e-3
    batch_size: int = 64
    """Scenes per step (64 ran 1.2x faster per scene than 32 on the 2-core CPU, 128 a further 1.2x)."""
    horizon: int = 40
    """T, the most moves a plan makes; expert paths longer than this are cut (README reports how many)."""
    widths: tuple[int, ...] = (32, 32, 32, 32)
    kernel: int = 3
    pointwise_layers: int = 0
    """How many of the last layers of ``widths`` are per-cell (1 x 1) rather than ``kernel`` x ``kernel``."""
    virtual_weight: float = 1.0
    """Weight of one virtual plan's log-likelihood relative to one real plan's."""
    log_every: int = 100
    patience: int = 20
    """Epochs without a lower validation NLL before training stops (0: run every epoch). On the highway-env set
    the validation NLL was lowest at epoch 50 (2.18) and training stopped after epoch 70 (2.39)."""
    seed: int = 0


def check_reward_config(config: RewardTrainConfig) -> None:
    """One-line errors for encoder settings a run cannot use."""
    if not 0 <= config.pointwise_layers <= len(config.widths):
        raise UserError(f"reward.pointwise_layers must be between 0 and the {len(config.widths)} layers of "
                        f"reward.widths, got {config.pointwise_layers}")


def make_loss(net: SceneReward, horizon: int):
    """Weighted mean negative log-likelihood of a batch of plans."""

    def scene_nll(params, inputs, cells, actions):
        path, goal = net.apply(params, inputs)
        return -plan_log_likelihood(path, goal, cells, actions, horizon)  # [P]

    def loss(params, inputs, cells, actions, weights):
        nll = jax.vmap(scene_nll, in_axes=(None, 0, 0, 0))(params, inputs, cells, actions)
        return jnp.sum(weights * nll) / jnp.sum(weights)

    return loss


def train_reward(inputs, cells, actions, config: RewardTrainConfig, weights=None, validation=None, log=print,
                 run=None, checkpoint_every: int = 10):
    """Fit :class:`SceneReward` to plans; returns (params, history rows).

    ``inputs`` [N, G, G, C], ``cells``/``actions`` [N, P, T + 1] (P plans per scene, each as
    :func:`~.grid.padded_expert_paths` makes them), ``weights`` [N, P] (default 1); ``validation`` =
    (inputs, cells, actions) for the per-epoch validation NLL, which picks the parameters returned (the
    lowest's) and stops training after ``config.patience`` epochs without a new lowest.
    With a :class:`~acganirl.rundir.RunDir` ``run``, the history goes to ``training.csv`` and the state
    (params, optimiser, epoch, shuffling generator, the best epoch so far) is checkpointed atomically
    every ``checkpoint_every`` epochs and when training stops; a run with a checkpoint continues from it.
    """
    net = SceneReward.from_config(config)
    key = jax.random.PRNGKey(config.seed)
    params = net.init(key, jnp.asarray(inputs[:1][0]))
    optimiser = optax.adam(config.learning_rate)
    opt_state = optimiser.init(params)
    loss_fn = make_loss(net, config.horizon)
    weights = np.ones(cells.shape[:2], np.float32) if weights is None else np.asarray(weights, np.float32)

    @jax.jit
    def update(params, opt_state, batch):
        value, grads = jax.value_and_grad(loss_fn)(params, *batch)
        return *apply_gradients(optimiser, params, opt_state, grads), value

    evaluate = jax.jit(loss_fn)
    rng = np.random.default_rng(config.seed)
    history, step, first_epoch, done_before, wall_before = [], 0, 0, 0, 0.0
    best = {"val_nll": float("inf"), "epoch": -1, "params": params}
    if run is not None and run.has_checkpoint():
        state = run.load_checkpoint()
        params, opt_state = state["params"], state["opt_state"]
        rng.bit_generator.state = state["rng"]
        history, step, first_epoch, best = state["history"], state["step"], state["epoch"], state["best"]
        done_before, wall_before = step, state.get("wall_s", 0.0)
        log(f"resuming reward training at epoch {first_epoch} (step {step})")
    csv = None if run is None else CsvLog(run.path / "training.csv", list(HISTORY_FIELDS))
    if csv is not None:
        csv.truncate(len(history))
    start = time.perf_counter()
    n = len(inputs)
    batches = max(1, n // config.batch_size)

    def speed() -> float:
        return (step - done_before) * config.batch_size / max(time.perf_counter() - start, 1e-9)

    def wall() -> float:
        """Seconds of training, earlier invocations included."""
        return wall_before + time.perf_counter() - start

    def record(row: dict) -> None:
        row["wall_s"] = wall()
        history.append(row)
        if csv is not None:
            csv.append(row)

    def save(epoch: int) -> None:
        if run is not None:
            run.save_checkpoint({"params": jax.device_get(params), "opt_state": jax.device_get(opt_state),
                                 "rng": rng.bit_generator.state, "history": history, "step": step,
                                 "epoch": epoch, "best": jax.device_get(best), "wall_s": wall()})

    def patience_spent(epoch: int) -> bool:
        return validation is not None and config.patience > 0 and epoch - best["epoch"] > config.patience

    for epoch in range(first_epoch, config.epochs):
        if patience_spent(epoch):
            break
        order = rng.permutation(n)
        for b in range(batches):
            idx = order[b * config.batch_size:(b + 1) * config.batch_size]
            params, opt_state, value = update(params, opt_state, (inputs[idx], cells[idx], actions[idx], weights[idx]))
            step += 1
            if step % config.log_every == 0:
                value = float(value)
                if not np.isfinite(value):
                    raise NonFiniteLoss(f"reward training loss became {value} at step {step}")
                record({"step": step, "epoch": epoch, "train_nll": value, "val_nll": "", "scenes_per_s": speed()})
                log(f"step {step}  epoch {epoch + 1}/{config.epochs}  nll {value:.3f}  {speed():.0f} scenes/s")
        if validation is not None:
            val = _batched_mean(evaluate, params, *validation, batch=256)
            record({"step": step, "epoch": epoch, "train_nll": "", "val_nll": val, "scenes_per_s": speed()})
            if val < best["val_nll"]:
                best = {"val_nll": val, "epoch": epoch, "params": params}
            log(f"epoch {epoch + 1}/{config.epochs}  validation nll {val:.3f}  (lowest {best['val_nll']:.3f} at "
                f"epoch {best['epoch'] + 1})")
        if (epoch + 1) % checkpoint_every == 0 or epoch + 1 == config.epochs or patience_spent(epoch + 1):
            save(epoch + 1)
    if validation is None:
        return params, history
    return best["params"], history


def _batched_mean(evaluate, params, inputs, cells, actions, batch: int) -> float:
    total, count = 0.0, 0
    for i in range(0, len(inputs), batch):
        w = np.ones(cells[i:i + batch].shape[:2], np.float32)
        total += float(evaluate(params, inputs[i:i + batch], cells[i:i + batch], actions[i:i + batch], w)) * w.sum()
        count += w.sum()
    return total / max(count, 1)


def reward_maps(params, inputs, config: RewardTrainConfig, batch: int = 256):
    """(path, goal) [N, G, G] of every scene."""
    net = SceneReward.from_config(config)
    apply = jax.jit(jax.vmap(lambda x: net.apply(params, x)))
    paths, goals = zip(*(apply(jnp.asarray(inputs[i:i + batch])) for i in range(0, len(inputs), batch)))
    return np.concatenate(paths), np.concatenate(goals)

"""Frozen configuration dataclasses, one docstring per field: the actor-critic and its run, and the
pipeline's phases (the discriminators, the noise GAN, r_phi, behaviour cloning).

They import nothing of JAX, so a config can be built, checked and parsed from the command
line without loading the learner. Anything that changes an array shape (widths, batch size, number of critics,
updates per call) is static for ``jax.jit``; changing it compiles a new update.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Literal


@dataclass(frozen=True)
class AgentConfig:
    """The DDPG actor-critic (paper Alg. 1), with TD3 as a flag."""

    hidden: tuple[int, ...] = (256, 256)
    """Widths of the fully connected ReLU layers of actor and critic (the paper uses two layers)."""
    actor_lr: float = 3e-4
    """Adam learning rate of the actor mu_theta (the paper's best value, Sec. IV.A)."""
    critic_lr: float = 3e-4
    """Adam learning rate of the critic Q_phi."""
    gamma: float = 0.99
    """Discount in the target value y = r + gamma * Q'(s', mu'(s')) (eq. 11). The paper uses 0.9."""
    tau: float = 0.005
    """Soft-update rate of the target networks (eqs. 14-15)."""
    batch_size: int = 256
    """Minibatch size N of eqs. 12-13."""
    td3: bool = False
    """TD3: twin critics (min of two targets), target policy smoothing and a delayed actor."""
    policy_delay: int = 2
    """With ``td3``: critic steps per actor step (and per target update)."""
    target_noise: float = 0.2
    """With ``td3``: std of the Gaussian smoothing noise on mu'(s'), as a fraction of the action half-range."""
    target_noise_clip: float = 0.5
    """With ``td3``: clip of the smoothing noise, as a fraction of the action half-range."""
    critic_layer_norm: bool = False
    """LayerNorm in each hidden layer of the critic (Ball et al. 2023, RLPD): it bounds Q on actions that no
    transition of the batch took, the overestimation that a batch of demonstration transitions invites."""
    bc_weight: float = 0.0
    """Weight of a Q-filtered behaviour-cloning term in the actor's loss (eq. 13), over the demonstration rows
    of every batch (``TrainConfig.demo_share``): bc_weight * mean|Q| * mean_d 1[Q_1(s_d, a_d) > Q_1(s_d,
    mu(s_d))] * mean_j ((mu(s_d) - a_d)_j / half_range_j)^2. The filter (Nair et al. 2018) clones a demonstrated
    action only where the critic values it above the actor's own, so the term fades where the actor does better;
    the scale mean|Q| (held constant in the gradient) makes 0.4 TD3+BC's alpha = 2.5 (Fujimoto and Gu 2021).
    0 turns it off and leaves the loss as eq. 13."""
    scan_unroll: int = 2
    """Scan steps unrolled per loop iteration of the jitted update (2 ran 15% faster than 1 on the 2-core development CPU; BENCHMARKS.md)."""

    @property
    def n_critics(self) -> int:
        return 2 if self.td3 else 1

    @property
    def actor_every(self) -> int:
        """Critic steps per actor step: 1 for DDPG, ``policy_delay`` for TD3."""
        return self.policy_delay if self.td3 else 1


@dataclass(frozen=True)
class TrainConfig:
    """One off-policy RL run on one environment."""

    env_id: str = "InvertedPendulum-v5"
    """Any Gymnasium id with a continuous (Box) action space."""
    seed: int = 0
    """Seeds network initialisation, exploration, replay sampling and every episode's start state."""
    total_steps: int = 100_000
    """Budget in environment interactions, counted on the run's interaction counter."""
    agent: AgentConfig = field(default_factory=AgentConfig)
    """The actor-critic."""
    buffer_size: int = 1_000_000
    """Capacity of the replay ring buffer, in transitions."""
    learning_starts: int = 5_000
    """Interactions with uniformly random actions before the first update."""
    train_every: int = 1_000
    """Environment steps between jitted update calls; each call runs ``train_every * updates_per_step`` steps."""
    updates_per_step: float = 1.0
    """Gradient steps (critic steps, for TD3) per environment step."""
    noise: Literal["gaussian", "ou"] = "gaussian"
    """Exploration: i.i.d. Gaussian, or the Ornstein-Uhlenbeck process (the paper's random process N)."""
    noise_scale: float = 0.1
    """Exploration std (Gaussian) or OU sigma, as a fraction of the action half-range."""
    ou_theta: float = 0.15
    """Mean-reversion rate of the OU process."""
    normalize_obs: bool = False
    """Running mean/std normalisation of observations fed to the networks."""
    eval_every: int = 2_000
    """Interactions between deterministic evaluations (metric 2)."""
    eval_episodes: int = 5
    """Episodes per evaluation, on separate, uncounted environments."""
    checkpoint_every: int = 20_000
    """A checkpoint is written at the first episode boundary after this many interactions since the last."""
    expert_return: float | None = None
    """Mean return of the expert demonstrations; metric 1 is the first evaluation reaching ``expert_fraction`` of it."""
    expert_fraction: float = 1.0
    """Fraction of ``expert_return`` that counts as reaching the expert (metric 1)."""
    stop_at_return: float | None = None
    """Stop early once an evaluation's mean return reaches this value."""
    policy_average: float | None = None
    """Polyak rate, per actor gradient step, of an exponential moving average of the actor's parameters.
    With it the average is the run's policy: evaluations, the result and the saved policy are the
    average's, while exploration (and the behaviour density) stays the online actor's, whose evaluation
    return is logged beside it as ``eval_online_return_mean`` (with ``evaluate_online``). The average is
    updated once per update call, the rate compounded over the call's actor steps: avg <- avg + (1 - (1 - rate)^k) (actor - avg)."""
    evaluate_online: bool = True
    """With ``policy_average``, also evaluate the online actor at every evaluation (``eval_online_return_mean``).
    A diagnostic only: it doubles the evaluation episodes and changes nothing the run learns."""
    demo_share: float = 0.0
    """Fraction of every policy batch drawn from demonstration transitions (the learner's ``demonstrations``),
    the rest from its replay; the agent's reward relabels both (a learned reward pays the demonstrations what it
    pays any pair), rounded to the nearest pair and leaving at least one of each kind. 0.5 is RLPD's symmetric
    sampling (Ball et al. 2023); 0 turns it off. The policy still acts only by itself: the demonstrations help it
    find what the reward pays, and are copied only through the actor's ``bc_weight``. In a pipeline run the
    demonstrations are the run's training transitions, paid by D in the generator phase (``generator.demo_share``)
    and by r_phi in the IRL phase (``policy.demo_share``); D and r_phi still train against the policy's own replay
    only. ``acganirl retrain --demo-share`` sets it for a retrain."""
    progress: bool = True
    """Show a progress bar with interactions, steps/s and the last evaluation return."""

    def replace(self, **changes) -> "TrainConfig":
        return dataclasses.replace(self, **changes)



RewardForm = Literal["gail", "airl", "gan"]
"""How the AC generator's reward follows from D's logit l (:func:`~acganirl.adversarial.discriminator.reward_from_logits`)."""


def demo_pairs(config: TrainConfig) -> int:
    """The demonstration pairs in every policy batch: ``demo_share`` of the batch, rounded to the nearest pair
    (halves up)."""
    return math.floor(config.demo_share * config.agent.batch_size + 0.5)


def demo_share_error(config: TrainConfig) -> str | None:
    """Why ``config.demo_share`` (or the actor's ``bc_weight`` on its rows) cannot be used (a one-line message),
    or None."""
    if not 0 <= config.demo_share < 1:  # NaN too
        return f"demo_share must be in [0, 1), got {config.demo_share}"
    if not config.agent.bc_weight >= 0:  # NaN too
        return f"agent.bc_weight must be non-negative, got {config.agent.bc_weight}"
    if config.agent.bc_weight and not config.demo_share:
        return f"agent.bc_weight {config.agent.bc_weight:g} clones the batch's demonstration rows: set demo_share > 0"
    pairs = demo_pairs(config)
    if config.demo_share and not 0 < pairs < config.agent.batch_size:
        return (f"demo_share {config.demo_share:g} of a batch of {config.agent.batch_size} is {pairs} "
                "demonstration pairs: it must leave at least one of each kind")
    return None


@dataclass(frozen=True)
class DiscriminatorConfig:
    """The discriminator and its optimiser."""

    hidden: tuple[int, ...] = (256, 256)
    """Widths of the LeakyReLU layers (the paper uses two)."""
    lr: float = 3e-4
    """Adam learning rate."""
    beta1: float = 0.9
    """Adam's first-moment decay (GANs commonly use 0.5)."""
    batch_size: int = 256
    """Expert pairs and generated pairs per step (each)."""
    grad_penalty: float = 10.0
    """Weight of the gradient penalty E[(|grad_x l(x)| - 1)^2] on random interpolates of
    expert and generated pairs (Gulrajani et al. 2017, used by off-policy adversarial
    imitation, Kostrikov et al. 2019): it keeps D smooth, so its reward stays informative
    once D separates the two sets. 0 turns it off."""


@dataclass(frozen=True)
class GeneratorRewardConfig:
    """The discriminator that trains the AC generator, and the reward it gives."""

    discriminator: DiscriminatorConfig = DiscriminatorConfig()
    """Network and optimiser of D."""
    steps_per_update: int = 100
    """D's Adam steps before each policy update call (with the default ``train_every = 1000``: one D step per 10 policy steps)."""
    reward_form: RewardForm = "gail"
    """How r(s, a) follows from D's logit l: gail = softplus(l), airl = l, gan = -softplus(-l)."""


@dataclass(frozen=True)
class GANConfig:
    """The noise GAN of the GAN-IRL baseline."""

    noise_dim: int = 16
    """Size of z."""
    hidden: tuple[int, ...] = (256, 256)
    """Widths of the generator's ReLU layers."""
    generator_lr: float = 2e-4
    """Adam learning rate of G (beta1 = 0.5, the usual GAN setting)."""
    discriminator: DiscriminatorConfig = DiscriminatorConfig(lr=2e-4, beta1=0.5, grad_penalty=0.0)
    """D: the AC generator's architecture, without the gradient penalty, with which the noise generator
    collapsed onto a narrow mode (BENCHMARKS.md, "Measurements behind the defaults")."""
    steps: int = 10_000
    """Alternating D and G steps."""
    saturating: bool = False
    """Use eq. 7's saturating generator loss instead of the non-saturating one."""


@dataclass(frozen=True)
class MaxEntConfig:
    """The reward network r_phi and its MaxEnt IRL updates (:mod:`acganirl.irl.reward`)."""

    hidden: tuple[int, ...] = (256, 256)
    """Widths of the reward network's ReLU layers."""
    output: Literal["softplus", "linear"] = "softplus"
    """softplus: r_phi >= 0 (a survival bias on terminating tasks); linear: unbounded."""
    state_only: bool = False
    """Reward on s alone instead of (s, a)."""
    lr: float = 3e-4
    """Adam learning rate of r_phi."""
    batch_size: int = 256
    """Expert pairs (real plus virtual) and sampled pairs per step, each."""
    steps_per_update: int = 10
    """Reward steps per policy update call: with ``train_every = 1000`` policy steps per call, 100 policy
    steps per reward step ("lazy" policy optimisation: the policy never fully re-solves the MDP)."""
    l2: float = 1e-3
    """Penalty on mean(r^2) over both batches."""
    grad_penalty: float = 0.0
    """Weight of E[(|grad_x r(x)| - 1)^2] on interpolates of expert and sampled pairs (as D's); 0 turns it off.
    Without it, once the policy's samples and the demonstrations stop overlapping, r_phi can grow without
    bound on the expert pairs; with it, r_phi may fail to separate them at all. Off by default; the tuned
    HalfCheetah-v5 preset pairs weight 10 with the ``logistic`` objective (BENCHMARKS.md, "Measurements
    behind the defaults")."""
    input_noise: float = 0.0
    """Std of Gaussian noise added to the scaled inputs of every expert and sampled pair r_phi trains on (instance
    noise; the policy reads r_phi on clean inputs; the ``discriminator`` objective's log q stays the clean pair's).
    r_phi then learns the ratio of the two sets' densities convolved with the same kernel, meant to pay pairs near a
    single demonstration episode closer to the episode's own. Scaled units: observations in std of the training
    demonstrations, actions on [-1, 1]. 0 turns it off. At 0.3 on Walker2d-v5 (one episode, seed 0) the gap
    between the episode and pi_k's best pairs stayed (BENCHMARKS.md, "Two regularisers against the one-episode
    memorisation")."""
    objective: Literal["importance", "discriminator", "logistic"] = "importance"
    """importance: eq. 24's softmax weights over sampled pairs; discriminator: the binary cross-entropy of
    sigmoid(r - log q), eq. 24 under the mixture proposal (p_phi + q) / 2 (:mod:`acganirl.irl.reward`); logistic:
    the cross-entropy of sigmoid(r) with no density, so r learns log d_E(s, a) / d_pi(s, a) (the adversarial
    imitation reward; not an estimator of eq. 22)."""
    warmup_steps: int = 1000
    """With ``warm_start`` (ac-gan-irl): r_phi's steps against the generator's replay before pi_k's first step."""
    mix_ratio: float = 1.0
    """Virtual expert pairs per real one in each expert batch (0: real only)."""
    sample_window: int | None = None
    """Sampled pairs come from this many most recent transitions of the policy's buffer (recent policies);
    None: the whole buffer. Over the whole buffer, the early uniform-action samples (log-density
    -sum log(high - low)) outweigh the Gaussian policy's by a factor that grows with the action dimension,
    so in high dimensions the reward is pushed down mostly where the policy no longer goes. The default is
    the setting the learning tests validate."""
    average: float = 0.0
    """Polyak rate of the reward the policy reads: after each update call, phi_bar <- (1 - average) * phi_bar +
    average * phi, and pi_k's batches (and the exported reward) use phi_bar; 0 reads r_phi itself."""
    ensemble: int = 1
    """Number of r_phi networks, each from its own initialisation, each trained on the same batches (with its own
    draw of ``input_noise``) by its own eq. 24 loss (its own importance weights); the reward the policy reads and
    the exported reward is their mean.
    Off the data, one network can extrapolate far upward where the others do not: a fresh policy retrained on
    one Walker2d-v5 reward stood crouched at 6.65 per step, more than that reward paid the demonstration (5.39),
    where 11 other rewards paid the same transitions 0.23-1.94 (BENCHMARKS.md, "Walker2d-v5: the recommended
    row's reward, from scratch"). 1: one network, stored as before."""


@dataclass(frozen=True)
class BCConfig:
    """Behaviour cloning's regression."""

    hidden: tuple[int, ...] = (256, 256)
    """Widths of the actor's ReLU layers (as the RL actor's)."""
    lr: float = 1e-3
    """Adam learning rate."""
    batch_size: int = 256
    """Pairs per step."""
    steps: int = 10_000
    """Adam steps."""
    weight_decay: float = 1e-4
    """AdamW weight decay, against fitting 32 episodes too closely."""

def to_dict(config) -> dict:
    """A JSON-ready dict of a (nested) config dataclass."""
    return dataclasses.asdict(config)


def from_dict(cls, data: dict):
    """Rebuild a nested config dataclass from :func:`to_dict` output."""
    import typing

    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    kwargs = {}
    for name, value in data.items():
        if name not in names:
            raise ValueError(f"unknown config field {cls.__name__}.{name}")
        if dataclasses.is_dataclass(hints[name]) and isinstance(value, dict):
            value = from_dict(hints[name], value)
        elif isinstance(value, list):
            value = tuple(value)
        kwargs[name] = value
    return cls(**kwargs)

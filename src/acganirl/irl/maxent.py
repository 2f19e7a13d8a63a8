"""The sample-based MaxEnt IRL reward gradient (paper eqs. 21-24).

Maximum likelihood of the demonstrations under p(tau) ~ exp(r_phi(tau)) (eq. 21)
has the gradient (eq. 22)

    grad L = mean_{tau in D} grad r_phi(tau) - E_{tau ~ p_phi}[grad r_phi(tau)],

and the second term is estimated from samples tau_j of the sampling policy pi by
importance weighting (eq. 24):

    w_j = exp(r_phi(tau_j)) / pi(tau_j),    grad L ~ mean_D grad r - sum_j w_j grad r(tau_j) / sum_j w_j.

The weights are self-normalised and computed in log space,
w_j / sum_k w_k = softmax_j(r_phi(tau_j) - log pi(tau_j)), which stays finite for any
reward scale. The unit ``j`` may be a trajectory, a segment or a transition: the
caller passes one reward and one log-density per unit.

The discriminator form (Finn, Christiano, Abbeel and Levine 2016, "A connection
between generative adversarial networks, inverse reinforcement learning, and
energy-based models", Sec. 3) estimates the same gradient with a different proposal:
with D(x) = exp(r(x)) / (exp(r(x)) + q(x)), i.e. the logit r(x) - log q(x), the binary
cross-entropy of D on demonstrations (label 1) against samples of q (label 0) has,
at its optimal log Z (absorbed in r's bias), the gradient of eq. 22 with the second
term importance-weighted under the mixture proposal (p_phi + q) / 2 over demonstrations
and samples together. Its weights p_phi / mixture are at most 2 (the mixture
contains p_phi itself), so they cannot collapse onto one sample the way eq. 24's softmax does
when r_phi and q disagree by many nats.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def importance_weights(sample_rewards, sample_log_probs):
    """Self-normalised weights softmax(r - log pi) (eq. 24); they sum to one."""
    return jax.nn.softmax(sample_rewards - sample_log_probs)


def effective_sample_size(weights):
    """(sum w)^2 / sum w^2 for normalised weights: 1 when one sample carries all the weight, M when uniform."""
    return 1.0 / jnp.sum(weights**2)


def maxent_surrogate(expert_rewards, sample_rewards, sample_log_probs):
    """A scalar whose gradient in the reward parameters is eq. 24's (to be ascended).

    mean(r(expert)) - sum_j stop_gradient(w_j) r(sample_j): the weights are held fixed,
    as in eq. 24, so differentiating gives the expert mean minus the weighted sample mean.
    """
    weights = jax.lax.stop_gradient(importance_weights(sample_rewards, sample_log_probs))
    return expert_rewards.mean() - jnp.sum(weights * sample_rewards)


def maxent_discriminator_loss(expert_rewards, expert_log_probs, sample_rewards, sample_log_probs):
    """Binary cross-entropy of D = sigmoid(r - log q): the discriminator form of eq. 24 (to be minimised).

    Demonstrations are label 1, samples label 0; ``*_log_probs`` are log q at each pair.
    """
    expert_logits = expert_rewards - expert_log_probs
    sample_logits = sample_rewards - sample_log_probs
    return jnp.mean(jax.nn.softplus(-expert_logits)) + jnp.mean(jax.nn.softplus(sample_logits))

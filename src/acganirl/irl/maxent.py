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

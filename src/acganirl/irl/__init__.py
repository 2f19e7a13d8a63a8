"""The MaxEnt IRL phase: the importance-weighted reward gradient and the reward network it trains."""

from acganirl.irl.maxent import (effective_sample_size, importance_weights, maxent_discriminator_loss,
                                 maxent_surrogate)

__all__ = ["effective_sample_size", "importance_weights", "maxent_discriminator_loss", "maxent_surrogate"]

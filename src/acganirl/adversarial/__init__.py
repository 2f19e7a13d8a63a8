"""The adversarial phase: the discriminator D(s, a) and (to come) the generators that play against it."""

from acganirl.adversarial.discriminator import (
    Discriminator,
    DiscriminatorConfig,
    DiscriminatorTrainer,
    discriminator_loss,
    reward_from_logits,
)

__all__ = ["Discriminator", "DiscriminatorConfig", "DiscriminatorTrainer", "discriminator_loss", "reward_from_logits"]

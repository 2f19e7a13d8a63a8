"""The adversarial phase: the discriminator D(s, a), the AC generator's reward from it, and the noise GAN."""

from acganirl.adversarial.discriminator import (
    Discriminator,
    DiscriminatorConfig,
    DiscriminatorTrainer,
    discriminator_loss,
    reward_from_logits,
)

__all__ = ["Discriminator", "DiscriminatorConfig", "DiscriminatorTrainer", "discriminator_loss", "reward_from_logits"]

"""Off-policy actor-critic RL: the DDPG/TD3 core, its buffer, noise and host loop."""

from acganirl.rl.ddpg import DDPG, ActorCriticState, soft_update, td_target
from acganirl.rl.learner import Learner, LearnerResult

__all__ = ["DDPG", "ActorCriticState", "Learner", "LearnerResult", "soft_update", "td_target"]

"""acganirl: generative adversarial inverse RL with a DDPG actor-critic generator (AC-GAN-IRL)."""

from acganirl.config import AgentConfig, TrainConfig
from acganirl.demos import Demonstrations, from_episodes, load_demos
from acganirl.envs import InteractionCounter, evaluate, make_env
from acganirl.errors import UserError
from acganirl.pipeline import Pipeline, PipelineConfig, resume_pipeline, run_pipeline
from acganirl.reward_export import LearnedReward, LearnedRewardWrapper, load_reward
from acganirl.rl import DDPG, Learner

__version__ = "0.1.0"

__all__ = [
    "AgentConfig", "TrainConfig", "Demonstrations", "from_episodes", "load_demos",
    "InteractionCounter", "evaluate", "make_env", "UserError", "DDPG", "Learner", "__version__",
    "Pipeline", "PipelineConfig", "run_pipeline", "resume_pipeline", "LearnedReward", "LearnedRewardWrapper",
    "load_reward",
]

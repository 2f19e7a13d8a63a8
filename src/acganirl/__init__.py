"""acganirl: generative adversarial inverse RL with a DDPG actor-critic generator (AC-GAN-IRL).

``from acganirl import PipelineConfig, run_pipeline, ...`` imports each name's module on first
use, so that ``import acganirl.<module>`` of a module that needs no JAX (the algorithm table,
the run summary, the command line's argument parsing) does not load JAX through this package.
"""

__version__ = "0.1.0"

_EXPORTS = {
    "AgentConfig": "config", "TrainConfig": "config",
    "Demonstrations": "demos", "from_episodes": "demos", "load_demos": "demos",
    "InteractionCounter": "envs", "evaluate": "envs", "make_env": "envs",
    "UserError": "errors",
    "DDPG": "rl", "Learner": "rl",
    "Pipeline": "pipeline", "run_pipeline": "pipeline", "resume_pipeline": "pipeline",
    "PipelineConfig": "pipeline_config",
    "RunSummary": "summary",
    "LearnedReward": "reward_export", "LearnedRewardWrapper": "reward_export", "load_reward": "reward_export",
}
__all__ = [*_EXPORTS, "__version__"]


def __getattr__(name: str):
    """An exported name from its module, or a submodule (``acganirl.pipeline`` after ``import acganirl``)."""
    import importlib

    if name in _EXPORTS:
        return getattr(importlib.import_module(f"acganirl.{_EXPORTS[name]}"), name)
    try:
        return importlib.import_module(f"acganirl.{name}")
    except ModuleNotFoundError as exc:
        if exc.name != f"acganirl.{name}":
            raise
        raise AttributeError(f"module 'acganirl' has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})

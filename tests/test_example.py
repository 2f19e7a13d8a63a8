"""The README's own-env example runs and its learner reaches the hand-written demonstrations."""

import importlib.util
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "own_env.py"


def test_own_env_example_learns_to_demo_level(tmp_path):
    spec = importlib.util.spec_from_file_location("own_env", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    train, result = module.main(steps=8_000, out=str(tmp_path / "demos.npz"), run_dir=str(tmp_path / "run"))
    assert train.n_episodes == 32
    assert result.reached_expert and result.best_eval_return >= train.returns.mean(), result
    assert (tmp_path / "run" / "metrics.csv").exists()

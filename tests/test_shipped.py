"""The shipped experts and demonstrations: present, intact, at their level, and usable."""

import json
import subprocess
import sys

import numpy as np
import pytest

from acganirl.envs import EVAL_SEED_OFFSET, evaluate, make_env
from acganirl.experts import EXPERT_RECIPES, N_DEMOS, N_HELDOUT
from acganirl.shipped_data import DEFAULT_DATA_DIR, load_expert, manifest_path, sha256, shipped

MANIFEST = json.loads(manifest_path().read_text())
REQUIRED = ["InvertedPendulum-v5", "Hopper-v5", "HalfCheetah-v5", "Pendulum-v1", "Hopper-v5-strong", "HalfCheetah-v5-strong",
            "Walker2d-v5-strong", "Ant-v5-strong"]


@pytest.mark.parametrize("name", REQUIRED)
def test_shipped_set_is_intact_and_meets_its_level(name):
    assert name in MANIFEST["sets"], f"{name} is not shipped"
    entry = MANIFEST["sets"][name]
    for key in ("demos", "expert"):
        assert sha256(DEFAULT_DATA_DIR / ("demos" if key == "demos" else "experts") / entry[key]) == entry[f"{key}_sha256"]
    train, heldout, _ = shipped(name)
    assert train.n_episodes == N_DEMOS - N_HELDOUT and heldout.n_episodes == N_HELDOUT
    assert not set(entry["split"]["train"]) & set(entry["split"]["heldout"])
    returns = np.concatenate([train.returns, heldout.returns])
    np.testing.assert_allclose(np.sort(returns), np.sort(entry["returns"]), atol=1e-2)
    level = next(lv for lv in EXPERT_RECIPES[entry["env_id"]].levels if lv.set_name(entry["env_id"]) == name)
    assert level.accepts(returns), (name, returns.mean(), returns.min())
    for key in ("seed", "command", "versions", "training"):
        assert key in entry
    assert entry["training"]["interactions"] > 0 and entry["training"]["wall_time_s"] > 0


def test_inverted_pendulum_expert_balances():
    entry = MANIFEST["sets"]["InvertedPendulum-v5"]
    policy, meta = load_expert(DEFAULT_DATA_DIR / "experts" / entry["expert"], "InvertedPendulum-v5")
    ev = evaluate(policy, make_env("InvertedPendulum-v5"), 2, EVAL_SEED_OFFSET)
    assert ev.mean >= 950


def test_shipped_command_prints_the_table(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "acganirl", "shipped", "--episodes", "2"], capture_output=True,
                          text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    for name in REQUIRED:
        assert f"| {name} " in proc.stdout
    assert "InvertedPendulum-v5: expert evaluated now over 2 episodes: 1000.0" in proc.stdout


def test_a_resumed_expert_run_trains_on_when_its_budget_is_raised(tmp_path):
    """An expert run that missed its level continues with --max-steps; the message names the budget it had."""
    from acganirl.errors import UserError
    from acganirl.experts import train_expert

    run, data = tmp_path / "run", tmp_path / "data"
    common = dict(env_id="Pendulum-v1", target=-1.0, data_dir=data, run_dir=str(run), progress=False)  # out of reach
    with pytest.raises(UserError, match=r"within 1000 interactions \(best evaluation -\d"):
        train_expert(max_steps=1_000, **common)
    with pytest.raises(UserError, match=r"within 2000 interactions \(best evaluation"):
        train_expert(max_steps=2_000, resume=True, **common)
    assert len((run / "metrics.csv").read_text().splitlines()) == 1 + 2  # one evaluation per 1,000 interactions
    with pytest.raises(UserError, match="had already spent its budget of 2000 interactions; give --max-steps above 2000"):
        train_expert(resume=True, **common)
    assert not data.exists()  # nothing shipped


def test_a_resumed_expert_run_does_not_ship_a_level_it_shipped_before(tmp_path):
    from acganirl.experts import train_expert

    run, data = tmp_path / "run", tmp_path / "data"
    common = dict(env_id="Pendulum-v1", target=-2_000.0, data_dir=data, run_dir=str(run), progress=False)  # random passes
    (entry,) = train_expert(max_steps=3_000, **common)  # captured at the first evaluation, then stops
    assert entry["training"]["interactions"] == 1_000 and (data / "demos" / "Pendulum-v1.npz").is_file()
    shipped_bytes = (data / "demos" / "manifest.json").read_bytes()
    assert train_expert(max_steps=5_000, resume=True, **common) == []  # nothing left to capture: no training
    assert (data / "demos" / "manifest.json").read_bytes() == shipped_bytes
    assert len((run / "metrics.csv").read_text().splitlines()) == 1 + 1


def test_the_manifest_writes_the_rule_by_which_a_run_draws_its_demonstrations():
    """``draw`` in the manifest is the rule :func:`demo_split` follows: the first n of split.train, offsets from
    default_rng([seed, 20]), R_expert over all of split.train."""
    from acganirl.pipeline_config import demo_split
    from acganirl.presets import preset_config
    from acganirl.shipped_data import DRAW_RULE

    assert MANIFEST["draw"] == DRAW_RULE
    entry = MANIFEST["sets"]["Hopper-v5-strong"]
    config = preset_config("few-demo", algo="irl", env_id="Hopper-v5", seed=3, demo_set="Hopper-v5-strong", n_demos=4,
                           demo_subsample=20)
    used, _, split = demo_split(config)
    assert split["train"] == entry["split"]["train"][:4]
    offsets = np.random.default_rng([3, 20]).integers(0, 20, size=4)
    assert split["subsample_offsets"] == offsets.tolist()
    train, _, _ = shipped("Hopper-v5-strong")
    for e, offset in enumerate(offsets):
        first = train.episode_starts[e] + offset
        np.testing.assert_array_equal(used.obs[used.episode_starts[e]], train.obs[first])
    assert split["split_mean_return"] == pytest.approx(train.returns.mean())


def test_every_manifest_write_carries_the_draw_rule(tmp_path):
    from acganirl.shipped_data import DRAW_RULE, read_manifest, update_manifest, update_manifest_table

    path = tmp_path / "demos" / "manifest.json"
    update_manifest_table(path, "random_policy", "Hopper-v5", {"mean": 17.6})
    assert read_manifest(path)["draw"] == DRAW_RULE
    path.write_text(json.dumps({"sets": {}}))  # a manifest of before the rule
    update_manifest(path, {"name": "X-v0", "env_id": "X-v0"})
    manifest = read_manifest(path)
    assert manifest["draw"] == DRAW_RULE and manifest["sets"]["X-v0"]["env_id"] == "X-v0"

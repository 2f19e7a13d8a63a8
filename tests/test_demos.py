"""The demonstration format and its validation: every problem is a one-line UserError."""

import numpy as np
import pytest

from acganirl.demos import Demonstrations, from_episodes, load_demos
from acganirl.envs import make_env
from acganirl.errors import UserError


def _episodes(n=3, length=4, obs_dim=4, act_dim=1):
    rng = np.random.default_rng(0)
    eps = []
    for e in range(n):
        states = rng.normal(size=(length + 1, obs_dim))
        eps.append({"obs": states[:-1], "actions": rng.uniform(-1, 1, (length, act_dim)), "next_obs": states[1:], "rewards": np.ones(length) * (e + 1),
                    "terminated": [False] * (length - 1) + [e == 0], "truncated": [False] * (length - 1) + [e != 0]})
    return eps


@pytest.fixture
def demos():
    return from_episodes("InvertedPendulum-v5", _episodes())


def test_round_trip_split_and_returns(demos, tmp_path):
    path = demos.save(tmp_path / "d.npz")
    loaded = load_demos(path, env=make_env("InvertedPendulum-v5"))
    assert loaded.n_episodes == 3 and loaded.n_transitions == 12
    np.testing.assert_array_equal(loaded.returns, [4, 8, 12])
    train, held, record = loaded.split(1, seed=0)
    assert train.n_episodes == 2 and held.n_episodes == 1
    assert sorted(record["train"] + record["heldout"]) == [0, 1, 2]
    assert sorted([*train.returns, *held.returns]) == [4, 8, 12]
    assert loaded.split(1, seed=0)[2] == record  # fixed by seed


def _write(tmp_path, demos, **changes):
    arrays = {k: getattr(demos, k) for k in ("obs", "actions", "next_obs", "rewards", "terminated", "truncated", "episode_starts")}
    arrays.update(changes)
    path = tmp_path / "bad.npz"
    np.savez(path, env_id=np.array(demos.env_id), **arrays)
    return path


def test_missing_file(tmp_path):
    with pytest.raises(UserError, match="does not exist"):
        load_demos(tmp_path / "nope.npz")


def test_corrupt_file(tmp_path):
    path = tmp_path / "corrupt.npz"
    path.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(UserError, match="corrupt"):
        load_demos(path)
    truncated = tmp_path / "truncated.npz"
    from_episodes("InvertedPendulum-v5", _episodes()).save(truncated)
    truncated.write_bytes(truncated.read_bytes()[:200])
    with pytest.raises(UserError, match="corrupt"):
        load_demos(truncated)


def test_wrong_env(demos, tmp_path):
    path = demos.save(tmp_path / "d.npz")
    with pytest.raises(UserError, match="are for InvertedPendulum-v5, not Hopper-v5"):
        load_demos(path, env=make_env("Hopper-v5"))


def test_wrong_widths_for_env(tmp_path):
    path = from_episodes("Hopper-v5", _episodes(obs_dim=4, act_dim=1)).save(tmp_path / "d.npz")
    with pytest.raises(UserError, match="widths 4/1, but Hopper-v5 has 11/3"):
        load_demos(path, env=make_env("Hopper-v5"))


def test_wrong_shapes_nan_dtypes_and_boundaries(demos, tmp_path):
    cases = [
        (dict(rewards=np.ones(11, np.float32)), "rewards has shape"),
        (dict(obs=np.ones((12, 4, 1), np.float32)), "obs has shape"),
        (dict(next_obs=np.ones((12, 5), np.float32)), "next_obs has shape"),
        (dict(obs=np.where(np.arange(48).reshape(12, 4) == 17, np.nan, 1.0).astype(np.float32)), "non-finite values .first in row 4"),
        (dict(actions=np.full((12, 1), np.inf, np.float32)), "actions has 12 non-finite"),
        (dict(terminated=np.zeros(12, np.int8)), "terminated has dtype int8"),
        (dict(rewards=np.array(["a"] * 12)), "rewards has dtype"),
        (dict(episode_starts=np.array([0, 4, 4, 12])), "episode_starts must rise strictly"),
        (dict(episode_starts=np.array([0, 4, 8, 13])), "episode_starts must rise strictly"),
        (dict(terminated=np.eye(12, dtype=bool)[1]), "marked terminated or truncated before its last step"),
    ]
    for change, message in cases:
        with pytest.raises(UserError, match=message):
            load_demos(_write(tmp_path, demos, **change))


def test_missing_array(demos, tmp_path):
    path = tmp_path / "partial.npz"
    np.savez(path, env_id=np.array("InvertedPendulum-v5"), obs=demos.obs)
    with pytest.raises(UserError, match="lacks the arrays"):
        load_demos(path)


def test_actions_outside_bounds(tmp_path):
    eps = _episodes()
    eps[1]["actions"][2] = 7.0  # InvertedPendulum's box is [-3, 3]
    path = from_episodes("InvertedPendulum-v5", eps).save(tmp_path / "d.npz")
    with pytest.raises(UserError, match="outside the action bounds"):
        load_demos(path, env=make_env("InvertedPendulum-v5"))


def test_save_is_atomic_and_leaves_no_partial_file(demos, tmp_path):
    demos.save(tmp_path / "d.npz")
    assert [p.name for p in tmp_path.iterdir()] == ["d.npz"]


def test_minari_round_trip(demos, tmp_path):
    from acganirl.minari_io import from_minari, to_minari

    to_minari(demos, "acganirl/test-demos-v0", root=tmp_path)
    back = from_minari("acganirl/test-demos-v0", root=tmp_path)
    assert back.env_id == "InvertedPendulum-v5" and back.n_episodes == 3
    for name in ("obs", "actions", "next_obs", "rewards", "terminated", "truncated", "episode_starts"):
        np.testing.assert_allclose(getattr(back, name), getattr(demos, name), rtol=1e-6)
    with pytest.raises(UserError, match="cannot load Minari dataset"):
        from_minari("acganirl/absent-v0", root=tmp_path)
    broken = Demonstrations(**{**demos.__dict__, "next_obs": demos.next_obs + 1.0})
    with pytest.raises(UserError, match="next_obs differs from the following obs"):
        to_minari(broken, "acganirl/broken-v0", root=tmp_path)

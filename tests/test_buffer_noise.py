import numpy as np
import pytest

from acganirl.rl.buffer import ReplayBuffer
from acganirl.rl.noise import OrnsteinUhlenbeckNoise, make_noise
from acganirl.rl.normalizer import RunningNormalizer, normalize


def test_ring_buffer_wraps_around_and_overwrites_oldest():
    buf = ReplayBuffer(capacity=3, obs_dim=1, action_dim=1)
    for i in range(5):
        buf.add([i], [i], i, [i + 1], i == 4)
    assert buf.size == 3 and buf.cursor == 2
    # slots hold transitions 3, 4, 2 (0 and 1 were overwritten)
    np.testing.assert_array_equal(buf.obs[:, 0], [3, 4, 2])
    np.testing.assert_array_equal(buf.terminated, [0, 1, 0])
    idx = buf.sample_indices(np.random.default_rng(0), (1000,))
    assert idx.min() == 0 and idx.max() == 2


def test_buffer_samples_only_filled_slots_and_round_trips():
    buf = ReplayBuffer(capacity=10, obs_dim=2, action_dim=1)
    for i in range(4):
        buf.add([i, i], [0.5], 1.0, [i + 1, i + 1], False)
    batch = buf.sample(np.random.default_rng(1), (2, 50))
    assert batch["obs"].shape == (2, 50, 2) and batch["obs"].max() <= 3
    restored = ReplayBuffer.from_state_dict(buf.state_dict())
    assert restored.size == 4 and restored.cursor == 4 and restored.capacity == 10
    np.testing.assert_array_equal(restored.next_obs, buf.next_obs)
    with pytest.raises(ValueError):
        ReplayBuffer(4, 1, 1).sample_indices(np.random.default_rng(0), (1,))


def test_resizing_keeps_the_newest_transitions_oldest_first():
    buf = ReplayBuffer(capacity=3, obs_dim=1, action_dim=1)
    for i in range(5):  # wrapped: slots hold 3, 4, 2
        buf.add([i], [i], i, [i + 1], False, log_prob=-i)
    grown = buf.resized(5)
    assert (grown.capacity, grown.size, grown.cursor) == (5, 3, 3)
    np.testing.assert_array_equal(grown.obs[:3, 0], [2, 3, 4])
    np.testing.assert_array_equal(grown.log_probs[:3], [-2, -3, -4])
    grown.add([5], [5], 5, [6], False)
    np.testing.assert_array_equal(grown.obs[:4, 0], [2, 3, 4, 5])
    assert buf.resized(3) is buf  # same capacity: slots keep their order, so sampling is unchanged
    shrunk = buf.resized(2)
    assert (shrunk.size, shrunk.cursor) == (2, 0)
    np.testing.assert_array_equal(shrunk.obs[:, 0], [3, 4])


def test_ou_noise_is_correlated_and_resets():
    noise = OrnsteinUhlenbeckNoise(np.ones(1), scale=0.2, theta=0.15)
    rng = np.random.default_rng(0)
    xs = np.array([noise(rng)[0] for _ in range(20_000)])
    lag1 = np.corrcoef(xs[:-1], xs[1:])[0, 1]
    assert lag1 > 0.95  # an OU path, not white noise
    noise.reset()
    np.testing.assert_array_equal(noise.x, [0.0])
    gauss = make_noise("gaussian", np.array([2.0]), 0.1)
    g = np.array([gauss(rng)[0] for _ in range(20_000)])
    assert abs(g.std() - 0.2) < 0.01 and abs(np.corrcoef(g[:-1], g[1:])[0, 1]) < 0.05
    with pytest.raises(ValueError):
        make_noise("pink", np.ones(1), 0.1)


def test_running_normalizer_matches_numpy_moments():
    data = np.random.default_rng(0).normal(3.0, 2.0, size=(1000, 2))
    norm = RunningNormalizer(2, enabled=True)
    for chunk in np.array_split(data, 7):
        norm.update(chunk)
    mean, std = norm.stats()
    np.testing.assert_allclose(mean, data.mean(0), rtol=1e-5)
    np.testing.assert_allclose(std, data.std(0), rtol=1e-4)
    off = RunningNormalizer(2, enabled=False)
    off.update(data)
    assert off.stats() is None
    assert normalize(np.array([25.0, -30.0]), off.stats()).tolist() == [25.0, -30.0]  # raw, not clipped at +-10


def test_recent_sampling_draws_only_the_newest_transitions_across_the_ring_wrap():
    buf = ReplayBuffer(capacity=10, obs_dim=1, action_dim=1)
    for i in range(13):  # slots hold 10..12 at 0..2 and 3..9 at 3..9
        buf.add(np.array([i]), np.array([0.0]), 0.0, np.array([i]), False, log_prob=-i)
    idx = buf.sample_recent_indices(np.random.default_rng(0), (2000,), window=4)
    values = set(buf.gather(idx)["obs"][:, 0].astype(int))
    assert values == {9, 10, 11, 12}
    assert set(buf.gather(idx)["log_probs"].astype(int)) == {-9, -10, -11, -12}
    assert set(buf.gather(buf.sample_recent_indices(np.random.default_rng(0), (2000,), 50))["obs"][:, 0].astype(int)) == set(range(3, 13))


def test_latest_returns_the_newest_transitions_oldest_first_across_the_ring_wrap():
    buf = ReplayBuffer(capacity=5, obs_dim=1, action_dim=1)
    for i in range(3):
        buf.add([i], [0.0], float(i), [i + 1], False)
    np.testing.assert_array_equal(buf.latest(10)["rewards"], [0, 1, 2])  # fewer than asked: all of them
    for i in range(3, 8):
        buf.add([i], [0.0], float(i), [i + 1], False)
    np.testing.assert_array_equal(buf.latest(3)["rewards"], [5, 6, 7])
    np.testing.assert_array_equal(buf.latest(5)["obs"][:, 0], [3, 4, 5, 6, 7])

"""The parts the IRL phase is built from, each on tiny inputs with known answers."""

import dataclasses

import jax
import numpy as np
import pytest

from acganirl.adversarial.gan import GANConfig, NoiseGAN
from acganirl.bc import BCConfig, train_bc
from acganirl.config import TrainConfig
from acganirl.errors import UserError
from acganirl.envs import EVAL_SEED_OFFSET, evaluate, make_env
from acganirl.irl.reward import MaxEntConfig, MaxEntReward
from acganirl.pairs import PairScaler
from acganirl.rl.learner import Learner
from acganirl.shipped_data import shipped


def test_buffer_stores_the_behaviour_policys_log_density():
    cfg = TrainConfig(env_id="Pendulum-v1", total_steps=700, learning_starts=300, train_every=100, eval_every=10_000,
                      noise_scale=0.2, progress=False)
    learner = Learner(cfg)
    while learner.t < 700:
        learner.step()
    b = learner.buffer
    width = learner.agent.high - learner.agent.low
    np.testing.assert_allclose(b.log_probs[:300], -np.log(width).sum(), rtol=1e-6)  # uniform on the box
    # after learning starts: log N(a_pre; mu(s), sigma^2) of the noise that was drawn, before clipping
    sigma = 0.2 * learner.agent.half_range
    peak = -np.log(sigma).sum() - 0.5 * len(sigma) * np.log(2 * np.pi)
    assert np.all(b.log_probs[300:700] <= peak + 1e-5) and np.all(np.isfinite(b.log_probs[300:700]))
    assert b.log_probs[300:700].std() > 0


def test_maxent_update_raises_expert_reward_over_samples_and_mixes_virtual_pairs():
    from acganirl.rl.buffer import ReplayBuffer

    rng = np.random.default_rng(0)
    expert = {"obs": rng.normal(1.0, 0.2, (500, 2)).astype(np.float32), "actions": np.full((500, 1), 0.5, np.float32)}
    virtual = {"obs": rng.normal(1.0, 0.2, (100, 2)).astype(np.float32), "actions": np.full((100, 1), 0.5, np.float32)}
    scaler = PairScaler.from_data(expert["obs"], np.array([-1.0]), np.array([1.0]))
    reward = MaxEntReward(MaxEntConfig(hidden=(32,), batch_size=64, steps_per_update=50, lr=3e-3, mix_ratio=3.0),
                          expert, scaler, seed=0, virtual=virtual)
    assert (reward.n_real, reward.n_virtual) == (16, 48)
    buffer = ReplayBuffer(1000, 2, 1)
    for _ in range(1000):  # uniform random behaviour: log-density log(1/2) of a in [-1, 1]
        buffer.add(rng.normal(-1.0, 0.5, 2), rng.uniform(-1, 1, 1), 0.0, np.zeros(2), False, np.log(0.5))
    before = reward.update(buffer)
    for _ in range(5):
        after = reward.update(buffer)
    assert after["reward_expert_mean"] - after["reward_sample_mean"] > before["reward_expert_mean"] - before["reward_sample_mean"]
    assert 1.0 <= after["reward_ess"] <= 64
    r_expert = reward.reward_fn(reward.params, expert["obs"][:50], expert["actions"][:50], None)
    r_random = reward.reward_fn(reward.params, buffer.obs[:50], buffer.actions[:50], None)
    assert float(np.mean(r_expert)) > float(np.mean(r_random))
    assert float(np.min(r_random)) >= 0.0  # softplus output


def test_the_averaged_reward_is_the_polyak_average_of_r_phi_and_survives_a_checkpoint():
    from acganirl.rl.buffer import ReplayBuffer

    rng = np.random.default_rng(0)
    expert = {"obs": rng.normal(1.0, 0.2, (200, 2)).astype(np.float32), "actions": np.full((200, 1), 0.5, np.float32)}
    scaler = PairScaler.from_data(expert["obs"], np.array([-1.0]), np.array([1.0]))
    config = MaxEntConfig(hidden=(16,), batch_size=32, steps_per_update=5, lr=3e-3, average=0.25)
    reward = MaxEntReward(config, expert, scaler, seed=0)
    buffer = ReplayBuffer(300, 2, 1)
    for _ in range(300):
        buffer.add(rng.normal(-1.0, 0.5, 2), rng.uniform(-1, 1, 1), 0.0, np.zeros(2), False, np.log(0.5))
    leaves = lambda tree: [np.asarray(x) for x in jax.tree.leaves(tree)]  # noqa: E731
    expected = leaves(reward.state.params)  # the average starts at r_phi's initial parameters
    for _ in range(3):
        reward.update(buffer)
        expected = [0.75 * e + 0.25 * p for e, p in zip(expected, leaves(reward.state.params))]
    for got, want in zip(leaves(reward.params), expected):
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-7)
    assert not np.allclose(leaves(reward.params)[0], leaves(reward.state.params)[0])  # it lags r_phi
    saved = reward.state_dict()
    again = MaxEntReward(config, expert, scaler, seed=1)
    again.load_state_dict(saved)
    for got, want in zip(leaves(again.params), leaves(reward.params)):
        np.testing.assert_array_equal(got, want)
    reward.restart_average()
    for got, want in zip(leaves(reward.params), leaves(reward.state.params)):
        np.testing.assert_array_equal(got, want)
    plain = MaxEntReward(dataclasses.replace(config, average=0.0), expert, scaler, seed=0)
    assert plain.params is plain.state.params


def test_discriminator_objective_scores_demonstrations_under_the_current_policy():
    cfg = TrainConfig(env_id="Pendulum-v1", total_steps=500, learning_starts=300, train_every=100, eval_every=10_000,
                      noise_scale=0.2, progress=False)
    learner = Learner(cfg)
    rng = np.random.default_rng(0)
    expert = {"obs": rng.normal(0.0, 1.0, (50, 3)).astype(np.float32), "actions": rng.uniform(-2, 2, (50, 1)).astype(np.float32)}
    scaler = PairScaler.from_data(expert["obs"], learner.agent.low, learner.agent.high)
    reward = MaxEntReward(MaxEntConfig(hidden=(16,), batch_size=8, steps_per_update=2, objective="discriminator"),
                          expert, scaler, seed=0)
    batch = reward.expert_batch(2)
    uniform = reward.expert_log_probs(learner.behaviour_log_prob, batch)
    np.testing.assert_allclose(uniform, -np.log(4.0), rtol=1e-6)  # uniform on [-2, 2]
    while learner.t < 400:
        learner.step()
    sigma = 0.2 * learner.agent.half_range
    mean = learner.policy()(batch["raw_obs"].reshape(-1, 3)).reshape(2, 8, 1)
    z = (batch["raw_actions"] - mean) / sigma
    hand = -0.5 * z[..., 0] ** 2 - np.log(sigma[0]) - 0.5 * np.log(2 * np.pi)
    np.testing.assert_allclose(reward.expert_log_probs(learner.behaviour_log_prob, batch), hand, rtol=1e-5)
    metrics = reward.update(learner.buffer, learner.behaviour_log_prob)
    assert np.isfinite(metrics["reward_loss"]) and metrics["reward_loss"] > 0  # a cross-entropy


def test_noise_gan_matches_the_moments_of_a_gaussian_dataset():
    rng = np.random.default_rng(0)
    data = {"obs": rng.normal([2.0, -1.0], [0.5, 2.0], (4000, 2)).astype(np.float32),
            "actions": np.clip(rng.normal(0.3, 0.2, (4000, 1)), -1, 1).astype(np.float32)}
    scaler = PairScaler.from_data(data["obs"], np.array([-1.0]), np.array([1.0]))
    gan = NoiseGAN(GANConfig(hidden=(64, 64), steps=2000), scaler, 2, 1)
    more = NoiseGAN(GANConfig(hidden=(64, 64), steps=100), scaler, 2, 1)
    rng = np.random.default_rng(1)
    state, history = gan.train(gan.init(jax.random.key(0)), data, rng)
    # A GAN's iterate oscillates about the data, and the thread count's float rounding shifts the oscillation (one
    # core against two moved the last iterate's action mean from 0.03 to 0.23 off; iterates 100 steps apart swing
    # from 0.07 to 0.51): the moments are read from the iterates at steps 2,100-3,000, 100 apart, pooled.
    samples = []
    for i in range(10):
        state, late = more.train(state, data, rng)
        history += late
        samples.append(gan.sample(state, 1000, seed=2 + i))
    fake = {k: np.concatenate([s[k] for s in samples]) for k in ("obs", "actions")}
    np.testing.assert_allclose(fake["obs"].mean(0), [2.0, -1.0], atol=0.3)
    np.testing.assert_allclose(fake["obs"].std(0), [0.5, 2.0], rtol=0.3)
    assert abs(fake["actions"].mean() - 0.3) < 0.15  # 0.75 of the actions' std; the untrained generator is 0.56 off
    assert 0.3 < history[-1]["disc_accuracy_expert"] < 0.8  # D near chance: the generator caught up


def test_behaviour_cloning_imitates_the_inverted_pendulum_expert():
    train, _, _ = shipped("InvertedPendulum-v5")
    env = make_env("InvertedPendulum-v5")
    scaler = PairScaler.from_data(train.obs, env.action_space.low, env.action_space.high)
    policy, history = train_bc(BCConfig(steps=2000), {"obs": train.obs, "actions": train.actions}, scaler,
                               env.action_space.low, env.action_space.high, seed=0)
    assert history[-1]["bc_loss"] < history[0]["bc_loss"]
    assert evaluate(policy, env, 3, EVAL_SEED_OFFSET).mean >= 900


def test_input_noise_perturbs_both_batches_by_its_std_and_only_what_r_phi_trains_on():
    from acganirl.irl.reward import RewardNet, maxent_loss, with_input_noise

    rng = np.random.default_rng(0)
    batch = lambda n: {"obs": rng.normal(size=(n, 3)).astype(np.float32),  # noqa: E731
                       "actions": rng.uniform(-1, 1, (n, 2)).astype(np.float32),
                       "log_probs": rng.normal(size=n).astype(np.float32)}
    expert, samples = batch(20_000), batch(20_000)
    noisy_expert, noisy_samples = with_input_noise(0.3, jax.random.key(1), expert, samples)
    shifts = [np.asarray(noisy[k]) - plain[k] for noisy, plain in ((noisy_expert, expert), (noisy_samples, samples))
              for k in ("obs", "actions")]
    for shift in shifts:
        np.testing.assert_allclose(shift.std(0), 0.3, rtol=0.03)
        np.testing.assert_allclose(shift.mean(0), 0.0, atol=0.01)
    assert abs(np.corrcoef(shifts[0][:, 0], shifts[2][:, 0])[0, 1]) < 0.03  # expert and sample noise independent
    np.testing.assert_array_equal(noisy_samples["log_probs"], samples["log_probs"])

    net = RewardNet((8,))
    small_e, small_s = {k: v[:64] for k, v in expert.items()}, {k: v[:64] for k, v in samples.items()}
    params = net.init(jax.random.key(0), small_e["obs"], small_e["actions"])
    config = MaxEntConfig(grad_penalty=10.0)
    key = jax.random.key(7)
    clean, _ = maxent_loss(net, config, params, small_e, small_s, key)
    noisy, _ = maxent_loss(net, dataclasses.replace(config, input_noise=0.3), params, small_e, small_s, key)
    gp_key, noise_key = jax.random.split(key)
    by_hand, _ = maxent_loss(net, config, params, *with_input_noise(0.3, noise_key, small_e, small_s), gp_key)
    np.testing.assert_allclose(float(noisy), float(by_hand), rtol=1e-6)
    assert abs(float(noisy) - float(clean)) > 1e-4


def _toy_reward_problem(rng, n_expert=200, n_samples=400):
    from acganirl.rl.buffer import ReplayBuffer

    expert = {"obs": rng.normal(1.0, 0.2, (n_expert, 2)).astype(np.float32),
              "actions": np.full((n_expert, 1), 0.5, np.float32)}
    scaler = PairScaler.from_data(expert["obs"], np.array([-1.0]), np.array([1.0]))
    buffer = ReplayBuffer(n_samples, 2, 1)
    for _ in range(n_samples):
        buffer.add(rng.normal(-1.0, 0.5, 2), rng.uniform(-1, 1, 1), 0.0, np.zeros(2), False, np.log(0.5))
    return expert, scaler, buffer


def test_an_ensemble_reads_the_mean_of_its_networks_each_with_its_own_loss_and_round_trips(tmp_path):
    from acganirl.irl.reward import maxent_loss, reward_heads
    from acganirl.reward_export import load_reward, save_reward

    expert, scaler, buffer = _toy_reward_problem(np.random.default_rng(0))
    config = MaxEntConfig(hidden=(16,), batch_size=32, steps_per_update=5, lr=3e-3, grad_penalty=1.0, ensemble=3)
    reward = MaxEntReward(config, expert, scaler, seed=0)
    assert all(leaf.shape[0] == 3 for leaf in jax.tree.leaves(reward.params))
    head = lambda params, k: jax.tree.map(lambda x: x[k], params)  # noqa: E731
    obs, actions = scaler.obs(expert["obs"][:20]), scaler.actions(expert["actions"][:20])
    per_head = np.asarray(reward_heads(reward.net, reward.params, obs, actions, heads=3))
    assert per_head.shape == (3, 20) and not np.allclose(per_head[0], per_head[1])  # different initialisations
    for k in range(3):
        np.testing.assert_allclose(per_head[k], reward.net.apply(head(reward.params, k), obs, actions), rtol=1e-6)
    np.testing.assert_allclose(reward.reward_fn(reward.params, expert["obs"][:20], expert["actions"][:20], None),
                               per_head.mean(axis=0), rtol=1e-6)
    # the ensemble's loss is the sum of each network's loss with its own split of the key
    batch = {**scaler.pairs(buffer.gather(np.arange(32))), "log_probs": buffer.log_probs[:32]}
    demo = {**scaler.pairs({k: expert[k][:32] for k in ("obs", "actions")}), "log_probs": np.zeros(32, np.float32)}
    key = jax.random.key(7)
    total, _ = reward.loss(reward.params, demo, batch, key)
    keys = jax.random.split(key, 3)
    each = [maxent_loss(reward.net, config, head(reward.params, k), demo, batch, keys[k])[0] for k in range(3)]
    np.testing.assert_allclose(float(total), float(sum(each)), rtol=1e-5)
    before = reward.update(buffer)
    for _ in range(20):
        after = reward.update(buffer)
    assert after["reward_expert_mean"] - after["reward_sample_mean"] > before["reward_expert_mean"] - before["reward_sample_mean"]
    save_reward(tmp_path / "reward.msgpack", reward, "Toy-v0")
    loaded = load_reward(tmp_path / "reward.msgpack")
    assert loaded.heads == 3
    np.testing.assert_allclose(loaded(expert["obs"][:20], expert["actions"][:20], chunk=7),  # scored in 3 pieces
                               loaded(expert["obs"][:20], expert["actions"][:20]), rtol=1e-6)
    np.testing.assert_allclose(loaded(expert["obs"][:20], expert["actions"][:20]),
                               reward.reward_fn(reward.params, expert["obs"][:20], expert["actions"][:20], None), rtol=1e-5)


def test_one_network_is_stored_unstacked_as_before():
    expert, scaler, _ = _toy_reward_problem(np.random.default_rng(0))
    one = MaxEntReward(MaxEntConfig(hidden=(16,)), expert, scaler, seed=0)
    init_key, _ = jax.random.split(jax.random.key(0))  # MaxEntReward's own split of its seed
    plain = one.net.init(init_key, np.zeros((1, 2)), np.zeros((1, 1)))
    for got, want in zip(jax.tree.leaves(one.params), jax.tree.leaves(plain), strict=True):
        np.testing.assert_array_equal(got, want)


def test_a_pair_scaler_with_obs_dims_reads_only_the_leading_dimensions():
    rng = np.random.default_rng(0)
    obs = rng.normal(2.0, 3.0, (100, 5)).astype(np.float32)
    full = PairScaler.from_data(obs, np.array([-1.0]), np.array([1.0]))
    head = PairScaler.from_data(obs, np.array([-1.0]), np.array([1.0]), obs_dims=2)
    assert head.obs_width == 2 and full.obs_width == 5
    np.testing.assert_array_equal(head.obs(obs), full.obs(obs)[:, :2])
    changed = obs.copy()
    changed[:, 2:] += 100.0  # the dimensions not read
    np.testing.assert_array_equal(head.obs(changed), head.obs(obs))
    raw = head.raw_obs(head.obs(obs[:3]))  # full width again: the read dimensions back, the rest at the mean
    assert raw.shape == (3, 5)
    np.testing.assert_allclose(raw[:, :2], obs[:3, :2], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(raw[:, 2:], np.broadcast_to(obs.mean(0)[2:], (3, 3)), rtol=1e-5)
    again = PairScaler.from_dict(head.to_dict())
    assert again.obs_dims == 2 and PairScaler.from_dict(full.to_dict()).obs_dims is None
    for bad in (0, 6):
        with pytest.raises(UserError, match=f"pair_obs_dims={bad}: the observations have 5 dimensions"):
            PairScaler.from_data(obs, np.array([-1.0]), np.array([1.0]), obs_dims=bad)

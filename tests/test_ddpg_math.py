"""Eqs. 11-15 on tiny inputs against float64 hand computations."""

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from acganirl.config import AgentConfig
from acganirl.rl.ddpg import DDPG, soft_update, td_target

jax.config.update("jax_enable_x64", False)


def test_td_target_matches_hand_computation():
    r = np.array([1.0, -0.5, 2.0])
    term = np.array([0.0, 1.0, 0.0])
    next_q = np.array([3.0, 10.0, -1.0])
    gamma = 0.9
    expected = np.array([1.0 + 0.9 * 3.0, -0.5, 2.0 + 0.9 * -1.0], np.float64)
    got = np.asarray(td_target(jnp.asarray(r, jnp.float32), jnp.asarray(term, jnp.float32),
                               jnp.asarray(next_q, jnp.float32), gamma), np.float64)
    np.testing.assert_allclose(got, expected, rtol=1e-6)


def test_soft_update_matches_hand_computation():
    online = {"w": np.array([1.0, 2.0]), "b": np.array([[3.0]])}
    target = {"w": np.array([0.0, -2.0]), "b": np.array([[1.0]])}
    tau = 0.01
    got = soft_update(jax.tree.map(jnp.float32, online), jax.tree.map(jnp.float32, target), tau)
    for k in online:
        np.testing.assert_allclose(np.asarray(got[k], np.float64), tau * online[k] + (1 - tau) * target[k], rtol=1e-6)


def _numpy_mlp(params, x):
    dense = params["params"]["MLP_0"]
    names = sorted(dense, key=lambda n: int(n.split("_")[1]))
    for n in names[:-1]:
        x = np.maximum(x @ np.asarray(dense[n]["kernel"], np.float64) + np.asarray(dense[n]["bias"], np.float64), 0)
    n = names[-1]
    return x @ np.asarray(dense[n]["kernel"], np.float64) + np.asarray(dense[n]["bias"], np.float64)


def _critic_np(critic_params, k, obs, act):
    if "Critic_0" in critic_params["params"]:  # a single critic (DDPG)
        one = critic_params["params"]["Critic_0"]
    else:  # stacked critics (TD3)
        one = jax.tree.map(lambda p: p[k], critic_params["params"]["VmapCritic_0"])
    return _numpy_mlp({"params": one}, np.concatenate([obs, act], -1))[..., 0]


@pytest.mark.parametrize("td3", [False, True])
def test_critic_loss_is_eq12_with_eq11_targets(td3):
    cfg = AgentConfig(hidden=(5, 4), gamma=0.9, td3=td3, target_noise=0.0)  # no smoothing noise: exact targets
    low, high = -np.ones(2), np.ones(2)
    agent = DDPG(cfg, obs_dim=3, low=low, high=high)
    state = agent.init(jax.random.key(1))
    rng = np.random.default_rng(0)
    batch = {"obs": rng.normal(size=(6, 3)).astype(np.float32), "actions": rng.uniform(-1, 1, (6, 2)).astype(np.float32),
             "rewards": rng.normal(size=6).astype(np.float32), "next_obs": rng.normal(size=(6, 3)).astype(np.float32),
             "terminated": np.array([0, 0, 1, 0, 0, 1], np.float32)}
    stats = (np.zeros(3, np.float32), np.ones(3, np.float32))
    loss, _ = agent.critic_loss(state.critic_params, state, batch, jax.random.key(0), stats)

    obs, nobs = batch["obs"].astype(np.float64), batch["next_obs"].astype(np.float64)
    next_a = np.tanh(_numpy_mlp(jax.device_get(state.actor_target), nobs))
    next_q = np.min([_critic_np(jax.device_get(state.critic_target), k, nobs, next_a) for k in range(cfg.n_critics)], 0)
    y = batch["rewards"] + 0.9 * (1 - batch["terminated"]) * next_q
    expected = sum(np.mean((y - _critic_np(jax.device_get(state.critic_params), k, obs, batch["actions"])) ** 2)
                   for k in range(cfg.n_critics))
    np.testing.assert_allclose(float(loss), expected, rtol=1e-5)


def test_actor_loss_is_minus_mean_q_of_first_critic():
    agent = DDPG(AgentConfig(hidden=(4, 4), td3=True), obs_dim=2, low=-2 * np.ones(1), high=2 * np.ones(1))
    state = agent.init(jax.random.key(3))
    obs = np.random.default_rng(1).normal(size=(5, 2)).astype(np.float32)
    loss = agent.actor_loss(state.actor_params, state.critic_params, {"obs": obs},
                            (np.zeros(2, np.float32), np.ones(2, np.float32)))
    a = 2 * np.tanh(_numpy_mlp(jax.device_get(state.actor_params), obs.astype(np.float64)))  # squashed to [-2, 2]
    expected = -np.mean(_critic_np(jax.device_get(state.critic_params), 0, obs.astype(np.float64), a))
    np.testing.assert_allclose(float(loss), expected, rtol=1e-5)


def test_actor_cloning_term_is_q_filtered_on_the_demonstration_rows():
    cfg = AgentConfig(hidden=(4, 4), td3=True, bc_weight=0.4)
    agent = DDPG(cfg, obs_dim=2, low=-2 * np.ones(2), high=2 * np.ones(2), demo_rows=4)
    state = agent.init(jax.random.key(3))
    rng = np.random.default_rng(1)
    obs = rng.normal(size=(7, 2)).astype(np.float32)
    actions = rng.uniform(-2, 2, (7, 2)).astype(np.float32)
    loss = agent.actor_loss(state.actor_params, state.critic_params, {"obs": obs, "actions": actions},
                            (np.zeros(2, np.float32), np.ones(2, np.float32)))

    critic, o = jax.device_get(state.critic_params), obs.astype(np.float64)
    a = 2 * np.tanh(_numpy_mlp(jax.device_get(state.actor_params), o))
    q = _critic_np(critic, 0, o, a)
    better = _critic_np(critic, 0, o[:4], actions[:4].astype(np.float64)) > q[:4]
    assert 0 < better.sum() < 4  # the filter keeps some demonstration rows and drops others
    error = (((a[:4] - actions[:4]) / 2) ** 2).mean(axis=1)
    expected = -q.mean() + 0.4 * np.abs(q).mean() * np.mean(better * error)
    np.testing.assert_allclose(float(loss), expected, rtol=1e-5)


def test_actor_output_stays_in_action_bounds():
    low, high = np.array([-3.0, 0.0]), np.array([3.0, 0.5])
    agent = DDPG(AgentConfig(hidden=(8,)), obs_dim=2, low=low, high=high)
    state = agent.init(jax.random.key(0))
    big = 1e3 * np.random.default_rng(0).normal(size=(100, 2)).astype(np.float32)
    a = np.asarray(agent.act(state, big, (np.zeros(2, np.float32), np.ones(2, np.float32)) ))
    assert np.all(a >= low) and np.all(a <= high)
    raw = _numpy_mlp(jax.device_get(state.actor_params), np.clip(big, -10, 10).astype(np.float64))
    np.testing.assert_allclose(a, (high + low) / 2 + (high - low) / 2 * np.tanh(raw), rtol=1e-5, atol=1e-6)


def test_policy_delay_updates_actor_once_per_group():
    cfg = AgentConfig(hidden=(4,), td3=True, policy_delay=2, batch_size=3)
    agent = DDPG(cfg, obs_dim=2, low=-np.ones(1), high=np.ones(1))
    state = agent.init(jax.random.key(0))
    assert agent.batch_shape(6) == (3, 2, 3)
    with pytest.raises(ValueError):
        agent.batch_shape(5)
    rng = np.random.default_rng(0)
    shape = agent.batch_shape(4)
    batch = {"obs": rng.normal(size=shape + (2,)).astype(np.float32), "actions": rng.uniform(-1, 1, shape + (1,)).astype(np.float32),
             "rewards": rng.normal(size=shape).astype(np.float32), "next_obs": rng.normal(size=shape + (2,)).astype(np.float32),
             "terminated": np.zeros(shape, np.float32)}
    stats = (np.zeros(2, np.float32), np.ones(2, np.float32))
    state, _ = agent.update(state, batch, stats)
    assert int(state.actor_opt[0].count) == 2   # 4 critic steps / delay 2
    assert int(state.critic_opt[0].count) == 4


def test_critic_warmup_steps_the_critic_and_its_target_only():
    """``update_critic``: n critic steps, each followed by eq. 15 on the critic's target with tau; the actor, its
    target and its optimiser are untouched; a constant reward of 1 pulls Q towards 1 / (1 - gamma)."""
    cfg = AgentConfig(hidden=(8,), td3=True, gamma=0.5, tau=0.1, batch_size=16, critic_lr=1e-2)
    agent = DDPG(cfg, obs_dim=2, low=-np.ones(1), high=np.ones(1), reward_fn=lambda p, o, a, n: jnp.ones(o.shape[:-1]))
    state = agent.init(jax.random.key(0))
    before = jax.device_get(state)
    rng = np.random.default_rng(0)
    shape = (300, 16)
    batch = {"obs": rng.normal(size=shape + (2,)).astype(np.float32),
             "actions": rng.uniform(-1, 1, shape + (1,)).astype(np.float32),
             "rewards": np.zeros(shape, np.float32), "next_obs": rng.normal(size=shape + (2,)).astype(np.float32),
             "terminated": np.zeros(shape, np.float32)}
    stats = (np.zeros(2, np.float32), np.ones(2, np.float32))
    one = jax.tree.map(lambda x: x[:1], batch)
    after_one, _ = agent.update_critic(jax.tree.map(jnp.copy, before), one, stats)
    for a, online, target in zip(*(jax.tree.leaves(t) for t in (after_one.critic_target, after_one.critic_params,
                                                                  before.critic_target))):
        np.testing.assert_allclose(np.asarray(a), 0.1 * np.asarray(online) + 0.9 * np.asarray(target),
                                   rtol=1e-5, atol=1e-7)
    state, metrics = agent.update_critic(state, batch, stats)
    assert int(state.critic_opt[0].count) == 300 and int(state.actor_opt[0].count) == 0
    for name in ("actor_params", "actor_target"):
        for a, b in zip(jax.tree.leaves(getattr(state, name)), jax.tree.leaves(getattr(before, name))):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    q = agent.critic.apply(state.critic_params, jnp.asarray(batch["obs"][0]), jnp.asarray(batch["actions"][0]))
    q_before = agent.critic.apply(before.critic_params, jnp.asarray(batch["obs"][0]), jnp.asarray(batch["actions"][0]))
    assert abs(float(q.mean()) - 2.0) < 0.5 < abs(float(q_before.mean()) - 2.0)  # 1 / (1 - 0.5) = 2


@pytest.mark.parametrize("layer_norm", [False, True])
@pytest.mark.parametrize("n", [1, 2, 3])
def test_critic_members_equal_the_vmapped_ensemble(n, layer_norm):
    from acganirl.nets import CriticEnsemble, critic_members

    rng = np.random.default_rng(0)
    obs, action = jnp.asarray(rng.normal(size=(5, 3)), jnp.float32), jnp.asarray(rng.normal(size=(5, 2)), jnp.float32)
    critic = CriticEnsemble((8, 8), n, layer_norm)
    params = critic.init(jax.random.key(1), obs, action)
    names = {str(path[-2].key) for path, _ in jax.tree_util.tree_flatten_with_path(params)[0]}
    assert ({"LayerNorm_0", "LayerNorm_1"} <= names) == layer_norm
    whole = np.asarray(critic.apply(params, obs, action))
    assert whole.shape == (n, 5)
    for first, expected in ((None, whole), (1, whole[:1])):
        got = np.asarray(critic_members(critic, params, obs, action, n=first))
        np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-6)


def test_a_layer_normed_critic_normalises_each_hidden_layer():
    """Dense, LayerNorm, ReLU: with LayerNorm's initial scale 1 and bias 0, a hidden layer's pre-activations have
    mean 0 and variance 1 over its units for every input, however large the input."""
    from acganirl.nets import MLP

    net = MLP((16,), 1, layer_norm=True)
    x = jnp.asarray(np.random.default_rng(0).normal(size=(4, 3)) * np.array([[1.0], [10.0], [100.0], [1000.0]]),
                    jnp.float32)
    params = net.init(jax.random.key(0), x)
    _, inter = net.apply(params, x, capture_intermediates=lambda mdl, _: isinstance(mdl, nn.LayerNorm),
                         mutable=["intermediates"])
    (normed,) = inter["intermediates"]["LayerNorm_0"]["__call__"]
    np.testing.assert_allclose(np.asarray(normed.mean(-1)), 0.0, atol=1e-5)
    np.testing.assert_allclose(np.asarray(normed.var(-1)), 1.0, rtol=1e-3)
    out = np.asarray(net.apply(params, x))[:, 0]
    plain = MLP((16,), 1)
    plain_out = np.asarray(plain.apply(plain.init(jax.random.key(0), x), x))[:, 0]
    assert np.abs(out).max() < 10 < np.abs(plain_out).max()  # the plain net's output grows with its input

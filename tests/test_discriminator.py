"""The discriminator's loss, sign convention, diagnostics and reward forms on tiny inputs."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from acganirl.adversarial import DiscriminatorConfig, DiscriminatorTrainer, discriminator_loss, reward_from_logits
from acganirl.adversarial.discriminator import gradient_penalty


def _sigmoid(x):
    return 1 / (1 + np.exp(-x))


def test_loss_is_binary_cross_entropy_with_expert_high():
    expert = np.array([2.0, -1.0, 0.5])
    generated = np.array([-3.0, 0.2])
    loss, m = discriminator_loss(jnp.asarray(expert, jnp.float32), jnp.asarray(generated, jnp.float32))
    hand = -np.mean(np.log(_sigmoid(expert))) - np.mean(np.log(1 - _sigmoid(generated)))
    np.testing.assert_allclose(float(loss), hand, rtol=1e-6)
    assert float(m["disc_accuracy_expert"]) == pytest.approx(2 / 3)
    assert float(m["disc_accuracy_generated"]) == pytest.approx(1 / 2)
    p = _sigmoid(np.concatenate([expert, generated]))
    np.testing.assert_allclose(float(m["disc_entropy"]), np.mean(-p * np.log(p) - (1 - p) * np.log(1 - p)), rtol=1e-5)
    # swapping the roles raises the loss: the convention is not symmetric
    swapped, _ = discriminator_loss(jnp.asarray(generated, jnp.float32), jnp.asarray(expert, jnp.float32))
    assert float(swapped) > float(loss)


def test_loss_and_entropy_stay_finite_for_huge_logits():
    loss, m = discriminator_loss(jnp.array([1e4, -1e4]), jnp.array([-1e4, 1e4]))
    assert np.isfinite(float(loss)) and float(loss) == pytest.approx(1e4, rel=1e-6)
    assert np.isfinite(float(m["disc_entropy"]))


def test_reward_forms():
    logits = np.array([-2.0, 0.0, 3.0])
    d = _sigmoid(logits)
    np.testing.assert_allclose(reward_from_logits(jnp.asarray(logits), "gail"), -np.log(1 - d), rtol=1e-6)
    np.testing.assert_allclose(reward_from_logits(jnp.asarray(logits), "airl"), np.log(d) - np.log(1 - d), rtol=1e-6)
    np.testing.assert_allclose(reward_from_logits(jnp.asarray(logits), "gan"), np.log(d), rtol=1e-6)
    with pytest.raises(ValueError):
        reward_from_logits(jnp.asarray(logits), "wgan")


def test_trained_discriminator_separates_and_calls_expert_high():
    rng = np.random.default_rng(0)
    n, b = 200, 64
    trainer = DiscriminatorTrainer(DiscriminatorConfig(hidden=(32, 32), lr=1e-3, batch_size=b, grad_penalty=0.0), obs_dim=2, action_dim=1)
    state = trainer.init(jax.random.key(0))
    expert = {"obs": rng.normal(1.0, 0.3, (n, b, 2)).astype(np.float32), "actions": np.full((n, b, 1), 0.5, np.float32)}
    generated = {"obs": rng.normal(-1.0, 0.3, (n, b, 2)).astype(np.float32), "actions": np.full((n, b, 1), -0.5, np.float32)}
    state, metrics = trainer.update(state, expert, generated)
    assert trainer.update._cache_size() == 1
    logits_expert = trainer.logits(state.params, expert["obs"][0], expert["actions"][0])
    logits_generated = trainer.logits(state.params, generated["obs"][0], generated["actions"][0])
    assert float((logits_expert > 0).mean()) > 0.99 and float((logits_generated < 0).mean()) > 0.99
    assert float(metrics["disc_loss"]) < 0.5  # the mean over the call, starting from log 4 = 1.39


@pytest.mark.parametrize("norm, expected", [(1.0, 0.0), (3.0, 4.0)])
def test_gradient_penalty_of_a_linear_logit_is_its_gradient_norm_minus_one_squared(norm, expected):
    w_obs, w_act = np.array([0.6, 0.0], np.float32) * norm, np.array([0.8], np.float32) * norm  # |w| = norm
    logit = lambda o, a: o @ w_obs + a @ w_act  # noqa: E731
    rng = np.random.default_rng(0)
    batch = lambda: {"obs": rng.normal(size=(8, 2)).astype(np.float32), "actions": rng.normal(size=(8, 1)).astype(np.float32)}  # noqa: E731
    assert float(gradient_penalty(logit, batch(), batch(), jax.random.key(0))) == pytest.approx(expected, abs=1e-5)


def test_penalised_discriminator_still_separates_but_keeps_smaller_logits():
    rng = np.random.default_rng(0)
    n, b = 200, 64
    expert = {"obs": rng.normal(1.0, 0.3, (n, b, 2)).astype(np.float32), "actions": np.full((n, b, 1), 0.5, np.float32)}
    generated = {"obs": rng.normal(-1.0, 0.3, (n, b, 2)).astype(np.float32), "actions": np.full((n, b, 1), -0.5, np.float32)}
    spans = {}
    for gp in (0.0, 10.0):
        trainer = DiscriminatorTrainer(DiscriminatorConfig(hidden=(32, 32), lr=1e-3, batch_size=b, grad_penalty=gp), 2, 1)
        state, metrics = trainer.update(trainer.init(jax.random.key(0)), expert, generated)
        le = trainer.logits(state.params, expert["obs"][0], expert["actions"][0])
        lg = trainer.logits(state.params, generated["obs"][0], generated["actions"][0])
        assert float((le > 0).mean()) > 0.99 and float((lg < 0).mean()) > 0.99
        spans[gp] = float(le.mean() - lg.mean())
        assert ("disc_grad_penalty" in metrics) == (gp > 0)
    assert spans[10.0] < spans[0.0]


@pytest.mark.parametrize("form", ["gail", "airl"])
def test_a_generators_d_saved_as_a_reward_file_pays_what_it_paid_the_generator(tmp_path, form):
    """``save_discriminator_reward``: the loaded file's reward(s, a) on raw pairs is the generator's
    ``reward_fn`` (D's logit in its reward form, on the run's pair scaling); an unknown form is a one-line error."""
    from acganirl.adversarial.generator_reward import DiscriminatorReward, GeneratorRewardConfig
    from acganirl.errors import UserError
    from acganirl.pairs import PairScaler
    from acganirl.reward_export import load_reward, save_discriminator_reward

    rng = np.random.default_rng(0)
    expert = {"obs": rng.normal(2.0, 3.0, (300, 3)).astype(np.float32), "actions": rng.uniform(-2, 2, (300, 1)).astype(np.float32)}
    scaler = PairScaler.from_data(expert["obs"], np.array([-2.0]), np.array([2.0]))
    config = GeneratorRewardConfig(discriminator=DiscriminatorConfig(hidden=(16, 16), batch_size=32), reward_form=form)
    d = DiscriminatorReward(config, expert, scaler, seed=0)
    obs, actions = rng.normal(size=(50, 3)).astype(np.float32), rng.uniform(-2, 2, (50, 1)).astype(np.float32)
    save_discriminator_reward(tmp_path / "reward.msgpack", d.params, config, scaler, "Pendulum-v1")
    loaded = load_reward(tmp_path / "reward.msgpack", "Pendulum-v1")
    paid = np.asarray(d.reward_fn(d.params, obs, actions, obs))
    assert loaded.kind == "discriminator" and paid.std() > 0
    np.testing.assert_allclose(loaded(obs, actions), paid, rtol=1e-5, atol=1e-6)
    save_discriminator_reward(tmp_path / "bad.msgpack", d.params, config.__class__(reward_form="softmax"), scaler, "Pendulum-v1")
    with pytest.raises(UserError, match="bad.msgpack is corrupt or not a reward file"):
        load_reward(tmp_path / "bad.msgpack")

"""Grid dynamics, reward maps (generated and loaded), exact planning and the expert on small grids."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from acganirl.errors import UserError
from acganirl.grid import (ExpertConfig, RewardMap, RewardMapConfig, cell_features, expert_trajectories,
                           generate_reward_map, greedy_actions, inflow, load_reward_map, make_grid_mdp,
                           optimal_q_values, optimal_values, policy_values, save_reward_map, successor_values,
                           transition_rewards)

UP, DOWN, LEFT, RIGHT = range(4)


def test_off_grid_move_stays_put_and_pays_minus_one():
    mdp = make_grid_mdp(3)
    corner, centre = 0, 4  # (0, 0) and (1, 1)
    assert int(mdp.next_state[corner, UP]) == corner and int(mdp.next_state[corner, LEFT]) == corner
    assert int(mdp.next_state[corner, DOWN]) == 3 and int(mdp.next_state[corner, RIGHT]) == 1
    assert list(np.asarray(mdp.next_state[centre])) == [1, 7, 3, 5]
    r = transition_rewards(mdp, jnp.array([1.0, 0, 0, 0, 0.5, 0, 0, 0, 0]))
    np.testing.assert_allclose(np.asarray(r[corner]), [0.0, 1.0, 0.0, 1.0])  # the current cell pays, bumps pay -1
    np.testing.assert_allclose(np.asarray(r[centre]), [0.5] * 4)
    bumps = np.asarray(mdp.next_state) == np.arange(9)[:, None]
    np.testing.assert_array_equal(np.asarray(mdp.move_penalty), np.where(bumps, -1.0, 0.0))


@pytest.mark.parametrize("size", [2, 3, 7])
def test_shift_primitives_equal_the_next_state_gather_and_scatter(size):
    mdp = make_grid_mdp(size)
    key_v, key_f = jax.random.split(jax.random.PRNGKey(size))
    v = jax.random.normal(key_v, (mdp.n_states,))
    flow = jax.random.uniform(key_f, (4, mdp.n_states))
    np.testing.assert_array_equal(np.asarray(successor_values(mdp, v)), np.asarray(v[mdp.next_state].T))
    scattered = jnp.zeros(mdp.n_states).at[mdp.next_state.T].add(flow)
    np.testing.assert_allclose(np.asarray(inflow(mdp, flow)), np.asarray(scattered), rtol=1e-6)


def test_generated_map_is_binary_and_made_of_its_objects():
    rm = generate_reward_map(RewardMapConfig(size=30, seed=3))
    assert rm.cells.shape == (30, 30) and set(np.unique(rm.cells)) == {0.0, 1.0}
    rows, cols = np.mgrid[0:30, 0:30]
    goal = np.hypot(rows - rm.goal_centre[0], cols - rm.goal_centre[1]) <= rm.goal_radius
    objects = np.zeros((30, 30), bool)
    objects[rm.objects[:, 0], rm.objects[:, 1]] = True
    np.testing.assert_array_equal(rm.cells == 1, goal | objects)
    assert len(rm.objects) == 18 and not (goal & objects).any()
    np.testing.assert_array_equal(generate_reward_map(RewardMapConfig(size=30, seed=3)).cells, rm.cells)


def test_features_come_from_the_objects_not_the_cells():
    rm = generate_reward_map(RewardMapConfig(size=10, seed=1))
    features = cell_features(rm)
    assert features.shape == (10, 10, 4)
    scrambled = RewardMap(cells=1 - rm.cells, goal_centre=rm.goal_centre, goal_radius=rm.goal_radius,
                          objects=rm.objects)
    np.testing.assert_array_equal(cell_features(scrambled), features)
    np.testing.assert_allclose(features[rm.objects[:, 0], rm.objects[:, 1], 3], 1.0)
    with pytest.raises(UserError, match="tabular"):
        cell_features(RewardMap(cells=rm.cells))


@pytest.mark.parametrize("suffix", [".csv", ".png"])
def test_reward_map_file_round_trip(tmp_path, suffix):
    rm = generate_reward_map(RewardMapConfig(size=8, seed=0))
    save_reward_map(tmp_path / f"map{suffix}", rm)
    loaded = load_reward_map(tmp_path / f"map{suffix}")
    np.testing.assert_array_equal(loaded.cells, rm.cells)
    assert loaded.goal_centre is None and len(loaded.objects) == 0


def test_bad_reward_map_files_give_one_line_user_errors(tmp_path):
    from PIL import Image

    cases = {
        "missing.csv": None,
        "values.csv": "0,1\n2,0\n",
        "text.csv": "0,a\n1,0\n",
        "oblong.csv": "0,1,0\n1,0,0\n",
        "ragged.csv": "0,1\n1\n",
        "map.txt": "0,1\n1,0\n",
        "broken.png": "not a png",
    }
    for name, text in cases.items():
        if text is not None:
            (tmp_path / name).write_text(text)
    Image.fromarray(np.array([[0, 128], [255, 0]], np.uint8)).save(tmp_path / "grey.png")
    Image.fromarray(np.zeros((2, 3), np.uint8)).save(tmp_path / "oblong.png")
    for name in [*cases, "grey.png", "oblong.png"]:
        with pytest.raises(UserError) as info:
            load_reward_map(tmp_path / name)
        assert "\n" not in str(info.value) and name in str(info.value)


def test_value_iteration_satisfies_bellman_and_beats_other_policies():
    mdp = make_grid_mdp(6)
    reward = jnp.asarray(generate_reward_map(RewardMapConfig(size=6, seed=2)).flat)
    q = optimal_q_values(mdp, reward)
    v = q.max(axis=1)
    residual = transition_rewards(mdp, reward) + mdp.discount * v[mdp.next_state] - q
    assert float(jnp.abs(residual).max()) < 1e-5
    np.testing.assert_allclose(np.asarray(policy_values(mdp, reward, greedy_actions(q))), np.asarray(v), atol=1e-4)
    random_actions = jax.random.randint(jax.random.PRNGKey(0), (mdp.n_states,), 0, 4)
    assert bool((policy_values(mdp, reward, random_actions) <= v + 1e-4).all())
    with pytest.raises(UserError, match="discount"):
        optimal_values(make_grid_mdp(3, discount=1.0), jnp.zeros(9))


def test_value_iteration_on_a_corridor_by_hand():
    """On 2 x 2 with only cell (1, 1) rewarding, the best is to reach it and then hop back and forth."""
    mdp = make_grid_mdp(2)
    v = np.asarray(optimal_values(mdp, jnp.array([0.0, 0.0, 0.0, 1.0])), np.float64)
    g = 0.9
    hop = 1 / (1 - g**2)  # V(3) = 1 + g V(1),  V(1) = g V(3): in (1, 1), moving away and back
    np.testing.assert_allclose(v, [g * g * hop, g * hop, g * hop, hop], rtol=1e-5)


def test_expert_follows_the_dynamics_and_acts_optimally():
    mdp = make_grid_mdp(8)
    reward = generate_reward_map(RewardMapConfig(size=8, seed=0)).flat
    demos = expert_trajectories(mdp, reward, ExpertConfig(n_trajectories=6, length=12, seed=4))
    states, actions = np.asarray(demos.states), np.asarray(demos.actions)
    assert states.shape == (6, 12) and actions.shape == (6, 11)
    np.testing.assert_array_equal(np.asarray(mdp.next_state)[states[:, :-1], actions], states[:, 1:])
    q = np.asarray(optimal_q_values(mdp, jnp.asarray(reward)))
    chosen = q[states[:, :-1], actions]
    assert (chosen >= q[states[:, :-1]].max(axis=-1) - 1e-5).all()
    explicit = expert_trajectories(mdp, reward, ExpertConfig(starts=((0, 0), (7, 3)), length=5))
    np.testing.assert_array_equal(np.asarray(explicit.states[:, 0]), [0, 59])
    with pytest.raises(UserError, match="inside"):
        expert_trajectories(mdp, reward, ExpertConfig(starts=((8, 0),)))

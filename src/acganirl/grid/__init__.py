"""The grid world of the paper's Sec. IV.B: known dynamics, exact planning, experts and MaxEnt IRL."""

from acganirl.grid.experts import (ExpertConfig, Trajectories, expert_trajectories, optimal_action_log_policy,
                                   rollout, start_cells)
from acganirl.grid.features import FEATURE_NAMES, cell_features
from acganirl.grid.maxent_grid import MaxEntGridConfig, MaxEntResult, make_maxent_trainer, train_maxent
from acganirl.grid.mdp import ACTIONS, OFF_GRID_PENALTY, GridMDP, make_grid_mdp, transition_rewards
from acganirl.grid.metrics import expected_value_difference, greedy_agreement, recovery_metrics, reward_correlation
from acganirl.grid.planning import greedy_actions, optimal_q_values, optimal_values, policy_values
from acganirl.grid.reward_maps import RewardMap, RewardMapConfig, generate_reward_map, load_reward_map, save_reward_map
from acganirl.grid.reward_models import ConvReward, make_reward_model
from acganirl.grid.soft_planning import (demo_log_likelihood, demo_visitation, maxent_gradient, reward_gradient,
                                         soft_value_iteration, state_visitation)

__all__ = [
    "ExpertConfig", "Trajectories", "expert_trajectories", "optimal_action_log_policy", "rollout", "start_cells",
    "FEATURE_NAMES", "cell_features", "MaxEntGridConfig", "MaxEntResult", "make_maxent_trainer", "train_maxent",
    "ACTIONS", "OFF_GRID_PENALTY", "GridMDP", "make_grid_mdp", "transition_rewards",
    "expected_value_difference", "greedy_agreement", "recovery_metrics", "reward_correlation",
    "greedy_actions", "optimal_q_values", "optimal_values", "policy_values",
    "RewardMap", "RewardMapConfig", "generate_reward_map", "load_reward_map", "save_reward_map",
    "ConvReward", "make_reward_model", "demo_log_likelihood", "demo_visitation", "maxent_gradient",
    "reward_gradient", "soft_value_iteration", "state_visitation",
]

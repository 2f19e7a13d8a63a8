"""The grid world of the paper's Sec. IV.B: known dynamics, exact planning, experts and MaxEnt IRL."""

from acganirl.grid.experts import (ExpertConfig, Trajectories, expert_trajectories, optimal_action_log_policy,
                                   rollout, start_cells)
from acganirl.grid.features import FEATURE_NAMES, cell_features
from acganirl.grid.maxent_grid import MaxEntGridConfig, MaxEntResult, make_maxent_trainer, train_maxent
from acganirl.grid.mdp import (ACTIONS, OFF_GRID_PENALTY, GridMDP, inflow, make_grid_mdp, successor_values,
                              transition_rewards)
from acganirl.grid.metrics import expected_value_difference, greedy_agreement, recovery_metrics, reward_correlation
from acganirl.grid.planning import (greedy_actions, optimal_q_values, optimal_value_map, optimal_values,
                                    policy_values)
from acganirl.grid.reward_maps import RewardMap, RewardMapConfig, generate_reward_map, load_reward_map, save_reward_map
from acganirl.grid.reward_models import ConvReward, make_reward_model
from acganirl.grid.soft_planning import (SoftPolicy, demo_counts, demo_visitation, expected_counts, maxent_gradient,
                                         maxent_log_likelihood, soft_value_iteration, soft_value_map,
                                         state_visitation, time_weights, trajectory_log_likelihood)

__all__ = [
    "ExpertConfig", "Trajectories", "expert_trajectories", "optimal_action_log_policy", "rollout", "start_cells",
    "FEATURE_NAMES", "cell_features", "MaxEntGridConfig", "MaxEntResult", "make_maxent_trainer", "train_maxent",
    "ACTIONS", "OFF_GRID_PENALTY", "GridMDP", "inflow", "make_grid_mdp", "successor_values", "transition_rewards",
    "expected_value_difference", "greedy_agreement", "recovery_metrics", "reward_correlation",
    "greedy_actions", "optimal_q_values", "optimal_value_map", "optimal_values", "policy_values",
    "RewardMap", "RewardMapConfig", "generate_reward_map", "load_reward_map", "save_reward_map",
    "ConvReward", "make_reward_model", "SoftPolicy", "demo_counts", "demo_visitation", "expected_counts",
    "maxent_gradient", "maxent_log_likelihood", "soft_value_iteration", "soft_value_map", "state_visitation",
    "time_weights",
    "trajectory_log_likelihood",
]

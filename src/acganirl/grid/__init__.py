"""The grid world of the paper's Sec. IV.B: known dynamics, exact planning, experts and MaxEnt IRL,
and AC-GAN-IRL / GAN-IRL / IRL on it (:mod:`acganirl.grid.experiment`)."""

from acganirl.grid.ac_generator import ACGeneratorConfig, ac_virtual_experts
from acganirl.grid.encoding import (MovePairScaler, decode_moves, encode_cells, move_code, observation_table,
                                    snap_cells)
from acganirl.grid.env import GridWorldEnv
from acganirl.grid.experiment import ALGOS, GridRunConfig, check_grid_config, grid_run_config, run_gridworld
from acganirl.grid.experts import (ExpertConfig, Trajectories, expert_trajectories, optimal_action_log_policy,
                                   rollout, start_cells)
from acganirl.grid.features import FEATURE_NAMES, cell_features
from acganirl.grid.maxent_grid import MaxEntGridConfig, MaxEntResult, make_maxent_trainer, train_maxent
from acganirl.grid.mdp import (ACTIONS, OFF_GRID_PENALTY, GridMDP, inflow, make_grid_mdp, successor_values,
                              transition_rewards)
from acganirl.grid.metrics import (expected_value_difference, greedy_agreement, recovery_metrics, reward_correlation,
                                   trajectory_returns)
from acganirl.grid.planning import (greedy_actions, optimal_q_values, optimal_value_map, optimal_values,
                                    policy_values)
from acganirl.grid.reward_maps import RewardMap, RewardMapConfig, generate_reward_map, load_reward_map, save_reward_map
from acganirl.grid.reward_models import ConvReward, make_reward_model
from acganirl.grid.sequence_gan import GRID_GAN, decode_sequences, gan_virtual_experts, sequence_samples
from acganirl.grid.sequences import chain_moves, mix, mix_weights, valid_steps
from acganirl.grid.soft_planning import (SoftPolicy, demo_counts, demo_visitation, expected_counts, maxent_gradient,
                                         maxent_log_likelihood, soft_value_iteration, soft_value_map,
                                         state_visitation, time_weights, trajectory_log_likelihood)

__all__ = [
    "ACGeneratorConfig", "ac_virtual_experts", "MovePairScaler", "decode_moves", "encode_cells", "move_code",
    "observation_table", "snap_cells", "GridWorldEnv", "ALGOS", "GridRunConfig", "check_grid_config",
    "grid_run_config", "run_gridworld", "trajectory_returns", "GRID_GAN", "decode_sequences", "gan_virtual_experts",
    "sequence_samples", "chain_moves", "mix", "mix_weights", "valid_steps",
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

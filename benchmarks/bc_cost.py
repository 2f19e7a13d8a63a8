"""What the actor's Q-filtered cloning term (``AgentConfig.bc_weight``) costs per gradient step.

TD3 with LayerNorm critics at Hopper-v5's sizes (the few-demo-share-ln preset's learner), half of every batch
demonstration rows, with and without the term, the two updates alternating in one process on the same batch
(``throughput.alternating_rates``). The term adds one forward pass of the first critic on the demonstration rows
per actor step.

    python benchmarks/bc_cost.py --out benchmarks/results/bc-cost.json
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from throughput import alternating_rates, random_batch, report  # noqa: E402

from acganirl.config import AgentConfig  # noqa: E402
from acganirl.rl.ddpg import DDPG  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rounds", type=int, default=8, help="alternating calls of each update")
    p.add_argument("--steps", type=int, default=1000, help="gradient steps per call")
    p.add_argument("--out", type=Path)
    args = p.parse_args()
    obs_dim, act_dim = 11, 3
    low, high = -np.ones(act_dim, np.float32), np.ones(act_dim, np.float32)
    base = AgentConfig(td3=True, critic_layer_norm=True)
    rows = base.batch_size // 2
    agents = {"without": DDPG(base, obs_dim, low, high, demo_rows=rows),
              "bc_weight_0.4": DDPG(replace(base, bc_weight=0.4), obs_dim, low, high, demo_rows=rows)}
    batch = random_batch(agents["without"], args.steps, obs_dim, act_dim, np.random.default_rng(0))
    first, rates = alternating_rates(agents, batch, args.steps, obs_dim, args.rounds)
    ratio = {k: rates["bc_weight_0.4"][k] / rates["without"][k] for k in rates["without"]}
    report({"demo_rows": rows, "rates": rates, "with_over_without": ratio, "first_call_metrics": first}, args.out)


if __name__ == "__main__":
    main()

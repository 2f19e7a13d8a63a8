"""A control for retrains: a copy of an AC-GAN-IRL run folder whose reward file is the generator's final D.

D is the reward GAIL and DAC train their policies on: trained against the generator's own samples, it pays what
tells them from the demonstrations, not a reward of the task, and is said not to be re-optimisable from scratch.
The copy keeps the run's ``config.json`` and ``summary.json`` (its demonstrations and expert return) and holds D,
read as the generator read it (``generator_reward.reward_form`` of D's logit), with the run's pair scaling, from
the generator's checkpoint (``generator/checkpoint.pkl``, which the run folder must still have).
``acganirl retrain COPY ...`` then retrains D as it retrains r_phi:

    python benchmarks/discriminator_reward.py RUN OUT
    acganirl retrain OUT --steps 100000 --seed 1 --learner expert --demo-share 0.5
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from flax import serialization

from acganirl.pairs import PairScaler
from acganirl.pipeline_config import read_pipeline_config
from acganirl.reward_export import find_reward, load_reward, save_discriminator_reward
from acganirl.run_files import CONFIG, GENERATOR_DIR, SUMMARY
from acganirl.rundir import RunDir


def discriminator_copy(run: Path, out: Path) -> Path:
    config = read_pipeline_config(RunDir.open_existing(run))
    checkpoint = RunDir.open_existing(run / GENERATOR_DIR).load_checkpoint()  # a missing one is a one-line error
    path = find_reward(run)
    load_reward(path, config.env_id)  # the run's r_phi file: its pair scaling is the one D was trained with
    scaler = PairScaler.from_dict(serialization.msgpack_restore(path.read_bytes())["scaler"])
    out.mkdir(parents=True, exist_ok=False)
    for name in (CONFIG, SUMMARY):
        shutil.copy2(run / name, out / name)
    save_discriminator_reward(out / path.name, checkpoint["reward_learner"]["params"], config.generator_reward,
                              scaler, config.env_id)
    load_reward(out / path.name, config.env_id)  # reads back
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a finished AC-GAN-IRL run folder with its generator checkpoint")
    parser.add_argument("out", type=Path, help="the copy to write (must not exist)")
    args = parser.parse_args()
    print(discriminator_copy(args.run, args.out))


if __name__ == "__main__":
    main()

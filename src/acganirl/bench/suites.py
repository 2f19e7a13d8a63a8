"""Suites: grids of (algorithm x env x seed x setting) runs, as data.

A :class:`Suite` names its algorithms, envs, seeds and settings, a preset, and
config overrides for every run (``common``), per env (``per_env``, where each
env's budget lives) and per setting. Overrides are :class:`PipelineConfig`
fields by dotted path (``"generator.agent.actor_lr"``) or as nested tables.
The generator-only row is not a run: it is read from the AC-GAN-IRL runs.

Built-in suites (:data:`SUITES`): ``paper``, ``lr``, ``smoke`` and ``few-demo``. A suite file
(TOML or JSON, :func:`load_suite_file`) has the same fields::

    name = "pendulum"
    preset = "paper"
    algos = ["ac-gan-irl", "irl"]
    envs = ["Pendulum-v1"]
    seeds = [0, 1, 2]
    metric2_at = [0.5, 1.0]
    [common]
    "policy.eval_every" = 1000
    [per_env."Pendulum-v1"]
    total_steps = 20000
    generator_steps = 6000
    [[settings]]
    name = "lr=1e-3"
    algos = ["ac-gan-irl"]          # optional: the setting's runs are made for these algos only
    envs = ["Pendulum-v1"]          # optional: and on these envs only
    seeds = [0, 1]                  # optional: and with these of the suite's seeds only
    overrides = { "generator.agent.actor_lr" = 1e-3, "generator.agent.critic_lr" = 1e-3 }
    [[settings]]
    name = "one demonstration"
    overrides = { n_demos = 1 }
    parts = [{ algos = ["ac-gan-irl"] }, { algos = ["irl"], seeds = [0] }]  # optional: the cells of any part
    [retrain]                       # optional: each finished run's learned reward, retrained from scratch
                                    # ([[retrain]] once per stage for several, each with its own seed, learner, share)
    steps = 20000
    seed = 1
    algos = ["ac-gan-irl"]          # optional: only these algorithms' rewards (default: every IRL algorithm's)
    envs = ["Pendulum-v1"]          # optional: and on these envs only
    settings = ["lr=1e-3"]          # optional: and of these settings only

**The paper's budgets.** The paper trains "nearly 10,000, 20,000 and 30,000 iterations"
(InvertedPendulum, Hopper, HalfCheetah) with "the number of iterations for each round of
training set to 20", and does not say what an iteration is. Here one iteration is one
environment interaction on the run's counter (:data:`INTERACTIONS_PER_ITERATION`): the DDPG
reading, one env step and, at ``updates_per_step = 1``, one gradient step. The budgets are the
whole run's, every phase included; AC-GAN-IRL gives :data:`GENERATOR_SHARE` of its budget to
the generator and :data:`VIRTUAL_SHARE` to D_vir. A round of 20 iterations is not a setting of
its own: the update schedule is the preset's (``paper``: an update call every 200 steps).
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from acganirl.algorithms import ALGOS, GENERATOR_ALGOS, IRL_ALGOS
from acganirl.errors import UserError
from acganirl.presets import PRESETS
from acganirl.run_files import RETRAIN_LEARNERS, retrain_folder_name


@dataclass(frozen=True)
class Cells:
    """(algorithm, env, seed) cells of a suite's grid: every one, or only those of ``algos``, ``envs`` and ``seeds``."""

    algos: tuple[str, ...] | None = None
    envs: tuple[str, ...] | None = None
    seeds: tuple[int, ...] | None = None

    def hold(self, algo: str, env_id: str | None = None, seed: int | None = None) -> bool:
        """Whether the cells hold ``algo`` (on ``env_id``, with ``seed``; None: on some env, with some seed)."""
        return ((self.algos is None or algo in self.algos) and (env_id is None or self.envs is None or env_id in self.envs)
                and (seed is None or self.seeds is None or seed in self.seeds))


@dataclass(frozen=True)
class Setting:
    """A named set of config overrides, for every algorithm, env and seed of the suite or only for ``algos``,
    ``envs`` and ``seeds``; or, with ``parts``, for the cells of any of the parts."""

    name: str
    overrides: dict = field(default_factory=dict)
    algos: tuple[str, ...] | None = None
    envs: tuple[str, ...] | None = None
    seeds: tuple[int, ...] | None = None
    parts: tuple[Cells, ...] = ()
    """Groups of cells, each with its own algos, envs and seeds, in place of the setting's own filters (which are
    then None): a setting measured on some rows of some envs only, each row where it was."""

    def __post_init__(self):
        if self.parts and (self.algos, self.envs, self.seeds) != (None, None, None):
            raise ValueError(f"setting {self.name!r}: give parts or algos, envs and seeds, not both")

    @property
    def cells(self) -> tuple[Cells, ...]:
        """The setting's cells: its parts, or the one group its own filters make."""
        return self.parts or (Cells(self.algos, self.envs, self.seeds),)

    def applies_to(self, algo: str, env_id: str | None = None, seed: int | None = None) -> bool:
        return any(cells.hold(algo, env_id, seed) for cells in self.cells)


@dataclass(frozen=True)
class Retrain:
    """``acganirl retrain`` of every finished run's learned reward, as a stage of the suite
    (:mod:`acganirl.bench.retrain_stage`): a fresh policy with the run's pi_k settings (or ``learner``'s) and
    ``seed``, ``steps`` interactions on the frozen r_phi, in the run's folder ``retrain-sSEED``."""

    steps: int
    seed: int = 1
    learner: str = "policy"
    """Whose settings the fresh policy takes (``acganirl retrain --learner``): pi_k's, the AC generator's or the
    env's expert recipe; the folder is then ``retrain-LEARNER-sSEED``."""
    algos: tuple[str, ...] | None = None
    """Only the rewards of these algorithms (None: of every algorithm with a MaxEnt IRL phase)."""
    envs: tuple[str, ...] | None = None
    """Only on these envs (None: every env)."""
    settings: tuple[str, ...] | None = None
    """Only the runs of these settings, by name (None: every setting)."""
    demo_share: float = 0.0
    """The share of every policy batch drawn from the run's training demonstrations (``acganirl retrain
    --demo-share``); the folder then has ``-demosSHARE`` before the seed."""

    @property
    def folder(self) -> str:
        """The retrain's folder inside each run's, as ``acganirl retrain`` names it (``retrain-expert-demos0.5-s1``)."""
        return retrain_folder_name(self.seed, self.learner, self.demo_share)

    def applies_to(self, algo: str, env_id: str, setting: str) -> bool:
        return ((self.algos is None or algo in self.algos) and (self.envs is None or env_id in self.envs)
                and (self.settings is None or setting in self.settings))


@dataclass(frozen=True)
class Suite:
    """A grid of pipeline runs and how its report reads them."""

    name: str
    algos: tuple[str, ...]
    envs: tuple[str, ...]
    seeds: tuple[int, ...]
    per_env: dict = field(default_factory=dict)
    """Overrides per env id; each env's ``total_steps`` (its budget) is set here."""
    preset: str = "tuned"
    """The preset every run starts from (:mod:`acganirl.presets`)."""
    common: dict = field(default_factory=dict)
    """Overrides of every run."""
    settings: tuple[Setting, ...] = (Setting("default"),)
    metric2_at: tuple[float, ...] = (0.25, 0.5, 1.0)
    """Metric 2 is reported at these fractions of each env's budget."""
    description: str = ""
    normalised: bool = False
    """Also report normalised returns, aggregated over envs (:mod:`acganirl.bench.normalised_section`)."""
    retrains: tuple[Retrain, ...] = ()
    """Stages that retrain each finished IRL run's learned reward from scratch, each with its own learner, seed and
    share (each in its own folder of the run), and report how far that gets."""


# --- the paper's experiments ------------------------------------------------------------------
PAPER_ENVS = ("InvertedPendulum-v5", "Hopper-v5", "HalfCheetah-v5")
PAPER_ITERATIONS = {"InvertedPendulum-v5": 10_000, "Hopper-v5": 20_000, "HalfCheetah-v5": 30_000}
"""The paper's "nearly 10,000, 20,000 and 30,000 iterations"."""
INTERACTIONS_PER_ITERATION = 1
"""One iteration = one environment interaction on the run's counter (module docstring)."""
GENERATOR_SHARE = 0.3
"""AC-GAN-IRL's generator phase, as a share of the run's budget."""
VIRTUAL_SHARE = 0.05
"""D_vir's transitions, as a share of the run's budget (AC-GAN-IRL pays them in interactions)."""
PAPER_SEEDS = (0, 1, 2, 3, 4)
PAPER_LEARNING_RATES = (1e-3, 3e-4, 1e-4)
"""The generator's learning rates of the paper's Figure 3 and Table 5 (actor and critic alike)."""

PAPER_COMMON = {
    # Budgets of 10,000 to 30,000 interactions: 1,000 random steps per phase instead of 2,000, an
    # evaluation every 500 (metric 1's resolution) and a checkpoint every 5,000.
    "generator.learning_starts": 1_000, "policy.learning_starts": 1_000,
    "generator.eval_every": 500, "policy.eval_every": 500,
    "generator.checkpoint_every": 5_000, "policy.checkpoint_every": 5_000,
}


def paper_budgets(interactions_per_iteration: int = INTERACTIONS_PER_ITERATION) -> dict:
    """Per-env overrides: the whole run's budget and AC-GAN-IRL's generator and D_vir shares of it."""
    out = {}
    for env_id, iterations in PAPER_ITERATIONS.items():
        budget = iterations * interactions_per_iteration
        out[env_id] = {"total_steps": budget, "generator_steps": int(GENERATOR_SHARE * budget),
                       "virtual_steps": int(VIRTUAL_SHARE * budget)}
    return out


def lr_setting(lr: float) -> Setting:
    """AC-GAN-IRL's generator (actor and critic) at learning rate ``lr``; the IRL phase keeps the preset's."""
    name = f"lr={lr:.0e}".replace("e-0", "e-")  # lr=3e-4
    return Setting(name, {"generator.agent.actor_lr": lr, "generator.agent.critic_lr": lr}, GENERATOR_ALGOS)


PAPER = Suite(
    name="paper", preset="paper", algos=ALGOS, envs=PAPER_ENVS, seeds=PAPER_SEEDS,
    per_env=paper_budgets(), common=PAPER_COMMON, settings=(Setting("paper"),),
    description="The paper's Tables 2-4 and 6 and Figure 3 (left): the five rows on the three MuJoCo tasks, 5 seeds.")

LR = Suite(
    name="lr", preset="paper", algos=GENERATOR_ALGOS, envs=PAPER_ENVS, seeds=PAPER_SEEDS,
    per_env=paper_budgets(), common=PAPER_COMMON, settings=tuple(lr_setting(lr) for lr in PAPER_LEARNING_RATES),
    description="The paper's Table 5 and Figure 3 (middle, right): AC-GAN-IRL's generator at three learning rates. "
                "lr=3e-4 is the paper preset's own rate, so those runs are the paper suite's AC-GAN-IRL runs.")

SMOKE_NET = {"hidden": (64, 64), "batch_size": 64}
SMOKE = Suite(
    name="smoke", preset="paper", algos=ALGOS, envs=("InvertedPendulum-v5",),
    seeds=(0, 1),
    per_env={"InvertedPendulum-v5": {"total_steps": 2_000, "generator_steps": 800, "virtual_steps": 200}},
    common={"n_demos": 4, "generator.learning_starts": 200, "policy.learning_starts": 200,
            "generator.eval_every": 200, "policy.eval_every": 200, "generator.eval_episodes": 2,
            "policy.eval_episodes": 2, "generator.agent": SMOKE_NET, "policy.agent": SMOKE_NET,
            "generator.checkpoint_every": 400, "policy.checkpoint_every": 400,
            "generator_reward.discriminator": SMOKE_NET, "maxent.hidden": (64, 64), "maxent.batch_size": 64,
            "gan.hidden": (64, 64), "gan.discriminator": SMOKE_NET, "gan.steps": 200, "bc.hidden": (64, 64),
            "bc.steps": 300},
    settings=(Setting("lr=3e-4", {"generator.agent.actor_lr": 3e-4, "generator.agent.critic_lr": 3e-4}),
              lr_setting(1e-3)),
    metric2_at=(0.5, 1.0),
    description="The same machinery on tiny budgets: 10 runs of 2,000 interactions on InvertedPendulum-v5.")

# --- one demonstration of a strong expert -------------------------------------------------------
FEW_DEMO_ENVS = ("Hopper-v5", "HalfCheetah-v5", "Walker2d-v5", "Ant-v5")
FEW_DEMO_BUDGET = 300_000
FEW_DEMO_SHARE = "1 episode, demo share 0.5"
"""The setting whose learners, the AC generator and pi_k, draw half of every batch from the one episode
(``demo_share``, paid by D and by r_phi); the recommended row's only."""
FEW_DEMO_SHARE_LN = "1 episode, demo share 0.5, critic LayerNorm"
"""The share setting with LayerNorm in both learners' critics (``agent.critic_layer_norm``), as RLPD pairs them; its
IRL and GAN-IRL rows take both in pi_k, so that the three rows differ only in their virtual pairs."""
FEW_DEMO_SUBSAMPLED_LN = "4 episodes, 1 in 20, demo share 0.5, critic LayerNorm"
"""DAC's subsampled protocol in the LayerNorm setting: the same three rows, each learner's share drawn from the
200 kept transitions."""
_SHARE = {"n_demos": 1, "generator.demo_share": 0.5, "policy.demo_share": 0.5}
_LN = {"generator.agent.critic_layer_norm": True, "policy.agent.critic_layer_norm": True}
_SUBSAMPLED = {"n_demos": 4, "demo_subsample": 20}
_TWO_ENVS = ("Hopper-v5", "Walker2d-v5")
"""The subsampled protocol's envs, and the retrains' (the issue's item 4)."""
FEW_DEMO = Suite(
    name="few-demo", preset="few-demo", algos=ALGOS, envs=FEW_DEMO_ENVS, seeds=(0, 1, 2),
    per_env={env_id: {"demo_set": f"{env_id}-strong"} for env_id in FEW_DEMO_ENVS},
    common={"total_steps": FEW_DEMO_BUDGET, "expert_level": "set"},
    # The first three settings are steps towards the LayerNorm setting: their rows other than AC-GAN-IRL's and
    # BC's from one episode, and BC's from four, run only where they were measured before it replaced them.
    settings=(Setting("1 episode", {"n_demos": 1}, parts=(
                  Cells(("ac-gan-irl", "bc")), Cells(("irl", "gan-irl"), ("Hopper-v5",)),
                  Cells(("gan-irl",), ("Walker2d-v5",), (0, 1)), Cells(("irl",), ("Walker2d-v5",), (0,)))),
              Setting("4 episodes, 1 in 20", _SUBSAMPLED, parts=(
                  Cells(("bc",), _TWO_ENVS), Cells(("ac-gan-irl",), _TWO_ENVS, (0,)))),
              Setting(FEW_DEMO_SHARE, _SHARE, algos=("ac-gan-irl",), envs=("Walker2d-v5",)),
              Setting(FEW_DEMO_SHARE_LN, {**_SHARE, **_LN}, algos=("ac-gan-irl", "irl", "gan-irl")),
              Setting(FEW_DEMO_SUBSAMPLED_LN, {**_SHARE, **_LN, **_SUBSAMPLED}, algos=("ac-gan-irl", "irl", "gan-irl"),
                      envs=_TWO_ENVS)),
    metric2_at=(1 / 3, 2 / 3, 1.0), normalised=True,
    retrains=(Retrain(FEW_DEMO_BUDGET, seed=1, learner="expert", algos=("ac-gan-irl",),
                      envs=_TWO_ENVS, settings=("1 episode", FEW_DEMO_SHARE_LN), demo_share=0.5),
              Retrain(FEW_DEMO_BUDGET, seed=1, learner="generator", algos=("ac-gan-irl",),
                      envs=_TWO_ENVS, settings=(FEW_DEMO_SHARE_LN,), demo_share=0.5)),
    description="One whole demonstration episode of a strong expert on four tasks, and four episodes subsampled 1 in "
                "20 transitions (DAC's protocol) on two; 300,000 interactions per run. The recommended setting (half "
                "of every batch of both learners from the demonstrations, LayerNorm in their critics) runs "
                "AC-GAN-IRL, GAN-IRL and IRL on every task and seed, from one episode and from the subsampled four. "
                "The few-demo preset as it is runs AC-GAN-IRL and BC from one episode, and BC from the subsampled "
                "four, on every task and seed; its other rows, and the share without LayerNorm, only where they "
                "were measured before the LayerNorm setting replaced them. Normalised returns, their interquartile "
                "mean over tasks with stratified bootstrap intervals; AC-GAN-IRL's reward from one episode, with "
                "and without the recommended setting, retrained from scratch on Hopper-v5 and Walker2d-v5 by the "
                "env's expert recipe with half of every batch from the episode, and the recommended setting's by the "
                "run's own generator settings with the same share.")

SUITES: dict[str, Suite] = {suite.name: suite for suite in (PAPER, LR, SMOKE, FEW_DEMO)}


def named_suite(name: str) -> Suite:
    if name not in SUITES:
        raise UserError(f"unknown suite {name!r}: choose one of {', '.join(SUITES)} or pass --suite-file")
    return SUITES[name]


# --- suite files -------------------------------------------------------------------------------
SUITE_KEYS = {"name", "algos", "envs", "seeds", "per_env", "preset", "common", "settings", "metric2_at", "description",
              "normalised", "retrain"}


def load_suite_file(path: str | Path) -> Suite:
    """A suite from a TOML or JSON file (fields of :class:`Suite`; module docstring)."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise UserError(f"cannot read suite file {path}: {exc.strerror}") from None
    try:
        data = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        kind = "JSON" if path.suffix == ".json" else "TOML"
        raise UserError(f"suite file {path} is not valid {kind}: {' '.join(str(exc).split())}") from None
    return suite_from_dict(data, where=str(path))


def suite_from_dict(data: dict, where: str = "suite") -> Suite:
    """Check a suite's fields and types; every problem is one line naming ``where``."""
    if not isinstance(data, dict):
        raise UserError(f"{where}: a suite is a table of fields")
    unknown = set(data) - SUITE_KEYS
    if unknown:
        raise UserError(f"{where}: unknown suite field(s) {', '.join(sorted(unknown))}; "
                        f"known: {', '.join(sorted(SUITE_KEYS))}")
    missing = {"name", "algos", "envs", "seeds"} - set(data)
    if missing:
        raise UserError(f"{where}: missing suite field(s) {', '.join(sorted(missing))}")
    algos = _names(data["algos"], "algos", where)
    for algo in algos:
        if algo not in ALGOS:
            raise UserError(f"{where}: unknown algorithm {algo!r} in algos: choose from {', '.join(ALGOS)}")
    envs = _names(data["envs"], "envs", where)
    seeds = data["seeds"]
    if not isinstance(seeds, list) or not seeds or not all(type(s) is int for s in seeds):
        raise UserError(f"{where}: seeds must be a non-empty list of integers")
    preset = data.get("preset", "tuned")
    if preset not in PRESETS:
        raise UserError(f"{where}: unknown preset {preset!r}: choose one of {', '.join(PRESETS)}")
    per_env = _table(data.get("per_env", {}), "per_env", where)
    for env_id, overrides in per_env.items():
        _table(overrides, f"per_env.{env_id}", where)
    grid = {"algos": algos, "envs": envs, "seeds": tuple(seeds)}
    settings = tuple(_setting(s, i, grid, where) for i, s in enumerate(data.get("settings", [{"name": "default"}])))
    if len({s.name for s in settings}) != len(settings):
        raise UserError(f"{where}: setting names must be different")
    metric2_at = data.get("metric2_at", [0.25, 0.5, 1.0])
    if not isinstance(metric2_at, list) or not all(isinstance(x, (int, float)) and 0 < x <= 1 for x in metric2_at):
        raise UserError(f"{where}: metric2_at must be a list of fractions of the budget in (0, 1]")
    if not isinstance(data["name"], str) or not data["name"]:
        raise UserError(f"{where}: name must be a non-empty string")
    return Suite(name=data["name"], algos=algos, envs=envs, seeds=tuple(seeds), per_env=per_env, preset=preset,
                 common=_table(data.get("common", {}), "common", where), settings=settings,
                 metric2_at=tuple(float(x) for x in metric2_at), description=str(data.get("description", "")),
                 normalised=_flag(data.get("normalised", False), "normalised", where),
                 retrains=_retrains(data.get("retrain"), algos, envs, settings, where))


def suite_to_dict(suite: Suite) -> dict:
    """The suite as plain data (``suite.json`` of a results directory; :func:`suite_from_dict` reads it back)."""
    return {"name": suite.name, "description": suite.description, "preset": suite.preset, "algos": list(suite.algos),
            "envs": list(suite.envs), "seeds": list(suite.seeds), "metric2_at": list(suite.metric2_at),
            "common": suite.common, "per_env": suite.per_env, "normalised": suite.normalised,
            "settings": [_setting_to_dict(s) for s in suite.settings],
            **_retrains_to_dict(suite.retrains)}


def _retrains_to_dict(retrains: tuple[Retrain, ...]) -> dict:
    """``retrain``: one stage as a table (as a suite file writes it), several as a list of tables."""
    if not retrains:
        return {}
    stages = [_retrain_to_dict(r) for r in retrains]
    return {"retrain": stages[0] if len(stages) == 1 else stages}


def _retrain_to_dict(retrain: Retrain) -> dict:
    learner = {"learner": retrain.learner} if retrain.learner != "policy" else {}
    share = {"demo_share": retrain.demo_share} if retrain.demo_share else {}
    return {"steps": retrain.steps, "seed": retrain.seed, **learner, **share,
            **{name: list(getattr(retrain, name)) for name in ("algos", "envs", "settings") if getattr(retrain, name)}}


def _names(value, key: str, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise UserError(f"{where}: {key} must be a non-empty list of strings")
    return tuple(value)


def _table(value, key: str, where: str) -> dict:
    if not isinstance(value, dict):
        raise UserError(f"{where}: {key} must be a table of config overrides")
    return value


CELL_KEYS = ("algos", "envs", "seeds")


def _setting(value, index: int, grid: dict[str, tuple], where: str) -> Setting:
    """``settings[index]``. Its cells may name algorithms, envs and seeds beyond the suite's ``grid`` (a setting copied
    from a larger suite), but each group of them must make at least one of the suite's runs."""
    at = f"settings[{index}]"
    if not isinstance(value, dict) or not isinstance(value.get("name"), str):
        raise UserError(f"{where}: {at} must be a table with a name")
    unknown = set(value) - {"name", "overrides", "parts", *CELL_KEYS}
    if unknown:
        raise UserError(f"{where}: {at} has unknown field(s) {', '.join(sorted(unknown))} "
                        "(a setting has name, overrides, algos, envs, seeds and parts)")
    overrides = _table(value.get("overrides", {}), f"{at}.overrides", where)
    if "parts" not in value:
        own = {key: value[key] for key in CELL_KEYS if key in value}
        return Setting(value["name"], overrides, **vars(_cells(own, at, grid, where)))
    if set(value) & set(CELL_KEYS):
        raise UserError(f"{where}: {at} gives parts and its own {', '.join(k for k in CELL_KEYS if k in value)}: "
                        "give one or the other")
    parts = value["parts"]
    if not isinstance(parts, list) or not parts:
        raise UserError(f"{where}: {at}.parts must be a non-empty list of tables of algos, envs and seeds")
    return Setting(value["name"], overrides,
                   parts=tuple(_cells(part, f"{at}.parts[{i}]", grid, where) for i, part in enumerate(parts)))


def _cells(value, at: str, grid: dict[str, tuple], where: str) -> Cells:
    if not isinstance(value, dict) or set(value) - set(CELL_KEYS):
        raise UserError(f"{where}: {at} must be a table of algos, envs and seeds")
    cells = Cells(_subset(value, "algos", ALGOS, at, where, of="the"), _subset(value, "envs", None, at, where),
                  _subset(value, "seeds", None, at, where))
    if not any(cells.hold(algo, env_id, seed) for algo in grid["algos"] for env_id in grid["envs"]
               for seed in grid["seeds"]):
        raise UserError(f"{where}: {at} makes no run: none of the suite's algos, envs and seeds "
                        f"({', '.join(grid['algos'])}; {', '.join(grid['envs'])}; {', '.join(map(str, grid['seeds']))})")
    return cells


def _setting_to_dict(setting: Setting) -> dict:
    def filters(cells: Cells) -> dict:
        return {key: list(getattr(cells, key)) for key in CELL_KEYS if getattr(cells, key) is not None}

    cells = {"parts": [filters(p) for p in setting.parts]} if setting.parts else filters(setting.cells[0])
    return {"name": setting.name, "overrides": setting.overrides, **cells}


def _retrains(value, suite_algos: tuple[str, ...], suite_envs: tuple[str, ...], settings: tuple[Setting, ...],
              where: str) -> tuple[Retrain, ...]:
    """``retrain``: absent, one table, or a list of tables (TOML ``[[retrain]]``), one per stage; two stages may not
    share a folder name (seed, learner and share)."""
    if value is None:
        return ()
    tables = value if isinstance(value, list) else [value]
    stages = tuple(_retrain(v, suite_algos, suite_envs, settings, where) for v in tables)
    folders = [r.folder for r in stages]
    if len(set(folders)) != len(folders):
        raise UserError(f"{where}: two retrain stages write the same folder {max(folders, key=folders.count)!r}: "
                        "give them another seed, learner or demo_share")
    for stage in stages:
        if not any(stage.applies_to(algo, env_id, s.name) and s.applies_to(algo, env_id)
                   for algo in suite_algos if algo in IRL_ALGOS for env_id in suite_envs for s in settings):
            raise UserError(f"{where}: retrain stage {stage.folder} selects no run: none of the suite's settings makes "
                            "a run of its algos on its envs (an IRL algorithm's)")
    return stages


def _retrain(value, suite_algos: tuple[str, ...], suite_envs: tuple[str, ...], settings: tuple[Setting, ...],
             where: str) -> Retrain:
    if not isinstance(value, dict):
        raise UserError(f"{where}: retrain must be a table with steps and an optional seed, learner, demo_share, "
                        "algos, envs and settings")
    unknown = set(value) - {"steps", "seed", "learner", "demo_share", "algos", "envs", "settings"}
    if unknown:
        raise UserError(f"{where}: retrain has unknown field(s) {', '.join(sorted(unknown))} "
                        "(it has steps, seed, learner, demo_share, algos, envs and settings)")
    learner = value.get("learner", "policy")
    if learner not in RETRAIN_LEARNERS:
        raise UserError(f"{where}: retrain.learner must be one of {', '.join(RETRAIN_LEARNERS)}, got {learner!r}")
    steps, seed = value.get("steps"), value.get("seed", 1)
    if type(steps) is not int or steps <= 0:
        raise UserError(f"{where}: retrain.steps must be a positive integer, got {steps!r}")
    if type(seed) is not int or seed < 0:
        raise UserError(f"{where}: retrain.seed must be a non-negative integer, got {seed!r}")
    share = value.get("demo_share", 0.0)
    if type(share) not in (int, float) or not 0 <= share < 1:
        raise UserError(f"{where}: retrain.demo_share must be a number in [0, 1), got {share!r}")
    algos = _subset(value, "algos", suite_algos, "retrain", where)
    for algo in algos or ():
        if algo not in IRL_ALGOS:
            raise UserError(f"{where}: retrain.algos: {algo} learns no reward to retrain; choose from "
                            f"{', '.join(a for a in IRL_ALGOS if a in suite_algos)}")
    return Retrain(steps, seed, learner, algos, _subset(value, "envs", suite_envs, "retrain", where),
                   _subset(value, "settings", tuple(s.name for s in settings), "retrain", where), float(share))


def _subset(value: dict, key: str, known: tuple | None, at: str, where: str, of: str = "the suite's") -> tuple | None:
    """``<at>.<key>``: None, or a non-empty list of algos, envs, seeds or settings, each of ``known`` if given."""
    if value.get(key) is None:
        return None
    if key != "seeds":
        names = _names(value[key], f"{at}.{key}", where)
    elif isinstance(value[key], list) and value[key] and all(type(seed) is int for seed in value[key]):
        names = tuple(value[key])
    else:
        raise UserError(f"{where}: {at}.seeds must be a non-empty list of integers")
    for name in names:
        if known is not None and name not in known:
            raise UserError(f"{where}: {at}.{key}: {name!r} is not one of {of} {key} ({', '.join(map(str, known))})")
    return names


def _flag(value, key: str, where: str) -> bool:
    if not isinstance(value, bool):
        raise UserError(f"{where}: {key} must be true or false")
    return value

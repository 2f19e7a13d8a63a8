"""A suite's runs: each (algo, env, seed, setting) resolved to one :class:`PipelineConfig` and its key.

A run's config is built in this order, later steps winning: the suite's preset for
(algo, env, seed), then ``common``, then ``per_env[env]``, then the setting's overrides.
Progress bars are switched off (a field the key ignores).
"""

from __future__ import annotations

import dataclasses
import difflib
import types
import typing
from dataclasses import dataclass

from acganirl.bench.keys import config_key, run_name
from acganirl.bench.suites import Suite
from acganirl.errors import UserError
from acganirl.pipeline_config import PipelineConfig, check_pipeline_config
from acganirl.presets import preset_config


@dataclass(frozen=True)
class RunSpec:
    """One cell of a suite's grid."""

    algo: str
    env_id: str
    seed: int
    setting: str
    config: PipelineConfig
    key: str
    """:func:`~acganirl.bench.keys.config_key` of ``config``."""

    @property
    def name(self) -> str:
        return run_name(self.config, self.key)

    @property
    def label(self) -> str:
        return f"{self.algo} {self.env_id} s{self.seed} ({self.setting})"


def expand(suite: Suite) -> list[RunSpec]:
    """Every run of the suite, in grid order (env, setting, algo, seed)."""
    specs = []
    for env_id in suite.envs:
        for setting in suite.settings:
            for algo in suite.algos:
                for seed in suite.seeds:
                    if not setting.applies_to(algo, env_id, seed):
                        continue
                    where = f"suite {suite.name}, {algo} on {env_id}, setting {setting.name}"
                    config = preset_config(suite.preset, algo=algo, env_id=env_id, seed=seed)
                    for overrides in (suite.common, suite.per_env.get(env_id, {}), setting.overrides):
                        config = apply_overrides(config, overrides, where)
                    config = _quiet(config)
                    try:
                        check_pipeline_config(config)
                    except UserError as exc:
                        raise UserError(f"{where}: {exc}") from None
                    specs.append(RunSpec(algo, env_id, seed, setting.name, config, config_key(config)))
    if not specs:
        raise UserError(f"suite {suite.name} has no runs (check the settings' algos, envs, seeds and parts)")
    return specs


def _quiet(config: PipelineConfig) -> PipelineConfig:
    return config.replace(generator=config.generator.replace(progress=False),
                          policy=config.policy.replace(progress=False))


# --- overrides ----------------------------------------------------------------------------------
def apply_overrides(config, overrides: dict, where: str, prefix: str = ""):
    """``config`` (a frozen config dataclass) with ``overrides`` (dotted paths or nested tables) applied.

    Values are checked against the field types: an int is taken for a float (and stored as a float,
    so that 1 and 1.0 give one key), a list for a tuple; anything else wrong is a one-line error.
    """
    hints = typing.get_type_hints(type(config))
    changes = {}
    for name, value in _nest(overrides).items():
        path = prefix + name
        if name not in hints or name not in {f.name for f in dataclasses.fields(config)}:
            raise UserError(f"{where}: unknown config field {path!r}{_suggestion(config, name, prefix)}")
        current = getattr(config, name)
        if dataclasses.is_dataclass(current):
            if not isinstance(value, dict):
                raise UserError(f"{where}: {path} is a table of fields, got {value!r}")
            changes[name] = apply_overrides(current, value, where, path + ".")
        else:
            changes[name] = _coerce(value, hints[name], path, where)
    return dataclasses.replace(config, **changes)


def _field_paths(config, prefix: str = ""):
    """Every dotted path to a leaf field of ``config``."""
    for field in dataclasses.fields(config):
        value = getattr(config, field.name)
        if dataclasses.is_dataclass(value):
            yield from _field_paths(value, prefix + field.name + ".")
        else:
            yield prefix + field.name


def _suggestion(config, name: str, prefix: str) -> str:
    """``" (did you mean 'a.b.name'?)"``: a field of that name deeper down, else the closest path, else nothing."""
    paths = list(_field_paths(config, prefix))
    nested = [p for p in paths if p.rsplit(".", 1)[-1] == name]
    close = nested or difflib.get_close_matches(prefix + name, paths, n=1, cutoff=0.75)
    return f" (did you mean {' or '.join(repr(p) for p in close)}?)" if close else ""


def _nest(overrides: dict) -> dict:
    """``{"a.b": 1, "a": {"c": 2}, "a.d.e": 3}`` -> ``{"a": {"b": 1, "c": 2, "d": {"e": 3}}}`` (later keys win)."""
    out: dict = {}
    for path, value in overrides.items():
        head, _, rest = str(path).partition(".")
        value = _nest({rest: value}) if rest else (_nest(value) if isinstance(value, dict) else value)
        out[head] = _merge(out[head], value) if isinstance(value, dict) and isinstance(out.get(head), dict) else value
    return out


def _merge(a: dict, b: dict) -> dict:
    return {**a, **{k: _merge(a[k], v) if isinstance(v, dict) and isinstance(a.get(k), dict) else v
                    for k, v in b.items()}}


def _coerce(value, hint, path: str, where: str):
    ok, converted = _match(value, hint)
    if not ok:
        raise UserError(f"{where}: {path} = {value!r} does not fit its type {_type_name(hint)}")
    return converted


def _match(value, hint) -> tuple[bool, typing.Any]:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is typing.Any:
        return True, value
    if origin in (typing.Union, types.UnionType):
        for arg in args:
            ok, converted = _match(value, arg)
            if ok:
                return True, converted
        return False, None
    if origin is typing.Literal:
        return value in args, value
    if hint is type(None):
        return value is None, None
    if hint is bool:
        return isinstance(value, bool), value
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool), value
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool), float(value)
    if hint is str:
        return isinstance(value, str), value
    if origin is tuple or hint is tuple:
        if not isinstance(value, (list, tuple)):
            return False, None
        item = args[0] if args else typing.Any
        matched = [_match(v, item) for v in value]
        return all(ok for ok, _ in matched), tuple(v for _, v in matched)
    if isinstance(hint, type):
        return isinstance(value, hint), value
    return True, value


def _type_name(hint) -> str:
    return getattr(hint, "__name__", None) or str(hint).replace("typing.", "")

"""Scenes from trajectory text files, the format of the ETH/UCY and TrajNet pedestrian and vehicle benchmarks.

**Format.** One observation per line: ``frame agent_id x y``, separated by tabs or
spaces, positions in metres in the file's world frame. Blank lines and lines
starting with ``#`` are ignored. All four values are numbers (``10.0`` and ``10``
both read); an agent id is an identifier, so ``1.0`` and ``1`` are the same agent.

**Clock.** ``frame_step`` frame numbers make one time step of ``dt`` seconds (ETH/UCY:
frames 0, 10, 20, ... at 2.5 Hz, so ``frame_step=10, dt=0.4``). A frame's step is its
offset from the file's first frame divided by ``frame_step``, which must come out
whole. An agent missing from a frame has a gap there, and no scene spans a gap.

**Scenes** are cut by :func:`acganirl.forecast.scenes.scenes_from_tracks` (every agent
is a target; its neighbours are the other agents), with ``source="text"`` and no
raster, or with ``walked=True`` the one layer ``walked`` (:mod:`.walked`: the cells anyone
of the recording was seen in before the scene's current step). Several files (:func:`load_text_track_files`) are one episode each, in the
order given (a directory's ``*.txt`` files by name); a file's scenario name is its
stem, and files with the same stem share one scenario index. With ``cache_dir``, each
file's scenes are kept there by a hash of its content and the cut settings
(:mod:`.scene_cache`) and cut once.

**Protocols** (:data:`PROTOCOLS`) are the benchmarks' standard windows by name. A scene
observes ``n_past + 1`` positions (the current one included) and predicts ``n_future``;
``pedestrian`` (ETH/UCY as in Social LSTM, Social GAN, Trajectron++) observes 8 (3.2 s in
the papers' count, 2.8 s from first to current) and predicts 12 (4.8 s) at 0.4 s a step:
one window per agent and start step, at every 20 consecutive steps the agent was seen at.

**Splits** (:func:`split_paths`): published leave-one-scene-out splits come as a folder
holding ``train/``, ``val/`` and ``test/`` folders of ``.txt`` files.

Anything malformed is a :class:`~acganirl.errors.UserError` naming the file, the
line and what is wrong; so is a file that yields no scene at all, whose message
gives the longest run of consecutive steps any agent had.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from acganirl.errors import UserError
from acganirl.forecast.scenes import SPLITS, SceneSet, concatenate, scenes_from_tracks

COLUMNS = ("frame", "agent_id", "x", "y")


@dataclass(frozen=True)
class Protocol:
    """A standard scene window: ``observed`` positions (the current one included), then ``predicted``, ``dt``
    seconds apart, a window starting at every ``stride``-th step."""

    observed: int
    predicted: int
    dt: float
    stride: int = 1

    @property
    def n_past(self) -> int:
        return self.observed - 1


PROTOCOLS = {"pedestrian": Protocol(observed=8, predicted=12, dt=0.4, stride=1)}


def check_window(n_past: int, n_future: int, stride: int, max_others: int) -> int:
    """Raise :class:`UserError` unless the scene window's counts are usable; return the window length."""
    for name, value, least in (("n_past", n_past, 1), ("n_future", n_future, 1), ("stride", stride, 1),
                               ("max_others", max_others, 0)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
            raise UserError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(n_past) + 1 + int(n_future)


def longest_run(steps) -> int:
    """Length of the longest run of consecutive integers in ``steps`` (any order, no repeats)."""
    steps = np.sort(np.asarray(steps, np.int64))
    if len(steps) == 0:
        return 0
    breaks = np.flatnonzero(np.diff(steps) != 1)
    edges = np.concatenate([[-1], breaks, [len(steps) - 1]])
    return int(np.diff(edges).max())


def read_text_tracks(path, frame_step: float) -> dict:
    """The tracks of one file: agent id -> (steps [T] int, positions [T, 2]), agents by id, steps in order."""
    path = Path(path)
    if not (isinstance(frame_step, (int, float, np.number)) and math.isfinite(frame_step) and frame_step > 0):
        raise UserError(f"frame_step must be a positive number of frames per step, got {frame_step!r}")
    if not path.is_file():
        raise UserError(f"trajectory file {path} does not exist")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise UserError(f"{path}: cannot be read as UTF-8 text ({type(err).__name__})") from None
    rows, seen = [], {}
    for number, line in enumerate(text.splitlines(), start=1):
        fields = line.split()
        if not fields or fields[0].startswith("#"):
            continue
        where = f"{path}, line {number}"
        if len(fields) != len(COLUMNS):
            raise UserError(f"{where}: expected 4 columns (frame agent_id x y), got {len(fields)}")
        values = []
        for name, token in zip(COLUMNS, fields):
            try:
                value = float(token)
            except ValueError:
                raise UserError(f"{where}: {name} {token[:40]!r} is not a number") from None
            if not math.isfinite(value):
                raise UserError(f"{where}: {name} is {token[:40]!r}, not a finite number")
            values.append(value)
        frame, agent, x, y = values
        agent = int(agent) if agent.is_integer() else agent
        if (frame, agent) in seen:
            raise UserError(f"{where}: agent {agent} at frame {fields[0]} already appeared on line "
                            f"{seen[frame, agent]}")
        seen[frame, agent] = number
        rows.append((number, frame, agent, x, y))
    if not rows:
        raise UserError(f"{path}: no observations (the file is empty or holds only comments)")
    first = min(frame for _, frame, _, _, _ in rows)
    by_agent: dict = {}
    for number, frame, agent, x, y in rows:
        offset = (frame - first) / frame_step
        step = round(offset)
        if abs(offset - step) > 1e-6:
            raise UserError(f"{path}, line {number}: frame {frame:g} is {frame - first:g} frames after the first "
                            f"frame {first:g}, not a whole number of steps of {frame_step:g} frames")
        by_agent.setdefault(agent, []).append((step, x, y))
    tracks = {}
    for agent in sorted(by_agent, key=float):
        obs = sorted(by_agent[agent])
        steps = np.array([s for s, _, _ in obs], np.int64)
        if len(np.unique(steps)) != len(steps):
            raise UserError(f"{path}: agent {agent} has two observations in one step of {frame_step:g} frames")
        tracks[agent] = (steps, np.array([(x, y) for _, x, y in obs], np.float64))
    return tracks


def load_text_tracks(path, frame_step: float, dt: float, n_past: int, n_future: int, stride: int = 1,
                     max_others: int = 8, scenario_name: str | None = None, episode: int = 0,
                     cache_dir=None, walked: bool = False) -> SceneSet:
    """The scenes of one trajectory file (module docstring); scenario name ``scenario_name`` or the file's stem."""
    path = Path(path)
    name = path.stem if scenario_name is None else scenario_name
    settings = _cut_settings(frame_step, dt, n_past, n_future, stride, max_others, walked)
    scenes = _file_scenes(path, settings, (name,), 0, episode, cache_dir)
    if not len(scenes):
        raise UserError(_no_scene_message(path, [path], settings))
    return scenes


def load_text_track_files(paths, frame_step: float, dt: float, n_past: int, n_future: int, stride: int = 1,
                          max_others: int = 8, cache_dir=None, walked: bool = False) -> SceneSet:
    """The scenes of several trajectory files: ``paths`` is a file, a directory (its ``*.txt``) or a list of them."""
    files = _expand(paths)
    settings = _cut_settings(frame_step, dt, n_past, n_future, stride, max_others, walked)
    names = tuple(dict.fromkeys(f.stem for f in files))
    scenes = concatenate([_file_scenes(path, settings, names, names.index(path.stem), episode, cache_dir)
                          for episode, path in enumerate(files)])
    if not len(scenes):
        raise UserError(_no_scene_message(f"{len(files)} trajectory files", files, settings))
    return scenes


def _cut_settings(frame_step, dt, n_past, n_future, stride, max_others, walked: bool = False) -> dict:
    """The checked settings that decide a file's cut, as plain numbers (the cache key's settings; ``walked`` only
    when set, so that the keys of cuts without it stay as they were)."""
    check_window(n_past, n_future, stride, max_others)
    if not (isinstance(dt, (int, float, np.number)) and math.isfinite(dt) and dt > 0):
        raise UserError(f"dt must be a positive number of seconds, got {dt!r}")
    if not (isinstance(frame_step, (int, float, np.number)) and math.isfinite(frame_step) and frame_step > 0):
        raise UserError(f"frame_step must be a positive number of frames per step, got {frame_step!r}")
    settings = {"frame_step": float(frame_step), "dt": float(dt), "n_past": int(n_past), "n_future": int(n_future),
                "stride": int(stride), "max_others": int(max_others)}
    return {**settings, "walked": True} if walked else settings


def _cut_file(path: Path, settings: dict) -> SceneSet:
    """One file's scenes, scenario and episode 0."""
    tracks = read_text_tracks(path, settings["frame_step"])
    scenes, steps = scenes_from_tracks(tracks, settings["dt"], settings["n_past"], settings["n_future"],
                                       stride=settings["stride"], max_others=settings["max_others"], source="text",
                                       with_steps=True)
    if not settings.get("walked"):
        return scenes
    from acganirl.forecast.walked import CHANNEL, WALKED_EXTENT, walked_rasters
    return replace(scenes, raster=walked_rasters(tracks, steps, scenes.origin, scenes.heading),
                   raster_channels=(CHANNEL,), raster_extent=WALKED_EXTENT)


def _file_scenes(path: Path, settings: dict, names, scenario: int, episode: int, cache_dir) -> SceneSet:
    """One file's scenes, through the cache when ``cache_dir`` is given, with their scenario and episode set."""
    if cache_dir is None:
        scenes = _cut_file(path, settings)
    else:
        from acganirl.forecast.scene_cache import cached_cut
        if not path.is_file():
            raise UserError(f"trajectory file {path} does not exist")
        scenes, _ = cached_cut(cache_dir, path.read_bytes(), settings, lambda: _cut_file(path, settings))
    n = len(scenes)
    return replace(scenes, scenario=np.full(n, scenario, np.int32), episode=np.full(n, episode, np.int32),
                   scenario_names=tuple(names))


def split_paths(root) -> dict[str, Path] | None:
    """``root``'s ``train``, ``val`` and ``test`` folders when it is a folder holding all three and no ``.txt``
    file of its own; None when it holds none of them; a :class:`UserError` for a partial or mixed layout."""
    root = Path(root)
    if not root.is_dir():
        return None
    present = [s for s in SPLITS if (root / s).is_dir()]
    if not present:
        return None
    missing = [s for s in SPLITS if s not in present]
    if missing:
        raise UserError(f"trajectory folder {root} has {', '.join(p + '/' for p in present)} but no "
                        f"{', '.join(m + '/' for m in missing)}: a split layout needs train/, val/ and test/")
    if any(f.is_file() for f in root.glob("*.txt")):
        raise UserError(f"trajectory folder {root} holds both .txt files and train/ val/ test/ folders: pass "
                        f"--data.train, --data.val and --data.test, or move the files")
    return {s: root / s for s in SPLITS}


def _expand(paths) -> list[Path]:
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    files = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(f for f in p.glob("*.txt") if f.is_file())
            if not found:
                raise UserError(f"trajectory directory {p} holds no .txt files (nor train/, val/ and test/ folders)")
            files.extend(found)
        elif p.is_file():
            files.append(p)
        else:
            raise UserError(f"trajectory file or folder {p} does not exist")
    if not files:
        raise UserError("no trajectory files given")
    return files


def _no_scene_message(where, files: list, settings: dict) -> str:
    window = settings["n_past"] + 1 + settings["n_future"]
    read = [(path, read_text_tracks(path, settings["frame_step"])) for path in files]
    longest, agent, path = max(((longest_run(steps), agent, path) for path, tracks in read
                                for agent, (steps, _) in tracks.items()), key=lambda t: t[0])
    return (f"{where}: no scene long enough: a scene needs an agent at {window} consecutive steps "
            f"(n_past + 1 + n_future), the longest track was {longest} steps (agent {agent} in {Path(path).name})")

"""The embedded default dataset: scenes recorded from highway-env, whose IDM/MOBIL vehicles are the expert drivers.

Each recording is one episode of a highway-env scenario (``SCENARIOS``), simulated at
10 Hz and sampled every ``dt`` = 0.5 s (the ego vehicle holds its lane and speed, action
``IDLE``; it is a neighbour, never a target). Every other vehicle that never crashed in
the episode is a target: scenes are cut from its track by
:func:`~acganirl.forecast.scenes.scenes_from_tracks` (2 s of past, 6 s of future, as P2T
on nuScenes), one window every ``stride`` samples. Recordings are split whole into
train / validation / test (:func:`~acganirl.forecast.scenes.split_by_episode`), so no
vehicle's overlapping windows sit in two splits.

Raster, in the target's frame over ``RASTER_EXTENT``, ``RASTER_SIZE`` pixels a side:
``drivable`` (within half a lane width of some lane's centre line) and ``lane_centre``
(within 1 m of one). The road network is static within an episode, so its lane centre
lines are sampled once (every 0.5 m) into a k-d tree and each scene's pixels are
looked up in it.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial import cKDTree

from acganirl.forecast.scenes import SceneSet, concatenate, rotation, scenes_from_tracks, split_by_episode

DT = 0.5
SIMULATION_HZ = 10
N_PAST = 4
N_FUTURE = 12
RASTER_SIZE = 50
RASTER_EXTENT = (-30.0, 145.0, -40.0, 60.0)
RASTER_CHANNELS = ("drivable", "lane_centre")
IDLE = 1
"""highway-env's DiscreteMetaAction index of IDLE (keep lane and speed)."""


@dataclass(frozen=True)
class Scenario:
    """One highway-env scenario: its env id, config overrides, recordings and window stride."""

    env_id: str
    episodes: int
    stride: int
    config: dict = field(default_factory=dict)
    seconds: float = 40.0


SCENARIOS = {
    "highway": Scenario("highway-v0", episodes=8, stride=6, config={"lanes_count": 4, "vehicles_count": 20}),
    "merge": Scenario("merge-v0", episodes=16, stride=3),
    "roundabout": Scenario("roundabout-v0", episodes=16, stride=3),
    "intersection": Scenario("intersection-v0", episodes=10, stride=4),
}
"""Recordings per scenario, chosen so that each gives 1,000 to 2,000 scenes; the strides (in samples) keep the
overlap of one vehicle's windows low on the dense highway."""


def lane_centre_tree(road) -> tuple[cKDTree, np.ndarray]:
    """A k-d tree over points every 0.5 m along every lane's centre line, and each point's lane width."""
    points, widths = [], []
    for lane in road.network.lanes_list():
        s = np.arange(0.0, lane.length + 0.5, 0.5)
        points.extend(lane.position(float(x), 0.0) for x in s)
        widths.extend(lane.width_at(float(x)) for x in s)
    return cKDTree(np.asarray(points)), np.asarray(widths)


def raster_pixel_centres(extent=RASTER_EXTENT, size: int = RASTER_SIZE) -> np.ndarray:
    """[R, R, 2] target-frame centres of the raster's pixels (row = x, column = y; module docstring of scenes)."""
    x_min, x_max, y_min, y_max = extent
    xs = x_min + (np.arange(size) + 0.5) * (x_max - x_min) / size
    ys = y_min + (np.arange(size) + 0.5) * (y_max - y_min) / size
    return np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1)


def road_raster(tree: cKDTree, widths: np.ndarray, origin, heading, pixels: np.ndarray) -> np.ndarray:
    """[2, R, R] uint8 drivable and lane-centre layers of the road around one scene's target frame."""
    world = pixels.reshape(-1, 2) @ rotation(float(heading)).T + np.asarray(origin)
    distance, nearest = tree.query(world)
    drivable = distance <= widths[nearest] / 2.0
    centre = distance <= 1.0
    size = pixels.shape[0]
    return np.stack([drivable, centre]).reshape(2, size, size).astype(np.uint8)


def record_episode(scenario: Scenario, seed: int) -> tuple[dict, dict, list, object]:
    """Run one episode; return (tracks, headings, target ids, road) for :func:`scenes_from_tracks`."""
    import gymnasium as gym
    import highway_env  # noqa: F401  (registers the envs)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make(scenario.env_id, config={"policy_frequency": int(round(1 / DT)),
                                                "simulation_frequency": SIMULATION_HZ,
                                                "duration": scenario.seconds, **scenario.config})
        env.reset(seed=seed)
    base = env.unwrapped
    ids: dict[int, int] = {}
    seen: list = []  # every vehicle ever seen stays referenced, so no new vehicle can reuse a removed one's id()
    positions: dict[int, dict] = {}
    headings: dict[int, dict] = {}
    crashed: set[int] = set()
    ego = base.vehicle

    def observe(step: int):
        for vehicle in base.road.vehicles:
            if id(vehicle) not in ids:
                ids[id(vehicle)] = len(ids)
                seen.append(vehicle)
            agent = ids[id(vehicle)]
            positions.setdefault(agent, {})[step] = np.array(vehicle.position, np.float64)
            headings.setdefault(agent, {})[step] = float(vehicle.heading)
            if vehicle.crashed:
                crashed.add(agent)

    observe(0)
    for step in range(1, int(scenario.seconds / DT) + 1):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env.step(IDLE)
        observe(step)
    road = base.road
    env.close()
    tracks = {a: (np.fromiter(p.keys(), np.int64), np.stack(list(p.values()))) for a, p in positions.items()}
    targets = [a for a in tracks if a not in crashed and a != ids[id(ego)]]
    return tracks, headings, targets, road


def record_scenario(name: str, scenario: Scenario, first_episode: int, seed: int) -> SceneSet:
    """All of one scenario's recordings, with their rasters; episode ids start at ``first_episode``."""
    pixels = raster_pixel_centres()
    sets = []
    for k in range(scenario.episodes):
        tracks, headings, targets, road = record_episode(scenario, seed=seed * 100_003 + first_episode + k)
        scenes = scenes_from_tracks(tracks, DT, N_PAST, N_FUTURE, stride=scenario.stride, scenario=0,
                                    episode=first_episode + k, scenario_names=(name,), source="highway-env",
                                    targets=targets, headings=headings)
        tree, widths = lane_centre_tree(road)
        raster = np.stack([road_raster(tree, widths, o, h, pixels) for o, h in zip(scenes.origin, scenes.heading)]) \
            if len(scenes) else np.zeros((0, len(RASTER_CHANNELS), RASTER_SIZE, RASTER_SIZE), np.uint8)
        sets.append(replace(scenes, raster=raster, raster_channels=RASTER_CHANNELS, raster_extent=RASTER_EXTENT))
    return concatenate(sets)


def make_highway_dataset(seed: int = 0, scenarios: dict[str, Scenario] | None = None, progress=print) -> dict:
    """Record every scenario, label scenario indices, and split by recording into train / val / test."""
    scenarios = SCENARIOS if scenarios is None else scenarios
    names = tuple(scenarios)
    sets, first = [], 0
    for index, (name, scenario) in enumerate(scenarios.items()):
        scenes = record_scenario(name, scenario, first, seed)
        sets.append(replace(scenes, scenario=np.full(len(scenes), index, np.int32), scenario_names=names))
        first += scenario.episodes
        progress(f"{name}: {scenario.episodes} recordings, {len(scenes)} scenes")
    everything = concatenate(sets)
    splits = {}
    for index in range(len(names)):  # split each scenario on its own so that every split holds all of them
        for split, part in split_by_episode(everything.subset(np.flatnonzero(everything.scenario == index)),
                                            seed=seed).items():
            splits.setdefault(split, []).append(part)
    return {split: concatenate(parts).validate(f"highway-env {split} split") for split, parts in splits.items()}

"""Synthetic pedestrian crowds written as trajectory text (``frame agent_id x y``, the ETH/UCY format).

A stand-in for the real pedestrian benchmarks, which cannot be shipped: walkers cross a
scene under a social force model (Helbing and Molnar 1995) and are recorded at 2.5 Hz,
frames 0, 10, 20, ... as in ETH/UCY, so ``--data.protocol pedestrian --data.frame-step
10`` reads them. Two layouts:

* ``plaza``: a 20 m x 20 m square entered at the middle of each side. A walker leaves
  by the opposite side (half of them), or turns left or right (a quarter each) at a
  waypoint inside the square, so its future is one of three modes that its past does
  not tell apart;
* ``corridor``: a 30 m x 6 m corridor walked in both directions, where walkers
  overtake and avoid oncoming ones.

Walkers arrive at each entrance as a Poisson process (``arrivals_per_s`` per entrance),
with a preferred speed drawn from N(1.3, 0.15) m/s (clipped to 0.8-1.8); a share
``pause_share`` of them stop once for 2-6 s at a random time. The force on a walker is
the pull to its preferred velocity toward its next waypoint, relaxed in ``TAU`` = 0.5 s,
plus a repulsion ``A exp((r - d) / B)`` from each other walker within 3 m (d their
distance, r = 0.6 m the sum of two radii, A = 2 m/s^2, B = 0.3 m), integrated at 0.1 s;
recorded positions carry 2 cm of Gaussian noise. Everything is drawn from one seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from acganirl.errors import UserError

SIM_DT = 0.1
RECORD_EVERY = 4
"""Simulation steps per recorded step: 0.4 s."""
FRAME_STEP = 10
TAU, FORCE_A, FORCE_B, RADII, FORCE_RANGE = 0.5, 2.0, 0.3, 0.6, 3.0
SPEED_MEAN, SPEED_STD, SPEED_MIN, SPEED_MAX = 1.3, 0.15, 0.8, 1.8
NOISE = 0.02
REACHED = 0.5
"""Metres from a waypoint at which a walker heads for the next one."""
LAYOUTS = ("plaza", "corridor")


@dataclass(frozen=True)
class CrowdConfig:
    layout: str = "plaza"
    duration_s: float = 300.0
    arrivals_per_s: float = 0.12
    """Poisson arrival rate at each entrance."""
    pause_share: float = 0.15


def _plaza_route(rng, side: int) -> list[np.ndarray]:
    """Waypoints from entrance ``side`` (0 west, 1 south, 2 east, 3 north of a square of half-width 10 m)."""
    half = 10.0
    directions = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    heading = directions[side]
    lateral = np.array([-heading[1], heading[0]])
    start = -half * heading + rng.uniform(-3.0, 3.0) * lateral
    turn = rng.choice(3, p=[0.5, 0.25, 0.25])  # straight, left, right
    if turn == 0:
        return [start, half * heading + rng.uniform(-3.0, 3.0) * lateral]
    out = lateral if turn == 1 else -lateral
    corner = rng.uniform(-4.0, 4.0) * heading + rng.uniform(-2.0, 2.0) * lateral
    return [start, corner, half * out + rng.uniform(-3.0, 3.0) * heading]


def _corridor_route(rng, side: int) -> list[np.ndarray]:
    """Waypoints along a corridor 30 m long and 6 m wide, from its west (side 0) or east end."""
    sign = 1.0 if side == 0 else -1.0
    return [np.array([-15.0 * sign, rng.uniform(-2.5, 2.5)]), np.array([15.0 * sign, rng.uniform(-2.5, 2.5)])]


def simulate_crowd(config: CrowdConfig, seed: int) -> list[tuple[int, int, float, float]]:
    """The recorded observations (frame, agent id, x, y) of one crowd (module docstring), in frame order."""
    if config.layout not in LAYOUTS:
        raise UserError(f"unknown crowd layout {config.layout!r}: use {', '.join(LAYOUTS)}")
    if not (config.duration_s > 0 and config.arrivals_per_s > 0 and 0 <= config.pause_share <= 1):
        raise UserError("a crowd needs duration_s > 0, arrivals_per_s > 0 and pause_share in [0, 1]")
    rng = np.random.default_rng(seed)
    route = _plaza_route if config.layout == "plaza" else _corridor_route
    sides = 4 if config.layout == "plaza" else 2
    n_steps = int(round(config.duration_s / SIM_DT))
    arrival_p = config.arrivals_per_s * SIM_DT
    walkers: dict[int, dict] = {}
    next_id, rows = 1, []
    for step in range(n_steps):
        for side in range(sides):
            if rng.random() < arrival_p:
                waypoints = route(rng, side)
                speed = float(np.clip(rng.normal(SPEED_MEAN, SPEED_STD), SPEED_MIN, SPEED_MAX))
                pause = (rng.uniform(3.0, 12.0), rng.uniform(2.0, 6.0)) if rng.random() < config.pause_share else None
                heading = (waypoints[1] - waypoints[0]) / np.linalg.norm(waypoints[1] - waypoints[0])
                walkers[next_id] = {"pos": waypoints[0].copy(), "vel": speed * heading, "speed": speed,
                                    "route": waypoints[1:], "pause": pause, "age": 0.0}
                next_id += 1
        if not walkers:
            continue
        ids = list(walkers)
        pos = np.array([walkers[i]["pos"] for i in ids])
        vel = np.array([walkers[i]["vel"] for i in ids])
        desired = np.zeros_like(vel)
        for k, i in enumerate(ids):
            w = walkers[i]
            to = w["route"][0] - w["pos"]
            distance = np.linalg.norm(to)
            if distance < REACHED and len(w["route"]) > 1:
                w["route"] = w["route"][1:]
                to = w["route"][0] - w["pos"]
                distance = np.linalg.norm(to)
            paused = w["pause"] is not None and w["pause"][0] <= w["age"] < w["pause"][0] + w["pause"][1]
            desired[k] = 0.0 if paused else w["speed"] * to / max(distance, 1e-6)
        offset = pos[:, None] - pos[None]
        distance = np.linalg.norm(offset, axis=-1)
        np.fill_diagonal(distance, np.inf)
        push = np.where(distance < FORCE_RANGE, FORCE_A * np.exp((RADII - distance) / FORCE_B), 0.0)
        repulsion = (push[..., None] * offset / np.maximum(distance, 1e-6)[..., None]).sum(1)
        vel = vel + SIM_DT * ((desired - vel) / TAU + repulsion)
        speed = np.linalg.norm(vel, axis=-1, keepdims=True)
        vel = vel * np.minimum(1.0, 1.3 * SPEED_MAX / np.maximum(speed, 1e-9))
        pos = pos + SIM_DT * vel
        for k, i in enumerate(ids):
            w = walkers[i]
            w["pos"], w["vel"], w["age"] = pos[k], vel[k], w["age"] + SIM_DT
            if len(w["route"]) == 1 and np.linalg.norm(w["route"][0] - pos[k]) < REACHED:
                del walkers[i]
        if step % RECORD_EVERY == 0:
            frame = FRAME_STEP * (step // RECORD_EVERY)
            for i, w in walkers.items():
                x, y = w["pos"] + rng.normal(0.0, NOISE, 2)
                rows.append((frame, i, float(x), float(y)))
    return rows


def write_crowd(path, rows) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["# frame agent_id x y (metres); synthetic crowd, acganirl.forecast.crowd"]
    lines += [f"{frame}\t{agent}\t{x:.3f}\t{y:.3f}" for frame, agent, x, y in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


CROWD_SPLITS = {
    "train": [("plaza", 1), ("plaza", 2), ("corridor", 3)],
    "val": [("plaza", 4)],
    "test": [("plaza", 5), ("corridor", 6)],
}
"""Recordings of each split: (layout, seed offset); every split's files are distinct crowds."""


def make_crowd_splits(out, seed: int = 0, duration_s: float = 300.0) -> dict[str, list[Path]]:
    """Write ``out/train``, ``out/val`` and ``out/test`` folders of crowd recordings (:data:`CROWD_SPLITS`)."""
    written = {}
    for split, recordings in CROWD_SPLITS.items():
        written[split] = [write_crowd(Path(out) / split / f"{layout}-{offset}.txt",
                                      simulate_crowd(CrowdConfig(layout, duration_s), 1000 * seed + offset))
                          for layout, offset in recordings]
    return written

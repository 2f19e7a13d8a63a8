"""The trajectory-text and nuScenes-table loaders: scene counts, target frames, neighbours, and one-line errors."""

import json
import math

import numpy as np
import pytest

from acganirl.errors import UserError
from acganirl.forecast.nuscenes_tables import load_nuscenes_tables, yaw_from_quaternion
from acganirl.forecast.scenes import to_target_frame, to_world_frame
from acganirl.forecast.text_tracks import load_text_track_files, load_text_tracks

N_SAMPLES = 20
T0 = 1_532_402_927_647_951
PARKED_YAW = 0.7


def _quaternion(yaw):
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def nuscenes_tables():
    """Two scenes of 20 samples in nuScenes v1.0 table format, as table name -> records.

    scene-0001 (singapore-onenorth): ``car-north`` drives +y at 5 m/s over all samples, ``walker``
    (a pedestrian) keeps 3 m to its left and 1 m ahead, ``truck-arc`` drives an arc of radius 20 m in samples 3..17.
    scene-0002 (boston-seaport): ``car-parked`` stands at (50, 60) facing :data:`PARKED_YAW`, ``car-west`` drives
    -x at 4 m/s. Every other annotation's yaw is its direction of travel.
    """
    paths = {  # instance -> (scene, category, first sample, last sample, position at sample k)
        "car-north": (0, "vehicle.car", 0, 19, lambda k: (400.0, 1100.0 + 2.5 * k)),
        "walker": (0, "human.pedestrian.adult", 0, 19, lambda k: (397.0, 1101.0 + 2.5 * k)),
        "truck-arc": (0, "vehicle.truck", 3, 17, lambda k: (600.0 + 20 * math.cos(0.1 * k),
                                                            1100.0 + 20 * math.sin(0.1 * k))),
        "car-parked": (1, "vehicle.car", 0, 19, lambda k: (50.0, 60.0)),
        "car-west": (1, "vehicle.car", 0, 19, lambda k: (80.0 - 2.0 * k, 62.0)),
    }
    logs = [{"token": "log-sg", "location": "singapore-onenorth", "vehicle": "n015", "date_captured": "2018-07-24",
             "logfile": "n015-2018-07-24-11-22-45+0800"},
            {"token": "log-bos", "location": "boston-seaport", "vehicle": "n008", "date_captured": "2018-08-01",
             "logfile": "n008-2018-08-01-15-16-36-0400"}]
    names = sorted({c for _, c, _, _, _ in paths.values()})
    categories = [{"token": f"cat-{n}", "name": n, "description": ""} for n in names]
    scenes, samples, annotations, instances = [], [], [], []
    for s, log in enumerate(logs):
        tokens = [f"s{s}-{k}" for k in range(N_SAMPLES)]
        scenes.append({"token": f"scene-tok-{s}", "name": f"scene-000{s + 1}", "description": "fixture",
                       "log_token": log["token"], "nbr_samples": N_SAMPLES, "first_sample_token": tokens[0],
                       "last_sample_token": tokens[-1]})
        for k, token in enumerate(tokens):
            samples.append({"token": token, "timestamp": T0 + 500_000 * k, "scene_token": f"scene-tok-{s}",
                            "prev": tokens[k - 1] if k else "", "next": tokens[k + 1] if k + 1 < N_SAMPLES else ""})
    for instance, (s, category, first, last, at) in paths.items():
        tokens = [f"a-{instance}-{k}" for k in range(first, last + 1)]
        instances.append({"token": instance, "category_token": f"cat-{category}", "nbr_annotations": len(tokens),
                          "first_annotation_token": tokens[0], "last_annotation_token": tokens[-1]})
        for i, k in enumerate(range(first, last + 1)):
            x, y = at(k)
            dx, dy = np.subtract(at(k + 1), at(k))
            yaw = math.atan2(dy, dx) if dx or dy else PARKED_YAW
            annotations.append({"token": tokens[i], "sample_token": f"s{s}-{k}", "instance_token": instance,
                                "translation": [x, y, 0.9], "size": [1.9, 4.5, 1.6], "rotation": _quaternion(yaw),
                                "prev": tokens[i - 1] if i else "",
                                "next": tokens[i + 1] if i + 1 < len(tokens) else "",
                                "attribute_tokens": [], "visibility_token": "4", "num_lidar_pts": 50,
                                "num_radar_pts": 3})
    return {"scene": scenes, "sample": samples, "sample_annotation": annotations, "instance": instances,
            "category": categories, "log": logs}, paths


def write_tables(root, tables, version="v1.0-mini"):
    folder = root / version
    folder.mkdir(parents=True, exist_ok=True)
    for name, records in tables.items():
        (folder / f"{name}.json").write_text(json.dumps(records, indent=1))
    return root


@pytest.fixture
def nuscenes(tmp_path):
    tables, paths = nuscenes_tables()
    return write_tables(tmp_path, tables), paths


def _record(tables, name, token):
    return next(r for r in tables[name] if r["token"] == token)


def _scenes_of(scenes, paths, instance):
    """Indices of the scenes whose target is ``instance`` (its current position is the origin), and their steps."""
    s, _, first, last, at = paths[instance]
    hits = {}
    for i in range(len(scenes)):
        for k in range(first, last + 1):
            if scenes.episode[i] == s and np.abs(scenes.origin[i] - at(k)).max() < 1e-3:
                hits.setdefault(i, k)
    return list(hits), list(hits.values())


def test_nuscenes_scene_counts_match_a_hand_count(nuscenes):
    root, _ = nuscenes
    # window 4 + 1 + 12 = 17: 20 samples give 4 windows; truck-arc's 15 samples give none; walker is no target
    scenes = load_nuscenes_tables(root)
    assert len(scenes) == 4 + 4 + 4
    assert np.bincount(scenes.episode).tolist() == [4, 8]
    assert len(load_nuscenes_tables(root, stride=2)) == 2 + 2 + 2
    # window 2 + 1 + 4 = 7: 20 samples give 14, truck-arc's 15 give 9
    assert len(load_nuscenes_tables(root, n_past=2, n_future=4)) == 14 + 9 + 14 + 14
    assert scenes.dt == 0.5 and scenes.source == "nuscenes" and scenes.raster is None
    scenes.validate()


def test_nuscenes_car_driving_north_has_its_future_straight_ahead(nuscenes):
    root, paths = nuscenes
    scenes = load_nuscenes_tables(root)
    index, steps = _scenes_of(scenes, paths, "car-north")
    assert steps == [4, 5, 6, 7]
    for i in index:
        assert scenes.heading[i] == pytest.approx(np.pi / 2)
        np.testing.assert_allclose(scenes.future[i], np.stack([2.5 * np.arange(1, 13), np.zeros(12)], -1), atol=1e-6)
        np.testing.assert_allclose(scenes.past[i], np.stack([2.5 * np.arange(-4, 1), np.zeros(5)], -1), atol=1e-6)


def _round_trip(scenes, paths, instances, atol):
    """Check past and future of every scene of ``instances`` against the input in world coordinates."""
    checked = []
    for instance in instances:  # the parked car stands still, so its first step stands for all
        at = paths[instance][4]
        for i, now in zip(*_scenes_of(scenes, paths, instance)):
            world = np.array([at(k) for k in range(now - scenes.n_past, now + scenes.n_future + 1)])
            positions = np.concatenate([scenes.past[i], scenes.future[i]])
            back = to_world_frame(positions, scenes.origin[i], scenes.heading[i])
            np.testing.assert_allclose(back, world, rtol=0, atol=atol)
            checked.append(i)
    return checked


def test_nuscenes_positions_round_trip_to_world(nuscenes):
    root, paths = nuscenes
    scenes = load_nuscenes_tables(root, n_past=2, n_future=4)
    checked = _round_trip(scenes, paths, ["car-north", "car-parked", "car-west"], atol=1e-6)
    assert len(checked) == 3 * 14
    assert len(_round_trip(scenes, paths, ["truck-arc"], atol=1e-6)) == 9  # float64 frames: exact far from (0, 0)
    np.testing.assert_allclose(scenes.future_world()[_scenes_of(scenes, paths, "car-west")[0]][:, -1, 1], 62.0)


def test_nuscenes_neighbours_sit_where_they_were(nuscenes):
    root, paths = nuscenes
    scenes = load_nuscenes_tables(root)
    index, steps = _scenes_of(scenes, paths, "car-north")
    for i, now in zip(index, steps):
        walker = scenes.others[i, 0]  # nearest: 3 m left, 1 m ahead of the car at every past step
        np.testing.assert_allclose(walker, np.stack([1 + 2.5 * np.arange(-4, 1), np.full(5, 3.0)], -1), atol=1e-5)
        truck = scenes.others[i, 1]  # the truck exists from sample 3 on
        seen = np.arange(now - 4, now + 1) >= 3
        assert np.isfinite(truck[seen]).all() and np.isnan(truck[~seen]).all()
        x, y = paths["truck-arc"][4](now)
        np.testing.assert_allclose(truck[-1], [y - (1100.0 + 2.5 * now), -(x - 400.0)], atol=1e-4)
        assert np.isnan(scenes.others[i, 2:]).all()  # no third agent in scene-0001, none taken from scene-0002
    west, _ = _scenes_of(scenes, paths, "car-west")
    assert np.isfinite(scenes.others[west, 0]).all() and np.isnan(scenes.others[west, 1:]).all()


def test_nuscenes_pedestrians_are_neighbours_not_targets(nuscenes):
    root, paths = nuscenes
    assert _scenes_of(load_nuscenes_tables(root), paths, "walker")[0] == []
    both = load_nuscenes_tables(root, categories=("vehicle.", "human."))
    assert len(both) == 12 + 4 and len(_scenes_of(both, paths, "walker")[0]) == 4
    walkers = load_nuscenes_tables(root, categories="human.pedestrian")
    assert len(walkers) == 4 and walkers.others.shape == (4, 8, 5, 2)


def test_nuscenes_scenario_is_the_log_location(nuscenes):
    root, _ = nuscenes
    scenes = load_nuscenes_tables(root)
    assert scenes.scenario_names == ("boston-seaport", "singapore-onenorth")
    locations = [scenes.scenario_names[s] for s in scenes.scenario]
    assert locations == ["singapore-onenorth" if e == 0 else "boston-seaport" for e in scenes.episode]


@pytest.mark.parametrize("yaw", [0.0, 0.7, -0.7, 1.5, np.pi / 2, 2.9, -2.9, -np.pi / 2])
def test_yaw_from_quaternion_recovers_a_known_yaw(yaw):
    w, z = math.cos(yaw / 2), math.sin(yaw / 2)
    assert yaw_from_quaternion([w, 0.0, 0.0, z]) == pytest.approx(yaw, abs=1e-12)
    assert yaw_from_quaternion([-w, 0.0, 0.0, -z]) == pytest.approx(yaw, abs=1e-12)  # q and -q: the same rotation
    assert yaw_from_quaternion([3 * w, 0.0, 0.0, 3 * z]) == pytest.approx(yaw, abs=1e-12)  # scaled to unit length


def test_nuscenes_parked_target_faces_its_annotated_yaw(nuscenes):
    root, paths = nuscenes
    scenes = load_nuscenes_tables(root)
    index, _ = _scenes_of(scenes, paths, "car-parked")
    assert len(index) == 4 and index == sorted(index)
    np.testing.assert_allclose(scenes.heading[index], PARKED_YAW, rtol=0, atol=1e-9)  # stood still: the yaw
    assert np.abs(scenes.future[index]).max() == 0
    c, s = math.cos(PARKED_YAW), math.sin(PARKED_YAW)
    for i, now in zip(index, range(4, 8)):  # the origin never moves, so the present is the window's: 4, 5, 6, 7
        west = scenes.others[i, 0]  # the one neighbour, by hand: world offset rotated by -yaw
        for j, k in enumerate(range(now - 4, now + 1)):
            dx, dy = np.subtract(paths["car-west"][4](k), (50.0, 60.0))
            np.testing.assert_allclose(west[j], [c * dx + s * dy, -s * dx + c * dy], rtol=0, atol=1e-4)
        np.testing.assert_allclose(west, to_target_frame([paths["car-west"][4](k) for k in range(now - 4, now + 1)],
                                                         (50.0, 60.0), PARKED_YAW), rtol=0, atol=1e-4)


def _drop_key(t):
    del _record(t, "sample_annotation", "a-car-north-5")["translation"]


def _retime(t):
    for k in range(10, N_SAMPLES):
        _record(t, "sample", f"s1-{k}")["timestamp"] += 500_000


def _set(name, token, key, value):
    return lambda t: _record(t, name, token).__setitem__(key, value)


NUSCENES_BROKEN = {
    "missing table": (lambda t: t.pop("instance"), r"instance\.json: nuScenes table missing"),
    "record lacks a key": (_drop_key, r"sample_annotation\.json: record a-car-north-5 lacks translation"),
    "unknown sample": (_set("sample_annotation", "a-walker-3", "sample_token", "no-such-sample"),
                       r"sample_annotation\.json: annotation a-walker-3 points to unknown sample no-such-sample"),
    "unknown instance": (_set("sample_annotation", "a-walker-3", "instance_token", "ghost"),
                         r"sample_annotation\.json: annotation a-walker-3 points to unknown instance ghost"),
    "unknown category": (_set("instance", "walker", "category_token", "cat-x"),
                         r"instance\.json: instance walker points to unknown category cat-x"),
    "unknown log": (_set("scene", "scene-tok-1", "log_token", "log-x"),
                    r"scene\.json: scene scene-tok-1 points to unknown log log-x"),
    "timestamp gap": (_retime, r"sample\.json: scene scene-0002 .*samples 9 and 10 are 1\.000 s apart"),
    "broken chain": (_set("sample", "s0-7", "next", "s0-lost"), r"scene scene-0001 .*reaches unknown sample s0-lost"),
    "non-finite translation": (_set("sample_annotation", "a-car-west-2", "translation", [float("nan"), 1, 0]),
                               r"annotation a-car-west-2: translation must be \[x, y, z\] finite metres, got \[NaN"),
    "bad rotation": (_set("sample_annotation", "a-car-west-2", "rotation", [1.0, 0.0, 0.0]),
                     r"annotation a-car-west-2: rotation must be a quaternion \[w, x, y, z\] .*got \[1\.0, 0\.0, 0\.0"),
    "zero rotation": (_set("sample_annotation", "a-car-parked-4", "rotation", [0, 0, 0, 0]),
                      r"annotation a-car-parked-4: rotation must be a quaternion .*not all zero, got \[0, 0, 0, 0\]"),
}


@pytest.mark.parametrize("case", list(NUSCENES_BROKEN))
def test_nuscenes_broken_tables_name_the_problem_in_one_line(tmp_path, case):
    tables, _ = nuscenes_tables()
    breaks, message = NUSCENES_BROKEN[case]
    breaks(tables)
    with pytest.raises(UserError, match=message) as err:
        load_nuscenes_tables(write_tables(tmp_path, tables))
    assert "\n" not in str(err.value)


def test_nuscenes_bad_json_wrong_folder_and_no_scene(nuscenes):
    root, _ = nuscenes
    cases = [(lambda: load_nuscenes_tables(root, version="v1.0-trainval"), r"v1\.0-trainval does not exist"),
             (lambda: load_nuscenes_tables(root, categories=("animal",)), r"no annotated instance's category starts"),
             (lambda: load_nuscenes_tables(root, n_past=10, n_future=12),
              r"needs a target at 23 consecutive samples .*longest target track was 20 samples")]
    for load, message in cases:
        with pytest.raises(UserError, match=message) as err:
            load()
        assert "\n" not in str(err.value)
    (root / "v1.0-mini" / "sample.json").write_text('[{"token": "s0-0",')
    with pytest.raises(UserError, match=r"sample\.json: not valid JSON \(line 1") as err:
        load_nuscenes_tables(root)
    assert "\n" not in str(err.value)


def _text_file(path):
    """ETH/UCY-style file, frames every 10, 0.4 s a step: agent 1 walks +x at 1 m/s for steps 0..19, agent 2 stands
    2 m to its left in steps 5..15, agent 3 walks +y in steps 0..5 and 8..19 (a gap at 6, 7)."""
    lines = ["# frame\tagent\tx\ty", ""]
    for step in range(20):
        frame = 10 * step
        lines.append(f"{frame:.1f}\t1.0\t{0.4 * step:.2f}\t0.00")
        if 5 <= step <= 15:
            lines.append(f"{frame}  2  {0.4 * 10:.2f}  2.0")
        if step not in (6, 7):
            lines.append(f"{frame} 3 -30.0 {0.8 * step:.2f}")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_text_tracks_scene_counts_frames_and_neighbours(tmp_path):
    scenes = load_text_tracks(_text_file(tmp_path / "zara01.txt"), frame_step=10, dt=0.4, n_past=3, n_future=4)
    # window 8: agent 1 (20 steps) 13, agent 2 (11 steps) 4, agent 3 (runs of 6 and 12) 5
    assert len(scenes) == 13 + 4 + 5
    assert scenes.scenario_names == ("zara01",) and scenes.source == "text" and scenes.raster is None
    assert scenes.dt == 0.4 and (scenes.episode == 0).all() and (scenes.scenario == 0).all()
    scenes.validate()
    stride2 = load_text_tracks(tmp_path / "zara01.txt", 10, 0.4, 3, 4, stride=2, scenario_name="zara", episode=3)
    assert len(stride2) == 7 + 2 + 3 and stride2.scenario_names == ("zara",) and (stride2.episode == 3).all()

    first = [i for i in range(len(scenes)) if np.allclose(scenes.origin[i], [0.4 * 3, 0.0])]
    assert len(first) == 1
    i = first[0]  # agent 1 at step 3: heading +x, 0.4 m a step
    assert scenes.heading[i] == pytest.approx(0.0)
    np.testing.assert_allclose(scenes.future[i], np.stack([0.4 * np.arange(1, 5), np.zeros(4)], -1), atol=1e-6)
    np.testing.assert_allclose(to_world_frame(scenes.future[i], scenes.origin[i], scenes.heading[i]),
                               [[0.4 * k, 0.0] for k in range(4, 8)], atol=1e-6)
    np.testing.assert_allclose(scenes.others[i, 0, -1], [-31.2, 2.4], atol=1e-5)  # agent 3: behind, to the left
    assert np.isnan(scenes.others[i, 1:]).all()  # agent 2 appears at step 5, after this scene's present
    at10 = [i for i in range(len(scenes)) if np.allclose(scenes.origin[i], [4.0, 0.0])][0]  # agent 1, step 10
    np.testing.assert_allclose(scenes.others[at10, 0], [[0.0, 2.0]] * 4, atol=1e-6)  # agent 2, 2 m to its left
    walker = [i for i in range(len(scenes)) if np.allclose(scenes.origin[i], [-30.0, 0.8 * 11])][0]
    assert scenes.heading[walker] == pytest.approx(np.pi / 2)
    np.testing.assert_allclose(scenes.future[walker][:, 0], 0.8 * np.arange(1, 5), atol=1e-5)


def test_text_tracks_count_steps_from_the_first_frame(tmp_path):
    path = tmp_path / "eth.txt"
    path.write_text("".join(f"{780 + 6 * k} 7 {k * 0.5} 1.0\n" for k in range(10)))
    scenes = load_text_tracks(path, frame_step=6, dt=0.4, n_past=2, n_future=3)
    assert len(scenes) == 10 - 6 + 1
    np.testing.assert_allclose(scenes.future[0], [[0.5, 0], [1.0, 0], [1.5, 0]], atol=1e-6)


def test_text_track_files_are_one_episode_each(tmp_path):
    for name in ("a", "b"):
        _text_file(tmp_path / f"{name}.txt")
    (tmp_path / "notes.md").write_text("not a track file")
    scenes = load_text_track_files(tmp_path, 10, 0.4, 3, 4)
    assert scenes.scenario_names == ("a", "b") and np.bincount(scenes.episode).tolist() == [22, 22]
    assert (scenes.scenario == scenes.episode).all()
    other = tmp_path / "val"
    other.mkdir()
    _text_file(other / "a.txt")
    again = load_text_track_files([tmp_path / "b.txt", tmp_path / "a.txt", other], 10, 0.4, 3, 4)
    assert again.scenario_names == ("b", "a") and again.scenario[again.episode == 2].tolist() == [1] * 22


TEXT_BROKEN = {
    "columns": ("0 1 0.0 0.0\n10 1 0.4\n", r"bad\.txt, line 2: expected 4 columns \(frame agent_id x y\), got 3"),
    "non-numeric": ("0 1 0.0 0.0\n\n10 1 east 0.0\n", r"bad\.txt, line 3: x 'east' is not a number"),
    "nan": ("0 1 nan 0.0\n", r"bad\.txt, line 1: x is 'nan', not a finite number"),
    "inf": ("# header\n0 1 0.0 -inf\n", r"bad\.txt, line 2: y is '-inf', not a finite number"),
    "duplicate": ("0 1 0.0 0.0\n0 2 1.0 0.0\n0.0 1.0 0.5 0.0\n",
                  r"bad\.txt, line 3: agent 1 at frame 0\.0 already appeared on line 1"),
    "empty": ("", r"bad\.txt: no observations"),
    "only comments": ("# frame agent x y\n\n   \n", r"bad\.txt: no observations"),
    "non-integral frame": ("0 1 0.0 0.0\n10 1 0.4 0.0\n15 1 0.6 0.0\n",
                           r"bad\.txt, line 3: frame 15 is 15 frames after the first frame 0, not a whole number"),
    "too short": ("".join(f"{10 * k} 4 {k} 0\n" for k in range(5)) + "0 5 0 1\n",
                  r"bad\.txt: no scene long enough: .*8 consecutive steps .*longest track was 5 steps \(agent 4"),
}


@pytest.mark.parametrize("case", list(TEXT_BROKEN))
def test_text_tracks_malformed_input_names_file_and_line(tmp_path, case):
    text, message = TEXT_BROKEN[case]
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(UserError, match=message) as err:
        load_text_tracks(path, frame_step=10, dt=0.4, n_past=3, n_future=4)
    assert "\n" not in str(err.value)


def test_text_tracks_bad_paths_and_arguments(tmp_path):
    good = _text_file(tmp_path / "good.txt")
    (tmp_path / "empty").mkdir()
    cases = [(lambda: load_text_tracks(tmp_path / "nope.txt", 10, 0.4, 3, 4), r"nope\.txt does not exist"),
             (lambda: load_text_track_files(tmp_path / "empty", 10, 0.4, 3, 4), r"empty holds no \.txt files"),
             (lambda: load_text_track_files([good, tmp_path / "gone.txt"], 10, 0.4, 3, 4), r"gone\.txt does not"),
             (lambda: load_text_tracks(good, 0, 0.4, 3, 4), r"frame_step must be a positive number"),
             (lambda: load_text_tracks(good, 10, -0.4, 3, 4), r"dt must be a positive number"),
             (lambda: load_text_tracks(good, 10, 0.4, 0, 4), r"n_past must be an integer >= 1"),
             (lambda: load_text_track_files([good], 10, 0.4, 15, 8),
              r"1 trajectory files: no scene long enough: .*24 consecutive steps .*longest track was 20 steps")]
    for load, message in cases:
        with pytest.raises(UserError, match=message) as err:
            load()
        assert "\n" not in str(err.value)

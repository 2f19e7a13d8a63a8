"""The text source's standard protocol, its split folders, the scene cache, best-of-K metrics and manoeuvre names."""

from types import SimpleNamespace

import numpy as np
import pytest
import tyro

from acganirl.errors import UserError
from acganirl.forecast import text_tracks
from acganirl.forecast.evaluate import check_ks
from acganirl.forecast.experiment import DataConfig, ForecastConfig, load_splits, text_window
from acganirl.forecast.metrics import (MANOEUVRES, WALKING_MANOEUVRES, forecast_metrics, label_manoeuvres,
                                       subset_name, walking_manoeuvres)
from acganirl.forecast.scene_cache import cut_key, default_cache_dir
from acganirl.forecast.text_tracks import load_text_track_files

STEPS = {  # agent -> the steps (frame / 10) it is seen at
    1: list(range(25)),  # 25 consecutive steps: windows of 20 start at steps 0..5, so 6
    2: list(range(25)),  # the same frames as agent 1, 3 m beside it: its own 6
    3: list(range(20)),  # exactly 20 steps: 1
    4: list(range(19)),  # 19 steps, shorter than a window: 0
    5: [s for s in range(45) if s != 22],  # a gap at 22: runs 0..21 and 23..44 of 22 steps each, 3 + 3
    6: [s for s in range(5, 30) if s != 15],  # 24 steps, but runs of 10 and 14: 0
}
PRESENT = {  # agent -> the current steps of its windows (start + 7), counted by hand from STEPS
    1: [7, 8, 9, 10, 11, 12], 2: [7, 8, 9, 10, 11, 12], 3: [7], 4: [], 5: [7, 8, 9, 30, 31, 32], 6: []}
HAND_COUNT = 6 + 6 + 1 + 0 + 6 + 0
HAND_COUNT_9_OBSERVED = 5 + 5 + 0 + 0 + (2 + 2) + 0  # n_past 8: windows of 21 steps


def hand_file(path):
    """The walkers of :data:`STEPS` in ETH/UCY format: frames every 10, agent a at x = 0.5 step, y = 3 a."""
    rows = sorted((10 * step, agent) for agent, steps in STEPS.items() for step in steps)
    lines = ["# frame agent x y"] + [f"{frame:.1f}\t{agent:.1f}\t{0.05 * frame:.2f}\t{3.0 * agent:.2f}"
                                     for frame, agent in rows]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def _agent_and_step(scenes):
    return sorted((round(y / 3.0), round(x / 0.5)) for x, y in scenes.origin)


def test_pedestrian_protocol_windows_match_a_hand_count(tmp_path):
    path = hand_file(tmp_path / "hand.txt")
    window = text_window(DataConfig(text=str(path), protocol="pedestrian", frame_step=10))
    assert window == {"dt": 0.4, "n_past": 7, "n_future": 12, "stride": 1}
    scenes = load_text_track_files(path, frame_step=10, **window)
    assert len(scenes) == HAND_COUNT == 19
    assert scenes.past.shape[1:] == (8, 2) and scenes.future.shape[1:] == (12, 2) and scenes.dt == 0.4
    assert _agent_and_step(scenes) == sorted((a, s) for a, steps in PRESENT.items() for s in steps)
    custom = text_window(DataConfig(text=str(path), frame_step=10))  # the default n_past 8 observes 9
    assert custom == {"dt": 0.4, "n_past": 8, "n_future": 12, "stride": 1}
    nine = load_text_track_files(path, frame_step=10, **custom)
    assert len(nine) == HAND_COUNT_9_OBSERVED and nine.past.shape[1] == 9


def test_protocol_refuses_counts_it_would_override():
    for given, message in [({"n_past": 5}, r"sets --data\.n-past 7: drop --data\.n-past 5"),
                           ({"dt": 0.5}, r"sets --data\.dt 0\.4: drop --data\.dt 0\.5"),
                           ({"n_future": 8}, r"sets --data\.n-future 12: drop --data\.n-future 8")]:
        with pytest.raises(UserError, match=message):
            text_window(DataConfig(text="x", protocol="pedestrian", **given))
    assert text_window(DataConfig(protocol="pedestrian", n_past=7))["n_past"] == 7
    with pytest.raises(UserError, match="unknown protocol 'cyclist'"):
        text_window(DataConfig(protocol="cyclist"))


def _split_root(root):
    for split, name in (("train", "zara01"), ("val", "zara02"), ("test", "eth")):
        hand_file(root / split / f"{name}.txt")
    return root


def test_split_folders_as_one_root_or_three_flags(tmp_path):
    root = _split_root(tmp_path / "eth")
    cache = str(tmp_path / "cache")
    splits = load_splits(DataConfig(text=str(root), protocol="pedestrian", frame_step=10, cache_dir=cache), seed=0)
    assert {s: len(v) for s, v in splits.items()} == {"train": 19, "val": 19, "test": 19}
    assert splits["test"].scenario_names == ("eth",) and splits["train"].scenario_names == ("zara01",)
    args = ["--data.train", str(root / "train"), "--data.val", str(root / "val" / "zara02.txt"),
            "--data.test", str(root / "test"), "--data.protocol", "pedestrian", "--data.frame-step", "10",
            "--data.cache-dir", cache]
    config = tyro.cli(ForecastConfig, args=args)
    assert config.data.train == str(root / "train") and config.data.protocol == "pedestrian"
    flagged = load_splits(config.data, seed=3)
    for split in ("train", "val", "test"):
        np.testing.assert_array_equal(flagged[split].future, splits[split].future)


def _broken_layouts(tmp_path):
    root = _split_root(tmp_path / "eth")
    (tmp_path / "empty").mkdir()
    bad = tmp_path / "bad" / "bad.txt"
    bad.parent.mkdir()
    bad.write_text("0 1 0.0 0.0\n10 1 east 0.0\n")
    partial = tmp_path / "partial"
    hand_file(partial / "train" / "a.txt")
    hand_file(partial / "test" / "a.txt")
    nested = tmp_path / "nested"
    hand_file(nested / "eth" / "a.txt")
    mixed = _split_root(tmp_path / "mixed")
    hand_file(mixed / "loose.txt")
    splits = {"train": str(root / "train"), "val": str(root / "val"), "test": str(root / "test")}
    return [
        ({**splits, "val": str(tmp_path / "nope")}, r"val split: trajectory file or folder .*nope does not exist"),
        ({**splits, "val": str(tmp_path / "empty")}, r"val split: trajectory directory .*empty holds no \.txt files"),
        ({**splits, "test": str(bad)}, r"test split: .*bad\.txt, line 2: x 'east' is not a number"),
        ({"train": splits["train"]}, r"--data\.train needs --data\.val and --data\.test too"),
        ({**splits, "text": str(root)}, r"give one data source, not --data\.text and --data\.train/val/test"),
        ({"text": str(partial)}, r"partial has train/, test/ but no val/"),
        ({"text": str(nested)}, r"nested holds no \.txt files \(nor train/, val/ and test/ folders\)"),
        ({"text": str(mixed)}, r"mixed holds both \.txt files and train/ val/ test/ folders"),
    ]


def test_split_errors_are_one_line_and_name_the_problem(tmp_path):
    for fields, message in _broken_layouts(tmp_path):
        with pytest.raises(UserError, match=message) as err:
            load_splits(DataConfig(protocol="pedestrian", frame_step=10, cache=False, **fields), seed=0)
        assert "\n" not in str(err.value)


def test_text_scenes_are_cut_once_then_read_from_the_cache(tmp_path, monkeypatch):
    path = hand_file(tmp_path / "hand.txt")
    other = hand_file(tmp_path / "other.txt")
    cuts = []
    real = text_tracks.scenes_from_tracks
    monkeypatch.setattr(text_tracks, "scenes_from_tracks", lambda *a, **k: cuts.append(1) or real(*a, **k))
    cache = tmp_path / "cache"
    load = lambda paths, n_past=7: load_text_track_files(paths, 10, 0.4, n_past, 12, cache_dir=cache)  # noqa: E731
    fresh = load([path, other])
    assert len(cuts) == 1 and len(list(cache.glob("*.npz"))) == 1  # two files of one content: one cut
    cached = load([path, other])
    assert len(cuts) == 1  # nothing cut again
    for name in ("past", "future", "others", "origin", "heading", "scenario", "episode"):
        np.testing.assert_array_equal(getattr(cached, name), getattr(fresh, name))
    assert cached.scenario_names == ("hand", "other") and np.bincount(cached.episode).tolist() == [19, 19]
    assert (cached.dt, cached.source) == (0.4, "text")
    load(path, n_past=8)  # another setting: another key
    assert len(cuts) == 2 and len(list(cache.glob("*.npz"))) == 2
    assert sorted(f.name for f in cache.iterdir()) == sorted(f.name for f in cache.glob("*.npz"))  # no temporaries

    settings = {"frame_step": 10.0, "dt": 0.4, "n_past": 7, "n_future": 12, "stride": 1, "max_others": 8}
    before = cut_key(path.read_bytes(), settings)
    assert (cache / f"{before}.npz").is_file()
    path.write_text(path.read_text().replace("\t1.50\t", "\t1.55\t", 1))
    after = cut_key(path.read_bytes(), settings)
    assert after != before and cut_key(path.read_bytes(), {**settings, "max_others": 4}) != after
    edited = load(path)
    assert len(cuts) == 3 and (cache / f"{after}.npz").is_file() and len(edited) == HAND_COUNT
    (cache / f"{after}.npz").write_bytes(b"truncated")  # an unreadable entry is cut again and replaced
    assert len(load(path)) == HAND_COUNT and len(cuts) == 4
    assert len(load(path)) == HAND_COUNT and len(cuts) == 4


def test_load_splits_caches_in_the_user_cache_dir_unless_told_not_to(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "acganirl" / "forecast"
    root = _split_root(tmp_path / "eth")
    load_splits(DataConfig(text=str(root), protocol="pedestrian", frame_step=10, cache=False), seed=0)
    assert not (tmp_path / "xdg").exists()
    load_splits(DataConfig(text=str(root), protocol="pedestrian", frame_step=10), seed=0)
    assert len(list(default_cache_dir().glob("*.npz"))) == 1  # the three splits' files have one content


def test_best_of_k_errors_by_hand():
    """Scene 0: trajectory j is the truth shifted 20 - j metres sideways (j = 0..19). Scene 1: trajectory j is
    exact at step 1 and 2 (j + 1) metres off at step 2 (ADE j + 1, FDE 2 (j + 1))."""
    future = np.array([[[1.0, 0.0], [2.0, 0.0]], [[0.0, 1.0], [0.0, 2.0]]])
    predictions = np.zeros((2, 20, 2, 2))
    for j in range(20):
        predictions[0, j] = future[0] + [0.0, 20.0 - j]
        predictions[1, j] = future[1] + [[0.0, 0.0], [2.0 * (j + 1), 0.0]]
    expect = {  # scene 0's best is the K-th trajectory (20 - K + 1 metres off); scene 1's is the first
        1: {"minADE_1": (20 + 1) / 2, "minFDE_1": (20 + 2) / 2, "miss_rate_1": 0.5},
        5: {"minADE_5": (16 + 1) / 2, "minFDE_5": (16 + 2) / 2, "miss_rate_5": 0.5},
        20: {"minADE_20": (1 + 1) / 2, "minFDE_20": (1 + 2) / 2, "miss_rate_20": 0.0},
    }
    for k, metrics in expect.items():
        assert forecast_metrics(predictions, future, k) == pytest.approx(metrics, abs=1e-12)


def test_ks_are_checked():
    assert check_ks((20, 1, 5, 5), n_samples=200) == (1, 5, 20)
    for ks, message in [((1, 5, 300), r"from 1 to the 200 sampled plans, got 300"), ((0, 5), r"got 0"),
                        ((1, 20), r"must include 5"), ((), r"must include 5 .*got none")]:
        with pytest.raises(UserError, match=message):
            check_ks(ks, n_samples=200)


def test_pedestrian_manoeuvres_by_speed_and_heading():
    dt = 0.4
    walk = np.array([[-1.0, 0.0], [-0.5, 0.0], [0.0, 0.0]])  # 0.5 m a step: 1.25 m/s along +x
    ahead = np.stack([0.5 * np.arange(1, 6), np.zeros(5)], -1)
    turn = np.array([[0.5, 0.0], [0.9, 0.2], [1.1, 0.6], [1.1, 1.1], [1.1, 1.6]])  # ends walking along +y
    stop = np.array([[0.5, 0.0], [0.9, 0.0], [1.2, 0.0], [1.35, 0.0], [1.4, 0.0]])  # last step 0.125 m/s
    slow_turn = np.array([[0.5, 0.0], [0.9, 0.2], [1.1, 0.6], [1.1, 0.8], [1.1, 0.85]])  # turns, then stops
    still = np.zeros((3, 2))
    jitter = np.array([[0.0, 0.05], [0.05, 0.05], [0.05, 0.1], [0.05, 0.1], [0.0, 0.12]])  # 0.05 m/step: standing
    pasts = np.stack([walk, walk, walk, walk, still, still])
    futures = np.stack([ahead, turn, stop, slow_turn, np.zeros((5, 2)), jitter])
    assert walking_manoeuvres(futures, pasts, dt).tolist() == [0, 1, 2, 2, 0, 0]
    assert WALKING_MANOEUVRES == ("straight", "turning", "stopping")


def test_manoeuvre_names_fit_the_source():
    past = np.array([[[-2.0, 0.0], [-1.0, 0.0], [0.0, 0.0]]])
    future = np.array([[[1.0, 0.0], [1.0, 1.0], [1.0, 2.0]]])  # a left turn
    pedestrians = SimpleNamespace(source="text", past=past, future=future, dt=0.4)
    names, kinds = label_manoeuvres(pedestrians)
    assert names == WALKING_MANOEUVRES and names[kinds[0]] == "turning"
    assert subset_name(names) == "turning / stopping"
    names, kinds = label_manoeuvres(SimpleNamespace(source="highway-env", past=past, future=future, dt=0.5))
    assert names == MANOEUVRES and names[kinds[0]] == "turn"
    assert subset_name(names) == "lane change / turn"


def test_pedestrian_grid_is_13_cells_of_one_metre_unless_told(tmp_path):
    from acganirl.forecast.experiment import grid_for

    scenes = load_text_track_files(hand_file(tmp_path / "hand.txt"), frame_step=10, dt=0.4, n_past=7, n_future=12)
    grid = grid_for(ForecastConfig(), scenes)
    assert (grid.size, grid.cell_size, grid.extent) == (13, (1.0, 1.0), (-4.0, 9.0, -6.5, 6.5))
    assert grid_for(ForecastConfig(grid_size=26), scenes).cell_size == (0.5, 0.5)


def test_synthetic_crowds_are_seeded_readable_and_multimodal(tmp_path):
    from acganirl.forecast.crowd import CrowdConfig, simulate_crowd, write_crowd

    config = CrowdConfig("plaza", duration_s=90.0, arrivals_per_s=0.2)
    rows = simulate_crowd(config, 3)
    assert rows == simulate_crowd(config, 3) and rows != simulate_crowd(config, 4)
    path = write_crowd(tmp_path / "plaza.txt", rows)
    scenes = load_text_track_files(path, frame_step=10, **text_window(DataConfig(text=str(path), protocol="pedestrian",
                                                                                  frame_step=10)))
    kinds = np.bincount(walking_manoeuvres(scenes.future, scenes.past, scenes.dt), minlength=3)
    assert (kinds > 0).all(), kinds  # walkers go straight, turn and stop
    speed = np.linalg.norm(np.diff(scenes.future, axis=1), axis=-1) / scenes.dt
    assert 1.0 < np.median(speed) < 1.6  # walking pace
    lateral = scenes.future[:, -1, 1]  # target frame: y to the left
    assert (lateral > 2.0).sum() > 5 and (lateral < -2.0).sum() > 5  # turns both ways
    with pytest.raises(UserError, match="unknown crowd layout 'mall'"):
        simulate_crowd(CrowdConfig("mall"), 0)


def test_dropped_input_groups_are_zero_and_the_rest_unchanged(tmp_path):
    from acganirl.forecast.experiment import grid_for
    from acganirl.forecast.features import channel_names, scene_inputs

    scenes = load_text_track_files(hand_file(tmp_path / "hand.txt"), frame_step=10, dt=0.4, n_past=7, n_future=12)
    grid = grid_for(ForecastConfig(), scenes)
    full = scene_inputs(scenes, grid)
    dropped = scene_inputs(scenes, grid, ("neighbours", "history"))
    names = channel_names(scenes)
    gone = [names.index(c) for c in ("others_now", "others_past", "target_past")]
    assert all(full[..., i].any() for i in gone)  # the hand file's walkers have neighbours and a past
    assert not dropped[..., gone].any()
    kept = [i for i in range(len(names)) if i not in gone]
    np.testing.assert_array_equal(dropped[..., kept], full[..., kept])
    with pytest.raises(UserError, match="unknown input group"):
        scene_inputs(scenes, grid, ("map",))
    from acganirl.forecast.experiment import train_run
    with pytest.raises(UserError, match="unknown input group"):
        config = ForecastConfig(data=DataConfig(text=str(tmp_path / "hand.txt")), drop_inputs=("map",))
        train_run(config, tmp_path / "run")
    assert not (tmp_path / "run").exists()  # refused before anything is written

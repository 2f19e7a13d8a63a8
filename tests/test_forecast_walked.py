"""The walked map (forecast/walked.py): causal, in the target's frame, cached with the cut."""

import numpy as np
from test_forecast_protocol import hand_file

from acganirl.forecast.features import channel_names, scene_inputs
from acganirl.forecast.text_tracks import load_text_track_files
from acganirl.forecast.walked import WALKED_CELLS, WALKED_EXTENT, walked_rasters, _cell_centres

CENTRES = _cell_centres(WALKED_EXTENT, WALKED_CELLS)  # [R, R, 2] target-frame cell centres
REACH = 0.5 * np.sqrt(2) + 1e-9  # a centre and a point in one 0.5 m world cell are at most this far apart


def _near(raster, point, radius):
    """Cells of ``raster`` whose centre is within ``radius`` of the target-frame ``point``."""
    return raster[np.linalg.norm(CENTRES - np.asarray(point), axis=-1) <= radius]


def test_the_map_marks_where_agents_were_before_the_current_step_and_nothing_else():
    tracks = {"a": (np.arange(3), np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])),
              "b": (np.array([5]), np.array([[6.0, 3.0]]))}
    # scene 0: step 3, target frame at (0, 0) facing +x; scene 1: step 6, at (2, 0) facing +y (left of x)
    out = walked_rasters(tracks, [3, 6], np.array([[0.0, 0.0], [2.0, 0.0]]), np.array([0.0, np.pi / 2]))
    assert out.shape == (2, 1, WALKED_CELLS, WALKED_CELLS) and out.dtype == np.uint8
    before, later = out[0, 0], out[1, 0]
    for x in (0.0, 1.0, 2.0):
        assert _near(before, (x, 0.0), REACH).any()  # a's steps 0-2 are before step 3
    assert not _near(before, (6.0, 3.0), 1.5).any()  # b is seen at step 5: after scene 0's current step
    marked = CENTRES[before.astype(bool)]  # every marked cell is next to a point seen before
    seen = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    assert np.linalg.norm(marked[:, None] - seen[None], axis=-1).min(1).max() <= REACH
    # in scene 1's frame (origin (2, 0), x axis along world +y) world (6, 3) is at (3, -4) and world (0, 0) at (0, 2)
    assert _near(later, (3.0, -4.0), REACH).any() and _near(later, (0.0, 2.0), REACH).any()
    assert not _near(later, (0.0, -2.0), 1.0).any()  # world (4, 0): nobody walked there


def test_text_scenes_get_the_walked_layer_through_the_cache(tmp_path):
    path = hand_file(tmp_path / "hand.txt")
    load = lambda walked: load_text_track_files(path, 10, 0.4, 7, 12, cache_dir=tmp_path / "cache",  # noqa: E731
                                                walked=walked)
    plain, fresh = load(False), load(True)
    cached = load(True)
    assert plain.raster is None and len(list((tmp_path / "cache").glob("*.npz"))) == 2  # its own key
    assert fresh.raster_channels == cached.raster_channels == ("walked",)
    assert cached.raster_extent == fresh.raster_extent == WALKED_EXTENT
    np.testing.assert_array_equal(cached.raster, fresh.raster)
    np.testing.assert_array_equal(fresh.past, plain.past)  # the scenes themselves do not change
    assert fresh.raster.any()  # the hand file's walkers pass each other's cells
    from acganirl.forecast.experiment import ForecastConfig, grid_for
    grid = grid_for(ForecastConfig(), fresh)
    inputs = scene_inputs(fresh, grid)
    assert channel_names(fresh)[0] == "walked" and inputs.shape[-1] == scene_inputs(plain, grid).shape[-1] + 1
    assert inputs[..., 0].any() and not scene_inputs(fresh, grid, ("raster",))[..., 0].any()


def test_figure_scenes_are_the_middle_of_each_scenario_then_turns_spread_over_the_split():
    from types import SimpleNamespace

    from acganirl.forecast.evaluate import figure_scenes
    future = np.zeros((12, 12, 2))
    future[:, -1, 0] = [5, 5, 5, 1, 5, 5, 5, 5, 1, 5, 5, 5]  # scenes 3 and 8 move less than 3 m
    test = SimpleNamespace(future=future, scenario=np.repeat([0, 1], 6), scenario_names=("a", "b"), source="text")
    kinds = np.array([0, 1, 1, 1, 0, 1, 0, 0, 0, 0, 0, 1])  # turning: 1, 2, 3, 5 in "a"; 11 in "b"
    # "a": turning and moving 1, 2, 5 -> the middle, 2; "b": only 11 turns and moves -> 11; then 1, 3, 5 spread
    assert figure_scenes(test, kinds, n=4) == [2, 11, 1, 5]
    assert figure_scenes(test, np.zeros(12, int), n=4) == [2, 9]  # no turns: the middle movers (b: 6, 7, 9, 10, 11)


def test_text_runs_use_the_walked_map_unless_recorded_before_it_existed():
    import json
    from pathlib import Path

    from acganirl.forecast.experiment import DataConfig, forecast_config_from_dict
    assert DataConfig().walked
    committed = Path(__file__).parents[1] / "benchmarks/results/forecast/crowd-grid-13-1m/config.json"
    raw = json.loads(committed.read_text())
    assert "walked" not in raw["data"] and not forecast_config_from_dict(raw).data.walked
    assert forecast_config_from_dict({**raw, "data": {**raw["data"], "walked": True}}).data.walked

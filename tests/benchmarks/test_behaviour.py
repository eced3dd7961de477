"""benchmarks.analysis.behaviour: progress, completion, parking, cross-track error and nDTW on hand-made paths."""

import math

import numpy as np
import pandas as pd
import pytest

from benchmarks.analysis import behaviour
from benchmarks.analysis.behaviour import (
    cross_track_m,
    distance_to_polyline_m,
    dtw_m,
    ndtw,
    normalised_score,
    parked,
    unwrapped_arc_m,
)
from benchmarks.analysis.metrics import hausdorff_m
from benchmarks.analysis.tables import behaviour_table, with_behaviour
from benchmarks.experiment.store import Layout

ROAD = "voila/Road-01-v0"
HALL = "voila/Hallway-v0"


def _line(x0, x1, n, y=0.0):
    """n points float [n, 2] from (x0, y) to (x1, y)."""
    return np.column_stack([np.linspace(x0, x1, n), np.full(n, y)])


# -- cross-track error -------------------------------------------------------------------------------
def test_cross_track_of_a_parallel_path_is_its_offset():
    expert = np.array([[0.0, 0.0], [2.0, 0.0]])
    assert cross_track_m(_line(0.0, 2.0, 3, y=1.0), expert) == pytest.approx(1.0)


def test_cross_track_measures_to_segments_and_their_ends_by_hand():
    expert = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])  # an L: east, then north
    points = np.array([[1.0, -2.0],   # below the first leg: 2 m
                       [3.0, 1.0],    # right of the second leg: 1 m
                       [-3.0, 4.0],   # beyond the start: 5 m to (0, 0) (3-4-5)
                       [2.0, 2.0]])   # on the end: 0 m
    assert distance_to_polyline_m(points, expert) == pytest.approx([2.0, 1.0, 5.0, 0.0])
    assert cross_track_m(points, expert) == pytest.approx(2.0)


def test_cross_track_against_a_one_point_expert_is_the_distance_to_it():
    assert cross_track_m(np.array([[3.0, 4.0], [0.0, 1.0]]), np.array([[0.0, 0.0]])) == pytest.approx(3.0)


# -- DTW and nDTW ------------------------------------------------------------------------------------
def _dtw_by_definition(q, r):
    """The textbook O(T M) table, one cell at a time."""
    table = np.full((len(q) + 1, len(r) + 1), np.inf)
    table[0, 0] = 0.0
    for i in range(1, len(q) + 1):
        for j in range(1, len(r) + 1):
            table[i, j] = np.linalg.norm(q[i - 1] - r[j - 1]) + min(table[i - 1, j - 1], table[i - 1, j],
                                                                     table[i, j - 1])
    return table[-1, -1]


def test_ndtw_of_the_expert_path_itself_is_one():
    expert = _line(0.0, 10.0, 11)
    assert dtw_m(expert, expert) == 0.0 and ndtw(expert, expert, 3.5) == 1.0


def test_ndtw_of_a_path_one_threshold_to_the_side_is_exp_minus_one():
    # every point aligns with its neighbour 1 m away: DTW = 3 x 1 m, |R| = 3, d_th = 1 m
    expert, path = _line(0.0, 2.0, 3), _line(0.0, 2.0, 3, y=1.0)
    assert dtw_m(path, expert) == pytest.approx(3.0)
    assert ndtw(path, expert, 1.0) == pytest.approx(math.exp(-1.0))
    assert ndtw(path, expert, 2.0) == pytest.approx(math.exp(-0.5))  # a wider threshold forgives more


def test_dtw_charges_a_path_that_stays_at_the_start_for_the_route_it_did_not_drive():
    # parked at the start: the expert's points 0, 1, 2 m along must all match it, 0 + 1 + 2 = 3 m
    expert, parked_path = _line(0.0, 2.0, 3), np.zeros((3, 2))
    assert dtw_m(parked_path, expert) == pytest.approx(3.0)
    # driving the route backwards costs more than standing still: order matters (its Hausdorff is 0)
    assert dtw_m(expert[::-1], expert) == pytest.approx(4.0)
    assert hausdorff_m(expert[::-1], expert) == 0.0


def test_dtw_matches_the_definition_on_random_paths():
    rng = np.random.default_rng(3)
    for _ in range(15):
        q, r = rng.normal(size=(rng.integers(1, 9), 2)), rng.normal(size=(rng.integers(1, 9), 2))
        assert dtw_m(q, r) == pytest.approx(_dtw_by_definition(q, r), abs=1e-9)


# -- parked ------------------------------------------------------------------------------------------
def _drive_then_creep(creep_m_per_step, steps=200, drive_steps=150):
    """float [steps + 1, 2]: 1 m per step for drive_steps steps, then ``creep_m_per_step`` per step."""
    step = np.where(np.arange(steps) < drive_steps, 1.0, creep_m_per_step)
    return np.column_stack([np.concatenate([[0.0], np.cumsum(step)]), np.zeros(steps + 1)])


def test_a_policy_that_stops_before_the_time_limit_is_parked():
    assert parked(_drive_then_creep(0.0), length_steps=200, time_limit_steps=200)
    assert parked(_drive_then_creep(0.01), length_steps=200, time_limit_steps=200)  # 0.3 m in 30 steps


def test_a_policy_still_moving_at_the_limit_or_ended_early_is_not_parked():
    assert not parked(_drive_then_creep(0.02), length_steps=200, time_limit_steps=200)  # 0.6 m in 30 steps
    # motionless at its end, but the episode ended before the time limit (a crash stops the robot)
    assert not parked(_drive_then_creep(0.0, steps=120, drive_steps=80), length_steps=120, time_limit_steps=200)
    # moved until 29 steps before the end: the last 30 steps hold one metre of driving
    assert not parked(_drive_then_creep(0.0, drive_steps=171), length_steps=200, time_limit_steps=200)


# -- progress and completion -------------------------------------------------------------------------
def test_progress_and_completion_on_a_road_track_by_hand():
    from envs.road import tracks

    spec = tracks.make_track(1)
    route = behaviour.world_route(ROAD)
    assert route.length_m == pytest.approx(spec.route_end_x_m - spec.start_x_m)
    lane_y = spec.ego_lane_y_m
    halfway = _line(spec.start_x_m, spec.start_x_m + 40.0, 41, y=lane_y + 0.7)  # off centre: same progress
    assert behaviour.progress_m(halfway, route) == pytest.approx(40.0)
    assert not behaviour.completed(behaviour.progress_m(halfway, route), route)
    whole = _line(spec.start_x_m - 0.5, spec.route_end_x_m + 0.3, 120, y=lane_y)
    assert behaviour.progress_m(whole, route) == pytest.approx(route.length_m + 0.3)
    assert behaviour.completed(behaviour.progress_m(whole, route), route)
    assert behaviour.world_route(ROAD) is route  # built once per world


def test_loop_arc_length_unwraps_across_the_start_as_the_env_does():
    # spawned 0.1 m behind the start (arc 49.9 of a 50 m loop), then forward across it
    assert unwrapped_arc_m(np.array([49.9, 0.1, 0.5]), 50.0) == pytest.approx([-0.1, 0.1, 0.5])
    # a lap in 10 m steps, and backing up across the start
    assert unwrapped_arc_m(np.array([0.0, 10.0, 20.0, 30.0, 40.0, 0.0]), 50.0)[-1] == pytest.approx(50.0)
    assert unwrapped_arc_m(np.array([1.0, 49.0]), 50.0)[-1] == pytest.approx(-1.0)


def test_progress_round_the_hallway_loop_and_back():
    route = behaviour.world_route(HALL)
    lap = route.route.sample(0.25)  # the patrol loop's centre line, start to start
    assert behaviour.progress_m(lap, route) == pytest.approx(route.length_m)
    assert behaviour.completed(behaviour.progress_m(lap, route), route)
    first_leg = lap[: int(5.0 / 0.25) + 1]  # 5 m along the first corridor
    assert behaviour.progress_m(first_leg, route) == pytest.approx(5.0, abs=0.01)
    assert behaviour.progress_m(first_leg[::-1], route) == pytest.approx(0.0, abs=0.01)


# -- normalised score --------------------------------------------------------------------------------
def _scored(rows):
    return pd.DataFrame(rows, columns=["algorithm", "condition", "world", "hausdorff_m"])


def test_normalised_score_is_zero_at_random_and_one_at_the_oracle_per_world():
    summary = _scored([("random", "none", "a", 10.0), ("random", "none", "a", 12.0),   # random 11 m on a
                       ("oracle", "none", "a", 1.0),                                   # oracle 1 m on a
                       ("random", "none", "b", 50.0), ("oracle", "none", "b", 30.0),
                       ("voila", "matched", "a", 6.0), ("voila", "matched", "b", 50.0),
                       ("voila", "matched", "b", 20.0)])
    score = normalised_score(summary)
    assert score.name == "normalised_hausdorff"
    assert score.tolist() == pytest.approx([0.1, -0.1, 1.0, 0.0, 1.0, 0.5, 0.0, 1.5])


def test_normalised_score_is_nan_without_oracle_rows_and_works_on_any_column():
    summary = _scored([("random", "none", "a", 10.0), ("voila", "matched", "a", 6.0)])
    assert normalised_score(summary).isna().all() and not behaviour.has_entry(summary)
    progress = pd.DataFrame({"algorithm": ["random", "oracle", "voila"], "condition": ["none"] * 3,
                             "world": ["a"] * 3, "progress_m": [10.0, 90.0, 50.0]})
    assert normalised_score(progress, "progress_m").tolist() == pytest.approx([0.0, 1.0, 0.5])


def test_normalised_score_is_nan_on_a_world_where_the_oracle_hardly_beats_random():
    # the hallway's other floor: the oracle 13.8 m, random 14.0 m (a 1.4% gain): no scale to score against
    summary = _scored([("random", "none", "other", 14.0), ("oracle", "none", "other", 13.8),
                       ("suboptimal", "none", "other", 0.6),
                       ("random", "none", "train", 16.7), ("oracle", "none", "train", 3.8),
                       ("suboptimal", "none", "train", 0.6)])
    score = normalised_score(summary)
    assert score[summary["world"] == "other"].isna().all()
    assert score[summary["world"] == "train"].tolist() == pytest.approx([0.0, 1.0, 16.1 / 12.9])
    assert behaviour.unscored_worlds(summary) == ["other"]
    from benchmarks.analysis.tables import oracle_note

    assert "NaN on other" in oracle_note(summary)
    # a gain of exactly the threshold's share still scores
    edge = _scored([("random", "none", "a", 10.0), ("oracle", "none", "a", 9.0), ("x", "m", "a", 9.5)])
    assert normalised_score(edge).tolist() == pytest.approx([0.0, 1.0, 0.5])


# -- the summary's columns ---------------------------------------------------------------------------
def test_with_behaviour_adds_the_columns_from_stored_trajectories(tmp_path):
    from envs.road import tracks

    spec = tracks.make_track(1)
    y = spec.ego_lane_y_m
    expert = _line(spec.start_x_m, spec.route_end_x_m, 100, y=y)
    creeping = _line(spec.start_x_m, spec.start_x_m + 20.0, 201, y=y + 1.0)  # 0.1 m a step to the limit
    stopped = np.vstack([_line(spec.start_x_m, spec.start_x_m + 10.0, 101, y=y), np.tile([[spec.start_x_m + 10.0,
                                                                                            y]], (100, 1))])
    layout = Layout(tmp_path)
    (layout.cell("voila__matched__seed0")).mkdir(parents=True)
    np.savez(layout.cell("voila__matched__seed0") / "trajectories.npz", w00_e00=creeping, w00_e01=stopped)
    np.savez(tmp_path / "experts.npz", **{"voila__Road-01-v0": expert})
    summary = pd.DataFrame({"algorithm": "voila", "condition": "matched", "world": ROAD, "split": "train",
                            "seed": 0, "episode": [0, 1, 2], "hausdorff_m": [1.0, 2.0, 3.0],
                            "length_steps": [200, 200, 5], "trajectory_key": ["w00_e00", "w00_e01", "missing"],
                            "_cell": "voila__matched__seed0"})
    out = with_behaviour(summary, layout)
    assert out["progress_m"].iloc[:2].tolist() == pytest.approx([20.0, 10.0])
    assert out["completed"].iloc[:2].tolist() == [0.0, 0.0]
    assert out["parked"].iloc[:2].tolist() == [0.0, 1.0]  # 3 m vs 0 m over the last 30 steps
    assert out["cross_track_m"].iloc[0] == pytest.approx(1.0)
    assert out["ndtw"].iloc[0] == pytest.approx(ndtw(creeping, expert, behaviour.NDTW_THRESHOLD_M["road"]))
    assert out.iloc[2][list(behaviour.BEHAVIOUR_COLUMNS)].isna().all()  # no stored path: unknown, not zero
    assert out["normalised_hausdorff"].isna().all()  # no random or oracle rows
    table = behaviour_table(out.drop(columns="_cell")).set_index("split")
    assert table.loc["train", "parked"] == pytest.approx(0.5) and table.loc["all", "n_seeds"] == 1

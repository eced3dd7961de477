"""The hallway demonstration stops short of closing its loop (else VOILA's first-frame search picks its end)."""

import numpy as np

from envs import demos


def test_hallway_demo_ends_before_the_loop_closes(tmp_path):
    path = demos.record_demo("voila/Hallway-v0", "robot", tmp_path / "lap.mp4", resolution=32, seed=0)
    poses = demos.load_demo(path).poses
    xy = poses[:, :2]
    travelled_m = np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1))
    assert travelled_m > 30.0  # still most of the 50 m lap
    assert np.linalg.norm(xy[-1] - xy[0]) >= demos.LOOP_CLEARANCE_M


def test_road_demo_is_not_trimmed(tmp_path):
    path = demos.record_demo("voila/Road-01-v0", "car", tmp_path / "road.mp4", resolution=32, seed=0)
    full = demos.expert_trajectory("voila/Road-01-v0", seed=0)
    assert len(demos.load_demo(path).poses) == len(full)

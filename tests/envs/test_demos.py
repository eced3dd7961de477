import json

import cv2
import numpy as np
import pytest

from envs import demos
from envs.__main__ import main as cli


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("demo") / "road01-truck.mp4"
    return demos.record_demo("voila/Road-01-v0", "truck", path, resolution=48, seed=2)


def test_round_trip_same_frames_and_poses(recorded):
    import gymnasium

    from envs.experts import run_reference

    demo = demos.load_demo(recorded)
    env = gymnasium.make("voila/Road-01-v0", rig="truck", resolution=48)
    episode = run_reference(env, "expert", seed=2)
    env.close()
    assert demo.frames.shape == episode.frames.shape and demo.frames.dtype == np.uint8
    np.testing.assert_allclose(demo.poses, episode.poses)
    # mp4 is lossy: frames agree within codec tolerance, and far better than a shifted frame
    error = np.abs(demo.frames.astype(float) - episode.frames.astype(float)).mean()
    shifted = np.abs(demo.frames[5:].astype(float) - episode.frames[:-5].astype(float)).mean()
    assert error < 10.0 and error < 0.6 * shifted
    assert demo.meta["world_id"] == "voila/Road-01-v0" and demo.meta["rig"] == "truck"
    assert demo.meta["seed"] == 2 and demo.meta["resolution"] == 48


def test_load_resizes_any_video_without_sidecar(tmp_path, recorded):
    path = tmp_path / "dashcam.avi"  # a user's own clip: other container, not square, no sidecar
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (80, 60))
    rng = np.random.default_rng(0)
    for _ in range(5):
        writer.write(rng.integers(0, 255, (60, 80, 3), dtype=np.uint8))
    writer.release()
    demo = demos.load_demo(path, resolution=32)
    assert demo.frames.shape == (5, 32, 32, 3) and demo.poses is None


def test_bad_videos_are_clear_errors(tmp_path):
    with pytest.raises(demos.DemoError, match="does not exist; record one"):
        demos.load_demo(tmp_path / "missing.mp4")
    empty = tmp_path / "empty.mp4"
    empty.write_bytes(b"")
    with pytest.raises(demos.DemoError, match="empty"):
        demos.load_demo(empty)
    garbage = tmp_path / "garbage.mp4"
    garbage.write_bytes(b"this is not a video" * 100)
    with pytest.raises(demos.DemoError, match="could not be decoded"):
        demos.load_demo(garbage)


def test_cached_demo_records_once_per_key(tmp_path):
    first = demos.cached_demo("voila/Road-02-v0", "car", resolution=16, seed=0, cache_dir=tmp_path)
    stamp = first.stat().st_mtime_ns
    again = demos.cached_demo("voila/Road-02-v0", "car", resolution=16, seed=0, cache_dir=tmp_path)
    assert again == first and again.stat().st_mtime_ns == stamp
    other = demos.cached_demo("voila/Road-02-v0", "car", resolution=16, seed=1, cache_dir=tmp_path)
    assert other != first
    assert json.loads(demos.sidecar_path(first).read_text())["seed"] == 0


def test_expert_trajectory_is_rig_independent_xy():
    xy = demos.expert_trajectory("voila/Road-01-v0", seed=0)
    assert xy.ndim == 2 and xy.shape[1] == 2 and xy[-1, 0] > xy[0, 0] + 80.0
    np.testing.assert_array_equal(xy, demos.expert_trajectory("voila/Road-01-v0", seed=0))


def test_cli_list_json_and_errors(capsys, tmp_path):
    assert cli(["list", "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert {"id", "domain", "split", "rigs"} <= set(rows[0])
    assert any(r["id"] == "voila/Road-12-v0" and r["split"] == "heldout" for r in rows)
    assert cli(["record-demo", "voila/Road-77-v0", "--rig", "car", "--out", str(tmp_path / "x.mp4")]) == 2
    assert "valid ids" in capsys.readouterr().err
    assert cli(["strip", "voila/Road-01-v0", "--rigs", "car", "bus", "--out", str(tmp_path / "s.png")]) == 2
    assert "valid rigs: car, truck" in capsys.readouterr().err


def test_cli_strip_writes_both_rigs(tmp_path):
    out = tmp_path / "strip.png"
    assert cli(["strip", "voila/Road-01-v0", "--rigs", "car", "truck", "--frames", "2", "--resolution", "32",
                "--out", str(out)]) == 0
    assert cv2.imread(str(out)).shape == (64, 64, 3)


def test_denser_recording_adds_in_between_frames_and_says_so(tmp_path, recorded):
    """frames_per_step=2: a camera filming twice per control step. Every second frame is the control-rate
    frame, the poses in between are the midpoints, and the video's fps and the sidecar record the rate."""
    dense = demos.load_demo(demos.record_demo("voila/Road-01-v0", "truck", tmp_path / "x2.mp4", resolution=48,
                                              seed=2, frames_per_step=2))
    base = demos.load_demo(recorded)
    n = len(base.frames)
    assert len(dense.frames) == 2 * n - 1 and len(dense.poses) == 2 * n - 1
    np.testing.assert_allclose(dense.poses[::2], base.poses)
    np.testing.assert_allclose(dense.poses[1::2, :2], (base.poses[:-1, :2] + base.poses[1:, :2]) / 2)
    error = np.abs(dense.frames[::2].astype(float) - base.frames.astype(float)).mean()
    assert error < 10.0
    assert dense.meta["frames_per_step"] == 2 and base.meta["frames_per_step"] == 1
    assert dense.meta["fps"] == pytest.approx(2 * base.meta["fps"])
    assert dense.meta["control_dt_s"] == pytest.approx(1 / base.meta["fps"])
    capture = cv2.VideoCapture(str(tmp_path / "x2.mp4"))
    assert capture.get(cv2.CAP_PROP_FPS) == pytest.approx(dense.meta["fps"], rel=0.01)
    capture.release()


@pytest.mark.parametrize("bad", [0, 9, 1.5, "2"])
def test_bad_frames_per_step_is_a_clear_error(tmp_path, bad):
    with pytest.raises(demos.DemoError, match="frames_per_step"):
        demos.cached_demo("voila/Road-01-v0", "truck", resolution=32, frames_per_step=bad, cache_dir=tmp_path)


def test_run_up_starts_the_road_demo_before_the_spawns_centred_and_aligned(tmp_path):
    from envs.road.tracks import make_track

    track = make_track(1)
    demo = demos.load_demo(demos.record_demo("voila/Road-01-v0", "truck", tmp_path / "r.mp4", resolution=32,
                                             seed=3, run_up_m=6.0))
    np.testing.assert_allclose(demo.poses[0], [track.start_x_m - 6.0, track.ego_lane_y_m, 0.0], atol=1e-9)
    assert demo.meta["run_up_m"] == 6.0
    with pytest.raises(demos.DemoError, match="run_up_m"):
        demos.cached_demo("voila/Road-01-v0", "truck", resolution=32, run_up_m=30.0, cache_dir=tmp_path)

import json

import cv2
import numpy as np
import pytest

from core.cache import file_sha256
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


def test_an_expert_that_does_not_finish_gives_no_reference_path(monkeypatch):
    """A broken spawn law must stop the run, not leave a 3-point Hausdorff reference."""
    from envs.experts import Episode

    stuck = Episode(frames=np.zeros((3, 16, 16, 3), np.uint8), poses=np.zeros((3, 3)),
                    actions=np.zeros((2, 2), np.float32), collided=True)
    monkeypatch.setattr(demos, "run_reference", lambda env, kind, seed: stuck)
    demos._expert_xy.cache_clear()
    try:
        with pytest.raises(RuntimeError, match=r"Road-05-v0: the scripted expert from reset\(seed=7\) collided "
                                               r"after 2 steps"):
            demos.expert_trajectory("voila/Road-05-v0", seed=7)
    finally:
        demos._expert_xy.cache_clear()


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


# -- verified cached demos and the shared demo check -----------------------------------------------------
def test_cached_demo_records_its_video_hash_and_rerecords_a_damaged_one(tmp_path, caplog):
    path = demos.cached_demo("voila/Road-02-v0", "car", resolution=16, seed=0, cache_dir=tmp_path)
    good = path.read_bytes()
    assert json.loads(demos.sidecar_path(path).read_text())["video_sha256"] == file_sha256(path)
    path.write_bytes(good[: len(good) // 2])  # truncated (a killed copy, a full disk)
    with caplog.at_level("WARNING", logger="envs.demos"):
        again = demos.cached_demo("voila/Road-02-v0", "car", resolution=16, seed=0, cache_dir=tmp_path)
    assert again == path and path.read_bytes() == good  # recording is deterministic: the same bytes again
    (record,) = [r for r in caplog.records if r.name == "envs.demos"]
    assert "does not match the sha256" in record.getMessage() and "re-recording" in record.getMessage()
    assert "\n" not in record.getMessage()
    demos.load_demo(path)


@pytest.mark.parametrize("damage, message", [
    (lambda p: demos.sidecar_path(p).write_text("{not json"), "sidecar is not valid JSON"),
    (lambda p: demos.sidecar_path(p).unlink(), "its sidecar is missing"),
    (lambda p: demos.sidecar_path(p).write_text(json.dumps({"seed": 0})), "no video hash"),
])
def test_cached_demo_with_a_bad_sidecar_is_rerecorded(tmp_path, caplog, damage, message):
    path = demos.cached_demo("voila/Road-02-v0", "car", resolution=16, seed=0, cache_dir=tmp_path)
    damage(path)
    with caplog.at_level("WARNING", logger="envs.demos"):
        demos.cached_demo("voila/Road-02-v0", "car", resolution=16, seed=0, cache_dir=tmp_path)
    assert any(message in r.getMessage() for r in caplog.records)
    assert json.loads(demos.sidecar_path(path).read_text())["video_sha256"] == file_sha256(path)


def test_check_demo_accepts_a_recorded_demo_and_a_noisy_clip(recorded):
    assert demos.check_demo_file(recorded) == file_sha256(recorded)
    noise = np.random.default_rng(0).integers(0, 255, (6, 32, 32, 3), dtype=np.uint8)
    demos.check_demo(demos.Demo(noise, None, {}), "noise.mp4")


def _frames_like(recorded, kind):
    real = demos.load_demo(recorded).frames
    if kind == "black":
        return np.zeros_like(real)
    if kind == "still":
        return np.repeat(real[:1], 20, axis=0)
    if kind == "one frame":
        return real[:1]
    # smooth moving gradients: contrast and motion, but no corners or blobs for a detector
    ramp = np.linspace(0, 200, real.shape[2])
    return np.stack([np.broadcast_to(((ramp + 5 * i) % 256).astype(np.uint8)[None, :, None], real.shape[1:])
                     for i in range(20)])


@pytest.mark.parametrize("kind, message", [("black", "is blank"), ("still", "shows no motion"),
                                           ("one frame", "has 1 frame(s)"), ("featureless", "too few keypoints")])
def test_check_demo_refuses_what_no_learner_can_use(recorded, kind, message):
    demo = demos.Demo(_frames_like(recorded, kind), None, {})
    with pytest.raises(demos.DemoError, match=message.replace("(", r"\(").replace(")", r"\)")) as info:
        demos.check_demo(demo, "clip.mp4")
    assert "clip.mp4" in str(info.value) and "\n" not in str(info.value)


def _write(path, frames):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10, frames.shape[1:3][::-1])
    for f in frames:
        writer.write(f)
    writer.release()
    return path


@pytest.mark.parametrize("kind, message", [
    ("missing", "does not exist"), ("empty", "is empty (0 bytes)"), ("random bytes", "could not be decoded"),
    ("black", "is blank"), ("still", "shows no motion"),
])
def test_gaifo_cli_refuses_bad_demos_in_one_line(tmp_path, recorded, capfd, kind, message):
    """``python -m algorithms.gaifo.train ... --demo`` (in-process): exit 2, one stderr line, nothing trained."""
    from algorithms.gaifo.train import main

    path = tmp_path / "demo.mp4"
    if kind == "empty":
        path.write_bytes(b"")
    elif kind == "random bytes":
        path.write_bytes(np.random.default_rng(0).bytes(20000))
    elif kind != "missing":
        _write(path, _frames_like(recorded, kind))
    out = tmp_path / "run"
    assert main(["voila/Road-01-v0", "--demo", str(path), "--out", str(out), "--rae-cpu", "--no-progress"]) == 2
    err = capfd.readouterr().err.strip()
    assert err.startswith("error: ") and message in err and str(path) in err and "\n" not in err
    assert not out.exists()


@pytest.mark.parametrize("args, message", [
    (["voila/Road-99-v0"], "unknown world 'voila/Road-99-v0'"),
    (["voila/Road-01-v0", "--rig", "bus"], "unknown rig 'bus'"),
    (["voila/Road-01-v0", "--set", "total_stepz=5"], "unknown config key 'total_stepz'"),
    (["voila/Road-01-v0", "--set", "total_steps"], "expected KEY=VALUE"),
])
def test_gaifo_cli_bad_arguments_are_one_line(tmp_path, recorded, capfd, args, message):
    from algorithms.gaifo.train import main

    assert main([*args, "--demo", str(recorded), "--out", str(tmp_path / "run")]) == 2
    err = capfd.readouterr().err.strip()
    assert err.startswith("error: ") and message in err and "\n" not in err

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


def test_cache_code_version_follows_the_recording_code_not_the_worlds(tmp_path):
    """Worlds reach cache keys through their versioned ids (golden fingerprints enforce a bump); the code
    version hashes only what records data on top of a world, so an edit elsewhere in envs/ keeps caches."""
    import shutil
    from pathlib import Path

    import envs

    root = tmp_path / "envs"
    shutil.copytree(Path(envs.__file__).parent, root, ignore=shutil.ignore_patterns("__pycache__"))
    before = demos.source_hash(root)
    assert before == demos.code_version()
    (root / "road" / "env.py").write_text((root / "road" / "env.py").read_text() + "\n# a comment\n")
    assert demos.source_hash(root) == before
    for name in demos.DATA_CODE_FILES:
        edited = root / name
        original = edited.read_text()
        edited.write_text(original + "\n# a comment\n")
        assert demos.source_hash(root) != before, name
        edited.write_text(original)
    assert demos.source_hash(root) == before

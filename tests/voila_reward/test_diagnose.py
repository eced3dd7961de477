import cv2
import numpy as np
import pytest

from algorithms.voila.diagnose import diagnose_frames, shifted_poses
from algorithms.voila.reward import VoilaReward, VoilaRewardConfig

from .synthetic import sliding_frames, textured_strip


def test_shifted_poses_move_left_of_the_heading_and_turn():
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, np.pi / 2]])
    moved = shifted_poses(poses, lateral_m=0.5, yaw_deg=10.0)
    np.testing.assert_allclose(moved[:, :2], [[0.0, 0.5], [0.5, 2.0]], atol=1e-12)
    np.testing.assert_allclose(moved[:, 2], poses[:, 2] + np.deg2rad(10.0))


def test_diagnostics_separate_the_path_from_offsets():
    strip = textured_strip(seed=11, width_px=900)
    demo = sliding_frames(strip, 24, step_px=24, size_px=96)
    paths = {
        "on": sliding_frames(strip, 24, step_px=24, size_px=96, start_px=2),  # nearly the same view
        "offset": sliding_frames(strip, 24, step_px=24, size_px=96, start_px=40),  # 40 px to the side
    }
    result = diagnose_frames(demo, paths, VoilaRewardConfig(detector="sift", resolution_px=96), eval_every=3)
    assert result["n_eval_frames"] == 8
    assert result["retrieval_accuracy"] == 1.0
    assert result["tracking_accuracy"] == 1.0
    assert result["density_on"] > result["density_offset"] > result["density_unrelated"]
    assert result["reward_on_path"] > result["reward_offset"]
    assert result["on_beats_offset"] > 0.8


def _write_video(path, frames):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10, frames.shape[1:3][::-1])
    for frame in frames:
        writer.write(frame)
    writer.release()


def test_demo_video_without_keypoints_names_the_file(tmp_path):
    path = tmp_path / "grey_demo.mp4"
    _write_video(path, np.full((5, 64, 64, 3), 100, np.uint8))
    with pytest.raises(ValueError, match="grey_demo.mp4.*no frame has"):
        VoilaReward.from_demo_file(path, VoilaRewardConfig(detector="sift", resolution_px=64))


@pytest.mark.parametrize("content", [None, b"", b"not a video at all"])
def test_missing_empty_or_undecodable_demo_video_is_a_clear_error(tmp_path, content):
    from envs.demos import DemoError

    path = tmp_path / "broken.mp4"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(DemoError, match="broken.mp4"):
        VoilaReward.from_demo_file(path, VoilaRewardConfig(detector="orb", resolution_px=64))


def test_rig_by_height_pitch_fov_keeps_the_imitator_rig_for_the_rest():
    from algorithms.voila.diagnose import parse_rig

    rig = parse_rig("height=0.3,pitch=10", "voila/Road-01-v0")
    car = parse_rig("car", "voila/Road-01-v0")
    assert (rig.height_m, rig.pitch_deg, rig.fov_deg) == (0.3, 10.0, car.fov_deg)
    with pytest.raises(SystemExit, match="KEY=VALUE"):
        parse_rig("altitude=3", "voila/Road-01-v0")

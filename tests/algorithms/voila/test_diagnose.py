import cv2
import numpy as np
import pytest

from algorithms.voila.diagnose import diagnose_frames, shifted_poses
from algorithms.voila.reward import VoilaReward, VoilaRewardConfig
from tests.algorithms.voila.synthetic import sliding_frames, textured_strip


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


def test_tracking_started_ahead_never_comes_back_and_the_lead_is_measured():
    """Known answer: a replay whose first frame shows demo frame 10 resets the tracker there; the window
    advances at least one frame a step, so i_t >= min(11 + t, 23) while the truth is t + 1: only the
    steps t = 19..22 (index clipped at the last frame 23, truth 20..23) are within +-3, i.e. 4 of 23."""
    strip = textured_strip(seed=5, width_px=900)
    demo = sliding_frames(strip, 24, step_px=24, size_px=96)
    on = sliding_frames(strip, 24, step_px=24, size_px=96, start_px=2)
    on[0] = demo[10]
    spawns = np.stack([demo[3], demo[8], demo[14]])
    result = diagnose_frames(demo, {"on": on}, VoilaRewardConfig(detector="sift", resolution_px=96),
                             eval_every=4, spawn_frames=spawns, spawn_truth=np.array([3, 8, 9]))
    assert result["tracking_accuracy"] == pytest.approx(4 / 23)
    np.testing.assert_array_equal(result["_series"]["leads"], [0, 0, 5])  # the third "truth" is 5 behind
    assert result["first_frame_within"] == pytest.approx(2 / 3)
    assert result["first_frame_lead_median"] == 0.0
    assert result["alive_margin"] == pytest.approx(result["F_on_path"] - result["F_unrelated"])


def test_a_demo_filmed_twice_as_fast_is_tracked_at_the_control_rate():
    """Demo: 47 frames 12 px apart; imitator: every second view (24 px per step). With frames_per_step=2
    the truth of imitator frame i is demo frame 2i, and the paper's window (next three) keeps up."""
    strip = textured_strip(seed=7, width_px=900)
    demo = sliding_frames(strip, 47, step_px=12, size_px=96)
    on = sliding_frames(strip, 24, step_px=24, size_px=96, start_px=2)
    offset = sliding_frames(strip, 24, step_px=24, size_px=96, start_px=40)
    config = VoilaRewardConfig(detector="sift", resolution_px=96)
    result = diagnose_frames(demo, {"on": on, "offset": offset}, config, eval_every=3, frames_per_step=2)
    assert result["frames_per_step"] == 2 and result["n_replay_steps"] == 23
    np.testing.assert_array_equal(result["_series"]["truth"], np.arange(1, 24) * 2)
    assert result["tracking_accuracy"] == 1.0
    assert result["retrieval_accuracy"] == 1.0
    assert result["alive_margin"] > 0.1
    assert result["on_beats_offset"] > 0.8
    # read as if filmed at the control rate, the same replay is mostly off by more than 3 frames
    same_rate = diagnose_frames(demo, {"on": on}, config, eval_every=3, frames_per_step=1)
    assert same_rate["tracking_accuracy"] < 0.3


def test_demo_only_reports_how_distinct_the_frames_are():
    from algorithms.voila.diagnose import demo_only

    strip = textured_strip(seed=3, width_px=900)
    frames = sliding_frames(strip, 20, step_px=20, size_px=96)
    out = demo_only(frames, VoilaRewardConfig(detector="sift", resolution_px=96))
    assert out["n_demo_frames"] == 20
    assert out["density_next"] > out["density_unrelated"] + 0.1


@pytest.mark.parametrize(
    "argv, message",
    [
        (["voila/Nope-v0", "--demo-rig", "truck", "--rig", "car"], "unknown world 'voila/Nope-v0'; valid ids"),
        (["voila/Road-01-v0", "--demo-rig", "bus", "--rig", "car"], "unknown rig 'bus' for voila/Road-01-v0"),
        (["voila/Road-01-v0", "--demo-rig", "truck", "--rig", "tram"], "unknown rig 'tram'"),
        (["voila/Road-01-v0", "--demo", "/nonexistent/clip.mp4", "--rig", "car"], "clip.mp4 does not exist"),
    ],
)
def test_cli_bad_world_rig_or_demo_is_one_line(capsys, argv, message):
    from algorithms.voila.diagnose import main

    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and "Traceback" not in err


def test_cli_user_video_without_poses_gets_the_demo_checks(tmp_path, capsys):
    import json

    from algorithms.voila.diagnose import main

    strip = textured_strip(seed=9, width_px=900)
    path = tmp_path / "clip.mp4"
    _write_video(path, sliding_frames(strip, 12, step_px=20, size_px=96)[..., ::-1])
    assert main(["voila/Road-01-v0", "--demo", str(path), "--rig", "car", "--detector", "sift",
                 "--resolution", "96", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n_demo_frames"] == 12 and out["demo_rig"] == "clip.mp4"
    assert out["density_next"] > out["density_unrelated"]


def test_replay_from_a_later_demo_frame_is_scored_against_that_frame():
    """The replay may start inside the demonstration (a road demo's run-up is not replayed): imitator frame
    i then shows demo frame first_true_frame + i * k."""
    strip = textured_strip(seed=13, width_px=900)
    demo = sliding_frames(strip, 47, step_px=12, size_px=96)
    on = sliding_frames(strip, 18, step_px=24, size_px=96, start_px=6 * 12 + 2)
    result = diagnose_frames(demo, {"on": on}, VoilaRewardConfig(detector="sift", resolution_px=96),
                             eval_every=3, frames_per_step=2, first_true_frame=6)
    np.testing.assert_array_equal(result["_series"]["truth"], 6 + 2 * np.arange(1, 18))
    assert result["replay_start_frame"] == 6 and result["tracking_accuracy"] == 1.0

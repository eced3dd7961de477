import numpy as np
import pytest

from algorithms.common.reward_api import RewardFunction, RewardOutput
from algorithms.voila.density import match_density
from algorithms.voila.retrieval import NoKeypointsError
from algorithms.voila.reward import VoilaReward, VoilaRewardConfig, resize_frame
from core.config import ConfigError
from tests.algorithms.voila.synthetic import sift_config

STRAIGHT = np.array([0.0, 0.5], np.float32)


def test_is_a_reward_function(demo_frames):
    """The interface holds on real frames, not only as a runtime Protocol: ``reset`` takes a frame and
    returns nothing, ``step`` returns a RewardOutput with a float reward, a bool done and float terms."""
    reward = VoilaReward(demo_frames, sift_config())
    assert isinstance(reward, RewardFunction)
    assert reward.reset(demo_frames[2]) is None
    for t in (2, 3):
        out = reward.step(demo_frames[t], STRAIGHT, demo_frames[t + 1], False)
        assert isinstance(out, RewardOutput)
        assert type(out.reward) is float and np.isfinite(out.reward)
        assert type(out.done) is bool and not out.done
        assert {"F", "V", "matches", "retrieval_index", "steer_penalty", "lost"} <= set(out.terms)
        assert all(isinstance(v, float) and np.isfinite(v) for v in out.terms.values())
        assert out.terms["retrieval_index"] == t + 1 and out.terms["lost"] == 0.0


def test_defaults_are_the_papers_constants():
    cfg = VoilaRewardConfig()
    assert (cfg.ratio, cfg.window, cfg.min_matches, cfg.action_penalty, cfg.done_penalty) == (
        0.75,
        3,
        10,
        0.01,
        -10.0,
    )


def test_config_rejects_unknown_detector():
    with pytest.raises(ConfigError, match="valid: .*orb"):
        VoilaRewardConfig(detector="superpoint")


def test_reset_retrieves_the_frame_itself(demo_frames):
    reward = VoilaReward(demo_frames, sift_config())
    reward.reset(demo_frames[4])
    assert reward.index == 4


def test_following_the_demo_gives_f_one_and_the_hand_computed_v(demo_frames):
    cfg = sift_config(gamma=0.9)
    reward = VoilaReward(demo_frames, cfg)
    reward.reset(demo_frames[3])
    out = reward.step(demo_frames[3], STRAIGHT, demo_frames[4], False)
    assert isinstance(out, RewardOutput)
    det, demo = reward.detector, reward.demo.features
    d_t_hat = match_density(det, det.detect(demo_frames[3]), demo[4])
    assert out.terms["retrieval_index"] == 4
    assert out.terms["F"] == pytest.approx(1.0)
    assert out.terms["V"] == pytest.approx(0.9 * 1.0 - d_t_hat)
    assert out.reward == pytest.approx(out.terms["F"] + out.terms["V"])
    assert out.terms["matches"] == len(demo[4]) and not out.done


def test_steering_is_penalised_by_lambda(demo_frames):
    outs = []
    for steer in (0.0, -0.8):
        reward = VoilaReward(demo_frames, sift_config())
        reward.reset(demo_frames[0])
        outs.append(reward.step(demo_frames[0], np.array([steer, 0.5]), demo_frames[1], False))
    assert outs[0].reward - outs[1].reward == pytest.approx(0.01 * 0.8)
    assert outs[1].terms["steer_penalty"] == pytest.approx(0.008)


def test_unrelated_frame_loses_the_demo(demo_frames, unrelated_frame):
    reward = VoilaReward(demo_frames, sift_config())
    reward.reset(demo_frames[2])
    out = reward.step(demo_frames[2], STRAIGHT, unrelated_frame, False)
    assert out.terms["matches"] < 10 and out.terms["F"] < 0.1
    assert out.done and out.terms["lost"] == 1.0
    assert out.reward == -10.0


def test_env_done_gives_the_done_penalty_without_claiming_the_end(demo_frames):
    reward = VoilaReward(demo_frames, sift_config(done_penalty=-7.0))
    reward.reset(demo_frames[0])
    out = reward.step(demo_frames[0], STRAIGHT, demo_frames[1], True)
    assert out.reward == -7.0 and not out.done
    assert out.terms["F"] == pytest.approx(1.0)


def test_index_never_moves_backwards(demo_frames):
    reward = VoilaReward(demo_frames, sift_config(min_matches=0))
    reward.reset(demo_frames[6])
    out = reward.step(demo_frames[6], STRAIGHT, demo_frames[1], False)  # the camera jumped back
    assert out.terms["retrieval_index"] in (7, 8, 9)


def test_index_advances_with_the_best_window_match(demo_frames):
    reward = VoilaReward(demo_frames, sift_config())
    reward.reset(demo_frames[2])
    out = reward.step(demo_frames[2], STRAIGHT, demo_frames[5], False)  # skipped two frames ahead
    assert out.terms["retrieval_index"] == 5 and out.terms["F"] == pytest.approx(1.0)


def test_end_of_demo_stays_on_the_last_frame(demo_frames):
    reward = VoilaReward(demo_frames, sift_config(gamma=1.0))
    last = len(demo_frames) - 1
    reward.reset(demo_frames[last])
    out = reward.step(demo_frames[last], STRAIGHT, demo_frames[last], False)
    assert out.terms["retrieval_index"] == last
    # Ô is clipped to the last frame: V = 1 * d(last, last) - d(last, last) = 0
    assert out.terms["V"] == pytest.approx(0.0)
    assert out.terms["F"] == pytest.approx(1.0)


def test_frames_at_another_resolution_are_resized(demo_frames):
    big = np.stack([resize_frame(f, 192) for f in demo_frames[:4]])
    a = VoilaReward(demo_frames, sift_config())
    b = VoilaReward(demo_frames, sift_config())
    a.reset(resize_frame(big[0], 96))
    b.reset(big[0])
    out_a = a.step(resize_frame(big[0], 96), STRAIGHT, resize_frame(big[1], 96), False)
    out_b = b.step(big[0], STRAIGHT, big[1], False)
    assert out_a == out_b


def test_reused_previous_features_equal_a_fresh_computation(demo_frames):
    a = VoilaReward(demo_frames, sift_config())
    a.reset(demo_frames[0])
    a.step(demo_frames[0], STRAIGHT, demo_frames[1], False)
    cached = a.step(demo_frames[1], STRAIGHT, demo_frames[2], False)
    b = VoilaReward(demo_frames, sift_config())
    b.reset(demo_frames[0])
    b.step(demo_frames[0], STRAIGHT, demo_frames[1], False)
    b._last_frame = None  # force O_t to be detected again
    assert b.step(demo_frames[1], STRAIGHT, demo_frames[2], False) == cached


@pytest.mark.parametrize("detector", ["sift", "orb", "xfeat"])
def test_same_inputs_give_the_same_rewards(demo_frames, detector):
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (6, 2))
    path = demo_frames[[0, 1, 2, 2, 4, 5, 7]]
    runs = []
    for _ in range(2):
        reward = VoilaReward(
            demo_frames, VoilaRewardConfig(detector=detector, resolution_px=96, min_matches=0)
        )
        reward.reset(path[0])
        runs.append([reward.step(path[t], actions[t], path[t + 1], False) for t in range(6)])
    assert runs[0] == runs[1]
    assert len({o.reward for o in runs[0]}) > 1  # not a constant


def test_step_before_reset_is_a_clear_error(demo_frames):
    with pytest.raises(RuntimeError, match="before reset"):
        VoilaReward(demo_frames, sift_config()).step(demo_frames[0], STRAIGHT, demo_frames[1], False)


def test_blank_demo_is_rejected_with_the_file_name():
    with pytest.raises(NoKeypointsError, match="grey.mp4"):
        VoilaReward(np.full((4, 64, 64, 3), 50, np.uint8), sift_config(), demo_source="grey.mp4")


def test_wrong_demo_array_is_rejected():
    with pytest.raises(ValueError, match=r"uint8 \[N, H, W, 3\]"):
        VoilaReward(np.zeros((4, 64, 64), np.uint8), sift_config(), demo_source="x.mp4")

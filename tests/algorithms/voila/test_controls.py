"""VOILA's controls: the shuffled demonstration and the survival reward, on known cases."""

import numpy as np
import pytest

from algorithms.common.reward_api import RewardFunction
from algorithms.voila import survival
from algorithms.voila.config import VoilaConfig
from algorithms.voila.controls import permutation_seed, shuffled_frames
from algorithms.voila.reward import VoilaReward
from algorithms.voila.survival import SurvivalReward
from tests.algorithms.voila.synthetic import sift_config


# -- voila-shuffled -----------------------------------------------------------------------------------
def test_shuffled_demo_is_a_permutation_of_the_same_frames(demo_frames):
    shuffled, perm = shuffled_frames(demo_frames, seed=3)
    assert shuffled.shape == demo_frames.shape and sorted(perm.tolist()) == list(range(len(demo_frames)))
    np.testing.assert_array_equal(shuffled, demo_frames[perm])
    # every original frame appears exactly once: same pictures, only the order differs
    original = sorted(f.tobytes() for f in demo_frames)
    assert sorted(f.tobytes() for f in shuffled) == original
    assert not np.array_equal(perm, np.arange(len(demo_frames)))
    assert np.array_equal(shuffled_frames(demo_frames, seed=3)[1], perm)  # seeded
    assert not np.array_equal(shuffled_frames(demo_frames, seed=4)[1], perm)


def test_shuffle_is_never_the_identity_and_rejects_bad_input(demo_frames):
    for seed in range(20):  # with two frames half of all draws are the identity: each is rolled
        assert shuffled_frames(demo_frames[:2], seed)[1].tolist() == [1, 0]
    assert shuffled_frames(demo_frames[:1], 0)[1].tolist() == [0]
    with pytest.raises(ValueError, match="frames \\[N, H, W, 3\\]"):
        shuffled_frames(demo_frames[0], 0)


def test_permutation_seed_flows_from_the_cell_seed_and_world():
    assert permutation_seed(0, "voila/Road-01-v0") == permutation_seed(0, "voila/Road-01-v0")
    assert len({permutation_seed(0, "voila/Road-01-v0"), permutation_seed(1, "voila/Road-01-v0"),
                permutation_seed(0, "voila/Road-02-v0")}) == 3


# -- survival -----------------------------------------------------------------------------------------
def test_survival_reward_is_constant_while_alive(demo_frames):
    reward = SurvivalReward(VoilaReward(demo_frames, sift_config()), alive_bonus=0.22)
    assert isinstance(reward, RewardFunction)
    reward.reset(demo_frames[0])
    steering = (np.array([0.0, 0.5]), np.array([1.0, 0.5]), np.array([-0.7, 0.0]))
    outs = [reward.step(demo_frames[t], steering[t % 3], demo_frames[t + 1], False) for t in range(6)]
    # VOILA's own reward would differ per step (F, V, steering penalty); the control's does not
    assert [o.reward for o in outs] == [0.22] * 6
    assert not any(o.done for o in outs)
    assert outs[0].terms["F"] == pytest.approx(1.0) and outs[0].terms["alive_bonus"] == 0.22  # VOILA's terms logged


def test_survival_reward_gives_the_done_penalty_on_voilas_done_events(demo_frames, unrelated_frame):
    reward = SurvivalReward(VoilaReward(demo_frames, sift_config()), alive_bonus=0.22)
    reward.reset(demo_frames[2])
    lost = reward.step(demo_frames[2], np.zeros(2), unrelated_frame, False)  # < 10 matches, as VOILA decides
    assert lost.reward == -10.0 and lost.done and lost.terms["lost"] == 1.0
    reward = SurvivalReward(VoilaReward(demo_frames, sift_config(done_penalty=-7.0)), 0.22, done_penalty=-7.0)
    reward.reset(demo_frames[0])
    crashed = reward.step(demo_frames[0], np.zeros(2), demo_frames[1], True)  # env collision / off-road
    assert crashed.reward == -7.0 and not crashed.done  # the env ends it; the reward does not claim it
    with pytest.raises(ValueError, match="alive_bonus must be finite"):
        SurvivalReward(VoilaReward(demo_frames, sift_config()), float("nan"))


def test_survival_factory_builds_the_survival_reward_for_train_voila(demo_frames):
    config = VoilaConfig()
    config.reward = sift_config()
    factory = survival.survival_reward_factory(0.3)
    built = factory(demo_frames, config)
    assert isinstance(built, SurvivalReward) and built.alive_bonus == 0.3 and built.done_penalty == -10.0


def test_alive_bonus_is_the_mean_replay_f_and_cached_by_content(tmp_path, monkeypatch, demo_frames):
    from algorithms.voila import diagnose
    from envs import demos

    video = tmp_path / "demo.mp4"
    video.write_bytes(b"demo-bytes")
    poses = np.zeros((len(demo_frames), 3))
    calls = []
    monkeypatch.setattr(demos, "load_demo", lambda path, resolution=None: demos.Demo(demo_frames, poses, {}))
    monkeypatch.setattr(diagnose, "render_path", lambda w, rig, p, px: (calls.append(w), demo_frames)[1])
    first = survival.calibrate_alive_bonus("voila/Road-01-v0", "car", video, sift_config(), cache_dir=tmp_path)
    # the imitator rendered at the demo's own poses sees the demo itself here: F = 1 on every step
    assert first["alive_bonus"] == pytest.approx(1.0) and first["n_steps"] == len(demo_frames) - 1
    assert not first["cached"] and first["lost_share"] == 0.0
    again = survival.calibrate_alive_bonus("voila/Road-01-v0", "car", video, sift_config(), cache_dir=tmp_path)
    assert again["cached"] and again["alive_bonus"] == first["alive_bonus"] and len(calls) == 1
    video.write_bytes(b"another demo")  # new content: calibrated again
    survival.calibrate_alive_bonus("voila/Road-01-v0", "car", video, sift_config(), cache_dir=tmp_path)
    assert len(calls) == 2
    assert survival.pooled_alive_bonus([{"alive_bonus": 0.2, "n_steps": 30}, {"alive_bonus": 0.4, "n_steps": 10}]) \
        == pytest.approx(0.25)
    with pytest.raises(FileNotFoundError, match="record it first"):
        survival.calibrate_alive_bonus("voila/Road-01-v0", "car", tmp_path / "nope.mp4", sift_config())


def test_a_truncated_cached_calibration_is_set_aside_and_recomputed(tmp_path, monkeypatch, demo_frames):
    from algorithms.voila import diagnose
    from envs import demos

    video = tmp_path / "demo.mp4"
    video.write_bytes(b"demo-bytes")
    poses = np.zeros((len(demo_frames), 3))
    monkeypatch.setattr(demos, "load_demo", lambda path, resolution=None: demos.Demo(demo_frames, poses, {}))
    monkeypatch.setattr(diagnose, "render_path", lambda w, rig, p, px: demo_frames)
    first = survival.calibrate_alive_bonus("voila/Road-01-v0", "car", video, sift_config(), cache_dir=tmp_path)
    (cached,) = (tmp_path / "controls").glob("survival_*.json")
    cached.write_text(cached.read_text()[:20])  # a write cut short
    again = survival.calibrate_alive_bonus("voila/Road-01-v0", "car", video, sift_config(), cache_dir=tmp_path)
    assert not again["cached"] and again["alive_bonus"] == first["alive_bonus"]
    assert len(list((tmp_path / "controls").glob("survival_*.json.corrupt-*"))) == 1  # kept aside
    assert survival.calibrate_alive_bonus("voila/Road-01-v0", "car", video, sift_config(), cache_dir=tmp_path)["cached"]


def test_calibration_replays_control_rate_poses_after_the_run_up(tmp_path, monkeypatch, demo_frames):
    """A x2 demo with a 1 m run-up: the replay renders every 2nd pose, from the first one past 1 m."""
    from algorithms.voila import diagnose
    from envs import demos

    n = len(demo_frames)
    poses = np.zeros((n, 3))
    poses[:, 0] = 0.25 * np.arange(n)  # 0.25 m between demo frames: the run-up ends at frame 4
    video = tmp_path / "demo.mp4"
    video.write_bytes(b"x2 demo")
    seen = []
    monkeypatch.setattr(demos, "load_demo", lambda path, resolution=None: demos.Demo(
        demo_frames, poses, {"frames_per_step": 2, "run_up_m": 1.0}))
    monkeypatch.setattr(diagnose, "render_path", lambda w, rig, p, px: (seen.append(p), demo_frames[: len(p)])[1])
    result = survival.calibrate_alive_bonus("voila/Road-01-v0", "car", video, sift_config(), cache_dir=tmp_path)
    assert result["replay_start_frame"] == 4 and result["frames_per_step"] == 2
    np.testing.assert_array_equal(seen[0], poses[4::2])
    assert survival.replay_start_frame(poses, 0.0, 2) == 0
    assert survival.replay_start_frame(poses, 1.1, 2) == 4  # frame 5 is the first past 1.1 m; grid of 2 -> 4


# -- survival-blind -----------------------------------------------------------------------------------
def test_blind_survival_never_ends_an_episode_where_survival_ends_it_on_the_match_count(demo_frames,
                                                                                          unrelated_frame):
    survival_reward = SurvivalReward(VoilaReward(demo_frames, sift_config()), alive_bonus=0.22)
    blind = survival.BlindSurvivalReward(alive_bonus=0.22)
    assert isinstance(blind, RewardFunction)
    for reward in (survival_reward, blind):
        reward.reset(demo_frames[2])
    # the transition VOILA calls lost (< 10 matches): survival ends the episode on it, the blind control pays on
    lost = survival_reward.step(demo_frames[2], np.zeros(2), unrelated_frame, False)
    assert lost.done and lost.reward == -10.0 and lost.terms["ended_on_match_count"] == 1.0
    outs = [blind.step(demo_frames[2], np.zeros(2), unrelated_frame, False) for _ in range(5)]
    assert [o.reward for o in outs] == [0.22] * 5
    assert not any(o.done for o in outs) and all(o.terms["ended_on_match_count"] == 0.0 for o in outs)
    # only the world ends it: the env's own done is paid the done penalty and left to the env to end
    crashed = blind.step(demo_frames[0], np.zeros(2), demo_frames[1], True)
    assert crashed.reward == -10.0 and not crashed.done
    with pytest.raises(ValueError, match="alive_bonus must be finite"):
        survival.BlindSurvivalReward(float("inf"))


def test_blind_factory_ignores_the_demonstration(demo_frames):
    config = VoilaConfig()
    config.reward = sift_config(done_penalty=-7.0)
    built = survival.blind_survival_reward_factory(0.3)(None, config)  # no demo is read while training
    assert isinstance(built, survival.BlindSurvivalReward)
    assert built.alive_bonus == 0.3 and built.done_penalty == -7.0

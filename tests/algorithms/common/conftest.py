"""Fixtures for the shared-core tests: small synthetic frame sets and a tiny stand-in camera env.

The stand-in env lives in tests only: a 2-D point robot in a plane whose "camera" draws coloured
stripes shifted by its position, with ``info["pose"]`` like the real worlds.
"""

import gymnasium
import numpy as np
import pytest
import torch

torch.set_num_threads(1)


def synthetic_frames(n: int, resolution_px: int, seed: int) -> np.ndarray:
    """uint8 [n, R, R, 3]: smooth colour gradients plus one bright rectangle at a random place."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:resolution_px, 0:resolution_px] / resolution_px
    frames = np.empty((n, resolution_px, resolution_px, 3), dtype=np.uint8)
    for i in range(n):
        c = rng.uniform(0, 1, size=(3, 3))
        img = c[:, 0] + c[:, 1] * xx[..., None] + c[:, 2] * yy[..., None]
        x0, y0 = rng.integers(0, resolution_px // 2, size=2)
        img[y0 : y0 + resolution_px // 4, x0 : x0 + resolution_px // 4] = 1.0
        frames[i] = (np.clip(img / img.max(), 0, 1) * 255).astype(np.uint8)
    return frames


class StandInCameraEnv(gymnasium.Env):
    """Point robot, action = (turn, speed) in [-1, 1]; obs = uint8 [R, R, 3] view; pose in info.

    Terminates when |y| > 2 m (off the "road"), truncates after ``max_steps``. ``lidar=True`` gives a
    Dict(image, lidar) observation with a 8-beam fake scan of the distance to the road edges.
    """

    def __init__(self, rig="car", resolution=32, lidar=False, max_steps=30, reward_resolution=None):
        self.rig = rig
        self.resolution = resolution
        self.reward_resolution = reward_resolution
        self.lidar = lidar
        self.max_steps = max_steps
        image = gymnasium.spaces.Box(0, 255, (resolution, resolution, 3), np.uint8)
        if lidar:
            self.observation_space = gymnasium.spaces.Dict(
                {"image": image, "lidar": gymnasium.spaces.Box(0.0, 5.0, (8,), np.float32)}
            )
        else:
            self.observation_space = image
        self.action_space = gymnasium.spaces.Box(-1, 1, (2,), np.float32)

    def _frame(self):
        r = self.resolution
        xx = np.arange(r)
        stripes = (np.sin(xx / 3.0 + self.pose[0] * 2.0 + self.pose[2] * 5.0) + 1) * 100
        img = np.zeros((r, r, 3), np.uint8)
        img[..., 0] = stripes[None, :]
        img[..., 1] = np.clip(128 + self.pose[1] * 60, 0, 255)
        img[r // 2 :, :, 2] = 200
        return img

    def _obs(self):
        frame = self._frame()
        if not self.lidar:
            return frame
        angles = np.linspace(-np.pi, np.pi, 8, endpoint=False) + self.pose[2]
        with np.errstate(divide="ignore"):
            dist = np.where(np.sin(angles) > 0, (2 - self.pose[1]) / np.sin(angles), (-2 - self.pose[1]) / np.sin(angles))
        scan = np.clip(np.nan_to_num(dist, posinf=5.0), 0, 5.0).astype(np.float32)
        return {"image": frame, "lidar": scan}

    def _info(self):
        info = {"pose": self.pose.copy(), "collision": bool(abs(self.pose[1]) > 2.0), "speed_mps": 1.0}
        if self.reward_resolution is not None and self.reward_resolution != self.resolution:
            info["reward_frame"] = np.zeros((self.reward_resolution, self.reward_resolution, 3), np.uint8) + self._frame()[0, 0]
        return info

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.pose = np.array([0.0, self.np_random.uniform(-0.5, 0.5), self.np_random.uniform(-0.2, 0.2)])
        self.t = 0
        return self._obs(), self._info()

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64), -1, 1)
        self.pose[2] += 0.2 * a[0]
        speed = 0.5 + 0.25 * a[1]
        self.pose[0] += speed * np.cos(self.pose[2])
        self.pose[1] += speed * np.sin(self.pose[2])
        self.t += 1
        info = self._info()
        terminated = info["collision"]
        truncated = self.t >= self.max_steps
        return self._obs(), float(-abs(self.pose[1])), terminated, truncated, info


STANDIN_ID = "voila-test/StandIn-v0"
if STANDIN_ID not in gymnasium.registry:
    gymnasium.register(STANDIN_ID, entry_point=StandInCameraEnv, max_episode_steps=40)


class RecordingReward:
    """A RewardFunction stand-in: reward = mean green level of frame_t1 / 255; done when it is > 0.95."""

    def __init__(self):
        self.calls = []

    def reset(self, frame):
        self.calls.append(("reset", frame.shape))

    def step(self, frame_t, action, frame_t1, done):
        from algorithms.common.reward_api import RewardOutput

        self.calls.append(("step", frame_t.shape, frame_t1.shape, bool(done)))
        g = float(frame_t1[..., 1].mean()) / 255.0
        return RewardOutput(g, {"green": g, "steer": float(abs(action[0]))}, done=g > 0.95)


@pytest.fixture
def frames32():
    return synthetic_frames(64, 32, seed=0)


@pytest.fixture
def standin_env():
    return StandInCameraEnv()

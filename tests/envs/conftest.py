import gymnasium
import pytest

import envs  # noqa: F401  (registers every world)


@pytest.fixture
def road_env():
    """Track 1 with the car rig at a small resolution (fast)."""
    env = gymnasium.make("voila/Road-01-v0", rig="car", resolution=32)
    yield env
    env.close()

"""Fixtures shared by the reward tests: a synthetic demonstration sliding over one texture, and a frame of
another texture (unrelated to every demo frame)."""

import pytest

from tests.algorithms.voila.synthetic import sliding_frames, textured_strip


@pytest.fixture(scope="module")
def demo_frames():
    """uint8 [15, 96, 96, 3]: a camera sliding 16 px per frame along a seeded texture."""
    return sliding_frames(textured_strip(seed=7), 15, step_px=16, size_px=96)


@pytest.fixture(scope="module")
def unrelated_frame():
    """uint8 [96, 96, 3] from another texture."""
    return sliding_frames(textured_strip(seed=1234), 1, step_px=1, size_px=96, start_px=500)[0]

"""Encoder quality without RL: the ridge probes and their R^2, the pose targets, the flat columns."""

import math

import numpy as np
import pytest

from benchmarks.encoder_quality import (
    POSE_TARGETS,
    QUALITY_COLUMNS,
    ProbeFrames,
    ProbeRecipe,
    collect_probe_frames,
    probe_r2,
    quality_columns,
    ridge_r2,
)


def test_ridge_r2_is_one_for_a_linear_target_and_not_above_zero_for_noise():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 6))
    y = np.stack([x @ np.arange(1.0, 7.0), rng.normal(size=400)], axis=1)
    r2 = ridge_r2(x[:200], y[:200], x[200:], y[200:], alpha=1e-6)
    assert r2[0] == pytest.approx(1.0, abs=1e-6)
    assert r2[1] < 0.05  # a target the inputs do not hold is not predicted
    # a constant input column is dropped, not divided by zero
    x[:, 2] = 5.0
    assert np.isfinite(ridge_r2(x[:200], y[:200], x[200:], y[200:])).all()


def test_probes_read_a_target_from_the_latent_and_the_stacked_input():
    rng = np.random.default_rng(1)
    n = 240
    targets = rng.normal(size=(n, 3))
    latents = np.concatenate([targets @ rng.normal(size=(3, 5)), rng.normal(size=(n, 3))], axis=1)
    episode = np.repeat(np.arange(24), 10)
    previous = np.where(np.arange(n) % 10 == 0, np.arange(n), np.arange(n) - 1)
    data = ProbeFrames(np.zeros((n, 2, 2, 3), np.uint8), targets, np.zeros((n, 2), np.float32), episode, previous)
    r2 = probe_r2(latents, data)
    assert set(r2) == {"latent", "stacked"} and set(r2["latent"]) == set(POSE_TARGETS)
    assert min(r2["latent"].values()) > 0.95 and min(r2["stacked"].values()) > 0.95


def test_quality_columns_flatten_a_record_and_leave_nan_where_none():
    record = {"train": {"reconstruction_mse": 0.01, "probe_r2": {"latent": {"lateral_m": 0.5}}}}
    cols = quality_columns(record)
    assert tuple(cols) == QUALITY_COLUMNS
    assert cols["recon_mse_train"] == 0.01 and cols["r2_latent_lateral_m_train"] == 0.5
    assert math.isnan(cols["recon_mse_heldout"]) and math.isnan(cols["r2_stacked_speed_mps_train"])
    assert all(math.isnan(v) for v in quality_columns(None).values())


def test_probe_frames_carry_the_cars_pose_relative_to_the_route():
    data = collect_probe_frames(["voila/Road-01-v0"], "car", 32, seed=0, recipe=ProbeRecipe(frames_per_world=24))
    assert data.frames.shape == (24, 32, 32, 3) and data.targets.shape == (24, 3)
    starts = data.previous == np.arange(24)
    assert starts[0] and np.all(data.actions[starts] == 0)  # no action before a reset
    assert np.all(data.previous[~starts] == np.flatnonzero(~starts) - 1)
    lateral, heading, speed = data.targets.T
    assert np.all(np.abs(lateral) < 6) and np.all(np.abs(heading) < math.pi) and np.all(speed >= 0)
    again = collect_probe_frames(["voila/Road-01-v0"], "car", 32, seed=0, recipe=ProbeRecipe(frames_per_world=24))
    np.testing.assert_array_equal(again.frames, data.frames)  # seeded: the same frames every time

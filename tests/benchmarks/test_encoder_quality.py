"""Encoder quality without RL: the ridge probes and their R^2, the pose targets, the flat columns."""

import math

import numpy as np
import pytest

from benchmarks.diagnostics.encoder_quality import (
    ProbeFrames,
    ProbeRecipe,
    collect_probe_frames,
    probe_r2,
    ridge_r2,
)
from benchmarks.experiment.encoders import POSE_TARGETS, QUALITY_COLUMNS, quality_columns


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


def _spec(seed: int, r2: float) -> dict:
    quality = {"heldout": {"probe_r2": {"stacked": {"lateral_m": r2}, "latent": {"lateral_m": 0.9}}}}
    return {"seed": seed, "key": f"rae-{seed}", "sha256": f"{seed:064d}", "quality": quality}


def test_the_gate_redraws_until_a_draw_holds_the_lateral_offset_and_records_every_try():
    from benchmarks.diagnostics.encoder_quality import gated_draw

    r2_by_seed = {0: 0.15, 1000: 0.39, 2000: 0.68, 3000: 0.9}
    drawn, said = [], []

    def draw(seed):
        drawn.append(seed)
        return _spec(seed, r2_by_seed[seed])

    spec = gated_draw(draw, 0, min_r2=0.5, tries=4, say=said.append)
    assert drawn == [0, 1000, 2000]  # stops at the first draw that passes
    assert spec["seed"] == 2000 and spec["key"] == "rae-2000"
    assert spec["gate"]["passed"] and [t["seed"] for t in spec["gate"]["tried"]] == [0, 1000, 2000]
    assert [round(t["r2"], 2) for t in spec["gate"]["tried"]] == [0.15, 0.39, 0.68]
    assert said[0] == ("RAE draw 0: held-out lateral R^2 0.15 < 0.50 (encoder_gate_min_r2); redrawing with "
                       "seed 1000") and len(said) == 2


def test_a_gate_no_draw_passes_uses_the_best_draw_and_says_so():
    from benchmarks.diagnostics.encoder_quality import gated_draw

    said = []
    spec = gated_draw(lambda s: _spec(s, {5: 0.2, 1005: float("nan"), 2005: 0.3}[s]), 5, 0.5, 3, said.append)
    assert spec["seed"] == 2005 and not spec["gate"]["passed"]  # a draw not measured (NaN) never wins
    assert said[-1].endswith("no tries left: using the best draw tried")


def test_a_few_probe_frames_still_split_into_episodes_for_both_halves():
    assert ProbeRecipe.for_frames(300) == ProbeRecipe(frames_per_world=300)  # the measured draws' recipe
    assert ProbeRecipe.for_frames(20).max_episode_steps == 5


def test_the_gate_needs_the_probes_and_a_threshold_below_one():
    from benchmarks.experiment.config import ExperimentConfig
    from core.config import ConfigError

    assert ExperimentConfig().content_hash() == ExperimentConfig(encoder_gate_tries=3).content_hash()  # old hashes
    with pytest.raises(ConfigError, match="encoder_gate_min_r2 needs the probes: set encoder_probe_frames"):
        ExperimentConfig().override("encoder_gate_min_r2", "0.5")
    probed = ExperimentConfig()
    probed.override("encoder_probe_frames", "300")
    with pytest.raises(ConfigError, match=r"encoder_gate_min_r2 must be in \[0, 1\)"):
        probed.override("encoder_gate_min_r2", "1.5")
    probed, gated = ExperimentConfig(), ExperimentConfig()
    for config in (probed, gated):
        config.override("encoder_probe_frames", "300")
    gated.override("encoder_gate_min_r2", "0.5")
    assert gated.content_hash() != probed.content_hash() and gated.encoder_gate_min_r2 == 0.5


@pytest.mark.long  # trains two small road encoders and probes both
def test_the_driver_gates_real_draws_and_carries_only_the_one_its_cells_use(tmp_path):
    from benchmarks.experiment.profiles import resolve_config
    from benchmarks.experiment.store import Layout
    from benchmarks.experiment.suites import get_suite
    from benchmarks.runner.driver import shared_encoder_spec

    config = resolve_config("smoke", {"encoder_gate_min_r2": "0.999", "encoder_gate_tries": "2"})
    layout = Layout(tmp_path / "smoke" / "smoke")
    said = []
    spec = shared_encoder_spec(get_suite("smoke"), config, False, said.append, rae_seed=0, layout=layout)
    tried = spec["gate"]["tried"]
    assert [t["seed"] for t in tried] == [0, 1000] and not spec["gate"]["passed"]  # no draw explains 99.9%
    assert all(np.isfinite(t["r2"]) for t in tried)  # even 20 probe frames per world give an R^2
    assert spec["sha256"] == max(tried, key=lambda t: t["r2"])["sha256"]
    assert len({t["sha256"] for t in tried}) == 2 and spec["sha256"] in {t["sha256"] for t in tried}
    assert any("redrawing with seed 1000" in line for line in said)
    assert sorted(p.name for p in (layout.root / "encoders").iterdir()) == [spec["key"]]

"""A cell loads exactly the driver's RAE from its cache (never trains its own) and says which one."""

import numpy as np
import pytest

from algorithms.common.rae import RAEConfig, load_or_train_rae
from benchmarks.experiment.profiles import resolve_config
from benchmarks.experiment.store import file_sha256
from benchmarks.runner.context import CellContext, SharedArtifactError

TINY = dict(resolution_px=16, latent_dim=4, n_frames=8, batch_size=4, train_steps=2)


def _frames(seed: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 255, (8, 16, 16, 3), dtype=np.uint8)


@pytest.fixture
def driver(tmp_path, monkeypatch):
    """The driver's cache with one tiny RAE, and the spec the driver hands its cells."""
    monkeypatch.setenv("VOILA_CACHE", str(tmp_path / "driver"))
    config = RAEConfig.cpu(**TINY)
    encoder = load_or_train_rae(["voila/Road-01-v0"], "car", config, seed=0, frames=_frames(0), progress=False)
    spec = {"world_ids": ["voila/Road-01-v0"], "rig": "car", "seed": 0, "key": encoder.path.name,
            "sha256": file_sha256(encoder.path / "model.pt"), "cache_root": str(tmp_path / "driver")}
    exp = resolve_config("smoke")
    for key, value in TINY.items():
        setattr(exp.rae, key, value)
    exp.rae.arch = config.arch
    ctx = CellContext("s", "smoke", "voila", "matched", 0, exp, ("voila/Road-01-v0",), ("voila/Road-01-v0",),
                      {}, {}, {}, {}, encoder_spec=spec)
    return ctx, encoder, tmp_path


def test_cell_loads_the_drivers_rae_and_records_it(driver):
    ctx, encoder, _ = driver
    loaded = ctx.load_encoder()
    frames = _frames(3)
    np.testing.assert_array_equal(loaded.encode(frames), encoder.encode(frames))
    assert ctx.rae_used == {"key": encoder.path.name, "sha256": ctx.encoder_spec["sha256"],
                            "folder": str(encoder.path), "seed": ctx.encoder_spec["seed"]}


def test_worker_without_the_drivers_cache_fails_instead_of_training(driver, monkeypatch):
    ctx, _, tmp_path = driver
    monkeypatch.setenv("VOILA_CACHE", str(tmp_path / "worker-home"))
    with pytest.raises(SharedArtifactError, match="not in this worker's cache") as info:
        ctx.load_encoder()
    assert str(tmp_path / "driver") in str(info.value)  # names the driver's cache
    assert not (tmp_path / "worker-home" / "rae").exists()  # and trained nothing


def test_other_weights_under_the_same_key_are_refused(driver):
    ctx, encoder, _ = driver
    other = load_or_train_rae(["voila/Road-01-v0"], "car", RAEConfig.cpu(**TINY), seed=1, frames=_frames(1),
                              progress=False)
    (encoder.path / "model.pt").write_bytes((other.path / "model.pt").read_bytes())  # e.g. retrained elsewhere
    with pytest.raises(SharedArtifactError, match="is not the driver's"):
        ctx.load_encoder()
    assert ctx.rae_used == {}

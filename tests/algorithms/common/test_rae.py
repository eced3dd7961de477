"""RAE: learning, freezing, caching (synthetic frames; no envs needed)."""

import json

import numpy as np
import pytest
import torch

from algorithms.common.rae import FrozenEncoder, RAEConfig, load_or_train_rae, reconstruction_loss, train_rae
from core.config import ConfigError
from tests.algorithms.common.conftest import synthetic_frames


def tiny_config(**changes):
    base = dict(arch="small_conv", resolution_px=32, latent_dim=8, n_frames=64, train_steps=60, batch_size=16,
                device="cpu")
    base.update(changes)
    return RAEConfig(**base)


@pytest.mark.long  # trains an RAE
def test_reconstruction_loss_drops(frames32):
    config = tiny_config(train_steps=120)
    torch.manual_seed(0)
    from algorithms.common import rae_nets

    enc0, dec0 = rae_nets.build(config.arch, config.resolution_px, config.latent_dim)
    before = reconstruction_loss(enc0, dec0, frames32)
    enc, dec, losses = train_rae(frames32, config, seed=0, progress=False)
    after = reconstruction_loss(enc, dec, frames32)
    assert after < 0.5 * before, (before, after)
    assert np.mean(losses[-10:]) < np.mean(losses[:10])


def test_encoder_is_frozen_and_deterministic(frames32, tmp_path):
    enc = load_or_train_rae(["w"], "car", tiny_config(train_steps=5), seed=0, cache_dir=tmp_path,
                            frames=frames32, progress=False)
    assert all(not p.requires_grad for p in enc.module.parameters())
    assert not enc.module.training
    z1 = enc.encode(frames32[:5])
    z2 = enc.encode(frames32[:5])
    assert z1.shape == (5, 8) and z1.dtype == np.float32
    np.testing.assert_array_equal(z1, z2)
    # the per-step fast path agrees with the batch path
    np.testing.assert_allclose(enc.encode_one(frames32[3]), z1[3], rtol=1e-5, atol=1e-5)
    # frames of another size are resized, not rejected
    assert enc.encode(synthetic_frames(2, 64, seed=1)).shape == (2, 8)


def test_cache_reuse_and_retrain(frames32, tmp_path):
    config = tiny_config(train_steps=5)
    a = load_or_train_rae(["w"], "car", config, seed=0, cache_dir=tmp_path, frames=frames32, progress=False)
    dirs = sorted(p for p in (tmp_path / "rae").iterdir())
    assert len(dirs) == 1
    for name in ("model.pt", "config.json", "meta.json", "reconstructions.png"):
        assert (dirs[0] / name).stat().st_size > 0
    assert RAEConfig.from_dict(json.loads((dirs[0] / "config.json").read_text())) == config
    mtime = (dirs[0] / "model.pt").stat().st_mtime_ns
    b = load_or_train_rae(["w"], "car", tiny_config(train_steps=5), seed=0, cache_dir=tmp_path, frames=frames32,
                          progress=False)
    assert (dirs[0] / "model.pt").stat().st_mtime_ns == mtime  # reused, not rewritten
    np.testing.assert_array_equal(a.encode(frames32[:4]), b.encode(frames32[:4]))
    # a different config, seed or data each trains a new model
    load_or_train_rae(["w"], "car", tiny_config(train_steps=6), seed=0, cache_dir=tmp_path, frames=frames32,
                      progress=False)
    load_or_train_rae(["w"], "car", config, seed=1, cache_dir=tmp_path, frames=frames32, progress=False)
    load_or_train_rae(["w"], "car", config, seed=0, cache_dir=tmp_path, frames=frames32[::-1].copy(), progress=False)
    assert len([p for p in (tmp_path / "rae").iterdir() if not p.name.startswith(".")]) == 4


def test_pickle_roundtrip(frames32, tmp_path):
    import pickle

    enc = load_or_train_rae(["w"], "car", tiny_config(train_steps=3), seed=0, cache_dir=tmp_path, frames=frames32,
                            progress=False)
    clone = pickle.loads(pickle.dumps(enc))
    assert isinstance(clone, FrozenEncoder)
    np.testing.assert_allclose(clone.encode(frames32[:3]), enc.encode(frames32[:3]), atol=1e-6)


def test_resnet18_shapes():
    config = RAEConfig(arch="resnet18", resolution_px=64, latent_dim=16, n_frames=8, batch_size=4, train_steps=1,
                       device="cpu")
    enc, _, losses = train_rae(synthetic_frames(8, 64, seed=0), config, seed=0, progress=False)
    assert np.isfinite(losses[0])
    assert FrozenEncoder(enc, config).encode(synthetic_frames(3, 64, seed=1)).shape == (3, 16)


@pytest.mark.parametrize(
    "changes, needle",
    [({"arch": "vgg"}, "rae.arch"), ({"resolution_px": 40}, "rae.resolution_px"), ({"latent_dim": 0}, "latent_dim"),
     ({"render_px": 16}, "rae.render_px"), ({"render_px": 64.0}, "rae.render_px")],
)
def test_bad_config_is_named(changes, needle):
    with pytest.raises(ConfigError, match=needle):
        tiny_config(**changes)


def test_bad_frames_are_named(tmp_path):
    with pytest.raises(ValueError, match="uint8 frames"):
        load_or_train_rae(["w"], "car", tiny_config(), seed=0, cache_dir=tmp_path,
                          frames=np.zeros((4, 32, 32), np.float32))


@pytest.mark.long  # trains an RAE
def test_training_ignores_the_callers_thread_count():
    """The RAE trains on its own fixed thread count, so a 2-core and an 8-core machine train the same weights.

    Without it this fails: on the 2-core CI machine these settings give different losses at 1 and 2 threads
    (checked with ``torch_threads=1`` vs ``2`` in the config when this test was written)."""
    frames = synthetic_frames(64, 64, seed=3)
    config = tiny_config(resolution_px=64, train_steps=15, batch_size=32)
    before = torch.get_num_threads()
    try:
        runs = []
        for caller_threads in (1, 2):
            torch.set_num_threads(caller_threads)
            runs.append(train_rae(frames, config, seed=0, progress=False)[2])
            assert torch.get_num_threads() == caller_threads  # the caller's setting is restored
    finally:
        torch.set_num_threads(before)
    assert runs[0] == runs[1]



@pytest.mark.parametrize("damage", ["truncate", "flip", "meta"])
def test_a_damaged_cached_rae_is_named_moved_aside_and_retrained(frames32, tmp_path, damage):
    config = tiny_config(train_steps=5)
    first = load_or_train_rae(["w"], "car", config, seed=0, cache_dir=tmp_path, frames=frames32, progress=False)
    z = first.encode(frames32[:4])
    folder = first.path
    if damage == "truncate":
        (folder / "model.pt").write_bytes((folder / "model.pt").read_bytes()[:1000])
    elif damage == "flip":  # still loads, but is not the weights that were trained
        data = bytearray((folder / "model.pt").read_bytes())
        data[-2000] ^= 0xFF
        (folder / "model.pt").write_bytes(bytes(data))
    else:
        (folder / "meta.json").write_text('{"key": "trunc')
    lines = []
    again = load_or_train_rae(["w"], "car", config, seed=0, cache_dir=tmp_path, frames=frames32, progress=False,
                              say=lines.append)
    (line,) = lines
    assert "\n" not in line and str(folder) in line and "damaged" in line and "retrained" in line
    np.testing.assert_array_equal(again.encode(frames32[:4]), z)  # the same seeded training, rebuilt
    (kept,) = (tmp_path / "rae" / ".corrupt").iterdir()
    assert kept.name.startswith(folder.name)


def test_render_px_keys_a_new_encoder_only_when_set():
    from algorithms.common.rae import rae_cache_key

    # the option did not exist when the committed encoders were trained: unset, their keys are unchanged
    assert "render_px" not in tiny_config().hash_dict()
    before = {k: v for k, v in tiny_config().to_dict().items() if k != "render_px"}
    assert rae_cache_key(["w"], "car", tiny_config(), 0) == rae_cache_key(["w"], "car", RAEConfig.from_dict(before), 0)
    assert rae_cache_key(["w"], "car", tiny_config(render_px=64), 0) != rae_cache_key(["w"], "car", tiny_config(), 0)

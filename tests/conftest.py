"""Shared pytest set-up: a per-session cache so tests never touch the user's ~/.cache."""

import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def _isolated_cache(tmp_path_factory):
    """Point VOILA_CACHE at a session temp dir unless the caller chose one (CI may pre-warm it)."""
    if "VOILA_CACHE" not in os.environ:
        os.environ["VOILA_CACHE"] = str(tmp_path_factory.mktemp("voila-cache"))
    yield


@pytest.fixture(scope="session")
def tiny_road_encoder():
    """A 32 px, 8-d RAE trained for 5 steps on Road-01 frames: real plumbing, no learning (shared by the
    VOILA resume and GAIfO road tests, trained once per session)."""
    from algorithms.common.rae import RAEConfig, collect_frames, load_or_train_rae

    config = RAEConfig.cpu(resolution_px=32, latent_dim=8, n_frames=32, train_steps=5, batch_size=16, device="cpu")
    frames = collect_frames(["voila/Road-01-v0"], "car", 32, 32, seed=0, rollout_max_steps=16)
    return load_or_train_rae(["voila/Road-01-v0"], "car", config, seed=0, frames=frames, progress=False)

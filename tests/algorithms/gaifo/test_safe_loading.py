"""GAIfO's read-back files are plain data: a payload planted in ``best/model.zip`` never runs (the helpers
and the payload are those of tests/algorithms/common/test_no_code_from_results.py)."""

import pytest
import torch
from stable_baselines3 import PPO

from algorithms.common.checkpoints import CheckpointError, read_plain
from algorithms.gaifo.config import GaifoConfig
from algorithms.gaifo.train import expert_transitions, train_gaifo_on_envs
from tests.algorithms.common.payloads import assert_refused, live, plant_zip
from tests.algorithms.gaifo.gaifo_standin import LATENT, LatentLineEnv, expert_latents


@pytest.fixture
def marker(tmp_path):
    return tmp_path / "PWNED"


def _gaifo_config(**changes) -> GaifoConfig:
    base = dict(total_steps=256, n_envs=2, n_steps=64, batch_size=64, n_epochs=2, net_arch=(32, 32),
                disc_net_arch=(32,), disc_batch_size=32, disc_updates_per_round=3, checkpoint_every_steps=128)
    return GaifoConfig(**(base | changes))


def test_gaifo_best_model_and_discriminator_files(tmp_path, marker):
    torch.set_num_threads(1)
    expert = expert_transitions([expert_latents()])
    envs = [lambda: LatentLineEnv(max_steps=20) for _ in range(2)]
    _, meta = train_gaifo_on_envs(_gaifo_config(), envs, expert, LATENT, tmp_path, seed=1, progress=False)
    assert meta["selected"] == "best"
    for stem in ("best", "final"):  # the discriminator files are plain tensors: readable without unpickling
        assert "net" in read_plain(tmp_path / stem / "model.disc.pt")["disc"]
    # a rerun with its budget already reached reads best/model.zip back: plant it there
    best = tmp_path / "best" / "model.zip"
    plant_zip(best, marker)
    live(marker, lambda: PPO.load(best, device="cpu"))
    with pytest.raises(CheckpointError) as err:
        train_gaifo_on_envs(_gaifo_config(), envs, expert, LATENT, tmp_path, seed=1, progress=False)
    assert_refused(err, best)
    assert not marker.exists()

"""Nothing the harness reads back from a results folder or cache can run code.

Each test plants a payload (a pickle whose ``__reduce__`` creates a marker file) where a loader reads,
shows that the unsafe way of reading it (``pickle``/``torch.load(weights_only=False)``/``SAC.load``)
would run it (so the payload is live), and that the harness's loader either refuses with one line naming
the file, or never reads the planted part; the marker never appears from the harness's loader.
"""

import base64
import json
import shutil
import zipfile

import cloudpickle
import numpy as np
import pytest
import torch
from stable_baselines3 import SAC

from algorithms.common.checkpoints import (
    CheckpointError,
    ResumableCheckpointCallback,
    configure_logger,
    latest_checkpoint,
    load_checkpoint,
    load_weights,
)
from tests.algorithms.common.payloads import (
    Payload,
    assert_refused,
    live,
    plant_zip,
    rewrite_zip,
    torch_bytes,
)
from tests.algorithms.common.test_checkpoints import make_env, tiny_sac


@pytest.fixture
def marker(tmp_path):
    path = tmp_path / "PWNED"
    yield path
    assert not path.exists() or path.stat().st_size == 0  # only ever created empty by the payload


@pytest.fixture
def checkpointed(tmp_path):
    """A tiny SAC run with one complete checkpoint; returns the checkpoint."""
    model = tiny_sac(make_env())
    model.set_logger(configure_logger(tmp_path / "log", tensorboard=False))
    model.learn(40, callback=ResumableCheckpointCallback(tmp_path / "ckpt", every_steps=15))
    ckpt = latest_checkpoint(tmp_path / "ckpt")
    assert ckpt is not None
    return ckpt


def test_planted_extra_state_is_refused(checkpointed, marker):
    torch.save({"format": 2, "rng": Payload(marker)}, checkpointed.extra_path)
    live(marker, lambda: torch.load(checkpointed.extra_path, weights_only=False))
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(checkpointed, tiny_sac(make_env()))
    assert_refused(err, checkpointed.extra_path)
    assert not marker.exists()


def test_planted_replay_buffer_is_refused(checkpointed, marker):
    np.savez(checkpointed.replay_buffer_path, pos=np.int64(3), full=np.bool_(False),
             observations=np.array([Payload(marker)], dtype=object))
    live(marker, lambda: np.load(checkpointed.replay_buffer_path, allow_pickle=True)["observations"])
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(checkpointed, tiny_sac(make_env()))
    assert_refused(err, checkpointed.replay_buffer_path)
    assert not marker.exists()


def test_planted_model_tensors_are_refused(checkpointed, marker):
    rewrite_zip(checkpointed.model_path, {"policy.pth": torch_bytes({"w": Payload(marker)})})
    with zipfile.ZipFile(checkpointed.model_path) as archive:
        live(marker, lambda: torch.load(archive.open("policy.pth"), weights_only=False))
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(checkpointed, tiny_sac(make_env()))
    assert_refused(err, checkpointed.model_path)
    with pytest.raises(CheckpointError) as err:
        load_weights(tiny_sac(make_env()), checkpointed.model_path)
    assert_refused(err, checkpointed.model_path)
    assert not marker.exists()


def test_planted_model_data_is_never_unpickled(checkpointed, marker):
    """SB3's zip ``data`` entry carries cloudpickled objects; the harness never decodes them."""
    with zipfile.ZipFile(checkpointed.model_path) as archive:
        data = json.loads(archive.read("data").decode())
    blob = base64.b64encode(cloudpickle.dumps(Payload(marker))).decode()
    for key in ("observation_space", "action_space", "lr_schedule", "_last_obs"):
        data[key] = {":type:": "<class 'object'>", ":serialized:": blob}
    rewrite_zip(checkpointed.model_path, {"data": json.dumps(data).encode()})
    live(marker, lambda: SAC.load(checkpointed.model_path, device="cpu"))
    model = tiny_sac(make_env())
    load_checkpoint(checkpointed, model)  # the tensors are genuine: loads, and the payload never runs
    assert model.num_timesteps == checkpointed.steps
    load_weights(tiny_sac(make_env()), checkpointed.model_path)
    assert not marker.exists()


def test_extra_state_must_be_plain_data(tmp_path):
    model = tiny_sac(make_env())
    model.set_logger(configure_logger(tmp_path / "log", tensorboard=False))
    callback = ResumableCheckpointCallback(tmp_path / "ckpt", every_steps=15,
                                           extra_state=lambda: {"disc": {"rng": np.zeros(3)}})
    with pytest.raises(TypeError, match=r"checkpoint\['extra'\]\['disc'\]\['rng'\]: ndarray is not plain data"):
        model.learn(40, callback=callback)


def test_planted_voila_final_model_is_refused(tmp_path, marker):
    """train_voila on a folder with a finished final/model.zip reloads it: plant that (lidar policy, no encoder)."""
    from algorithms.voila.config import VoilaConfig
    from algorithms.voila.train import train_voila
    from envs.demos import cached_demo

    final = tmp_path / "run" / "final" / "model.zip"
    final.parent.mkdir(parents=True)
    planted = tiny_sac(make_env())
    planted.num_timesteps = 10  # a finished run of the budget below: the trainer reloads it
    planted.save(final)
    plant_zip(final, marker)
    live(marker, lambda: SAC.load(final, device="cpu"))
    demo = cached_demo("voila/Hallway-v0", "robot", resolution=64, seed=0)
    config = VoilaConfig(policy_input="lidar", total_steps=10, net_arch=(16, 16), device="cpu")
    config.override("reward.resolution_px", 64)
    # even a planted file the run's ledger vouches for (a forged written.json) is only read as tensors
    from algorithms.common.ledger import WrittenFiles

    WrittenFiles(tmp_path / "run").add([final])
    with pytest.raises(CheckpointError) as err:
        train_voila(config, ["voila/Hallway-v0"], [demo], None, tmp_path / "run", seed=0, progress=False)
    assert_refused(err, final)
    assert not marker.exists()
    # without the forged record it is never read at all: set aside, and the run trains its own
    (tmp_path / "run" / "written.json").unlink()
    trained = train_voila(config, ["voila/Hallway-v0"], [demo], None, tmp_path / "run", seed=0, progress=False)
    assert trained.meta["resumed_from"] is None and not marker.exists()
    assert list((tmp_path / "run" / ".unverified").rglob("model.zip"))


def test_planted_rae_weights_are_refused(tmp_path, marker):
    from algorithms.common.rae import FrozenEncoder, RAEConfig

    folder = tmp_path / "rae" / "somekey"
    folder.mkdir(parents=True)
    (folder / "config.json").write_text(json.dumps(RAEConfig.cpu(resolution_px=32, latent_dim=4).to_dict()))
    torch.save({"encoder": Payload(marker)}, folder / "model.pt")
    live(marker, lambda: torch.load(folder / "model.pt", weights_only=False))
    with pytest.raises(RuntimeError) as err:
        FrozenEncoder.load(folder, device="cpu")
    assert_refused(err, folder / "model.pt")
    assert not marker.exists()
    shutil.rmtree(folder)

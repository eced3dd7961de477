"""The shared run lifecycle (algorithms.common.trainer): a minimal third learner, the meta schema, device checks."""

import dataclasses
import json

import gymnasium
import pytest
import torch

from algorithms.common.trainer import META_KEYS, Trainer, resolve_device
from algorithms.gaifo.config import GaifoConfig
from algorithms.voila.config import VoilaConfig
from core.config import Config, ConfigError, require_device


@dataclasses.dataclass
class _PendulumConfig(Config):
    total_steps: int = 64
    checkpoint_every_steps: int = 32
    device: str = "cpu"


class _PpoOnPendulum(Trainer):
    """A learner is its env factories and its SB3 model; the lifecycle does the rest."""

    checkpoint_prefix = "ppo"

    def env_fns(self):
        return [lambda: gymnasium.make("Pendulum-v1", max_episode_steps=20)]

    def build_model(self, venv, device):
        from stable_baselines3 import PPO

        return PPO("MlpPolicy", venv, n_steps=32, batch_size=32, n_epochs=1, policy_kwargs={"net_arch": [8]},
                   seed=self.seed, device=device)


def test_a_minimal_learner_gets_the_run_folder_meta_and_resume(tmp_path):
    torch.set_num_threads(1)
    model, meta = _PpoOnPendulum(_PendulumConfig(), tmp_path, seed=0, progress=False).run()
    assert set(META_KEYS) <= set(meta) and meta["algorithm"] == "ppo" and meta["total_steps"] == 64
    assert meta["resumed_from"] is None and meta["resumed_from_step"] == 0 and meta["device"] == "cpu"
    assert meta["steps_per_s"] > 0 and meta["selected"] == "final" and meta["torch_threads"] == 1
    assert json.loads((tmp_path / "meta.json").read_text())["total_steps"] == 64
    for name in ("config.json", "selection.json", "final/model.zip", "logs/progress.csv", "logs/episodes.csv"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert sorted(p.name for p in (tmp_path / "checkpoints").glob("*.zip")) == ["ppo_32_steps.zip"]
    weights = {k: v.clone() for k, v in model.policy.state_dict().items()}

    # finished: the rerun reloads final/ and trains nothing; a larger budget resumes from the newest checkpoint
    again, meta2 = _PpoOnPendulum(_PendulumConfig(), tmp_path, seed=0, progress=False).run()
    assert meta2["resumed_from"] == str(tmp_path / "final" / "model.zip") and meta2["resumed_from_step"] == 64
    assert meta2["steps_per_s"] is None
    assert all(torch.equal(weights[k], v) for k, v in again.policy.state_dict().items())
    _, meta3 = _PpoOnPendulum(_PendulumConfig(total_steps=96), tmp_path, seed=0, progress=False).run()
    assert meta3["resumed_from"].endswith("ppo_32_steps.zip") and meta3["total_steps"] == 96


def test_device_is_a_setting_of_both_learners_cpu_by_default(monkeypatch):
    assert VoilaConfig().device == "cpu" and GaifoConfig().device == "cpu"
    for config_cls in (VoilaConfig, GaifoConfig):
        with pytest.raises(ConfigError, match=r"'gpu' is not a torch device; use cpu, cuda, cuda:N or auto"):
            config_cls(device="gpu")
    require_device("x.device", "cuda:1")  # a valid name; whether it exists is checked at training time
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(ConfigError) as err:
        resolve_device("gaifo.device", "cuda")
    assert str(err.value) == "gaifo.device='cuda': torch sees 0 CUDA device(s) here; use --set gaifo.device=cpu"
    assert resolve_device("voila.device", "auto") == "cpu" and resolve_device("voila.device", "cpu") == "cpu"


def test_trainer_clis_refuse_an_absent_cuda_in_one_line(monkeypatch, capsys, tmp_path):
    from algorithms.gaifo.train import main as gaifo_main
    from algorithms.voila.train import main as voila_main

    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert voila_main(["--out", str(tmp_path / "v"), "--set", "device=cuda"]) == 2
    assert gaifo_main(["voila/Road-01-v0", "--demo", "x.mp4", "--out", str(tmp_path / "g"), "--set", "device=cuda"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == ["error: device='cuda': torch sees 0 CUDA device(s) here; use --set device=cpu"] * 2
    assert not (tmp_path / "v").exists() and not (tmp_path / "g").exists()  # refused before anything ran


def test_a_planted_final_model_or_checkpoint_is_not_resumed_from(tmp_path):
    """Only files the run recorded writing are resumed from: a final model copied in from a shorter run
    (its step counter edited or not) is set aside and the run trains again, to the same weights."""
    torch.set_num_threads(1)
    honest, _ = _PpoOnPendulum(_PendulumConfig(), tmp_path / "honest", seed=0, progress=False).run()
    short = tmp_path / "short"
    _PpoOnPendulum(_PendulumConfig(total_steps=32), short, seed=0, progress=False).run()

    planted = tmp_path / "planted"
    (planted / "final").mkdir(parents=True)
    (planted / "final" / "model.zip").write_bytes((short / "final" / "model.zip").read_bytes())
    (planted / "checkpoints").mkdir()
    for f in (tmp_path / "honest" / "checkpoints").iterdir():  # another run's checkpoint at step 32
        (planted / "checkpoints" / f.name).write_bytes(f.read_bytes())
    model, meta = _PpoOnPendulum(_PendulumConfig(), planted, seed=0, progress=False).run()
    assert meta["resumed_from"] is None and meta["resumed_from_step"] == 0  # trained, not reloaded
    moved = sorted(p.relative_to(planted / ".unverified").parts[1:] for p in (planted / ".unverified").rglob("*.zip"))
    assert ("final", "model.zip") in moved and ("checkpoints", "ppo_32_steps.zip") in moved
    assert all(torch.equal(v, honest.policy.state_dict()[k]) for k, v in model.policy.state_dict().items())

    # its own files it does resume from: the finished run reloads, a larger budget continues from its checkpoint
    _, meta2 = _PpoOnPendulum(_PendulumConfig(), planted, seed=0, progress=False).run()
    assert meta2["resumed_from"] == str(planted / "final" / "model.zip")
    _, meta3 = _PpoOnPendulum(_PendulumConfig(total_steps=96), planted, seed=0, progress=False).run()
    assert meta3["resumed_from"] == str(planted / "checkpoints" / "ppo_32_steps.zip")

    # a file of its own edited after it was written is not trusted either
    final = planted / "final" / "model.zip"
    final.write_bytes(final.read_bytes() + b"\0")
    _, meta4 = _PpoOnPendulum(_PendulumConfig(total_steps=96), planted, seed=0, progress=False).run()
    assert meta4["resumed_from"] == str(planted / "checkpoints" / "ppo_64_steps.zip")  # not the edited final

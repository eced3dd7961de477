"""Regularized AutoEncoder: the frozen image representation shared by VOILA and GAIfO.

References: VOILA (Karnan et al., ICRA 2022), Sec. IV-A "Representation Learning": an RAE trained on
frames from random rollouts of the imitator, random-crop and random-affine augmentation, ResNet-18
encoder-decoder at 256 px with a 512-d latent. RAE (Ghosh et al., ICLR 2020, "From Variational to
Deterministic Autoencoders"): a deterministic AE with an L2 penalty on the latent code and weight decay
on the decoder.

    encoder = load_or_train_rae(["voila/Road-01-v0", "voila/Road-02-v0"], "car", RAEConfig.cpu(), seed=0)
    z = encoder.encode(frames)          # uint8 [N, R, R, 3] -> float32 [N, latent_dim]

Weights are cached under ``$VOILA_CACHE/rae/<key>/`` (key over config, seed, worlds, rig and the envs
source, or over the frames themselves when given) with ``config.json``, ``meta.json`` and
``reconstructions.png`` (top row inputs, bottom row reconstructions) beside ``model.pt``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
from tqdm.auto import tqdm

from algorithms.common import rae_nets
from core.cache import cache_root, content_key, file_sha256
from core.config import Config, added_later, require
from core.machine import cpu_description
from core.numerics import kernel_settings

RAE_CODE_VERSION = 1  # bump when training or architecture code changes what a config produces


@dataclasses.dataclass
class RAEConfig(Config):
    """Regularized AutoEncoder settings. Defaults are the paper's (ResNet-18, 256 px, 512-d latent)."""

    arch: str = "resnet18"
    """Network: "small_conv" (4 stride-2 convs; CPU profiles) or "resnet18" (the paper's)."""
    resolution_px: int = 256
    """Square input/reconstruction size [px]; the policy's camera resolution."""
    latent_dim: int = 512
    """Size of the latent code z."""
    n_frames: int = 5000
    """Training frames collected from random-action rollouts of the imitator, spread over the worlds."""
    rollout_max_steps: int = 200
    """Cap on one random rollout [steps], so frames come from many spawns, not one long drive."""
    train_steps: int = 5000
    """Gradient steps."""
    batch_size: int = 64
    """Frames per gradient step."""
    learning_rate: float = 1e-3
    """Adam learning rate."""
    latent_l2: float = 1e-4
    """RAE latent penalty beta: loss += beta * mean_batch(0.5 * ||z||^2)."""
    decoder_weight_decay: float = 1e-7
    """RAE decoder L2 weight decay (Adam weight_decay on decoder parameters only)."""
    crop_pad_fraction: float = 0.0625
    """Random-crop augmentation: pad by this fraction of the side, crop back to resolution_px."""
    affine_degrees: float = 5.0
    """Random-affine augmentation: max rotation [deg]."""
    affine_translate: float = 0.05
    """Random-affine augmentation: max translation as a fraction of the side."""
    affine_scale: float = 0.05
    """Random-affine augmentation: scale drawn from [1 - s, 1 + s]."""
    render_px: int | None = added_later(None)
    """None: the policy frames (what the RAE encodes) are rendered at ``resolution_px``. A size: every policy
    frame is the area resample (cv2.INTER_AREA) of one render at this size, wherever it is made (the RAE's
    frames, training, evaluation, GAIfO's demonstration), so one render per step serves VOILA's reward camera
    too when this is the reward's resolution. It changes what the policy sees: another encoder, another run."""
    device: str = "auto"
    """Torch device: "auto" (CUDA when present, else CPU), "cpu", "cuda", "cuda:1", ..."""
    torch_threads: int = 1
    """CPU threads for training. Fixed rather than torch's default (the machine's core count) because
    float reductions split over a different number of threads sum in another order: the same seed then
    trains different weights on a 2-core and an 8-core machine (measured: 1 vs 2 threads differ from the
    first steps on)."""

    @classmethod
    def cpu(cls, **changes: Any) -> RAEConfig:
        """The CPU-profile preset: small conv net at 64 px with a 50-d latent."""
        base = dict(arch="small_conv", resolution_px=64, latent_dim=50, n_frames=2000, train_steps=1500)
        base.update(changes)
        return cls(**base)

    def validate(self) -> None:
        require(self.arch in rae_nets.ARCHS, f"rae.arch: {self.arch!r} unknown; choose one of {sorted(rae_nets.ARCHS)}")
        factor = 16 if self.arch == "small_conv" else 32
        require(
            self.resolution_px >= factor and self.resolution_px % factor == 0,
            f"rae.resolution_px: arch {self.arch} needs a multiple of {factor}, got {self.resolution_px}",
        )
        require(self.latent_dim >= 1, f"rae.latent_dim: must be >= 1, got {self.latent_dim}")
        require(self.render_px is None or (isinstance(self.render_px, int) and self.resolution_px <= self.render_px <= 1024),
                f"rae.render_px: None (policy frames rendered at resolution_px) or an int from resolution_px "
                f"({self.resolution_px}) to 1024, e.g. the reward's 128; got {self.render_px!r}")
        require(self.n_frames >= self.batch_size >= 2, "rae: need n_frames >= batch_size >= 2")
        require(self.train_steps >= 1, f"rae.train_steps: must be >= 1, got {self.train_steps}")
        require(self.rollout_max_steps >= 1, "rae.rollout_max_steps: must be >= 1")
        require(self.learning_rate > 0, "rae.learning_rate: must be > 0")
        require(self.latent_l2 >= 0 and self.decoder_weight_decay >= 0, "rae: penalties must be >= 0")
        require(0 <= self.crop_pad_fraction < 0.5, "rae.crop_pad_fraction: must be in [0, 0.5)")
        require(self.device == "auto" or self.device.startswith(("cpu", "cuda")), "rae.device: auto|cpu|cuda[:N]")
        require(self.torch_threads >= 1, f"rae.torch_threads: must be >= 1, got {self.torch_threads}")


def resolve_device(name: str = "auto") -> torch.device:
    """``"auto"`` -> CUDA when present, else CPU."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def _to_tensor(frames: np.ndarray, device: torch.device) -> torch.Tensor:
    """uint8 [N, H, W, 3] -> float32 [N, 3, H, W] in [0, 1] on ``device``."""
    return torch.from_numpy(np.ascontiguousarray(frames)).to(device).permute(0, 3, 1, 2).float().div_(255.0)


def _check_frames(frames: np.ndarray, what: str) -> np.ndarray:
    frames = np.asarray(frames)
    if frames.ndim == 3:
        frames = frames[None]
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
        raise ValueError(
            f"{what}: expected uint8 frames [N, H, W, 3], got {frames.dtype} {frames.shape}; "
            "pass RGB camera frames as returned by the env"
        )
    return frames


def resize_frames(frames: np.ndarray, resolution_px: int) -> np.ndarray:
    """uint8 [N, H, W, 3] -> uint8 [N, R, R, 3] (cv2 INTER_AREA); a no-op when already R x R."""
    if frames.shape[1] == frames.shape[2] == resolution_px:
        return frames
    return np.stack([cv2.resize(f, (resolution_px, resolution_px), interpolation=cv2.INTER_AREA) for f in frames])


class FrozenEncoder:
    """The trained RAE encoder, frozen: eval mode, no gradients, identical outputs for identical frames.

    ``encode(frames uint8 [N, H, W, 3]) -> float32 [N, latent_dim]`` (frames of another size are resized);
    ``encode_one(frame uint8 [H, W, 3]) -> float32 [latent_dim]`` is the per-env-step fast path (one
    preallocated input buffer, no autograd).
    """

    def __init__(self, encoder: torch.nn.Module, config: RAEConfig, path: Path | None = None, device: str = "auto"):
        self.config = config
        self.path = path
        self.device = resolve_device(device)
        self.module = encoder.to(self.device).eval()
        for p in self.module.parameters():
            p.requires_grad_(False)
        self._buffer = torch.empty((1, 3, config.resolution_px, config.resolution_px), device=self.device)

    @property
    def latent_dim(self) -> int:
        return self.config.latent_dim

    @property
    def resolution_px(self) -> int:
        return self.config.resolution_px

    @property
    def render_px(self) -> int | None:
        """The render its frames are area-resampled from (:attr:`RAEConfig.render_px`); None: rendered at
        ``resolution_px``. Every env made for this encoder's policy renders this way."""
        return self.config.render_px

    def encode(self, frames: np.ndarray, batch_size: int = 256) -> np.ndarray:
        frames = resize_frames(_check_frames(frames, "FrozenEncoder.encode"), self.resolution_px)
        out = []
        with torch.inference_mode():
            for i in range(0, len(frames), batch_size):
                out.append(self.module(_to_tensor(frames[i : i + batch_size], self.device)).float().cpu().numpy())
        return np.concatenate(out).astype(np.float32, copy=False)

    def encode_one(self, frame: np.ndarray) -> np.ndarray:
        frame = np.asarray(frame)
        if frame.shape[:2] != (self.resolution_px, self.resolution_px):
            frame = resize_frames(_check_frames(frame, "FrozenEncoder.encode_one"), self.resolution_px)[0]
        with torch.inference_mode():
            src = torch.from_numpy(np.ascontiguousarray(frame)).permute(2, 0, 1)
            self._buffer[0].copy_(src).div_(255.0)
            return self.module(self._buffer)[0].float().cpu().numpy()

    def __getstate__(self) -> dict:  # picklable for process pools / Ray: weights travel on CPU
        state = self.__dict__.copy()
        state["module"] = self.module.to("cpu")
        state["_buffer"] = None
        state["device"] = "cpu"
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.device = torch.device("cpu")
        r = self.config.resolution_px
        self._buffer = torch.empty((1, 3, r, r))

    @classmethod
    def load(cls, directory: str | os.PathLike, device: str = "auto") -> FrozenEncoder:
        """Load ``model.pt`` + ``config.json`` written by :func:`train_rae`'s caller."""
        directory = Path(directory)
        config = RAEConfig.from_dict(json.loads((directory / "config.json").read_text()))
        encoder, _ = rae_nets.build(config.arch, config.resolution_px, config.latent_dim)
        try:  # weights_only: tensors and plain data, never code (the cache may be shared storage)
            state = torch.load(directory / "model.pt", map_location="cpu", weights_only=True)
            encoder.load_state_dict(state["encoder"])
        except Exception as err:
            first = (str(err).strip().splitlines() or [""])[0][:160]
            raise RuntimeError(f"RAE weights {directory / 'model.pt'} are not a plain tensor file for this encoder "
                               f"({type(err).__name__}: {first}); delete {directory} to retrain it") from None
        return cls(encoder, config, path=directory, device=device)


def damaged_cache_entry(folder: Path) -> str:
    """What is wrong with a cached RAE folder ("" when it is whole): a missing or unreadable file, weights
    that are not the ones its meta.json recorded (entries from before the record are checked by loading)."""
    for name in ("model.pt", "config.json", "meta.json"):
        if not (folder / name).is_file():
            return f"{name} is missing"
    try:
        meta = json.loads((folder / "meta.json").read_text())
        RAEConfig.from_dict(json.loads((folder / "config.json").read_text()))
    except Exception as err:  # truncated JSON, or a config this code cannot read
        return f"its meta.json or config.json does not parse ({type(err).__name__})"
    want = meta.get("model_sha256") if isinstance(meta, dict) else None
    if want is not None:
        return "" if file_sha256(folder / "model.pt") == want else "model.pt does not match its sha256 in meta.json"
    try:
        FrozenEncoder.load(folder, device="cpu")
    except RuntimeError as err:
        return str(err).split(";")[0]
    return ""


def move_aside(folder: Path, under: Path) -> Path:
    """Move a damaged cache entry to ``under/<name>-<UTC time>-<pid>`` (kept for inspection, never deleted)."""
    under.mkdir(parents=True, exist_ok=True)
    dest = under / f"{folder.name}-{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}-{os.getpid()}"
    os.rename(folder, dest)
    return dest


# ------------------------------------------------------------------------------------------- data
def collect_frames(
    world_ids: list[str], rig: Any, n_frames: int, resolution_px: int, seed: int, rollout_max_steps: int = 200,
    progress: bool = True, render_px: int | None = None,
) -> np.ndarray:
    """uint8 [n_frames, R, R, 3] from uniform-random-action rollouts of the imitator, round-robin over worlds.

    Episode k runs on ``world_ids[k % len]`` with ``reset(seed=seed + k)`` and an action space seeded
    from ``seed``, so the frame set is a pure function of the arguments. render_px: see
    :attr:`RAEConfig.render_px` (the frames are made as the policy's will be).
    """
    import gymnasium

    import envs  # noqa: F401  (registers the gymnasium ids)
    from envs.rollout import rollout

    if not world_ids:
        raise ValueError("collect_frames: world_ids is empty; pass the training worlds, e.g. ['voila/Road-01-v0']")
    made = {w: gymnasium.make(w, rig=rig, resolution=resolution_px, render_resolution=render_px)
            for w in dict.fromkeys(world_ids)}
    for i, env in enumerate(made.values()):
        env.action_space.seed(seed + 7919 * i)
    frames: list[np.ndarray] = []
    bar = tqdm(total=n_frames, desc="rae frames", leave=False, disable=not progress or n_frames < 500)
    episode = 0
    while len(frames) < n_frames:
        env = made[world_ids[episode % len(world_ids)]]
        run = rollout(env, lambda obs, info, env=env: env.action_space.sample(), seed + episode,
                      max_steps=min(rollout_max_steps, n_frames - len(frames)), keep_frames=True)
        taken = run.frames[:-1] if run.length_steps else run.frames  # the views an action was taken from
        frames.extend(np.asarray(f, dtype=np.uint8) for f in taken)
        bar.update(len(taken))
        episode += 1
    bar.close()
    for env in made.values():
        env.close()
    return resize_frames(np.stack(frames), resolution_px)


# ------------------------------------------------------------------------------------------ training
def _augmenter(config: RAEConfig) -> torch.nn.Module:
    import kornia.augmentation as K

    r = config.resolution_px
    pad = int(round(config.crop_pad_fraction * r))
    return torch.nn.Sequential(
        K.RandomCrop((r, r), padding=pad, padding_mode="replicate") if pad else torch.nn.Identity(),
        K.RandomAffine(
            degrees=config.affine_degrees,
            translate=(config.affine_translate, config.affine_translate),
            scale=(1 - config.affine_scale, 1 + config.affine_scale),
            padding_mode="border",
            p=1.0,
        ),
    )


def train_rae(
    frames: np.ndarray, config: RAEConfig, seed: int, progress: bool = True
) -> tuple[torch.nn.Module, torch.nn.Module, list[float]]:
    """Train an RAE on ``frames`` (uint8 [N, R, R, 3]); returns (encoder, decoder, loss per step).

    Loss per step: MSE(decoder(encoder(aug(x))), aug(x)) + latent_l2 * mean(0.5 * ||z||^2); decoder
    weight decay through Adam. Augmentations and batches draw from a torch generator seeded by ``seed``.
    """
    frames = resize_frames(_check_frames(frames, "train_rae"), config.resolution_px)
    with torch_threads(config.torch_threads):
        return _train_rae(frames, config, seed, progress)


@contextlib.contextmanager
def torch_threads(n: int):
    """Run the block with ``n`` torch CPU threads, then restore the caller's setting."""
    before = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def _train_rae(
    frames: np.ndarray, config: RAEConfig, seed: int, progress: bool
) -> tuple[torch.nn.Module, torch.nn.Module, list[float]]:
    torch.manual_seed(seed)  # weight init and kornia's augmentation parameters use the global generator
    device = resolve_device(config.device)
    encoder, decoder = rae_nets.build(config.arch, config.resolution_px, config.latent_dim)
    encoder.to(device).train()
    decoder.to(device).train()
    optimiser = torch.optim.Adam(
        [
            {"params": encoder.parameters(), "weight_decay": 0.0},
            {"params": decoder.parameters(), "weight_decay": config.decoder_weight_decay},
        ],
        lr=config.learning_rate,
    )
    augment = _augmenter(config).to(device)
    data = torch.from_numpy(frames)  # stays uint8 on CPU; batches are converted on the fly
    rng = np.random.default_rng(seed)
    losses: list[float] = []
    for _ in tqdm(range(config.train_steps), desc=f"rae {config.arch}", disable=not progress, leave=False):
        idx = rng.integers(0, len(frames), size=config.batch_size)
        x = augment(data[idx].to(device).permute(0, 3, 1, 2).float().div_(255.0))
        z = encoder(x)
        recon = decoder(z)
        loss = torch.nn.functional.mse_loss(recon, x) + config.latent_l2 * 0.5 * z.pow(2).sum(1).mean()
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()
        losses.append(float(loss.detach()))
    return encoder.eval(), decoder.eval(), losses


def reconstruction_loss(encoder: torch.nn.Module, decoder: torch.nn.Module, frames: np.ndarray) -> float:
    """Mean squared reconstruction error of un-augmented ``frames`` (pixels in [0, 1])."""
    device = next(encoder.parameters()).device
    with torch.inference_mode():
        x = _to_tensor(frames, device)
        return float(torch.nn.functional.mse_loss(decoder(encoder(x)), x))


def write_reconstruction_grid(
    encoder: torch.nn.Module, decoder: torch.nn.Module, frames: np.ndarray, path: Path, n: int = 8
) -> Path:
    """PNG: top row ``n`` input frames, bottom row their reconstructions, each upscaled to >= 128 px."""
    pick = frames[np.linspace(0, len(frames) - 1, num=min(n, len(frames))).astype(int)]
    device = next(encoder.parameters()).device
    with torch.inference_mode():
        recon = decoder(encoder(_to_tensor(pick, device))).permute(0, 2, 3, 1).cpu().numpy()
    recon = (np.clip(recon, 0, 1) * 255).round().astype(np.uint8)
    grid = np.concatenate([np.concatenate(list(pick), axis=1), np.concatenate(list(recon), axis=1)], axis=0)
    scale = max(1, 128 // pick.shape[1])
    grid = cv2.resize(grid, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    cv2.imwrite(str(path), cv2.cvtColor(grid, cv2.COLOR_RGB2BGR))
    return path


# --------------------------------------------------------------------------------------------- cache
def _rig_key(rig: Any) -> Any:
    if dataclasses.is_dataclass(rig) and not isinstance(rig, type):
        return dataclasses.asdict(rig)
    return rig


def rae_cache_key(world_ids: list[str], rig: Any, config: RAEConfig, seed: int,
                  frames: np.ndarray | None = None) -> str:
    """The cache folder name of the RAE these arguments train (:func:`load_or_train_rae`): a hash of the
    config (device aside), seed, code version, worlds (their ids carry their versions), rig and the envs data
    code (:func:`envs.demos.code_version`; or the given frames, already at ``config.resolution_px``)."""
    payload: dict[str, Any] = {
        # the device does not change what is learned; options added later are keyed only when set
        "config": config.hash_dict() | {"device": None},
        "seed": seed,
        "version": RAE_CODE_VERSION,
        "worlds": list(world_ids),
        "rig": _rig_key(rig),
    }
    if frames is not None:
        return content_key(payload | {"data": "given"}, frames.tobytes())
    from envs.demos import code_version

    return content_key(payload | {"envs": code_version()})


def load_or_train_rae(
    world_ids: list[str],
    rig: Any,
    config: RAEConfig,
    seed: int,
    cache_dir: str | os.PathLike | None = None,
    frames: np.ndarray | None = None,
    progress: bool = True,
    say: Callable[[str], None] = print,
) -> FrozenEncoder:
    """The frozen encoder for these worlds/rig/config/seed: loaded from the cache, or trained and cached.

    A cached entry that fails :func:`damaged_cache_entry` is moved to ``<root>/rae/.corrupt/`` (never
    deleted), named in one line through ``say``, and trained again.

    world_ids: imitator worlds to collect random-rollout frames from (ignored for data when ``frames``
        is given, but still recorded in meta.json). rig: the imitator's rig (name, Rig or dict).
    frames: optional uint8 [N, H, W, 3] training frames instead of collecting them (the cache key is
        then over their bytes).
    cache_dir: the cache root (default ``$VOILA_CACHE``); weights go to ``<root>/rae/<key>/``.
    """
    if frames is not None:
        frames = resize_frames(_check_frames(frames, "load_or_train_rae(frames=...)"), config.resolution_px)
    key = rae_cache_key(world_ids, rig, config, seed, frames)
    root = cache_root(cache_dir) / "rae"
    final = root / key
    if final.exists():
        problem = damaged_cache_entry(final)
        if not problem:
            return FrozenEncoder.load(final, device=config.device)
        moved = move_aside(final, root / ".corrupt")
        say(f"[cache] the cached RAE {final} is damaged ({problem}); moved to {moved} and retrained")

    if frames is None:
        frames = collect_frames(list(world_ids), rig, config.n_frames, config.resolution_px, seed, config.rollout_max_steps,
                                progress=progress, render_px=config.render_px)
    encoder, decoder, losses = train_rae(frames, config, seed, progress=progress)

    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{key}-", dir=root))
    os.chmod(tmp, 0o755)  # mkdtemp makes it private; the cache is shared by everyone on the machine
    try:
        torch.save({"encoder": encoder.state_dict(), "decoder": decoder.state_dict()}, tmp / "model.pt")
        (tmp / "config.json").write_text(json.dumps(config.to_dict(), indent=2))
        meta = {
            "key": key,
            "model_sha256": file_sha256(tmp / "model.pt"),  # what a later load checks the weights against
            "seed": seed,
            "worlds": list(world_ids),
            "rig": _rig_key(rig),
            "n_frames": int(len(frames)),
            "frames_sha256": hashlib.sha256(frames.tobytes()).hexdigest(),
            "loss_first": losses[0],
            "loss_last": losses[-1],
            "reconstruction_mse": reconstruction_loss(encoder, decoder, frames[:256]),
            "version": RAE_CODE_VERSION,
            # the weights are bit-equal only on the same CPU kind (core.machine): say which one made them
            "cpu": cpu_description(), "kernels": kernel_settings(),
            "torch_threads": torch.get_num_threads(),
        }
        (tmp / "meta.json").write_text(json.dumps(meta, indent=2, default=str))
        write_reconstruction_grid(encoder, decoder, frames, tmp / "reconstructions.png")
        try:
            os.rename(tmp, final)  # atomic publish; a concurrent writer of the same key may have won
        except OSError:
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return FrozenEncoder.load(final, device=config.device)

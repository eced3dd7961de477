"""Demonstrations: frames-only videos (what the imitator sees) plus a pose sidecar (used only for scoring).

``record_demo`` writes an expert episode as mp4 (``cv2.VideoWriter``) and ``<name>.poses.json``;
``cached_demo`` records once per content key under ``$VOILA_CACHE/demos``; ``load_demo`` reads any video
OpenCV can decode (a user's own dash-cam clip too), centre-cropped to square and resized.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import cv2
import gymnasium
import numpy as np

from envs import registry
from envs.experts import run_reference

FOURCC = "mp4v"
VIDEO_CODECS = {".mp4": FOURCC, ".mkv": "FFV1"}
"""Container suffix -> OpenCV fourcc. ``.mp4``: MPEG-4 part 2 (lossy, plays anywhere); ``.mkv``: FFV1,
lossless (frames decode bit-exact), used where a learner compares demo frames with its own renders."""
LOSSLESS_SUFFIXES = (".mkv",)


class DemoError(RuntimeError):
    """A demonstration video that cannot be used; the message names the file and the fix."""


@dataclasses.dataclass
class Demo:
    """Loaded demonstration: frames uint8 [N,H,W,3] RGB, poses float64 [N,3] or None, sidecar meta."""

    frames: np.ndarray
    poses: np.ndarray | None
    meta: dict[str, Any]


def sidecar_path(video_path: str | os.PathLike) -> Path:
    return Path(video_path).with_suffix(".poses.json")


def _write_video(path: Path, frames: np.ndarray, fps: float) -> None:
    """frames uint8 [N,H,W,3] RGB -> ``path``, codec by suffix (:data:`VIDEO_CODECS`)."""
    fourcc = VIDEO_CODECS.get(path.suffix.lower())
    if fourcc is None:
        raise DemoError(f"{path}: no codec for {path.suffix!r}; use one of {', '.join(VIDEO_CODECS)}")
    height, width = frames.shape[1:3]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (width, height))
    if not writer.isOpened():
        raise DemoError(f"{path}: OpenCV cannot open a {fourcc} video writer here; check the path is writable")
    for frame in frames:
        writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    writer.release()


LOOP_CLEARANCE_M = 2.5
"""A demonstration of a closed loop (the hallway patrol) stops this far before its start point [m]."""


def _trim_loop_closure(episode):
    """Drop the final frames of a closed-loop lap that come back within ``LOOP_CLEARANCE_M`` of the start.

    Why: VOILA's first-frame search scans the whole demonstration for the best match (paper Sec. IV-B).
    If the last frames show the start again, an episode starting there retrieves the *end* of the demo
    and, since retrieval never moves backwards, tracks nothing afterwards. A straight road never comes
    back, so nothing is trimmed there.
    """
    xy = episode.poses[:, :2]
    distance_from_start_m = np.linalg.norm(xy - xy[0], axis=1)
    travelled_m = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
    returning = (distance_from_start_m < LOOP_CLEARANCE_M) & (travelled_m > 4 * LOOP_CLEARANCE_M)
    if not returning.any():
        return episode
    keep = int(np.argmax(returning))
    return dataclasses.replace(episode, frames=episode.frames[:keep], poses=episode.poses[:keep],
                               actions=episode.actions[: keep - 1])


def record_demo(world_id: str, rig, out_path: str | os.PathLike, resolution: int = 128, seed: int = 0) -> Path:
    """Record the expert on ``world_id`` from ``rig`` as ``out_path`` (.mp4, or lossless .mkv) plus its
    pose sidecar; returns the path."""
    out = Path(out_path)
    if out.suffix.lower() not in VIDEO_CODECS:
        raise DemoError(f"{out}: demonstrations are written as {' or '.join(VIDEO_CODECS)}; change the suffix")
    rig_obj = registry.get_rig(world_id, rig)
    env = gymnasium.make(world_id, rig=rig_obj, resolution=resolution)
    try:
        episode = _trim_loop_closure(run_reference(env, "expert", seed))
        fps = 1.0 / env.unwrapped.dt_s
    finally:
        env.close()
    out.parent.mkdir(parents=True, exist_ok=True)
    # write both files under temporary names first so a concurrent reader never sees half a demo
    fd, tmp_video = tempfile.mkstemp(suffix=out.suffix.lower(), dir=out.parent)
    os.close(fd)
    _write_video(Path(tmp_video), episode.frames, fps)
    meta = {"world_id": world_id, "rig": rig_obj.name, "rig_config": rig_obj.to_dict(), "seed": seed,
            "resolution": resolution, "fps": fps, "n_frames": int(len(episode.frames)),
            "collided": episode.collided, "poses": episode.poses.tolist()}
    tmp_meta = tmp_video + ".json"
    Path(tmp_meta).write_text(json.dumps(meta))
    os.replace(tmp_video, out)
    os.replace(tmp_meta, sidecar_path(out))
    return out


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """Hash of the envs package's source: editing a world, the expert or the recorder invalidates cached demos."""
    root = Path(__file__).parent
    digest = hashlib.sha1()
    for path in sorted(root.rglob("*.py")):
        if path.name != "__main__.py":
            digest.update(path.relative_to(root).as_posix().encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def demo_cache_dir(cache_dir: str | os.PathLike | None = None) -> Path:
    root = Path(cache_dir) if cache_dir is not None else Path(
        os.environ.get("VOILA_CACHE", Path.home() / ".cache" / "voila-bench")) / "demos"
    root.mkdir(parents=True, exist_ok=True)
    return root


def cached_demo(world_id: str, rig, resolution: int = 128, seed: int = 0,
                cache_dir: str | os.PathLike | None = None, lossless: bool = False) -> Path:
    """Path of the expert demo for (world, rig config, resolution, seed, code version), recorded on first use.

    lossless: FFV1 ``.mkv`` instead of mp4 (bit-exact frames, for GAIfO's discriminator)."""
    rig_obj = registry.get_rig(world_id, rig)
    suffix = ".mkv" if lossless else ".mp4"
    key = json.dumps({"world": world_id, "rig": rig_obj.to_dict(), "resolution": resolution, "seed": seed,
                      "code": code_version(), **({"codec": VIDEO_CODECS[suffix]} if lossless else {})},
                     sort_keys=True)
    digest = hashlib.sha1(key.encode()).hexdigest()[:16]
    path = demo_cache_dir(cache_dir) / f"{world_id.replace('/', '_')}-{rig_obj.name}-{resolution}px-s{seed}-{digest}{suffix}"
    if not (path.exists() and sidecar_path(path).exists()):
        record_demo(world_id, rig_obj, path, resolution=resolution, seed=seed)
    return path


def _square(frame: np.ndarray, resolution: int | None) -> np.ndarray:
    """Centre-crop to square, then resize to ``resolution`` (INTER_AREA when shrinking)."""
    h, w = frame.shape[:2]
    side = min(h, w)
    top, left = (h - side) // 2, (w - side) // 2
    frame = frame[top:top + side, left:left + side]
    if resolution is not None and side != resolution:
        interp = cv2.INTER_AREA if side > resolution else cv2.INTER_LINEAR
        frame = cv2.resize(frame, (resolution, resolution), interpolation=interp)
    return frame


def load_demo(path: str | os.PathLike, resolution: int | None = None) -> Demo:
    """Read a demonstration video (any format OpenCV decodes) as RGB frames uint8 [N,R,R,3] plus sidecar poses."""
    path = Path(path)
    if not path.is_file():
        raise DemoError(f"demonstration video {path} does not exist; record one with "
                        f"`python -m envs record-demo WORLD --rig RIG --out {path}`")
    if path.stat().st_size == 0:
        raise DemoError(f"demonstration video {path} is empty (0 bytes); re-record it or point at another file")
    capture = cv2.VideoCapture(str(path))
    frames = []
    try:
        if capture.isOpened():
            while True:
                ok, frame = capture.read()
                if not ok:
                    break
                frames.append(_square(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB), resolution))
    finally:
        capture.release()
    if not frames:
        raise DemoError(f"demonstration video {path} could not be decoded by OpenCV (no frames); "
                        f"convert it to mp4 (H.264/MPEG-4) or re-record it")
    meta: dict[str, Any] = {"source": str(path)}
    poses = None
    side = sidecar_path(path)
    if side.is_file():
        try:
            meta.update(json.loads(side.read_text()))
        except json.JSONDecodeError:
            raise DemoError(f"pose sidecar {side} is not valid JSON; delete it or re-record the demo") from None
        poses = np.asarray(meta.pop("poses"), np.float64).reshape(-1, 3) if "poses" in meta else None
        if poses is not None and len(poses) != len(frames):
            raise DemoError(f"{path}: {len(frames)} frames but {side} has {len(poses)} poses; re-record the demo")
    return Demo(frames=np.stack(frames), poses=poses, meta=meta)


@functools.lru_cache(maxsize=64)
def _expert_xy(world_id: str, seed: int) -> np.ndarray:
    info = registry.get_world(world_id)
    # the path does not depend on the camera, so render as little as possible
    env = gymnasium.make(world_id, rig=info.imitator_rig, resolution=16)
    try:
        return run_reference(env, "expert", seed).poses[:, :2].copy()
    finally:
        env.close()


def expert_trajectory(world_id: str, seed: int = 0) -> np.ndarray:
    """The expert's xy path float64 [N, 2] on ``world_id`` from ``reset(seed)``: the Hausdorff reference."""
    return _expert_xy(world_id, seed).copy()

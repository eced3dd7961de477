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
import logging
import os
from pathlib import Path
from typing import Any

import cv2
import gymnasium
import numpy as np

from core.atomic import atomic_path, atomic_write_text
from core.cache import cache_root, file_sha256
from envs import registry
from envs.experts import run_reference

FOURCC = "mp4v"
log = logging.getLogger(__name__)
# FFmpeg logs each undecodable file ("moov atom not found") to stderr itself; load_demo turns that into one
# DemoError line, so keep FFmpeg to fatal messages (read when OpenCV first opens a video in this process)
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "8")
MAX_RUN_UP_M = 8.0
"""Longest run-up before the spawn area a road demonstration may start with [m]: tracks start 4 m along
the lane, and highway-env's on-road test allows a car length (5 m) before the lane's start."""
MAX_FRAMES_PER_STEP = 8
"""Most demonstration frames per control step ``record_demo`` renders (8 = 53 fps on the road's 0.15 s step)."""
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


SIDECAR_SHAPE = '{"poses": [[x_m, y_m, yaw_rad], ...], ...}'


def _read_sidecar(side: Path) -> dict[str, Any]:
    """A pose sidecar's JSON object; :class:`DemoError` naming the file and what was expected otherwise."""
    try:
        loaded = json.loads(side.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise DemoError(f"pose sidecar {side} is not valid JSON; delete it or re-record the demo") from None
    if not isinstance(loaded, dict):
        raise DemoError(f"pose sidecar {side} holds a JSON {type(loaded).__name__}, not an object like "
                        f"{SIDECAR_SHAPE}; delete it or re-record the demo")
    return loaded


def _sidecar_poses(side: Path, poses: Any) -> np.ndarray:
    """The sidecar's poses as float64 [N, 3]; :class:`DemoError` naming the file when they are not numbers."""
    try:
        array = np.asarray(poses, np.float64)
    except (TypeError, ValueError):
        array = None
    if array is None or array.ndim != 2 or array.shape[1] != 3 or not np.isfinite(array).all():
        raise DemoError(f"pose sidecar {side}: \"poses\" must be a list of [x_m, y_m, yaw_rad] number triples "
                        f"({SIDECAR_SHAPE}); delete it or re-record the demo")
    return array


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


def _check_frames_per_step(frames_per_step) -> int:
    if not isinstance(frames_per_step, int) or not 1 <= frames_per_step <= MAX_FRAMES_PER_STEP:
        raise DemoError(f"frames_per_step={frames_per_step!r}: use an int in 1..{MAX_FRAMES_PER_STEP} (demo frames "
                        f"per control step; 1 = the imitator's rate, 2 = a camera filming twice as fast)")
    return frames_per_step


def _denser(env, episode, frames_per_step: int):
    """The episode as a camera filming ``frames_per_step`` times per control step would record it.

    Why: a person's phone films at 30 fps while a robot acts at 4-7 Hz; the demonstration's frame rate is
    a property of the recording, not of the imitator. Between two control steps the drive is smooth, so the
    in-between frames are rendered at linearly interpolated poses (yaw the short way round) and times;
    every ``frames_per_step``-th frame is the control-rate frame itself. Returns an Episode with
    frames [(N-1)k+1, H, W, 3], poses [(N-1)k+1, 3] and each action repeated k times.
    """
    k = frames_per_step
    if k == 1 or len(episode.poses) < 2:
        return episode
    base = env.unwrapped
    dt_s = float(base.dt_s)
    frames, poses = [episode.frames[0]], [episode.poses[0]]
    for j in range(len(episode.poses) - 1):
        p0, p1 = episode.poses[j], episode.poses[j + 1]
        dyaw = (p1[2] - p0[2] + np.pi) % (2 * np.pi) - np.pi
        for m in range(1, k):
            alpha = m / k
            pose = np.array([p0[0] + alpha * (p1[0] - p0[0]), p0[1] + alpha * (p1[1] - p0[1]), p0[2] + alpha * dyaw])
            frames.append(base.render_pose(pose, time_s=(j + alpha) * dt_s))
            poses.append(pose)
        frames.append(episode.frames[j + 1])
        poses.append(episode.poses[j + 1])
    return dataclasses.replace(episode, frames=np.stack(frames), poses=np.stack(poses).astype(np.float64),
                               actions=np.repeat(episode.actions, k, axis=0))


def _run_up(env, run_up_m: float) -> float:
    """Start the demonstrator ``run_up_m`` before the spawn area where the world supports it (road worlds);
    returns the run-up applied (0 where the world has none: the hallway patrol starts at its start)."""
    if not isinstance(run_up_m, (int, float)) or not 0.0 <= run_up_m <= MAX_RUN_UP_M:
        raise DemoError(f"run_up_m={run_up_m!r}: use a number of metres in 0..{MAX_RUN_UP_M:g} (0 = the seeded spawn)")
    if run_up_m == 0 or not hasattr(env.unwrapped, "demonstrator_run_up_m"):
        return 0.0
    env.unwrapped.demonstrator_run_up_m = float(run_up_m)
    return float(run_up_m)


def record_demo(world_id: str, rig, out_path: str | os.PathLike, resolution: int = 128, seed: int = 0,
                frames_per_step: int = 1, run_up_m: float = 0.0) -> Path:
    """Record the expert on ``world_id`` from ``rig`` as ``out_path`` (.mp4, or lossless .mkv) plus its pose
    sidecar; returns the path.

    ``frames_per_step``: demonstration frames per control step (the camera films that much faster than the
    imitator acts; the video's fps and the sidecar say so). ``run_up_m``: on road worlds the recording
    starts this far before the imitators' spawn area, centred and aligned (the sidecar's ``run_up_m``
    says what was applied: 0 on worlds without a run-up)."""
    frames_per_step = _check_frames_per_step(frames_per_step)
    out = Path(out_path)
    if out.suffix.lower() not in VIDEO_CODECS:
        raise DemoError(f"{out}: demonstrations are written as {' or '.join(VIDEO_CODECS)}; change the suffix")
    rig_obj = registry.get_rig(world_id, rig)
    env = gymnasium.make(world_id, rig=rig_obj, resolution=resolution)
    try:
        applied_run_up_m = _run_up(env, run_up_m)
        episode = _trim_loop_closure(_denser(env, run_reference(env, "expert", seed), frames_per_step))
        control_dt_s = float(env.unwrapped.dt_s)
        fps = frames_per_step / control_dt_s
    finally:
        env.close()
    meta = {"world_id": world_id, "rig": rig_obj.name, "rig_config": rig_obj.to_dict(), "seed": seed,
            "resolution": resolution, "fps": fps, "control_dt_s": control_dt_s, "frames_per_step": frames_per_step,
            "run_up_m": applied_run_up_m,
            "n_frames": int(len(episode.frames)),
            "collided": episode.collided, "poses": episode.poses.tolist()}
    # the video first, then its sidecar: a reader that finds the sidecar finds a whole video
    with atomic_path(out) as tmp_video:
        _write_video(tmp_video, episode.frames, fps)
    atomic_write_text(sidecar_path(out), json.dumps(meta))
    return out


DATA_CODE_FILES = ("demos.py", "experts.py", "rollout.py")
"""The envs sources that make recorded data beyond what a world's declared version covers: the recorder, the
scripted experts' recording helpers and the rollout loop. What a world shows or does (scene, camera, dynamics,
its expert's path) is held by the world's golden fingerprint (``tests/envs/test_world_versions.py``): a change
there bumps the world's id, and the id is in every cache key, so it need not be hashed here."""


def source_hash(root: str | os.PathLike, files: tuple[str, ...] = DATA_CODE_FILES) -> str:
    """sha1 of ``files`` (paths relative to ``root``, in order) with their names: 12 hex digits."""
    digest = hashlib.sha1()
    for name in files:
        digest.update(name.encode())
        digest.update((Path(root) / name).read_bytes())
    return digest.hexdigest()[:12]


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """Hash of :data:`DATA_CODE_FILES`: editing the recorder, the experts' helpers or the rollout loop invalidates
    cached demos, encoders and banks; a comment or a refactor elsewhere in ``envs/`` does not (worlds are keyed by
    their versioned ids)."""
    return source_hash(Path(__file__).parent)


def demo_cache_dir(cache_dir: str | os.PathLike | None = None) -> Path:
    root = cache_root(cache_dir) / "demos"
    root.mkdir(parents=True, exist_ok=True)
    return root


def cached_demo(world_id: str, rig, resolution: int = 128, seed: int = 0,
                cache_dir: str | os.PathLike | None = None, frames_per_step: int = 1, run_up_m: float = 0.0,
                lossless: bool = False) -> Path:
    """Path of the expert demo for (world, rig config, resolution, seed, frames per step, run-up, codec, code
    version), recorded on first use. lossless: FFV1 ``.mkv`` instead of mp4 (bit-exact frames, for GAIfO's
    discriminator)."""
    rig_obj = registry.get_rig(world_id, rig)
    frames_per_step = _check_frames_per_step(frames_per_step)
    suffix = ".mkv" if lossless else ".mp4"
    content = {"world": world_id, "rig": rig_obj.to_dict(), "resolution": resolution, "seed": seed,
               "code": code_version()}
    if frames_per_step != 1:  # keeps the control-rate demos' keys as they were
        content["frames_per_step"] = frames_per_step
    if run_up_m:
        content["run_up_m"] = float(run_up_m)
    if lossless:
        content["codec"] = VIDEO_CODECS[suffix]
    digest = hashlib.sha1(json.dumps(content, sort_keys=True).encode()).hexdigest()[:16]
    rate = (f"-x{frames_per_step}" if frames_per_step != 1 else "") + (f"-r{run_up_m:g}m" if run_up_m else "")
    path = demo_cache_dir(cache_dir) / (f"{world_id.replace('/', '_')}-{rig_obj.name}-{resolution}px{rate}-s{seed}-"
                                        f"{digest}{suffix}")
    problem = _cached_demo_problem(path)
    if problem:
        if problem != "not recorded yet":
            log.warning("cached demo %s: %s; re-recording it", path, problem)
        record_demo(world_id, rig_obj, path, resolution=resolution, seed=seed, frames_per_step=frames_per_step,
                    run_up_m=run_up_m)
        _stamp_video_sha256(path)
    return path


# -- verification of cached demos and checks of any demo ------------------------------------------------
VIDEO_SHA256_KEY = "video_sha256"
"""Sidecar key of the video's sha256: a cached demo is trusted only while its bytes still match it."""


def _cached_demo_problem(path: Path) -> str:
    """Why the cached demo at ``path`` cannot be used as it is ("" if it can)."""
    side = sidecar_path(path)
    if not path.exists() and not side.exists():
        return "not recorded yet"
    if not (path.is_file() and side.is_file()):
        return f"{'the video' if side.is_file() else 'its sidecar'} is missing"
    try:
        want = json.loads(side.read_text()).get(VIDEO_SHA256_KEY)
    except (json.JSONDecodeError, UnicodeDecodeError, AttributeError):
        return "its sidecar is not valid JSON"
    if want is None:
        return "its sidecar has no video hash (recorded before demos were verified)"
    if file_sha256(path) != want:
        return "the video does not match the sha256 in its sidecar (truncated or overwritten)"
    return ""


def _stamp_video_sha256(path: Path) -> None:
    """Add the video's sha256 to its sidecar (atomic rewrite)."""
    side = sidecar_path(path)
    meta = json.loads(side.read_text())
    meta[VIDEO_SHA256_KEY] = file_sha256(path)
    atomic_write_text(side, json.dumps(meta))


MIN_DEMO_FRAMES = 2
"""Fewest frames a learner can use (GAIfO needs one transition, VOILA one frame to match after the first)."""
MIN_KEYPOINTS = 10
"""Fewest SIFT keypoints in the median demo frame: VOILA's reward needs ``min_matches`` (10) matches."""
KEYPOINT_CHECK_PX = 128
"""Frames smaller than this are upscaled before counting keypoints (the reward runs at >= 128 px)."""
MIN_FRAME_STD = 2.0
"""A frame whose pixel standard deviation is below this [grey levels] is blank (e.g. all black)."""
MIN_MOTION = 2.0
"""The most-changed frame must differ from the first by this mean |difference| [grey levels] (codec noise
on a still video is well below 1; recorded demos reach 35-46)."""


def check_demo(demo: Demo, path: str | os.PathLike, min_keypoints: int = MIN_KEYPOINTS,
               sample_frames: int = 16) -> None:
    """Refuse a demonstration no learner can use: too short, blank, no motion, or too few keypoints.

    demo.frames: uint8 [N, H, W, 3]. Raises :class:`DemoError` (one line naming ``path`` and the fix).
    Keypoints are counted with SIFT on up to ``sample_frames`` evenly spaced frames.
    """
    frames = demo.frames
    fix = "record another clip or point --demo at another file"
    if len(frames) < MIN_DEMO_FRAMES:
        raise DemoError(f"demonstration {path} has {len(frames)} frame(s), fewer than {MIN_DEMO_FRAMES}; {fix}")
    pick = frames[np.linspace(0, len(frames) - 1, num=min(sample_frames, len(frames))).astype(int)]
    grey = [cv2.cvtColor(f, cv2.COLOR_RGB2GRAY) for f in pick]
    if float(np.median([g.std() for g in grey])) < MIN_FRAME_STD:
        raise DemoError(f"demonstration {path} is blank (frames have no contrast, e.g. all black); {fix}")
    first = frames[0].astype(np.int16)
    motion = max(float(np.abs(f.astype(np.int16) - first).mean()) for f in frames[1:])
    if motion < MIN_MOTION:
        raise DemoError(f"demonstration {path} shows no motion (all frames identical within "
                        f"{motion:.2f} grey levels); {fix}")
    sift = cv2.SIFT_create()
    counts = []
    for g in grey:
        if min(g.shape) < KEYPOINT_CHECK_PX:
            scale = KEYPOINT_CHECK_PX / min(g.shape)
            g = cv2.resize(g, None, fx=scale, fy=scale, interpolation=cv2.INTER_LINEAR)
        counts.append(len(sift.detect(g, None)))
    median = float(np.median(counts))
    if median < min_keypoints:
        raise DemoError(f"demonstration {path} has too few keypoints (median {median:.0f} SIFT keypoints per "
                        f"frame, need {min_keypoints}): nothing for the reward to match; {fix}")


def check_demo_file(path: str | os.PathLike) -> str:
    """Load ``path`` at ``KEYPOINT_CHECK_PX`` (:func:`load_demo`: centre crop, as learners see it; a
    full-HD clip is never held at full size), :func:`check_demo` it, and return its sha256."""
    check_demo(load_demo(path, resolution=KEYPOINT_CHECK_PX), path)
    return file_sha256(path)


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
        meta.update(_read_sidecar(side))
        poses = _sidecar_poses(side, meta.pop("poses")) if "poses" in meta else None
        if poses is not None and len(poses) != len(frames):
            raise DemoError(f"{path}: {len(frames)} frames but {side} has {len(poses)} poses; re-record the demo")
    return Demo(frames=np.stack(frames), poses=poses, meta=meta)


@functools.lru_cache(maxsize=64)
def _expert_xy(world_id: str, seed: int) -> np.ndarray:
    info = registry.get_world(world_id)
    # the path does not depend on the camera, so render as little as possible
    env = gymnasium.make(world_id, rig=info.imitator_rig, resolution=16)
    try:
        episode = run_reference(env, "expert", seed)
    finally:
        env.close()
    if episode.collided or episode.offroad:
        # a reference path that stops at the spawn makes every Hausdorff distance against it meaningless
        # (a spawn law that put the seed-0 car's corner on a parked car once gave 3-point references)
        raise RuntimeError(f"{world_id}: the scripted expert from reset(seed={seed}) "
                           f"{'collided' if episode.collided else 'left its side of the road'} after "
                           f"{len(episode.actions)} steps, so it gives no reference path; the world's spawns "
                           "or its expert are broken (envs/)")
    return episode.poses[:, :2].copy()


def expert_trajectory(world_id: str, seed: int = 0) -> np.ndarray:
    """The expert's xy path float64 [N, 2] on ``world_id`` from ``reset(seed)``: the Hausdorff reference."""
    return _expert_xy(world_id, seed).copy()

"""Reward diagnostics: is VOILA's keypoint reward informative for this world and these two cameras?

Karnan et al., ICRA 2022, sec. III-IV (reward, retrieval). A demonstration is recorded from rig A; the
imitator's rig B is rendered at the demonstration's own poses (so the true expert frame of imitator frame
i is i), on a laterally offset copy of that path and on a yaw-rotated copy. Reported:

- ``retrieval_accuracy``: fraction of (evaluated) imitator frames whose whole-demo linear search picks a
  frame within +-3 of the truth (the reward's first-frame retrieval).
- ``tracking_accuracy``: the same for the windowed tracker the reward runs along the expert path.
- ``reward_on_path`` / ``reward_offset`` / ``reward_rotated``: mean per-step reward ``VoilaReward.step``
  returns along each path, reset at its first frame and never stopped (steps with fewer than
  ``min_matches`` matches score ``done_penalty`` and are counted in ``lost_*``).
- ``density_on`` / ``density_offset`` / ``density_rotated`` / ``density_unrelated``: mean match density
  against the true demo frame (unrelated: the demo frame half the demonstration away).
- ``on_beats_offset`` / ``on_beats_rotated``: fraction of frames whose density against the true frame is
  higher on the path than off it.

    python -m algorithms.voila.diagnose voila/Road-01-v0 --demo-rig truck --rig car --json
    python -m algorithms.voila.diagnose voila/Hallway-v0 --demo-rig human --rig height=0.3,pitch=10
    python -m algorithms.voila.diagnose voila/Road-01-v0 --demo-rig truck --rig car --set window_start=0
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from algorithms.voila.density import match_density
from algorithms.voila.reward import VoilaReward, VoilaRewardConfig

RIG_KEYS = {
    "height": "height_m",
    "pitch": "pitch_deg",
    "fov": "fov_deg",
    "sway": "sway_m",
    "bob": "bob_m",
    "jitter": "jitter_deg",
}


def parse_rig(text: str, world_id: str) -> Any:
    """A rig name (``car``) or ``height=0.3,pitch=10,fov=90`` (others from the world's imitator rig)."""
    from envs import registry

    if "=" not in text:
        return registry.get_rig(world_id, text)
    base = dataclasses.asdict(registry.get_rig(world_id, registry.get_world(world_id).imitator_rig))
    for item in text.split(","):
        key, sep, value = item.partition("=")
        field = RIG_KEYS.get(key.strip(), key.strip())
        if not sep or field not in base or field == "name":
            valid = ", ".join(RIG_KEYS)
            raise SystemExit(
                f"--rig {text!r}: bad item {item!r}; use a rig name or KEY=VALUE with KEY in {valid}"
            )
        try:
            base[field] = float(value)
        except ValueError:
            raise SystemExit(f"--rig {text!r}: {key} needs a number, got {value!r}") from None
    base["name"] = "custom-h{height_m:g}-p{pitch_deg:g}-f{fov_deg:g}".format(**base)
    return registry.get_rig(world_id, base)


@dataclasses.dataclass
class Demo:
    """frames uint8 [N, H, W, 3] from the demonstrator rig; poses float64 [N, 3]; source for messages."""

    frames: np.ndarray
    poses: np.ndarray
    source: str


def record_expert_demo(world_id: str, rig: Any, resolution_px: int, seed: int) -> Demo:
    """The demonstration with its poses, through the same video path training uses (envs.demos)."""
    from envs import demos

    path = demos.cached_demo(world_id, rig, resolution=resolution_px, seed=seed)
    demo = demos.load_demo(path)
    if demo.poses is None:
        raise SystemExit(
            f"{path}: no pose sidecar {demos.sidecar_path(path)}; delete the video to re-record it"
        )
    return Demo(np.asarray(demo.frames), np.asarray(demo.poses, np.float64), str(path))


def shifted_poses(poses: np.ndarray, lateral_m: float = 0.0, yaw_deg: float = 0.0) -> np.ndarray:
    """poses float64 [N, 3] moved ``lateral_m`` to the left of the heading and turned by ``yaw_deg``."""
    out = np.array(poses, np.float64, copy=True)
    out[:, 0] -= np.sin(poses[:, 2]) * lateral_m
    out[:, 1] += np.cos(poses[:, 2]) * lateral_m
    out[:, 2] += np.deg2rad(yaw_deg)
    return out


def render_path(world_id: str, rig: Any, poses: np.ndarray, resolution_px: int) -> np.ndarray:
    """Imitator frames uint8 [N, R, R, 3] at each pose (time_s = step * dt, for hand-held rigs)."""
    import gymnasium

    import envs  # noqa: F401

    env = gymnasium.make(world_id, rig=rig, resolution=resolution_px)
    try:
        env.reset(seed=0)
        dt_s = float(env.unwrapped.dt_s)
        return np.stack(
            [env.unwrapped.render_pose(p, resolution_px, rig, time_s=i * dt_s) for i, p in enumerate(poses)]
        )
    finally:
        env.close()


def reward_along(reward: VoilaReward, frames: np.ndarray) -> dict[str, np.ndarray]:
    """Run the reward along frames [N, H, W, 3] with a zero action -> per-step arrays of length N-1."""
    reward.reset(frames[0])
    rows = [reward.step(frames[t], np.zeros(2), frames[t + 1], False) for t in range(len(frames) - 1)]
    keys = ("F", "V", "matches", "retrieval_index", "lost")
    out = {k: np.asarray([r.terms[k] for r in rows]) for k in keys}
    out["reward"] = np.asarray([r.reward for r in rows])
    return out


def diagnose_frames(
    demo_frames: np.ndarray,
    paths: dict[str, np.ndarray],
    config: VoilaRewardConfig,
    eval_every: int = 1,
    tolerance: int = 3,
    progress: bool = False,
) -> dict[str, Any]:
    """The diagnostics from frames alone (no env): demo [N, H, W, 3]; paths ``on``, ``offset``, ``rotated``
    each [N, H, W, 3] with imitator frame i truly matching demo frame i."""
    reward = VoilaReward(demo_frames, config, demo_source="diagnostics demo")
    det, demo = reward.detector, reward.demo.features
    n = len(demo)
    eval_idx = np.arange(0, n, max(1, eval_every))
    feats = {name: [reward.features(f) for f in frames] for name, frames in paths.items()}

    retrieved = []
    for i in tqdm(eval_idx, desc="retrieval", disable=not progress, leave=False):
        retrieved.append(reward.retriever.search_all(feats["on"][i])[0])
    retrieved = np.asarray(retrieved)
    dens = {
        name: np.asarray([match_density(det, f[i], demo[i]) for i in eval_idx]) for name, f in feats.items()
    }
    far = (eval_idx + n // 2) % n
    unrelated = np.asarray(
        [match_density(det, feats["on"][i], demo[j]) for i, j in zip(eval_idx, far, strict=True)]
    )

    runs = {name: reward_along(reward, frames) for name, frames in paths.items()}
    truth = np.arange(1, n)
    track = runs["on"]["retrieval_index"]
    result: dict[str, Any] = {
        "detector": config.detector,
        "resolution_px": config.resolution_px,
        "n_demo_frames": int(n),
        "n_eval_frames": int(len(eval_idx)),
        "retrieval_accuracy": float(np.mean(np.abs(retrieved - eval_idx) <= tolerance)),
        "tracking_accuracy": float(np.mean(np.abs(track - truth) <= tolerance)),
        "density_unrelated": float(unrelated.mean()),
        "demo_keypoints_mean": float(reward.demo.keypoint_counts.mean()),
    }
    for name, run in runs.items():
        key = "on_path" if name == "on" else name
        result[f"reward_{key}"] = float(run["reward"].mean())
        result[f"F_{key}"] = float(run["F"].mean())
        result[f"lost_{key}"] = float(run["lost"].mean())
        result[f"density_{name}"] = float(dens[name].mean())
    for name in ("offset", "rotated"):
        if name in dens:
            result[f"on_beats_{name}"] = float(np.mean(dens["on"] > dens[name]))
    result["_series"] = {
        "eval_idx": eval_idx,
        "retrieved": retrieved,
        "density": dens,
        "runs": runs,
        "unrelated": unrelated,
    }
    return result


def plot(
    result: dict[str, Any], demo_frames: np.ndarray, paths: dict[str, np.ndarray], title: str, out: Path
):
    """Figure: sample frame pairs, retrieval vs truth, per-step reward, density per path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = result["_series"]
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    n = len(demo_frames)
    picks = np.linspace(0, n - 1, 4).astype(int)
    top = np.concatenate([demo_frames[i] for i in picks], axis=1)
    bottom = np.concatenate([paths["on"][i] for i in picks], axis=1)
    axes[0, 0].imshow(np.concatenate([top, bottom], axis=0))
    axes[0, 0].set_title("demo (top) vs imitator on path (bottom)")
    axes[0, 0].axis("off")
    axes[0, 1].plot(series["eval_idx"], series["retrieved"], ".", label="linear search")
    axes[0, 1].plot(np.arange(1, n), series["runs"]["on"]["retrieval_index"], "-", label="reward tracker")
    axes[0, 1].plot([0, n - 1], [0, n - 1], "k--", lw=0.8, label="truth")
    axes[0, 1].set(
        xlabel="imitator frame",
        ylabel="retrieved demo frame",
        title=f"retrieval acc {result['retrieval_accuracy']:.2f}, tracking {result['tracking_accuracy']:.2f}",
    )
    axes[0, 1].legend()
    for name, run in series["runs"].items():
        axes[1, 0].plot(run["reward"], label=f"{name} (mean {run['reward'].mean():.2f})")
    axes[1, 0].set(xlabel="step", ylabel="reward", title="VOILA reward along each path")
    axes[1, 0].legend()
    names = list(series["density"]) + ["unrelated"]
    values = [series["density"][k].mean() for k in series["density"]] + [series["unrelated"].mean()]
    axes[1, 1].bar(names, values)
    axes[1, 1].set(ylabel="match density vs true demo frame", title="density")
    fig.suptitle(title)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)


def diagnose_world(
    world_id: str,
    demo_rig: str,
    rig: str,
    config: VoilaRewardConfig,
    offset_m: float = 0.75,
    rotate_deg: float = 15.0,
    seed: int = 0,
    demo_resolution_px: int | None = None,
    eval_every: int = 2,
    figure: Path | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Record/load the demo from ``demo_rig``, render ``rig`` along on/offset/rotated paths, diagnose."""
    rig_a, rig_b = parse_rig(demo_rig, world_id), parse_rig(rig, world_id)
    # record at the reward's resolution, as the trainer does (algorithms.voila.train)
    demo_px = demo_resolution_px or config.resolution_px
    demo = record_expert_demo(world_id, rig_a, demo_px, seed)
    render_px = max(config.resolution_px, 64)
    paths = {
        "on": render_path(world_id, rig_b, demo.poses, render_px),
        "offset": render_path(world_id, rig_b, shifted_poses(demo.poses, lateral_m=offset_m), render_px),
        "rotated": render_path(world_id, rig_b, shifted_poses(demo.poses, yaw_deg=rotate_deg), render_px),
    }
    result = diagnose_frames(demo.frames, paths, config, eval_every=eval_every, progress=progress)
    result.update(
        {
            "world": world_id,
            "demo_rig": rig_a.name,
            "rig": rig_b.name,
            "offset_m": offset_m,
            "rotate_deg": rotate_deg,
            "seed": seed,
            "demo_source": demo.source,
        }
    )
    if figure is not None:
        title = f"{world_id}: demo {rig_a.name} -> imitator {rig_b.name}, {config.detector} {config.resolution_px} px"
        plot(result, demo.frames, paths, title, Path(figure))
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m algorithms.voila.diagnose", description=__doc__.split("\n")[0]
    )
    parser.add_argument("world", help="world id, e.g. voila/Road-01-v0 (python -m envs list)")
    parser.add_argument(
        "--demo-rig", required=True, help="demonstrator rig: name or height=..,pitch=..,fov=.."
    )
    parser.add_argument("--rig", required=True, help="imitator rig: name or height=..,pitch=..,fov=..")
    parser.add_argument("--detector", default=VoilaRewardConfig.detector)
    parser.add_argument("--resolution", type=int, default=VoilaRewardConfig.resolution_px, help="reward px")
    parser.add_argument("--offset-m", type=float, default=0.75, help="lateral offset of the off path [m]")
    parser.add_argument("--rotate-deg", type=float, default=15.0, help="yaw of the rotated path [deg]")
    parser.add_argument("--seed", type=int, default=0, help="demonstration seed")
    parser.add_argument("--eval-every", type=int, default=2, help="evaluate retrieval on every k-th frame")
    parser.add_argument("--figure", type=Path, default=None, help="write a PNG figure here")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                        help="other VoilaRewardConfig fields, e.g. --set window_start=0 mnn_ratio=0.95")
    args = parser.parse_args(argv)

    import torch

    torch.set_num_threads(1)  # the reward runs in every env worker; diagnose like it is used
    from algorithms.common.config import ConfigError

    try:
        config = VoilaRewardConfig(detector=args.detector, resolution_px=args.resolution)
        for item in args.set:
            key, sep, value = item.partition("=")
            if not sep:
                raise ConfigError(f"--set {item!r}: expected KEY=VALUE, e.g. window_start=0")
            config.override(key, value)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    result = diagnose_world(
        args.world,
        args.demo_rig,
        args.rig,
        config,
        offset_m=args.offset_m,
        rotate_deg=args.rotate_deg,
        seed=args.seed,
        eval_every=args.eval_every,
        figure=args.figure,
        progress=not args.json,
    )
    result.pop("_series")
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:>22}: {value:.3f}" if isinstance(value, float) else f"{key:>22}: {value}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

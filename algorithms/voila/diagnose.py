"""Reward diagnostics: is VOILA's keypoint reward informative for this world and these two cameras?

Karnan et al., ICRA 2022, sec. III-IV (reward, retrieval). A demonstration is recorded from rig A (``k``
demo frames per control step, ``--frames-per-step``); the imitator's rig B is rendered at the
demonstration's control-rate poses from where imitators start (``replay_start_frame`` s: the demo frame
nearest the earliest of the randomised spawns, so a road demo's run-up is not replayed; the true expert
frame of imitator frame i is ``s + i * k``), on a
laterally offset copy of that path and on a yaw-rotated copy. Reported (frame tolerances in demo frames):

- ``retrieval_accuracy``: fraction of (evaluated) imitator frames whose whole-demo linear search picks a
  frame within +-3 of the truth (the reward's first-frame retrieval).
- ``tracking_accuracy``: fraction of the replay's steps at which the reward's running index i_t (the
  windowed tracker, reset at the first frame and never stopped) is within +-3 of the true frame.
- (``--run-up-m``: road demonstrations start that far before the spawn area, centred and aligned.)
- ``first_frame_within`` / ``first_frame_lead_median``: over ``n_spawns`` randomised env spawns (seeds
  1000..), the share whose first-frame linear search lands within +-3 of the demo frame nearest the
  spawn, and the median lead (retrieved - true) [demo frames]; a lead the forward-only window never undoes.
- ``alive_margin``: ``F_on_path - F_unrelated``, the mean F along the replay minus the mean density of
  the same imitator frames against the demo frame half the demonstration away: how much more the reward
  pays for being on the demonstration than for merely being alive.
- ``reward_beats_offset`` / ``reward_beats_rotated``: fraction of steps whose on-path reward exceeds the
  same step's reward on the offset / rotated path.
- ``reward_on_path`` / ``reward_offset`` / ``reward_rotated``: mean per-step reward ``VoilaReward.step``
  returns along each path, reset at its first frame and never stopped (steps with fewer than
  ``min_matches`` matches score ``done_penalty`` and are counted in ``lost_*``).
- ``density_on`` / ``density_offset`` / ``density_rotated`` / ``density_unrelated``: mean match density
  against the true demo frame (unrelated: the demo frame half the demonstration away).
- ``on_beats_offset`` / ``on_beats_rotated``: fraction of frames whose density against the true frame is
  higher on the path than off it.

    python -m algorithms.voila.diagnose voila/Road-01-v0 --demo-rig truck --rig car --json
    python -m algorithms.voila.diagnose voila/Hallway-v0 --demo-rig human --rig height=0.3,pitch=10
    python -m algorithms.voila.diagnose voila/Road-01-v0 --demo-rig truck --rig car --frames-per-step 1
    python -m algorithms.voila.diagnose voila/Road-01-v0 --demo my_dashcam.mp4 --rig car   # a user's video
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
class DiagnosticDemo:
    """frames uint8 [N, H, W, 3] from the demonstrator rig; poses float64 [N, 3] (None for a user's video
    without a sidecar); source for messages; frames_per_step demo frames per imitator control step."""

    frames: np.ndarray
    poses: np.ndarray | None
    source: str
    frames_per_step: int = 1


def record_expert_demo(world_id: str, rig: Any, resolution_px: int, seed: int, frames_per_step: int = 1,
                       run_up_m: float = 0.0) -> DiagnosticDemo:
    """The demonstration with its poses, through the same video path training uses (envs.demos); pass the
    run's ``demo.frames_per_step`` and ``demo.run_up_m`` to get the demo the benchmark trains on."""
    from envs import demos

    path = demos.cached_demo(world_id, rig, resolution=resolution_px, seed=seed, frames_per_step=frames_per_step,
                             run_up_m=run_up_m)
    demo = demos.load_demo(path)
    if demo.poses is None:
        raise SystemExit(
            f"{path}: no pose sidecar {demos.sidecar_path(path)}; delete the video to re-record it"
        )
    return DiagnosticDemo(np.asarray(demo.frames), np.asarray(demo.poses, np.float64), str(path), frames_per_step)


def load_user_demo(path: Path, resolution_px: int) -> DiagnosticDemo:
    """A demonstration video given by the user (``--demo``): frames, and poses if it has a pose sidecar.

    Runs the content checks of :mod:`envs.demos` where it has them (``check_demo``), else load_demo's own.
    """
    from envs import demos

    demo = demos.load_demo(path, resolution=resolution_px)
    check = getattr(demos, "check_demo", None)
    if check is not None:
        check(demo, path)
    k = int(demo.meta.get("frames_per_step", 1))
    poses = None if demo.poses is None else np.asarray(demo.poses, np.float64)
    return DiagnosticDemo(np.asarray(demo.frames), poses, str(path), k)


def nearest_demo_frame(demo_poses: np.ndarray, pose: np.ndarray) -> int:
    """Index of the demo pose [N, 3] nearest (in x, y) to ``pose`` [3]: a spawn's true demo frame (scoring only)."""
    return int(np.argmin(np.linalg.norm(demo_poses[:, :2] - np.asarray(pose)[None, :2], axis=1)))


def render_spawns(world_id: str, rig: Any, resolution_px: int, n_spawns: int, first_seed: int = 1000
                  ) -> tuple[np.ndarray, np.ndarray]:
    """First imitator frames of ``n_spawns`` seeded env resets: frames uint8 [S, R, R, 3], poses float64 [S, 3]."""
    import gymnasium

    import envs  # noqa: F401

    env = gymnasium.make(world_id, rig=rig, resolution=resolution_px)
    frames, poses = [], []
    try:
        for s in range(n_spawns):
            _, info = env.reset(seed=first_seed + s)
            poses.append(np.asarray(info["pose"], np.float64))
            frames.append(env.unwrapped.render_pose(info["pose"], resolution_px, rig, time_s=0.0))
    finally:
        env.close()
    return np.stack(frames), np.stack(poses)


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


def first_frame_leads(reward: VoilaReward, spawn_frames: np.ndarray, spawn_truth: np.ndarray) -> np.ndarray:
    """Lead (retrieved - true demo frame) of the reward's first-frame search for each spawn frame -> int [S]."""
    found = [reward.retriever.search_all(reward.features(f))[0] for f in spawn_frames]
    return np.asarray(found, np.int64) - np.asarray(spawn_truth, np.int64)


def diagnose_frames(
    demo_frames: np.ndarray,
    paths: dict[str, np.ndarray],
    config: VoilaRewardConfig,
    eval_every: int = 1,
    tolerance: int = 3,
    progress: bool = False,
    frames_per_step: int = 1,
    spawn_frames: np.ndarray | None = None,
    spawn_truth: np.ndarray | None = None,
    first_true_frame: int = 0,
) -> dict[str, Any]:
    """The diagnostics from frames alone (no env): demo [N, H, W, 3]; paths ``on``, ``offset``, ``rotated``
    each [M, H, W, 3] with imitator frame i truly matching demo frame
    ``min(first_true_frame + i * frames_per_step, N - 1)``;
    optional spawn frames [S, H, W, 3] with their true demo frames int [S]. Tolerances in demo frames."""
    k = int(frames_per_step)
    if k < 1:
        raise ValueError(f"frames_per_step must be >= 1, got {frames_per_step}")
    reward = VoilaReward(demo_frames, config, demo_source="diagnostics demo")
    det, demo = reward.detector, reward.demo.features
    n = len(demo)
    m = len(paths["on"])
    eval_idx = np.arange(0, m, max(1, eval_every))
    true_of = np.minimum(first_true_frame + eval_idx * k, n - 1)  # the demo frame each evaluated frame shows
    feats = {name: [reward.features(f) for f in frames] for name, frames in paths.items()}

    retrieved = []
    for i in tqdm(eval_idx, desc="retrieval", disable=not progress, leave=False):
        retrieved.append(reward.retriever.search_all(feats["on"][i])[0])
    retrieved = np.asarray(retrieved)
    dens = {
        name: np.asarray([match_density(det, f[i], demo[j]) for i, j in zip(eval_idx, true_of, strict=True)])
        for name, f in feats.items()
    }
    far = (true_of + n // 2) % n
    unrelated = np.asarray(
        [match_density(det, feats["on"][i], demo[j]) for i, j in zip(eval_idx, far, strict=True)]
    )

    runs = {name: reward_along(reward, frames) for name, frames in paths.items()}
    truth = np.minimum(first_true_frame + np.arange(1, m) * k, n - 1)
    track = runs["on"]["retrieval_index"]
    result: dict[str, Any] = {
        "detector": config.detector,
        "resolution_px": config.resolution_px,
        "frames_per_step": k,
        "replay_start_frame": int(first_true_frame),
        "n_demo_frames": int(n),
        "n_replay_steps": int(m - 1),
        "n_eval_frames": int(len(eval_idx)),
        "retrieval_accuracy": float(np.mean(np.abs(retrieved - true_of) <= tolerance)),
        "tracking_accuracy": float(np.mean(np.abs(track - truth) <= tolerance)),
        "density_unrelated": float(unrelated.mean()),
        "F_unrelated": float(unrelated.mean()),
        "demo_keypoints_mean": float(reward.demo.keypoint_counts.mean()),
    }
    for name, run in runs.items():
        key = "on_path" if name == "on" else name
        result[f"reward_{key}"] = float(run["reward"].mean())
        result[f"F_{key}"] = float(run["F"].mean())
        result[f"lost_{key}"] = float(run["lost"].mean())
        result[f"density_{name}"] = float(dens[name].mean())
    result["alive_margin"] = result["F_on_path"] - result["F_unrelated"]
    for name in ("offset", "rotated"):
        if name in dens:
            result[f"on_beats_{name}"] = float(np.mean(dens["on"] > dens[name]))
            result[f"reward_beats_{name}"] = float(np.mean(runs["on"]["reward"] > runs[name]["reward"]))
    leads = np.zeros(0, np.int64)
    if spawn_frames is not None and len(spawn_frames):
        if spawn_truth is None or len(spawn_truth) != len(spawn_frames):
            raise ValueError("spawn_truth must give one true demo frame per spawn frame")
        leads = first_frame_leads(reward, spawn_frames, spawn_truth)
        result["n_spawns"] = int(len(leads))
        result["first_frame_within"] = float(np.mean(np.abs(leads) <= tolerance))
        result["first_frame_lead_median"] = float(np.median(leads))
    result["_series"] = {
        "eval_idx": eval_idx,
        "true_of": true_of,
        "truth": truth,
        "retrieved": retrieved,
        "density": dens,
        "runs": runs,
        "unrelated": unrelated,
        "leads": leads,
    }
    return result


def demo_only(demo_frames: np.ndarray, config: VoilaRewardConfig, gap_frames: int = 1) -> dict[str, Any]:
    """What a demonstration without poses allows: its keypoints and how distinct its frames are.

    ``density_next``: mean density of frame i against frame i + ``gap_frames``; ``density_unrelated``:
    against the frame half the demonstration away (the floor a lost imitator is still paid).
    """
    reward = VoilaReward(demo_frames, config, demo_source="diagnostics demo")
    det, feats = reward.detector, reward.demo.features
    n = len(feats)
    idx = np.arange(0, max(n - gap_frames, 1))
    nxt = [match_density(det, feats[i], feats[min(i + gap_frames, n - 1)]) for i in idx]
    far = [match_density(det, feats[i], feats[(i + n // 2) % n]) for i in idx]
    return {
        "detector": config.detector,
        "resolution_px": config.resolution_px,
        "n_demo_frames": int(n),
        "demo_keypoints_mean": float(reward.demo.keypoint_counts.mean()),
        "density_next": float(np.mean(nxt)),
        "density_unrelated": float(np.mean(far)),
    }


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
    k = int(result.get("frames_per_step", 1))
    picks = np.linspace(0, len(paths["on"]) - 1, 4).astype(int)
    first = int(result.get("replay_start_frame", 0))
    top = np.concatenate([demo_frames[min(first + i * k, n - 1)] for i in picks], axis=1)
    bottom = np.concatenate([paths["on"][i] for i in picks], axis=1)
    axes[0, 0].imshow(np.concatenate([top, bottom], axis=0))
    axes[0, 0].set_title("demo (top) vs imitator on path (bottom)")
    axes[0, 0].axis("off")
    m = len(series["runs"]["on"]["retrieval_index"]) + 1
    axes[0, 1].plot(series["eval_idx"], series["retrieved"], ".", label="linear search")
    axes[0, 1].plot(np.arange(1, m), series["runs"]["on"]["retrieval_index"], "-", label="reward tracker")
    axes[0, 1].plot(np.arange(1, m), series["truth"], "k--", lw=0.8, label="truth")
    axes[0, 1].set(
        xlabel="imitator frame (control step)",
        ylabel="retrieved demo frame",
        title=f"retrieval {result['retrieval_accuracy']:.2f}, tracking {result['tracking_accuracy']:.2f}",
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
    demo_rig: str | None,
    rig: str,
    config: VoilaRewardConfig,
    offset_m: float = 0.75,
    rotate_deg: float = 15.0,
    seed: int = 0,
    demo_resolution_px: int | None = None,
    eval_every: int = 2,
    figure: Path | None = None,
    progress: bool = True,
    frames_per_step: int = 1,
    n_spawns: int = 20,
    demo_path: Path | None = None,
    run_up_m: float = 0.0,
) -> dict[str, Any]:
    """Record/load the demo from ``demo_rig`` (or read ``demo_path``), render ``rig`` along the on/offset/
    rotated paths at the demo's control-rate poses and at ``n_spawns`` randomised spawns, diagnose."""
    from envs import registry

    registry.get_world(world_id)  # unknown world: UnknownWorldError before any rendering
    rig_b = parse_rig(rig, world_id)
    # record at the reward's resolution, as the trainer does (algorithms.voila.train)
    demo_px = demo_resolution_px or config.resolution_px
    if demo_path is not None:
        demo = load_user_demo(Path(demo_path), demo_px)
        demo_name = Path(demo_path).name
    else:
        if demo_rig is None:
            raise SystemExit("diagnose: give --demo-rig RIG (record the expert) or --demo PATH (your own video)")
        rig_a = parse_rig(demo_rig, world_id)
        demo = record_expert_demo(world_id, rig_a, demo_px, seed, frames_per_step=frames_per_step, run_up_m=run_up_m)
        demo_name = rig_a.name
    info = {"world": world_id, "demo_rig": demo_name, "rig": rig_b.name, "seed": seed, "demo_source": demo.source,
            "run_up_m": None if demo_path is not None else run_up_m}
    if demo.poses is None:  # a user's video without a pose sidecar: nothing to render the imitator along
        result = demo_only(demo.frames, config)
        result.update(info, note="no pose sidecar: only the demonstration's own checks")
        return result
    k = demo.frames_per_step
    render_px = max(config.resolution_px, 64)
    spawn_frames = spawn_truth = None
    start = 0
    if n_spawns > 0:
        spawn_frames, spawn_poses = render_spawns(world_id, rig_b, render_px, n_spawns)
        spawn_truth = np.asarray([nearest_demo_frame(demo.poses, p) for p in spawn_poses])
        # the replay drives the expert path from where imitators start: with a run-up the demo begins
        # before the spawn area, and no imitator ever starts in the run-up
        start = int(spawn_truth.min()) // k * k
    control_poses = demo.poses[start::k]  # the imitator acts once per k demo frames
    paths = {
        "on": render_path(world_id, rig_b, control_poses, render_px),
        "offset": render_path(world_id, rig_b, shifted_poses(control_poses, lateral_m=offset_m), render_px),
        "rotated": render_path(world_id, rig_b, shifted_poses(control_poses, yaw_deg=rotate_deg), render_px),
    }
    result = diagnose_frames(demo.frames, paths, config, eval_every=eval_every, progress=progress,
                             frames_per_step=k, spawn_frames=spawn_frames, spawn_truth=spawn_truth,
                             first_true_frame=start)
    result.update(info, offset_m=offset_m, rotate_deg=rotate_deg)
    if figure is not None:
        title = f"{world_id}: demo {demo_name} (x{k}) -> imitator {rig_b.name}, {config.detector} {config.resolution_px} px"
        plot(result, demo.frames, paths, title, Path(figure))
    return result


def main(argv: list[str] | None = None) -> int:
    from core.quiet import import_quietly

    import_quietly("pybullet")  # its C banner would come before any one-line error
    parser = argparse.ArgumentParser(
        prog="python -m algorithms.voila.diagnose", description=__doc__.split("\n")[0]
    )
    parser.add_argument("world", help="world id, e.g. voila/Road-01-v0 (python -m envs list)")
    parser.add_argument("--demo-rig", default=None,
                        help="demonstrator rig: name or height=..,pitch=..,fov=.. (required without --demo)")
    parser.add_argument("--demo", type=Path, default=None, metavar="PATH",
                        help="your own demonstration video instead of recording the expert (with a "
                             ".poses.json sidecar for the path diagnostics)")
    parser.add_argument("--rig", required=True, help="imitator rig: name or height=..,pitch=..,fov=..")
    parser.add_argument("--detector", default=VoilaRewardConfig.detector)
    parser.add_argument("--resolution", type=int, default=VoilaRewardConfig.resolution_px, help="reward px")
    parser.add_argument("--frames-per-step", type=int, default=2,
                        help="demo frames recorded per imitator control step (camera rate / control rate); "
                             "default 2, the benchmark's demo.frames_per_step")
    parser.add_argument("--run-up-m", type=float, default=6.0,
                        help="road demos start this far before the spawn area, aligned (default 6, the "
                             "benchmark's demo.run_up_m; 0 = the demonstrator's seeded spawn)")
    parser.add_argument("--spawns", type=int, default=20, help="randomised spawns for the first-frame lead")
    parser.add_argument("--offset-m", type=float, default=0.75, help="lateral offset of the off path [m]")
    parser.add_argument("--rotate-deg", type=float, default=15.0, help="yaw of the rotated path [deg]")
    parser.add_argument("--seed", type=int, default=0, help="demonstration seed")
    parser.add_argument("--eval-every", type=int, default=2, help="evaluate retrieval on every k-th frame")
    parser.add_argument("--figure", type=Path, default=None, help="write a PNG figure here")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="another VoilaRewardConfig field, e.g. --set window_start=0 (repeatable)")
    args = parser.parse_args(argv)
    if args.demo is None and args.demo_rig is None:
        parser.error("give --demo-rig RIG (record the expert from that rig) or --demo PATH (your own video)")
    if args.spawns < 0:
        parser.error(f"--spawns must be >= 0, got {args.spawns}")

    import torch

    torch.set_num_threads(1)  # the reward runs in every env worker; diagnose like it is used
    from core.config import ConfigError, parse_overrides
    from envs.demos import DemoError
    from envs.registry import UnknownRigError, UnknownWorldError

    try:
        config = VoilaRewardConfig(detector=args.detector, resolution_px=args.resolution)
        config.apply(parse_overrides(args.set, example="window_start=0"))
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
            frames_per_step=args.frames_per_step,
            n_spawns=args.spawns,
            demo_path=args.demo,
            run_up_m=args.run_up_m,
        )
    except (UnknownWorldError, UnknownRigError) as err:
        # KeyError's str() quotes its message; print the message itself
        print(f"error: {err.args[0] if err.args else err}", file=sys.stderr)
        return 2
    except (ConfigError, DemoError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    result.pop("_series", None)
    found = verdict(result)
    if args.json:
        print(json.dumps({"verdict": found, **result}))
    else:
        for name, line in found.items():
            print(f"{name:>24}: {line}")
        print()
        for key, value in result.items():
            print(f"{key:>24}: {value:.3f}" if isinstance(value, float) else f"{key:>24}: {value}")
    return 0


TRACKS_MIN = 0.8
"""Least ``tracking_accuracy`` at which the reward "tracks" the demonstration: the road's cameras up to 2.8 m
track at 0.98-1.00 and are learned beyond the controls; at 3.6 m (0.60-0.77) the verdicts begin to thin out."""
BEATS_OFF_PATH_MIN = 0.5
"""Least share of steps at which the on-path reward beats the offset and the rotated path's for "informative"."""


def verdict(result: dict[str, Any]) -> dict[str, str]:
    """What the numbers say, first, with the thresholds used: ``tracks``, ``informative`` and where to measure
    ``pays parking`` (the rollout bank: whole behaviours, which one replay cannot score)."""
    parking = ("not measured here (one replay); python -m benchmarks.diagnostics.rewards --worlds WORLD scores "
               "whole behaviours, stopping included")
    if "tracking_accuracy" not in result or "alive_margin" not in result:  # a video without its poses
        return {"tracks": "not measured (the video has no pose sidecar to replay)",
                "informative": "not measured (the video has no pose sidecar to replay)", "pays parking": parking}
    tracking = float(result["tracking_accuracy"])
    beats = [float(result[k]) for k in ("reward_beats_offset", "reward_beats_rotated") if k in result]
    margin = float(result["alive_margin"])
    informative = bool(beats) and min(beats) >= BEATS_OFF_PATH_MIN and margin > 0
    return {
        "tracks": f"{'yes' if tracking >= TRACKS_MIN else 'no'} (tracking_accuracy {tracking:.2f}, "
                  f"threshold {TRACKS_MIN:g})",
        "informative": f"{'yes' if informative else 'no'} (on-path reward beats the offset / rotated path on "
                       f"{' / '.join(f'{b:.2f}' for b in beats) or 'n/a'} of steps, threshold {BEATS_OFF_PATH_MIN:g}; "
                       f"alive_margin {margin:+.3f}, threshold > 0)",
        "pays parking": parking,
    }


if __name__ == "__main__":
    sys.exit(main())

"""A tiny stand-in world provider and algorithms for the harness's own tests (never used by the product).

Two straight 10 m "worlds" (one train, one held out) and an algorithm whose rollouts are the expert's path
plus seeded lateral noise, so cells take milliseconds (or ``STANDIN_SLEEP_S`` seconds, to be killed mid-way)
and the Hausdorff numbers are known: on world B the stand-in is offset by ``OFFSET_B_M`` more.

``install()`` registers the suite ``standin`` (and ``standin-fail``, with an algorithm that raises, and
``standin-enc``, whose learner loads the shared encoder) and the
algorithms in the product's registries of *this* process; cells carry their AlgorithmEntry, whose
functions live in this module, so spawned and Ray workers import them from here.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from benchmarks.experiment.suites import SUITES, Entry, Suite
from benchmarks.runner.entries import ALGORITHMS, AlgorithmEntry, EvalEpisode

HERE = Path(__file__).resolve().parent
WORLDS = {"standin/Line-A-v0": "train", "standin/Line-B-v0": "heldout"}
OFFSET_B_M = 1.0
NOISE_M = 0.05


class StandInProvider:
    def check(self, world_id: str) -> None:
        if world_id not in WORLDS:
            raise KeyError(f"unknown world {world_id!r}; valid ids: {', '.join(WORLDS)}")

    def split(self, world_id: str) -> str:
        return WORLDS[world_id]

    def imitator_rig(self, world_id: str) -> str:
        return "low"

    def demonstrator_rig(self, world_id: str) -> str:
        return "high"

    def expert_xy(self, world_id: str, seed: int) -> np.ndarray:
        x = np.linspace(0.0, 10.0, 21)
        return np.stack([x, np.zeros_like(x)], axis=1)

    def demo_path(self, world_id: str, rig: str, resolution_px: int, seed: int, frames_per_step: int = 1,
                  run_up_m: float = 0.0, lossless: bool = False) -> Path:
        """A real (tiny) video, so the harness's demo checks run on it: seeded noise, 8 frames of 32 px."""
        root = Path(os.environ.get("VOILA_CACHE", "/tmp")) / "standin-demos"
        path = root / f"{world_id.replace('/', '_')}-{rig}-s{seed}.mp4"
        if not path.is_file():
            root.mkdir(parents=True, exist_ok=True)
            write_noise_video(path, seed=seed)
        return path


def write_noise_video(path: Path, seed: int = 0, n_frames: int = 8, side_px: int = 32) -> Path:
    """Seeded random frames as an mp4 (written under a temporary name, then renamed: runs may race)."""
    import cv2

    rng = np.random.default_rng(seed)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.mp4")
    writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), 10, (side_px, side_px))
    for _ in range(n_frames):
        writer.write(rng.integers(0, 255, (side_px, side_px, 3), dtype=np.uint8))
    writer.release()
    os.replace(tmp, path)
    return path


def train_line(ctx):
    """Sleeps (to be killable mid-cell), logs an SB3-style progress.csv and a stand-in model.zip, returns its
    noise level."""
    time.sleep(float(os.environ.get("STANDIN_SLEEP_S", "0")))
    steps = np.arange(1, 6) * 10
    lines = ["time/total_timesteps,rollout/ep_rew_mean"] + [f"{s},{s / 10 + ctx.seed}" for s in steps]
    (ctx.train_dir / "progress.csv").write_text("\n".join(lines) + "\n")
    (ctx.train_dir / "model.zip").write_bytes(os.urandom(64))  # "weights": what git does not carry
    demos = [str(p) for p in ctx.demo_path_list()] if ctx.demo_paths else []  # references get none
    (ctx.train_dir / "demos.txt").write_text("\n".join(demos) + "\n")  # what the cell trained on
    return {"noise_m": NOISE_M, "demos": demos, "pid": os.getpid()}


def evaluate_line(trained, ctx, world_id, seeds):
    episodes = []
    for s in seeds:
        rng = np.random.default_rng(s)
        xy = ctx.expert_xy[world_id].copy()
        xy[:, 1] += rng.normal(0.0, trained["noise_m"], size=len(xy)) + (OFFSET_B_M if "Line-B" in world_id else 0)
        episodes.append(EvalEpisode(xy, collided=False, length_steps=len(xy) - 1, return_=1.0))
    return episodes


def train_line_encoded(ctx):
    """:func:`train_line` after "loading" the driver's shared encoder: records the spec it was given, as
    ``CellContext.load_encoder`` does (no weights exist: the tests fake the driver's spec)."""
    spec = ctx.encoder_spec
    ctx.rae_used = {"key": spec["key"], "sha256": spec["sha256"], "folder": "standin", "seed": spec["seed"]}
    return train_line(ctx)


def train_broken(ctx):
    raise RuntimeError("stand-in failure on purpose")


LINE = AlgorithmEntry("line", "stand-in learner", train_line, evaluate_line, needs_demo=True, needs_encoder=False)
LINE_REF = AlgorithmEntry("line-ref", "stand-in reference", train_line, evaluate_line, needs_demo=False,
                          needs_encoder=False)
LINE_ENCODED = AlgorithmEntry("line-enc", "stand-in learner on the shared encoder", train_line_encoded,
                              evaluate_line, needs_demo=False, needs_encoder=True)
BROKEN = AlgorithmEntry("broken", "always fails", train_broken, evaluate_line, needs_demo=False,
                        needs_encoder=False)


def suite(name: str = "standin", entries=None) -> Suite:
    entries = entries or (Entry("line", "matched"), Entry("line", "mismatched"), Entry("line-ref", "none"))
    return Suite(name, "stand-in", ("standin/Line-A-v0",), tuple(WORLDS), tuple(entries),
                 figure_algorithms=("line", "line-ref"), provider=StandInProvider())


def cli_args(results: Path, *extra: str, suite: str = "standin") -> list[str]:
    """``python -m benchmarks.run`` arguments for a stand-in suite at the smoke profile under ``results``."""
    return ["--suite", suite, "--profile", "smoke", "--results-dir", str(results), "--quiet", *extra]


def install() -> None:
    for entry in (LINE, LINE_REF, LINE_ENCODED, BROKEN):
        ALGORITHMS[entry.name] = entry
    SUITES["standin"] = suite()
    SUITES["standin-fail"] = suite("standin-fail", (Entry("line", "matched"), Entry("broken", "none")))
    SUITES["standin-enc"] = suite("standin-enc", (Entry("line-enc", "none"), Entry("line-ref", "none")))
    SUITES["standin-enc2"] = suite("standin-enc2", (Entry("line-enc", "matched"), Entry("line-enc", "mismatched"),
                                                    Entry("line-ref", "none")))


def uninstall() -> None:
    for name in ("line", "line-ref", "line-enc", "broken"):
        ALGORITHMS.pop(name, None)
    for name in ("standin", "standin-fail", "standin-enc", "standin-enc2"):
        SUITES.pop(name, None)


if __name__ == "__main__":  # python harness_standin.py ARGS...: the CLI with the stand-ins installed
    import sys

    from benchmarks.runner.driver import main
    from tests.benchmarks import (
        harness_standin,  # the importable module, not __main__: workers unpickle entries by module name
    )

    harness_standin.install()
    sys.exit(main(sys.argv[1:]))

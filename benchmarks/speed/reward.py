"""``python -m benchmarks.speed reward``: VOILA reward cost per step vs bare keypoint detection.

One reward step detects keypoints in O_{t+1} and matches them against the 3 window frames (plus Ô^e
for O_t when it was not matched before); retrieval and bookkeeping should add little, so the target is
reward / detection <= 1.2x. Both are timed on the same frames, interleaved, in the same process.
Frames are a synthetic textured "drive" (cv2-drawn shapes), so no env is needed.
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

TARGET_RATIO = 1.2


def _drive_frames(n_frames: int, size_px: int, seed: int = 0) -> np.ndarray:
    """uint8 [N, S, S, 3]: crops of a random shape strip sliding 6 px per frame (consecutive overlap)."""
    rng = np.random.default_rng(seed)
    height, width = 128, 128 + 6 * n_frames
    strip = np.full((height, width, 3), 120, np.uint8)
    for _ in range(width // 3):
        colour = tuple(int(c) for c in rng.integers(0, 256, 3))
        x, y = int(rng.integers(0, width)), int(rng.integers(0, height))
        if rng.random() < 0.5:
            cv2.circle(strip, (x, y), int(rng.integers(3, 16)), colour, -1)
        else:
            cv2.rectangle(
                strip, (x, y), (x + int(rng.integers(4, 28)), y + int(rng.integers(4, 28))), colour, -1
            )
    crops = [strip[:, 6 * i : 6 * i + height] for i in range(n_frames)]
    return np.stack([cv2.resize(c, (size_px, size_px), interpolation=cv2.INTER_AREA) for c in crops])


def measure(detector: str, resolution_px: int, n_steps: int, repeats: int) -> dict[str, float]:
    """Median ms per step of ``VoilaReward.step`` and of ``detector.detect`` on the same frames."""
    from algorithms.voila.reward import VoilaReward, VoilaRewardConfig, resize_frame

    frames = _drive_frames(n_steps + 1, resolution_px)
    reward = VoilaReward(
        frames, VoilaRewardConfig(detector=detector, resolution_px=resolution_px, min_matches=0)
    )
    action = np.zeros(2, np.float32)
    detect_ms, step_ms = [], []
    for _ in range(repeats):
        reward.reset(frames[0])
        for t in range(n_steps):
            start = time.perf_counter()
            reward.detector.detect(resize_frame(frames[t + 1], resolution_px))
            detect_ms.append((time.perf_counter() - start) * 1e3)
            start = time.perf_counter()
            reward.step(frames[t], action, frames[t + 1], False)
            step_ms.append((time.perf_counter() - start) * 1e3)
    detect, step = float(np.median(detect_ms)), float(np.median(step_ms))
    return {"detect_ms": detect, "reward_ms": step, "ratio": step / detect}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.speed reward", description=__doc__)
    parser.add_argument("--detectors", default="sift,orb,xfeat", help="comma-separated detector names")
    parser.add_argument("--resolutions", default="64,84,128", help="comma-separated reward resolutions [px]")
    parser.add_argument("--steps", type=int, default=40, help="reward steps per repeat")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1, help="torch threads (XFeat); 1 on a shared machine")
    args = parser.parse_args(argv)

    import torch

    torch.set_num_threads(args.threads)
    cv2.setNumThreads(1)
    rows = []
    print(f"{'detector':>8} {'px':>4} {'detect ms':>10} {'reward ms':>10} {'ratio':>6}")
    for detector in [d for d in args.detectors.split(",") if d]:
        for px in [int(p) for p in args.resolutions.split(",") if p]:
            row = measure(detector, px, args.steps, args.repeats)
            rows.append(row)
            print(
                f"{detector:>8} {px:>4} {row['detect_ms']:>10.2f} {row['reward_ms']:>10.2f} {row['ratio']:>6.2f}"
            )
    worst = max(r["ratio"] for r in rows)
    print(f"ratio reward/detection (worst row): {worst:.2f}x (target <= {TARGET_RATIO}x)")
    return 0

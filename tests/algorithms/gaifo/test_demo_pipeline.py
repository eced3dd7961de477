"""One pipeline for every frame GAIfO sees: a demonstration recorded for GAIfO (lossless, at the policy's
resolution) cannot be told from the learner's live renders at the same poses by a linear probe.

Control: the old path (rendered at 128 px, mp4, resized to 64 px) on the same poses is run through the
same probe, so the test would notice a probe too weak to tell anything apart.
"""

import gymnasium
import numpy as np
import pytest
import torch

from envs.demos import _write_video, load_demo
from envs.experts import run_reference

WORLD, RIG, POLICY_PX = "voila/Road-01-v0", "car", 64
AUC_MAX = 0.6
STEPS = 60  # the first 60 expert steps: enough pixels per pose, seconds instead of a whole episode


def _auc(scores_pos: np.ndarray, scores_neg: np.ndarray) -> float:
    """ROC AUC = P(score_pos > score_neg) + 0.5 P(tie) (Mann-Whitney), exact over all pairs."""
    diff = scores_pos[:, None] - scores_neg[None, :]
    return float((diff > 0).mean() + 0.5 * (diff == 0).mean())


def _probe_auc(demo: np.ndarray, live: np.ndarray, seed: int = 0) -> float:
    """Held-out AUC of a logistic regression (torch, full-batch Adam) on pixels: demo = 1, live = 0.

    demo, live: uint8 [N, H, W, 3] at the same poses; even poses train, odd poses test (no pose in both).
    """
    x = torch.as_tensor(np.concatenate([demo, live]).reshape(2 * len(demo), -1), dtype=torch.float32) / 255.0
    x = (x - x.mean(0)) / (x.std(0) + 1e-3)
    y = torch.cat([torch.ones(len(demo)), torch.zeros(len(live))])
    pose = torch.cat([torch.arange(len(demo))] * 2)
    train, test = pose % 2 == 0, pose % 2 == 1
    gen = torch.Generator().manual_seed(seed)
    w = (0.01 * torch.randn(x.shape[1], generator=gen)).requires_grad_(True)
    b = torch.zeros((), requires_grad=True)
    opt = torch.optim.Adam([w, b], lr=1e-2)
    for _ in range(200):
        loss = torch.nn.functional.binary_cross_entropy_with_logits(x[train] @ w + b, y[train]) + 1e-4 * w.square().sum()
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        s = x[test] @ w + b
    return _auc(s[y[test] == 1].numpy(), s[y[test] == 0].numpy())


def _live_frames(poses: np.ndarray) -> np.ndarray:
    """The learner's path: the env at the policy's resolution rendering each pose (no codec)."""
    env = gymnasium.make(WORLD, rig=RIG, resolution=POLICY_PX)
    try:
        env.reset(seed=0)
        return np.stack([env.unwrapped.render_pose(p) for p in poses])
    finally:
        env.close()


def _recorded(tmp_path, resolution_px: int, suffix: str):
    """The recorder's path (record_demo): expert frames rendered at ``resolution_px``, written as
    ``suffix`` by the demo writer, read back by load_demo at the policy's resolution; plus the poses."""
    env = gymnasium.make(WORLD, rig=RIG, resolution=resolution_px)
    try:
        episode = run_reference(env, "expert", seed=0, max_steps=STEPS)
    finally:
        env.close()
    path = tmp_path / f"demo-{resolution_px}px{suffix}"
    _write_video(path, episode.frames, fps=10.0)
    return load_demo(path, resolution=POLICY_PX).frames, episode.poses


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("demos")
    return _recorded(tmp, POLICY_PX, ".mkv"), _recorded(tmp, 128, ".mp4")


def test_lossless_policy_px_demo_is_the_learners_frames(demos):
    (frames, poses), _ = demos
    live = _live_frames(poses)
    np.testing.assert_array_equal(frames, live)  # bit-exact: same renderer, same size, no codec loss
    assert _probe_auc(frames, live) <= AUC_MAX


def test_probe_tells_the_old_mp4_path_apart(demos):
    """The control: 128 px -> mp4 -> 64 px frames differ from live renders, and the same probe sees it."""
    _, (frames, poses) = demos
    live = _live_frames(poses)
    assert np.abs(frames.astype(int) - live).mean() > 1.0  # measured 7.3/255 on whole episodes
    assert _probe_auc(frames, live) > 0.8


def test_unknown_demo_suffix_fails_clearly(tmp_path):
    from envs.demos import DemoError, record_demo

    with pytest.raises(DemoError, match="no codec"):
        _write_video(tmp_path / "x.webm", np.zeros((2, 8, 8, 3), np.uint8), fps=10.0)
    with pytest.raises(DemoError, match=r"\.mkv"):
        record_demo(WORLD, RIG, tmp_path / "x.avi", resolution=POLICY_PX)

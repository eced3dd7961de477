"""The rollout bank and its scoring (benchmarks.diagnostics.reward_bank, benchmarks.diagnostics.rewards): known orders give known taus,
a recipe rebuilds its bank exactly, and a reward that pays every step pays parking (and the report says so)."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.diagnostics.reward_bank import Bank, BankRollout, build_bank, load_bank, recipe_for, save_bank
from benchmarks.diagnostics.rewards import (
    RewardRun,
    discriminator_run,
    markdown_report,
    oracle_run,
    parking_verdict,
    score_bank,
    summarise,
    train_discriminator,
    until_first_done,
)


def hand_rollout(name: str, kind: str, speeds_mps: list[float], terminated: bool = False) -> BankRollout:
    """A rollout whose progress per step is ``speeds_mps`` (1 s steps) with blank 8 px frames."""
    n = len(speeds_mps)
    progress = np.concatenate([[0.0], np.cumsum(speeds_mps)])
    poses = np.column_stack([progress, np.zeros(n + 1), np.zeros(n + 1)])
    frames = np.zeros((n + 1, 8, 8, 3), np.uint8)
    return BankRollout(name=name, kind=kind, poses=poses, actions=np.zeros((n, 2), np.float32), progress_m=progress,
                       terminated=terminated, frames=frames, policy_frames=frames)


def hand_bank() -> list[BankRollout]:
    """Known order of true progress: expert 10 m > noisy 8 > park-50% 5 > park-25% 2.5 > zero 1 > backwards -10."""
    return [
        hand_rollout("expert", "expert", [1.0] * 10),
        hand_rollout("noise-1", "noise", [0.8] * 10),
        hand_rollout("park-50%", "park", [1.0] * 5 + [0.0] * 15),
        hand_rollout("park-25%", "park", [1.0] * 2 + [0.5] + [0.0] * 17),
        hand_rollout("zero-action", "zero", [0.5, 0.5], terminated=True),
        hand_rollout("backwards", "backwards", [-1.0] * 10),
    ]


def test_true_progress_ranks_with_tau_one_and_its_negation_with_minus_one():
    bank = hand_bank()
    returns = score_bank(bank, {"progress": oracle_run,
                                "negated": lambda r: RewardRun(-oracle_run(r).rewards)}, world="hand", camera="c")
    summary = summarise(returns).set_index("reward")
    assert summary.loc["progress", "kendall_tau"] == pytest.approx(1.0)
    assert summary.loc["negated", "kendall_tau"] == pytest.approx(-1.0)
    assert bool(summary.loc["progress", "expert_best"]) and not bool(summary.loc["negated", "expert_best"])
    assert not bool(summary.loc["progress", "pays_parking"])
    assert summary.loc["progress", "park_25_over_expert"] == pytest.approx(0.25)


def test_a_constant_per_step_reward_ranks_parking_above_the_expert_and_the_report_says_so():
    bank = hand_bank()
    returns = score_bank(bank, {"alive": lambda r: RewardRun(np.ones(r.length_steps))}, world="hand", camera="c")
    summary = summarise(returns)
    row = summary.iloc[0]
    assert bool(row["pays_parking"]) and not bool(row["expert_best"])
    assert row["park_50_return"] > row["expert_return"] and row["park_25_return"] > row["expert_return"]
    assert row["best_rollout"] in ("park-25%", "park-50%")
    assert row["park_25_minus_expert"] == pytest.approx(10.0)
    assert parking_verdict(row).startswith("pays parking: park-50% +10.00 (2.00x)")
    report = markdown_report(summary)
    assert "| alive |" in report and "pays parking" in report


def test_a_reward_that_ends_the_episode_stops_paying_there():
    run = until_first_done(np.ones(6), np.array([0, 0, 1, 0, 1, 0], bool), done_penalty=-10.0)
    assert run.rewards.tolist() == [1.0, 1.0, -10.0] and run.ended


def test_the_recipe_rebuilds_its_bank_exactly(tmp_path):
    recipe = recipe_for("voila/Road-01-v0", reward_px=16, policy_px=16, max_steps=12, steer_noise=(1.0,),
                        offsets_m=(1.0,), park_fractions=(0.5,))
    first, second = build_bank(recipe, progress=False), build_bank(recipe, progress=False)
    names = [r.name for r in first.rollouts]
    assert names == ["expert", "noise-1", "offset-1m", "park-50%", "zero-action", "random"]
    assert first.by_name()["park-50%"].length_steps == 12  # parked until the time limit
    saved = load_bank(save_bank(first, tmp_path / "bank.npz"))
    for other in (second, saved):
        assert [r.name for r in other.rollouts] == names
        for a, b in zip(first.rollouts, other.rollouts, strict=True):
            for field in ("poses", "actions", "progress_m", "frames", "policy_frames"):
                np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=f"{a.name}.{field}")
            assert a.terminated == b.terminated
    assert saved.recipe == recipe


def test_the_bank_file_holds_no_pickles(tmp_path):
    bank = Bank(recipe=recipe_for("voila/Road-01-v0"), rollouts=hand_bank(), time_limit_steps=20)
    path = save_bank(bank, tmp_path / "bank.npz")
    with np.load(path, allow_pickle=False) as data:
        assert all(data[k].dtype != object for k in data.files)
    assert [r.name for r in load_bank(path).rollouts] == [r.name for r in bank.rollouts]


def test_the_discriminator_scores_a_crash_with_its_absorbing_tail():
    from algorithms.gaifo.config import GaifoConfig

    rng = np.random.default_rng(0)
    demo = rng.normal(size=(30, 4)).astype(np.float32)
    crash = hand_rollout("zero-action", "zero", [0.5] * 5, terminated=True)
    gaifo = GaifoConfig(total_steps=64, n_envs=1, n_steps=32, batch_size=32, disc_updates_per_round=2,
                        disc_batch_size=16, disc_net_arch=(8,))
    disc = train_discriminator(demo, [(rng.normal(size=(6, 4)).astype(np.float32), crash)], 20, gaifo)
    z = rng.normal(size=(6, 4)).astype(np.float32)
    with_tail = discriminator_run(disc, z, crash, time_limit_steps=20)
    ended_on_time = discriminator_run(disc, z, crash, time_limit_steps=5)  # crash on the limit: no tail
    assert len(with_tail.rewards) == 5
    assert with_tail.rewards[:-1] == pytest.approx(ended_on_time.rewards[:-1])
    assert with_tail.rewards[-1] != pytest.approx(ended_on_time.rewards[-1])


def test_the_command_refuses_an_unknown_world_in_one_line(capsys):
    from benchmarks.diagnostics.rewards import main

    assert main(["--worlds", "voila/Road-99-v0", "--out", "unused"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown world 'voila/Road-99-v0'" in err[0]


def test_a_later_run_of_a_world_replaces_only_the_cameras_it_scored(tmp_path):
    import pandas as pd

    from benchmarks.diagnostics.rewards import merge_rows

    path = tmp_path / "rows.csv"
    pd.DataFrame({"camera": ["matched", "h1.2m"], "value": [1, 2]}).to_csv(path, index=False)
    merged = merge_rows(path, pd.DataFrame({"camera": ["matched"], "value": [3]}), {"matched"})
    assert sorted(zip(merged["camera"], merged["value"], strict=True)) == [("h1.2m", 2), ("matched", 3)]

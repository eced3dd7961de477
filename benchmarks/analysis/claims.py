"""The paper's claims as data, and a plain verdict for each from a suite's ``summary.csv``.

Karnan et al., ICRA 2022 (VOILA), Fig. 4a/4b (road) and Table I (hallway). Every claim is turned into
comparisons of Hausdorff distances (lower is better) between groups (algorithm, condition, worlds). The
unit of evidence is a training run: each seed is scored by its mean over its episodes on a world, and the
95% interval of the difference of means bootstraps seeds (:func:`benchmarks.analysis.metrics.compare`, stratified
over the worlds of a split): paired by seed when both groups have the same seeds (entries of a suite
share seeds, evaluation spawns and the encoder per seed), else independently; the unpaired interval and
the verdict it would give (``unpaired_verdict``) are reported beside it. The probability of improvement
(rliable) is printed too, and every comparison's minimum detectable difference at 80% power (two-sided
paired t-test at alpha 0.05 on the per-seed differences) with the seeds its observed difference would need.

Operational definitions (decided once, here, before any result was read):

- *A is better than B*: the whole interval of mean(A) - mean(B) is below 0. *Reversed*: the whole
  interval is above 0. Otherwise *not reproduced* (the data cannot tell them apart), and *(underpowered)*
  is added when the observed difference is also below the minimum detectable difference: the suite could
  not have seen a difference of that size, so "not reproduced" is not evidence of "no difference".
- *too few seeds*: a group in the claim has fewer than :data:`MIN_SEEDS` seeds; no verdict is given
  (intervals over 3 runs are too unstable to decide on), the numbers are still printed.
- *A imitates on a world*: A is better than the ``random`` reference on that world.
- *A generalises* / *fails on most*: A imitates on at least half / fewer than half of the held-out worlds.
  "Generalises" that falls short only by worlds whose comparison was underpowered is *not reproduced
  (underpowered)*, not reversed: those worlds could not have shown a win of the size seen.
- *A fails (on a split)*: A is *not* better than ``random`` there; reversed when A is better.
- *collision-free*: no evaluation episode of A on that world collided.
- *partly fails on a new world*: A beats random at home (premise), and on the new world its distance is
  higher than at home or some episode collided.
- *controls*: per condition and split, VOILA must beat ``survival`` (SAC on a constant alive
  bonus with VOILA's done events) and ``voila-shuffled`` (VOILA on the demonstration's frames in a
  random order). A VOILA claim that would be *reproduced* but whose VOILA group does not beat a control on
  the same condition and worlds is reported *not distinguishable from survival* (or *from the shuffled
  demonstration*), whatever it does against random.

    python -m benchmarks.analysis.claims results/mismatch/quick results/hallway/quick --out results/claims

With ``--out``, also VOILA minus each control, GAIfO and reference per condition and split, with intervals
and verdicts (:func:`voila_differences`): ``OUT_differences.csv`` and the figure ``OUT_differences.png``; and
whether each folder can decide at all (the oracle's separation from random, the width of VOILA's paired
intervals against its controls, and the seeds or episodes that would narrow them:
:mod:`benchmarks.analysis.power`): ``OUT_power.md`` and ``OUT_power.csv``.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.analysis.borrow import with_borrowed
from benchmarks.analysis.differences import learner_differences
from benchmarks.analysis.metrics import (
    Difference,
    SeedScores,
    compare,
    probability_of_improvement,
    score_interval,
    seed_scores,
)
from benchmarks.analysis.power import power_table, write_power
from benchmarks.analysis.tables import read_summary, short_world, to_markdown
from benchmarks.experiment.store import Layout, StoreError
from core.atomic import atomic_write_text

REPRODUCED, NOT_REPRODUCED, REVERSED, NO_DATA = "reproduced", "not reproduced", "reversed", "no data"
UNDERPOWERED = " (underpowered)"
"""Added to a verdict whose interval includes 0 while the observed difference is below the detectable one."""
MIN_SEEDS = 5
"""Fewest seeds per group for a verdict (the paper's five trials; rliable's advice against fewer)."""
NOT_DISTINGUISHABLE = {"survival": "not distinguishable from survival",
                       "voila-shuffled": "not distinguishable from the shuffled demonstration",
                       "survival-blind": "not distinguishable from blind survival"}
CONTROLS = ("survival", "voila-shuffled")
"""The controls every suite with VOILA runs: a VOILA claim is gated on beating each."""
HALLWAY_CONTROLS = (*CONTROLS, "survival-blind")
"""The hallway adds the survival control that cannot see the video (its match count ends many of
``survival``'s training episodes there)."""


def too_few_seeds(n: int) -> str:
    return f"too few seeds (n={n} < {MIN_SEEDS})"


@dataclass(frozen=True)
class Group:
    """Evaluation episodes of one algorithm under one condition on a split (``train``) or one world id."""

    algorithm: str
    condition: str
    where: str

    def select(self, summary: pd.DataFrame) -> pd.DataFrame:
        rows = summary[(summary["algorithm"] == self.algorithm) & (summary["condition"] == self.condition)]
        return rows[(rows["split"] == self.where) | (rows["world"] == self.where)]

    def scores(self, summary: pd.DataFrame) -> SeedScores:
        return seed_scores(self.select(summary))

    def label(self) -> str:
        where = short_world(self.where) if "/" in self.where else self.where
        return f"{self.algorithm} ({self.condition}) on {where}"


def random_on(where: str) -> Group:
    return Group("random", "none", where)


@dataclass(frozen=True)
class Verdict:
    claim: str
    paper: str
    measured: str
    verdict: str
    difference: Difference | None = None
    """The claim's comparison (None for counts over worlds and collision checks)."""


Judge = Callable[..., Verdict]
"""``judge(summary, seed, paired=True) -> Verdict``; ``paired=False`` decides on the unpaired interval."""


def _interval(low: float, high: float, signed: bool = False) -> str:
    if np.isnan(low) or np.isnan(high):
        return "[n/a]"
    return f"[{low:+.3f}, {high:+.3f}]" if signed else f"[{low:.3f}, {high:.3f}]"


def _mean_text(group: Group, scores: SeedScores, seed: int) -> str:
    mean, low, high = score_interval(scores, seed=seed)
    return (f"{group.label()}: {mean:.3f} m {_interval(low, high)} "
            f"(n={scores.n_seeds} seeds, {scores.n_episodes} episodes)")


@dataclass(frozen=True)
class Comparison:
    """mean(a) - mean(b) over seeds: the text, the interval that decides (paired or unpaired, as asked and
    as the seeds allow), the fewest seeds of the two groups, and the full :class:`Difference`."""

    text: str
    low: float
    high: float
    n_seeds: int
    difference: Difference

    @property
    def enough_seeds(self) -> bool:
        return self.n_seeds >= MIN_SEEDS

    @property
    def underpowered(self) -> bool:
        """The deciding interval includes 0 and |difference| is below the minimum detectable difference."""
        return bool(not (self.high < 0 or self.low > 0) and np.isfinite(self.difference.mdd)
                    and abs(self.difference.diff) < self.difference.mdd)


def _power_text(d: Difference) -> str:
    seeds = "n/a" if np.isnan(d.seeds_needed) else f"{d.seeds_needed:.0f}"
    mdd = "n/a" if np.isnan(d.mdd) else f"{d.mdd:.3f} m"
    return f"MDD(80%) {mdd}, seeds for 80% power {seeds}"


_COMPARISONS: dict[tuple, tuple] | None = None
"""While :func:`judge_claims` runs: (id(summary), a, b, seed) -> (summary, (text, n_seeds, Difference) or None). Every
claim is judged twice (paired, unpaired) on the same numbers, so each comparison is bootstrapped once. The
frame is kept in the value so that its id cannot be reused by another frame while the memo lives."""


@contextlib.contextmanager
def _comparisons_memo():
    global _COMPARISONS
    outer, _COMPARISONS = _COMPARISONS, {}
    try:
        yield
    finally:
        _COMPARISONS = outer


def _compared(a: Group, b: Group, summary: pd.DataFrame, seed: int) -> tuple[str, int, Difference] | None:
    key = (id(summary), a, b, seed)
    if _COMPARISONS is not None and key in _COMPARISONS:
        return _COMPARISONS[key][1]
    sa, sb = a.scores(summary), b.scores(summary)
    if sa.n_episodes == 0 or sb.n_episodes == 0:
        found = None
    else:
        if not set(sa.worlds) & set(sb.worlds):  # e.g. one policy at home vs on a new floor: compare split means
            sa, sb = sa.pooled(), sb.pooled()
        d = compare(sa, sb, seed=seed)
        p, p_low, p_high = probability_of_improvement(sa, sb, seed=seed)
        intervals = (f"{_interval(d.paired_low, d.paired_high, signed=True)} paired, "
                     f"{_interval(d.unpaired_low, d.unpaired_high, signed=True)} unpaired"
                     if d.paired else f"{_interval(d.unpaired_low, d.unpaired_high, signed=True)} (unpaired: "
                                      "the groups' seeds differ)")
        text = (f"{_mean_text(a, sa, seed)}; {_mean_text(b, sb, seed)}; difference {d.diff:+.3f} m {intervals}; "
                f"{_power_text(d)}; P(a better) {p:.2f} {_interval(p_low, p_high)}")
        found = (text, min(sa.n_seeds, sb.n_seeds), d)
    if _COMPARISONS is not None:
        _COMPARISONS[key] = (summary, found)
    return found


def _difference(a: Group, b: Group, summary: pd.DataFrame, seed: int, paired: bool = True) -> Comparison | None:
    """The comparison of a and b, or None when either group has no episodes. ``paired``: decide on the
    paired interval when both groups have the same seeds (else, and with False, the unpaired one)."""
    found = _compared(a, b, summary, seed)
    if found is None:
        return None
    text, n_seeds, d = found
    use_paired = paired and d.paired
    low, high = (d.paired_low, d.paired_high) if use_paired else (d.unpaired_low, d.unpaired_high)
    return Comparison(text, low, high, n_seeds, d)


def _powered(verdict: str, result: Comparison) -> str:
    """``verdict`` with :data:`UNDERPOWERED` added where ``result`` could not have seen its difference."""
    return verdict + UNDERPOWERED if result.underpowered else verdict


def _no_episodes(summary: pd.DataFrame, *groups: Group) -> str:
    """"no episodes for X" naming only the groups that have none (e.g. a control that was not run)."""
    empty = [g.label() for g in groups if g.select(summary).empty] or [g.label() for g in groups]
    return "no episodes for " + " or ".join(empty)


def better(claim: str, paper: str, a: Group, b: Group) -> Judge:
    """The paper says mean(a) < mean(b)."""

    def judge(summary: pd.DataFrame, seed: int, paired: bool = True) -> Verdict:
        result = _difference(a, b, summary, seed, paired)
        if result is None:
            return Verdict(claim, paper, _no_episodes(summary, a, b), NO_DATA)
        if not result.enough_seeds:
            return Verdict(claim, paper, result.text, too_few_seeds(result.n_seeds), result.difference)
        verdict = REPRODUCED if result.high < 0 else REVERSED if result.low > 0 else _powered(NOT_REPRODUCED, result)
        return Verdict(claim, paper, result.text, verdict, result.difference)

    return judge


def fails(claim: str, paper: str, a: Group) -> Judge:
    """The paper says a does not imitate: a is not better than random on the same worlds."""
    reference = random_on(a.where)

    def judge(summary: pd.DataFrame, seed: int, paired: bool = True) -> Verdict:
        result = _difference(a, reference, summary, seed, paired)
        if result is None:
            return Verdict(claim, paper, _no_episodes(summary, a, reference), NO_DATA)
        if not result.enough_seeds:
            return Verdict(claim, paper, result.text, too_few_seeds(result.n_seeds), result.difference)
        verdict = REVERSED if result.high < 0 else _powered(REPRODUCED, result)
        return Verdict(claim, paper, result.text, verdict, result.difference)

    return judge


def imitates_on_heldout(claim: str, paper: str, algorithm: str, condition: str, at_least_half: bool,
                        split: str = "heldout") -> Judge:
    """Count held-out worlds where the algorithm beats random; the paper says >= half (or < half)."""

    def judge(summary: pd.DataFrame, seed: int, paired: bool = True) -> Verdict:
        worlds = sorted(summary.loc[summary["split"] == split, "world"].unique())
        wins, tested, n_seeds, weak = [], 0, [], 0
        for world in worlds:
            result = _difference(Group(algorithm, condition, world), random_on(world), summary, seed, paired)
            if result is None:
                continue
            tested += 1
            n_seeds.append(result.n_seeds)
            weak += result.underpowered
            if result.high < 0:
                wins.append(short_world(world))
        if tested == 0:
            return Verdict(claim, paper, f"no {split} episodes for {algorithm} ({condition})", NO_DATA)
        text = (f"{algorithm} ({condition}) beats random on {len(wins)} of {tested} {split} worlds"
                + (f": {', '.join(wins)}" if wins else "") + f" (n={min(n_seeds)} seeds)"
                + (f"; {weak} of the others underpowered" if weak else ""))
        if min(n_seeds) < MIN_SEEDS:
            return Verdict(claim, paper, text, too_few_seeds(min(n_seeds)))
        majority = 2 * len(wins) >= tested
        if majority == at_least_half:
            return Verdict(claim, paper, text, REPRODUCED)
        if at_least_half and 2 * (len(wins) + weak) >= tested:
            # the worlds it did not win could not have shown a win of the size seen: no evidence either way
            return Verdict(claim, paper, text, NOT_REPRODUCED + UNDERPOWERED)
        return Verdict(claim, paper, text, REVERSED)

    return judge


def collision_free(claim: str, paper: str, a: Group) -> Judge:
    def judge(summary: pd.DataFrame, seed: int, paired: bool = True) -> Verdict:
        rows = a.select(summary)
        if rows.empty:
            return Verdict(claim, paper, f"no episodes for {a.label()}", NO_DATA)
        collided = rows["collided"].astype(bool)
        n_seeds = int(rows["seed"].nunique())
        text = f"{a.label()}: {int(collided.sum())} of {len(rows)} episodes collided (n={n_seeds} seeds)"
        if n_seeds < MIN_SEEDS:
            return Verdict(claim, paper, text, too_few_seeds(n_seeds))
        return Verdict(claim, paper, text, REPRODUCED if not collided.any() else NOT_REPRODUCED)

    return judge


def partly_fails(claim: str, paper: str, a: Group, home: Group) -> Judge:
    """The paper says a policy that imitates at home does worse on a new world: higher distance, or any
    collision. Premise first: when the policy does not beat random at home, "partly fails elsewhere"
    cannot be shown and the verdict is *not reproduced* (amended after the first hallway results, whose
    policies failed at home too and would otherwise have counted as reproduced)."""

    def judge(summary: pd.DataFrame, seed: int, paired: bool = True) -> Verdict:
        result = _difference(a, home, summary, seed, paired)
        premise = _difference(home, random_on(home.where), summary, seed, paired)
        if result is None or premise is None:
            return Verdict(claim, paper, f"no episodes for {a.label()}, {home.label()} or random", NO_DATA)
        n_collided = int(a.select(summary)["collided"].astype(bool).sum())
        text = result.text + f"; {n_collided} of {len(a.select(summary))} episodes collided"
        if not (result.enough_seeds and premise.enough_seeds):
            return Verdict(claim, paper, text, too_few_seeds(min(result.n_seeds, premise.n_seeds)))
        if premise.high >= 0:
            return Verdict(claim, paper, text + f"; premise not met: {home.label()} does not beat random",
                           NOT_REPRODUCED)
        verdict = (REPRODUCED if (result.low > 0 or n_collided > 0) else REVERSED if result.high < 0
                   else _powered(NOT_REPRODUCED, result))
        return Verdict(claim, paper, text, verdict, result.difference)

    return judge


# -- controls ----------------------------------------------------------------------------------------
def control_claim(subject: Group, control: str) -> Judge:
    """VOILA (``subject``) beats ``control`` trained under the same condition, on the same worlds."""
    what = {"survival": "a constant alive bonus with VOILA's done events (survival)",
            "voila-shuffled": "VOILA on the shuffled demonstration (voila-shuffled)",
            "survival-blind": "the alive bonus ending only where the world ends an episode (survival-blind)"}[control]
    where = short_world(subject.where) if "/" in subject.where else subject.where
    return better(f"ctl-{subject.condition}-{where}-{control}",
                  f"control, {subject.condition}: VOILA beats {what} on {where}",
                  subject, Group(control, subject.condition, subject.where))


def controlled(judge: Judge, subject: Group, controls: Sequence[str] = CONTROLS) -> Judge:
    """``judge``, except that a *reproduced* verdict needs ``subject`` (a VOILA group) to beat every one of
    ``controls`` on its condition and worlds: else *not distinguishable from survival / the shuffled demo*."""

    def gated(summary: pd.DataFrame, seed: int, paired: bool = True) -> Verdict:
        verdict = judge(summary, seed, paired)
        if verdict.verdict != REPRODUCED:
            return verdict
        failed, missing = [], []
        for control in controls:
            check = control_claim(subject, control)(summary, seed, paired)
            if check.verdict.startswith("too few seeds"):
                return Verdict(verdict.claim, verdict.paper, verdict.measured + f"; control {control}: "
                               + check.verdict, check.verdict, verdict.difference)
            if check.verdict == NO_DATA:
                missing.append(control)
            elif check.verdict != REPRODUCED:
                failed.append(control + (UNDERPOWERED if check.verdict.endswith(UNDERPOWERED) else ""))
        if failed:
            names = [c.removesuffix(UNDERPOWERED) for c in failed]
            label = " and ".join(NOT_DISTINGUISHABLE[c] for c in names)
            label = label.replace(" and not distinguishable", " and")
            return Verdict(verdict.claim, verdict.paper, verdict.measured + f"; but VOILA does not beat "
                           f"{' or '.join(failed)} on {subject.where}", label, verdict.difference)
        if missing:
            return Verdict(verdict.claim, verdict.paper, verdict.measured
                           + f"; controls not run: {', '.join(missing)}", f"{REPRODUCED} (controls not run)",
                           verdict.difference)
        return verdict

    return gated


def control_claims(subjects: Sequence[Group], controls: Sequence[str] = CONTROLS) -> tuple[Judge, ...]:
    return tuple(control_claim(s, c) for s in subjects for c in controls)


def reference_claims(learners: Sequence[str], conditions: Sequence[str], splits: Sequence[str],
                     reference: str = "straight") -> tuple[Judge, ...]:
    """Each learner beats holding the controls (``straight``: the zero action) on each split.

    Reported beside the paper's claims, not gating them: a learner that does not beat the zero action has
    learned nothing the Hausdorff distance can see, whatever it does against random (under a former spawn
    law the zero action beat every learner: results/archive/mismatch-standard-old-spawns/).
    """
    return tuple(better(f"ref-{a}-{c}-{w}-{reference}",
                        f"reference, {c}: {a.upper()} beats holding the controls ({reference}) on {w}",
                        Group(a, c, w), Group(reference, "none", w))
                 for a in learners for c in conditions for w in splits)


V_MATCHED_TRAIN, V_MATCHED_HELDOUT = Group("voila", "matched", "train"), Group("voila", "matched", "heldout")
V_MISMATCH_TRAIN, V_MISMATCH_HELDOUT = Group("voila", "mismatched", "train"), Group("voila", "mismatched", "heldout")


def gaifo_claims(learner: str, tag: str = "", name: str | None = None) -> tuple[Judge, ...]:
    """Fig. 4's GAIfO claims (4a-2, 4a-3, 4a-4, 4a-6, 4b-1, 4b-4, 4b-5) with ``learner`` as GAIfO, ids suffixed
    by ``tag`` and GAIfO called ``name`` (default ``GAIfO (learner)``): the paper's own (``gaifo``, PPO), and the
    same claims read again with its discriminator on VOILA's SAC learner, so that "VOILA beats GAIfO" is also
    two rewards on one learner."""
    name = name or f"GAIfO ({learner})"
    return (
        better(f"4a-2{tag}", f"Fig. 4a, no mismatch: {name} imitates on training tracks 1-2",
               Group(learner, "matched", "train"), random_on("train")),
        controlled(better(f"4a-3{tag}", f"Fig. 4a, no mismatch: VOILA is better than {name} on the training tracks",
                          V_MATCHED_TRAIN, Group(learner, "matched", "train")), V_MATCHED_TRAIN),
        imitates_on_heldout(f"4a-4{tag}", f"Fig. 4a, no mismatch: {name} fails to generalise to most held-out tracks",
                            learner, "matched", at_least_half=False),
        controlled(better(f"4a-6{tag}", f"Fig. 4a, no mismatch: VOILA is better than {name} on the held-out tracks",
                          V_MATCHED_HELDOUT, Group(learner, "matched", "heldout")), V_MATCHED_HELDOUT),
        fails(f"4b-1{tag}", f"Fig. 4b, mismatch: {name} fails even on the training tracks",
              Group(learner, "mismatched", "train")),
        controlled(better(f"4b-4{tag}", f"Fig. 4b, mismatch: VOILA is better than {name} on the training tracks",
                          V_MISMATCH_TRAIN, Group(learner, "mismatched", "train")), V_MISMATCH_TRAIN),
        controlled(better(f"4b-5{tag}", f"Fig. 4b, mismatch: VOILA is better than {name} on the held-out tracks",
                          V_MISMATCH_HELDOUT, Group(learner, "mismatched", "heldout")), V_MISMATCH_HELDOUT),
    )

ROAD_CLAIMS: tuple[Judge, ...] = (
    controlled(better("4a-1", "Fig. 4a, no mismatch: VOILA imitates on training tracks 1-2",
                      V_MATCHED_TRAIN, random_on("train")), V_MATCHED_TRAIN),
    controlled(imitates_on_heldout("4a-5", "Fig. 4a, no mismatch: VOILA generalises to the held-out tracks",
                                   "voila", "matched", at_least_half=True), V_MATCHED_HELDOUT),
    controlled(better("4b-2", "Fig. 4b, mismatch: VOILA imitates on training tracks 1-2",
                      V_MISMATCH_TRAIN, random_on("train")), V_MISMATCH_TRAIN),
    controlled(imitates_on_heldout("4b-3", "Fig. 4b, mismatch: VOILA imitates on the 10 held-out tracks",
                                   "voila", "mismatched", at_least_half=True), V_MISMATCH_HELDOUT),
) + gaifo_claims("gaifo", name="GAIfO") + gaifo_claims("gaifo-sac", "s") + control_claims(
    (V_MATCHED_TRAIN, V_MATCHED_HELDOUT, V_MISMATCH_TRAIN, V_MISMATCH_HELDOUT)) + reference_claims(
    ("voila", "gaifo", "gaifo-sac"), ("matched", "mismatched"), ("train", "heldout"))
"""The road claims: VOILA's four (Fig. 4a/4b), then GAIfO's seven for the paper's PPO entry and again for
``gaifo-sac``, VOILA against its controls, and every learner against holding the controls."""

HALL = "voila/Hallway-v0"
PERTURBED, OTHER_FLOOR = "voila/Hallway-Perturbed-v0", "voila/Hallway-OtherFloor-v0"
V_HUMAN, V_ROBOT = Group("voila", "mismatched", HALL), Group("voila", "matched", HALL)
HALLWAY_CLAIMS: tuple[Judge, ...] = (
    controlled(better("T1-1", "Table I: VOILA from the human video (0.783) beats random (1.192)",
                      V_HUMAN, random_on(HALL)), V_HUMAN, HALLWAY_CONTROLS),
    controlled(better("T1-2", "Table I: VOILA from the human video (0.783) beats the suboptimal reference (0.806)",
                      V_HUMAN, Group("suboptimal", "none", HALL)), V_HUMAN, HALLWAY_CONTROLS),
    better("T1-3", "Table I: VOILA-lidar (0.487) beats VOILA from the human video (0.783)",
           Group("voila-lidar", "matched", HALL), V_HUMAN),
    controlled(better("T1-4", "Table I: VOILA without mismatch (0.665) beats VOILA from the human video (0.783)",
                      V_ROBOT, V_HUMAN), V_ROBOT, HALLWAY_CONTROLS),
    better("T1-5", "Table I: VOILA-lidar (0.487) beats VOILA without mismatch (0.665)",
           Group("voila-lidar", "matched", HALL), V_ROBOT),
    controlled(collision_free("T1-6", "Sec. V-B: the perturbed floor is patrolled without collisions",
                              Group("voila", "mismatched", PERTURBED)), Group("voila", "mismatched", PERTURBED),
               HALLWAY_CONTROLS),
    partly_fails("T1-7", "Sec. V-B: on the other floor the policy partly fails",
                 Group("voila", "mismatched", OTHER_FLOOR), V_HUMAN),
) + control_claims((V_HUMAN, Group("voila", "mismatched", "deploy"), V_ROBOT, Group("voila", "matched", "deploy")),
                   HALLWAY_CONTROLS)


CLAIM_COLUMNS = ["claim", "paper", "measured", "verdict", "unpaired_verdict", "diff_m", "ci_low_m", "ci_high_m",
                 "paired", "unpaired_ci_low_m", "unpaired_ci_high_m", "mdd_m", "seeds_needed", "n_seeds",
                 "median_diff_m", "leave_one_out_low_m", "leave_one_out_high_m", "robust"]
""":func:`judge_claims` columns: the verdict (paired where the groups share seeds), the one the unpaired
interval gives, and the claim's own comparison (NaN for counts over worlds and collision checks); its
robustness: the median of the per-seed differences, the range of their mean with any one seed left out, and
``robust`` (:attr:`benchmarks.analysis.metrics.Difference.robust`: the interval excludes 0 and both keep its
sign)."""


def _difference_columns(d: Difference | None) -> dict:
    if d is None:
        return {"diff_m": np.nan, "ci_low_m": np.nan, "ci_high_m": np.nan, "paired": False,
                "unpaired_ci_low_m": np.nan, "unpaired_ci_high_m": np.nan, "mdd_m": np.nan, "seeds_needed": np.nan,
                "n_seeds": np.nan, "median_diff_m": np.nan, "leave_one_out_low_m": np.nan,
                "leave_one_out_high_m": np.nan, "robust": np.nan}
    return {"diff_m": d.diff, "ci_low_m": d.low, "ci_high_m": d.high, "paired": d.paired,
            "unpaired_ci_low_m": d.unpaired_low, "unpaired_ci_high_m": d.unpaired_high, "mdd_m": d.mdd,
            "seeds_needed": d.seeds_needed, "n_seeds": d.n_seeds, "median_diff_m": d.median_gap,
            "leave_one_out_low_m": d.leave_one_out_low, "leave_one_out_high_m": d.leave_one_out_high,
            "robust": d.robust if d.paired else np.nan}


def judge_claims(summary: pd.DataFrame, claims: Sequence[Judge],
                 seed: int = 0) -> pd.DataFrame:
    """One row per claim, :data:`CLAIM_COLUMNS` (pure: reads only ``summary``)."""
    rows = []
    with _comparisons_memo():
        judged = [(judge(summary, seed), judge(summary, seed, paired=False)) for judge in claims]
    for verdict, unpaired in judged:
        rows.append({"claim": verdict.claim, "paper": verdict.paper, "measured": verdict.measured,
                     "verdict": verdict.verdict, "unpaired_verdict": unpaired.verdict,
                     **_difference_columns(verdict.difference)})
    return pd.DataFrame(rows, columns=CLAIM_COLUMNS)


def claims_for(summary: pd.DataFrame) -> tuple[Judge, ...]:
    """The road claims for a road suite, Table I's for the hallway (picked by the worlds present)."""
    worlds = set(summary["world"])
    return HALLWAY_CLAIMS if HALL in worlds else ROAD_CLAIMS


DIFFERENCE_COMPARISONS = ("survival", "survival-blind", "voila-shuffled", "gaifo", "gaifo-sac", "straight", "random")
"""What VOILA is set against in ``OUT_differences``: both controls, both GAIfO entries (the paper's PPO, and its
discriminator on VOILA's SAC), and the untrained references."""


def voila_differences(summary: pd.DataFrame, seed: int = 0, also: Sequence[str] = ()) -> pd.DataFrame:
    """VOILA minus each of :data:`DIFFERENCE_COMPARISONS` (and ``also``: e.g. an entry declared outside the
    harness) per condition, on each split the suite has (road: train, heldout; hallway: train, deploy):
    :func:`benchmarks.analysis.differences.learner_differences`."""
    splits = [s for s in ("train", "heldout", "deploy") if s in set(summary["split"])]
    comparisons = (*DIFFERENCE_COMPARISONS, *(a for a in also if a not in DIFFERENCE_COMPARISONS))
    return learner_differences(summary, ("voila",), comparisons, splits, seed=seed)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.analysis.claims",
                                     description="Verdicts on the paper's claims from results folders.")
    parser.add_argument("dirs", nargs="+", type=Path, help="results folders with summary.csv, e.g. results/mismatch/quick")
    parser.add_argument("--out", type=Path, default=None,
                        help="write OUT.md and OUT.csv, VOILA against its controls and references as "
                             "OUT_differences.csv and OUT_differences.png, and the folders' power as "
                             "OUT_power.md and OUT_power.csv (default: print the verdicts)")
    parser.add_argument("--compare", default="", metavar="ALGO,...",
                        help="also set VOILA against these entries in OUT_differences (e.g. one run with --entry)")
    args = parser.parse_args(argv)
    also = [a.strip() for a in args.compare.split(",") if a.strip()]
    tables, differences, powers = [], [], []
    for folder in args.dirs:
        path = folder / "summary.csv"
        if not path.is_file() and not Layout(folder).finished_cells():
            print(f"error: {path} not found; run python -m benchmarks.run (or benchmarks.analysis.figures {folder}) first",
                  file=sys.stderr)
            return 2
        try:
            summary, _ = with_borrowed(Layout(folder), read_summary(Layout(folder)))
        except StoreError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        table = judge_claims(summary, claims_for(summary))
        tables.append(table.assign(source=str(folder)))
        differences.append(voila_differences(summary, also=also).assign(panel=f"{folder.parent.name}/{folder.name}",
                                                             source=str(folder)))
        powers.append(power_table(summary).assign(source=str(folder)))
    result = pd.concat(tables, ignore_index=True)
    markdown = to_markdown(result[["claim", "paper", "measured", "verdict", "unpaired_verdict"]])
    if args.out is None:
        print(markdown)
    else:
        atomic_write_text(args.out.with_suffix(".md"), markdown)
        atomic_write_text(args.out.with_suffix(".csv"), result.to_csv(index=False))
        print(args.out.with_suffix(".md"))
        table = pd.concat(differences, ignore_index=True)
        stem = args.out.with_name(args.out.name + "_differences")
        atomic_write_text(stem.with_suffix(".csv"), table.to_csv(index=False))
        power = pd.concat(powers, ignore_index=True)
        print(write_power(power, args.out.with_name(args.out.name + "_power"))[1])
        if len(table):
            from benchmarks.analysis.figures import difference_forest, save_figure

            print(save_figure(difference_forest(table), stem.with_suffix(".png")))
    return 0


if __name__ == "__main__":
    sys.exit(main())

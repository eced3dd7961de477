"""The paper's claims as data, and a plain verdict for each from a suite's ``summary.csv``.

Karnan et al., ICRA 2022 (VOILA), Fig. 4a/4b (road) and Table I (hallway). Every claim is turned into
comparisons of Hausdorff distances (lower is better) between groups of evaluation episodes
(algorithm, condition, worlds), each with a 95% bootstrap interval of the difference of means
(:func:`benchmarks.metrics.difference_ci`; episodes of all seeds pooled, as in the tables).

Operational definitions (decided once, here, before any result was read):

- *A is better than B*: the whole interval of mean(A) - mean(B) is below 0. *Reversed*: the whole
  interval is above 0. Otherwise *not reproduced* (the data cannot tell them apart).
- *A imitates on a world*: A is better than the ``random`` reference on that world.
- *A generalises* / *fails on most*: A imitates on at least half / fewer than half of the held-out worlds.
- *A fails (on a split)*: A is *not* better than ``random`` there; reversed when A is better.
- *collision-free*: no evaluation episode of A on that world collided.
- *partly fails on a new world*: A beats random at home (premise), and on the new world its distance is
  higher than at home or some episode collided.

    python -m benchmarks.claims results/mismatch/quick results/hallway/quick --out results/claims
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from benchmarks.metrics import bootstrap_ci, difference_ci
from benchmarks.store import atomic_write_text
from benchmarks.tables import short_world, to_markdown

REPRODUCED, NOT_REPRODUCED, REVERSED, NO_DATA = "reproduced", "not reproduced", "reversed", "no data"


@dataclass(frozen=True)
class Group:
    """Evaluation episodes of one algorithm under one condition on a split (``train``) or one world id."""

    algorithm: str
    condition: str
    where: str

    def select(self, summary: pd.DataFrame) -> pd.DataFrame:
        rows = summary[(summary["algorithm"] == self.algorithm) & (summary["condition"] == self.condition)]
        return rows[(rows["split"] == self.where) | (rows["world"] == self.where)]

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


def _mean_text(group: Group, values: np.ndarray, seed: int) -> str:
    mean, low, high = bootstrap_ci(values, seed=seed)
    return f"{group.label()}: {mean:.3f} m [{low:.3f}, {high:.3f}] (n={len(values)})"


def _difference(a: Group, b: Group, summary: pd.DataFrame, seed: int) -> tuple[str, float, float] | None:
    """(text, ci_low, ci_high) of mean(a) - mean(b), or None when either group has no episodes."""
    va = a.select(summary)["hausdorff_m"].to_numpy(float)
    vb = b.select(summary)["hausdorff_m"].to_numpy(float)
    if len(va) == 0 or len(vb) == 0:
        return None
    diff, low, high = difference_ci(va, vb, seed=seed)
    text = (f"{_mean_text(a, va, seed)}; {_mean_text(b, vb, seed)}; difference {diff:+.3f} m "
            f"[{low:+.3f}, {high:+.3f}]")
    return text, low, high


def better(claim: str, paper: str, a: Group, b: Group) -> Callable[[pd.DataFrame, int], Verdict]:
    """The paper says mean(a) < mean(b)."""

    def judge(summary: pd.DataFrame, seed: int) -> Verdict:
        result = _difference(a, b, summary, seed)
        if result is None:
            return Verdict(claim, paper, f"no episodes for {a.label()} or {b.label()}", NO_DATA)
        text, low, high = result
        verdict = REPRODUCED if high < 0 else REVERSED if low > 0 else NOT_REPRODUCED
        return Verdict(claim, paper, text, verdict)

    return judge


def fails(claim: str, paper: str, a: Group) -> Callable[[pd.DataFrame, int], Verdict]:
    """The paper says a does not imitate: a is not better than random on the same worlds."""
    reference = random_on(a.where)

    def judge(summary: pd.DataFrame, seed: int) -> Verdict:
        result = _difference(a, reference, summary, seed)
        if result is None:
            return Verdict(claim, paper, f"no episodes for {a.label()} or {reference.label()}", NO_DATA)
        text, _, high = result
        return Verdict(claim, paper, text, REVERSED if high < 0 else REPRODUCED)

    return judge


def imitates_on_heldout(claim: str, paper: str, algorithm: str, condition: str, at_least_half: bool,
                        split: str = "heldout") -> Callable[[pd.DataFrame, int], Verdict]:
    """Count held-out worlds where the algorithm beats random; the paper says >= half (or < half)."""

    def judge(summary: pd.DataFrame, seed: int) -> Verdict:
        worlds = sorted(summary.loc[summary["split"] == split, "world"].unique())
        wins, tested = [], 0
        for world in worlds:
            result = _difference(Group(algorithm, condition, world), random_on(world), summary, seed)
            if result is None:
                continue
            tested += 1
            if result[2] < 0:
                wins.append(short_world(world))
        if tested == 0:
            return Verdict(claim, paper, f"no {split} episodes for {algorithm} ({condition})", NO_DATA)
        text = (f"{algorithm} ({condition}) beats random on {len(wins)} of {tested} {split} worlds"
                + (f": {', '.join(wins)}" if wins else ""))
        majority = 2 * len(wins) >= tested
        verdict = REPRODUCED if majority == at_least_half else REVERSED
        return Verdict(claim, paper, text, verdict)

    return judge


def collision_free(claim: str, paper: str, a: Group) -> Callable[[pd.DataFrame, int], Verdict]:
    def judge(summary: pd.DataFrame, seed: int) -> Verdict:
        rows = a.select(summary)
        if rows.empty:
            return Verdict(claim, paper, f"no episodes for {a.label()}", NO_DATA)
        collided = rows["collided"].astype(bool)
        text = f"{a.label()}: {int(collided.sum())} of {len(rows)} episodes collided"
        return Verdict(claim, paper, text, REPRODUCED if not collided.any() else NOT_REPRODUCED)

    return judge


def partly_fails(claim: str, paper: str, a: Group, home: Group) -> Callable[[pd.DataFrame, int], Verdict]:
    """The paper says a policy that imitates at home does worse on a new world: higher distance, or any
    collision. Premise first: when the policy does not beat random at home, "partly fails elsewhere"
    cannot be shown and the verdict is *not reproduced* (amended after the first hallway results, whose
    policies failed at home too and would otherwise have counted as reproduced)."""

    def judge(summary: pd.DataFrame, seed: int) -> Verdict:
        result = _difference(a, home, summary, seed)
        premise = _difference(home, random_on(home.where), summary, seed)
        if result is None or premise is None:
            return Verdict(claim, paper, f"no episodes for {a.label()}, {home.label()} or random", NO_DATA)
        text, low, high = result
        n_collided = int(a.select(summary)["collided"].astype(bool).sum())
        text += f"; {n_collided} of {len(a.select(summary))} episodes collided"
        if premise[2] >= 0:
            return Verdict(claim, paper, text + f"; premise not met: {home.label()} does not beat random",
                           NOT_REPRODUCED)
        verdict = REPRODUCED if (low > 0 or n_collided > 0) else REVERSED if high < 0 else NOT_REPRODUCED
        return Verdict(claim, paper, text, verdict)

    return judge


ROAD_CLAIMS: tuple[Callable[[pd.DataFrame, int], Verdict], ...] = (
    better("4a-1", "Fig. 4a, no mismatch: VOILA imitates on training tracks 1-2",
           Group("voila", "matched", "train"), random_on("train")),
    better("4a-2", "Fig. 4a, no mismatch: GAIfO imitates on training tracks 1-2",
           Group("gaifo", "matched", "train"), random_on("train")),
    better("4a-3", "Fig. 4a, no mismatch: VOILA is better than GAIfO on the training tracks",
           Group("voila", "matched", "train"), Group("gaifo", "matched", "train")),
    imitates_on_heldout("4a-4", "Fig. 4a, no mismatch: GAIfO fails to generalise to most held-out tracks",
                        "gaifo", "matched", at_least_half=False),
    imitates_on_heldout("4a-5", "Fig. 4a, no mismatch: VOILA generalises to the held-out tracks",
                        "voila", "matched", at_least_half=True),
    better("4a-6", "Fig. 4a, no mismatch: VOILA is better than GAIfO on the held-out tracks",
           Group("voila", "matched", "heldout"), Group("gaifo", "matched", "heldout")),
    fails("4b-1", "Fig. 4b, mismatch: GAIfO fails even on the training tracks",
          Group("gaifo", "mismatched", "train")),
    better("4b-2", "Fig. 4b, mismatch: VOILA imitates on training tracks 1-2",
           Group("voila", "mismatched", "train"), random_on("train")),
    imitates_on_heldout("4b-3", "Fig. 4b, mismatch: VOILA imitates on the 10 held-out tracks",
                        "voila", "mismatched", at_least_half=True),
    better("4b-4", "Fig. 4b, mismatch: VOILA is better than GAIfO on the training tracks",
           Group("voila", "mismatched", "train"), Group("gaifo", "mismatched", "train")),
    better("4b-5", "Fig. 4b, mismatch: VOILA is better than GAIfO on the held-out tracks",
           Group("voila", "mismatched", "heldout"), Group("gaifo", "mismatched", "heldout")),
)

HALL = "voila/Hallway-v0"
HALLWAY_CLAIMS: tuple[Callable[[pd.DataFrame, int], Verdict], ...] = (
    better("T1-1", "Table I: VOILA from the human video (0.783) beats random (1.192)",
           Group("voila", "mismatched", HALL), random_on(HALL)),
    better("T1-2", "Table I: VOILA from the human video (0.783) beats the suboptimal reference (0.806)",
           Group("voila", "mismatched", HALL), Group("suboptimal", "none", HALL)),
    better("T1-3", "Table I: VOILA-lidar (0.487) beats VOILA from the human video (0.783)",
           Group("voila-lidar", "matched", HALL), Group("voila", "mismatched", HALL)),
    better("T1-4", "Table I: VOILA without mismatch (0.665) beats VOILA from the human video (0.783)",
           Group("voila", "matched", HALL), Group("voila", "mismatched", HALL)),
    better("T1-5", "Table I: VOILA-lidar (0.487) beats VOILA without mismatch (0.665)",
           Group("voila-lidar", "matched", HALL), Group("voila", "matched", HALL)),
    collision_free("T1-6", "Sec. V-B: the perturbed floor is patrolled without collisions",
                   Group("voila", "mismatched", "voila/Hallway-Perturbed-v0")),
    partly_fails("T1-7", "Sec. V-B: on the other floor the policy partly fails",
                 Group("voila", "mismatched", "voila/Hallway-OtherFloor-v0"), Group("voila", "mismatched", HALL)),
)


def judge_claims(summary: pd.DataFrame, claims: Sequence[Callable[[pd.DataFrame, int], Verdict]],
                 seed: int = 0) -> pd.DataFrame:
    """One row per claim: ``claim, paper, measured, verdict`` (pure: reads only ``summary``)."""
    rows = [judge(summary, seed) for judge in claims]
    return pd.DataFrame([r.__dict__ for r in rows], columns=["claim", "paper", "measured", "verdict"])


def claims_for(summary: pd.DataFrame) -> tuple[Callable[[pd.DataFrame, int], Verdict], ...]:
    """The road claims for a road suite, Table I's for the hallway (picked by the worlds present)."""
    worlds = set(summary["world"])
    return HALLWAY_CLAIMS if HALL in worlds else ROAD_CLAIMS


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.claims",
                                     description="Verdicts on the paper's claims from results folders.")
    parser.add_argument("dirs", nargs="+", type=Path, help="results folders with summary.csv, e.g. results/mismatch/quick")
    parser.add_argument("--out", type=Path, default=None, help="write OUT.md and OUT.csv (default: print)")
    args = parser.parse_args(argv)
    tables = []
    for folder in args.dirs:
        path = folder / "summary.csv"
        if not path.is_file():
            print(f"error: {path} not found; run python -m benchmarks.run (or benchmarks.figures {folder}) first",
                  file=sys.stderr)
            return 2
        summary = pd.read_csv(path)
        table = judge_claims(summary, claims_for(summary))
        tables.append(table.assign(source=str(folder)))
    result = pd.concat(tables, ignore_index=True)
    markdown = to_markdown(result[["claim", "paper", "measured", "verdict"]])
    if args.out is None:
        print(markdown)
    else:
        atomic_write_text(args.out.with_suffix(".md"), markdown)
        atomic_write_text(args.out.with_suffix(".csv"), result.to_csv(index=False))
        print(args.out.with_suffix(".md"))
    return 0


if __name__ == "__main__":
    sys.exit(main())

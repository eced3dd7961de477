"""Suites are data: worlds x (algorithm, condition) entries x seeds, declared here and nowhere else.

- ``matched``  (paper Fig. 4a): VOILA and GAIfO learn from demonstrations recorded from the imitator's
  own rig; one policy per (algorithm, condition, seed) trained on road tracks 1-2, evaluated on all 12.
- ``mismatch`` (paper Fig. 4b): the same with demonstrations from the higher demonstrator rig, plus the
  matched condition so one figure shows both.
- ``hallway``  (paper Table I): VOILA from the human's hand-held video, VOILA-lidar and VOILA without
  mismatch from the robot's own demonstration, suboptimal and random references; evaluated on the training
  floor and on the perturbed and other-floor deployments.
- ``smoke``: the smallest grid that exercises every stage (CI, ``make test``).

Every suite with VOILA (latent) also runs its controls under each of VOILA's conditions (issue 11):
``survival`` (constant alive bonus, VOILA's done events) and ``voila-shuffled`` (the demonstration's
frames in a random order), trained, evaluated and drawn like VOILA.

Road suites also run the no-training ``expert`` (from randomised spawns: the floor a perfect imitator
reaches) and ``random`` references for context. Adding an algorithm or a world is one entry below.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from benchmarks.worlds import CONDITIONS, EnvsProvider, WorldProvider

ROAD_TRAIN = ("voila/Road-01-v0", "voila/Road-02-v0")
ROAD_ALL = tuple(f"voila/Road-{i:02d}-v0" for i in range(1, 13))
HALLWAY_TRAIN = ("voila/Hallway-v0",)
HALLWAY_ALL = ("voila/Hallway-v0", "voila/Hallway-Perturbed-v0", "voila/Hallway-OtherFloor-v0")


class UnknownSuiteError(KeyError):
    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


@dataclass(frozen=True)
class Entry:
    """One row of a suite: an algorithm under a condition (``none`` for references)."""

    algorithm: str
    condition: str

    def __post_init__(self) -> None:
        if self.condition not in CONDITIONS:
            raise ValueError(f"entry {self.algorithm}: condition {self.condition!r} is not one of {CONDITIONS}")


@dataclass(frozen=True)
class Cell:
    """One independent unit of work: train once, evaluate on every world of the suite."""

    algorithm: str
    condition: str
    seed: int

    @property
    def id(self) -> str:
        return f"{self.algorithm}__{self.condition}__seed{self.seed}"


@dataclass(frozen=True)
class Suite:
    name: str
    description: str
    train_worlds: tuple[str, ...]
    """Worlds the learners train on (and whose demonstrations they get)."""
    eval_worlds: tuple[str, ...]
    """Worlds every policy and reference is evaluated on."""
    entries: tuple[Entry, ...]
    figure_algorithms: tuple[str, ...] = ("voila", "gaifo")
    """Algorithms compared in the per-world bar chart (paper Fig. 4: VOILA vs GAIfO)."""
    provider: WorldProvider = field(default_factory=EnvsProvider, compare=False, repr=False)

    def cells(self, seeds: int) -> list[Cell]:
        """The grid: every entry x seeds 0..seeds-1, entry-major (all seeds of one entry together)."""
        return [Cell(e.algorithm, e.condition, s) for e in self.entries for s in range(seeds)]

    def with_eval_worlds(self, worlds: tuple[str, ...]) -> Suite:
        return dataclasses.replace(self, eval_worlds=tuple(worlds))


CONTROLS = ("survival", "voila-shuffled")
"""VOILA's controls (benchmarks.algorithms), run under every condition VOILA runs under."""


def _controls(conditions: tuple[str, ...]) -> tuple[Entry, ...]:
    return tuple(Entry(a, c) for a in CONTROLS for c in conditions)


def _road(name: str, description: str, conditions: tuple[str, ...]) -> Suite:
    learned = tuple(Entry(a, c) for a in ("voila", "gaifo") for c in conditions)
    return Suite(name, description, ROAD_TRAIN, ROAD_ALL,
                 learned + _controls(conditions) + (Entry("expert", "none"), Entry("random", "none")),
                 figure_algorithms=("voila", "gaifo", *CONTROLS))


SUITES: dict[str, Suite] = {
    s.name: s
    for s in (
        _road("matched", "road following, demos from the imitator's own rig (paper Fig. 4a)", ("matched",)),
        _road("mismatch", "road following, demos from the higher rig and from the own rig (paper Fig. 4b)",
              ("matched", "mismatched")),
        Suite("hallway", "hallway patrol with human-video demos and deployments (paper Table I)",
              HALLWAY_TRAIN, HALLWAY_ALL,
              (Entry("voila", "mismatched"), Entry("voila-lidar", "matched"), Entry("voila", "matched"),
               *_controls(("mismatched", "matched")), Entry("suboptimal", "none"), Entry("random", "none")),
              figure_algorithms=("voila", "voila-lidar", *CONTROLS, "suboptimal", "random")),
        Suite("smoke", "one train and one held-out track, every stage once (CI)",
              ROAD_TRAIN[:1], ("voila/Road-01-v0", "voila/Road-03-v0"),
              (Entry("voila", "mismatched"), Entry("gaifo", "mismatched"), *_controls(("mismatched",)),
               Entry("expert", "none"), Entry("random", "none")),
              figure_algorithms=("voila", "gaifo", *CONTROLS)),
    )
}


def get_suite(name: str) -> Suite:
    try:
        return SUITES[name]
    except KeyError:
        raise UnknownSuiteError(f"unknown suite {name!r}; valid suites: {', '.join(SUITES)}") from None

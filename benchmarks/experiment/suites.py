"""Suites are data: worlds x (algorithm, condition) entries x seeds, declared here and nowhere else.

- ``matched``  (paper Fig. 4a): VOILA and GAIfO learn from demonstrations recorded from the imitator's
  own rig; one policy per (algorithm, condition, seed) trained on road tracks 1-2, evaluated on all 12.
- ``mismatch`` (paper Fig. 4b): the same with demonstrations from the higher demonstrator rig, plus the
  matched condition so one figure shows both.
- ``hallway``  (paper Table I): VOILA from the human's hand-held video, VOILA-lidar and VOILA without
  mismatch from the robot's own demonstration, suboptimal and random references; evaluated on the training
  floor and on the perturbed and other-floor deployments.
- ``smoke``: the smallest grid that exercises every stage (CI, ``make test``).
- ``height-sweep`` (no paper has it): on the road, demonstrations from cameras at
  :data:`HEIGHT_SWEEP_M` (1.2 m = the car's own pose, up to 4.4 m; pitch as ``envs.road.sweep_rig``),
  VOILA and GAIfO trained from each (condition ``height-2.0m`` etc.) with both controls at every height,
  evaluated on the held-out tracks only.
  ``python -m benchmarks.diagnostics.heights RESULTS/height-sweep/PROFILE`` adds the reward diagnostics per height
  and the sweep figure.

Every suite with VOILA (latent) also runs its controls under each of VOILA's conditions:
``survival`` (constant alive bonus, VOILA's done events) and ``voila-shuffled`` (the demonstration's
frames in a random order), trained, evaluated and drawn like VOILA.

Every suite with GAIfO runs it twice: ``gaifo`` (the paper's: PPO at 10x VOILA's steps) and ``gaifo-sac``
(the same discriminator on VOILA's SAC learner, budget and policy input).

Every suite runs the oracles (``oracle``: VOILA's SAC, ``oracle-ppo``: GAIfO's PPO, each on the world's own
progress reward with no demonstration): what each learner reaches at the budget when its reward is right.
Road suites also run the no-training ``expert`` (from randomised spawns: the floor a perfect imitator
reaches), ``random`` and ``straight`` references for context. Adding an algorithm or a world is one entry below.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field

from benchmarks.experiment.worlds import CONDITIONS, EnvsProvider, WorldProvider

ROAD_TRAIN = ("voila/Road-01-v0", "voila/Road-02-v0")
ROAD_ALL = tuple(f"voila/Road-{i:02d}-v0" for i in range(1, 13))
HALLWAY_TRAIN = ("voila/Hallway-v0",)
HALLWAY_ALL = ("voila/Hallway-v0", "voila/Hallway-Perturbed-v0", "voila/Hallway-OtherFloor-v0")
DOMAIN_WORLDS = {"road": ROAD_TRAIN, "hallway": HALLWAY_TRAIN}
"""Training worlds per domain: the curves train and evaluate on these only (never on held-out worlds)."""


HEIGHT_SWEEP_M = (1.2, 2.0, 2.8, 3.6, 4.4)
"""Demonstrator camera heights of the ``height-sweep`` suite [m]; 1.2 m is the imitator's (car) own."""
HEIGHT_CONDITION = re.compile(r"height-(\d+\.\d)m")
"""A height-sweep condition: the demonstration was filmed from ``envs.road.sweep_rig(height_m)``."""


def height_condition(height_m: float) -> str:
    """1.2 -> ``height-1.2m`` (the condition label, and the demo rig's name)."""
    return f"height-{height_m:.1f}m"


def condition_height_m(condition: str) -> float | None:
    """``height-2.0m`` -> 2.0; None for any other condition."""
    match = HEIGHT_CONDITION.fullmatch(condition)
    return float(match.group(1)) if match else None


class UnknownSuiteError(KeyError):
    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


@dataclass(frozen=True)
class Entry:
    """One row of a suite: an algorithm under a condition (``none`` for references)."""

    algorithm: str
    condition: str

    def __post_init__(self) -> None:
        if self.condition not in CONDITIONS and not HEIGHT_CONDITION.fullmatch(self.condition):
            raise ValueError(f"entry {self.algorithm}: condition {self.condition!r} is not one of {CONDITIONS} "
                             "(or a height-sweep condition like height-2.0m)")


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
    report_steps: tuple[str, ...] = ("figures",)
    """What the driver draws once the cells are in, in order: names of :data:`benchmarks.runner.reports.REPORT_STEPS`
    (the summary, tables and figures; the height sweep adds its reward diagnostics)."""
    domain: str = "road"
    """``road`` or ``hallway``: which of a profile's per-domain settings (budgets) the suite runs with."""
    only_seeds: tuple[int, ...] | None = None
    """Run these training seeds only (``--only-seeds``); None: every seed below the config's count."""

    def cells(self, seeds: int) -> list[Cell]:
        """The grid: every entry x seeds 0..seeds-1 (those of ``only_seeds``), entry-major (all seeds of one
        entry together)."""
        return [Cell(e.algorithm, e.condition, s) for e in self.entries for s in range(seeds)
                if self.only_seeds is None or s in self.only_seeds]

    def with_eval_worlds(self, worlds: tuple[str, ...]) -> Suite:
        return dataclasses.replace(self, eval_worlds=tuple(worlds))

    def with_algorithm(self, name: str, needs_demo: bool) -> Suite:
        """The suite with one more algorithm: under every condition its demonstration-using entries have when
        ``needs_demo`` (as the controls run under VOILA's), else once under ``none``; drawn in its figures."""
        if needs_demo:
            conditions = tuple(dict.fromkeys(e.condition for e in self.entries if e.condition != "none"))
        else:
            conditions = ("none",)
        added = tuple(Entry(name, c) for c in conditions if Entry(name, c) not in self.entries)
        figures = self.figure_algorithms + ((name,) if name not in self.figure_algorithms else ())
        return dataclasses.replace(self, entries=self.entries + added, figure_algorithms=figures)


GAIFOS = ("gaifo", "gaifo-sac")
"""The GAIfO entries: the paper's (PPO, 10x VOILA's steps) and its discriminator on VOILA's SAC learner."""

CONTROLS = ("survival", "voila-shuffled")
"""VOILA's controls (benchmarks.runner.entries), run under every condition VOILA runs under."""


def _controls(conditions: tuple[str, ...]) -> tuple[Entry, ...]:
    return tuple(Entry(a, c) for a in CONTROLS for c in conditions)


BLIND_CONTROL = "survival-blind"
"""The survival control that cannot see the video (its episodes never end on the match count): run where the
match count ends many of ``survival``'s training episodes (the hallway); on the road it ends almost none, so
``survival`` is already blind there in practice (``training_endings.md`` of each folder counts it)."""

ORACLES = (Entry("oracle", "none"), Entry("oracle-ppo", "none"))
"""The learned references: VOILA's SAC and GAIfO's PPO on the world's own task reward (progress), no
demonstration, each at its learner's budget: the ceiling each learner can reach when the reward is right."""

PPO_LEARNERS = ("gaifo", "oracle-ppo")
"""The entries trained with PPO (GAIfO's learner; ``budget="gaifo"`` in benchmarks.runner.entries): they read
``gaifo.*``, never SAC's ``voila.*`` learner keys."""

ROAD_REFERENCES = (Entry("expert", "none"), Entry("random", "none"), Entry("straight", "none"), *ORACLES)
"""The road's references: untrained ones (the demonstrator, a random network, and the zero action: driving
straight ahead, which the road's spawns make fail) and the two oracles; a learner must beat all but the
expert and the oracles."""


def _road(name: str, description: str, conditions: tuple[str, ...]) -> Suite:
    learned = tuple(Entry(a, c) for a in ("voila", *GAIFOS) for c in conditions)
    return Suite(name, description, ROAD_TRAIN, ROAD_ALL, learned + _controls(conditions) + ROAD_REFERENCES,
                 figure_algorithms=("voila", *GAIFOS, *CONTROLS, "oracle", "oracle-ppo"))


class HeightSweepProvider(EnvsProvider):
    """Road worlds whose ``height-<h>m`` conditions are demonstrations from ``envs.road.sweep_rig(h)``."""

    def condition_rig(self, world_id: str, condition: str):
        height = condition_height_m(condition)
        if height is None:
            return None
        from envs.road import sweep_rig

        return sweep_rig(height)

    def check(self, world_id: str) -> None:
        """The world exists and every sweep rig is a valid camera for it (one line otherwise)."""
        super().check(world_id)
        from envs.registry import get_rig

        for height in HEIGHT_SWEEP_M:
            get_rig(world_id, self.condition_rig(world_id, height_condition(height)))


def _height_sweep() -> Suite:
    conditions = tuple(height_condition(h) for h in HEIGHT_SWEEP_M)
    learned = tuple(Entry(a, c) for a in ("voila", *GAIFOS) for c in conditions)
    # both controls at every height (as in every suite): the survival bonus (VOILA's mean F
    # along the expert path) and the 10-match rule both change with the demonstration's height
    return Suite("height-sweep", "road: demos from cameras at 1.2-4.4 m, VOILA and GAIfO from each, both "
                 "controls; held-out tracks; ends with the reward diagnostics per height and the sweep figure "
                 "(python -m benchmarks.diagnostics.heights redraws them)",
                 ROAD_TRAIN, ROAD_ALL[len(ROAD_TRAIN):],
                 learned + _controls(conditions) + ROAD_REFERENCES,
                 figure_algorithms=("voila", *GAIFOS, *CONTROLS, "oracle", "oracle-ppo"), provider=HeightSweepProvider(),
                 report_steps=("figures", "height-diagnostics"))


SUITES: dict[str, Suite] = {
    s.name: s
    for s in (
        _road("matched", "road following, demos from the imitator's own rig (paper Fig. 4a)", ("matched",)),
        _road("mismatch", "road following, demos from the higher rig and from the own rig (paper Fig. 4b)",
              ("matched", "mismatched")),
        Suite("hallway", "hallway patrol with human-video demos and deployments (paper Table I)",
              HALLWAY_TRAIN, HALLWAY_ALL,
              (Entry("voila", "mismatched"), Entry("voila-lidar", "matched"), Entry("voila", "matched"),
               *_controls(("mismatched", "matched")), *ORACLES, Entry("suboptimal", "none"), Entry("random", "none"),
               Entry(BLIND_CONTROL, "mismatched"), Entry(BLIND_CONTROL, "matched")),
              figure_algorithms=("voila", "voila-lidar", *CONTROLS, BLIND_CONTROL, "oracle", "suboptimal", "random"),
              domain="hallway"),
        Suite("smoke", "one train and one held-out track, every stage once (CI)",
              ROAD_TRAIN[:1], ("voila/Road-01-v0", "voila/Road-03-v0"),
              (Entry("voila", "mismatched"), *(Entry(a, "mismatched") for a in GAIFOS), *_controls(("mismatched",)),
               Entry("expert", "none"), Entry("random", "none"), *ORACLES),
              figure_algorithms=("voila", *GAIFOS, *CONTROLS, "oracle", "oracle-ppo")),
        _height_sweep(),
    )
}


def get_suite(name: str) -> Suite:
    try:
        return SUITES[name]
    except KeyError:
        raise UnknownSuiteError(f"unknown suite {name!r}; valid suites: {', '.join(SUITES)}") from None

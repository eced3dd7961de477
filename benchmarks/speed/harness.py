"""``python -m benchmarks.speed harness``: what the harness costs around its cells, and what workers buy.

Runs one suite (default: the smoke grid on the smoke profile) into fresh results folders, once per
``--workers`` value, after one untimed pass that warms the shared caches (demonstrations, RAE) so every
timed run does the same work. Per run it prints the suite's wall time beside the sum of its cells' own
train + eval times (the rest is the harness: validation, cache loads, worker start-up, summary, tables,
figures); cells get one torch thread each (``--set torch_threads=N`` to change); the last line is the speed-up of ``--workers 2`` over ``--workers 1`` (wall time ratio).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path


def _timed_run(suite_name: str, profile: str, overrides: dict, workers: int, results: Path) -> dict:
    from benchmarks.experiment.profiles import resolve_config
    from benchmarks.experiment.suites import get_suite
    from benchmarks.runner.driver import run_suite

    config = resolve_config(profile, overrides)
    report = run_suite(get_suite(suite_name), profile, config, results, workers=workers, progress=False,
                       say=lambda _line: None)
    ok = [r for r in report.results if r.status == "ok"]
    if len(ok) != len(report.results):
        bad = [f"{r.cell_id}: {r.status} {r.error}" for r in report.results if r.status != "ok"]
        raise SystemExit(f"harness benchmark: cells did not all run: {bad}")
    cells_s = sum(r.train_s + r.eval_s for r in ok)
    return {"workers": workers, "cells": len(ok), "wall_s": report.wall_s, "cells_s": cells_s,
            "longest_cell_s": max(r.train_s + r.eval_s for r in ok)}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.speed harness", description=__doc__.split("\n\n")[0])
    parser.add_argument("--suite", default="smoke")
    parser.add_argument("--profile", default="smoke")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="worker counts to compare")
    args = parser.parse_args(argv)
    from benchmarks.experiment.profiles import parse_set

    # one torch thread per cell in every run unless told otherwise: otherwise --workers 1 runs 2-thread
    # cells and the comparison measures thread oversubscription on a busy machine, not parallel cells
    overrides = {"torch_threads": "1", **parse_set(args.overrides)}
    rows = []
    with tempfile.TemporaryDirectory(prefix="harness-speed-") as tmp:
        _timed_run(args.suite, args.profile, overrides, 1, Path(tmp) / "warm")  # fills the caches, untimed
        for workers in args.workers:
            rows.append(_timed_run(args.suite, args.profile, overrides, workers, Path(tmp) / f"w{workers}"))
    print(f"suite {args.suite} on profile {args.profile}: {rows[0]['cells']} cells")
    print("| workers | suite wall [s] | sum of cells' train+eval [s] | longest cell [s] | harness overhead [s] |")
    print("| --- | --- | --- | --- | --- |")
    for r in rows:
        # with N workers the cells overlap: the ideal wall time is max(sum / N, longest cell)
        ideal = max(r["cells_s"] / r["workers"], r["longest_cell_s"])
        print(f"| {r['workers']} | {r['wall_s']:.1f} | {r['cells_s']:.1f} | {r['longest_cell_s']:.1f} | "
              f"{r['wall_s'] - ideal:.1f} |")
    by_workers = {r["workers"]: r for r in rows}
    if 1 in by_workers and 2 in by_workers:
        print(f"speed-up of --workers 2 over --workers 1 (wall time ratio): "
              f"{by_workers[1]['wall_s'] / by_workers[2]['wall_s']:.2f}")
    else:
        print(f"wall time ratio, sum of cells / suite wall: {rows[-1]['cells_s'] / rows[-1]['wall_s']:.2f}")
    return 0

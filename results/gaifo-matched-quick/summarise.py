"""Per-condition numbers of one or more harness results folders (the GAIfO matched-camera study of this folder).

    python results/gaifo-matched-quick/summarise.py OUT_DIR _runs/A/mismatch/quick [_runs/B/mismatch/quick ...]

Like fixed-length/summarise.py (mean / per-seed Hausdorff, collided and parked shares, mean progress, selected
steps), plus how each episode ended: ``collided``, ``off_road`` (terminated without a collision), ``route_end``
(reached the route's end: a truncation, the expert's own end) or ``time_limit`` (200 steps), and the mean
Hausdorff per world. Parked = time limit with under 20 m progress along the route; progress [m] = final x minus
the track's route start x (the road tracks run along x). Several folders are pooled (e.g. seed 0 from one run,
seeds 1-2 from another, same config); a cell present in two folders is an error.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from envs.road.tracks import make_track

PARKED_PROGRESS_M = 20.0
TIME_LIMIT_STEPS = 200
ROUTE_END_TOLERANCE_M = 1.0
"""Progress within this of the route's length counts as reaching the route end."""
CURVE_COLUMNS = ["time/total_timesteps", "returns/env_return", "gaifo/ep_len_mean", "gaifo/disc_acc_expert",
                 "gaifo/disc_acc_agent", "gaifo/reward_mean", "gaifo/absorbing_value", "gaifo/terminations"]


def _ending(row: pd.Series, route_m: float) -> str:
    if row["collided"]:
        return "collided"
    if row["progress_m"] >= route_m - ROUTE_END_TOLERANCE_M:
        return "route_end"
    if row["length_steps"] >= TIME_LIMIT_STEPS:
        return "time_limit"
    return "off_road"


def _cell_episodes(cell: Path) -> pd.DataFrame:
    episodes = pd.read_csv(cell / "episodes.csv")
    with np.load(cell / "trajectories.npz", allow_pickle=False) as traj:
        final_x = np.array([float(traj[key][-1, 0]) for key in episodes["trajectory_key"]])
    tracks = [make_track(int(w.split("-")[1])) for w in episodes["world"]]
    episodes["progress_m"] = final_x - np.array([t.start_x_m for t in tracks])
    route_m = np.array([t.route_end_x_m - t.start_x_m for t in tracks])
    episodes["parked"] = (episodes["length_steps"] >= TIME_LIMIT_STEPS) & (episodes["progress_m"] < PARKED_PROGRESS_M)
    episodes["ended"] = [_ending(row, r) for (_, row), r in zip(episodes.iterrows(), route_m, strict=True)]
    return episodes


def main(out: str, *roots: str) -> None:
    out_path = Path(out)
    (out_path / "cells").mkdir(parents=True, exist_ok=True)
    frames, selections, seen = [], [], set()
    for root in roots:
        for cell in sorted((Path(root) / "runs").iterdir()):
            if not (cell / "manifest.json").exists():
                continue
            if cell.name in seen:
                raise ValueError(f"cell {cell.name} is in two results folders; pass each cell once")
            seen.add(cell.name)
            episodes = _cell_episodes(cell)
            frames.append(episodes)
            dest = out_path / "cells" / cell.name
            dest.mkdir(exist_ok=True)
            episodes.to_csv(dest / "episodes.csv", index=False)
            for name in ("selection.json", "logs/progress.csv"):
                for found in cell.glob(f"train/**/{name}"):
                    shutil.copy(found, dest / Path(name).name)
            if (dest / "selection.json").exists():
                selections.append({"cell": cell.name, **json.loads((dest / "selection.json").read_text())})
    data = pd.concat(frames)
    data.to_csv(out_path / "episodes_all.csv", index=False)
    rows = []
    for (alg, cond), g in data.groupby(["algorithm", "condition"]):
        per_seed = g.groupby("seed")["hausdorff_m"].mean()
        ended = g["ended"].value_counts(normalize=True)
        rows.append({"algorithm": alg, "condition": cond, "seeds": len(per_seed), "episodes": len(g),
                     "hausdorff_m_mean": round(per_seed.mean(), 3),
                     "per_seed_m": " / ".join(f"{v:.1f}" for v in per_seed),
                     **{f"hausdorff_m_{w.split('/')[1].split('-v')[0]}": round(v, 1)
                        for w, v in g.groupby("world")["hausdorff_m"].mean().items()},
                     "collided_share": round(g["collided"].mean(), 3), "parked_share": round(g["parked"].mean(), 3),
                     **{f"{k}_share": round(float(ended.get(k, 0.0)), 3)
                        for k in ("off_road", "route_end", "time_limit")},
                     "length_steps_mean": round(g["length_steps"].mean(), 1),
                     "progress_m_mean": round(g["progress_m"].mean(), 2)})
    summary = pd.DataFrame(rows)
    summary.to_csv(out_path / "summary.csv", index=False)
    pd.set_option("display.width", 250)
    print(summary.to_string(index=False))
    if selections:
        sel = pd.DataFrame(selections)
        sel.to_csv(out_path / "selections.csv", index=False)
        print(sel.to_string(index=False))


if __name__ == "__main__":
    if len(sys.argv) < 3:
        raise SystemExit("usage: summarise.py OUT_DIR RESULTS_FOLDER [RESULTS_FOLDER ...]")
    main(sys.argv[1], *sys.argv[2:])

"""The rigid-vs-cable spine study: what the thesis could not measure (its simulator had only
rigid spine joints).

Two parts, each run on both spine models (``cables``: the tension-only wires on winches;
``joints``: six position-servoed spine joints, `tqbot_drake.station`):

* every gait of the library for `duration` seconds: distance, stability value and fall per
  model, and their differences (cables − joints);
* the trot's roll–yaw phase grid (experiment 1's cells, `roll_yaw_sweep.cell_gait`) at one
  amplitude, plus the baseline without spine motion: both distance heat maps side by side,
  their correlation over the grid, and where the best phases lie for each model.

Cells are resumable and run on worker processes or Ray (`tqbot_drake.cells`).
"""

import json
import math
from pathlib import Path

import numpy as np

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.cells import run_study
from tqbot_drake.experiments.roll_yaw_sweep import run_cell

SPINES = ("cables", "joints")


def gait_cells(gaits) -> list[dict]:
    return [dict(key=f"gait_{gait}_{spine}", part="gait", gait=gait, spine=spine)
            for gait in gaits for spine in SPINES]


def grid_cells(amplitude_deg: float, phases: int) -> list[dict]:
    grid = [2 * math.pi * k / phases for k in range(phases)]
    cells = []
    for spine in SPINES:
        cells.append(dict(key=f"baseline_{spine}", part="grid", study="baseline", spine=spine,
                          amplitude_deg=0.0, roll_phase=0.0, yaw_phase=0.0, repeat=0))
        for i, roll in enumerate(grid):
            for j, yaw in enumerate(grid):
                cells.append(dict(key=f"grid_{spine}_r{i}of{phases}_y{j}of{phases}",
                                  part="grid", study="grid", spine=spine,
                                  amplitude_deg=amplitude_deg, roll_phase=roll, yaw_phase=yaw,
                                  repeat=0, i=i, j=j))
    return cells


def run_compare_cell(cell, duration: float, scenario_file: str | None) -> dict:
    """One cell (in a worker): a library gait, or a grid cell through the sweep's runner."""
    if cell["part"] == "grid":
        return run_cell(cell, duration, scenario_file)
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.scenario import load_scenario
    from tqbot_drake.walking import run_walk
    scenario = load_scenario(scenario_file) if scenario_file else load_scenario()
    result = run_walk(scenario, cell["gait"], duration, spine_model=cell["spine"])
    return dict(cell, travel_distance_m=result.travel_distance_m,
                net_forward_m=result.net_displacement_m[0],
                stability_value=result.stability_value, fell=result.fell)


def summarize(rows, phases: int) -> dict:
    """Per gait the two models and their differences; for the grid both maps' statistics,
    their correlation and best phases."""
    by_key = {r["key"]: r for r in rows}
    gaits = {}
    for gait in sorted({r["gait"] for r in rows if r["part"] == "gait"}):
        c, j = by_key[f"gait_{gait}_cables"], by_key[f"gait_{gait}_joints"]
        gaits[gait] = dict(
            cables={k: c[k] for k in ("travel_distance_m", "net_forward_m", "stability_value",
                                      "fell")},
            joints={k: j[k] for k in ("travel_distance_m", "net_forward_m", "stability_value",
                                      "fell")},
            distance_diff_m=c["travel_distance_m"] - j["travel_distance_m"],
            stability_diff=c["stability_value"] - j["stability_value"],
            falls_differ=c["fell"] != j["fell"])
    maps = distance_maps(rows, phases)
    grid = {}
    for spine, grid_map in maps.items():
        i, j = np.unravel_index(np.nanargmax(grid_map), grid_map.shape)
        base = by_key[f"baseline_{spine}"]
        cells = [r for r in rows if r["part"] == "grid" and r["study"] == "grid"
                 and r["spine"] == spine]
        grid[spine] = dict(
            mean_distance_m=float(np.nanmean(grid_map)), best_distance_m=float(grid_map[i, j]),
            best_roll_phase=2 * math.pi * int(i) / phases,
            best_yaw_phase=2 * math.pi * int(j) / phases,
            baseline_distance_m=base["travel_distance_m"],
            falls=int(sum(r["fell"] for r in cells)))
    a, b = maps["cables"].ravel(), maps["joints"].ravel()
    correlation = (float(np.corrcoef(a, b)[0, 1]) if np.std(a) > 0 and np.std(b) > 0
                   else None)
    return dict(gaits=gaits, grid=grid, grid_correlation=correlation, phases=phases)


def distance_maps(rows, phases: int) -> dict:
    """Per spine model the (roll phase × yaw phase) travel-distance grid."""
    maps = {spine: np.full((phases, phases), np.nan) for spine in SPINES}
    for r in rows:
        if r["part"] == "grid" and r["study"] == "grid":
            maps[r["spine"]][r["i"], r["j"]] = r["travel_distance_m"]
    return maps


def run_compare_spines(out: Path, gaits, amplitude_deg: float = 5.0, phases: int = 8,
                       duration: float = 20.0, workers: int = 2,
                       scenario_file: str | None = None, progress: bool = True,
                       backend: str = "local", address: str | None = None) -> dict:
    """Runs the study (resumable); writes compare_spines.json and the heat-map figure."""
    out = Path(out)
    cells = gait_cells(gaits) + grid_cells(amplitude_deg, phases)
    rows, computed, reused = run_study(out, cells, run_compare_cell, (duration, scenario_file),
                                       workers=workers, backend=backend, address=address,
                                       progress=progress, desc="compare spines")
    result = summarize(rows, phases)
    result.update(amplitude_deg=amplitude_deg, duration_s=duration, computed=computed,
                  reused=reused)
    write_text_atomic(out / "compare_spines.json", json.dumps(result, indent=2) + "\n")
    result["figure"] = str(plot_maps(distance_maps(rows, phases), amplitude_deg, out))
    return result


def plot_maps(maps, amplitude_deg: float, out: Path) -> Path:
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.5))
    low = np.nanmin([np.nanmin(m) for m in maps.values()])
    high = np.nanmax([np.nanmax(m) for m in maps.values()])
    for ax, (spine, grid_map) in zip(axs, maps.items()):
        n = grid_map.shape[0]
        image = ax.imshow(grid_map, origin="lower", aspect="auto", vmin=low, vmax=high,
                          extent=(-0.5, n - 0.5, -0.5, n - 0.5))
        ax.set(xlabel=f"yaw phase [2π/{n}]", ylabel=f"roll phase [2π/{n}]",
               title=f"{spine} spine: travel distance [m]")
        fig.colorbar(image, ax=ax)
    fig.suptitle(f"trot, spine roll & yaw {amplitude_deg:g}°: cable spine vs joint spine")
    fig.tight_layout()
    path = out / "compare_spines_grid.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


__all__ = ["run_compare_spines", "gait_cells", "grid_cells", "summarize", "SPINES"]

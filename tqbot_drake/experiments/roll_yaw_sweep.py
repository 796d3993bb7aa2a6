"""Experiment 1 (SPEC §6.2): the spine roll–yaw phase study in trot, as a resumable sweep.

Cells (each one 20 s walk of the trot, spine pitch still, roll and yaw at one amplitude):

* ``study``: amplitudes 0, 2, 3, 4, 6, 8° × roll and yaw phase lags over {0, π/2, π, 3π/2}²;
* ``grid``: amplitudes 2.5° and 5° × roll and yaw phase lags each over 16 values (256 cells);
* ``baseline``: no spine motion, 10 runs whose initial CPG phases differ by a seeded
  perturbation (uniform ±0.05 rad, assumed: the simulation itself is deterministic, so the
  thesis's 10 baseline runs need some variation to differ at all).

Every finished cell is written atomically to ``cells/<key>.json`` under the output directory
(temporary file, then rename), so a killed sweep resumes without recomputing them, whichever
backend ran it; the CSV and heat maps are rebuilt from the cell files. Cells run in worker
processes or as Ray tasks (`tqbot_drake.cells`; each builds its own Diagram: Drake
objects do not pickle, so a worker receives only the cell's plain description).
"""

import copy
import csv
import io
import json
import math
import time
from pathlib import Path

import numpy as np

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.cells import run_study

STUDY_AMPLITUDES_DEG = (0.0, 2.0, 3.0, 4.0, 6.0, 8.0)
GRID_AMPLITUDES_DEG = (2.5, 5.0)
BASELINE_PHASE_SPREAD = 0.05  # [rad] ± initial-phase perturbation of the baseline runs (assumed)
FIELDS = ("key", "study", "amplitude_deg", "roll_phase", "yaw_phase", "repeat",
          "travel_distance_m", "net_forward_m", "stability_value", "fell", "wall_s")


def sweep_cells(study_amplitudes=STUDY_AMPLITUDES_DEG, grid_amplitudes=GRID_AMPLITUDES_DEG,
                phases: int = 16, repeats: int = 10) -> list[dict]:
    """The cells of the sweep, each a plain dict with a unique ``key``."""
    cells = []
    quarter = [k * math.pi / 2 for k in range(4)]
    for amplitude in study_amplitudes:
        for i, roll in enumerate(quarter):
            for j, yaw in enumerate(quarter):
                cells.append(dict(key=f"study_a{amplitude:g}_r{i}of4_y{j}of4", study="study",
                                  amplitude_deg=amplitude, roll_phase=roll, yaw_phase=yaw,
                                  repeat=0))
    grid = [2 * math.pi * k / phases for k in range(phases)]
    for amplitude in grid_amplitudes:
        for i, roll in enumerate(grid):
            for j, yaw in enumerate(grid):
                cells.append(dict(key=f"grid_a{amplitude:g}_r{i}of{phases}_y{j}of{phases}",
                                  study="grid", amplitude_deg=amplitude, roll_phase=roll,
                                  yaw_phase=yaw, repeat=0))
    for repeat in range(repeats):
        cells.append(dict(key=f"baseline_{repeat}", study="baseline", amplitude_deg=0.0,
                          roll_phase=0.0, yaw_phase=0.0, repeat=repeat))
    return cells


def cell_gait(cell):
    """The trot of one cell: spine pitch still, roll and yaw at the cell's amplitude and lags."""
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.cpg import PITCH, ROLL, YAW, load_gait
    gait = copy.deepcopy(load_gait("trot"))
    amplitude = math.radians(cell["amplitude_deg"])
    for index in (ROLL, YAW):
        gait.amplitude_stance[index] = gait.amplitude_swing[index] = amplitude
    gait.amplitude_stance[PITCH] = gait.amplitude_swing[PITCH] = 0.0
    gait.phase_lag[ROLL] = cell["roll_phase"]
    gait.phase_lag[YAW] = cell["yaw_phase"]
    gait.name = cell["key"]
    return gait


def run_cell(cell, duration: float, scenario_file: str | None, scenario=None) -> dict:
    """Runs one cell (in a worker process); returns its CSV row. An optional ``spine`` key
    ("cables" or "joints") overrides the scenario's spine model, an optional ``start_xy``
    [m] the start of the middle segment (default the origin); ``scenario`` (a `Scenario`)
    instead of the file."""

    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.scenario import load_scenario
    from tqbot_drake.walking import run_walk
    if scenario is None:
        scenario = load_scenario(scenario_file) if scenario_file else load_scenario()
    gait = cell_gait(cell)
    schedule = [(0.0, gait)]
    start = time.perf_counter()
    initial = None
    if cell["study"] == "baseline":
        rng = np.random.default_rng(scenario.seed * 1000 + cell["repeat"])
        initial = (gait.phase_lag + rng.uniform(-BASELINE_PHASE_SPREAD, BASELINE_PHASE_SPREAD,
                                                gait.phase_lag.shape)) % (2 * math.pi)
    result = run_walk(scenario, schedule=schedule, duration=duration,
                      initial_phases=initial, spine_model=cell.get("spine"),
                      start_xy=cell.get("start_xy", (0.0, 0.0)))
    return dict(cell, travel_distance_m=result.travel_distance_m,
                net_forward_m=result.net_displacement_m[0],
                stability_value=result.stability_value, fell=result.fell,
                wall_s=time.perf_counter() - start)


def run_sweep(out: Path, cells, duration: float = 20.0, workers: int = 2,
              scenario_file: str | None = None, progress: bool = True,
              backend: str = "local", address: str | None = None) -> dict:
    """Runs every cell not already finished under `out` (worker processes, or Ray: see
    `tqbot_drake.cells`); returns a summary.

    Returns:
        dict with ``computed`` and ``reused`` cell counts, the ``csv`` path and ``figures``.
    """
    out = Path(out)
    rows, computed, reused = run_study(out, cells, run_cell, (duration, scenario_file),
                                       workers=workers, backend=backend, address=address,
                                       progress=progress, desc="roll-yaw sweep")
    table = io.StringIO(newline="")
    writer = csv.DictWriter(table, fieldnames=FIELDS)
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row[k] for k in FIELDS})
    csv_path = write_text_atomic(out / "roll_yaw_sweep.csv", table.getvalue())
    figures = plot_sweep(rows, out)
    return dict(computed=computed, reused=reused, cells=len(cells), csv=str(csv_path),
                figures=[str(p) for p in figures], summary=summarize(rows))


def summarize(rows) -> dict:
    """Per study and amplitude: mean and best distance and stability; the baseline's spread."""
    out = {}
    for study in ("study", "grid"):
        for amplitude in sorted({r["amplitude_deg"] for r in rows if r["study"] == study}):
            cell = [r for r in rows if r["study"] == study and r["amplitude_deg"] == amplitude]
            best = max(cell, key=lambda r: r["travel_distance_m"])
            out[f"{study}_{amplitude:g}deg"] = dict(
                runs=len(cell), mean_distance_m=float(np.mean([r["travel_distance_m"]
                                                               for r in cell])),
                best_distance_m=best["travel_distance_m"],
                best_roll_phase=best["roll_phase"], best_yaw_phase=best["yaw_phase"],
                mean_stability=float(np.mean([r["stability_value"] for r in cell])),
                falls=int(sum(r["fell"] for r in cell)))
    base = [r for r in rows if r["study"] == "baseline"]
    if base:
        d = [r["travel_distance_m"] for r in base]
        out["baseline"] = dict(runs=len(base), mean_distance_m=float(np.mean(d)),
                               std_distance_m=float(np.std(d)),
                               mean_stability=float(np.mean([r["stability_value"]
                                                             for r in base])),
                               falls=int(sum(r["fell"] for r in base)))
    return out


def plot_sweep(rows, out: Path) -> list[Path]:
    """Heat maps of distance and stability over (roll phase, yaw phase) per grid amplitude,
    and the amplitude study's mean distance and stability per amplitude."""
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt
    written = []
    for study in ("grid", "study"):
        for amplitude in sorted({r["amplitude_deg"] for r in rows if r["study"] == study}):
            cell = [r for r in rows if r["study"] == study and r["amplitude_deg"] == amplitude]
            rolls = sorted({r["roll_phase"] for r in cell})
            yaws = sorted({r["yaw_phase"] for r in cell})
            fig, axs = plt.subplots(1, 2, figsize=(11, 4.5))
            for ax, metric, label in ((axs[0], "travel_distance_m", "travel distance [m]"),
                                      (axs[1], "stability_value", "stability value S")):
                grid = np.full((len(rolls), len(yaws)), np.nan)
                for r in cell:
                    grid[rolls.index(r["roll_phase"]), yaws.index(r["yaw_phase"])] = r[metric]
                image = ax.imshow(grid, origin="lower", aspect="auto",
                                  extent=(-0.5, len(yaws) - 0.5, -0.5, len(rolls) - 0.5))
                ax.set(xlabel=f"yaw phase [2π/{len(yaws)}]",
                       ylabel=f"roll phase [2π/{len(rolls)}]", title=label)
                fig.colorbar(image, ax=ax)
            fig.suptitle(f"trot, spine roll & yaw {amplitude:g}° ({study})")
            fig.tight_layout()
            path = out / f"roll_yaw_{study}_{amplitude:g}deg.png"
            fig.savefig(path, dpi=100)
            plt.close(fig)
            written.append(path)
    return written


def load_cells(out) -> dict:
    """The finished cells of a sweep folder (``out/cells/*.json``), by key."""
    folder = Path(out) / "cells"
    if not folder.is_dir():
        raise FileNotFoundError(f"{out}: no cells/ folder (not a sweep's --out)")
    return {f.stem: json.loads(f.read_text()) for f in sorted(folder.glob("*.json"))}


def sweep_agreement(reference: dict, other: dict) -> dict:
    """How far a sweep (e.g. at a coarser plant step) agrees with a reference sweep, over the
    cells both have (dicts of rows by key, as `load_cells` returns).

    Returns ``cells`` (shared), ``falls`` and ``reference_falls``, ``fall_agreement`` (share
    of cells with the same outcome); over the cells standing in both, the median and 90th
    percentile of |Δdistance| / reference distance and of |ΔS| / reference S; the Pearson
    correlations of distance and of S over all shared cells; and ``best_cell_agreement``:
    per study and amplitude above 0 (each 4 × 4 or phase grid; at 0° the phases move nothing),
    whether the farthest-walking cell that did not fall is the same cell, with both keys.
    """
    keys = sorted(set(reference) & set(other))
    if len(keys) < 2:
        raise ValueError(f"the sweeps share {len(keys)} cell(s): nothing to compare")

    def column(rows, name):
        return np.array([rows[k][name] for k in keys], dtype=float)

    d0, d = column(reference, "travel_distance_m"), column(other, "travel_distance_m")
    s0, s = column(reference, "stability_value"), column(other, "stability_value")
    f0, f = column(reference, "fell").astype(bool), column(other, "fell").astype(bool)
    standing = ~f0 & ~f & (d0 > 0) & (s0 > 0)
    distance_error = np.abs(d - d0)[standing] / d0[standing]
    stability_error = np.abs(s - s0)[standing] / s0[standing]

    def quantiles(x):
        return (float(np.median(x)), float(np.quantile(x, 0.9))) if len(x) else (None, None)

    def correlation(x, y):
        return float(np.corrcoef(x, y)[0, 1]) if np.std(x) > 0 and np.std(y) > 0 else None

    best = {}
    groups = {(reference[k]["study"], reference[k]["amplitude_deg"]) for k in keys
              if reference[k]["study"] != "baseline" and reference[k]["amplitude_deg"] > 0}
    for study, amplitude in sorted(groups):
        members = [k for k in keys if reference[k]["study"] == study
                   and reference[k]["amplitude_deg"] == amplitude]

        def farthest(rows, members=members):
            upright = [k for k in members if not rows[k]["fell"]]
            return max(upright, key=lambda k: rows[k]["travel_distance_m"]) if upright else None

        ref_best, other_best = farthest(reference), farthest(other)
        best[f"{study}_{amplitude:g}deg"] = dict(reference=ref_best, other=other_best,
                                                 same=ref_best == other_best)
    (d_med, d_p90), (s_med, s_p90) = quantiles(distance_error), quantiles(stability_error)
    return dict(cells=len(keys), falls=int(f.sum()), reference_falls=int(f0.sum()),
                fall_agreement=float(np.mean(f == f0)), standing_in_both=int(standing.sum()),
                distance_rel_error_median=d_med, distance_rel_error_p90=d_p90,
                stability_rel_error_median=s_med, stability_rel_error_p90=s_p90,
                distance_correlation=correlation(d0, d),
                stability_correlation=correlation(s0, s),
                best_cell_agreement=best,
                mean_wall_s=float(np.mean([other[k]["wall_s"] for k in keys])),
                reference_mean_wall_s=float(np.mean([reference[k]["wall_s"] for k in keys])))


__all__ = ["sweep_cells", "run_sweep", "run_cell", "cell_gait", "summarize", "plot_sweep",
           "load_cells", "sweep_agreement",
           "STUDY_AMPLITUDES_DEG", "GRID_AMPLITUDES_DEG"]

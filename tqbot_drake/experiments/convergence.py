"""Time-step convergence: every gait of the library at each plant step, against the finest.

One cell per (gait, plant step): the gait walked `duration` seconds from the standing pose on
the scenario with ``rates.plant_time_step`` set to that step (the control rate stays 300 Hz).
A step the cables' explicit-stability check refuses (`CableStabilityError`) is recorded as
refused, not raised. Cells are resumable and run on worker processes or Ray
(`tqbot_drake.cells`).

`converged_step` picks the largest step at which every gait matches the finest step within a
tolerance: the same fall outcome, the travel distance within ``tolerance`` of the finest
step's (relative, with a 0.05 m floor), and the stability value within ``tolerance``
(relative, with a 0.02 floor).
"""

import csv
import io
import json
from pathlib import Path

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.cells import run_study

STEPS_MS = (0.5, 1.0, 2.0, 4.0)
DISTANCE_FLOOR_M = 0.05  # [m] below this a distance difference is noise (assumed)
STABILITY_FLOOR = 0.02  # below this a stability difference is noise (assumed)
FIELDS = ("key", "gait", "step_ms", "refused", "travel_distance_m", "net_forward_m",
          "net_left_m", "stability_value", "fell", "fall_reason", "realtime_factor")


def convergence_cells(gaits, steps_ms) -> list[dict]:
    return [dict(key=f"{gait}_{step:g}ms", gait=gait, step_ms=float(step))
            for gait in gaits for step in steps_ms]


def run_convergence_cell(cell, duration: float, scenario_file: str | None) -> dict:
    """One gait at one plant step (in a worker); its row."""
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.cables import CableStabilityError
    from tqbot_drake.scenario import load_scenario
    from tqbot_drake.walking import run_walk
    base = load_scenario(scenario_file) if scenario_file else load_scenario()
    scenario = load_scenario(data=f"rates: {{plant_time_step: {cell['step_ms'] / 1000!r}}}",
                             defaults=base)
    try:
        result = run_walk(scenario, cell["gait"], duration)
    except CableStabilityError as e:
        return dict(cell, refused=str(e), travel_distance_m=None, net_forward_m=None,
                    net_left_m=None, stability_value=None, fell=None, fall_reason=None,
                    realtime_factor=None)
    return dict(cell, refused=None, travel_distance_m=result.travel_distance_m,
                net_forward_m=result.net_displacement_m[0],
                net_left_m=result.net_displacement_m[1], stability_value=result.stability_value,
                fell=result.fell, fall_reason=result.fall_reason,
                realtime_factor=result.realtime_factor)


def compare(rows, tolerance: float) -> dict:
    """Per gait and step: the differences from the finest step and whether they are within
    `tolerance` (module docstring)."""
    out = {}
    for gait in sorted({r["gait"] for r in rows}):
        cells = sorted((r for r in rows if r["gait"] == gait), key=lambda r: r["step_ms"])
        reference = cells[0]
        out[gait] = []
        for r in cells:
            entry = dict(step_ms=r["step_ms"], refused=r["refused"],
                         realtime_factor=r["realtime_factor"])
            if r["refused"] is None and reference["refused"] is None:
                d = r["travel_distance_m"] - reference["travel_distance_m"]
                s = r["stability_value"] - reference["stability_value"]
                entry.update(
                    distance_diff_m=d, forward_diff_m=r["net_forward_m"]
                    - reference["net_forward_m"], stability_diff=s,
                    same_fall=r["fell"] == reference["fell"],
                    within=(r["fell"] == reference["fell"]
                            and abs(d) <= max(tolerance * reference["travel_distance_m"],
                                              DISTANCE_FLOOR_M)
                            and abs(s) <= max(tolerance * reference["stability_value"],
                                              STABILITY_FLOOR)))
            else:
                entry["within"] = False
            out[gait].append(entry)
    return out


def converged_step(comparison) -> float | None:
    """[ms] The largest step within tolerance for every gait (and every finer step too)."""
    steps = sorted({e["step_ms"] for entries in comparison.values() for e in entries})
    best = None
    for step in steps:
        if all(e["within"] for entries in comparison.values() for e in entries
               if e["step_ms"] == step):
            best = step
        else:
            break
    return best


def run_convergence(out: Path, gaits, steps_ms=STEPS_MS, duration: float = 20.0,
                    workers: int = 2, scenario_file: str | None = None, tolerance: float = 0.1,
                    progress: bool = True, backend: str = "local",
                    address: str | None = None) -> dict:
    """Runs the study (resumable); writes convergence.csv, convergence.json and a figure."""
    out = Path(out)
    cells = convergence_cells(gaits, sorted(steps_ms))
    rows, computed, reused = run_study(out, cells, run_convergence_cell,
                                       (duration, scenario_file), workers=workers,
                                       backend=backend, address=address, progress=progress,
                                       desc="convergence")
    comparison = compare(rows, tolerance)
    result = dict(duration_s=duration, tolerance=tolerance, steps_ms=sorted(steps_ms),
                  converged_step_ms=converged_step(comparison), gaits=comparison,
                  computed=computed, reused=reused)
    table = io.StringIO(newline="")
    writer = csv.DictWriter(table, fieldnames=FIELDS)
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row[k] for k in FIELDS})
    write_text_atomic(out / "convergence.csv", table.getvalue())
    write_text_atomic(out / "convergence.json", json.dumps(result, indent=2) + "\n")
    result["figure"] = str(plot_convergence(rows, out))
    return result


def plot_convergence(rows, out: Path) -> Path:
    """Travel distance and real-time factor against the plant step, one line per gait."""
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt
    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    for gait in sorted({r["gait"] for r in rows}):
        cells = sorted((r for r in rows if r["gait"] == gait and r["refused"] is None),
                       key=lambda r: r["step_ms"])
        steps = [r["step_ms"] for r in cells]
        axs[0].plot(steps, [r["travel_distance_m"] for r in cells], "o-", label=gait)
        axs[1].plot(steps, [r["realtime_factor"] for r in cells], "o-", label=gait)
    for ax, label in zip(axs, ("travel distance [m]", "real-time factor")):
        ax.set(xscale="log", xlabel="plant step [ms]", ylabel=label)
        ax.grid(True, alpha=0.3)
    axs[0].legend(fontsize=7)
    fig.tight_layout()
    path = out / "convergence.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


__all__ = ["run_convergence", "convergence_cells", "run_convergence_cell", "compare",
           "converged_step", "STEPS_MS"]

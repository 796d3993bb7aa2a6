"""What constant spine motion does to a spine task's gait (`tqbot spine-probe`): the speeds a
spine policy can reach, measured before training one.

The spine task's gait is the library gait's legs with the spine still
(`tasks.without_spine_motion`); its action sets the spine oscillators' F^x, F^r, F^v (SPEC
eq. 4.17: θ = x + F^x + (r + F^r) cos(φ + F^v)). With the spine still, r = 0, so a spine
oscillator's motion is F^r cos(φ + F^v): a negative amplitude is the same motion shifted by π,
and every phase shift ψ in [0, 2π) is reachable at the default phase scale (±π/2) as

    ψ ∈ [0, π/2] ∪ [3π/2, 2π):  F^r = +A, F^v = ψ (wrapped to ±π/2);
    otherwise:                  F^r = −A, F^v = ψ − π.

Cells (each `experiments.learning.run_episodes`: the task's env on flat ground, a constant
action, ``episodes`` episodes of ``duration`` s from the evaluation's seeds):

* ``still`` — no spine motion;
* ``grid`` — the named spine oscillators (``roll``, ``pitch``, ``yaw``) at amplitude
  ``amplitude_deg``, each at ``phases`` shifts 2πk/phases, every combination;
* ``curve`` — the fastest grid cell with no fall (mean forward speed) at amplitudes
  ``curve`` × A: how speed follows the amplitude along it.

Reported per cell: mean forward speed in the start heading (its spread over the episodes),
falls, stability value; the fastest and the slowest grid cell among those with no fall; the CSV
and a heat map (two oscillators) or a line (one). Cells are resumable (``cells/*.json``).
"""

import csv
import io
import itertools
import json
import math
from pathlib import Path

import numpy as np

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.errors import UserError
from tqbot_drake.experiments.learning import _cells_run
from tqbot_drake.rl.evaluate import EVAL_TERRAIN_SEED
from tqbot_drake.rl.tasks import FAMILIES, load_config, make_task

SPINE = ("roll", "pitch", "yaw")  # oscillators 1..3: entries 0..2 of each action family
CURVE = (0.25, 0.5, 0.75, 1.25, 1.5)


def spine_action(config, motion: dict) -> list[float]:
    """The spine task's 9 actions (offsets, amplitudes, phases of roll, pitch, yaw) for
    ``motion`` = {oscillator: (amplitude [rad], phase shift [rad])}, at the configured
    scales; an amplitude beyond the action space is refused."""
    scale = config["env"]["spine_action_scale"]
    action = np.zeros(3 * len(SPINE))
    for name, (amplitude, shift) in motion.items():
        k = SPINE.index(name)
        shift = shift % (2 * math.pi)
        sign, phase = (1.0, shift) if shift <= math.pi / 2 else \
            (1.0, shift - 2 * math.pi) if shift >= 3 * math.pi / 2 else (-1.0, shift - math.pi)
        if abs(phase) > scale["phase"] + 1e-9:
            raise UserError(f"spine phase shift {shift:.3f} rad needs a phase scale ≥ "
                            f"{abs(phase):.3f} (env.spine_action_scale.phase)")
        if amplitude > scale["amplitude"] + 1e-9:
            raise UserError(f"spine amplitude {amplitude:.3f} rad exceeds the action scale "
                            f"{scale['amplitude']} rad (env.spine_action_scale.amplitude)")
        action[FAMILIES.index("amplitude") * 3 + k] = sign * amplitude / scale["amplitude"]
        action[FAMILIES.index("phase") * 3 + k] = phase / scale["phase"]
    return action.tolist()


def probe_cells(task: str, oscillators, amplitude_deg: float, phases: int, episodes: int,
                duration: float, seed: int, scenario_yaml: str | None = None) -> list[dict]:
    """The still and grid cells (`run_episodes` cells, ``name`` unique)."""
    config = load_config()
    if make_task(task, config).kind != "spine":  # make_task refuses an unknown task
        raise UserError(f"--task must be a spine task (spine-walk, ...), got {task!r}")
    unknown = [o for o in oscillators if o not in SPINE]
    if unknown or not oscillators or len(set(oscillators)) != len(oscillators):
        raise UserError(f"--spine must name distinct spine oscillators of {list(SPINE)}, got "
                        f"{list(oscillators)}")
    if phases < 2:
        raise UserError(f"--phases must be at least 2, got {phases}")
    amplitude = math.radians(amplitude_deg)
    base = dict(task=task, terrain_seed=EVAL_TERRAIN_SEED, seed=int(seed),
                num_episodes=int(episodes), duration=float(duration), terrain="flat",
                scenario=scenario_yaml)
    cells = [dict(base, name="still", kind="still", amplitude_deg=0.0, shifts=[],
                  constant=[0.0] * 9)]
    for ks in itertools.product(range(phases), repeat=len(oscillators)):
        shifts = [2 * math.pi * k / phases for k in ks]
        motion = {o: (amplitude, s) for o, s in zip(oscillators, shifts)}
        cells.append(dict(base, name="grid_" + "_".join(
            f"{o}{k}of{phases}" for o, k in zip(oscillators, ks)), kind="grid",
            amplitude_deg=float(amplitude_deg), shifts=shifts,
            constant=spine_action(config, motion)))
    return cells


def _row(result: dict, oscillators) -> dict:
    e = result["episodes"]
    return dict(name=result["name"], kind=result["kind"], amplitude_deg=result["amplitude_deg"],
                **{f"{o}_shift_pi": round(s / math.pi, 4)
                   for o, s in zip(oscillators, result["shifts"])},
                mean_speed_mps=float(np.mean([x["mean_speed_mps"] for x in e])),
                speed_spread_mps=float(np.ptp([x["mean_speed_mps"] for x in e])),
                falls=int(sum(x["fell"] for x in e)), episodes=len(e),
                stability_value=float(np.mean([x["stability_value"] for x in e])))


def run_spine_probe(out="out/spine_probe", task: str = "spine-trot", oscillators=("roll", "yaw"),
                    amplitude_deg: float = 5.0, phases: int = 8, episodes: int = 1,
                    duration: float = 10.0, seed: int = 1, curve=CURVE,
                    workers: int = 2, scenario_yaml: str | None = None) -> dict:
    """`tqbot spine-probe` (module docstring); returns the report (also ``probe.json``)."""
    out = Path(out)
    oscillators = tuple(oscillators)
    cells = probe_cells(task, oscillators, amplitude_deg, phases, episodes, duration, seed,
                        scenario_yaml)
    results = _cells_run(cells, out, workers)
    rows = [_row(results[c["name"]], oscillators) for c in cells]
    grid = [r for r, c in zip(rows, cells) if c["kind"] == "grid" and r["falls"] == 0]
    if not grid:
        raise UserError("every grid cell fell: no motion to follow along its amplitude")
    best = max(grid, key=lambda r: r["mean_speed_mps"])
    best_cell = next(c for c in cells if c["name"] == best["name"])
    config = load_config()
    curve_cells = []
    for factor in curve:
        motion = {o: (math.radians(amplitude_deg) * factor, s)
                  for o, s in zip(oscillators, best_cell["shifts"])}
        curve_cells.append(dict(best_cell, name=f"curve_{factor:g}_{best['name']}",
                                kind="curve", amplitude_deg=amplitude_deg * factor,
                                constant=spine_action(config, motion)))
    curve_results = _cells_run(curve_cells, out, workers)
    curve_rows = [_row(curve_results[c["name"]], oscillators) for c in curve_cells]
    report = dict(task=task, oscillators=list(oscillators), amplitude_deg=amplitude_deg,
                  phases=phases, episodes=episodes, duration_s=duration, seed=seed,
                  still=rows[0], fastest=best, slowest=min(grid, key=lambda r:
                                                           r["mean_speed_mps"]),
                  falls_in_grid=sum(r["falls"] > 0 for r, c in zip(rows, cells)
                                    if c["kind"] == "grid"),
                  grid_cells=len(cells) - 1, curve=curve_rows, rows=rows + curve_rows,
                  wall_s=float(sum(r["wall_s"] for r in [*results.values(),
                                                          *curve_results.values()])))
    buffer = io.StringIO()
    fields = list(dict.fromkeys(k for r in report["rows"] for k in r))
    writer = csv.DictWriter(buffer, fieldnames=fields)
    writer.writeheader()
    writer.writerows(report["rows"])
    write_text_atomic(out / "probe.csv", buffer.getvalue())
    report["figure"] = str(_plot(report, rows, cells, out))
    write_text_atomic(out / "probe.json", json.dumps(report, indent=2) + "\n")
    return report


def _plot(report, rows, cells, out: Path) -> Path:
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt
    oscillators, n = report["oscillators"], report["phases"]
    grid = [(r, c) for r, c in zip(rows, cells) if c["kind"] == "grid"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    ax = axes[0]
    if len(oscillators) == 2:
        speed = np.full((n, n), np.nan)
        for r, c in grid:
            i, j = (round(s / (2 * math.pi) * n) % n for s in c["shifts"])
            speed[j, i] = r["mean_speed_mps"]
            if r["falls"]:
                ax.text(i, j, "×", ha="center", va="center", color="k")
        image = ax.imshow(speed, origin="lower", cmap="RdBu_r",
                          vmin=-np.nanmax(np.abs(speed)), vmax=np.nanmax(np.abs(speed)))
        fig.colorbar(image, ax=ax, label="mean forward speed [m/s]")
        ticks = [f"{2 * k / n:g}π" for k in range(n)]
        ax.set_xticks(range(n), ticks, fontsize=7)
        ax.set_yticks(range(n), ticks, fontsize=7)
        ax.set(xlabel=f"{oscillators[0]} phase shift", ylabel=f"{oscillators[1]} phase shift")
    else:
        shifts = [c["shifts"][0] / math.pi for r, c in grid]
        ax.plot(shifts, [r["mean_speed_mps"] for r, c in grid], "o-")
        for x, (r, c) in zip(shifts, grid):
            if r["falls"]:
                ax.annotate(f"× {r['falls']}/{r['episodes']} fell", (x, r["mean_speed_mps"]),
                            textcoords="offset points", xytext=(4, 4), fontsize=7)
        ax.axhline(report["still"]["mean_speed_mps"], color="grey", ls=":", label="still")
        ax.legend(fontsize=7)
        ax.set(xlabel=f"{oscillators[0]} phase shift [π]", ylabel="mean forward speed [m/s]")
    ax.set_title(f"{report['task']}: {report['amplitude_deg']:g}° spine motion, "
                 f"{report['duration_s']:g} s (× fell)", fontsize=9)
    ax = axes[1]
    amplitudes = [0.0, report["amplitude_deg"], *(r["amplitude_deg"] for r in report["curve"])]
    speeds = [report["still"]["mean_speed_mps"], report["fastest"]["mean_speed_mps"],
              *(r["mean_speed_mps"] for r in report["curve"])]
    order = np.argsort(amplitudes)
    ax.plot(np.array(amplitudes)[order], np.array(speeds)[order], "o-")
    ax.set(xlabel="amplitude [°] (the fastest cell's phase shifts)",
           ylabel="mean forward speed [m/s]", title="speed along the fastest cell")
    fig.tight_layout()
    path = out / "spine_probe.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


__all__ = ["run_spine_probe", "probe_cells", "spine_action", "SPINE"]

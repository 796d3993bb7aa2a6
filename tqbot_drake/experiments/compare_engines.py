"""The two engines side by side (`tqbot compare-engines`): Drake's MultibodyPlant and MuJoCo,
built from one model, under the same controller.

Three parts, each on both engines (``physics.engine`` drake and mujoco; MuJoCo's walks run
through the fast loop, which repeats its walking Diagram exactly):

* every forward gait of the library (walk, trot, pace, bound) for ``duration`` seconds on
  flat ground: travel distance, net forward displacement, stability value, falls, duty factor
  and foot slip (`tqbot_drake.walking.gait_metrics`), and MuJoCo − Drake;
* the trot on the rough blocks without feedback, with the ``constant_offsets`` prior and with
  the ``trot_rough_all`` prior, on the same ``episodes`` held-out episodes (tiles, starts and
  headings of `tqbot evaluate`'s stream) on both engines: each arm's net forward, travel
  distance, falls, and the paired difference MuJoCo − Drake with a 95 % bootstrap interval;
* the trot's roll–yaw phase grid (experiment 1's cells) at one amplitude on both engines: the
  two heat maps, their correlation, where each puts the best phases.

Cells are resumable and run on worker processes or Ray (`tqbot_drake.cells`).
"""

import json
import math
from pathlib import Path

import numpy as np
import yaml

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.cells import run_study
from tqbot_drake.experiments.learning import EVAL_TERRAIN_SEED, prior_constant, run_episodes
from tqbot_drake.experiments.roll_yaw_sweep import run_cell
from tqbot_drake.rl.evaluate import paired_difference
from tqbot_drake.scenario import load_scenario
from tqbot_drake.walking import gait_metrics, run_walk

ENGINES = ("drake", "mujoco")
FORWARD_GAITS = ("walk", "trot", "pace", "bound")
ROUGH_ARMS = ("no_feedback", "constant_offsets", "trot_rough_all")
COMPARE_SEED = 3  # the rough episodes: evaluation stream seed 3 (neither training nor search)


def _scenario_yaml(engine: str, scenario_yaml: str | None) -> str:
    tree = (yaml.safe_load(scenario_yaml) if scenario_yaml else None) or {}
    tree.setdefault("physics", {})["engine"] = engine
    return yaml.safe_dump(tree, sort_keys=False)


def study_cells(gaits, episodes: int, duration: float, amplitude_deg: float, phases: int,
                scenario_yaml: str | None) -> list[dict]:
    cells = []
    for engine in ENGINES:
        text = _scenario_yaml(engine, scenario_yaml)
        cells += [dict(key=f"gait_{gait}_{engine}", part="gait", gait=gait, engine=engine,
                       scenario=text) for gait in gaits]
        for arm in ROUGH_ARMS:
            constant = None if arm == "no_feedback" else prior_constant(arm)
            cells.append(dict(key=f"rough_{arm}_{engine}", name=f"rough_{arm}_{engine}",
                              part="rough", arm=arm, engine=engine, task="feedback-all",
                              terrain_seed=EVAL_TERRAIN_SEED + COMPARE_SEED,
                              seed=COMPARE_SEED, num_episodes=episodes, duration=duration,
                              scenario=text, constant=constant))
        grid = [2 * math.pi * k / phases for k in range(phases)]
        cells.append(dict(key=f"baseline_{engine}", part="grid", study="baseline",
                          engine=engine, spine=engine, amplitude_deg=0.0, roll_phase=0.0,
                          yaw_phase=0.0, repeat=0, scenario=text))
        for i, roll in enumerate(grid):
            for j, yaw in enumerate(grid):
                cells.append(dict(key=f"grid_{engine}_r{i}of{phases}_y{j}of{phases}",
                                  part="grid", study="grid", engine=engine, spine=engine,
                                  amplitude_deg=amplitude_deg, roll_phase=roll,
                                  yaw_phase=yaw, repeat=0, i=i, j=j, scenario=text))
    return cells


def run_compare_cell(cell, duration: float) -> dict:
    """One cell (in a worker): a flat-ground gait, a rough arm's episodes, or a grid cell."""
    scenario = load_scenario(data=cell["scenario"])
    if cell["part"] == "rough":
        return run_episodes(cell)
    if cell["part"] == "grid":
        # run_cell reads a spine override from "spine": the engine's cells keep the cables.
        return run_cell(dict(cell, spine=None), duration, None, scenario=scenario)
    result = run_walk(scenario, cell["gait"], duration)
    return dict(cell, travel_distance_m=result.travel_distance_m,
                net_forward_m=result.net_displacement_m[0],
                stability_value=result.stability_value, fell=result.fell,
                realtime_factor=result.realtime_factor, **gait_metrics(scenario, result))


GAIT_KEYS = ("travel_distance_m", "net_forward_m", "stability_value", "fell", "duty_factor",
             "slip_mps", "realtime_factor")


def summarize(rows, phases: int) -> dict:
    by_key = {r["key"]: r for r in rows}
    gaits = {}
    for gait in sorted({r["gait"] for r in rows if r["part"] == "gait"}):
        d, m = by_key[f"gait_{gait}_drake"], by_key[f"gait_{gait}_mujoco"]
        entry = {engine: {k: row[k] for k in GAIT_KEYS} for engine, row in
                 (("drake", d), ("mujoco", m))}
        entry["differences"] = {
            k: float(m[k] - d[k]) for k in ("travel_distance_m", "net_forward_m",
                                            "stability_value", "duty_factor", "slip_mps")}
        forward = d["net_forward_m"]
        entry["net_forward_ratio"] = (float(m["net_forward_m"] / forward)
                                      if abs(forward) > 1e-9 else None)
        entry["falls_differ"] = bool(d["fell"] != m["fell"])
        gaits[gait] = entry
    rough = {}
    for arm in ROUGH_ARMS:
        d = by_key[f"rough_{arm}_drake"]["episodes"]
        m = by_key[f"rough_{arm}_mujoco"]["episodes"]
        entry = {}
        for engine, episodes in (("drake", d), ("mujoco", m)):
            entry[engine] = dict(
                episodes=len(episodes),
                mean_forward_m=float(np.mean([e["forward_m"] for e in episodes])),
                mean_distance_m=float(np.mean([e["distance_m"] for e in episodes])),
                falls=int(sum(e["fell"] for e in episodes)))
        entry["mujoco_minus_drake"] = {key: paired_difference(m, d, key)
                                       for key in ("forward_m", "distance_m")}
        entry["fall_outcomes_differ"] = int(sum(a["fell"] != b["fell"] for a, b in zip(d, m)))
        rough[arm] = entry
    maps = distance_maps(rows, phases)
    grid = {}
    for engine, grid_map in maps.items():
        i, j = np.unravel_index(np.nanargmax(grid_map), grid_map.shape)
        cells = [r for r in rows if r["part"] == "grid" and r["study"] == "grid"
                 and r["engine"] == engine]
        grid[engine] = dict(
            mean_distance_m=float(np.nanmean(grid_map)), best_distance_m=float(grid_map[i, j]),
            best_roll_phase=2 * math.pi * int(i) / phases,
            best_yaw_phase=2 * math.pi * int(j) / phases,
            baseline_distance_m=by_key[f"baseline_{engine}"]["travel_distance_m"],
            falls=int(sum(r["fell"] for r in cells)))
    a, b = maps["drake"].ravel(), maps["mujoco"].ravel()
    correlation = (float(np.corrcoef(a, b)[0, 1]) if np.std(a) > 0 and np.std(b) > 0
                   else None)
    return dict(gaits=gaits, rough=rough, grid=grid, grid_correlation=correlation,
                phases=phases)


def distance_maps(rows, phases: int) -> dict:
    """Per engine the (roll phase × yaw phase) travel-distance grid."""
    maps = {engine: np.full((phases, phases), np.nan) for engine in ENGINES}
    for r in rows:
        if r["part"] == "grid" and r["study"] == "grid":
            maps[r["engine"]][r["i"], r["j"]] = r["travel_distance_m"]
    return maps


def run_compare_engines(out: Path, gaits=FORWARD_GAITS, episodes: int = 20,
                        duration: float = 20.0, amplitude_deg: float = 5.0, phases: int = 8,
                        workers: int = 2, scenario_yaml: str | None = None,
                        progress: bool = True, backend: str = "local",
                        address: str | None = None) -> dict:
    """Runs the study (resumable); writes compare_engines.json and its figure."""
    out = Path(out)
    cells = study_cells(gaits, episodes, duration, amplitude_deg, phases, scenario_yaml)
    rows, computed, reused = run_study(out, cells, run_compare_cell, (duration,),
                                       workers=workers, backend=backend, address=address,
                                       progress=progress, desc="compare engines")
    result = summarize(rows, phases)
    result.update(amplitude_deg=amplitude_deg, duration_s=duration, episodes=episodes,
                  computed=computed, reused=reused, scenario=scenario_yaml)
    write_text_atomic(out / "compare_engines.json", json.dumps(result, indent=2) + "\n")
    result["figure"] = str(plot_comparison(result, distance_maps(rows, phases), out))
    return result


def plot_comparison(result, maps, out: Path) -> Path:
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt
    fig, axs = plt.subplots(1, 4, figsize=(20, 4.5))
    gaits = list(result["gaits"])
    x = np.arange(len(gaits))
    for k, engine in enumerate(ENGINES):
        axs[0].bar(x + (k - 0.5) * 0.4, [result["gaits"][g][engine]["net_forward_m"]
                                         for g in gaits], 0.4, label=engine)
    axs[0].set(xticks=x, xticklabels=gaits,
               ylabel=f"net forward in {result['duration_s']:g} s [m]",
               title="flat ground")
    axs[0].legend()
    arms = list(result["rough"])
    x = np.arange(len(arms))
    for k, engine in enumerate(ENGINES):
        values = [result["rough"][a][engine]["mean_forward_m"] for a in arms]
        falls = [result["rough"][a][engine]["falls"] for a in arms]
        bars = axs[1].bar(x + (k - 0.5) * 0.4, values, 0.4, label=engine)
        for bar, f in zip(bars, falls):
            axs[1].annotate(f"{f} falls", (bar.get_x() + bar.get_width() / 2,
                                           bar.get_height()), ha="center", fontsize=8)
    axs[1].set(xticks=x, xticklabels=arms, ylabel="mean net forward [m]",
               title=f"rough ±5 cm, {result['episodes']} paired episodes")
    axs[1].legend()
    low = np.nanmin([np.nanmin(m) for m in maps.values()])
    high = np.nanmax([np.nanmax(m) for m in maps.values()])
    for ax, (engine, grid_map) in zip(axs[2:], maps.items()):
        n = grid_map.shape[0]
        image = ax.imshow(grid_map, origin="lower", aspect="auto", vmin=low, vmax=high,
                          extent=(-0.5, n - 0.5, -0.5, n - 0.5))
        ax.set(xlabel=f"yaw phase [2π/{n}]", ylabel=f"roll phase [2π/{n}]",
               title=f"{engine}: trot distance, roll & yaw {result['amplitude_deg']:g}°")
        fig.colorbar(image, ax=ax)
    fig.suptitle(f"Drake vs MuJoCo, one model and controller (grid correlation "
                 f"{result['grid_correlation']:.2f})" if result["grid_correlation"] is not None
                 else "Drake vs MuJoCo")
    fig.tight_layout()
    path = out / "compare_engines.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


__all__ = ["run_compare_engines", "study_cells", "summarize", "ENGINES", "FORWARD_GAITS",
           "ROUGH_ARMS"]

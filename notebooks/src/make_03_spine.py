"""Writes notebooks/03_spine.ipynb (run from the repository root)."""
import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

cells = [
    new_markdown_cell("""# 03 — The cable-driven tensegrity spine

Four winches in the middle segment wind wires to the front and rear segments (SPEC §2). This
notebook shows the spine statics over the ±20° workspace — tensions, winch angles, the
vector-closure margin — and replays the bench test (experiment 6) for both configurations.
Under test (`TQBOT_FAST=1`) the bench runs a shortened sweep."""),
    new_code_cell("""import os
from pathlib import Path
import numpy as np
import matplotlib.pyplot as plt
from IPython.display import HTML, display
from tqbot_drake.scenario import load_scenario
from tqbot_drake.spine_statics import SpineCableStatics, SpineGeometry, closure_margin_grid
from tqbot_drake.experiments.spine_bench import AXES, BenchProfile, plot_bench, run_spine_bench
from tqbot_drake.station import make_meshcat

FAST = os.environ.get("TQBOT_FAST") == "1"
OUT = Path("../out/notebooks"); OUT.mkdir(parents=True, exist_ok=True)
scenarios = {c: load_scenario(data=f"robot: {{spine: {{configuration: {c}}}}}") for c in (1, 2)}"""),
    new_markdown_cell("""## Tensions and winch angles over ±20° on each axis

The statics include the passive springs' torque (`passive_compensation`), so configuration 1's
stiff tensegrity needs far more tension — beyond the winches' 33.5 N·m in roll, where the
spine drive stops short (status 2)."""),
    new_code_cell("""angles = np.radians(np.linspace(-20, 20, 41))
fig, axs = plt.subplots(2, 3, figsize=(13, 6), sharex=True)
for c, scenario in scenarios.items():
    statics = SpineCableStatics(scenario)
    for k, axis in enumerate(AXES):
        tensions, winches = [], []
        for a in angles:
            posture = np.zeros(3); posture[k] = a
            s = statics.solve(posture)
            tensions.append(s.tensions); winches.append(s.winch_angles)
        style = "-" if c == 2 else "--"
        axs[0, k].plot(np.degrees(angles), tensions, style)
        axs[1, k].plot(np.degrees(angles), winches, style)
        axs[0, k].set_title(f"{axis} (solid: config 2, dashed: config 1)")
        axs[1, k].set_xlabel(f"front {axis} [deg]")
axs[0, 0].set_ylabel("wire tension [N]"); axs[1, 0].set_ylabel("winch angle [rad]")
for ax in axs.flat: ax.grid(alpha=0.3)
fig.tight_layout()"""),
    new_markdown_cell("""## Vector-closure margin

min(β̂)/max(β̂) of the wire structure matrix's null vector: positive means the four wires can
hold the posture by pulling only. The placement keeps it ≥ 1/3 over ±20° per axis and the
±12° cube."""),
    new_code_cell("""grid = np.radians(np.linspace(-20, 20, 21 if FAST else 41))
R, Y = np.meshgrid(grid, grid, indexing="ij")
fig, axs = plt.subplots(1, 2, figsize=(11, 4))
for ax, (c, scenario) in zip(axs, scenarios.items()):
    geometry = SpineGeometry.from_scenario(scenario)
    postures = np.stack([R, np.zeros_like(R), Y], axis=-1)
    margin = closure_margin_grid(geometry, postures)
    image = ax.pcolormesh(np.degrees(R), np.degrees(Y), margin, shading="auto", vmin=0, vmax=1)
    ax.set(title=f"config {c}: margin at pitch 0 (min {margin.min():.2f})",
           xlabel="roll [deg]", ylabel="yaw [deg]")
    fig.colorbar(image, ax=ax)
    assert margin.min() > 0
fig.tight_layout()"""),
    new_markdown_cell("""## The bench test, both configurations

Middle segment welded to a gantry, slow ±20° on each axis in turn; IMUs on the front and rear
segments. Configuration 1 turns both segments the same way in roll, configuration 2 opposite
ways; pitch and yaw bend both ends alike."""),
    new_code_cell("""profile = BenchProfile(amplitude=np.radians(12), ramp_rate=0.6, hold=0.4, settle=0.2) if FAST else BenchProfile()
replays = {}
for c, scenario in scenarios.items():
    meshcat = make_meshcat()
    result = run_spine_bench(scenario, axes=("roll",) if FAST else AXES, profile=profile,
                             meshcat=meshcat)
    path = plot_bench(result, OUT / f"spine_bench_config{c}.png")
    display(HTML(f"<h4>configuration {c}</h4>"))
    display(HTML(f'<img src="{path}" width="800">'))
    for axis, r in result["axes"].items():
        print(c, axis, [(round(h["achieved_front_deg"], 2), round(h["achieved_rear_deg"], 2))
                        for h in r["holds"]], "max error", round(r["max_front_error_deg"], 2), "deg")
    replays[c] = OUT / f"spine_bench_config{c}.html"
    replays[c].write_text(meshcat.StaticHtml())
print({c: str(p) for c, p in replays.items()})"""),
    new_markdown_cell("Open the `.html` files above in a browser for the 3D replays."),
]
nb = new_notebook(cells=cells, metadata={"kernelspec": {"name": "python3",
                                                        "display_name": "Python 3"}})
nbformat.write(nb, "notebooks/03_spine.ipynb")

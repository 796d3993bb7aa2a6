"""Writes notebooks/04_walking.ipynb (run from the repository root)."""
import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

cells = [
    new_markdown_cell("""# 04 — TQbot walks

Build the walking diagram (controller subdiagram + station), run a trot, plot the joint
set-points, stance/swing and the middle segment's roll and pitch, replay it in Meshcat, and
compare the cable spine with the thesis's rigid-joint spine on the same gait. Under test
(`TQBOT_FAST=1`) the runs are shortened."""),
    new_code_cell("""import os
from pathlib import Path
import numpy as np
import matplotlib.pyplot as plt
from IPython.display import HTML, SVG, display
from tqbot_drake.scenario import default_scenario
from tqbot_drake.walking import gait_schedule, make_walking_diagram, run_walk
from tqbot_drake.station import make_meshcat
from tqbot_drake.figures import plot_walk, render_diagram

FAST = os.environ.get("TQBOT_FAST") == "1"
DURATION = 1.5 if FAST else 10.0
OUT = Path("../out/notebooks"); OUT.mkdir(parents=True, exist_ok=True)
scenario = default_scenario()
diagram, parts = make_walking_diagram(scenario, gait_schedule("trot"))
controller = parts["controller"]
print("controller inputs:", [controller.get_input_port(i).get_name() for i in range(controller.num_input_ports())])
print("controller outputs:", [controller.get_output_port(i).get_name() for i in range(controller.num_output_ports())])"""),
    new_code_cell("""written = render_diagram(controller, OUT, "tqbot_controller")
svg = [p for p in written if p.suffix == ".svg"]
display(SVG(filename=str(svg[0]))) if svg else print(written[0])"""),
    new_markdown_cell("## A trot, recorded for a replay"),
    new_code_cell("""meshcat = make_meshcat()
result = run_walk(scenario, "trot", DURATION, meshcat)
print(result.summary())
assert not result.fell
plot = plot_walk(result, OUT)[0]
display(HTML(f'<img src="{plot}" width="800">'))
replay = OUT / "walk_trot.html"
replay.write_text(meshcat.StaticHtml())
print("replay:", replay)"""),
    new_markdown_cell("## Cable spine vs the thesis's rigid-joint spine, same gait"),
    new_code_cell("""rows = []
for spine in ("cables", "joints"):
    r = run_walk(scenario, "trot", DURATION, spine_model=spine)
    rows.append((spine, r))
    print(f"{spine:>7}: forward {r.net_displacement_m[0]:+.3f} m, distance {r.travel_distance_m:.3f} m, "
          f"S {r.stability_value:.3f}, fell {r.fell}, real-time x{r.realtime_factor:.2f}")
fig, axs = plt.subplots(1, 2, figsize=(11, 3.5))
for spine, r in rows:
    axs[0].plot(r.times, np.degrees(r.base_roll_pitch_yaw[:, 0]), label=spine)
    axs[1].plot(r.base_positions[:, 0], r.base_positions[:, 1], label=spine)
axs[0].set(xlabel="time [s]", ylabel="middle roll [deg]"); axs[1].set(xlabel="x [m]", ylabel="y [m]")
for ax in axs: ax.legend(); ax.grid(alpha=0.3)"""),
]
nb = new_notebook(cells=cells, metadata={"kernelspec": {"name": "python3",
                                                        "display_name": "Python 3"}})
nbformat.write(nb, "notebooks/04_walking.ipynb")

"""Writes notebooks/06_engines.ipynb (run from the repository root)."""
import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

cells = [
    new_markdown_cell("""# 06 — One robot, two engines

The same TQbot model — one URDF, one scenario — simulated by Drake's `MultibodyPlant` and by
MuJoCo (`physics.engine: mujoco`), under the same controller: the station's ports are the same
(`make_station`), so the walking diagram, the policies and the studies run unchanged on either.
This notebook builds both stations, walks the same trot on both and plots them together, then
replays the MuJoCo run in Meshcat through the model's own geometry. Under test
(`TQBOT_FAST=1`) the walks are shortened."""),
    new_code_cell("""import os
from pathlib import Path
import numpy as np
import matplotlib.pyplot as plt
from IPython.display import HTML, display
from tqbot_drake.scenario import load_scenario
from tqbot_drake.station import make_meshcat, make_station
from tqbot_drake.walking import gait_metrics, run_walk

FAST = os.environ.get("TQBOT_FAST") == "1"
DURATION = 2.0 if FAST else 20.0
OUT = Path("../out/notebooks"); OUT.mkdir(parents=True, exist_ok=True)
scenarios = {engine: load_scenario(data=f"physics: {{engine: {engine}}}")
             for engine in ("drake", "mujoco")}"""),
    new_markdown_cell("""## The same ports

Both stations take the 80-entry motor command and report what the motors and the IMU measure;
the Drake station adds its plant's own outputs (`plant.*`), which the controller never reads."""),
    new_code_cell("""def ports(system, kind):
    count = system.num_input_ports() if kind == "in" else system.num_output_ports()
    get = system.get_input_port if kind == "in" else system.get_output_port
    return {get(i).get_name(): get(i).size() if get(i).get_data_type().name == "kVectorValued"
            else "abstract" for i in range(count)}
stations = {engine: make_station(s, visual=False) for engine, s in scenarios.items()}
for engine, station in stations.items():
    print(engine, "inputs:", ports(station, "in"))
shared = set(ports(stations["drake"], "out")) & set(ports(stations["mujoco"], "out"))
print("outputs on both:", sorted(shared))"""),
    new_markdown_cell("""## The trot on both engines

`run_walk` on MuJoCo without Meshcat goes through the fast loop, which repeats the MuJoCo
walking Diagram exactly (`tests/test_fast_loop.py`)."""),
    new_code_cell("""results = {engine: run_walk(s, "trot", DURATION) for engine, s in scenarios.items()}
for engine, r in results.items():
    print(engine, {k: round(v, 3) if isinstance(v, float) else v
                   for k, v in r.summary().items() if k != "gait"},
          gait_metrics(scenarios[engine], r))
fig, axs = plt.subplots(1, 3, figsize=(15, 3.8))
for engine, r in results.items():
    axs[0].plot(r.base_positions[:, 0], r.base_positions[:, 1], label=engine)
    axs[1].plot(r.times, np.degrees(r.base_roll_pitch_yaw[:, 0]), label=f"{engine} roll")
    axs[2].plot(r.times, r.base_positions[:, 2], label=engine)
axs[0].set(xlabel="x [m]", ylabel="y [m]", title="ground track"); axs[0].axis("equal")
axs[1].set(xlabel="t [s]", ylabel="[deg]", title="middle segment roll")
axs[2].set(xlabel="t [s]", ylabel="z [m]", title="middle segment height")
for ax in axs: ax.legend(); ax.grid(alpha=0.3)
fig.tight_layout()"""),
    new_markdown_cell("""## A MuJoCo run in Meshcat

With Meshcat given, `run_walk` builds the MuJoCo walking Diagram, whose station poses the
model's Drake geometry from the MuJoCo state: the replay is the model's own geometry."""),
    new_code_cell("""meshcat = make_meshcat()
replay = run_walk(scenarios["mujoco"], "trot", 1.0 if FAST else 5.0, meshcat=meshcat)
html = OUT / "engines_mujoco_trot.html"
html.write_text(meshcat.StaticHtml())
print(replay.summary()["travel_distance_m"], "m;", html)
if not FAST:
    display(HTML(f'<a href="{html}">the replay</a>'))"""),
]

notebook = new_notebook(cells=cells, metadata={"kernelspec": {
    "display_name": "Python 3", "language": "python", "name": "python3"}})
nbformat.write(notebook, "notebooks/06_engines.ipynb")

"""Writes notebooks/05_learning.ipynb (run from the repository root)."""
import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

cells = [
    new_markdown_cell("""# 05 — Learning feedback

The learning stack of `tqbot_drake.rl`: a gymnasium environment on the walking diagram, a few
PPO iterations with rsl-rl-lib, the checkpoint loaded as a `FeedbackPolicy` LeafSystem into the
walking diagram, and a Meshcat replay on rough ground. Under test (`TQBOT_FAST=1`) the tile is
small and the training two iterations long; a real training is `tqbot train` (README)."""),
    new_code_cell("""import os
from pathlib import Path
import numpy as np
import gymnasium as gym
from IPython.display import SVG, display
from tqbot_drake.rl import env_id
from tqbot_drake.rl.tasks import load_config
from tqbot_drake.scenario import load_scenario

FAST = os.environ.get("TQBOT_FAST") == "1"
OUT = Path("../out/notebooks"); OUT.mkdir(parents=True, exist_ok=True)
TILE = "terrain: {blocks_per_side: 12, tile_size: 3.0}" if FAST else ""
scenario = load_scenario(data=TILE) if TILE else load_scenario()
config = load_config(data="env: {episode_s: 2.0, start_range: 0.5}\\nppo: {num_steps_per_env: 8}"
                     if FAST else None)
env = gym.make(env_id("feedback-offset"), scenario=scenario, config=config)
print(env.observation_space)
print(env.action_space)"""),
    new_markdown_cell("## One episode with zero feedback (the library's trot on rough ground)"),
    new_code_cell("""obs, info = env.reset(seed=0)
while True:
    obs, reward, terminated, truncated, info = env.step(np.zeros(15))
    if terminated or truncated:
        break
episode = info["episode"]
print({k: episode[k] for k in ("duration_s", "distance_m", "forward_m", "stability_value", "fell")})
print("reward terms:", {k: round(v, 4) for k, v in episode["terms"].items()})"""),
    new_markdown_cell("## A few PPO iterations (two worker processes)"),
    new_code_cell("""import shutil
from tqbot_drake.rl.training import train
run = OUT / "learning_run"
shutil.rmtree(run, ignore_errors=True)
summary = train("feedback-offset", run, envs=2, workers=2, iterations=2 if FAST else 20,
                config=config, scenario_yaml=TILE or None, progress=False)
summary"""),
    new_markdown_cell("## The checkpoint as a LeafSystem in the walking diagram, and a replay"),
    new_code_cell("""from tqbot_drake.figures import render_diagram
from tqbot_drake.rl.policy import load_policy_system
from tqbot_drake.rl.walk import walk_policy
from tqbot_drake.station import make_meshcat
from tqbot_drake.walking import make_walking_diagram
policy = load_policy_system(run, scenario)  # the exported policy.pt: torch alone
diagram, parts = make_walking_diagram(scenario, policy.gait_schedule(), feedback=policy)
print(type(parts["feedback"]).__name__, parts["feedback"].get_name())
written = render_diagram(diagram, OUT, "tqbot_walking_policy")
svg = [p for p in written if p.suffix == ".svg"]
display(SVG(filename=str(svg[0]))) if svg else print(written[0])
rough = load_scenario(data="terrain: {kind: rough, seed: 3, blocks_per_side: 12, tile_size: 3.0}"
                      if FAST else "terrain: {kind: rough, seed: 3}")
meshcat = make_meshcat()
result = walk_policy(rough, run, duration=1.0 if FAST else 10.0, meshcat=meshcat)
print(result.summary())
(OUT / "walk_policy_rough.html").write_text(meshcat.StaticHtml())"""),
]
nb = new_notebook(cells=cells, metadata={"kernelspec": {"name": "python3",
                                                        "display_name": "Python 3"}})
nbformat.write(nb, "notebooks/05_learning.ipynb")

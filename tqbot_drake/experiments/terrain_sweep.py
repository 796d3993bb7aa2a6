"""Where the limit is (`tqbot terrain-sweep`): the trot's arms against the blocks' height.

For each block height ±1 … ±5 cm (the rough tile's heights scaled by h / 5 cm: the same tile
layout, steeper or gentler), each arm — no feedback, the stored constant priors
(``constant_offsets``, ``trot_rough_all``) and the shipped feedback policies — and each engine
(Drake and MuJoCo, the same model and controller), the same ``episodes`` held-out episodes
(`tqbot evaluate`'s stream: tiles, starts and headings) are run and every step measured as the
stall analysis does (`tqbot_drake.experiments.stall`): net forward displacement, falls, each
swing's maximum clearance and the rise it had to clear, the swings that touched a block's face.

An arm *stops walking forward* at the lowest height where its mean net forward falls below
``stall_forward_m`` (a tenth of the flat trot's 1.9 m in 20 s) or more than half its episodes
fall. Cells (one per arm, engine and height) are resumable. ``flat_top`` ({joint: k}) walks
every arm on the trot with flat-topped waveforms (learning configuration ``env.flat_top``);
it shares its episodes with a sweep without it (give it its own ``out``).
"""

import json
from pathlib import Path

import numpy as np
import yaml

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.cells import run_study
from tqbot_drake.errors import UserError
from tqbot_drake.experiments.learning import POLICIES, _checkpoint_id, prior_constant
from tqbot_drake.experiments.stall import _swings, swing_summary
from tqbot_drake.rl.evaluate import EVAL_TERRAIN_SEED, episode_reset, evaluation_config
from tqbot_drake.rl.fast_env import make_env
from tqbot_drake.rl.policy import TorchActor
from tqbot_drake.rl.tasks import load_config
from tqbot_drake.scenario import load_scenario

HEIGHTS_CM = (1, 2, 3, 4, 5)
CONSTANT_ARMS = ("no_feedback", "constant_offsets", "trot_rough_all")
ENGINES = ("drake", "mujoco")
SWEEP_SEED = 4  # evaluation stream 4: neither training, search, nor the other evaluations'
STALL_FORWARD_M = 0.19  # [m] a tenth of the flat trot's 20 s (1.9 m)

_ENVS = {}  # per worker: (arm, engine, duration, scenario) → env


def _env(cell):
    key = (cell["arm"], cell.get("policy"), cell["engine"], cell["duration"], cell["scenario"],
           json.dumps(cell.get("flat_top"), sort_keys=True))
    if key not in _ENVS:
        scenario = load_scenario(data=cell["scenario"])
        if cell.get("policy"):
            actor = TorchActor(cell["policy"])
            config = actor.metadata["config"]
            task = actor.metadata["task"]
        else:
            actor, config, task = None, load_config(), "feedback-all"
        config = evaluation_config(config)  # a copy, the curriculum off
        config["env"]["episode_s"] = float(cell["duration"])
        if cell.get("flat_top"):
            config["env"]["flat_top"] = dict(cell["flat_top"])
        _ENVS[key] = make_env(task, scenario, config, terrain="rough",
                              terrain_seed=EVAL_TERRAIN_SEED + SWEEP_SEED, actor=actor)
    return _ENVS[key]


def run_sweep_cell(cell) -> dict:
    """One (arm, engine, height) cell: its episodes, measured at every step."""
    env = _env(cell)
    radius = env.scenario.robot.leg.foot_radius
    constant = (None if cell.get("policy") else
                np.zeros(env.action_space.shape) if cell["constant"] is None else
                np.asarray(cell["constant"], dtype=float))
    swings, rows_all, summaries = [], [], []
    for i in range(cell["episodes"]):
        reset_seed, options = episode_reset(SWEEP_SEED, i)
        options["terrain_scale"] = cell["height_cm"] / 100.0 / env.scenario.terrain.height_range
        env.reset(seed=reset_seed, options=options)
        rows = []
        while True:
            _, _, terminated, truncated, info = env.step(constant)
            probe = env.foot_probe()
            feet = probe["position"]
            ground = env.terrain.height_at(feet[:, :2])
            rows.append(dict(clearance=feet[:, 2] - radius - ground, ground=ground,
                             stance=env.stance(), top=probe["top"], face=probe["face"],
                             speed=probe["speed"]))
            if terminated or truncated:
                break
        swings += _swings(rows)
        rows_all += rows
        summaries.append(info["episode"])
    sw = np.array(swings) if swings else np.zeros((0, 3))
    result = swing_summary(sw, rows_all, summaries)
    result["forward_m"] = [float(s["forward_m"]) for s in summaries]
    result["fell"] = [bool(s["fell"]) for s in summaries]
    return dict(cell, **result)


def sweep_cells(arms: dict, engines, heights, episodes: int, duration: float,
                scenario_yaml: str | None, flat_top: dict | None = None) -> list[dict]:
    cells = []
    for engine in engines:
        tree = (yaml.safe_load(scenario_yaml) if scenario_yaml else None) or {}
        tree.setdefault("physics", {})["engine"] = engine
        text = yaml.safe_dump(tree, sort_keys=False)
        for arm, spec in arms.items():
            for h in heights:
                cells.append(dict(key=f"{arm}_{engine}_{h}cm", arm=arm, engine=engine,
                                  height_cm=float(h), episodes=episodes, duration=duration,
                                  scenario=text, **spec,
                                  **({"flat_top": dict(flat_top)} if flat_top else {})))
    return cells


def default_arms(policies=None, root: Path = POLICIES) -> dict:
    """The constant arms and the shipped feedback policies (their folders under policies/)."""
    arms = {"no_feedback": dict(constant=None)}
    for name in CONSTANT_ARMS[1:]:
        arms[name] = dict(constant=prior_constant(name))
    names = policies if policies is not None else sorted(
        p.name for p in root.glob("feedback_*") if (p / "policy.pt").is_file())
    for name in names:
        folder = Path(name) if Path(name).is_dir() else root / name
        if not (folder / "policy.pt").is_file():
            raise UserError(f"terrain-sweep: no policy.pt in {folder}")
        arms[folder.name] = dict(constant=None, policy=str(folder),
                                 checkpoint=_checkpoint_id(folder))
    return arms


def summarize(rows, arms, engines, heights) -> dict:
    by_key = {r["key"]: r for r in rows}
    report = {}
    for engine in engines:
        report[engine] = {}
        for arm in arms:
            series = [by_key[f"{arm}_{engine}_{h}cm"] for h in heights]
            stops = [h for h, r in zip(heights, series)
                     if r["mean_forward_m"] < STALL_FORWARD_M or
                     sum(r["fell"]) > len(r["fell"]) / 2]
            report[engine][arm] = dict(
                heights_cm=list(heights),
                mean_forward_m=[r["mean_forward_m"] for r in series],
                falls=[r["falls"] for r in series],
                clearance_median_m=[r["clearance_median_m"] for r in series],
                swings_clearing_their_rise=[r["swings_clearing_their_rise"] for r in series],
                swings_with_face_contact=[r["swings_with_face_contact"] for r in series],
                stops_at_cm=stops[0] if stops else None)
    return report


def run_terrain_sweep(out, arms: dict | None = None, engines=ENGINES, heights=HEIGHTS_CM,
                      episodes: int = 20, duration: float = 20.0, workers: int = 2,
                      scenario_yaml: str | None = None, progress: bool = True,
                      backend: str = "local", address: str | None = None,
                      flat_top: dict | None = None) -> dict:
    """The sweep of the module docstring (resumable); writes terrain_sweep.json and its
    figure."""
    out = Path(out)
    arms = default_arms() if arms is None else arms
    cells = sweep_cells(arms, engines, heights, episodes, duration, scenario_yaml, flat_top)
    rows, computed, reused = run_study(out, cells, run_sweep_cell, workers=workers,
                                       backend=backend, address=address, progress=progress,
                                       desc="terrain sweep")
    report = dict(episodes=episodes, duration_s=duration, seed=SWEEP_SEED,
                  stall_forward_m=STALL_FORWARD_M, computed=computed, reused=reused,
                  arms=summarize(rows, arms, engines, heights), scenario=scenario_yaml,
                  flat_top=flat_top or {})
    write_text_atomic(out / "terrain_sweep.json", json.dumps(report, indent=2) + "\n")
    report["figure"] = str(plot_sweep(report, out))
    return report


def plot_sweep(report, out: Path) -> Path:
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt
    engines = list(report["arms"])
    fig, axs = plt.subplots(3, len(engines), figsize=(6 * len(engines), 10), squeeze=False)
    for col, engine in enumerate(engines):
        for arm, r in report["arms"][engine].items():
            h = r["heights_cm"]
            axs[0, col].plot(h, r["mean_forward_m"], "o-", label=arm)
            axs[1, col].plot(h, r["falls"], "o-", label=arm)
            axs[2, col].plot(h, [np.nan if v is None else v
                                 for v in r["swings_with_face_contact"]], "o-", label=arm)
        axs[0, col].axhline(report["stall_forward_m"], color="k", ls=":", lw=1)
        axs[0, col].set(title=f"{engine}: mean net forward in {report['duration_s']:g} s",
                        ylabel="[m]")
        axs[1, col].set(title=f"falls of {report['episodes']}", ylabel="falls")
        axs[2, col].set(title="swings touching a block face", ylabel="share",
                        xlabel="block height ± [cm]")
        axs[0, col].legend(fontsize=7)
    fig.tight_layout()
    path = Path(out) / "terrain_sweep.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


__all__ = ["run_terrain_sweep", "default_arms", "sweep_cells", "run_sweep_cell", "HEIGHTS_CM",
           "ENGINES", "STALL_FORWARD_M"]

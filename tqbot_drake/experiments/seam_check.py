"""The blocks' seams (`tqbot seam-check`): the trot on a rough tile whose blocks are all at the
same height, against the number of blocks and the engine's contact solver.

The trot steps in place on the rough tile in Drake even where the blocks are ±0.1 mm
(`tqbot terrain-sweep --heights 0.01`), so the stall is not the blocks' height. This study
takes the height out altogether: the tile scaled to zero (every block's top at z = 0, one
flat floor made of ``n × n`` flush boxes) and asks how far the trot goes in ``duration``
seconds from the tile's centre, heading +x, against n, and on the flat ground (the station's
one ground box, the reference: ``blocks`` 0 in the rows), with a stored prior or none, on
Drake with each ``plant.discrete_contact_approximation`` given and on MuJoCo. Every cell is
one episode of the learning env's fast loop (the walking Diagram's steps on Drake), resumable
(``cells/*.json``). A one-block tile (n = 1: one 12 m box) is no reference on MuJoCo: its
sphere-box collision with a box that size let the feet sink 10 cm and slide (measured).
"""

import json
from pathlib import Path

import numpy as np

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.cells import run_study
from tqbot_drake.errors import UserError

DEFAULT_BLOCKS = (4, 12, 48)
DEFAULT_APPROXIMATIONS = ("lagged", "sap")
TILE_SEED = 10 ** 9  # the evaluation tiles' stream (the heights are scaled to zero anyway)


def seam_cells(blocks=DEFAULT_BLOCKS, arms=None, approximations=DEFAULT_APPROXIMATIONS,
               mujoco: bool = True, duration: float = 10.0,
               tile_size: float = 12.0) -> list[dict]:
    """One cell per (engine and contact solver, arm, blocks per side). ``arms`` maps a name to
    a stored prior's name or None (no feedback); ``tile_size`` [m] the tile's side (its blocks
    are tile_size / n wide; the ground is 100 m)."""
    if not (np.isfinite(tile_size) and 0 < tile_size < 100):
        raise UserError(f"seam-check: tile size {tile_size} m must lie in (0, 100) m (the "
                        f"ground's side)")
    arms = {"trot_rough_all": "trot_rough_all"} if arms is None else arms
    blocks = (0, *blocks)  # 0: the flat ground, every ratio's reference
    for n in blocks:
        if not (isinstance(n, int) and n >= 0):
            raise UserError(f"seam-check: blocks per side must be whole numbers ≥ 1, got {n!r}")
    for approximation in approximations:
        if approximation not in ("lagged", "sap", "similar"):
            raise UserError(f"seam-check: contact approximation {approximation!r} is not one "
                            f"of lagged, sap, similar (TAMSI ignores the motors' PD gains)")
    engines = [("drake", a) for a in approximations] + ([("mujoco", None)] if mujoco else [])
    return [dict(key=f"{engine}{'_' + a if a else ''}_{arm}_{n or 'flat'}"
                     f"{'blocks' if n else ''}{'' if tile_size == 12 else f'_{tile_size:g}m'}",
                 engine=engine, approximation=a, arm=arm, prior=prior, blocks=int(n),
                 duration=float(duration), tile_size=float(tile_size))
            for engine, a in engines for arm, prior in arms.items() for n in blocks]


def run_seam_cell(cell) -> dict:
    """One episode on the flat tile of the cell's blocks (module docstring)."""
    # Deferred: pydrake and the [rl] extras (the envs; not on the robot's computer).
    from tqbot_drake.experiments.learning import prior_constant
    from tqbot_drake.rl.fast_env import make_env
    from tqbot_drake.rl.tasks import load_config
    from tqbot_drake.scenario import load_scenario
    plant = (f"\nplant: {{discrete_contact_approximation: {cell['approximation']}}}"
             if cell["approximation"] else "")
    tile = (f"terrain: {{blocks_per_side: {cell['blocks']}, tile_size: "
            f"{cell.get('tile_size', 12.0)}}}" if cell["blocks"] else "")
    scenario = load_scenario(data=f"physics: {{engine: {cell['engine']}, loop: fast}}\n"
                                  f"{tile}{plant}")
    config = load_config(data=f"env: {{episode_s: {cell['duration']}, start_range: 0.0, "
                              f"heading_range: 0.0}}")
    flat = cell["blocks"] == 0
    env = make_env("feedback-all", scenario, config, terrain="flat" if flat else "rough",
                   terrain_seed=TILE_SEED)
    action = (np.asarray(prior_constant(cell["prior"])) if cell["prior"]
              else np.zeros(env.task.num_actions))
    env.reset(seed=3, options={} if flat else {"terrain_scale": 0.0})
    while True:
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    episode = info["episode"]
    return dict(cell, net_forward_m=float(episode["forward_m"]), fell=bool(episode["fell"]),
                duration_s=float(episode["duration_s"]),
                travel_distance_m=float(episode["distance_m"]))


def run_seam_check(out="out/seam_check", blocks=DEFAULT_BLOCKS, arms=None,
                   approximations=DEFAULT_APPROXIMATIONS, mujoco: bool = True,
                   duration: float = 10.0, workers: int = 2, progress: bool = True,
                   backend: str = "local", address: str | None = None,
                   tile_size: float = 12.0) -> dict:
    """Runs the cells not already finished under ``out``; writes ``seam_check.json`` (the
    rows, each with its net forward over the flat ground's, same engine, solver and arm)."""
    cells = seam_cells(blocks, arms, approximations, mujoco, duration, tile_size)
    rows, computed, reused = run_study(out, cells, run_seam_cell, workers=workers,
                                       backend=backend, address=address, progress=progress,
                                       desc="seam check")
    on_flat = {(r["engine"], r["approximation"], r["arm"]): r["net_forward_m"]
              for r in rows if r["blocks"] == 0}
    for r in rows:
        flat = on_flat.get((r["engine"], r["approximation"], r["arm"]))
        r["forward_over_flat"] = (r["net_forward_m"] / flat if flat and flat > 0 else None)
    report = dict(duration_s=duration, tile_size_m=tile_size, blocks=list(blocks),
                  approximations=list(approximations),
                  computed=computed, reused=reused, rows=rows)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "seam_check.json", json.dumps(report, indent=2) + "\n")
    report["json"] = str(out / "seam_check.json")
    return report


__all__ = ["run_seam_check", "seam_cells", "run_seam_cell", "DEFAULT_BLOCKS"]

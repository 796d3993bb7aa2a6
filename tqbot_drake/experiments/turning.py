"""Experiment 5 (SPEC §6.2): turning with spine yaw offsets — ground tracks and radii."""

from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed

from tqbot_drake.cells import run_cells
from tqbot_drake.metrics import turning_radius
from tqbot_drake.scenario import load_scenario
from tqbot_drake.walking import run_walk


def run_turning_cell(cell, duration: float, scenario_yaml: str) -> dict:
    """One offset (in a worker): its row and its ground track."""
    offset = cell["yaw_offset_rad"]
    result = run_walk(load_scenario(data=scenario_yaml), "trot", duration,
                      yaw_offset=offset or None)
    settled = result.times >= min(1.0, duration / 2)
    yaw = np.unwrap(result.base_roll_pitch_yaw[:, 2])
    return dict(cell, turning_radius_m=turning_radius(result.base_positions[settled]),
                heading_change_rad=float(yaw[-1] - yaw[0]),
                travel_distance_m=result.travel_distance_m, fell=result.fell,
                track=result.base_positions[:, :2])


def run_turning(scenario, offsets, duration: float = 50.0, out: Path | None = None,
                workers: int = 2, backend: str = "local", address: str | None = None) -> dict:
    """Walks the trot with each spine yaw offset (one cell each, on worker processes or Ray:
    `tqbot_drake.cells`); returns radii and writes the track figure.

    The radius is the least-squares circle through the track after the first cycle (inf when
    straight); the heading change is the middle segment's yaw at the end minus at the start
    (positive = counter-clockwise = left).
    """
    cells = [dict(key=f"offset_{k}", yaw_offset_rad=float(o)) for k, o in enumerate(offsets)]
    done = {}
    run_cells(run_turning_cell, cells, (duration, yaml_dump_typed(scenario)), workers=workers,
              backend=backend, address=address, on_result=lambda r: done.update({r["key"]: r}))
    rows = [done[c["key"]] for c in cells]
    tracks = [row.pop("track") for row in rows]
    runs = [{k: v for k, v in row.items() if k != "key"} for row in rows]
    figure = None
    if out is not None:
        # Deferred: matplotlib (slow to load, only plots need it).
        import matplotlib
        matplotlib.use("Agg")
        # Deferred: matplotlib (slow to load, only plots need it).
        import matplotlib.pyplot as plt
        out.mkdir(parents=True, exist_ok=True)
        fig, ax = plt.subplots(figsize=(6, 6))
        for row, track in zip(runs, tracks):
            ax.plot(track[:, 0], track[:, 1], label=f"X3 = {row['yaw_offset_rad']:+.2f} rad")
        ax.set(xlabel="x [m]", ylabel="y [m]", title=f"trot ground tracks, {duration:g} s")
        ax.axis("equal")
        ax.grid(alpha=0.3)
        ax.legend()
        figure = out / "turning_tracks.png"
        fig.savefig(figure, dpi=100)
        plt.close(fig)
    return dict(runs=runs, figure=str(figure) if figure else None)


__all__ = ["run_turning", "run_turning_cell"]

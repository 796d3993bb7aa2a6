"""Figures and rendered diagrams of the jobs: a walk's plots, the standing height, a Diagram
as Graphviz ``.dot`` (and ``.svg`` where Graphviz's ``dot`` exists), a Meshcat replay as a
headless-browser screenshot.

matplotlib is imported inside each function: only the jobs that plot pay for loading it.
"""

import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--hide-scrollbars")


def render_diagram(diagram, out_dir: Path, name: str) -> list[Path]:
    """Writes `name`.dot and, when Graphviz's `dot` is installed, `name`.svg, through pydot
    (the pydrake idiom: ``pydot.graph_from_dot_data(diagram.GetGraphvizString())``)."""
    # Deferred: pydot (only rendering needs it).
    import pydot
    out_dir.mkdir(parents=True, exist_ok=True)
    dot_path = out_dir / f"{name}.dot"
    text = diagram.GetGraphvizString(max_depth=2)
    dot_path.write_text(text)
    written = [dot_path]
    if shutil.which("dot"):
        svg_path = out_dir / f"{name}.svg"
        pydot.graph_from_dot_data(text)[0].write_svg(str(svg_path))
        written.append(svg_path)
    return written


def plot_stand(result, path: Path) -> None:
    """The middle segment's height over a `tqbot stand` run."""
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(result.times, result.base_positions[:, 2] * 1000)
    ax.set(xlabel="time [s]", ylabel="middle segment height [mm]", title="tqbot stand")
    ax.grid(True)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_walk(result, out: Path) -> list[Path]:
    """Joint set-points with stance bars, and the middle segment's roll, pitch and track."""
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt

    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.cpg import OSCILLATOR_NAMES
    out.mkdir(parents=True, exist_ok=True)
    t = result.times
    n = min(len(t), len(result.setpoints))
    fig, axs = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    for k in range(3, 15):
        axs[0].plot(t[:n], result.setpoints[:n, k], lw=0.8, label=OSCILLATOR_NAMES[k + 1])
    axs[0].set_ylabel("leg set-points θ [rad]")
    axs[0].legend(ncol=6, fontsize=6)
    for leg in range(4):
        stance = result.stance_weight[:n, leg] > 0.5
        axs[1].fill_between(t[:n], leg + 0.1, leg + 0.9, where=stance, step="post")
    axs[1].set_yticks([0.5, 1.5, 2.5, 3.5], ["LF", "LR", "RF", "RR"])
    axs[1].set_ylabel("stance")
    axs[2].plot(t, np.degrees(result.base_roll_pitch_yaw[:, 0]), label="roll")
    axs[2].plot(t, np.degrees(result.base_roll_pitch_yaw[:, 1]), label="pitch")
    axs[2].set_ylabel("middle segment [deg]")
    axs[2].legend()
    axs[3].plot(t, result.base_positions[:, 0], label="x")
    axs[3].plot(t, result.base_positions[:, 1], label="y")
    axs[3].set_ylabel("position [m]")
    axs[3].set_xlabel("time [s]")
    axs[3].legend()
    for ax in axs:
        ax.grid(alpha=0.3)
    fig.suptitle(f"tqbot walk: {result.gait}")
    fig.tight_layout()
    path = out / f"walk_{result.gait}.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return [path]


def screenshot_replay(html, png, seconds: float = 15.0, timeout: float = 180.0,
                      size=(1280, 720)) -> float:
    """Opens a Meshcat replay (``--html`` of `tqbot walk`) in headless Chromium (software
    GL), lets it play ``seconds`` of virtual time and saves a screenshot; returns the wall
    time it took [s]. Raises RuntimeError without Chromium, or when it takes longer than
    ``timeout`` (a scene too heavy to render).

    By hand: ``python -c "from tqbot_drake.figures import screenshot_replay;
    screenshot_replay('out/walk/walk_trot.html', 'trot.png')"``.
    """
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        raise RuntimeError("no Chromium (Debian: apt-get install chromium)")
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as profile:
        command = [browser, *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
                   f"--window-size={size[0]},{size[1]}",
                   f"--virtual-time-budget={int(seconds * 1000)}", f"--screenshot={png}",
                   Path(html).resolve().as_uri()]
        start = time.perf_counter()
        try:
            subprocess.run(command, capture_output=True, timeout=timeout, check=True)
        except subprocess.TimeoutExpired as e:
            raise RuntimeError(f"{html} did not render within {timeout:g} s") from e
    if not png.is_file():
        raise RuntimeError(f"Chromium wrote no screenshot of {html}")
    return time.perf_counter() - start


__all__ = ["render_diagram", "plot_stand", "plot_walk", "screenshot_replay"]

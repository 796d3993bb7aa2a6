"""Figures and rendered diagrams of the jobs: a walk's plots, the standing height, a Diagram
as Graphviz ``.dot`` (and ``.svg`` where Graphviz's ``dot`` exists), a Meshcat replay as a
headless-browser screenshot.

matplotlib is imported inside each function: only the jobs that plot pay for loading it.
"""

import shutil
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
    GL, through chromedriver), lets it play ``seconds`` after it has loaded and saves a
    screenshot; returns the time the page took to load [s]. Raises RuntimeError without
    Chromium, chromedriver or selenium, or when the page does not load within ``timeout``
    (a scene too heavy to render). Chromium's own ``--virtual-time-budget`` is no use here:
    it never settles on a page holding a mesh (measured).

    By hand: ``python -c "from tqbot_drake.figures import screenshot_replay;
    screenshot_replay('out/walk/walk_trot.html', 'trot.png')"``.
    """
    try:
        # Deferred: selenium (a test tool: only this check drives a browser).
        from selenium import webdriver
        from selenium.common.exceptions import TimeoutException, WebDriverException
    except ImportError as e:
        raise RuntimeError("no selenium (pip install selenium)") from e
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    driver_path = shutil.which("chromedriver")
    if browser is None or driver_path is None:
        raise RuntimeError("no Chromium or chromedriver (Debian: apt-get install chromium "
                           "chromium-driver)")
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    options = webdriver.ChromeOptions()
    options.binary_location = browser
    for flag in (*CHROMIUM_FLAGS, f"--window-size={size[0]},{size[1]}"):
        options.add_argument(flag)
    with tempfile.TemporaryDirectory() as profile:
        options.add_argument(f"--user-data-dir={profile}")
        try:
            driver = webdriver.Chrome(service=webdriver.ChromeService(driver_path),
                                      options=options)
        except WebDriverException as e:
            raise RuntimeError(f"Chromium did not start: {e.msg}") from e
        try:
            driver.set_page_load_timeout(timeout)
            start = time.perf_counter()
            try:
                driver.get(Path(html).resolve().as_uri())
            except TimeoutException as e:
                raise RuntimeError(f"{html} did not load within {timeout:g} s") from e
            loaded = time.perf_counter() - start
            time.sleep(seconds)  # the replay plays
            driver.save_screenshot(str(png))
        finally:
            driver.quit()
    return loaded


__all__ = ["render_diagram", "plot_stand", "plot_walk", "screenshot_replay"]

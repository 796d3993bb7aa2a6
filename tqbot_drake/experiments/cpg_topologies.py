"""Experiment 4 (SPEC §6.2): the CPG alone under each coupling topology through a gait sequence.

Trot in place, then walk at 3 s, trot at 8 s, pace at 13 s, bound at 18 s, to 23 s.
"""

import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from tqbot_drake.cpg import (
    COUPLING_WEIGHT,
    HIPS,
    OSCILLATOR_NAMES,
    TOPOLOGIES,
    add_cpg,
    load_gait,
    topology_matrix,
)

SEQUENCE = (("trot_in_place", 0.0), ("walk", 3.0), ("trot", 8.0), ("pace", 13.0),
            ("bound", 18.0))
END_TIME = 23.0
LOCK_THRESHOLD = 0.99


def build_cpg_diagram(schedule, topology="divergent_2", rate_hz=300.0, initial_phases=None,
                      coupling_weight: float = COUPLING_WEIGHT):
    """Scheduler + CPG + internal feedback with loggers. Returns (diagram, loggers dict)."""
    builder = DiagramBuilder()
    cpg, internal, _ = add_cpg(builder, schedule, topology, rate_hz, initial_phases,
                               coupling_weight=coupling_weight)
    loggers = {}
    for name, port in (("setpoints", cpg.GetOutputPort("setpoints")),
                       ("phases", cpg.GetOutputPort("phases")),
                       ("order", cpg.GetOutputPort("order_parameter")),
                       ("stance", internal.GetOutputPort("stance_weight"))):
        loggers[name] = builder.AddNamedSystem(f"log_{name}",
                                               VectorLogSink(port.size(), 1.0 / rate_hz))
        builder.Connect(port, loggers[name].get_input_port())
    diagram = builder.Build()
    diagram.set_name(f"cpg_{topology}")
    return diagram, loggers


def run_cpg(schedule, topology="divergent_2", end_time=END_TIME, rate_hz=300.0,
            initial_phases=None, coupling_weight: float = COUPLING_WEIGHT) -> dict:
    """Simulates the CPG alone; returns logged arrays and the wall time."""
    diagram, loggers = build_cpg_diagram(schedule, topology, rate_hz, initial_phases,
                                         coupling_weight)
    simulator = Simulator(diagram)
    start = time.perf_counter()
    simulator.AdvanceTo(end_time)
    wall = time.perf_counter() - start
    context = simulator.get_context()
    logs = {name: logger.FindLog(context) for name, logger in loggers.items()}
    return dict(time=logs["order"].sample_times(), setpoints=logs["setpoints"].data().T,
                phases=logs["phases"].data().T, h=logs["order"].data()[0],
                stance=logs["stance"].data().T, wall_s=wall)


def stance_swing_ratio(times, stance) -> float | None:
    """Mean stance duration / mean swing duration of complete λ runs in one leg's series."""
    edges = np.flatnonzero(np.diff(stance) != 0) + 1
    if len(edges) < 3:
        return None
    durations = np.diff(times[edges])
    values = stance[edges[:-1]]
    st, sw = durations[values == 1], durations[values == 0]
    if len(st) == 0 or len(sw) == 0:
        return None
    return float(st.mean() / sw.mean())


def analyse(run: dict, sequence=SEQUENCE, end_time=END_TIME) -> list[dict]:
    """Per gait segment: time to lock (h ≥ 0.99), mean h over its last 2 s, walk ratios."""
    t, h = run["time"], run["h"]
    segments = []
    for k, (name, start) in enumerate(sequence):
        stop = sequence[k + 1][1] if k + 1 < len(sequence) else end_time
        inside = (t >= start) & (t < stop)
        locked = np.flatnonzero(inside & (h >= LOCK_THRESHOLD))
        last = (t >= stop - 2.0) & (t < stop)
        entry = dict(gait=name, start_s=start, end_s=stop,
                     time_to_lock_s=None if len(locked) == 0 else float(t[locked[0]] - start),
                     mean_h_last_2s=float(h[last].mean()))
        if name == "walk":
            gait = load_gait("walk")
            intrinsic = float(gait.frequency_swing[HIPS[0]] / gait.frequency_stance[HIPS[0]])
            settle = inside & (t >= start + 1.0)
            entry["stance_swing_ratio"] = {
                leg: stance_swing_ratio(t[settle], run["stance"][settle, i])
                for i, leg in enumerate(("LF", "LR", "RF", "RR"))}
            entry["intrinsic_stance_swing_ratio"] = intrinsic
        segments.append(entry)
    return segments


def plot_run(run: dict, topology: str, path: Path, sequence=SEQUENCE) -> None:
    """The 15 joint set-points with h(t) beneath."""
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib
    matplotlib.use("Agg")
    # Deferred: matplotlib (slow to load, only plots need it).
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(5, 1, figsize=(11, 10), sharex=True,
                             gridspec_kw=dict(height_ratios=[1, 1, 1, 1, 0.8]))
    groups = (("spine", range(0, 3)), ("shoulders", range(3, 7)), ("hips", range(7, 11)),
              ("knees", range(11, 15)))
    for ax, (label, columns) in zip(axes, groups):
        for c in columns:
            ax.plot(run["time"], run["setpoints"][:, c], lw=0.8, label=OSCILLATOR_NAMES[c + 1])
        ax.set_ylabel(f"{label} [rad]")
        ax.legend(loc="upper right", fontsize=7, ncol=4)
    axes[-1].plot(run["time"], run["h"], color="k")
    axes[-1].axhline(LOCK_THRESHOLD, color="r", lw=0.5, ls="--")
    axes[-1].set(ylabel="h", xlabel="time [s]", ylim=(0, 1.05))
    for ax in axes:
        for name, start in sequence[1:]:
            ax.axvline(start, color="grey", lw=0.5)
    axes[0].set_title(f"CPG alone, topology {topology}: " +
                      " → ".join(name for name, _ in sequence))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def predicted_locking_rate(topology: str, weight: float = COUPLING_WEIGHT) -> float:
    """[1/s] The slowest decay rate of phase errors relative to the reference, linearised
    about the pattern: the smallest real part of the eigenvalues of the grounded Laplacian
    (the coupling Laplacian of the 15 output oscillators with the reference as a fixed
    leader). See `locking_analysis`."""
    A = weight * topology_matrix(topology)
    L = np.diag(A.sum(axis=1)) - A
    return float(np.min(np.linalg.eigvals(L[1:, 1:]).real))


def collective_error(phases, lags) -> np.ndarray:
    """The output oscillators' mean phase error relative to the reference's, wrapped [rad]."""
    e = np.asarray(phases) - lags
    z = np.exp(1j * (e[..., 1:] - e[..., :1])).mean(axis=-1)
    return np.angle(z)


def measured_locking_rate(topology: str, weight: float = COUPLING_WEIGHT, delta: float = 0.5,
                          gait: str = "trot") -> float:
    """[1/s] The decay rate of the collective error after the reference alone is moved by
    `delta` from the gait's pattern (the CPG alone): the log-linear fit of |error| while it
    falls from 50 % to 2 % of `delta`."""
    g = load_gait(gait)
    phases = g.phase_lag.copy()
    phases[0] += delta
    predicted = predicted_locking_rate(topology, weight)
    end = min(60.0, 8.0 / predicted)
    run = run_cpg([(0.0, g)], topology, end, initial_phases=phases, coupling_weight=weight)
    error = np.abs(collective_error(run["phases"], g.phase_lag))
    window = (error <= 0.5 * delta) & (error >= 0.02 * delta)
    slope = np.polyfit(run["time"][window], np.log(error[window]), 1)[0]
    return float(-slope)


def locking_analysis(topologies=TOPOLOGIES, weights=(COUPLING_WEIGHT,)) -> dict:
    """Why more coupling locks slower (README, "CPG topologies"): per topology and coupling
    weight the predicted and measured collective locking rates, and whether the gaits' patterns
    are equilibria (h stays 1 from the pattern with equal stance and swing frequencies; with
    the walk's unequal ones it cannot)."""
    out = {}
    for topology in topologies:
        rows = []
        for w in weights:
            rows.append(dict(weight=w, predicted_rate=predicted_locking_rate(topology, w),
                             measured_rate=measured_locking_rate(topology, w)))
        equilibria = {}
        for gait in ("trot", "walk"):
            g = load_gait(gait)
            run = run_cpg([(0.0, g)], topology, 5.0, initial_phases=g.phase_lag,
                          coupling_weight=COUPLING_WEIGHT)
            equilibria[gait] = dict(equal_frequencies=bool(np.allclose(
                g.frequency_stance, g.frequency_swing)), min_h=float(run["h"].min()))
        out[topology] = dict(rates=rows, from_pattern=equilibria)
    return out


def run_topology_study(out_dir: Path | None = None, topologies=TOPOLOGIES, seed: int = 0,
                       sequence=SEQUENCE, end_time=END_TIME) -> dict:
    """Experiment 4 for each topology from the same random initial phases (seeded)."""
    schedule = [(start, load_gait(name)) for name, start in sequence]
    phases = np.random.default_rng(seed).uniform(0, 2 * np.pi, 16)
    results = {}
    for topology in topologies:
        run = run_cpg(schedule, topology, end_time, initial_phases=phases)
        results[topology] = analyse(run, sequence, end_time)
        if out_dir is not None:
            plot_run(run, topology, Path(out_dir) / f"cpg_{topology}.png", sequence)
    return results

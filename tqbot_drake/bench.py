"""Benchmarks printed by `tqbot bench`: ratios measured in one run, never absolute timings alone.

Each figure is the median of `repeats` runs, interleaved (bare, station, bare, station, …) so that
the machine's drift hits both sides of a ratio alike.
"""

import copy
import importlib.util
import time

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from tqbot_drake.allocator import active
from tqbot_drake.controller import make_controller
from tqbot_drake.cpg import add_cpg, load_gait
from tqbot_drake.experiments.cpg_topologies import END_TIME, SEQUENCE
from tqbot_drake.stand import build_standing_diagram
from tqbot_drake.station import (
    set_standing_state,
)
from tqbot_drake.walking import (
    build_bare_plant,
    gait_schedule,
    make_walking_diagram,
    prepare_walk,
    run_walk,
    standing_bare,
    time_simulation,
    walking_replay,
)


def _standing_station(scenario):
    diagram, station, _ = build_standing_diagram(scenario, log=False)  # no stand-job logger
    return diagram, lambda context: set_standing_state(station, context, scenario)


def _walking(scenario):
    diagram, parts = make_walking_diagram(scenario, gait_schedule("trot"))
    return diagram, lambda context: prepare_walk(parts, context, scenario)


WALKING_CASES = ("walking", "replay")  # timed over walk_duration (the jobs' 20 s)


def _timed_cases(scenario, duration: float, repeats: int, names,
                 walk_duration: float | None = None) -> tuple[dict, dict]:
    """Median wall times [s] of the named cases (bare, station, station_joints over
    `duration`; walking, replay over `walk_duration`, default `duration`), interleaved so the
    machine's drift hits them alike; and the built (diagram, prepare)."""
    walk_duration = duration if walk_duration is None else walk_duration
    joints = copy.deepcopy(scenario)
    joints.robot.spine.model = "joints"
    build = {"bare": lambda: standing_bare(scenario),
             "station": lambda: _standing_station(scenario),
             "station_joints": lambda: _standing_station(joints),
             "walking": lambda: _walking(scenario),
             "replay": lambda: walking_replay(scenario, walk_duration)}
    cases = {name: build[name]() for name in names}
    walls = {name: [] for name in cases}
    for _ in range(repeats):
        for name, (diagram, prepare) in cases.items():
            walls[name].append(time_simulation(
                diagram, prepare, walk_duration if name in WALKING_CASES else duration))
    return {name: float(np.median(w)) for name, w in walls.items()}, cases


def _station_keys(wall, duration: float, walk_duration: float) -> dict:
    return dict(bare_plant_realtime_factor=duration / wall["bare"],
                station_realtime_factor=duration / wall["station"],
                station_cost_ratio=wall["station"] / wall["bare"],
                station_joints_cost_ratio=wall["station_joints"] / wall["bare"],
                walking_realtime_factor=walk_duration / wall["walking"],
                walking_cost_ratio=(wall["walking"] / walk_duration) / (wall["bare"] / duration),
                walking_replay_realtime_factor=walk_duration / wall["replay"],
                walking_over_replay_ratio=wall["walking"] / wall["replay"])


def _cable_keys(wall, cases, duration: float, time_step: float) -> dict:
    steps = duration / time_step
    return dict(cable_cost_ratio=wall["station"] / wall["station_joints"],
                cable_step_us=(wall["station"] - wall["station_joints"]) / steps * 1e6,
                cable_calc_us=_cable_calc_us(cases["station"][0]))


def _at_step(scenario, step: float):
    s = copy.deepcopy(scenario)
    s.rates.plant_time_step = s.plant.time_step = step
    return s


_STEPS = (("1ms", 1e-3), ("2ms", 2e-3))
_ALL_CASES = ("bare", "station", "station_joints", "walking", "replay")


def bench_station(scenario, duration: float = 2.0, repeats: int = 3,
                  walk_duration: float = 20.0) -> dict:
    """Standing station (over `duration`) and the trotting walking diagram and its replay
    (cable spine, over `walk_duration`: the jobs' 20 s) vs the bare plant, at 1 ms and 2 ms
    plant steps: ``*_realtime_factor`` and ``*_cost_ratio`` (wall per simulated second / the
    bare plant's). ``station_joints_cost_ratio`` is the standing station with the "joints"
    spine (no cables): the station's own systems (validator, IMU) without the wires' per-step
    cost."""
    return {label: _station_keys(_timed_cases(_at_step(scenario, step), duration, repeats,
                                              _ALL_CASES, walk_duration)[0], duration,
                                 walk_duration)
            for label, step in _STEPS}


def bench_run_walk(scenario, duration: float = 20.0, repeats: int = 3) -> dict:
    """``run_walk_overhead_ratio``: `run_walk` (1 s chunks, a fall check after each) over the
    same walking diagram advanced in one go, both the trot over `duration` (build excluded),
    interleaved, medians compared."""
    walls = dict(job=[], diagram=[])
    for _ in range(repeats):
        diagram, parts = make_walking_diagram(scenario, gait_schedule("trot"))
        walls["diagram"].append(time_simulation(
            diagram, lambda context: prepare_walk(parts, context, scenario), duration))
        result = run_walk(scenario, "trot", duration)
        walls["job"].append(result.duration_s / result.realtime_factor)
    return dict(run_walk_overhead_ratio=float(np.median(walls["job"])
                                              / np.median(walls["diagram"])))


def bench_cables(scenario, duration: float = 2.0, repeats: int = 3) -> dict:
    """The cable spine's cost: standing station with cables vs the same with the "joints" spine.

    ``cable_cost_ratio`` = wall(cables) / wall(joints), both at the scenario's plant step (1 ms);
    ``cable_step_us`` = the wall-time difference per plant step, i.e. what the `CableForces`
    system (8 wire ends) adds to one step inside the diagram, framework overhead included, net
    of the six servo constraints the joint spine solves instead (a difference of two timings:
    expect ±10 µs between runs; near zero or below when the wires cost what the servos do);
    ``cable_calc_us`` = one evaluation
    of the cable forces alone (Python call, state read, compiled kernel, output write).
    """
    wall, cases = _timed_cases(scenario, duration, repeats, ("station", "station_joints"))
    return _cable_keys(wall, cases, duration, scenario.plant.time_step)


def _cable_calc_us(diagram, evaluations: int = 2000) -> float:
    """Wall time of one evaluation of the cables' generalized forces (what the plant pulls
    each step), the state changing before every evaluation so nothing is cached."""
    station = diagram.GetSubsystemByName("station")
    cables = station.GetSubsystemByName("spine_cables")
    context = cables.CreateDefaultContext()
    state = np.zeros(cables.GetInputPort("state").size())
    port = cables.GetOutputPort("generalized_forces")
    start = time.perf_counter()
    for i in range(evaluations):
        state[0] = 1.0 + 1e-9 * i
        cables.GetInputPort("state").FixValue(context, state)
        port.Eval(context)
    return (time.perf_counter() - start) / evaluations * 1e6


def bench_cpg(scenario, repeats: int = 3) -> dict:
    """The CPG + internal feedback alone: 23 s of experiment 4's gait sequence.

    ``cpg_update_us`` is the diagram's wall time per control tick (one CPG update, the internal
    feedback and the scheduler it evaluates, plus the simulator's event handling, with no
    loggers); ``cpg_alone_23s_wall_s`` the wall time of the 23 s (median of `repeats`).
    """
    rate = scenario.rates.control_rate_hz
    schedule = [(start, load_gait(name)) for name, start in SEQUENCE]
    walls = []
    for _ in range(repeats):
        builder = DiagramBuilder()
        add_cpg(builder, schedule, rate_hz=rate)
        walls.append(time_simulation(builder.Build(), lambda context: None, END_TIME))
    wall = float(np.median(walls))
    return dict(cpg_update_us=wall / (END_TIME * rate) * 1e6, cpg_alone_23s_wall_s=wall)


def bench_controller(scenario, duration: float = 10.0, repeats: int = 3) -> dict:
    """``controller_tick_us``: the whole controller subdiagram (`make_controller`: CPG, internal
    feedback, leg command map, spine drive with its statics, IMU estimate) without the plant,
    its IMU inputs fixed at a level robot: wall time per 300 Hz tick over `duration` of trot
    (median of `repeats`), the simulator's event handling included."""
    rate = scenario.rates.control_rate_hz
    walls = []
    for _ in range(repeats):
        controller = make_controller(scenario, gait_schedule("trot"))

        def prepare(context, controller=controller):
            controller.GetInputPort("imu.attitude").FixValue(context, [1.0, 0.0, 0.0, 0.0])
            controller.GetInputPort("imu.angular_velocity").FixValue(context, np.zeros(3))
            controller.GetOutputPort("tqbot.command").Eval(context)

        walls.append(time_simulation(controller, prepare, duration))
    return dict(controller_tick_us=float(np.median(walls)) / (duration * rate) * 1e6)


#: Top-level modules the learning benchmarks import (the `[rl]` extras).
LEARNING_MODULES = ("torch", "gymnasium", "rsl_rl", "cma", "yaml")


def learning_installed() -> bool:
    """Whether the learning extras (``tqbot-drake[rl]``) are importable here."""
    return all(importlib.util.find_spec(m) is not None for m in LEARNING_MODULES)


def run_benchmarks(scenario, duration: float = 2.0, repeats: int = 3,
                   walk_duration: float = 20.0, learning: bool = True) -> dict:
    """Every benchmark, as the JSON object of `tqbot bench --json` (without ``learning``, not
    the learning envs' and learners' figures)."""
    # One set of timings per step serves both the station and the cable figures (the cables'
    # from the 1 ms one).
    results = {}
    for label, step in _STEPS:
        s = _at_step(scenario, step)
        wall, cases = _timed_cases(s, duration, repeats, _ALL_CASES, walk_duration)
        results[label] = _station_keys(wall, duration, walk_duration)
        if label == "1ms":
            results.update(_cable_keys(wall, cases, duration, step))
    results.update(bench_run_walk(scenario, walk_duration, repeats))
    results.update(bench_cpg(scenario, repeats))
    results.update(bench_controller(scenario, repeats=repeats))
    if not learning:
        results["rl"] = "not run (--no-learning)"
    elif not learning_installed():
        results["rl"] = "not installed (run as --no-learning)"
    else:
        # Deferred: torch and the [rl] extras (a base install benches without them).
        from tqbot_drake.rl.bench import run_rl_benchmarks
        results.update(run_rl_benchmarks(scenario, repeats, duration))
    results["allocator"] = active()  # every figure above ran on it (tqbot_drake.allocator)
    return results


__all__ = ["run_benchmarks", "learning_installed", "bench_station", "bench_cables",
           "bench_cpg", "bench_controller", "bench_run_walk", "build_bare_plant"]

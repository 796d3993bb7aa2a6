"""The `tqbot` command line."""

import os

# Before numpy loads its BLAS: the simulation's linear algebra is 3×3 to 28×28, where BLAS
# threads only spin and take the second core from the simulation (walking at 1 ms, three
# paired runs: 2 to 9 % faster single-threaded). A value the user set is kept.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import shutil  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

from tqbot_drake.atomic import write_text_atomic  # noqa: E402

# Drake-free imports only at module level: `tqbot bridge` runs on the robot, without pydrake.
from tqbot_drake.errors import ScenarioError, UserError  # noqa: E402

DIAGRAMS_DIR = Path(__file__).resolve().parent.parent / "diagrams"


def _scenario(args):
    from tqbot_drake.scenario import load_scenario
    return load_scenario(args.scenario) if args.scenario else load_scenario()


def _print_summary(summary: dict, as_json: bool, key_width: int, value_format: str = "") -> None:
    """One JSON object, or one aligned ``key: value`` line per entry."""
    if as_json:
        print(json.dumps(summary))
        return
    for key, value in summary.items():
        print(f"{key:>{key_width}}: {format(value, value_format)}")


def _write_html(meshcat, path: Path) -> None:
    write_text_atomic(path, meshcat.StaticHtml())


def cmd_stand(args) -> int:
    from tqbot_drake.stand import run_stand
    from tqbot_drake.station import make_meshcat
    scenario = _scenario(args)
    meshcat = make_meshcat() if args.html else None
    result = run_stand(scenario, args.duration, meshcat)
    if args.html:
        _write_html(meshcat, Path(args.html))
    summary = result.summary()
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(out / "stand.json", json.dumps(summary, indent=2) + "\n")
        _plot_stand(result, out / "stand_base_height.png")
    _print_summary(summary, args.json, 22, ".6g")
    return 0


def _plot_stand(result, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(result.times, result.base_positions[:, 2] * 1000)
    ax.set(xlabel="time [s]", ylabel="middle segment height [mm]", title="tqbot stand")
    ax.grid(True)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def render_diagram(diagram, out_dir: Path, name: str) -> list[Path]:
    """Writes `name`.dot and, when Graphviz's `dot` is installed, `name`.svg, through pydot
    (the pydrake idiom: ``pydot.graph_from_dot_data(diagram.GetGraphvizString())``)."""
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


def cmd_diagram(args) -> int:
    from tqbot_drake.controller import make_controller
    from tqbot_drake.spine_drive import make_spine_drive
    from tqbot_drake.station import make_station
    from tqbot_drake.walking import gait_schedule, make_walking_diagram
    scenario = _scenario(args)
    out = Path(args.out)
    written = render_diagram(make_station(scenario), out, "tqbot_station")
    written += render_diagram(make_controller(scenario, gait_schedule("trot")), out,
                              "tqbot_controller")
    written += render_diagram(make_spine_drive(scenario), out, "spine_drive")
    written += render_diagram(make_walking_diagram(scenario, gait_schedule("trot"))[0], out,
                              "tqbot_walking")
    if not shutil.which("dot"):
        print("note: Graphviz `dot` not found; wrote the .dot only", file=sys.stderr)
    for path in written:
        print(path)
    return 0


def cmd_bench(args) -> int:
    from tqbot_drake.bench import run_benchmarks
    results = run_benchmarks(_scenario(args), duration=args.duration, repeats=args.repeats,
                             walk_duration=args.walk_duration)
    if args.json:
        print(json.dumps(results))
    else:
        print(json.dumps(results, indent=2))
    return 0


def cmd_cpg_topologies(args) -> int:
    from tqbot_drake.experiments.cpg_topologies import locking_analysis, run_topology_study
    results = run_topology_study(Path(args.out), seed=args.seed)
    analysis = locking_analysis(weights=(2.0, 4.0, 8.0)) if args.locking_analysis else None
    if args.json:
        print(json.dumps(results if analysis is None else
                         dict(sequence=results, locking_analysis=analysis)))
        return 0
    if analysis is not None:
        print("collective locking rate [1/s], predicted / measured, at coupling weight 2, 4, 8:")
        for topology, entry in analysis.items():
            rates = ", ".join(f"{r['predicted_rate']:.3f} / {r['measured_rate']:.3f}"
                              for r in entry["rates"])
            pattern = entry["from_pattern"]
            print(f"  {topology:>12}: {rates}; from the pattern min h: trot "
                  f"{pattern['trot']['min_h']:.6f}, walk {pattern['walk']['min_h']:.3f}")
    for topology, segments in results.items():
        print(topology)
        for seg in segments:
            lock = seg["time_to_lock_s"]
            lock = "never" if lock is None else f"{lock:.2f} s"
            print(f"  {seg['gait']:>14}: lock {lock:>8}, mean h (last 2 s) "
                  f"{seg['mean_h_last_2s']:.3f}")
    print(f"figures in {args.out}")
    return 0


def cmd_spine_bench(args) -> int:
    import copy

    from tqbot_drake.experiments.spine_bench import (
        AXES,
        bench_report,
        plot_bench,
        run_spine_bench,
        write_json,
    )
    scenario = _scenario(args)
    axes = AXES if args.axis == "all" else (args.axis,)
    out = Path(args.out)
    results = []
    for configuration in args.config or (1, 2):
        s = copy.deepcopy(scenario)
        s.robot.spine.configuration = configuration
        result = run_spine_bench(s, axes, args.gravity_comp)
        suffix = "_gravity" if args.gravity_comp else ""
        plot_bench(result, out / f"spine_bench_config{configuration}{suffix}.png")
        results.append(result)
    report = bench_report(results)
    write_json(report, out / "spine_bench.json")
    if args.json:
        print(json.dumps(report))
    else:
        for key, per_axis in report.items():
            print(f"{key} (real-time factor {per_axis['realtime_factor']:.2f})")
            for axis in axes:
                r = per_axis[axis]
                achieved = ", ".join(f"{h['commanded_front_deg']:+.0f}° → front "
                                     f"{h['achieved_front_deg']:+.2f}°, rear "
                                     f"{h['achieved_rear_deg']:+.2f}°" for h in r["holds"])
                print(f"  {axis:>5}: {achieved}; leak {r['front_leakage_deg']:.2f}°, tension "
                      f"{r['min_tension_n']:.0f}–{r['max_tension_n']:.0f} N, slack events "
                      f"{r['slack_events']}")
        print(f"figures and spine_bench.json in {out}")
    return 0


def plot_walk(result, out: Path) -> list[Path]:
    """Joint set-points with stance bars, and the middle segment's roll, pitch and track."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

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


def cmd_walk(args) -> int:
    from tqbot_drake.station import make_meshcat
    from tqbot_drake.walking import run_walk
    scenario = _scenario(args)
    main_job = not (args.json or args.html or args.plot)
    out = Path(args.out)
    html = Path(args.html) if args.html else (out / f"walk_{args.gait}.html" if main_job
                                              else None)
    plot_dir = Path(args.plot) if args.plot else (out if main_job else None)
    if args.terrain:
        scenario.terrain.kind = args.terrain
    if args.seed is not None:
        scenario.terrain.seed = args.seed
    meshcat = make_meshcat() if html else None
    result = run_walk(scenario, args.gait, args.duration, meshcat, spine_model=args.spine,
                      configuration=args.config, policy=args.policy, command=args.speed_command)
    summary = result.summary()
    if html:
        _write_html(meshcat, html)
    if plot_dir:
        plot_walk(result, plot_dir)
    if main_job:
        out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(out / f"walk_{args.gait}.json", json.dumps(summary, indent=2) + "\n")
    _print_summary(summary, args.json, 20)
    if main_job:
        print(f"replay, plot and metrics in {out}")
    return 0


def cmd_train(args) -> int:
    from tqbot_drake.rl.training import train
    scenario_yaml = Path(args.scenario).read_text() if args.scenario else None
    out = Path(args.out or f"out/train/{args.task}")
    config, config_path, seed = None, args.config, args.seed
    if args.config:
        import yaml
        path = Path(args.config)
        if not path.is_file():
            raise UserError(f"--config {args.config!r}: no such file")
        run = yaml.safe_load(path.read_text())
        if isinstance(run, dict) and {"task", "seed", "config"} <= set(run):
            # A run's resolved config.yaml (e.g. policies/<name>/config.yaml): repeat that run.
            if run["task"] != args.task:
                raise UserError(f"--config {args.config} is a {run['task']} run, not "
                                f"{args.task}")
            config, config_path = run["config"], None
            seed = run["seed"] if args.seed is None else args.seed
    summary = train(args.task, out, envs=args.envs, workers=args.workers,
                    iterations=args.iterations, config=config, config_path=config_path,
                    resume=args.resume, backend=args.backend, address=args.address,
                    seed=0 if seed is None else seed, scenario_yaml=scenario_yaml,
                    progress=not args.json, max_wall_s=args.max_wall)
    _print_summary(summary, args.json, 18)
    return 0


def cmd_evaluate(args) -> int:
    from tqbot_drake.rl.evaluate import evaluate
    scenario = _scenario(args)
    result = evaluate(args.policy, args.episodes, args.terrain, args.seed, scenario,
                      args.out, args.duration)
    if args.json:
        print(json.dumps(result))
    else:
        for arm in ("policy", "baseline"):
            a = result[arm]
            print(f"{arm:>9}: distance {a['mean_distance_m']:.3f} ± {a['std_distance_m']:.3f} m, "
                  f"forward {a['mean_forward_m']:.3f} m, S {a['mean_stability_value']:.3f}, "
                  f"falls {a['falls']}/{a['episodes']}, reward {a['mean_reward']:.3f}")
        if args.out:
            print(f"evaluation.json and plots in {args.out}")
    return 0


def cmd_sweep_roll_yaw(args) -> int:
    from tqbot_drake.experiments.roll_yaw_sweep import run_sweep, sweep_cells
    cells = sweep_cells(args.study_amplitudes, args.amplitudes, args.phases, args.repeats)
    if args.start_xy is not None:
        cells = [dict(c, start_xy=list(args.start_xy)) for c in cells]
    result = run_sweep(Path(args.out), cells, args.duration, args.workers, args.scenario,
                       progress=not args.json, backend=args.backend, address=args.address)
    if args.json:
        print(json.dumps(result))
    else:
        print(json.dumps(result["summary"], indent=2))
        print(f"{result['computed']} cells computed, {result['reused']} reused; "
              f"{result['csv']}")
    return 0


def cmd_compare_sweeps(args) -> int:
    from tqbot_drake.experiments.roll_yaw_sweep import load_cells, sweep_agreement
    reference = load_cells(args.reference)
    result = {}
    for other in args.others:
        try:
            result[other] = sweep_agreement(reference, load_cells(other))
        except ValueError as e:
            raise UserError(f"{other} against {args.reference}: {e}") from e
    if args.json:
        print(json.dumps(dict(reference=args.reference, sweeps=result)))
        return 0

    def fmt(x, spec=".3f"):
        return "-" if x is None else format(x, spec)

    print(f"against {args.reference}:")
    for other, a in result.items():
        same = sum(b["same"] for b in a["best_cell_agreement"].values())
        print(f"{other}: {a['cells']} cells, falls {a['falls']} (reference "
              f"{a['reference_falls']}), same outcome {a['fall_agreement']:.1%}; distance "
              f"|rel. error| median {fmt(a['distance_rel_error_median'])}, p90 "
              f"{fmt(a['distance_rel_error_p90'])}, correlation "
              f"{fmt(a['distance_correlation'])}; S |rel. error| median "
              f"{fmt(a['stability_rel_error_median'])}, correlation "
              f"{fmt(a['stability_correlation'])}; same best cell in {same}/"
              f"{len(a['best_cell_agreement'])} grids; wall {a['mean_wall_s']:.2f} s/cell "
              f"against {a['reference_mean_wall_s']:.2f}")
    return 0


def _library_gaits(names) -> list[str]:
    """`names`, all of them gaits of the library (the whole library when None)."""
    from tqbot_drake.cpg import gait_names
    library = gait_names()
    unknown = sorted(set(names or ()) - set(library))
    if unknown:
        raise UserError(f"unknown gait(s) {unknown}; the library has {library}")
    return list(names) if names else library


def cmd_convergence(args) -> int:
    from tqbot_drake.experiments.convergence import run_convergence
    gaits = _library_gaits(args.gaits)
    result = run_convergence(Path(args.out), gaits, args.steps_ms, args.duration, args.workers,
                             args.scenario, args.tolerance, progress=not args.json,
                             backend=args.backend, address=args.address)
    if args.json:
        print(json.dumps(result))
    else:
        for gait, entries in result["gaits"].items():
            cells = ", ".join(
                f"{e['step_ms']:g} ms: refused" if e["refused"] else
                f"{e['step_ms']:g} ms: Δd {e.get('distance_diff_m', 0):+.3f} m, "
                f"x{e['realtime_factor']:.1f}{'' if e['within'] else ' (out)'}"
                for e in entries)
            print(f"{gait:>15}: {cells}")
        print(f"largest step within {args.tolerance:.0%} for every gait: "
              f"{result['converged_step_ms']} ms; {args.out}/convergence.json")
    return 0


def cmd_compare_spines(args) -> int:
    from tqbot_drake.experiments.compare_spines import run_compare_spines
    gaits = _library_gaits(args.gaits)
    result = run_compare_spines(Path(args.out), gaits, args.amplitude, args.phases,
                                args.duration, args.workers, args.scenario,
                                progress=not args.json, backend=args.backend,
                                address=args.address)
    if args.json:
        print(json.dumps(result))
    else:
        for gait, g in result["gaits"].items():
            print(f"{gait:>15}: distance cables − joints {g['distance_diff_m']:+.3f} m, "
                  f"S {g['stability_diff']:+.3f}, falls differ: {g['falls_differ']}")
        for spine, g in result["grid"].items():
            print(f"{spine:>15}: grid mean {g['mean_distance_m']:.3f} m, best "
                  f"{g['best_distance_m']:.3f} m at roll {g['best_roll_phase']:.2f}, yaw "
                  f"{g['best_yaw_phase']:.2f} rad; baseline {g['baseline_distance_m']:.3f} m")
        print(f"grid correlation (cables vs joints): {result['grid_correlation']}")
    return 0


def cmd_turning(args) -> int:
    from tqbot_drake.experiments.turning import run_turning
    result = run_turning(_scenario(args), args.offsets, args.duration, Path(args.out),
                         args.workers, args.backend, args.address)
    if args.json:
        print(json.dumps(result))
    else:
        for row in result["runs"]:
            print(f"yaw offset {row['yaw_offset_rad']:+.2f} rad: radius "
                  f"{row['turning_radius_m']:.2f} m, heading change "
                  f"{row['heading_change_rad']:+.2f} rad, fell {row['fell']}")
        print(f"figure: {result['figure']}")
    return 0


def cmd_model(args) -> int:
    from tqbot_drake.model import write_models
    for path in write_models(_scenario(args)):
        print(path)
    return 0


def _scenario_path(args):
    """The --scenario file for the Drake-free hardware commands (a preset name resolves to
    its file under tqbot_drake/scenarios)."""
    if not args.scenario:
        return None
    path = Path(args.scenario)
    preset = Path(__file__).resolve().parent / "scenarios" / f"{args.scenario}.yaml"
    return preset if not path.exists() and preset.is_file() else path


def cmd_bridge(args) -> int:
    import time as _time

    from tqbot_drake.hardware.bridge import run_bridge
    log = args.log or f"out/bridge/bridge_{_time.strftime('%Y%m%d_%H%M%S')}.lcmlog"
    summary = run_bridge(args.driver, _scenario_path(args), args.lcm_url, args.duration, log,
                         args.summary)
    summary["log"] = log
    shown = summary if args.json else {k: summary[k] for k in (
        "wall_s", "statuses", "commands_applied", "commands_clamped", "rejected_total",
        "watchdog_trips", "overruns", "mode", "latency_ms_p50", "latency_ms_p99", "log",
        "error")}
    _print_summary(shown, args.json, 18)
    return 1 if summary["error"] else 0


def cmd_control(args) -> int:
    from tqbot_drake.hardware.control import run_control
    scenario = _scenario(args)
    if args.lcm_url:
        scenario.hardware.lcm_url = args.lcm_url
    summary = run_control(scenario, args.gait, args.policy, args.speed_command, args.duration,
                          first_status_timeout=args.wait, rearm=args.rearm)
    _print_summary(summary, args.json, 18, ".6g")
    return 0


def cmd_replay_log(args) -> int:
    from tqbot_drake.hardware.replay import replay_log
    summary = replay_log(args.file, args.out, _scenario_path(args), args.html)
    _print_summary(summary, args.json, 20)
    return 0


def cmd_lcm_demo(args) -> int:
    from tqbot_drake.hardware.demo import run_demo
    report = run_demo(args.duration, args.out, _scenario_path(args))
    _print_summary(report, args.json, 24, "")
    return 0


def cmd_experiment(args) -> int:
    from tqbot_drake.experiments.learning import run_experiment
    kwargs = {}
    if args.episodes is not None:
        kwargs["episodes" if args.kind == "feedback" else "episodes_per_speed"] = args.episodes
    report = run_experiment(args.kind, args.evaluate_only, args.out, args.workers,
                            args.max_wall, **kwargs)
    if args.json:
        print(json.dumps(report if args.kind == "feedback" else {
            k: v if k != "gaits" else {g: {"summary": d["summary"], "per_speed": d["per_speed"]}
                                       for g, d in v.items()} for k, v in report.items()}))
    elif args.kind == "feedback":
        print(f"{'arm':>20} {'distance [m]':>16} {'forward [m]':>12} {'falls':>6} "
              f"{'stability':>9}")
        for name, arm in report["arms"].items():
            print(f"{name:>20} {arm['mean_distance_m']:8.2f} ± {arm['std_distance_m']:5.2f} "
                  f"{arm['mean_forward_m']:12.2f} {arm['falls']:>6} "
                  f"{arm['mean_stability_value']:9.3f}")
    else:
        print(f"{'gait':>12} {'arm':>16} {'rmse [m/s]':>10} {'speed':>7} {'falls':>6}")
        for name, gait in report["gaits"].items():
            for arm, row in gait["summary"].items():
                print(f"{name:>12} {arm:>16} {row['tracking_rmse_mps']:10.3f} "
                      f"{row['mean_speed_mps']:7.3f} {row['falls']:>6}")
    return 0


# Top-level modules of the `[rl]` extras: without them `train`, `evaluate` and `--policy` say
# how to install them instead of a traceback.
_LEARNING_MODULES = ("torch", "gymnasium", "rsl_rl", "tensordict", "tensorboard", "ray")


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors as the one ``tqbot: error: …`` line every user error gets."""

    def error(self, message):
        command = self.prog.removeprefix("tqbot").strip()
        print(f"tqbot: error: {command + ': ' if command else ''}{message}", file=sys.stderr)
        sys.exit(2)


def _number(kind, check, wanted):
    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {wanted}") from None
        if kind is float and not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
        if not check(value):
            raise argparse.ArgumentTypeError(f"must be {wanted}, got {text}")
        return value
    parse.__name__ = wanted
    return parse


_positive_float = _number(float, lambda v: v > 0, "a positive number")
_positive_int = _number(int, lambda v: v > 0, "a positive integer")
_nonnegative_int = _number(int, lambda v: v >= 0, "a non-negative integer")
_finite_float = _number(float, lambda v: True, "a number")


def _add_study_options(p, out: str, duration: float = 20.0) -> None:
    """A cell study's run length, where its cells run (tqbot_drake.experiments.cells), its
    output directory and --json."""
    p.add_argument("--duration", type=_positive_float, default=duration, help="[s] per run")
    p.add_argument("--workers", type=_positive_int, default=2,
                   help="parallel worker processes (local Ray: its CPUs)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="worker processes or one Ray task per cell")
    p.add_argument("--address", help="Ray cluster address (ray backend; default: a local Ray)")
    p.add_argument("--out", default=out)
    p.add_argument("--json", action="store_true")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="tqbot", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name, func, help_text):
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("--scenario", help="scenario YAML layered over the defaults")
        p.set_defaults(func=func)
        return p

    p = add("stand", cmd_stand, "hold the IK standing pose on flat ground")
    p.add_argument("--duration", type=_positive_float, default=None,
                   help="[s] (scenario's by default)")
    p.add_argument("--html", help="save a self-contained Meshcat replay here")
    p.add_argument("--out", help="directory for stand.json and a height plot")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p = add("diagram", cmd_diagram, "write the system diagrams of the station, the controller, "
            "the spine drive and the walking diagram (.dot, .svg)")
    p.add_argument("--out", default=str(DIAGRAMS_DIR))
    p = add("bench", cmd_bench, "benchmarks: cost ratios measured in one run")
    p.add_argument("--json", action="store_true")
    p.add_argument("--duration", type=_positive_float, default=2.0, help="[s] simulated per timing")
    p.add_argument("--repeats", type=_positive_int, default=3,
                   help="timings per figure (median)")
    p.add_argument("--walk-duration", type=_positive_float, default=20.0,
                   help="[s] simulated per walking timing (the jobs walk 20 s)")
    add("model", cmd_model, "regenerate models/tqbot/*.urdf from the scenario")
    p = add("walk", cmd_walk, "walk a gait on flat ground (no options: trot, replay, plots and "
            "metrics under out/walk)")
    p.add_argument("--gait", default="trot", help="a gait of the library (tqbot_drake/gaits)")
    p.add_argument("--duration", type=_positive_float, default=20.0, help="[s]")
    p.add_argument("--spine", choices=("cables", "joints"), default=None)
    p.add_argument("--config", type=int, choices=(1, 2), default=None)
    p.add_argument("--html", help="save a self-contained Meshcat replay here")
    p.add_argument("--plot", help="directory for the plots")
    p.add_argument("--out", default="out/walk", help="the main job's output directory")
    p.add_argument("--json", action="store_true")
    p.add_argument("--terrain", choices=("flat", "rough"), default=None,
                   help="the ground (rough: a 12 m tile of ±5 cm blocks, SPEC §5)")
    p.add_argument("--seed", type=int, default=None, help="the rough terrain's seed")
    p.add_argument("--policy", help="a trained policy (checkpoint file or folder) in the loop; "
                   "the gait is then the policy's")
    p.add_argument("--command", type=float, default=None, dest="speed_command",
                   help="[m/s] a spine policy's forward-speed command (default: mid-range)")
    try:
        from tqbot_drake.rl.tasks import TASK_NAMES
    except ImportError:  # no pydrake (the robot's computer): only `tqbot bridge` can run
        TASK_NAMES = None
    p = add("train", cmd_train, "train a learned-feedback policy with PPO (rsl-rl-lib)")
    p.add_argument("--task", required=True, choices=TASK_NAMES)
    p.add_argument("--envs", type=_positive_int, default=8, help="parallel environments")
    p.add_argument("--workers", type=_positive_int, default=2,
                   help="worker processes (or Ray actors)")
    p.add_argument("--iterations", type=_positive_int, default=100, help="PPO iterations to run")
    p.add_argument("--config", help="learning configuration YAML layered over the defaults, "
                   "or a run's config.yaml (policies/NAME/config.yaml) to repeat that run")
    p.add_argument("--out", help="run directory (default out/train/TASK)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--backend", choices=("local", "ray"), default="local")
    p.add_argument("--address", help="Ray cluster address (ray backend; default: a local Ray)")
    p.add_argument("--seed", type=int, default=None,
                   help="default 0, or the seed of a run's config.yaml given as --config")
    p.add_argument("--max-wall", type=_positive_float, default=None,
                   help="[s] stop after the iteration that passes this wall time")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p = add("evaluate", cmd_evaluate, "evaluate a trained policy against the same gait "
            "without it on the same terrains")
    p.add_argument("--policy", required=True, help="checkpoint file or folder")
    p.add_argument("--episodes", type=_positive_int, default=5)
    p.add_argument("--terrain", choices=("flat", "rough"), default=None,
                   help="default: the task's (rough for feedback, flat for spine)")
    p.add_argument("--seed", type=int, default=0, help="evaluation terrain/episode seed")
    p.add_argument("--duration", type=_positive_float, default=None,
                   help="[s] per episode (default 20)")
    p.add_argument("--out", help="directory for evaluation.json and the plots")
    p.add_argument("--json", action="store_true")
    p = add("sweep-roll-yaw", cmd_sweep_roll_yaw,
            "experiment 1: trot distance and stability over spine roll/yaw amplitude and phase")
    p.add_argument("--amplitudes", type=float, nargs="*", default=[2.5, 5.0],
                   help="[deg] amplitudes of the phase grids")
    p.add_argument("--study-amplitudes", type=float, nargs="*",
                   default=[0.0, 2.0, 3.0, 4.0, 6.0, 8.0],
                   help="[deg] amplitudes of the 4 x 4 amplitude study")
    p.add_argument("--phases", type=_positive_int, default=16,
                   help="phase values per axis in the grids")
    p.add_argument("--repeats", type=_nonnegative_int, default=10,
                   help="baseline runs without spine motion")
    p.add_argument("--start-xy", type=_finite_float, nargs=2, metavar=("X", "Y"), default=None,
                   help="[m] start every walk here instead of at the origin (flat ground: the "
                   "same physics; a sweep a millimetre away shows how sensitive the cells are "
                   "to their start, see compare-sweeps)")
    _add_study_options(p, "out/sweep_roll_yaw")
    p = add("compare-sweeps", cmd_compare_sweeps, "how far finished roll-yaw sweeps (e.g. at "
            "coarser plant steps) agree with a reference sweep, cell by cell")
    p.add_argument("reference", help="the reference sweep's --out folder")
    p.add_argument("others", nargs="+", help="the --out folders of the sweeps to compare")
    p.add_argument("--json", action="store_true")
    p = add("convergence", cmd_convergence, "time-step convergence: every gait at each "
            "plant step against the finest")
    p.add_argument("--gaits", nargs="+", default=None, help="default: the whole library")
    p.add_argument("--steps-ms", type=_positive_float, nargs="+", default=[0.5, 1.0, 2.0, 4.0],
                   help="[ms] plant steps")
    p.add_argument("--tolerance", type=_positive_float, default=0.1,
                   help="relative tolerance on distance and stability against the finest step")
    _add_study_options(p, "out/convergence")
    p = add("compare-spines", cmd_compare_spines, "every gait and the trot's roll-yaw grid "
            "on the cable spine and the joint spine")
    p.add_argument("--gaits", nargs="+", default=None, help="default: the whole library")
    p.add_argument("--amplitude", type=_positive_float, default=5.0,
                   help="[deg] spine roll and yaw amplitude of the grid")
    p.add_argument("--phases", type=_positive_int, default=8, help="grid phases per axis")
    _add_study_options(p, "out/compare_spines")
    p = add("turning", cmd_turning, "experiment 5: ground tracks for spine yaw offsets")
    p.add_argument("--offsets", type=float, nargs="+", default=[-0.3, -0.15, 0.0, 0.15, 0.3],
                   help="[rad] spine yaw offsets (negative turns left)")
    _add_study_options(p, "out/turning", duration=50.0)
    p = add("spine-bench", cmd_spine_bench,
            "experiment 6: the cable spine on a gantry, ±20° on each axis, IMUs front and rear")
    p.add_argument("--config", type=int, choices=(1, 2), action="append",
                   help="spine configuration (repeatable; both by default)")
    p.add_argument("--axis", choices=("roll", "pitch", "yaw", "all"), default="all")
    p.add_argument("--gravity-comp", action="store_true",
                   help="add the segments' weight to the statics (the term the thesis lacked)")
    p.add_argument("--out", default="out/spine_bench", help="directory for figures and JSON")
    p.add_argument("--json", action="store_true")
    p = add("cpg-topologies", cmd_cpg_topologies,
            "experiment 4: the CPG alone through trot in place, walk, trot, pace, bound under "
            "each coupling topology")
    p.add_argument("--out", default="out/cpg_topologies", help="directory for the figures")
    p.add_argument("--json", action="store_true")
    p.add_argument("--seed", type=int, default=0, help="seed of the random initial phases")
    p.add_argument("--locking-analysis", action="store_true",
                   help="also: predicted vs measured locking rates per topology and coupling "
                   "weight, and whether the patterns are equilibria (README, CPG topologies)")
    p = add("experiment", cmd_experiment, "the learning studies: feedback (experiment 3, "
            "rough ground) or spine (experiment 2, speed command); trains, then evaluates")
    p.add_argument("kind", choices=("feedback", "spine"))
    p.add_argument("--evaluate-only", action="store_true",
                   help="evaluate the shipped policies/ instead of training new ones")
    p.add_argument("--episodes", type=_positive_int, default=None,
                   help="feedback: held-out episodes per arm (20); spine: episodes per speed (2)")
    p.add_argument("--workers", type=_positive_int, default=2)
    p.add_argument("--max-wall", type=_positive_float, default=None,
                   help="[s] training budget per policy (shipped: feedback 900, spine 540)")
    p.add_argument("--out", help="default out/experiment_KIND")
    p.add_argument("--json", action="store_true")
    p = add("bridge", cmd_bridge, "the on-robot process: LCM ⇄ the motors, with the safety "
            "supervisor (runs without pydrake but for --driver sim)")
    p.add_argument("--driver", choices=("sim", "a1"), required=True,
                   help="sim: the simulated robot in real time; a1: the A1 motors' serial buses")
    p.add_argument("--duration", type=_positive_float, default=None,
                   help="[s] stop after this long (default: until SIGINT/SIGTERM)")
    p.add_argument("--lcm-url", help="LCM bus (default: the scenario's hardware.lcm_url)")
    p.add_argument("--log", help="LCM event log of the run (default out/bridge/bridge_<time>"
                   ".lcmlog)")
    p.add_argument("--summary", help="write the run's summary JSON here")
    p.add_argument("--json", action="store_true")
    p = add("control", cmd_control, "the walking controller against the robot over LCM, "
            "one command per status")
    p.add_argument("--gait", default="trot")
    p.add_argument("--policy", help="a trained policy in the loop (its gait)")
    p.add_argument("--command", type=float, default=None, dest="speed_command",
                   help="[m/s] a spine policy's speed command")
    p.add_argument("--duration", type=_positive_float, default=None,
                   help="[s] of robot time (default: until the bridge stops answering)")
    p.add_argument("--lcm-url", help="LCM bus (default: the scenario's hardware.lcm_url)")
    p.add_argument("--wait", type=_positive_float, default=10.0,
                   help="[s] to wait for the first status")
    p.add_argument("--rearm", action="store_true",
                   help="re-arm a bridge found in damping, passive or e-stop")
    p.add_argument("--json", action="store_true")
    p = add("replay-log", cmd_replay_log, "plot a bridge's LCM event log (commands vs measured, "
            "IMU, modes) and optionally replay it in Meshcat")
    p.add_argument("file", help="an LCM event log (the bridge's, or lcm-logger's)")
    p.add_argument("--out", default="out/replay_log", help="directory for the plots")
    p.add_argument("--html", help="save a Meshcat replay of the measured joints here")
    p.add_argument("--json", action="store_true")
    p = add("lcm-demo", cmd_lcm_demo, "tqbot bridge --driver sim and tqbot control as two "
            "processes in a private network namespace, walking the trot")
    p.add_argument("--duration", type=_positive_float, default=5.0, help="[s] of walking")
    p.add_argument("--out", default="out/lcm_demo")
    p.add_argument("--json", action="store_true")
    return parser


def main(argv=None) -> int:
    """The `tqbot` command. Run as a program (argv None), it first re-executes itself on
    mimalloc (`tqbot_drake.allocator`); called with an argv list, it runs in this process."""
    if argv is None:
        from tqbot_drake.allocator import reexec_with_mimalloc
        try:
            reexec_with_mimalloc()
        except ValueError as e:
            print(f"tqbot: {e}", file=sys.stderr)
            return 2
    args = build_parser().parse_args(argv)
    try:
        try:
            return args.func(args)
        except ModuleNotFoundError as e:
            if e.name not in _LEARNING_MODULES:
                raise
            from tqbot_drake.rl import INSTALL_HINT
            raise UserError(f"{INSTALL_HINT} (no module {e.name!r})") from e
    except ScenarioError as e:
        print(f"tqbot: scenario error: {e}", file=sys.stderr)
        return 2
    except (UserError, FileNotFoundError, FileExistsError) as e:
        print(f"tqbot: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

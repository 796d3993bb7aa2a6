"""The CPG and the spine alone: `tqbot cpg-topologies` (experiment 4) and `spine-bench`
(experiment 6)."""

import copy
from pathlib import Path

from tqbot_drake.commands.common import scenario


def cmd_cpg_topologies(args) -> dict:
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.experiments.cpg_topologies import locking_analysis, run_topology_study
    results = run_topology_study(Path(args.out), seed=args.seed)
    if not args.locking_analysis:
        return results
    return dict(sequence=results, locking_analysis=locking_analysis(weights=(2.0, 4.0, 8.0)))


def _topologies_text(report, args) -> str:
    lines = []
    results = report["sequence"] if args.locking_analysis else report
    if args.locking_analysis:
        lines.append("collective locking rate [1/s], predicted / measured, at coupling weight "
                     "2, 4, 8:")
        for topology, entry in report["locking_analysis"].items():
            rates = ", ".join(f"{r['predicted_rate']:.3f} / {r['measured_rate']:.3f}"
                              for r in entry["rates"])
            pattern = entry["from_pattern"]
            lines.append(f"  {topology:>12}: {rates}; from the pattern min h: trot "
                         f"{pattern['trot']['min_h']:.6f}, walk {pattern['walk']['min_h']:.3f}")
    for topology, segments in results.items():
        lines.append(topology)
        for seg in segments:
            lock = seg["time_to_lock_s"]
            lock = "never" if lock is None else f"{lock:.2f} s"
            lines.append(f"  {seg['gait']:>14}: lock {lock:>8}, mean h (last 2 s) "
                         f"{seg['mean_h_last_2s']:.3f}")
    lines.append(f"figures in {args.out}")
    return "\n".join(lines)


def cmd_spine_bench(args) -> dict:
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.experiments.spine_bench import (
        AXES,
        bench_report,
        plot_bench,
        run_spine_bench,
        write_json,
    )
    base = scenario(args)
    axes = AXES if args.axis == "all" else (args.axis,)
    out = Path(args.out)
    results = []
    for configuration in args.config or (1, 2):
        s = copy.deepcopy(base)
        s.robot.spine.configuration = configuration
        result = run_spine_bench(s, axes, args.gravity_comp)
        suffix = "_gravity" if args.gravity_comp else ""
        plot_bench(result, out / f"spine_bench_config{configuration}{suffix}.png")
        results.append(result)
    report = bench_report(results)
    write_json(report, out / "spine_bench.json")
    return report


def _spine_bench_text(report, args) -> str:
    lines = []
    for key, per_axis in report.items():
        lines.append(f"{key} (real-time factor {per_axis['realtime_factor']:.2f})")
        for axis in ("roll", "pitch", "yaw"):
            if axis not in per_axis:
                continue
            r = per_axis[axis]
            achieved = ", ".join(f"{h['commanded_front_deg']:+.0f}° → front "
                                 f"{h['achieved_front_deg']:+.2f}°, rear "
                                 f"{h['achieved_rear_deg']:+.2f}°" for h in r["holds"])
            lines.append(f"  {axis:>5}: {achieved}; leak {r['front_leakage_deg']:.2f}°, "
                         f"tension {r['min_tension_n']:.0f}–{r['max_tension_n']:.0f} N, slack "
                         f"events {r['slack_events']}")
    lines.append(f"figures and spine_bench.json in {args.out}")
    return "\n".join(lines)


def register(add) -> None:
    """Adds this module's commands (``add(name, function, help, text=...)`` → subparser)."""
    p = add("spine-bench", cmd_spine_bench,
            "experiment 6: the cable spine on a gantry, ±20° on each axis, IMUs front and rear",
            text=_spine_bench_text)
    p.add_argument("--config", type=int, choices=(1, 2), action="append",
                   help="spine configuration (repeatable; both by default)")
    p.add_argument("--axis", choices=("roll", "pitch", "yaw", "all"), default="all")
    p.add_argument("--gravity-comp", action="store_true",
                   help="add the segments' weight to the statics (the term the thesis lacked)")
    p.add_argument("--out", default="out/spine_bench", help="directory for figures and JSON")
    p.add_argument("--json", action="store_true")
    p = add("cpg-topologies", cmd_cpg_topologies,
            "experiment 4: the CPG alone through trot in place, walk, trot, pace, bound under "
            "each coupling topology", text=_topologies_text)
    p.add_argument("--out", default="out/cpg_topologies", help="directory for the figures")
    p.add_argument("--json", action="store_true")
    p.add_argument("--seed", type=int, default=0, help="seed of the random initial phases")
    p.add_argument("--locking-analysis", action="store_true",
                   help="also: predicted vs measured locking rates per topology and coupling "
                   "weight, and whether the patterns are equilibria (README, CPG topologies)")


__all__ = ["register"]

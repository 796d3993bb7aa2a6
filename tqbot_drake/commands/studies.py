"""The studies at scale: `tqbot sweep-roll-yaw`, `compare-sweeps`, `convergence`,
`compare-spines`, `compare-engines`, `turning`, `swing-check` (cells on worker processes or
Ray)."""

import json
from pathlib import Path

from tqbot_drake.commands.common import (
    add_flat_top_option,
    add_study_options,
    engine_option,
    finite_float,
    flat_top_option,
    library_gaits,
    nonnegative_int,
    positive_float,
    positive_int,
    scenario,
    study_scenario_file,
)
from tqbot_drake.commands.learning import scenario_text
from tqbot_drake.errors import UserError
from tqbot_drake.experiments.compare_spines import run_compare_spines
from tqbot_drake.experiments.convergence import run_convergence
from tqbot_drake.experiments.roll_yaw_sweep import (
    load_cells,
    run_sweep,
    sweep_agreement,
    sweep_cells,
)
from tqbot_drake.experiments.swing_check import LEGS, run_swing_check


def cmd_sweep_roll_yaw(args) -> dict:
    cells = sweep_cells(args.study_amplitudes, args.amplitudes, args.phases, args.repeats)
    if args.start_xy is not None:
        cells = [dict(c, start_xy=list(args.start_xy)) for c in cells]
    return run_sweep(Path(args.out), cells, args.duration, args.workers,
                     study_scenario_file(args),
                     progress=not args.json, backend=args.backend, address=args.address)


def _sweep_text(result, args) -> str:
    return (json.dumps(result["summary"], indent=2) + f"\n{result['computed']} cells computed, "
            f"{result['reused']} reused; {result['csv']}")


def cmd_compare_sweeps(args) -> dict:
    reference = load_cells(args.reference)
    result = {}
    for other in args.others:
        try:
            result[other] = sweep_agreement(reference, load_cells(other))
        except ValueError as e:
            raise UserError(f"{other} against {args.reference}: {e}") from e
    return dict(reference=args.reference, sweeps=result)


def _fmt(x, spec=".3f"):
    return "-" if x is None else format(x, spec)


def _compare_text(report, args) -> str:
    lines = [f"against {report['reference']}:"]
    for other, a in report["sweeps"].items():
        same = sum(b["same"] for b in a["best_cell_agreement"].values())
        lines.append(
            f"{other}: {a['cells']} cells, falls {a['falls']} (reference "
            f"{a['reference_falls']}), same outcome {a['fall_agreement']:.1%}; distance "
            f"|rel. error| median {_fmt(a['distance_rel_error_median'])}, p90 "
            f"{_fmt(a['distance_rel_error_p90'])}, correlation "
            f"{_fmt(a['distance_correlation'])}; S |rel. error| median "
            f"{_fmt(a['stability_rel_error_median'])}, correlation "
            f"{_fmt(a['stability_correlation'])}; same best cell in {same}/"
            f"{len(a['best_cell_agreement'])} grids; wall {a['mean_wall_s']:.2f} s/cell "
            f"against {a['reference_mean_wall_s']:.2f}")
    return "\n".join(lines)


def cmd_convergence(args) -> dict:
    return run_convergence(Path(args.out), library_gaits(args.gaits), args.steps_ms,
                           args.duration, args.workers, study_scenario_file(args),
                           args.tolerance,
                           progress=not args.json, backend=args.backend, address=args.address)


def _convergence_text(result, args) -> str:
    lines = []
    for gait, entries in result["gaits"].items():
        cells = ", ".join(
            f"{e['step_ms']:g} ms: refused" if e["refused"] else
            f"{e['step_ms']:g} ms: Δd {e.get('distance_diff_m', 0):+.3f} m, "
            f"x{e['realtime_factor']:.1f}{'' if e['within'] else ' (out)'}"
            for e in entries)
        lines.append(f"{gait:>15}: {cells}")
    lines.append(f"largest step within {args.tolerance:.0%} for every gait: "
                 f"{result['converged_step_ms']} ms; {args.out}/convergence.json")
    return "\n".join(lines)


def cmd_compare_spines(args) -> dict:
    return run_compare_spines(Path(args.out), library_gaits(args.gaits), args.amplitude,
                              args.phases, args.duration, args.workers,
                              study_scenario_file(args),
                              progress=not args.json, backend=args.backend,
                              address=args.address)


def _spines_text(result, args) -> str:
    lines = [f"{gait:>15}: distance cables − joints {g['distance_diff_m']:+.3f} m, "
             f"S {g['stability_diff']:+.3f}, falls differ: {g['falls_differ']}"
             for gait, g in result["gaits"].items()]
    lines += [f"{spine:>15}: grid mean {g['mean_distance_m']:.3f} m, best "
              f"{g['best_distance_m']:.3f} m at roll {g['best_roll_phase']:.2f}, yaw "
              f"{g['best_yaw_phase']:.2f} rad; baseline {g['baseline_distance_m']:.3f} m"
              for spine, g in result["grid"].items()]
    lines.append(f"grid correlation (cables vs joints): {result['grid_correlation']}")
    return "\n".join(lines)


def cmd_compare_engines(args) -> dict:
    # Deferred: pydrake (not on the robot's computer), and the [rl] extras.
    from tqbot_drake.experiments.compare_engines import FORWARD_GAITS, run_compare_engines
    return run_compare_engines(Path(args.out), library_gaits(args.gaits or FORWARD_GAITS),
                               args.episodes, args.duration, args.amplitude, args.phases,
                               args.workers, scenario_text(args), progress=not args.json,
                               backend=args.backend, address=args.address)


def _engines_text(result, args) -> str:
    lines = [f"flat ground, {result['duration_s']:g} s (drake / mujoco):"]
    for gait, g in result["gaits"].items():
        d, m = g["drake"], g["mujoco"]
        lines.append(f"{gait:>8}: net forward {d['net_forward_m']:+.3f} / {m['net_forward_m']:+.3f}"
                     f" m, distance {d['travel_distance_m']:.3f} / {m['travel_distance_m']:.3f}"
                     f" m, S {d['stability_value']:.3f} / {m['stability_value']:.3f}, duty "
                     f"{d['duty_factor']:.2f} / {m['duty_factor']:.2f}, slip "
                     f"{d['slip_mps']:.3f} / {m['slip_mps']:.3f} m/s, fell {d['fell']} / "
                     f"{m['fell']}")
    lines.append(f"rough ±5 cm, {result['episodes']} paired episodes:")
    for arm, r in result["rough"].items():
        f = r["mujoco_minus_drake"]["forward_m"]
        lines.append(f"{arm:>17}: forward {r['drake']['mean_forward_m']:+.3f} / "
                     f"{r['mujoco']['mean_forward_m']:+.3f} m (mujoco − drake "
                     f"{f['mean']:+.3f} [{f['ci95'][0]:+.3f}, {f['ci95'][1]:+.3f}]), falls "
                     f"{r['drake']['falls']} / {r['mujoco']['falls']}")
    for engine, g in result["grid"].items():
        lines.append(f"{engine:>8} grid: mean {g['mean_distance_m']:.3f} m, best "
                     f"{g['best_distance_m']:.3f} m at roll {g['best_roll_phase']:.2f}, yaw "
                     f"{g['best_yaw_phase']:.2f} rad")
    lines.append(f"grid correlation (drake vs mujoco): {result['grid_correlation']}; "
                 f"figure {result['figure']}")
    return "\n".join(lines)


def cmd_turning(args) -> dict:
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.experiments.turning import run_turning
    return run_turning(scenario(args), args.offsets, args.duration, Path(args.out),
                       args.workers, args.backend, args.address)


def _turning_text(result, args) -> str:
    lines = [f"yaw offset {row['yaw_offset_rad']:+.2f} rad: radius "
             f"{row['turning_radius_m']:.2f} m, heading change "
             f"{row['heading_change_rad']:+.2f} rad, fell {row['fell']}"
             for row in result["runs"]]
    lines.append(f"figure: {result['figure']}")
    return "\n".join(lines)


def _gains(text: str) -> tuple[float, float]:
    try:
        kp, kd = (float(v) for v in text.split(":"))
    except ValueError:
        raise UserError(f"--gains {text!r}: write KP:KD, e.g. 350:10.5") from None
    return kp, kd


def cmd_swing_check(args) -> dict:
    arms = {"no_feedback": None, **{name: name for name in args.prior}}
    return run_swing_check(args.out, arms, [_gains(g) for g in args.gains], args.gait,
                           args.duration, args.settle, args.engines, args.workers,
                           scenario_text(args), progress=not args.json,
                           flat_top=flat_top_option(args.flat_top))


def _swing_text(report, args) -> str:
    shaped = f" with flat-topped waveforms {report['flat_top']}" if report.get("flat_top") else ""
    lines = [f"{report['gait']}{shaped} on flat ground, {report['duration_s']:g} s (sampled after "
             f"{report['settle_s']:g} s); per leg {', '.join(LEGS)}: swing clearance p90 / "
             f"commanded p90 / hip drop [cm]"]
    for r in report["rows"]:
        legs = "  ".join(
            f"{leg} {r[f'{leg}_clearance_p90_cm']:+.1f}/{r[f'{leg}_commanded_p90_cm']:+.1f}/"
            f"{r[f'{leg}_hip_drop_cm']:.1f}" if f"{leg}_clearance_p90_cm" in r else f"{leg} -"
            for leg in LEGS)
        lines.append(f"{r['engine']:>6} {r['arm']:>16} kp {r['kp']:g} kd {r['kd']:g}: forward "
                     f"{r['net_forward_m']:+.3f} m, fell {r['fell']}; {legs}")
    lines.append(f"swing_check.json in {args.out}")
    return "\n".join(lines)


def register(add) -> None:
    """Adds this module's commands (``add(name, function, help, text=...)`` → subparser)."""
    p = add("sweep-roll-yaw", cmd_sweep_roll_yaw,
            "experiment 1: trot distance and stability over spine roll/yaw amplitude and phase",
            text=_sweep_text)
    p.add_argument("--amplitudes", type=float, nargs="*", default=[2.5, 5.0],
                   help="[deg] amplitudes of the phase grids")
    p.add_argument("--study-amplitudes", type=float, nargs="*",
                   default=[0.0, 2.0, 3.0, 4.0, 6.0, 8.0],
                   help="[deg] amplitudes of the 4 x 4 amplitude study")
    p.add_argument("--phases", type=positive_int, default=16,
                   help="phase values per axis in the grids")
    p.add_argument("--repeats", type=nonnegative_int, default=10,
                   help="baseline runs without spine motion")
    p.add_argument("--start-xy", type=finite_float, nargs=2, metavar=("X", "Y"), default=None,
                   help="[m] start every walk here instead of at the origin (flat ground: the "
                   "same physics; a sweep a millimetre away shows how sensitive the cells are "
                   "to their start, see compare-sweeps)")
    add_study_options(p, "out/sweep_roll_yaw")
    engine_option(p)
    p = add("compare-sweeps", cmd_compare_sweeps, "how far finished roll-yaw sweeps (e.g. at "
            "coarser plant steps) agree with a reference sweep, cell by cell",
            text=_compare_text)
    p.add_argument("reference", help="the reference sweep's --out folder")
    p.add_argument("others", nargs="+", help="the --out folders of the sweeps to compare")
    p.add_argument("--json", action="store_true")
    p = add("convergence", cmd_convergence, "time-step convergence: every gait at each "
            "plant step against the finest", text=_convergence_text)
    p.add_argument("--gaits", nargs="+", default=None, help="default: the whole library")
    p.add_argument("--steps-ms", type=positive_float, nargs="+", default=[0.5, 1.0, 2.0, 4.0],
                   help="[ms] plant steps")
    p.add_argument("--tolerance", type=positive_float, default=0.1,
                   help="relative tolerance on distance and stability against the finest step")
    add_study_options(p, "out/convergence")
    engine_option(p)
    p = add("compare-spines", cmd_compare_spines, "every gait and the trot's roll-yaw grid "
            "on the cable spine and the joint spine", text=_spines_text)
    p.add_argument("--gaits", nargs="+", default=None, help="default: the whole library")
    p.add_argument("--amplitude", type=positive_float, default=5.0,
                   help="[deg] spine roll and yaw amplitude of the grid")
    p.add_argument("--phases", type=positive_int, default=8, help="grid phases per axis")
    add_study_options(p, "out/compare_spines")
    engine_option(p)
    p = add("compare-engines", cmd_compare_engines, "Drake and MuJoCo under one controller: "
            "the forward gaits on flat ground, the trot's rough-ground arms on paired "
            "episodes, the roll-yaw grid", text=_engines_text)
    p.add_argument("--gaits", nargs="+", default=None,
                   help="default: the forward gaits (walk, trot, pace, bound)")
    p.add_argument("--episodes", type=positive_int, default=20,
                   help="rough episodes per arm and engine (paired)")
    p.add_argument("--amplitude", type=positive_float, default=5.0,
                   help="[deg] spine roll and yaw amplitude of the grid")
    p.add_argument("--phases", type=positive_int, default=8, help="grid phases per axis")
    add_study_options(p, "out/compare_engines")
    p = add("turning", cmd_turning, "experiment 5: ground tracks for spine yaw offsets",
            text=_turning_text)
    p.add_argument("--offsets", type=float, nargs="+", default=[-0.3, -0.15, 0.0, 0.15, 0.3],
                   help="[rad] spine yaw offsets (negative turns left)")
    add_study_options(p, "out/turning", duration=50.0)
    engine_option(p)
    p = add("swing-check", cmd_swing_check, "how high each swing foot lifts on flat ground, "
            "per leg, for stored priors and leg PD gains: clearance, the commanded foot's "
            "height, the hip's drop onto the swinging leg", text=_swing_text)
    p.add_argument("--prior", action="append", default=[],
                   help="also measure the gait with this stored prior (repeatable; e.g. "
                   "trot_rough_all)")
    p.add_argument("--gains", nargs="+", default=["150:4.5", "250:7.5", "350:10.5"],
                   help="leg PD gains KP:KD [N·m/rad : N·m·s/rad] (actuators.leg_kp/leg_kd; "
                   "the default scenario's are 150:4.5)")
    p.add_argument("--gait", default="trot")
    p.add_argument("--settle", type=positive_float, default=3.0,
                   help="[s] walked before sampling")
    p.add_argument("--engines", nargs="+", choices=("drake", "mujoco"), default=["drake"])
    add_flat_top_option(p, "every cell")
    add_study_options(p, "out/swing_check")


__all__ = ["register"]

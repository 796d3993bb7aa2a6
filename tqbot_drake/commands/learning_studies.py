"""The learning studies: `tqbot experiment feedback|spine`, `prior-search`, `spine-probe`,
`step-check`, `stall-analysis` (they need the ``[rl]`` extras)."""

from pathlib import Path

from tqbot_drake.commands.common import (
    add_flat_top_option,
    add_study_options,
    aligned,
    engine_option,
    flat_top_option,
    positive_float,
    positive_int,
)
from tqbot_drake.commands.learning import engine_scenario_text, scenario_text
from tqbot_drake.errors import UserError
from tqbot_drake.experiments.seam_check import run_seam_check


def cmd_experiment(args) -> dict:
    # Deferred: pydrake (not on the robot's computer), and the [rl] extras.
    from tqbot_drake.experiments.learning import run_experiment
    kwargs = {}
    if args.episodes is not None:
        kwargs["episodes" if args.kind == "feedback" else "episodes_per_speed"] = args.episodes
    if args.run:
        if args.kind != "feedback":
            raise UserError("--run adds runs to the feedback experiment only")
        kwargs["runs"] = {Path(p).name: p for p in args.run}
    for option, key, value in (("--constant-prior", "constant_prior", args.constant_prior),
                               ("--prior-arm", "prior_arms", args.prior_arm)):
        if value:
            if args.kind != "feedback":
                raise UserError(f"{option} is an option of the feedback experiment only")
            kwargs[key] = value
    text = engine_scenario_text(args)
    if text is not None:
        kwargs["scenario_yaml"] = text
    report = run_experiment(args.kind, args.evaluate_only, args.out, args.workers,
                            args.max_wall, **kwargs)
    if args.kind == "spine":  # the per-episode rows stay in spine.json
        report = {k: v if k != "gaits" else {
            g: {"summary": d["summary"], "per_speed": d["per_speed"]} for g, d in v.items()}
            for k, v in report.items()}
    return report


def _experiment_text(report, args) -> str:
    if args.kind == "feedback":
        lines = [f"{'arm':>20} {'distance [m]':>16} {'forward [m]':>12} {'falls':>6} "
                 f"{'stability':>9}  forward − constant [95 % CI]"]
        for name, arm in report["arms"].items():
            vs = arm.get("against_constant", {}).get("forward_m")
            ci = (f"{vs['mean']:+.3f} [{vs['ci95'][0]:+.3f}, {vs['ci95'][1]:+.3f}]"
                  if vs else "")
            lines.append(f"{name:>20} {arm['mean_distance_m']:8.2f} ± "
                         f"{arm['std_distance_m']:5.2f} {arm['mean_forward_m']:12.2f} "
                         f"{arm['falls']:>6} {arm['mean_stability_value']:9.3f}  {ci}")
        return "\n".join(lines)
    lines = [f"{'gait':>12} {'arm':>16} {'rmse [m/s]':>10} {'speed':>7} {'slope':>13} "
             f"{'falls':>6}"]
    for name, gait in report["gaits"].items():
        for arm, row in gait["summary"].items():
            lines.append(f"{name:>12} {arm:>16} {row['tracking_rmse_mps']:10.3f} "
                         f"{row['mean_speed_mps']:7.3f} {row['speed_slope']:6.2f} ± "
                         f"{row['speed_slope_se']:4.2f} {row['falls']:>6}")
    return "\n".join(lines)


def cmd_prior_search(args) -> dict:
    # Deferred: pydrake (not on the robot's computer), and the [rl] extras.
    from tqbot_drake.experiments.learning import constant_offset_search, write_prior
    scenario_yaml = scenario_text(args)
    search = constant_offset_search(Path(args.out), args.episodes, args.duration, args.workers,
                                    scenario_yaml=scenario_yaml)
    result = {k: search[k] for k in ("action", "offsets_rad", "score", "mean_forward_m",
                                     "mean_distance_m", "falls")}
    if args.write:
        # Deferred: pydrake (not on the robot's computer).
        from tqbot_drake.rl.tasks import prior_path
        command = (f"tqbot prior-search --episodes {args.episodes} --duration "
                   f"{args.duration:g}" + (f" --scenario {args.scenario}" if args.scenario
                                           else ""))
        result["prior"] = str(write_prior(search, prior_path(args.write), command))
    return result


def cmd_feedback_probe(args) -> dict:
    # Deferred: pydrake (not on the robot's computer), and the [rl] extras.
    from tqbot_drake.experiments.feedback_probe import load_candidates, run_feedback_probe
    command = (f"tqbot feedback-probe --base {args.base} --episodes {args.episodes} "
               f"--duration {args.duration:g}"
               + (f" --scenario {args.scenario}" if args.scenario else "")
               + (f" --candidates {args.candidates}" if args.candidates else "")
               + (f" --engine {args.engine}" if args.engine else "")
               + "".join(f" --flat-top {v}" for v in args.flat_top or ()))
    candidates = load_candidates(args.candidates) if args.candidates else None
    report = run_feedback_probe(args.out, args.base, candidates=candidates,
                                episodes=args.episodes, duration=args.duration,
                                workers=args.workers,
                                scenario_yaml=engine_scenario_text(args), write=args.write,
                                command=command, flat_top=flat_top_option(args.flat_top))
    return {k: v for k, v in report.items() if k != "best_feedback_rad"}


def cmd_seam_check(args) -> dict:
    arms = {"no_feedback": None, **{name: name for name in args.prior}} if args.prior else None
    return run_seam_check(args.out, args.blocks, arms, args.approximations,
                          mujoco=not args.no_mujoco, duration=args.duration,
                          workers=args.workers, progress=not args.json,
                          backend=args.backend, address=args.address,
                          tile_size=args.tile_size)


def _seam_text(report, args) -> str:
    lines = [f"the trot on a flat tile of n × n flush blocks, {report['duration_s']:g} s from "
             f"its centre: net forward [m] (and over the flat ground's)"]
    for r in report["rows"]:
        solver = r["engine"] + (f" ({r['approximation']})" if r["approximation"] else "")
        ratio = (f" ({r['forward_over_flat']:.2f})" if r["forward_over_flat"] is not None
                 else "")
        floor = f"{r['blocks']:>3} blocks" if r["blocks"] else "flat ground"
        lines.append(f"{solver:>15} {r['arm']:>16} {floor:>11}: "
                     f"{r['net_forward_m']:+.3f}{ratio}{', fell' if r['fell'] else ''}")
    lines.append(f"seam_check.json in {args.out}")
    return "\n".join(lines)


def _feedback_probe_text(report, args) -> str:
    lines = [f"{'candidate':>30} {'forward [m]':>11} {'falls':>6} {'score':>7}  "
             f"forward − {report['base']} (± s.e.)"]
    if report.get("flat_top"):
        lines.insert(0, f"the trot with flat-topped waveforms {report['flat_top']}")
    for t in report["trials"]:
        lines.append(f"{t['name']:>30} {t['mean_forward_m']:+11.3f} {t['falls']:>3}/"
                     f"{t['episodes']:<2} {t['score']:+7.3f}  {t['forward_minus_prior_m']:+.3f}"
                     f" ± {t['forward_minus_prior_se_m']:.3f}")
    lines.append(f"best: {report['best']}" + (f" (kept as {report['prior']})"
                                               if report.get("prior") else ""))
    return "\n".join(lines)


def cmd_step_check(args) -> dict:
    # Deferred: pydrake (not on the robot's computer), and the [rl] extras.
    from tqbot_drake.experiments.learning import prior_constant
    from tqbot_drake.experiments.step_check import run_step_check
    return run_step_check(args.out, {"no_feedback": None, args.prior: prior_constant(args.prior)},
                          [1.0 / n for n in args.steps], args.episodes, args.duration,
                          args.shift, args.workers, progress=not args.json)


def cmd_terrain_sweep(args) -> dict:
    # Deferred: pydrake (not on the robot's computer), and the [rl] extras.
    from tqbot_drake.experiments.terrain_sweep import default_arms, run_terrain_sweep
    return run_terrain_sweep(args.out, default_arms(args.policies), args.engines,
                             args.heights, args.episodes, args.duration, args.workers,
                             scenario_text(args), progress=not args.json,
                             backend=args.backend, address=args.address,
                             flat_top=flat_top_option(args.flat_top))


def _terrain_sweep_text(report, args) -> str:
    lines = []
    for engine, arms in report["arms"].items():
        lines.append(f"{engine}: mean net forward [m] at ± {arms[next(iter(arms))]['heights_cm']}"
                     f" cm (falls), stops at")
        for arm, r in arms.items():
            cells = ", ".join(f"{f:+.2f} ({n})" for f, n in zip(r["mean_forward_m"],
                                                                  r["falls"]))
            stop = f"±{r['stops_at_cm']:g} cm" if r["stops_at_cm"] is not None else "never"
            lines.append(f"{arm:>20}: {cells}; stops at {stop}")
    lines.append(f"figure: {report['figure']}")
    return "\n".join(lines)


def cmd_stall_analysis(args) -> dict:
    # Deferred: pydrake (not on the robot's computer), and the [rl] extras.
    from tqbot_drake.experiments.learning import prior_constant
    from tqbot_drake.experiments.stall import run_stall_analysis
    arms = {"no_feedback": None, **{name: prior_constant(name) for name in args.prior}}
    return run_stall_analysis(args.out, arms, args.episodes, args.duration,
                              scenario_yaml=scenario_text(args))


def cmd_spine_probe(args) -> dict:
    # Deferred: pydrake (not on the robot's computer), and the [rl] extras.
    from tqbot_drake.experiments.spine_probe import run_spine_probe
    return run_spine_probe(args.out, args.task, args.spine.split(","), args.amplitude_deg,
                           args.phases, args.episodes, args.duration, args.seed,
                           workers=args.workers, scenario_yaml=engine_scenario_text(args))


def _spine_probe_text(report, args) -> str:
    def cell(r):
        shifts = ", ".join(f"{o} {r[f'{o}_shift_pi']:g}π" for o in report["oscillators"]
                           if f"{o}_shift_pi" in r)
        return f"{r['mean_speed_mps']:+.3f} m/s ({shifts or 'still'})"
    curve = ", ".join(f"{r['amplitude_deg']:g}°: {r['mean_speed_mps']:+.3f}"
                      for r in report["curve"])
    return "\n".join([
        f"{report['task']}, {report['grid_cells']} cells of {report['amplitude_deg']:g}° "
        f"spine motion, {report['duration_s']:g} s: still {cell(report['still'])}",
        f"fastest {cell(report['fastest'])}; slowest {cell(report['slowest'])}; cells with a "
        f"fall {report['falls_in_grid']}",
        f"along the fastest: {curve}",
        f"probe.json, probe.csv and spine_probe.png in {args.out}"])


def _stall_text(report, args) -> str:
    lines = [f"neighbouring blocks' steps: median {report['neighbour_step_median_m']:.3f} m, "
             f"p90 {report['neighbour_step_p90_m']:.3f} m"]
    for arm, a in report["arms"].items():
        lines.append(f"{arm}: {a['swings']} swings, max clearance median "
                     f"{a['clearance_median_m']:.3f} m (p90 {a['clearance_p90_m']:.3f}); "
                     f"{a['swings_with_face_contact']:.0%} of swings touch a block face; "
                     f"stance slip p90 {a['stance_slip_speed_p90_mps']:.3f} m/s; falls "
                     f"{a['falls']}, forward {a['mean_forward_m']:+.3f} m")
    lines.append(f"stall.json and stall.png in {args.out}")
    return "\n".join(lines)


def _step_check_text(report, args) -> str:
    lines = []
    for arm, entry in report["arms"].items():
        lines.append(f"{arm}:")
        for row in entry["steps"][1:] + [entry["shifted"]]:
            lines.append(f"  {row['label']:>24}: falls {row['falls']} (1 ms "
                         f"{row['reference_falls']}), flips {row['fall_flips']}/"
                         f"{row['episodes']}, distance error median "
                         f"{row['distance_rel_error_median']:.1%}, forward "
                         f"{row['mean_forward_m']:+.3f} m (1 ms "
                         f"{row['reference_mean_forward_m']:+.3f}), "
                         f"{row['wall_per_episode_s']:.1f} s/episode")
    return "\n".join(lines)


def _constant_search_options(p, out: str, kept: str) -> None:
    """The options of the searches over constant feedback (prior-search, feedback-probe)."""
    p.add_argument("--episodes", type=positive_int, default=8, help="episodes per candidate")
    p.add_argument("--duration", type=positive_float, default=20.0, help="[s] per episode")
    p.add_argument("--workers", type=positive_int, default=2)
    p.add_argument("--out", default=out, help="resumable cells")
    p.add_argument("--write", help=f"keep {kept} as this prior (a name in "
                   "tqbot_drake/rl/priors, or a .json path)")
    p.add_argument("--json", action="store_true")


def register(add) -> None:
    """Adds this module's commands (``add(name, function, help, text=...)`` → subparser)."""
    p = add("experiment", cmd_experiment, "the learning studies: feedback (experiment 3, "
            "rough ground) or spine (experiment 2, speed command); trains, then evaluates",
            text=_experiment_text)
    p.add_argument("kind", choices=("feedback", "spine"))
    p.add_argument("--evaluate-only", action="store_true",
                   help="evaluate the shipped policies/ instead of training new ones")
    p.add_argument("--episodes", type=positive_int, default=None,
                   help="feedback: held-out episodes per arm (50); spine: episodes per speed (2)")
    p.add_argument("--run", action="append", default=None,
                   help="feedback: also evaluate this run folder as an arm (repeatable)")
    p.add_argument("--constant-prior", default=None, metavar="PRIOR",
                   help="feedback: the best-constant arm is this stored prior (e.g. "
                   "constant_offsets, the search's kept result) instead of running the search")
    p.add_argument("--prior-arm", action="append", default=None, metavar="PRIOR",
                   help="feedback: also evaluate this stored prior as a constant arm "
                   "(repeatable; e.g. trot_rough_all)")
    p.add_argument("--workers", type=positive_int, default=2)
    p.add_argument("--max-wall", type=positive_float, default=None,
                   help="[s] training budget per policy (shipped: feedback 900, spine 540)")
    p.add_argument("--out", help="default out/experiment_KIND")
    engine_option(p)
    p.add_argument("--json", action="store_true")
    p = add("prior-search", cmd_prior_search, "the best constant offsets for the feedback "
            "tasks: a grouped coordinate search scored by net forward displacement",
            text=lambda r, a: aligned(r, 16))
    _constant_search_options(p, "out/prior_search", "the result")
    p = add("feedback-probe", cmd_feedback_probe, "constant amplitude and phase changes of "
            "the legs on top of a stored prior, on the same rough episodes: the candidates "
            "for a feedback-all prior", text=_feedback_probe_text)
    p.add_argument("--base", default="constant_offsets", help="the stored prior they change "
                   "(none: no feedback)")
    p.add_argument("--candidates", help="YAML file {name: {group: {family: value}}} (groups "
                   "shoulders, hips, knees, each also as front_* or rear_* for one leg pair, and "
                   "spine_roll, spine_pitch, spine_yaw; "
                   "families offset, amplitude, phase, swing_offset, "
                   "swing_amplitude) instead of the built-in grid")
    add_flat_top_option(p, "every candidate and the base")
    engine_option(p)
    _constant_search_options(p, "out/feedback_probe", "the best candidate")
    p = add("seam-check", cmd_seam_check, "the trot on a flat tile of flush blocks against "
            "their number and the contact solver: what the blocks' seams cost", text=_seam_text)
    p.add_argument("--blocks", type=positive_int, nargs="+", default=[4, 12, 48],
                   help="blocks per side of the 12 m tile (the flat ground always runs too: "
                   "the reference)")
    p.add_argument("--prior", action="append", default=None,
                   help="stored priors to walk (repeatable; beside no feedback; default: "
                   "trot_rough_all alone)")
    p.add_argument("--approximations", nargs="+", choices=("lagged", "sap", "similar"),
                   default=["lagged", "sap"], help="Drake's discrete contact approximations")
    p.add_argument("--no-mujoco", action="store_true", help="Drake only")
    p.add_argument("--tile-size", type=positive_float, default=12.0,
                   help="[m] the tile's side (its blocks are this over --blocks wide)")
    add_study_options(p, "out/seam_check", duration=10.0)
    p = add("terrain-sweep", cmd_terrain_sweep, "where the limit is: net forward, falls, "
            "swing clearance and block-face contacts of each arm against block height, on "
            "both engines", text=_terrain_sweep_text)
    p.add_argument("--heights", type=positive_float, nargs="+", default=[1, 2, 3, 4, 5],
                   help="[cm] block heights ± (the tile scaled)")
    p.add_argument("--engines", nargs="+", choices=("drake", "mujoco"),
                   default=["drake", "mujoco"])
    p.add_argument("--policies", nargs="+", default=None,
                   help="policy folders (default: every policies/feedback_*)")
    p.add_argument("--episodes", type=positive_int, default=20,
                   help="episodes per arm, engine and height (the same starts)")
    add_flat_top_option(p, "every arm (the same episodes as without it: give it its own "
                        "--out)")
    add_study_options(p, "out/terrain_sweep")
    p = add("stall-analysis", cmd_stall_analysis, "why the trot stalls on the blocks: swing "
            "clearance against the steps between blocks, block-face contacts, slip",
            text=_stall_text)
    p.add_argument("--prior", action="append", default=["constant_offsets"],
                   help="also measure the trot with this stored prior (repeatable)")
    p.add_argument("--episodes", type=positive_int, default=10)
    p.add_argument("--duration", type=positive_float, default=20.0, help="[s] per episode")
    p.add_argument("--out", default="out/stall")
    p.add_argument("--json", action="store_true")
    p = add("spine-probe", cmd_spine_probe, "the speeds constant spine motion gives a spine "
            "task's gait: a grid of phase shifts, then amplitudes along the fastest cell",
            text=_spine_probe_text)
    p.add_argument("--task", default="spine-trot", help="a spine task (spine-trot, ...)")
    p.add_argument("--spine", default="roll,yaw", help="the oscillators moved: roll, pitch, yaw")
    p.add_argument("--amplitude-deg", type=positive_float, default=5.0)
    p.add_argument("--phases", type=positive_int, default=8, help="phase shifts per oscillator")
    p.add_argument("--episodes", type=positive_int, default=1, help="episodes per cell")
    p.add_argument("--duration", type=positive_float, default=10.0, help="[s] per episode")
    p.add_argument("--seed", type=int, default=1, help="the episodes' seed")
    p.add_argument("--workers", type=positive_int, default=2)
    p.add_argument("--out", default="out/spine_probe", help="resumable cells")
    engine_option(p)
    p.add_argument("--json", action="store_true")
    p = add("step-check", cmd_step_check, "which plant step keeps the rough-ground evaluation "
            "episodes' outcomes: the same episodes at each step against 1 ms",
            text=_step_check_text)
    p.add_argument("--steps", type=positive_float, nargs="+", default=[1000, 600, 500, 300],
                   help="plant steps as steps per second (the first is the reference)")
    p.add_argument("--prior", default="constant_offsets", help="the constant arm's prior")
    p.add_argument("--episodes", type=positive_int, default=20)
    p.add_argument("--duration", type=positive_float, default=20.0, help="[s] per episode")
    p.add_argument("--shift", type=positive_float, default=0.001,
                   help="[m] the reference step's start shift (the episodes' own sensitivity)")
    p.add_argument("--workers", type=positive_int, default=2)
    p.add_argument("--out", default="out/step_check")
    p.add_argument("--json", action="store_true")



__all__ = ["register"]

"""`tqbot walk`, `stand`, `diagram`, `model`, `bench`: the robot's own jobs."""

import json
import shutil
import sys
from pathlib import Path

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.commands.common import (
    aligned,
    engine_option,
    positive_float,
    positive_int,
    scenario,
)
from tqbot_drake.errors import UserError
from tqbot_drake.figures import plot_stand, plot_walk, render_diagram

DIAGRAMS_DIR = Path(__file__).resolve().parent.parent.parent / "diagrams"


def _write_html(meshcat, path: Path) -> None:
    write_text_atomic(path, meshcat.StaticHtml())


def cmd_stand(args) -> dict:
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.stand import run_stand
    from tqbot_drake.station import make_meshcat
    meshcat = make_meshcat() if args.html else None
    result = run_stand(scenario(args), args.duration, meshcat)
    if args.html:
        _write_html(meshcat, Path(args.html))
    summary = result.summary()
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(out / "stand.json", json.dumps(summary, indent=2) + "\n")
        plot_stand(result, out / "stand_base_height.png")
    return summary


def cmd_walk(args) -> dict:
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.station import make_meshcat
    from tqbot_drake.walking import run_walk
    s = scenario(args)
    main_job = not (args.json or args.html or args.plot)
    out = Path(args.out)
    html = Path(args.html) if args.html else (out / f"walk_{args.gait}.html" if main_job
                                              else None)
    plot_dir = Path(args.plot) if args.plot else (out if main_job else None)
    if args.terrain:
        s.terrain.kind = args.terrain
    if args.seed is not None:
        s.terrain.seed = args.seed
    meshcat = make_meshcat() if html else None
    walk = dict(meshcat=meshcat, spine_model=args.spine, configuration=args.config)
    if args.policy:
        # Deferred: pydrake (not on the robot's computer).
        from tqbot_drake.rl.walk import walk_policy
        result = walk_policy(s, args.policy, args.duration, args.speed_command,
                             args.allow_untrained_command, **walk)
    else:
        if args.speed_command is not None:
            raise UserError("--command is a policy's speed command: give --policy")
        result = run_walk(s, args.gait, args.duration, **walk)
    summary = result.summary()
    if html:
        _write_html(meshcat, html)
    if plot_dir:
        plot_walk(result, plot_dir)
    if main_job:
        out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(out / f"walk_{args.gait}.json", json.dumps(summary, indent=2) + "\n")
        print(aligned(summary, 20))
        print(f"replay, plot and metrics in {out}")
        return 0
    return summary


def cmd_diagram(args) -> int:
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.controller import make_controller
    from tqbot_drake.spine_drive import make_spine_drive
    from tqbot_drake.station import make_station
    from tqbot_drake.walking import gait_schedule, make_walking_diagram
    s = scenario(args)
    out = Path(args.out)
    written = render_diagram(make_station(s), out, "tqbot_station")
    written += render_diagram(make_controller(s, gait_schedule("trot")), out,
                              "tqbot_controller")
    written += render_diagram(make_spine_drive(s), out, "spine_drive")
    written += render_diagram(make_walking_diagram(s, gait_schedule("trot"))[0], out,
                              "tqbot_walking")
    if not shutil.which("dot"):
        print("note: Graphviz `dot` not found; wrote the .dot only", file=sys.stderr)
    for path in written:
        print(path)
    return 0


def cmd_model(args) -> int:
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.model import write_models
    for path in write_models(scenario(args)):
        print(path)
    return 0


def cmd_bench(args) -> dict:
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.bench import learning_installed, run_benchmarks
    if not args.no_learning and not learning_installed():  # "rl" then says "not installed"
        print('tqbot bench: the learning extras are not installed: running as --no-learning '
              '(pip install "tqbot-drake[rl]" for the learning figures)', file=sys.stderr)
    return run_benchmarks(scenario(args), duration=args.duration, repeats=args.repeats,
                          walk_duration=args.walk_duration, learning=not args.no_learning)


def register(add) -> None:
    """Adds this module's commands (``add(name, function, help, text=...)`` → subparser)."""
    p = add("stand", cmd_stand, "hold the IK standing pose on flat ground",
            text=lambda r, a: aligned(r, 22, ".6g"))
    p.add_argument("--duration", type=positive_float, default=None,
                   help="[s] (scenario's by default)")
    p.add_argument("--html", help="save a self-contained Meshcat replay here")
    p.add_argument("--out", help="directory for stand.json and a height plot")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    engine_option(p)
    p = add("diagram", cmd_diagram, "write the system diagrams of the station, the controller, "
            "the spine drive and the walking diagram (.dot, .svg)")
    p.add_argument("--out", default=str(DIAGRAMS_DIR))
    p = add("bench", cmd_bench, "benchmarks: cost ratios measured in one run",
            text=lambda r, a: json.dumps(r, indent=2))
    p.add_argument("--json", action="store_true")
    p.add_argument("--duration", type=positive_float, default=2.0, help="[s] simulated per timing")
    p.add_argument("--repeats", type=positive_int, default=3,
                   help="timings per figure (median)")
    p.add_argument("--walk-duration", type=positive_float, default=20.0,
                   help="[s] simulated per walking timing (the jobs walk 20 s)")
    p.add_argument("--no-learning", action="store_true",
                   help="skip the learning envs' and learners' figures")
    add("model", cmd_model, "regenerate models/tqbot/*.urdf from the scenario")
    p = add("walk", cmd_walk, "walk a gait on flat ground (no options: trot, replay, plots and "
            "metrics under out/walk)", text=lambda r, a: aligned(r, 20))
    p.add_argument("--gait", default="trot", help="a gait of the library (tqbot_drake/gaits)")
    p.add_argument("--duration", type=positive_float, default=20.0, help="[s]")
    p.add_argument("--spine", choices=("cables", "joints"), default=None)
    p.add_argument("--config", type=int, choices=(1, 2), default=None)
    p.add_argument("--html", help="save a self-contained Meshcat replay here")
    p.add_argument("--plot", help="directory for the plots")
    p.add_argument("--out", default="out/walk", help="the main job's output directory")
    p.add_argument("--json", action="store_true")
    p.add_argument("--terrain", choices=("flat", "rough"), default=None,
                   help="the ground (rough: a 12 m tile of ±5 cm blocks, SPEC §5)")
    p.add_argument("--seed", type=int, default=None, help="the rough terrain's seed")
    p.add_argument("--policy", help="a trained policy (its policy.pt or run folder) in the "
                   "loop; the gait is then the policy's")
    p.add_argument("--command", type=float, default=None, dest="speed_command",
                   help="[m/s] a spine policy's forward-speed command (default: mid-range; "
                   "outside the trained range refused)")
    p.add_argument("--allow-untrained-command", action="store_true",
                   help="run a --command outside the policy's trained range")
    engine_option(p)


__all__ = ["register", "cmd_walk", "cmd_stand", "cmd_diagram", "cmd_model", "cmd_bench"]

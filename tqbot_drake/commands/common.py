"""What the command modules share: option types, the scenario option, summaries.

Drake-free (`tqbot bridge` runs on the robot's computer, which has no pydrake): anything that
needs Drake is imported inside the command that uses it.
"""

import argparse
import math
import numbers
from pathlib import Path

import yaml

from tqbot_drake.errors import UserError

PRESETS_DIR = Path(__file__).resolve().parent.parent / "scenarios"


def number(kind, check, wanted):
    """An argparse type: `kind` (int or float, finite) satisfying `check`."""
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


positive_float = number(float, lambda v: v > 0, "a positive number")
positive_int = number(int, lambda v: v > 0, "a positive integer")
nonnegative_int = number(int, lambda v: v >= 0, "a non-negative integer")
finite_float = number(float, lambda v: True, "a number")


def scenario(args):
    """The `Scenario` of ``--scenario`` (a file or a preset name), or the defaults; with
    ``--engine`` its ``physics.engine`` set so."""
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.scenario import load_scenario
    s = load_scenario(args.scenario) if args.scenario else load_scenario()
    if getattr(args, "engine", None):
        s.physics.engine = args.engine
    return s


def study_scenario_file(args):
    """The scenario file a cell study's workers load: ``--scenario``'s, or with ``--engine`` a
    copy of it with ``physics.engine`` set, written beside the study's results
    (``OUT/scenario_ENGINE.yaml``), so the study records what it ran."""
    engine = getattr(args, "engine", None)
    if not engine:
        return args.scenario
    path = scenario_path(args)
    tree = {}
    if path is not None:
        if not Path(path).is_file():
            raise UserError(f"--scenario {args.scenario!r}: no such file or preset")
        tree = yaml.safe_load(Path(path).read_text()) or {}
        if not isinstance(tree, dict):
            raise UserError(f"--scenario {args.scenario!r} must hold a mapping")
    physics = tree.setdefault("physics", {})
    if not isinstance(physics, dict):
        raise UserError(f"--scenario {args.scenario!r}: physics must be a mapping")
    physics["engine"] = engine
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    target = out / f"scenario_{engine}.yaml"
    target.write_text(yaml.safe_dump(tree, sort_keys=False))
    return str(target)


def engine_option(p) -> None:
    """``--engine drake|mujoco``: the physics engine (default: the scenario's
    ``physics.engine``, drake unless it says otherwise)."""
    p.add_argument("--engine", choices=("drake", "mujoco"), default=None,
                   help="physics engine (default: the scenario's physics.engine, drake)")


def scenario_path(args):
    """The --scenario file for the Drake-free hardware commands (a preset name resolves to
    its file under tqbot_drake/scenarios)."""
    if not args.scenario:
        return None
    path = Path(args.scenario)
    preset = PRESETS_DIR / f"{args.scenario}.yaml"
    return preset if not path.exists() and preset.is_file() else path


def format_value(value, value_format: str = "", max_items: int = 8) -> str:
    """A result value as text: numbers with ``value_format``, a dict as ``key=value, …`` (nested
    in braces), a list of more than ``max_items`` as its length, first and last items; booleans,
    None and strings as they are (a format spec meant for numbers never meets them)."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return str(value)
    if isinstance(value, numbers.Real):
        return format(value, value_format)
    if isinstance(value, dict):
        inner = ", ".join(f"{k}={_nested(v, value_format, max_items)}" for k, v in value.items())
        return inner or "{}"
    if isinstance(value, (list, tuple)):
        items = [format_value(v, value_format, max_items) for v in value]
        if len(items) > max_items:
            return f"[{len(items)} items: {items[0]}, …, {items[-1]}]"
        return "[" + ", ".join(items) + "]"
    return str(value)


def _nested(value, value_format, max_items):
    text = format_value(value, value_format, max_items)
    return f"{{{text}}}" if isinstance(value, dict) else text


def aligned(summary: dict, key_width: int, value_format: str = "") -> str:
    """One aligned ``key: value`` line per entry (values through `format_value`)."""
    return "\n".join(f"{key:>{key_width}}: {format_value(value, value_format)}"
                      for key, value in summary.items())


def add_study_options(p, out: str, duration: float = 20.0) -> None:
    """A cell study's run length, where its cells run (tqbot_drake.cells), its
    output directory and --json."""
    p.add_argument("--duration", type=positive_float, default=duration, help="[s] per run")
    p.add_argument("--workers", type=positive_int, default=2,
                   help="parallel worker processes (local Ray: its CPUs)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="worker processes or one Ray task per cell")
    p.add_argument("--address", help="Ray cluster address (ray backend; default: a local Ray)")
    p.add_argument("--out", default=out)
    p.add_argument("--json", action="store_true")


def library_gaits(names) -> list[str]:
    """`names`, all of them gaits of the library (the whole library when None)."""
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.cpg import gait_names
    library = gait_names()
    unknown = sorted(set(names or ()) - set(library))
    if unknown:
        raise UserError(f"unknown gait(s) {unknown}; the library has {library}")
    return list(names) if names else library




class Outcome:
    """A command's result with an exit code other than 0 (e.g. `tqbot bridge` after a
    driver fault): `tqbot` prints the result as for any command, then exits with ``code``."""

    def __init__(self, result, code: int):
        self.result, self.code = result, code


__all__ = ["number", "positive_float", "positive_int", "nonnegative_int", "finite_float",
           "scenario", "scenario_path", "aligned", "format_value", "add_study_options",
           "library_gaits", "Outcome", "engine_option", "study_scenario_file"]


def flat_top_option(values) -> dict:
    """``--flat-top knee=3 --flat-top hip.LF=1.5`` → {"knee": 3.0, "hip": {"LF": 1.5}}
    (`Gait.with_flat_top`), checked."""
    out = {}
    for text in values or ():
        where, sep, value = text.partition("=")
        joint, _, leg = where.partition(".")
        try:
            k = float(value)
        except ValueError:
            k = None
        if not sep or k is None:
            raise UserError(f"--flat-top {text!r}: give JOINT=K or JOINT.LEG=K (e.g. knee=3, "
                            f"knee.LR=2.5)")
        if leg:
            out.setdefault(joint, {})
            if not isinstance(out[joint], dict):
                raise UserError(f"--flat-top {text!r}: {joint} is already given for every leg")
            out[joint][leg] = k
        else:
            out[joint] = k
    if out:
        # Deferred: pydrake (the CPG module's systems; not on the robot's computer).
        from tqbot_drake.cpg import load_gait
        load_gait("trot").with_flat_top(out, "--flat-top")  # refuses joints, legs, k < 0
    return out


def add_flat_top_option(p, what: str) -> None:
    """``--flat-top JOINT=K`` (repeatable; `flat_top_option` reads it)."""
    p.add_argument("--flat-top", action="append", metavar="JOINT=K",
                   help=f"walk the gait with this joint's waveform flat-topped, sharpness K "
                   f"(e.g. knee=3 or knee.LR=2.5; repeatable; tqbot_drake.cpg): {what}")

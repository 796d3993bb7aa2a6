"""The `tqbot` command line: simulate, control and learn TQbot's gaits.

This module only gathers the commands. Each family lives in `tqbot_drake.commands` with its
options declared beside its implementation (``register(add)``); here every command's result
is printed once — as one JSON object with ``--json``, else as the command's text — and every
user error becomes one ``tqbot: error: …`` line with exit status 2.
"""

import os

# Before numpy loads its BLAS: the simulation's linear algebra is 3×3 to 28×28, where BLAS
# threads only spin and take the second core from the simulation (walking at 1 ms, three
# paired runs: 2 to 9 % faster single-threaded). A value the user set is kept.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402

# Drake-free imports only at module level: `tqbot bridge` runs on the robot, without pydrake.
from tqbot_drake.allocator import reexec_with_mimalloc  # noqa: E402
from tqbot_drake.commands import (  # noqa: E402
    benches,
    jobs,
    learning,
    learning_studies,
    robot,
    studies,
)
from tqbot_drake.commands.common import Outcome, aligned  # noqa: E402
from tqbot_drake.errors import ScenarioError, UserError  # noqa: E402

COMMAND_MODULES = (jobs, learning, learning_studies, studies, benches, robot)  # --help order

# Top-level modules of the `[rl]` extras: without them `train`, `evaluate` and `--policy` say
# how to install them instead of a traceback.
_LEARNING_MODULES = ("torch", "gymnasium", "rsl_rl", "tensordict", "tensorboard", "ray", "cma")


class _Parser(argparse.ArgumentParser):
    """argparse, with its errors as the one ``tqbot: error: …`` line every user error gets."""

    def error(self, message):
        command = self.prog.removeprefix("tqbot").strip()
        print(f"tqbot: error: {command + ': ' if command else ''}{message}", file=sys.stderr)
        sys.exit(2)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="tqbot", description="Simulate, control and learn the gaits of "
                     "TQbot, a cable-spined quadruped, in Drake.")
    sub = parser.add_subparsers(dest="command", required=True)

    def add(name, func, help_text, text=None):
        """A subcommand: ``func(args)`` returns its result (a dict, printed here), an exit
        status (it printed for itself) or an `Outcome`; ``text(result, args)`` renders the
        result without ``--json`` (default: aligned ``key: value`` lines)."""
        # argparse %-formats a help string but not a description.
        p = sub.add_parser(name, help=help_text, description=help_text.replace("%%", "%"))
        p.add_argument("--scenario", help="scenario YAML layered over the defaults")
        p.set_defaults(func=func, text=text)
        return p

    for module in COMMAND_MODULES:
        module.register(add)
    return parser


def render_text(result, args) -> str:
    """A command's result as it prints without ``--json``: its ``text`` function, else aligned
    ``key: value`` lines."""
    return args.text(result, args) if args.text is not None else aligned(result, 18)


def _print_result(result, args) -> None:
    if getattr(args, "json", False):
        print(json.dumps(result))
    else:
        print(render_text(result, args))


def main(argv=None) -> int:
    """The `tqbot` command. Run as a program (argv None), it first re-executes itself on
    mimalloc (`tqbot_drake.allocator`); called with an argv list, it runs in this process."""
    if argv is None:
        try:
            reexec_with_mimalloc()
        except ValueError as e:
            print(f"tqbot: {e}", file=sys.stderr)
            return 2
    args = build_parser().parse_args(argv)
    try:
        try:
            result = args.func(args)
        except ModuleNotFoundError as e:
            if e.name not in _LEARNING_MODULES:
                raise
            # Deferred: gymnasium (the optional [rl] extras); pydrake (not on the robot's computer).
            from tqbot_drake.rl import INSTALL_HINT
            raise UserError(f"{INSTALL_HINT} (no module {e.name!r})") from e
    except ScenarioError as e:
        print(f"tqbot: scenario error: {e}", file=sys.stderr)
        return 2
    except (UserError, FileNotFoundError, FileExistsError) as e:
        print(f"tqbot: error: {e}", file=sys.stderr)
        return 2
    if isinstance(result, int):
        return result
    code = 0
    if isinstance(result, Outcome):
        result, code = result.result, result.code
    _print_result(result, args)
    return code


if __name__ == "__main__":
    sys.exit(main())

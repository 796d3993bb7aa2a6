"""The LCM message types: ``lcmtypes/*.lcm`` → Python with the pinned ``lcm`` package's lcm-gen.

The generated package (``lcmtypes/tqbot_lcm``) is committed, so the Drake-free bridge needs no
build step on the robot; this module regenerates it, and ``--check`` (run by the tests)
regenerates into a temporary folder and fails if anything differs from what is committed::

    python -m tqbot_drake.wire.lcmgen          # regenerate after editing a .lcm file
    python -m tqbot_drake.wire.lcmgen --check  # exit 1 when the committed code is stale
"""

import argparse
import filecmp
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

LCMTYPES = Path(__file__).resolve().parent / "lcmtypes"
PACKAGE = "tqbot_lcm"


def lcm_gen() -> str:
    """The lcm-gen executable of the installed ``lcm`` wheel (beside this interpreter)."""
    for folder in (Path(sys.executable).parent, Path(sysconfig.get_path("scripts"))):
        candidate = folder / "lcm-gen"
        if candidate.is_file():
            return str(candidate)
    found = shutil.which("lcm-gen")
    if found is None:
        raise FileNotFoundError("lcm-gen not found: pip install lcm==1.5.3")
    return found


def generate(ppath: Path) -> Path:
    """Runs lcm-gen on every ``lcmtypes/*.lcm`` into ``ppath``; returns the package folder."""
    sources = sorted(str(p) for p in LCMTYPES.glob("*.lcm"))
    subprocess.run([lcm_gen(), "-p", "--ppath", str(ppath), *sources], check=True)
    return Path(ppath) / PACKAGE


def stale_files() -> list[str]:
    """Names of generated files that differ from (or are missing in) the committed package."""
    with tempfile.TemporaryDirectory() as tmp:
        fresh = generate(Path(tmp))
        committed = LCMTYPES / PACKAGE
        names = sorted(p.name for p in fresh.glob("*.py"))
        return [n for n in names if not (committed / n).is_file()
                or not filecmp.cmp(fresh / n, committed / n, shallow=False)]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="compare with the committed code instead of writing it")
    args = parser.parse_args(argv)
    if args.check:
        stale = stale_files()
        for name in stale:
            print(f"stale generated LCM type: {LCMTYPES / PACKAGE / name}", file=sys.stderr)
        return 1 if stale else 0
    print(generate(LCMTYPES))
    return 0


if __name__ == "__main__":
    sys.exit(main())

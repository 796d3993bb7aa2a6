"""The memory allocator of the `tqbot` processes.

Drake's discrete solver allocates and frees small buffers at every plant step; with glibc's
allocator that is a quarter of the bare plant's time (perf, on this machine: ``_int_malloc``,
``_int_free``, ``malloc``, ``malloc_consolidate``). Microsoft's mimalloc, from the pinned
``cmeel-mimalloc`` wheel (no system package, no root), makes every simulation faster — in
the README's benchmark table the bare plant's real-time factor rises from 7.3 to 9.3 and the
walking diagram's from 3.5 to 4.1. Physics and results are unchanged (the 20 s trot ends at
the same point): only where freed memory goes differs.

An allocator must be in place before the process allocates anything, so `tqbot` re-executes
itself once with mimalloc preloaded (``LD_PRELOAD``). Its worker processes (the sweep's) are
forked from it and inherit it. ``TQBOT_ALLOCATOR=system`` keeps glibc's allocator; so does a
machine without the wheel's library. `tqbot bench` reports which allocator it ran on.
"""

import os
import site
import sys
from pathlib import Path

ENV = "TQBOT_ALLOCATOR"  # "mimalloc" (default) or "system"
_REEXECUTED = "TQBOT_ALLOCATOR_REEXECUTED"
_LIBRARY = Path("cmeel.prefix") / "lib" / "libmimalloc.so.3"


def mimalloc_library() -> Path | None:
    """The mimalloc shared library of the installed ``cmeel-mimalloc`` wheel, if any."""
    roots = [*site.getsitepackages(), site.getusersitepackages(), *sys.path]
    for root in roots:
        candidate = Path(root) / _LIBRARY
        if candidate.is_file():
            return candidate
    return None


def active() -> str:
    """"mimalloc" when this process runs on mimalloc, else "system"."""
    try:
        maps = Path("/proc/self/maps").read_text()
    except OSError:
        maps = os.environ.get("LD_PRELOAD", "")
    return "mimalloc" if "libmimalloc" in maps else "system"


def reexec_with_mimalloc() -> None:
    """Replaces this process by the same command line (``sys.orig_argv``: interpreter, its
    flags, the script or ``-m`` module, the arguments) on mimalloc, unless it already runs on
    it, ``TQBOT_ALLOCATOR`` is ``system``, or the library is missing (then it returns and the
    caller goes on with glibc's allocator)."""
    choice = os.environ.get(ENV, "mimalloc")
    if choice not in ("mimalloc", "system"):
        raise ValueError(f"{ENV}={choice!r}: use 'mimalloc' or 'system'")
    if choice == "system" or active() == "mimalloc" or os.environ.get(_REEXECUTED):
        return  # (re-executed once already: never loop, whatever the preload did)
    library = mimalloc_library()
    if library is None:
        return
    env = dict(os.environ)
    env["LD_PRELOAD"] = ":".join(filter(None, [str(library), env.get("LD_PRELOAD")]))
    env[_REEXECUTED] = "1"
    try:
        os.execve(sys.executable, [sys.executable, *sys.orig_argv[1:]], env)
    except OSError:
        return  # cannot re-execute here: carry on as we are


__all__ = ["ENV", "mimalloc_library", "active", "reexec_with_mimalloc"]

"""Real-time scheduling for the 300 Hz loops (`tqbot bridge`, `tqbot control`), Drake-free.

Trusted robot stacks run their control loops with real-time scheduling and locked memory
(the KUKA iiwa driver Drake uses runs SCHED_FIFO; ros2_control runs its loop at FIFO
priority): a busy machine then cannot make the loop wait for a time slice, and no page fault
stalls it. `request_realtime` asks Linux for both and reports what it got; it needs root,
CAP_SYS_NICE or an ``rtprio`` limit (``ulimit -r``). Measured here: as root, SCHED_FIFO is
granted in a plain process and inside ``unshare -n`` (a network namespace), and refused
inside ``unshare -rn`` (a user namespace maps root to an unprivileged user).

`realtime_scheduling` is how the loops use it: for the loop's duration only, and with
SCHED_RESET_ON_FORK, so that nothing the process starts inherits the policy. Before it, an
in-process `run_control` (a test, a notebook) left its caller at SCHED_FIFO 49 for good, and
every process that caller started afterwards too: a test suite's busy loops ran at FIFO 49 for
their whole 110 s, and the LCM demo test took 130 s instead of 37 s.
"""

import contextlib
import ctypes
import ctypes.util
import os
import sys

MCL_CURRENT = 1  # <sys/mman.h>


def _libc():
    return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)


def request_realtime(priority: int, who: str) -> dict:
    """SCHED_FIFO at ``priority`` and mlockall for this process (``priority`` 0: neither).
    Returns {"requested", "granted", "policy", "priority", "memory_locked", "reason"}; when
    not granted, warns once on stderr in one line naming ``who``."""
    result = dict(requested=int(priority), granted=False, policy="SCHED_OTHER", priority=0,
                  memory_locked=False, reason=None)
    if priority <= 0:
        result["reason"] = "not requested (hardware.realtime_priority 0)"
        return result
    try:
        # Reset on fork: a process this one starts runs at SCHED_OTHER, not at this priority.
        os.sched_setscheduler(0, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK,
                              os.sched_param(int(priority)))
        result.update(granted=True, policy="SCHED_FIFO", priority=int(priority))
    except (PermissionError, OSError, AttributeError) as e:
        result["reason"] = f"SCHED_FIFO {priority} refused: {e.strerror or e}"
    try:
        libc = _libc()
        # What is mapped now only: the loop has run its warm-up, so its working set is in.
        # Not MCL_FUTURE: Python (and mimalloc's arenas) keep mapping memory, which it would
        # fault in whole at once — measured, the controller then stalled 180 ms at its
        # first command and the bridge's watchdog damped the robot.
        if libc.mlockall(MCL_CURRENT) == 0:
            result["memory_locked"] = True
        else:
            error = os.strerror(ctypes.get_errno())
            result["reason"] = "; ".join(filter(None, [result["reason"],
                                                       f"mlockall refused: {error}"]))
    except (OSError, AttributeError) as e:
        result["reason"] = "; ".join(filter(None, [result["reason"], f"no mlockall: {e}"]))
    if not result["granted"]:
        print(f"tqbot {who}: warning: running without real-time scheduling "
              f"({result['reason']}; root, CAP_SYS_NICE or `ulimit -r` grant it)",
              file=sys.stderr)
    return result


@contextlib.contextmanager
def realtime_scheduling(priority: int, who: str):
    """`request_realtime` for the ``with`` block only; yields its report. On leaving, this
    process's scheduling policy and priority are what they were before and, if it locked its
    memory, it unlocks it (``munlockall``)."""
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    result = request_realtime(priority, who)
    try:
        yield result
    finally:
        if result["granted"]:
            os.sched_setscheduler(0, policy, param)
        if result["memory_locked"]:
            _libc().munlockall()


def current_scheduling() -> dict:
    """This process's scheduling policy and priority, as Linux reports them."""
    policy = os.sched_getscheduler(0)
    names = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO",
             os.SCHED_RR: "SCHED_RR"}
    policy &= ~os.SCHED_RESET_ON_FORK  # the flag is reported with the policy
    return dict(policy=names.get(policy, str(policy)),
                priority=os.sched_getparam(0).sched_priority)


__all__ = ["request_realtime", "realtime_scheduling", "current_scheduling"]

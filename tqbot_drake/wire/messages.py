"""numpy ⇄ LCM message helpers for the command and status types (Drake-free).

Arrays are in actuator order (`tqbot_drake.wire.config`), output side.
"""

import contextlib
import gc
import secrets

import numpy as np

from tqbot_drake.wire.config import NUM_MOTORS
from tqbot_drake.wire.lcmtypes.tqbot_lcm import tqbot_command_t, tqbot_status_t

COMMAND_FIELDS = ("q", "dq", "kp", "kd", "tau_ff")  # the blocks of the 80-vector command
MODE_NAMES = {tqbot_status_t.MODE_HOLD: "hold", tqbot_status_t.MODE_RUN: "run",
              tqbot_status_t.MODE_DAMPING: "damping", tqbot_status_t.MODE_PASSIVE: "passive",
              tqbot_status_t.MODE_ESTOP: "estop"}
REJECTION_KINDS = ("decode", "size", "nonfinite", "order", "early", "future", "mode",
                   "controller")


def new_controller_id() -> int:
    """A fresh nonzero 62-bit id for one controller run (the bridge follows one at a time)."""
    return secrets.randbits(62) + 1


def make_command(utime: int, sequence: int, command80=None, mode: int = tqbot_command_t.MODE_RUN,
                 controller_id: int = 1) -> tqbot_command_t:
    """A command message from the stations' 80-vector [q | dq | kp | kd | τ_ff] (zeros when
    None, e.g. for a MODE_DAMP or MODE_REARM message), sent by ``controller_id``."""
    msg = tqbot_command_t()
    msg.utime, msg.sequence, msg.mode = int(utime), int(sequence), int(mode)
    msg.controller_id = int(controller_id)
    msg.num_motors = NUM_MOTORS
    blocks = np.zeros((5, NUM_MOTORS)) if command80 is None else \
        np.asarray(command80, dtype=float).reshape(5, NUM_MOTORS)
    for name, row in zip(COMMAND_FIELDS, blocks):
        setattr(msg, name, row.tolist())
    return msg


def command_blocks(msg: tqbot_command_t) -> np.ndarray:
    """(5, num_motors) rows q, dq, kp, kd, τ_ff (raises ValueError on ragged fields)."""
    rows = [np.asarray(getattr(msg, name), dtype=float) for name in COMMAND_FIELDS]
    if any(r.shape != (msg.num_motors,) for r in rows):
        raise ValueError("command fields of unequal length")
    return np.stack(rows)


def status_measured_joint_state(msg: tqbot_status_t) -> np.ndarray:
    """The stations' 48-vector [q | dq | τ] from a status."""
    return np.concatenate([msg.q, msg.dq, msg.tau_est]).astype(float)


@contextlib.contextmanager
def no_gc_pauses():
    """No garbage-collector pauses inside (a full collection can outlast the bridge's hold
    window): what was allocated before is collected once and frozen out of later
    collections, and automatic collection is off until the block ends. For the 300 Hz loops
    of the bridge and `tqbot control`."""
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.enable()


__all__ = ["no_gc_pauses", "make_command", "new_controller_id", "command_blocks",
           "status_measured_joint_state",
           "MODE_NAMES", "REJECTION_KINDS", "COMMAND_FIELDS", "tqbot_command_t", "tqbot_status_t"]

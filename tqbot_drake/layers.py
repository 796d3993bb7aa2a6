"""The package's layers, bottom to top: each module imports only from its own layer (without
a cycle) and the layers beneath it. `tests/test_layers.py` parses every import (function-local
ones included) and holds the package to this; the README's layout section lists the same
layers in the same order.

Patterns are module paths under ``tqbot_drake`` (``*`` matches the rest of a dotted name).
Every sub-package is one layer's folder (``wire/``, ``rl/``, ``hardware/``, ``experiments/``,
``commands/``): it is named by its wildcard alone, never module by module, so a module placed in
another layer's folder fails the layer test instead of being listed as an exception. The flat
top-level modules are the foundation, robot, controller and walking layers' (and the command
line's), each named.
"""

from fnmatch import fnmatchcase

LAYERS = (
    # Drake-free pieces everything may use: errors, atomic files, the allocator switch, the
    # walking metrics, the cell runner, and `wire/`: the robot's wire format (the hardware
    # configuration, the LCM types and their packing, the A1 protocol and its emulator), what
    # the robot's computer and the desktop share.
    ("foundation", ("", "errors", "atomic", "allocator", "metrics", "cells", "wire", "wire.*")),
    # The robot and its physics: the scenario tree, the model, kinematics, actuators, IMU,
    # cables, statics, terrain, and the station (simulated, or the robot behind LCM).
    ("robot", ("scenario", "model", "leg_kinematics", "actuators", "imu", "cables",
               "spine_statics", "terrain", "cable_visual", "station", "stand",
               "hardware_station", "mujoco_model", "mujoco_station", "foot_contact")),
    # The controller: CPG, its internal feedback, the spine drive.
    ("controller", ("cpg", "controller", "spine_drive")),
    # Walking composes station and controller with an optional feedback system handed to it.
    ("walking", ("walking", "figures", "fast_loop")),
    # Learning: tasks, envs, the policy LeafSystem and its file, the learners.
    ("learning", ("rl", "rl.*")),
    # What runs on top: the robot over LCM, the studies.
    ("applications", ("hardware", "hardware.*", "experiments", "experiments.*")),
    # The command line and the benchmarks.
    ("commands", ("bench", "commands", "commands.*", "cli", "layers")),
)


def layer_of(module: str) -> int:
    """The index in `LAYERS` of a module (its name under ``tqbot_drake``, e.g. ``rl.env``);
    the first matching pattern wins, specific ones before the sub-package wildcards."""
    for exact in (True, False):
        for index, (_, patterns) in enumerate(LAYERS):
            for pattern in patterns:
                if ("*" in pattern) != (not exact):
                    continue
                if fnmatchcase(module, pattern):
                    return index
    raise KeyError(f"tqbot_drake.{module} is in no layer of tqbot_drake.layers.LAYERS")


__all__ = ["LAYERS", "layer_of"]

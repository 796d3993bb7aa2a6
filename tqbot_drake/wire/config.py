"""The hardware section of the scenario: the LCM bus, the bridge's safety limits, the motor buses.

Drake-free (plain dataclasses and PyYAML) because the on-robot bridge reads it without pydrake;
the simulation side sees the same dataclass as ``Scenario.hardware``. `load_hardware_config`
reads the ``hardware:`` section of a scenario file (other sections are ignored here), layered
over these defaults, and refuses unknown keys and impossible values with a `ScenarioError`
naming the field, e.g. ``hardware.tilt_limit``.

The actuator order is the model's (`tqbot_drake.model.ACTUATED_JOINTS`): 12 leg joints
leg-major (LF, LR, RF, RR; shoulder, hip, knee), then the 4 winches.
"""

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from tqbot_drake.errors import ScenarioError

NUM_MOTORS = 16
LEG_MOTORS = 12

# Joint limits of the model (scenario.robot.leg; a test checks they agree): shoulder ±90°
# (thesis), hip ±180° ("full rotation", thesis), knee −160°…80° (assumed, the 240° range of the
# thesis). Winch drums: ±3 rad (assumed: the ±20° closure workspace needs at most 2.4 rad,
# measured with the statics at 0.35 rad on each axis, both configurations).
_LEG_LOWER = [-math.radians(90), -math.pi, math.radians(-160)]
_LEG_UPPER = [math.radians(90), math.pi, math.radians(80)]


def _per_motor(leg, winch):
    return field(default_factory=lambda: [leg] * LEG_MOTORS + [winch] * (NUM_MOTORS - LEG_MOTORS))


@dataclass
class MotorChain:
    """One RS-485 bus: a serial port and the A1 motor ids on it (at most 3, vendor limit),
    each id's actuator index in actuator order."""

    port: str = ""
    ids: list[int] = field(default_factory=list)        # motor ids 0..14 on this chain
    actuators: list[int] = field(default_factory=list)  # the actuator index of each id


def _default_chains():
    # (assumed) one chain per leg (ids 0, 1, 2 = shoulder, hip, knee) and two chains of two
    # winches, /dev/ttyUSB0..5 in that order.
    chains = [MotorChain(f"/dev/ttyUSB{leg}", [0, 1, 2], [3 * leg, 3 * leg + 1, 3 * leg + 2])
              for leg in range(4)]
    chains += [MotorChain("/dev/ttyUSB4", [0, 1], [12, 13]),
               MotorChain("/dev/ttyUSB5", [0, 1], [14, 15])]
    return chains


@dataclass
class HardwareConfig:
    """Everything the LCM interface and the bridge need (each figure thesis or assumed)."""

    # LCM: a UDP multicast bus with TTL 0 (never leaves the robot's computer; assumed).
    lcm_url: str = "udpm://239.255.76.67:7667?ttl=0"
    command_channel: str = "TQBOT_COMMAND"
    status_channel: str = "TQBOT_STATUS"
    control_rate_hz: float = 300.0  # (thesis) status and command rate
    # Clamps applied to every command (output side).
    joint_lower: list[float] = field(default_factory=lambda: [*_LEG_LOWER * 4, *[-3.0] * 4])
    joint_upper: list[float] = field(default_factory=lambda: [*_LEG_UPPER * 4, *[3.0] * 4])
    effort_limit: float = 33.5      # [N·m] |τ_ff| and the motor's saturation (thesis)
    speed_limit: float = 21.0       # [rad/s] |dq| (thesis)
    # Gain bounds, legs / winches (assumed; the controller uses 150 / 20 and 4.5 / 0.5).
    kp_max: list[float] = _per_motor(250.0, 50.0)  # [N·m/rad]
    kd_max: list[float] = _per_motor(10.0, 3.0)    # [N·m·s/rad]
    # [rad/s] winch drum rate: the spine's 1 rad/s limit (thesis) through the statics' winch
    # Jacobian at the straight spine, the largest single-axis entry (5.9 rad/s per rad/s in
    # yaw, both configurations; measured, tests recompute it). Limits the winch targets' rate.
    winch_rate_limit: float = 6.0
    # Safety behaviours.
    hold_kp: float = 20.0    # [N·m/rad] holding the measured pose until the first command
    hold_kd: float = 0.5     # [N·m·s/rad] (walk-these-ways' figures)
    damping_kd: float = 2.0  # [N·m·s/rad] watchdog / e-stop damping, kp 0 (assumed, 1-3 usual)
    # The watchdog's hold window [s]: a command may come this late after the last one and is
    # still applied (the last one is held meanwhile); with none for this long, damping. A
    # dead controller is damped after hold_window_s + one period. 40 ms = 12 periods: the
    # longest command gap measured over 5 s two-process trots (`tqbot lcm-demo --json`,
    # docs/robot.md) was 13 ms quiet and 24-28 ms beside a busy loop on each core, on a host
    # whose sim bridge managed only 140-240 periods a second; a hiccup of that size must not
    # stop the robot, a dead controller must (at 1 m/s the robot travels 4 cm meanwhile).
    hold_window_s: float = 0.04
    late_after_periods: float = 1.5  # a command this long after the last one counts as late
    # Real-time scheduling for `tqbot bridge` (the controller runs one below): SCHED_FIFO at
    # this priority and locked memory, where permitted (root, CAP_SYS_NICE, an rtprio
    # limit); 0 asks for neither. (assumed: ros2_control's default FIFO priority is 50.)
    realtime_priority: int = 50
    passive_after_s: float = 1.0  # [s] of damping without a command → the motors' brake mode
    tilt_limit: float = 1.0  # [rad] |roll| or |pitch| of the middle segment → e-stop (MIT)
    # Calibration: joint angle = direction · (motor output angle − zero_offset) (assumed:
    # identity until measured on the robot).
    direction: list[float] = field(default_factory=lambda: [1.0] * NUM_MOTORS)
    zero_offset: list[float] = field(default_factory=lambda: [0.0] * NUM_MOTORS)
    # The A1 motors' buses.
    gear_ratio: float = 9.1   # (thesis)
    baud_rate: int = 4_800_000
    chains: list[MotorChain] = field(default_factory=_default_chains)
    reply_timeout_s: float = 0.002  # [s] per motor reply (assumed)


def _check_tree(schema, node, path):
    if not isinstance(node, dict):
        raise ScenarioError(f"{path} must be a mapping, got {node!r}")
    names = {f.name: f for f in dataclasses.fields(schema)}
    for key in node:
        if key not in names:
            raise ScenarioError(f"{path}.{key}: unknown key (known: {', '.join(names)})")


def _from_dict(data: dict, path: str = "hardware") -> HardwareConfig:
    _check_tree(HardwareConfig, data, path)
    config = HardwareConfig()
    for key, value in data.items():
        if key == "chains":
            if not isinstance(value, list):
                raise ScenarioError(f"{path}.chains must be a list")
            chains = []
            for i, chain in enumerate(value):
                _check_tree(MotorChain, chain, f"{path}.chains[{i}]")
                chains.append(MotorChain(**chain))
            value = chains
        setattr(config, key, value)
    return validate_hardware_config(config)


def validate_hardware_config(config: HardwareConfig) -> HardwareConfig:
    """Refuses impossible values with a ScenarioError naming the field; returns config."""
    def number(name, value, positive=True):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(value):
            raise ScenarioError(f"hardware.{name} = {value!r} must be a finite number")
        if positive and value <= 0:
            raise ScenarioError(f"hardware.{name} = {value!r} must be positive")
    for name in ("control_rate_hz", "effort_limit", "speed_limit", "winch_rate_limit",
                 "damping_kd", "passive_after_s", "tilt_limit", "gear_ratio", "baud_rate",
                 "reply_timeout_s", "hold_window_s", "late_after_periods"):
        number(name, getattr(config, name))
    for name in ("hold_kp", "hold_kd"):
        number(name, getattr(config, name), positive=False)
    if config.hold_window_s < 1.0 / config.control_rate_hz:
        raise ScenarioError(f"hardware.hold_window_s = {config.hold_window_s} is shorter than "
                            f"one control period ({1.0 / config.control_rate_hz:.4f} s)")
    rt = config.realtime_priority
    if isinstance(rt, bool) or not isinstance(rt, int) or not 0 <= rt <= 99:
        raise ScenarioError(f"hardware.realtime_priority = {rt!r} must be an integer 0..99 "
                            "(SCHED_FIFO's range; 0: no real-time scheduling)")
    for name in ("joint_lower", "joint_upper", "kp_max", "kd_max", "direction", "zero_offset"):
        values = getattr(config, name)
        if not isinstance(values, list) or len(values) != NUM_MOTORS:
            raise ScenarioError(f"hardware.{name} must list {NUM_MOTORS} numbers, got {values!r}")
        for i, v in enumerate(values):
            number(f"{name}[{i}]", v, positive=name in ("kp_max", "kd_max"))
    for i, (low, high) in enumerate(zip(config.joint_lower, config.joint_upper)):
        if not low < high:
            raise ScenarioError(f"hardware.joint_lower[{i}] = {low} must be below "
                                f"hardware.joint_upper[{i}] = {high}")
    for i, d in enumerate(config.direction):
        if d not in (1, -1):
            raise ScenarioError(f"hardware.direction[{i}] = {d!r} must be 1 or -1")
    seen = set()
    for i, chain in enumerate(config.chains):
        where = f"hardware.chains[{i}]"
        if len(chain.ids) != len(chain.actuators) or not 1 <= len(chain.ids) <= 3:
            raise ScenarioError(f"{where}: give 1 to 3 ids and as many actuators (A1 chains "
                                f"hold at most 3 motors), got {chain.ids} / {chain.actuators}")
        if len(set(chain.ids)) != len(chain.ids) or not all(
                isinstance(m, int) and 0 <= m <= 14 for m in chain.ids):
            raise ScenarioError(f"{where}.ids = {chain.ids}: distinct integers 0..14")
        for a in chain.actuators:
            if not isinstance(a, int) or not 0 <= a < NUM_MOTORS or a in seen:
                raise ScenarioError(f"{where}.actuators: {a!r} is not a free actuator index")
            seen.add(a)
    if config.chains and len(seen) != NUM_MOTORS:
        missing = sorted(set(range(NUM_MOTORS)) - seen)
        raise ScenarioError(f"hardware.chains leave actuators {missing} without a motor")
    return config


def load_hardware_config(filename: str | Path | None = None, *,
                         data: str | None = None) -> HardwareConfig:
    """The ``hardware:`` section of a scenario file (or YAML text) over the defaults."""
    if filename is not None:
        path = Path(filename)
        if not path.is_file():
            raise ScenarioError(f"scenario file {str(path)!r} does not exist")
        data = path.read_text()
    if data is None:
        return HardwareConfig()
    try:
        tree = yaml.safe_load(data) or {}
    except yaml.YAMLError as e:
        raise ScenarioError(f"the scenario is not valid YAML: {e}") from None
    if not isinstance(tree, dict):
        raise ScenarioError("the scenario must be a mapping")
    return _from_dict(tree.get("hardware") or {})


__all__ = ["HardwareConfig", "MotorChain", "load_hardware_config", "validate_hardware_config",
           "NUM_MOTORS", "LEG_MOTORS"]

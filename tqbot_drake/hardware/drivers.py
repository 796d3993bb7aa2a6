"""The bridge's motor drivers: one interface, the real A1 buses or a simulated robot.

A driver has ``read()`` (the state without actuating: the first status), ``exchange(command)``
(send one period's `MotorCommand`, return the `RobotState` it produced), ``time_us()`` (the
robot's clock), ``has_imu``, ``has_feet`` and ``close()``. This module is Drake-free; the
``sim`` driver lives in `tqbot_drake.hardware.sim_driver` (it runs the Drake station), and
`tqbot_drake.hardware.bridge` picks one (`make_driver`).
"""

import array
import dataclasses
import fcntl
import time

import numpy as np

from tqbot_drake.errors import UserError
from tqbot_drake.hardware.safety import PASSIVE, MotorCommand
from tqbot_drake.wire import a1_protocol as proto
from tqbot_drake.wire.config import NUM_MOTORS, HardwareConfig


class DriverError(UserError):
    """A driver that cannot reach its motors (no port, no reply, a bad packet)."""


@dataclasses.dataclass
class RobotState:
    """One period's measurements, output side, actuator order."""

    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    temperature: np.ndarray
    error: np.ndarray
    quaternion: np.ndarray | None = None  # IMU, None without one
    angular_velocity: np.ndarray | None = None
    acceleration: np.ndarray | None = None
    foot_contact: np.ndarray | None = None  # (4) bool, legs LF, LR, RF, RR; None without sensors


# termios2 (asm-generic/ioctls.h): TCGETS2 reads the line's actual speeds (c_ispeed, c_ospeed
# at int offsets 9 and 10 of struct termios2), which a custom (BOTHER) rate such as the A1's
# 4.8 Mbit/s lives in; the classic termios speed field cannot hold it.
_TCGETS2 = 0x802C542A
_TERMIOS2_OSPEED = 10


def configure_port(port, requested_rate: int) -> dict:
    """Asks a motor chain's serial port for low-latency mode and reads back what it granted.

    The vendor's own set-up sets the port's ``ASYNC_LOW_LATENCY`` flag: a USB–RS-485 adapter's
    default latency timer (16 ms on FTDI chips) otherwise holds each reply far beyond the 3.3 ms
    period. pyserial's ``set_low_latency_mode`` sets it where the driver allows; a port that
    refuses it (a pty, an adapter without the ioctl) is reported, not fatal.

    Returns {port, rate_requested, rate_granted (None where unreadable), low_latency (bool),
    low_latency_error (None, or why not)}.
    """
    name = getattr(port, "port", None) or getattr(port, "name", "?")
    report = dict(port=str(name), rate_requested=int(requested_rate), rate_granted=None,
                  low_latency=False, low_latency_error=None)
    setter = getattr(port, "set_low_latency_mode", None)
    if setter is None:
        report["low_latency_error"] = "the port has no low-latency mode (not a serial port)"
    else:
        try:
            setter(True)
            report["low_latency"] = True
        except (ValueError, OSError, NotImplementedError) as e:
            report["low_latency_error"] = str(e)
    fd = getattr(port, "fd", None)
    if isinstance(fd, int):
        buf = array.array("i", [0] * 64)
        try:
            fcntl.ioctl(fd, _TCGETS2, buf)
            report["rate_granted"] = int(buf[_TERMIOS2_OSPEED])
        except OSError:
            report["rate_granted"] = getattr(port, "baudrate", None)
    return report


def port_warnings(reports) -> list[str]:
    """One line per motor chain whose port did not grant low latency or the requested rate."""
    lines = []
    for r in reports:
        problems = []
        if not r["low_latency"]:
            problems.append(f"no low-latency mode ({r['low_latency_error']})")
        if r["rate_granted"] is not None and r["rate_granted"] != r["rate_requested"]:
            problems.append(f"rate {r['rate_granted']} bit/s, not {r['rate_requested']}")
        if problems:
            lines.append(f"motor chain {r['port']}: " + "; ".join(problems))
    return lines


class A1Driver:
    """The 16 A1 motors on their RS-485 chains (``hardware.chains``), one serial port each.

    Per period each motor gets one command packet and answers with one reply; a missing or
    corrupt reply is retried once, then the driver raises `DriverError` (the bridge then
    stops). Calibration (``direction``, ``zero_offset``) maps joint angles to motor angles.
    The HFI-A9 IMU is not read here (its protocol is not in SPEC): ``has_imu`` is False and the
    tilt e-stop is then unavailable, which the bridge says at start-up. Nor are the feet's
    force sensors (how they are read is not in SPEC either): ``has_feet`` is False, every
    status says ``feet_valid`` false, and a policy that reads the feet's contacts refuses to
    run against it (`tqbot_drake.hardware.control`).

    Each port is opened at ``hardware.baud_rate`` and asked for low-latency mode
    (`configure_port`); what it granted is in ``ports`` and the bridge's summary (``driver``),
    and the bridge warns once per port that refused (`port_warnings`).
    """

    has_imu = False
    has_feet = False
    realtime_by_default = True  # serial I/O: the loop sleeps in every period

    def __init__(self, config: HardwareConfig, serial_factory=None):
        self.config = config
        self._start = time.monotonic()
        if serial_factory is None:
            try:
                # Deferred: serial (only the A1 buses need it).
                import serial
            except ModuleNotFoundError as e:
                raise DriverError("the a1 driver needs pyserial (pip install pyserial)") from e

            def serial_factory(port):
                return serial.Serial(port, config.baud_rate, timeout=config.reply_timeout_s)
        self._ports = []
        self.ports = []  # configure_port's report per chain
        for chain in config.chains:
            try:
                port = serial_factory(chain.port)
            except OSError as e:
                raise DriverError(f"cannot open the motor chain {chain.port!r}: {e}") from e
            self._ports.append(port)
            self.ports.append(configure_port(port, config.baud_rate))
        self.direction = np.asarray(config.direction, dtype=float)
        self.offset = np.asarray(config.zero_offset, dtype=float)
        self.state = RobotState(*(np.zeros(NUM_MOTORS) for _ in range(5)))
        self.failed_replies = 0

    def time_us(self) -> int:
        return int((time.monotonic() - self._start) * 1e6)

    def read(self) -> RobotState:
        zeros = np.zeros(NUM_MOTORS)
        return self.exchange(MotorCommand(zeros, zeros, zeros, zeros, zeros, passive=True,
                                          mode=PASSIVE))

    def exchange(self, command) -> RobotState:
        """One packet to every motor, the chains in parallel: slot by slot (at most 3 motors
        a chain), the packet goes out on every chain before any reply is read — sequentially,
        16 transactions of 112 bytes at 4.8 Mbit/s would take 3.7 ms, beyond the 3.3 ms
        period; in three slots 0.7 ms (both computed from the bit rate, without the motors'
        turnaround; not measured on the robot)."""
        d, n = self.direction, self.config.gear_ratio
        q_motor = d * command.q + self.offset
        slots = max(len(chain.ids) for chain in self.config.chains)
        for slot in range(slots):
            pending = []
            for port, chain in zip(self._ports, self.config.chains):
                if slot >= len(chain.ids):
                    continue
                motor_id, a = chain.ids[slot], chain.actuators[slot]
                rotor = proto.to_rotor(q_motor[a], d[a] * command.dq[a], command.kp[a],
                                       command.kd[a], d[a] * command.tau[a], n, command.passive)
                packet = proto.encode_command(motor_id, rotor)
                port.write(packet)
                pending.append((port, chain, motor_id, a, packet))
            for port, chain, motor_id, a, packet in pending:
                reply = self._reply(port, packet, motor_id, chain.port)
                q, dq, tau = proto.from_rotor(reply, n)
                s = self.state
                s.q[a], s.dq[a], s.tau[a] = d[a] * (q - self.offset[a]), d[a] * dq, d[a] * tau
                s.temperature[a], s.error[a] = reply.temperature, reply.error
        return dataclasses.replace(self.state, **{f: getattr(self.state, f).copy() for f in
                                                  ("q", "dq", "tau", "temperature", "error")})

    def _reply(self, port, packet: bytes, motor_id: int, name: str):
        """The reply to ``packet`` (already written); one retry, then DriverError."""
        for attempt in range(2):
            if attempt:
                if hasattr(port, "reset_input_buffer"):
                    port.reset_input_buffer()
                port.write(packet)
            data = port.read(proto.REPLY_SIZE)
            try:
                reply = proto.decode_reply(data)
                if reply.motor_id == motor_id:
                    return reply
            except proto.ProtocolError:
                pass
            self.failed_replies += 1
        raise DriverError(f"motor {motor_id} on {name} did not answer (two tries)")

    def warnings(self) -> list[str]:
        """What the bridge prints at start-up about this driver (one line each)."""
        return port_warnings(self.ports)

    def summary(self) -> dict:
        """For the bridge's summary: each chain's port as granted, and failed replies."""
        return dict(ports=[dict(r) for r in self.ports], failed_replies=self.failed_replies)

    def close(self) -> None:
        for port in self._ports:
            port.close()


__all__ = ["A1Driver", "RobotState", "DriverError", "configure_port", "port_warnings"]

"""A1 motors on a pseudo-terminal: what the bridge's ``a1`` driver is tested against (Drake-free).

`MotorEmulator` opens a pty pair per RS-485 chain; the driver opens the slave end (its name,
``port``) as it would ``/dev/ttyUSB0``. A thread answers every valid command packet addressed
to one of its motor ids with a reply, as the motor does, and integrates each motor as a rotor
inertia with viscous friction driven by the hybrid law it was commanded (rotor side, the
motor's own fixed-point fields). It keeps every decoded command (`received`) so tests can
check what reached the "motors", and counts packets it had to drop (`bad_packets`).

A command whose ModifyBit is not `MODIFY_BIT_NONE` (0xFF) would, on a real motor, overwrite one
of its stored parameters: the emulator does not apply it, counts it (`modify_bit_commands`) and
answers with `ERROR_MODIFY_BIT` in the reply's error field, so the driver reports it and a
regression in the encoder fails the tests.
"""

import os
import select
import threading
import time
import tty

import numpy as np

from tqbot_drake.wire import a1_protocol as proto

#: The reply's error code for a refused command whose ModifyBit was not 0xFF (the emulator's
#: own; the motor's error codes 1–4 are over-temperature, over-current, over-voltage, encoder).
ERROR_MODIFY_BIT = 0x80


class MotorEmulator:
    """Emulated A1 motors with the given ids behind one pty (``port``)."""

    # inertia [kg m²] and viscous friction [N m s/rad] at the output: a test load for the
    # protocol (assumed), not a model of the leg.
    def __init__(self, motor_ids, gear_ratio: float = 9.1, inertia: float = 0.02,
                 friction: float = 0.5, initial_q=None, temperature: float = 35.0,
                 effort_limit: float = 33.5, speed_limit: float = 21.0):
        self.ids = list(motor_ids)
        self.gear_ratio = gear_ratio
        self.inertia, self.friction = inertia, friction  # output side [kg m²], [N m s/rad]
        self.effort_limit, self.speed_limit = effort_limit, speed_limit  # the motor's own
        n = len(self.ids)
        self.q = np.zeros(n) if initial_q is None else np.asarray(initial_q, float).copy()
        self.dq = np.zeros(n)
        self.tau = np.zeros(n)
        self.temperature = temperature
        self.received = []  # (motor id, RotorCommand)
        self.bad_packets = 0
        self.modify_bit_commands = 0  # commands refused for a ModifyBit other than 0xFF
        self._master, slave = os.openpty()
        tty.setraw(self._master)
        tty.setraw(slave)
        self.port = os.ttyname(slave)
        self._slave = slave  # kept open so the pty survives the driver reopening it
        self._stop = threading.Event()
        self._last = np.full(n, time.monotonic())  # each motor's last command time
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _serve(self) -> None:
        buffer = b""
        while not self._stop.is_set():
            ready, _, _ = select.select([self._master], [], [], 0.05)
            if not ready:
                continue
            try:
                buffer += os.read(self._master, 4096)
            except OSError:
                return
            while len(buffer) >= proto.COMMAND_SIZE:
                start = buffer.find(proto.HEADER)
                if start < 0:
                    self.bad_packets += 1
                    buffer = buffer[-1:]
                    break
                if start > 0:
                    self.bad_packets += 1
                    buffer = buffer[start:]
                    continue
                packet, buffer = buffer[:proto.COMMAND_SIZE], buffer[proto.COMMAND_SIZE:]
                try:
                    motor_id, command = proto.decode_command(packet)
                except proto.ProtocolError:
                    self.bad_packets += 1
                    continue
                self._answer(motor_id, command, proto.modify_bit(packet))

    def _answer(self, motor_id: int, command: proto.RotorCommand, modify_bit: int) -> None:
        if motor_id not in self.ids:
            return  # another chain's motor, or the broadcast id: no reply
        k = self.ids.index(motor_id)
        if modify_bit != proto.MODIFY_BIT_NONE:
            self.modify_bit_commands += 1
            n = self.gear_ratio
            os.write(self._master, proto.encode_reply(
                motor_id, command.mode, self.temperature, ERROR_MODIFY_BIT, self.tau[k] / n,
                self.dq[k] * n, self.q[k] * n))
            return
        self.received.append((motor_id, command))
        now = time.monotonic()
        dt = min(now - self._last[k], 0.01)
        self._last[k] = now
        n = self.gear_ratio
        if command.mode == proto.MODE_FOC:
            # The motor's law on its own fields, rotor side; kp/kd back to SI rotor units.
            kp = command.kp * proto.KP_SCALE
            kd = command.kd / proto.KD_SCALE
            tau_rotor = (command.tau + kp * (command.q - self.q[k] * n)
                         + kd * (command.dq - self.dq[k] * n))
            tau = float(np.clip(tau_rotor * n, -self.effort_limit, self.effort_limit))
        else:
            tau = 0.0
        self.tau[k] = tau
        self.dq[k] += dt * (tau - self.friction * self.dq[k]) / self.inertia
        self.dq[k] = np.clip(self.dq[k], -self.speed_limit, self.speed_limit)
        self.q[k] += dt * self.dq[k]
        reply = proto.encode_reply(motor_id, command.mode, self.temperature, 0, tau / n,
                                   self.dq[k] * n, self.q[k] * n)
        os.write(self._master, reply)

    def output_commands(self):
        """Every command received, output side: (motor id, q, dq, kp, kd, τ, mode)."""
        n = self.gear_ratio
        return [(m, c.q / n, c.dq / n, c.kp * n ** 2 * proto.KP_SCALE,
                 c.kd * n ** 2 / proto.KD_SCALE, c.tau * n, c.mode) for m, c in self.received]


__all__ = ["MotorEmulator", "ERROR_MODIFY_BIT"]

"""The bridge's safety supervisor, the A1 protocol and driver, the hardware config (Drake-free
parts: nothing here needs pydrake but the model-limit check)."""

import math
import os
import struct
import time

import numpy as np
import pytest

from tqbot_drake.errors import ScenarioError
from tqbot_drake.hardware.safety import DAMPING, ESTOP, HOLD, PASSIVE, RUN, Supervisor
from tqbot_drake.wire import a1_protocol as proto
from tqbot_drake.wire.config import HardwareConfig, load_hardware_config
from tqbot_drake.wire.lcmtypes.tqbot_lcm import tqbot_command_t, tqbot_status_t
from tqbot_drake.wire.messages import make_command

N = 16


def _config(**changes):
    config = HardwareConfig()
    for k, v in changes.items():
        setattr(config, k, v)
    return config


KP = np.r_[np.full(12, 150.0), np.full(4, 20.0)]  # the controller's gains
KD = np.r_[np.full(12, 4.5), np.full(4, 0.5)]


def _vector(q=None, kp=KP, kd=KD, tau=0.0, dq=0.0):
    q = np.zeros(N) if q is None else np.asarray(q, float)
    return np.concatenate([q, np.broadcast_to(dq, N), np.broadcast_to(kp, N),
                           np.broadcast_to(kd, N), np.broadcast_to(tau, N)])


def _cmd(utime, seq, vector=None, mode=tqbot_command_t.MODE_RUN):
    return make_command(utime, seq, _vector() if vector is None and mode ==
                        tqbot_command_t.MODE_RUN else vector, mode).encode()


LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


def _started(config=None, q=None):
    s = Supervisor(config or _config())
    s.observe(0, np.zeros(N) if q is None else q, LEVEL)
    return s


def test_lcm_types_are_generated_from_the_lcm_files():
    from tqbot_drake.wire.lcmgen import stale_files
    assert stale_files() == []


def test_holds_the_measured_pose_until_the_first_valid_command():
    q0 = np.linspace(-0.5, 0.5, N)
    s = _started(q=q0)
    out = s.tick(now=0.0)
    assert s.mode == HOLD
    np.testing.assert_allclose(out.q, q0)
    assert (out.kp == s.config.hold_kp).all() and (out.kd == s.config.hold_kd).all()
    assert (out.tau == 0).all()
    assert s.receive(_cmd(0, 0), now=0.0) is None
    assert s.mode == RUN
    np.testing.assert_array_equal(s.tick(now=0.0).kp, KP)


def test_refuses_a_command_before_the_first_status():
    s = Supervisor(_config())
    assert s.receive(_cmd(0, 0), now=0.0) == "early"
    assert s.counters["rejected_early"] == 1
    assert s.mode == HOLD


def test_rejects_future_and_non_increasing_timestamps_and_sequences():
    s = _started()
    s.observe(1000, np.zeros(N), LEVEL)
    assert s.receive(_cmd(2000, 0), now=0.0) == "future"  # answers no status of this run
    assert s.receive(_cmd(1000, 5), now=0.0) is None
    assert s.receive(_cmd(1000, 6), now=0.0) == "order"   # same utime
    s.observe(2000, np.zeros(N), LEVEL)
    assert s.receive(_cmd(2000, 5), now=0.0) == "order"   # same sequence
    assert s.receive(_cmd(2000, 4), now=0.0) == "order"
    assert s.receive(_cmd(2000, 7), now=0.0) is None
    fields = s.status_fields()
    assert fields["rejected_future"] == 1 and fields["rejected_order"] == 3
    assert fields["rejected_total"] == 4 and fields["last_command_sequence"] == 7


@pytest.mark.parametrize("bad", ["nan", "inf", "size", "fingerprint", "random", "truncated",
                                 "mode"])
def test_rejects_malformed_messages_and_counts_them(bad):
    s = _started()
    msg = make_command(0, 0, _vector())
    if bad == "nan":
        msg.kp[3] = float("nan")
    elif bad == "inf":
        msg.tau_ff[15] = float("-inf")
    elif bad == "size":
        msg.num_motors = 12
        for name in ("q", "dq", "kp", "kd", "tau_ff"):
            setattr(msg, name, getattr(msg, name)[:12])
    elif bad == "mode":
        msg.mode = 7
    data = msg.encode()
    if bad == "fingerprint":
        status = tqbot_status_t()
        status.num_motors = 0
        data = status.encode()  # another type on the command channel
    elif bad == "random":
        data = np.random.default_rng(0).bytes(120)
    elif bad == "truncated":
        data = data[:40]
    kind = s.receive(data, now=0.0)
    expected = {"nan": "nonfinite", "inf": "nonfinite", "size": "size", "mode": "mode",
                "fingerprint": "decode", "random": "decode", "truncated": "decode"}[bad]
    assert kind == expected
    assert s.counters[f"rejected_{expected}"] == 1 and s.mode == HOLD
    assert s.tick(now=0.0).within(s.config)


def _statuses(s, first: int, last: int, P: float) -> None:
    """The bridge's statuses first..last (one per period), published on time."""
    for k in range(first, last + 1):
        s.observe(k * 3333, np.zeros(N), LEVEL)
        s.published(k * 3333, k * P)


def test_watchdog_applies_a_late_command_within_the_hold_window():
    """Jitter is not death: a command 8 periods late (inside the 12-period window) is applied
    and counted late; the last command is held in between; nothing trips."""
    config = _config()
    P = 1.0 / config.control_rate_hz
    W = config.hold_window_s
    assert W / P == pytest.approx(12)
    s = _started(config)
    s.published(0, 0.0)
    assert s.receive(_cmd(0, 0, _vector(q=np.full(N, 0.1))), now=0.8e-3) is None
    _statuses(s, 1, 8, P)
    for k in range(1, 9):  # the controller stalls: the bridge holds its last command
        out = s.tick(now=k * P)
        assert s.mode == RUN and out.q[0] == pytest.approx(0.1) and out.kp[0] == 150.0
    assert not s.check_watchdog(now=8 * P + 0.5e-3)
    assert s.receive(_cmd(8 * 3333, 8, _vector(q=np.full(N, 0.2))), now=8 * P + 0.6e-3) is None
    assert s.mode == RUN and s.counters["watchdog_trips"] == 0
    assert s.counters["late_commands"] == 1 and s.tick(now=9 * P).q[0] == pytest.approx(0.2)
    assert s.gap_histogram()["6-12"] == 1 and s.max_gap == pytest.approx(8 * P - 0.2e-3)
    _statuses(s, 9, 9, P)
    assert s.receive(_cmd(9 * 3333, 9), now=9 * P + 0.7e-3) is None  # back on time
    assert s.counters["late_commands"] == 1 and s.gap_histogram()["0-1.5"] == 1


def test_watchdog_damps_after_the_hold_window_then_goes_passive():
    config = _config(passive_after_s=0.05)
    P = 1.0 / config.control_rate_hz
    W = config.hold_window_s
    lat = 0.8e-3  # the controller's answer latency
    s = _started(config)
    s.published(0, 0.0)
    s.receive(_cmd(0, 0), now=lat)          # answers status 0; then the controller dies
    assert s.watchdog_deadline is None      # nothing unanswered
    _statuses(s, 1, 13, P)
    for k in range(1, 13):
        assert s.tick(now=k * P).kp[0] == 150.0 and s.mode == RUN
    assert s.watchdog_deadline == pytest.approx(lat + W)  # the window after the command
    assert not s.check_watchdog(now=lat + W - 1e-4)
    assert s.check_watchdog(now=lat + W)  # the bridge wakes at the deadline: damping
    assert s.mode == DAMPING and s.counters["watchdog_trips"] == 1
    out = s.tick(now=13 * P)  # the next tick, within one period, sends it
    assert (out.kp == 0).all() and (out.kd == config.damping_kd).all() and (out.tau == 0).all()
    assert s.receive(_cmd(13 * 3333, 13), now=13.1 * P) == "mode"  # after: refused, sticky
    assert not s.tick(now=lat + W + config.passive_after_s - 1e-3).passive
    out = s.tick(now=lat + W + config.passive_after_s)
    assert s.mode == PASSIVE and out.passive
    # A new controller re-arms with a sequence of its own (lower than the old one's).
    s.observe(99999, np.zeros(N), LEVEL)
    assert s.receive(_cmd(99999, 0, mode=tqbot_command_t.MODE_REARM), now=1.0) is None
    assert s.mode == HOLD
    s.observe(103332, np.zeros(N), LEVEL)
    assert s.receive(_cmd(103332, 1), now=1.0) is None
    assert s.mode == RUN


def _from(controller_id, utime, seq, mode=tqbot_command_t.MODE_RUN):
    return make_command(utime, seq, _vector() if mode == tqbot_command_t.MODE_RUN else None,
                        mode, controller_id=controller_id).encode()


def test_one_controller_at_a_time_and_only_a_rearm_after_a_stop_hands_over():
    A, B = 111, 222
    config = _config()
    P = 1.0 / config.control_rate_hz
    s = _started(config)
    s.published(0, 0.0)
    assert s.receive(_from(A, 0, 0), now=0.001) is None  # A takes the robot out of HOLD
    assert s.controller_id == A and s.status_fields()["controller_id"] == A
    _statuses(s, 1, 1, P)
    # B answers the same status first: refused whatever its mode; A's command still applies.
    for mode in (tqbot_command_t.MODE_RUN, tqbot_command_t.MODE_DAMP,
                 tqbot_command_t.MODE_REARM):
        assert s.receive(_from(B, 3333, 1, mode), now=P + 0.001) == "controller"
    assert s.receive(_from(A, 3333, 1), now=P + 0.002) is None
    assert s.counters["rejected_controller"] == 3 and s.mode == RUN
    assert s.counters["commands_applied"] == 2
    # A stops the robot; B's RUN is still refused (another controller's), but B's explicit
    # re-arm after the stop hands the robot to B, and then A is refused.
    _statuses(s, 2, 2, P)
    assert s.receive(_from(A, 6666, 2, tqbot_command_t.MODE_DAMP), now=2 * P + 0.001) is None
    assert s.mode == DAMPING
    _statuses(s, 3, 3, P)
    assert s.receive(_from(B, 9999, 0), now=3 * P + 0.001) == "controller"
    assert s.receive(_from(B, 9999, 0, tqbot_command_t.MODE_REARM), now=3 * P + 0.002) is None
    assert s.mode == HOLD and s.controller_id == B
    _statuses(s, 4, 4, P)
    assert s.receive(_from(A, 13332, 4), now=4 * P + 0.001) == "controller"
    assert s.receive(_from(B, 13332, 1), now=4 * P + 0.002) is None
    assert s.mode == RUN and s.counters["rejected_controller"] == 5


def test_watchdog_does_not_blame_the_controller_for_a_late_bridge():
    config = _config()
    P = 1.0 / config.control_rate_hz
    s = _started(config)
    s.published(0, 0.0)
    s.receive(_cmd(0, 0), now=0.001)
    # The bridge stalls 20 ms before its next status; the controller answers it promptly.
    s.tick(now=0.020)
    s.observe(3333, np.zeros(N), LEVEL)
    s.published(3333, 0.021)
    assert s.receive(_cmd(3333, 1), now=0.022) is None
    assert s.tick(now=0.021 + P).kp[0] == 150.0 and s.mode == RUN


def test_clamps_to_joint_limits_torque_gains_and_the_winch_rate():
    config = _config()
    s = _started(config)
    q = np.full(N, 10.0)
    vector = _vector(q=q, kp=1e4, kd=-1.0, tau=100.0, dq=50.0)
    assert s.receive(_cmd(0, 0, vector), now=0.0) is None
    out = s.tick(now=0.0)
    assert s.counters["commands_clamped"] == 1
    assert out.within(config)
    np.testing.assert_allclose(out.q[:12], config.joint_upper[:12])
    np.testing.assert_allclose(out.tau, config.effort_limit)
    np.testing.assert_allclose(out.kp, config.kp_max)
    assert (out.kd == 0).all()
    # Winch targets move at most winch_rate_limit per period from the measured angle.
    step = config.winch_rate_limit / config.control_rate_hz
    np.testing.assert_allclose(out.q[12:], step)
    assert (np.abs(out.dq[12:]) <= config.winch_rate_limit).all()
    s.observe(3333, np.zeros(N), LEVEL)
    s.receive(_cmd(3333, 1, vector), now=0.0)
    np.testing.assert_allclose(s.tick(now=0.0).q[12:], 2 * step)
    # A command inside every limit passes unchanged.
    s.observe(6666, np.zeros(N), LEVEL)
    s.receive(_cmd(6666, 2, _vector(q=np.r_[np.zeros(12), np.full(4, 2 * step)])), now=0.0)
    assert s.counters["commands_clamped"] == 2


def test_tilt_estop_is_sticky_until_rearm():
    s = _started()
    s.receive(_cmd(0, 0), now=0.0)
    roll = 1.05
    tilted = np.array([math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0])
    s.observe(3333, np.zeros(N), tilted)
    assert s.mode == ESTOP
    out = s.tick(now=0.0)
    assert (out.kp == 0).all() and (out.kd > 0).all()
    s.observe(6666, np.zeros(N), LEVEL)  # upright again: still stopped
    assert s.mode == ESTOP
    assert s.receive(_cmd(6666, 1), now=0.0) == "mode"
    pitch = -1.0  # exactly the limit trips too
    s2 = _started()
    s2.observe(1, np.zeros(N), [math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0])
    assert s2.mode == ESTOP
    assert s.receive(_cmd(6666, 2, mode=tqbot_command_t.MODE_REARM), now=0.0) is None
    assert s.mode == HOLD


def test_damp_command_damps():
    s = _started()
    s.receive(_cmd(0, 0), now=0.0)
    same_utime = _cmd(0, 1, mode=tqbot_command_t.MODE_DAMP)
    assert s.receive(same_utime, now=0.0) == "order"
    s.observe(3333, np.zeros(N), LEVEL)
    assert s.receive(_cmd(3333, 1, mode=tqbot_command_t.MODE_DAMP), now=0.0) is None
    assert s.mode == DAMPING and (s.tick(now=0.0).kp == 0).all()


# -- configuration -------------------------------------------------------------------------

def test_default_limits_are_the_models(scenario):
    leg = scenario.robot.leg
    config = scenario.hardware
    lower = [-leg.shoulder_limit, -leg.hip_limit, leg.knee_lower_limit] * 4
    upper = [leg.shoulder_limit, leg.hip_limit, leg.knee_upper_limit] * 4
    np.testing.assert_allclose(config.joint_lower[:12], lower)
    np.testing.assert_allclose(config.joint_upper[:12], upper)
    assert config.effort_limit == scenario.actuators.effort_limit
    assert config.gear_ratio == scenario.actuators.gear_ratio


def test_winch_rate_limit_is_the_spines_one_radian_per_second(scenario):
    from tqbot_drake.spine_statics import SpineGeometry, solve_spine_statics
    cables = scenario.robot.spine.cables
    geometry = SpineGeometry.from_scenario(scenario)

    def winch(posture):
        return solve_spine_statics(np.asarray(posture, float), geometry, cables.stiffness,
                                   cables.pretension_ratio,
                                   scenario.robot.spine.winch_radius).winch_angles
    h = 1e-4
    jacobian = np.stack([(winch(np.eye(3)[i] * h) - winch(-np.eye(3)[i] * h)) / (2 * h)
                         for i in range(3)], axis=1)
    assert np.abs(jacobian).max() == pytest.approx(scenario.hardware.winch_rate_limit, rel=0.05)


@pytest.mark.parametrize("text, field", [
    ("hardware: {tilt_limt: 1}", "hardware.tilt_limt"),
    ("hardware: {tilt_limit: -1}", "hardware.tilt_limit"),
    ("hardware: {kp_max: [1, 2]}", "hardware.kp_max"),
    ("hardware: {chains: [{port: /dev/x, ids: [0, 1, 2, 3], actuators: [0, 1, 2, 3]}]}",
     "hardware.chains[0]"),
    ("hardware: {joint_lower: [" + ", ".join(["5"] * 16) + "]}", "hardware.joint_lower[0]"),
    ("hardware: {hold_window_s: 0.001}", "hardware.hold_window_s"),
    ("hardware: {realtime_priority: 100}", "hardware.realtime_priority"),
    ("hardware: {watchdog_periods: 3}", "hardware.watchdog_periods"),
])
def test_bad_hardware_config_names_the_field(text, field):
    with pytest.raises(ScenarioError, match=field.replace("[", r"\[").replace("]", r"\]")):
        load_hardware_config(data=text)


# -- the A1 protocol ------------------------------------------------------------------------

def _crc32_mpeg2(data: bytes) -> int:
    """CRC-32/MPEG-2 bytewise (an independent implementation of the same polynomial)."""
    crc = 0xFFFFFFFF
    for byte in data:
        crc ^= byte << 24
        for _ in range(8):
            crc = ((crc << 1) ^ 0x04C11DB7) if crc & 0x80000000 else crc << 1
            crc &= 0xFFFFFFFF
    return crc


def test_crc_is_mpeg2_over_the_words_most_significant_byte_first():
    data = bytes(range(28))
    swapped = b"".join(data[i:i + 4][::-1] for i in range(0, 28, 4))
    assert proto.crc32_words(data) == _crc32_mpeg2(swapped)
    assert _crc32_mpeg2(b"123456789") == 0x0376E6E7  # the catalogue's check value


def test_packets_round_trip_with_gear_ratio_conversions():
    rotor = proto.to_rotor(0.5, -2.0, 150.0, 4.5, 10.0, 9.1)
    assert rotor.q == pytest.approx(4.55) and rotor.tau == pytest.approx(10.0 / 9.1)
    assert rotor.kp == pytest.approx(150 / 9.1 ** 2 / 26.07)
    packet = proto.encode_command(2, rotor)
    assert len(packet) == 34 and packet[:2] == b"\xfe\xee" and packet[2] == 2
    motor_id, back = proto.decode_command(packet)
    assert motor_id == 2
    assert back.q == pytest.approx(rotor.q, abs=2 * math.pi / 16384)
    assert back.tau == pytest.approx(rotor.tau, abs=1 / 256)
    reply = proto.decode_reply(proto.encode_reply(2, 10, 40, 0, 1.0, 9.1, 4.55))
    q, dq, tau = proto.from_rotor(reply, 9.1)
    assert (q, dq, tau) == pytest.approx((0.5, 1.0, 9.1), abs=1e-3)
    assert reply.temperature == 40
    corrupt = bytearray(packet)
    corrupt[10] ^= 0x01
    with pytest.raises(proto.ProtocolError, match="CRC"):
        proto.decode_command(bytes(corrupt))
    with pytest.raises(proto.ProtocolError, match="34"):
        proto.decode_command(packet[:20])
    with pytest.raises(proto.ProtocolError, match="fit"):
        proto.encode_command(1, proto.to_rotor(0, 0, 0, 0, 1e4, 9.1))


def test_one_worked_command_packet_is_the_vendors_bytes():
    """One command worked by hand against the vendor SDK's ``MasterComdV3`` (motor_msg.h) and
    its encoder (``modify_data``): every scaled field is a whole number here, so the vendor's
    truncation and 6.2832 give the same integers as our rounding and 2π."""
    command = proto.RotorCommand(mode=proto.MODE_FOC, tau=1.5, dq=0.25, q=2.0, kp=0.125,
                                 kd=0.5)
    packet = proto.encode_command(1, command)
    expected = bytes.fromhex(
        "fe ee 01 00"   # head: start FE EE, motorID 1, reserved 0
        "0a ff 00 00"   # mode 10 (FOC), ModifyBit 0xFF (modify nothing), ReadBit 0, reserved
        "00 00 00 00"   # Modify.L = 0
        "80 01"         # T = 1.5 × 256 = 384 = 0x0180
        "20 00"         # W = 0.25 × 128 = 32
        "5f 14 00 00"   # Pos = 2.0 / 2π × 16384 = 5215.19 → 5215 = 0x145F (vendor: 5215.18)
        "00 01"         # K_P = 0.125 × 2048 = 256
        "00 02"         # K_W = 0.5 × 1024 = 512
        "00 00"         # LowHzMotorCmdIndex, LowHzMotorCmdByte
        "00 00 00 00"   # Res[0]
        "48 5b 03 c4")  # CRC: crc32_core over the first 7 words = 0xC4035B48
    assert packet == expected, packet.hex(" ")
    assert proto.modify_bit(packet) == proto.MODIFY_BIT_NONE == 0xFF
    assert proto.crc32_words(expected[:28]) == 0xC4035B48
    # Where the vendor truncates, we round to nearest: K_P 0.1 × 2048 = 204.8 → ours 205 (the
    # vendor's cast: 204); the field differs by one unit at most.
    rounded = proto.encode_command(1, proto.RotorCommand(10, 0, 0, 0, 0.1, 0))
    assert int.from_bytes(rounded[20:22], "little", signed=True) == 205


def test_emulator_refuses_a_command_that_would_modify_a_motor_parameter():
    """A packet whose ModifyBit is not 0xFF is not applied: the reply carries the emulator's
    error code and the emulator counts it, so an encoder regression fails here."""
    from tqbot_drake.wire.a1_emulator import ERROR_MODIFY_BIT, MotorEmulator
    with MotorEmulator([0], initial_q=[0.1]) as emulator:
        fd = os.open(emulator.port, os.O_RDWR | os.O_NOCTTY)
        try:
            good = proto.encode_command(0, proto.to_rotor(0.3, 0, 20.0, 1.0, 0, 9.1))
            body = bytearray(good[:30])
            body[5] = 0x00  # ModifyBit 0: "modify parameter 0"
            bad = bytes(body) + struct.pack("<I", proto.crc32_words(bytes(body[:28])))
            replies = []
            for packet in (bad, good):
                os.write(fd, packet)
                data = b""
                deadline = time.monotonic() + 5.0
                while len(data) < proto.REPLY_SIZE and time.monotonic() < deadline:
                    data += os.read(fd, proto.REPLY_SIZE - len(data))
                replies.append(proto.decode_reply(data))
        finally:
            os.close(fd)
        assert replies[0].error == ERROR_MODIFY_BIT and replies[1].error == 0
        assert emulator.modify_bit_commands == 1
        assert len(emulator.received) == 1  # only the good command reached the "motor"


def _emulators_and_config(initial=None):
    from tqbot_drake.wire.a1_emulator import MotorEmulator
    config = HardwareConfig()
    # The emulator is a Python thread sharing the GIL with the bridge, not a motor's 0.2 ms:
    # 0.1 s missed twice in a row with two test shards and a busy loop on this 2-core host.
    config.reply_timeout_s = 1.0
    emulators = []
    for chain in config.chains:
        start = None if initial is None else [initial[a] for a in chain.actuators]
        emulator = MotorEmulator(chain.ids, config.gear_ratio, initial_q=start)
        chain.port = emulator.port
        emulators.append(emulator)
    return emulators, config


def test_a1_driver_drives_emulated_motors_over_ptys():
    from tqbot_drake.hardware.drivers import A1Driver
    from tqbot_drake.hardware.safety import MotorCommand
    start = np.linspace(-0.3, 0.3, N)
    emulators, config = _emulators_and_config(start)
    try:
        driver = A1Driver(config)
        state = driver.read()
        np.testing.assert_allclose(state.q, start, atol=1e-3)
        target = np.full(N, 0.2)
        zeros = np.zeros(N)
        for _ in range(300):
            state = driver.exchange(MotorCommand(target, zeros, np.full(N, 20.0),
                                                 np.full(N, 1.0), zeros))
        assert np.abs(state.q - target).max() < 0.05
        assert (state.temperature == 35).all()
        commands = [c for e in emulators for c in e.output_commands()]
        assert commands[-1][3] == pytest.approx(20.0, rel=0.01)  # kp back on the output side
        driver.close()
    finally:
        for e in emulators:
            e.close()


def test_a1_driver_reports_what_each_port_granted_and_warns_where_not_low_latency():
    """On ptys: the 4.8 Mbit/s custom rate is granted (read back with TCGETS2), low latency is
    refused (no TIOCSSERIAL on a pty) and that is reported, one warning per chain, not fatal."""
    from tqbot_drake.hardware.drivers import A1Driver, configure_port, port_warnings
    emulators, config = _emulators_and_config()
    try:
        driver = A1Driver(config)
        summary = driver.summary()
        assert len(summary["ports"]) == len(config.chains)
        for report, chain in zip(summary["ports"], config.chains):
            assert report["port"] == chain.port
            assert report["rate_requested"] == report["rate_granted"] == 4_800_000
            assert report["low_latency"] is False
            assert "ioctl" in report["low_latency_error"]
        warnings = driver.warnings()
        assert len(warnings) == len(config.chains)
        assert all("no low-latency mode" in w for w in warnings)
        driver.read()  # and the motors still answer
        driver.close()
    finally:
        for e in emulators:
            e.close()

    class Granting:  # a port whose driver allows the flag but runs at another rate
        port, fd, baudrate = "/dev/ttyUSB9", None, 3_000_000

        def set_low_latency_mode(self, on):
            self.low = on
    report = configure_port(Granting(), 4_800_000)
    assert report["low_latency"] is True and report["low_latency_error"] is None
    assert port_warnings([report]) == []
    report["rate_granted"] = 3_000_000
    assert port_warnings([report]) == ["motor chain /dev/ttyUSB9: rate 3000000 bit/s, not "
                                       "4800000"]


def test_a1_driver_says_which_motor_does_not_answer():
    from tqbot_drake.hardware.drivers import A1Driver, DriverError
    emulators, config = _emulators_and_config()
    emulators[2].ids = [0, 1]  # the knee of leg 3 is gone
    try:
        with pytest.raises(DriverError, match=f"motor 2 on {config.chains[2].port}"):
            A1Driver(config).read()
    finally:
        for e in emulators:
            e.close()


def test_fuzzed_bridge_keeps_running_rejects_and_never_passes_a_command_out_of_limits():
    """Malformed, out-of-range, stale and random-byte messages at the bridge (a1 driver on
    emulated motors), between valid commands with wild values: it keeps running, rejects
    each bad one, clamps the wild ones, and every packet the motors got is within limits."""
    import lcm as lcm_module

    from tqbot_drake.hardware.bridge import Bridge
    from tqbot_drake.hardware.drivers import A1Driver
    emulators, config = _emulators_and_config()
    rng = np.random.default_rng(7)
    steps = [0]
    try:
        lc = lcm_module.LCM("memq://")
        # The watchdog on the steps' own clock: one control period per step.
        bridge = Bridge(config, A1Driver(config), lc,
                        clock=lambda: steps[0] / config.control_rate_hz)
        bridge.start()
        utime, kinds = 0, {}
        for k in range(240):
            kind = ("random", "nan", "inf", "stale", "future", "old_sequence", "size",
                    "fingerprint")[k % 8]
            if kind == "random":
                bad = rng.bytes(int(rng.integers(0, 300)))
            elif kind in ("nan", "inf"):
                msg = make_command(utime, 10 ** 6 + k, _vector())
                getattr(msg, ("q", "dq", "kp", "kd", "tau_ff")[k % 5])[int(
                    rng.integers(0, N))] = float("nan" if kind == "nan" else "inf")
                bad = msg.encode()
            elif kind == "stale":
                bad = make_command(utime - 1, 10 ** 6 + k, _vector()).encode()
            elif kind == "future":
                bad = make_command(utime + 10 ** 6, 10 ** 6 + k, _vector()).encode()
            elif kind == "old_sequence":
                bad = _cmd(utime, 5)
            elif kind == "size":
                msg = make_command(utime, 10 ** 6 + k, _vector())
                msg.num_motors = 15
                for name in ("q", "dq", "kp", "kd", "tau_ff"):
                    setattr(msg, name, getattr(msg, name)[:15])
                bad = msg.encode()
            else:
                bad = tqbot_status_t().encode()
            wild = rng.normal(0, 100, 5 * N)
            wild[2 * N:4 * N] = np.abs(wild[2 * N:4 * N])
            good = make_command(utime, 10 ** 6 + k, wild).encode()
            lc.publish(config.command_channel, good)
            lc.publish(config.command_channel, bad)
            kinds[kind] = kinds.get(kind, 0) + 1
            lc.handle_timeout(0)
            lc.handle_timeout(0)
            steps[0] += 1
            bridge.step()
            utime = bridge.status_utime
        counters = bridge.supervisor.status_fields()
        assert bridge.supervisor.mode == RUN  # kept running through all of it
        assert counters["rejected_total"] == 240
        assert counters["commands_applied"] == 240 and counters["commands_clamped"] == 240
        assert counters["rejected_decode"] == kinds["random"] + kinds["fingerprint"]
        assert counters["rejected_nonfinite"] == kinds["nan"] + kinds["inf"]
        assert counters["rejected_size"] == kinds["size"]
        assert counters["rejected_order"] == kinds["stale"] + kinds["old_sequence"]
        assert counters["rejected_future"] == kinds["future"]
        lower, upper = np.array(config.joint_lower), np.array(config.joint_upper)
        quantum = 2 * math.pi / 16384 / config.gear_ratio  # the Pos field's resolution
        received = 0
        for e, chain in zip(emulators, config.chains):
            for motor_id, q, dq, kp, kd, tau, mode in e.output_commands():
                a = chain.actuators[chain.ids.index(motor_id)]
                assert lower[a] - quantum <= q <= upper[a] + quantum
                assert abs(tau) <= config.effort_limit + config.gear_ratio / 256
                assert 0 <= kp <= config.kp_max[a] * 1.01
                assert 0 <= kd <= config.kd_max[a] * 1.01
                assert abs(dq) <= config.speed_limit + 128 / config.gear_ratio / 128
                received += 1
        assert received == 241 * N
        assert all(e.bad_packets == 0 for e in emulators)
    finally:
        for e in emulators:
            e.close()

"""The Unitree A1 motor's serial protocol (RS-485, 4.8 Mbit/s), Drake-free.

One 34-byte command packet per motor and period, answered by a 78-byte reply (no reply to the
broadcast id 0xBB). Both are little-endian packed structs framed by the header FE EE, the motor
id and a reserved byte, and end in a CRC32 (polynomial 0x04C11DB7, initial value 0xFFFFFFFF,
no final XOR) computed over the packet's leading 32-bit words, most significant bit first — the
motor's own (STM32-style) CRC, which differs from zlib's.

The motor works on its rotor side; everything above this module works on the output side.
With the gear ratio N (9.1, thesis): q_rotor = N q, dq_rotor = N dq, τ_rotor = τ / N,
kp_rotor = kp / N² / 26.07, kd_rotor = kd / N² · 100 (the vendor SDK's output-side example),
then the fixed-point scales T·256, W·128, Pos·16384/2π, K_P·2048, K_W·1024.

Command layout (after the 4-byte header): mode (0 idle/passive, 5 open loop, 10 closed-loop
FOC), ModifyBit, ReadBit, reserved, Modify (u32), T (i16), W (i16), Pos (i32), K_P (i16),
K_W (i16), low-rate command index and byte (u8 each), reserved (u32); CRC over 7 words.
ModifyBit is always `MODIFY_BIT_NONE` (0xFF, "modify nothing"): it selects one of the motor's
stored parameters for the Modify word to overwrite, and the vendor's encoder writes 0xFF in
every command; ReadBit and Modify are 0 as there.

*Fixed point: rounding, not truncation.* The vendor's encoder converts with a C cast (toward
zero) and divides Pos by 6.2832 instead of 2π; we round to nearest and use 2π. Both change a
field by at most one unit (1/256 N·m, 1/128 rad/s, 2π/16384 rad on the rotor, i.e. 0.042 mrad at
the output; 1/2048, 1/1024 of the gains): rounding halves the worst-case error and has no bias
toward zero (a truncated small T or W is always weaker than commanded), and 6.2832 would put
every position 2.6 ppm off (a 0.17-unit error at 10 rotor turns). Where the scaled value is a
whole number, both give the same bytes (`tests/test_hardware_safety.py` has a worked packet).
Reply layout: mode, read bit, temperature (i8, °C), error (u8), read (u32), T (i16), W (i16),
LW (f32), W2 (i16), LW2 (f32), Acc (i16), OutAcc (i16), Pos (i32), Pos2 (i32), gyro[3],
acc[3], Fgyro[3], Facc[3], Fmag[3] (i16 each), Ftemp (u8), Force16 (i16), Force8 (i8),
FError (u8), reserved (i8); CRC over 18 words.
"""

import dataclasses
import math
import struct

HEADER = b"\xfe\xee"
BROADCAST_ID = 0xBB
#: The command's ModifyBit (byte 5) meaning "modify no stored parameter": the vendor SDK's
#: default, written in every command; any other value selects a parameter for the Modify word.
MODIFY_BIT_NONE = 0xFF
MODE_IDLE, MODE_OPEN_LOOP, MODE_FOC = 0, 5, 10
COMMAND_SIZE, REPLY_SIZE = 34, 78
_HEAD = struct.Struct("<2sBB")
_COMMAND = struct.Struct("<BBBBIhhihhBBI")
_REPLY = struct.Struct("<BBbBIhhfhfhhii3h3h3h3h3hBhbBb")
_CRC = struct.Struct("<I")
KP_SCALE, KD_SCALE = 26.07, 100.0  # output → rotor gain factors beyond N² (vendor SDK)
POS_SCALE = 16384.0 / (2.0 * math.pi)
assert _HEAD.size + _COMMAND.size + _CRC.size == COMMAND_SIZE
assert _HEAD.size + _REPLY.size + _CRC.size == REPLY_SIZE


class ProtocolError(ValueError):
    """A packet that is too short, badly framed, or fails its CRC."""


def crc32_words(data: bytes) -> int:
    """The A1's CRC32 over ``data`` (a multiple of 4 bytes) as little-endian 32-bit words."""
    if len(data) % 4:
        raise ValueError("crc32_words needs whole 32-bit words")
    crc, poly = 0xFFFFFFFF, 0x04C11DB7
    for (word,) in struct.iter_unpack("<I", data):
        bit = 1 << 31
        for _ in range(32):
            crc = ((crc << 1) ^ poly) if crc & 0x80000000 else (crc << 1)
            crc &= 0xFFFFFFFF
            if word & bit:
                crc ^= poly
            bit >>= 1
    return crc


def _int(value: float, bits: int, name: str) -> int:
    n = int(round(value))
    limit = 1 << (bits - 1)
    if not -limit <= n < limit:
        raise ProtocolError(f"{name} = {value!r} does not fit the packet's int{bits} field")
    return n


@dataclasses.dataclass
class RotorCommand:
    """One motor's command, rotor side, SI units."""

    mode: int
    tau: float   # [N·m]
    dq: float    # [rad/s]
    q: float     # [rad]
    kp: float    # [N·m/rad] (the motor's own scale: see `to_rotor`)
    kd: float


@dataclasses.dataclass
class RotorReply:
    """One motor's reply, rotor side, SI units."""

    motor_id: int
    mode: int
    temperature: float  # [°C]
    error: int
    tau: float
    dq: float
    q: float


def to_rotor(q, dq, kp, kd, tau, gear_ratio: float, passive: bool = False) -> RotorCommand:
    """An output-side command → the motor's rotor-side command."""
    n = gear_ratio
    return RotorCommand(MODE_IDLE if passive else MODE_FOC, tau / n, dq * n, q * n,
                        kp / n ** 2 / KP_SCALE, kd / n ** 2 * KD_SCALE)


def from_rotor(reply: RotorReply, gear_ratio: float) -> tuple[float, float, float]:
    """A reply's (q, dq, τ), output side."""
    n = gear_ratio
    return reply.q / n, reply.dq / n, reply.tau * n


def encode_command(motor_id: int, command: RotorCommand) -> bytes:
    """The 34-byte packet."""
    body = _HEAD.pack(HEADER, motor_id, 0) + _COMMAND.pack(
        command.mode, MODIFY_BIT_NONE, 0, 0, 0, _int(command.tau * 256, 16, "T"),
        _int(command.dq * 128, 16, "W"), _int(command.q * POS_SCALE, 32, "Pos"),
        _int(command.kp * 2048, 16, "K_P"), _int(command.kd * 1024, 16, "K_W"), 0, 0, 0)
    return body + _CRC.pack(crc32_words(body[:28]))


def modify_bit(packet: bytes) -> int:
    """The ModifyBit (byte 5) of a command packet (`MODIFY_BIT_NONE` in every one we send)."""
    return packet[_HEAD.size + 1]


def decode_command(packet: bytes) -> tuple[int, RotorCommand]:
    """(motor id, command) of a 34-byte packet; raises ProtocolError."""
    body = _check(packet, COMMAND_SIZE, 28)
    _, motor_id, _ = _HEAD.unpack_from(body)
    mode, _, _, _, _, t, w, pos, k_p, k_w, _, _, _ = _COMMAND.unpack_from(body, _HEAD.size)
    return motor_id, RotorCommand(mode, t / 256, w / 128, pos / POS_SCALE, k_p / 2048,
                                  k_w / 1024)


def encode_reply(motor_id: int, mode: int, temperature: float, error: int, tau: float,
                 dq: float, q: float) -> bytes:
    """The 78-byte reply (what a motor, or the emulator, sends)."""
    fields = [mode, 0, _int(temperature, 8, "Temp"), error, 0, _int(tau * 256, 16, "T"),
              _int(dq * 128, 16, "W"), float(dq), 0, 0.0, 0, 0,
              _int(q * POS_SCALE, 32, "Pos"), 0, *[0] * 15, 0, 0, 0, 0, 0]
    body = _HEAD.pack(HEADER, motor_id, 0) + _REPLY.pack(*fields)
    return body + _CRC.pack(crc32_words(body[:72]))


def decode_reply(packet: bytes) -> RotorReply:
    """A 78-byte reply; raises ProtocolError."""
    body = _check(packet, REPLY_SIZE, 72)
    _, motor_id, _ = _HEAD.unpack_from(body)
    values = _REPLY.unpack_from(body, _HEAD.size)
    mode, _, temperature, error, _, t, w = values[:7]
    pos = values[12]
    return RotorReply(motor_id, mode, float(temperature), error, t / 256, w / 128,
                      pos / POS_SCALE)


def _check(packet: bytes, size: int, crc_bytes: int) -> bytes:
    if len(packet) != size:
        raise ProtocolError(f"packet of {len(packet)} bytes, expected {size}")
    if packet[:2] != HEADER:
        raise ProtocolError(f"bad header {packet[:2].hex()}")
    (crc,) = _CRC.unpack_from(packet, size - 4)
    if crc != crc32_words(packet[:crc_bytes]):
        raise ProtocolError("CRC mismatch")
    return packet


__all__ = ["crc32_words", "encode_command", "decode_command", "encode_reply", "decode_reply",
           "to_rotor", "from_rotor", "RotorCommand", "RotorReply", "ProtocolError",
           "MODE_IDLE", "MODE_FOC", "COMMAND_SIZE", "REPLY_SIZE", "BROADCAST_ID",
           "MODIFY_BIT_NONE", "modify_bit"]

"""Walking metrics (SPEC §6.1): stability value, travel distance, displacement, speed, falls.

All take time series sampled at a fixed rate from the middle segment (roll α, pitch β [rad];
position x, y [m] in the ground plane).
"""

import dataclasses

import numpy as np

LOG_RATE_HZ = 50.0  # [Hz] walks' metrics and plots are computed from samples at this rate
FALL_TILT = 0.5  # [rad] middle-segment tilt that counts as a fall (SPEC / issue)


def stability_value(roll, pitch) -> float:
    """S = (1/N) Σ_t (|Δα_t| + |Δβ_t|) + max|α| + max|β| over N steps; lower is steadier.

    The thesis prints the differences without absolute values, which telescopes to nearly
    zero; SPEC §6.1 restores them.
    """
    roll, pitch = np.asarray(roll, float), np.asarray(pitch, float)
    if roll.shape != pitch.shape or roll.ndim != 1 or len(roll) < 2:
        raise ValueError("stability_value needs two equal 1-D series of at least 2 samples")
    steps = np.abs(np.diff(roll)) + np.abs(np.diff(pitch))
    return float(steps.mean() + np.abs(roll).max() + np.abs(pitch).max())


def travel_distance(xy) -> float:
    """d = Σ_t √(Δx_t² + Δy_t²): the length of the ground track [m]."""
    xy = np.asarray(xy, float)
    return float(np.sum(np.linalg.norm(np.diff(xy[:, :2], axis=0), axis=1)))


def net_displacement(xy, heading: float = 0.0) -> np.ndarray:
    """(forward, left) displacement [m] from the first to the last sample, in the frame of the
    initial `heading` (yaw [rad])."""
    xy = np.asarray(xy, float)
    d = xy[-1, :2] - xy[0, :2]
    c, s = np.cos(heading), np.sin(heading)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


def mean_forward_speed(xy, duration: float, heading: float = 0.0) -> float:
    """Net forward displacement over the duration [m/s]."""
    return float(net_displacement(xy, heading)[0] / duration)


def tilt(roll, pitch) -> np.ndarray:
    """Angle between the body's z axis and the vertical, from roll and pitch [rad]."""
    return np.arccos(np.clip(np.cos(roll) * np.cos(pitch), -1.0, 1.0))


def detect_fall(roll, pitch, body_contact=None) -> str | None:
    """Why the robot fell ("tilt" beyond FALL_TILT or "body_contact"), or None."""
    if np.any(tilt(np.asarray(roll), np.asarray(pitch)) > FALL_TILT):
        return "tilt"
    if body_contact is not None and np.any(body_contact):
        return "body_contact"
    return None


def detect_fall_now(roll: float, pitch: float, body_contact: bool) -> str | None:
    """`detect_fall` of one instant (scalars: the envs' check at every policy step)."""
    c = np.cos(roll) * np.cos(pitch)
    if c == c:  # NaN stays NaN (no fall by tilt), as np.clip leaves it
        c = min(1.0, max(-1.0, c))
    if np.arccos(c) > FALL_TILT:
        return "tilt"
    return "body_contact" if body_contact else None


def turning_radius(xy) -> float:
    """Radius [m] of the least-squares circle through a ground track (inf if straight)."""
    xy = np.asarray(xy, float)[:, :2]
    spread = np.linalg.svd(xy - xy.mean(axis=0), compute_uv=False)
    if len(xy) < 3 or spread[-1] <= 1e-9 * max(spread[0], 1e-12):
        return float("inf")  # collinear: a straight track
    # x² + y² + D x + E y + F = 0, linear in (D, E, F).
    A = np.column_stack([xy, np.ones(len(xy))])
    b = -(xy ** 2).sum(axis=1)
    (D, E, F), *_ = np.linalg.lstsq(A, b, rcond=None)
    radius_sq = (D * D + E * E) / 4 - F
    if not np.isfinite(radius_sq) or radius_sq <= 0:
        return float("inf")
    radius = float(np.sqrt(radius_sq))
    return radius if radius < 1e4 else float("inf")


def roll_pitch_yaw(quaternion_wxyz) -> np.ndarray:
    """Roll, pitch, yaw [rad] (R = R_z(yaw)·R_y(pitch)·R_x(roll)) of quaternions (..., 4)."""
    q = np.asarray(quaternion_wxyz, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


@dataclasses.dataclass
class WalkResult:
    """One walking run: its metrics and the series they came from (sampled at LOG_RATE_HZ)."""

    gait: str
    duration_s: float
    stability_value: float
    travel_distance_m: float
    net_displacement_m: tuple  # (forward x, left y) in the start heading's frame
    mean_speed_mps: float
    fell: bool
    fall_reason: str | None
    fall_time_s: float | None
    realtime_factor: float
    times: np.ndarray
    base_positions: np.ndarray  # (N, 3) middle segment in World [m]
    base_roll_pitch_yaw: np.ndarray  # (N, 3) [rad]
    setpoints: np.ndarray  # (N, 15) CPG set-points [rad]
    stance_weight: np.ndarray  # (N, 4) λ per leg
    joint_positions: np.ndarray  # (N, nq − 7) the robot's joint angles [rad]

    def summary(self) -> dict:
        """The JSON object of `tqbot walk --json`."""
        return dict(gait=self.gait, duration_s=self.duration_s,
                    stability_value=self.stability_value,
                    travel_distance_m=self.travel_distance_m,
                    net_displacement_m=list(self.net_displacement_m),
                    mean_speed_mps=self.mean_speed_mps, fell=self.fell,
                    fall_reason=self.fall_reason, realtime_factor=self.realtime_factor)


__all__ = ["WalkResult", "LOG_RATE_HZ", "roll_pitch_yaw", "stability_value", "travel_distance",
           "net_displacement", "mean_forward_speed", "tilt", "detect_fall", "turning_radius",
           "FALL_TILT"]

"""Leg forward and inverse kinematics (SPEC §3) and the controller-angle ↔ model-joint mapping.

Conventions (all in one place, here):

* Leg order everywhere: LF, LR, RF, RR (index 0..3). Joint order within a leg: shoulder (ab/ad,
  axis +x of the body), hip (axis +y), knee (axis +y). These are the *model joint angles* q, the
  coordinates of the URDF joints, with q = 0 the straight leg hanging down under its hip and the
  shoulder–hip link l1 pointing horizontally outward.
* Each leg's *hip frame* H is fixed to its segment (front segment for LF/RF, rear for LR/RR),
  axes parallel to the segment's (x forward, y left, z up), origin on the shoulder axis at the
  shoulder joint. Foot positions p_HF are expressed in it.
* The modified-DH chain of SPEC §3 describes the left leg. Its base frame 0 has x0 = −z_H (down),
  y0 = +y_H (outward), z0 = +x_H (the shoulder axis), so that the DH angles θ1, θ2, θ3 *are* the
  left legs' model angles. A right leg is the mirror image across the sagittal plane: its target
  is mirrored (y → −y), solved as a left leg, and its shoulder angle negated (a rotation about an
  axis lying in the mirror plane changes sense; rotations about y do not).
* The knee bends backward ("dog full knee", thesis): the IK takes sin θ3 ≤ 0, the knee apex
  behind the hip–foot line.
* *Controller angles* θ (the CPG's outputs, SPEC §4) are model angles measured from the standing
  pose with a sign per joint: q = q_stand + sign · θ. Signs (assumed reading of "clockwise
  positive on the left legs, right legs mirrored"): hip and knee −1 on every leg (positive swings
  the foot forward, seen from the left side clockwise), shoulder +1 on left legs and −1 on right
  legs (positive abducts, i.e. moves the foot outward, on both sides).
"""

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

LEG_NAMES = ("LF", "LR", "RF", "RR")
JOINT_NAMES = ("shoulder", "hip", "knee")
#: +1 for the left legs, −1 for the right legs, in leg order.
LEG_SIDE = np.array([1.0, 1.0, -1.0, -1.0])
#: Legs on the front segment (True) or the rear segment (False), in leg order.
LEG_IS_FRONT = np.array([True, False, True, False])


class UnreachableFootTarget(ValueError):
    """A foot target outside a leg's workspace."""


@dataclass(frozen=True)
class LegLengths:
    """Link lengths of SPEC §3 [m]."""

    l1: float  # shoulder-to-hip offset along the hip axis
    l2: float  # thigh
    l3: float  # calf

    @staticmethod
    def from_scenario(leg) -> "LegLengths":
        """From a `scenario.Leg`."""
        return LegLengths(leg.shoulder_hip_offset, leg.thigh_length, leg.calf_length)


# --- The DH chain of the left leg ------------------------------------------------------------


def dh_link_transform(alpha: float, a: float, theta: float, d: float) -> np.ndarray:
    """One modified-DH link transform T = R_x(α) D_x(a) R_z(θ) D_z(d) (4 × 4)."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array([[ct, -st, 0.0, a],
                     [ca * st, ca * ct, -sa, -sa * d],
                     [sa * st, sa * ct, ca, ca * d],
                     [0.0, 0.0, 0.0, 1.0]])


def dh_chain_transforms(theta: np.ndarray, lengths: LegLengths) -> list[np.ndarray]:
    """The four link transforms of SPEC §3's DH table, for one leg's angles θ (3,)."""
    t1, t2, t3 = theta
    return [dh_link_transform(0.0, 0.0, t1, 0.0),
            dh_link_transform(-np.pi / 2, 0.0, t2, lengths.l1),
            dh_link_transform(0.0, lengths.l2, t3, 0.0),
            dh_link_transform(0.0, lengths.l3, 0.0, 0.0)]


def dh_forward(theta: np.ndarray, lengths: LegLengths) -> np.ndarray:
    """Foot position in DH frame 0 for angles θ (..., 3): the closed form of the DH product."""
    theta = np.asarray(theta, dtype=float)
    t1, t2, t3 = theta[..., 0], theta[..., 1], theta[..., 2]
    l1, l2, l3 = lengths.l1, lengths.l2, lengths.l3
    c1, s1 = np.cos(t1), np.sin(t1)
    reach = l2 * np.cos(t2) + l3 * np.cos(t2 + t3)  # "a" of SPEC §3, distance in the leg plane
    return np.stack([c1 * reach - s1 * l1,
                     s1 * reach + c1 * l1,
                     -(l2 * np.sin(t2) + l3 * np.sin(t2 + t3))], axis=-1)


def dh_inverse(p: np.ndarray, lengths: LegLengths, leg_names=None,
               reported_targets=None) -> np.ndarray:
    """DH angles (..., 3) reaching foot positions p (..., 3) in frame 0, backward knee.

    Uses the corrected formulas of SPEC §3 (eq. 3.16 with c1·py, the 2 in 2·l2·l3·c3, and the
    a² + pz² denominator).

    Raises:
        UnreachableFootTarget: naming the leg (from ``leg_names``, shaped like p[..., 0]), the
            target (``reported_targets`` if given, else p) and by how far it lies outside the
            workspace.
    """
    p = np.asarray(p, dtype=float)
    shown = p if reported_targets is None else np.asarray(reported_targets, dtype=float)
    px, py, pz = p[..., 0], p[..., 1], p[..., 2]
    l1, l2, l3 = lengths.l1, lengths.l2, lengths.l3
    if not np.all(np.isfinite(p)):
        _raise_unreachable(~np.all(np.isfinite(p), axis=-1), leg_names, "is not finite", shown)
    planar_sq = px**2 + py**2 - l1**2
    if np.any(planar_sq < 0):
        bad = planar_sq < 0
        depth = l1 - np.sqrt(px**2 + py**2)
        _raise_unreachable(bad, leg_names, "lies inside the shoulder-hip offset cylinder by "
                           "{:.4f} m", shown, depth)
    c3 = (px**2 + py**2 + pz**2 - l1**2 - l2**2 - l3**2) / (2 * l2 * l3)
    if np.any(np.abs(c3) > 1):
        distance = np.sqrt(planar_sq + pz**2)  # hip-joint-to-foot distance
        too_far = distance - (l2 + l3)
        too_near = abs(l2 - l3) - distance
        bad = np.abs(c3) > 1
        excess = np.where(too_far > 0, too_far, too_near)
        word = np.where(too_far > 0, "beyond the leg's reach", "closer than the leg can fold")
        _raise_unreachable(bad, leg_names, "is {:.4f} m " + "{}", shown, excess, word)
    theta1 = np.arctan2(py, px) - np.arctan2(l1, np.sqrt(planar_sq))
    theta3 = np.arctan2(-np.sqrt(1 - c3**2), c3)  # sin θ3 ≤ 0: the backward-bending knee
    c1, s1 = np.cos(theta1), np.sin(theta1)
    a = c1 * px + s1 * py
    k = l3 + l2 * np.cos(theta3)
    l_ = l2 * np.sin(theta3)
    denominator = a**2 + pz**2
    s23 = (l_ * a - k * pz) / denominator
    c23 = (k * a + l_ * pz) / denominator
    theta2 = np.arctan2(s23, c23) - theta3
    return np.stack([theta1, _wrap(theta2), theta3], axis=-1)


def _wrap(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


def _raise_unreachable(bad, leg_names, message, p, *values):
    index = tuple(np.argwhere(bad)[0])
    if leg_names is not None:
        name = np.broadcast_to(np.asarray(leg_names), bad.shape)[index]
    else:
        name = f"at index {index}" if index else "(single)"
    details = message.format(*(np.broadcast_to(v, bad.shape)[index] for v in values))
    raise UnreachableFootTarget(
        f"foot target for leg {name} at {np.round(p[index], 4).tolist()} m {details}")


def dh_jacobian(theta: np.ndarray, lengths: LegLengths) -> np.ndarray:
    """∂p/∂θ of dh_forward, shape (..., 3, 3), columns per joint."""
    theta = np.asarray(theta, dtype=float)
    t1, t2, t3 = theta[..., 0], theta[..., 1], theta[..., 2]
    l1, l2, l3 = lengths.l1, lengths.l2, lengths.l3
    c1, s1 = np.cos(t1), np.sin(t1)
    reach = l2 * np.cos(t2) + l3 * np.cos(t2 + t3)
    d_reach_2 = -(l2 * np.sin(t2) + l3 * np.sin(t2 + t3))
    d_reach_3 = -l3 * np.sin(t2 + t3)
    zero = np.zeros_like(t1)
    col1 = np.stack([-s1 * reach - c1 * l1, c1 * reach - s1 * l1, zero], axis=-1)
    col2 = np.stack([c1 * d_reach_2, s1 * d_reach_2, -reach], axis=-1)
    col3 = np.stack([c1 * d_reach_3, s1 * d_reach_3, -l3 * np.cos(t2 + t3)], axis=-1)
    return np.stack([col1, col2, col3], axis=-1)


# --- All four legs in model coordinates ------------------------------------------------------

# p_0 = _H_TO_DH @ p_H for a left leg (x0 = −z_H, y0 = y_H, z0 = x_H).
_H_TO_DH = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
# Mirror across the sagittal plane, applied to a right leg's vectors.
_MIRROR = np.diag([1.0, -1.0, 1.0])
# Model angle = DH angle · this, per leg (the right shoulders change sense).
_DH_TO_MODEL_SIGN = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0],
                              [-1.0, 1.0, 1.0], [-1.0, 1.0, 1.0]])


def _leg_to_dh(p_H: np.ndarray) -> np.ndarray:
    mirrored = p_H * np.where(LEG_SIDE[:, None] > 0, 1.0, np.diag(_MIRROR))
    return mirrored @ _H_TO_DH.T


def forward_kinematics(q: np.ndarray, lengths: LegLengths) -> np.ndarray:
    """Foot positions p_HF (..., 4, 3) of all legs, in their hip frames, from model angles q."""
    q = np.asarray(q, dtype=float)
    p0 = dh_forward(q * _DH_TO_MODEL_SIGN, lengths)
    p_H = p0 @ _H_TO_DH  # inverse of the orthonormal map
    return p_H * np.where(LEG_SIDE[:, None] > 0, 1.0, np.diag(_MIRROR))


def inverse_kinematics(p_HF: np.ndarray, lengths: LegLengths) -> np.ndarray:
    """Model angles q (..., 4, 3) placing the feet at p_HF (..., 4, 3) in their hip frames.

    Raises:
        UnreachableFootTarget: a target outside its leg's workspace; names the leg.
    """
    p_HF = np.asarray(p_HF, dtype=float)
    theta = dh_inverse(_leg_to_dh(p_HF), lengths, leg_names=np.array(LEG_NAMES),
                       reported_targets=p_HF)
    return theta * _DH_TO_MODEL_SIGN


def foot_jacobian(q: np.ndarray, lengths: LegLengths) -> np.ndarray:
    """∂p_HF/∂q (..., 4, 3, 3) for model angles q (..., 4, 3)."""
    q = np.asarray(q, dtype=float)
    j0 = dh_jacobian(q * _DH_TO_MODEL_SIGN, lengths)
    mirror = np.where(LEG_SIDE[:, None] > 0, 1.0, np.diag(_MIRROR))  # (4, 3)
    j_H = np.einsum("ji,...jk->...ik", _H_TO_DH, j0)
    return j_H * mirror[:, :, None] * _DH_TO_MODEL_SIGN[:, None, :]


# --- Controller convention -------------------------------------------------------------------

#: q = q_stand + CONTROLLER_SIGN · θ, per leg and joint (see the module docstring).
CONTROLLER_SIGN = np.array([[1.0, -1.0, -1.0], [1.0, -1.0, -1.0],
                            [-1.0, -1.0, -1.0], [-1.0, -1.0, -1.0]])


def standing_foot_positions(lengths: LegLengths, leg_height: float) -> np.ndarray:
    """Feet straight below the hip joints, leg_height below the shoulder axis: p_HF (4, 3)."""
    p = np.zeros((4, 3))
    p[:, 1] = LEG_SIDE * lengths.l1
    p[:, 2] = -leg_height
    return p


def standing_leg_angles(scenario) -> np.ndarray:
    """Model joint angles (4, 3) of the scenario's IK standing pose (feet below the hips)."""
    lengths = LegLengths.from_scenario(scenario.robot.leg)
    return inverse_kinematics(standing_foot_positions(lengths, scenario.stand.leg_height),
                              lengths)


class ControllerJointMap:
    """The one place where controller angles θ become model joint angles q and back.

    Args:
        standing_q: model angles (4, 3) of the pose where every controller angle is zero.
    """

    def __init__(self, standing_q: np.ndarray):
        self.standing_q = np.array(standing_q, dtype=float).reshape(4, 3)

    @staticmethod
    def from_scenario(scenario) -> "ControllerJointMap":
        """With the scenario's IK standing pose as the controller's zero."""
        return ControllerJointMap(standing_leg_angles(scenario))

    def to_model(self, theta: np.ndarray) -> np.ndarray:
        """Controller angles (..., 4, 3), leg-major → model angles (..., 4, 3)."""
        return self.standing_q + CONTROLLER_SIGN * np.asarray(theta)

    def to_controller(self, q: np.ndarray) -> np.ndarray:
        """Model angles (..., 4, 3) → controller angles (..., 4, 3)."""
        return CONTROLLER_SIGN * (np.asarray(q) - self.standing_q)

    @staticmethod
    def from_joint_major(theta12: np.ndarray) -> np.ndarray:
        """CPG order (4 shoulders, 4 hips, 4 knees, legs LF LR RF RR) → leg-major (4, 3)."""
        return np.asarray(theta12).reshape(3, 4).T

    @staticmethod
    def to_joint_major(theta_leg_major: np.ndarray) -> np.ndarray:
        """Leg-major (4, 3) → CPG order (12,)."""
        return np.asarray(theta_leg_major).T.reshape(12)


class LegInverseKinematics(LeafSystem):
    """Foot position targets → leg joint position targets.

    .. pydrake_system::

        name: LegInverseKinematics
        input_ports:
        - foot_positions
        output_ports:
        - joint_positions

    ``foot_positions`` (12): p_HF [m] of each leg in its hip frame, legs LF, LR, RF, RR, three
    entries (x, y, z) each. ``joint_positions`` (12): model joint angles [rad], legs in the same
    order, (shoulder, hip, knee) each — the leg part of the actuator order.

    An unreachable target raises UnreachableFootTarget naming the leg and the distance out of
    reach (the simulation stops with it) rather than emitting NaN.
    """

    def __init__(self, lengths: LegLengths):
        super().__init__()
        self._lengths = lengths
        self._foot_positions = self.DeclareVectorInputPort("foot_positions", 12)
        self.DeclareVectorOutputPort("joint_positions", 12, self.CalcJointPositions)

    def CalcJointPositions(self, context, output: BasicVector):
        p = self._foot_positions.Eval(context).reshape(4, 3)
        output.SetFromVector(inverse_kinematics(p, self._lengths).reshape(12))

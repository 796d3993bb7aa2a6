"""Spine cable statics (SPEC §2.3): from a desired spine posture to wire tensions and winch angles.

Conventions (tested in ``tests/test_spine_statics.py``):

* A posture is (roll, pitch, yaw) [rad] of the front segment relative to the middle segment, the
  middle held fixed. Its rotation is R = R_y(pitch)·R_x(roll)·R_z(yaw) — the thesis's printed
  matrix (its label "R_YZZ" is a typo for Y-X-Z) and the order of the model's spine joints
  (``front_spine_pitch`` → ``_roll`` → ``_yaw``).
* Points are in the front joint's frame Σ0 (centre of the gap; x forward, y left, z up; axes
  those of the middle segment). Wire i runs from outlet A_i on the middle segment to its
  attachment B_i on the front segment (B = U, U, Q, P for wires 1–4); l_i = B_i − A_i,
  p_i = l_i/‖l_i‖ and w_i = A_i × p_i, W = [w_1 … w_4].
* A wire of tension T_i pulls the front segment toward its outlet, so the wires' torque on the
  front segment about Σ0 is −W·T. Equilibrium with an external torque t_ext (passive springs,
  gravity) on the front segment is W·T = t_ext, i.e. the thesis's W·F_t + F_d = 0 with
  F_d = −t_ext (the thesis sets F_d = 0).
* Vector closure: every three columns of W independent and some β > 0 with W·β = 0. With four
  wires in three dimensions the null space is one line, β̂ = [−N⁻¹w_4; 1] (N = [w_1 w_2 w_3]),
  and the *closure margin* min(β̂)/max(β̂) is positive exactly under closure. SPEC §2.2 asks the
  placement to keep it ≥ 1/3 over the workspace.
* Tensions: the thesis's distribution [−N⁻¹(w_4 τ_4 + F_d); τ_4], with τ_4 chosen so the
  tautest wire's unloaded tension strains it by ρ_base (the thesis's pretension ratio) and, under
  load, raised until no wire falls below its unloaded share. The wire's stretch is Δl_i = T_i/k
  and its commanded (unstretched) length ‖l_i‖ − Δl_i. (The thesis writes Δl_i = ‖l_i‖·ρ_i with
  ρ_i = ρ_base·τ_i/τ_base; the two agree when k·‖l_i‖ is the same for every wire. We keep
  Δl_i = T_i/k so the simulated wires carry the tensions the statics assumed; ρ_i = Δl_i/‖l_i‖
  is reported.)
* Winch angle: ψ_i = (L0_i − ℓ0_i)/r_w, with L0_i the neutral geometric length (a wire is just
  taut at ψ = 0 in the neutral posture) and ℓ0_i the commanded rest length.

The rear joint: configuration 1's wires are the front's mirrored through the middle segment's
mid-plane, configuration 2's are translated (outlets on the rear segment, the shared point on
the middle); `rear_posture` gives the rear segment's posture that the same wire lengths produce.
"""

import dataclasses

import numba
import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

NUM_WIRES = 4
WIRE_NAMES = ("wire_1", "wire_2", "wire_3", "wire_4")  # top-left, top-right, bottom-left, -right
_MIRROR_X = np.diag([-1.0, 1.0, 1.0])


class SpineStaticsError(ValueError):
    """A spine posture the cables cannot hold (outside vector closure, or N singular)."""


@dataclasses.dataclass(frozen=True)
class SpineGeometry:
    """Wire outlets and attachments of one spine joint in its frame Σ0, neutral posture.

    Attributes:
        outlets: (4, 3) [m] A_1 … A_4, on the body that does not rotate in the statics.
        attachments: (4, 3) [m] B_1 … B_4 (U, U, Q, P) on the body that rotates by R.
    """

    outlets: np.ndarray
    attachments: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "outlets", np.ascontiguousarray(self.outlets, dtype=float))
        object.__setattr__(self, "attachments", np.ascontiguousarray(self.attachments,
                                                                     dtype=float))
        object.__setattr__(self, "_neutral", np.linalg.norm(self.attachments - self.outlets,
                                                            axis=1))

    def neutral_lengths(self) -> np.ndarray:
        """‖B_i − A_i‖ (4) in the neutral posture: the rest lengths at winch angle 0 [m]."""
        return self._neutral

    @staticmethod
    def from_scenario(scenario) -> "SpineGeometry":
        """The front joint's geometry for the scenario's spine configuration (its gap)."""
        cables = scenario.robot.spine.cables
        half_gap = scenario.robot.spine.variant().gap / 2
        ax = -(half_gap + cables.outlet_depth)
        bx = half_gap + cables.attachment_depth
        outlets = np.array([[ax, cables.top_outlet_y, cables.top_outlet_z],
                            [ax, -cables.top_outlet_y, cables.top_outlet_z],
                            [ax, cables.bottom_y, cables.bottom_z],
                            [ax, -cables.bottom_y, cables.bottom_z]])
        attachments = np.array([[bx, 0.0, cables.top_attachment_z],
                                [bx, 0.0, cables.top_attachment_z],
                                [bx, cables.bottom_y, cables.bottom_z],
                                [bx, -cables.bottom_y, cables.bottom_z]])
        return SpineGeometry(outlets, attachments)


def spine_rotation(posture) -> np.ndarray:
    """R = R_y(pitch)·R_x(roll)·R_z(yaw) for posture (..., 3) = (roll, pitch, yaw); (..., 3, 3)."""
    posture = np.asarray(posture, dtype=float)
    flat = np.ascontiguousarray(posture.reshape(-1, 3))
    R = np.empty((len(flat), 3, 3))
    for k in range(len(flat)):
        R[k] = _rotation(flat[k])
    return R.reshape(posture.shape[:-1] + (3, 3))


@numba.njit(cache=True)
def _rotation(posture):
    """`spine_rotation` of one posture (the one place the formula is written)."""
    roll, pitch, yaw = posture[0], posture[1], posture[2]
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch),
                              np.cos(yaw), np.sin(yaw))
    # Rows of R_x(roll)·R_z(yaw), then R_y(pitch) mixes rows 0 and 2.
    r0 = np.array([cy, -sy, 0.0])
    r1 = np.array([cr * sy, cr * cy, -sr])
    r2 = np.array([sr * sy, sr * cy, cr])
    R = np.empty((3, 3))
    R[0] = cp * r0 + sp * r2
    R[1] = r1
    R[2] = -sp * r0 + cp * r2
    return R


def spine_posture(R) -> np.ndarray:
    """Inverse of `spine_rotation`: (roll, pitch, yaw) of R (..., 3, 3), |roll| < π/2."""
    R = np.asarray(R, dtype=float)
    roll = np.arcsin(np.clip(-R[..., 1, 2], -1.0, 1.0))
    pitch = np.arctan2(R[..., 0, 2], R[..., 2, 2])
    yaw = np.arctan2(R[..., 1, 0], R[..., 1, 1])
    return np.stack([roll, pitch, yaw], axis=-1)


def rear_posture(posture, configuration: int) -> np.ndarray:
    """The rear segment's posture (relative to the middle, rear joint frame) that the winch
    angles of a front `posture` produce.

    Configuration 1 mirrors the wires through the plane x = 0 of the middle segment: R_rear =
    M·R·M (M = diag(−1, 1, 1)), i.e. (roll, −pitch, −yaw) — roll turns both segments the same
    way. Configuration 2 translates them, so the middle plays the front's role over the rear:
    R_rear = Rᵀ — roll turns the rear opposite to the front. Pitch and yaw are symmetric (both
    ends droop, both ends bend to the same side) in both.
    """
    R = spine_rotation(posture)
    if configuration == 1:
        return spine_posture(_MIRROR_X @ R @ _MIRROR_X)
    if configuration == 2:
        return spine_posture(np.swapaxes(R, -1, -2))
    raise ValueError(f"spine configuration must be 1 or 2, got {configuration!r}")


def wire_vectors(geometry: SpineGeometry, posture):
    """Wire vectors l_i = R·B_i − A_i (4, 3) and lengths ‖l_i‖ (4,) at a posture."""
    R = spine_rotation(posture)
    vectors = geometry.attachments @ R.T - geometry.outlets
    return vectors, np.linalg.norm(vectors, axis=1)


def wire_structure_matrix(geometry: SpineGeometry, posture) -> np.ndarray:
    """W (3, 4): column i is A_i × p_i, p_i the unit vector from outlet to attachment."""
    W, lengths = np.empty((3, 4)), np.empty(4)
    _structure(np.asarray(posture, dtype=float), geometry.outlets, geometry.attachments, W,
               lengths)
    return W


@numba.njit(cache=True)
def _structure(posture, outlets, attachments, W, lengths):
    """W and the wire lengths ‖l_i‖ at a posture, written into the given arrays."""
    R = _rotation(posture)
    for i in range(4):
        a = outlets[i]
        l = R @ attachments[i] - a
        length = np.sqrt(l @ l)
        lengths[i] = length
        p = l / length
        W[0, i] = a[1] * p[2] - a[2] * p[1]
        W[1, i] = a[2] * p[0] - a[0] * p[2]
        W[2, i] = a[0] * p[1] - a[1] * p[0]


def closure_margin(W) -> float:
    """min(β̂)/max(β̂) of the null vector: > 0 under vector closure (1 = all wires equal).

    Returns −inf when some three columns of W are dependent (closure fails by definition).
    """
    _, margin, _ = _closure(np.ascontiguousarray(W, dtype=float))
    return float(margin)


@numba.njit(cache=True)
def _closure(W):
    """(status, margin, β̂) of W: status 0 under closure, 1 outside it, 2 when N is singular.

    Every three columns must be independent (3×3 determinants against a relative threshold);
    then β̂ = [−N⁻¹w_4; 1] and margin = min(β̂)/max(β̂).
    """
    scale = np.sqrt(np.sum(W * W))
    beta = np.ones(4)
    for drop in range(4):
        c = [k for k in range(4) if k != drop]
        x, y, z = W[:, c[0]], W[:, c[1]], W[:, c[2]]
        minor = (x[0] * (y[1] * z[2] - y[2] * z[1]) - x[1] * (y[0] * z[2] - y[2] * z[0])
                 + x[2] * (y[0] * z[1] - y[1] * z[0]))
        if abs(minor) <= 1e-9 * scale ** 3:
            return (2 if drop == 3 else 1), -np.inf, beta
    beta[:3] = -np.linalg.solve(W[:, :3].copy(), W[:, 3].copy())
    if beta.max() <= 0.0:
        return 1, -np.inf, beta
    margin = beta.min() / beta.max()
    return (0 if margin > 0.0 else 1), margin, beta


def tension_distribution(W, tau_4: float, external_torque=None) -> np.ndarray:
    """The thesis's distribution F_t = [−N⁻¹(w_4 τ_4 − t_ext); τ_4] solving W·F_t = t_ext.

    Args:
        W: the wire structure matrix (3, 4).
        tau_4: tension chosen for wire 4 [N].
        external_torque: t_ext (3) [N·m] on the rotating segment about Σ0 (F_d = −t_ext).
    """
    W = np.asarray(W, dtype=float)
    rhs = W[:, 3] * tau_4
    if external_torque is not None:
        rhs = rhs - np.asarray(external_torque, dtype=float)
    return np.append(-np.linalg.solve(W[:, :3], rhs), tau_4)


def passive_spring_torque(posture, stiffness_rpy) -> np.ndarray:
    """Torque (3) [N·m] of the spine joint's springs on the front segment about Σ0, middle frame.

    The springs act on the joint angles (pitch, roll, yaw) = (posture[1], posture[0],
    posture[2]) as τ_j = −K_j·q_j; the equivalent Cartesian torque t satisfies Jᵀ t = τ with J's
    columns the joint axes [e_y, R_y·e_x, R_y·R_x·e_z].
    """
    return _spring_torque(np.asarray(posture, dtype=float),
                          np.asarray(stiffness_rpy, dtype=float))


def gravity_torque(posture, mass: float, p_Com, gravity=(0.0, 0.0, -9.81)) -> np.ndarray:
    """Torque (3) [N·m] of gravity on the rotating segment (and what hangs on it) about Σ0.

    Args:
        posture: (roll, pitch, yaw).
        mass: [kg] of the rotating segment with everything it carries.
        p_Com: (3) its centre of mass in Σ0 at the neutral posture [m].
        gravity: in the middle segment's frame (the bench's middle is level).
    """
    return _gravity_torque(np.asarray(posture, dtype=float), float(mass),
                           np.asarray(p_Com, dtype=float), np.asarray(gravity, dtype=float))


@numba.njit(cache=True)
def _spring_torque(posture, stiffness_rpy):
    roll, pitch, yaw = posture[0], posture[1], posture[2]
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    J = np.array([[0.0, cp, sp * cr], [1.0, 0.0, -sr], [0.0, -sp, cp * cr]])
    tau = np.array([-stiffness_rpy[1] * pitch, -stiffness_rpy[0] * roll,
                    -stiffness_rpy[2] * yaw])
    return np.linalg.solve(J.T.copy(), tau)


@numba.njit(cache=True)
def _gravity_torque(posture, mass, p_com, gravity):
    c = _rotation(posture) @ p_com
    f = mass * gravity
    return np.array([c[1] * f[2] - c[2] * f[1], c[2] * f[0] - c[0] * f[2],
                     c[0] * f[1] - c[1] * f[0]])


@dataclasses.dataclass(frozen=True)
class SpineStatics:
    """Everything `solve_spine_statics` derives for one posture (SI units, wire order 1–4)."""

    posture: np.ndarray  # (3) roll, pitch, yaw [rad]
    W: np.ndarray  # (3, 4)
    margin: float  # closure margin min(β̂)/max(β̂)
    tensions: np.ndarray  # (4) [N]
    lengths: np.ndarray  # (4) geometric wire lengths ‖l_i‖ [m]
    stretch: np.ndarray  # (4) Δl_i [m]
    rest_lengths: np.ndarray  # (4) commanded unstretched lengths ‖l_i‖ − Δl_i [m]
    pretension_ratios: np.ndarray  # (4) Δl_i / ‖l_i‖
    winch_angles: np.ndarray  # (4) ψ_i [rad]


def solve_spine_statics(posture, geometry: SpineGeometry, stiffness: float,
                        pretension_ratio: float, winch_radius: float,
                        external_torque=None) -> SpineStatics:
    """Wire tensions, rest lengths and winch angles that hold the front segment at `posture`.

    Args:
        posture: (roll, pitch, yaw) [rad].
        geometry: the joint's `SpineGeometry`.
        stiffness: k of each wire [N/m].
        pretension_ratio: ρ_base, the unloaded strain of the tautest wire.
        winch_radius: r_w [m].
        external_torque: t_ext on the front segment about Σ0 [N·m] (passive springs, gravity).

    Raises:
        SpineStaticsError: the posture is outside vector closure or N is singular; the message
            names the posture and the margin.
    """
    posture = np.asarray(posture, dtype=float)
    if posture.shape != (3,) or not np.all(np.isfinite(posture)):
        raise SpineStaticsError(f"spine posture must be 3 finite angles, got {posture!r}")
    load = np.zeros(3) if external_torque is None else np.asarray(external_torque, float)
    W, tensions, lengths = np.empty((3, 4)), np.empty(4), np.empty(4)
    status, margin = _statics_kernel(posture, geometry.outlets, geometry.attachments,
                                     float(stiffness), float(pretension_ratio), load, W,
                                     tensions, lengths)
    if status != 0:
        degrees = np.round(np.degrees(posture), 2).tolist()
        raise SpineStaticsError(
            f"spine posture (roll, pitch, yaw) = {degrees} deg is outside vector closure "
            f"(margin {margin:.3g} <= 0): the wires cannot hold it without pushing"
            + ("; N = [w1 w2 w3] is singular" if status == 2 else ""))
    stretch = tensions / stiffness
    return SpineStatics(posture, W, margin, tensions, lengths, stretch, lengths - stretch,
                        stretch / lengths,
                        winch_angles(geometry, lengths, tensions, stiffness, winch_radius))


@numba.njit(cache=True)
def _statics_kernel(posture, outlets, attachments, stiffness, rho, load, W, tensions, lengths):
    """`solve_spine_statics`'s arithmetic (W, closure, tensions) for one posture, compiled.

    Writes W (3, 4), tensions (4) and lengths (4); returns (status, margin) with status 0 ok,
    1 outside vector closure, 2 N singular.
    """
    _structure(posture, outlets, attachments, W, lengths)
    status, margin, beta = _closure(W)
    if status != 0:
        return status, margin
    tautest = np.argmax(beta)
    tau_4 = stiffness * rho * lengths[tautest] / beta[tautest]
    N = W[:, :3].copy()
    # Raise τ_4 until no wire falls below its unloaded share τ_4·β̂_i.
    loaded = np.linalg.solve(N, load.copy())
    raise_by = 0.0
    for i in range(3):
        raise_by = max(raise_by, -loaded[i] / beta[i])
    tau_4 += raise_by
    tensions[:3] = -np.linalg.solve(N, W[:, 3] * tau_4 - load)
    tensions[3] = tau_4
    return 0, margin


def winch_angles(geometry: SpineGeometry, lengths, tensions, stiffness: float,
                 winch_radius: float) -> np.ndarray:
    """ψ_i = (L0_i − ℓ0_i)/r_w with rest length ℓ0_i = ‖l_i‖ − T_i/k [rad]."""
    return _winch_angles(geometry.neutral_lengths(), np.asarray(lengths, dtype=float),
                         np.asarray(tensions, dtype=float), float(stiffness),
                         float(winch_radius))


@numba.njit(cache=True)
def _winch_angles(neutral_lengths, lengths, tensions, stiffness, winch_radius):
    return (neutral_lengths - (lengths - tensions / stiffness)) / winch_radius


def closure_margin_grid(geometry: SpineGeometry, postures) -> np.ndarray:
    """Closure margin at each posture of an (..., 3) array (−inf where closure fails)."""
    postures = np.asarray(postures, dtype=float)
    flat = postures.reshape(-1, 3)
    margins = np.array([closure_margin(wire_structure_matrix(geometry, p)) for p in flat])
    return margins.reshape(postures.shape[:-1])


def statics_tick_setup(scenario, front_load=None):
    """(points, params, state, command): what `_tick_kernel` needs for a scenario, and the
    state (16) and winch command (20) it starts from (the neutral posture's statics).
    `SpineCableStatics` and the fast loop (`tqbot_drake.fast_loop`) tick the same kernel."""
    spine = scenario.robot.spine
    geometry = SpineGeometry.from_scenario(scenario)
    cables = spine.cables
    period = 1.0 / scenario.rates.control_rate_hz
    kp, kd = scenario.actuators.winch_kp, scenario.actuators.winch_kd
    v = spine.variant()
    # Everything a tick needs, packed for `_tick_kernel` (one compiled call per tick); the
    # front load is (mass, p_Com, gravity in the middle frame), zero when not given.
    mass, p_com, gravity = ((0.0, np.zeros(3), np.zeros(3)) if front_load is None else
                            (float(front_load[0]), front_load[1], [0.0, 0.0, -9.81]))
    points = np.vstack([geometry.outlets, geometry.attachments])
    params = np.concatenate([
        [cables.stiffness, cables.pretension_ratio, spine.winch_radius,
         cables.max_rotation_rate * period, period, kp, kd,
         scenario.actuators.effort_limit, float(cables.passive_compensation),
         float(front_load is not None), mass], p_com, gravity,
        [v.stiffness_roll, v.stiffness_pitch, v.stiffness_yaw],
        geometry.neutral_lengths()]).astype(float)
    neutral = solve_spine_statics(np.zeros(3), geometry, cables.stiffness,
                                  cables.pretension_ratio, spine.winch_radius,
                                  _external_load(np.zeros(3), params))
    # State: posture (3), winch angles (4), tensions (4), winch rates (4), status (1); and
    # the winch command it implies (20), a second group served by a C++ state output.
    initial = np.concatenate([np.zeros(3), neutral.winch_angles, neutral.tensions,
                              np.zeros(4), [0.0]])
    command = np.concatenate([neutral.winch_angles, np.zeros(4), np.full(4, kp),
                              np.full(4, kd), 2.0 * spine.winch_radius * neutral.tensions])
    return points, params, initial, command


class SpineCableStatics(LeafSystem):
    """Desired spine posture → rate-limited posture → statics → winch commands, at 300 Hz.

    .. pydrake_system::

        name: SpineCableStatics
        input_ports:
        - desired_posture
        output_ports:
        - winch_command
        - posture
        - winch_angles
        - tensions
        - status

    ``desired_posture`` (3): front-segment (roll, pitch, yaw) [rad] relative to the middle. Each
    control tick the commanded posture moves toward it by at most ``max_rotation_rate``·period
    (Euclidean norm of the change, so no axis exceeds the rate), the statics solve for it, and
    the outputs hold until the next tick:

    * ``winch_command`` (20): [ψ_des (4), ψ̇_des (4), k_p (4), k_d (4), τ_ff (4)] for the four
      winch actuators, τ_ff = r_w·(T_front + T_rear) balancing both wire ends (the rear's tension
      taken equal to the front's: exact for configuration 1's mirror without gravity);
    * ``posture`` (3): the rate-limited posture being held; ``winch_angles`` (4) ψ [rad];
      ``tensions`` (4) the statics' front-wire tensions [N];
    * ``status`` (1): 0 while every posture solved; 1 while the next posture would leave vector
      closure (or make N singular), 2 while it would need more winch torque than the motor's
      effort limit — in both cases the last valid command is held (the spine stops short
      rather than being driven toward an unreachable target).

    A NaN or infinite desired posture raises (it is a fault upstream, never held silently).

    Args:
        scenario: the `Scenario` (geometry, wire stiffness, pretension, winch gains and rates).
        front_load: optional (mass [kg], p_Com (3) in Σ0) of the front segment with its legs;
            when given, their weight is added to the load the wires balance (the gravity term
            the thesis lacked; valid on the bench, where the middle is level and the legs hang).
    """

    def __init__(self, scenario, front_load=None):
        super().__init__()
        spine = scenario.robot.spine
        self._geometry = SpineGeometry.from_scenario(scenario)
        self._cables = spine.cables
        self._winch_radius = spine.winch_radius
        self._period = 1.0 / scenario.rates.control_rate_hz
        self._points, self._params, initial, command = statics_tick_setup(scenario, front_load)
        self._state = self.DeclareDiscreteState(initial)
        self._command = self.DeclareDiscreteState(command)
        self._desired = self.DeclareVectorInputPort("desired_posture", 3)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
        self.DeclareStateOutputPort("winch_command", self._command)
        ticket = {self.xd_ticket()}
        for name, part in (("posture", slice(0, 3)), ("winch_angles", slice(3, 7)),
                           ("tensions", slice(7, 11)), ("status", slice(15, 16))):
            self.DeclareVectorOutputPort(
                name, part.stop - part.start,
                lambda context, output, part=part: output.SetFromVector(
                    context.get_discrete_state(self._state).get_value()[part]),
                prerequisites_of_calc=ticket)

    def external_torque(self, posture) -> np.ndarray:
        """The load t_ext the wires balance at `posture` (springs and/or gravity) [N·m]."""
        return _external_load(np.asarray(posture, dtype=float), self._params)

    def solve(self, posture) -> SpineStatics:
        """The statics this system applies at `posture` (raises SpineStaticsError)."""
        return solve_spine_statics(posture, self._geometry, self._cables.stiffness,
                                   self._cables.pretension_ratio, self._winch_radius,
                                   self.external_torque(posture))

    def _update(self, context, discrete_state):
        desired = self._desired.Eval(context)
        # Drake hands the update the current state: the kernel advances both groups in place.
        if not _tick_kernel(discrete_state.get_mutable_vector(self._state).get_mutable_value(),
                            discrete_state.get_mutable_vector(self._command).get_mutable_value(),
                            desired, self._points, self._params):
            raise ValueError(f"SpineCableStatics: desired spine posture {desired} is not finite")
        return EventStatus.Succeeded()


@numba.njit(cache=True)
def _external_load(posture, params):
    """The torque the wires balance at `posture`: the passive springs' (when params[8] is set)
    plus the front segment's weight (when params[9] is set); params as `_tick_kernel`'s."""
    load = np.zeros(3)
    if params[8] != 0.0:
        load += _spring_torque(posture, params[17:20])
    if params[9] != 0.0:
        load += _gravity_torque(posture, params[10], params[11:14], params[14:17])
    return load


@numba.njit(cache=True)
def _tick_kernel(x, command, desired, points, params):
    """One `SpineCableStatics` tick in place on its state x (16) and winch command (20).

    Rate-limits the posture toward `desired`, solves the statics with the springs' and/or the
    front segment's gravity load, and either takes the new posture (status 0) or holds the
    last one (status 1: outside closure or N singular; 2: beyond the winch effort limit).
    points: outlets (4 rows) then attachments (4); params: see `SpineCableStatics.__init__`.
    Returns False, changing nothing, when `desired` is not finite.
    """
    for i in range(3):
        if not np.isfinite(desired[i]):
            return False
    k, rho, r_w, max_step, period = params[0], params[1], params[2], params[3], params[4]
    kp, kd, effort_limit = params[5], params[6], params[7]
    step = desired - x[0:3]
    distance = np.sqrt(step[0] * step[0] + step[1] * step[1] + step[2] * step[2])
    target = desired.copy() if distance <= max_step else x[0:3] + step * (max_step / distance)
    load = _external_load(target, params)
    W, tensions, lengths = np.empty((3, 4)), np.empty(4), np.empty(4)
    status, _ = _statics_kernel(target, points[:4], points[4:], k, rho, load, W, tensions,
                                lengths)
    x[11:15] = 0.0  # winch rates: zero while holding
    if status != 0:
        x[15] = 1.0
    elif 2.0 * r_w * tensions.max() > effort_limit:
        x[15] = 2.0
    else:
        angles = _winch_angles(params[20:24], lengths, tensions, k, r_w)
        x[0:3] = target
        x[11:15] = (angles - x[3:7]) / period
        x[3:7] = angles
        x[7:11] = tensions
        x[15] = 0.0
    command[0:4] = x[3:7]
    command[4:8] = x[11:15]
    command[8:12] = kp
    command[12:16] = kd
    command[16:20] = 2.0 * r_w * x[7:11]  # τ_ff balancing both wire ends
    return True


def neutral_winch_command(scenario) -> np.ndarray:
    """(ψ, τ_ff) (4 each) holding the cable spine straight with its pretension (SPEC §2.3)."""
    # At the neutral posture the passive springs exert nothing: no load term needed.
    cables = scenario.robot.spine.cables
    statics = solve_spine_statics(np.zeros(3), SpineGeometry.from_scenario(scenario),
                                  cables.stiffness, cables.pretension_ratio,
                                  scenario.robot.spine.winch_radius)
    return statics.winch_angles, 2.0 * scenario.robot.spine.winch_radius * statics.tensions



__all__ = ["neutral_winch_command", "statics_tick_setup",
           "SpineGeometry", "SpineStaticsError", "SpineStatics", "SpineCableStatics",
           "spine_rotation", "spine_posture", "rear_posture", "wire_vectors",
           "wire_structure_matrix", "closure_margin", "winch_angles",
           "tension_distribution", "passive_spring_torque", "gravity_torque",
           "solve_spine_statics", "closure_margin_grid"]

"""The central pattern generator (SPEC §4): 16 modified phase oscillators, internal feedback,
five coupling topologies, and the gait library.

Oscillators: 0 reference (no output, never driven); 1, 2, 3 spine roll, pitch, yaw; 4–7
shoulders, 8–11 hips, 12–15 knees, each group in leg order LF, LR, RF, RR.

Dynamics (SPEC eqs. 4.7–4.13, corrected blend), for each oscillator i:

    φ̇_i = 2π f(v_i) + Σ_j w_ij sin(φ_j − φ_i − ϕ_ij),   ϕ_ij = ϕ_j − ϕ_i
    r_i^st → R_i^st, r_i^sw → R_i^sw at rate a_r;  x_i → X_i at rate a_x
    θ_i = (x_i + F^x_i) + (f(r_i) + F^r_i) cos(φ_i + F^v_i)
    f(r_i) = λ_i r_i^st + (1 − λ_i) r_i^sw,  f(v_i) likewise

*Flat-topped waveforms (ours, not the thesis's).* A gait may give an oscillator a flat-top
sharpness k ≥ 0 (``flat_top`` in its file): its cosine c = cos(φ + F^v) is then shaped to
s_k(c) = tanh(k·c) / tanh(k), the thesis's cosine at k = 0 (the limit), a rounded square wave
as k grows, with the same peaks (±1) and zeros. On a knee, whose swing term is the half cosine
from lift-off to touch-down (its phase a quarter cycle after its hip's), it holds the foot near
its highest for most of the swing instead of at mid-swing only: at k = 3 the knee is at 73 % of
its swing amplitude a tenth of the way into the swing, where the cosine gives 31 %.

*Discrete, at the control rate (300 Hz).* The CPG is a controller: on the robot it runs at the
300 Hz motor rate, and in simulation a continuous state would force the otherwise purely discrete
diagram (SAP plant, held commands) onto an error-controlled integrator. Amplitudes and offsets
are advanced with their exact exponential solution, x ← X + (x − X)·e^(−a·dt), so they match the
closed form at every tick; phases with forward Euler (the intrinsic term is exact; the coupling
error is O(dt²·w²) ≈ 2e-4 rad per tick at w = 4).

*The reference frequency.* The thesis runs the reference at 1 Hz in every gait, which cannot lock
a 1.3 Hz pace or a walk whose leg cycle lasts 0.5/0.4 + 0.5/1.6 = 1.5625 s (each tree link then
carries a steady error sin e = Δω/w). We run the reference, and the spine oscillators (which
have no stance/swing), at each gait's *leg cycle frequency* f_cycle = 1 / (0.5/f_st + 0.5/f_sw):
a leg spends half its phase circle in stance and half in swing, so this is exactly the frequency
at which an unperturbed leg oscillator turns. A gait file may override it
(``reference_frequency``).
"""

import bisect
import copy
from dataclasses import dataclass, field
from pathlib import Path

import numba
import numpy as np
import yaml
from pydrake.systems.framework import (
    BasicVector,
    Diagram,
    DiagramBuilder,
    EventStatus,
    LeafSystem,
)
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from tqbot_drake.errors import UserError

NUM_OSCILLATORS = 16
NUM_OUTPUTS = 15  # oscillators 1..15 produce set-points
FEEDBACK_SIZE = 3 * NUM_OUTPUTS
# Swing feedback (F^x_sw, F^r_sw): offsets and amplitudes added only in swing, weighted by
# (1 − λ) per leg — zero on the spine oscillators, whose λ is 1 (they have no swing).
SWING_FEEDBACK_SIZE = 2 * NUM_OUTPUTS
COUPLING_WEIGHT = 4.0  # w_ij on every connection (thesis)
AMPLITUDE_RATE = 20.0  # a_r [1/s] (thesis)
OFFSET_RATE = 20.0  # a_x [1/s] (thesis)
REFERENCE, ROLL, PITCH, YAW = 0, 1, 2, 3
SHOULDERS = np.arange(4, 8)
HIPS = np.arange(8, 12)
KNEES = np.arange(12, 16)
SPINE = np.array([ROLL, PITCH, YAW])
LEGS = ("LF", "LR", "RF", "RR")
JOINT_TYPES = ("roll", "pitch", "yaw", "shoulder", "hip", "knee")
OSCILLATOR_NAMES = ("reference", "roll", "pitch", "yaw",
                    *(f"{leg}_{joint}" for joint in ("shoulder", "hip", "knee") for leg in LEGS))
#: Leg (0..3) of each oscillator, −1 for the reference and the spine.
OSCILLATOR_LEG = np.array([-1, -1, -1, -1] + [0, 1, 2, 3] * 3)
GAITS_DIR = Path(__file__).resolve().parent / "gaits"


# --- Topologies ------------------------------------------------------------------------------

def _leg_chain(a):
    for leg in range(4):
        a[HIPS[leg], SHOULDERS[leg]] = a[SHOULDERS[leg], HIPS[leg]] = 1
        a[KNEES[leg], HIPS[leg]] = a[HIPS[leg], KNEES[leg]] = 1


def _leg_ring(a):
    # Neighbouring legs: LF–LR and RF–RR (same side), LF–RF and LR–RR (same end).
    for group in (SHOULDERS, HIPS, KNEES):
        for i, j in ((0, 1), (2, 3), (0, 2), (1, 3)):
            a[group[i], group[j]] = a[group[j], group[i]] = 1


def _spine_mutual(a):
    for i in SPINE:
        for j in SPINE:
            if i != j:
                a[i, j] = 1


def topology_matrix(name: str) -> np.ndarray:
    """Adjacency A (16 × 16) of a named topology: A[i, j] = 1 when oscillator j drives i.

    Every topology has the reference driving the roll oscillator only, and nothing driving the
    reference. Readings of the thesis's five (SPEC §4.3):

    * ``full``: every output oscillator coupled (both ways) to every other.
    * ``adjacent_1``: each leg oscillator coupled to its neighbours — the next joint of its own
      leg (shoulder–hip–knee) and the same joint of the neighbouring legs (LF–LR, RF–RR, LF–RF,
      LR–RR); the three spine oscillators coupled to all 15.
    * ``adjacent_2``: as adjacent_1, but the spine oscillators coupled only to each other and to
      the four shoulders.
    * ``divergent_1``: spine oscillators coupled to each other; each leg a chain shoulder–hip–
      knee; each shoulder coupled to the three spine oscillators; nothing between legs.
    * ``divergent_2`` (default): a directed tree — reference → roll → pitch, yaw and the four
      shoulders; shoulder → hip → knee in each leg; nothing flows back.
    """
    a = np.zeros((NUM_OSCILLATORS, NUM_OSCILLATORS))
    outputs = np.arange(1, NUM_OSCILLATORS)
    if name == "full":
        a[np.ix_(outputs, outputs)] = 1
    elif name in ("adjacent_1", "adjacent_2"):
        _leg_chain(a)
        _leg_ring(a)
        _spine_mutual(a)
        partners = np.arange(4, 16) if name == "adjacent_1" else SHOULDERS
        for i in SPINE:
            a[i, partners] = a[partners, i] = 1
    elif name == "divergent_1":
        _spine_mutual(a)
        _leg_chain(a)
        for i in SPINE:
            a[i, SHOULDERS] = a[SHOULDERS, i] = 1
    elif name == "divergent_2":
        a[PITCH, ROLL] = a[YAW, ROLL] = 1
        a[SHOULDERS, ROLL] = 1
        a[HIPS, SHOULDERS] = 1
        a[KNEES, HIPS] = 1
    else:
        raise ValueError(f"unknown CPG topology {name!r}; choose one of {list(TOPOLOGIES)}")
    np.fill_diagonal(a, 0)
    a[REFERENCE, :] = 0
    a[ROLL, REFERENCE] = 1
    return a


TOPOLOGIES = ("full", "adjacent_1", "adjacent_2", "divergent_1", "divergent_2")


# --- Gaits -----------------------------------------------------------------------------------

class GaitError(UserError):
    """A malformed gait file."""


@dataclass
class Gait:
    """One parameter set of the CPG, per oscillator 0..15 (index 0 the reference)."""

    name: str
    amplitude_stance: np.ndarray  # R^st [rad]
    amplitude_swing: np.ndarray  # R^sw [rad]
    offset: np.ndarray  # X [rad]
    phase_lag: np.ndarray  # ϕ_k relative to the reference [rad]
    frequency_stance: np.ndarray  # v^st [Hz]
    frequency_swing: np.ndarray  # v^sw [Hz]
    stance_phase_offset: np.ndarray = field(default_factory=lambda: np.zeros(4))  # μ per leg
    # k ≥ 0 per oscillator: the flat-top sharpness of its waveform (module docstring; 0: cosine)
    flat_top: np.ndarray = field(default_factory=lambda: np.zeros(NUM_OSCILLATORS))

    VECTOR_SIZE = 7 * NUM_OSCILLATORS

    def as_vector(self) -> np.ndarray:
        """The 112-vector the CpgNetwork's ``gait`` input takes: R^st, R^sw, X, ϕ, v^st, v^sw,
        flat-top sharpness k, 16 each."""
        return np.concatenate([self.amplitude_stance, self.amplitude_swing, self.offset,
                               self.phase_lag, self.frequency_stance, self.frequency_swing,
                               self.flat_top])

    def with_yaw_offset(self, yaw: float, name: str | None = None) -> "Gait":
        """This gait turning: spine yaw offset X_3 (negative turns left, positive right)."""
        if not abs(yaw) <= 0.3:
            raise GaitError(f"turning yaw offset {yaw} rad is outside ±0.3 rad (SPEC §4.5)")
        offset = self.offset.copy()
        offset[YAW] = yaw
        return Gait(name or f"{self.name}_yaw{yaw:+.2f}", self.amplitude_stance.copy(),
                    self.amplitude_swing.copy(), offset, self.phase_lag.copy(),
                    self.frequency_stance.copy(), self.frequency_swing.copy(),
                    self.stance_phase_offset.copy(), self.flat_top.copy())

    def with_flat_top(self, sharpness: dict, name: str | None = None) -> "Gait":
        """This gait with flat-topped waveforms: ``sharpness`` {joint type: k} as a gait file's
        ``flat_top`` (a number or per leg; the other oscillators keep theirs), e.g.
        ``{"knee": 3.0}``."""
        name = name or f"{self.name}_flat_top"
        given = _flat_top(sharpness, name)
        marks = {key: ({leg: 1.0 for leg in value} if isinstance(value, dict) else 1.0)
                 for key, value in sharpness.items()}
        given_here = _per_joint(marks, name, "flat_top") > 0
        out = copy.deepcopy(self)
        out.name = name
        out.flat_top = np.where(given_here, given, self.flat_top)
        return out

    @property
    def cycle_frequency(self) -> float:
        """[Hz] the reference's frequency (see the module docstring)."""
        return float(self.frequency_stance[REFERENCE])


def _per_joint(table, name, where) -> np.ndarray:
    """A 16-vector from {roll, pitch, yaw, shoulder, hip, knee} (each a number or per leg)."""
    values = np.zeros(NUM_OSCILLATORS)
    if not isinstance(table, dict):
        raise GaitError(f"gait {name}: {where} must be a mapping of joint types")
    for key, value in table.items():
        if key not in JOINT_TYPES:
            raise GaitError(f"gait {name}: {where}.{key} is not one of {list(JOINT_TYPES)}")
        if key in ("roll", "pitch", "yaw"):
            values[JOINT_TYPES.index(key) + 1] = _number(value, name, f"{where}.{key}")
            continue
        group = {"shoulder": SHOULDERS, "hip": HIPS, "knee": KNEES}[key]
        if isinstance(value, dict):
            for leg, v in value.items():
                if leg not in LEGS:
                    raise GaitError(f"gait {name}: {where}.{key}.{leg} is not a leg {LEGS}")
                values[group[LEGS.index(leg)]] = _number(v, name, f"{where}.{key}.{leg}")
        else:
            values[group] = _number(value, name, f"{where}.{key}")
    return values


def _flat_top(table, name) -> np.ndarray:
    """The 16 flat-top sharpnesses of a ``flat_top`` table (`_per_joint`), each ≥ 0."""
    values = _per_joint(table, name, "flat_top")
    if np.any(values < 0):
        raise GaitError(f"gait {name}: flat_top sharpness must be ≥ 0 (0: the cosine), got "
                        f"{values[values < 0].tolist()}")
    return values


def _number(value, name, where) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise GaitError(f"gait {name}: {where} = {value!r} must be a finite number")
    return float(value)


_GAIT_KEYS = {"name", "description", "source", "frequency", "amplitude", "offset",
              "phase_lags_pi", "stance_phase_offset_pi", "reference_frequency", "flat_top"}


def _stance_swing(data: dict, key: str, name: str) -> dict:
    value = data[key]
    if not isinstance(value, dict) or set(value) != {"stance", "swing"}:
        raise GaitError(f"gait {name}: {key} must have exactly stance and swing")
    return value


def gait_from_dict(data: dict, name: str = "?") -> Gait:
    """Builds and validates a Gait from its YAML mapping (see ``gaits/trot.yaml``).

    Raises:
        GaitError: naming the gait and the field.
    """
    if not isinstance(data, dict):
        raise GaitError(f"gait {name}: the file must hold a mapping")
    name = str(data.get("name", name))
    unknown = set(data) - _GAIT_KEYS
    if unknown:
        raise GaitError(f"gait {name}: unknown field(s) {sorted(unknown)}")
    for key in ("frequency", "amplitude", "phase_lags_pi"):
        if key not in data:
            raise GaitError(f"gait {name}: missing field {key}")
    frequency = _stance_swing(data, "frequency", name)
    f_st = _number(frequency["stance"], name, "frequency.stance")
    f_sw = _number(frequency["swing"], name, "frequency.swing")
    if f_st <= 0 or f_sw <= 0:
        raise GaitError(f"gait {name}: frequency.stance and frequency.swing must be positive")
    amplitude = _stance_swing(data, "amplitude", name)
    r_st = _per_joint(amplitude["stance"], name, "amplitude.stance")
    r_sw = _per_joint(amplitude["swing"], name, "amplitude.swing")
    offset = _per_joint(data.get("offset", {}), name, "offset")
    lags = data["phase_lags_pi"]
    if not isinstance(lags, list) or len(lags) != NUM_OUTPUTS:
        raise GaitError(f"gait {name}: phase_lags_pi must list {NUM_OUTPUTS} numbers "
                        "(oscillators 1..15, in units of π)")
    phase_lag = np.pi * np.array([0.0] + [_number(v, name, f"phase_lags_pi[{i}]")
                                          for i, v in enumerate(lags)])
    mu = data.get("stance_phase_offset_pi", 0.0)
    mu = np.pi * (np.full(4, _number(mu, name, "stance_phase_offset_pi"))
                  if not isinstance(mu, list) else
                  np.array([_number(v, name, f"stance_phase_offset_pi[{i}]")
                            for i, v in enumerate(mu)]))
    if mu.shape != (4,):
        raise GaitError(f"gait {name}: stance_phase_offset_pi must be one number or 4")
    cycle = 1.0 / (0.5 / f_st + 0.5 / f_sw)
    if "reference_frequency" in data:
        cycle = _number(data["reference_frequency"], name, "reference_frequency")
        if cycle <= 0:
            raise GaitError(f"gait {name}: reference_frequency must be positive")
    v_st = np.full(NUM_OSCILLATORS, f_st)
    v_sw = np.full(NUM_OSCILLATORS, f_sw)
    v_st[:4] = v_sw[:4] = cycle  # reference and spine: no stance/swing
    return Gait(name, r_st, r_sw, offset, phase_lag, v_st, v_sw, mu,
                _flat_top(data.get("flat_top", {}), name))


def load_gait(name_or_path: str | Path) -> Gait:
    """A gait of the library by name (``trot``) or from a YAML file path."""
    path = Path(name_or_path)
    if not path.suffix:
        path = GAITS_DIR / f"{name_or_path}.yaml"
        if not path.exists():
            raise GaitError(f"no gait named {name_or_path!r}; the library has {gait_names()}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise GaitError(f"gait file {path}: not valid YAML: {e}") from e
    return gait_from_dict(data, path.stem)


def gait_names() -> list[str]:
    """The gaits of the library (one YAML file each in tqbot_drake/gaits/)."""
    return sorted(p.stem for p in GAITS_DIR.glob("*.yaml"))


# --- The oscillator math (pure, vectorised) ----------------------------------------------------

def stance_weight(hip_phase, hip_phase_rate, phase_offset):
    """λ of SPEC §4.2 for each leg: 1 in stance (θ' = cos(φ + μ) falling), 0 in swing.

    θ̇' = −sin(φ + μ)·φ̇; where θ̇' = 0, θ̈' = −cos(φ + μ)·φ̇² (φ̈ neglected) decides: λ = 1 if
    θ̈' ≤ 0, else 0.
    """
    angle = np.asarray(hip_phase) + phase_offset
    rate = np.asarray(hip_phase_rate)
    d1 = -np.sin(angle) * rate
    d2 = -np.cos(angle) * rate * rate
    return np.where(d1 != 0, (np.abs(d1) - d1) / (2 * np.abs(np.where(d1 == 0, 1, d1))),
                    np.where(d2 <= 0, 1.0, 0.0))


def blend(weight, stance_value, swing_value):
    """λ·stance + (1 − λ)·swing (the corrected SPEC §4.1 blend)."""
    return weight * stance_value + (1 - weight) * swing_value


def phase_rate(phase, lambda16, gait_vector, edges_src, edges_dst, weights):
    """φ̇ of every oscillator (16,) for stance weights λ per oscillator (16,)."""
    n = NUM_OSCILLATORS
    lag = gait_vector[3 * n:4 * n]
    frequency = blend(lambda16, gait_vector[4 * n:5 * n], gait_vector[5 * n:6 * n])
    # sin(φ_j − φ_i − (ϕ_j − ϕ_i)) for each edge j → i.
    error = (phase[edges_src] - lag[edges_src]) - (phase[edges_dst] - lag[edges_dst])
    coupling = np.bincount(edges_dst, weights * np.sin(error), minlength=n)
    return 2 * np.pi * frequency + coupling


def flat_top_wave(c, sharpness):
    """s_k(c) = tanh(k·c) / tanh(k) elementwise, c where k = 0 (the module docstring)."""
    c = np.asarray(c, dtype=float)
    k = np.broadcast_to(np.asarray(sharpness, dtype=float), c.shape)
    shaped = np.tanh(k * c) / np.tanh(np.where(k > 0, k, 1.0))
    return np.where(k > 0, shaped, c)


def setpoints(phase, r_stance, r_swing, offset, lambda16, feedback, swing_feedback=None,
              flat_top=None):
    """θ of oscillators 1..15 (SPEC eq. 4.17) with feedback (F^x, F^r, F^v) of 45 entries,
    and optionally swing feedback (F^x_sw, F^r_sw) of 30 acting in swing only:

        θ = x + F^x + (1 − λ) F^x_sw + (f(r) + F^r + (1 − λ) F^r_sw) s_k(cos(φ + F^v)),

    s_k the flat-top waveform of each oscillator's sharpness ``flat_top`` (16; the cosine
    where k = 0, and everywhere when omitted)."""
    fx, fr, fv = feedback[:15], feedback[15:30], feedback[30:45]
    swing = np.zeros(30) if swing_feedback is None else np.asarray(swing_feedback)
    gate = 1 - lambda16[1:]
    amplitude = blend(lambda16[1:], r_stance[1:], r_swing[1:]) + fr + gate * swing[15:]
    wave = np.cos(phase[1:] + fv)
    if flat_top is not None:
        wave = flat_top_wave(wave, np.asarray(flat_top)[1:])
    return offset[1:] + fx + gate * swing[:15] + amplitude * wave


def order_parameter(phase, phase_lag):
    """(h, Ψ) with h·e^{iΨ} = (1/N) Σ_j e^{i(φ_j − ϕ_0j)} over all 16 oscillators."""
    z = np.exp(1j * (np.asarray(phase) - phase_lag)).mean(axis=-1)
    return np.abs(z), np.angle(z)


def expand_leg_weights(lambda4) -> np.ndarray:
    """λ per leg (4) → per oscillator (16): the leg's λ on its shoulder, hip and knee; 1 on the
    reference and spine (whose stance and swing values are equal)."""
    out = np.ones(NUM_OSCILLATORS)
    out[4:] = np.tile(lambda4, 3)
    return out


# --- Compiled kernels ------------------------------------------------------------------------
# The systems below run these at 300 Hz; each is the pure function above, fused and compiled
# (numba) so one tick costs microseconds instead of tens of numpy calls. Tests check that they
# agree with the pure functions.

@numba.njit(cache=True)
def _update_kernel(x, gait, lam4, edges, params):
    """One tick, in place on the state x (80): phase rates from the state before the tick, then
    forward Euler on φ and the exact decay of r and x toward the gait's values.

    edges (2, E): rows source j, destination i of each coupling; params: the E coupling
    weights, then dt, decay_r, decay_x (see `CpgNetwork`).
    """
    n = 16
    count = edges.shape[1]
    dt, decay_r, decay_x = params[count], params[count + 1], params[count + 2]
    rate = np.empty(n)
    for i in range(n):
        lam = lam4[(i - 4) % 4] if i >= 4 else 1.0
        rate[i] = 2 * np.pi * (lam * gait[4 * n + i] + (1 - lam) * gait[5 * n + i])
    for e in range(count):
        j, i = edges[0, e], edges[1, e]
        rate[i] += params[e] * np.sin((x[j] - gait[3 * n + j]) - (x[i] - gait[3 * n + i]))
    two_pi = 2 * np.pi
    for i in range(n):  # every rate is computed before any phase moves: in place is exact
        x[i] = (x[i] + dt * rate[i]) % two_pi
        x[n + i] = gait[i] + (x[n + i] - gait[i]) * decay_r
        x[2 * n + i] = gait[n + i] + (x[2 * n + i] - gait[n + i]) * decay_r
        x[3 * n + i] = gait[2 * n + i] + (x[3 * n + i] - gait[2 * n + i]) * decay_x
        x[4 * n + i] = rate[i]


@numba.njit(cache=True)
def _setpoints_kernel(x, lam4, feedback, swing, gait, out):
    """`setpoints` from the state x (80), the flat-top sharpness read from the gait vector
    (entries 96..111 of `Gait.as_vector`)."""
    n = 16
    for k in range(1, n):
        lam = lam4[(k - 4) % 4] if k >= 4 else 1.0
        amplitude = (lam * x[n + k] + (1 - lam) * x[2 * n + k] + feedback[15 + k - 1]
                     + (1 - lam) * swing[15 + k - 1])
        wave = np.cos(x[k] + feedback[30 + k - 1])
        sharpness = gait[6 * n + k]
        if sharpness > 0.0:
            wave = np.tanh(sharpness * wave) / np.tanh(sharpness)
        out[k - 1] = (x[3 * n + k] + feedback[k - 1] + (1 - lam) * swing[k - 1]
                      + amplitude * wave)


@numba.njit(cache=True)
def _stance_weight_kernel(phases, hip_rate, mu, out):
    for leg in range(4):
        angle = phases[8 + leg] + mu[leg]  # oscillators 8..11 are the hips
        d1 = -np.sin(angle) * hip_rate[leg]
        if d1 != 0.0:
            out[leg] = (abs(d1) - d1) / (2 * abs(d1))
        else:
            d2 = -np.cos(angle) * hip_rate[leg] * hip_rate[leg]
            out[leg] = 1.0 if d2 <= 0.0 else 0.0


def cpg_kernel_parameters(topology: str = "divergent_2", rate_hz: float = 300.0,
                          coupling_weight: float = COUPLING_WEIGHT):
    """(edges (2, E), params) of `_update_kernel` for a topology and tick rate: the coupling
    edges (source j, destination i), then their weights, dt, and the per-tick decay factors of
    amplitudes and offsets. `CpgNetwork` and the fast loop (`tqbot_drake.fast_loop`) tick the
    same kernel with these."""
    adjacency = topology_matrix(topology)
    dst, src = np.nonzero(adjacency)
    weights = coupling_weight * adjacency[dst, src]
    dt = 1.0 / rate_hz
    edges = np.vstack([src.astype(np.int64), dst.astype(np.int64)])
    params = np.concatenate([weights, [dt, np.exp(-AMPLITUDE_RATE * dt),
                                       np.exp(-OFFSET_RATE * dt)]])
    return edges, params


def cpg_initial_state(gait: "Gait | None" = None, initial_phases=None) -> np.ndarray:
    """The CPG's 80-entry state (phases, r_st, r_sw, x, phase rates) at a gait's values, the
    phases at its lags (locked) unless given."""
    gait = gait if gait is not None else load_gait("trot")
    x0 = np.zeros(80)
    x0[_PHASE] = gait.phase_lag if initial_phases is None else initial_phases
    x0[_PHASE] %= 2 * np.pi
    x0[_R_ST], x0[_R_SW], x0[_X] = (gait.amplitude_stance, gait.amplitude_swing, gait.offset)
    x0[_RATE] = 2 * np.pi * gait.frequency_stance
    return x0


def soft_start(x) -> None:
    """Zeroes a CPG state's amplitudes and offsets in place (`CpgNetwork.SetSoftStart`)."""
    x[_R_ST] = 0.0
    x[_R_SW] = 0.0
    x[_X] = 0.0


# --- Systems ---------------------------------------------------------------------------------

# CpgNetwork discrete state layout.
_PHASE, _R_ST, _R_SW, _X, _RATE = (slice(16 * k, 16 * (k + 1)) for k in range(5))


class CpgNetwork(LeafSystem):
    """The 16-oscillator CPG, discrete at the control rate.

    .. pydrake_system::

        name: CpgNetwork
        input_ports:
        - gait
        - stance_weight
        - feedback
        - swing_feedback
        output_ports:
        - setpoints
        - phases
        - hip_phase_rates
        - order_parameter

    Inputs: ``gait`` (112, `Gait.as_vector`), switchable at run time; ``stance_weight`` (4) λ per
    leg from `InternalFeedback`; ``feedback`` (45) F^x, F^r, F^v for oscillators 1..15, zero
    when unconnected; ``swing_feedback`` (30) F^x_sw, F^r_sw acting in swing only (weighted
    by 1 − λ: `setpoints`), zero when unconnected. Outputs: ``setpoints`` (15) θ of
    oscillators 1..15 [rad] in the controller convention (spine roll/pitch/yaw, then
    shoulders, hips, knees, legs LF LR RF RR); ``phases`` (16) φ wrapped to [0, 2π);
    ``hip_phase_rates`` (4) φ̇ of the hips at the last tick [rad/s]; ``order_parameter`` (2)
    (h, Ψ).

    Args:
        topology: one of TOPOLOGIES.
        rate_hz: the update rate (the scenario's control rate).
        initial_gait: the gait whose amplitudes and offsets the state starts at.
        initial_phases: (16,) starting phases (default: the initial gait's lags, i.e. locked).
    """

    def __init__(self, topology: str = "divergent_2", rate_hz: float = 300.0,
                 initial_gait: Gait | None = None, initial_phases=None,
                 coupling_weight: float = COUPLING_WEIGHT):
        super().__init__()
        self.topology = topology
        self._dt = 1.0 / rate_hz
        self._edges, self._params = cpg_kernel_parameters(topology, rate_hz, coupling_weight)
        x0 = cpg_initial_state(initial_gait, initial_phases)
        self._state = self.DeclareDiscreteState(x0)
        self._gait = self.DeclareVectorInputPort("gait", Gait.VECTOR_SIZE)
        self._lambda = self.DeclareVectorInputPort("stance_weight", 4)
        self._feedback = self.DeclareVectorInputPort("feedback", FEEDBACK_SIZE)
        self._swing = self.DeclareVectorInputPort("swing_feedback", SWING_FEEDBACK_SIZE)
        self._zero_feedback = np.zeros(FEEDBACK_SIZE)
        self._zero_swing = np.zeros(SWING_FEEDBACK_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._Update)
        # The whole state (80: phases, r_st, r_sw, x, phase rates) as a C++ output, so that
        # `add_cpg` can feed the internal feedback without a Python call per tick.
        self.DeclareStateOutputPort("state", self._state)
        state_only = {self.xd_ticket()}
        self.DeclareVectorOutputPort("setpoints", NUM_OUTPUTS, self.CalcSetpoints,
                                     prerequisites_of_calc={self.xd_ticket(),
                                                            self._gait.ticket(),
                                                            self._lambda.ticket(),
                                                            self._feedback.ticket(),
                                                            self._swing.ticket()})
        self.DeclareVectorOutputPort("phases", NUM_OSCILLATORS, self.CalcPhases,
                                     prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("hip_phase_rates", 4, self.CalcHipRates,
                                     prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("order_parameter", 2, self.CalcOrderParameter,
                                     prerequisites_of_calc={self.xd_ticket(),
                                                            self._gait.ticket()})

    def _Update(self, context, discrete_state):
        # Drake hands the update its current state: the kernel advances it in place (a view
        # of Drake's storage), so the tick makes one state access.
        _update_kernel(discrete_state.get_mutable_vector(self._state).get_mutable_value(),
                       self._gait.Eval(context), self._lambda.Eval(context), self._edges,
                       self._params)
        return EventStatus.Succeeded()

    def SetSoftStart(self, context) -> None:
        """Starts this context's amplitudes and offsets at zero (set-points at the standing
        pose); they then grow to the gait's at a_r, a_x (time constant 50 ms)."""
        soft_start(context.get_mutable_discrete_state(self._state).get_mutable_value())

    def CalcSetpoints(self, context, output: BasicVector):
        feedback = (self._feedback.Eval(context) if self._feedback.HasValue(context)
                    else self._zero_feedback)
        swing = (self._swing.Eval(context) if self._swing.HasValue(context)
                 else self._zero_swing)
        _setpoints_kernel(context.get_discrete_state(self._state).value(),
                          self._lambda.Eval(context), feedback, swing,
                          self._gait.Eval(context), output.get_mutable_value())

    def CalcPhases(self, context, output: BasicVector):
        output.SetFromVector(context.get_discrete_state(self._state).value()[_PHASE])

    def CalcHipRates(self, context, output: BasicVector):
        output.SetFromVector(context.get_discrete_state(self._state).value()[_RATE][HIPS])

    def CalcOrderParameter(self, context, output: BasicVector):
        x = context.get_discrete_state(self._state).value()
        lag = self._gait.Eval(context)[3 * NUM_OSCILLATORS:4 * NUM_OSCILLATORS]
        h, psi = order_parameter(x[_PHASE], lag)
        output.SetFromVector([h, psi])


class InternalFeedback(LeafSystem):
    """Stance/swing switching: hip phases and offsets μ → stance weight λ per leg (SPEC §4.2).

    .. pydrake_system::

        name: InternalFeedback
        input_ports:
        - phases
        - hip_phase_rates
        - phase_offset
        output_ports:
        - stance_weight

    ``phases`` (16) from the CPG (the hips, 8–11, are used); ``hip_phase_rates`` (4) φ̇ of the
    hips; ``phase_offset`` (4) μ per leg. ``stance_weight`` (4): λ = 1 in stance, 0 in swing,
    driving the shoulder, hip and knee of that leg.
    """

    def __init__(self):
        super().__init__()
        self._phases = self.DeclareVectorInputPort("phases", NUM_OSCILLATORS)
        self._rates = self.DeclareVectorInputPort("hip_phase_rates", 4)
        self._mu = self.DeclareVectorInputPort("phase_offset", 4)
        self.DeclareVectorOutputPort("stance_weight", 4, self.CalcStanceWeight,
                                     prerequisites_of_calc={self.all_input_ports_ticket()})

    def CalcStanceWeight(self, context, output: BasicVector):
        _stance_weight_kernel(self._phases.Eval(context), self._rates.Eval(context),
                              self._mu.Eval(context), output.get_mutable_value())


class GaitScheduler(Diagram):
    """Switches gait parameter sets at given times.

    .. pydrake_system::

        name: GaitScheduler
        output_ports:
        - gait
        - phase_offset

    ``gait`` (112, `Gait.as_vector`) and ``phase_offset`` (4, μ per leg) of the schedule entry in
    force. Built from C++ sources (a zero-order-hold trajectory, or a constant for a one-entry
    schedule), so the 300 Hz loop makes no Python call for it.

    Args:
        schedule: [(start_time, Gait), ...] in increasing time, the first at t = 0.
    """

    def __init__(self, schedule):
        super().__init__()
        if not schedule or schedule[0][0] != 0:
            raise ValueError("a gait schedule starts at t = 0")
        times = [float(t) for t, _ in schedule]
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError(f"gait switch times must increase: {times}")
        self.schedule = list(schedule)
        self._time_list = times
        builder = DiagramBuilder()
        gaits = np.array([g.as_vector() for _, g in schedule])
        offsets = np.array([g.stance_phase_offset for _, g in schedule])
        if len(schedule) == 1:
            sources = {"gait": ConstantVectorSource(gaits[0]),
                       "phase_offset": ConstantVectorSource(offsets[0])}
            for port, source in sources.items():
                builder.AddNamedSystem(port, source)
                builder.ExportOutput(source.get_output_port(), port)
        else:
            # A right-continuous step trajectory of the one-hot entry in force (at a switch
            # time the new gait is in force; the last break only closes the final step),
            # expanded to the parameter vectors by C++ gains: evaluating N one-hot rows each
            # tick costs far less than evaluating the 100 parameters as step polynomials.
            count = len(schedule)
            breaks = times + [times[-1] + 1.0]
            one_hot = np.hstack([np.eye(count), np.eye(count)[:, -1:]])
            selector = builder.AddNamedSystem("entry_in_force", TrajectorySource(
                PiecewisePolynomial.ZeroOrderHold(breaks, one_hot)))
            for port, values in (("gait", gaits), ("phase_offset", offsets)):
                gain = builder.AddNamedSystem(port, MatrixGain(values.T))
                builder.Connect(selector.get_output_port(), gain.get_input_port())
                builder.ExportOutput(gain.get_output_port(), port)
        builder.BuildInto(self)

    def index(self, time: float) -> int:
        """The schedule entry in force at `time`."""
        return bisect.bisect_right(self._time_list, time) - 1


def add_cpg(builder, schedule, topology="divergent_2", rate_hz=300.0, initial_phases=None,
            name="cpg", coupling_weight: float = COUPLING_WEIGHT):
    """Adds scheduler → CPG ⇄ internal feedback to a builder. Returns (cpg, feedback, sched)."""
    scheduler = builder.AddNamedSystem(f"{name}_gait_scheduler", GaitScheduler(schedule))
    cpg = builder.AddNamedSystem(name, CpgNetwork(topology, rate_hz, schedule[0][1],
                                                  initial_phases, coupling_weight))
    internal = builder.AddNamedSystem(f"{name}_internal_feedback", InternalFeedback())
    builder.Connect(scheduler.GetOutputPort("gait"), cpg.GetInputPort("gait"))
    builder.Connect(scheduler.GetOutputPort("phase_offset"), internal.GetInputPort("phase_offset"))
    # Phases and hip rates reach the internal feedback through C++ selectors of the state.
    eye = np.eye(80)
    phases = builder.AddNamedSystem(f"{name}_phases", MatrixGain(eye[_PHASE]))
    hip_rates = builder.AddNamedSystem(f"{name}_hip_rates", MatrixGain(eye[_RATE][HIPS]))
    for selector, port in ((phases, "phases"), (hip_rates, "hip_phase_rates")):
        builder.Connect(cpg.GetOutputPort("state"), selector.get_input_port())
        builder.Connect(selector.get_output_port(), internal.GetInputPort(port))
    builder.Connect(internal.GetOutputPort("stance_weight"), cpg.GetInputPort("stance_weight"))
    return cpg, internal, scheduler

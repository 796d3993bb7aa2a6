"""The fast loop: the walking controller's math and MuJoCo's physics stepped without Drake
systems, for training at many samples a second.

Users analyse and swap the controller as LeafSystems (`tqbot_drake.controller`); this module
calls the very same compiled kernels those systems tick — the CPG's (`cpg._update_kernel`,
`_setpoints_kernel`, `_stance_weight_kernel`), the spine statics' (`spine_statics._tick_kernel`),
the IMU's (`imu._sample_kernel`) — in the order a Drake Simulator runs them, so a test holds its
set-points and motor commands to the Diagram's on the same inputs (`tests/test_fast_loop.py`).

Timing follows Drake's discrete semantics exactly: each periodic stream (the plant step h, the
300 Hz control tick, the IMU, the 50 Hz policy latch) has event times k·period; events at the
same time see the values from before any of them (the station's command hold latches the
controller's output computed from its state before its own tick; a plant step uses the command
held before the step), and a run that advances to time t leaves the events at t for the next
advance. `FastController` is the controller; `FastWalker` closes the loop around a
`tqbot_drake.mujoco_model.MujocoStepper`.
"""

import bisect
import copy
import ctypes
import functools
import glob
import os
import time

import numba
import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import DiscreteTimeTrajectory

from tqbot_drake import metrics
from tqbot_drake.actuators import NUM_ACTUATORS, default_gains
from tqbot_drake.controller import (
    SPINE_ROLL_SIGN,
    gait_schedule,
    leg_command_map,
    spine_joint_map,
)
from tqbot_drake.cpg import (
    FEEDBACK_SIZE,
    HIPS,
    NUM_OUTPUTS,
    SWING_FEEDBACK_SIZE,
    _setpoints_kernel,
    _stance_weight_kernel,
    _update_kernel,
    cpg_initial_state,
    cpg_kernel_parameters,
    soft_start,
)
from tqbot_drake.foot_contact import GroundContacts
from tqbot_drake.imu import ImuNoise, _sample_kernel, imu_initial_state, imu_parameters
from tqbot_drake.metrics import LOG_RATE_HZ, WalkResult
from tqbot_drake.mujoco_model import (
    MujocoStepper,
    _quat_rotate,
    _step_forces,
    a1_controls,
    make_mujoco_robot,
    pd_torques,
)
from tqbot_drake.spine_drive import LEG_COMMAND_SIZE
from tqbot_drake.spine_statics import _tick_kernel, statics_tick_setup
from tqbot_drake.station import get_plant, make_station, set_held_command, set_standing_state

_PHASES, _RATES = slice(0, 16), slice(64, 80)
_PLANT, _CONTROL, _IMU, _POLICY = 1, 2, 4, 8  # the event streams' bits in a group's mask


class FastController:
    """The controller subdiagram (`tqbot_drake.controller.make_controller`) as plain state and
    kernels: gait schedule → CPG ⇄ internal feedback → leg command map, and the spine drive
    (cable statics) or the joint spine's servo targets.

    `command` and `setpoints` are what the Diagram outputs at a tick time before its tick
    (what the station's hold latches there); `tick` then advances the state as the Diagram's
    discrete updates at that time do.

    Args:
        scenario: the `Scenario` (rates, gains, spine).
        schedule: [(start, Gait), ...] as for `make_controller`.
        topology, initial_phases: the CPG's.
    """

    def __init__(self, scenario, schedule, topology: str = "divergent_2", initial_phases=None):
        if not schedule or schedule[0][0] != 0:
            raise ValueError("a gait schedule starts at t = 0")
        self.scenario = scenario
        rate = scenario.rates.control_rate_hz
        self.period = 1.0 / rate
        self.schedule = list(schedule)
        self._times = [float(t) for t, _ in schedule]
        self._gaits = [np.ascontiguousarray(g.as_vector()) for _, g in schedule]
        self._offsets = [np.ascontiguousarray(g.stance_phase_offset, dtype=float)
                         for _, g in schedule]
        self._edges, self._params = cpg_kernel_parameters(topology, rate)
        self.cpg = cpg_initial_state(schedule[0][1], initial_phases)
        self._A, self._b = leg_command_map(scenario)
        self.cables = scenario.robot.spine.model == "cables"
        if self.cables:
            self._points, self._statics_params, self.statics, self.winch = \
                statics_tick_setup(scenario)
        else:
            kp, kd = default_gains(scenario)
            self.winch = np.concatenate([np.zeros(8), kp[12:], kd[12:], np.zeros(4)])
            self._spine_joints = spine_joint_map(scenario.robot.spine.configuration)
        self._spine_select = np.zeros((3, NUM_OUTPUTS))
        self._spine_select[:, :3] = np.diag([SPINE_ROLL_SIGN, 1.0, 1.0])
        self._lam = np.empty(4)
        self._set = np.empty(NUM_OUTPUTS)
        self._no_swing = np.zeros(SWING_FEEDBACK_SIZE)
        self._stacked = None  # `stacked_schedule`, built on first use

    def soft_start(self) -> None:
        """Amplitudes and offsets from zero (`CpgNetwork.SetSoftStart`)."""
        soft_start(self.cpg)

    def entry(self, time: float) -> int:
        """The schedule entry in force at ``time`` (`GaitScheduler.index`)."""
        return bisect.bisect_right(self._times, time) - 1

    def stance_weight(self, time: float) -> np.ndarray:
        """λ per leg from the CPG's current state (`InternalFeedback`)."""
        _stance_weight_kernel(self.cpg[_PHASES], self.cpg[_RATES][HIPS],
                              self._offsets[self.entry(time)], self._lam)
        return self._lam

    def setpoints(self, time: float, feedback) -> np.ndarray:
        """θ (15) of the current state with ``feedback``: the 45 of the controller's
        ``feedback`` port, optionally followed by the 30 of its ``swing_feedback``."""
        lam = self.stance_weight(time)
        swing = feedback[FEEDBACK_SIZE:] if len(feedback) > FEEDBACK_SIZE else self._no_swing
        _setpoints_kernel(self.cpg, lam, feedback[:FEEDBACK_SIZE], swing,
                          self._gaits[self.entry(time)], self._set)
        return self._set

    def command(self, time: float, feedback) -> np.ndarray:
        """The 80-entry motor command the controller outputs now."""
        leg = self._A @ self.setpoints(time, feedback) + self._b
        out = np.empty(5 * NUM_ACTUATORS)
        for field in range(5):
            out[16 * field:16 * field + 12] = leg[12 * field:12 * (field + 1)]
            out[16 * field + 12:16 * (field + 1)] = self.winch[4 * field:4 * (field + 1)]
        return out

    def spine_joint_command(self, time: float, feedback) -> np.ndarray:
        """The joint spine's servo targets (12), as ``spine.joint_command``."""
        return self._spine_joints @ self.setpoints(time, feedback)

    def tick(self, time: float, feedback) -> None:
        """The controller's discrete updates at a tick time: the CPG and the spine statics,
        both from the state before the tick."""
        lam = self.stance_weight(time).copy()
        if self.cables:
            desired = self._spine_select @ self.setpoints(time, feedback)
        gait = self._gaits[self.entry(time)]
        _update_kernel(self.cpg, gait, lam, self._edges, self._params)
        if self.cables and not _tick_kernel(self.statics, self.winch, desired, self._points,
                                            self._statics_params):
            raise ValueError(f"FastController: desired spine posture {desired} is not finite")

    def command_and_tick(self, time: float, feedback) -> np.ndarray:
        """`command` then `tick` in one compiled call: the command output before the tick,
        and the state advanced (the fast loop's per-tick path)."""
        swing = feedback[FEEDBACK_SIZE:] if len(feedback) > FEEDBACK_SIZE else self._no_swing
        entry = self.entry(time)
        out = np.empty(5 * NUM_ACTUATORS)
        cables = self.cables
        if not _control_tick(self.cpg, self._gaits[entry], self._offsets[entry],
                             np.ascontiguousarray(feedback[:FEEDBACK_SIZE]), swing, self._A,
                             self._b, self.winch, self.statics if cables else self._set,
                             self._points if cables else self._A,
                             self._statics_params if cables else self._b, self._edges,
                             self._params, cables, SPINE_ROLL_SIGN, out, self._lam,
                             self._set):
            raise ValueError("FastController: the desired spine posture is not finite")
        return out

    @property
    def phases(self) -> np.ndarray:
        return self.cpg[_PHASES]

    @property
    def stacked_schedule(self) -> tuple:
        """(entry times, gaits, stance offsets) of the schedule as arrays, for the compiled
        ticks (`_control_ticks`, `_fused_advance`)."""
        if self._stacked is None:
            self._stacked = (np.ascontiguousarray(self._times, dtype=float),
                             np.stack(self._gaits), np.stack(self._offsets))
        return self._stacked


@numba.njit(cache=True)
def _control_tick(cpg, gait, mu, feedback, swing, A, b, winch, statics, points, sparams,
                  edges, cparams, cables, roll_sign, out, lam, setpoints) -> bool:
    """`FastController.command` and `.tick` fused (the same kernels, the same order)."""
    _stance_weight_kernel(cpg[0:16], cpg[72:76], mu, lam)  # the hips' rates: 64 + 8..11
    _setpoints_kernel(cpg, lam, feedback, swing, gait, setpoints)
    leg = A @ setpoints + b
    for field in range(5):
        for i in range(12):
            out[16 * field + i] = leg[12 * field + i]
        for i in range(4):
            out[16 * field + 12 + i] = winch[4 * field + i]
    desired = np.empty(3)
    desired[0], desired[1], desired[2] = roll_sign * setpoints[0], setpoints[1], setpoints[2]
    _update_kernel(cpg, gait, lam.copy(), edges, cparams)
    if cables:
        return _tick_kernel(statics, winch, desired, points, sparams)
    return True


@numba.njit(cache=True)
def _control_ticks(times, entry_times, gaits, offsets, cpg, feedback, swing, A, b, winch,
                   statics, points, sparams, edges, cparams, roll_sign, out, lam,
                   setpoints) -> int:
    """`_control_tick` (the cable spine) at each of ``times`` with one ``feedback``, in
    order, row k of ``out`` the command output at ``times[k]``. Returns -1, or the index of
    the first tick whose desired spine posture is not finite (the state is then that tick's)."""
    for k in range(len(times)):
        entry = np.searchsorted(entry_times, times[k], side="right") - 1
        if not _control_tick(cpg, gaits[entry], offsets[entry], feedback, swing, A, b, winch,
                             statics, points, sparams, edges, cparams, True, roll_sign,
                             out[k], lam, setpoints):
            return k
    return -1


#: The longest stretch of simulated time [s] one compiled call of the fused advance runs (the
#: block window follows the robot between calls).
FUSED_CHUNK_S = 0.02


@functools.cache
def _mujoco_library_functions():
    """MuJoCo's ``mj_step1`` and ``mj_step2`` as ctypes functions of the very library the
    ``mujoco`` bindings loaded (its shared object in the package; the process has it loaded
    already, so this opens the same copy)."""
    # Deferred: mujoco (the optional [mujoco] extra).
    import mujoco
    folder = os.path.dirname(mujoco.__file__)
    found = sorted(glob.glob(os.path.join(folder, f"libmujoco.so.{mujoco.__version__}")) +
                   glob.glob(os.path.join(folder, "libmujoco.so")) +
                   glob.glob(os.path.join(folder, "libmujoco*.dylib")))
    if not found:
        raise RuntimeError(f"the fused fast loop needs MuJoCo's shared library beside its "
                           f"bindings; none in {folder} (FastWalker(fused=False) steps "
                           f"through the bindings)")
    library = ctypes.CDLL(found[0])
    functions = []
    for name in ("mj_step1", "mj_step2"):
        function = getattr(library, name)
        function.argtypes, function.restype = [ctypes.c_void_p, ctypes.c_void_p], None
        functions.append(function)
    return functions


@numba.njit(cache=True)
def _plant_steps(step1, step2, m, d, steps, held, qpos, qvel, length, rate, ctrl, qfrc, ints,
                 floats, torques, diagnostics):
    """``steps`` plant steps holding ``held``: `MujocoStepper.step`'s split step, compiled."""
    for _ in range(steps):
        step1(m, d)
        _step_forces(held, qpos, qvel, length, rate, ctrl, qfrc, ints, floats, torques,
                     diagnostics)
        step2(m, d)


@numba.njit(cache=True)
def _fused_advance(step1, step2, m, d, g, g_stop, times, masks, runs,
                   qpos, qvel, length, rate, ctrl, qfrc, ints, floats, torques, diagnostics,
                   held, delay, head, latency,
                   cpg, entry_times, gaits, offsets, feedback, A, b, winch, statics, points,
                   sparams, edges, cparams, roll_sign, lam, setpoints,
                   has_policy, fmap, prior, learned, held_fb, action,
                   imu_state, noise, imu_params, base_qpos, base_dof):
    """The fast loop's groups [g, g_stop) in one compiled call: each group's reads first (the
    feedback, the IMU's true motion), then the controller's command and tick (`_control_tick`),
    the IMU sample (`_sample_kernel`, its normals given), the policy latch (action =
    clip(prior + learned, −1, 1), feedback = M·action + held), the plant step (MuJoCo's
    ``mj_step1``, `_step_forces`, ``mj_step2``, holding the command latched before the group)
    and the command hold through the latency FIFO — `FastWalker._run_group`'s order.
    ``step1``/``step2``: MuJoCo's C functions (`_mujoco_library_functions`, passed as
    arguments so the compiled code is cached; their addresses differ between processes).
    Returns g_stop, or −(g + 1) where group g's desired spine posture was not finite."""
    out = np.empty(held.shape[0])
    motion = np.empty(10)
    sample = 0
    while g < g_stop:
        mask = masks[g]
        if mask == 1:  # plant steps alone
            run = min(runs[g], g_stop - g)
            _plant_steps(step1, step2, m, d, run, held, qpos, qvel, length, rate, ctrl, qfrc,
                         ints, floats, torques, diagnostics)
            g += run
            continue
        t = times[g]
        if mask & 4:  # the IMU's true motion before this group: q_WB, ω_W, v_W
            quat = qpos[base_qpos + 3:base_qpos + 7]
            omega = _quat_rotate(quat, qvel[base_dof + 3:base_dof + 6])
            for i in range(4):
                motion[i] = quat[i]
            for i in range(3):
                motion[4 + i] = omega[i]
                motion[7 + i] = qvel[base_dof + i]
        if mask & 2:
            entry = np.searchsorted(entry_times, t, side="right") - 1
            if not _control_tick(cpg, gaits[entry], offsets[entry], feedback[:45],
                                 feedback[45:], A, b, winch, statics, points, sparams,
                                 edges, cparams, True, roll_sign, out, lam, setpoints):
                return -(g + 1)
        if mask & 4:
            _sample_kernel(imu_state, noise[sample], motion, t, imu_params)
            sample += 1
        if mask & 8 and has_policy:
            for i in range(action.shape[0]):
                action[i] = min(1.0, max(-1.0, prior[i] + learned[i]))
            feedback[:] = fmap @ action + held_fb
        if mask & 1:
            _plant_steps(step1, step2, m, d, 1, held, qpos, qvel, length, rate, ctrl, qfrc,
                         ints, floats, torques, diagnostics)
        if mask & 2:
            if latency:
                k = head[0]
                held[:] = delay[k]
                delay[k] = out
                head[0] = (k + 1) % latency
            else:
                held[:] = out
        g += 1
    return g


class FastImu:
    """The IMU (`tqbot_drake.imu.ImuSensor`) as plain state: `sample` at its rate, from the
    true motion (q_WB, ω_W, v_W) of the state the sample sees."""

    def __init__(self, imu, rate_hz: float, seed: int, source_time_step: float):
        self._params = imu_parameters(imu, rate_hz, source_time_step)
        self._noise = ImuNoise(seed)
        self.state = imu_initial_state(imu, seed)

    def sample(self, motion, time: float) -> None:
        _sample_kernel(self.state, self._noise(int(self.state[16])), motion, time,
                       self._params)

    def normals(self, samples: int) -> np.ndarray:
        """The standard normals (samples × 15) of the next ``samples`` samples."""
        return self._noise.rows(int(self.state[16]), samples)

    @property
    def attitude(self) -> np.ndarray:
        return self.state[0:4]

    @property
    def angular_velocity(self) -> np.ndarray:
        return self.state[4:7]


class FastPolicyLatch:
    """`tqbot_drake.rl.policy.PolicySystem`'s latch as plain state: at each policy event the
    action becomes clip(prior + learned, −1, 1) and the feedback M·action + held entries.

    Args:
        feedback_map: M (75 × n_a) (`Task.feedback_map`: the controller's 45 feedback entries,
            then its 30 swing-feedback entries).
        prior: the prior action (n_a); held: the prior's held feedback (75).
        actor: observation → learned action (deployed policy), or None (the env sets
            ``learned`` before each advance).
    """

    def __init__(self, feedback_map, prior, held, actor=None):
        self.map = np.asarray(feedback_map, dtype=float)
        self.prior = np.asarray(prior, dtype=float)
        self.held = np.asarray(held, dtype=float)
        self.actor = actor
        self.learned = np.zeros(self.prior.size)
        self.reset()

    def reset(self) -> None:
        self.action = np.clip(self.prior, -1.0, 1.0)
        self.feedback = self.map @ self.action + self.held

    def checked(self, learned) -> np.ndarray:
        """``learned`` as a float array, or ValueError: not ``prior``'s size or not finite."""
        learned = np.asarray(learned, dtype=float)
        if learned.shape != self.prior.shape or not np.all(np.isfinite(learned)):
            raise ValueError(f"policy action must be {self.prior.size} finite values, got "
                             f"{learned!r}")
        return learned

    def latch(self, learned) -> None:
        learned = self.checked(learned)
        self.action = np.clip(self.prior + learned, -1.0, 1.0)
        self.feedback = self.map @ self.action + self.held


class FastWalker:
    """The walking diagram's loop — station (MuJoCo physics, command hold, IMU), controller and
    an optional policy latch — stepped without Drake systems (module docstring).

    Args:
        scenario: the `Scenario` (its rates, actuators, IMU, spine).
        schedule: the gait schedule; topology, initial_phases: the CPG's.
        robot: the `MujocoRobot` (built from the scenario when None).
        model: the `MjModel` to step (an env's own copy), default ``robot.model``.
        policy: a `FastPolicyLatch` whose feedback drives the controller, or None (zero
            feedback, or whatever ``feedback`` is set to).
        policy_rate_hz: its rate.
    """

    def __init__(self, scenario, schedule, robot=None, model=None, topology="divergent_2",
                 initial_phases=None, policy: FastPolicyLatch | None = None,
                 policy_rate_hz: float = 50.0, fused: bool = True):
        #: whether `advance` may run its groups in one compiled call (`_fused_advance`);
        #: False: one Python call per group (the reference the fused path is tested against)
        self.fused = bool(fused)
        # Deferred: mujoco (the optional [mujoco] extra).
        self._pd_torques, self._a1_controls = pd_torques, a1_controls
        self.scenario = scenario
        self.robot = robot if robot is not None else make_mujoco_robot(scenario)
        self.stepper = MujocoStepper(self.robot, model)
        self.controller = FastController(scenario, schedule, topology, initial_phases)
        self._schedule_args = (schedule, topology, initial_phases)
        rates = scenario.rates
        self.h = rates.plant_time_step
        self.imu = FastImu(scenario.imu, rates.imu_rate_hz, scenario.seed, self.h)
        self.policy = policy
        self._streams = {"plant": self.h, "control": 1.0 / rates.control_rate_hz,
                         "imu": 1.0 / rates.imu_rate_hz}
        if policy is not None:
            self._streams["policy"] = 1.0 / policy_rate_hz
        # Without a policy: a constant feedback (45, or 75 with the swing feedback).
        self.feedback = np.zeros(FEEDBACK_SIZE + SWING_FEEDBACK_SIZE)
        self.latency = scenario.actuators.latency_ticks
        r = self.robot
        self._x = np.empty(r.nq_drake + r.nv_drake)
        self._nq = r.nq_drake
        self._scratch_ctrl = np.zeros(self.stepper.model.nu)
        self._torques = np.zeros(NUM_ACTUATORS)
        self.time = 0.0
        self._times, self._horizon, self._group = None, 30.0, 0
        self.held = np.zeros(5 * NUM_ACTUATORS)

    # --- state ---------------------------------------------------------------------------

    def reset(self, x_drake, soft: bool = True) -> None:
        """Time 0 with the robot at Drake-layout state ``x_drake``, the controller, IMU and
        policy at their initial state (CPG soft start when ``soft``), the hold at the
        controller's first command (as `tqbot_drake.walking.prepare_walk`)."""
        schedule, topology, phases = self._schedule_args
        self.controller = FastController(self.scenario, schedule, topology, phases)
        if soft:
            self.controller.soft_start()
        s = self.scenario
        self.imu = FastImu(s.imu, s.rates.imu_rate_hz, s.seed, self.h)
        if self.policy is not None:
            self.policy.reset()
        d = self.stepper.data
        d.qpos[:] = self.stepper.model.qpos0
        d.qvel[:] = 0.0
        d.qacc_warmstart[:] = 0.0
        self.robot.set_drake_state(d, x_drake)
        self.stepper.refresh()
        self.time = 0.0
        self._group = 0
        if self._times is None:
            self._extend_schedule(self._horizon)
        first = self.controller.command(0.0, self.current_feedback())
        self.held = first
        # The commands in flight (``latency`` ticks), oldest at ``_head``: a FIFO as a ring.
        self._delay = np.tile(first, (max(self.latency, 1), 1))
        self._head = np.zeros(1, dtype=np.int64)

    def set_schedule(self, schedule, topology: str = "divergent_2", initial_phases=None):
        """The gait schedule (and CPG topology, start phases) of the next `reset`: a study's
        worker walks many cells on one walker, the station built once."""
        if not schedule or schedule[0][0] != 0:
            raise ValueError("a gait schedule starts at t = 0")
        self._schedule_args = (list(schedule), topology, initial_phases)

    def current_feedback(self) -> np.ndarray:
        return self.policy.feedback if self.policy is not None else self.feedback

    def state(self) -> np.ndarray:
        """The robot's [q; v] in Drake's layout (the station's ``tqbot.state``)."""
        d = self.stepper.data
        return self.robot.drake_state(d.qpos, d.qvel, self._x)

    def motion(self) -> np.ndarray:
        """The middle segment's (q_WB, ω_W, v_W): the IMU's true motion."""
        r, x = self.robot, self.state()
        q0, v0 = r.base_q_drake, self._nq + r.base_v_drake
        return np.concatenate([x[q0:q0 + 4], x[v0:v0 + 6]])

    def measured_joint_state(self) -> np.ndarray:
        """[q, dq, τ] (48) of the 16 motors, as the station's ``tqbot.measured_joint_state``:
        τ the motor law at the held command and the current state."""
        r, d = self.robot, self.stepper.data
        if r.driver == "builtin_pd":
            self._pd_torques(self.held, d.qpos, d.qvel, r.actuated_qpos, r.actuated_dof,
                             self.stepper._effort, self._torques)
        else:
            self._a1_controls(self.held, d.qpos, d.qvel, r.actuated_qpos, r.actuated_dof,
                              self.stepper._effort, self.stepper._corner, self.stepper._speed,
                              self._scratch_ctrl, r.motor_actuators, self._torques)
        return np.concatenate([d.qpos[r.actuated_qpos], d.qvel[r.actuated_dof], self._torques])

    def trunk_contact(self) -> bool:
        """Whether a trunk segment touches the ground now (the walking job's fall rule)."""
        # Deferred: mujoco (the optional [mujoco] extra).
        import mujoco
        m, d, r = self.stepper.model, self.stepper.data, self.robot
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        geoms = d.contact.geom[:d.ncon][d.contact.dist[:d.ncon] < 0.0]
        return bool(np.isin(geoms, r.trunk_geoms).any())

    def joint_positions(self) -> np.ndarray:
        """The robot's joint angles in Drake's order (the state's q after the base)."""
        r = self.robot
        index = dict(zip(r.joint_names, r.joint_q_drake))
        return self.state()[np.array(sorted(index.values()))]

    @property
    def base_q(self) -> int:
        return self.robot.base_q_drake

    # --- time ----------------------------------------------------------------------------

    def advance(self, t_end: float, observe=None) -> None:
        """Runs every event group with time in [now, t_end) (Drake's AdvanceTo: the events at
        t_end are left for the next advance). ``observe()`` builds the actor's observation at a
        policy event (a policy with an actor).

        With the cable spine (and ``fused``), the groups run in compiled calls of up to
        `FUSED_CHUNK_S` (`_fused_advance`: the same kernels and MuJoCo's own
        ``mj_step1``/``mj_step2``, in the same order), an actor's policy groups in Python
        between them; otherwise (the joint spine's servos) one Python call per group."""
        if self._fusable():
            self._advance_fused(t_end, observe)
            return
        while True:
            if self._group >= len(self._times):
                self._extend_schedule(max(t_end, self._horizon) + 10.0)
            t = self._times[self._group]
            if t >= t_end:
                break
            mask = self._masks[self._group]
            if mask == _PLANT:  # a run of plant steps alone: one call
                run = self._plant_runs[self._group]
                last = min(self._group + run, int(np.searchsorted(self._times, t_end)))
                if not self.controller.cables:  # the joint spine's targets follow the CPG
                    self.stepper.servo_command[:] = self.controller.spine_joint_command(
                        t, self.current_feedback())
                self.stepper.step(self.held, last - self._group)
                self._group = last
                continue
            self._run_group(t, mask, observe)
            self._group += 1
        self.time = t_end

    def _fusable(self) -> bool:
        return self.fused and self.controller.cables

    def _advance_fused(self, t_end: float, observe) -> None:
        if self._times[-1] < t_end:
            self._extend_schedule(max(t_end, self._horizon) + 10.0)
        g_stop = int(np.searchsorted(self._times, t_end))
        latch = self.policy
        # An actor runs in Python: its policy groups take `_run_group`, the rest the kernel.
        calls_actor = latch is not None and latch.actor is not None
        if latch is not None and not calls_actor:
            latch.checked(latch.learned)  # refused before any step, as `latch` refuses it
        while self._group < g_stop:
            g0 = self._group
            if calls_actor and self._masks[g0] & _POLICY:
                self._run_group(self._times[g0], self._masks[g0], observe)
                self._group += 1
                continue
            g1 = min(g_stop, int(np.searchsorted(self._times, self._times[g0] + FUSED_CHUNK_S)))
            if calls_actor:
                g1 = min(g1, int(self._next_policy[g0]))
            self._run_fused(g0, g1, latch is not None and not calls_actor)
        self.time = t_end

    def _run_fused(self, g0: int, g1: int, latches: bool) -> None:
        """Groups [g0, g1) in one kernel call (``latches``: the policy latch's groups in it)."""
        c, st, imu, latch = self.controller, self.stepper, self.imu, self.policy
        entry_times, gaits, offsets = c.stacked_schedule
        feedback = np.zeros(FEEDBACK_SIZE + SWING_FEEDBACK_SIZE)
        current = self.current_feedback()
        feedback[:len(current)] = current
        if latches:
            fmap, prior, learned = latch.map, latch.prior, np.asarray(latch.learned, float)
            held_fb, action = latch.held, latch.action.copy()
        else:
            fmap, prior = np.zeros((0, 0)), feedback[:0]
            learned, held_fb, action = prior, feedback, prior
        qpos, qvel, length, rate, ctrl, qfrc = st._views
        held = self.held.copy()
        # The block window follows the base once a call (the robot moves millimetres in one;
        # the window's far rows are blocks away from every foot).
        st.follow()
        noise = imu.normals(np.count_nonzero(self._masks[g0:g1] & _IMU))
        step1, step2 = _mujoco_library_functions()
        status = _fused_advance(
            step1, step2, st.model._address, st.data._address, g0, g1, self._times, self._masks,
            self._plant_runs, qpos, qvel, length, rate, ctrl, qfrc, st._ints, st._floats,
            st.torques, st._diagnostics, held, self._delay, self._head, self.latency,
            c.cpg, entry_times, gaits, offsets, feedback, c._A, c._b, c.winch, c.statics,
            c._points, c._statics_params, c._edges, c._params, SPINE_ROLL_SIGN, c._lam,
            c._set, latches, fmap, prior, learned, held_fb, action, imu.state, noise,
            imu._params, self.robot.base_qpos, self.robot.base_dof)
        st.tensions[:], st.lengths[:], st.slack[:] = st._diagnostics
        self.held = held
        if latches:
            latch.action, latch.feedback = action, feedback
        if status < 0:
            self._group = -status - 1
            raise ValueError(f"FastController: the desired spine posture at "
                             f"t = {self._times[self._group]:.4f} s is not finite")
        self._group = g1

    def _extend_schedule(self, horizon: float) -> None:
        """The merged event groups of every stream up to ``horizon``: their times (each
        stream's k·period, equal times one group) and which streams are due."""
        bits = {"plant": _PLANT, "control": _CONTROL, "imu": _IMU, "policy": _POLICY}
        times = {}
        for name, period in self._streams.items():
            for t in event_times(period, 0.0, horizon):
                times[t] = times.get(t, 0) | bits[name]
        self._times = np.array(sorted(times))
        self._masks = np.array([times[t] for t in self._times], dtype=np.int64)
        # For each group, how many plant-only groups start there (0 where it is not one).
        runs = np.zeros(len(self._masks), dtype=np.int64)
        count = 0
        for g in range(len(self._masks) - 1, -1, -1):
            count = count + 1 if self._masks[g] == _PLANT else 0
            runs[g] = count
        self._plant_runs = runs
        # For each group (and one past the last), the first policy group at or after it
        # (len: none).
        following = np.full(len(self._masks) + 1, len(self._masks), dtype=np.int64)
        for g in range(len(self._masks) - 1, -1, -1):
            following[g] = g if self._masks[g] & _POLICY else following[g + 1]
        self._next_policy = following  # its last entry: past the schedule's end
        self._horizon = horizon

    def _run_group(self, t, mask, observe) -> None:
        # Every read first (the values before any event of this group), then every update.
        self.time = t
        controller = self.controller
        feedback = self.current_feedback()
        control, plant = mask & _CONTROL, mask & _PLANT
        if plant and not controller.cables:
            self.stepper.servo_command[:] = controller.spine_joint_command(t, feedback)
        motion = self.motion() if mask & _IMU else None
        learned = None
        if mask & _POLICY:
            learned = (self.policy.actor(observe()) if self.policy.actor is not None
                       else self.policy.learned)
        # The command before the tick, then the tick (both read the state before it).
        new_held = controller.command_and_tick(t, feedback) if control else None
        if motion is not None:
            self.imu.sample(motion, t)
        if learned is not None:
            self.policy.latch(learned)
        if plant:
            self.stepper.step(self.held)
        if new_held is not None:
            if self.latency:
                head = int(self._head[0])
                self.held = self._delay[head].copy()
                self._delay[head] = new_held
                self._head[0] = (head + 1) % self.latency
            else:
                self.held = new_held


class _StationImu:
    """The Drake station's IMU outputs, read like `FastImu`'s."""

    def __init__(self, station, context):
        self._attitude = station.GetOutputPort("imu.attitude")
        self._rate = station.GetOutputPort("imu.angular_velocity")
        self._context = context

    @property
    def attitude(self) -> np.ndarray:
        return self._attitude.Eval(self._context)

    @property
    def angular_velocity(self) -> np.ndarray:
        return self._rate.Eval(self._context)


#: How far [s] from a tick time the Drake fast loop's command source answers (ticks are
#: 1/300 s apart; Drake's hold samples at the very times `event_times` gives).
SOURCE_TIME_TOLERANCE_S = 1e-9


class DrakeFastWalker(FastWalker):
    """The fast loop on Drake's physics: the controller and policy latch as plain state (as
    `FastWalker`), the station — plant, command hold, IMU, measured joint state — as Drake's
    station systems alone, its motor command fed by a `TrajectorySource` instead of the
    controller. The controller's ticks read nothing of the plant (the CPG's feedback is the
    policy latch's), so each stretch up to the next event that must see the plant (a policy
    with an actor, or the advance's end) is computed first — its first group in Python, its
    other ticks in one compiled call (`_control_ticks`) — and put on the source as a
    value at each of their tick times; then one `AdvanceTo` runs the station's own
    events (plant steps, the hold's and the IMU's samples) in Drake's order. The hold samples
    the source at each tick, so it latches each tick's value exactly when the walking
    Diagram's hold latches the controller's, and the walk is the walking Diagram's to the last
    digit (tests/test_fast_loop.py). The joint spine is not supported here (its servo targets
    follow the CPG between ticks).

    ``recorded``: a list, or None; when a list, each (tick time, command) put on the source
    is appended (the bench replays them)."""

    def __init__(self, scenario, schedule, topology="divergent_2", initial_phases=None,
                 policy: FastPolicyLatch | None = None, policy_rate_hz: float = 50.0,
                 visual: bool = False):
        if scenario.robot.spine.model != "cables":
            raise ValueError("DrakeFastWalker drives the cable spine only (robot.spine.model)")
        scenario = copy.deepcopy(scenario)
        scenario.physics.engine = "drake"
        self.scenario = scenario
        builder = DiagramBuilder()
        self.source = builder.AddNamedSystem("command_source", TrajectorySource(
            DiscreteTimeTrajectory([0.0], [np.zeros((5 * NUM_ACTUATORS, 1))])))
        make_station(scenario, builder=builder, visual=visual,
                     command_source=self.source.get_output_port())
        self.station = builder.Build()
        self.station.set_name("tqbot_station")
        self.simulator = Simulator(self.station)
        self.context = self.simulator.get_mutable_context()
        self.plant = get_plant(self.station)
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self._instance = self.plant.GetModelInstanceByName("tqbot")
        self._default_discrete = self.context.get_discrete_state().Clone()
        self._state_port = self.station.GetOutputPort("tqbot.state")
        self._measured_port = self.station.GetOutputPort("tqbot.measured_joint_state")
        self.controller = FastController(scenario, schedule, topology, initial_phases)
        self._schedule_args = (schedule, topology, initial_phases)
        rates = scenario.rates
        self.h = rates.plant_time_step
        self.imu = _StationImu(self.station, self.context)
        self.policy = policy
        self._streams = {"control": 1.0 / rates.control_rate_hz}
        if policy is not None:
            self._streams["policy"] = 1.0 / policy_rate_hz
        self.feedback = np.zeros(FEEDBACK_SIZE + SWING_FEEDBACK_SIZE)
        self.time = 0.0
        self._times, self._horizon, self._group = None, 30.0, 0
        self.held = np.zeros(5 * NUM_ACTUATORS)
        self._contacts = None
        self._pending_t, self._pending = [], []
        self.recorded = None

    def reset(self, x_drake, soft: bool = True) -> None:
        schedule, topology, phases = self._schedule_args
        self.controller = FastController(self.scenario, schedule, topology, phases)
        if soft:
            self.controller.soft_start()
        if self.policy is not None:
            self.policy.reset()
        self.context.SetTime(0.0)
        self.context.SetDiscreteState(self._default_discrete)
        self.plant.SetPositionsAndVelocities(self.plant_context, self._instance, x_drake)
        first = self.controller.command(0.0, self.current_feedback())
        set_held_command(self.station, self.context, first)
        self.held = first
        self._pending_t, self._pending = [], []
        self.set_source([0.0], [first])
        self.simulator.Initialize()
        self.time = 0.0
        self._group = 0
        if self._times is None:
            self._extend_schedule(self._horizon)

    def set_source(self, times, commands) -> None:
        """The station's command at the tick times ``times``: ``commands[k]`` at ``times[k]``
        (a `DiscreteTimeTrajectory` on the `TrajectorySource`: the hold samples it only at
        its ticks, and a sample at any other time is an error, not a silently held value)."""
        self.source.UpdateTrajectory(DiscreteTimeTrajectory(
            list(times), [np.reshape(c, (-1, 1)) for c in commands], SOURCE_TIME_TOLERANCE_S))

    def state(self) -> np.ndarray:
        return self._state_port.Eval(self.context)

    def measured_joint_state(self) -> np.ndarray:
        return self._measured_port.Eval(self.context)

    def trunk_contact(self) -> bool:
        if self._contacts is None:
            self._contacts = GroundContacts(self.plant)
            self._query = self.station.GetOutputPort("plant.geometry_query")
        return self._contacts.classify(self._query.Eval(self.context))[1]

    def joint_positions(self) -> np.ndarray:
        return self.state()[7:self.plant.num_positions(self._instance)]

    @property
    def base_q(self) -> int:
        return 0  # Drake's floating base leads the robot's q

    def advance(self, t_end: float, observe=None) -> None:
        if self._times[-1] < t_end:
            self._extend_schedule(max(t_end, self._horizon) + 10.0)
        g_stop = int(np.searchsorted(self._times, t_end))
        calls_actor = self.policy is not None and self.policy.actor is not None
        while self._group < g_stop:
            g0 = self._group
            t0, mask = self._times[g0], self._masks[g0]
            if calls_actor and mask & _POLICY:
                self._station_to(t0)  # the actor observes the plant at its event
            self._run_group(t0, mask, observe)
            # Every control-only group up to the next policy group: one compiled call.
            g1 = min(g_stop, int(self._next_policy[g0 + 1]))
            if g1 > g0 + 1:
                self._ticks(g0 + 1, g1)
            self._group = g1
        self._station_to(t_end)
        self.time = t_end

    def _ticks(self, g0: int, g1: int) -> None:
        """The control ticks of groups [g0, g1) (control-only) in one compiled call."""
        c = self.controller
        entry_times, gaits, offsets = c.stacked_schedule
        times = self._times[g0:g1]
        feedback = self.current_feedback()
        swing = feedback[FEEDBACK_SIZE:] if len(feedback) > FEEDBACK_SIZE else c._no_swing
        out = np.empty((len(times), 5 * NUM_ACTUATORS))
        bad = _control_ticks(times, entry_times, gaits, offsets, c.cpg,
                             np.ascontiguousarray(feedback[:FEEDBACK_SIZE]), swing, c._A, c._b,
                             c.winch, c.statics, c._points, c._statics_params, c._edges,
                             c._params, SPINE_ROLL_SIGN, out, c._lam, c._set)
        if bad >= 0:
            raise ValueError(f"FastController: the desired spine posture at "
                             f"t = {times[bad]:.4f} s is not finite")
        self._pending_t.extend(times)
        self._pending.extend(out)
        self.held = out[-1]

    def _station_to(self, t: float) -> None:
        if self._pending:  # the commands computed since the last advance, onto the source
            self.set_source(self._pending_t, self._pending)
            if self.recorded is not None:
                self.recorded.extend(zip(self._pending_t, (c.copy() for c in self._pending)))
            self._pending_t, self._pending = [], []
        if t > self.context.get_time():
            self.simulator.AdvanceTo(t)

    def _run_group(self, t, mask, observe) -> None:
        # Every read first (what the walking Diagram's events at t see), then every update;
        # the new command goes onto the source at t, where the station's hold samples it.
        self.time = t
        controller = self.controller
        feedback = self.current_feedback()
        learned = None
        if mask & _POLICY:
            learned = (self.policy.actor(observe()) if self.policy.actor is not None
                       else self.policy.learned)
        if mask & _CONTROL:
            new_held = controller.command_and_tick(t, feedback)
            self._pending_t.append(t)
            self._pending.append(new_held)
            self.held = new_held
        if learned is not None:
            self.policy.latch(learned)


def make_fast_walker(scenario, schedule, robot=None, initial_phases=None):
    """The fast loop's walker on the scenario's engine: `FastWalker` (MuJoCo) or
    `DrakeFastWalker` (Drake, the cable spine). `fast_walk` takes one to reuse."""
    scenario = copy.deepcopy(scenario)  # the walker keeps it
    if scenario.physics.engine == "mujoco":
        return FastWalker(scenario, schedule, robot, initial_phases=initial_phases)
    return DrakeFastWalker(scenario, schedule, initial_phases=initial_phases)


def reset_standing(walker, scenario, start_xy=(0.0, 0.0), heading: float = 0.0) -> None:
    """Resets a fast-loop walker (either engine) to time 0 with the robot in the IK standing
    pose at ``start_xy`` [m] facing ``heading`` [rad] (`set_standing_state`'s pose)."""
    if isinstance(walker, DrakeFastWalker):
        set_standing_state(walker.plant, walker.context, scenario, xy=start_xy,
                           heading=heading)
        walker.reset(walker.plant.GetPositionsAndVelocities(walker.plant_context,
                                                            walker._instance))
    else:
        walker.reset(walker.robot.standing_state(start_xy, heading))


def fast_walk(scenario, gait="trot", duration: float = 20.0, schedule=None,
              initial_phases=None, start_xy=(0.0, 0.0), heading: float = 0.0,
              stop_on_fall: bool = True, feedback=None, robot=None, walker=None):
    """`tqbot_drake.walking.run_walk` through the fast loop, on the scenario's engine (MuJoCo:
    `FastWalker`; Drake: `DrakeFastWalker`, the cable spine): the same walk, metrics and 50 Hz
    series (a `WalkResult`), repeating the walking Diagram to the last digit, faster (no
    Meshcat, no feedback system: a constant ``feedback`` (45 or 75) instead). ``walker``: a
    walker of this scenario and schedule to reuse (a study's worker keeps one)."""
    start_xy = tuple(float(v) for v in start_xy)
    if len(start_xy) != 2 or not np.all(np.isfinite(start_xy)):
        raise ValueError(f"start_xy {start_xy}: two finite values [m]")
    scenario = copy.deepcopy(scenario)
    schedule = schedule or gait_schedule(gait)
    if walker is None:
        walker = make_fast_walker(scenario, schedule, robot, initial_phases)
    else:
        walker.set_schedule(schedule, initial_phases=initial_phases)
    walker.feedback = (np.asarray(feedback, dtype=float) if feedback is not None
                       else np.zeros(FEEDBACK_SIZE + SWING_FEEDBACK_SIZE))
    reset_standing(walker, scenario, start_xy, heading)
    period = 1.0 / LOG_RATE_HZ
    q0 = walker.base_q
    rows, setpoints, stance, trunk, times, joints = [], [], [], [], [], []
    started = time.perf_counter()

    def log(t) -> None:
        # What the walking diagram's 50 Hz loggers see at t: the state after every event
        # before t (their publish ends the step that reaches t).
        times.append(t)
        rows.append(walker.state().copy())
        joints.append(walker.joint_positions().copy())
        fb = walker.current_feedback()
        setpoints.append(walker.controller.setpoints(t, fb).copy())
        stance.append(walker.controller.stance_weight(t).copy())
        trunk.append(walker.trunk_contact())
    t, k = 0.0, 0
    log(t)
    while t < duration - 1e-9:
        k += 1
        t = min(duration, k * period)
        walker.advance(t)
        log(t)
        if stop_on_fall and k % int(LOG_RATE_HZ) == 0:
            x = np.array(rows)
            rpy = metrics.roll_pitch_yaw(x[:, q0:q0 + 4])
            if metrics.detect_fall(rpy[:, 0], rpy[:, 1], trunk) is not None:
                break
    wall = time.perf_counter() - started
    x = np.array(rows)
    rpy = metrics.roll_pitch_yaw(x[:, q0:q0 + 4])
    xyz = x[:, q0 + 4:q0 + 7]
    reason = metrics.detect_fall(rpy[:, 0], rpy[:, 1], trunk)
    fall_time = None
    if reason is not None:
        tilted = np.nonzero(metrics.tilt(rpy[:, 0], rpy[:, 1]) > metrics.FALL_TILT)[0]
        touched = np.nonzero(trunk)[0]
        fall_time = float(min([times[i[0]] for i in (tilted, touched) if len(i)]))
    simulated = min(t, duration)
    displacement = metrics.net_displacement(xyz, float(rpy[0, 2]))
    name = schedule[0][1].name if len(schedule) == 1 else "+".join(g.name for _, g in schedule)
    return WalkResult(
        gait=name, duration_s=float(simulated),
        stability_value=metrics.stability_value(rpy[:, 0], rpy[:, 1]),
        travel_distance_m=metrics.travel_distance(xyz),
        net_displacement_m=(float(displacement[0]), float(displacement[1])),
        mean_speed_mps=float(displacement[0] / simulated), fell=reason is not None,
        fall_reason=reason, fall_time_s=fall_time, realtime_factor=float(simulated / wall),
        times=np.array(times), base_positions=xyz, base_roll_pitch_yaw=rpy,
        setpoints=np.array(setpoints), stance_weight=np.array(stance),
        joint_positions=np.array(joints))


def event_times(period: float, start: float, end: float):
    """The periodic stream's event times k·period in [start, end) (Drake's
    ``offset + k·period`` with offset 0)."""
    k = int(np.ceil(start / period))
    if k * period < start:
        k += 1
    times = []
    while k * period < end:
        times.append(k * period)
        k += 1
    return times


__all__ = ["FastController", "FastImu", "FastPolicyLatch", "FastWalker", "DrakeFastWalker",
           "reset_standing",
           "event_times",
           "fast_walk", "make_fast_walker",
           "FEEDBACK_SIZE", "LEG_COMMAND_SIZE"]

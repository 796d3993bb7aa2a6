"""The learning env on MuJoCo through the fast loop: `FastTqbotEnv`.

The same task, configuration, episode draws, observations, rewards, termination and
curriculum as `tqbot_drake.rl.env.TqbotEnv` (they share `_EnvBase`); what differs is what
simulates the walk: `tqbot_drake.fast_loop.FastWalker` — MuJoCo's physics (the model of
`tqbot_drake.mujoco_model`, built from the same source as Drake's) and the controller, IMU and
policy latch on the LeafSystems' own kernels, in Drake's event order — instead of the walking
Diagram. Each env owns its `MjModel`, so a tile redraw moves that model's blocks (microseconds,
against about 2 s for Drake's scene graph) and randomisation edits that model's friction and
payload. `make_env` picks the env of the scenario's ``physics.engine``.

Friction: Drake combines two contacting geometries' coefficients as 2μ₁μ₂/(μ₁ + μ₂), MuJoCo
takes the larger; a randomised foot friction μ is therefore applied in MuJoCo as the pair's
Drake-combined value with the ground on both the feet and the ground, so the two engines see
the same effective coefficient.
"""

import numba
import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix

from tqbot_drake.fast_loop import DrakeFastWalker, FastPolicyLatch, FastWalker
from tqbot_drake.foot_contact import GroundContacts
from tqbot_drake.model import ACTUATED_JOINTS, LEG_NAMES
from tqbot_drake.mujoco_model import make_mujoco_robot
from tqbot_drake.rl.env import SimulationDiverged, TqbotEnv, _EnvBase
from tqbot_drake.rl.policy import actor_observation, reference_positions
from tqbot_drake.station import find_rough_terrain, set_standing_state
from tqbot_drake.terrain import RoughTerrain


class FastTqbotEnv(_EnvBase):
    """A learning task on MuJoCo through the fast loop (module docstring); arguments as
    `TqbotEnv`'s. The scenario's ``physics.engine`` is taken as ``mujoco``."""

    def _build(self, actor) -> None:
        # Deferred: mujoco (the optional [mujoco] extra).
        import mujoco
        self._mujoco = mujoco
        scenario = self.scenario
        scenario.physics.engine = "mujoco"
        task, config = self.task, self.config
        self.prior = task.prior_action(config)
        self.robot = make_mujoco_robot(scenario)
        self.model = self.robot.model
        self._latch = FastPolicyLatch(task.feedback_map(config), self.prior,
                                      task.held_feedback(config), actor)
        self.walker = FastWalker(scenario, task.gait_schedule(), self.robot, self.model,
                                 policy=self._latch,
                                 policy_rate_hz=float(config["env"]["policy_rate_hz"]))
        self.data = self.walker.stepper.data
        self._q_reference = reference_positions(scenario)
        self.terrain = None
        if scenario.terrain.kind == "rough":
            self.terrain = RoughTerrain(scenario.terrain, None, list(self.robot.block_geoms),
                                        self._initial_heights())
        r = self.robot
        index = dict(zip(r.joint_names, r.joint_v_drake))
        self._leg_v = np.array([index[name] for name in ACTUATED_JOINTS[:12]])
        self._nominal_mass = float(self.model.body_mass[r.middle_body])
        self._nominal_friction = self.model.geom_friction[:, 0].copy()
        self._world_geoms = np.flatnonzero(self.model.geom_bodyid == 0)
        self._command = np.zeros(task.num_commands)
        # geom id → foot index 0..3, or -1 (trunk), or -2 (anything else of the robot).
        self._role = np.full(self.model.ngeom, -3, dtype=np.int64)
        self._role[np.flatnonzero(self.model.geom_contype)] = -2
        self._role[r.trunk_geoms] = -1
        self._role[r.foot_geoms] = np.arange(4)

    def _initial_heights(self):
        return self.walker.stepper.block_heights

    def _restart(self) -> None:
        pass  # the walker's reset (in _prepare) restores every state

    def _set_heights(self, heights) -> None:
        self.walker.stepper.set_block_heights(heights)
        self.terrain.heights = np.asarray(heights, dtype=float)

    def _prepare(self, start, heading) -> None:
        heights = None if self.terrain is None else self.terrain.heights
        self.walker.reset(self.robot.standing_state(start, heading, heights))

    def _apply_randomisation(self, friction: float, payload: float) -> None:
        ground = self.scenario.ground.dynamic_friction
        combined = 2.0 * friction * ground / (friction + ground)  # Drake's pair rule
        self.model.geom_friction[:, 0] = self._nominal_friction
        self.model.geom_friction[self.robot.foot_geoms, 0] = combined
        self.model.geom_friction[self._world_geoms, 0] = combined
        self.model.body_mass[self.robot.middle_body] = self._nominal_mass + payload

    def _begin(self, command: float) -> None:
        self._latch.learned = np.zeros(self.task.num_actions)
        self._command = np.full(self.task.num_commands, command)

    def _advance(self, t: float, action) -> None:
        if action is not None:
            self._latch.learned = action
        self.walker.advance(t, self._actor_observation)
        if not np.all(np.isfinite(self.data.qpos)):
            episode = self._episode
            raise SimulationDiverged(
                f"{self.task.name}: the MuJoCo simulation diverged by t = {t:.3f} s (tile "
                f"{episode['tile']}, heading {episode['heading']:.3f})")

    def _latched_action(self) -> np.ndarray:
        return self._latch.action.copy()

    def _actor_observation(self, feet=None, measured=None) -> np.ndarray:
        """The actor's observation now; ``feet``, ``measured``: the feet's contacts and the
        motors' measured state of this state when the caller has them already (one collision
        pass per step, not two)."""
        w = self.walker
        extras = []
        for extra in self.task.observation_extras:
            if extra == "stance_weight":
                extras.append(w.controller.stance_weight(w.time).copy())
            else:
                extras.append((self._feet_down() if feet is None else feet).astype(float))
        if measured is None:
            measured = w.measured_joint_state()
        return actor_observation(measured, w.imu.attitude,
                                 w.imu.angular_velocity, w.controller.phases,
                                 self._latch.action, self._command, self._q_reference, extras)

    def _feet_down(self) -> np.ndarray:
        """Each foot touching the ground now (the station's ``tqbot.foot_contact``)."""
        self._collide()
        return self._contacts()[0]

    def stance(self) -> np.ndarray:
        """Each leg in stance (the CPG's stance weight above ½), (4,) bool."""
        return self.walker.controller.stance_weight(self.walker.time) > 0.5

    def foot_probe(self) -> dict:
        """As `TqbotEnv.foot_probe`: the feet's centres, horizontal speeds, and top or face
        contacts (the contact normal within 45° of vertical, or not)."""
        d, r = self.data, self.robot
        self._collide()
        self._mujoco.mj_comPos(self.model, d)
        self._mujoco.mj_comVel(self.model, d)
        top, face = np.zeros(4, bool), np.zeros(4, bool)
        for c in range(d.ncon):
            contact = d.contact[c]
            if contact.dist >= 0.0:
                continue
            roles = self._role[contact.geom]
            if min(roles) != -3 or max(roles) < 0:
                continue
            foot = int(max(roles))
            if abs(contact.frame[2]) >= np.cos(np.pi / 4):
                top[foot] = True
            else:
                face[foot] = True
        velocity = np.zeros(6)
        speed = np.zeros(4)
        for k, body in enumerate(r.foot_bodies):
            self._mujoco.mj_objectVelocity(self.model, d, self._mujoco.mjtObj.mjOBJ_BODY,
                                           int(body), velocity, 0)
            speed[k] = np.linalg.norm(velocity[3:5])
        return dict(position=d.xpos[r.foot_bodies].copy(), speed=speed, top=top, face=face)

    def _collide(self) -> None:
        """Positions and contacts of the current state (the last step computed its own before
        it integrated)."""
        self._mujoco.mj_kinematics(self.model, self.data)
        self._mujoco.mj_collision(self.model, self.data)

    def _contacts(self):
        """(feet touching the ground (4), a trunk segment touching it) after `_collide`."""
        d = self.data
        contact = np.zeros(4, dtype=bool)
        if not d.ncon:
            return contact, False
        trunk = _contact_kernel(d.ncon, d.contact.dist, d.contact.geom, self._role, contact)
        return contact, bool(trunk)

    def _measure(self) -> dict:
        w, d, r = self.walker, self.data, self.robot
        x = w.state()
        q0, v0 = r.base_q_drake, r.nq_drake + r.base_v_drake
        quaternion = x[q0:q0 + 4] / np.linalg.norm(x[q0:q0 + 4])
        R = RotationMatrix(Quaternion(quaternion))
        self._collide()
        contact, body_contact = self._contacts()
        measured = w.measured_joint_state()
        return dict(R=R, p=x[q0 + 4:q0 + 7].copy(), v_W=x[v0 + 3:v0 + 6].copy(),
                    omega_W=x[v0:v0 + 3].copy(), feet=d.xpos[r.foot_bodies].copy(),
                    contact=contact, body_contact=body_contact,
                    leg_velocity=x[r.nq_drake + self._leg_v], measured=measured,
                    policy=self._actor_observation(contact, measured))


class DrakeFastTqbotEnv(FastTqbotEnv):
    """A learning task on Drake's physics through the fast loop (`DrakeFastWalker`: Drake's
    station Diagram alone, the controller and policy latch as plain state), repeating
    `TqbotEnv` — the walking Diagram with the `PolicySystem` — step for step
    (tests/test_fast_env.py), faster. Measurements, terrain and randomisation as `TqbotEnv`'s
    (the station's plant and scene graph)."""

    def _build(self, actor) -> None:
        scenario = self.scenario
        scenario.physics.engine = "drake"
        task, config = self.task, self.config
        self.prior = task.prior_action(config)
        self._latch = FastPolicyLatch(task.feedback_map(config), self.prior,
                                      task.held_feedback(config), actor)
        self.walker = DrakeFastWalker(scenario, task.gait_schedule(), policy=self._latch,
                                      policy_rate_hz=float(config["env"]["policy_rate_hz"]))
        w = self.walker
        self.station, self.context = w.station, w.context
        self.plant, self.plant_context = w.plant, w.plant_context
        self._instance = w._instance
        self._q_reference = reference_positions(scenario)
        self.terrain = find_rough_terrain(self.station, scenario)
        self._scene_graph = self.station.GetSubsystemByName("scene_graph")
        self._query_port = self.station.GetOutputPort("plant.geometry_query")
        self._middle = self.plant.GetBodyByName("middle", self._instance)
        self._feet = [self.plant.GetBodyByName(f"{leg}_foot", self._instance)
                      for leg in LEG_NAMES]
        self._contacts_of = GroundContacts(self.plant)
        self._contacts = self._contacts_of  # TqbotEnv's randomisation reads this name
        self._leg_v = TqbotEnv._leg_velocity_indices(self)
        self._nominal_mass = self._middle.default_mass()
        self._command = np.zeros(task.num_commands)

    def _set_heights(self, heights) -> None:
        TqbotEnv._set_heights(self, heights)

    def _prepare(self, start, heading) -> None:
        heights = None if self.terrain is None else self.terrain.heights
        set_standing_state(self.plant, self.context, self.scenario, xy=start, heading=heading,
                           heights=heights)
        self.walker.reset(self.plant.GetPositionsAndVelocities(self.plant_context,
                                                               self._instance))

    def _apply_randomisation(self, friction: float, payload: float) -> None:
        TqbotEnv._apply_randomisation(self, friction, payload)

    def _advance(self, t: float, action) -> None:
        if action is not None:
            self._latch.learned = action
        try:
            self.walker.advance(t, self._actor_observation)
        except RuntimeError as e:
            episode = self._episode
            raise SimulationDiverged(
                f"{self.task.name}: the simulation failed at t = {t:.3f} s "
                f"(tile {episode['tile']}, heading {episode['heading']:.3f}): {e}") from e

    def _feet_down(self) -> np.ndarray:
        return self._contacts_of.classify(self._query_port.Eval(self.context))[0]

    def _query(self):
        return self._query_port.Eval(self.context)

    def foot_probe(self) -> dict:
        return TqbotEnv.foot_probe(self)

    def _measure(self) -> dict:
        plant, pc = self.plant, self.plant_context
        X = plant.EvalBodyPoseInWorld(pc, self._middle)
        V = plant.EvalBodySpatialVelocityInWorld(pc, self._middle)
        feet = np.array([plant.EvalBodyPoseInWorld(pc, b).translation() for b in self._feet])
        contact, body_contact = self._contacts_of.classify(self._query_port.Eval(self.context))
        v = plant.GetVelocities(pc, self._instance)
        measured = self.walker.measured_joint_state()
        return dict(R=X.rotation(), p=X.translation(), v_W=V.translational(),
                    omega_W=V.rotational(), feet=feet, contact=contact,
                    body_contact=body_contact, leg_velocity=v[self._leg_v],
                    measured=measured, policy=self._actor_observation(contact, measured))


@numba.njit(cache=True)
def _contact_kernel(ncon, dist, geom, role, feet) -> bool:
    """`FastTqbotEnv._contacts` over MuJoCo's contact arrays: the robot–world pairs that
    penetrate (role −3 is the world side); sets ``feet`` and returns a trunk touching."""
    trunk = False
    for c in range(ncon):
        if dist[c] >= 0.0:
            continue
        a, b = role[geom[c, 0]], role[geom[c, 1]]
        if min(a, b) != -3:
            continue
        hi = max(a, b)
        if hi >= 0:
            feet[hi] = True
        elif hi == -1:
            trunk = True
    return trunk


def make_env(task: str = "feedback-offset", scenario=None, config=None, **kwargs):
    """The env of the scenario's ``physics.engine`` and ``physics.loop``: on Drake `TqbotEnv`
    (the walking Diagram, ``loop: diagram``, the default) or `DrakeFastTqbotEnv` (``loop:
    fast``); on MuJoCo `FastTqbotEnv` (the fast loop). Arguments as `TqbotEnv`'s."""
    if scenario is not None and scenario.physics.engine == "mujoco":
        return FastTqbotEnv(task, scenario, config, **kwargs)
    if scenario is not None and scenario.physics.loop == "fast":
        return DrakeFastTqbotEnv(task, scenario, config, **kwargs)
    return TqbotEnv(task, scenario, config, **kwargs)


__all__ = ["FastTqbotEnv", "DrakeFastTqbotEnv", "make_env"]

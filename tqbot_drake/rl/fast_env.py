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

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix

from tqbot_drake.fast_loop import FastPolicyLatch, FastWalker
from tqbot_drake.model import ACTUATED_JOINTS
from tqbot_drake.mujoco_model import make_mujoco_robot
from tqbot_drake.rl.env import SimulationDiverged, TqbotEnv, _EnvBase
from tqbot_drake.rl.policy import actor_observation, reference_positions
from tqbot_drake.terrain import BLOCK_DEPTH, RoughTerrain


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
        n = self.scenario.terrain.blocks_per_side
        z = self.model.geom_pos[self.robot.block_geoms, 2]
        return (z + BLOCK_DEPTH / 2).reshape(n, n)

    def _restart(self) -> None:
        pass  # the walker's reset (in _prepare) restores every state

    def _set_heights(self, heights) -> None:
        self.robot.set_block_heights(self.model, heights)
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

    def _actor_observation(self) -> np.ndarray:
        w = self.walker
        extras = []
        for extra in self.task.observation_extras:
            if extra == "stance_weight":
                extras.append(w.controller.stance_weight(w.time).copy())
            else:
                self._collide()
                extras.append(self._contacts()[0].astype(float))
        return actor_observation(w.measured_joint_state(), w.imu.attitude,
                                 w.imu.angular_velocity, w.controller.phases,
                                 self._latch.action, self._command, self._q_reference, extras)

    def _collide(self) -> None:
        """Positions and contacts of the current state (the last step computed its own before
        it integrated)."""
        self._mujoco.mj_kinematics(self.model, self.data)
        self._mujoco.mj_collision(self.model, self.data)

    def _contacts(self):
        """(feet touching the ground (4), a trunk segment touching it) after `_collide`."""
        d = self.data
        contact, body_contact = np.zeros(4, dtype=bool), False
        if d.ncon:
            geoms = d.contact.geom[:d.ncon]
            touching = d.contact.dist[:d.ncon] < 0.0
            roles = self._role[geoms]
            for a, b in roles[touching]:
                role = max(a, b) if min(a, b) == -3 else None  # robot–world pairs only
                if role is None:
                    continue
                if role >= 0:
                    contact[role] = True
                elif role == -1:
                    body_contact = True
        return contact, body_contact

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
                    policy=self._actor_observation())


def make_env(task: str = "feedback-offset", scenario=None, config=None, **kwargs):
    """The env of the scenario's ``physics.engine``: `TqbotEnv` (drake: the walking Diagram)
    or `FastTqbotEnv` (mujoco: the fast loop). Arguments as `TqbotEnv`'s."""
    if scenario is not None and scenario.physics.engine == "mujoco":
        return FastTqbotEnv(task, scenario, config, **kwargs)
    return TqbotEnv(task, scenario, config, **kwargs)


__all__ = ["FastTqbotEnv", "make_env"]

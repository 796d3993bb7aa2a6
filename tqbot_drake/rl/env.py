"""The gymnasium environments: TQbot walking with a learned feedback (SPEC §5).

One `TqbotEnv` holds one walking diagram — station, controller, and a `PolicySystem` whose
``action`` input the env fixes each step — and one `Simulator`, both built once. A reset puts
the diagram's state back to its defaults (parameters and geometry untouched), draws the episode
(start place and heading on the rough tile, command, randomisation) from the env's seeded
generator, and re-initialises the simulator; nothing is rebuilt. On rough ground the tile's
blocks are redrawn in the Context (`RoughTerrain.set_heights`, about 2 s) at a seeded reset and
every ``env.terrain_redraw_episodes`` episodes, with heights keyed by (``terrain_seed``, a draw
from the env's generator): training and evaluation envs given different ``terrain_seed`` never
share a tile.

A step is one policy period (1/50 s): the action is fixed on the policy's input, the simulator
advances one period (the policy system latches the action at the period's start, exactly as
the deployed `FeedbackPolicy` does), then rewards and termination are measured from the
plant's state. Terminated = a fall by the walking metrics' rule (middle-segment tilt beyond
`metrics.FALL_TILT`, or a trunk segment touching the ground); truncated = the episode's time
limit. The two are kept apart (PPO bootstraps the value on truncation only).

Observations are a dict of two groups (rsl-rl's observation groups):

* ``policy`` — what the robot measures (`tqbot_drake.rl.policy.actor_observation`), the actor's
  only input. The thesis also fed the base's linear velocity to the actor; TQbot has no sensor
  for it (an IMU integrates acceleration into drift within seconds), so here it is privileged;
* ``privileged`` — the critic's extras, from the simulation's truth: the base velocity in the
  heading frame (3), its height above the ground under it (1), foot contact (4), each foot's
  clearance above the ground under it (4), true roll and pitch (2).

Same seed, same episode, bit for bit: the simulation is deterministic and every random draw
comes from the env's generator (gymnasium's ``np_random``) or a fixed seed.
"""

import copy

import gymnasium as gym
import numpy as np
from pydrake.geometry import ProximityProperties, RoleAssign
from pydrake.math import RollPitchYaw
from pydrake.multibody.plant import CoulombFriction
from pydrake.systems.analysis import Simulator

from tqbot_drake import metrics
from tqbot_drake.model import ACTUATED_JOINTS, LEG_NAMES, MODEL_NAME
from tqbot_drake.rl import rewards
from tqbot_drake.rl.policy import (
    PolicySystem,
    actor_observation_size,
    check_action,
    reference_positions,
)
from tqbot_drake.rl.tasks import ConfigError, load_config, make_task
from tqbot_drake.scenario import load_scenario
from tqbot_drake.station import find_rough_terrain, get_plant
from tqbot_drake.terrain import block_heights
from tqbot_drake.walking import GroundContacts, make_walking_diagram, prepare_walk

PRIVILEGED_SIZE = 14


class SimulationDiverged(RuntimeError):
    """The simulation produced a non-finite state or Drake refused to continue."""


class _EnvBase(gym.Env):
    """What every TQbot env shares, whatever simulates it: the task and configuration, the
    per-env draws (randomised motor strength and latency), the episode's draws, rewards,
    termination, the curriculum and the summaries. Subclasses build the simulation
    (`_build`) and provide the hooks below; `TqbotEnv` (Drake's Diagram) and
    `tqbot_drake.rl.fast_env.FastTqbotEnv` (MuJoCo through the fast loop) are the two."""

    metadata = {"render_modes": []}

    def __init__(self, task: str = "feedback-offset", scenario=None, config=None,
                 terrain: str | None = None, terrain_seed: int = 0, build_seed: int = 0,
                 actor=None):
        super().__init__()
        self.config = config or load_config()
        self.task = make_task(task, self.config)
        env_cfg = self.config["env"]
        scenario = copy.deepcopy(scenario or load_scenario())
        scenario.terrain.kind = terrain or self.task.terrain
        self.terrain_seed = int(terrain_seed)
        if scenario.terrain.kind == "rough":
            scenario.terrain.seed = self.terrain_seed
        self.randomization = scenario.randomization
        self.motor_strength = 1.0
        if self.randomization.enabled:
            if scenario.actuators.driver != "builtin_pd":
                raise ConfigError("randomization (motor strength) needs actuators.driver = "
                                 f"builtin_pd, not {scenario.actuators.driver!r}")
            # Drawn once per env: both change what the simulation is built with (drake 1.51
            # keeps PD gains on the model, not in the Context).
            rng = np.random.default_rng([int(build_seed), 0x1A7E])
            r = self.randomization
            scenario.actuators.latency_ticks = int(rng.integers(0, r.latency_ticks_max + 1))
            self.motor_strength = float(rng.uniform(r.motor_strength_min, r.motor_strength_max))
            scenario.actuators.leg_kp *= self.motor_strength
            scenario.actuators.leg_kd *= self.motor_strength
        self.scenario = scenario
        self.dt = 1.0 / float(env_cfg["policy_rate_hz"])
        self.max_steps = int(round(float(env_cfg["episode_s"]) / self.dt))
        self._reward_weights = dict(self.config["env"]["rewards"][self.task.kind])
        self._sigma_sq = float(env_cfg["tracking_sigma_sq"])
        self._air_target = float(env_cfg["feet_air_time_target"])
        self._only_positive = bool(env_cfg["only_positive_rewards"])
        self._heading_range = float(env_cfg["heading_range"])
        self._start_range = float(env_cfg["start_range"])
        self._redraw_every = int(env_cfg["terrain_redraw_episodes"])
        self._episodes_on_tile = 0
        self.tile_key = (self.terrain_seed,)  # what the blocks in the Context were drawn from
        self.tile_scale = 1.0  # and the factor on their heights
        curriculum = env_cfg.get("curriculum") or {}
        self._curriculum = curriculum if curriculum.get("enabled") else None
        #: the terrain curriculum's level (0 flat .. levels: the full ±height_range)
        self.curriculum_level = int(curriculum.get("start_level", 0)) if self._curriculum \
            else None
        self._actor_inside = actor is not None
        self._foot_radius = scenario.robot.leg.foot_radius
        self._build(actor)

        n_a = self.task.num_actions
        self.action_space = gym.spaces.Box(-1.0, 1.0, (n_a,), dtype=np.float32)
        self.observation_space = gym.spaces.Dict({
            "policy": gym.spaces.Box(-np.inf, np.inf, (actor_observation_size(self.task),),
                                     dtype=np.float32),
            "privileged": gym.spaces.Box(-np.inf, np.inf, (PRIVILEGED_SIZE,), dtype=np.float32),
        })
        self._episode = None

    # --- what a simulation provides (subclasses) ---------------------------------------------

    def _build(self, actor) -> None:
        """Builds the simulation; sets ``terrain`` (a `RoughTerrain` or None) and ``prior``."""
        raise NotImplementedError

    def _restart(self) -> None:
        """Time 0, every state at its default (before the episode's pose)."""
        raise NotImplementedError

    def _set_heights(self, heights) -> None:
        """The rough tile's blocks at ``heights`` ((n, n) [m])."""
        raise NotImplementedError

    def _prepare(self, start, heading) -> None:
        """The standing pose at ``start``, ``heading``; controller and hold at their start."""
        raise NotImplementedError

    def _apply_randomisation(self, friction: float, payload: float) -> None:
        raise NotImplementedError

    def _begin(self, command: float) -> None:
        """The episode's first instant: zero learned action, the speed command set."""
        raise NotImplementedError

    def _advance(self, t: float, action) -> None:
        """Simulates to ``t`` with the learned ``action`` (None with the actor inside)."""
        raise NotImplementedError

    def _latched_action(self) -> np.ndarray:
        """The action the policy latched at this period's start (prior included, clipped)."""
        raise NotImplementedError

    def _measure(self) -> dict:
        """The instant's raw measurements: ``R`` (3 × 3) and ``p`` of the middle segment,
        ``v_W``, ``omega_W``, ``feet`` (4 × 3) [m], ``contact`` (4 bool), ``body_contact``,
        ``leg_velocity`` (12), ``measured`` (48: the motors' [q, dq, τ]) and ``policy`` (the
        actor's observation)."""
        raise NotImplementedError


    # --- episode -------------------------------------------------------------------------------

    def reset(self, *, seed=None, options=None):
        """A new episode (module docstring). ``options``: ``{"command": v}`` fixes the spine
        task's speed command [m/s] instead of drawing it; ``{"start_shift": (dx, dy)}`` [m]
        moves the drawn start (the same episode otherwise: how sensitive it is to its start);
        ``{"tile_seed": k}`` draws the tile from key (terrain_seed, k) instead of the env's
        generator (episodes of different seeds on one tile: the ES learner's generations);
        ``{"terrain_scale": s}`` scales the block heights by s in [0, 1] (a curriculum level
        set from outside; else the env's own curriculum, or 1)."""
        super().reset(seed=seed)
        rng = self.np_random
        self._restart()
        options = dict(options or {})
        tile_seed = options.get("tile_seed")
        if self.terrain is not None and (seed is not None or tile_seed is not None
                                         or self._episodes_on_tile >= self._redraw_every):
            draw = int(tile_seed) if tile_seed is not None else int(rng.integers(2 ** 62))
            key = (self.terrain_seed, draw)
            scale = self._terrain_scale(options)
            if (key, scale) != (self.tile_key, self.tile_scale):
                self._set_heights(scale * block_heights(self.scenario.terrain, key))
                self.tile_key, self.tile_scale = key, scale
            self._episodes_on_tile = 0
        self._episodes_on_tile += 1
        offset = rng.uniform(-self._start_range, self._start_range, 2)
        heading = float(rng.uniform(-self._heading_range, self._heading_range))
        command = (float(rng.uniform(*self.task.command_range)) if self.task.num_commands
                   else 0.0)
        if "command" in options:
            command = float(options["command"])
            if not np.isfinite(command):
                raise ValueError(f"env reset: command {command!r} is not finite")
        start = np.zeros(2) if self.terrain is None else offset  # the tile is centred on 0
        if options.get("start_shift") is not None:
            shift = np.asarray(options["start_shift"], dtype=float)
            if shift.shape != (2,) or not np.all(np.isfinite(shift)):
                raise ValueError(f"env reset: start_shift {options['start_shift']!r} must be "
                                 "two finite numbers [m]")
            start = start + shift
        self._prepare(start, heading)
        randomised = self._randomise(rng)
        self._begin(command)
        self._cos, self._sin = np.cos(heading), np.sin(heading)
        self._episode = dict(
            steps=0, tile=list(self.tile_key), heading=heading, command=command,
            start=start.copy(),
            previous_action=np.clip(self.prior, -1.0, 1.0),
            previous_leg_velocity=np.zeros(12), air_time=np.zeros(4),
            terms={k: 0.0 for k in self._reward_weights}, reward=0.0, distance=0.0,
            last_xy=start.copy(), roll=[], pitch=[], **randomised)
        observation, _ = self._observe()
        return observation, self._info()

    def _randomise(self, rng) -> dict:
        r = self.randomization
        if not r.enabled:
            return {}
        friction = float(rng.uniform(r.friction_min, r.friction_max))
        payload = float(rng.uniform(0.0, r.payload_max))
        self._apply_randomisation(friction, payload)
        return dict(friction=friction, payload_kg=payload, motor_strength=self.motor_strength,
                    latency_ticks=self.scenario.actuators.latency_ticks)

    def step(self, action):
        if self._episode is None:
            raise RuntimeError("TqbotEnv.step before reset")
        episode = self._episode
        if self._actor_inside:
            if action is not None:
                raise ValueError("this env's PolicySystem runs its own actor: step(None)")
        else:  # checked here, so a bad action is reported as such, not from inside AdvanceTo
            action = check_action(action, self.task.num_actions)
        episode["steps"] += 1
        t = episode["steps"] * self.dt
        self._advance(t, action)
        # What the policy system latched (clipped to the action space) at this period's start.
        action = self._latched_action()
        observation, measured = self._observe()
        if not np.all(np.isfinite(observation["policy"])):
            raise SimulationDiverged(f"{self.task.name}: non-finite state at t = {t:.3f} s")
        data = rewards.StepData(
            base_velocity=measured["velocity"], base_angular_velocity=measured["omega_B"],
            joint_velocity=measured["leg_velocity"],
            previous_joint_velocity=episode["previous_leg_velocity"], action=action,
            previous_action=episode["previous_action"], first_contact=measured["first_contact"],
            air_time=measured["air_time"], body_contact=measured["body_contact"],
            fell=measured["fell"] is not None, command=episode["command"], dt=self.dt,
            tracking_sigma_sq=self._sigma_sq, air_time_target=self._air_target)
        reward, values = rewards.step_reward(self._reward_weights, data, self._only_positive)
        for name, value in values.items():
            episode["terms"][name] += value
        episode["reward"] += reward
        episode["previous_action"] = action
        episode["previous_leg_velocity"] = measured["leg_velocity"]
        terminated = measured["fell"] is not None
        truncated = not terminated and episode["steps"] >= self.max_steps
        info = self._info()
        info["action"] = action
        info["joint_positions"] = measured["joint_positions"]
        if terminated or truncated:
            info["episode"] = self.episode_summary(measured["fell"])
            self._update_curriculum(info["episode"])
        return observation, float(reward), terminated, truncated, info

    def _terrain_scale(self, options) -> float:
        if options.get("terrain_scale") is not None:
            scale = float(options["terrain_scale"])
            if not 0.0 <= scale <= 1.0:
                raise ValueError(f"env reset: terrain_scale {scale!r} must be in [0, 1]")
            return scale
        if self._curriculum is not None:
            return self.curriculum_level / int(self._curriculum["levels"])
        return 1.0

    def _update_curriculum(self, episode) -> None:
        """legged_gym's game-inspired rule: up a level after an episode without a fall that
        went far enough, down one after a fall (applied at the next tile redraw)."""
        c = self._curriculum
        if c is None:
            return
        if episode["fell"]:
            self.curriculum_level = max(0, self.curriculum_level - 1)
        elif episode["forward_m"] >= float(c["promote_forward_m"]):
            self.curriculum_level = min(int(c["levels"]), self.curriculum_level + 1)
        episode["curriculum_level"] = self.curriculum_level

    # --- measurement ---------------------------------------------------------------------------

    def _observe(self):
        """(observation dict, measurements for rewards) at the current time."""
        episode = self._episode
        raw = self._measure()
        R, p, v_W = raw["R"], raw["p"], raw["v_W"]
        c, s = self._cos, self._sin
        velocity = np.array([c * v_W[0] + s * v_W[1], -s * v_W[0] + c * v_W[1], v_W[2]])
        omega_B = R.inverse().multiply(raw["omega_W"])
        rpy = RollPitchYaw(R).vector()[:2]  # R = R_z(yaw) R_y(pitch) R_x(roll), as the IMU's
        feet = raw["feet"]
        under = self._ground_height(np.vstack([p[:2], feet[:, :2]]))  # the body, the feet
        ground = under[0]
        clearance = feet[:, 2] - self._foot_radius - under[1:]
        contact, body_contact = raw["contact"], raw["body_contact"]
        air = episode["air_time"]
        first_contact = contact & (air > 0)
        air_time = air.copy()
        episode["air_time"] = np.where(contact, 0.0, air + self.dt)
        if episode["steps"] > 0:
            episode["distance"] += float(np.linalg.norm(p[:2] - episode["last_xy"]))
        episode["last_xy"] = p[:2].copy()
        episode["roll"].append(rpy[0])
        episode["pitch"].append(rpy[1])
        fell = metrics.detect_fall_now(rpy[0], rpy[1], body_contact)
        policy = raw["policy"]
        privileged = np.concatenate([velocity, [p[2] - ground], contact.astype(float),
                                     clearance, rpy])
        measured = dict(velocity=velocity, omega_B=omega_B, leg_velocity=raw["leg_velocity"],
                        first_contact=first_contact, air_time=air_time,
                        body_contact=body_contact, fell=fell, position=p,
                        joint_positions=raw["measured"][:16])
        return dict(policy=policy.astype(np.float32),
                    privileged=privileged.astype(np.float32)), measured

    def _ground_height(self, xy) -> np.ndarray:
        if self.terrain is None:
            return np.zeros(len(xy))
        return self.terrain.height_at(xy)

    def _info(self) -> dict:
        e = self._episode
        return dict(time_s=e["steps"] * self.dt, command=e["command"], tile=e["tile"],
                    terrain_scale=self.tile_scale)

    def episode_summary(self, fall_reason=None) -> dict:
        """The finished (or running) episode: reward terms, distance, forward displacement in the
        start heading, stability value, fall."""
        e = self._episode
        p = e["last_xy"] - e["start"]
        forward = float(self._cos * p[0] + self._sin * p[1])
        roll, pitch = np.array(e["roll"]), np.array(e["pitch"])
        stability = (metrics.stability_value(roll, pitch) if len(roll) >= 2 else float("nan"))
        return dict(steps=e["steps"], duration_s=e["steps"] * self.dt, reward=e["reward"],
                    terms=dict(e["terms"]), distance_m=e["distance"], forward_m=forward,
                    mean_speed_mps=forward / max(e["steps"] * self.dt, 1e-9),
                    stability_value=stability, fell=fall_reason is not None,
                    fall_reason=fall_reason, command=e["command"], tile=e["tile"],
                    heading=e["heading"], terrain_scale=self.tile_scale)


class TqbotEnv(_EnvBase):
    """A learning task on the walking diagram (module docstring).

    Args:
        task: a name of `tqbot_drake.rl.tasks.TASK_NAMES`.
        scenario: the robot and simulation (default scenario when None; copied).
        config: the learning configuration (`load_config()` when None).
        terrain: "flat" or "rough" (default: the task's: rough for feedback, flat for spine).
        terrain_seed: first key of every rough tile this env draws; give each env of a vector
            its own, and evaluation envs seeds that training never uses.
        build_seed: draws what is fixed when the env is built (with randomisation on: the
            command latency and the motor strength).
        actor: a callable observation → action run inside the `PolicySystem` (the deployed
            LeafSystem, e.g. a `TorchActor`): `step` then takes ``None``. Either way
            ``info["action"]`` is the action applied (clipped to the action space).
    """

    def _build(self, actor) -> None:
        scenario = self.scenario
        self.policy_system = PolicySystem(self.task, self.config, reference_positions(scenario),
                                          actor)
        self.prior = self.policy_system.prior
        self.diagram, self.parts = make_walking_diagram(
            scenario, self.task.gait_schedule(), feedback=self.policy_system, loggers=False,
            visual=False)
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        station = self.parts["station"]
        self.plant = get_plant(station)
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self.policy_context = self.policy_system.GetMyContextFromRoot(self.context)
        self.terrain = find_rough_terrain(station, scenario)
        self._scene_graph = station.GetSubsystemByName("scene_graph")
        # Every state of the diagram is discrete (plant, CPG, holds, IMU, policy latch).
        if self.context.num_abstract_states() or self.context.num_continuous_states():
            raise RuntimeError("TqbotEnv's reset restores discrete state only; the walking "
                               "diagram grew another kind of state")
        self._default_discrete = self.context.get_discrete_state().Clone()
        self._action_port = (None if self._actor_inside
                             else self.diagram.GetInputPort("policy.action"))
        self._action_state = self.policy_system.GetOutputPort("action")
        self._command_port = (self.diagram.GetInputPort("policy.command")
                              if self.task.num_commands else None)
        self._observation_port = self.policy_system.GetOutputPort("observation")
        self._measured_port = self.policy_system.GetInputPort("measured_joint_state")
        self._query_port = self.plant.get_geometry_query_input_port()
        instance = self.plant.GetModelInstanceByName(MODEL_NAME)
        self._instance = instance
        self._middle = self.plant.GetBodyByName("middle", instance)
        self._feet = [self.plant.GetBodyByName(f"{leg}_foot", instance) for leg in LEG_NAMES]
        self._contacts = GroundContacts(self.plant)
        self._leg_v = self._leg_velocity_indices()
        self._nominal_mass = self._middle.default_mass()

    def _restart(self) -> None:
        self.context.SetTime(0.0)
        self.context.SetDiscreteState(self._default_discrete)

    def _set_heights(self, heights) -> None:
        self.terrain.set_heights(self._scene_graph, self.context, heights)

    def _prepare(self, start, heading) -> None:
        prepare_walk(self.parts, self.context, self.scenario, xy=start, heading=heading,
                     heights=None if self.terrain is None else self.terrain.heights)

    def _apply_randomisation(self, friction: float, payload: float) -> None:
        sg_context = self._scene_graph.GetMyMutableContextFromRoot(self.context)
        inspector = self._scene_graph.model_inspector()
        for geometry_id in self._contacts.foot_geometries():
            props = ProximityProperties(inspector.GetProximityProperties(geometry_id))
            props.UpdateProperty("material", "coulomb_friction",
                                 CoulombFriction(friction, friction))
            self._scene_graph.AssignRole(sg_context, self.plant.get_source_id(), geometry_id,
                                         props, RoleAssign.kReplace)
        self._middle.SetMass(self.plant_context, self._nominal_mass + payload)

    def _begin(self, command: float) -> None:
        if self._action_port is not None:
            self._action_port.FixValue(self.context, np.zeros(self.task.num_actions))
        if self._command_port is not None:
            self._command_port.FixValue(self.context, [command])
        self.simulator.Initialize()

    def _advance(self, t: float, action) -> None:
        if action is not None:
            self._action_port.FixValue(self.context, action)
        try:
            self.simulator.AdvanceTo(t)
        except RuntimeError as e:
            episode = self._episode
            raise SimulationDiverged(
                f"{self.task.name}: the simulation failed at t = {t:.3f} s "
                f"(tile {episode['tile']}, heading {episode['heading']:.3f}): {e}") from e

    def _latched_action(self) -> np.ndarray:
        return self._action_state.Eval(self.policy_context).copy()

    def foot_probe(self) -> dict:
        """The feet now (the stall analysis and the terrain sweep read it at every step):
        ``position`` (4 × 3) and horizontal ``speed`` (4) of each foot's centre [m, m/s], and
        which feet touch the ground on a block's ``top`` (contact normal within 45° of
        vertical) or on a ``face`` (a toe against a block's side), (4,) each."""
        plant, pc = self.plant, self.plant_context
        feet = np.array([plant.EvalBodyPoseInWorld(pc, b).translation() for b in self._feet])
        v = np.array([plant.EvalBodySpatialVelocityInWorld(pc, b).translational()
                      for b in self._feet])
        top, face = np.zeros(4, bool), np.zeros(4, bool)
        roles = self._contacts.roles
        for pair in self._query().ComputePointPairPenetration():
            a, b = roles.get(pair.id_A), roles.get(pair.id_B)
            if (a is None) == (b is None):
                continue
            role = b if a is None else a
            if isinstance(role, str):
                continue
            if abs(pair.nhat_BA_W[2]) >= np.cos(np.pi / 4):
                top[role] = True
            else:
                face[role] = True
        return dict(position=feet, speed=np.linalg.norm(v[:, :2], axis=1), top=top,
                    face=face)

    def _query(self):
        """The scene graph's query object now."""
        return self._query_port.Eval(self.plant_context)

    def stance(self) -> np.ndarray:
        """Each leg in stance (the CPG's stance weight above ½), (4,) bool."""
        controller = self.parts["controller"]
        return controller.GetOutputPort("stance_weight").Eval(
            controller.GetMyContextFromRoot(self.context)) > 0.5

    def _measure(self) -> dict:
        plant, pc = self.plant, self.plant_context
        X = plant.EvalBodyPoseInWorld(pc, self._middle)
        V = plant.EvalBodySpatialVelocityInWorld(pc, self._middle)
        feet = np.array([plant.EvalBodyPoseInWorld(pc, b).translation() for b in self._feet])
        contact, body_contact = self._contacts.classify(self._query_port.Eval(pc))
        v = plant.GetVelocities(pc, self._instance)
        return dict(R=X.rotation(), p=X.translation(), v_W=V.translational(),
                    omega_W=V.rotational(), feet=feet, contact=contact,
                    body_contact=body_contact, leg_velocity=v[self._leg_v],
                    measured=self._measured_port.Eval(self.policy_context),
                    policy=self._observation_port.Eval(self.policy_context))

    def _leg_velocity_indices(self) -> np.ndarray:
        v_global = list(self.plant.GetVelocitiesFromArray(
            self._instance, np.arange(self.plant.num_velocities())))
        return np.array([v_global.index(self.plant.GetJointByName(
            j, self._instance).velocity_start()) for j in ACTUATED_JOINTS[:12]])


__all__ = ["TqbotEnv", "reference_positions", "SimulationDiverged", "PRIVILEGED_SIZE"]

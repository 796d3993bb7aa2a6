"""TQbot in MuJoCo, built from the same model source as Drake's plant.

`make_mujoco_robot(scenario)` turns the scenario into a compiled `mujoco.MjModel` through
`MjSpec`, starting from the very URDF text `tqbot_drake.model.make_urdf` writes for Drake (no
second copy of the robot's numbers), then adding what URDF cannot say, each from the same
figures Drake's station uses:

* a free joint on ``middle`` (MuJoCo loads a URDF's root fixed to the world);
* the spine joints' passive springs (``stiffness``, rest angle 0; Drake: `RevoluteSpring`) —
  their damping, limits and every other joint's come through the URDF;
* the motors' reflected rotor inertia as ``armature`` (I_rotor·N², what Drake's gear ratio and
  rotor inertia add to the mass matrix);
* the 16 motors as actuators: for ``actuators.driver: builtin_pd`` a PD actuator per joint
  whose force kp (q_des − q) + kd (dq_des − dq) + τ_ff is clamped as a whole at the effort
  limit (MuJoCo's ``forcerange``; the velocity gain integrated implicitly, as SAP does); for
  ``a1`` a torque actuator fed the explicit A1 model's torque;
* the spine wires as spatial tendons through the same anchor points as `tqbot_drake.cables`
  (one site at each end), with the same tension-only law on winches, evaluated explicitly at
  each step's start as Drake's `CableForces` does: T = max(0, k s + c ṡ) while s > 0, else 0
  (no push while slack, its damping included), s = ℓ − L0 + r_w ψ; T pulls through the tendon
  (a force actuator on it), −r_w T turns each winch drum;
* the ``joints`` spine model's six position servos, with the scenario's servo gains;
* the ground (a plane at the flat ground's top) and the rough tile's blocks as boxes, with the
  ground's friction; only robot–world contact, as in Drake (the segments' boxes and the foot
  spheres collide; legs are visual only).

Conventions: MuJoCo's free joint is qpos = [x y z, qw qx qy qz] and qvel = [v_W, ω_B] (linear
velocity in the world, angular in the body frame); Drake's floating base is q = [qw qx qy qz,
x y z] and v = [ω_W, v_W]. `MujocoRobot` maps both ways (`drake_state`, `set_drake_state`),
joints by name, so the station's ``tqbot.state`` has Drake's layout on either engine.
"""

import dataclasses
import functools

import numba
import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from tqbot_drake.actuators import NUM_ACTUATORS, default_gains
from tqbot_drake.cables import spine_cables
from tqbot_drake.errors import ScenarioError
from tqbot_drake.imu import rotation_of_unit_quaternion
from tqbot_drake.leg_kinematics import standing_leg_angles
from tqbot_drake.model import (
    ACTUATED_JOINTS,
    LEG_NAMES,
    SPINE_JOINTS,
    WINCH_JOINTS,
    make_urdf,
)
from tqbot_drake.spine_statics import neutral_winch_command
from tqbot_drake.terrain import (
    BLOCK_DEPTH,
    block_centres,
    block_heights,
    block_index,
    start_lift,
)

#: The trunk segments (a trunk segment touching the ground is a fall, `tqbot_drake.metrics`).
TRUNK = ("front", "middle", "rear")
# MuJoCo's URDF options: keep every body (the feet are welded links whose frames we need),
# keep the visual geoms (for MuJoCo's own viewer), take the URDF's inertias as they are.
_COMPILER = ('<mujoco><compiler fusestatic="false" discardvisual="false" '
             'balanceinertia="false" angle="radian"/></mujoco>')
# Collision bits: the robot's geoms collide with the world's, never with each other
# (Drake filters all of the robot's self-collisions).
_ROBOT_CONTYPE, _WORLD_CONAFFINITY = 1, 1


def mujoco_urdf(scenario) -> str:
    """The URDF Drake parses, with MuJoCo's compiler options inserted (no other change)."""
    urdf = make_urdf(scenario)
    head = urdf.index(">", urdf.index("<robot")) + 1
    return urdf[:head] + "\n  " + _COMPILER + urdf[head:]


@functools.lru_cache(maxsize=8)
def _drake_layout(urdf: str, spine_stiffness: tuple):
    """Drake's state layout of the robot (joint name → index in its q and v) from the URDF."""
    # Deferred: pydrake's plant only for reading its ordering (the robot layer has pydrake).
    plant = MultibodyPlant(0.0)
    (instance,) = Parser(plant).AddModelsFromString(urdf, "urdf")
    plant.Finalize()
    q_global = list(plant.GetPositionsFromArray(instance, np.arange(plant.num_positions())))
    v_global = list(plant.GetVelocitiesFromArray(instance, np.arange(plant.num_velocities())))
    joints = {}
    for index in plant.GetJointIndices(instance):
        joint = plant.get_joint(index)
        if joint.num_positions() == 1:
            joints[joint.name()] = (q_global.index(joint.position_start()),
                                    v_global.index(joint.velocity_start()))
    body = plant.GetBodyByName("middle", instance)
    base = (q_global.index(body.floating_positions_start()),
            v_global.index(body.floating_velocities_start_in_v()))
    return len(q_global), len(v_global), joints, base


@dataclasses.dataclass
class MujocoRobot:
    """The compiled model and everything needed to drive and read it as Drake's station.

    Attributes:
        scenario: the scenario it was built from.
        model: the `mujoco.MjModel`.
        nq_drake, nv_drake: the size of Drake's q and v of the robot.
        q_map, v_map: for each Drake q (v) index of a joint, its MuJoCo qpos (qvel) address
            (arrays over the joints, `joint_q_drake` / `joint_v_drake` give the Drake side).
        actuated_qpos, actuated_dof: MuJoCo addresses of the 16 motors' joints (actuator
            order of `tqbot_drake.model.ACTUATED_JOINTS`).
        motor_actuators: MuJoCo actuator ids of the 16 motors; servo_actuators of the six
            spine servos (``joints`` spine) or empty.
        cable_tendons, cable_actuators: per wire end (`tqbot_drake.cables.spine_cables`
            order), its tendon and force-actuator ids (empty for the ``joints`` spine).
        cable_winch_q, cable_winch_dof: the wire end's winch joint addresses.
        cable_rest, cable_radius, cable_stiffness, cable_damping: L0, r_w, k, c per end.
        foot_geoms, trunk_geoms: collision geom ids (feet LF, LR, RF, RR; trunk segments).
        block_geoms: the rough tile's block geom ids: row-major as `tqbot_drake.terrain`
            (``block_window`` 0), or the window's W × W geoms (`BlockWindow`).
        block_window: W, the blocks per side of the window that follows the robot
            (``physics.mujoco.block_window``), or 0 (every block a geom, or no blocks).
    """

    scenario: object
    model: object
    joint_names: tuple
    nq_drake: int
    nv_drake: int
    joint_q_drake: np.ndarray
    joint_v_drake: np.ndarray
    q_map: np.ndarray
    v_map: np.ndarray
    base_q_drake: int
    base_v_drake: int
    base_qpos: int
    base_dof: int
    actuated_qpos: np.ndarray
    actuated_dof: np.ndarray
    motor_actuators: np.ndarray
    servo_actuators: np.ndarray
    servo_qpos: np.ndarray
    servo_dof: np.ndarray
    cable_names: tuple
    cable_tendons: np.ndarray
    cable_actuators: np.ndarray
    cable_winch_q: np.ndarray
    cable_winch_dof: np.ndarray
    cable_rest: np.ndarray
    cable_radius: np.ndarray
    cable_stiffness: np.ndarray
    cable_damping: np.ndarray
    foot_geoms: np.ndarray
    trunk_geoms: np.ndarray
    block_geoms: np.ndarray
    block_window: int
    ground_geom: int
    middle_body: int
    foot_bodies: np.ndarray
    driver: str

    # --- state in Drake's layout -------------------------------------------------------------

    def drake_state(self, qpos, qvel, out=None) -> np.ndarray:
        """[q; v] in Drake's layout of the robot (the station's ``tqbot.state``)."""
        x = np.empty(self.nq_drake + self.nv_drake) if out is None else out
        _to_drake(qpos, qvel, self.q_map, self.v_map, self.joint_q_drake, self.joint_v_drake,
                  self.base_qpos, self.base_dof, self.base_q_drake, self.base_v_drake,
                  self.nq_drake, x)
        return x

    def set_drake_state(self, data, x) -> None:
        """Writes Drake's [q; v] of the robot into ``data.qpos`` / ``data.qvel``."""
        x = np.asarray(x, dtype=float)
        if x.shape != (self.nq_drake + self.nv_drake,) or not np.all(np.isfinite(x)):
            raise ValueError(f"a robot state of {self.nq_drake + self.nv_drake} finite values "
                             f"is needed, got shape {x.shape}")
        _from_drake(x, self.q_map, self.v_map, self.joint_q_drake, self.joint_v_drake,
                    self.base_qpos, self.base_dof, self.base_q_drake, self.base_v_drake,
                    self.nq_drake, data.qpos, data.qvel)

    def standing_state(self, xy=(0.0, 0.0), heading: float = 0.0, heights=None) -> np.ndarray:
        """Drake's [q; v] of the IK standing pose at rest (`tqbot_drake.station.
        set_standing_state`'s pose: legs by IK, spine straight, winches at the pretension,
        feet on the ground or just above the highest block under the footprint)."""
        s = self.scenario
        x = np.zeros(self.nq_drake + self.nv_drake)
        index = dict(zip(self.joint_names, self.joint_q_drake))
        for name, q in zip(ACTUATED_JOINTS[:12], standing_leg_angles(s).reshape(12)):
            x[index[name]] = q
        if s.robot.spine.model == "cables":
            for name, psi in zip(WINCH_JOINTS, neutral_winch_command(s)[0]):
                x[index[name]] = psi
        q0 = self.base_q_drake
        x[q0:q0 + 4] = [np.cos(heading / 2), 0.0, 0.0, np.sin(heading / 2)]
        height = s.stand.leg_height + s.robot.leg.foot_radius + start_lift(s, xy, heights)
        x[q0 + 4:q0 + 7] = [xy[0], xy[1], height]
        return x

    # --- the rough tile ------------------------------------------------------------------------

    def set_block_heights(self, model, heights) -> None:
        """Moves the rough tile's blocks to ``heights`` ((n, n) [m]) in ``model`` (MuJoCo
        keeps geometry in the model: each env's own copy). Every block a geom only: with a
        block window the heights live in the `MujocoStepper`'s `BlockWindow`
        (`MujocoStepper.set_block_heights`)."""
        if self.block_window:
            raise ValueError("this model's blocks are a window that follows the robot "
                             "(physics.mujoco.block_window): set the heights through its "
                             "MujocoStepper.set_block_heights")
        heights = _checked_heights(self.scenario.terrain, heights)
        model.geom_pos[self.block_geoms, 2] = heights.reshape(-1) - BLOCK_DEPTH / 2
        refit_world_tree(model)

    def set_foot_friction(self, model, friction: float) -> None:
        """The feet's Coulomb friction (domain randomisation); MuJoCo uses the larger of the
        two geoms' coefficients, so the ground's must not exceed it: both are set."""
        model.geom_friction[self.foot_geoms, 0] = friction


# --- the world body's bounding-volume tree ------------------------------------------------


@numba.njit(cache=True)
def _refit_tree(adr, num, child, nodeid, aabb, geom_pos, geom_quat, geom_aabb, pad):
    """Nodes [adr, adr + num) of ``aabb`` (centre, half sizes; the body's frame): a leaf the
    box around its geom's local box (`geom_aabb`) at the geom's pose, an internal node the
    union of its children's, each child after its parent (MuJoCo's layout), so in one
    backward pass; every half size grown by ``pad``."""
    R = np.empty((3, 3))
    for k in range(num - 1, -1, -1):
        i = adr + k
        g = nodeid[i]
        if g >= 0:
            rotation_of_unit_quaternion(geom_quat[g, 0], geom_quat[g, 1], geom_quat[g, 2],
                                        geom_quat[g, 3], R)
            for r in range(3):
                c, h = geom_pos[g, r], pad
                for s in range(3):
                    c += R[r, s] * geom_aabb[g, s]
                    h += abs(R[r, s]) * geom_aabb[g, 3 + s]
                aabb[i, r], aabb[i, 3 + r] = c, h
        else:
            a, b = adr + child[i, 0], adr + child[i, 1]
            for r in range(3):
                lo = min(aabb[a, r] - aabb[a, 3 + r], aabb[b, r] - aabb[b, 3 + r])
                hi = max(aabb[a, r] + aabb[a, 3 + r], aabb[b, r] + aabb[b, 3 + r])
                aabb[i, r], aabb[i, 3 + r] = 0.5 * (lo + hi), 0.5 * (hi - lo)


#: [m] How much larger than its geoms' boxes `refit_world_tree` makes each box (rounding).
TREE_PAD_M = 1e-9


def refit_world_tree(model) -> None:
    """Refits the world body's bounding-volume tree in ``model`` to its geoms' current poses.

    MuJoCo's collision midphase culls geom pairs by each body's tree of boxes, built once
    when the model is compiled; the rough tile's blocks are world geoms that move after it
    (a redrawn or scaled tile, the block window), and with a stale tree a foot over a raised
    block finds no contact until it sinks to the compiled top (mujoco 3.14,
    docs/engines.md). Every move of the blocks (`MujocoRobot.set_block_heights`,
    `BlockWindow.follow`) refits the tree — the same topology, each box recomputed — so the
    midphase stays on and culls what it culls with the blocks where they are: the contacts
    are those of the brute-force pass, in its order (tests/test_mujoco.py)."""
    adr, num = int(model.body_bvhadr[0]), int(model.body_bvhnum[0])
    if num <= 0:
        return
    _refit_tree(adr, num, model.bvh_child, model.bvh_nodeid, model.bvh_aabb, model.geom_pos,
                model.geom_quat, model.geom_aabb, TREE_PAD_M)


# --- the rough tile's blocks as a window that follows the robot ---------------------------

#: Where a window geom with no block of the tile under it waits: its top this far below the
#: ground plane (which the tile's lowest block top meets), out of any foot's reach.
HIDDEN_BLOCK_DROP = 1.0  # [m]


def block_window_size(scenario) -> int:
    """W of ``physics.mujoco.block_window`` on the rough tile, 0 where every block is a geom
    (the setting 0, or a window as large as the tile)."""
    window = int(scenario.physics.mujoco.block_window)
    if scenario.terrain.kind != "rough" or window >= scenario.terrain.blocks_per_side:
        return 0
    return window


def _checked_heights(terrain, heights) -> np.ndarray:
    n = terrain.blocks_per_side
    heights = np.asarray(heights, dtype=float)
    if heights.shape != (n, n) or not np.all(np.isfinite(heights)):
        raise ValueError(f"terrain heights must be a finite ({n}, {n}) array, got shape "
                         f"{heights.shape}")
    return heights


def window_origin(terrain, window: int, x: float, y: float) -> tuple[int, int]:
    """The first block row and column (i0, j0) of the window around the point (x, y): the
    block holding the point sits at the window's index W // 2 (so the window reaches
    W // 2 − 1 whole blocks beyond the point's block on every side), the block being
    `terrain.block_index`'s (as `RoughTerrain.height_at`'s)."""
    i, j = block_index(float(x), float(y), terrain.blocks_per_side, float(terrain.tile_size))
    return i - window // 2, j - window // 2


def window_positions(terrain, window: int, heights, origin) -> np.ndarray:
    """(W², 3) centres of the window's geoms, row-major over the geoms (a, b), for the window
    whose first block is ``origin``: geom (a, b) holds the block (i, j) of the window with
    i ≡ a and j ≡ b (mod W), so moving the window by a block moves one row or column of geoms
    to the far side and leaves every other geom on its block (a foot's contact keeps its geom).
    A geom whose block is off the tile is dropped under the ground (`HIDDEN_BLOCK_DROP`)."""
    n, c = terrain.blocks_per_side, block_centres(terrain)
    i0, j0 = origin
    a = np.arange(window)
    rows, cols = i0 + (a - i0) % window, j0 + (a - j0) % window
    I, J = np.meshgrid(rows, cols, indexing="ij")
    inside = (I >= 0) & (I < n) & (J >= 0) & (J < n)
    block = terrain.tile_size / n
    x, y = c[0] + I * block, c[0] + J * block  # `block_centres`' grid, continued off the tile
    Ic, Jc = np.clip(I, 0, n - 1), np.clip(J, 0, n - 1)
    hidden = -terrain.height_range - HIDDEN_BLOCK_DROP
    z = np.where(inside, np.asarray(heights, dtype=float)[Ic, Jc], hidden) - BLOCK_DEPTH / 2
    return np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)


class BlockWindow:
    """The rough tile's blocks in a MuJoCo model as a W × W window of box geoms that follows
    the robot (``physics.mujoco.block_window``): `follow` puts the window around a point (the
    robot's base) whenever the point enters another block, so everything within
    (W // 2 − 1) blocks of it — the whole robot, checked against ``robot.body_length`` by
    the scenario — stands on the tile's own blocks, block for block, while MuJoCo computes
    the poses and bounding boxes of W² geoms a step instead of n² (48² on the thesis's tile).

    Args:
        robot: the `MujocoRobot` (with ``block_window`` > 0).
        model: the `MjModel` whose geoms move (an env's own copy).
        heights: the tile's (n, n) block tops [m] (default: those of the terrain's seed).
    """

    def __init__(self, robot, model, heights=None):
        self.terrain = robot.scenario.terrain
        self.window = int(robot.block_window)
        if not self.window:
            raise ValueError("BlockWindow: the robot's model has every block as a geom")
        self.model, self.geoms = model, np.asarray(robot.block_geoms, dtype=np.int64)
        self.heights = _checked_heights(self.terrain, block_heights(
            self.terrain, self.terrain.seed) if heights is None else heights)
        self.origin = None

    def set_heights(self, heights) -> None:
        """The tile's block tops ((n, n) [m]); the window is re-placed at the next `follow`."""
        self.heights = _checked_heights(self.terrain, heights)
        self.origin = None

    def follow(self, x: float, y: float) -> bool:
        """Puts the window around (x, y) if that point left the window's centre block (or
        the heights changed); True when geoms moved."""
        origin = window_origin(self.terrain, self.window, x, y)
        if origin == self.origin:
            return False
        self.model.geom_pos[self.geoms] = window_positions(self.terrain, self.window,
                                                           self.heights, origin)
        refit_world_tree(self.model)
        self.origin = origin
        return True


@numba.njit(cache=True)
def _quat_rotate(q, v):
    """v rotated by the unit quaternion q (w, x, y, z)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    tx = 2.0 * (y * v[2] - z * v[1])
    ty = 2.0 * (z * v[0] - x * v[2])
    tz = 2.0 * (x * v[1] - y * v[0])
    return np.array([v[0] + w * tx + y * tz - z * ty, v[1] + w * ty + z * tx - x * tz,
                     v[2] + w * tz + x * ty - y * tx])


@numba.njit(cache=True)
def _quat_rotate_inverse(q, v):
    return _quat_rotate(np.array([q[0], -q[1], -q[2], -q[3]]), v)


@numba.njit(cache=True)
def _to_drake(qpos, qvel, q_map, v_map, joint_q, joint_v, base_qpos, base_dof, base_q,
              base_v, nq, x):
    for k in range(q_map.shape[0]):
        x[joint_q[k]] = qpos[q_map[k]]
        x[nq + joint_v[k]] = qvel[v_map[k]]
    quat = qpos[base_qpos + 3:base_qpos + 7]
    for i in range(4):
        x[base_q + i] = quat[i]
    for i in range(3):
        x[base_q + 4 + i] = qpos[base_qpos + i]
    omega_W = _quat_rotate(quat, qvel[base_dof + 3:base_dof + 6])
    for i in range(3):
        x[nq + base_v + i] = omega_W[i]
        x[nq + base_v + 3 + i] = qvel[base_dof + i]


@numba.njit(cache=True)
def _from_drake(x, q_map, v_map, joint_q, joint_v, base_qpos, base_dof, base_q, base_v, nq,
                qpos, qvel):
    for k in range(q_map.shape[0]):
        qpos[q_map[k]] = x[joint_q[k]]
        qvel[v_map[k]] = x[nq + joint_v[k]]
    quat = x[base_q:base_q + 4] / np.sqrt(np.sum(x[base_q:base_q + 4] ** 2))
    for i in range(3):
        qpos[base_qpos + i] = x[base_q + 4 + i]
    for i in range(4):
        qpos[base_qpos + 3 + i] = quat[i]
    omega_B = _quat_rotate_inverse(quat, x[nq + base_v:nq + base_v + 3])
    for i in range(3):
        qvel[base_dof + i] = x[nq + base_v + 3 + i]
        qvel[base_dof + 3 + i] = omega_B[i]


def _check_supported(scenario) -> None:
    """Refuses, naming the field, what the MuJoCo model does not represent."""
    # Every figure of the robot has its MuJoCo counterpart; the gantry (spine bench) is the one
    # set-up it does not build (make_station refuses it with engine mujoco).
    if scenario.plant.discrete_contact_approximation not in ("lagged", "sap", "similar"):
        raise ScenarioError("physics.engine = mujoco: plant.discrete_contact_approximation "
                            "applies to Drake only")


def make_mjspec(scenario, with_terrain: bool = True):
    """The `mujoco.MjSpec` of the robot on its ground (module docstring), not compiled."""
    # Deferred: mujoco (the optional [mujoco] extra).
    import mujoco
    _check_supported(scenario)
    spec = mujoco.MjSpec.from_string(mujoco_urdf(scenario))
    spec.modelname = "tqbot"
    m = scenario.physics.mujoco
    option = spec.option
    option.timestep = scenario.rates.plant_time_step
    option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{m.integrator.upper()}")
    option.cone = getattr(mujoco.mjtCone, f"mjCONE_{m.cone.upper()}")
    option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    option.iterations = m.iterations
    option.ls_iterations = m.ls_iterations
    option.tolerance = m.tolerance
    option.impratio = m.impratio
    option.gravity = [0.0, 0.0, -9.81]  # Drake's MultibodyPlant default
    # The collision midphase stays on, rough ground included: every move of the blocks
    # refits the world body's tree (`refit_world_tree`).
    spec.body("middle").add_freejoint(name="middle_free")

    robot, actuators = scenario.robot, scenario.actuators
    variant = robot.spine.variant()
    stiffness = {"pitch": variant.stiffness_pitch, "roll": variant.stiffness_roll,
                 "yaw": variant.stiffness_yaw}
    for name in SPINE_JOINTS:
        joint = spec.joint(name)
        joint.stiffness = [stiffness[name.rsplit("_", 1)[1]], 0.0, 0.0]  # linear spring
        joint.springref = 0.0
    reflected = actuators.rotor_inertia * actuators.gear_ratio ** 2
    for name in ACTUATED_JOINTS:
        joint = spec.joint(name)
        joint.armature = reflected
        # The URDF's effort limit became MuJoCo's joint actuator-force range; the motors'
        # own clamp is on each actuator (forcerange), as Drake's effort limit is.
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE

    dynamic = scenario.ground.dynamic_friction
    solref = [m.contact_time_constant, m.contact_damping_ratio]
    solimp = [m.contact_solimp_dmin, m.contact_solimp_dmax, m.contact_solimp_width, 0.5, 2.0]
    for geom in spec.geoms:
        if geom.contype or geom.conaffinity:  # the URDF's collision geoms
            geom.contype, geom.conaffinity = _ROBOT_CONTYPE, 0
            geom.condim = 3
            geom.friction = [dynamic, 0.0, 0.0]
            geom.solref, geom.solimp = solref, solimp
    world = spec.worldbody
    rough = scenario.terrain.kind == "rough"
    top = -scenario.terrain.height_range if rough else 0.0
    ground = world.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE,
                            size=[scenario.ground.size / 2, scenario.ground.size / 2, 0.1],
                            pos=[0.0, 0.0, top], rgba=[0.85, 0.85, 0.8, 1.0])
    world_geoms = [ground]
    if rough and with_terrain:
        terrain = scenario.terrain
        n, c = terrain.blocks_per_side, block_centres(terrain)
        half = terrain.tile_size / n / 2
        heights = block_heights(terrain, terrain.seed)
        window = block_window_size(scenario)
        if window:  # the window's geoms, placed around the tile's centre (`BlockWindow`)
            pos = window_positions(terrain, window, heights, window_origin(terrain, window,
                                                                           0.0, 0.0))
            names = [f"block_window_{a}_{b}" for a in range(window) for b in range(window)]
        else:
            pos = [(c[i], c[j], heights[i, j] - BLOCK_DEPTH / 2)
                   for i in range(n) for j in range(n)]
            names = [f"block_{i}_{j}" for i in range(n) for j in range(n)]
        for name, p in zip(names, pos):
            world_geoms.append(world.add_geom(
                name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[half, half, BLOCK_DEPTH / 2],
                pos=[float(v) for v in p], rgba=[0.6, 0.55, 0.5, 1.0]))
    for geom in world_geoms:
        geom.contype, geom.conaffinity = 0, _WORLD_CONAFFINITY
        geom.condim = 3
        geom.friction = [dynamic, 0.0, 0.0]
        geom.solref, geom.solimp = solref, solimp

    kp, kd = default_gains(scenario)
    builtin = actuators.driver == "builtin_pd"
    for name, gain_p, gain_d in zip(ACTUATED_JOINTS, kp, kd):
        actuator = spec.add_actuator(name=f"{name}_motor", target=name,
                                     trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [-actuators.effort_limit, actuators.effort_limit]
        if builtin:
            if gain_p <= 0:
                raise ScenarioError(f"physics.engine = mujoco with actuators.driver = "
                                    f"builtin_pd needs positive gains (actuators.*_kp): {name} "
                                    f"has kp = {gain_p}")
            # force = kp·ctrl − kp·q − kd·q̇, ctrl = q_des + (kd·dq_des + τ_ff)/kp.
            actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            actuator.gainprm = [gain_p] + [0.0] * 9
            actuator.biasprm = [0.0, -gain_p, -gain_d] + [0.0] * 7
        else:
            actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            actuator.biastype = mujoco.mjtBias.mjBIAS_NONE
            actuator.gainprm = [1.0] + [0.0] * 9
    if robot.spine.model == "joints":
        spine = robot.spine
        for name in SPINE_JOINTS:
            servo = spec.add_actuator(name=f"{name}_servo", target=name,
                                      trntype=mujoco.mjtTrn.mjTRN_JOINT)
            servo.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            servo.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            servo.gainprm = [spine.servo_kp] + [0.0] * 9
            servo.biasprm = [0.0, -spine.servo_kp, -spine.servo_kd] + [0.0] * 7
    else:
        for cable in spine_cables(scenario):
            for end, body, point in (("a", cable.body_a, cable.p_AP),
                                     ("b", cable.body_b, cable.p_BQ)):
                spec.body(body).add_site(name=f"{cable.name}_{end}", pos=list(point),
                                         size=[0.004, 0.0, 0.0], group=3)
            tendon = spec.add_tendon(name=cable.name)
            tendon.wrap_site(f"{cable.name}_a")
            tendon.wrap_site(f"{cable.name}_b")
            force = spec.add_actuator(name=f"{cable.name}_pull", target=cable.name,
                                      trntype=mujoco.mjtTrn.mjTRN_TENDON)
            force.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            force.biastype = mujoco.mjtBias.mjBIAS_NONE
            force.gainprm = [1.0] + [0.0] * 9
    return spec


def make_mujoco_robot(scenario, with_terrain: bool = True) -> MujocoRobot:
    """The compiled robot (`make_mjspec`) and its index maps (`MujocoRobot`)."""
    # Deferred: mujoco (the optional [mujoco] extra).
    import mujoco
    spec = make_mjspec(scenario, with_terrain)
    model = spec.compile()

    def ident(kind, name):
        index = mujoco.mj_name2id(model, kind, name)
        if index < 0:
            raise RuntimeError(f"the MuJoCo model has no {kind.name} {name!r}")
        return index
    J, A, G, B, T = (mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR,
                     mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_BODY,
                     mujoco.mjtObj.mjOBJ_TENDON)
    variant = scenario.robot.spine.variant()
    nq, nv, joints, base = _drake_layout(
        make_urdf(scenario), (variant.stiffness_pitch, variant.stiffness_roll,
                              variant.stiffness_yaw))
    names = sorted(joints, key=lambda name: joints[name][0])
    jid = [ident(J, name) for name in names]
    free = ident(J, "middle_free")
    actuated = [ident(J, name) for name in ACTUATED_JOINTS]
    cables = [] if scenario.robot.spine.model == "joints" else spine_cables(scenario)
    winch = [ident(J, c.winch_joint) for c in cables]
    servo_joints = ([ident(J, name) for name in SPINE_JOINTS]
                    if scenario.robot.spine.model == "joints" else [])
    feet = [ident(B, f"{leg}_foot") for leg in LEG_NAMES]
    collides = model.geom_contype == _ROBOT_CONTYPE
    foot_geoms = [int(np.flatnonzero(collides & (model.geom_bodyid == b))[0]) for b in feet]
    trunk_geoms = [int(g) for name in TRUNK
                   for g in np.flatnonzero(collides & (model.geom_bodyid == ident(B, name)))]
    n = scenario.terrain.blocks_per_side
    window = block_window_size(scenario) if with_terrain else 0
    if scenario.terrain.kind != "rough" or not with_terrain:
        blocks = []
    elif window:
        blocks = [ident(G, f"block_window_{a}_{b}") for a in range(window)
                  for b in range(window)]
    else:
        blocks = [ident(G, f"block_{i}_{j}") for i in range(n) for j in range(n)]
    ints = functools.partial(np.array, dtype=np.int64)
    return MujocoRobot(
        scenario=scenario, model=model, joint_names=tuple(names), nq_drake=nq, nv_drake=nv,
        joint_q_drake=ints([joints[name][0] for name in names]),
        joint_v_drake=ints([joints[name][1] for name in names]),
        q_map=ints([model.jnt_qposadr[j] for j in jid]),
        v_map=ints([model.jnt_dofadr[j] for j in jid]),
        base_q_drake=base[0], base_v_drake=base[1], base_qpos=int(model.jnt_qposadr[free]),
        base_dof=int(model.jnt_dofadr[free]),
        actuated_qpos=ints([model.jnt_qposadr[j] for j in actuated]),
        actuated_dof=ints([model.jnt_dofadr[j] for j in actuated]),
        motor_actuators=ints([ident(A, f"{name}_motor") for name in ACTUATED_JOINTS]),
        servo_actuators=ints([ident(A, f"{name}_servo") for name in SPINE_JOINTS]
                             if servo_joints else []),
        servo_qpos=ints([model.jnt_qposadr[j] for j in servo_joints]),
        servo_dof=ints([model.jnt_dofadr[j] for j in servo_joints]),
        cable_names=tuple(c.name for c in cables),
        cable_tendons=ints([ident(T, c.name) for c in cables]),
        cable_actuators=ints([ident(A, f"{c.name}_pull") for c in cables]),
        cable_winch_q=ints([model.jnt_qposadr[j] for j in winch]),
        cable_winch_dof=ints([model.jnt_dofadr[j] for j in winch]),
        cable_rest=np.array([c.rest_length for c in cables], dtype=float),
        cable_radius=np.array([c.winch_radius for c in cables], dtype=float),
        cable_stiffness=np.array([c.stiffness for c in cables], dtype=float),
        cable_damping=np.array([c.damping for c in cables], dtype=float),
        foot_geoms=ints(foot_geoms), trunk_geoms=ints(trunk_geoms), block_geoms=ints(blocks),
        block_window=window,
        ground_geom=ident(G, "ground"), middle_body=ident(B, "middle"),
        foot_bodies=ints(feet), driver=scenario.actuators.driver)


# --- one physics step's explicit forces ---------------------------------------------------

@numba.njit(cache=True)
def cable_step_forces(ten_length, ten_velocity, qpos, qvel, tendons, winch_q, winch_dof,
                      rest, radius, k, c, ctrl, actuators, qfrc, tensions, lengths, slack):
    """The wires' pull at the step's start (`tqbot_drake.cables`' law): writes −T into each
    wire's tendon force actuator (a negative tendon force pulls), −r_w T onto its winch dof
    (``qfrc``, which must start at zero), and the diagnostics (T, ℓ, slack flag)."""
    for m in range(tendons.shape[0]):
        length = ten_length[tendons[m]]
        stretch = length - rest[m] + radius[m] * qpos[winch_q[m]]
        rate = ten_velocity[tendons[m]] + radius[m] * qvel[winch_dof[m]]
        tension = 0.0
        if stretch > 0.0:
            tension = max(0.0, k[m] * stretch + c[m] * rate)
        ctrl[actuators[m]] = -tension
        qfrc[winch_dof[m]] -= radius[m] * tension
        tensions[m], lengths[m] = tension, length
        slack[m] = 1.0 if stretch <= 0.0 else 0.0


@numba.njit(cache=True)
def pd_controls(command, gains_p, ctrl, actuators):
    """The built-in-PD motors' controls: ctrl = q_des + (kd·dq_des + τ_ff)/kp per motor (the
    actuator applies kp·ctrl − kp·q − kd·q̇, clamped at the effort limit)."""
    n = actuators.shape[0]
    for i in range(n):
        q_des, dq_des, kd, tau = command[i], command[n + i], command[3 * n + i], \
            command[4 * n + i]
        ctrl[actuators[i]] = q_des + (kd * dq_des + tau) / gains_p[i]


@numba.njit(cache=True)
def a1_controls(command, qpos, qvel, qpos_index, dof_index, effort_limit, corner_speed,
                speed_limit, ctrl, actuators, torques):
    """The explicit A1 model's torques (`tqbot_drake.actuators.hybrid_torque`: the hybrid law
    with the torque-speed envelope) into the motors' torque actuators."""
    n = actuators.shape[0]
    for i in range(n):
        q, v = qpos[qpos_index[i]], qvel[dof_index[i]]
        tau = (command[4 * n + i] + command[2 * n + i] * (command[i] - q)
               + command[3 * n + i] * (command[n + i] - v))
        limit = effort_limit
        if tau * v > 0.0:
            fraction = (speed_limit - abs(v)) / (speed_limit - corner_speed)
            limit = effort_limit * min(1.0, max(0.0, fraction))
        tau = min(limit, max(-limit, tau))
        ctrl[actuators[i]] = tau
        torques[i] = tau


@numba.njit(cache=True)
def pd_torques(command, qpos, qvel, qpos_index, dof_index, effort_limit, torques):
    """What the built-in-PD motors report as their torque: sat(kp Δq + kd Δq̇ + τ_ff) at the
    step's start (Drake's station reports the same law at its state)."""
    n = torques.shape[0]
    for i in range(n):
        q, v = qpos[qpos_index[i]], qvel[dof_index[i]]
        tau = (command[4 * n + i] + command[2 * n + i] * (command[i] - q)
               + command[3 * n + i] * (command[n + i] - v))
        torques[i] = min(effort_limit, max(-effort_limit, tau))


@numba.njit(cache=True)
def _step_forces(command, qpos, qvel, ten_length, ten_velocity, ctrl, qfrc, ints, floats,
                 torques, diagnostics):
    """One step's motors and wires in one compiled call (`pd_controls` and `pd_torques`, or
    `a1_controls`; then `cable_step_forces`), the set-up packed by `MujocoStepper`:
    ints = mode (0 built-in PD, 1 A1), motors, wires, motor actuators, motor qpos, motor
    dofs, tendons, wire actuators, winch qpos, winch dofs; floats = effort limit, corner
    speed, speed limit, kp (motors), L0, r_w, k, c (wires)."""
    mode, n, w = ints[0], ints[1], ints[2]
    o = 3
    actuators, qpos_index, dof_index = ints[o:o + n], ints[o + n:o + 2 * n], \
        ints[o + 2 * n:o + 3 * n]
    o += 3 * n
    tendons, wire_actuators, winch_q, winch_dof = ints[o:o + w], ints[o + w:o + 2 * w], \
        ints[o + 2 * w:o + 3 * w], ints[o + 3 * w:o + 4 * w]
    effort, corner, speed = floats[0], floats[1], floats[2]
    kp = floats[3:3 + n]
    o = 3 + n
    rest, radius, k, c = floats[o:o + w], floats[o + w:o + 2 * w], floats[o + 2 * w:o + 3 * w], \
        floats[o + 3 * w:o + 4 * w]
    if mode == 0:
        pd_controls(command, kp, ctrl, actuators)
        pd_torques(command, qpos, qvel, qpos_index, dof_index, effort, torques)
    else:
        a1_controls(command, qpos, qvel, qpos_index, dof_index, effort, corner, speed, ctrl,
                    actuators, torques)
    if w:
        qfrc[:] = 0.0
        cable_step_forces(ten_length, ten_velocity, qpos, qvel, tendons, winch_q, winch_dof,
                          rest, radius, k, c, ctrl, wire_actuators, qfrc, diagnostics[0],
                          diagnostics[1], diagnostics[2])


class MujocoStepper:
    """Advances one `mujoco.MjData` by plant steps under a held 80-entry motor command: the
    motors (built-in PD or the explicit A1 model) and the wires evaluated at each step's start,
    as Drake's station does. The fast training loop and the MuJoCo station both step through
    this, so they are the same physics by construction.

    Args:
        robot: the `MujocoRobot`.
        model: the `MjModel` to step (default ``robot.model``; an env's own copy when it
            changes terrain or friction).
    """

    def __init__(self, robot: MujocoRobot, model=None):
        # Deferred: mujoco (the optional [mujoco] extra).
        import mujoco
        self._mujoco = mujoco
        self.robot = robot
        self.model = robot.model if model is None else model
        self.data = mujoco.MjData(self.model)
        a = robot.scenario.actuators
        self._builtin = a.driver == "builtin_pd"
        self._kp = np.ascontiguousarray(default_gains(robot.scenario)[0], dtype=float)
        self._effort, self._corner, self._speed = (float(a.effort_limit),
                                                   float(a.envelope_corner_speed),
                                                   float(a.speed_limit))
        n = len(robot.cable_tendons)
        self.tensions, self.lengths, self.slack = np.zeros(n), np.zeros(n), np.zeros(n)
        self.torques = np.zeros(NUM_ACTUATORS)
        self.servo_command = np.zeros(2 * len(robot.servo_actuators))
        d = self.data
        # The data's arrays never move: their views are taken once (an attribute read of
        # MjData makes a new numpy view each time, measurable at every plant step).
        self._views = (d.qpos, d.qvel, d.ten_length, d.ten_velocity, d.ctrl, d.qfrc_applied)
        self._ints = np.concatenate([
            [0 if self._builtin else 1, NUM_ACTUATORS, n], robot.motor_actuators,
            robot.actuated_qpos, robot.actuated_dof, robot.cable_tendons,
            robot.cable_actuators, robot.cable_winch_q, robot.cable_winch_dof]).astype(np.int64)
        self._floats = np.concatenate([
            [self._effort, self._corner, self._speed], self._kp, robot.cable_rest,
            robot.cable_radius, robot.cable_stiffness, robot.cable_damping]).astype(float)
        self._diagnostics = np.zeros((3, n))
        #: the rough tile's `BlockWindow` (``physics.mujoco.block_window``), or None (every
        #: block a geom of the model, or flat ground)
        self.blocks = BlockWindow(robot, self.model) if robot.block_window else None
        self._base_xy = slice(robot.base_qpos, robot.base_qpos + 2)

    @property
    def block_heights(self) -> np.ndarray | None:
        """The tile's (n, n) block tops [m] in this stepper's model (None on flat ground)."""
        if self.blocks is not None:
            return self.blocks.heights.copy()
        if not len(self.robot.block_geoms):
            return None
        n = self.robot.scenario.terrain.blocks_per_side
        z = self.model.geom_pos[self.robot.block_geoms, 2]
        return (z + BLOCK_DEPTH / 2).reshape(n, n)

    def set_block_heights(self, heights) -> None:
        """Redraws the tile: ``heights`` ((n, n) [m]) in this stepper's model, whether its
        blocks are a window or every block a geom."""
        if self.blocks is not None:
            self.blocks.set_heights(heights)
            self.follow()
        else:
            self.robot.set_block_heights(self.model, heights)

    def follow(self) -> None:
        """Keeps the block window around the robot's base (no-op without a window); every
        `step` and `refresh` calls it first."""
        if self.blocks is not None:
            x, y = self.data.qpos[self._base_xy]
            self.blocks.follow(float(x), float(y))

    def step(self, command, steps: int = 1) -> None:
        """``steps`` plant steps holding ``command`` (80). Each is MuJoCo's split step:
        `mj_step1` (positions, tendon lengths and velocities of the current state), our
        explicit forces from them (`apply`), then `mj_step2` (actuation, contact, integration).
        """
        d, m = self.data, self.model
        step1, step2 = self._mujoco.mj_step1, self._mujoco.mj_step2
        if self.blocks is not None:  # the robot moves < 1 mm a step: once per call is enough
            self.follow()
        if len(self.robot.servo_actuators):
            for _ in range(steps):
                step1(m, d)
                self.apply(command)
                step2(m, d)
            return
        qpos, qvel, length, rate, ctrl, qfrc = self._views
        ints, floats, torques, diagnostics = self._ints, self._floats, self.torques, \
            self._diagnostics
        for _ in range(steps):
            step1(m, d)
            _step_forces(command, qpos, qvel, length, rate, ctrl, qfrc, ints, floats, torques,
                         diagnostics)
            step2(m, d)
        self.tensions[:], self.lengths[:], self.slack[:] = diagnostics

    def apply(self, command) -> None:
        """This step's controls and applied forces from the current state (between
        `mj_step1` and `mj_step2`, which leave the tendons' lengths and rates current)."""
        r, d = self.robot, self.data
        qpos, qvel, length, rate, ctrl, qfrc = self._views
        _step_forces(command, qpos, qvel, length, rate, ctrl, qfrc, self._ints, self._floats,
                     self.torques, self._diagnostics)
        self.tensions[:], self.lengths[:], self.slack[:] = self._diagnostics
        if len(r.servo_actuators):
            n = len(r.servo_actuators)
            spine, s = r.scenario.robot.spine, self.servo_command
            d.ctrl[r.servo_actuators] = s[:n] + spine.servo_kd * s[n:] / spine.servo_kp

    def refresh(self) -> None:
        """Recomputes the derived quantities (positions, tendon lengths, the wires' tensions
        and the motors' torques at a zero command) of a state written into ``data`` from
        outside (a reset, a Context's state), the block window moved to it first."""
        self.follow()
        self._mujoco.mj_forward(self.model, self.data)


__all__ = ["MujocoRobot", "MujocoStepper", "BlockWindow", "block_window_size", "refit_world_tree",
           "window_origin", "window_positions", "make_mjspec", "make_mujoco_robot", "mujoco_urdf",
           "cable_step_forces", "pd_controls", "a1_controls", "pd_torques", "TRUNK"]

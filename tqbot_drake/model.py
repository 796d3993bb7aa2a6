"""TQbot's robot model: a URDF generated from the scenario's figures, and loading it into Drake.

The URDF files under ``models/tqbot/`` are this generator's output for the default scenario (one
per spine configuration); ``tqbot model`` rewrites them and a test checks that they are current.
The station builds its plant from the scenario itself, so a scenario that changes a mass or a
length simulates the robot it describes.

Structure (names used by every other module):

* ``middle`` is the floating base. The front and rear spine joints are each three revolute joints
  in series — ``{front,rear}_spine_pitch`` (y), ``_roll`` (x), ``_yaw`` (z) — through two light
  links, so that the segment's rotation relative to the middle is R_y·R_x·R_z (SPEC §2.3). Their
  passive stiffness (the lumped tensegrity) is added as Drake ``RevoluteSpring`` elements by
  :func:`add_tqbot` (URDF has no joint springs); their damping is in the URDF.
* Legs ``LF``, ``LR``, ``RF``, ``RR``: ``{leg}_shoulder`` (x), ``{leg}_hip`` (y),
  ``{leg}_knee`` (y) joints, bodies ``{leg}_hip_link``, ``{leg}_thigh``, ``{leg}_calf`` and
  ``{leg}_foot`` (welded; its frame is the foot sphere's centre).
* Winches ``winch_1`` … ``winch_4``: drums on revolute joints (axis y) in the middle segment, one
  per spine wire (1 top-left, 2 top-right, 3 bottom-left, 4 bottom-right).
* 16 actuators in this order (the command's order): the leg joints leg-major (LF shoulder, LF hip,
  LF knee, LR …, RF …, RR …), then winch_1 … winch_4.
"""

import copy
from pathlib import Path

import numpy as np
from pydrake.geometry import CollisionFilterDeclaration, GeometrySet
from pydrake.multibody.parsing import Parser
from pydrake.multibody.tree import RevoluteSpring

from tqbot_drake.leg_kinematics import JOINT_NAMES, LEG_IS_FRONT, LEG_NAMES, LEG_SIDE
from tqbot_drake.scenario import default_scenario

MODELS_DIR = Path(__file__).resolve().parent.parent / "models" / "tqbot"
MODEL_NAME = "tqbot"
SPINE_AXES = (("pitch", (0, 1, 0)), ("roll", (1, 0, 0)), ("yaw", (0, 0, 1)))
LEG_JOINTS = tuple(f"{leg}_{joint}" for leg in LEG_NAMES for joint in JOINT_NAMES)
WINCH_JOINTS = tuple(f"winch_{i}" for i in range(1, 5))
ACTUATED_JOINTS = LEG_JOINTS + WINCH_JOINTS
SPINE_JOINTS = tuple(f"{side}_spine_{axis}" for side in ("front", "rear")
                     for axis, _ in SPINE_AXES)
NUM_ACTUATORS = len(ACTUATED_JOINTS)
_SPINE_LINK_MASS = 0.01  # [kg] the light links between a spine joint's three axes (assumed)
_SPINE_LINK_INERTIA = 1e-5  # [kg·m²] (assumed)
# Drum centres in the middle segment [m]: wires 1/3 on the left, 2/4 on the right (assumed).
_WINCH_POSITIONS = ((0.0, 0.10, 0.04), (0.0, -0.10, 0.04), (0.0, 0.10, -0.04),
                    (0.0, -0.10, -0.04))


def model_path(configuration: int) -> Path:
    """The committed URDF of a spine configuration (1 or 2)."""
    return MODELS_DIR / f"tqbot_config{configuration}.urdf"


def _v(x) -> str:
    return " ".join(f"{float(value):.6g}" for value in x)


def _box_inertia(mass, size):
    x, y, z = size
    return (mass / 12 * (y * y + z * z), mass / 12 * (x * x + z * z), mass / 12 * (x * x + y * y))


def _cylinder_inertia(mass, radius, length, axis):
    """Principal moments of a solid cylinder along axis 0, 1 or 2."""
    along = 0.5 * mass * radius**2
    across = mass / 12 * (3 * radius**2 + length**2)
    return tuple(along if i == axis else across for i in range(3))


class _UrdfWriter:
    def __init__(self):
        self.lines = []

    def link(self, name, mass, com, inertia, visuals=(), collisions=()):
        ixx, iyy, izz = inertia
        self.lines += [
            f'  <link name="{name}">',
            f'    <inertial><origin xyz="{_v(com)}" rpy="0 0 0"/><mass value="{mass:.6g}"/>',
            f'      <inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" '
            f'izz="{izz:.6g}"/></inertial>']
        for xyz, geometry, material in visuals:
            self.lines.append(
                f'    <visual><origin xyz="{_v(xyz)}" rpy="0 0 0"/><geometry>{geometry}'
                f'</geometry><material name="{material}"/></visual>')
        for xyz, geometry, friction in collisions:
            properties = ""
            if friction is not None:  # (μ_static, μ_dynamic[, point-contact stiffness])
                stiffness = (f'<drake:point_contact_stiffness value="{friction[2]:.6g}"/>'
                             if len(friction) > 2 else "")
                properties = (f'<drake:proximity_properties><drake:mu_static value='
                              f'"{friction[0]:.6g}"/><drake:mu_dynamic value="{friction[1]:.6g}"/>'
                              f'{stiffness}</drake:proximity_properties>')
            self.lines.append(
                f'    <collision><origin xyz="{_v(xyz)}" rpy="0 0 0"/><geometry>{geometry}'
                f'</geometry>{properties}</collision>')
        self.lines.append("  </link>")

    def joint(self, name, kind, parent, child, xyz, axis=None, limit=None, damping=None):
        self.lines.append(f'  <joint name="{name}" type="{kind}">')
        self.lines.append(f'    <parent link="{parent}"/><child link="{child}"/>')
        self.lines.append(f'    <origin xyz="{_v(xyz)}" rpy="0 0 0"/>')
        if axis is not None:
            self.lines.append(f'    <axis xyz="{_v(axis)}"/>')
        if limit is not None:
            lower, upper, effort, velocity = limit
            # A continuous joint gets no position bounds: Drake would apply lower/upper even
            # to a "continuous" joint (measured: a drum with lower = upper = 0 was pinned).
            bounds = "" if lower is None else f'lower="{lower:.6g}" upper="{upper:.6g}" '
            self.lines.append(f'    <limit {bounds}effort="{effort:.6g}" '
                              f'velocity="{velocity:.6g}"/>')
        if damping is not None:
            self.lines.append(f'    <dynamics damping="{damping:.6g}"/>')
        self.lines.append("  </joint>")

    def transmission(self, joint, actuators):
        self.lines += [
            f'  <transmission name="{joint}_transmission">',
            "    <type>transmission_interface/SimpleTransmission</type>",
            f'    <joint name="{joint}"><hardwareInterface>EffortJointInterface'
            "</hardwareInterface></joint>",
            f'    <actuator name="{joint}_motor">',
            f'      <drake:gear_ratio value="{actuators.gear_ratio:.6g}"/>',
            f'      <drake:rotor_inertia value="{actuators.rotor_inertia:.6g}"/>',
            "    </actuator>",
            "  </transmission>"]


def spine_joint_origins(scenario) -> dict[str, float]:
    """x [m] of the front and rear spine joints' origin Σ0 in the middle segment's frame."""
    half = (scenario.robot.middle_length() + scenario.robot.spine.variant().gap) / 2
    return {"front": half, "rear": -half}


def segment_center_offsets(scenario) -> dict[str, float]:
    """x [m] of each end segment's centre in its own frame (the frame sits at Σ0)."""
    gap = scenario.robot.spine.variant().gap
    return {"front": (gap + scenario.robot.front.length) / 2,
            "rear": -(gap + scenario.robot.rear.length) / 2}


def hip_frame_offsets(scenario) -> np.ndarray:
    """Position (4, 3) [m] of each leg's hip frame H in its segment's frame, leg order."""
    centers = segment_center_offsets(scenario)
    offsets = np.zeros((4, 3))
    offsets[:, 0] = [centers["front" if front else "rear"] for front in LEG_IS_FRONT]
    offsets[:, 1] = LEG_SIDE * scenario.robot.leg.shoulder_lateral_offset
    return offsets


def make_urdf(scenario, configuration: int | None = None) -> str:
    """The URDF text of the robot a scenario describes.

    Args:
        scenario: a `Scenario`.
        configuration: spine configuration 1 or 2; the scenario's when None.
    """
    if configuration is not None and configuration != scenario.robot.spine.configuration:
        scenario = copy.deepcopy(scenario)
        scenario.robot.spine.configuration = configuration
    robot, actuators = scenario.robot, scenario.actuators
    spine, leg = robot.spine, robot.leg
    variant = spine.variant()
    friction = (scenario.ground.static_friction, scenario.ground.dynamic_friction)
    middle_length = robot.middle_length()
    w = _UrdfWriter()
    w.lines += ['<?xml version="1.0"?>',
                f"<!-- Generated by tqbot_drake.model.make_urdf for spine configuration "
                f"{spine.configuration}; do not edit, run `tqbot model`. -->",
                f'<robot name="{MODEL_NAME}" xmlns:drake="http://drake.mit.edu">']

    def segment(name, seg, length, material, center_x):
        size = (length, seg.width, seg.height)
        box = f'<box size="{_v(size)}"/>'
        center = (center_x, 0, 0)
        w.link(name, seg.mass, center, _box_inertia(seg.mass, size),
               visuals=[(center, box, material)], collisions=[(center, box, friction)])

    # The middle segment's frame is at its centre; the front and rear segments' frames are at
    # their spine joint's origin Σ0 (the centre of the gap), the frame of SPEC §2.2's points.
    segment_centers = segment_center_offsets(scenario)
    segment("middle", robot.middle, middle_length, "grey", 0.0)
    segment("front", robot.front, robot.front.length, "blue", segment_centers["front"])
    segment("rear", robot.rear, robot.rear.length, "blue", segment_centers["rear"])
    stiffness_note = {"pitch": variant.stiffness_pitch, "roll": variant.stiffness_roll,
                      "yaw": variant.stiffness_yaw}
    for side, x0 in spine_joint_origins(scenario).items():
        parent, xyz = "middle", (x0, 0, 0)
        for i, (axis_name, axis) in enumerate(SPINE_AXES):
            child = side if i == len(SPINE_AXES) - 1 else f"{side}_spine_link{i + 1}"
            if child != side:
                w.link(child, _SPINE_LINK_MASS, (0, 0, 0), (_SPINE_LINK_INERTIA,) * 3)
            w.lines.append(f"  <!-- passive stiffness {stiffness_note[axis_name]:.6g} N*m/rad: "
                           "a drake RevoluteSpring added by tqbot_drake.model.add_tqbot -->")
            w.joint(f"{side}_spine_{axis_name}", "revolute", parent, child, xyz, axis,
                    limit=(-variant.joint_limit, variant.joint_limit, 1000.0, 100.0),
                    damping=variant.damping)
            parent, xyz = child, (0, 0, 0)

    limits = {"shoulder": (-leg.shoulder_limit, leg.shoulder_limit),
              "hip": (-leg.hip_limit, leg.hip_limit),
              "knee": (leg.knee_lower_limit, leg.knee_upper_limit)}
    for index, name in enumerate(LEG_NAMES):
        side = LEG_SIDE[index]
        parent = "front" if LEG_IS_FRONT[index] else "rear"
        shoulder_xyz = (segment_centers[parent], side * leg.shoulder_lateral_offset, 0)
        l1, l2, l3, r = (leg.shoulder_hip_offset, leg.thigh_length, leg.calf_length,
                         leg.foot_radius)
        effort = (actuators.effort_limit, actuators.speed_limit)
        # Hip link: shoulder motor's output to the hip joint; hip and knee motors sit at its
        # outer end (thesis), so its mass is centred 3/4 of the way out.
        w.link(f"{name}_hip_link", leg.hip_link_mass, (0, side * 0.75 * l1, 0),
               _cylinder_inertia(leg.hip_link_mass, 0.045, l1, axis=1),
               visuals=[((0, side * l1 / 2, 0), f'<cylinder radius="0.045" length="{l1:.6g}"/>',
                         "dark")])
        w.joint(f"{name}_shoulder", "revolute", parent, f"{name}_hip_link", shoulder_xyz,
                (1, 0, 0),
                limit=(*limits["shoulder"], *effort), damping=leg.joint_damping)
        w.link(f"{name}_thigh", leg.thigh_mass, (0, 0, -l2 / 2),
               _cylinder_inertia(leg.thigh_mass, 0.02, l2, axis=2),
               visuals=[((0, 0, -l2 / 2), f'<cylinder radius="0.02" length="{l2:.6g}"/>',
                         "dark")])
        w.joint(f"{name}_hip", "revolute", f"{name}_hip_link", f"{name}_thigh",
                (0, side * l1, 0), (0, 1, 0), limit=(*limits["hip"], *effort),
                damping=leg.joint_damping)
        w.link(f"{name}_calf", leg.calf_mass, (0, 0, -l3 / 2),
               _cylinder_inertia(leg.calf_mass, 0.012, l3, axis=2),
               visuals=[((0, 0, -l3 / 2), f'<cylinder radius="0.012" length="{l3:.6g}"/>',
                         "dark")])
        w.joint(f"{name}_knee", "revolute", f"{name}_thigh", f"{name}_calf", (0, 0, -l2),
                (0, 1, 0), limit=(*limits["knee"], *effort), damping=leg.joint_damping)
        sphere = f'<sphere radius="{r:.6g}"/>'
        w.link(f"{name}_foot", leg.foot_mass, (0, 0, 0),
               (0.4 * leg.foot_mass * r * r,) * 3,
               visuals=[((0, 0, 0), sphere, "black")],
               collisions=[((0, 0, 0), sphere, friction + ((leg.foot_contact_stiffness,)
                                                            if leg.foot_contact_stiffness > 0
                                                            else ()))])
        w.joint(f"{name}_foot_weld", "fixed", f"{name}_calf", f"{name}_foot", (0, 0, -l3))

    for i, (joint, xyz) in enumerate(zip(WINCH_JOINTS, _WINCH_POSITIONS)):
        drum = f"{joint}_drum"
        w.link(drum, spine.winch_drum_mass, (0, 0, 0),
               _cylinder_inertia(spine.winch_drum_mass, spine.winch_radius, 0.03, axis=1),
               visuals=[((0, 0, 0), f'<cylinder radius="{spine.winch_radius:.6g}" '
                         'length="0.03"/>', "orange")])
        w.joint(joint, "continuous", "middle", drum, xyz, (0, 1, 0),
                limit=(None, None, actuators.effort_limit, actuators.speed_limit), damping=0.0)

    # No drake:controller_gains here: in drake 1.51.1 an actuator with PD gains ignores its
    # actuation input when the desired-state port is unconnected (measured), which would silence
    # the explicit "a1" driver. The station sets the gains when it uses the built-in PD.
    for joint in ACTUATED_JOINTS:
        w.transmission(joint, actuators)
    w.lines += ['  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>',
                '  <material name="blue"><color rgba="0.2 0.35 0.7 1"/></material>',
                '  <material name="dark"><color rgba="0.15 0.15 0.15 1"/></material>',
                '  <material name="black"><color rgba="0.05 0.05 0.05 1"/></material>',
                '  <material name="orange"><color rgba="0.95 0.55 0.1 1"/></material>',
                "</robot>", ""]
    return "\n".join(w.lines)


def write_models(scenario=None) -> list[Path]:
    """Writes models/tqbot/tqbot_config{1,2}.urdf from a scenario (the default one if None)."""
    scenario = scenario if scenario is not None else default_scenario()
    paths = []
    for configuration in (1, 2):
        path = model_path(configuration)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(make_urdf(scenario, configuration))
        paths.append(path)
    return paths


def add_tqbot(plant, scenario, scene_graph=None):
    """Adds TQbot, as the scenario describes it, to an unfinalized MultibodyPlant.

    Parses the generated URDF strictly (any parser warning is an error), adds the spine's
    passive stiffness as RevoluteSprings, and, once a SceneGraph is registered, filters all
    collisions between the robot's own bodies when the plant's ``scene_graph`` is given (only
    robot–world contact is simulated).

    Returns:
        The robot's ModelInstanceIndex.
    """
    parser = Parser(plant)
    parser.SetStrictParsing()
    (instance,) = parser.AddModelsFromString(make_urdf(scenario), "urdf")
    variant = scenario.robot.spine.variant()
    stiffness = {"pitch": variant.stiffness_pitch, "roll": variant.stiffness_roll,
                 "yaw": variant.stiffness_yaw}
    for name in SPINE_JOINTS:
        k = stiffness[name.rsplit("_", 1)[1]]
        if k > 0:
            plant.AddForceElement(RevoluteSpring(plant.GetJointByName(name, instance), 0.0, k))
    if scene_graph is not None:
        bodies = [plant.get_body(index) for index in plant.GetBodyIndices(instance)]
        geometries = GeometrySet(sum((plant.GetCollisionGeometriesForBody(b) for b in bodies), []))
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeWithin(geometries))
    return instance

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ForceElementIndex, RevoluteSpring
from pydrake.systems.framework import DiagramBuilder

from tqbot_drake.model import ACTUATED_JOINTS, SPINE_JOINTS, make_urdf, model_path
from tqbot_drake.scenario import load_scenario
from tqbot_drake.station import add_plant


@pytest.mark.parametrize("configuration", [1, 2])
def test_committed_models_are_the_generators_output(scenario, configuration):
    assert model_path(configuration).read_text() == make_urdf(scenario, configuration), \
        "models/tqbot is stale: run `tqbot model`"


@pytest.mark.parametrize("configuration", [1, 2])
def test_model_loads_strictly_with_30_kg_and_16_actuators(configuration):
    plant = MultibodyPlant(1e-3)
    parser = Parser(plant)
    parser.SetStrictParsing()  # any parser warning becomes an error
    (instance,) = parser.AddModels(str(model_path(configuration)))
    plant.Finalize()
    mass = sum(plant.get_body(b).default_mass() for b in plant.GetBodyIndices(instance))
    assert mass == pytest.approx(30.0, abs=0.5)
    assert plant.num_actuators() == 16
    names = [plant.get_joint_actuator(a).joint().name() for a in plant.GetJointActuatorIndices()]
    assert tuple(names) == ACTUATED_JOINTS
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        assert actuator.effort_limit() == 33.5
        assert actuator.default_gear_ratio() == 9.1
        assert actuator.default_rotor_inertia() > 0
    assert plant.num_positions() == 7 + 6 + 12 + 4


def test_other_loader_agrees_on_total_mass_and_joints():
    yourdfpy = pytest.importorskip("yourdfpy")
    for configuration in (1, 2):
        robot = yourdfpy.URDF.load(str(model_path(configuration)))
        mass = sum(link.inertial.mass for link in robot.robot.links if link.inertial)
        plant = MultibodyPlant(1e-3)
        Parser(plant).AddModels(str(model_path(configuration)))
        plant.Finalize()
        assert mass == pytest.approx(plant.CalcTotalMass(plant.CreateDefaultContext()), abs=1e-9)
        assert set(ACTUATED_JOINTS) <= set(robot.actuated_joint_names)


def test_configuration_1_is_clearly_stiffer_than_2(scenario):
    stiffness = {}
    for configuration in (1, 2):
        s = load_scenario(data=f"robot: {{spine: {{configuration: {configuration}}}}}")
        plant, _, _ = add_plant(DiagramBuilder(), s)
        springs = [plant.get_force_element(ForceElementIndex(i))
                   for i in range(plant.num_force_elements())]
        springs = [f for f in springs if isinstance(f, RevoluteSpring)]
        assert {f.joint().name() for f in springs} == set(SPINE_JOINTS)
        stiffness[configuration] = np.array([f.default_stiffness() for f in springs])
    assert np.all(stiffness[1] >= 3 * stiffness[2])


def test_collision_and_visual_geometry_are_separate_and_feet_are_44mm_spheres():
    root = ET.fromstring(model_path(2).read_text())
    for link in root.iter("link"):
        if link.find("collision") is not None:
            assert link.find("visual") is not None
    feet = [link for link in root.iter("link") if link.get("name").endswith("_foot")]
    assert len(feet) == 4
    for foot in feet:
        sphere = foot.find("collision/geometry/sphere")
        assert float(sphere.get("radius")) * 2 == pytest.approx(0.044)
    # Legs carry no collision geometry (only segments and feet touch the ground).
    assert all(link.find("collision") is None for link in root.iter("link")
               if link.get("name").endswith(("_thigh", "_calf", "_hip_link")))
    for joint in root.iter("joint"):
        if joint.get("type") == "revolute":
            limit = joint.find("limit")
            assert float(limit.get("lower")) < 0 < float(limit.get("upper"))

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import JacobianWrtVariable, SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from tqbot_drake.cables import (
    Cable,
    CableForces,
    CableStabilityError,
    cable_tensions,
    connect_cable_forces,
    spine_cables,
)
from tqbot_drake.experiments.spine_bench import BenchProfile, run_spine_bench
from tqbot_drake.scenario import load_scenario
from tqbot_drake.station import add_plant


def _two_free_bodies(stiffness=2000.0, damping=0.0, rest_length=0.5, dt=1e-4):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=dt), builder)
    plant.mutable_gravity_field().set_gravity_vector([0, 0, 0])
    # Spherical inertias: a free body's gyroscopic term ω × Iω then vanishes, so the step
    # itself conserves angular momentum and any drift would be the cable's.
    a = plant.AddRigidBody("a", SpatialInertia(2.0, np.zeros(3), UnitInertia.SolidSphere(0.1)))
    plant.AddRigidBody("b", SpatialInertia(1.0, np.zeros(3), UnitInertia.SolidSphere(0.05)))
    plant.Finalize()
    cable = Cable("test", "a", (0.1, 0.02, 0.0), "b", (-0.05, 0.0, 0.03), stiffness, damping,
                  rest_length)
    cables = builder.AddSystem(CableForces(plant, [cable], dt))
    connect_cable_forces(builder, plant, cables)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.SetFreeBodyPose(context, a, RigidTransform())
    plant.SetFreeBodyPose(context, plant.GetBodyByName("b"), RigidTransform([0.75, 0.1, 0.0]))
    v = plant.GetVelocities(context)
    v[:6] = [0.3, -0.2, 0.5, 0.1, 0.0, -0.2]
    v[6:] = [-0.4, 0.6, 0.1, 0.5, 0.3, 0.1]
    plant.SetVelocities(context, v)
    return simulator, plant, cables


def test_tension_is_zero_when_slack_and_never_negative():
    stretch = np.array([-0.01, 0.0, 0.002, 0.002, 0.002])
    rate = np.array([5.0, 5.0, 0.0, -1.0, -0.01])
    np.testing.assert_array_equal(cable_tensions(stretch, rate, 1e4, 100.0),
                                  [0.0, 0.0, 20.0, 0.0, 19.0])


def test_a_slack_cable_exerts_nothing():
    simulator, plant, cables = _two_free_bodies(rest_length=2.0)
    context = cables.GetMyContextFromRoot(simulator.get_context())
    assert cables.kinematics == "bodies"
    assert cables.GetOutputPort("slack").Eval(context)[0] == 1.0
    assert cables.GetOutputPort("tensions").Eval(context)[0] == 0.0
    for force in cables.GetOutputPort("spatial_forces").Eval(context):
        np.testing.assert_array_equal(force.F_Bq_W.get_coeffs(), np.zeros(6))


def _momentum_and_energy(simulator, plant, cables):
    root = simulator.get_context()
    context = plant.GetMyContextFromRoot(root)
    h = plant.CalcSpatialMomentumInWorldAboutPoint(context, np.zeros(3)).get_coeffs()
    cable = cables.cables[0]
    stretch = cables.GetOutputPort("lengths").Eval(cables.GetMyContextFromRoot(root))[0] - (
        cable.rest_length)
    energy = plant.CalcKineticEnergy(context) + 0.5 * cable.stiffness * max(stretch, 0.0) ** 2
    return h, energy


def test_cable_between_free_bodies_keeps_momentum_and_undamped_energy():
    simulator, plant, cables = _two_free_bodies()
    simulator.Initialize()
    h0, e0 = _momentum_and_energy(simulator, plant, cables)
    taut = 0
    for t in np.linspace(0.05, 1.0, 20):
        simulator.AdvanceTo(t)
        h, e = _momentum_and_energy(simulator, plant, cables)
        taut += cables.GetOutputPort("slack").Eval(
            cables.GetMyContextFromRoot(simulator.get_context()))[0] == 0
        np.testing.assert_allclose(h, h0, atol=1e-9)
        assert abs(e - e0) < 0.01 * e0  # explicit forces on a semi-implicit step: < 1 %
    assert taut > 0  # the cable did pull


def test_unstable_cable_is_refused_with_its_margin():
    with pytest.raises(CableStabilityError, match=r"cable 'test'.*exceeds the bound 1"):
        _two_free_bodies(stiffness=1e9, dt=1e-3)


@pytest.mark.parametrize("configuration", [1, 2])
def test_joint_and_body_kinematics_give_the_same_forces(configuration):
    scenario = load_scenario(data=f"robot: {{spine: {{configuration: {configuration}}}}}")
    plant, _, instance = add_plant(DiagramBuilder(), scenario)
    joints = CableForces(plant, spine_cables(scenario), 1e-3, 1.0, instance, "joints")
    bodies = CableForces(plant, spine_cables(scenario), 1e-3, 1.0, instance, "bodies")
    assert CableForces(plant, spine_cables(scenario), 1e-3, 1.0, instance).kinematics == "joints"
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(configuration)
    x = rng.normal(size=plant.num_multibody_states()) * 0.2
    x[:4] /= np.linalg.norm(x[:4])
    plant.SetPositionsAndVelocities(context, x)
    for i in range(1, 5):
        plant.GetJointByName(f"winch_{i}").set_angle(context, 0.3)
    x = plant.GetPositionsAndVelocities(context)
    contexts = []
    for system in (joints, bodies):
        c = system.CreateDefaultContext()
        system.GetInputPort("state").FixValue(c, x)
        contexts.append(c)
    bodies.GetInputPort("body_poses").FixValue(
        contexts[1], plant.get_body_poses_output_port().Eval(context))
    bodies.GetInputPort("body_spatial_velocities").FixValue(
        contexts[1], plant.get_body_spatial_velocities_output_port().Eval(context))
    tensions = [s.GetOutputPort("tensions").Eval(c) for s, c in zip((joints, bodies), contexts)]
    np.testing.assert_allclose(tensions[0], tensions[1], rtol=1e-12)
    assert tensions[0].max() > 100.0
    # The bodies' spatial forces, mapped to generalized forces, equal the joint path's.
    generalized = bodies.GetOutputPort("generalized_forces").Eval(contexts[1]).copy()
    for force in bodies.GetOutputPort("spatial_forces").Eval(contexts[1]):
        frame = plant.get_body(force.body_index).body_frame()
        J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame,
                                              np.zeros(3), plant.world_frame(),
                                              plant.world_frame())
        generalized += J.T @ force.F_Bq_W.get_coeffs()
    np.testing.assert_allclose(joints.GetOutputPort("generalized_forces").Eval(contexts[0]),
                               generalized, atol=1e-9)


_SHORT = BenchProfile(amplitude=np.radians(12.0), ramp_rate=0.6, hold=0.5, settle=0.2)


@pytest.mark.parametrize("configuration", [1, 2])
def test_bench_roll_direction_and_symmetric_pitch_and_yaw(configuration, command_text):
    from tqbot_drake.experiments.spine_bench import bench_report
    scenario = load_scenario(data=f"robot: {{spine: {{configuration: {configuration}}}}}")
    result = run_spine_bench(scenario, profile=_SHORT)
    assert "real-time factor" in command_text("spine-bench", bench_report([result]))
    for axis, report in result["axes"].items():
        assert report["slack_events"] == 0
        for hold in report["holds"]:
            front, rear = hold["achieved_front_deg"], hold["achieved_rear_deg"]
            if axis == "roll" and configuration == 1:
                # The stiff tensegrity stops roll short (winch torque limit), same way round.
                assert abs(front) > 3.0
                assert np.sign(rear) == np.sign(front)  # both segments turn the same way
            else:
                assert abs(front) > 10.0
                assert np.sign(rear) == -np.sign(front)  # twist (roll, 2) or symmetric bend
            assert abs(abs(rear) - abs(front)) < 1.0
    if configuration == 2:
        assert result["axes"]["roll"]["max_front_error_deg"] < 0.5
        assert result["axes"]["yaw"]["max_front_error_deg"] < 0.5
        assert result["axes"]["pitch"]["max_front_error_deg"] < 1.5  # gravity sag, no term


def test_bench_gravity_term_reduces_pitch_error():
    scenario = load_scenario(data="robot: {spine: {configuration: 2}}")
    errors = [run_spine_bench(scenario, axes=("pitch",), gravity_compensation=g,
                              profile=_SHORT)["axes"]["pitch"]["max_front_error_deg"]
              for g in (False, True)]
    assert errors[1] < 0.5 * errors[0]

"""The wires in Meshcat: drawn between their true endpoints, coloured by tension, recorded."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from tqbot_drake.cable_visual import LEVELS, tension_level
from tqbot_drake.model import MODEL_NAME, WINCH_JOINTS
from tqbot_drake.station import (
    get_plant,
    make_meshcat,
    make_station,
    meshcat_recording,
    set_standing_state,
)


def test_tension_levels():
    assert tension_level(300.0, True, 200.0) == "slack"
    assert tension_level(99.0, False, 200.0) == "low"
    assert tension_level(200.0, False, 200.0) == "nominal"
    assert tension_level(301.0, False, 200.0) == "high"


@pytest.fixture(scope="module")
def drawn_station(scenario):
    meshcat = make_meshcat()
    station = make_station(scenario, meshcat)
    simulator = Simulator(station)
    context = simulator.get_mutable_context()
    set_standing_state(station, context, scenario)
    hold = station.GetSubsystemByName("command_hold")
    command = hold.GetMyContextFromRoot(context).get_discrete_state(0).value()[:80]
    station.GetInputPort("tqbot.command").FixValue(context, command)
    return meshcat, station, simulator, context


def _endpoints(station, context, cable):
    plant = get_plant(station)
    pc = plant.GetMyContextFromRoot(context)
    instance = plant.GetModelInstanceByName(MODEL_NAME)
    frame = lambda name: plant.GetBodyByName(name, instance).body_frame()  # noqa: E731
    p = plant.CalcPointsPositions(pc, frame(cable.body_a), np.array(cable.p_AP)[:, None],
                                  plant.world_frame())[:, 0]
    q = plant.CalcPointsPositions(pc, frame(cable.body_b), np.array(cable.p_BQ)[:, None],
                                  plant.world_frame())[:, 0]
    return p, q


def test_wires_drawn_between_their_points_with_their_tension(drawn_station, scenario):
    meshcat, station, simulator, context = drawn_station
    with meshcat_recording(station, meshcat):  # the wires are recorded with the robot
        simulator.AdvanceTo(0.5)
    station.ForcedPublish(context)  # and drawn live
    visualizer = station.GetSubsystemByName("cable_visualizer")
    cables = station.GetSubsystemByName("spine_cables")
    tensions = station.GetOutputPort("spine.cable_tensions").Eval(context)
    for i, cable in enumerate(cables.cables):
        for level, _ in LEVELS:
            assert meshcat.HasPath(f"/cables/{cable.name}/{level}")
        midpoint, length, level = visualizer.drawn[cable.name]
        p, q = _endpoints(station, context, cable)
        np.testing.assert_allclose(midpoint, (p + q) / 2, atol=1e-9)
        assert length == pytest.approx(np.linalg.norm(q - p), abs=1e-9)
        assert level != "slack" and tensions[i] > 0
        assert meshcat._GetPackedTransform(f"/cables/{cable.name}")  # sent to Meshcat


def test_a_slack_wire_is_drawn_slack(drawn_station, scenario):
    meshcat, station, simulator, context = drawn_station
    plant = get_plant(station)
    pc = plant.GetMyMutableContextFromRoot(context)
    winch = plant.GetJointByName(WINCH_JOINTS[0], plant.GetModelInstanceByName(MODEL_NAME))
    winch.set_angle(pc, winch.get_angle(pc) - 2.0)  # unwind 2 rad: both its wire ends slacken
    station.ForcedPublish(context)
    drawn = station.GetSubsystemByName("cable_visualizer").drawn
    assert drawn["wire_1_front"][2] == "slack" and drawn["wire_1_rear"][2] == "slack"
    assert drawn["wire_2_front"][2] != "slack"

"""The standing job: hold the IK standing pose on flat ground and measure how well it holds."""

import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from tqbot_drake.model import MODEL_NAME
from tqbot_drake.station import (
    get_plant,
    make_station,
    meshcat_recording,
    set_standing_state,
    standing_command,
)


@dataclass
class StandResult:
    """What one standing run measured."""

    duration_s: float
    base_height_m: float  # middle-segment height at the end
    base_height_drift_m: float  # max |height − height at settle_time| after settle_time
    max_tilt_rad: float  # largest middle-segment tilt from vertical after settle_time
    realtime_factor: float  # simulated seconds per wall second
    times: np.ndarray  # [s] logged sample times
    base_positions: np.ndarray  # (N, 3) [m] middle segment position in World

    def summary(self) -> dict:
        """The JSON object of `tqbot stand --json`."""
        return dict(duration_s=self.duration_s, base_height_m=self.base_height_m,
                    base_height_drift_m=self.base_height_drift_m,
                    max_tilt_rad=self.max_tilt_rad, realtime_factor=self.realtime_factor)


def build_standing_diagram(scenario, meshcat=None, log: bool = True):
    """Station + constant standing command. Returns (diagram, station, state_logger).

    With ``log`` false there is no state logger (None is returned for it): the station and its
    command alone, as `tqbot bench` times them against the bare plant."""
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", make_station(scenario, meshcat))
    plant = get_plant(station)
    mass = plant.CalcTotalMass(plant.CreateDefaultContext(),
                               [plant.GetModelInstanceByName(MODEL_NAME)])
    command = builder.AddNamedSystem("standing_command",
                                     ConstantVectorSource(standing_command(scenario, mass)))
    builder.Connect(command.get_output_port(), station.GetInputPort("tqbot.command"))
    if station.HasInputPort("spine.joint_command"):  # the "joints" spine: hold it straight
        straight = builder.AddNamedSystem("straight_spine", ConstantVectorSource(
            np.zeros(station.GetInputPort("spine.joint_command").size())))
        builder.Connect(straight.get_output_port(), station.GetInputPort("spine.joint_command"))
    logger = None
    if log:
        logger = builder.AddNamedSystem("state_log", VectorLogSink(
            station.GetOutputPort("tqbot.state").size(), 1.0 / scenario.rates.control_rate_hz))
        builder.Connect(station.GetOutputPort("tqbot.state"), logger.get_input_port())
    diagram = builder.Build()
    diagram.set_name("tqbot_standing")
    return diagram, station, logger


def run_stand(scenario, duration: float | None = None, meshcat=None) -> StandResult:
    """Simulates standing for `duration` seconds (the scenario's when None)."""
    duration = scenario.stand.duration if duration is None else duration
    diagram, station, logger = build_standing_diagram(scenario, meshcat)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    set_standing_state(station, context, scenario)
    simulator.Initialize()
    with meshcat_recording(station, meshcat):
        start = time.perf_counter()
        simulator.AdvanceTo(duration)
        wall = time.perf_counter() - start
    log = logger.FindLog(context)
    times, x = log.sample_times(), log.data().T
    quaternions, positions = x[:, 0:4], x[:, 4:7]
    settled = times >= min(scenario.stand.settle_time, duration / 2)
    heights = positions[:, 2]
    reference = heights[settled][0]
    tilt = np.array([_tilt(q) for q in quaternions[settled]])
    return StandResult(duration_s=float(duration), base_height_m=float(heights[-1]),
                       base_height_drift_m=float(np.max(np.abs(heights[settled] - reference))),
                       max_tilt_rad=float(tilt.max()), realtime_factor=float(duration / wall),
                       times=times, base_positions=positions)


def _tilt(quaternion_wxyz) -> float:
    """Angle between the body's z axis and World z."""
    w, x, y, z = quaternion_wxyz / np.linalg.norm(quaternion_wxyz)
    z_axis_z = 1 - 2 * (x * x + y * y)
    return float(np.arccos(np.clip(z_axis_z, -1.0, 1.0)))


__all__ = ["run_stand", "build_standing_diagram", "StandResult"]

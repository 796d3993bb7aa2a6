"""The ``sim`` driver: the simulated station behind the bridge's driver interface (uses Drake).

The robot stands in its standing pose at t = 0 holding the standing command; each
``exchange`` feeds the command to the station's ``tqbot.command`` input and advances the
simulation by one control period (its C++ zero-order hold samples the command at the period's
start, as the motors latch a packet). The motors are the station's explicit ``a1`` actuator
model whatever the scenario says, because the bridge sends gains the scenario does not hold
(hold, damping) and the builtin PD refuses those. The bridge paces the periods in real time,
so a controller cannot tell this from the robot.

Until the first RUN command the simulated robot is held on its stand, as an operator holds the
real one until the controller is up: the physics waits (the periods and status times go on),
so the controller takes over the standing robot of `tqbot walk` however long it took to start
(measured without this: the bridge's soft hold let the robot sag for the few periods before
the first command, and 2 of 5 two-process trots then fell at 2.4 s). Status times are the
robot's clock, periods since start; `summary` logs positions on the same clock.
"""

import copy

import numpy as np

from tqbot_drake import metrics
from tqbot_drake.errors import UserError
from tqbot_drake.hardware.drivers import RobotState
from tqbot_drake.hardware.safety import RUN
from tqbot_drake.wire.config import NUM_MOTORS

LOG_EVERY = 6  # middle-segment position samples every 6 periods (50 Hz at 300 Hz)


class SimDriver:
    has_imu = True
    has_feet = True  # the station's tqbot.foot_contact
    # The robot's physics runs inside the loop, so on a slow or busy host a period can cost
    # more than a period and the loop never sleeps: then a SCHED_FIFO bridge is stopped for
    # 50 ms a second by Linux's real-time throttling (kernel.sched_rt_runtime_us 950000 of
    # 1000000). Measured on a 2-core host whose sim bridge managed 169-225 periods a second:
    # with SCHED_FIFO its worst period started 16-18 periods late and the watchdog tripped in
    # 6 of 6 demos; without, 2.5-5.6 periods late and no trip in 4. So `run_bridge` asks
    # for real-time scheduling for this driver only when told to (`--rt-priority`).
    realtime_by_default = False

    def __init__(self, scenario_file=None, scenario=None):
        # Deferred: pydrake (not on the robot's computer).
        from pydrake.systems.analysis import Simulator

        # Deferred: pydrake (not on the robot's computer).
        from tqbot_drake.scenario import load_scenario
        from tqbot_drake.station import get_plant, make_station, set_standing_state
        scenario = copy.deepcopy(scenario) if scenario is not None else (
            load_scenario(scenario_file) if scenario_file else load_scenario())
        scenario.actuators.driver = "a1"
        if scenario.robot.spine.model != "cables":
            raise UserError("the sim driver simulates the real robot: the cable spine "
                            "(robot.spine.model = cables)")
        self.scenario = scenario
        self.period = 1.0 / scenario.hardware.control_rate_hz
        self.station = make_station(scenario, visual=False)
        self.simulator = Simulator(self.station)
        self.context = self.simulator.get_mutable_context()
        set_standing_state(self.station, self.context, scenario)
        self._command = self.station.GetInputPort("tqbot.command")
        self._command.FixValue(self.context, np.asarray(
            self.station.GetSubsystemByName("command_hold").get_output_port().Eval(
                self.station.GetSubsystemByName("command_hold").GetMyContextFromRoot(
                    self.context))))
        self._joint_state = self.station.GetOutputPort("tqbot.measured_joint_state")
        self._imu = [self.station.GetOutputPort(f"imu.{n}")
                     for n in ("attitude", "angular_velocity", "acceleration")]
        self._state = self.station.GetOutputPort("tqbot.state")
        self._feet = self.station.GetOutputPort("tqbot.foot_contact")
        self.simulator.Initialize()
        self.plant = get_plant(self.station)
        # First-step costs (compilation, caches) on a scratch copy, not in the first RUN period
        # (measured: the first step took 19 ms, and the bridge's watchdog then tripped).
        scratch = Simulator(self.station, self.context.Clone())
        scratch.AdvanceTo(10 * self.period)
        self.ticks = 0  # periods since start (the robot's clock)
        self.physics_ticks = 0  # periods simulated (the physics waits until the first RUN)
        self.positions = [self._middle_position()]
        self.times = [0.0]

    def time_us(self) -> int:
        return int(round(self.ticks * self.period * 1e6))

    def _middle_position(self):
        return np.asarray(self._state.Eval(self.context))[4:7].copy()

    def read(self) -> RobotState:
        x = np.asarray(self._joint_state.Eval(self.context))
        n = NUM_MOTORS
        q, dq, tau = x[:n].copy(), x[n:2 * n].copy(), x[2 * n:].copy()
        quat, rate, acc = (np.asarray(p.Eval(self.context)).copy() for p in self._imu)
        feet = np.asarray(self._feet.Eval(self.context)) > 0.5
        return RobotState(q, dq, tau, np.full(n, 35.0), np.zeros(n, dtype=int), quat, rate, acc,
                          feet)

    def exchange(self, command) -> RobotState:
        zeros = np.zeros(NUM_MOTORS)
        if command.passive:  # the motors' idle mode: no torque
            vector = np.concatenate([command.q, zeros, zeros, zeros, zeros])
        else:
            vector = np.concatenate([command.q, command.dq, command.kp, command.kd, command.tau])
        self.ticks += 1
        if self.physics_ticks == 0 and command.mode != RUN:
            return self.read()  # held on its stand: nothing moves yet
        self._command.FixValue(self.context, vector)
        self.physics_ticks += 1
        self.simulator.AdvanceTo(self.physics_ticks * self.period)
        if self.ticks % LOG_EVERY == 0:
            self.positions.append(self._middle_position())
            self.times.append(self.ticks * self.period)
        return self.read()

    def summary(self) -> dict:
        """Where the simulated robot went (the demo compares it with one process)."""
        xyz = np.array(self.positions)
        return dict(simulated_s=float(self.context.get_time()),
                    held_s=float((self.ticks - self.physics_ticks) * self.period),
                    distance_m=float(metrics.travel_distance(xyz)),
                    final_position_m=xyz[-1].tolist(), times_s=list(map(float, self.times)),
                    positions_m=xyz.tolist())

    def close(self) -> None:
        pass


__all__ = ["SimDriver"]

"""The spine's wires in Meshcat: each cable drawn from its outlet to its attachment, coloured by
its tension, live and in recorded replays.

`CableVisualizer` publishes at the visualization rate. Each cable is a thin cylinder at
``/cables/<name>``, posed and stretched (the ``scale`` property) between the world positions of
its two points, with one child per tension level of which only the current one is visible:

* ``slack`` (grey): the cable is slack (`CableForces`'s ``slack`` output);
* ``low`` (blue): taut below half its neutral tension T0;
* ``nominal`` (green): between 0.5·T0 and 1.5·T0;
* ``high`` (red): above 1.5·T0.

T0 is the cable's tension holding the straight spine at the scenario's pretension (the spine
statics, SPEC §2.3). Transforms, scales and visibilities are sent with the publish time, so a
recording started by `meshcat_recording` replays them with the robot.
"""

import numpy as np
from pydrake.geometry import Cylinder, Rgba
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from tqbot_drake.spine_statics import neutral_winch_command

WIRE_RADIUS = 0.003  # [m] drawn, not simulated
LEVELS = (("slack", Rgba(0.55, 0.55, 0.55, 1.0)), ("low", Rgba(0.2, 0.45, 0.95, 1.0)),
          ("nominal", Rgba(0.15, 0.75, 0.3, 1.0)), ("high", Rgba(0.9, 0.15, 0.1, 1.0)))


def tension_level(tension: float, slack: bool, neutral: float) -> str:
    """The drawn level (module docstring) of a cable at `tension` [N]."""
    if slack:
        return "slack"
    if tension < 0.5 * neutral:
        return "low"
    return "nominal" if tension <= 1.5 * neutral else "high"


class CableVisualizer(LeafSystem):
    """Draws `cables` (a list of `tqbot_drake.cables.Cable`) in `meshcat`.

    .. pydrake_system::

        name: CableVisualizer
        input_ports:
        - body_poses
        - tensions
        - slack

    ``body_poses`` is the plant's body-poses output; ``tensions`` and ``slack`` are those of the
    `CableForces` that simulates the same cables. ``drawn`` holds, per cable name, the last
    (midpoint [m], length [m], level) sent; visibilities are sent only when a cable's level
    changes (and at t = 0), so one visualizer serves one simulation at a time (as Meshcat
    itself does).
    """

    def __init__(self, plant, cables, meshcat, neutral_tensions, rate_hz: float,
                 instance=None):
        super().__init__()
        self._meshcat = meshcat
        self._cables = list(cables)
        self._neutral = np.asarray(neutral_tensions, dtype=float)
        find = (lambda n: plant.GetBodyByName(n, instance)) if instance is not None else \
            plant.GetBodyByName
        self._a = [int(find(c.body_a).index()) for c in self._cables]
        self._b = [int(find(c.body_b).index()) for c in self._cables]
        self._p_AP = [np.array(c.p_AP, dtype=float) for c in self._cables]
        self._p_BQ = [np.array(c.p_BQ, dtype=float) for c in self._cables]
        n = len(self._cables)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate())
        self._tensions = self.DeclareVectorInputPort("tensions", n)
        self._slack = self.DeclareVectorInputPort("slack", n)
        for cable in self._cables:
            for level, rgba in LEVELS:
                meshcat.SetObject(f"/cables/{cable.name}/{level}", Cylinder(WIRE_RADIUS, 1.0),
                                  rgba)
        self.drawn = {}
        self.DeclarePeriodicPublishEvent(1.0 / rate_hz, 0.0, self._draw)
        self.DeclareForcedPublishEvent(self._draw)

    def _draw(self, context):
        t = context.get_time()
        poses = self._poses.Eval(context)
        tensions, slack = self._tensions.Eval(context), self._slack.Eval(context)
        for i, cable in enumerate(self._cables):
            p = poses[self._a[i]].multiply(self._p_AP[i])
            q = poses[self._b[i]].multiply(self._p_BQ[i])
            length = float(np.linalg.norm(q - p))
            midpoint = (p + q) / 2
            path = f"/cables/{cable.name}"
            if length > 0:
                rotation = RotationMatrix.MakeFromOneVector(q - p, 2)  # the cylinder's axis: z
                self._meshcat.SetTransform(path, RigidTransform(rotation, midpoint), t)
            self._meshcat.SetProperty(path, "scale", [1.0, 1.0, max(length, 1e-6)], t)
            level = tension_level(tensions[i], slack[i] > 0.5, self._neutral[i])
            previous = self.drawn.get(cable.name)
            if previous is None or previous[2] != level or t == 0.0:
                for name, _ in LEVELS:
                    self._meshcat.SetProperty(f"{path}/{name}", "visible", name == level, t)
            self.drawn[cable.name] = (midpoint, length, level)


def add_cable_visualizer(builder, plant, cable_forces, meshcat, scenario, instance):
    """A `CableVisualizer` for the station's `CableForces`, at the visualization rate."""
    _, winch_torque = neutral_winch_command(scenario)
    # Each winch holds its two wire ends (front, rear) at tension T0: τ_ff = 2·r_w·T0.
    neutral = np.repeat(winch_torque / (2.0 * scenario.robot.spine.winch_radius), 2)
    system = builder.AddNamedSystem("cable_visualizer", CableVisualizer(
        plant, cable_forces.cables, meshcat, neutral, scenario.rates.visualization_rate_hz,
        instance))
    builder.Connect(plant.get_body_poses_output_port(), system.GetInputPort("body_poses"))
    builder.Connect(cable_forces.GetOutputPort("tensions"), system.GetInputPort("tensions"))
    builder.Connect(cable_forces.GetOutputPort("slack"), system.GetInputPort("slack"))
    return system


__all__ = ["CableVisualizer", "add_cable_visualizer", "tension_level", "LEVELS"]

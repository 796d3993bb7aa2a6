"""Which of the robot's geometries touch the ground: `GroundContacts` (the classification) and
`FootContactSensor` (the station's ``tqbot.foot_contact``: what TQbot's foot force sensors
measure, one contact flag per foot).

Both read the scene graph's point-pair query (penetration), not the plant's contact results:
reading those between two plant steps costs a contact solve of its own (0.36 ms a read,
measured at 50 Hz during a trot), while the geometric query costs a few tens of µs and gives
the same set of touching pairs under point contact.
"""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from tqbot_drake.model import LEG_NAMES, MODEL_NAME


class GroundContacts:
    """Which of the robot's geometries touch the ground, from the scene graph's point-pair
    query: what the plant's point-contact results list, without their force solve (reading
    the plant's contact results between solves costs one of its own: 0.36 ms a read, measured
    at 50 Hz during a trot). Robot–robot pairs are not ground contact."""

    TRUNK = ("front", "middle", "rear")

    def __init__(self, plant):
        instance = plant.GetModelInstanceByName(MODEL_NAME)
        feet = [plant.GetBodyByName(f"{leg}_foot", instance) for leg in LEG_NAMES]
        #: geometry id → foot index 0..3 (LF, LR, RF, RR), "trunk" or "robot"
        self.roles = {g: k for k, foot in enumerate(feet)
                      for g in plant.GetCollisionGeometriesForBody(foot)}
        for index in plant.GetBodyIndices(instance):
            body = plant.get_body(index)
            for g in plant.GetCollisionGeometriesForBody(body):
                self.roles.setdefault(g, "trunk" if body.name() in self.TRUNK else "robot")

    def foot_geometries(self) -> list:
        return [g for g, role in self.roles.items() if not isinstance(role, str)]

    def classify(self, query_object) -> tuple[np.ndarray, bool]:
        """(feet touching the ground (4,), a trunk segment touching it)."""
        feet, trunk = np.zeros(4, dtype=bool), False
        for pair in query_object.ComputePointPairPenetration():
            a, b = self.roles.get(pair.id_A), self.roles.get(pair.id_B)
            if (a is None) == (b is None):
                continue
            role = b if a is None else a
            if role == "trunk":
                trunk = True
            elif role != "robot":
                feet[role] = True
        return feet, trunk


class FootContactSensor(LeafSystem):
    """Each foot touching the ground (1) or not (0), in leg order LF, LR, RF, RR: the
    station's ``tqbot.foot_contact``, what the feet's force sensors report.

    .. pydrake_system::

        name: FootContactSensor
        input_ports:
        - geometry_query
        output_ports:
        - foot_contact

    Evaluated only when read (a policy reads it at its rate); no state.
    """

    def __init__(self, plant):
        super().__init__()
        self._contacts = GroundContacts(plant)
        self._query = self.DeclareAbstractInputPort(
            "geometry_query", plant.get_geometry_query_input_port().Allocate())
        self.DeclareVectorOutputPort("foot_contact", 4, self._calc)

    def _calc(self, context, output: BasicVector) -> None:
        feet, _ = self._contacts.classify(self._query.Eval(context))
        output.SetFromVector(feet.astype(float))


__all__ = ["GroundContacts", "FootContactSensor"]

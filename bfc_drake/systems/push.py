"""Push generator: external forces on named bodies (paper §V: 250 N at the base)."""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem


class PushGenerator(LeafSystem):
    """Applies each push's world force at its body's origin during [start, start + duration).

    Between pushes (most ticks) the outputs are the empty list and zero, set without
    forming the sum of the active forces (`_idle`).
    """

    def __init__(self, plant, pushes):
        super().__init__()
        self._pushes = [
            (plant.GetBodyByName(p.body).index(), np.asarray(p.force, float), p.start, p.duration)
            for p in pushes
        ]
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc,
        )
        self.DeclareVectorOutputPort("total_force", 3, self._calc_total)
        self._zero = np.zeros(3)

    def _idle(self, t: float) -> bool:
        """No push is active at t (`active_force` would be empty)."""
        for _, _, t0, dur in self._pushes:
            if t0 <= t < t0 + dur:
                return False
        return True

    def active_force(self, t: float) -> dict:
        out = {}
        for body, f, t0, dur in self._pushes:
            if t0 <= t < t0 + dur:
                out[body] = out.get(body, np.zeros(3)) + f
        return out

    def _calc(self, context, output):
        t = context.get_time()
        forces = []
        if self._idle(t):
            output.set_value(forces)
            return
        for body, f in self.active_force(t).items():
            F = ExternallyAppliedSpatialForce()
            F.body_index = body
            F.p_BoBq_B = np.zeros(3)
            F.F_Bq_W = SpatialForce(np.zeros(3), f)
            forces.append(F)
        output.set_value(forces)

    def _calc_total(self, context, output):
        t = context.get_time()
        if self._idle(t):
            output.SetFromVector(self._zero)
            return
        output.SetFromVector(sum(self.active_force(t).values(), np.zeros(3)))

"""`MotionReferenceSource`: the BFC's moving reference as a System (issue 19, paper §VI).

Outputs, all functions of the time alone (a `ReferenceTable` built with the controller,
`bfc.motion.table`), for n contacts in the scenario's order:

    reference_state                 18 + 18n  x*(t) (eq. 6), `ReducedState.as_array` layout
    reference_contact_accelerations 6n        u*(t) (eq. 7), the contacts' accelerations
                                              in the CoM frame along the path
    reference_wrenches              6n        each contact's wrench along the reference
                                              (on the robot, contact frame)
    reference_gain                  6n·(12+12n)  K(t), row-major (the scheduled gains)
    reference_com                   3         p(t), world
    static_normal_forces            n         each contact's normal force of the split
                                              that holds the CoM still at p(t)
    active_contacts                 n         1 for a contact in the reduced model's set

The contact set is fixed in this version (every entry of active_contacts is 1).
"""

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from bfc_drake.bfc.motion.table import ReferenceTable


class MotionReferenceSource(LeafSystem):
    """x*(t), u*(t), the reference wrenches, K(t) and p(t) from a `ReferenceTable`."""

    def __init__(self, table: ReferenceTable):
        super().__init__()
        self._table = table
        ref = table.reference
        n = ref.model.n_contacts
        self._n = n
        ny = 12 + 12 * n
        time_only = {self.time_ticket()}
        # The table interpolated once per time, for all seven outputs.
        self._sample_cache = self.DeclareCacheEntry(
            "reference_sample",
            ValueProducer(allocate=lambda: AbstractValue.Make(table.at(0.0)),
                          calc=lambda c, v: v.set_value(table.at(c.get_time()))),
            prerequisites_of_calc=time_only)
        self.DeclareVectorOutputPort("reference_state", 18 + 18 * n, self._calc_state,
                                     prerequisites_of_calc=time_only)
        self.DeclareVectorOutputPort("reference_contact_accelerations", 6 * n, self._calc_u,
                                     prerequisites_of_calc=time_only)
        self.DeclareVectorOutputPort("reference_wrenches", 6 * n, self._calc_wrenches,
                                     prerequisites_of_calc=time_only)
        self.DeclareVectorOutputPort("reference_gain", 6 * n * ny, self._calc_gain,
                                     prerequisites_of_calc=time_only)
        self.DeclareVectorOutputPort("reference_com", 3, self._calc_com, prerequisites_of_calc=time_only)
        self.DeclareVectorOutputPort("static_normal_forces", n, self._calc_static,
                                     prerequisites_of_calc=time_only)
        self.DeclareVectorOutputPort("active_contacts", n, self._calc_active, prerequisites_of_calc=time_only)

    @property
    def table(self) -> ReferenceTable:
        return self._table

    def _sample(self, context):
        return self._sample_cache.Eval(context)

    def _calc_state(self, context, output):
        output.SetFromVector(self._sample(context).state_array())

    def _calc_u(self, context, output):
        output.SetFromVector(self._sample(context).u_star)

    def _calc_wrenches(self, context, output):
        output.SetFromVector(self._sample(context).wrenches_local.reshape(-1))

    def _calc_gain(self, context, output):
        output.SetFromVector(self._sample(context).K.reshape(-1))

    def _calc_com(self, context, output):
        output.SetFromVector(self._sample(context).p_com)

    def _calc_static(self, context, output):
        output.SetFromVector(self._sample(context).static_normal_forces)

    def _calc_active(self, context, output):
        output.SetFromVector(np.ones(self._n))

"""`TrackingHorizonBalanceForceController`: the MPC BFC along a moving reference.

The tracking BFC (`tracking_balance_force`, u = u*(t) − K(t) y^Δ(t) about the reference)
with the horizon MPC of `horizon_balance_force` correcting it:

    u = u*(t) − K(t) y^Δ(t) + v(t),

v planned every `solve_period` over the horizon by `bfc.mpc`'s QP. Over the horizon the
predicted wrenches follow the reference's: anchored on the F/T reading w_0 at the
reference time τ (the `MotionReferenceSource`'s `reference_time`, which waits with a
touch-down), w_j = w_0 + (w*(τ + t_j) − w*(τ)) + C_y (y_j − y_0), the constraints' right
sides shifted by the reference's wrench increments (`HorizonQp.rhs`). On a still
reference the increments are zero and the plan is the static MPC's.

The prediction of y^Δ (Φ, Γ, C_y) is the static design's at the initial posture, as the
static MPC's: along the path K(t) and the linearization move, the prediction does not
(docs/results/moving_references.md, "The MPC BFC along a moving reference", measures what that costs).

With contact events the reduced model's contact set changes at a switch: the plan is made
on the contacts in the model at τ, with that set's own horizon QP
(`bfc.motion.horizon_phases`: a design of that sub-model where the set first holds), its
rows moved along the horizon with the schedule (a contact leaving has its rows dropped,
an unloading one its f_min relaxed to half its reference load), and the plan is zero on
the rows of the contacts out of it (their free-contact task).

Inputs: `TrackingBalanceForceController`'s and `reference_time` (1). Outputs: as the
tracking BFC's plus `log_mpc`.
"""

import numpy as np

from bfc_drake.bfc.motion.horizon_phases import SetHorizonQps
from bfc_drake.bfc.motion.tvlqr import BlendedLqrWeights
from bfc_drake.systems.horizon_balance_force import HorizonPlan, PlanProblem
from bfc_drake.systems.tracking_balance_force import TrackingBalanceForceController


class TrackingHorizonBalanceForceController(HorizonPlan, TrackingBalanceForceController):
    """u = u*(t) − K(t) y^Δ(t) + v(t), the plan's wrenches along the reference's (module docstring)."""

    EVENT_SOURCE = "TrackingHorizonBalanceForceController"

    def __init__(self, controller_plant, contacts, base_body, q0, contact_stiffness, contact_friction,
                 model_error, config, control_period, path, **tracking):
        """`config`: a `config.schema.HorizonBalanceForceConfig` (its `bfc` builds the LQR and
        the reference's gains); `path` and `tracking`: as `TrackingBalanceForceController`'s."""
        if config.reference_inside_constraints:
            raise ValueError("the MPC BFC along a motion takes its reference from the motion, not "
                             "reference_inside_constraints")
        super().__init__(controller_plant, contacts, base_body, q0, contact_stiffness, contact_friction,
                         model_error, config.bfc, path, **tracking)
        self.sets = None
        self.declare_horizon_plan(config, contact_friction, control_period)
        self._phase_keys = {} if self.sets is None else {k: i + 1 for i, k in enumerate(self.sets.phases)}
        self._time_in = self.DeclareVectorInputPort("reference_time", 1)
        self._node_times = self.layout.node_period * np.arange(1, self.layout.nodes + 1)

    def horizon_qps(self, config) -> list:
        """With contact events, one QP per contact set (`self.sets`); else the static design's."""
        if self.reference.schedule is None:
            return super().horizon_qps(config)
        self.sets = SetHorizonQps(self.reference, BlendedLqrWeights.from_gains(self.gains), self.limits,
                                  self.layout, config.max_correction, config.slack_linear,
                                  config.slack_quadratic)
        return [p.qp for p in self.sets.phases.values()]

    def wrench_increments(self, tau: float) -> np.ndarray:
        """(N, 6n): w*(τ + t_j) − w*(τ) at the horizon's nodes, from the reference's table."""
        w = self.table.field_at("wrenches_local", np.concatenate([[tau], tau + self._node_times]))
        w = w.reshape(len(w), -1)
        return w[1:] - w[0]

    def plan_problem(self, context):
        wr = self._wrenches(context)
        if not np.any(wr):
            wr = self._ref_in["reference_wrenches"].Eval(context).reshape(self._n, 6)
        y = self._tracking_error(context, wr.reshape(-1))
        tau = float(self._time_in.Eval(context)[0])
        if self.sets is None:
            offset = None
            if self.config.light_contact_load > 0:
                fz = self.table.field_at("wrenches_local", tau + self._node_times)[:, :, 2]
                offset = self.qp.light_contact_friction_offset(fz, self.config.light_contact_load)
            return PlanProblem(self.qp, wr, y, self.wrench_increments(tau), offset)
        return self.phase_problem(tau, wr, y)

    def phase_problem(self, tau: float, wrenches, y) -> PlanProblem:
        """The plan's problem on the contacts in the model at τ (`bfc.motion.horizon_phases`):
        their QP, wrenches, y^Δ columns and increments, the rows moved with the schedule."""
        idx = self.sets.in_model(tau)
        phase = self.sets.phase_for(idx)
        n, N = self._n, self.layout.nodes
        w = self.table.field_at("wrenches_local", np.concatenate([[tau], tau + self._node_times]))
        inc = (w[1:] - w[0])[:, list(idx)].reshape(N, -1)
        offset = self.sets.schedule_rhs_offset(phase, tau, w[1:, :, 2])
        if self.config.light_contact_load > 0:
            offset = offset + phase.qp.light_contact_friction_offset(w[1:, list(idx), 2],
                                                                     self.config.light_contact_load)
        rows = phase.input_rows

        def to_full(plan):
            full = np.zeros((N, 6 * n))
            full[:, rows] = plan
            return full

        return PlanProblem(phase.qp, np.asarray(wrenches, float).reshape(n, 6)[list(idx)],
                           np.asarray(y, float)[phase.state_columns], inc, offset,
                           key=self._phase_keys.get(idx, 0), to_full=to_full)

    def fallback_u(self, context):
        return np.array(self._ref_in["reference_contact_accelerations"].Eval(context))

"""`ConstrainedBalanceForceController`: the paper's BFC with a wrench-constraint QP (§VI).

Same ports as `BalanceForceController` (inputs com_state, contact_states,
measured_wrenches; output desired_contact_accelerations), plus the log output
`log_constraint_qp`. Per tick: u_LQR = u* − K y^Δ (eqs. 15–22), then
u = u_LQR + δ with δ from `bfc_drake.bfc.constrained.ConstraintQp`: the smallest
correction (in the LQR's P metric, eq. 22) that keeps the contact wrenches the
reduced model predicts over a short horizon, anchored on the F/T readings, inside
the friction pyramid with a margin, above f_min and with the CoP inside the sole or
palm shrunk by a margin. If u_LQR already does, u = u_LQR exactly. An infeasible QP
gives u_LQR and an event ("qp_infeasible", `events(context)`); `stats(context)` counts
the run's ticks by QP outcome.

The reference (§IV.A): the paper's BFC takes the desired wrenches from a distribution
inside the full friction cones and soles (`bfc.equilibrium.distribute_wrenches`), which
puts the CoP on an edge in (b) and (c) and leaves the panel hand of (c) at 0.3 N. With
`reference_inside_constraints` the equilibrium x*, and so A, B, M, N and K, are
designed again with the same constraint set as the QP (friction pyramid inscribed in
the polygon, shrunk soles and palms, f_min), so that the QP does not fight the LQR
at rest; if no such distribution exists, the paper's reference is kept and an event
("reference_outside_constraints") is logged.
"""

import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import ValueProducer

from bfc_drake.bfc.constrained import QpResult, build_constraint_qp
from bfc_drake.bfc.design import blended_error
from bfc_drake.systems.balance_force import BalanceForceController
from bfc_drake.systems.constraint_limits import contact_wrench_limits, redesign_inside_limits
from bfc_drake.systems.event_log import ContextStore

STATUS_CODE = {"inactive": 0.0, "active": 1.0, "relaxed": 2.0, "fallback": -1.0, "nan_guard": -2.0}
_STAT_KEY = {"active": "qp_active", "relaxed": "qp_relaxed", "fallback": "qp_fallbacks",
             "nan_guard": "nan_guards"}


class QpCounters:
    """A run's QP outcomes: ticks (solutions at distinct times) and their statuses."""

    def __init__(self):
        self.stats = {"ticks": 0, "qp_active": 0, "qp_relaxed": 0, "qp_fallbacks": 0, "nan_guards": 0}
        self.last_counted = None  # the time of the last tick counted


class ConstrainedBalanceForceController(BalanceForceController):
    """u = u_LQR + δ, δ = argmin ‖δ‖²_P s.t. predicted wrenches in their limits (§VI, eq. 22)."""

    EVENT_SOURCE = "ConstrainedBalanceForceController"

    def __init__(self, controller_plant, contacts, base_body, q0, contact_stiffness, contact_friction,
                 model_error, config, control_period, base_rpy_bias_deg=(0.0, 0.0, 0.0),
                 split: str = "least_norm", split_cop_margin: float = 0.0,
                 split_min_normal_force: float = 0.0, split_load=None):
        """`config` is a `config.schema.ConstrainedBalanceForceConfig`; its `bfc` builds the LQR;
        `split` as `BalanceForceController`'s (with `reference_inside_constraints`, the
        reference distribution inside the constraints is split the same way)."""
        super().__init__(controller_plant, contacts, base_body, q0, contact_stiffness, contact_friction,
                         model_error, config.bfc, base_rpy_bias_deg, split, split_cop_margin,
                         split_min_normal_force, split_load=split_load)
        self.config = config
        self.limits = contact_wrench_limits(self._contacts, contact_friction, config)
        if config.reference_inside_constraints:
            self._redesign_reference(config.bfc)
        self.qp = build_constraint_qp(self.gains, self.limits, control_period, config.horizon,
                                      config.horizon_points, config.prediction, config.max_correction,
                                      barrier_time=config.barrier_time, soft_weight=config.soft_weight)
        self._counters = ContextStore(self, "qp_counters", QpCounters())
        inputs = {self.all_input_ports_ticket()}
        m = 6 * self._n
        blank = QpResult(np.zeros(m), np.zeros(m), "inactive")
        self._solution = self.DeclareCacheEntry(
            "constrained u", ValueProducer(allocate=AbstractValue.Make(blank).Clone,
                                           calc=self._calc_solution), inputs)
        self.DeclareVectorOutputPort("log_constraint_qp", 3, self._calc_log,
                                     prerequisites_of_calc={self._solution.ticket()})

    def _redesign_reference(self, bfc):
        """x*, A, B, M, N, K (eqs. 14–22) from a reference distribution inside the limits
        (`constraint_limits.redesign_inside_limits`)."""
        t0 = time.perf_counter()
        redesign_inside_limits(self, bfc)
        self.build_time_s += time.perf_counter() - t0

    def _calc_solution(self, context, value):
        wr = self._wrenches(context)
        if not np.any(wr):
            # The reaction port reads zero before the first plant step (as the BFC).
            wr = self.gains.wrenches_local
        y = blended_error(self.gains, self._state(context), wr)
        u_lqr = self.gains.u_star - self.gains.K @ y
        t = context.get_time()
        if not (np.all(np.isfinite(u_lqr)) and np.all(np.isfinite(wr))):
            res = QpResult(self.gains.u_star.copy(), np.zeros(u_lqr.size), "nan_guard")
            self._log.record(context, "nan_guard", "non-finite u or wrench; output u*")
        else:
            res = self.qp.solve(u_lqr, wr, y)
            if res.status == "fallback":
                self._log.record(context, "qp_infeasible", f"constraint QP infeasible (daqp exit flag "
                                 f"{res.exitflag}); output u_LQR")
        counters = self._counters.get(context)
        if t != counters.last_counted:
            counters.last_counted = t
            counters.stats["ticks"] += 1
            if res.status in _STAT_KEY:
                counters.stats[_STAT_KEY[res.status]] += 1
        value.set_value(res)

    def stats(self, context) -> dict:
        """The run's QP counters in `context` (this system's): ticks, qp_active,
        qp_relaxed, qp_fallbacks, nan_guards (a new dict)."""
        return dict(self._counters.get(context).stats)

    def _calc_u(self, context, output):
        output.SetFromVector(self._solution.Eval(context).u)

    def _calc_log(self, context, output):
        res = self._solution.Eval(context)
        output.SetFromVector([STATUS_CODE[res.status], float(np.max(np.abs(res.delta))),
                              float(res.iterations)])

"""`HorizonBalanceForceController`: the paper's BFC with a linear MPC over a horizon
(the paper's §VI remedy, "an explicit constraint using a QP, similar to [24]").

Same ports as `BalanceForceController` (inputs com_state, contact_states,
measured_wrenches; outputs desired_contact_accelerations, log_y_delta), plus the log
output `log_mpc`. The MPC (`bfc_drake.bfc.mpc`) plans a correction v of the LQR over
`nodes` × `node_period` seconds, the wrenches predicted at every node kept inside the
friction pyramid with a margin, above f_min and with the CoP in the shrunk sole or palm
(soft constraints: every slack is logged), the LQR's Riccati matrix as terminal cost.
Without an active constraint its plan is v = 0 and the output is the paper's
u = u* − K y^Δ exactly.

Rate: a new plan every `solve_period` (a periodic unrestricted update; the plan, its
time, and the solution and DAQP's working set for the next warm start are this system's
discrete state, in the Context). At every control tick, in between,
u = u* − K y^Δ(t) + v(t − t_plan): the LQR corrects at the control rate, on the plan's
correction for the node the time falls in.
A solver failure, a spent iteration budget or a non-finite input gives the plan v = 0
(the paper's BFC) and an event; the run never waits on the MPC beyond its budget.

`HorizonPlan` holds that plan for any balance-force controller: this module's static MPC
and `tracking_horizon_balance_force`'s MPC along a moving reference.
"""

import time
from dataclasses import dataclass

import numpy as np

from bfc_drake.bfc.mpc import MpcLayout, build_horizon_qp
from bfc_drake.math.compiled_kernels import all_finite
from bfc_drake.systems.balance_force import BalanceForceController
from bfc_drake.systems.constraint_limits import contact_wrench_limits, redesign_inside_limits
from bfc_drake.systems.event_log import ContextStore

STATUS_CODE = {"inactive": 0.0, "active": 1.0, "relaxed": 2.0, "fallback": -1.0, "nan_guard": -2.0}
LOG_MPC_SIZE = 5  # status, max |v| of the first node, largest slack (N), iterations, solves so far
_STAT_KEY = {"active": "mpc_active", "relaxed": "mpc_relaxed", "fallback": "mpc_fallbacks",
             "nan_guard": "nan_guards"}


class MpcCounters:
    """A run's MPC outcomes: solves and their statuses, the largest slack."""

    def __init__(self):
        self.stats = {"solves": 0, "mpc_active": 0, "mpc_relaxed": 0, "mpc_fallbacks": 0, "nan_guards": 0,
                      "slack_max_n": 0.0}


@dataclass
class PlanProblem:
    """One plan's QP and its data: `qp` (a `bfc.mpc.HorizonQp`), the anchor wrenches and y^Δ
    in that QP's layout, a moving reference's wrench increments (N, 6k) and a right-hand
    side offset (rows,) or None, `key` (which of the controller's QPs: the warm start is
    kept only on the same one) and `to_full` (the plan (N, 6k) in the full layout, 6n; None
    when the QP's layout is the full one)."""

    qp: object
    wrenches: np.ndarray
    y: np.ndarray
    increments: np.ndarray | None = None
    rhs_offset: np.ndarray | None = None
    key: int = 0
    to_full: object = None


class HorizonPlan:
    """The MPC's plan in a balance-force controller's Context (a mixin before the BFC class).

    The subclass calls `declare_horizon_plan` after its BFC is built and gives each plan's
    problem (`plan_problem`: the QP, the anchor wrenches, y^Δ and a moving reference's wrench
    increments over the horizon) and the output's fallback (`fallback_u`).
    """

    def declare_horizon_plan(self, config, contact_friction, control_period) -> None:
        """The limits, the horizon QPs (`horizon_qps`; the first is `self.qp`), the plan's
        discrete state and the `log_mpc` output (`config`: a `config.horizon.HorizonQpConfig`
        with a `bfc`)."""
        t0 = time.perf_counter()
        self.config = config
        self.limits = contact_wrench_limits(self._contacts, contact_friction, config)
        if config.reference_inside_constraints:
            redesign_inside_limits(self, config.bfc)
        self.layout = MpcLayout.uniform(config.node_period, config.nodes, config.moves)
        all_qps = self.horizon_qps(config)
        self.qp = all_qps[0]
        max_variables = max(q.n_variables for q in all_qps)
        max_working_set = max(max(q.n_working_set for q in all_qps), 1)
        self.build_time_s += time.perf_counter() - t0
        self._control_period = float(control_period)
        m = 6 * self._n
        nodes = self.layout.nodes
        self._nodes, self._node_period = nodes, self.layout.node_period  # read at every tick (`plan_at`)
        # One discrete state group holds the plan and what the next solve starts from, written
        # at once by each re-plan: v per node (row-major), when the plan was made, which of the
        # controller's QPs gave it, its solution x (the warm start; zeros: none) and DAQP's
        # working set there (`MpcSolution.active`).
        plan_size = nodes * m
        self._at_time, self._at_key = plan_size, plan_size + 1
        self._x_slice = slice(plan_size + 2, plan_size + 2 + max_variables)
        self._active_slice = slice(self._x_slice.stop, self._x_slice.stop + max_working_set)
        self._memory_size = self._active_slice.stop
        self._memory = self.DeclareDiscreteState(self._memory_size)
        self._last_log = self.DeclareDiscreteState(LOG_MPC_SIZE)
        self._counters = ContextStore(self, "mpc_counters", MpcCounters())
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.solve_period, 0.0, self._replan)
        self.DeclareVectorOutputPort("log_mpc", LOG_MPC_SIZE, self._calc_log,
                                     prerequisites_of_calc={self.xd_ticket()})

    def horizon_qps(self, config) -> list:
        """The QPs the controller plans on (built once, in `declare_horizon_plan`, after
        `self.limits` and `self.layout`): the one around `self.gains`."""
        return [build_horizon_qp(self.gains, self.limits, self.layout, config.max_correction,
                                 config.slack_linear, config.slack_quadratic)]

    def plan_problem(self, context) -> PlanProblem:
        """The QP to plan on now and its data (`PlanProblem`)."""
        raise NotImplementedError

    def fallback_u(self, context) -> np.ndarray:
        """The output when u + v is not finite: the reference's u*."""
        raise NotImplementedError

    # ------------------------------------------------------------------ plan
    def _replan(self, context, state):
        t = context.get_time()
        p = self.plan_problem(context)
        counters = self._counters.get(context)
        counters.stats["solves"] += 1
        m = 6 * self._n
        if not (all_finite(p.y) and all_finite(p.wrenches)):
            status, plan, x, slack, iters = "nan_guard", np.zeros((self.layout.nodes, m)), None, 0.0, 0
            active = None
            self._log.record(context, "nan_guard", "non-finite state or wrench; plan v = 0")
        else:
            warm, warm_active = None, None
            if self.config.warm_start:
                warm, warm_active = self._warm_start(context, p.key, p.qp.n_variables, p.qp.n_working_set)
            sol = p.qp.solve(p.wrenches, p.y, solver=self.config.solver, warm_start=warm,
                             warm_active=warm_active, max_iter=self.config.max_iterations,
                             wrench_increments=p.increments, rhs_offset=p.rhs_offset)
            status, slack, iters = sol.status, float(sol.slack.max()), sol.iterations
            plan = sol.plan if p.to_full is None else p.to_full(sol.plan)
            x = None if sol.status in ("inactive", "fallback") else np.concatenate(
                [sol.V.reshape(-1), sol.slack.reshape(-1)])
            active = None if x is None else sol.active
            if sol.status == "fallback":
                self._log.record(context, "mpc_fallback", f"the MPC's QP failed ({self.config.solver}: "
                                 f"{sol.message}); plan v = 0, the paper's BFC")
        if status in _STAT_KEY:
            counters.stats[_STAT_KEY[status]] += 1
        counters.stats["slack_max_n"] = max(counters.stats["slack_max_n"], slack)
        memory = np.zeros(self._memory_size)
        memory[:self._at_time] = plan.reshape(-1)
        memory[self._at_time], memory[self._at_key] = t, float(p.key)
        if x is not None:
            memory[self._x_slice.start:self._x_slice.start + x.size] = x
        memory[self._active_slice] = -1.0
        if active is not None:
            memory[self._active_slice.start:self._active_slice.start + active.size] = active
        state.get_mutable_discrete_state(self._memory).SetFromVector(memory)
        state.get_mutable_discrete_state(self._last_log).SetFromVector(
            [STATUS_CODE[status], float(np.abs(plan[0]).max()), slack, float(iters),
             float(counters.stats["solves"])])

    def u_prerequisites(self) -> set:
        """u reads the plan (discrete state) and the time besides the inputs."""
        return {self.xd_ticket(), self.time_ticket()}

    def _warm_start(self, context, key: int, n_variables: int, n_working_set: int):
        """(x, active): the last solve's x (moves and slacks) and DAQP's working set there as
        the next solve's start; (None, None) before any, after a plan v = 0 or when it came
        from another of the controller's QPs (active None also without a working set)."""
        memory = context.get_discrete_state(self._memory).value()
        if memory[self._at_key] != key:
            return None, None
        x = memory[self._x_slice.start:self._x_slice.start + n_variables]
        if not np.any(x):
            return None, None
        active = None
        if n_working_set:
            active = memory[self._active_slice.start:self._active_slice.start + n_working_set].copy()
        return x.copy(), active

    def plan_at(self, context) -> np.ndarray:
        """v(t): the held plan's correction for the node the time falls in (0 past it)."""
        m = 6 * self._n
        memory = context.get_discrete_state(self._memory).value()
        age = context.get_time() - memory[self._at_time]
        j = int(np.floor(age / self._node_period + 1e-9))
        if not 0 <= j < self._nodes:
            return np.zeros(m)
        return memory[j * m:(j + 1) * m]

    def stats(self, context) -> dict:
        """The run's MPC counters in `context` (this system's; a new dict)."""
        return dict(self._counters.get(context).stats)

    # ------------------------------------------------------------------ outputs
    def _calc_u(self, context, output):
        super()._calc_u(context, output)  # the BFC's u (and its NaN guard)
        u = np.asarray(output.get_value(), float) + self.plan_at(context)
        output.SetFromVector(u if all_finite(u) else self.fallback_u(context))

    def _calc_log(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._last_log).value())


class HorizonBalanceForceController(HorizonPlan, BalanceForceController):
    """u = u* − K y^Δ + v(t), v the MPC's plan (`bfc.mpc`), re-planned every solve_period."""

    EVENT_SOURCE = "HorizonBalanceForceController"

    def __init__(self, controller_plant, contacts, base_body, q0, contact_stiffness, contact_friction,
                 model_error, config, control_period, base_rpy_bias_deg=(0.0, 0.0, 0.0),
                 split: str = "least_norm", split_cop_margin: float = 0.0,
                 split_min_normal_force: float = 0.0, split_weights=None, split_load=None):
        """`config` is a `config.schema.HorizonBalanceForceConfig`; its `bfc` builds the LQR;
        the rest as `BalanceForceController`'s."""
        super().__init__(controller_plant, contacts, base_body, q0, contact_stiffness, contact_friction,
                         model_error, config.bfc, base_rpy_bias_deg, split, split_cop_margin,
                         split_min_normal_force, split_weights, split_load=split_load)
        self.declare_horizon_plan(config, contact_friction, control_period)
        # On a still reference the light contacts are x*'s, the same at every node.
        fz = np.tile(self.gains.wrenches_local.reshape(self._n, 6)[:, 2], (self.layout.nodes, 1))
        self._light_offset = (self.qp.light_contact_friction_offset(fz, config.light_contact_load)
                              if config.light_contact_load > 0 else None)

    def plan_problem(self, context):
        wr = self._wrenches(context)
        if not np.any(wr):
            wr = self.gains.wrenches_local  # the reaction port reads zero before the first step
        y = self.blended_error(self._com_in.Eval(context), self._contacts_in.Eval(context), wr.reshape(-1))
        return PlanProblem(self.qp, wr, y, rhs_offset=self._light_offset)

    def fallback_u(self, context):
        return self.gains.u_star.copy()
